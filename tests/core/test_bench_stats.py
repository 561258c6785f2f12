"""bench.stats: the loop figures of `make bench` from synthetic timestamps with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from bench.stats import loop_figures, median_of_runs

PERIOD_S = 1e-3


def synthetic_log(samples: int = 3000, answer_delay_s: float = 2e-4, late_every: int = 0,
                  late_delay_s: float = 1.5e-3, unanswered: tuple[int, ...] = (),
                  jitter_s: float = 0.0):
    """A perfect schedule (plus ``jitter_s`` on every 10th sample), answers after
    ``answer_delay_s`` (``late_delay_s`` for every ``late_every``-th), steps at the next
    deadline."""
    start_s = 100.0
    sequence = np.arange(samples)
    publish_s = start_s + sequence * PERIOD_S
    publish_s[::10] += jitter_s
    delay = np.full(samples, answer_delay_s)
    if late_every:
        delay[::late_every] = late_delay_s
    answered = np.setdiff1d(sequence, unanswered)
    return {
        'period_s': PERIOD_S, 'start_s': start_s,
        'publish_s': publish_s, 'publish_sequence': sequence,
        'step_s': start_s + (sequence[:-1] + 1) * PERIOD_S, 'step_index': sequence[:-1],
        'command_s': publish_s[answered] + delay[answered], 'command_sequence': answered,
    }


def test_a_perfect_loop_has_no_period_error_and_its_answer_delay_as_round_trip():
    figures = loop_figures(synthetic_log(), warmup_s=0.5)
    assert figures['samples'] == 2500
    assert figures['rate_ratio'] == pytest.approx(1.0)
    assert figures['period_error_max_us'] == pytest.approx(0.0, abs=1e-3)
    assert figures['round_trip_p50_us'] == pytest.approx(200.0, abs=1e-3)
    assert figures['round_trip_max_us'] == pytest.approx(200.0, abs=1e-3)
    assert figures['stale_share'] == 0.0
    assert figures['unanswered_share'] == 0.0


def test_an_answer_after_the_next_step_took_its_commands_counts_as_stale():
    figures = loop_figures(synthetic_log(late_every=100), warmup_s=0.0)
    assert figures['stale_share'] == pytest.approx(0.01, abs=1e-3)
    assert figures['round_trip_max_us'] == pytest.approx(1500.0, abs=1e-3)


def test_a_sample_never_answered_is_stale_and_unanswered():
    figures = loop_figures(synthetic_log(unanswered=(1000, 2000)), warmup_s=0.0)
    assert figures['unanswered_share'] == pytest.approx(2 / 3000)
    assert figures['stale_share'] == pytest.approx(2 / 2999)


def test_a_late_sample_shows_as_period_error_on_both_sides():
    figures = loop_figures(synthetic_log(jitter_s=3e-4), warmup_s=0.0)
    # Every 10th interval is 0.3 ms long, the next 0.3 ms short: 20 % of the errors are 300 us.
    assert figures['period_error_max_us'] == pytest.approx(300.0, abs=1e-3)
    assert figures['period_error_p50_us'] == pytest.approx(0.0, abs=1e-3)
    assert figures['period_error_p99_us'] == pytest.approx(300.0, abs=1e-3)
    assert figures['lateness_max_us'] == pytest.approx(300.0, abs=1e-3)


def test_a_window_limits_the_samples_counted():
    figures = loop_figures(synthetic_log(), warmup_s=1.0, window_s=1.0)
    assert figures['samples'] == 1001


def test_a_loop_that_did_not_run_is_an_error():
    log = synthetic_log(samples=2)
    with pytest.raises(ValueError, match='did not run'):
        loop_figures(log)


def test_median_of_runs_reports_median_and_range():
    runs = [{'x': 1.0}, {'x': 5.0}, {'x': 2.0}]
    summary = median_of_runs(runs)['x']
    assert (summary['median'], summary['min'], summary['max']) == (2.0, 1.0, 5.0)


def test_a_skipped_sample_counts_against_the_rate_and_as_one_long_interval():
    log = synthetic_log(samples=3000)
    keep = np.ones(3000, bool)
    keep[1000] = False                       # sample 1000 never published
    for name in ('publish_s', 'publish_sequence'):
        log[name] = log[name][keep]
    figures = loop_figures(log, warmup_s=0.0)
    assert figures['samples'] == 2999
    assert figures['skipped_share'] == pytest.approx(1 / 3000)
    assert figures['rate_ratio'] == pytest.approx(2998 / 2999)
    # The interval across the gap is 2 ms long: an error of one period, not left out.
    assert figures['period_error_max_us'] == pytest.approx(1000.0, abs=1e-3)
