"""plant_sim in realtime: where its loop runs and what the overrun policies publish.

No test here asserts on speed: the loop's timing is measured by ``make bench``. What is checked
is behaviour that holds however late the machine wakes the loop.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter

from hydraulic_common.core.topics import ACTUATOR_STATE, VALVE_COMMAND
from hydraulic_common.node_runtime import make_executor
from hydraulic_common.qos import stream_subscriber_qos
from hydraulic_interfaces.msg import ActuatorState, ValveCommand
from hydraulic_plant_sim.plant_sim_node import PlantSimNode

CURRENT_A = 2e-3


@pytest.fixture
def plants(ros_context):
    made = []

    def make(**overrides) -> PlantSimNode:
        parameters = {'mode': 'realtime', **overrides}
        plant = PlantSimNode(context=ros_context, parameter_overrides=[
            Parameter(name, value=value) for name, value in parameters.items()])
        made.append(plant)
        return plant

    yield make
    for plant in made:
        plant.on_shutdown()
        plant.destroy_node()


def _published(plant: PlantSimNode) -> list[int]:
    return list(plant._timing.publish_sequence)


def _skipped(plant: PlantSimNode) -> int:
    return plant._driver.counters().samples_skipped


def test_skip_simulates_every_overdue_step_but_publishes_only_the_sample_due(plants, tmp_path):
    # Two plants held before their first step (the loop is not running), driven by hand: one
    # woken 10.5 periods late skips, the other catches up step by step.
    skipping = plants(realtime_overrun_policy='skip', start_paused=True, status_rate_hz=1000.0,
                      timing_log_path=str(tmp_path / 'skip.npz'))
    catching = plants(realtime_overrun_policy='catch_up', start_paused=True,
                      timing_log_path=str(tmp_path / 'catch.npz'))
    for plant in (skipping, catching):      # the same valve current from t = 0 on
        plant._schedule.submit((CURRENT_A,), 0.0, 0.0)
    at_rest = skipping._model.measurement()

    skipping._driver.apply_overrun_policy(skipping._sim, time.monotonic() - 10.5e-3)
    assert skipping._step == 9 and _skipped(skipping) == 9
    assert _published(skipping) == []       # samples 1..9 were overdue: not published
    skipping._advance(skipping._sim)        # sample 10, due now
    for _ in range(10):
        catching._advance(catching._sim)
    assert _published(skipping) == [10]
    assert _published(catching) == list(range(1, 11))
    # The physics did not skip anything: both plants are in the same state at t = 10 ms.
    assert skipping._model.measurement() == catching._model.measurement()
    assert skipping._model.measurement() != at_rest    # and the valve did move it
    assert skipping._statuses_published == 1   # status_rate_hz 1000: once per published step


def test_skip_stops_at_the_end_of_duration(plants):
    plant = plants(realtime_overrun_policy='skip', start_paused=True, duration_s=0.005)
    plant._driver.apply_overrun_policy(plant._sim, time.monotonic() - 0.5)
    assert plant._step == 4 and _skipped(plant) == 4   # sample 5 is the last one


def test_a_wake_up_within_one_period_skips_nothing(plants):
    plant = plants(realtime_overrun_policy='skip', start_paused=True)
    plant._driver.apply_overrun_policy(plant._sim, time.monotonic() - 1.5e-3)
    assert plant._step == 0 and _skipped(plant) == 0


def test_run_by_its_own_spin_the_loop_runs_in_the_executors_thread_and_takes_commands(
        plants, ros_context):
    plant = plants(duration_s=0.3)
    controller = rclpy.create_node('answering_controller', context=ros_context)
    answers = controller.create_publisher(ValveCommand, VALVE_COMMAND, 10)

    def answer(sample: ActuatorState) -> None:
        answers.publish(ValveCommand(header=sample.header, sensor_sequence=sample.sequence,
                                     current=[CURRENT_A]))

    controller.create_subscription(ActuatorState, ACTUATOR_STATE, answer,
                                  stream_subscriber_qos(realtime=True))   # best effort
    executor = make_executor(ros_context)
    executor.add_node(plant)
    executor.add_node(controller)
    deadline_s = time.monotonic() + 60.0
    try:
        plant.spin(executor, lambda: not plant.finished.is_set()
                   and time.monotonic() < deadline_s)
    finally:
        executor.shutdown()
        controller.destroy_node()
    assert plant.finished.is_set() and plant.exit_code == 0
    assert plant._thread is None             # no loop thread: it ran in this one
    assert plant._step == 300                # duration 0.3 s at 1 kHz, nothing lost
    assert plant._commands_accepted > 0      # commands were taken while the loop waited


def test_spun_by_another_executor_the_loop_runs_in_a_thread_of_its_own(plants, ros_context,
                                                                       ros_executor,
                                                                       spin_until):
    plant = plants()
    samples = []
    listener = rclpy.create_node('listener', context=ros_context)
    listener.create_subscription(ActuatorState, ACTUATOR_STATE, samples.append,
                                 stream_subscriber_qos(realtime=True))   # best effort
    ros_executor.add_node(plant)
    ros_executor.add_node(listener)
    try:
        assert spin_until(lambda: len(samples) >= 20)
        assert plant._thread is not None and plant._thread.is_alive()
        sequences = np.array([sample.sequence for sample in samples])
        assert np.all(np.diff(sequences) >= 1)
    finally:
        ros_executor.remove_node(plant)
        ros_executor.remove_node(listener)
        listener.destroy_node()


def test_catch_up_drops_only_the_samples_beyond_the_maximum_lag(plants, tmp_path):
    plant = plants(start_paused=True, realtime_max_lag_s=0.1,
                   timing_log_path=str(tmp_path / 'lag.npz'))
    plant._driver.apply_overrun_policy(plant._sim, time.monotonic() - 0.05)   # 50 ms behind: kept
    assert plant._step == 0 and _skipped(plant) == 0
    # 500 ms behind: the samples due more than 100 ms ago are simulated, not published, so
    # the next one published is the one due 100 ms ago (sample 400 of a loop started 0.5 s ago).
    plant._driver.apply_overrun_policy(plant._sim, time.monotonic() - 0.5)
    assert plant._step in (399, 400) and _skipped(plant) == plant._step
    assert _published(plant) == []


def test_after_a_stall_catch_up_publishes_every_sample_at_least_the_spacing_apart(
        plants, tmp_path):
    # The loop driven with a wait that stalls 50 ms once: the 50 missed samples follow at up to
    # twice the sample rate (spacing 0.5; paced however far behind), none is lost.
    plant = plants(duration_s=0.4, realtime_catch_up_spacing=0.5,
                   realtime_catch_up_paced_lag_s=1.0,
                   timing_log_path=str(tmp_path / 'spacing.npz'))
    calls = []

    def wait(timeout_s: float) -> None:
        calls.append(timeout_s)
        time.sleep(0.05 if len(calls) == 100 else timeout_s)

    plant._loop(wait)
    assert plant.finished.is_set() and plant.exit_code == 0
    assert _published(plant) == list(range(401)) and _skipped(plant) == 0
    intervals_s = np.diff(np.asarray(plant._timing.publish_s))
    assert intervals_s.min() >= 0.5e-3            # never closer than half a period
    assert np.count_nonzero(intervals_s < 0.95e-3) >= 10   # and they did catch up


def test_catch_up_is_paced_only_while_close_behind(plants):
    plant = plants(start_paused=True, realtime_catch_up_spacing=0.5,
                   realtime_catch_up_paced_lag_s=0.02)
    plant._published_wall_s = published_s = time.monotonic()
    now_s = time.monotonic()
    # 5 ms behind: the next sample half a period after the last one
    assert plant._driver.not_before_s(plant._sim, now_s - 0.005) == published_s + 0.5e-3
    # 30 ms behind: back to back
    assert plant._driver.not_before_s(plant._sim, now_s - 0.030) == 0.0
