"""CommandSchedule: delayed commands, zero-order hold and the watchdog, all in simulated time.

Times are multiples of 1/1024 s where a test compares them exactly, so every sum below is exact
in binary floating point and ``==`` states the closed-form expectation without a tolerance.
"""

from __future__ import annotations

import math

import pytest

from hydraulic_plant_sim.core.command_schedule import CommandSchedule, Segment

PERIOD_S = 1.0 / 1024.0  # exact in binary; stands in for the 1 ms sample interval
TIMEOUT_S = 8 * PERIOD_S


def _interval(k: int) -> tuple[float, float]:
    return k * PERIOD_S, (k + 1) * PERIOD_S


def _run(schedule: CommandSchedule, first: int, last: int) -> list[list[Segment]]:
    """Segments of intervals first..last (inclusive), one list per interval."""
    return [schedule.segments(*_interval(k)) for k in range(first, last + 1)]


def _assert_tiles(pieces: list[Segment], start_s: float, end_s: float) -> None:
    """The pieces cover [start_s, end_s) without gap or overlap."""
    assert pieces[0].start_s == start_s
    assert pieces[-1].end_s == end_s
    for before, after in zip(pieces, pieces[1:]):
        assert before.end_s == after.start_s
    assert all(piece.duration_s > 0.0 for piece in pieces)


# --- before any command ---------------------------------------------------------------------

def test_valves_are_at_zero_before_any_command() -> None:
    schedule = CommandSchedule(valve_count=3, timeout_s=TIMEOUT_S)
    pieces = schedule.segments(0.0, 0.5)
    assert pieces == [Segment(0.0, 0.5, (0.0, 0.0, 0.0), True)]
    assert schedule.watchdog_active


def test_waiting_for_the_first_command_is_not_counted_as_a_watchdog_trip() -> None:
    schedule = CommandSchedule(valve_count=1, timeout_s=TIMEOUT_S)
    _run(schedule, 0, 50)
    assert schedule.watchdog_trips == 0


# --- zero-order hold ------------------------------------------------------------------------

def test_segments_hold_the_last_command_over_following_intervals() -> None:
    schedule = CommandSchedule(valve_count=2, timeout_s=TIMEOUT_S)
    schedule.submit((0.25, -0.5), received_s=0.0, effect_s=0.0)
    for k, pieces in enumerate(_run(schedule, 0, 3)):
        start_s, end_s = _interval(k)
        assert pieces == [Segment(start_s, end_s, (0.25, -0.5), False)]


def test_a_new_command_replaces_the_held_one_from_its_effect_time_on() -> None:
    schedule = CommandSchedule(valve_count=1, timeout_s=TIMEOUT_S)
    schedule.submit((1.0,), received_s=0.0, effect_s=0.0)
    schedule.segments(*_interval(0))
    schedule.submit((2.0,), received_s=PERIOD_S, effect_s=PERIOD_S)
    assert schedule.segments(*_interval(1)) == [Segment(PERIOD_S, 2 * PERIOD_S, (2.0,), False)]
    assert schedule.segments(*_interval(2)) == [
        Segment(2 * PERIOD_S, 3 * PERIOD_S, (2.0,), False)]


def test_adjacent_pieces_with_equal_current_are_merged_into_one_segment() -> None:
    schedule = CommandSchedule(valve_count=1, timeout_s=TIMEOUT_S)
    schedule.submit((1.0,), received_s=0.0, effect_s=0.0)
    schedule.submit((1.0,), received_s=0.0, effect_s=PERIOD_S / 2)  # same value again
    assert schedule.segments(*_interval(0)) == [Segment(0.0, PERIOD_S, (1.0,), False)]


def test_command_takes_effect_exactly_at_its_effect_time_splitting_the_interval() -> None:
    schedule = CommandSchedule(valve_count=1, timeout_s=TIMEOUT_S)
    schedule.submit((1.0,), received_s=0.0, effect_s=0.0)
    schedule.segments(*_interval(0))
    start_s, end_s = _interval(1)
    effect_s = start_s + 0.375 * PERIOD_S
    schedule.submit((3.0,), received_s=effect_s, effect_s=effect_s)
    pieces = schedule.segments(start_s, end_s)
    assert pieces == [Segment(start_s, effect_s, (1.0,), False),
                      Segment(effect_s, end_s, (3.0,), False)]
    assert pieces[0].duration_s + pieces[1].duration_s == PERIOD_S


def test_commands_submitted_out_of_effect_order_act_in_effect_order() -> None:
    schedule = CommandSchedule(valve_count=1, timeout_s=TIMEOUT_S)
    late_s, early_s = 0.75 * PERIOD_S, 0.25 * PERIOD_S
    schedule.submit((2.0,), received_s=0.0, effect_s=late_s)
    schedule.submit((1.0,), received_s=0.0, effect_s=early_s)
    assert schedule.segments(*_interval(0)) == [Segment(0.0, early_s, (0.0,), False),
                                                Segment(early_s, late_s, (1.0,), False),
                                                Segment(late_s, PERIOD_S, (2.0,), False)]


def test_command_due_at_an_interval_end_does_not_act_inside_that_interval() -> None:
    schedule = CommandSchedule(valve_count=1, timeout_s=TIMEOUT_S)
    schedule.submit((1.0,), received_s=0.0, effect_s=0.0)
    schedule.submit((9.0,), received_s=0.0, effect_s=PERIOD_S)
    assert schedule.segments(*_interval(0)) == [Segment(0.0, PERIOD_S, (1.0,), False)]
    assert schedule.segments(*_interval(1))[0].current_a == (9.0,)


# --- lockstep: the command answering sample k acts from t_k + delay -------------------------

def test_lockstep_delay_of_one_sample_shifts_the_effect_into_the_next_interval() -> None:
    # Sample 0 at t=0 is answered by 1.0 A, received at t0 and acting from t0 + 1 ms.
    period_s, delay_s = 0.001, 0.001
    schedule = CommandSchedule(valve_count=1, timeout_s=0.02)
    schedule.submit((1.0,), received_s=0.0, effect_s=0.0 + delay_s)
    assert schedule.segments(0.0, period_s) == [Segment(0.0, period_s, (0.0,), False)]
    assert schedule.segments(period_s, 2 * period_s) == [
        Segment(period_s, 2 * period_s, (1.0,), False)]


def test_lockstep_delay_below_one_sample_splits_the_interval_at_the_delay() -> None:
    schedule = CommandSchedule(valve_count=1, timeout_s=TIMEOUT_S)
    delay_s = PERIOD_S / 4
    schedule.submit((1.0,), received_s=0.0, effect_s=delay_s)
    assert schedule.segments(*_interval(0)) == [Segment(0.0, delay_s, (0.0,), False),
                                                Segment(delay_s, PERIOD_S, (1.0,), False)]


def test_lockstep_run_with_one_sample_delay_applies_each_answer_over_the_next_interval() -> None:
    # The plant's own arithmetic (plant_sim_node.py): effect = k * period + delay, intervals
    # [k * period, (k + 1) * period). Rounding may leave a sliver far below any model time
    # step at an interval edge; the answer to sample k must own interval k + 1.
    period_s = 1.0 / 1000.0
    delay_s = 0.001
    sliver_s = 1e-12
    schedule = CommandSchedule(valve_count=1, timeout_s=0.02)
    for k in range(2000):
        schedule.submit((float(k + 1),), received_s=k * period_s, effect_s=k * period_s + delay_s)
        start_s, end_s = k * period_s, (k + 1) * period_s
        pieces = schedule.segments(start_s, end_s)
        _assert_tiles(pieces, start_s, end_s)
        dominant = max(pieces, key=lambda piece: piece.duration_s)
        # Answer to sample k-1 (value k) holds interval k; before any answer: 0 A.
        assert dominant.current_a == (float(k),)
        assert dominant.duration_s > period_s - sliver_s
        assert not any(piece.watchdog for piece in pieces)


# --- watchdog -------------------------------------------------------------------------------

def test_watchdog_zeroes_valves_exactly_timeout_after_the_last_reception() -> None:
    schedule = CommandSchedule(valve_count=2, timeout_s=TIMEOUT_S)
    received_s = 0.5 * PERIOD_S
    schedule.submit((1.0, -1.0), received_s=received_s, effect_s=received_s)
    deadline_s = received_s + TIMEOUT_S  # inside interval 8
    held = _run(schedule, 1, 7)
    assert all(pieces == [Segment(*_interval(k + 1), (1.0, -1.0), False)]
               for k, pieces in enumerate(held))
    assert schedule.segments(*_interval(8)) == [
        Segment(8 * PERIOD_S, deadline_s, (1.0, -1.0), False),
        Segment(deadline_s, 9 * PERIOD_S, (0.0, 0.0), True)]
    assert schedule.watchdog_active
    assert schedule.segments(*_interval(9)) == [Segment(*_interval(9), (0.0, 0.0), True)]


def test_watchdog_counts_one_trip_per_silence_not_per_interval() -> None:
    schedule = CommandSchedule(valve_count=1, timeout_s=TIMEOUT_S)
    schedule.submit((1.0,), received_s=0.0, effect_s=0.0)
    _run(schedule, 0, 40)
    assert schedule.watchdog_trips == 1


def test_watchdog_judges_by_reception_not_by_effect_time() -> None:
    # A command received at 0 but acting only later does not extend the deadline.
    schedule = CommandSchedule(valve_count=1, timeout_s=TIMEOUT_S)
    schedule.submit((1.0,), received_s=0.0, effect_s=4 * PERIOD_S)
    pieces = schedule.segments(0.0, 20 * PERIOD_S)
    assert pieces == [Segment(0.0, 4 * PERIOD_S, (0.0,), False),
                      Segment(4 * PERIOD_S, TIMEOUT_S, (1.0,), False),
                      Segment(TIMEOUT_S, 20 * PERIOD_S, (0.0,), True)]


def test_watchdog_re_arms_when_a_command_arrives() -> None:
    schedule = CommandSchedule(valve_count=1, timeout_s=TIMEOUT_S)
    schedule.submit((1.0,), received_s=0.0, effect_s=0.0)
    _run(schedule, 0, 11)  # tripped at interval 8
    assert schedule.watchdog_active
    schedule.submit((2.0,), received_s=12 * PERIOD_S, effect_s=12 * PERIOD_S)
    assert schedule.segments(*_interval(12)) == [Segment(*_interval(12), (2.0,), False)]
    assert not schedule.watchdog_active
    # ... and trips again, a second time, after the next silence.
    _run(schedule, 13, 30)
    assert schedule.watchdog_active
    assert schedule.watchdog_trips == 2


def test_commands_arriving_within_the_timeout_keep_the_watchdog_quiet() -> None:
    schedule = CommandSchedule(valve_count=1, timeout_s=TIMEOUT_S)
    for k in range(100):
        if k % 7 == 0:  # a gap of 7 periods < timeout of 8
            schedule.submit((float(k),), received_s=k * PERIOD_S, effect_s=k * PERIOD_S)
        assert not any(piece.watchdog for piece in schedule.segments(*_interval(k)))
    assert schedule.watchdog_trips == 0


def test_shorter_timeout_set_at_run_time_applies_to_the_next_deadline() -> None:
    schedule = CommandSchedule(valve_count=1, timeout_s=TIMEOUT_S)
    schedule.submit((1.0,), received_s=0.0, effect_s=0.0)
    schedule.timeout_s = 2 * PERIOD_S
    assert schedule.segments(0.0, 4 * PERIOD_S) == [
        Segment(0.0, 2 * PERIOD_S, (1.0,), False),
        Segment(2 * PERIOD_S, 4 * PERIOD_S, (0.0,), True)]


def test_after_a_watchdog_trip_the_stale_command_never_returns() -> None:
    # Lockstep: the controller falls silent, the watchdog zeroes the valve; then it answers
    # sample 12 again (received at t12, acting from t12 + 1 period). Over interval 12 the
    # valve must stay at 0 A, not go back to the 5 A it had before the trip.
    schedule = CommandSchedule(valve_count=1, timeout_s=TIMEOUT_S)
    schedule.submit((5.0,), received_s=0.0, effect_s=0.0)
    _run(schedule, 0, 11)
    schedule.submit((1.0,), received_s=12 * PERIOD_S, effect_s=13 * PERIOD_S)
    pieces = schedule.segments(*_interval(12))
    assert [piece.current_a for piece in pieces] == [(0.0,)]


# --- arguments ------------------------------------------------------------------------------

@pytest.mark.parametrize('valve_count', [0, -1])
def test_valve_count_below_one_raises_value_error(valve_count: int) -> None:
    with pytest.raises(ValueError, match='valve_count'):
        CommandSchedule(valve_count=valve_count, timeout_s=TIMEOUT_S)


@pytest.mark.parametrize('timeout_s', [0.0, -0.01, math.nan])
def test_non_positive_or_nan_timeout_raises_value_error(timeout_s: float) -> None:
    with pytest.raises(ValueError, match='timeout_s'):
        CommandSchedule(valve_count=1, timeout_s=timeout_s)


@pytest.mark.parametrize('timeout_s', [0.0, -1.0, math.nan])
def test_setting_a_bad_timeout_raises_and_keeps_the_old_one(timeout_s: float) -> None:
    schedule = CommandSchedule(valve_count=1, timeout_s=TIMEOUT_S)
    with pytest.raises(ValueError, match='timeout_s'):
        schedule.timeout_s = timeout_s
    assert schedule.timeout_s == TIMEOUT_S


@pytest.mark.parametrize('current_a', [(), (1.0,), (1.0, 2.0, 3.0)])
def test_submit_with_wrong_number_of_currents_raises_value_error(current_a: tuple) -> None:
    schedule = CommandSchedule(valve_count=2, timeout_s=TIMEOUT_S)
    with pytest.raises(ValueError, match='expected 2'):
        schedule.submit(current_a, received_s=0.0, effect_s=0.0)
    # Nothing was queued: the valves stay at 0 A.
    assert schedule.segments(0.0, PERIOD_S) == [Segment(0.0, PERIOD_S, (0.0, 0.0), True)]
