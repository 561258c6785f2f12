"""The real callbacks under random input: plant_sim's ``_on_command`` and every controller's
sample and reference callbacks, called directly in-process (no DDS in between, so thousands of
messages take seconds). Every current that reaches the plant's schedule or leaves a controller
must be finite and within its limit; nothing may raise.

The volume run (10^6 commands) of the same decisions is tests/core/test_command_path_fuzz.py.
The counts here are the bench's (``python -m bench.volume``); the suite runs a quarter of them
(``tests/volume.py``).
"""

from __future__ import annotations

import math
import zlib

import numpy as np
import pytest
from rclpy.parameter import Parameter

from hydraulic_common.conversions import seconds_to_stamp
from hydraulic_controllers.crane_controller_node import CraneControllerNode
from hydraulic_controllers.force_controller_node import ForceControllerNode
from hydraulic_controllers.pwm_force_controller_node import PwmForceControllerNode
from hydraulic_controllers.stewart_controller_node import StewartControllerNode
from hydraulic_identification.crane_excitation_node import CraneExcitationNode
from hydraulic_interfaces.msg import (ActuatorState, CraneJointMeasurement, ForceSensorState,
                                      Reference, StewartSensors, ValveCommand)
from hydraulic_plant_sim.plant_sim_node import PlantSimNode
from stewart_observer.pose_observer_node import PoseObserverNode
from volume import volume
from wire import as_command as _as_command

_SPECIALS = [math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, -0.0, 1e-300]


def _value(rng, scale: float) -> float:
    if rng.random() < 0.15:
        return float(rng.choice(_SPECIALS))
    return float(rng.normal(0.0, scale) * rng.choice([1e-3, 1.0, 1e3]))


def _values(rng, size: int, scale: float) -> list[float]:
    return [_value(rng, scale) for _ in range(size)]


def _size(rng, wanted: int) -> int:
    return wanted if rng.random() < 0.8 else int(rng.choice([0, 1, 2, 5, 6, 7]))


def _stamp_offset(rng) -> float:
    return float(rng.choice([0.0] * 10 + [-1e-3, 3e-3, 0.2, -0.2, -1e3, 1e3]))


def test_plant_on_command_never_schedules_an_unsafe_current(ros_context):
    rng = np.random.default_rng(81)
    plant = PlantSimNode(context=ros_context, parameter_overrides=[
        Parameter('mode', value='lockstep'), Parameter('model', value='stewart_platform')])
    try:
        rated = plant._rated_current_a
        period = plant._sim.period_s
        sent = 0
        # The loop thread waits for a graph that never comes; the test plays the loop.
        for step in range(volume(2500, 10_000)):
            with plant._lock:
                plant._step = step
            for _ in range(int(rng.integers(1, 4))):
                unit = int(rng.choice([0, 0, 1, 3]))
                message = ValveCommand(
                    unit=unit, sensor_sequence=max(0, step + int(rng.integers(-2, 2))),
                    current=_values(rng, _size(rng, 6), rated if unit == 0 else 0.7))
                seconds_to_stamp(max(0.0, step * period + _stamp_offset(rng)),
                                 message.header.stamp)
                plant._on_command(message)
                sent += 1
            with plant._lock:
                segments = plant._schedule.segments(step * period, (step + 1) * period)
            for segment in segments:
                assert all(math.isfinite(c) and abs(c) <= rated for c in segment.current_a), \
                    segment
        gate = plant._gate
        assert gate.accepted + gate.rejected_total == sent
        assert gate.accepted > 0.05 * sent and gate.rejected_total > 0.3 * sent
        print(f'plant_sim._on_command: {sent} random commands, {gate.accepted} accepted, '
              f'rejected {gate.rejected}, 0 unsafe')
    finally:
        plant.on_shutdown()
        plant.destroy_node()


def _force_sample(rng, k):
    return ActuatorState(sequence=k, force=_value(rng, 500.0), velocity=_value(rng, 0.03),
                         pressure_a=_value(rng, 5e6), pressure_b=_value(rng, 1e6))


def _pwm_sample(rng, k):
    return ForceSensorState(sequence=k, deflection=_value(rng, 1e-3),
                            control_position=_value(rng, 1e-3),
                            disturbance_position=_value(rng, 1e-3))


def _crane_sample(rng, k):
    return CraneJointMeasurement(sequence=k, stroke=_value(rng, 0.3))


def _stewart_sample(rng, k):
    def leg(nominal, spread):
        if rng.random() < 0.9:
            return [nominal + float(rng.normal(0.0, spread)) for _ in range(6)]
        return _values(rng, _size(rng, 6), nominal)
    return StewartSensors(sequence=k, leg_length=leg(0.6079, 1e-3), actuator_force=leg(1e3, 50),
                          pressure_cap=leg(5e6, 1e5), pressure_rod=leg(1e6, 1e5),
                          valve_current=[0.0] * 6)


SAMPLES = volume(1250, 5000)       # per controller (stewart_controller's law: fewer)
CONTROLLERS = [
    # (node class, parameters, sample callback, sample maker, limit, samples, reference width)
    (ForceControllerNode, {'strategy': 'state_feedback_integral_velocity_ff',
                           'feedforward_model': 'orifice'}, '_on_sample', _force_sample,
     0.02, SAMPLES, 1),
    (ForceControllerNode, {'strategy': 'force_feedback', 'integral_gain_a_per_n_s': 1e-4},
     '_on_sample', _force_sample, 0.02, SAMPLES, 1),
    (PwmForceControllerNode, {'strategy': 'pi', 'disturbance_feedforward': True,
                              'control_rate_hz': 1000.0}, '_on_sample', _pwm_sample,
     0.01325, SAMPLES, 1),
    (CraneControllerNode, {'trajectory': 'topic'}, '_on_sample', _crane_sample, 1.0, SAMPLES, 1),
    (StewartControllerNode, {'start_when_converged': False, 'reference_source': 'topic'},
     '_on_sample', _stewart_sample, 0.01, volume(400, 1500), 6),
    (CraneExcitationNode, {'exit_when_done': False, 'duration_s': 1e6}, '_on_sample', _crane_sample,
     1.0, SAMPLES, 0),
]


@pytest.mark.parametrize('node_class, parameters, callback, make_sample, limit, count, width',
                         CONTROLLERS, ids=[f'{c[0].__name__}-{i}' for i, c in
                                           enumerate(CONTROLLERS)])
def test_controller_callbacks_never_send_an_unsafe_current(ros_context, node_class, parameters,
                                                           callback, make_sample, limit, count,
                                                           width):
    rng = np.random.default_rng(zlib.crc32(repr((node_class.__name__, parameters)).encode()))
    node = node_class(context=ros_context, parameter_overrides=[
        Parameter(name, value=value) for name, value in parameters.items()])
    sent: list[list[float]] = []
    output = getattr(node, '_output', None)
    publisher = output.publisher if output is not None else node._publisher
    # What goes on the wire: the output publishes CDR bytes (hydraulic_common.stream_codec),
    # read back here by rclpy's own deserialisation.
    publisher.publish = lambda data: sent.append(list(_as_command(data).current))
    on_sample = getattr(node, callback)
    try:
        for k in range(count):
            if width and rng.random() < 0.1:
                reference = Reference(value=_values(rng, _size(rng, width), 1.0),
                                      first_derivative=_values(rng, _size(rng, width), 1.0))
                now_s = node.get_clock().now().nanoseconds * 1e-9
                if rng.random() < 0.5:
                    seconds_to_stamp(max(0.0, now_s + _stamp_offset(rng)),
                                     reference.header.stamp)
                node._on_reference(reference)
            message = make_sample(rng, k)
            now_s = node.get_clock().now().nanoseconds * 1e-9
            seconds_to_stamp(max(0.0, now_s + _stamp_offset(rng)), message.header.stamp)
            with np.errstate(over='ignore', invalid='ignore'):
                on_sample(message)
        assert sent, 'nothing was ever sent'
        unsafe = [c for c in sent if not all(math.isfinite(v) and abs(v) <= limit for v in c)]
        assert not unsafe, unsafe[:5]
        rejected = node._guard.samples_rejected.total
        assert rejected > 0
        print(f'{node_class.__name__}.{callback}: {count} random samples, {len(sent)} '
              f'commands sent, {rejected} samples rejected '
              f'({node._guard.samples_rejected.summary()}), 0 unsafe')
    finally:
        node.destroy_node()


def test_pose_observer_never_lets_a_bad_sample_into_its_state(ros_context):
    rng = np.random.default_rng(5)
    node = PoseObserverNode(context=ros_context, parameter_overrides=[
        Parameter('publish_newton_raphson', value=False)])
    estimates = []
    node._estimate_pub.publish = estimates.append
    try:
        for k in range(2000):
            message = _stewart_sample(rng, k)
            now_s = node.get_clock().now().nanoseconds * 1e-9
            seconds_to_stamp(max(0.0, now_s + _stamp_offset(rng)), message.header.stamp)
            node._on_sensors(message)
            assert np.all(np.isfinite(node._observer.estimate().posture)), f'sample {k}'
        assert estimates and node._guard.samples_rejected.total > 0
    finally:
        node.destroy_node()
