"""A controller's ``/diagnostics`` (ControllerNode, through force_controller) and its sensor
subscription's QoS: best effort in realtime (hydraulic_common.qos), and the standard override
that makes it reliable, in-process."""

from __future__ import annotations

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hydraulic_common.core.topics import ACTUATOR_STATE, VALVE_COMMAND, recorded
from hydraulic_common.qos import CONTROL_SUBSCRIBER_QOS
from hydraulic_controllers.force_controller_node import ForceControllerNode
from hydraulic_interfaces.msg import ActuatorState, ValveCommand

QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                 reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
BEST_EFFORT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE)


def _diagnostics(node) -> list[DiagnosticArray]:
    arrays: list[DiagnosticArray] = []
    node.create_subscription(DiagnosticArray, '/diagnostics', arrays.append, QOS)
    return arrays


def _statuses(arrays, node_name: str) -> dict[str, DiagnosticStatus]:
    """The latest array of ``node_name``, by status name."""
    ours = [array for array in arrays if array.status
            and array.status[0].name.startswith(f'{node_name}: ')]
    return {status.name: status for status in ours[-1].status} if ours else {}



def _controller(ros_context, **overrides) -> ForceControllerNode:
    return ForceControllerNode(context=ros_context, parameter_overrides=[
        Parameter(name, value=value) for name, value in overrides.items()])


def _sample(controller, sequence: int) -> ActuatorState:
    sample = ActuatorState(sequence=sequence, force=400.0)
    sample.header.stamp = controller.get_clock().now().to_msg()
    return sample


def test_controller_diagnostics_follow_the_sensor(ros_context, node_graph, spin_until):
    # No settle after the fake plant's match: one sample at a time, each to be answered.
    controller = _controller(ros_context, diagnostics_period_s=0.05, sensor_timeout_s=0.5,
                             reader_settle_s=0.0)
    plant = rclpy.create_node('fake_plant', context=ros_context)
    publisher = plant.create_publisher(ActuatorState, ACTUATOR_STATE, QOS)
    commands: list[ValveCommand] = []
    # A realtime controller's commands are best effort (hydraulic_common.qos).
    plant.create_subscription(ValveCommand, VALVE_COMMAND, commands.append, BEST_EFFORT)
    arrays = _diagnostics(plant)
    node_graph([controller, plant])
    assert spin_until(lambda: _statuses(arrays, 'force_controller'))
    statuses = _statuses(arrays, 'force_controller')
    assert sorted(statuses) == ['force_controller: control cycle',
                                'force_controller: non-critical publications',
                                'force_controller: reference', 'force_controller: sensor']
    # ~/status and /diagnostics go through writers that drop rather than block: none dropped.
    noncritical = statuses['force_controller: non-critical publications']
    assert noncritical.level == DiagnosticStatus.OK, noncritical.message
    assert {v.key for v in noncritical.values} >= {'dropped /force_controller/status',
                                                   'dropped /diagnostics'}
    assert {s.hardware_id for s in statuses.values()} == {'/force_controller'}
    assert statuses['force_controller: sensor'].level == DiagnosticStatus.WARN   # waiting
    assert spin_until(lambda: publisher.get_subscription_count() >= 1)
    for sequence in range(5):
        publisher.publish(_sample(controller, sequence))
        assert spin_until(lambda: len(commands) > sequence)

    def running() -> bool:
        sensor = _statuses(arrays, 'force_controller')['force_controller: sensor']
        return sensor.level == DiagnosticStatus.OK

    assert spin_until(running)
    cycle = _statuses(arrays, 'force_controller')['force_controller: control cycle']
    values = {kv.key: kv.value for kv in cycle.values}
    assert values['cycles'] == '5' and values['latest state'] == 'running'
    # A sample from the future is counted per kind and warns.
    future = _sample(controller, 5)
    future.header.stamp.sec += 10
    publisher.publish(future)

    def rejected() -> bool:
        sensor = _statuses(arrays, 'force_controller')['force_controller: sensor']
        return {kv.key: kv.value for kv in sensor.values}.get('samples rejected future') == '1'

    assert spin_until(rejected)
    assert _statuses(arrays, 'force_controller')['force_controller: sensor'].level \
        == DiagnosticStatus.WARN


def test_controller_without_diagnostics_advertises_none(ros_context, node_graph):
    controller = _controller(ros_context, publish_diagnostics=False)
    node_graph([controller])
    topics = {name for name, _ in controller.get_publisher_names_and_types_by_node(
        'force_controller', '/')}
    assert '/diagnostics' not in topics and recorded(VALVE_COMMAND) in topics


def _best_effort_graph(ros_context, node_graph, **overrides):
    controller = _controller(ros_context, diagnostics_period_s=0.05, **overrides)
    driver = rclpy.create_node('best_effort_driver', context=ros_context)
    publisher = driver.create_publisher(ActuatorState, ACTUATOR_STATE, BEST_EFFORT)
    commands: list[ValveCommand] = []
    driver.create_subscription(ValveCommand, VALVE_COMMAND, commands.append, BEST_EFFORT)
    arrays = _diagnostics(driver)
    node_graph([controller, driver])
    return controller, publisher, commands, arrays


OVERRIDE = 'qos_overrides./actuator_state.subscription.reliability'


def test_in_realtime_a_best_effort_sensor_is_answered_without_an_override(
        ros_context, node_graph, spin_until):
    controller, publisher, commands, _arrays = _best_effort_graph(ros_context, node_graph)
    assert controller.get_parameter(OVERRIDE).value == 'best_effort'
    assert spin_until(lambda: publisher.get_subscription_count() >= 1)
    sequence = 0

    def answered() -> bool:
        nonlocal sequence
        # Best effort may drop a sample on the way; publish until one is answered.
        publisher.publish(_sample(controller, sequence))
        sequence += 1
        spin_until(lambda: bool(commands), timeout_s=0.05)
        return bool(commands)

    assert spin_until(answered)
    assert commands[-1].sensor_sequence < sequence
    # The lockstep profile, shared by every node of the process, is left reliable.
    assert CONTROL_SUBSCRIBER_QOS.reliability == ReliabilityPolicy.RELIABLE


def test_overridden_to_reliable_a_best_effort_sensor_does_not_match_and_says_so(
        ros_context, node_graph, spin_until):
    controller, publisher, commands, arrays = _best_effort_graph(
        ros_context, node_graph, **{OVERRIDE: 'reliable'})
    assert controller.get_parameter(OVERRIDE).value == 'reliable'
    # The override went into the controller's own copy, not a shared profile.
    assert CONTROL_SUBSCRIBER_QOS.reliability == ReliabilityPolicy.RELIABLE
    # The reliable subscription and the best-effort publisher see each other, but do not
    # match: the controller counts the incompatible publisher and its diagnostics name it.
    assert spin_until(lambda: controller.incompatible_qos_publishers >= 1)
    assert publisher.get_subscription_count() == 0

    def named() -> bool:
        sensor = _statuses(arrays, 'force_controller').get('force_controller: sensor')
        return sensor is not None and 'incompatible QoS' in sensor.message

    assert spin_until(named)
    for sequence in range(5):
        publisher.publish(_sample(controller, sequence))
    spin_until(lambda: False, timeout_s=0.3)
    assert commands == []
