"""Which DDS transport a process uses, and the environment that keeps it on loopback UDP.

Fast DDS 2.14's shared-memory transport can block a writer for up to a second when a reader
process dies (its port mutexes time out after 1000 ms, re-opening a port runs a health check of
up to 1000 ms, both in the publishing thread; docs/safety.md). The project therefore runs DDS
over one UDPv4 transport bound to 127.0.0.1 (``dds/loopback_udp.xml`` of this package), loaded
as Fast DDS's default profile with ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT`` (with
``LOCALHOST``, rmw_fastrtps replaces the profile's transports by shared memory + UDP).

ROS-free: environment variables and ``/proc`` only.

* :func:`loopback_environment` - an environment with the profile (for child processes);
* :func:`shared_memory_environment` - the configuration before it (``LOCALHOST``), for the
  benchmarks that compare the two;
* :func:`loopback_configured` - whether an environment selects the profile;
* :func:`realtime_profile` - the profile for a process under SCHED_FIFO, with Fast DDS's
  service threads just below its loop (``hydraulic_common.core.realtime`` selects it on request);
* :func:`mapped_shared_memory` and :func:`udp_sockets_off_loopback` - what a running process
  really uses (its memory maps, its sockets), and :func:`thread_scheduling` its threads'
  policies, for the start-up check and the tests.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Mapping

__all__ = ['PROFILE_VARIABLE', 'RANGE_VARIABLE', 'SERVICE_THREADS', 'SERVICE_PRIORITY_BELOW_LOOP',
           'service_thread_priority', 'realtime_profile_text', 'realtime_profile',
           'thread_scheduling', 'loopback_profile', 'loopback_environment',
           'shared_memory_environment', 'loopback_configured', 'mapped_shared_memory',
           'udp_sockets_off_loopback', 'transport_problems']

PROFILE_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'   # read by Fast DDS 2.x (Jazzy)
RANGE_VARIABLE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
_PROFILE = Path(__file__).resolve().parent.parent / 'dds' / 'loopback_udp.xml'
# Fast DDS's shared-memory segments (ports, per-participant) and data-sharing pools.
_SHARED_MEMORY_PREFIXES = ('/dev/shm/fastrtps_', '/dev/shm/fast_datasharing')


def loopback_profile() -> Path:
    """The loopback-UDP Fast DDS profile shipped with this package (it must exist)."""
    if not _PROFILE.is_file():
        raise FileNotFoundError(f'{_PROFILE} is missing: reinstall hydraulic_common')
    return _PROFILE


def loopback_environment(base: Mapping[str, str] | None = None) -> dict[str, str]:
    """``base`` (default: this process's environment) with DDS on loopback UDP only."""
    env = dict(os.environ if base is None else base)
    env[PROFILE_VARIABLE] = str(loopback_profile())
    env[RANGE_VARIABLE] = 'SYSTEM_DEFAULT'
    return env


def shared_memory_environment(base: Mapping[str, str] | None = None) -> dict[str, str]:
    """``base`` in the configuration before the profile: ``LOCALHOST``, which rmw_fastrtps
    serves with shared memory + UDP (kept for the benchmarks that compare the two)."""
    env = dict(os.environ if base is None else base)
    env.pop(PROFILE_VARIABLE, None)
    env[RANGE_VARIABLE] = 'LOCALHOST'
    return env


def loopback_configured(env: Mapping[str, str] | None = None) -> bool:
    """Whether ``env`` (default: this process's) selects the loopback-UDP profile."""
    env = os.environ if env is None else env
    profile = env.get(PROFILE_VARIABLE, '')
    # This package's copy or the one installed beside it in share/ (same file).
    return (env.get(RANGE_VARIABLE) == 'SYSTEM_DEFAULT' and bool(profile)
            and Path(profile).name == _PROFILE.name and Path(profile).is_file())


def mapped_shared_memory(pid: int | str = 'self') -> list[str]:
    """Fast DDS shared-memory files that process ``pid`` has mapped (sorted, unique)."""
    with open(f'/proc/{pid}/maps') as f:
        paths = {line.split(None, 5)[-1].strip() for line in f if '/dev/shm/' in line}
    return sorted(p for p in paths if p.startswith(_SHARED_MEMORY_PREFIXES))


def _socket_inodes(pid: int | str) -> set[str]:
    inodes = set()
    fd_dir = Path(f'/proc/{pid}/fd')
    for fd in fd_dir.iterdir():
        try:
            target = os.readlink(fd)
        except OSError:            # closed meanwhile
            continue
        if target.startswith('socket:['):
            inodes.add(target[8:-1])
    return inodes


def udp_sockets_off_loopback(pid: int | str = 'self') -> list[str]:
    """Local addresses (``a.b.c.d:port``) of process ``pid``'s UDP sockets that are not bound
    to 127.0.0.0/8 (a socket bound to 0.0.0.0 or to another interface's address can send
    beyond loopback). IPv6 sockets are listed whatever their address, except ``::1``."""
    inodes = _socket_inodes(pid)
    found = []
    for table, width in (('udp', 8), ('udp6', 32)):
        try:
            with open(f'/proc/{pid}/net/{table}') as f:
                rows = f.read().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            fields = row.split()
            if len(fields) < 10 or fields[9] not in inodes:
                continue
            address_hex, port_hex = fields[1].split(':')
            port = int(port_hex, 16)
            if width == 8:
                octets = [int(address_hex[i:i + 2], 16) for i in (6, 4, 2, 0)]
                if octets[0] != 127:
                    found.append(f'{".".join(map(str, octets))}:{port}')
            elif address_hex != '00000000000000000000000001000000':   # ::1
                found.append(f'[{address_hex}]:{port}')
    return sorted(found)


#: Fast DDS's service threads (name prefixes): the built-in flow controllers' sender (resends
#: to readers that lost samples, history for late joiners) and the timed events (heartbeats).
SERVICE_THREADS = ('dds.asyn.', 'dds.ev.')
#: Under a SCHED_FIFO loop at priority P they run at SCHED_FIFO P - this (at least 1).
SERVICE_PRIORITY_BELOW_LOOP = 10

_SERVICE_THREAD_ELEMENTS = ('builtin_controllers_sender_thread', 'timed_events_thread')


def service_thread_priority(loop_priority: int) -> int:
    """The SCHED_FIFO priority of the service threads under a loop at ``loop_priority``."""
    return max(1, loop_priority - SERVICE_PRIORITY_BELOW_LOOP)


def realtime_profile_text(loop_priority: int, text: str | None = None) -> str:
    """The loopback profile (``text``, default the shipped one) with the service threads at
    SCHED_FIFO :func:`service_thread_priority` instead of SCHED_OTHER.

    Why between the two: at the loop's own priority a resend storm to a reader that fell
    behind took the CPU for minutes (the loop's ``publish()`` waited 151 s); at normal
    priority, on a loaded machine, the loop's ``publish()`` waited for a service thread that
    held the writer's lock and had been preempted (720 calls over 5 ms in 30 instants of a
    storm with two CPU hogs, against 10 at P - 10; docs/safety.md)."""
    text = loopback_profile().read_text() if text is None else text
    priority = service_thread_priority(loop_priority)
    for element in _SERVICE_THREAD_ELEMENTS:
        normal = (f'<{element}>\n          <scheduling_policy>0</scheduling_policy>\n'
                  f'        </{element}>')
        if normal not in text:
            raise ValueError(f'the profile has no <{element}> at SCHED_OTHER to raise')
        text = text.replace(normal, (
            f'<{element}>\n          <scheduling_policy>1</scheduling_policy>\n'
            f'          <priority>{priority}</priority>\n        </{element}>'))
    return text


def realtime_profile(loop_priority: int, directory: Path | None = None,
                     source: Path | None = None) -> Path:
    """The loopback profile (``source``, default the shipped one) for a process whose loop
    runs at SCHED_FIFO ``loop_priority`` (:func:`realtime_profile_text`; ``ValueError`` if
    ``source`` has no service-thread blocks at SCHED_OTHER), written per user and priority
    under ``directory`` (default: ``<tmp>/hydraulic_dds_<uid>/fifo_<priority>/``, private to
    the user) with the shipped file's name; rewritten atomically when it differs. ``OSError``
    if it cannot be."""
    import tempfile

    if directory is None:
        base = Path(tempfile.gettempdir()) / f'hydraulic_dds_{os.getuid()}'
        base.mkdir(mode=0o700, exist_ok=True)
        info = base.lstat()
        if base.is_symlink() or info.st_uid != os.getuid() or info.st_mode & 0o077:
            raise PermissionError(f'{base} is not a private directory of this user')
        directory = base / f'fifo_{loop_priority}'
    directory.mkdir(mode=0o700, parents=True, exist_ok=True)
    path = directory / _PROFILE.name
    text = realtime_profile_text(loop_priority, None if source is None else source.read_text())
    try:
        if path.read_text() == text:
            return path
    except OSError:
        pass
    temporary = path.with_name(f'.{path.name}.{os.getpid()}')
    temporary.write_text(text)
    os.replace(temporary, path)
    return path


def thread_scheduling(pid: int | str = 'self') -> dict[str, set[tuple[int, int]]]:
    """The scheduling of process ``pid``'s threads, per thread name: the set of their
    ``(policy, priority)`` (``os.SCHED_*``; threads that exit meanwhile are left out)."""
    scheduling: dict[str, set[tuple[int, int]]] = {}
    for task in Path(f'/proc/{pid}/task').iterdir():
        try:
            name = (task / 'comm').read_text().strip()
            tid = int(task.name)
            entry = (os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority)
        except (OSError, ValueError):
            continue
        scheduling.setdefault(name, set()).add(entry)
    return scheduling


def transport_problems(pid: int | str = 'self') -> list[str]:
    """What in a running process's DDS transport defeats the loopback-UDP configuration:
    shared-memory segments mapped, UDP sockets off loopback (empty: none)."""
    problems = []
    segments = mapped_shared_memory(pid)
    if segments:
        problems.append(f'Fast DDS shared memory in use ({len(segments)} segments, e.g. '
                        f'{segments[0]}): a dead peer can block publish() for up to 1 s')
    sockets = udp_sockets_off_loopback(pid)
    if sockets:
        problems.append(f'UDP sockets not on loopback ({", ".join(sockets[:4])}): DDS may '
                        'leave this machine')
    return problems
