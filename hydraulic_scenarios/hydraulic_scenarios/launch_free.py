"""Start, watch and stop nodes as separate processes, the way ``ros2 run`` would - no launch.

A scenario (a script, a test, a CI job) uses this module instead of launch files:

* :func:`executable_command` finds ``<prefix>/lib/<pkg>/<exe>`` through the ament index
  (``share/ament_index/resource_index/packages/<pkg>`` under a prefix of AMENT_PREFIX_PATH),
  which is exactly what ``ros2 run PKG EXE`` executes; where the ``ros2`` command exists it is
  used itself.
* :class:`ProcessGroup` starts each node in its own session (so its own process group) with its
  output in a log file, and stops them in reverse order with SIGINT to that process group, as a
  terminal's Ctrl-C does (SIGKILL to the group only after a grace period), recording each exit
  code. Signalling the group matters where the command is ``ros2 run``: ros2cli runs the node as
  its child and, on Ctrl-C, keeps waiting for the child to get the signal from the terminal's
  process group; a signal sent to the ``ros2`` process alone never reaches the node.
* :class:`GraphProbe` is a small node of the scenario's own that waits until the graph is
  connected (publishers/subscribers matched), never a fixed sleep, and can follow ``/clock``.
* :func:`run_lockstep_scenario` is the one orchestration every scenario shares: recorder, the
  scenario's nodes and a paused lockstep plant as processes; wait for the recorder's latched
  ``~/ready``; release the plant (``~/start``); follow it to its end; stop the others; check
  every exit code. A scenario declares its :class:`NodeSpec` list and analyses the bag.

Every child gets DDS on loopback UDP (no shared memory) from :func:`child_environment`.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence, TextIO

from hydraulic_common.core.dds_transport import loopback_environment

__all__ = ['LaunchError', 'WaitTimeout', 'NodeProcess', 'ProcessGroup', 'GraphProbe',
           'ProgressBar', 'NodeSpec', 'ScenarioRun', 'BAG_RECORDER', 'run_lockstep_scenario',
           'check_exit_codes', 'executable_command', 'child_environment', 'ros_args',
           'process_group_members',
           'LAYOUT_VARIABLE', 'LAYOUTS', 'scenario_layout', 'compose_arguments',
           'add_layout_option', 'apply_layout_option', 'ComposedStart']


class LaunchError(RuntimeError):
    """A node could not be found, started, connected or stopped as asked."""


class WaitTimeout(LaunchError):
    """What :meth:`GraphProbe.wait_until` waited for did not happen in time."""


def child_environment(extra: dict[str, str] | None = None) -> dict[str, str]:
    """This process's environment with DDS kept on loopback UDP (the profile of
    :mod:`hydraulic_common.core.dds_transport`) and ``extra`` on top."""
    env = loopback_environment()
    env.setdefault('PYTHONUNBUFFERED', '1')
    env.setdefault('RCUTILS_LOGGING_BUFFERED_STREAM', '0')
    if extra:
        env.update(extra)
    return env


def executable_command(package: str, executable: str) -> list[str]:
    """The command line that runs ``ros2 run package executable``."""
    if shutil.which('ros2'):
        return ['ros2', 'run', package, executable]
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    for prefix in prefixes:
        marker = Path(prefix, 'share', 'ament_index', 'resource_index', 'packages', package)
        if marker.is_file():
            path = Path(prefix, 'lib', package, executable)
            if not os.access(path, os.X_OK):
                raise LaunchError(f'package {package} has no executable {executable} '
                                  f'(looked for {path})')
            return [str(path)]
    raise LaunchError(f'package {package} not found in AMENT_PREFIX_PATH '
                      f'({os.pathsep.join(prefixes) or "empty"}); source install/setup.bash')


def ros_args(parameters: dict[str, object] | None = None,
             remappings: dict[str, str] | None = None) -> list[str]:
    """``--ros-args -p name:=value ... -r from:=to ...`` for a node's command line."""
    args: list[str] = ['--ros-args']
    for name, value in (parameters or {}).items():
        if isinstance(value, bool):
            text = 'true' if value else 'false'
        elif isinstance(value, (list, tuple)):
            text = '[' + ','.join(_yaml_scalar(v) for v in value) + ']'
        else:
            text = _yaml_scalar(value)
        args += ['-p', f'{name}:={text}']
    for source, target in (remappings or {}).items():
        args += ['-r', f'{source}:={target}']
    return args


def _yaml_scalar(value: object) -> str:
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return "'" + value.replace("'", "''") + "'"
    return str(value)


def _process_group_alive(pgid: int) -> bool:
    """Whether a process of group ``pgid`` runs; zombies (exited, not yet reaped by whoever
    inherited them) do not count. Reads /proc where it exists (Linux)."""
    proc = Path('/proc')
    if not proc.is_dir():
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
        return True
    return bool(process_group_members(pgid, first_only=True))


def process_group_members(pgid: int, first_only: bool = False) -> list[int]:
    """The live processes of group ``pgid`` (a node and any wrapper that started it, e.g.
    ``ros2 run``), sorted; zombies do not count. Linux (/proc)."""
    members = []
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / 'stat').read_text()
        except OSError:
            continue
        # pid (comm) state ppid pgrp ...: comm may hold spaces and parentheses.
        fields = stat[stat.rindex(')') + 2:].split()
        if int(fields[2]) == pgid and fields[0] not in ('Z', 'X'):
            members.append(int(entry.name))
            if first_only:
                break
    return sorted(members)


def _exit_text(code: int | None) -> str:
    """``exited with 3`` / ``was killed by SIGKILL`` (a negative Popen code is a signal)."""
    if code is not None and code < 0:
        try:
            return f'was killed by {signal.Signals(-code).name} ({code})'
        except ValueError:
            pass
    return f'exited with {code}'


@dataclass
class NodeProcess:
    """One node running as a child process."""

    name: str
    command: list[str]
    log_path: Path
    process: subprocess.Popen | None = None
    returncode: int | None = None

    def running(self) -> bool:
        return self.process is not None and self.process.poll() is None

    def signal(self, sig: int) -> None:
        """Send ``sig`` to the node's process group: the node itself and, under ``ros2 run``,
        the wrapper that started it."""
        try:
            os.killpg(self.process.pid, sig)
        except ProcessLookupError:
            pass

    def kill(self) -> None:
        """SIGKILL to the whole process group (``kill -9`` of the node, wrapper or not)."""
        self.signal(signal.SIGKILL)

    def group_alive(self) -> bool:
        """Whether any process of the node's group still runs (zombies do not count)."""
        return _process_group_alive(self.process.pid)

    def log_tail(self, lines: int = 20) -> str:
        try:
            return '\n'.join(self.log_path.read_text(errors='replace').splitlines()[-lines:])
        except OSError:
            return '(no log)'


@dataclass
class ProcessGroup:
    """Nodes of one scenario; a context manager that always stops what it started."""

    log_dir: Path
    env: dict[str, str] = field(default_factory=child_environment)
    stop_timeout_s: float = 10.0
    nodes: list[NodeProcess] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.log_dir = Path(self.log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)

    def start(self, name: str, package: str, executable: str,
              arguments: Sequence[str] = (), prefix: Sequence[str] = ()) -> NodeProcess:
        """Start a node; ``prefix`` is a command that execs it (e.g. ``ip netns exec NS``)."""
        command = list(prefix) + executable_command(package, executable) + list(arguments)
        node = NodeProcess(name, command, self.log_dir / f'{name}.log')
        log = open(node.log_path, 'wb')
        log.write(('$ ' + ' '.join(command) + '\n').encode())
        log.flush()
        # Own session: a Ctrl-C at the terminal reaches this runner only, which then stops the
        # nodes in order instead of all of them racing each other.
        node.process = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT,
                                        stdin=subprocess.DEVNULL, env=self.env,
                                        start_new_session=True)
        log.close()
        self.nodes.append(node)
        return node

    def check_alive(self) -> None:
        for node in self.nodes:
            if node.process is not None and node.process.poll() is not None \
                    and node.returncode is None:
                node.returncode = node.process.returncode
                if node.returncode != 0:
                    raise LaunchError(f'{node.name} {_exit_text(node.returncode)} '
                                      f'(log {node.log_path}):\n{node.log_tail()}')

    def wait(self, node: NodeProcess, timeout_s: float,
             while_waiting: Callable[[], None] | None = None) -> int:
        """Wait for ``node`` to exit by itself; raise if it takes longer than ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while node.process.poll() is None:
            if time.monotonic() > deadline:
                raise LaunchError(f'{node.name} still running after {timeout_s:g} s:\n'
                                  f'{node.log_tail()}')
            if while_waiting is not None:
                while_waiting()
            self.check_alive()
            time.sleep(0.02)
        node.returncode = node.process.returncode
        return node.returncode

    def stop(self, node: NodeProcess, sig: int = signal.SIGINT) -> int:
        """Signal ``node``'s process group and wait until all of it has exited; SIGKILL to the
        group after ``stop_timeout_s``. Returns the exit code of the process started (with
        ``ros2 run``, the wrapper's, which passes on the node's)."""
        deadline = time.monotonic() + self.stop_timeout_s
        if node.process.poll() is None:
            node.signal(sig)
            try:
                node.process.wait(self.stop_timeout_s)
            except subprocess.TimeoutExpired:
                node.kill()
                node.process.wait()
        # The process started may be gone while its group is not (a wrapper that died of the
        # signal before its child): wait out the rest of the grace period, then kill the rest.
        while node.group_alive() and time.monotonic() < deadline:
            time.sleep(0.01)
        if node.group_alive():
            node.kill()
        node.returncode = node.process.returncode
        return node.returncode

    def stop_all(self) -> dict[str, int]:
        for node in reversed(self.nodes):
            self.stop(node)
        return {node.name: node.returncode for node in self.nodes}

    def __enter__(self) -> 'ProcessGroup':
        return self

    def __exit__(self, *exc_info) -> None:
        self.stop_all()


class GraphProbe:
    """A node of the scenario itself, to wait for connections and follow simulated time."""

    def __init__(self, name: str = 'scenario_probe', sim_time_topic: str | None = '/clock') -> None:
        """``sim_time_topic``: where :attr:`clock_s` comes from - ``/clock`` (every step in
        lockstep), a ``PlantStatus`` topic (its stamps are simulated time; a few per simulated
        second, so the plant has one reader fewer at its step rate), or None."""
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rosgraph_msgs.msg import Clock

        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.clock_s = 0.0
        self.plant_step = -1       # the latest PlantStatus.step (sim_time_topic a status)

        from hydraulic_common.conversions import stamp_to_seconds

        def on_clock(message) -> None:
            self.clock_s = stamp_to_seconds(message.clock)

        def on_status(message) -> None:
            self.clock_s = stamp_to_seconds(message.header.stamp)
            self.plant_step = max(self.plant_step, int(message.step))

        if sim_time_topic == '/clock':
            self.node.create_subscription(Clock, '/clock', on_clock, 10)
        elif sim_time_topic is not None:
            from hydraulic_interfaces.msg import PlantStatus
            self.node.create_subscription(PlantStatus, sim_time_topic, on_status, 10)

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return
            self.executor.spin_once(timeout_sec=min(remaining, 0.05))

    def wait_until(self, condition: Callable[[], bool], timeout_s: float, what: str,
                   group: ProcessGroup | None = None) -> None:
        """Spin until ``condition()`` holds; raise :class:`LaunchError` naming ``what``."""
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline:
                raise WaitTimeout(f'timed out after {timeout_s:g} s waiting for {what}')
            if group is not None:
                group.check_alive()
            self.spin_for(0.05)

    def latched_flag(self, topic: str) -> Callable[[], bool]:
        """A condition for :meth:`wait_until`: the latest std_msgs/Bool on ``topic`` is true."""
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Bool

        state = {'value': False}

        def on_flag(message: Bool) -> None:
            state['value'] = message.data

        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.node.create_subscription(Bool, topic, on_flag, qos)
        return lambda: state['value']

    def call_trigger(self, service: str, timeout_s: float, retry_s: float = 1.0,
                     already_done: str = 'already running',
                     group: ProcessGroup | None = None,
                     got_through: Callable[[], bool] | None = None) -> str:
        """Call a std_srvs/Trigger service and return its message; raise if it refuses.

        A client can see the service before its response reader is matched, and then the
        first answer is lost: the request is repeated every ``retry_s`` until one answer
        arrives. An answer ``already_done`` to a repeat means an earlier request got through;
        so does ``got_through()`` turning true (e.g. a short run that started on the first
        request and ended before a repeat could be answered) - then ``already_done`` is
        returned. With ``group``, a node of it that dies meanwhile is reported at once.
        """
        from std_srvs.srv import Trigger

        client = self.node.create_client(Trigger, service)
        self.wait_until(client.service_is_ready, timeout_s, f'service {service}', group)
        deadline = time.monotonic() + timeout_s
        attempts = 0
        while True:
            future = client.call_async(Trigger.Request())
            attempts += 1
            try:
                self.wait_until(lambda: future.done() or (got_through is not None
                                                          and got_through()),
                                min(retry_s, max(0.0, deadline - time.monotonic())),
                                f'the answer of {service}', group)
                if not future.done():
                    return already_done
                break
            except WaitTimeout:             # (a node of ``group`` that died is not retried)
                if time.monotonic() >= deadline:
                    raise LaunchError(f'no answer from {service} after {attempts} requests '
                                      f'in {timeout_s:g} s') from None
        response = future.result()
        if not response.success and not (attempts > 1 and response.message == already_done):
            raise LaunchError(f'{service} refused: {response.message}')
        return response.message

    def subscribers(self, topic: str) -> set[str]:
        return {info.node_name for info in self.node.get_subscriptions_info_by_topic(topic)}

    def publishers(self, topic: str) -> set[str]:
        return {info.node_name for info in self.node.get_publishers_info_by_topic(topic)}

    def close(self) -> None:
        self.node.destroy_node()
        self._rclpy.shutdown(context=self.context)


class ProgressBar:
    """``[#####.....]  42 %  1.7 / 4.0 s`` on one terminal line (plain lines when not a tty)."""

    def __init__(self, total: float, label: str, stream=sys.stderr, width: int = 30) -> None:
        self.total, self.label, self.stream, self.width = total, label, stream, width
        self._last_shown = -1
        self._tty = stream.isatty()

    def show(self, done: float) -> None:
        fraction = 0.0 if self.total <= 0 else min(1.0, max(0.0, done / self.total))
        percent = int(fraction * 100)
        step = percent if self._tty else percent // 10 * 10
        if step == self._last_shown:
            return
        self._last_shown = step
        filled = int(fraction * self.width)
        text = (f'{self.label} [{"#" * filled}{"." * (self.width - filled)}] {percent:3d} %  '
                f'{done:.1f} / {self.total:.1f} s')
        self.stream.write(('\r' + text) if self._tty else (text + '\n'))
        self.stream.flush()

    def close(self) -> None:
        if self._tty:
            self.stream.write('\n')
            self.stream.flush()


@dataclass(frozen=True)
class NodeSpec:
    """One node of a scenario: ``ros2 run package executable --ros-args -p ...``.

    ``name`` names the process and its log (``logs/<name>.log``), not the ROS node.
    ``exits_by_itself``: the node ends on its own once the plant is done (e.g. ``crane_excitation``
    with ``exit_when_done``); the runner waits for it instead of stopping it.
    """

    name: str
    package: str
    executable: str
    parameters: Mapping[str, object] = field(default_factory=dict)
    remappings: Mapping[str, str] = field(default_factory=dict)
    exits_by_itself: bool = False

    def arguments(self, defaults: Mapping[str, object] | None = None,
                  overrides: Mapping[str, object] | None = None) -> list[str]:
        """Its ``--ros-args``: its parameters over ``defaults``, under ``overrides``."""
        parameters = {**(defaults or {}), **self.parameters, **(overrides or {})}
        return ros_args(parameters, dict(self.remappings))

    def start(self, group: ProcessGroup, defaults: Mapping[str, object] | None = None,
              overrides: Mapping[str, object] | None = None) -> NodeProcess:
        """Start this node in ``group``: its parameters over ``defaults``, under ``overrides``."""
        return group.start(self.name, self.package, self.executable,
                           self.arguments(defaults, overrides))


#: Environment variable choosing how :func:`run_lockstep_scenario` runs the nodes:
#: ``separate`` (the default: one process each) or ``composed`` (one process, ``compose``).
LAYOUT_VARIABLE = 'HYDRAULIC_SCENARIO_LAYOUT'
LAYOUTS = ('separate', 'composed')


def scenario_layout(environ: Mapping[str, str] = os.environ) -> str:
    """The layout :data:`LAYOUT_VARIABLE` asks for; LaunchError for an unknown one."""
    layout = environ.get(LAYOUT_VARIABLE, '') or 'separate'
    if layout not in LAYOUTS:
        raise LaunchError(f'{LAYOUT_VARIABLE}={layout!r}: not one of {", ".join(LAYOUTS)}')
    return layout


def add_layout_option(parser) -> None:
    """``--composed`` for a scenario's command line (see :func:`apply_layout_option`)."""
    parser.add_argument('--composed', action='store_true',
                        help='run the nodes in one process (compose) instead of one each')


def apply_layout_option(args) -> None:
    """``--composed`` given: every run of this process composed (:data:`LAYOUT_VARIABLE`)."""
    if getattr(args, 'composed', False):
        os.environ[LAYOUT_VARIABLE] = 'composed'


def compose_arguments(nodes: Sequence[tuple[NodeSpec, list[str]]]) -> list[str]:
    """The command line of ``compose`` loading each (spec, its ``--ros-args``) in order."""
    words: list[str] = []
    for spec, arguments in nodes:
        words += [spec.executable, *arguments, '--']
    return words


class ComposedStart:
    """Collects the nodes a scenario starts, to start them as one ``compose`` process."""

    def __init__(self) -> None:
        self.nodes: list[tuple[NodeSpec, list[str]]] = []

    def add(self, spec: NodeSpec, defaults=None, overrides=None) -> None:
        self.nodes.append((spec, spec.arguments(defaults, overrides)))

    def start(self, group: ProcessGroup) -> NodeProcess:
        return group.start('composed', 'hydraulic_scenarios', 'compose',
                           compose_arguments(self.nodes))


#: The recorder every scenario uses; the runner adds ``topics`` and ``output_path``.
BAG_RECORDER = NodeSpec('bag_recorder', 'hydraulic_recording', 'bag_recorder')


@dataclass
class ScenarioRun:
    """What one run left behind: the bag, one log per node, every node's exit code."""

    out_dir: Path
    bag_path: Path
    exit_codes: dict[str, int]
    wall_time_s: float

    @property
    def log_dir(self) -> Path:
        return self.out_dir / 'logs'


def check_exit_codes(exit_codes: Mapping[str, int], log_dir: Path) -> None:
    """Raise :class:`LaunchError` naming every node that did not exit with 0."""
    bad = {name: code for name, code in exit_codes.items() if code != 0}
    if bad:
        detail = ', '.join(f'{name} {_exit_text(code)}' for name, code in bad.items())
        raise LaunchError(f'nodes exited with errors {bad} ({detail}); logs in {log_dir}')


def run_lockstep_scenario(
        out_dir: Path, plant: NodeSpec, duration_s: float, record_topics: Sequence[str],
        nodes: Sequence[NodeSpec] = (), *, recorder: NodeSpec = BAG_RECORDER,
        progress: bool = True, label: str = 'simulating', progress_stream: TextIO | None = None,
        connect_timeout_s: float = 60.0, run_timeout_s: float | None = None,
        exit_timeout_s: float = 30.0, drain_s: float = 0.0, probe_name: str = 'scenario_probe',
        ready_topic: str = '/bag_recorder/ready', start_service: str = '/plant_sim/start',
        on_probe: Callable[[GraphProbe], None] | None = None,
        before_start: Callable[[GraphProbe], None] | None = None,
        during_run: Callable[[GraphProbe, float], None] | None = None,
        after_plant: Callable[[GraphProbe, ProcessGroup], None] | None = None,
        progress_topic: str = '/plant_status', composed: bool | None = None,
        mode: str = 'lockstep') -> ScenarioRun:
    """Run one lockstep experiment through the ROS graph and return where its bag is.

    In order: ``recorder`` (bag ``out_dir/bag``, replaced if there; ``record_topics``), each of
    ``nodes`` (with ``use_sim_time:=true`` unless they set it), then ``plant`` with
    ``mode:=lockstep``, ``start_paused:=true`` and ``duration_s``, each a process with its log
    in ``out_dir/logs``. The plant is released (``start_service``) only once the recorder's
    latched ``ready_topic`` is true, so the bag misses nothing; the run then lasts until the
    plant exits by itself (at most ``run_timeout_s``, default 60 x ``duration_s`` + 60 s: lockstep
    runs at whatever speed the machine manages), then the nodes that exit by themselves are
    waited for (``exit_timeout_s``), then ``drain_s`` of wall time lets the recorder take what
    it still holds, and everything else is stopped with SIGINT (last started first).

    Any node that dies on the way is reported at once by name, exit code and log tail, and the
    others are stopped; so is a recorder that is not ready within ``connect_timeout_s``. Every
    node must exit with 0, or :class:`LaunchError` names each that did not.

    With ``progress`` the simulated time (the stamps of ``progress_topic``, the plant's
    status) is shown as a :class:`ProgressBar` named ``label`` on ``progress_stream`` (default
    stderr); ``during_run`` gets the same time.

    Hooks: ``on_probe(probe)`` before any process starts (e.g. a subscription of the probe's
    own, matched before the run); ``before_start(probe)`` once connected, before the plant's
    first step; ``during_run(probe, sim_time_s)`` polled while it runs; ``after_plant(probe,
    group)`` when the plant has finished, before the others are stopped.

    ``composed`` (default: :data:`LAYOUT_VARIABLE` says): every node in one ``compose``
    process instead (same names, topics, parameters; the log ``logs/composed.log``); the plant
    counts as finished once its ``plant_status`` (``progress_topic``) reports the last step.

    ``mode`` ``realtime``: the same run with the plant on the wall clock and the nodes on
    their system clock (no ``use_sim_time``); the progress bar is off.
    """
    if mode not in ('lockstep', 'realtime'):
        raise LaunchError(f'mode {mode!r}: not lockstep or realtime')
    lockstep = mode == 'lockstep'
    progress = progress and lockstep
    if composed is None:
        composed = scenario_layout() == 'composed'
    out_dir = Path(out_dir)
    bag_path = out_dir / 'bag'
    if bag_path.exists():
        shutil.rmtree(bag_path)
    out_dir.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    # Progress from plant_status (10 Hz of simulated time), not /clock: a /clock reader would
    # be one more delivery per step on the lockstep's critical path and a 1 kHz callback here.
    probe = GraphProbe(probe_name, sim_time_topic=progress_topic)
    try:
        if on_probe is not None:
            on_probe(probe)
        with ProcessGroup(out_dir / 'logs') as group:
            sim_time = {'use_sim_time': True} if lockstep else {}
            recorder_overrides = {'topics': list(record_topics), 'output_path': str(bag_path)}
            plant_overrides = {'mode': mode, 'start_paused': True, 'duration_s': duration_s}
            waited_for = []
            if composed:
                # One process: recorder, nodes, plant in the order they start separately.
                composition = ComposedStart()
                composition.add(recorder, sim_time, recorder_overrides)
                for node in nodes:
                    composition.add(node, sim_time)
                composition.add(plant, overrides=plant_overrides)
                recorder_process = plant_process = composition.start(group)
            else:
                recorder_process = recorder.start(group, sim_time, recorder_overrides)
                for node in nodes:
                    process = node.start(group, sim_time)
                    if node.exits_by_itself:
                        waited_for.append(process)
                plant_process = plant.start(group, overrides=plant_overrides)

            final_step = round(duration_s * float(plant.parameters.get('sample_rate_hz',
                                                                       1000.0)))

            def plant_done() -> bool:
                if composed:   # its last plant_status: the run's last step
                    return probe.plant_step >= final_step
                return plant_process.process.poll() == 0

            try:
                probe.wait_until(probe.latched_flag(ready_topic), connect_timeout_s,
                                 f'{recorder.name} to be ready ({ready_topic} true)', group)
            except WaitTimeout as error:
                raise WaitTimeout(f'{error}; {recorder.name} log '
                                  f'{recorder_process.log_path}:\n'
                                  f'{recorder_process.log_tail()}') from None
            if before_start is not None:
                before_start(probe)
            # The plant has started if its simulated time moves or it has finished already.
            probe.call_trigger(start_service, connect_timeout_s, group=group,
                               got_through=lambda: (lockstep and probe.clock_s > 0.0)
                               or plant_done())
            bar = ProgressBar(duration_s, label, progress_stream or sys.stderr) \
                if progress else None

            def poll() -> None:
                probe.spin_for(0.05)
                if bar is not None:
                    bar.show(probe.clock_s)
                if during_run is not None:
                    during_run(probe, probe.clock_s)

            run_timeout = 60.0 * duration_s + 60.0 if run_timeout_s is None else run_timeout_s
            if composed:
                deadline_s = time.monotonic() + run_timeout
                while not plant_done():
                    if time.monotonic() > deadline_s:
                        raise LaunchError(f'the plant has not finished after {run_timeout:g} '
                                          f's:\n{plant_process.log_tail()}')
                    group.check_alive()
                    poll()
            else:
                group.wait(plant_process, run_timeout, poll)
            for process in waited_for:
                group.wait(process, exit_timeout_s)
            if after_plant is not None:
                after_plant(probe, group)
            if bar is not None:
                bar.show(duration_s)
                bar.close()
            if drain_s > 0.0:
                probe.spin_for(drain_s)          # let the recorder write what it holds
            exit_codes = group.stop_all()
    finally:
        probe.close()
    check_exit_codes(exit_codes, out_dir / 'logs')
    return ScenarioRun(out_dir, bag_path, exit_codes, time.monotonic() - started)
