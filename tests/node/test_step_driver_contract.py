"""Every step driver of plant_sim has the whole of
:class:`hydraulic_plant_sim.core.step_driver.StepDriver`, with the same parameters (no ROS
graph: the classes are inspected, not made)."""

from __future__ import annotations

import inspect

import pytest

from hydraulic_plant_sim.core.step_driver import StepDriver
from hydraulic_plant_sim.drivers import DRIVERS
from hydraulic_plant_sim.plant_sim_node import SIM_PARAMETERS

METHODS = [name for name, member in vars(StepDriver).items()
           if callable(member) and not name.startswith('_')]


def _parameters(function) -> list[str]:
    return list(inspect.signature(function).parameters)


def test_the_modes_are_the_drivers():
    assert SIM_PARAMETERS.by_name['mode'].choices == ('realtime', 'lockstep') == tuple(DRIVERS)


@pytest.mark.parametrize('mode', list(DRIVERS))
def test_the_driver_has_every_member_of_the_contract(mode):
    driver = DRIVERS[mode]
    assert {'start', 'run', 'stop', 'on_command', 'counters'} <= set(METHODS)
    for name in METHODS:
        assert _parameters(getattr(driver, name)) == _parameters(getattr(StepDriver, name)), name
    assert driver.noncritical_mode in ('thread', 'inline')
    assert isinstance(driver.local_delivery, bool)
