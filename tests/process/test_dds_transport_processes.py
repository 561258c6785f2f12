"""DDS on loopback UDP without shared memory, checked on running processes (docs/safety.md, "A
dead peer"; hydraulic_common/dds/loopback_udp.xml).

* The realtime graph (plant_sim, force_controller, bag_recorder) under the project's
  configuration: it runs, no Fast DDS shared-memory file appears in /dev/shm, no process of it
  maps one or has a UDP socket off loopback, and no node warns about its transport. The plant
  runs under SCHED_FIFO 50 (the rig layout) and Fast DDS's sender and timed-events threads
  run 10 priorities below it (hydraulic_common.core.realtime; without the right to
  SCHED_FIFO, that part is skipped).
* A node under the old configuration (``LOCALHOST``: shared memory + UDP) still works and
  warns exactly once per process.
* Nothing leaves loopback: in a network namespace of its own whose veth has an address and a
  default route, two ROS processes talk under the profile and a raw packet capture on the veth
  sees no UDP at all; the same processes without the profile (``SYSTEM_DEFAULT``: multicast
  discovery) do put RTPS on the veth, so the capture can see it. Needs root and ``ip netns``;
  skipped with the reason otherwise.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from hydraulic_common.core.dds_transport import (
    SERVICE_THREADS, PROFILE_VARIABLE, RANGE_VARIABLE, mapped_shared_memory,
    service_thread_priority, shared_memory_environment, thread_scheduling,
    udp_sockets_off_loopback)
from hydraulic_common.core.topics import ACTUATOR_STATE, VALVE_COMMAND, recorded
from hydraulic_scenarios.launch_free import (GraphProbe, ProcessGroup, child_environment,
                                             process_group_members, ros_args)
from plant_parameters import EVERY_SAMPLE
from test_across_hosts import _ip, _namespaces_unavailable
from test_faults import STARTUP_TIMEOUT_S, CommandTap

HERE = Path(__file__).resolve().parent
SHM = Path('/dev/shm')
SHM_PREFIXES = ('fastrtps_', 'fast_datasharing', 'sem.fastrtps_')   # segments, pools, port mutexes
WARNING = 'shared memory'      # in check_transport_once's warning (hydraulic_common.node_runtime)


def _shm_entries() -> set[str]:
    return {p.name for p in SHM.iterdir() if p.name.startswith(SHM_PREFIXES)}




def _mapped_by_others(names: set[str], ours: set[int]) -> set[str]:
    """Those of ``names`` (files in /dev/shm) that a process outside ``ours`` has mapped: the
    machine is shared, another user's DDS may create segments meanwhile."""
    found = set()
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit() or int(entry.name) in ours:
            continue
        try:
            maps = (entry / 'maps').read_text()
        except OSError:
            continue
        found |= {name for name in names if f'/dev/shm/{name}' in maps}
    return found


def _start_graph(group: ProcessGroup, tmp_path: Path):
    recorder = group.start('bag_recorder', 'hydraulic_recording', 'bag_recorder',
                           ros_args({'topics': [recorded(ACTUATOR_STATE), recorded(VALVE_COMMAND)],
                                     'output_path': str(tmp_path / 'bag')}))
    plant = group.start('plant_sim', 'hydraulic_plant_sim', 'plant_sim',
                        ros_args({'model': 'force_actuator', **EVERY_SAMPLE}),
                        prefix=('env', f'HYDRAULIC_REALTIME_PRIORITY={PLANT_PRIORITY}'))
    controller = group.start('force_controller', 'hydraulic_controllers', 'force_controller',
                             ros_args({'reference_force_n': 500.0}))
    return recorder, plant, controller


PLANT_PRIORITY = 50


def _dds_thread_problems(pids: list[int]) -> list[str]:
    """Under a SCHED_FIFO process: the Fast DDS service threads not at SCHED_FIFO 10 below
    the loop, and 'no SCHED_FIFO thread' / 'no dds.ev thread' if the premise fails."""
    problems, fifo, timed_events = [], False, False
    for pid in pids:
        for name, scheduling in thread_scheduling(pid).items():
            fifo |= (os.SCHED_FIFO, PLANT_PRIORITY) in scheduling
            timed_events |= name.startswith('dds.ev.')
            below = (os.SCHED_FIFO, service_thread_priority(PLANT_PRIORITY))
            if name.startswith(SERVICE_THREADS) and set(scheduling) != {below}:
                problems.append(f'{name} (pid {pid}): {sorted(scheduling)}, not {below}')
    if not fifo:
        problems.append('no SCHED_FIFO thread')
    if not timed_events:
        problems.append('no dds.ev thread')
    return problems


def test_realtime_graph_uses_no_shared_memory_and_no_udp_off_loopback(tmp_path):
    before = _shm_entries()
    probe = GraphProbe()
    try:
        tap = CommandTap(probe)
        ready = probe.latched_flag('/bag_recorder/ready')
        with ProcessGroup(tmp_path / 'logs') as group:
            nodes = _start_graph(group, tmp_path)
            # Found each other within the usual wait: commands flow, the recorder records.
            probe.wait_until(lambda: tap.count() >= 300 and ready(), STARTUP_TIMEOUT_S,
                             '300 commands and the recorder ready', group)
            group.check_alive()
            members = {node.name: process_group_members(node.process.pid) for node in nodes}
            ours = {pid for pids in members.values() for pid in pids} | {os.getpid()}
            threads = _dds_thread_problems(members['plant_sim'])
            problems = {}
            for name, pids in members.items():
                assert pids, f'{name}: no live process in its group'
                for pid in pids:
                    segments, sockets = mapped_shared_memory(pid), udp_sockets_off_loopback(pid)
                    if segments or sockets:
                        problems[f'{name} (pid {pid})'] = (segments, sockets)
            new = _shm_entries() - before
            new -= _mapped_by_others(new, ours)
            # The probe (this process) is on the profile too.
            own = (mapped_shared_memory(), udp_sockets_off_loopback())
            for node in reversed(nodes):
                assert group.stop(node, signal.SIGINT) == 0, node.log_tail()
        assert problems == {}, f'shared memory / UDP off loopback in use: {problems}'
        assert new == set(), f'new Fast DDS shared-memory files in /dev/shm: {sorted(new)}'
        assert own == ([], []), own
        assert tap.nonzero() > 100, 'the controller never commanded'
        for node in nodes:
            log = node.log_path.read_text(errors='replace')
            assert WARNING not in log and 'loopback.sh' not in log, \
                f'{node.name} warned about its transport:\n{node.log_tail()}'
        plant_log = nodes[1].log_path.read_text(errors='replace')
        if f'SCHED_FIFO priority {PLANT_PRIORITY}' not in plant_log:
            pytest.skip('the plant was refused SCHED_FIFO here: its DDS threads not checked')
        assert threads == [], f'plant_sim under SCHED_FIFO: {threads}'
    finally:
        probe.close()


def test_old_configuration_still_works_and_warns_once_per_process(tmp_path):
    probe = GraphProbe()
    try:
        tap = CommandTap(probe)
        env = shared_memory_environment(child_environment())
        assert PROFILE_VARIABLE not in env and env[RANGE_VARIABLE] == 'LOCALHOST'
        with ProcessGroup(tmp_path / 'logs', env=env) as group:
            plant = group.start('plant_sim', 'hydraulic_plant_sim', 'plant_sim',
                                ros_args({'model': 'force_actuator', **EVERY_SAMPLE}))
            controller = group.start('force_controller', 'hydraulic_controllers',
                                     'force_controller', ros_args({'reference_force_n': 500.0}))
            # The plant answers, the controller commands (seen by the probe, on the profile).
            probe.wait_until(lambda: tap.nonzero() >= 300, STARTUP_TIMEOUT_S,
                             '300 non-zero commands under the old configuration', group)
            mapped = {node.name: [mapped_shared_memory(pid)
                                  for pid in process_group_members(node.process.pid)]
                      for node in (plant, controller)}
            for node in (controller, plant):
                assert group.stop(node, signal.SIGINT) == 0, node.log_tail()
        # What the warning is about is real: these processes did map shared memory.
        assert all(any(segments) for segments in mapped.values()), mapped
        for node in (plant, controller):
            log = node.log_path.read_text(errors='replace')
            warnings = [line for line in log.splitlines() if WARNING in line]
            assert len(warnings) == 1, f'{node.name}: {len(warnings)} warnings:\n{log[-3000:]}'
            assert 'WARN' in warnings[0] and 'loopback.sh' in warnings[0], warnings[0]
    finally:
        probe.close()


# --- nothing leaves loopback --------------------------------------------------------------

@pytest.fixture
def lone_host():
    """``(namespace, veth)``: a namespace with ``lo`` up and one veth end that has an address
    and a default route (its peer in a second namespace); removed after."""
    reason = _namespaces_unavailable()
    if reason:
        pytest.skip(reason)
    tag = os.getpid() % 10000
    subnet = 16 + os.getpid() % 200
    host, peer = f'hyd_lone_{tag}', f'hyd_lpeer_{tag}'
    link, peer_link = f'hln{tag}', f'hlp{tag}'
    try:
        _ip('netns', 'add', host)
        _ip('netns', 'add', peer)
        _ip('link', 'add', link, 'type', 'veth', 'peer', 'name', peer_link)
        for namespace, device, address in ((host, link, f'10.234.{subnet}.1'),
                                           (peer, peer_link, f'10.234.{subnet}.2')):
            _ip('link', 'set', device, 'netns', namespace)
            _ip('-n', namespace, 'addr', 'add', f'{address}/30', 'dev', device)
            _ip('-n', namespace, 'link', 'set', device, 'up')
            _ip('-n', namespace, 'link', 'set', 'lo', 'up')
        _ip('-n', host, 'route', 'add', 'default', 'via', f'10.234.{subnet}.2')
        yield host, link
    finally:
        _ip('netns', 'del', host, check=False)
        _ip('netns', 'del', peer, check=False)


def _in_namespace(namespace: str, command: list[str], env: dict[str, str], log: Path,
                  stdout=None) -> subprocess.Popen:
    return subprocess.Popen(['ip', 'netns', 'exec', namespace, *command], env=env,
                            stdout=stdout or open(log, 'wb'), stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, start_new_session=True)


def _stop(process: subprocess.Popen, sig: int = signal.SIGINT) -> None:
    if process.poll() is None:
        try:
            os.killpg(process.pid, sig)
            process.wait(10.0)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
        except ProcessLookupError:
            pass


def _talk_and_capture(namespace: str, link: str, env: dict[str, str], log_dir: Path) -> dict:
    """Capture on ``link`` while a talker and a listener run in ``namespace`` under ``env``,
    until the listener has 20 messages; the capture's counts plus ``listener_exit``."""
    log_dir.mkdir(parents=True, exist_ok=True)
    capture = _in_namespace(namespace, [sys.executable, str(HERE / 'netns_capture.py'), link],
                            os.environ.copy(), log_dir / 'capture.log', stdout=subprocess.PIPE)
    talker = listener = None
    try:
        line = capture.stdout.readline().decode().strip()
        assert line == 'ready', f'capture did not start: {line!r}'
        pubsub = [sys.executable, str(HERE / 'netns_pubsub.py')]
        listener = _in_namespace(namespace, [*pubsub, 'listen', '20', str(STARTUP_TIMEOUT_S)],
                                 env, log_dir / 'listener.log')
        talker = _in_namespace(namespace, [*pubsub, 'talk'], env, log_dir / 'talker.log')
        listener_exit = listener.wait(STARTUP_TIMEOUT_S + 30.0)
    finally:
        for process in (listener, talker):
            if process is not None:
                _stop(process)
        _stop(capture, signal.SIGTERM)
    counts = json.loads(capture.stdout.read().decode().strip().splitlines()[-1])
    counts['listener_exit'] = listener_exit
    counts['listener_log'] = (log_dir / 'listener.log').read_text(errors='replace')[-2000:]
    return counts


def test_nothing_leaves_loopback_and_the_capture_would_see_it(tmp_path, lone_host):
    namespace, link = lone_host
    report = {}
    # The project's configuration: the two processes talk, nothing is sent on the veth.
    profile = _talk_and_capture(namespace, link, child_environment(), tmp_path / 'profile')
    report['profile'] = profile
    assert profile['listener_exit'] == 0, \
        f'the processes did not communicate on loopback: {profile["listener_log"]}'
    assert profile['udp'] == 0 and profile['rtps'] == 0, \
        f'UDP left loopback under the profile: {profile}'

    # Negative control: SYSTEM_DEFAULT without the profile discovers by multicast, which the
    # default route sends out of the veth: the capture sees RTPS, so the check above can fail.
    env = child_environment({RANGE_VARIABLE: 'SYSTEM_DEFAULT'})
    env.pop(PROFILE_VARIABLE)
    multicast = _talk_and_capture(namespace, link, env, tmp_path / 'multicast')
    report['no profile'] = multicast
    for name, counts in report.items():   # shown with -s
        print(f'{name}: {counts["frames"]} frames, {counts["udp"]} UDP, {counts["rtps"]} RTPS '
              f'on {link}; listener: {counts["listener_log"].strip().splitlines()[-1:]}')
    assert multicast['listener_exit'] == 0, multicast['listener_log']
    assert multicast['rtps'] > 0, f'no RTPS on the veth without the profile: {multicast}'
