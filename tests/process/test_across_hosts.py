"""Controller and I/O on different hosts (issue 8, part 8): two network namespaces joined by a
veth pair, made by the test itself.

Host ``io`` runs the plant (realtime) and the recorder, host ``ctl`` the force controller. Each
namespace holds only its loopback and its end of the veth, so DDS can use nothing but that link;
discovery there is ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` with the peer named in
``ROS_STATIC_PEERS`` (unicast discovery to that one address), and the loopback-UDP profile the
test process inherits is removed (``env -u FASTRTPS_DEFAULT_PROFILES_FILE``): one configuration,
not the profile's 127.0.0.1-only transport mixed with rmw_fastrtps's LOCALHOST settings. The
test cuts the link (``ip link set down``) mid-run: the plant's watchdog must close the valve as
it does when the controller dies; once the link is up again the loop must resume.

Needs root and network namespaces; skipped with the reason otherwise.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hydraulic_common.core.topics import ACTUATOR_STATE, PLANT_STATUS, VALVE_COMMAND, recorded
from hydraulic_scenarios.launch_free import ProcessGroup, ros_args
from hydraulic_recording.bag import read_messages
from watchdog_readoff import plant_run
from plant_parameters import EVERY_SAMPLE

HERE = Path(__file__).resolve().parent
PERIOD_S = 1e-3
COMMAND_TIMEOUT_S = 0.02
CUT_S = 2.0          # how long the link stays down
WAIT_S = 90.0        # discovery over the link on a loaded 2-core machine
# The rod moves (3 mm at 1 Hz) so successive commands differ: see tests/process/test_faults.py.
MOVING_LOAD = {'disturbance_enabled': True, 'disturbance_amplitude_m': 0.003,
               'disturbance_frequency_hz': 1.0}


def _ip(*arguments: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(['ip', *arguments], capture_output=True, text=True, check=check)


def _namespaces_unavailable() -> str | None:
    if shutil.which('ip') is None:
        return 'iproute2 (ip) is not installed'
    if os.geteuid() != 0:
        return 'network namespaces need root'
    probe = f'hyd_probe_{os.getpid()}'
    result = _ip('netns', 'add', probe, check=False)
    if result.returncode != 0:
        return f'ip netns add failed: {result.stderr.strip()}'
    _ip('netns', 'del', probe, check=False)
    return None


@pytest.fixture
def two_hosts():
    """``{'io': (namespace, address), 'ctl': (...)}`` joined by one veth pair; removed after."""
    reason = _namespaces_unavailable()
    if reason:
        pytest.skip(reason)
    tag = os.getpid() % 10000
    subnet = 16 + os.getpid() % 200   # 10.233.<subnet>.0/30, one per test run
    hosts = {'io': (f'hyd_io_{tag}', f'10.233.{subnet}.1', f'hio{tag}'),
             'ctl': (f'hyd_ctl_{tag}', f'10.233.{subnet}.2', f'hctl{tag}')}
    try:
        for namespace, _address, _link in hosts.values():
            _ip('netns', 'add', namespace)
        _ip('link', 'add', hosts['io'][2], 'type', 'veth', 'peer', 'name', hosts['ctl'][2])
        for namespace, address, link in hosts.values():
            _ip('link', 'set', link, 'netns', namespace)
            _ip('-n', namespace, 'addr', 'add', f'{address}/30', 'dev', link)
            _ip('-n', namespace, 'link', 'set', link, 'up')
            _ip('-n', namespace, 'link', 'set', 'lo', 'up')
        yield hosts
    finally:
        for namespace, _address, _link in hosts.values():
            _ip('netns', 'del', namespace, check=False)   # deletes the veth pair too


def _prefix(hosts, host: str) -> list[str]:
    """Run in ``host``'s namespace, discovering only the other host."""
    peer = hosts['ctl' if host == 'io' else 'io'][1]
    return ['ip', 'netns', 'exec', hosts[host][0], 'env', '-u', 'FASTRTPS_DEFAULT_PROFILES_FILE',
            'ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST', f'ROS_STATIC_PEERS={peer}']


def _wait_for_commands(hosts, count: int) -> None:
    """``count`` commands from the other host have reached the I/O host, and it records."""
    result = subprocess.run(_prefix(hosts, 'io') + [sys.executable, str(HERE / 'netns_waiter.py'),
                                                    str(count), str(WAIT_S),
                                                    '/bag_recorder/ready'],
                            capture_output=True, text=True, env=os.environ.copy())
    assert result.returncode == 0, f'the loop did not run over the link: {result.stdout}' \
                                   f'{result.stderr[-2000:]}'


def test_loop_across_two_hosts_and_a_cut_link(tmp_path, two_hosts):
    bag = tmp_path / 'bag'
    io_link = two_hosts['io'][2]
    with ProcessGroup(tmp_path / 'logs') as group:
        recorder = group.start(
            'bag_recorder', 'hydraulic_recording', 'bag_recorder',
            ros_args({'topics': [recorded(ACTUATOR_STATE), recorded(VALVE_COMMAND),
                                 recorded(PLANT_STATUS), '/force_controller/status'],
                      'output_path': str(bag)}), prefix=_prefix(two_hosts, 'io'))
        plant = group.start('plant_sim', 'hydraulic_plant_sim', 'plant_sim',
                            ros_args({**EVERY_SAMPLE, **MOVING_LOAD}),
                            prefix=_prefix(two_hosts, 'io'))
        controller = group.start('force_controller', 'hydraulic_controllers', 'force_controller',
                                 ros_args({'reference_force_n': 500.0}),
                                 prefix=_prefix(two_hosts, 'ctl'))
        _wait_for_commands(two_hosts, 1000)
        group.check_alive()
        cut_at = time.time()
        _ip('-n', two_hosts['io'][0], 'link', 'set', io_link, 'down')
        time.sleep(CUT_S)
        restored_at = time.time()
        _ip('-n', two_hosts['io'][0], 'link', 'set', io_link, 'up')
        _wait_for_commands(two_hosts, 1000)
        resumed_until = time.time()
        for node in (controller, plant, recorder):
            assert group.stop(node, signal.SIGINT) == 0, node.log_tail()

    topics = read_messages(bag, [recorded(ACTUATOR_STATE), recorded(VALVE_COMMAND),
                                 '/force_controller/status'])
    # Recorder and plant share a host: nothing lost, the cut or not (plant_run asserts it).
    run = plant_run(message for _t, message in topics[recorded(ACTUATOR_STATE)])
    assert run.commanded(run.stamps_s < cut_at), 'no command crossed the link'

    # As for a killed controller (tests/process/test_faults.py).
    run.check_release(cut_at, restored_at, PERIOD_S, COMMAND_TIMEOUT_S, 'link cut', 'the cut',
                      0.5 * CUT_S / PERIOD_S, 'the plant stopped publishing during the cut')
    # The link back: the loop resumes.
    after = (run.stamps_s > restored_at) & (run.stamps_s < resumed_until)
    assert run.commanded(after), 'the loop did not resume'
    # The controller side noticed too: its stale_sensor status, sent during the cut, crossed
    # the link once it was back (reliable, deep history).
    states = {message.state for _t, message in topics['/force_controller/status']}
    assert 'stale_sensor' in states, states
