"""``python -m bench``: run every measurement, print the table, write ``out/bench/latest.json``.

Settings (environment, as ``make bench`` passes them through; or the options below):

* ``BENCH_DURATION_S`` (60): measured seconds of each realtime run of the graph;
* ``BENCH_REPEATS`` (3): runs of each loop; medians of runs are reported, with the range;
* ``BENCH_BASELINE_DURATION_S`` (20): measured seconds of each baseline run;
* ``BENCH_REALTIME_PRIORITY`` (50): SCHED_FIFO priority for every process of the loops (nodes
  and baselines alike; 0 = normal scheduling), except a separate ``bag_recorder``, which runs
  at normal priority: the layout docs/safety.md recommends for a rig;
* ``BENCH_WATCHDOG_TRIALS`` (5): controller kills for the watchdog figure;
* the volume tests of ``bench.volume`` (fuzz, retunings) at full volume: the bench exits 1
  when one fails;
* ``BENCH_STORM_KILLS`` (100), ``BENCH_STORM_KILL_PERIOD_S`` (2.0): subscriber kills of the
  kill storm (``bench.kill_storm``: loopback UDP, shared memory, and no kills at all) and the
  time between.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

from hydraulic_common.core.atomic_file import write_atomically
from hydraulic_common.core.cli import (ArgumentParser, env_default, non_negative_int,
                                       output_directory, positive_float, positive_int)
from hydraulic_scenarios.processes import interruptible

from bench import graph, offline
from bench import kill_storm, volume
from bench.cores import core_step_costs
from bench.report import format_report
from bench.stats import loop_figures, median_of_runs

LOOPS = ('graph_recorder_off', 'graph_recorder_on', 'composed_recorder_off',
         'composed_recorder_on', 'graph_skip', 'naive_rclpy', 'udp', 'sleep_floor')
# graph_skip: the graph (recorder off) with plant_sim's other overrun policy, for the trade-off
# (rate against stale steps) in the same run; as long as a baseline run.
_SKIP_POLICY = {'realtime_overrun_policy': 'skip'}


def _progress(text: str) -> None:
    print(f'[bench {time.strftime("%H:%M:%S")}] {text}', file=sys.stderr, flush=True)


def _loadavg() -> list[float]:
    with open('/proc/loadavg') as f:
        return [float(v) for v in f.read().split()[:3]]


def _run_floor(out_dir: Path, duration_s: float) -> graph.GraphRun:
    import subprocess

    from hydraulic_scenarios.launch_free import child_environment

    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / 'floor_timing.npz'
    env = child_environment({'PYTHONPATH': graph.bench_pythonpath()})
    process = subprocess.run([sys.executable, '-m', 'bench.sleep_floor', '--out', str(path),
                              '--duration', repr(graph.WARMUP_S + duration_s + graph.TAIL_S)],
                             env=env, capture_output=True, text=True, timeout=duration_s + 60)
    if process.returncode != 0:
        raise graph.LaunchError(f'sleep_floor failed: {process.stdout}{process.stderr}')
    figures = loop_figures(graph.load_timing(path), graph.WARMUP_S, duration_s)
    return graph.GraphRun(figures, {})


def _disturbance(out_dir: Path, repeats: int) -> dict:
    """Conrad & Jensen's disturbance experiment in realtime, separate and composed
    (``repeats`` runs each, interleaved), beside the lockstep figure of the same run."""
    _progress('disturbance experiment, lockstep')
    result = {'lockstep': graph.lockstep_disturbance(out_dir / 'lockstep'),
              'realtime_separate': [], 'realtime_composed': []}
    for repeat in range(repeats):
        for layout in ('separate', 'composed'):
            _progress(f'disturbance experiment, realtime {layout} {repeat + 1}/{repeats} '
                      f'(load {_loadavg()[0]:.2f})')
            result[f'realtime_{layout}'].append(graph.run_realtime_disturbance(
                out_dir / f'{layout}_{repeat}', composed=layout == 'composed'))
    return result


@interruptible('bench', 'its processes were stopped; nothing was written')
def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog='bench', description=__doc__.split('\n\n')[0])

    def env(name: str, default, convert):
        return env_default(parser, name, default, convert)

    parser.add_argument('--out', type=output_directory, default=Path('out/bench'))
    parser.add_argument('--duration', type=positive_float,
                        default=env('BENCH_DURATION_S', 60.0, positive_float))
    parser.add_argument('--repeats', type=positive_int,
                        default=env('BENCH_REPEATS', 3, positive_int))
    parser.add_argument('--baseline-duration', type=positive_float,
                        default=env('BENCH_BASELINE_DURATION_S', 20.0, positive_float))
    parser.add_argument('--priority', type=non_negative_int,
                        default=env('BENCH_REALTIME_PRIORITY', 50, non_negative_int))
    parser.add_argument('--pin', type=non_negative_int, choices=(0, 1),
                        default=env('BENCH_PIN_CPUS', 1, non_negative_int),
                        help='1: plant and controller (separate) on CPUs of their own '
                             '(HYDRAULIC_CPU_AFFINITY); 0: where the kernel puts them')
    parser.add_argument('--watchdog-trials', type=positive_int,
                        default=env('BENCH_WATCHDOG_TRIALS', 5, positive_int))
    parser.add_argument('--storm-kills', type=positive_int,
                        default=env('BENCH_STORM_KILLS', 100, positive_int))
    parser.add_argument('--storm-kill-period', type=positive_float,
                        default=env('BENCH_STORM_KILL_PERIOD_S', 2.0, positive_float))
    parser.add_argument('--write-docs', action='store_true',
                        help='write the tables into docs/performance.md (bench:latest) and '
                             'docs/safety.md (kill_storm:latest)')
    parser.add_argument('--skip', action='append', default=[],
                        choices=('loops', 'kill_storm', 'disturbance', 'cores', 'scenarios',
                                 'identification', 'watchdog', 'volume'))
    args = parser.parse_args(argv)
    if args.priority:
        os.environ['HYDRAULIC_REALTIME_PRIORITY'] = str(args.priority)
    else:
        os.environ.pop('HYDRAULIC_REALTIME_PRIORITY', None)
    graph.LOOP_CPUS = graph.machine_loop_cpus() if args.pin else None
    pinned = graph.LOOP_CPUS is not None
    started_s = time.monotonic()
    result: dict = {
        'settings': {'duration_s': args.duration, 'repeats': args.repeats,
                     'baseline_duration_s': args.baseline_duration,
                     'realtime_priority': args.priority,
                     'loop_cpus': ','.join(graph.LOOP_CPUS) if pinned else 'unpinned',
                     'watchdog_trials': args.watchdog_trials,
                     'storm_kills': args.storm_kills,
                     'storm_kill_period_s': args.storm_kill_period,
                     'warmup_s': graph.WARMUP_S},
        'machine': {'cpus': os.cpu_count(), 'python': platform.python_version(),
                    'kernel': platform.release(), 'load_before': _loadavg(),
                    'ros_domain_id': os.environ.get('ROS_DOMAIN_ID', '0'),
                    'started': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())},
    }
    runs_dir = args.out / 'runs'
    if 'loops' not in args.skip:
        runs: dict[str, list[graph.GraphRun]] = {name: [] for name in LOOPS}
        loads: list[float] = []
        for repeat in range(args.repeats):
            # Interleaved, so that a change of the machine's load touches every loop alike.
            for name in LOOPS:
                baseline = not name.startswith(('graph', 'composed')) or name == 'graph_skip'
                seconds = args.baseline_duration if baseline else args.duration
                _progress(f'repeat {repeat + 1}/{args.repeats}: {name} for {seconds:g} s '
                          f'(load {_loadavg()[0]:.2f})')
                out_dir = runs_dir / f'{name}_{repeat}'
                if name == 'graph_recorder_off':
                    run = graph.run_graph(out_dir, seconds, record=False)
                elif name == 'graph_recorder_on':
                    run = graph.run_graph(out_dir, seconds, record=True)
                elif name.startswith('composed'):
                    run = graph.run_graph(out_dir, seconds, record=name.endswith('_on'),
                                          composed=True)
                elif name == 'graph_skip':
                    run = graph.run_graph(out_dir, seconds, record=False,
                                          plant_parameters=_SKIP_POLICY)
                elif name == 'naive_rclpy':
                    run = graph.run_naive_rclpy(out_dir, seconds)
                elif name == 'udp':
                    run = graph.run_udp(out_dir, seconds)
                else:
                    run = _run_floor(out_dir, seconds)
                runs[name].append(run)
                loads.append(_loadavg()[0])
        result['loops'] = {}
        for name, loop_runs in runs.items():
            cpu = {process: statistics.median(run.cpu_percent[process] for run in loop_runs)
                   for process in (loop_runs[0].cpu_percent if loop_runs else {})}
            entry = {'figures': median_of_runs(run.loop for run in loop_runs),
                     'cpu_percent_median': cpu}
            if name.startswith(('graph', 'composed')):
                entry['extra'] = median_of_runs(run.extra for run in loop_runs)
            if name.endswith('_recorder_on'):
                entry['recorder'] = [run.recorder for run in loop_runs]
            result['loops'][name] = entry
        result['machine']['load_during'] = {'min': min(loads), 'median': statistics.median(loads),
                                            'max': max(loads)}
    if 'kill_storm' not in args.skip:
        _progress(f'kill storm: {args.storm_kills} subscriber kills every '
                  f'{args.storm_kill_period:g} s, per DDS configuration')
        result['kill_storm'] = kill_storm.run(args.storm_kills, args.storm_kill_period,
                                              list(kill_storm.DEFAULT_CONFIGS),
                                              args.out / 'kill_storm')
    if 'cores' not in args.skip:
        _progress('core step costs')
        result['cores'] = core_step_costs()
    if 'disturbance' not in args.skip:
        result['disturbance'] = _disturbance(args.out / 'disturbance', args.repeats)
    if 'scenarios' not in args.skip:
        result['scenarios'], result['scenarios_composed'] = {}, {}
        for name in offline.SCENARIOS:
            slug = name.split()[0]
            for layout in ('separate', 'composed'):
                _progress(f'lockstep scenario {name}, {layout}')
                key = 'scenarios' if layout == 'separate' else 'scenarios_composed'
                result[key][name] = offline.scenario_real_time_factor(
                    name, args.out / 'scenarios' / layout / slug, composed=layout == 'composed')
    if 'identification' not in args.skip:
        _progress('identification of 100 s of 1 kHz data')
        result['identification'] = offline.identification_time()
    if 'volume' not in args.skip:
        _progress(f'volume tests at full volume: {len(volume.TESTS)} tests')
        result['volume'] = volume.run()
        if not result['volume']['passed']:
            _progress('FAIL: a volume test failed at full volume:\n'
                      + result['volume']['output_tail'])
    if 'watchdog' not in args.skip:
        _progress(f'watchdog: {args.watchdog_trials} controller kills')
        result['watchdog'] = graph.run_watchdog(args.out / 'watchdog', args.watchdog_trials)
    result['machine']['load_after'] = _loadavg()
    result['bench_wall_s'] = time.monotonic() - started_s
    table = format_report(result)
    print(table)
    args.out.mkdir(parents=True, exist_ok=True)
    write_atomically(args.out / 'latest.json', json.dumps(result, indent=1, allow_nan=True) + '\n')
    write_atomically(args.out / 'latest.txt', table + '\n')
    _progress(f'wrote {args.out / "latest.json"} and latest.txt '
              f'({result["bench_wall_s"] / 60:.1f} min)')
    if args.write_docs:
        _progress(f'wrote {write_docs(result, table)}')
        from bench import targets
        _progress(f'wrote {targets.write_docs(result, result.get("kill_storm"))} (targets)')
        if 'kill_storm' in result:
            _progress(f'wrote {kill_storm.write_docs(result["kill_storm"])}')
    if 'volume' in result and not result['volume']['passed']:
        _progress('FAIL: bench.volume (see above); exit 1')
        return 1
    return 0


DOCS_PAGE = Path('docs/performance.md')


def write_docs(result: dict, table: str, page: Path = DOCS_PAGE) -> Path:
    """Replace the ``bench:latest`` block of ``page`` by this run's table, with its command,
    date and machine load (written by the run, never by hand)."""
    from bench.report import write_doc_block

    settings, machine = result['settings'], result['machine']
    during = machine.get('load_during', {})
    head = (f'`make bench` ({", ".join(f"{k}={v}" for k, v in settings.items())}), started '
            f'{machine["started"]}, {machine["cpus"]} CPUs, load {machine["load_before"][0]:.2f} '
            f'before' + (f', {during["median"]:.2f} median during' if during else '')
            + f'; {result["bench_wall_s"] / 60:.1f} min:')
    return write_doc_block(page, 'bench', head, table)


if __name__ == '__main__':
    raise SystemExit(main())
