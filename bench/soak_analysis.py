"""The soak's analysis and verdicts (``python -m bench.soak``): from a run's raw record
(:data:`RAW_FILE`), the plant's timing log and the bag to the report and its verdicts
(:func:`judge`). The run itself is :mod:`bench.soak`; the summary, the plot and the files
are :mod:`bench.soak_report`.

(Just over 500 lines: one concept, a run's record made into its report and judged. The report's
layout - the keys the figures write and :func:`judge` reads - is defined by this module alone
(:mod:`bench.soak_report` only reads it), and every figure (from the timing log, the ``/proc``
samples or the bag) is already a small function of its own that :func:`analyse` composes;
splitting figures from verdicts, or the figures by source, would spread that layout over
several modules. The jobs that did stand apart, the run and the output, left when
``bench/soak.py`` was split in three.)
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from hydraulic_common.core.topics import ACTUATOR_STATE, PLANT_STATUS, VALVE_COMMAND, recorded

from bench.graph import (RECORDED_TOPICS, WARMUP_S, load_timing,
                         watchdog_times)
from bench.stats import loop_figures

__all__ = ['SoakSettings', 'analyse', 'judge',
           'RSS_GROWTH_LIMIT', 'WATCHDOG_MARGIN_S', 'STALE_LIMIT', 'LATE_LIMIT', 'GAP_LIMIT_S',
           'RAW_FILE', 'TIMING_LOG_BYTES_PER_MS', 'restart_intervals', 'stale_windows',
           'machine_windows', 'steal_vs_stale',
           'late_steps', 'publication_gaps']


RSS_GROWTH_LIMIT = 0.05        # [-] RSS growth after the settling time that fails the soak
WATCHDOG_MARGIN_S = 0.005      # [s] median kill -> 0 A may exceed command_timeout_s by this
STALE_LIMIT = 0.02             # [-] stale-command steps per window (restarts left out)
LATE_LIMIT = 0.01              # [-] steps taken more than one period after their due time
#: [s] The longest gap between two successive sample publications the soak accepts: well above
#: the VM's own 1-35 ms vCPU stalls, which the project cannot remove, and an order of magnitude
#: below the 1-s middleware stalls the loopback-UDP profile removed.
GAP_LIMIT_S = 0.1
#: StepTimingLog appends per ms: publish (8 + 8), step (8 + 8 + 1), command (8 + 8) bytes.
TIMING_LOG_BYTES_PER_MS = 49
RAW_FILE = 'soak_raw.json'


@dataclass(frozen=True)
class SoakSettings:
    duration_s: float = 1800.0        # [s] realtime run of the plant after the warm-up
    kill_period_s: float = 300.0      # [s] between controller kills
    sample_period_s: float = 5.0      # [s] between /proc samples
    progress_period_s: float = 30.0   # [s] between progress lines
    window_s: float = 30.0            # [s] windows of the rate and stale-share figures
    settle_s: float = 60.0            # [s] of each process left out of its RSS growth
    command_timeout_s: float = 0.02   # [s] the plant's watchdog
    #: SCHED_FIFO priority of plant_sim and the controllers (0: normal scheduling); the
    #: recorder runs at normal priority: the rig layout of docs/safety.md.
    realtime_priority: int = 50
    #: 1: plant_sim and the controllers on CPUs of their own (``HYDRAULIC_CPU_AFFINITY``, the
    #: first two CPUs); 0 (the rig layout of docs/safety.md): where the kernel puts them.
    pin_cpus: int = 0

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if name == 'realtime_priority':
                if not (isinstance(value, int) and 0 <= value <= 99):
                    raise ValueError(f'realtime_priority must be 0..99, got {value!r}')
                continue
            if name == 'pin_cpus':
                if value not in (0, 1):
                    raise ValueError(f'pin_cpus must be 0 or 1, got {value!r}')
                continue
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a positive number, got {value!r}')
        if self.settle_s >= self.duration_s:
            raise ValueError(f'settle_s ({self.settle_s:g}) must be shorter than duration_s '
                             f'({self.duration_s:g})')



def _progress(text: str) -> None:
    print(f'[soak {time.strftime("%H:%M:%S")}] {text}', file=sys.stderr, flush=True)


def analyse(out_dir: Path, raw: dict) -> dict:
    """The report of a run from its raw record (:data:`RAW_FILE`), timing log and bag."""
    _progress('analysing the timing log and the bag')
    settings = SoakSettings(**raw['settings'])
    kills = raw['kills']
    log = load_timing(out_dir / 'plant_timing.npz')
    kills_s = [kill['monotonic_s'] for kill in kills]
    restarts = restart_intervals(log, kills_s)
    report = {
        'settings': raw['settings'],
        'machine': raw['machine'],
        'kills': kills,
        'progress': raw['progress'],
        'processes': _process_figures(raw['samples'], log, raw['started_s'], settings.settle_s),
        'windows': _window_figures(log, settings, restarts, raw),
        'watchdog': {'command_timeout_s': settings.command_timeout_s,
                     **watchdog_times(log, kills_s),
                     'loop_stall_ms': _stalls_after(log, kills),
                     'kill_to_first_command_ms': [
                         1e3 * (r['resume_s'] - r['kill_s']) if r['resume_s'] is not None
                         else float('nan') for r in restarts]},
        'late_steps': late_steps(log),
        'publication_gap': publication_gaps(log, kills_s),
        'plant': {'watchdog_trips': float(log['watchdog_trips']),
                  'samples_skipped': float(log['samples_skipped']),
                  'overruns': float(log['overruns'])},
    }
    report['steal_vs_stale'] = steal_vs_stale(report['windows'])
    report.update(_bag_figures(out_dir / 'bag', log, kills))
    report['recorder_lag'] = _recorder_lag(out_dir / 'bag', raw, settings.sample_period_s)
    return report


STALL_WINDOW_S = 2.0   # [s] after a kill in which the plant loop's longest pause is reported


def _stalls_after(log: dict[str, np.ndarray], kills: list[dict]) -> list[float]:
    """Per kill: the longest interval [ms] between two successive steps of the plant's loop
    in the :data:`STALL_WINDOW_S` after it (a loop that stops - blocked in a call - delays
    the watchdog's 0 A in wall time although it holds it after ``command_timeout_s`` of
    simulated time)."""
    step_s = np.asarray(log['step_s'], float)
    stalls = []
    for kill in kills:
        begin, end = np.searchsorted(step_s, [kill['monotonic_s'],
                                              kill['monotonic_s'] + STALL_WINDOW_S])
        window = step_s[max(0, begin - 1):end + 1]
        stalls.append(1e3 * float(np.diff(window).max()) if window.size >= 2 else float('nan'))
    return stalls


def _first_publications(log: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Sequence numbers and times of each sample's first publication, in sequence order."""
    sequence, first = np.unique(np.asarray(log['publish_sequence'], np.int64),
                                return_index=True)
    return sequence, np.asarray(log['publish_s'], float)[first]


def restart_intervals(log: dict[str, np.ndarray], kills_s: list[float]) -> list[dict]:
    """Per kill (monotonic times ``kills_s``): ``kill_s`` and ``resume_s``, the arrival at the
    plant of the restarted controller's first command, taken as the first command that arrived
    after the first step after the kill that the watchdog held at 0 (the old controller's
    commands still in flight at the kill arrive before that: the watchdog trips only after
    ``command_timeout_s`` without one; without a watchdog step, the first command after the
    kill). ``resume_s`` is None when no command arrived after it: nothing is left out then."""
    command_s = np.sort(np.asarray(log['command_s'], float))
    step_s = np.asarray(log['step_s'], float)
    held = np.asarray(log['step_watchdog']).astype(bool)
    intervals = []
    for kill_s in kills_s:
        zero = step_s[(step_s > kill_s) & held]
        silent_s = float(zero[0]) if zero.size else float(kill_s)
        after = command_s[command_s > silent_s]
        intervals.append({'kill_s': float(kill_s),
                          'resume_s': float(after[0]) if after.size else None})
    return intervals


def stale_windows(log: dict[str, np.ndarray], begins_s: list[float], window_s: float,
                  restarts: list[dict]) -> list[dict]:
    """Per window (``begins_s`` after the plant's ``start_s``, ``window_s`` long; a sample is
    in it when its first publication is, as in :func:`bench.stats.loop_figures`): the steps,
    the stale ones (step k -> k+1 is stale when no answer to sample k had arrived when it took
    its commands, see :mod:`bench.stats`), and the same with the steps of each restart left
    out - those that took their commands after a kill and no later than the restarted
    controller's first command arrived (``restarts``: :func:`restart_intervals`; an interval
    without ``resume_s`` leaves nothing out). ``stale_share`` counts every step,
    ``stale_share_counted`` (judged against :data:`STALE_LIMIT`) only those not left out;
    nan without steps."""
    start_s = float(log['start_s'])
    sequence, publish_s = _first_publications(log)
    command_sequence = np.asarray(log['command_sequence'], np.int64)
    answered, answer_first = np.unique(command_sequence, return_index=True)
    answer_s = np.full(sequence.size, np.inf)
    if answered.size:
        where = np.minimum(np.searchsorted(answered, sequence), answered.size - 1)
        hit = answered[where] == sequence
        answer_s[hit] = np.asarray(log['command_s'], float)[answer_first][where[hit]]
    step_index = np.asarray(log['step_index'], np.int64)
    step_at = np.full(sequence.size, np.nan)
    if step_index.size:
        where = np.minimum(np.searchsorted(step_index, sequence), step_index.size - 1)
        hit = step_index[where] == sequence
        step_at[hit] = np.asarray(log['step_s'], float)[where[hit]]
    stepped = np.isfinite(step_at)        # the last sample of a run has no step after it
    stale = stepped & ~(answer_s <= step_at)
    excluded = np.zeros(sequence.size, bool)
    for restart in restarts:
        if restart.get('resume_s') is not None:
            excluded |= (step_at > restart['kill_s']) & (step_at <= restart['resume_s'])
    figures = []
    for begin_s in begins_s:
        inside = stepped & (publish_s >= start_s + begin_s) & (publish_s <= start_s + begin_s
                                                                 + window_s)
        steps, stale_steps = int(inside.sum()), int((inside & stale).sum())
        counted = inside & ~excluded
        counted_steps, counted_stale = int(counted.sum()), int((counted & stale).sum())
        figures.append({
            't_s': float(begin_s), 'steps': steps, 'stale_steps': stale_steps,
            'excluded_steps': steps - counted_steps,
            'excluded_stale_steps': stale_steps - counted_stale,
            'stale_share': stale_steps / steps if steps else float('nan'),
            'stale_share_counted': (counted_stale / counted_steps if counted_steps
                                    else float('nan'))})
    return figures


def late_steps(log: dict[str, np.ndarray], from_s: float = WARMUP_S,
               until_s: float = float('inf')) -> dict:
    """Steps the plant took more than one period late, from ``from_s`` after its ``start_s``.

    Step k -> k+1 is due at ``start_s + (k + 1) * period_s`` (the absolute schedule of
    :mod:`hydraulic_plant_sim.core.realtime_schedule`; sample k+1 is published right after the
    step); it is *late* when it took its commands (``step_s``) more than ``period_s`` after
    that. Every step counts, those of samples simulated without being published as well; the
    samples a catch-up publishes back to back after a stall are each late - that is intended.
    Counted: the steps due at or after ``start_s + from_s`` and before ``start_s + until_s``
    (a window). Returns the steps, the late ones,
    their share (nan without steps) and the largest lateness [ms]."""
    period_s, start_s = float(log['period_s']), float(log['start_s'])
    step_index = np.asarray(log['step_index'], np.int64)
    lateness_s = np.asarray(log['step_s'], float) - (start_s + (step_index + 1) * period_s)
    due_s = (step_index + 1) * period_s
    lateness_s = lateness_s[(due_s >= from_s - 1e-12) & (due_s < until_s - 1e-12)]
    late = int(np.count_nonzero(lateness_s > period_s))
    return {'steps': int(lateness_s.size), 'late': late,
            'late_share': late / lateness_s.size if lateness_s.size else float('nan'),
            'max_lateness_ms': 1e3 * float(lateness_s.max()) if lateness_s.size
            else float('nan')}


def publication_gaps(log: dict[str, np.ndarray], kills_s: list[float],
                     from_s: float = WARMUP_S, after_kill_s: float = STALL_WINDOW_S) -> dict:
    """The plant's longest gap between two successive sample publications (``publish_s``, in
    time order; a gap counts when it ends at or after ``start_s + from_s``): overall, where it
    ended (``at_s``, after ``start_s``), and per kill the longest of those overlapping the
    ``after_kill_s`` after it, the one spanning the kill included ([ms]; nan without one)."""
    start_s = float(log['start_s'])
    publish_s = np.sort(np.asarray(log['publish_s'], float))
    gaps_s = np.diff(publish_s)
    ends_s = publish_s[1:]
    counted = ends_s >= start_s + from_s
    if counted.any():
        worst = int(np.argmax(np.where(counted, gaps_s, -np.inf)))
        overall_ms, at_s = 1e3 * float(gaps_s[worst]), float(ends_s[worst] - start_s)
    else:
        overall_ms, at_s = float('nan'), float('nan')
    per_kill = []
    for kill_s in kills_s:
        near = (ends_s > kill_s) & (publish_s[:-1] <= kill_s + after_kill_s)
        per_kill.append(1e3 * float(gaps_s[near].max()) if near.any() else float('nan'))
    return {'max_ms': overall_ms, 'at_s': at_s, 'after_kill_s': after_kill_s,
            'after_kill_max_ms': per_kill}


def _recorder_lag(bag_path: Path, raw: dict, bin_s: float) -> dict:
    """How far the recorder ran behind the plant: per ``bin_s`` of the run, the median and
    largest (receive time in the bag - the sample's stamp) of ``/actuator_state`` [ms]; both
    are the system clock in realtime. Empty if the bag cannot be read (reported elsewhere)."""
    from hydraulic_recording.bag import BagError, read_bag_columns

    try:
        columns = read_bag_columns(bag_path, {recorded(ACTUATOR_STATE): None}, {
            recorded(ACTUATOR_STATE): ('header.stamp.sec', 'header.stamp.nanosec')})
    except BagError:
        return {}
    fields = columns.columns[recorded(ACTUATOR_STATE)]
    stamp_ns = (fields['header.stamp.sec'].astype(np.int64) * 1_000_000_000
                + fields['header.stamp.nanosec'].astype(np.int64))
    lag_ms = (columns.timestamps[recorded(ACTUATOR_STATE)] - stamp_ns) / 1e6
    offset_s = raw.get('wall_minus_monotonic_s')
    if offset_s is None:            # a raw record of an older soak: the first sample is t = 0
        t_s = (stamp_ns - stamp_ns[0]) / 1e9
    else:
        t_s = stamp_ns / 1e9 - offset_s - raw['started_s']
    bins = np.floor(t_s / bin_s).astype(np.int64)
    order = np.argsort(bins, kind='stable')
    starts = np.flatnonzero(np.diff(bins[order], prepend=bins[order][0] - 1))
    groups = np.split(lag_ms[order], starts[1:])
    return {'bin_s': bin_s, 't_s': (bins[order][starts] * bin_s).tolist(),
            'median_ms': [float(np.median(g)) for g in groups],
            'max_ms': [float(g.max()) for g in groups],
            'overall_median_ms': float(np.median(lag_ms)),
            'overall_p99_ms': float(np.percentile(lag_ms, 99)),
            'overall_max_ms': float(lag_ms.max())}


def _timing_log_mb(log: dict[str, np.ndarray], until_s: float) -> float:
    """Bytes [MB] the plant's timing log held at monotonic time ``until_s``."""
    count = sum(int(np.count_nonzero(log[key] <= until_s)) * size
                for key, size in (('publish_s', 16), ('step_s', 17), ('command_s', 16)))
    return count / 1e6


def _process_figures(samples: dict[str, list[list[float]]], log: dict[str, np.ndarray],
                     started_s: float, settle_s: float) -> dict[str, dict]:
    """Per process: its samples and the RSS growth from ``settle_s`` after its first sample to
    its last one (the plant's also net of its timing log)."""
    figures = {}
    for name, rows in samples.items():
        series = np.asarray(rows, float)
        entry: dict = {'t_s': series[:, 0].tolist(), 'rss_mb': series[:, 1].tolist(),
                       'fds': series[:, 2].astype(int).tolist()}
        if series.shape[1] > 3:
            entry['anonymous_mb'] = series[:, 3].tolist()
        settled = series[series[:, 0] >= series[0, 0] + settle_s]
        if settled.shape[0] >= 2:
            first, last = settled[0], settled[-1]
            entry['rss_growth'] = float((last[1] - first[1]) / first[1])
            entry['fd_growth'] = int(last[2] - first[2])
            if series.shape[1] > 3:
                entry['anonymous_growth_mb'] = float(last[3] - first[3])
            if name == 'plant_sim':
                entry['rss_net_mb'] = [rss - _timing_log_mb(log, started_s + t)
                                       for t, rss in series[:, :2].tolist()]
                held = [_timing_log_mb(log, started_s + t) for t in (first[0], last[0])]
                entry['rss_growth_raw'] = entry['rss_growth']
                entry['timing_log_mb'] = held[1] - held[0]
                entry['rss_growth'] = float((last[1] - held[1] - first[1] + held[0])
                                            / first[1])
        figures[name] = entry
    return figures


def _window_figures(log: dict[str, np.ndarray], settings: SoakSettings,
                    restarts: list[dict] = (), raw: dict | None = None) -> list[dict]:
    """Per ``window_s`` after the warm-up: :func:`bench.stats.loop_figures`' rate, stale,
    skipped and round-trip figures, :func:`stale_windows`' counts with the restarts left
    out, the plant's late steps (:func:`late_steps`) and, from ``raw``'s samples of the
    machine, :func:`machine_windows`' shares."""
    windows = []
    begin_s = WARMUP_S
    while begin_s + settings.window_s <= WARMUP_S + settings.duration_s + 1e-9:
        try:
            figures = loop_figures(log, begin_s, settings.window_s)
        except ValueError:               # the plant stopped within this window
            break
        windows.append({'t_s': begin_s, 'rate_ratio': figures['rate_ratio'],
                        'stale_share': figures['stale_share'],
                        'skipped_share': figures['skipped_share'],
                        'round_trip_p99_us': figures['round_trip_p99_us']})
        begin_s += settings.window_s
    stale = stale_windows(log, [w['t_s'] for w in windows], settings.window_s, list(restarts))
    for window, counts in zip(windows, stale):
        window.update({key: value for key, value in counts.items()
                       if key not in ('t_s', 'stale_share')})
        window['late_share'] = late_steps(log, window['t_s'],
                                          window['t_s'] + settings.window_s)['late_share']
    if raw is not None and raw.get('machine_samples'):
        offset_s = float(log['start_s']) - raw['started_s']    # plant's t = 0 in soak time
        shares = machine_windows(raw['machine_samples'], raw['samples'],
                                 [w['t_s'] + offset_s for w in windows], settings.window_s,
                                 int(raw['machine']['cpus']))
        for window, share in zip(windows, shares):
            window.update(share)
    return windows


def machine_windows(machine: list[list[float]], samples: dict[str, list[list[float]]],
                    begins_s: list[float], window_s: float, cpus: int) -> list[dict]:
    """What the machine did in each window (``begins_s`` on the soak's clock, ``window_s``
    long), from the soak's samples of ``/proc``, as shares of all ``cpus`` CPUs' time: used
    by the graph's processes (``graph_share``), by every other process, kernel threads
    included (``others_share``, from :class:`bench.graph.AllProcessesCpu`), and stolen by
    the hypervisor (``machine_steal_share``: the virtual CPUs did not run at all).
    Per-process times are the scheduler's (precise); ``/proc/stat``'s busy ticks are not
    used, they are sampled at the timer tick and miss much of a loop that sleeps in phase
    with it. Cumulative counters are interpolated linearly between samples
    (``sample_period_s`` apart), so a window's figures are exact to about one sample period
    at each end; a process that ends in a window counts up to its last sample. nan where the
    samples do not cover a window (or, for ``others_share``, in a record without the
    machine's process time, or where its plain sum of that time drops).
    """
    rows = np.asarray(machine, float)
    t_s, total, steal = rows[:, 0], rows[:, 1], rows[:, 3]
    everything = rows[:, 4] if rows.shape[1] > 4 else None
    cpu_series = [np.asarray(values, float) for values in samples.values()
                  if values and len(values[0]) > 4]
    sample_s = float(np.diff(t_s).max()) if t_s.size >= 2 else 0.0

    def change(times: np.ndarray, values: np.ndarray, begin_s: float, end_s: float) -> float:
        return float(np.diff(np.interp([begin_s, end_s], times, values))[0])

    unknown = dict.fromkeys(('graph_share', 'others_share', 'machine_steal_share'),
                            float('nan'))
    figures = []
    for begin_s in begins_s:
        end_s = begin_s + window_s
        ticks = change(t_s, total, begin_s, end_s) if t_s.size >= 2 else 0.0
        if begin_s < t_s[0] or end_s > t_s[-1] or ticks <= 0:
            figures.append(dict(unknown))
            continue
        capacity_s = cpus * window_s
        graph_s = sum(change(series[:, 0], series[:, 4], begin_s, end_s)
                      for series in cpu_series
                      if series[0, 0] <= end_s and series[-1, 0] >= begin_s)
        # A record whose machine time drops inside the window (a plain sum over the processes
        # alive, before bench.graph.AllProcessesCpu; a killed process took its time with it)
        # has no others figure there.
        span = (t_s >= begin_s - sample_s) & (t_s <= end_s + sample_s)
        others = (float('nan') if everything is None or np.any(np.diff(everything[span]) < 0)
                  else (change(t_s, everything, begin_s, end_s) - graph_s) / capacity_s)
        figures.append({'graph_share': graph_s / capacity_s, 'others_share': others,
                        'machine_steal_share': change(t_s, steal, begin_s, end_s) / ticks})
    return figures


STEAL_LOW = 0.0005      # [-] a window this little stolen from (0.05 % of all CPUs' time)
STEAL_HIGH = 0.001      # [-] and one with this much or more (0.1 %)


def steal_vs_stale(windows: list[dict]) -> dict | None:
    """How the stale share per window (restarts left out) goes with the hypervisor's steal:
    the correlation over the windows with both, and the worst and median stale share of the
    windows stolen from less than :data:`STEAL_LOW` and at least :data:`STEAL_HIGH`. None
    without steal figures (an older record) or with fewer than three windows."""
    pairs = np.asarray([(w['machine_steal_share'], w['stale_share_counted']) for w in windows
                        if np.isfinite(w.get('machine_steal_share', float('nan')))
                        and np.isfinite(w.get('stale_share_counted', float('nan')))], float)
    if pairs.shape[0] < 3:
        return None
    steal, stale = pairs.T

    def group(mask: np.ndarray) -> dict:
        return ({'windows': int(mask.sum()), 'worst_stale_share': float(stale[mask].max()),
                 'median_stale_share': float(np.median(stale[mask]))} if mask.any()
                else {'windows': 0})

    varies = np.ptp(steal) > 0 and np.ptp(stale) > 0
    return {'correlation': float(np.corrcoef(steal, stale)[0, 1]) if varies else float('nan'),
            'low': group(steal < STEAL_LOW), 'high': group(steal >= STEAL_HIGH)}


def _sequences(bag_path: Path, topic: str) -> tuple[np.ndarray, int]:
    """Sequence numbers of ``topic`` in the bag, in bag order (one topic at a time: a long
    soak's messages would not all fit in memory as objects), and how many messages are in it
    twice (the same sequence number and stamp: one message delivered twice; a controller's
    zero command on a stale sensor repeats the sample's number with a later stamp)."""
    from hydraulic_recording.bag import read_bag

    messages = read_bag(bag_path, [topic]).messages[topic]
    if topic == recorded(PLANT_STATUS):
        values = [m.step for m in messages]
    elif topic == recorded(ACTUATOR_STATE):
        values = [m.sequence for m in messages]
    else:
        values = [m.sensor_sequence for m in messages]
    keys = {(value, m.header.stamp.sec, m.header.stamp.nanosec)
            for value, m in zip(values, messages)}
    return np.asarray(values, np.int64), len(values) - len(keys)


OUTAGE_SAMPLES = 1000   # a gap over more samples than this in /valve_command: the controller's gone


def _gaps(sequence: np.ndarray, reference: np.ndarray, published: np.ndarray,
          kills_sequence: list[int]) -> dict[str, int]:
    """The gaps in ``sequence``: those over a sequence number in ``reference`` (what the plant
    published or received: a hole in the bag), the outages (over more than
    :data:`OUTAGE_SAMPLES` samples the plant ``published``) and those of them that span one of
    ``kills_sequence`` (the plant's latest sample at each kill)."""
    unique = np.unique(sequence)
    gaps = np.flatnonzero(np.diff(unique) > 1)

    def inside(values: np.ndarray) -> np.ndarray:
        return (np.searchsorted(values, unique[gaps + 1], 'left')
                - np.searchsorted(values, unique[gaps], 'right'))

    outages = gaps[inside(published) > OUTAGE_SAMPLES]
    at_kill = sum(1 for gap in outages
                  if any(unique[gap] <= k < unique[gap + 1] for k in kills_sequence))
    return {'gaps': int(gaps.size), 'holes': int(np.count_nonzero(inside(reference))),
            'outages': int(outages.size), 'outages_at_kills': int(at_kill)}


def _where_lost(missing: np.ndarray, sequence: np.ndarray,
                kills_sequence: list[int]) -> dict[str, int]:
    """How many of the ``missing`` answers belong to a controller's life (split at
    ``kills_sequence``) before the first of its answers in the bag (``sequence``): sent before
    the recorder had matched the new writer, which DDS does not deliver later (volatile)."""
    bounds = [-1, *kills_sequence, np.iinfo(np.int64).max]
    before = 0
    for low, high in zip(bounds[:-1], bounds[1:]):
        recorded = sequence[(sequence > low) & (sequence <= high)]
        first = recorded.min() if recorded.size else high
        before += int(np.count_nonzero((missing > low) & (missing < first)))
    return {'before_recorder_matched': before, 'after': int(missing.size - before)}


def _bag_figures(bag_path: Path, log: dict[str, np.ndarray], kills: list[dict]) -> dict:
    """Messages lost per topic, and the bag's validity."""
    from hydraulic_recording.bag import BagError

    published, first = np.unique(np.asarray(log['publish_sequence'], np.int64),
                                 return_index=True)
    published_s = np.asarray(log['publish_s'], float)[first]
    kills_sequence = [int(published[max(0, np.searchsorted(published_s, k['monotonic_s']) - 1)])
                      for k in kills]
    received = np.asarray(log['command_sequence'], np.int64)
    command_s = np.asarray(log['command_s'], float)
    # A kill may fall between a controller's command and its status: the last answer of each
    # controller's life has no status to expect.
    last_of_life = [received[command_s <= kill['monotonic_s']][-1:] for kill in kills]
    answered = np.unique(received)
    status_expected = np.setdiff1d(answered, np.concatenate(last_of_life or [[]]))
    expected = {recorded(ACTUATOR_STATE): published, recorded(VALVE_COMMAND): answered,
                '/force_controller/status': status_expected}
    lost: dict[str, dict[str, int]] = {}
    validity: dict = {'readable': True, 'problems': []}
    try:
        for topic in RECORDED_TOPICS:
            sequence, duplicated = _sequences(bag_path, topic)
            # Each message once: a publisher's history resent to the recorder twice would show.
            if duplicated:
                validity['problems'].append(f'{topic}: {duplicated} message(s) recorded twice')
            if topic == recorded(PLANT_STATUS):
                wanted = int(log['statuses_published'])
                lost[topic] = {'expected': wanted, 'written': int(sequence.size),
                               'lost': max(0, wanted - int(sequence.size)),
                               'duplicated': duplicated}
                continue
            missing = np.setdiff1d(expected[topic], sequence)
            lost[topic] = {'expected': int(expected[topic].size), 'written': int(sequence.size),
                           'lost': int(missing.size), 'duplicated': duplicated}
            if missing.size and topic != recorded(ACTUATOR_STATE):
                lost[topic].update(_where_lost(missing, sequence, kills_sequence))
            if topic == '/force_controller/status':
                continue
            gaps = _gaps(sequence, expected[topic], published,
                         kills_sequence if topic == recorded(VALVE_COMMAND) else [])
            validity[topic] = gaps
            # A hole within a controller's life, once the recorder had it: the bag is not
            # contiguous there (answers sent before it matched the writer are only 'lost').
            after = lost[topic].get('after', lost[topic]['lost'])
            if after:
                validity['problems'].append(f'{topic}: {after} message(s) the plant took '
                                            f'missing between kills')
    except BagError as error:
        validity['readable'] = False
        validity['problems'].append(str(error))
    counts_path = bag_path / 'recorder_counts.json'
    recorder_counts = json.loads(counts_path.read_text()) if counts_path.is_file() else None
    if recorder_counts is not None and recorder_counts.get('complete') is False:
        validity['problems'].append(f'{counts_path}: the recorder did not close the bag')
    validity['valid'] = validity['readable'] and not validity['problems']
    return {'lost': lost, 'bag': validity, 'recorder_counts': recorder_counts}


def judge(report: dict) -> list[tuple[str, bool, str]]:
    """(criterion, passed, detail) for each criterion of the module docstring."""
    verdicts = []
    lost = {topic: entry['lost'] for topic, entry in report.get('lost', {}).items()}
    verdicts.append(('0 messages lost', bool(lost) and not any(lost.values()),
                     ', '.join(f'{topic} {count}' for topic, count in lost.items())
                     or 'no bag figures'))
    growth = {name: entry['rss_growth'] for name, entry in report['processes'].items()
              if 'rss_growth' in entry}
    worst = max(growth, key=growth.get) if growth else None
    verdicts.append((f'RSS growth < {RSS_GROWTH_LIMIT:.0%} after the first '
                     f'{report["settings"]["settle_s"]:g} s',
                     bool(growth) and max(growth.values()) < RSS_GROWTH_LIMIT,
                     f'worst {worst} {100 * growth[worst]:+.2f} %' if worst
                     else 'no process ran long enough'))
    dog = report['watchdog']
    limit_ms = 1e3 * (dog['command_timeout_s'] + WATCHDOG_MARGIN_S)
    times = dog['kill_to_zero_ms']
    median = statistics.median(times) if times else float('nan')
    verdicts.append((f'median kill -> 0 A <= {limit_ms:g} ms',
                     bool(times and median <= limit_ms
                          and dog['measured'] == len(report['kills'])),
                     f'median {median:.2f} ms of {dog["measured"]}/{len(report["kills"])} kills'
                     + (f', max {max(times):.2f} ms' if times else '')))
    bag = report.get('bag', {'valid': False, 'problems': ['no bag figures']})
    verdicts.append(('bag valid', bool(bag['valid']), '; '.join(bag['problems']) or
                     'read_bag reads every topic; complete and contiguous between kills'))
    verdicts.append(_stale_verdict(report))
    late = report.get('late_steps')
    verdicts.append((f'steps more than one period late <= {LATE_LIMIT:.0%}',
                     bool(late) and late['steps'] > 0 and late['late_share'] <= LATE_LIMIT,
                     f'{late["late"]} of {late["steps"]} steps ({100 * late["late_share"]:.2f} '
                     f'%), latest {late["max_lateness_ms"]:.1f} ms' if late
                     else 'no timing figures'))
    gap = report.get('publication_gap')
    verdicts.append((f'longest publication gap <= {1e3 * GAP_LIMIT_S:g} ms',
                     bool(gap) and gap['max_ms'] <= 1e3 * GAP_LIMIT_S,
                     f'{gap["max_ms"]:.1f} ms (at {gap["at_s"]:.1f} s); within '
                     f'{gap["after_kill_s"]:g} s of each kill: '
                     + (', '.join(f'{v:.1f}' for v in gap['after_kill_max_ms']) or '-')
                     + ' ms' if gap else 'no timing figures'))
    return verdicts


def _stale_verdict(report: dict) -> tuple[str, bool, str]:
    criterion = (f'stale-command steps <= {STALE_LIMIT:.0%} in every '
                 f'{report["settings"].get("window_s", 30.0):g}-s window (restarts left out)')
    measured = [w for w in report.get('windows', []) if 'stale_share_counted' in w]
    counted = [w for w in measured if np.isfinite(w['stale_share_counted'])]
    if not counted:
        return criterion, False, 'no window with counted steps'
    worst = max(counted, key=lambda w: w['stale_share_counted'])
    excluded = sum(w['excluded_steps'] for w in measured)
    return (criterion,
            len(counted) == len(measured) == len(report.get('windows', []))
            and worst['stale_share_counted'] <= STALE_LIMIT,
            f'worst window at {worst["t_s"]:g} s: {100 * worst["stale_share_counted"]:.2f} % '
            f'({100 * worst["stale_share"]:.2f} % with its {worst["excluded_steps"]} restart '
            f'steps); {excluded} restart steps left out in all'
            + (f'; {len(measured) - len(counted)} window(s) without counted steps'
               if len(counted) < len(measured) else ''))
