"""Offline (ROS-free) force-actuator excitation records for the core tests."""

from __future__ import annotations

import dataclasses

import numpy as np

from hydraulic_common.core.topics import ACTUATOR_STATE, VALVE_COMMAND, recorded
from hydraulic_identification.core.force_excitation import (ForceExcitationConfig,
                                                            ForceExcitationSignal)
from hydraulic_identification.core.force_model import ForceExperiment
from hydraulic_models.conrad_jensen import ConradJensenParameters
from hydraulic_plant_sim.core.force_actuator import ForceActuatorConfig, ForceActuatorModel

DT_S = 1e-3
#: Rod motion during the excitation (plant_sim disturbance): 0.5 mm at 2 Hz.
ROD_AMPLITUDE_M = 5e-4
ROD_FREQUENCY_HZ = 2.0


def excite(params: ConradJensenParameters | None = None,
           excitation: ForceExcitationConfig | None = None,
           rod_amplitude_m: float = ROD_AMPLITUDE_M):
    """The nonlinear plant under the force excitation, answered one sample late (lockstep).

    Returns per sample: time, commanded current (answering it), force, velocity, position.
    """
    params = params or ConradJensenParameters()
    excitation = excitation or ForceExcitationConfig()
    model = ForceActuatorModel(ForceActuatorConfig(
        params=params, disturbance_enabled=rod_amplitude_m > 0.0,
        disturbance_amplitude_m=rod_amplitude_m, disturbance_frequency_hz=ROD_FREQUENCY_HZ,
        disturbance_start_s=excitation.settle_s))
    signal = ForceExcitationSignal(excitation)
    steps = int(round(excitation.end_s / DT_S))
    rows = np.empty((steps, 5))
    previous = 0.0
    for k in range(steps):
        m = model.measurement()
        u = signal.command(k * DT_S, m.force_n, DT_S)
        rows[k] = (k * DT_S, u, m.force_n, m.velocity_m_s, m.position_m)
        model.step(previous, DT_S)            # the answer acts one sample later
        previous = u
    return rows


def experiment(rows: np.ndarray, start_s: float = 0.2) -> ForceExperiment:
    keep = rows[:, 0] >= start_s
    return ForceExperiment(rows[keep, 0], rows[keep, 1], rows[keep, 2], rows[keep, 3])


def write_force_bag(path, rows: np.ndarray) -> None:
    """``rows`` of :func:`excite` as a bag of ActuatorState and ValveCommand (BagSink)."""
    from pathlib import Path

    from bag_corpus import typestore

    from hydraulic_recording.bag import BagSink

    command_type = 'hydraulic_interfaces/msg/ValveCommand'
    state_type = 'hydraulic_interfaces/msg/ActuatorState'
    store = typestore(command_type, state_type)
    types = store.types

    def stamp(seconds: float):
        nanoseconds = round(seconds * 1e9)
        return types['builtin_interfaces/msg/Time'](sec=nanoseconds // 1_000_000_000,
                                                     nanosec=nanoseconds % 1_000_000_000)

    sink = BagSink(Path(path), 'mcap', typestore=store)
    commands = sink.add_topic(recorded(VALVE_COMMAND), command_type)
    states = sink.add_topic(recorded(ACTUATOR_STATE), state_type)
    for k, (t, u, force, velocity, position) in enumerate(rows):
        header = types['std_msgs/msg/Header'](stamp=stamp(t), frame_id='')
        state = types[state_type](header=header, sequence=k, position=position,
                                  velocity=velocity, pressure_a=0.0, pressure_b=0.0,
                                  force=force, valve_current=0.0, command_timed_out=False,
                                  limits_active=0)
        sink.write(states, k * 1_000_000, bytes(store.serialize_cdr(state, state_type)))
        command = types[command_type](header=header, sensor_sequence=k, unit=0,
                                      current=np.array([u]))
        sink.write(commands, k * 1_000_000 + 1, bytes(store.serialize_cdr(command,
                                                                          command_type)))
    sink.close()


def varied(scale: dict[str, float]) -> ConradJensenParameters:
    """The paper's constants with some scaled (name -> factor)."""
    paper = ConradJensenParameters()
    return dataclasses.replace(paper, **{name: getattr(paper, name) * factor
                                         for name, factor in scale.items()})
