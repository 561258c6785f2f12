"""``python -m bench.kill_storm``: publish() wall times of the realtime loop while subscribers
are SIGKILLed and restarted, under the loopback-UDP DDS profile and the old shared-memory
configuration, side by side.

    python -m bench.kill_storm [--kills 100] [--kill-period 2.0] [--write-docs]
                               [--configs loopback_udp,shared_memory,quiet] [--out DIR]

Per configuration (:func:`hydraulic_common.core.dds_transport.loopback_environment` /
:func:`~hydraulic_common.core.dds_transport.shared_memory_environment`, passed to every child):

* measured, alive for the whole storm, stopped with SIGINT at its end: ``plant_sim``
  (realtime, force_actuator, 1 kHz) and ``force_controller`` (``state_feedback_integral``,
  500 N), each the real node class in a wrapper process (as ``bench.hop_breakdown``) whose
  every ``publish()`` - of each rclpy Publisher of the node and each
  :class:`~hydraulic_common.noncritical_publisher.NonCriticalPublisher` (its ``publish`` is
  the loop's hand-over; the rclpy Publisher under it is written by the writer thread and is
  not counted) - is timed (monotonic start, wall duration) and tagged with its topic; saved as
  ``.npz`` at shutdown;
* victims, killed in rotation (``kill -9`` of the process group) every ``--kill-period`` and
  restarted at once (:data:`ACTIONS`: under ``graceful`` stopped with SIGINT instead - a peer
  that leaves DDS in order - and under ``quiet`` left running, the kill instants only marked:
  what the machine and three steady subscribers cost the loop without any kill):
  ``bag_recorder`` (a fresh bag each time), a second ``force_controller``
  in namespace ``/storm`` (subscribes to ``/actuator_state``, commands ``/storm/valve_command``,
  which nothing reads) and an echo subscriber (``--echo`` mode of this module: volatile,
  best effort) of ``/actuator_state``, ``/valve_command``, ``/force_controller/status``.

Figures (:func:`storm_figures`, ROS-free): per measured node over its publish() calls from
the first kill to the last kill + one period: max, p99.9, median, counts over 5 ms and over
2 ms; the plant's longest interval between successive ``/actuator_state`` publications that
overlaps [kill, kill + period] per kill (max over kills, median, kills over 5 ms); the five
slowest publish() calls with topic and time after the latest kill. Table on stdout,
``<out>/kill_storm.json`` (atomic), progress on stderr.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from hydraulic_common.core.topics import ACTUATOR_STATE, VALVE_COMMAND, recorded

from bench.storm_figures import (  # noqa: F401 - also imported from here
    FLOOR_STALL_MS, GAP_MS, SLOW_MS, STATE_TOPIC, VICTIMS, WORST, format_table, gap_figures,
    kill_gaps, machine_stalls, outside_stalls, publish_figures, storm_figures, worst_publishes)

__all__ = ['main', 'run_storm', 'publish_figures', 'kill_gaps', 'gap_figures',
           'worst_publishes', 'storm_figures', 'format_table', 'CONFIGS', 'DEFAULT_CONFIGS',
           'ACTIONS', 'TRANSPORTS', 'VICTIMS']

CONFIGS = ('loopback_udp', 'shared_memory', 'quiet', 'graceful', 'normal_service')
#: The configurations a storm runs by default (``graceful``, ``normal_service`` on request:
#: ``--configs``).
DEFAULT_CONFIGS = ('loopback_udp', 'shared_memory', 'quiet')
#: Per configuration: the DDS transport of every process and what happens to a victim at its
#: instant (``kill``: SIGKILL and restart; ``stop``: SIGINT, wait, restart; ``none``: nothing).
TRANSPORTS = {'loopback_udp': 'loopback_udp', 'shared_memory': 'shared_memory',
              'quiet': 'loopback_udp', 'graceful': 'loopback_udp',
              'normal_service': 'loopback_udp'}
ACTIONS = {'loopback_udp': 'kill', 'shared_memory': 'kill', 'quiet': 'none', 'graceful': 'stop',
           'normal_service': 'kill'}
#: Per configuration, further environment of the measured plant and controller:
#: ``normal_service`` is the loop processes' earlier scheduling - Fast DDS's service
#: threads at normal priority, CPython's 5-ms GIL switch interval - instead of the defaults of
#: :mod:`hydraulic_common.core.realtime` (service threads at SCHED_FIFO P - 10, 0.5 ms).
LOOP_ENVIRONMENT = {'normal_service': ('HYDRAULIC_DDS_SERVICE_THREADS=normal',
                                       'HYDRAULIC_GIL_SWITCH_INTERVAL_S=0.005')}
ECHO_TOPICS = (recorded(ACTUATOR_STATE), recorded(VALVE_COMMAND), '/force_controller/status')
WARMUP_S = 4.0            # [s] graph up before the first kill (discovery, matching)
#: SCHED_FIFO priority of the measured plant and controller (``KILL_STORM_PRIORITY``; 0: normal
#: scheduling), the victims at normal priority: the process layout docs/safety.md recommends
#: for a rig. Three 1 kHz subscribers restarted every few seconds need about a core of their
#: own; at equal priority on 2 cores the storm measures CPU starvation (publish() median
#: 0.29 ms against 0.08 ms, 11226 overruns in 14 s with three plain echo subscribers), not
#: what a dead peer does to a writer.
LOOP_PRIORITY = int(os.environ.get('KILL_STORM_PRIORITY', '50'))
FLOOR_PRIORITY = LOOP_PRIORITY + 1 if LOOP_PRIORITY else 0
#: [s] A victim stopped with SIGINT (``graceful``) that has not exited after this is killed.
LEAVE_TIMEOUT_S = 30.0


def _progress(text: str) -> None:
    print(f'[kill_storm {time.strftime("%H:%M:%S")}] {text}', file=sys.stderr, flush=True)


# ---------------------------------------------------------------- the measured nodes

_ROW = np.dtype([('topic', np.int16), ('start', np.int64), ('wall', np.int64)])


class _PublishLog:
    """Preallocated (topic, start, wall) rows; ``record`` is safe from several threads
    (``next`` of an itertools counter is atomic under the GIL). The rows live in a shared
    memory map of ``<out>.rows`` (topics in ``<out>.topics.json``), so that they survive a
    process that hangs and must be killed (the shared-memory configuration's plant did, at
    the end of a storm): :func:`load_publish_log` reads them back."""

    def __init__(self, capacity: int, out: str) -> None:
        self.topics: list[str] = []
        self._out = out
        rows = np.lib.format.open_memmap(out + '.rows', mode='w+', dtype=_ROW, shape=(capacity,))
        self.index, self.start, self.wall = rows['topic'], rows['start'], rows['wall']
        self._rows = rows
        self._next = itertools.count()
        self.lost = 0

    def wrap(self, publisher, topic: str) -> None:
        topic_index = len(self.topics)
        self.topics.append(topic)
        with open(self._out + '.topics.json', 'w') as f:
            json.dump(self.topics, f)
        publish = publisher.publish
        index, start_log, wall_log, counter = self.index, self.start, self.wall, self._next
        clock = time.monotonic_ns

        def timed_publish(*args, **kwargs):
            start = clock()
            try:
                return publish(*args, **kwargs)
            finally:
                wall = clock() - start
                row = next(counter)
                if row < index.size:
                    index[row], start_log[row], wall_log[row] = topic_index, start, wall
                else:
                    self.lost += 1
        publisher.publish = timed_publish

    def instrument(self, node) -> None:
        """Every Publisher of ``node`` and every NonCriticalPublisher (not the Publisher it
        writes through in its thread: that write is not the loop's)."""
        noncritical = list(getattr(node, '_noncritical', []))
        inner = {id(p.publisher) for p in noncritical}
        for publisher in list(node.publishers):
            if id(publisher) not in inner:
                self.wrap(publisher, publisher.topic_name)
        for publisher in noncritical:
            self.wrap(publisher, publisher.topic_name)

    def save(self, path: str) -> None:
        rows = min(next(self._next), self.index.size)
        np.savez(path, topics=np.asarray(self.topics, dtype=str),
                 topic_index=self.index[:rows], start_ns=self.start[:rows],
                 wall_ns=self.wall[:rows], lost=np.int64(self.lost))


def load_publish_log(path: Path) -> dict[str, np.ndarray] | None:
    """The publish log saved at ``path`` or, if its process never saved it (killed), what its
    memory map holds (rows up to the first unwritten one; ``killed`` True); None if neither."""
    if path.exists():
        with np.load(path) as data:
            return {name: data[name] for name in data.files} | {'killed': False}
    rows_path, topics_path = Path(f'{path}.rows'), Path(f'{path}.topics.json')
    if not (rows_path.exists() and topics_path.exists()):
        return None
    rows = np.load(rows_path, mmap_mode='r')
    used = int(np.argmax(rows['start'] == 0)) if np.any(rows['start'] == 0) else len(rows)
    return {'topics': np.asarray(json.loads(topics_path.read_text()), dtype=str),
            'topic_index': np.array(rows['topic'][:used]),
            'start_ns': np.array(rows['start'][:used]), 'wall_ns': np.array(rows['wall'][:used]),
            'lost': np.int64(0), 'killed': True}


def _timed(node_class, out: str, capacity: int):
    class Timed(node_class):
        def __init__(self, **kwargs) -> None:
            super().__init__(**kwargs)
            self._storm_log = _PublishLog(capacity, out)
            self._storm_log.instrument(self)

        def on_shutdown(self) -> None:
            self._storm_log.save(out)        # first: the storm is over, the wait below is not
            super().on_shutdown()

    Timed.__name__ = f'Storm{node_class.__name__}'
    return Timed


def _role(argv: list[str]) -> int:
    """``plant|controller OUT CAPACITY --ros-args ...``: the node with every publish() timed."""
    from hydraulic_common.node_runtime import run_nodes

    role, out, capacity, ros = argv[0], argv[1], int(argv[2]), argv[3:]
    if role == 'plant':
        from hydraulic_plant_sim.plant_sim_node import PlantSimNode as node_class
    else:
        from hydraulic_controllers.force_controller_node import ForceControllerNode as node_class
    timed = _timed(node_class, out, capacity)
    return run_nodes([lambda: timed(cli_args=ros, use_global_arguments=False)], ['kill_storm'])


def _echo() -> int:
    """A plain subscriber of :data:`ECHO_TOPICS` (volatile, best effort: as ``ros2 topic echo``
    subscribes to the realtime streams, hydraulic_common.qos), until killed."""
    import rclpy
    from hydraulic_interfaces.msg import ActuatorState, ControllerStatus, ValveCommand
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                     reliability=ReliabilityPolicy.BEST_EFFORT,
                     durability=DurabilityPolicy.VOLATILE)
    rclpy.init()
    node = rclpy.create_node('kill_storm_echo')
    for topic, kind in zip(ECHO_TOPICS, (ActuatorState, ValveCommand, ControllerStatus)):
        node.create_subscription(kind, topic, lambda _m: None, qos)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, Exception):
        pass
    return 0


# ---------------------------------------------------------------- the storm

def _start_module(group, name: str, words: list[str], prefix: tuple[str, ...] = (),
                  module: str = 'bench.kill_storm'):
    """Like ``ProcessGroup.start``, for ``python -m MODULE WORDS`` (the group stops it with
    the others)."""
    from hydraulic_scenarios.launch_free import NodeProcess

    command = [*prefix, sys.executable, '-m', module, *words]
    node = NodeProcess(name, command, group.log_dir / f'{name}.log')
    with open(node.log_path, 'wb') as log:
        log.write(('$ ' + ' '.join(command) + '\n').encode())
        log.flush()
        node.process = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT,
                                        stdin=subprocess.DEVNULL, env=group.env,
                                        start_new_session=True)
    group.nodes.append(node)
    return node


_LOOP = ('env', f'HYDRAULIC_REALTIME_PRIORITY={LOOP_PRIORITY}')
_FLOOR = ('env', f'HYDRAULIC_REALTIME_PRIORITY={FLOOR_PRIORITY}')


def _start_victim(group, victim: str, serial: int, out: Path):
    from hydraulic_scenarios.launch_free import ros_args

    from bench.graph import NORMAL_PRIORITY, _controller_parameters

    name = f'{victim}_{serial}'
    if victim == 'bag_recorder':
        return group.start(name, 'hydraulic_recording', 'bag_recorder', ros_args(
            {'topics': list(ECHO_TOPICS), 'output_path': str(out / 'bags' / f'bag_{serial}')}),
            prefix=NORMAL_PRIORITY)
    if victim == 'storm_controller':
        return group.start(name, 'hydraulic_controllers', 'force_controller', ros_args(
            _controller_parameters(), {'__node': 'storm_controller', '__ns': '/storm',
                                       ACTUATOR_STATE: recorded(ACTUATOR_STATE)}),
            prefix=NORMAL_PRIORITY)
    return _start_module(group, name, ['--echo'], prefix=NORMAL_PRIORITY)


def _reap(group, leaving: list) -> list:
    """The victims of ``leaving`` (node, deadline) still running; those gone are reaped, those
    past their deadline killed."""
    still = []
    for node, deadline in leaving:
        if node.process.poll() is None and time.monotonic() < deadline:
            still.append((node, deadline))
            continue
        if node.process.poll() is None:
            node.kill()
        node.process.wait()
        node.returncode = 0        # stopped on purpose
    return still


def _kill(group, node) -> None:
    """SIGKILL to ``node``'s process group, reaped. What a killed process leaves in /dev/shm
    under the shared-memory configuration stays there, as it would on a rig."""
    node.kill()
    node.process.wait()
    node.returncode = 0            # killed on purpose: not a failure of the group
    group.nodes.remove(node)


def run_storm(config: str, kills: int, kill_period_s: float, out: Path) -> dict:
    """One storm under ``config`` (one of :data:`CONFIGS`); its figures."""
    from hydraulic_common.core.dds_transport import loopback_environment, shared_memory_environment
    from hydraulic_scenarios.launch_free import ProcessGroup, child_environment, ros_args

    from bench.graph import _controller_parameters, bench_pythonpath

    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    environment = (loopback_environment if TRANSPORTS[config] == 'loopback_udp'
                   else shared_memory_environment)
    action = ACTIONS[config]
    env = environment(child_environment({'PYTHONPATH': bench_pythonpath()}))
    plant_out, controller_out = out / 'plant_publish.npz', out / 'controller_publish.npz'
    # rows: ~1.1 k publish() per second (plant), margin for start-up and shutdown
    capacity = str(int((WARMUP_S + (kills + 1) * kill_period_s + 120.0) * 3000))
    kills_ns: list[int] = []
    kill_victims: list[str] = []
    loads: list[float] = []
    victims_killed: dict[str, int] = {v: 0 for v in VICTIMS}
    leaving: list = []             # graceful: victims told to stop, not yet exited
    try:
        with ProcessGroup(out / 'logs', env=env, stop_timeout_s=30.0) as group:
            loop = (*_LOOP, *LOOP_ENVIRONMENT.get(config, ()))
            controller = _start_module(group, 'force_controller', [
                'controller', str(controller_out), capacity, *ros_args(_controller_parameters())],
                prefix=loop)
            time.sleep(1.0)            # the controller up before the plant's first sample
            plant = _start_module(group, 'plant_sim', [
                'plant', str(plant_out), capacity,
                *ros_args({'mode': 'realtime', 'start_paused': False})], prefix=loop)
            # The machine's own stalls, measured beside the storm (bench.sleep_floor's bare loop).
            floor_out = out / 'floor_timing.npz'
            floor_s = WARMUP_S + (kills + 1) * kill_period_s + 2.0
            floor = _start_module(group, 'sleep_floor', ['--out', str(floor_out), '--duration',
                                                         repr(floor_s)], module='bench.sleep_floor',
                                  prefix=_FLOOR)
            victims = {v: _start_victim(group, v, 0, out) for v in VICTIMS}
            serial = 1
            deadline = time.monotonic() + WARMUP_S
            while time.monotonic() < deadline:
                group.check_alive()
                time.sleep(0.1)
            next_kill = time.monotonic()
            for kill in range(kills):
                victim = VICTIMS[kill % len(VICTIMS)]
                now = time.monotonic()
                if next_kill > now:
                    time.sleep(next_kill - now)
                group.check_alive()
                kills_ns.append(time.monotonic_ns())
                kill_victims.append(victim)
                loads.append(os.getloadavg()[0])
                leaving = _reap(group, leaving)
                if action != 'none':
                    if action == 'kill':
                        _kill(group, victims[victim])
                    else:
                        # SIGINT, and the replacement at once: a slow exit does not shift the
                        # storm's schedule (the old one is reaped at the next instants)
                        victims[victim].signal(signal.SIGINT)
                        # Out of the group's checks: a SIGINT that lands while the victim is
                        # still importing ends it with 1 (a KeyboardInterrupt), a stop all the same.
                        group.nodes.remove(victims[victim])
                        leaving.append((victims[victim], time.monotonic() + LEAVE_TIMEOUT_S))
                    victims[victim] = _start_victim(group, victim, serial, out)
                    serial += 1
                    victims_killed[victim] += 1
                _progress(f'{config}: {action} {kill + 1}/{kills} {victim} '
                          f'(load {os.getloadavg()[0]:.2f})')
                next_kill += kill_period_s
            time.sleep(max(0.0, next_kill - time.monotonic()))   # the last kill's window
            for node in victims.values():
                group.stop(node)
            for node, _deadline in leaving:
                group.stop(node)
                node.returncode = 0
            leaving = []
            floor_deadline = time.monotonic() + 30.0
            while floor.process.poll() is None and time.monotonic() < floor_deadline:
                time.sleep(0.1)
            # the controller first: its last zero command still reaches the plant
            code = {'force_controller': group.stop(controller), 'plant_sim': group.stop(plant)}
    finally:                       # graceful victims still leaving when a check failed
        for node, _deadline in leaving:
            if node.process.poll() is None:
                node.kill()
    period_ns = int(kill_period_s * 1e9)
    result = {'action': action, 'transport': TRANSPORTS[config],
              'loop_environment': list(LOOP_ENVIRONMENT.get(config, ())),
              'kills_done': len(kills_ns), 'victims_killed': victims_killed,
              'kill_victims': kill_victims,
              'load': {'min': min(loads, default=math.nan),
                       'median': float(np.median(loads)) if loads else math.nan,
                       'max': max(loads, default=math.nan)},
              'exit_codes': code, 'kills_ns': kills_ns,
              # overruns, samples skipped, watchdog trips: how loaded the machine was
              'plant_summary': _last_line(plant.log_path, 'stopped at step')}
    stalls = None
    if floor_out.exists():
        with np.load(floor_out) as data:
            stalls = machine_stalls(data['publish_s'])
        window = (np.asarray(kills_ns[:1]), np.asarray(kills_ns[-1:]) + period_ns)
        if kills_ns:
            result['machine_stalls'] = int(np.count_nonzero(
                (stalls[:, 0] >= window[0][0]) & (stalls[:, 0] <= window[1][0])))
    for role, path in (('plant', plant_out), ('controller', controller_out)):
        log = load_publish_log(path)
        if log is None:
            result[role] = {'error': f'no publish log {path} (exit {code})'}
            continue
        result[role] = storm_figures(log, np.asarray(kills_ns), period_ns,
                                     STATE_TOPIC if role == 'plant' else None, stalls)
        result[role]['rows_lost'] = int(log['lost'])
        # Did not stop within the group's timeout and was killed: its log is the memory map's.
        result[role]['killed_at_the_end'] = bool(log['killed'])
    return result


def _last_line(path: Path, marker: str) -> str | None:
    try:
        lines = path.read_text(errors='replace').splitlines()
    except OSError:
        return None
    found = [line.split(']: ', 1)[-1] for line in lines if marker in line]
    return found[-1] if found else None


def _configs(text: str) -> list[str]:
    import argparse

    names = [part.strip() for part in text.split(',')]
    if not names or any(name not in CONFIGS for name in names) or len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(
            f'{text!r} is not a comma-separated list of {" and ".join(CONFIGS)}')
    return names


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ['--echo']:
        return _echo()
    if argv[:1] in (['plant'], ['controller']):
        return _role(argv)
    from hydraulic_common.core.atomic_file import write_atomically
    from hydraulic_common.core.cli import (ArgumentParser, output_directory, positive_float,
                                           positive_int)

    parser = ArgumentParser(prog='kill_storm', description=__doc__.split('\n\n')[0])
    parser.add_argument('--kills', type=positive_int, default=100)
    parser.add_argument('--kill-period', type=positive_float, default=2.0, help='[s]')
    parser.add_argument('--configs', type=_configs, default=list(DEFAULT_CONFIGS),
                        help=f'comma-separated, of {",".join(CONFIGS)}')
    parser.add_argument('--out', type=output_directory, default=Path('out/bench/kill_storm'))
    parser.add_argument('--write-docs', action='store_true',
                        help='write the table into docs/safety.md (its kill_storm:latest block)')
    args = parser.parse_args(argv)
    result = run(args.kills, args.kill_period, args.configs, args.out)
    print(format_table(result))
    write_atomically(args.out / 'kill_storm.json', json.dumps(result, indent=1) + '\n')
    _progress(f'wrote {args.out / "kill_storm.json"}')
    if args.write_docs:
        _progress(f'wrote {write_docs(result)}')
    return 0


DOCS_PAGE = Path('docs/safety.md')


def docs_head(result: dict) -> str:
    """The line above the table in docs/safety.md: the command, when, the layout."""
    return (f'`python -m bench.kill_storm --kills {result["kills"]} --kill-period '
            f'{result["kill_period_s"]:g}`, {result.get("started", "?")}, this machine '
            f'(2 cores); plant and controller under SCHED_FIFO '
            f'{result.get("loop_priority", "?")}, the victims at normal priority; the '
            f'configurations one after the other:')


def write_docs(result: dict, page: Path = DOCS_PAGE) -> Path:
    """Replace the ``kill_storm:latest`` block of ``page`` by this storm's table."""
    from bench.report import write_doc_block

    return write_doc_block(page, 'kill_storm', docs_head(result), format_table(result))


def run(kills: int, kill_period_s: float, configs: list[str], out: Path) -> dict:
    """Every storm of ``configs``, one after the other; the JSON result."""
    out.mkdir(parents=True, exist_ok=True)
    result = {'kills': kills, 'kill_period_s': kill_period_s, 'warmup_s': WARMUP_S,
              'loop_priority': LOOP_PRIORITY,
              'started': time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime()),
              'victims': list(VICTIMS), 'configs': {}}
    from hydraulic_common.core.atomic_file import write_atomically

    for config in configs:
        _progress(f'{config}: {kills} kills every {kill_period_s:g} s after {WARMUP_S:g} s')
        result['configs'][config] = run_storm(config, kills, kill_period_s, out / config)
        # after each configuration: a storm stopped later keeps what it has measured
        write_atomically(out / 'kill_storm.json', json.dumps(result, indent=1) + '\n')
    return result


if __name__ == '__main__':
    raise SystemExit(main())
