"""The figures of one 1 kHz loop run, computed from the timestamps its nodes recorded.

All three loops the bench compares (plant_sim + controller, the naive rclpy ping-pong and the
raw-UDP ping-pong) record the same arrays on the machine's monotonic clock (see
:class:`hydraulic_common.core.timing_log.StepTimingLog`):

* ``publish_s[i]``, ``publish_sequence[i]``: sample k = ``publish_sequence[i]`` was published;
* ``step_s[i]``, ``step_index[i]``: the step k -> k+1 took the commands it applies (the plant
  reads its command schedule; for a ping-pong baseline: the next tick);
* ``command_s[j]``, ``command_sequence[j]``: an answer to sample k arrived.

Definitions (each over the measured window, after the warm-up):

* *rate*: (publications - 1) / (last - first publication time), divided by the nominal rate
  (samples a loop skipped are not counted: ``publish_sequence`` may jump);
* *skipped*: share of the sequence numbers in the window that were never published;
* *|period error|*: | (publish_s[i] - publish_s[i-1]) - period | over successive
  publications, whatever their sequence numbers (a skipped sample shows as a long interval);
* *intervals > 2 periods*: share of the intervals between successive publications longer
  than two periods - a stall of the loop (or of the machine: see the sleep floor);
* *lateness*: publish_s[k] - (start_s + k period), the delay against the absolute schedule;
* *round trip*: first arrival of an answer to sample k - publication of sample k;
* *stale step*: step k -> k+1 is stale when no answer to sample k had arrived when the step
  took its commands (``step_s[k]``), so the step applied (at its end) a command computed from
  an older sample; a sample never answered counts as stale. Share = stale steps / steps.
"""

from __future__ import annotations

import statistics
from typing import Iterable, Mapping

import numpy as np

__all__ = ['loop_figures', 'median_of_runs', 'percentile_us']


def percentile_us(values_s: np.ndarray, q: float) -> float:
    """The ``q``-th percentile of ``values_s`` [s] in microseconds (nan if empty)."""
    if values_s.size == 0:
        return float('nan')
    return float(np.percentile(values_s, q) * 1e6)


def loop_figures(log: Mapping[str, np.ndarray], warmup_s: float = 1.0,
                 window_s: float | None = None) -> dict[str, float]:
    """Rate, period error, lateness, round trip and stale share of one run (see module doc).

    ``log`` holds the arrays named in the module docstring plus ``period_s`` and ``start_s``.
    Samples published in the first ``warmup_s`` after ``start_s`` are left out, and if
    ``window_s`` is given only the ``window_s`` after the warm-up count.
    """
    period_s = float(log['period_s'])
    start_s = float(log['start_s'])
    publish_s = np.asarray(log['publish_s'], float)
    sequence = np.asarray(log['publish_sequence'], np.int64)
    if publish_s.size < 3:
        raise ValueError(f'only {publish_s.size} samples published: the loop did not run')
    # One publication per sample (lockstep repeats sample 0): keep the first of each.
    sequence, first = np.unique(sequence, return_index=True)
    publish_s = publish_s[first]
    begin_s = start_s + warmup_s
    end_s = publish_s[-1] if window_s is None else begin_s + window_s
    keep = (publish_s >= begin_s) & (publish_s <= end_s)
    if keep.sum() < 3:
        raise ValueError(f'fewer than 3 samples between {warmup_s:g} s and the end of the run')
    sequence, publish_s = sequence[keep], publish_s[keep]

    period_error = np.abs(np.diff(publish_s) - period_s)
    lateness = publish_s - (start_s + sequence * period_s)

    command_s = np.asarray(log['command_s'], float)
    command_sequence = np.asarray(log['command_sequence'], np.int64)
    answered_sequence, answer_first = np.unique(command_sequence, return_index=True)
    answer_s = np.full(sequence.size, np.inf)
    if answered_sequence.size:
        where = np.minimum(np.searchsorted(answered_sequence, sequence),
                           answered_sequence.size - 1)
        hit = answered_sequence[where] == sequence
        answer_s[hit] = command_s[answer_first][where[hit]]
    answered = np.isfinite(answer_s)
    round_trip = (answer_s - publish_s)[answered]

    step_s = np.asarray(log['step_s'], float)
    step_index = np.asarray(log['step_index'], np.int64)
    step_at = np.full(sequence.size, np.nan)
    if step_index.size:
        step_where = np.minimum(np.searchsorted(step_index, sequence), step_index.size - 1)
        step_hit = step_index[step_where] == sequence
        step_at[step_hit] = step_s[step_where[step_hit]]
    stepped = np.isfinite(step_at)          # the last sample of a run has no step after it
    stale = ~(answer_s[stepped] <= step_at[stepped])

    duration_s = publish_s[-1] - publish_s[0]
    if command_s.size == 0 and step_s.size == 0:     # a loop without answers (the floor)
        round_trip = np.empty(0)
        answered = np.full(1, np.nan)
        stale = np.empty(0)
    return {
        'samples': int(sequence.size),
        'duration_s': float(duration_s),
        'rate_ratio': float((sequence.size - 1) / duration_s * period_s),
        'skipped_share': float(1.0 - sequence.size / (sequence[-1] - sequence[0] + 1)),
        'period_error_p50_us': percentile_us(period_error, 50),
        'period_error_p99_us': percentile_us(period_error, 99),
        'period_error_p999_us': percentile_us(period_error, 99.9),
        'period_error_max_us': float(period_error.max() * 1e6),
        'long_interval_share': float(np.mean(np.diff(publish_s) > 2.0 * period_s)),
        'lateness_p99_us': percentile_us(lateness, 99),
        'lateness_max_us': float(lateness.max() * 1e6),
        'overrun_share': float(np.mean(lateness > period_s)),
        'round_trip_p50_us': percentile_us(round_trip, 50),
        'round_trip_p99_us': percentile_us(round_trip, 99),
        'round_trip_max_us': float(round_trip.max() * 1e6) if round_trip.size else float('nan'),
        'unanswered_share': float(1.0 - answered.mean()),
        'stale_share': float(stale.mean()) if stale.size else float('nan'),
    }


def median_of_runs(runs: Iterable[Mapping[str, float]]) -> dict[str, dict[str, float]]:
    """Per figure: the median over the runs and the range (min, max), so noise shows."""
    runs = list(runs)
    if not runs:
        return {}
    result = {}
    for key in runs[0]:
        values = [float(run[key]) for run in runs if key in run]
        finite = [v for v in values if np.isfinite(v)]
        result[key] = {
            'median': statistics.median(finite) if finite else float('nan'),
            'min': min(finite) if finite else float('nan'),
            'max': max(finite) if finite else float('nan'),
            'runs': values,
        }
    return result
