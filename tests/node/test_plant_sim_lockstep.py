"""plant_sim in-process, lockstep: answering, lockstep timeouts, watchdog, bad commands."""

from __future__ import annotations

import math

import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hydraulic_common.conversions import seconds_to_stamp
from hydraulic_common.core.topics import ACTUATOR_STATE, PLANT_STATUS, VALVE_COMMAND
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
        self.command_pub = self.node.create_publisher(ValveCommand, VALVE_COMMAND, TEST_QOS)
        self.node.create_subscription(ActuatorState, ACTUATOR_STATE, self.states.append,
                                      TEST_QOS)
        self.node.create_subscription(PlantStatus, PLANT_STATUS, self.statuses.append,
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


@pytest.mark.parametrize('stamp_s, kind', [(0.0 + 0.0051, 'future'), (1e9, 'future')])
def test_commands_stamped_in_the_future_are_rejected_and_counted_by_kind(
        lockstep, spin_until, stamp_s, kind):
    plant, controller = lockstep(lockstep_timeout_s=30.0)
    assert spin_until(lambda: controller.states)
    controller.answer(0, [1e-3], stamp_s=stamp_s)      # sample 0 is at t = 0
    controller.answer(0, [2e-3])
    assert spin_until(lambda: controller.latest().sequence >= 1)
    controller.answer(1, [2e-3])
    assert spin_until(lambda: controller.latest().sequence >= 2)
    assert controller.latest().valve_current == pytest.approx(2e-3)
    assert spin_until(lambda: controller.statuses and controller.statuses[-1].step >= 2)
    status = controller.statuses[-1]
    assert (status.commands_rejected, getattr(status, f'commands_rejected_{kind}')) == (1, 1)


def test_commands_older_than_the_watchdog_timeout_are_rejected_but_zero_is_always_taken(
        lockstep, spin_until):
    plant, controller = lockstep(lockstep_timeout_s=30.0, command_timeout_s=0.005)
    assert spin_until(lambda: controller.states)
    for sequence in range(10):
        assert spin_until(lambda: controller.latest().sequence == sequence)
        controller.answer(sequence, [1e-3])
    assert spin_until(lambda: controller.latest().sequence == 10)
    controller.answer(10, [3e-3], stamp_s=0.0049)       # 5.1 ms old at t = 10 ms: stale
    controller.answer(10, [0.0], stamp_s=1.8e9)         # all zero, wall-clock stamp: taken
    assert spin_until(lambda: controller.latest().sequence >= 11)
    controller.answer(11, [5e-3])
    assert spin_until(lambda: controller.latest().sequence >= 12)
    # Interval [11 ms, 12 ms) carried the answers to sample 10 (acting from 11 ms): the zero.
    assert controller.latest().valve_current == 0.0
    assert spin_until(lambda: controller.statuses and controller.statuses[-1].step >= 12)
    status = controller.statuses[-1]
    assert status.commands_rejected_stale == 1 and status.commands_accepted == 12


WATCHDOG_TRIALS = 40


def test_watchdog_zeroes_the_valve_within_timeout_plus_one_sample_over_many_stops(
        lockstep, spin_until):
    # The real node in lockstep: the fake controller answers a random number of samples, then
    # stops; the plant steps on after lockstep_timeout_s each. The first sample that shows the
    # watchdog active must come at most command_timeout_s + 1 ms after the last valid command
    # was received (core tier: 1000 trials of the same path).
    timeout_s = 0.0047
    plant, controller = lockstep(lockstep_timeout_s=0.002, command_timeout_s=timeout_s)
    rng = np.random.default_rng(3)
    assert spin_until(lambda: controller.states)
    latencies = []
    answered = -1
    for _trial in range(WATCHDOG_TRIALS):
        for _ in range(int(rng.integers(1, 8))):
            # Answer the next new sample (the plant may have stepped on without an answer).
            assert spin_until(lambda: controller.latest().sequence > answered)
            answered = controller.latest().sequence
            controller.answer(answered, [float(rng.uniform(1e-3, 2e-2))])
        # From the reception of the last valid answer (lockstep: the step at which it arrived).
        # Read together with the sample that shows the trip: an answer the plant took after
        # it had stepped on without it (lockstep_timeout_s is 2 ms of wall time) moves it.
        seen = {}

        def tripped_after_the_last_answer() -> bool:
            seen['received_s'] = plant._schedule._last_received_s
            latest = controller.latest()
            return (latest.command_timed_out and latest.sequence > answered
                    and latest.sequence * 1e-3 > seen['received_s'] + 1e-9)

        assert spin_until(tripped_after_the_last_answer, timeout_s=20.0)
        received_s = seen['received_s']
        first = next(s for s in controller.states
                     if s.sequence * 1e-3 > received_s + 1e-9 and s.command_timed_out)
        assert first.valve_current == 0.0
        latencies.append(first.sequence * 1e-3 - received_s)
        answered = controller.latest().sequence
    assert max(latencies) <= timeout_s + 1e-3 + 1e-9
    print(f'plant_sim lockstep watchdog: {WATCHDOG_TRIALS} stops, first 0 A sample '
          f'{min(latencies) * 1e3:.1f}..{max(latencies) * 1e3:.1f} ms after the last valid '
          f'command (command_timeout_s {timeout_s * 1e3:.1f} ms)')
