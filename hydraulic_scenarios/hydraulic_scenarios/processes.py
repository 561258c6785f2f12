"""Nodes as child processes, started and stopped the way ``ros2 run`` and a terminal would.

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

Every child gets DDS on loopback UDP (no shared memory) from :func:`child_environment`.

Since each node has a session of its own, a terminal's Ctrl-C reaches only the process that
started them: :func:`interruptible` makes a command's ``main`` end on Ctrl-C or SIGTERM with
its nodes stopped (the :class:`ProcessGroup` context stops them as the interrupt unwinds) and
exit code 130, saying so in one line.
"""

from __future__ import annotations

import os
import shutil
import signal
import functools
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

from hydraulic_common.core.dds_transport import loopback_environment

__all__ = ['LaunchError', 'WaitTimeout', 'NodeProcess', 'ProcessGroup', 'executable_command',
           'child_environment', 'ros_args', 'process_group_members', 'exit_text',
           'interruptible', 'INTERRUPTED_EXIT_CODE']

INTERRUPTED_EXIT_CODE = 130     # what a shell reports for a command ended by Ctrl-C (128 + 2)


def _raise_interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def interruptible(name: str, after: str = 'its nodes were stopped') -> Callable:
    """Decorate a command's ``main``: SIGTERM is turned into Ctrl-C's KeyboardInterrupt for
    the call, and either ends it with ``<name>: interrupted; <after>`` on stderr and
    :data:`INTERRUPTED_EXIT_CODE` instead of a traceback. Whatever the call had started in a
    :class:`ProcessGroup` is stopped by the group's context on the way out."""
    def decorate(main: Callable[..., int]) -> Callable[..., int]:
        @functools.wraps(main)
        def wrapper(*args, **kwargs) -> int:
            previous = signal.signal(signal.SIGTERM, _raise_interrupt)
            try:
                return main(*args, **kwargs)
            except KeyboardInterrupt:
                print(f'{name}: interrupted; {after}', file=sys.stderr, flush=True)
                return INTERRUPTED_EXIT_CODE
            finally:
                signal.signal(signal.SIGTERM, previous)
        return wrapper
    return decorate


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


def exit_text(code: int | None) -> str:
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
                    raise LaunchError(f'{node.name} {exit_text(node.returncode)} '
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
