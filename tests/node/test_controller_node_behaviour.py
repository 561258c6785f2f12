"""force_controller in-process: one ValveCommand per ActuatorState, the P law, the reference.

A test node plays the plant: it publishes ``actuator_state`` and ``~/reference`` and listens
to ``valve_command`` and ``/force_controller/status``, all in one Context with the controller.
"""

from __future__ import annotations

import math

import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hydraulic_common.core.topics import ACTUATOR_STATE, VALVE_COMMAND
from hydraulic_controllers.force_controller_node import ForceControllerNode
from sim_clock import SIM_TIME, SimClock
from hydraulic_interfaces.msg import ActuatorState, ControllerStatus, Reference, ValveCommand

KP_A_PER_N = 1e-5
LIMIT_A = 0.02
REFERENCE_N = 500.0

# Reliable and volatile like the project's streams, with room for every message of a test.
TEST_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


class RecordingController(ForceControllerNode):
    """The controller, noting each ~/reference message after handling it (a test seam)."""

    def __init__(self, **kwargs) -> None:
        self.references_handled = 0
        super().__init__(**kwargs)

    def _on_reference(self, message: Reference) -> None:
        super()._on_reference(message)
        self.references_handled += 1


class FakePlant:
    """Publishes samples and references, collects the controller's answers."""

    def __init__(self, context, spin_until) -> None:
        self.node = rclpy.create_node('fake_plant', context=context)
        self.spin_until = spin_until
        self.commands: list[ValveCommand] = []
        self.statuses: list[ControllerStatus] = []
        self.state_pub = self.node.create_publisher(ActuatorState, ACTUATOR_STATE, TEST_QOS)
        self.reference_pub = self.node.create_publisher(Reference, '/force_controller/reference',
                                                        TEST_QOS)
        self.command_sub = self.node.create_subscription(ValveCommand, VALVE_COMMAND,
                                                         self.commands.append, TEST_QOS)
        self.status_sub = self.node.create_subscription(
            ControllerStatus, '/force_controller/status', self.statuses.append, TEST_QOS)
        self.clock = SimClock(self.node, spin_until)

    def wait_for_controller(self) -> None:
        assert self.spin_until(lambda: self.state_pub.get_subscription_count() >= 1
                               and self.reference_pub.get_subscription_count() >= 1
                               and self.command_sub.get_publisher_count() >= 1
                               and self.status_sub.get_publisher_count() >= 1), \
            'controller and fake plant never matched'

    def send_samples(self, forces: list[float], first_sequence: int = 0) -> list[ValveCommand]:
        """Publish one sample per force (stamps 1 ms apart), each once the previous one is
        answered, as a lockstep plant does; return the commands that arrived meanwhile."""
        first = len(self.commands)
        for offset, force in enumerate(forces):
            sequence = first_sequence + offset
            message = ActuatorState(sequence=sequence, force=force)
            message.header.stamp.sec, message.header.stamp.nanosec = divmod(
                sequence * 1_000_000, 1_000_000_000)
            expected = len(self.commands) + 1
            self.clock.advance(sequence * 1e-3)
            self.state_pub.publish(message)
            assert self.spin_until(lambda: len(self.commands) >= expected), (
                f'sample {sequence} was not answered')
        return self.commands[first:]

    def send_reference(self, controller: RecordingController, values: list[float]) -> None:
        handled = controller.references_handled + 1
        self.reference_pub.publish(Reference(value=values))
        assert self.spin_until(lambda: controller.references_handled >= handled), \
            'reference never reached the controller'


@pytest.fixture
def loop(ros_context, ros_executor, spin_until):
    controller = RecordingController(context=ros_context, parameter_overrides=[
        SIM_TIME,
        Parameter('proportional_gain_a_per_n', value=KP_A_PER_N),
        Parameter('current_limit_a', value=LIMIT_A),
        Parameter('reference_force_n', value=REFERENCE_N)])
    plant = FakePlant(ros_context, spin_until)
    plant.clock.watched.append(controller)
    ros_executor.add_node(controller)
    ros_executor.add_node(plant.node)
    plant.wait_for_controller()
    yield controller, plant
    for node in (plant.node, controller):
        ros_executor.remove_node(node)
        node.destroy_node()


def _p_law(reference_n: float, force_n: float) -> float:
    return min(LIMIT_A, max(-LIMIT_A, KP_A_PER_N * (reference_n - force_n)))


# --- one answer per sample ------------------------------------------------------------------

def test_each_sample_is_answered_by_exactly_one_command_carrying_its_sequence(
        loop, spin_until) -> None:
    controller, plant = loop
    forces = [400.0, 450.0, 500.0, 550.0, 600.0, 1000.0, -2000.0]
    commands = plant.send_samples(forces, first_sequence=41)
    assert [command.sensor_sequence for command in commands] == list(range(41, 48))
    # No second answer turns up later.
    spin_until(lambda: len(plant.commands) > len(forces), timeout_s=0.3)
    assert len(plant.commands) == len(forces)


def test_command_current_is_kp_times_error_clamped_in_amperes(loop) -> None:
    _, plant = loop
    forces = [400.0, 500.0, 650.0, -2000.0, 5000.0]  # the last two saturate
    commands = plant.send_samples(forces)
    for command, force in zip(commands, forces):
        assert command.unit == ValveCommand.UNIT_AMPERE
        assert list(command.current) == [pytest.approx(_p_law(REFERENCE_N, force), rel=1e-12,
                                                       abs=1e-18)]
    assert [command.current[0] for command in commands[-2:]] == [LIMIT_A, -LIMIT_A]


def test_command_carries_the_stamp_of_the_sample_it_answers(loop) -> None:
    _, plant = loop
    [command] = plant.send_samples([500.0], first_sequence=1234)
    assert (command.header.stamp.sec, command.header.stamp.nanosec) == (1, 234_000_000)


def test_status_reports_reference_measurement_error_and_command(loop, spin_until) -> None:
    _, plant = loop
    [command] = plant.send_samples([420.0], first_sequence=7)
    assert spin_until(lambda: any(s.sensor_sequence == 7 for s in plant.statuses))
    status = next(s for s in plant.statuses if s.sensor_sequence == 7)
    assert status.state == 'running' and status.strategy == 'force_feedback'
    assert (status.reference[0], status.measured[0], status.error[0]) == (500.0, 420.0, 80.0)
    assert status.command[0] == command.current[0]


@pytest.mark.parametrize('force', [math.nan, math.inf, -math.inf])
def test_non_finite_force_yields_zero_amperes(loop, spin_until, force: float) -> None:
    _, plant = loop
    bad, good = plant.send_samples([force, 400.0], first_sequence=3)
    assert (bad.sensor_sequence, list(bad.current)) == (3, [0.0])
    # The next finite sample is controlled again.
    assert good.current[0] == pytest.approx(_p_law(REFERENCE_N, 400.0), rel=1e-12)
    assert spin_until(lambda: any(s.sensor_sequence == 3 for s in plant.statuses))
    assert next(s for s in plant.statuses if s.sensor_sequence == 3).state == 'invalid_sensor'


# --- the reference --------------------------------------------------------------------------

def test_reference_message_overrides_the_reference_parameter(loop) -> None:
    controller, plant = loop
    plant.send_reference(controller, [200.0])
    [command] = plant.send_samples([150.0])
    assert command.current[0] == pytest.approx(KP_A_PER_N * (200.0 - 150.0), rel=1e-12)
    assert controller.get_parameter('reference_force_n').value == REFERENCE_N


@pytest.mark.parametrize('values', [[200.0, 300.0], [math.nan], [math.inf], []],
                         ids=['two-values', 'nan', 'inf', 'empty'])
def test_malformed_reference_is_ignored(loop, values: list[float]) -> None:
    controller, plant = loop
    plant.send_reference(controller, [300.0])
    plant.send_reference(controller, values)
    [command] = plant.send_samples([250.0])
    assert command.current[0] == pytest.approx(KP_A_PER_N * (300.0 - 250.0), rel=1e-12)


def test_setting_the_reference_parameter_after_a_message_takes_it_back(loop, spin_until) -> None:
    controller, plant = loop
    plant.send_reference(controller, [200.0])
    client = AsyncParameterClient(plant.node, 'force_controller')
    assert client.wait_for_services(timeout_sec=10.0)
    future = client.set_parameters([Parameter('reference_force_n', value=350.0)])
    assert spin_until(future.done)
    assert future.result().results[0].successful
    [command] = plant.send_samples([300.0])
    assert command.current[0] == pytest.approx(KP_A_PER_N * (350.0 - 300.0), rel=1e-12)


def test_re_setting_the_reference_parameter_to_its_value_takes_it_back(loop, spin_until) -> None:
    controller, plant = loop
    plant.send_reference(controller, [200.0])
    client = AsyncParameterClient(plant.node, 'force_controller')
    assert client.wait_for_services(timeout_sec=10.0)
    future = client.set_parameters([Parameter('reference_force_n', value=REFERENCE_N)])
    assert spin_until(future.done)
    assert future.result().results[0].successful
    [command] = plant.send_samples([300.0])
    assert command.current[0] == pytest.approx(KP_A_PER_N * (REFERENCE_N - 300.0), rel=1e-12)


def test_shutdown_sends_a_final_zero_command_answering_the_last_sample(loop, spin_until) -> None:
    controller, plant = loop
    plant.send_samples([100.0, 200.0], first_sequence=10)
    controller.on_shutdown()
    assert spin_until(lambda: len(plant.commands) == 3)
    final = plant.commands[-1]
    assert (final.sensor_sequence, list(final.current)) == (11, [0.0])
