"""plant_sim with model stewart_platform, in-process, lockstep: sensors, ground truth, commands."""

from __future__ import annotations

import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hydraulic_common.conversions import seconds_to_stamp
from hydraulic_common.core.topics import PLANT_STATUS, STEWART_SENSORS, VALVE_COMMAND
from hydraulic_interfaces.msg import PlantStatus, PlatformPoseEstimate, StewartSensors, ValveCommand
from hydraulic_plant_sim.plant_sim_node import PlantSimNode

TEST_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


class FakeController:
    def __init__(self, context) -> None:
        self.node = rclpy.create_node('fake_stewart_controller', context=context)
        self.sensors: list[StewartSensors] = []
        self.truth: list[PlatformPoseEstimate] = []
        self.statuses: list[PlantStatus] = []
        self.command_pub = self.node.create_publisher(ValveCommand, VALVE_COMMAND, TEST_QOS)
        self.node.create_subscription(StewartSensors, STEWART_SENSORS, self.sensors.append,
                                      TEST_QOS)
        self.node.create_subscription(PlatformPoseEstimate, 'stewart_ground_truth',
                                      self.truth.append, TEST_QOS)
        self.node.create_subscription(PlantStatus, PLANT_STATUS, self.statuses.append,
                                      TEST_QOS)

    def answer(self, sequence: int, current) -> None:
        # Stamped as a controller does: with the stamp of the sample it answers (1 kHz).
        message = ValveCommand(sensor_sequence=sequence, unit=ValveCommand.UNIT_AMPERE,
                               current=list(current))
        seconds_to_stamp(sequence * 1e-3, message.header.stamp)
        self.command_pub.publish(message)


@pytest.fixture
def stewart(ros_context, ros_executor):
    made = []

    def make(**overrides):
        parameters = {'model': 'stewart_platform', 'mode': 'lockstep',
                      'lockstep_timeout_s': 30.0, 'status_rate_hz': 1000.0,
                      'lockstep_wait_for_subscribers': 1, **overrides}
        plant = PlantSimNode(context=ros_context, parameter_overrides=[
            Parameter(name, value=value) for name, value in parameters.items()])
        controller = FakeController(ros_context)
        ros_executor.add_node(plant)
        ros_executor.add_node(controller.node)
        made.append((plant, controller))
        return plant, controller

    yield make
    for plant, controller in made:
        plant.on_shutdown()
        ros_executor.remove_node(plant)
        ros_executor.remove_node(controller.node)
        plant.destroy_node()
        controller.node.destroy_node()


def _run(controller, spin_until, steps, current):
    for sequence in range(steps):
        assert spin_until(lambda: controller.sensors
                          and controller.sensors[-1].sequence >= sequence)
        controller.answer(sequence, current)
    assert spin_until(lambda: controller.sensors[-1].sequence >= steps)


def test_sensors_and_ground_truth_come_with_the_same_stamp_at_rest(stewart, spin_until):
    plant, controller = stewart()
    _run(controller, spin_until, 5, [0.0] * 6)
    last = controller.sensors[-1]
    # The truth topic is matched on its own, possibly after the first sample: wait for the
    # truth of the last sample rather than for a count.
    stamp = (last.header.stamp.sec, last.header.stamp.nanosec)
    assert spin_until(lambda: any((t.header.stamp.sec, t.header.stamp.nanosec) == stamp
                                  for t in controller.truth))
    assert list(last.leg_length) == pytest.approx([0.6079] * 6, abs=1e-9)
    assert min(last.actuator_force) > 200.0                  # holding the platform's weight
    assert max(last.pressure_cap) <= 6.5e6
    truth = {(t.header.stamp.sec, t.header.stamp.nanosec): t for t in controller.truth}
    matched = truth[(last.header.stamp.sec, last.header.stamp.nanosec)]
    assert matched.method == PlatformPoseEstimate.METHOD_GROUND_TRUTH
    assert list(matched.posture) == pytest.approx([0, 0, 0.55, 0, 0, 0], abs=1e-9)
    assert matched.pose.pose.orientation.w == pytest.approx(1.0)


def test_six_positive_currents_lift_the_platform(stewart, spin_until):
    plant, controller = stewart()
    _run(controller, spin_until, 60, [2e-3] * 6)
    assert controller.sensors[-1].leg_length[0] > 0.6079 + 1e-3
    assert list(controller.sensors[-1].valve_current) == pytest.approx([2e-3] * 6)
    assert spin_until(lambda: controller.truth and controller.truth[-1].posture[2] > 0.551)


def test_commands_of_the_wrong_size_are_rejected(stewart, spin_until):
    plant, controller = stewart()
    assert spin_until(lambda: controller.sensors)
    controller.answer(0, [1e-3])                             # one valve, not six
    controller.answer(0, [0.0] * 6)
    assert spin_until(lambda: controller.sensors[-1].sequence >= 1)
    assert spin_until(lambda: controller.statuses
                      and controller.statuses[-1].commands_rejected == 1)
