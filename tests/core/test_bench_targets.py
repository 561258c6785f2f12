"""bench.targets: issue 31's verdicts computed from a bench run and a kill storm (synthetic)."""

from __future__ import annotations

from bench.targets import format_targets, issue31_targets, write_docs


def _loop(stale_runs, round_trip_us):
    return {'figures': {'stale_share': {'runs': stale_runs, 'median': sorted(stale_runs)[1]},
                        'round_trip_p50_us': {'runs': [round_trip_us] * 3,
                                              'median': round_trip_us}}}


def _bench(**stale):
    loops = {name: _loop(stale.get(name, [0.001] * 3), us) for name, us in (
        ('graph_recorder_on', 500.0), ('composed_recorder_on', 300.0),
        ('graph_recorder_off', 380.0), ('composed_recorder_off', 190.0),
        ('naive_rclpy', 500.0))}
    return {'settings': {'repeats': 3, 'duration_s': 30.0}, 'machine': {'started': 'then'},
            'loops': loops}


def _storm(over_5ms=0, max_ms=1.5, gap_ms=4.0, kills=100):
    node = {'publish': {'over_5ms': over_5ms, 'max_ms': max_ms}}
    return {'started': 'now', 'configs': {
        'loopback_udp': {'kills_done': kills, 'controller': node,
                         'plant': dict(node, state_gap={'max_ms': gap_ms, 'median_ms': 2.0,
                                                        'kills_over_5ms': 0,
                                                        'kills_measured': kills})},
        'shared_memory': {'plant': {'publish': {'max_ms': 2000.0}}}}}


def _verdicts(rows):
    return [verdict for _, _, verdict in rows]


def test_every_target_met():
    rows = issue31_targets(_bench(), _storm())
    assert _verdicts(rows) == ['met'] * 8
    assert '0.76 x' in rows[4][1] and '0.38 x' in rows[5][1]


def test_one_run_over_the_limit_misses_although_the_median_is_under():
    rows = issue31_targets(_bench(graph_recorder_on=[0.001, 0.021, 0.001]), _storm())
    assert rows[0][2] == 'missed' and '2.10' in rows[0][1]
    assert _verdicts(rows)[1:] == ['met'] * 7


def test_the_storm_misses_on_one_slow_publish_or_gap_or_too_few_kills():
    assert _verdicts(issue31_targets(_bench(), _storm(over_5ms=1)))[6] == 'missed'
    assert _verdicts(issue31_targets(_bench(), _storm(gap_ms=5.1)))[7] == 'missed'
    assert _verdicts(issue31_targets(_bench(), _storm(kills=99)))[6] == 'missed'


def test_without_a_storm_and_loops_it_says_so():
    rows = issue31_targets({'loops': {}}, None)
    assert all(verdict in ('not measured', '-') for verdict in _verdicts(rows))
    assert rows[6][1] == 'not in this run'


def test_write_docs_fills_the_targets_block_only(tmp_path):
    page = tmp_path / 'performance.md'
    page.write_text('before\n<!-- targets:latest begin -->\nstale text\n'
                    '<!-- targets:latest end -->\n'
                    '<!-- bench:latest begin -->\nkept\n<!-- bench:latest end -->\n')
    write_docs(_bench(), _storm(), page)
    text = page.read_text()
    assert 'stale text' not in text and 'kept' in text
    assert format_targets(issue31_targets(_bench(), _storm())) in text
    assert 'bench run of then' in text and 'kill storm of now' in text
