"""The kill-storm benchmark's analysis (bench/kill_storm.py) on synthetic arrays: no ROS."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench.kill_storm import (format_table, gap_figures, kill_gaps, machine_stalls,
                              outside_stalls, publish_figures,
                              storm_figures, worst_publishes)
from hydraulic_common.core.topics import ACTUATOR_STATE, PLANT_STATUS, recorded

MS = 1_000_000      # [ns]


def _regular(start_ns: int, stop_ns: int, step_ns: int = MS) -> np.ndarray:
    return np.arange(start_ns, stop_ns, step_ns, dtype=np.int64)


def test_publish_figures_counts_over_thresholds_and_percentiles():
    wall = np.full(10_000, 50_000, np.int64)          # 50 us each
    wall[[10, 20, 30]] = [3 * MS, 6 * MS, 1000 * MS]  # one over 2 ms only, two over 5 ms
    wall[40] = 2 * MS                                 # exactly 2 ms: not over
    figures = publish_figures(wall)
    assert figures['calls'] == 10_000
    assert figures['max_ms'] == pytest.approx(1000.0)
    assert figures['median_ms'] == pytest.approx(0.05)
    assert figures['over_5ms'] == 2
    assert figures['over_2ms'] == 3
    # p99.9 of 10000 values: between the 9990th and 9991st sorted -> still 50 us here
    assert figures['p999_ms'] == pytest.approx(float(np.percentile(wall, 99.9)) / MS)
    assert figures['p999_ms'] == pytest.approx(0.05)


def test_publish_figures_p999_sees_a_tail_of_two_in_a_thousand():
    wall = np.full(1000, 100_000, np.int64)
    wall[-2:] = 9 * MS
    figures = publish_figures(wall)
    assert figures['p999_ms'] == pytest.approx(9.0)
    assert figures['median_ms'] == pytest.approx(0.1)


def test_publish_figures_of_nothing_are_nan_and_zero():
    figures = publish_figures(np.zeros(0, np.int64))
    assert figures['calls'] == 0 and figures['over_5ms'] == 0
    assert math.isnan(figures['max_ms']) and math.isnan(figures['median_ms'])


def test_kill_gaps_finds_the_stall_after_each_kill():
    second = 1000 * MS
    times = _regular(0, 5 * second)
    kills = np.array([1 * second, 2 * second, 3 * second], np.int64)
    # after the 1st kill: nothing from +2 ms to +40 ms; after the 3rd: a 7 ms hole at +500 ms
    times = times[~((times > kills[0] + 2 * MS) & (times < kills[0] + 40 * MS))]
    times = times[~((times > kills[2] + 500 * MS) & (times < kills[2] + 507 * MS))]
    gaps = kill_gaps(times, kills, second)
    assert gaps == pytest.approx([38.0, 1.0, 7.0])
    figures = gap_figures(gaps)
    assert figures['max_ms'] == pytest.approx(38.0)
    assert figures['median_ms'] == pytest.approx(7.0)
    assert figures['kills_over_5ms'] == 2
    assert figures['kills_measured'] == 3


def test_kill_gaps_counts_a_stall_spanning_the_kill_and_the_window_end_whole():
    second = 1000 * MS
    times = np.concatenate([_regular(0, second - 10 * MS),          # stops 10 ms before
                            _regular(second + 20 * MS, 2 * second - 5 * MS),
                            _regular(2 * second + 30 * MS, 3 * second)])
    gaps = kill_gaps(times, np.array([second], np.int64), second)
    # 31 ms across the kill; 36 ms from 6 ms before the window's end to 30 ms after it
    assert gaps[0] == pytest.approx(36.0)
    only_first = kill_gaps(times, np.array([second], np.int64), 500 * MS)
    assert only_first[0] == pytest.approx(31.0)       # the one across the kill


def test_kill_gaps_without_publications_around_a_kill_is_nan():
    times = _regular(0, 100 * MS)
    gaps = kill_gaps(times, np.array([50 * MS, 500 * MS], np.int64), 10 * MS)
    assert gaps[0] == pytest.approx(1.0)
    assert math.isnan(gaps[1])                        # after the last publication
    figures = gap_figures(gaps)
    assert figures['kills_measured'] == 1 and figures['max_ms'] == pytest.approx(1.0)
    assert math.isnan(gap_figures(np.array([math.nan]))['median_ms'])


def test_worst_publishes_names_topic_and_time_after_the_latest_kill():
    start = np.array([100, 1_500, 2_600, 3_000, 50], np.int64) * MS
    wall = np.array([1, 9, 4, 7, 8], np.int64) * MS
    index = np.array([0, 1, 0, 1, 0])
    kills = np.array([1_000, 2_500], np.int64) * MS
    worst = worst_publishes(start, wall, index, ['/a', '/b'], kills, count=3)
    assert [w['wall_ms'] for w in worst] == pytest.approx([9.0, 8.0, 7.0])
    assert [w['topic'] for w in worst] == ['/b', '/a', '/b']
    assert worst[0]['after_kill_s'] == pytest.approx(0.5)
    assert worst[1]['after_kill_s'] is None           # before the first kill
    assert worst[2]['after_kill_s'] == pytest.approx(0.5)


def test_storm_figures_keeps_to_the_storm_window_and_formats():
    second = 1000 * MS
    state = _regular(0, 6 * second)
    status = _regular(0, 6 * second, 100 * MS)
    start = np.concatenate([state, status])
    index = np.concatenate([np.zeros(state.size, int), np.ones(status.size, int)])
    wall = np.full(start.size, 20_000, np.int64)
    wall[10] = 50 * MS                                # before the storm: left out
    hit = int(np.searchsorted(state, 2 * second + 3 * MS))
    wall[hit] = 12 * MS                               # 3 ms after the 2nd kill
    kills = np.array([1 * second, 2 * second, 3 * second], np.int64)
    log = {'topics': np.array([recorded(ACTUATOR_STATE), recorded(PLANT_STATUS)]),
           'topic_index': index, 'start_ns': start, 'wall_ns': wall}
    figures = storm_figures(log, kills, second, recorded(ACTUATOR_STATE))
    assert figures['publish']['max_ms'] == pytest.approx(12.0)
    assert figures['publish']['over_5ms'] == 1
    assert figures['per_topic_calls'] == {recorded(ACTUATOR_STATE): 3001,
                                          recorded(PLANT_STATUS): 31}
    assert figures['worst'][0]['topic'] == recorded(ACTUATOR_STATE)
    assert figures['worst'][0]['after_kill_s'] == pytest.approx(0.003)
    assert figures['state_gap']['max_ms'] == pytest.approx(1.0)
    assert figures['state_gap']['kills_over_5ms'] == 0
    result = {'kills': 3, 'configs': {
        'loopback_udp': {'kills_done': 3, 'plant': figures, 'controller': figures},
        'shared_memory': {'kills_done': 3, 'plant': {'error': 'no log'}}}}
    table = format_table(result)
    assert 'loopback_udp' in table and 'shared_memory' in table
    assert 'plant publish() max [ms]' in table
    assert '12.0' in table
    assert 'shared_memory plant: slowest publish() [ms] -' in table
    from bench.report import format_report
    storm = {**result, 'kill_period_s': 1.0, 'victims': ['bag_recorder', 'echo']}
    report = format_report({
        'settings': {'repeats': 1, 'duration_s': 1.0, 'baseline_duration_s': 1.0,
                     'warmup_s': 1.0, 'realtime_priority': 0},
        'machine': {'cpus': 2, 'load_before': [0.5]}, 'kill_storm': storm})
    line = next(line for line in report.splitlines() if line.strip().startswith('loopback_udp'))
    assert 'plant max 12.0' in line and '(>5 ms: 1,' in line
    assert '(>5 ms: 0/3 kills)' in line
    assert 'shared_memory  plant -; controller -' in report


def test_machine_stalls_are_the_sleep_loops_long_intervals():
    floor_s = np.array([0.000, 0.001, 0.002, 0.010, 0.011, 0.0135, 0.0145])
    stalls = machine_stalls(floor_s, threshold_ms=2.0)
    assert stalls.tolist() == [[2_000_000, 10_000_000], [11_000_000, 13_500_000]]
    assert machine_stalls(np.array([0.0])).shape == (0, 2)


def test_a_publish_overlapping_a_machine_stall_is_not_counted_outside_it():
    stalls = np.array([[2_000_000, 10_000_000], [20_000_000, 21_000_000]])
    start = np.array([0, 1_000_000, 9_999_000, 12_000_000, 19_000_000, 21_000_001])
    wall = np.array([500_000, 1_500_000, 6_000_000, 6_000_000, 1_000_000, 100])
    # before it; reaching into it; starting inside it; between them; ending at the second's
    # start; just after the second
    assert outside_stalls(start, wall, stalls).tolist() == [
        True, False, False, True, False, True]
    assert outside_stalls(start, wall, np.zeros((0, 2), np.int64)).all()


def test_the_publish_log_survives_a_process_that_never_saved_it(tmp_path):
    from bench.kill_storm import _PublishLog, load_publish_log

    class FakePublisher:
        topic_name = '/state'

        def publish(self, _message):
            pass

    out = str(tmp_path / 'plant.npz')
    log = _PublishLog(100, out)
    publisher = FakePublisher()
    log.wrap(publisher, '/state')
    for _ in range(7):
        publisher.publish(None)
    # no save(): as if the process had been killed
    read = load_publish_log(tmp_path / 'plant.npz')
    assert read['killed'] is True
    assert list(read['topics']) == ['/state']
    assert read['start_ns'].size == 7 and np.all(read['start_ns'] > 0)
    log.save(out)
    saved = load_publish_log(tmp_path / 'plant.npz')
    assert saved['killed'] is False and saved['start_ns'].size == 7
    assert load_publish_log(tmp_path / 'none.npz') is None
