"""``python -m bench.soak`` (``make soak``): the realtime graph for a long run, the controller
killed and restarted on a schedule; leaks, losses and the watchdog checked over time.

The graph is :func:`bench.graph.run_graph`'s (plant_sim realtime force_actuator +
force_controller + bag_recorder of :data:`bench.graph.RECORDED_TOPICS`), each node a process as
a user starts it. Every ``kill_period_s`` the controller's process group gets SIGKILL and a new
controller is started at once. Measured:

* every ``sample_period_s``: RSS, open file descriptors and CPU time of each process, the CPU
  time of every process of the machine and the time the hypervisor took (``/proc``): per
  window, what else used the machine and what was stolen from it while the loop ran;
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
import sys
import time
from dataclasses import asdict
from pathlib import Path

from hydraulic_common.core.atomic_file import write_atomically
from hydraulic_common.core.cli import (ArgumentParser, env_default, non_negative_int,
                                       output_directory, positive_float)
from hydraulic_common.core.topics import ACTUATOR_STATE, PLANT_STATUS, VALVE_COMMAND, recorded
from hydraulic_scenarios.launch_free import (GraphProbe, LaunchError, ProcessGroup,
                                             child_environment, ros_args)
from hydraulic_scenarios.processes import interruptible

from bench.graph import (WARMUP_S, _controller_parameters, AllProcessesCpu,
                         machine_loop_cpus, machine_ticks, output_paths, pin_prefix,
                         start_realtime_plant, start_recorder)
from bench.writer_history import anonymous_kb
from bench.soak_analysis import (  # noqa: F401 - the names tests and users import from here
    GAP_LIMIT_S, LATE_LIMIT, RAW_FILE, RSS_GROWTH_LIMIT, STALE_LIMIT, TIMING_LOG_BYTES_PER_MS,
    WATCHDOG_MARGIN_S, SoakSettings, _progress, analyse, judge, late_steps, publication_gaps,
    restart_intervals, stale_windows)
from bench.soak_report import format_summary, plot_report, write_outputs  # noqa: F401

__all__ = ['SoakSettings', 'run_soak', 'judge', 'format_summary', 'plot_report', 'main',
           'RSS_GROWTH_LIMIT', 'WATCHDOG_MARGIN_S', 'STALE_LIMIT', 'LATE_LIMIT', 'GAP_LIMIT_S',
           'restart_intervals', 'stale_windows', 'late_steps', 'publication_gaps']

_PAGE_BYTES = os.sysconf('SC_PAGE_SIZE')
_CLOCK_TICKS_S = os.sysconf('SC_CLK_TCK')


def proc_sample(pgid: int) -> tuple[float, int, float, float] | None:
    """RSS [MB], open file descriptors, anonymous memory [MB] and CPU time so far [s] of the
    process group ``pgid`` (a node and, under ``ros2 run``, its wrapper), summed; None once all
    of it has gone. The anonymous part tells a growing heap or DDS pool from pages of libraries
    read in late; the CPU time, what the graph itself used of the machine in a window."""
    rss_pages = fds = members = anonymous_total_kb = cpu_ticks = 0
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / 'stat').read_text()
            fields = stat[stat.rindex(')') + 2:].split()
            if int(fields[2]) != pgid:
                continue
            rss_pages += int((entry / 'statm').read_text().split()[1])
            fds += len(os.listdir(entry / 'fd'))
            anonymous_total_kb += anonymous_kb(int(entry.name))
            cpu_ticks += int(fields[11]) + int(fields[12])       # utime + stime
            members += 1
        except (OSError, ValueError):        # gone meanwhile
            continue
    return ((rss_pages * _PAGE_BYTES / 1e6, fds, anonymous_total_kb * 1024 / 1e6,
             cpu_ticks / _CLOCK_TICKS_S) if members else None)


def _loadavg() -> float:
    with open('/proc/loadavg') as f:
        return float(f.read().split()[0])


class _PlantWatch:
    """plant_status (10 Hz) through the probe: steps and commands accepted, for progress."""

    def __init__(self, probe: GraphProbe) -> None:
        from hydraulic_common.qos import stream_subscriber_qos
        from hydraulic_interfaces.msg import PlantStatus

        self.step = 0
        self.accepted = 0
        self.trips = 0
        probe.node.create_subscription(PlantStatus, recorded(PLANT_STATUS), self._on_status,
                                       stream_subscriber_qos(realtime=True))

    def _on_status(self, message) -> None:
        self.step, self.accepted = message.step, message.commands_accepted
        self.trips = message.watchdog_trips


def run_soak(out_dir: Path, settings: SoakSettings) -> dict:
    """Run the soak and return its report (see the module docstring); raises LaunchError if a
    node dies on its own or the graph does not come up."""
    timing_path, bag_path = output_paths(out_dir)
    timing_path.unlink(missing_ok=True)
    # process -> [[t_s, rss_mb, fds, anonymous_mb, cpu_s], ...]
    samples: dict[str, list[list[float]]] = {}
    # [[t_s, total, idle, steal ticks of all CPUs, CPU seconds of all processes], ...]
    machine: list[list[float]] = []
    everything = AllProcessesCpu()
    kills: list[dict[str, float]] = []
    progress: list[dict[str, float]] = []
    probe = GraphProbe('soak_probe', sim_time_topic=None)
    watch = _PlantWatch(probe)
    try:
        loop_env = ({'HYDRAULIC_REALTIME_PRIORITY': str(settings.realtime_priority)}
                    if settings.realtime_priority else {})
        with ProcessGroup(out_dir / 'logs', env=child_environment(loop_env)) as group:
            recorder, ready = start_recorder(group, probe, bag_path)    # normal priority
            cpus = machine_loop_cpus() if settings.pin_cpus else None
            plant = start_realtime_plant(group, timing_path, WARMUP_S + settings.duration_s,
                                         {'command_timeout_s': settings.command_timeout_s},
                                         prefix=pin_prefix(0, cpus))

            # As the README advises for a rig that records: no command before both readers
            # of valve_command (the plant, the recorder) have matched the new controller.
            controller_parameters = {**_controller_parameters(), 'command_readers_min': 2}

            def start_controller(index: int):
                return group.start(f'force_controller_{index}', 'hydraulic_controllers',
                                   'force_controller', ros_args(controller_parameters),
                                   prefix=pin_prefix(1, cpus))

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
                    machine.append([now_s - started_s, *machine_ticks(),
                                    everything.sample()])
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
           'progress': progress, 'samples': samples, 'machine_samples': machine,
           'machine': {'cpus': os.cpu_count(), 'load_after': _loadavg(),
                       'ros_domain_id': os.environ.get('ROS_DOMAIN_ID', '0'),
                       'started': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime(
                           time.time() - (time.monotonic() - started_s)))}}
    # What the run measured, before the analysis: ``--analyse-only`` starts again from here.
    write_atomically(out_dir / RAW_FILE, json.dumps(raw) + '\n')
    return analyse(out_dir, raw)


@interruptible('soak', 'the graph was stopped; nothing was analysed')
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
    parser.add_argument('--pin', type=non_negative_int, choices=(0, 1), default=0,
                        help='1: plant and controller on CPUs of their own (0, the default: '
                             'unpinned, the rig layout)')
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
                                realtime_priority=args.priority, pin_cpus=args.pin)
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
