"""hydraulic_common.core.dds_transport: the environments, the check of an environment, the
shipped Fast DDS profile, and what /proc says about this very process."""

from __future__ import annotations

import socket
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from hydraulic_common.core import dds_transport
from hydraulic_common.core.dds_transport import (
    PROFILE_VARIABLE, RANGE_VARIABLE, loopback_configured, loopback_environment,
    loopback_profile, mapped_shared_memory, shared_memory_environment, transport_problems,
    udp_sockets_off_loopback)

NS = {'f': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}
SOURCE_PROFILE = (Path(__file__).resolve().parents[2] / 'hydraulic_common' / 'hydraulic_common'
                  / 'dds' / 'loopback_udp.xml')


# --- environments ----------------------------------------------------------------------------

def test_loopback_environment_sets_the_profile_and_system_default():
    base = {'ROS_DOMAIN_ID': '7', RANGE_VARIABLE: 'LOCALHOST', 'ROS_STATIC_PEERS': 'x'}
    env = loopback_environment(base)
    assert env[PROFILE_VARIABLE] == str(loopback_profile())
    assert Path(env[PROFILE_VARIABLE]).is_file()
    assert env[RANGE_VARIABLE] == 'SYSTEM_DEFAULT'
    assert env['ROS_DOMAIN_ID'] == '7' and env['ROS_STATIC_PEERS'] == 'x'   # rest kept
    assert base == {'ROS_DOMAIN_ID': '7', RANGE_VARIABLE: 'LOCALHOST',
                    'ROS_STATIC_PEERS': 'x'}, 'the base must not be modified'
    assert loopback_configured(env)


def test_loopback_environment_defaults_to_this_process(monkeypatch):
    monkeypatch.setenv('HYD_MARKER', 'here')
    monkeypatch.delenv(PROFILE_VARIABLE, raising=False)
    env = loopback_environment()
    assert env['HYD_MARKER'] == 'here'
    assert env[PROFILE_VARIABLE] == str(loopback_profile())


def test_shared_memory_environment_removes_the_profile_and_sets_localhost():
    base = loopback_environment({'ROS_DOMAIN_ID': '7'})
    env = shared_memory_environment(base)
    assert PROFILE_VARIABLE not in env
    assert env[RANGE_VARIABLE] == 'LOCALHOST'
    assert env['ROS_DOMAIN_ID'] == '7'
    assert PROFILE_VARIABLE in base, 'the base must not be modified'
    assert not loopback_configured(env)
    # Without the profile in the base it still sets LOCALHOST.
    assert shared_memory_environment({}) == {RANGE_VARIABLE: 'LOCALHOST'}


# --- loopback_configured -----------------------------------------------------------------

def test_loopback_configured_true_cases(tmp_path):
    assert loopback_configured({PROFILE_VARIABLE: str(loopback_profile()),
                                RANGE_VARIABLE: 'SYSTEM_DEFAULT'})
    # A copy of the same file elsewhere (e.g. share/ of the install) counts too.
    copy = tmp_path / 'loopback_udp.xml'
    copy.write_text(loopback_profile().read_text())
    assert loopback_configured({PROFILE_VARIABLE: str(copy), RANGE_VARIABLE: 'SYSTEM_DEFAULT'})


@pytest.mark.parametrize('env', [
    {},
    {RANGE_VARIABLE: 'SYSTEM_DEFAULT'},                               # no profile: multicast
    {PROFILE_VARIABLE: '', RANGE_VARIABLE: 'SYSTEM_DEFAULT'},
    {PROFILE_VARIABLE: 'PROFILE'},                                    # no range
    {PROFILE_VARIABLE: 'PROFILE', RANGE_VARIABLE: 'LOCALHOST'},       # rmw replaces transports
    {PROFILE_VARIABLE: 'PROFILE', RANGE_VARIABLE: 'SUBNET'},
    {PROFILE_VARIABLE: 'MISSING', RANGE_VARIABLE: 'SYSTEM_DEFAULT'},  # file not there
    {PROFILE_VARIABLE: 'OTHER', RANGE_VARIABLE: 'SYSTEM_DEFAULT'},    # another profile
], ids=['empty', 'no-profile', 'empty-profile', 'no-range', 'localhost', 'subnet',
        'missing-file', 'other-file'])
def test_loopback_configured_false_cases(tmp_path, env):
    other = tmp_path / 'other_profile.xml'
    other.write_text(loopback_profile().read_text())
    paths = {'PROFILE': str(loopback_profile()),
             'MISSING': str(tmp_path / 'gone' / 'loopback_udp.xml'),
             'OTHER': str(other)}
    env = {k: paths.get(v, v) for k, v in env.items()}
    assert not loopback_configured(env)


def test_loopback_configured_defaults_to_this_process(monkeypatch):
    monkeypatch.setenv(PROFILE_VARIABLE, str(loopback_profile()))
    monkeypatch.setenv(RANGE_VARIABLE, 'SYSTEM_DEFAULT')
    assert loopback_configured()
    monkeypatch.setenv(RANGE_VARIABLE, 'LOCALHOST')
    assert not loopback_configured()


def test_loopback_profile_missing_raises(monkeypatch, tmp_path):
    monkeypatch.setattr(dds_transport, '_PROFILE', tmp_path / 'loopback_udp.xml')
    with pytest.raises(FileNotFoundError, match='loopback_udp.xml'):
        loopback_profile()
    assert not loopback_configured({PROFILE_VARIABLE: str(tmp_path / 'loopback_udp.xml'),
                                    RANGE_VARIABLE: 'SYSTEM_DEFAULT'})


# --- the shipped profile ----------------------------------------------------------------------

def _profiles() -> list[Path]:
    paths = [loopback_profile()]
    if SOURCE_PROFILE.is_file() and SOURCE_PROFILE.resolve() != paths[0].resolve():
        paths.append(SOURCE_PROFILE)
    return paths


@pytest.mark.parametrize('path', _profiles(), ids=lambda p: 'installed' if 'install' in
                         str(p) else 'source')
def test_the_shipped_profile_keeps_dds_on_loopback_udp(path):
    root = ET.parse(path).getroot()
    assert root.tag == f'{{{NS["f"]}}}dds'
    transports = root.findall('f:profiles/f:transport_descriptors/f:transport_descriptor', NS)
    assert len(transports) == 1
    transport = transports[0]
    assert transport.findtext('f:type', namespaces=NS).strip() == 'UDPv4'
    whitelist = [a.text.strip() for a in transport.findall('f:interfaceWhiteList/f:address',
                                                           NS)]
    assert whitelist == ['127.0.0.1']
    types = [t.text.strip() for t in root.iter(f'{{{NS["f"]}}}type')]
    assert 'SHM' not in types and types == ['UDPv4']

    participants = root.findall('f:profiles/f:participant', NS)
    assert len(participants) == 1
    participant = participants[0]
    assert participant.get('is_default_profile') == 'true'
    rtps = participant.find('f:rtps', NS)
    assert rtps.findtext('f:useBuiltinTransports', namespaces=NS).strip() == 'false'
    used = [t.text.strip() for t in rtps.findall('f:userTransports/f:transport_id', NS)]
    assert used == [transport.findtext('f:transport_id', namespaces=NS).strip()]

    def addresses(xpath: str) -> list[str]:
        return [a.text.strip() for a in rtps.findall(xpath + '/f:locator/f:udpv4/f:address', NS)]

    assert addresses('f:builtin/f:initialPeersList') == ['127.0.0.1']
    assert addresses('f:builtin/f:metatrafficUnicastLocatorList') == ['127.0.0.1']
    assert addresses('f:defaultUnicastLocatorList') == ['127.0.0.1']
    # No multicast locator and no other address anywhere.
    every_address = {a.text.strip() for a in root.iter(f'{{{NS["f"]}}}address')}
    assert every_address == {'127.0.0.1'}
    assert not list(root.iter(f'{{{NS["f"]}}}metatrafficMulticastLocatorList'))
    assert not list(root.iter(f'{{{NS["f"]}}}defaultMulticastLocatorList'))
    # Resends and timed events at SCHED_OTHER (0) under a SCHED_FIFO loop, the nice value kept.
    for thread in ('builtin_controllers_sender_thread', 'timed_events_thread'):
        settings = rtps.find(f'f:{thread}', NS)
        assert settings is not None, thread
        assert settings.findtext('f:scheduling_policy', namespaces=NS).strip() == '0'
        assert settings.find('f:priority', NS) is None, thread


def test_installed_and_source_profiles_are_the_same():
    if SOURCE_PROFILE.resolve() == loopback_profile().resolve():
        pytest.skip('the installed profile is the source file (symlink install)')
    assert loopback_profile().read_bytes() == SOURCE_PROFILE.read_bytes(), \
        'install/ is out of date: the profile differs from the source tree'


# --- /proc of this process ---------------------------------------------------------------

def test_udp_sockets_off_loopback_lists_a_wildcard_socket_and_not_a_loopback_one():
    loopback = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    wildcard = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        loopback.bind(('127.0.0.1', 0))
        wildcard.bind(('0.0.0.0', 0))
        loopback_port = loopback.getsockname()[1]
        wildcard_port = wildcard.getsockname()[1]
        found = udp_sockets_off_loopback()
        assert f'0.0.0.0:{wildcard_port}' in found
        assert not any(entry.endswith(f':{loopback_port}') for entry in found), found
        assert found == udp_sockets_off_loopback('self') == sorted(found)
        assert any(p.startswith('UDP sockets not on loopback') for p in transport_problems())
    finally:
        loopback.close()
        wildcard.close()
    assert f'0.0.0.0:{wildcard_port}' not in udp_sockets_off_loopback()


def test_udp_sockets_off_loopback_ipv6():
    if not socket.has_ipv6:
        pytest.skip('no IPv6')
    local = socket.socket(socket.AF_INET6, socket.SOCK_DGRAM)
    wildcard = socket.socket(socket.AF_INET6, socket.SOCK_DGRAM)
    try:
        try:
            local.bind(('::1', 0))
            wildcard.bind(('::', 0))
        except OSError as error:
            pytest.skip(f'IPv6 not usable here: {error}')
        local_port, wildcard_port = local.getsockname()[1], wildcard.getsockname()[1]
        found = udp_sockets_off_loopback()
        assert f'[{"0" * 32}]:{wildcard_port}' in found
        assert not any(entry.endswith(f']:{local_port}') for entry in found), found
    finally:
        local.close()
        wildcard.close()


def test_thread_scheduling_names_a_thread_by_its_os_name():
    import ctypes
    import os
    import threading

    libc = ctypes.CDLL(None, use_errno=True)
    named, release = threading.Event(), threading.Event()

    def worker() -> None:
        libc.prctl(15, b'hyd.policytest', 0, 0, 0)     # PR_SET_NAME
        named.set()
        release.wait()

    thread = threading.Thread(target=worker)
    thread.start()
    try:
        assert named.wait(5.0)
        scheduling = dds_transport.thread_scheduling()
    finally:
        release.set()
        thread.join()
    assert scheduling['hyd.policytest'] == {(os.sched_getscheduler(0),
                                              os.sched_getparam(0).sched_priority)}
    assert 'hyd.policytest' not in dds_transport.thread_scheduling()


def test_the_realtime_profile_raises_only_the_service_threads_below_the_loop():
    shipped = dds_transport.loopback_profile().read_text()
    text = dds_transport.realtime_profile_text(50)
    for element in ('builtin_controllers_sender_thread', 'timed_events_thread'):
        block = text[text.index(f'<{element}>'):text.index(f'</{element}>')]
        assert '<scheduling_policy>1</scheduling_policy>' in block      # SCHED_FIFO
        assert '<priority>40</priority>' in block
    # Nothing else differs: the same lines but for the two blocks' policy and priority.
    changed = {line.strip() for line in set(text.splitlines()) ^ set(shipped.splitlines())}
    assert changed == {'<scheduling_policy>0</scheduling_policy>',
                       '<scheduling_policy>1</scheduling_policy>', '<priority>40</priority>'}
    assert dds_transport.service_thread_priority(5) == 1
    assert dds_transport.service_thread_priority(99) == 89


def test_the_realtime_profile_is_written_once_under_the_shipped_name(tmp_path):
    path = dds_transport.realtime_profile(30, tmp_path / 'fifo_30')
    assert path.name == dds_transport.loopback_profile().name
    assert '<priority>20</priority>' in path.read_text()
    before = path.stat().st_mtime_ns
    assert dds_transport.realtime_profile(30, tmp_path / 'fifo_30') == path
    assert path.stat().st_mtime_ns == before                 # unchanged: not rewritten
    env = {dds_transport.PROFILE_VARIABLE: str(path),
           dds_transport.RANGE_VARIABLE: 'SYSTEM_DEFAULT'}
    assert dds_transport.loopback_configured(env)            # the start-up check accepts it


def test_a_profile_without_the_thread_blocks_is_refused():
    with pytest.raises(ValueError, match='builtin_controllers_sender_thread'):
        dds_transport.realtime_profile_text(50, '<dds></dds>')


def _realtime_child(priority: str = '30', **extra: str) -> tuple[str, str, float]:
    """In a child (scheduling and switch interval are the process's), SCHED_FIFO ``priority``
    asked for with ``extra`` in its environment: what ``apply_realtime_priority`` said, the
    profile it left selected and the GIL switch interval (skips the test where SCHED_FIFO is
    refused)."""
    import subprocess
    import sys

    code = ('import os, sys\n'
            'from hydraulic_common.core.realtime import apply_realtime_priority\n'
            'env = dict(os.environ)\n'
            'print(apply_realtime_priority(env))\n'
            'print(env[\'FASTRTPS_DEFAULT_PROFILES_FILE\'])\n'
            'print(repr(sys.getswitchinterval()))\n')
    env = dds_transport.loopback_environment()
    for name in ('HYDRAULIC_DDS_SERVICE_THREADS', 'HYDRAULIC_GIL_SWITCH_INTERVAL_S'):
        env.pop(name, None)
    env.update(HYDRAULIC_REALTIME_PRIORITY=priority, **extra)
    result = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    said, profile, interval = result.stdout.splitlines()
    if 'refused' in said:
        pytest.skip(f'SCHED_FIFO not allowed here: {said}')
    return said, profile, float(interval)


def test_a_realtime_process_puts_the_service_threads_below_the_loop_and_shortens_the_gil():
    """SCHED_FIFO 30 granted: the environment's profile becomes the copy with the service
    threads at 20, and the GIL switch interval drops to 0.5 ms."""
    said, profile, interval = _realtime_child()
    assert said == ('SCHED_FIFO priority 30, Fast DDS service threads 20; '
                    'GIL switch interval 0.0005 s')
    assert profile != str(dds_transport.loopback_profile())
    assert '<priority>20</priority>' in Path(profile).read_text()
    assert interval == 0.0005


def test_a_normal_process_keeps_the_shipped_profile_and_the_gil():
    import sys

    from hydraulic_common.core.realtime import apply_realtime_priority

    env = dds_transport.loopback_environment({'HYDRAULIC_REALTIME_PRIORITY': '0'})
    env.pop('HYDRAULIC_GIL_SWITCH_INTERVAL_S', None)
    before = sys.getswitchinterval()
    assert apply_realtime_priority(env) == ''
    assert env[dds_transport.PROFILE_VARIABLE] == str(dds_transport.loopback_profile())
    assert sys.getswitchinterval() == before


def test_normal_service_threads_and_a_chosen_switch_interval_on_request():
    said, profile, interval = _realtime_child(HYDRAULIC_DDS_SERVICE_THREADS='normal',
                                              HYDRAULIC_GIL_SWITCH_INTERVAL_S='0.002')
    assert said == 'SCHED_FIFO priority 30; GIL switch interval 0.002 s'
    assert profile == str(dds_transport.loopback_profile())
    assert interval == 0.002


@pytest.mark.parametrize('text', ['nan', 'inf', '0', '-1', '2', 'fast'])
def test_a_bad_switch_interval_is_refused_and_left_alone(text):
    said, _profile, interval = _realtime_child(priority='0',
                                               HYDRAULIC_GIL_SWITCH_INTERVAL_S=text)
    assert said == (f"HYDRAULIC_GIL_SWITCH_INTERVAL_S={text!r} is not a number of seconds in "
                    "(0, 1]: left at 0.005 s")
    assert interval == 0.005


def test_mapped_shared_memory_of_this_process_is_a_list_of_fast_dds_files():
    segments = mapped_shared_memory()
    assert isinstance(segments, list)
    assert segments == sorted(set(segments))
    assert all(s.startswith(('/dev/shm/fastrtps_', '/dev/shm/fast_datasharing'))
               for s in segments)
    # This test process makes no DDS participant with shared memory (the core tier is ROS-free).
    assert segments == []
    assert mapped_shared_memory('self') == segments


def test_mapped_shared_memory_reads_the_maps_of_another_pid():
    import os
    assert mapped_shared_memory(os.getpid()) == mapped_shared_memory()
    with pytest.raises(OSError):
        mapped_shared_memory(2 ** 22 + 1)    # above pid_max's default: no such process
