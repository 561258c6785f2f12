"""The loops measured as separate processes: plant_sim + force_controller (+ bag_recorder),
the two ping-pong baselines, and the plant's watchdog when the controller dies.

Every process runs as a user would start it (``install/<pkg>/lib/<pkg>/<exe> --ros-args ...``,
or ``python -m bench.<baseline>``) with DDS on loopback. Timing comes from the timestamps the
plant records itself (``timing_log_path``, see
:class:`hydraulic_common.core.timing_log.StepTimingLog`) - no probe node subscribes to the 1 kHz
topics, so nothing extra loads the loop. CPU is read from ``/proc/<pid>/stat`` (user + system
time) over the measured window.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from hydraulic_common.core.topics import ACTUATOR_STATE, PLANT_STATUS, VALVE_COMMAND, recorded
from hydraulic_scenarios.launch_free import (GraphProbe, LaunchError, ProcessGroup,
                                             child_environment, ros_args)

from bench.stats import loop_figures
from bench.udp_pingpong import free_udp_port

__all__ = ['GraphRun', 'run_graph', 'run_realtime_disturbance', 'lockstep_disturbance',
           'run_naive_rclpy', 'run_udp', 'run_watchdog', 'watchdog_times', 'RECORDED_TOPICS']

WARMUP_S = 1.0       # [s] left out at the start of every run (discovery, first allocations)
TAIL_S = 0.5         # [s] the plant runs on after the measured window (CPU is read before)
RECORDED_TOPICS = (recorded(ACTUATOR_STATE), recorded(VALVE_COMMAND), recorded(PLANT_STATUS),
                   '/force_controller/status')
_CLOCK_TICKS_S = os.sysconf('SC_CLK_TCK')


def _stat_fields(pid: int) -> list[str]:
    with open(f'/proc/{pid}/stat') as stat:
        return stat.read().rsplit(')', 1)[1].split()


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of process ``pid`` and its descendants so far [s] (a node
    started through ``ros2 run`` is the wrapper's child)."""
    children: dict[int, list[int]] = {}
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit():
            try:
                children.setdefault(int(_stat_fields(int(entry.name))[1]), []).append(
                    int(entry.name))
            except (OSError, IndexError, ValueError):
                continue
    total, pending = 0.0, [pid]
    while pending:
        current = pending.pop()
        try:
            fields = _stat_fields(current)
        except OSError:
            continue
        total += (int(fields[11]) + int(fields[12])) / _CLOCK_TICKS_S
        pending += children.get(current, [])
    return total


class AllProcessesCpu:
    """CPU time used by every process of the machine, kernel threads included, since the
    first :meth:`sample` [s]: the sum, over the processes alive at a sample, of what each used
    since the previous sample (all of it for one started meanwhile). Precise per process (the
    scheduler's run time), where ``/proc/stat``'s busy ticks are sampled at the timer tick and
    miss much of a loop that sleeps in phase with it. Never decreases: a process that ends
    takes its time with it from a plain sum, here only what it used after its last sample is
    missed."""

    def __init__(self) -> None:
        self._last: dict[int, int] = {}       # pid -> utime + stime [ticks] at the last sample
        self.total_s = 0.0

    def sample(self) -> float:
        now: dict[int, int] = {}
        for entry in Path('/proc').iterdir():
            if entry.name.isdigit():
                try:
                    fields = _stat_fields(int(entry.name))
                    now[int(entry.name)] = int(fields[11]) + int(fields[12])
                except (OSError, IndexError, ValueError):
                    continue
        if self._last:
            self.total_s += sum(max(ticks - self._last.get(pid, 0), 0)
                                for pid, ticks in now.items()) / _CLOCK_TICKS_S
        self._last = now
        return self.total_s


def machine_ticks() -> tuple[int, int, int]:
    """The machine's CPU time so far, all CPUs, in clock ticks (``/proc/stat``): (total,
    idle + iowait, steal: time the hypervisor gave the virtual CPUs to someone else)."""
    with open('/proc/stat') as f:
        fields = [int(v) for v in f.readline().split()[1:]]
    # user nice system idle iowait irq softirq steal (guest time is inside user already)
    return sum(fields[:8]), fields[3] + fields[4], fields[7]


class CpuWindow:
    """CPU % of one core of several processes between :meth:`begin` and :meth:`end`, and
    how busy the whole machine was meanwhile (:attr:`machine`: % of all CPUs busy, and
    stolen by the hypervisor): what a bad run of the loop had around it."""

    def __init__(self, pids: dict[str, int]) -> None:
        self.pids = pids
        self._begin: dict[str, float] = {}
        self._begin_s = 0.0
        self._machine = (0, 0, 0)
        self.percent: dict[str, float] = {}
        self.machine: dict[str, float] = {}

    def begin(self) -> None:
        self._begin_s = time.monotonic()
        self._begin = {name: cpu_seconds(pid) for name, pid in self.pids.items()}
        self._machine = machine_ticks()

    def end(self) -> dict[str, float]:
        elapsed_s = time.monotonic() - self._begin_s
        self.percent = {name: 100.0 * (cpu_seconds(pid) - self._begin[name]) / elapsed_s
                        for name, pid in self.pids.items()}
        total, idle, steal = (now - then for now, then in zip(machine_ticks(), self._machine))
        total = max(total, 1)
        self.machine = {'machine_busy_percent': 100.0 * (total - idle) / total,
                        'machine_steal_percent': 100.0 * steal / total}
        return self.percent


@dataclass
class GraphRun:
    """The figures of one run: loop figures, CPU per process, recorder counts if recording."""

    loop: dict[str, float]
    cpu_percent: dict[str, float]
    recorder: dict[str, dict[str, int]] = field(default_factory=dict)
    extra: dict[str, float] = field(default_factory=dict)


def load_timing(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return {name: data[name] for name in data.files}


def _sleep_until(deadline_s: float) -> None:
    remaining = deadline_s - time.monotonic()
    if remaining > 0:
        time.sleep(remaining)


def _controller_parameters() -> dict[str, object]:
    # The paper's co-state strategy on a 500 N set point: a loop with an observer, as in the demo.
    return {'strategy': 'state_feedback_integral', 'reference_force_n': 500.0}


def _bag_counts(path: Path) -> dict[str, int]:
    from rosbags.rosbag2 import Reader

    with Reader(path) as reader:
        return {connection.topic: connection.msgcount for connection in reader.connections}


def _answered(log_text: str) -> int:
    match = re.search(r'answered (\d+) samples', log_text)
    if match is None:
        raise LaunchError('force_controller did not report how many samples it answered')
    return int(match.group(1))


def output_paths(out_dir: Path) -> tuple[Path, Path]:
    """The plant's timing log and the bag of a run in ``out_dir`` (an old bag removed)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    bag_path = out_dir / 'bag'
    if bag_path.exists():
        import shutil
        shutil.rmtree(bag_path)
    return out_dir / 'plant_timing.npz', bag_path


#: CPUs of the loop's two processes - the plant and the controller - when the bench pins them
#: (``HYDRAULIC_CPU_AFFINITY``; ``--pin 0`` / BENCH_PIN_CPUS=0 leaves them to the kernel).
#: None: not pinned. The recorder, the composed process and the baselines are never pinned:
#: pinned, the naive loop's busy executor at SCHED_FIFO starves its own DDS threads on their
#: one CPU (in a short bench of 2026-12-24: round trip p50 1054 us, 44.5 % stale steps; it is
#: measured as a user would run it). Set by ``python -m bench`` (the machine needs two CPUs).
LOOP_CPUS: tuple[str, str] | None = None


def machine_loop_cpus() -> tuple[str, str] | None:
    """The first two CPUs this process may use, for the loop's two processes; None with one."""
    cpus = sorted(os.sched_getaffinity(0))
    return (str(cpus[0]), str(cpus[1])) if len(cpus) >= 2 else None


def loop_cpu(role: int, cpus: tuple[str, str] | None = None) -> dict[str, str]:
    """The environment that pins the loop's process ``role`` (0: the plant, 1: the controller)
    to its CPU of ``cpus`` (default :data:`LOOP_CPUS`); empty when not pinned."""
    cpus = LOOP_CPUS if cpus is None else cpus
    return {} if cpus is None else {'HYDRAULIC_CPU_AFFINITY': cpus[role]}


def pin_prefix(role: int, cpus: tuple[str, str] | None = None) -> tuple[str, ...]:
    """The command prefix that pins process ``role`` (:func:`loop_cpu`); () if not pinned."""
    pins = loop_cpu(role, cpus)
    return ('env', *(f'{name}={value}' for name, value in pins.items())) if pins else ()


#: Prefix of a process that must run at normal priority whatever the loop's: the recorder
#: (docs/safety.md, "On a rig": the loop's processes under SCHED_FIFO, what records or watches
#: them below, so that a slow disk or a backlog cannot take the loop's CPU).
NORMAL_PRIORITY = ('env', '-u', 'HYDRAULIC_REALTIME_PRIORITY')


def start_recorder(group: ProcessGroup, probe: GraphProbe, bag_path: Path):
    """bag_recorder of :data:`RECORDED_TOPICS` into ``bag_path``, at normal priority; returns
    it and the condition that it is ready (for ``probe.wait_until``)."""
    recorder = group.start('bag_recorder', 'hydraulic_recording', 'bag_recorder',
                           ros_args({'topics': list(RECORDED_TOPICS),
                                     'output_path': str(bag_path)}), prefix=NORMAL_PRIORITY)
    return recorder, probe.latched_flag('/bag_recorder/ready')


def start_realtime_plant(group: ProcessGroup, timing_path: Path, duration_s: float,
                         parameters: dict[str, object] | None = None,
                         prefix: tuple[str, ...] = ()):
    """plant_sim in realtime mode, paused until ``~/start``, recording its timing log
    (``prefix``: e.g. :func:`pin_prefix`)."""
    return group.start('plant_sim', 'hydraulic_plant_sim', 'plant_sim', ros_args({
        'mode': 'realtime', 'start_paused': True, 'duration_s': duration_s,
        'timing_log_path': str(timing_path), **(parameters or {})}), prefix=prefix)


def run_graph(out_dir: Path, duration_s: float, record: bool,
              env: dict[str, str] | None = None,
              plant_parameters: dict[str, object] | None = None,
              composed: bool = False) -> GraphRun:
    """plant_sim (realtime) + force_controller (+ bag_recorder) for ``duration_s`` measured
    (``plant_parameters``: further plant_sim parameters, e.g. for an A/B comparison), as
    separate processes or (``composed``) all in one ``compose`` process."""
    timing_path, bag_path = output_paths(out_dir)
    timing_path.unlink(missing_ok=True)      # composed: its appearance marks the plant's end
    plant_arguments = ros_args({'mode': 'realtime', 'start_paused': True,
                                'duration_s': WARMUP_S + duration_s + TAIL_S,
                                'timing_log_path': str(timing_path), **(plant_parameters or {})})
    controller_arguments = ros_args(_controller_parameters())
    recorder_arguments = ros_args({'topics': list(RECORDED_TOPICS), 'output_path': str(bag_path)})
    probe = GraphProbe('bench_probe')
    try:
        with ProcessGroup(out_dir / 'logs', env=child_environment(env)) as group:
            ready = probe.latched_flag('/bag_recorder/ready') if record else None
            if composed:
                words = (['bag_recorder', *recorder_arguments, '--'] if record else []) + [
                    'plant_sim', *plant_arguments, '--', 'force_controller',
                    *controller_arguments]
                plant = controller = recorder = group.start(
                    'composed', 'hydraulic_scenarios', 'compose', words)
                pids = {'composed': plant.process.pid}
            else:
                if record:
                    recorder = group.start('bag_recorder', 'hydraulic_recording',
                                           'bag_recorder', recorder_arguments,
                                           prefix=NORMAL_PRIORITY)
                plant = group.start('plant_sim', 'hydraulic_plant_sim', 'plant_sim',
                                    plant_arguments, prefix=pin_prefix(0))
                controller = group.start('force_controller', 'hydraulic_controllers',
                                         'force_controller', controller_arguments,
                                         prefix=pin_prefix(1))
                pids = {'plant_sim': plant.process.pid,
                        'force_controller': controller.process.pid}
                if record:
                    pids['bag_recorder'] = recorder.process.pid
            subscribers = 2 if record else 1
            probe.wait_until(
                lambda: (len(probe.subscribers(recorded(ACTUATOR_STATE))) >= subscribers
                         and 'force_controller' in probe.publishers(recorded(VALVE_COMMAND))),
                60.0, 'plant_sim and force_controller in the graph', group)
            if record:
                probe.wait_until(ready, 60.0, 'bag_recorder ready', group)
            probe.spin_for(1.0)       # matching completes a little after discovery
            cpu = CpuWindow(pids)
            probe.call_trigger('/plant_sim/start', 30.0)
            started_s = time.monotonic()
            _sleep_until(started_s + WARMUP_S)
            cpu.begin()
            _sleep_until(started_s + WARMUP_S + duration_s)
            cpu_percent = cpu.end()
            if composed:              # the plant's timing log is written when it has finished
                probe.wait_until(lambda: timing_path.exists(), 30.0, 'the plant to finish',
                                 group)
                probe.spin_for(0.5)   # the recorder takes what the plant sent last
            else:
                group.wait(plant, 30.0)
                group.stop(controller)
                if record:
                    group.stop(recorder)
            group.stop_all()
    finally:
        probe.close()
    log = load_timing(timing_path)
    figures = loop_figures(log, WARMUP_S, duration_s)
    run = GraphRun(figures, cpu_percent,
                   extra={**cpu.machine, 'plant_overruns': float(log['overruns']),
                          'plant_samples_skipped': float(log['samples_skipped']),
                          'watchdog_trips': float(log['watchdog_trips'])})
    if record:
        answered = _answered(controller.log_path.read_text(errors='replace'))
        steps = int(np.unique(log['publish_sequence']).size)   # samples published
        expected = {recorded(ACTUATOR_STATE): steps, recorded(VALVE_COMMAND): answered + 1,
                    '/force_controller/status': answered,
                    recorded(PLANT_STATUS): int(log['statuses_published'])}
        written = _bag_counts(bag_path)
        run.recorder = {topic: {'expected': expected[topic],
                                'written': int(written.get(topic, 0))}
                        for topic in RECORDED_TOPICS}
    return run


def run_realtime_disturbance(out_dir: Path, composed: bool) -> dict:
    """Conrad & Jensen's disturbance experiment (strategy 4, ``state_feedback_integral``,
    500 N, rod moved 0.03 m at 1 Hz, 1 s step + 3 periods) with the plant in realtime, through
    the graph separate or composed; its force amplitude from the bag (time = sequence / rate)."""
    from hydraulic_scenarios.force_scenario import (analyse_force_run, load_force_run,
                                                    run_force_scenario)

    scenario = disturbance_scenario()
    run = run_force_scenario(scenario, out_dir, progress=False, mode='realtime',
                             composed=composed)
    data = load_force_run(run.bag_path)
    data['time_s'] = data['sequence'] / scenario.sample_rate_hz
    metrics = analyse_force_run(data, scenario)
    return {'amplitude_pct': metrics['disturbance']['amplitude_pct_of_reference'],
            'missing_samples': metrics['missing_samples'],
            'unanswered_samples': metrics['unanswered_samples'], 'wall_s': run.wall_time_s}


def lockstep_disturbance(out_dir: Path) -> dict:
    """The same experiment in lockstep (separate processes; composed is bit-identical)."""
    from hydraulic_scenarios.force_scenario import (analyse_force_run, load_force_run,
                                                    run_force_scenario)

    scenario = disturbance_scenario()
    run = run_force_scenario(scenario, out_dir, progress=False, composed=False)
    metrics = analyse_force_run(load_force_run(run.bag_path), scenario)
    return {'amplitude_pct': metrics['disturbance']['amplitude_pct_of_reference'],
            'wall_s': run.wall_time_s}


def disturbance_scenario():
    from hydraulic_scenarios.force_scenario import ForceScenario

    return ForceScenario(reference_force_n=500.0, disturbance_amplitude_m=0.03,
                         disturbance_frequency_hz=1.0, disturbance_periods=3,
                         controller_parameters={'strategy': 'state_feedback_integral'})


def _python_module(module: str, *arguments: str) -> list[str]:
    return [sys.executable, '-m', module, *arguments]


def _run_pingpong(out_dir: Path, module: str, duration_s: float, ping_args: list[str],
                  pong_args: list[str]) -> GraphRun:
    out_dir.mkdir(parents=True, exist_ok=True)
    timing_path = out_dir / 'ping_timing.npz'
    started_path = out_dir / 'ping_started'
    started_path.unlink(missing_ok=True)
    env = child_environment({'PYTHONPATH': bench_pythonpath()})
    logs = {name: open(out_dir / f'{name}.log', 'wb') for name in ('ping', 'pong')}
    pong = subprocess.Popen(_python_module(module, 'pong', *pong_args), env=env,
                            stdout=logs['pong'], stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, start_new_session=True)
    ping = subprocess.Popen(_python_module(module, 'ping', '--out', str(timing_path),
                                           '--started-file', str(started_path),
                                           '--duration', repr(WARMUP_S + duration_s + TAIL_S),
                                           *ping_args), env=env,
                            stdout=logs['ping'], stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        cpu = CpuWindow({'ping': ping.pid, 'pong': pong.pid})
        deadline_s = time.monotonic() + 60.0
        while not started_path.exists():     # the ping begins once the pong answers
            if ping.poll() is not None:
                raise LaunchError(f'{module} ping exited with {ping.returncode}')
            if time.monotonic() > deadline_s:
                raise LaunchError(f'{module} ping did not start within 60 s')
            time.sleep(0.01)
        started_s = time.monotonic()
        _sleep_until(started_s + WARMUP_S)
        cpu.begin()
        _sleep_until(started_s + WARMUP_S + duration_s)
        cpu_percent = cpu.end()
        if ping.wait(timeout=60.0) != 0:
            raise LaunchError(f'{module} ping exited with {ping.returncode}')
    finally:
        for process in (ping, pong):
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
                try:
                    process.wait(5.0)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait()
        for log in logs.values():
            log.close()
    figures = loop_figures(load_timing(timing_path), WARMUP_S, duration_s)
    return GraphRun(figures, cpu_percent)


def bench_pythonpath() -> str:
    root = str(Path(__file__).resolve().parent.parent)
    existing = os.environ.get('PYTHONPATH', '')
    return root + (os.pathsep + existing if existing else '')


def run_naive_rclpy(out_dir: Path, duration_s: float) -> GraphRun:
    return _run_pingpong(out_dir, 'bench.naive_rclpy', duration_s, [], [])


def run_udp(out_dir: Path, duration_s: float) -> GraphRun:
    port = str(free_udp_port())
    return _run_pingpong(out_dir, 'bench.udp_pingpong', duration_s, ['--port', port],
                         ['--port', port])


def run_watchdog(out_dir: Path, trials: int, command_timeout_s: float = 0.02) -> dict:
    """Kill -9 the controller ``trials`` times mid-run: time until the plant applies 0 A.

    For each kill: *kill -> 0 A* is from the SIGKILL to the moment the plant took the first
    step whose valve current ended at 0 (the watchdog's segment); *silent -> 0 A* is from the
    last command the plant received before the kill to that moment (the watchdog's own
    figure, to compare with ``command_timeout_s`` + one period).
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    timing_path = out_dir / 'plant_timing.npz'
    probe = GraphProbe('bench_watchdog_probe')
    accepted = {'count': 0}

    def on_status(message) -> None:
        accepted['count'] = message.commands_accepted

    from hydraulic_common.qos import stream_subscriber_qos
    from hydraulic_interfaces.msg import PlantStatus
    probe.node.create_subscription(PlantStatus, recorded(PLANT_STATUS), on_status,
                                   stream_subscriber_qos(realtime=True))
    kills: list[float] = []
    try:
        with ProcessGroup(out_dir / 'logs') as group:
            group.start('plant_sim', 'hydraulic_plant_sim', 'plant_sim', ros_args({
                'mode': 'realtime', 'command_timeout_s': command_timeout_s,
                'timing_log_path': str(timing_path)}))
            for trial in range(trials):
                name = f'force_controller_{trial}'
                controller = group.start(name, 'hydraulic_controllers', 'force_controller',
                                         ros_args(_controller_parameters(), {'__node': name}))
                # Commanding for a while: the plant (plant_status, 10 Hz) has taken 500 more.
                wanted = accepted['count'] + 500
                probe.wait_until(lambda: accepted['count'] >= wanted, 60.0,
                                 f'{name} commanding the plant', group)
                kills.append(time.monotonic())
                controller.kill()
                controller.process.wait()
                controller.returncode = 0     # killed on purpose: not a failure of the group
                probe.spin_for(0.3)           # > command_timeout_s: the watchdog has tripped
    finally:
        probe.close()
    return {'trials': len(kills), 'command_timeout_s': command_timeout_s,
            **watchdog_times(load_timing(timing_path), kills)}


def watchdog_times(log: dict[str, np.ndarray], kills_s: list[float]) -> dict:
    """Per kill (monotonic times ``kills_s``), from the plant's timing log: *kill -> 0 A* (to
    the first step after the kill that the watchdog held at 0) and *silent -> 0 A* (from the
    last command the plant received before the kill to that step) [ms]. A kill without a
    command before it or a watchdog step after it is not measured."""
    command_s = log['command_s']
    step_s, step_watchdog = log['step_s'], log['step_watchdog'].astype(bool)
    kill_to_zero, silent_to_zero = [], []
    for kill_s in kills_s:
        before = command_s[command_s <= kill_s]
        after = (step_s > kill_s) & step_watchdog
        if before.size == 0 or not after.any():
            continue
        zero_s = step_s[np.argmax(after)]
        kill_to_zero.append(zero_s - kill_s)
        silent_to_zero.append(zero_s - before[-1])
    return {'measured': len(kill_to_zero),
            'kill_to_zero_ms': [1e3 * float(v) for v in kill_to_zero],
            'silent_to_zero_ms': [1e3 * float(v) for v in silent_to_zero]}
