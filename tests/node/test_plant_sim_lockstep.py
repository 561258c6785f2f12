"""plant_sim in-process, lockstep: answering, lockstep timeouts, watchdog, bad commands."""

from __future__ import annotations

import math

import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hydraulic_common.conversions import seconds_to_stamp
from hydraulic_interfaces.msg import ActuatorState, PlantStatus, ValveCommand
from hydraulic_plant_sim.plant_sim_node import PlantSimNode

TEST_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


class FakeController:
    """Answers the plant's samples on demand; collects samples and status."""

    def __init__(self, context) -> None:
        self.node = rclpy.create_node('fake_controller', context=context)
        self.states: list[ActuatorState] = []
        self.statuses: list[PlantStatus] = []
        self.command_pub = self.node.create_publisher(ValveCommand, 'valve_command', TEST_QOS)
        self.node.create_subscription(ActuatorState, 'actuator_state', self.states.append,
                                      TEST_QOS)
        self.node.create_subscription(PlantStatus, 'plant_status', self.statuses.append,
                                      TEST_QOS)

    def answer(self, sequence: int, current: list[float],
               unit: int = ValveCommand.UNIT_AMPERE, stamp_s: float | None = None) -> None:
        """Answer sample ``sequence``, stamped as a controller does (that sample's time at
        1 kHz) unless ``stamp_s`` says otherwise."""
        message = ValveCommand(sensor_sequence=sequence, unit=unit, current=current)
        seconds_to_stamp(sequence * 1e-3 if stamp_s is None else stamp_s, message.header.stamp)
        self.command_pub.publish(message)

    def latest(self) -> ActuatorState:
        return self.states[-1]


@pytest.fixture
def lockstep(ros_context, ros_executor):
    def make(**overrides):
        parameters = {'mode': 'lockstep', 'lockstep_timeout_s': 0.05, 'status_rate_hz': 1000.0,
                      **overrides}
        plant = PlantSimNode(context=ros_context, parameter_overrides=[
            Parameter(name, value=value) for name, value in parameters.items()])
        controller = FakeController(ros_context)
        ros_executor.add_node(plant)
        ros_executor.add_node(controller.node)
        made.append((plant, controller))
        return plant, controller

    made = []
    yield make
    for plant, controller in made:
        plant.on_shutdown()
        ros_executor.remove_node(plant)
        ros_executor.remove_node(controller.node)
        plant.destroy_node()
        controller.node.destroy_node()


def test_plant_steps_only_when_the_sample_is_answered(lockstep, spin_until):
    plant, controller = lockstep(lockstep_timeout_s=30.0)
    assert spin_until(lambda: controller.states), 'no first sample'
    for sequence in range(5):
        assert spin_until(lambda: controller.latest().sequence == sequence)
        controller.answer(sequence, [1e-3])
    assert spin_until(lambda: controller.latest().sequence == 5)
    # Unanswered, sample 5 stays the newest (the timeout is 30 s).
    spin_until(lambda: False, timeout_s=0.3)
    assert controller.latest().sequence == 5
    stamp = controller.latest().header.stamp
    assert (stamp.sec, stamp.nanosec) == (0, 5_000_000)  # simulated time 5 ms


def test_unanswered_steps_time_out_then_the_watchdog_zeroes_the_valve(lockstep, spin_until):
    plant, controller = lockstep(command_timeout_s=0.005)
    assert spin_until(lambda: controller.states)
    controller.answer(0, [2e-3])
    # Nobody answers from now on: each step waits lockstep_timeout_s (0.05 s), then goes on.
    assert spin_until(lambda: controller.states and controller.latest().sequence >= 12,
                      timeout_s=20.0)
    by_sequence = {state.sequence: state for state in controller.states}
    # The command answering sample 0 acts from 1 ms (the default delay), held until the
    # watchdog: no command received for 5 ms -> 0 A from t = 5 ms on.
    assert by_sequence[2].valve_current == pytest.approx(2e-3)
    assert not by_sequence[2].command_timed_out
    assert by_sequence[7].valve_current == 0.0 and by_sequence[7].command_timed_out
    assert spin_until(lambda: controller.statuses
                      and controller.statuses[-1].lockstep_timeouts >= 10)
    assert controller.statuses[-1].watchdog_trips == 1


@pytest.mark.parametrize('current, unit', [
    ([math.nan], ValveCommand.UNIT_AMPERE),
    ([math.inf], ValveCommand.UNIT_AMPERE),
    ([1e-3, 1e-3], ValveCommand.UNIT_AMPERE),
    ([], ValveCommand.UNIT_AMPERE),
    ([1e-3], 7),
])
def test_bad_commands_are_rejected_counted_and_never_applied(lockstep, spin_until, current,
                                                              unit):
    plant, controller = lockstep(lockstep_timeout_s=30.0)
    assert spin_until(lambda: controller.states)
    controller.answer(0, current, unit)
    controller.answer(0, [1e-3])  # then a good answer lets the plant step
    assert spin_until(lambda: controller.latest().sequence >= 1)
    controller.answer(1, [1e-3])
    assert spin_until(lambda: controller.latest().sequence >= 2)
    assert controller.latest().valve_current == pytest.approx(1e-3)
    assert spin_until(lambda: controller.statuses
                      and controller.statuses[-1].commands_accepted == 2)
    assert controller.statuses[-1].commands_rejected == 1


def test_currents_beyond_rating_are_clamped(lockstep, spin_until):
    plant, controller = lockstep(lockstep_timeout_s=30.0, lockstep_command_delay_s=0.0)
    assert spin_until(lambda: controller.states)
    controller.answer(0, [5.0])
    assert spin_until(lambda: controller.latest().sequence >= 1)
    assert controller.latest().valve_current == pytest.approx(0.02)  # rated 20 mA
    controller.answer(1, [-1.0], ValveCommand.UNIT_NORMALIZED)
    assert spin_until(lambda: controller.latest().sequence >= 2)
    assert controller.latest().valve_current == pytest.approx(-0.02)
