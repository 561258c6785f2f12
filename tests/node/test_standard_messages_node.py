"""Standard messages beside ours from plant_sim, in-process and lockstep: ``joint_states`` and
``wrench`` (each sample against the model's own topic), ``/diagnostics``, and the switches that
turn them off."""

from __future__ import annotations

import math

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from hydraulic_common.conversions import seconds_to_stamp, stamp_to_nanoseconds
from hydraulic_common.core.topics import (ACTUATOR_STATE, CRANE_JOINT_MEASUREMENT,
                                          FORCE_SENSOR_STATE, STEWART_SENSORS, VALVE_COMMAND)
from hydraulic_interfaces.msg import (ActuatorState, CraneJointMeasurement, ForceSensorState,
                                      StewartSensors, ValveCommand)
from hydraulic_plant_sim.plant_sim_node import PlantSimNode

QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                 reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
STEPS = 30


class Listener:
    """A node that answers plant_sim's samples with a constant current and keeps what it gets."""

    def __init__(self, context, topics: dict[str, type], valves: int, current: float) -> None:
        self.node = rclpy.create_node('listener', context=context)
        self.received: dict[str, list] = {topic: [] for topic in topics}
        for topic, message_type in topics.items():
            self.node.create_subscription(message_type, topic, self.received[topic].append, QOS)
        self._command = self.node.create_publisher(ValveCommand, VALVE_COMMAND, QOS)
        self._valves, self._current = valves, current

    def answer(self, sequence: int) -> None:
        message = ValveCommand(sensor_sequence=sequence, unit=ValveCommand.UNIT_AMPERE,
                               current=[self._current] * self._valves)
        seconds_to_stamp(sequence * 1e-3, message.header.stamp)
        self._command.publish(message)


def _plant(ros_context, **overrides) -> PlantSimNode:
    parameters = {'mode': 'lockstep', 'lockstep_timeout_s': 30.0, **overrides}
    return PlantSimNode(context=ros_context, parameter_overrides=[
        Parameter(name, value=value) for name, value in parameters.items()])


def _run(plant, listener, state_topic, spin_until, steps: int = STEPS) -> dict:
    """Answer ``steps`` samples; the messages of every topic by stamp [ns]."""
    states = listener.received[state_topic]
    for sequence in range(steps):
        assert spin_until(lambda: states and states[-1].sequence == sequence), sequence
        listener.answer(sequence)
    expected = steps + 1
    assert spin_until(lambda: all(len(got) >= expected for got in listener.received.values())), \
        {topic: len(got) for topic, got in listener.received.items()}
    return {topic: {stamp_to_nanoseconds(m.header.stamp): m for m in got}
            for topic, got in listener.received.items()}


@pytest.mark.parametrize('model, state_type, state_topic, frame, force_of', [
    ('force_actuator', ActuatorState, ACTUATOR_STATE, 'rod', lambda m: m.force),
    ('pwm_force_sensor', ForceSensorState, FORCE_SENSOR_STATE, 'force_sensor',
     lambda m: m.force),
])
def test_wrench_carries_each_samples_force_reading(ros_context, node_graph, spin_until, model,
                                                   state_type, state_topic, frame, force_of):
    plant = _plant(ros_context, model=model)
    listener = Listener(ros_context, {state_topic: state_type, 'wrench': WrenchStamped}, 1,
                        2e-3 if model == 'force_actuator' else 5e-3)
    node_graph([plant, listener.node])
    by_stamp = _run(plant, listener, state_topic, spin_until)
    states, wrenches = by_stamp[state_topic], by_stamp['wrench']
    assert sorted(wrenches) == sorted(states)      # one wrench per sample, same stamp
    assert any(force_of(state) != 0.0 for state in states.values())
    for stamp, state in states.items():
        wrench = wrenches[stamp]
        assert wrench.header.frame_id == frame
        assert wrench.wrench.force.x == force_of(state)
        assert (wrench.wrench.force.y, wrench.wrench.force.z) == (0.0, 0.0)
        assert (wrench.wrench.torque.x, wrench.wrench.torque.y, wrench.wrench.torque.z) \
            == (0.0, 0.0, 0.0)


def test_crane_joint_states_are_the_simulated_joint(ros_context, node_graph, spin_until):
    plant = _plant(ros_context, model='crane_joint')
    listener = Listener(ros_context, {CRANE_JOINT_MEASUREMENT: CraneJointMeasurement,
                                      'crane_joint_truth': ActuatorState,
                                      'joint_states': JointState}, 1, 1.0)
    node_graph([plant, listener.node])
    # Beyond the transport delay, so that the boom moves.
    by_stamp = _run(plant, listener, CRANE_JOINT_MEASUREMENT, spin_until, steps=200)
    truth, joints = by_stamp['crane_joint_truth'], by_stamp['joint_states']
    assert sorted(joints) == sorted(by_stamp[CRANE_JOINT_MEASUREMENT])
    assert any(t.velocity != 0.0 for t in truth.values())
    for stamp, joint in joints.items():
        assert list(joint.name) == ['crane_cylinder']
        assert list(joint.position) == [truth[stamp].position]
        assert list(joint.velocity) == [truth[stamp].velocity]
        assert list(joint.effort) == [truth[stamp].force]


def test_stewart_joint_states_are_the_six_legs(ros_context, node_graph, spin_until):
    plant = _plant(ros_context, model='stewart_platform', stewart_force_noise_n=10.0,
                   stewart_leg_length_noise_m=1e-4)
    listener = Listener(ros_context, {STEWART_SENSORS: StewartSensors,
                                      'joint_states': JointState}, 6, 5e-3)
    node_graph([plant, listener.node])
    by_stamp = _run(plant, listener, STEWART_SENSORS, spin_until)
    sensors, joints = by_stamp[STEWART_SENSORS], by_stamp['joint_states']
    assert sorted(joints) == sorted(sensors)
    velocities = set()
    for stamp, joint in joints.items():
        assert list(joint.name) == [f'leg_{leg}' for leg in range(1, 7)]
        assert list(joint.position) == list(sensors[stamp].leg_length)
        assert list(joint.effort) == list(sensors[stamp].actuator_force)
        assert len(joint.velocity) == 6 and all(math.isfinite(v) for v in joint.velocity)
        velocities.add(tuple(joint.velocity))
    assert len(velocities) > 1                 # the legs move: velocity is refilled each sample


def _diagnostics(node) -> list[DiagnosticArray]:
    arrays: list[DiagnosticArray] = []
    node.create_subscription(DiagnosticArray, '/diagnostics', arrays.append, QOS)
    return arrays


def _statuses(arrays, node_name: str) -> dict[str, DiagnosticStatus]:
    """The latest array of ``node_name``, by status name."""
    ours = [array for array in arrays if array.status
            and array.status[0].name.startswith(f'{node_name}: ')]
    return {status.name: status for status in ours[-1].status} if ours else {}


def test_switched_off_topics_are_not_advertised(ros_context, node_graph, spin_until):
    for model in ('crane_joint', 'force_actuator'):
        plant = _plant(ros_context, model=model, publish_joint_states=False,
                       publish_wrench=False, publish_diagnostics=False)
        node_graph([plant])
        topics = {name for name, _types in plant.get_publisher_names_and_types_by_node(
            'plant_sim', '/')}
        assert '/joint_states' not in topics and '/wrench' not in topics
        assert '/diagnostics' not in topics
        assert plant._diagnostics_publisher is None
    on = _plant(ros_context, model='crane_joint')
    node_graph([on])
    assert spin_until(lambda: {'/joint_states', '/diagnostics'} <= {
        name for name, _ in on.get_publisher_names_and_types_by_node('plant_sim', '/')})


def test_plant_diagnostics_name_levels_and_rejected_commands(ros_context, node_graph, spin_until):
    plant = _plant(ros_context, diagnostics_period_s=0.05)
    listener = Listener(ros_context, {ACTUATOR_STATE: ActuatorState}, 1, 1e-3)
    arrays = _diagnostics(listener.node)
    node_graph([plant, listener.node])
    assert spin_until(lambda: _statuses(arrays, 'plant_sim'))
    statuses = _statuses(arrays, 'plant_sim')
    assert sorted(statuses) == ['plant_sim: command watchdog',
                                'plant_sim: non-critical publications',
                                'plant_sim: physical limits', 'plant_sim: schedule',
                                'plant_sim: valve commands']
    assert {s.hardware_id for s in statuses.values()} == {'simulated_force_actuator'}
    watchdog = statuses['plant_sim: command watchdog']
    assert watchdog.level == DiagnosticStatus.WARN          # no command yet
    # A command stamped 1 s ahead of simulated time is refused as from the future.
    future = ValveCommand(sensor_sequence=0, unit=ValveCommand.UNIT_AMPERE, current=[1e-3])
    seconds_to_stamp(1.0, future.header.stamp)
    listener._command.publish(future)
    _run(plant, listener, ACTUATOR_STATE, spin_until, steps=5)

    def warned() -> bool:
        commands = _statuses(arrays, 'plant_sim').get('plant_sim: valve commands')
        return commands is not None and commands.level == DiagnosticStatus.WARN

    assert spin_until(warned)
    values = {kv.key: kv.value for kv in _statuses(arrays, 'plant_sim')[
        'plant_sim: valve commands'].values}
    assert values['rejected future'] == '1' and values['rejected'] == '1'
    schedule = {kv.key: kv.value for kv in _statuses(arrays, 'plant_sim')[
        'plant_sim: schedule'].values}
    assert schedule['mode'] == 'lockstep'
    # The array is stamped on the node clock (system time here, not simulated time).
    assert arrays[-1].header.stamp.sec > 1_000_000
