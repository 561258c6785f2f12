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
* :func:`mapped_shared_memory` and :func:`udp_sockets_off_loopback` - what a running process
  really uses (its memory maps, its sockets), for the start-up check and the tests.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Mapping

__all__ = ['PROFILE_VARIABLE', 'RANGE_VARIABLE', 'NORMAL_PRIORITY_THREADS', 'thread_policies',
           'loopback_profile', 'loopback_environment',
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


#: Fast DDS threads the profile runs under SCHED_OTHER whatever the process's policy (name
#: prefixes: the built-in flow controllers' sender, the timed events).
NORMAL_PRIORITY_THREADS = ('dds.asyn.', 'dds.ev.')


def thread_policies(pid: int | str = 'self') -> dict[str, set[int]]:
    """The scheduling policies (``os.SCHED_*``) of process ``pid``'s threads, per thread name
    (threads that exit meanwhile are left out)."""
    policies: dict[str, set[int]] = {}
    for task in Path(f'/proc/{pid}/task').iterdir():
        try:
            name = (task / 'comm').read_text().strip()
            policy = os.sched_getscheduler(int(task.name))
        except (OSError, ValueError):
            continue
        policies.setdefault(name, set()).add(policy)
    return policies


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
