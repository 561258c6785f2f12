"""crane_controller in-process: one command per sample, the law, runtime retuning, safety."""

from __future__ import annotations

import math

import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64

from hydraulic_common.conversions import seconds_to_stamp
from hydraulic_common.core.topics import CRANE_JOINT_MEASUREMENT, VALVE_COMMAND
from hydraulic_controllers.crane_controller_node import CraneControllerNode
from hydraulic_interfaces.msg import ControllerStatus, CraneJointMeasurement, ValveCommand
from sim_clock import SIM_TIME, SimClock

QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                 reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


class FakePlant:
    def __init__(self, context, spin_until) -> None:
        self.node = rclpy.create_node('fake_crane_plant', context=context)
        self.clock = SimClock(self.node, spin_until)
        self.commands: list[ValveCommand] = []
        self.statuses: list[ControllerStatus] = []
        self.margins: list[float] = []
        self.publisher = self.node.create_publisher(CraneJointMeasurement,
                                                    CRANE_JOINT_MEASUREMENT, QOS)
        self.node.create_subscription(ValveCommand, VALVE_COMMAND, self.commands.append, QOS)
        self.node.create_subscription(ControllerStatus, '/crane_controller/status',
                                      self.statuses.append, QOS)
        self.node.create_subscription(Float64, '/crane_controller/phase_margin',
                                      lambda m: self.margins.append(m.data), LATCHED)

    def sample(self, sequence: int, stroke: float) -> None:
        message = CraneJointMeasurement(sequence=sequence, stroke=stroke)
        seconds_to_stamp(sequence * 1e-3, message.header.stamp)
        self.clock.advance(sequence * 1e-3)
        self.publisher.publish(message)


@pytest.fixture
def loop(ros_context, ros_executor, spin_until):
    made = []

    def make(**overrides):
        controller = CraneControllerNode(context=ros_context, parameter_overrides=[SIM_TIME] + [
            Parameter(name, value=value) for name, value in overrides.items()])
        plant = FakePlant(ros_context, spin_until)
        plant.clock.watched.append(controller)
        ros_executor.add_node(controller)
        ros_executor.add_node(plant.node)
        made.append((controller, plant))
        assert spin_until(lambda: plant.publisher.get_subscription_count() >= 1
                          and len(plant.margins) >= 1)
        return controller, plant

    yield make
    for controller, plant in made:
        ros_executor.remove_node(controller)
        ros_executor.remove_node(plant.node)
        controller.destroy_node()
        plant.node.destroy_node()


def exchange(plant, spin_until, sequence: int, stroke: float) -> ValveCommand:
    plant.sample(sequence, stroke)
    assert spin_until(lambda: plant.commands and plant.commands[-1].sensor_sequence == sequence)
    return plant.commands[-1]


def test_each_sample_gets_one_normalised_command_by_the_law(loop, spin_until):
    _controller, plant = loop()            # hold the start stroke; P 50, W 0.52, alpha 400
    first = exchange(plant, spin_until, 0, 0.300)
    assert first.unit == ValveCommand.UNIT_NORMALIZED and first.current[0] == 0.0
    below = exchange(plant, spin_until, 1, 0.299)
    u_star = 50.0 * 0.001
    assert below.current[0] == pytest.approx(u_star + 0.26 * math.tanh(200.0 * u_star))
    assert len(plant.commands) == 2


def test_retuning_at_runtime_changes_the_gain_and_reports_the_margin(loop, spin_until):
    controller, plant = loop()
    assert plant.margins[-1] == pytest.approx(math.pi / 2 - 50 * 0.033 * 0.093)
    exchange(plant, spin_until, 0, 0.3)
    results = controller.set_parameters([Parameter('tuning', value='phase_margin'),
                                         Parameter('phase_margin_deg', value=60.0),
                                         Parameter('dead_zone_width', value=0.0)])
    assert all(r.successful for r in results)
    assert spin_until(lambda: plant.margins[-1] == pytest.approx(math.radians(60.0)))
    command = exchange(plant, spin_until, 1, 0.299)
    expected_p = math.radians(30.0) / 0.093 / 0.033
    assert command.current[0] == pytest.approx(expected_p * 0.001)


def test_invalid_retuning_is_refused_with_a_reason_and_the_old_tuning_kept(loop, spin_until):
    controller, plant = loop()
    result = controller.set_parameters([Parameter('dead_time_s', value=0.0),
                                        Parameter('tuning', value='phase_margin')])
    assert result[0].successful and not result[1].successful
    assert 'dead_time_s > 0' in result[1].reason
    assert controller.get_parameter('tuning').value == 'manual'
    out_of_range = controller.set_parameters([Parameter('dead_zone_width', value=2.5)])
    assert not out_of_range[0].successful


def test_non_finite_stroke_closes_the_valve(loop, spin_until):
    _controller, plant = loop()
    exchange(plant, spin_until, 0, 0.3)
    command = exchange(plant, spin_until, 1, math.nan)
    assert command.current[0] == 0.0
    assert spin_until(lambda: plant.statuses and plant.statuses[-1].state == 'invalid_sensor')


def test_disabled_controller_commands_nothing(loop, spin_until):
    _controller, plant = loop(enabled=False)
    plant.sample(0, 0.3)
    assert spin_until(lambda: plant.statuses and plant.statuses[-1].state == 'disabled')
    assert plant.commands == []


def test_topic_reference_is_tracked_and_goes_stale(loop, spin_until):
    from hydraulic_interfaces.msg import Reference

    _controller, plant = loop(trajectory='topic', reference_timeout_s=0.005,
                              feedforward_gain_s_per_m=30.0, dead_zone_width=0.0)
    publisher = plant.node.create_publisher(Reference, '/crane_controller/reference', QOS)
    assert spin_until(lambda: publisher.get_subscription_count() >= 1)
    assert exchange(plant, spin_until, 0, 0.3).current[0] == 0.0   # no reference yet
    publisher.publish(Reference(value=[0.302], first_derivative=[0.001]))
    # The reference arrives before sample 1 or 2; by sample 2 it is in use.
    spin_until(lambda: False, timeout_s=0.2)
    exchange(plant, spin_until, 1, 0.3)
    command = exchange(plant, spin_until, 2, 0.3)
    assert command.current[0] == pytest.approx(30 * 0.001 + 50 * 0.002)
    stale = exchange(plant, spin_until, 20, 0.3)                     # 18 ms later
    assert stale.current[0] == 0.0
