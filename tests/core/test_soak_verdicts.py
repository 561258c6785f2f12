"""bench.soak's timing verdicts (stale share with the restarts left out, late steps, longest
publication gap) on synthetic plant timing logs with known answers."""

from __future__ import annotations

import time

import numpy as np
import pytest

from bench.soak import (GAP_LIMIT_S, LATE_LIMIT, STALE_LIMIT, judge, late_steps,
                        publication_gaps, restart_intervals, stale_windows)
from bench import soak_analysis
from bench.stats import loop_figures

PERIOD_S = 1e-3
START_S = 100.0
STALL_S = 0.05025      # a stall: 97 steps more than one period late (see _synthetic_log)
ANSWER_S = 2e-4        # a command arrives this long after its sample
WINDOW_S = 2.0
BEGINS_S = [1.0, 3.0, 5.0, 7.0, 9.0]


def _synthetic_log(seconds: float = 12.0, stalls_s: tuple[float, ...] = (),
                   kill_s: float | None = None, silent_s: float = 1.5,
                   late_answers: tuple[float, float, int] | None = None) -> dict:
    """A 1 kHz plant on its absolute schedule: step k -> k+1 at its due time
    ``START_S + (k + 1) * PERIOD_S``, sample k+1 published 5 us later, each answered after
    ``ANSWER_S``. ``stalls_s`` (run time, on a whole period): the plant stops ``STALL_S`` and
    catches up publishing half a period apart - step i of the catch-up is
    ``49.25 - 0.5 i`` ms late, so 97 of them (i = 0..96) more than a period. ``kill_s``: the
    answer in flight at the kill arrives 0.3 ms after it, then none for ``silent_s`` (the
    watchdog holding the steps from 21 ms after the kill). ``late_answers`` (from, to, every):
    in that span of run time every ``every``-th answer arrives 1.5 periods late (stale)."""
    samples = int(round(seconds / PERIOD_S))
    index = np.arange(samples - 1)
    step_s = START_S + (index + 1) * PERIOD_S
    for stall_s in stalls_s:
        first = int(round(stall_s / PERIOD_S))
        catch_up = START_S + stall_s + STALL_S + 0.5 * PERIOD_S * (index - first)
        later = index >= first
        step_s[later] = np.maximum(step_s[later], catch_up[later])
    publish_s = np.concatenate([[START_S + 5e-6], step_s + 5e-6])
    sequence = np.arange(samples)
    answer_s = publish_s + ANSWER_S
    if late_answers is not None:
        begin, end, every = late_answers
        late = ((publish_s >= START_S + begin) & (publish_s < START_S + end)
                & (sequence % every == 0))
        answer_s[late] = publish_s[late] + 1.5 * PERIOD_S
    watchdog = np.zeros(index.size, np.int8)
    answered = np.ones(samples, bool)
    if kill_s is not None:
        kill_at = START_S + kill_s
        answered = ~((answer_s > kill_at + 5e-4) & (answer_s < kill_at + silent_s))
        watchdog[(step_s > kill_at + 0.021) & (step_s < kill_at + silent_s)] = 1
    return {'period_s': np.float64(PERIOD_S), 'start_s': np.float64(START_S),
            'publish_s': publish_s, 'publish_sequence': sequence,
            'step_s': step_s, 'step_index': index, 'step_watchdog': watchdog,
            'command_s': answer_s[answered], 'command_sequence': sequence[answered]}


def _timing_report(log: dict, kills_s: list[float]) -> dict:
    """The part of a soak report the three timing verdicts read, from ``log``."""
    restarts = restart_intervals(log, kills_s)
    return {'settings': {'settle_s': 60.0, 'window_s': WINDOW_S},
            'kills': [{'monotonic_s': k} for k in kills_s],
            'windows': stale_windows(log, BEGINS_S, WINDOW_S, restarts),
            'late_steps': late_steps(log), 'publication_gap': publication_gaps(log, kills_s),
            'processes': {}, 'watchdog': {'command_timeout_s': 0.02, 'measured': 0,
                                          'kill_to_zero_ms': [], 'silent_to_zero_ms': []}}


def _timing_verdicts(report: dict) -> dict[str, tuple[bool, str]]:
    verdicts = {criterion.split(' ')[0]: (passed, detail)
                for criterion, passed, detail in judge(report)}
    return {key: verdicts[key] for key in ('stale-command', 'steps', 'longest')}


def test_stale_shares_without_kills_are_loop_figures_stale_shares():
    log = _synthetic_log(late_answers=(0.0, 12.0, 40))
    windows = stale_windows(log, BEGINS_S, WINDOW_S, restart_intervals(log, []))
    for window in windows:
        expected = loop_figures(log, window['t_s'], WINDOW_S)['stale_share']
        assert window['stale_share'] == pytest.approx(expected)
        assert window['stale_share_counted'] == pytest.approx(expected)
        assert window['stale_share'] == pytest.approx(1 / 40, abs=1e-3)
        assert window['excluded_steps'] == 0 and 1990 <= window['steps'] <= 2001


def test_a_restart_is_left_out_of_the_stale_share_of_its_windows():
    kill_s = 6.0001
    log = _synthetic_log(kill_s=kill_s)
    kill_at = START_S + kill_s
    (restart,) = restart_intervals(log, [kill_at])
    # Not the old controller's answer in flight at the kill (0.3 ms after it): the new one's.
    assert restart['resume_s'] == pytest.approx(kill_at + 1.5, abs=2e-3)
    assert restart['resume_s'] == log['command_s'][log['command_s'] > kill_at + 1e-3][0]
    windows = {w['t_s']: w for w in stale_windows(log, BEGINS_S, WINDOW_S, [restart])}
    # The silence: steps 6.0001..7 s in the window from 5 s, 7..7.5 s in the one from 7 s.
    assert windows[5.0]['stale_share'] == pytest.approx(0.5, abs=0.01)
    assert windows[7.0]['stale_share'] == pytest.approx(0.25, abs=0.01)
    assert windows[5.0]['excluded_steps'] + windows[7.0]['excluded_steps'] == \
        pytest.approx(1500, abs=3)
    assert all(w['stale_share_counted'] == 0.0 for w in windows.values())
    assert windows[5.0]['excluded_stale_steps'] == windows[5.0]['stale_steps']
    assert windows[1.0]['excluded_steps'] == windows[9.0]['excluded_steps'] == 0
    passed, detail = _timing_verdicts(_timing_report(log, [kill_at]))['stale-command']
    assert passed, detail
    # Without the exclusion the same run fails: the restart is what is left out.
    assert stale_windows(log, BEGINS_S, WINDOW_S, [])[0]['stale_share_counted'] == 0.0
    assert max(w['stale_share_counted']
               for w in stale_windows(log, BEGINS_S, WINDOW_S, [])) > STALE_LIMIT


def test_the_stale_verdict_fails_on_the_worst_window_and_names_it():
    kill_s = START_S + 6.0001
    passing = _synthetic_log(kill_s=6.0001, late_answers=(9.0, 11.0, 100))    # 1 %
    passed, _detail = _timing_verdicts(_timing_report(passing, [kill_s]))['stale-command']
    assert passed
    failing = _synthetic_log(kill_s=6.0001, late_answers=(9.0, 11.0, 30))     # 3.3 %
    passed, detail = _timing_verdicts(_timing_report(failing, [kill_s]))['stale-command']
    assert not passed
    assert detail.startswith('worst window at 9 s: 3.3')


def test_a_window_without_counted_steps_fails_the_stale_verdict():
    log = _synthetic_log(kill_s=4.9, silent_s=2.5)                 # silent over 5..7 s
    report = _timing_report(log, [START_S + 4.9])
    assert np.isnan(report['windows'][2]['stale_share_counted'])
    passed, detail = _timing_verdicts(report)['stale-command']
    assert not passed and '1 window(s) without counted steps' in detail


def test_late_steps_count_each_catch_up_step_more_than_a_period_late():
    clean = late_steps(_synthetic_log())
    assert clean['late'] == 0 and clean['steps'] == 11000     # from the 1-s warm-up on
    one = late_steps(_synthetic_log(stalls_s=(5.0,)))
    assert one['late'] == 97 and one['max_lateness_ms'] == pytest.approx(49.25)
    assert one['late_share'] == pytest.approx(97 / 11000)
    assert _timing_verdicts(_timing_report(_synthetic_log(stalls_s=(5.0,)), []))['steps'][0]
    # A stall in the warm-up is not counted; two in the run are 1.76 % of the steps: FAIL.
    assert late_steps(_synthetic_log(stalls_s=(0.2,)))['late'] == 0
    two = _synthetic_log(stalls_s=(3.0, 8.0))
    assert late_steps(two)['late'] == 2 * 97 > LATE_LIMIT * late_steps(two)['steps']
    passed, detail = _timing_verdicts(_timing_report(two, []))['steps']
    assert not passed and detail.startswith('194 of 11000 steps (1.76 %)')


def test_publication_gaps_overall_and_after_each_kill():
    kill_s = START_S + 6.0001
    clean = publication_gaps(_synthetic_log(kill_s=6.0001), [kill_s])
    assert clean['max_ms'] == pytest.approx(1.0) and clean['after_kill_max_ms'] == \
        [pytest.approx(1.0)]
    log = _synthetic_log(stalls_s=(7.0, 9.0), kill_s=6.0001)
    log['publish_s'][log['publish_s'] > START_S + 9.5] += 0.12        # one 120-ms gap
    gaps = publication_gaps(log, [kill_s, START_S + 4.0])
    assert gaps['max_ms'] == pytest.approx(120.0 + 1.0)
    assert gaps['at_s'] == pytest.approx(9.5 + 0.12, abs=2e-3)
    assert gaps['after_kill_max_ms'] == [pytest.approx(1e3 * STALL_S), pytest.approx(1.0)]
    passed, detail = _timing_verdicts(_timing_report(log, [kill_s]))['longest']
    assert not passed and detail.startswith('121.0 ms (at 9.6 s)')
    stalled = _synthetic_log(stalls_s=(7.0,))
    assert 1e3 * STALL_S < 1e3 * GAP_LIMIT_S
    assert _timing_verdicts(_timing_report(stalled, []))['longest'][0]


def test_judge_fails_the_timing_verdicts_without_timing_figures():
    report = _timing_report(_synthetic_log(), [])
    for key in ('windows', 'late_steps', 'publication_gap'):
        del report[key]
    verdicts = _timing_verdicts(report)
    assert not any(passed for passed, _detail in verdicts.values())


def test_late_steps_of_a_window_count_only_the_steps_due_in_it():
    two = _synthetic_log(stalls_s=(3.0, 8.0))
    assert late_steps(two, 1.0, 5.0)['late'] == 97 and late_steps(two, 1.0, 5.0)['steps'] == 4000
    assert late_steps(two, 5.0, 7.0)['late'] == 0
    assert late_steps(two, 7.0, 12.0)['late'] == 97


def test_machine_windows_split_the_cpus_into_graph_others_and_steal():
    # Two CPUs; samples every 5 s. Every process together 1.2 CPU-s/s, of which the graph's
    # plant 0.5 and controller 0.3 (the controller's samples end at 30 s, as at a kill);
    # the hypervisor takes 10 of the 200 ticks/s.
    tick_s = 100
    t_s = np.arange(0.0, 61.0, 5.0)
    machine = [[t, 2 * tick_s * t, 0.8 * tick_s * t, 0.1 * tick_s * t, 1.2 * t] for t in t_s]
    samples = {'plant_sim': [[t, 90.0, 17, 1.0, 0.5 * t] for t in t_s],
               'force_controller_0': [[t, 90.0, 17, 1.0, 0.3 * t] for t in t_s[t_s <= 30.0]],
               'old_sample_rows': [[t, 90.0, 17] for t in t_s]}      # no CPU column: left out
    first, killed, outside = soak_analysis.machine_windows(machine, samples, [0.0, 25.0, 45.0],
                                                           20.0, cpus=2)
    assert first['graph_share'] == pytest.approx(0.4)            # 0.8 of 2 CPUs
    assert first['others_share'] == pytest.approx(0.2)           # (1.2 - 0.8) of 2
    assert first['machine_steal_share'] == pytest.approx(0.05)
    # The controller counts up to its last sample only; the rest is "others" then.
    assert killed['graph_share'] == pytest.approx((0.5 * 20 + 0.3 * 5) / 40)
    assert killed['others_share'] == pytest.approx(0.6 - killed['graph_share'])
    assert all(np.isnan(value) for value in outside.values())    # past the last sample
    # A record without the machine's process time (an older soak): others unknown.
    older = soak_analysis.machine_windows([row[:4] for row in machine], samples, [0.0], 20.0,
                                          cpus=2)[0]
    assert np.isnan(older['others_share']) and older['graph_share'] == pytest.approx(0.4)


def test_steal_vs_stale_groups_the_windows_by_what_the_hypervisor_took():
    windows = [{'machine_steal_share': steal, 'stale_share_counted': stale}
               for steal, stale in ((0.0, 0.002), (0.0004, 0.004), (0.001, 0.01),
                                    (0.003, 0.03), (0.0007, 0.005))]
    windows.append({'stale_share_counted': 0.5})                 # no steal figure: left out
    figures = soak_analysis.steal_vs_stale(windows)
    assert figures['low'] == {'windows': 2, 'worst_stale_share': 0.004,
                              'median_stale_share': pytest.approx(0.003)}
    assert figures['high'] == {'windows': 2, 'worst_stale_share': 0.03,
                               'median_stale_share': pytest.approx(0.02)}
    assert figures['correlation'] > 0.9
    assert soak_analysis.steal_vs_stale(windows[:2]) is None       # too few windows


def test_others_is_unknown_where_a_plain_sum_of_the_machine_dropped():
    # An older record summed the processes alive: a process ending at 22 s took 30 CPU-s.
    tick_s = 100
    t_s = np.arange(0.0, 61.0, 5.0)
    machine = [[t, 2 * tick_s * t, 0.8 * tick_s * t, 0.0, 1.2 * t - (30.0 if t > 22 else 0.0)]
               for t in t_s]
    samples = {'plant_sim': [[t, 90.0, 17, 1.0, 0.5 * t] for t in t_s]}
    before, across, after = soak_analysis.machine_windows(machine, samples, [0.0, 15.0, 30.0],
                                                          10.0, cpus=2)
    assert before['others_share'] == pytest.approx((1.2 - 0.5) / 2)
    assert np.isnan(across['others_share']) and across['graph_share'] == pytest.approx(0.25)
    assert after['others_share'] == pytest.approx((1.2 - 0.5) / 2)


def test_all_processes_cpu_never_decreases_and_counts_this_process():
    from bench.graph import AllProcessesCpu

    counter = AllProcessesCpu()
    assert counter.sample() == 0.0
    deadline = time.process_time() + 0.3
    while time.process_time() < deadline:     # 0.3 s of this process's CPU
        pass
    assert counter.sample() >= 0.25
