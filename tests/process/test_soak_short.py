"""The soak machinery (``make soak``) on a short run with one controller kill, and its judge.

The run's verdicts depend on the machine's load (a stalled plant skips samples, a slow restart
moves memory), so only the report's structure is checked here, never PASS; the judge is
checked on made-up reports.
"""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from pathlib import Path

from bench.soak import judge
from hydraulic_common.core.topics import ACTUATOR_STATE, PLANT_STATUS, VALVE_COMMAND, recorded

REPO = Path(__file__).resolve().parents[2]
TOPICS = (recorded(ACTUATOR_STATE), recorded(VALVE_COMMAND), recorded(PLANT_STATUS),
          '/force_controller/status')


def _clean_report() -> dict:
    return {
        'settings': {'settle_s': 60.0},
        'kills': [{'t_s': 300.0}, {'t_s': 600.0}],
        'lost': {topic: {'expected': 10, 'written': 10, 'lost': 0} for topic in TOPICS},
        'processes': {'plant_sim': {'rss_growth': 0.01}, 'bag_recorder': {'rss_growth': 0.0}},
        'watchdog': {'command_timeout_s': 0.02, 'measured': 2,
                     'kill_to_zero_ms': [20.5, 21.0], 'silent_to_zero_ms': [21.0, 21.5]},
        'bag': {'valid': True, 'problems': []},
        'windows': [{'t_s': 1.0, 'stale_share': 0.2, 'stale_share_counted': 0.01,
                     'excluded_steps': 1200}, {'t_s': 31.0, 'stale_share': 0.0,
                                               'stale_share_counted': 0.0, 'excluded_steps': 0}],
        'late_steps': {'steps': 1000, 'late': 5, 'late_share': 0.005, 'max_lateness_ms': 30.0},
        'publication_gap': {'max_ms': 35.0, 'at_s': 12.0, 'after_kill_s': 2.0,
                            'after_kill_max_ms': [8.0, 35.0]},
    }


def _failed(report: dict) -> list[str]:
    return [criterion for criterion, passed, _detail in judge(report) if not passed]


def test_judge_passes_a_clean_report_and_fails_each_criterion():
    assert _failed(_clean_report()) == []
    grown = _clean_report()
    grown['processes']['bag_recorder']['rss_growth'] = 0.08
    assert [c for c in _failed(grown) if c.startswith('RSS growth')]
    lossy = _clean_report()
    lossy['lost'][recorded(VALVE_COMMAND)]['lost'] = 3
    assert _failed(lossy) == ['0 messages lost']
    slow = _clean_report()
    slow['watchdog']['kill_to_zero_ms'] = [26.0, 30.0]
    assert [c for c in _failed(slow) if c.startswith('median kill')]
    unmeasured = _clean_report()
    unmeasured['watchdog'].update(measured=1, kill_to_zero_ms=[20.5])
    assert [c for c in _failed(unmeasured) if c.startswith('median kill')]
    broken = copy.deepcopy(_clean_report())
    broken['bag'] = {'valid': False, 'problems': ['bag: no metadata.yaml']}
    assert _failed(broken) == ['bag valid']
    stale = _clean_report()
    stale['windows'][1]['stale_share_counted'] = 0.03
    assert [c for c in _failed(stale) if c.startswith('stale-command steps')]
    late = _clean_report()
    late['late_steps'].update(late=20, late_share=0.02)
    assert [c for c in _failed(late) if c.startswith('steps more than one period late')]
    gap = _clean_report()
    gap['publication_gap']['max_ms'] = 150.0
    assert [c for c in _failed(gap) if c.startswith('longest publication gap')]


def test_short_soak_with_one_kill_writes_a_complete_report(tmp_path):
    out = tmp_path / 'soak'
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(REPO), *filter(None, [os.environ.get('PYTHONPATH')])]))
    process = subprocess.run(
        [sys.executable, '-m', 'bench.soak', '--duration', '20', '--kill-period', '9',
         '--settle', '4', '--window', '5', '--sample-period', '1', '--progress-period', '5',
         '--out', str(out)], cwd=REPO, env=env, capture_output=True, text=True, timeout=240)
    assert process.returncode in (0, 1), process.stderr[-3000:]
    assert 'Traceback' not in process.stderr, process.stderr[-3000:]
    assert 'rate' in process.stderr                          # progress while it runs
    report = json.loads((out / 'soak.json').read_text())
    assert (out / 'soak.png').stat().st_size > 0
    assert (out / 'soak.txt').read_text().strip().endswith(report['verdicts'][-1]['detail'])
    assert len(report['kills']) == 1
    assert {'plant_sim', 'bag_recorder', 'force_controller_0', 'force_controller_1'} \
        <= set(report['processes'])
    for entry in report['processes'].values():
        assert len(entry['t_s']) == len(entry['rss_mb']) == len(entry['fds']) >= 1
        assert all(rss > 0 for rss in entry['rss_mb']) and all(fds > 0 for fds in entry['fds'])
    assert 'rss_growth' in report['processes']['plant_sim']
    assert set(report['lost']) == set(TOPICS)
    assert all(entry['expected'] > 0 for entry in report['lost'].values())
    # Whatever the load: no message twice in the bag (the streams' history is sent on match).
    assert [report['lost'][topic]['duplicated'] for topic in TOPICS] == [0, 0, 0, 0]
    assert report['windows'] and all(0 < w['rate_ratio'] for w in report['windows'])
    assert report['watchdog']['measured'] == 1
    assert report['watchdog']['kill_to_zero_ms'][0] > 0
    # The plant loop's longest pause after the kill: at least one period, at most the window.
    assert 0.5 < report['watchdog']['loop_stall_ms'][0] < 2000.0
    for entry in report['processes'].values():
        assert len(entry['anonymous_mb']) == len(entry['t_s'])
        assert all(0 < anon <= rss for anon, rss in zip(entry['anonymous_mb'], entry['rss_mb']))
    lag = report['recorder_lag']           # receive - stamp, one figure per 1-s sample period
    assert len(lag['t_s']) == len(lag['max_ms']) == len(lag['median_ms']) >= 15
    assert 0 < lag['overall_median_ms'] <= lag['overall_p99_ms'] <= lag['overall_max_ms']
    assert all(-1.0 <= t <= 25.0 for t in lag['t_s'])       # on the run's own time axis
    assert report['bag']['readable']
    # The timing verdicts' figures (their PASS depends on the load, as above).
    for window in report['windows']:
        assert 0 <= window['excluded_steps'] <= window['steps']
        assert 0 <= window['stale_steps'] - window['excluded_stale_steps'] \
            <= window['steps'] - window['excluded_steps']
    assert sum(w['excluded_steps'] for w in report['windows']) > 0     # the kill is left out
    assert report['watchdog']['kill_to_first_command_ms'][0] \
        > report['watchdog']['kill_to_zero_ms'][0]
    late = report['late_steps']
    assert late['steps'] > 15000 and 0 <= late['late'] <= late['steps']
    gap = report['publication_gap']
    assert 0.5 < gap['max_ms'] and len(gap['after_kill_max_ms']) == 1
    assert 0.5 < gap['after_kill_max_ms'][0] <= gap['max_ms']
    assert len(report['verdicts']) == 7
    for verdict in report['verdicts']:
        assert f'{"PASS" if verdict["passed"] else "FAIL"}  {verdict["criterion"]}' \
            in process.stdout
    assert process.returncode == (0 if all(v['passed'] for v in report['verdicts']) else 1)
