"""Closed-loop runs from a bag: sensor samples paired with the valve commands answering them.

ROS-free. The pairing knows the project's loop (a state message with ``sequence`` and
``header``, answered by a ``ValveCommand`` carrying ``sensor_sequence``), so it lives beside
the analyses that use it (the force actuator's identification, the force and PWM scenarios),
not in the recording package, which knows no system.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

from hydraulic_common.core.topics import VALVE_COMMAND, recorded
from hydraulic_recording.bag import BagError, read_bag, require_finite, stamp_s

__all__ = ['read_samples_and_answers', 'closed_loop_arrays']


def read_samples_and_answers(path: Path | str, state_topic: str, command_topic: str,
                             state_type: str | None = None) -> tuple[list, list]:
    """A closed-loop run: its sensor samples and the commands answering them, each in sequence
    order with one message per sequence number (the plant may repeat its first sample while it
    waits for the controller, and the controller answers each repetition).

    Every command must carry at least one valve current (else :class:`BagError`).
    """
    command_type = 'hydraulic_interfaces/msg/ValveCommand'
    messages = read_bag(path, {state_topic: state_type, command_topic: command_type}).messages
    states: dict[int, object] = {}
    for state in messages[state_topic]:
        states.setdefault(state.sequence, state)
    commands: dict[int, object] = {}
    for command in messages[command_topic]:
        if len(command.current) == 0:
            raise BagError(f'{path}: a command on {command_topic} (answering sample '
                           f'{command.sensor_sequence}) carries no valve current')
        commands.setdefault(command.sensor_sequence, command)
    return ([states[key] for key in sorted(states)],
            [commands[key] for key in sorted(commands)])


def closed_loop_arrays(path: Path | str, state_topic: str, state_type: str,
                       fields: Mapping[str, str],
                       command_topic: str = recorded(VALVE_COMMAND)) -> dict[str, np.ndarray]:
    """A closed-loop run (:func:`read_samples_and_answers`) as arrays, one entry per sample.

    Keys: ``sequence``, ``time_s`` (the samples' stamps), one per ``fields`` entry (array key ->
    attribute of the state message), ``command_sequence`` and ``command_current_a`` (the first
    valve's current of each answer). Non-finite values raise :class:`BagError`.
    """
    ordered, answers = read_samples_and_answers(path, state_topic, command_topic, state_type)
    run = {'sequence': np.array([s.sequence for s in ordered], dtype=np.int64),
           'time_s': require_finite(path, f'{state_topic} stamps',
                                    [stamp_s(s.header.stamp) for s in ordered])}
    for key, attribute in fields.items():
        run[key] = require_finite(path, f'{state_topic}.{attribute}',
                                  [getattr(s, attribute) for s in ordered])
    run['command_sequence'] = np.array([c.sensor_sequence for c in answers], dtype=np.int64)
    run['command_current_a'] = require_finite(path, f'{command_topic}.current',
                                              [c.current[0] for c in answers])
    return run
