"""Offline (ROS-free) crane experiments for the core tests: open loop and closed loop."""

from __future__ import annotations

import math

import numpy as np

from hydraulic_common.core.topics import CRANE_JOINT_MEASUREMENT, VALVE_COMMAND, recorded
from hydraulic_controllers.core.crane_feedforward import CraneController, SinusoidTrajectory
from hydraulic_identification.core.minimal_model import IdentificationData
from hydraulic_plant_sim.core.crane_joint import CraneJointConfig, CraneJointModel

DT_S = 1e-3


def open_loop(config: CraneJointConfig, frequency_hz: float, amplitude: float,
              duration_s: float, encoder_times: bool = True) -> IdentificationData:
    """u = amplitude sin(2 pi f t) held per 1 ms step; encoder samples (or publish-time samples)."""
    model = CraneJointModel(config)
    steps = int(round(duration_s / DT_S))
    command_time = np.arange(steps) * DT_S
    command = amplitude * np.sin(2 * math.pi * frequency_hz * command_time)
    times, strokes = {}, {}
    publish_t, publish_x = [], []
    for k in range(steps):
        model.step(float(command[k]), DT_S)
        m = model.measurement()
        times.setdefault(m.stroke_update_count, m.stroke_time_s)
        strokes.setdefault(m.stroke_update_count, m.stroke_m)
        publish_t.append(m.time_s)
        publish_x.append(m.stroke_m)
    if encoder_times:
        keys = sorted(times)
        return IdentificationData(command_time, command, np.array([times[k] for k in keys]),
                                  np.array([strokes[k] for k in keys]))
    return IdentificationData(command_time, command, np.array(publish_t), np.array(publish_x))


def closed_loop(plant: CraneJointConfig, controller: CraneController,
                trajectory: SinusoidTrajectory, duration_s: float):
    """Track ``trajectory`` about the initial stroke; returns (t, reference, true stroke, u)."""
    model = CraneJointModel(plant)
    center = plant.initial_stroke_m
    steps = int(round(duration_s / DT_S))
    t = np.arange(steps) * DT_S
    reference = np.empty(steps)
    stroke = np.empty(steps)
    inputs = np.empty(steps)
    for k in range(steps):
        x_ref, v_ref = trajectory.at(t[k], center)
        measured = model.measurement()
        u, _ = controller.update(x_ref, v_ref, measured.stroke_m)
        reference[k], stroke[k], inputs[k] = x_ref, measured.true_stroke_m, u
        model.step(u, DT_S)
    return t, reference, stroke, inputs


def write_crane_bag(path, config: CraneJointConfig, frequency_hz: float, amplitude: float,
                    duration_s: float) -> None:
    """A bag like the excitation scenario's, written without ROS (BagSink + the plant core).

    Sample k is stamped k ms; the command answering it holds from there (what a lockstep
    plant with zero answer delay applies).
    """
    from pathlib import Path

    from bag_corpus import typestore

    from hydraulic_recording.bag import BagSink

    command_type = 'hydraulic_interfaces/msg/ValveCommand'
    sample_type = 'hydraulic_interfaces/msg/CraneJointMeasurement'
    store = typestore(command_type, sample_type)
    types = store.types

    def stamp(seconds: float):
        nanoseconds = round(seconds * 1e9)
        return types['builtin_interfaces/msg/Time'](sec=nanoseconds // 1_000_000_000,
                                                     nanosec=nanoseconds % 1_000_000_000)

    sink = BagSink(Path(path), 'mcap', typestore=store)
    commands = sink.add_topic(recorded(VALVE_COMMAND), command_type)
    samples = sink.add_topic(recorded(CRANE_JOINT_MEASUREMENT), sample_type)
    model = CraneJointModel(config)
    steps = int(round(duration_s / DT_S))
    for k in range(steps + 1):
        m = model.measurement()
        header = types['std_msgs/msg/Header'](stamp=stamp(k * DT_S), frame_id='')
        sample = types[sample_type](header=header, sequence=k, stroke=m.stroke_m,
                                    stroke_stamp=stamp(m.stroke_time_s),
                                    stroke_update_count=m.stroke_update_count,
                                    valve_command=m.valve_input, command_timed_out=False,
                                    limits_active=m.limits_active)
        sink.write(samples, k * 1_000_000, bytes(store.serialize_cdr(sample, sample_type)))
        if k == steps:
            break
        u = amplitude * math.sin(2 * math.pi * frequency_hz * k * DT_S)
        command = types[command_type](header=header, sensor_sequence=k, unit=1,
                                      current=np.array([u]))
        sink.write(commands, k * 1_000_000 + 1, bytes(store.serialize_cdr(command,
                                                                          command_type)))
        model.step(u, DT_S)
    sink.close()
