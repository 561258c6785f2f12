"""A realtime controller answers no sample until its outputs' readers are matched
(hydraulic_common.core.reader_wait, ControllerNode): the recorder of a best-effort stream then
has its very first command. Lockstep never waits."""

from __future__ import annotations

import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hydraulic_common.core.topics import ACTUATOR_STATE, VALVE_COMMAND
from hydraulic_controllers.force_controller_node import ForceControllerNode
from hydraulic_interfaces.msg import ActuatorState, ControllerStatus, ValveCommand

BEST_EFFORT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                         reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE)
RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def _controller(ros_context, **overrides) -> ForceControllerNode:
    # A loaded machine may take longer than the default 0.1 s to hand a sample over.
    overrides = {'sensor_timeout_s': 30.0, 'sensor_wall_timeout_s': 30.0, **overrides}
    return ForceControllerNode(context=ros_context, parameter_overrides=[
        Parameter(name, value=value) for name, value in overrides.items()])


class _Rig:
    """A fake plant (samples out, commands in) beside the controller."""

    def __init__(self, ros_context, node_graph, spin_until, controller) -> None:
        self.controller, self.spin_until = controller, spin_until
        self.node = rclpy.create_node('fake_plant', context=ros_context)
        self.samples = self.node.create_publisher(ActuatorState, ACTUATOR_STATE, BEST_EFFORT)
        self.commands: list[ValveCommand] = []
        self.node.create_subscription(ValveCommand, VALVE_COMMAND, self.commands.append,
                                      BEST_EFFORT)
        self.sequence = 0
        node_graph([controller, self.node])
        assert spin_until(lambda: self.samples.get_subscription_count() >= 1)

    def offer(self, count: int) -> None:
        """``count`` samples, each spun until the controller has taken it."""
        for _ in range(count):
            self.sequence += 1
            sample = ActuatorState(sequence=self.sequence, force=400.0)
            sample.header.stamp = self.controller.get_clock().now().to_msg()
            before = self.controller._reader_wait.held + self.controller._cycles
            self.samples.publish(sample)
            assert self.spin_until(
                lambda: self.controller._reader_wait.held + self.controller._cycles > before), (
                self.sequence, before, self.controller._guard.samples_rejected.by_kind)


def test_the_first_command_waits_for_the_minimum_and_the_recorder_gets_it(
        ros_context, node_graph, spin_until):
    controller = _controller(ros_context, command_readers_min=2, reader_wait_timeout_s=60.0)
    rig = _Rig(ros_context, node_graph, spin_until, controller)
    rig.offer(5)
    assert rig.commands == [] and controller._reader_wait.held == 5    # 1 of 2 readers
    recorder = rclpy.create_node('recorder', context=ros_context)
    recorded: list[ValveCommand] = []
    statuses: list[ControllerStatus] = []
    recorder.create_subscription(ValveCommand, VALVE_COMMAND, recorded.append, BEST_EFFORT)
    recorder.create_subscription(ControllerStatus, '/force_controller/status', statuses.append,
                                 BEST_EFFORT)
    node_graph([recorder])
    wait = controller._reader_wait
    while not wait.is_open:      # matched, then held for reader_settle_s (wall time) more
        rig.offer(1)
    rig.offer(2)
    sent = controller._output.sent
    assert spin_until(lambda: len(recorded) >= sent and len(rig.commands) >= sent)
    first_answered = recorded[0].sensor_sequence
    assert first_answered > 5, 'a held sample was answered'
    # The recorder has every command from the first on, the plant the same ones.
    assert [c.sensor_sequence for c in recorded] == list(range(first_answered, rig.sequence + 1))
    assert [c.sensor_sequence for c in rig.commands] == [c.sensor_sequence for c in recorded]
    # Before the first answer the guard may publish its idle status (no sample admitted:
    # sequence 0, a zero command); the first status of a cycle is the first answered sample's.
    assert spin_until(lambda: any(s.sensor_sequence for s in statuses))
    idle = [s for s in statuses if s.sensor_sequence == 0]
    assert all(s.state != 'running' and list(s.command) == [0.0] for s in idle)
    assert [s.sensor_sequence for s in statuses if s.sensor_sequence][0] == first_answered
    assert wait.missing_at_timeout == () and wait.matched_s is not None
    # Held for the settle: from the match the controller saw, not from its next sample.
    assert controller.get_parameter('reader_settle_s').value == 0.1
    assert wait.first_sample_s + wait.waited_s - wait.matched_s >= 0.1


def test_a_listed_reader_is_waited_for_but_an_incompatible_one_is_not(
        ros_context, node_graph, spin_until):
    controller = _controller(ros_context, reader_wait_timeout_s=60.0)
    viewer = rclpy.create_node('viewer', context=ros_context)
    # Reliable cannot match a best-effort writer: it would never be matched, so not counted.
    viewer.create_subscription(ValveCommand, VALVE_COMMAND, lambda _: None, RELIABLE)
    node_graph([viewer])
    rig = _Rig(ros_context, node_graph, spin_until, controller)
    wait = controller._reader_wait
    while not wait.is_open:      # the settle after the plant's match (60 s if the viewer held)
        rig.offer(1)
    assert wait.missing_at_timeout == () and wait.waited_s < 60.0
    answered = rig.sequence
    rig.offer(2)
    assert spin_until(lambda: [c.sensor_sequence for c in rig.commands]
                      == list(range(answered, answered + 3)))


def test_the_timeout_starts_the_controller_without_the_missing_reader(
        ros_context, node_graph, spin_until):
    controller = _controller(ros_context, command_readers_min=3, reader_wait_timeout_s=0.05)
    rig = _Rig(ros_context, node_graph, spin_until, controller)
    rig.offer(1)
    assert controller._reader_wait.held == 1 and rig.commands == []
    wait = controller._reader_wait
    while not wait.is_open:       # the timeout is wall time: offer until it has run out
        rig.offer(1)
    assert wait.missing_at_timeout == ('/valve_command: 1 of 3 readers matched',)
    assert wait.waited_s >= 0.05
    assert spin_until(lambda: rig.commands)
    assert rig.commands[0].sensor_sequence == rig.sequence


def test_lockstep_never_waits(ros_context, node_graph, spin_until):
    controller = _controller(ros_context, use_sim_time=True, command_readers_min=5)
    assert controller._reader_wait.is_open
