"""``python -m bench.soak`` (``make soak``): the realtime graph for a long run, the controller
killed and restarted on a schedule; leaks, losses and the watchdog checked over time.

The graph is :func:`bench.graph.run_graph`'s (plant_sim realtime force_actuator +
force_controller + bag_recorder of :data:`bench.graph.RECORDED_TOPICS`), each node a process as
a user starts it. Every ``kill_period_s`` the controller's process group gets SIGKILL and a new
controller is started at once. Measured:

* every ``sample_period_s``: RSS and open file descriptors of each process (``/proc``);
* from the plant's timing log (the bench's instrument, written when the plant ends): rate and
  stale-command share per ``window_s`` (:func:`bench.stats.loop_figures`) and, per kill, the
  time to the plant's first step at 0 A (:func:`bench.graph.watchdog_times`);
* from the bag, read back with ``read_bag``: messages lost per topic against the sequence
  numbers the plant published and received, and whether the bag is complete and contiguous
  between kills.

The timing log's arrays grow by :data:`TIMING_LOG_BYTES_PER_MS` in the plant's memory; the
plant's RSS growth is judged net of them (both figures are reported).

Judge (:func:`judge`): no message lost; RSS growth of each process under 5 % after its first
``settle_s``; median kill -> 0 A within ``command_timeout_s`` + 5 ms; the bag valid;
stale-command steps at most :data:`STALE_LIMIT` (2 %) in every ``window_s`` window, the steps
from each kill to the arrival of the restarted controller's first command left out
(:func:`stale_windows`; the verdict names the worst window); steps more than one period late
at most :data:`LATE_LIMIT` (1 %) of the run (:func:`late_steps`); the plant's longest gap
between two successive sample publications at most :data:`GAP_LIMIT_S` (0.1 s,
:func:`publication_gaps`). The three timing verdicts count from the warm-up's end
(:data:`bench.graph.WARMUP_S` after the plant's ``start_s``). The summary (JSON + text) and a
plot go to ``--out`` (``out/soak``); exit code 1 on FAIL.
"""

from __future__ import annotations

import json
import os
import statistics
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from hydraulic_common.atomic_file import write_atomically
from hydraulic_common.cli import (ArgumentParser, env_default, non_negative_int,
                                  output_directory, positive_float)
from hydraulic_common.core.plotting import headless_pyplot
from hydraulic_common.core.topics import ACTUATOR_STATE, PLANT_STATUS, VALVE_COMMAND, recorded
from hydraulic_scenarios.launch_free import (GraphProbe, LaunchError, ProcessGroup,
                                             child_environment, ros_args)

from bench.graph import (RECORDED_TOPICS, WARMUP_S, _controller_parameters, load_timing,
                         output_paths, start_realtime_plant, start_recorder, watchdog_times)
from bench.stats import loop_figures
from bench.writer_history import anonymous_kb

__all__ = ['SoakSettings', 'run_soak', 'judge', 'format_summary', 'plot_report', 'main',
           'RSS_GROWTH_LIMIT', 'WATCHDOG_MARGIN_S', 'STALE_LIMIT', 'LATE_LIMIT', 'GAP_LIMIT_S',
           'restart_intervals', 'stale_windows', 'late_steps', 'publication_gaps']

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
_PAGE_BYTES = os.sysconf('SC_PAGE_SIZE')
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

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if name == 'realtime_priority':
                if not (isinstance(value, int) and 0 <= value <= 99):
                    raise ValueError(f'realtime_priority must be 0..99, got {value!r}')
                continue
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a positive number, got {value!r}')
        if self.settle_s >= self.duration_s:
            raise ValueError(f'settle_s ({self.settle_s:g}) must be shorter than duration_s '
                             f'({self.duration_s:g})')


def proc_sample(pgid: int) -> tuple[float, int, float] | None:
    """RSS [MB], open file descriptors and anonymous memory [MB] of the process group ``pgid``
    (a node and, under ``ros2 run``, its wrapper), summed; None once all of it has gone. The
    anonymous part tells a growing heap or DDS pool from pages of libraries read in late."""
    rss_pages = fds = members = anonymous_total_kb = 0
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / 'stat').read_text()
            if int(stat[stat.rindex(')') + 2:].split()[2]) != pgid:
                continue
            rss_pages += int((entry / 'statm').read_text().split()[1])
            fds += len(os.listdir(entry / 'fd'))
            anonymous_total_kb += anonymous_kb(int(entry.name))
            members += 1
        except (OSError, ValueError):        # gone meanwhile
            continue
    return ((rss_pages * _PAGE_BYTES / 1e6, fds, anonymous_total_kb * 1024 / 1e6) if members
            else None)


def _progress(text: str) -> None:
    print(f'[soak {time.strftime("%H:%M:%S")}] {text}', file=sys.stderr, flush=True)


def _loadavg() -> float:
    with open('/proc/loadavg') as f:
        return float(f.read().split()[0])


class _PlantWatch:
    """plant_status (10 Hz) through the probe: steps and commands accepted, for progress."""

    def __init__(self, probe: GraphProbe) -> None:
        from hydraulic_common.qos import STREAM_SUBSCRIBER_QOS
        from hydraulic_interfaces.msg import PlantStatus

        self.step = 0
        self.accepted = 0
        self.trips = 0
        probe.node.create_subscription(PlantStatus, recorded(PLANT_STATUS), self._on_status,
                                       STREAM_SUBSCRIBER_QOS)

    def _on_status(self, message) -> None:
        self.step, self.accepted = message.step, message.commands_accepted
        self.trips = message.watchdog_trips


def run_soak(out_dir: Path, settings: SoakSettings) -> dict:
    """Run the soak and return its report (see the module docstring); raises LaunchError if a
    node dies on its own or the graph does not come up."""
    timing_path, bag_path = output_paths(out_dir)
    timing_path.unlink(missing_ok=True)
    samples: dict[str, list[list[float]]] = {}     # process -> [[t_s, rss_mb, fds], ...]
    kills: list[dict[str, float]] = []
    progress: list[dict[str, float]] = []
    probe = GraphProbe('soak_probe', sim_time_topic=None)
    watch = _PlantWatch(probe)
    try:
        loop_env = ({'HYDRAULIC_REALTIME_PRIORITY': str(settings.realtime_priority)}
                    if settings.realtime_priority else {})
        with ProcessGroup(out_dir / 'logs', env=child_environment(loop_env)) as group:
            recorder, ready = start_recorder(group, probe, bag_path)    # normal priority
            plant = start_realtime_plant(group, timing_path, WARMUP_S + settings.duration_s,
                                         {'command_timeout_s': settings.command_timeout_s})

            def start_controller(index: int):
                return group.start(f'force_controller_{index}', 'hydraulic_controllers',
                                   'force_controller', ros_args(_controller_parameters()))

            controller = start_controller(0)
            probe.wait_until(
                lambda: (len(probe.subscribers(recorded(ACTUATOR_STATE))) >= 2
                         and 'force_controller' in probe.publishers(recorded(VALVE_COMMAND))),
                60.0, 'plant_sim and force_controller in the graph', group)
            probe.wait_until(ready, 60.0, 'bag_recorder ready', group)
            probe.spin_for(1.0)       # matching completes a little after discovery
            processes = {'plant_sim': plant, 'bag_recorder': recorder,
                         'force_controller_0': controller}
            probe.call_trigger('/plant_sim/start', 30.0, group=group)
            started_s = time.monotonic()
            wall_minus_monotonic_s = time.time() - time.monotonic()
            end_s = started_s + WARMUP_S + settings.duration_s
            next_sample_s = started_s
            next_progress_s = started_s + settings.progress_period_s
            next_kill_s = started_s + WARMUP_S + settings.kill_period_s
            last_progress = (started_s, 0)
            restarting: tuple[float, int] | None = None     # (kill time, commands accepted)
            while plant.running() and time.monotonic() < end_s:
                now_s = time.monotonic()
                if now_s >= next_sample_s:
                    for name, node in processes.items():
                        sample = proc_sample(node.process.pid) if node.running() else None
                        if sample is not None:
                            samples.setdefault(name, []).append([now_s - started_s, *sample])
                    next_sample_s += settings.sample_period_s
                # A kill must leave the new controller time to take over before the end.
                if now_s >= next_kill_s and end_s - now_s > 5.0 and restarting is None:
                    kill_s, kill_wall_ns = time.monotonic(), time.time_ns()
                    controller.kill()
                    controller.process.wait()
                    controller.returncode = 0     # killed on purpose: not a failure
                    index = len(kills) + 1
                    kills.append({'t_s': kill_s - started_s, 'monotonic_s': kill_s,
                                  'wall_ns': kill_wall_ns})
                    controller = start_controller(index)
                    processes[f'force_controller_{index}'] = controller
                    restarting = (kill_s, watch.accepted)
                    next_kill_s += settings.kill_period_s
                if restarting is not None:       # sampling goes on while it starts
                    kill_s, accepted = restarting
                    if watch.accepted > accepted + 100:
                        kills[-1]['restart_s'] = now_s - kill_s
                        restarting = None
                    elif now_s - kill_s > 60.0:
                        raise LaunchError(f'the controller started after kill {len(kills)} '
                                          f'did not command the plant within 60 s')
                if now_s >= next_progress_s:
                    t0_s, step0 = last_progress
                    rate = (watch.step - step0) / max(now_s - t0_s, 1e-9) / 1000.0
                    last_progress = (now_s, watch.step)
                    latest = {name: values[-1] for name, values in samples.items()
                              if processes[name].running() and values}
                    text = ', '.join(f'{name} {v[1]:.1f} MB/{v[2]:.0f} fd'
                                     for name, v in latest.items())
                    elapsed_s = now_s - started_s
                    progress.append({'t_s': elapsed_s, 'rate_ratio': rate,
                                     'watchdog_trips': watch.trips, 'load': _loadavg()})
                    _progress(f'{elapsed_s:6.0f}/{WARMUP_S + settings.duration_s:.0f} s: '
                              f'rate {rate:.3f} (plant_status), kills {len(kills)}, '
                              f'watchdog trips {watch.trips}, load {_loadavg():.2f}; {text}')
                    next_progress_s += settings.progress_period_s
                group.check_alive()
                probe.spin_for(0.05)
            group.wait(plant, 60.0)
            probe.spin_for(1.0)           # the recorder takes what DDS still holds
            group.stop(controller)
            group.stop(recorder)
            group.stop_all()
    finally:
        probe.close()
    raw = {'settings': asdict(settings), 'started_s': started_s, 'kills': kills,
           'wall_minus_monotonic_s': wall_minus_monotonic_s,
           'progress': progress, 'samples': samples,
           'machine': {'cpus': os.cpu_count(), 'load_after': _loadavg(),
                       'ros_domain_id': os.environ.get('ROS_DOMAIN_ID', '0'),
                       'started': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime(
                           time.time() - (time.monotonic() - started_s)))}}
    # What the run measured, before the analysis: ``--analyse-only`` starts again from here.
    write_atomically(out_dir / RAW_FILE, json.dumps(raw) + '\n')
    return analyse(out_dir, raw)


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
        'windows': _window_figures(log, settings, restarts),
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


def late_steps(log: dict[str, np.ndarray], from_s: float = WARMUP_S) -> dict:
    """Steps the plant took more than one period late, from ``from_s`` after its ``start_s``.

    Step k -> k+1 is due at ``start_s + (k + 1) * period_s`` (the absolute schedule of
    :mod:`hydraulic_plant_sim.core.realtime_schedule`; sample k+1 is published right after the
    step); it is *late* when it took its commands (``step_s``) more than ``period_s`` after
    that. Every step counts, those of samples simulated without being published as well; the
    samples a catch-up publishes back to back after a stall are each late - that is intended.
    Counted: the steps due at or after ``start_s + from_s``. Returns the steps, the late ones,
    their share (nan without steps) and the largest lateness [ms]."""
    period_s, start_s = float(log['period_s']), float(log['start_s'])
    step_index = np.asarray(log['step_index'], np.int64)
    lateness_s = np.asarray(log['step_s'], float) - (start_s + (step_index + 1) * period_s)
    lateness_s = lateness_s[(step_index + 1) * period_s >= from_s - 1e-12]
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
                    restarts: list[dict] = ()) -> list[dict]:
    """Per ``window_s`` after the warm-up: :func:`bench.stats.loop_figures`' rate, stale,
    skipped and round-trip figures, and :func:`stale_windows`' counts with the restarts
    left out."""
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
    return windows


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
                      'restart steps']
            lines += [f'{w["t_s"]:14.0f}  {w["rate_ratio"]:6.4f}  {100 * w["stale_share"]:7.2f}'
                      f'   {100 * w["stale_share_counted"]:25.2f}   {w["excluded_steps"]:13d}'
                      for w in windows]
            lines.append('')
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


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog='soak', description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', type=output_directory, default=Path('out/soak'))
    parser.add_argument('--duration', type=positive_float, help='[s] (SOAK_DURATION_S, 1800)',
                        default=env_default(parser, 'SOAK_DURATION_S', 1800.0, positive_float))
    parser.add_argument('--kill-period', type=positive_float, default=300.0, help='[s]')
    parser.add_argument('--sample-period', type=positive_float, default=5.0, help='[s]')
    parser.add_argument('--progress-period', type=positive_float, default=30.0, help='[s]')
    parser.add_argument('--window', type=positive_float, default=30.0, help='[s]')
    parser.add_argument('--settle', type=positive_float, default=60.0, help='[s]')
    parser.add_argument('--priority', type=non_negative_int, default=50,
                        help='SCHED_FIFO priority of plant and controller (0: normal)')
    parser.add_argument('--write-docs', action='store_true',
                        help='write the summary into docs/safety.md (its soak:latest block)')
    parser.add_argument('--analyse-only', action='store_true',
                        help=f'analyse the run in --out again (its {RAW_FILE}, timing log, bag)')
    args = parser.parse_args(argv)
    if args.analyse_only:
        raw_path = args.out / RAW_FILE
        if not raw_path.is_file():
            parser.error(f'{raw_path}: no such file (no soak run in {args.out})')
        report = analyse(args.out, json.loads(raw_path.read_text()))
        summary, passed = write_outputs(report, args.out)
        print(summary)
        if args.write_docs:
            _progress(f'wrote {write_docs(report, summary)}')
        return 0 if passed else 1
    try:
        settings = SoakSettings(duration_s=args.duration, kill_period_s=args.kill_period,
                                sample_period_s=args.sample_period,
                                progress_period_s=args.progress_period,
                                window_s=args.window, settle_s=args.settle,
                                realtime_priority=args.priority)
    except ValueError as error:
        parser.error(str(error))
    _progress(f'{settings.duration_s:g} s, a controller kill every {settings.kill_period_s:g} s,'
              f' out {args.out}, load {_loadavg():.2f}')
    try:
        report = run_soak(args.out, settings)
    except LaunchError as error:
        print(f'soak: {" ".join(str(error).split())[:500]}', file=sys.stderr)
        return 2
    summary, passed = write_outputs(report, args.out)
    print(summary)
    _progress(f'wrote {args.out / "soak.json"}, soak.txt and soak.png: '
              f'{"PASS" if passed else "FAIL"}')
    if args.write_docs:
        _progress(f'wrote {write_docs(report, summary)}')
    return 0 if passed else 1


DOCS_PAGE = Path('docs/safety.md')


def write_docs(report: dict, summary: str, page: Path = DOCS_PAGE) -> Path:
    """Replace the ``soak:latest`` block of ``page`` by this run's summary, with its settings,
    date and load (written by the run, never by hand)."""
    from bench.report import write_doc_block

    settings = report['settings']
    head = (f'`make soak` (duration {settings["duration_s"]:g} s, a controller kill every '
            f'{settings["kill_period_s"]:g} s, windows of {settings["window_s"]:g} s), '
            f'{report["machine"].get("started", "")}:')
    return write_doc_block(page, 'soak', head, summary)


if __name__ == '__main__':
    raise SystemExit(main())
