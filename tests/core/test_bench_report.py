"""bench.report: the table of `make bench` from a result dictionary (figures synthetic)."""

from __future__ import annotations

from bench.report import format_report
from bench.stats import loop_figures, median_of_runs
from test_bench_stats import synthetic_log


def _loop(**log_options) -> dict:
    figures = loop_figures(synthetic_log(**log_options), warmup_s=0.0)
    return {'figures': median_of_runs([figures]), 'cpu_percent_median': {'node': 12.5}}


def _result(loops: dict) -> dict:
    return {'settings': {'repeats': 1, 'duration_s': 3.0, 'baseline_duration_s': 3.0,
                         'warmup_s': 0.0, 'realtime_priority': 0},
            'machine': {'cpus': 2, 'load_before': [0.5, 0.5, 0.5]},
            'loops': loops, 'bench_wall_s': 60.0}


def test_the_table_has_every_loop_and_the_ratio_to_the_naive_loop():
    loops = {name: _loop() for name in ('graph_recorder_on', 'graph_recorder_off', 'graph_skip',
                                         'udp', 'sleep_floor')}
    loops['naive_rclpy'] = _loop(answer_delay_s=4e-4)
    table = format_report(_result(loops))
    header = next(line for line in table.splitlines() if line.startswith('realtime loop'))
    assert 'ours,skip' in header and 'naive' in header
    round_trip = next(line for line in table.splitlines() if line.startswith('round trip p50'))
    assert 'rec/naive' in header and 'ours/naive' in header
    assert round_trip.count(' 0.50 ') == 2   # ours+rec and ours 200 us / naive 400 us
    assert any(line.startswith('samples skipped') for line in table.splitlines())
    # run by run: the naive loop answers later; the other figures are equal, so not better
    assert 'ours better than naive, run by run: rate 0/1, period p99 0/1, round trip p99 1/1' \
        in table
    assert any(line.startswith('intervals > 2 periods') for line in table.splitlines())


def test_a_result_without_the_skip_column_still_formats():
    loops = {name: _loop() for name in ('graph_recorder_on', 'graph_recorder_off', 'naive_rclpy',
                                         'udp', 'sleep_floor')}
    table = format_report(_result(loops))
    assert 'CPU % of one core' in table


def test_the_machine_around_each_run_is_shown_run_by_run():
    loops = {name: _loop() for name in ('graph_recorder_on', 'naive_rclpy', 'udp')}
    loops['graph_recorder_on']['extra'] = median_of_runs(
        [{'machine_busy_percent': 61.2, 'machine_steal_percent': 0.0},
         {'machine_busy_percent': 97.6, 'machine_steal_percent': 0.3}])
    table = format_report(_result(loops))
    assert 'machine busy % of all CPUs, run by run: ours+rec 61/98 (steal <= 0.3)' in table


def test_machine_ticks_add_up():
    from bench.graph import machine_ticks

    total, idle, steal = machine_ticks()
    assert total > 0 and 0 <= idle <= total and 0 <= steal <= total
