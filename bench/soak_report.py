"""The soak's summary, plot and output files (``python -m bench.soak``): from the report of
:mod:`bench.soak_analysis` and its verdicts to ``soak.json``, ``soak.txt`` and ``soak.png``.
"""

from __future__ import annotations

import json
import statistics
from pathlib import Path

import numpy as np
from hydraulic_common.core.atomic_file import write_atomically
from hydraulic_common.core.plotting import headless_pyplot
from hydraulic_common.core.topics import VALVE_COMMAND, recorded

from bench.soak_analysis import (OUTAGE_SAMPLES, STALE_LIMIT, STALL_WINDOW_S, STEAL_HIGH,
                                 STEAL_LOW, WATCHDOG_MARGIN_S, judge)

__all__ = ['format_summary', 'plot_report', 'write_outputs']


# The per-window columns of the plant's late steps and of the machine (bench.soak_analysis.
# machine_windows); shares of all CPUs.
_WINDOW_EXTRA_HEAD = '   late %   graph %   others %   steal %'
_WINDOW_EXTRA_NOTE = ('late: plant steps more than one period late; graph / others / steal: '
                      'share of all CPUs used by the graph\'s processes, by every other '
                      'process, taken by the hypervisor')


def _window_extra(window: dict) -> str:
    def percent(key: str, width: int) -> str:
        value = window.get(key, float('nan'))
        return f'{100 * value:{width}.2f}' if np.isfinite(value) else f'{"-":>{width}s}'

    if 'late_share' not in window:
        return ''
    return (f'   {percent("late_share", 6)}   {percent("graph_share", 7)}   '
            f'{percent("others_share", 8)}   {percent("machine_steal_share", 7)}')


def format_summary(report: dict, verdicts: list[tuple[str, bool, str]]) -> str:
    settings = report['settings']
    lines = [f'soak: {settings["duration_s"]:g} s, {len(report["kills"])} controller kills '
             f'(every {settings["kill_period_s"]:g} s), load after '
             f'{report["machine"]["load_after"]:.2f}',
             '', 'process            RSS first..last MB   growth   fds first..last']
    for name, entry in report['processes'].items():
        growth = entry.get('rss_growth')
        raw = (f' (raw {100 * entry["rss_growth_raw"]:+.2f} %, timing log '
               f'{entry["timing_log_mb"]:.1f} MB)' if 'rss_growth_raw' in entry else '')
        anonymous = (f', anonymous {entry["anonymous_growth_mb"]:+.2f} MB'
                     if 'anonymous_growth_mb' in entry else '')
        lines.append(f'{name:18s} {entry["rss_mb"][0]:7.1f}..{entry["rss_mb"][-1]:7.1f}   '
                     + (f'{100 * growth:+6.2f} %' if growth is not None else '     -  ')
                     + f'   {entry["fds"][0]}..{entry["fds"][-1]}{raw}{anonymous}')
    windows = report['windows']
    if windows:
        rates = [w['rate_ratio'] for w in windows]
        stale = [w['stale_share'] for w in windows]
        lines += ['', f'{len(windows)} windows of {settings["window_s"]:g} s: rate / 1000 Hz '
                  f'min {min(rates):.4f} median {statistics.median(rates):.4f}; stale share '
                  f'median {100 * statistics.median(stale):.2f} % max {100 * max(stale):.2f} %']
        if all('stale_share_counted' in w for w in windows):
            lines += ['', 'window from [s]   rate   stale %   stale % restarts left out   '
                      'restart steps' + _WINDOW_EXTRA_HEAD]
            lines += [f'{w["t_s"]:14.0f}  {w["rate_ratio"]:6.4f}  {100 * w["stale_share"]:7.2f}'
                      f'   {100 * w["stale_share_counted"]:25.2f}   {w["excluded_steps"]:13d}'
                      + _window_extra(w) for w in windows]
            if any('graph_share' in w for w in windows):
                lines.append(_WINDOW_EXTRA_NOTE)
            lines.append('')
    steal = report.get('steal_vs_stale')
    if steal:
        def group(entry: dict, label: str) -> str:
            if not entry['windows']:
                return f'none {label}'
            return (f'{entry["windows"]} {label}: worst {100 * entry["worst_stale_share"]:.2f} '
                    f'%, median {100 * entry["median_stale_share"]:.2f} %')

        lines.append(f'stale share per window against the hypervisor\'s steal: r = '
                     f'{steal["correlation"]:.2f}; '
                     + group(steal['low'], f'windows with steal under {100 * STEAL_LOW:g} %')
                     + '; ' + group(steal['high'], f'with {100 * STEAL_HIGH:g} % or more'))
    late = report.get('late_steps')
    if late:
        lines.append(f'steps more than one period late: {late["late"]} of {late["steps"]} '
                     f'({100 * late["late_share"]:.2f} %), latest {late["max_lateness_ms"]:.1f} ms')
    gap = report.get('publication_gap')
    if gap:
        lines.append(f'longest gap between two sample publications: {gap["max_ms"]:.1f} ms (at '
                     f'{gap["at_s"]:.1f} s); within {gap["after_kill_s"]:g} s of each kill [ms]: '
                     + (', '.join(f'{v:.1f}' for v in gap['after_kill_max_ms']) or '-'))
    dog = report['watchdog']
    if dog['kill_to_zero_ms']:
        lines.append('kill -> 0 A [ms]: ' + ', '.join(f'{v:.2f}' for v in dog['kill_to_zero_ms'])
                     + '; silent -> 0 A [ms]: '
                     + ', '.join(f'{v:.2f}' for v in dog['silent_to_zero_ms']))
    if dog.get('kill_to_first_command_ms'):
        lines.append("kill -> the restarted controller's first command at the plant [ms]: "
                     + ', '.join(f'{v:.0f}' for v in dog['kill_to_first_command_ms']))
    if dog.get('loop_stall_ms'):
        lines.append(f'longest pause of the plant loop within {STALL_WINDOW_S:g} s of each kill '
                     '[ms]: ' + ', '.join(f'{v:.1f}' for v in dog['loop_stall_ms']))
    lag = report.get('recorder_lag')
    if lag:
        worst = int(np.argmax(lag['max_ms']))
        lines.append(f'recorder behind the plant (bag receive time - stamp, /actuator_state): '
                     f'median {lag["overall_median_ms"]:.2f} ms, p99 '
                     f'{lag["overall_p99_ms"]:.1f} ms, max {lag["overall_max_ms"]:.0f} ms '
                     f'(at {lag["t_s"][worst]:.0f} s)')
    lines.append('messages lost: ' + ', '.join(
        f'{topic} {entry["lost"]}/{entry["expected"]}'
        + (f' ({entry["duplicated"]} recorded twice)' if entry.get('duplicated') else '')
        + (f' ({entry["before_recorder_matched"]} sent by a new controller before the '
           f'recorder had matched it)' if entry.get('before_recorder_matched') else '')
        for topic, entry in report.get('lost', {}).items()))
    commands = report.get('bag', {}).get(recorded(VALVE_COMMAND))
    if commands:
        lines.append(f'controller outages (no answer to > {OUTAGE_SAMPLES} published samples): '
                     f'{commands["outages"]}, {commands["outages_at_kills"]} of them at a kill')
    plant = report['plant']
    lines.append(f'plant: {plant["watchdog_trips"]:.0f} watchdog trips, '
                 f'{plant["samples_skipped"]:.0f} samples skipped, {plant["overruns"]:.0f} '
                 f'overruns')
    lines.append('')
    lines += [f'{"PASS" if passed else "FAIL"}  {criterion}: {detail}'
              for criterion, passed, detail in verdicts]
    return '\n'.join(lines)


def plot_report(report: dict, path: Path) -> Path:
    """RSS and fds per process over time, rate and stale share per window, kill -> 0 A."""
    plt = headless_pyplot()

    figure, axes = plt.subplots(5, 1, figsize=(9, 13), constrained_layout=True)
    for name, entry in report['processes'].items():
        axes[0].plot(np.asarray(entry['t_s']) / 60, entry['rss_mb'], label=name)
        if 'rss_net_mb' in entry:
            axes[0].plot(np.asarray(entry['t_s']) / 60, entry['rss_net_mb'], 'k--', lw=1,
                         label=f'{name} net of its timing log')
        axes[1].plot(np.asarray(entry['t_s']) / 60, entry['fds'], label=name)
    for ax, label in ((axes[0], 'RSS [MB]'), (axes[1], 'open fds')):
        ax.set_ylabel(label)
        ax.legend(fontsize=7, ncol=2)
    windows = report['windows']
    t_min = np.asarray([w['t_s'] for w in windows]) / 60
    axes[2].plot(t_min, [w['rate_ratio'] for w in windows], 'o-', label='rate / 1000 Hz')
    stale = axes[2].twinx()
    stale.plot(t_min, [100 * w['stale_share'] for w in windows], 's-', color='tab:red',
               label='stale share')
    if windows and all('stale_share_counted' in w for w in windows):
        stale.plot(t_min, [100 * w['stale_share_counted'] for w in windows], 'x--',
                   color='tab:red', label='stale share, restarts left out')
        stale.axhline(100 * STALE_LIMIT, color='tab:red', lw=0.8, ls=':')
        stale.legend(fontsize=7, loc='upper right')
    axes[2].set_ylabel('rate / 1000 Hz')
    stale.set_ylabel('stale-command steps [%]', color='tab:red')
    lag = report.get('recorder_lag') or {}
    if lag:
        t_lag = np.asarray(lag['t_s']) / 60
        axes[3].semilogy(t_lag, np.maximum(lag['max_ms'], 1e-2),
                         label=f'max per {lag["bin_s"]:g} s')
        axes[3].semilogy(t_lag, np.maximum(lag['median_ms'], 1e-2), label='median')
        axes[3].legend(fontsize=7)
    axes[3].set_ylabel('recorder behind [ms]')
    for kill in report['kills']:
        for ax in axes[:4]:
            ax.axvline(kill['t_s'] / 60, color='grey', lw=0.8, ls=':')
    axes[3].set_xlabel('time [min] (dotted: controller kills)')
    dog = report['watchdog']
    kills = np.arange(1, len(dog['kill_to_zero_ms']) + 1)
    axes[4].bar(kills - 0.2, dog['kill_to_zero_ms'], width=0.4, label='kill -> 0 A')
    stalls = dog.get('loop_stall_ms', [])
    if len(stalls) == len(kills):
        axes[4].bar(kills + 0.2, stalls, width=0.4, color='tab:grey',
                    label=f'longest plant loop pause within {STALL_WINDOW_S:g} s')
    axes[4].axhline(1e3 * dog['command_timeout_s'], color='k', ls='--',
                    label='command_timeout_s')
    axes[4].axhline(1e3 * (dog['command_timeout_s'] + WATCHDOG_MARGIN_S), color='tab:red',
                    ls=':', label='limit of the median')
    axes[4].set_xticks(kills)
    axes[4].set_xlabel('kill')
    axes[4].set_ylabel('[ms]')
    axes[4].legend(fontsize=7)
    figure.suptitle(f'soak: {report["settings"]["duration_s"]:g} s, '
                    f'{len(report["kills"])} controller kills')
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=80)
    plt.close(figure)
    return path


def write_outputs(report: dict, out_dir: Path) -> tuple[str, bool]:
    verdicts = judge(report)
    summary = format_summary(report, verdicts)
    report['verdicts'] = [{'criterion': c, 'passed': p, 'detail': d} for c, p, d in verdicts]
    write_atomically(out_dir / 'soak.json', json.dumps(report, indent=1) + '\n')
    write_atomically(out_dir / 'soak.txt', summary + '\n')
    plot_report(report, out_dir / 'soak.png')
    return summary, all(passed for _c, passed, _d in verdicts)


