"""``python -m bench.writer_history``: what a reliable KEEP_LAST 1 kHz writer's history costs
its process, by durability and depth, while its subscriber is SIGKILLed and restarted.

One publisher process per variant (``--variants``, e.g. ``volatile:10000``) publishes
hydraulic_interfaces/ActuatorState at 1 kHz to its own topic; one subscriber process each
(volatile, depth 5, as a controller subscribes) is killed every ``--kill-period`` and a new one
started. Measured: the publisher's anonymous memory (``/proc/<pid>/smaps_rollup``) every
second, the thread CPU time of each ``publish()`` and its wall time (a ``publish()`` that
waits, e.g. inside the DDS transport, shows as wall time without CPU). The variants run at the
same time, so that the machine's load falls on all of them alike. Prints, per variant, the
memory after the history has filled, before and after each kill, the median publish cost and
every ``publish()`` that took over 10 ms.

It answers ``docs/safety.md`` (Soak): where the plant's RSS steps at a controller kill come
from, and what transient-local streams cost.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from hydraulic_common.core.cli import ArgumentParser, output_directory, positive_float, positive_int
from hydraulic_common.core.dds_transport import loopback_configured, loopback_environment

WARMUP_S = 15.0      # [s] before the first kill: a full 10000-sample history takes 10 s


def anonymous_kb(pid: int) -> int:
    """Anonymous memory [kB] of ``pid`` (heap, DDS pools; not the pages of its files)."""
    with open(f'/proc/{pid}/smaps_rollup') as f:
        for line in f:
            if line.startswith('Anonymous:'):
                return int(line.split()[1])
    raise OSError(f'no Anonymous line for {pid}')


def _qos(durability: str, depth: int):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL
                      if durability == 'transient_local' else DurabilityPolicy.VOLATILE)


def publisher(topic: str, durability: str, depth: int, duration_s: float, out: Path) -> None:
    import numpy as np
    import rclpy
    from hydraulic_interfaces.msg import ActuatorState

    rclpy.init()
    node = rclpy.create_node('writer_history_publisher')
    pub = node.create_publisher(ActuatorState, topic, _qos(durability, depth))
    message = ActuatorState()
    # Preallocated and touched now: the instrument itself must not grow the memory measured.
    costs = np.ones(int(duration_s * 1000) + 1000, np.int64)
    walls = np.ones(costs.size, np.int64)      # [ns] wall time of each publish()
    begins = np.ones(costs.size, np.float64)   # [s] monotonic time each publish() began
    start_s = time.monotonic()
    count = 0
    while time.monotonic() - start_s < duration_s and count < costs.size:
        message.sequence = count
        begin, begin_wall = time.thread_time_ns(), time.perf_counter_ns()
        begins[count] = time.monotonic()
        pub.publish(message)
        walls[count] = time.perf_counter_ns() - begin_wall
        costs[count] = time.thread_time_ns() - begin
        count += 1
        rclpy.spin_once(node, timeout_sec=0)
        delay = start_s + count * 1e-3 - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    full = costs[int(WARMUP_S * 1000):count] / 1e3
    slow = np.flatnonzero(walls[:count] > 10_000_000)        # publish() calls over 10 ms
    out.write_text(json.dumps({'published': count,
                               'publish_cpu_us_median': float(np.median(full)),
                               'publish_wall_us_median': float(np.median(walls[:count]) / 1e3),
                               'slow_publishes': [[float(begins[i]), float(walls[i] / 1e6)]
                                                  for i in slow]}))


def subscriber(topic: str) -> None:
    import rclpy
    from hydraulic_interfaces.msg import ActuatorState

    rclpy.init()
    node = rclpy.create_node('writer_history_subscriber')
    node.create_subscription(ActuatorState, topic, lambda _m: None, _qos('volatile', 5))
    rclpy.spin(node)


def _start(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, '-m', 'bench.writer_history', *args])


def run(variants: list[tuple[str, int]], kills: int, kill_period_s: float, out: Path) -> dict:
    duration_s = WARMUP_S + (kills + 1) * kill_period_s
    out.mkdir(parents=True, exist_ok=True)
    runs = []
    for index, (durability, depth) in enumerate(variants):
        topic = f'/writer_history_{index}'
        result = out / f'{durability}_{depth}.json'
        runs.append({'name': f'{durability}:{depth}', 'topic': topic, 'result': result,
                     'pub': _start('--publisher', topic, durability, str(depth),
                                   str(duration_s), str(result)),
                     'sub': _start('--subscriber', topic), 'memory': []})
    start_s = time.monotonic()
    kill_times: list[float] = []
    kill_monotonic: list[float] = []
    next_kill_s = start_s + WARMUP_S + kill_period_s
    try:
        while any(r['pub'].poll() is None for r in runs):
            now_s = time.monotonic()
            for r in runs:
                try:
                    r['memory'].append((now_s - start_s, anonymous_kb(r['pub'].pid) / 1024))
                except OSError:
                    pass
            if now_s >= next_kill_s and len(kill_times) < kills:
                kill_times.append(now_s - start_s)
                kill_monotonic.append(now_s)
                for r in runs:
                    r['sub'].send_signal(signal.SIGKILL)
                    r['sub'].wait()
                    r['sub'] = _start('--subscriber', r['topic'])
                next_kill_s += kill_period_s
            time.sleep(1.0)
    finally:
        for r in runs:
            r['sub'].kill()
            r['sub'].wait()
    report = {'kill_period_s': kill_period_s, 'kills_s': kill_times, 'variants': {}}
    for r in runs:
        def at(t_s: float) -> float:
            return min(r['memory'], key=lambda row: abs(row[0] - t_s))[1]
        marks = [WARMUP_S - 1.0] + [k - 1.0 for k in kill_times] + [kill_times[-1]
                                                                     + kill_period_s - 2.0]
        memory = [at(t) for t in marks]
        result = json.loads(r['result'].read_text())
        # Each publish() over 10 ms, as [s after the latest kill before it (None: before
        # the first), wall ms].
        slow = [[next((round(b - k, 3) for k in reversed(kill_monotonic) if k <= b), None), ms]
                for b, ms in result.pop('slow_publishes')]
        report['variants'][r['name']] = {
            **result, 'slow_publishes': slow,
            'anonymous_mb_warm': memory[0],
            'step_per_kill_mb': [b - a for a, b in zip(memory[:-1], memory[1:])][1:],
            'samples': r['memory']}
    return report


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ['--publisher']:
        topic, durability, depth, duration_s, out = argv[1:]
        publisher(topic, durability, int(depth), float(duration_s), Path(out))
        return 0
    if argv[:1] == ['--subscriber']:
        subscriber(argv[1])
        return 0
    parser = ArgumentParser(prog='writer_history', description=__doc__.split('\n\n')[0])
    parser.add_argument('--variants', default='volatile:10000,transient_local:10000,volatile:100',
                        help='comma-separated durability:depth')
    parser.add_argument('--kills', type=positive_int, default=5)
    parser.add_argument('--kill-period', type=positive_float, default=35.0, help='[s]')
    parser.add_argument('--out', type=output_directory, default=Path('out/writer_history'))
    args = parser.parse_args(argv)
    try:
        variants = [(d, int(n)) for d, n in (v.split(':') for v in args.variants.split(','))]
        if not variants or any(d not in ('volatile', 'transient_local') or n < 1
                               for d, n in variants):
            raise ValueError
    except ValueError:
        parser.error(f'--variants: {args.variants!r} is not a comma-separated list of '
                     f'durability:depth (volatile or transient_local, depth >= 1)')
    report = run(variants, args.kills, args.kill_period, args.out)
    (args.out / 'writer_history.json').write_text(json.dumps(report) + '\n')
    print(f'kills at {", ".join(f"{k:.0f}" for k in report["kills_s"])} s; '
          f'anonymous memory of the publisher [MB]:')
    for name, entry in report['variants'].items():
        print(f'  {name:22s} full history {entry["anonymous_mb_warm"]:6.1f}, per kill '
              + ' '.join(f'{s:+.2f}' for s in entry['step_per_kill_mb'])
              + f'; publish {entry["publish_cpu_us_median"]:.1f} us thread CPU, '
              f'{entry["publish_wall_us_median"]:.1f} us wall (medians)')
        for after_kill_s, wall_ms in entry['slow_publishes']:
            where = 'before the first kill' if after_kill_s is None \
                else f'{after_kill_s:.3f} s after a kill'
            print(f'    publish() took {wall_ms:.1f} ms, {where}')
    return 0


if __name__ == '__main__':
    if not loopback_configured():
        os.environ.update(loopback_environment())
    raise SystemExit(main())
