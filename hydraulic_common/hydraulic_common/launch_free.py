"""Start, watch and stop nodes as separate processes, the way ``ros2 run`` would - no launch.

A scenario (a script, a test, a CI job) uses this module instead of launch files:

* :func:`executable_command` finds ``<prefix>/lib/<pkg>/<exe>`` through the ament index
  (``share/ament_index/resource_index/packages/<pkg>`` under a prefix of AMENT_PREFIX_PATH),
  which is exactly what ``ros2 run PKG EXE`` executes; where the ``ros2`` command exists it is
  used itself.
* :class:`ProcessGroup` starts each node in its own session with its output in a log file,
  and stops them in reverse order with SIGINT (SIGKILL only after a grace period), recording
  each exit code.
* :class:`GraphProbe` is a small node of the scenario's own that waits until the graph is
  connected (publishers/subscribers matched), never a fixed sleep, and can follow ``/clock``.

Every child inherits ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` from :func:`child_environment`.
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
from typing import Callable, Sequence

__all__ = ['LaunchError', 'NodeProcess', 'ProcessGroup', 'GraphProbe', 'ProgressBar',
           'executable_command',
           'child_environment', 'ros_args']


class LaunchError(RuntimeError):
    """A node could not be found, started, connected or stopped as asked."""


def child_environment(extra: dict[str, str] | None = None) -> dict[str, str]:
    """This process's environment with DDS kept on loopback (and ``extra`` on top)."""
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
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
                    raise LaunchError(f'{node.name} exited with {node.returncode}:\n'
                                      f'{node.log_tail()}')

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
        """Signal ``node`` and wait for it; SIGKILL after ``stop_timeout_s``."""
        if node.process.poll() is None:
            node.process.send_signal(sig)
            try:
                node.process.wait(self.stop_timeout_s)
            except subprocess.TimeoutExpired:
                node.process.kill()
                node.process.wait()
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

    def __init__(self, name: str = 'scenario_probe') -> None:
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

        def on_clock(message) -> None:
            self.clock_s = message.clock.sec + message.clock.nanosec * 1e-9

        self.node.create_subscription(Clock, '/clock', on_clock, 10)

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
                raise LaunchError(f'timed out after {timeout_s:g} s waiting for {what}')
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
                     already_done: str = 'already running') -> str:
        """Call a std_srvs/Trigger service and return its message; raise if it refuses.

        A client can see the service before its response reader is matched, and then the
        first answer is lost: the request is repeated every ``retry_s`` until one answer
        arrives. An answer ``already_done`` to a repeat means an earlier request got through.
        """
        from std_srvs.srv import Trigger

        client = self.node.create_client(Trigger, service)
        self.wait_until(client.service_is_ready, timeout_s, f'service {service}')
        deadline = time.monotonic() + timeout_s
        attempts = 0
        while True:
            future = client.call_async(Trigger.Request())
            attempts += 1
            try:
                self.wait_until(future.done, min(retry_s, max(0.0, deadline - time.monotonic())),
                                f'the answer of {service}')
                break
            except LaunchError:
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
