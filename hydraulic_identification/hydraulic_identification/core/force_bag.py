"""Force-actuator runs from a bag (ROS-free): the one loader every analysis of the force loop
uses - the identification (:func:`~hydraulic_identification.core.force_model.
load_force_experiment`) and the scenarios' run analysis (``hydraulic_scenarios.core.
force_run_analysis.load_force_run``).

A run is the plant's ``ActuatorState`` samples paired with the ``ValveCommand`` answering each
(:func:`~hydraulic_identification.core.closed_loop_bag.closed_loop_arrays`), as arrays in SI
units. Each analysis asks for the fields it uses: a rig without pressure sensors (pressures
not finite) still identifies from force and velocity.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

import numpy as np

from hydraulic_common.core.topics import ACTUATOR_STATE, VALVE_COMMAND, recorded
from hydraulic_identification.core.closed_loop_bag import closed_loop_arrays

__all__ = ['DEFAULT_COMMAND_TOPIC', 'DEFAULT_STATE_TOPIC', 'FORCE_ACTUATOR_FIELDS',
           'STATE_TYPE', 'load_force_actuator_run']

DEFAULT_STATE_TOPIC = recorded(ACTUATOR_STATE)
DEFAULT_COMMAND_TOPIC = recorded(VALVE_COMMAND)
STATE_TYPE = 'hydraulic_interfaces/msg/ActuatorState'

#: Array key (SI unit in the name) -> ``ActuatorState`` field.
FORCE_ACTUATOR_FIELDS = {
    'force_n': 'force', 'position_m': 'position', 'velocity_m_s': 'velocity',
    'valve_current_a': 'valve_current', 'pressure_a_pa': 'pressure_a',
    'pressure_b_pa': 'pressure_b'}


def load_force_actuator_run(path: Path | str, fields: Iterable[str] = tuple(FORCE_ACTUATOR_FIELDS),
                            state_topic: str = DEFAULT_STATE_TOPIC,
                            command_topic: str = DEFAULT_COMMAND_TOPIC) -> dict[str, np.ndarray]:
    """One entry per sample (a repeated sample once): ``sequence``, ``time_s`` (the samples'
    stamps), each of ``fields`` (keys of :data:`FORCE_ACTUATOR_FIELDS`), ``command_sequence``
    and ``command_current_a`` (each answer's first valve current [A]).

    Raises :class:`~hydraulic_recording.bag.BagError` for any unusable bag, non-finite values
    of the fields read included, and ``KeyError`` for an unknown field.
    """
    chosen = {key: FORCE_ACTUATOR_FIELDS[key] for key in fields}
    return closed_loop_arrays(path, state_topic, STATE_TYPE, chosen, command_topic)
