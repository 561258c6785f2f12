"""The contract between plant_sim and a plant model: :class:`PlantModel` (ROS-free).

plant_sim runs every model the same way - the realtime schedule and lockstep call
``step(current_a, dt_s)`` once per segment of constant command, read ``measurement()`` once
per sample, and a parameter change calls ``reconfigure(config)`` between steps - so a new
model needs nothing of the node but this (CONTRIBUTING.md, "Adding a plant model"). The four
models of :mod:`hydraulic_plant_sim.core` satisfy it; ``tests/node/test_plant_model_contract.py``
checks each through its adapter.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol, runtime_checkable

from hydraulic_plant_sim.core.limits import LimitCounter

__all__ = ['PlantModel', 'PlantMeasurement']


class PlantMeasurement(Protocol):
    """What plant_sim reads of every measurement (a NamedTuple of the model's own fields)."""

    #: :mod:`hydraulic_plant_sim.core.limits` bitmask (one per actuator for several)
    limits_active: Any


@runtime_checkable
class PlantModel(Protocol):
    """A ROS-free plant model as plant_sim runs it.

    Attributes
    ----------
    limit_counter : LimitCounter
        Counts how long each physical limit (end stop, cavitation, saturation) was active;
        plant_sim logs from it.
    """

    limit_counter: LimitCounter

    def step(self, current_a: Any, dt_s: float) -> None:
        """Integrate ``dt_s`` [s] under the valve input ``current_a`` (a float for one valve,
        a tuple for several; already sanitised and clamped by plant_sim)."""

    def measurement(self) -> NamedTuple:
        """The sensors' values now (a NamedTuple with ``limits_active``)."""

    def reconfigure(self, config: Any) -> None:
        """Take new parameters, keep the state (pressures, positions, time)."""
