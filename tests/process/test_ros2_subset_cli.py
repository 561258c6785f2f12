"""The pip-only ``ros2`` (tools/ros2_subset) against running nodes of the project.

Every verb of the subset is called as a user would, in its own process, on a plant started
paused (realtime at 100 Hz: a light load), a force controller and the identifier, all
started by ``ProcessGroup`` - which itself goes through this ``ros2 run`` once it is on PATH.
A CLI call has no daemon: it discovers the graph afresh (0.01-2.5 s here), so calls that list
the graph are repeated until what they should show appears, and calls on one node get the
real CLI's ``--timeout`` to wait for it.
"""

from __future__ import annotations


import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from hydraulic_common.core.topics import (ACTUATOR_STATE, CRANE_JOINT_MEASUREMENT, PLANT_STATUS,
                                          VALVE_COMMAND, recorded)
from hydraulic_scenarios.launch_free import ProcessGroup, child_environment, ros_args

REPO = Path(__file__).resolve().parents[2]
ROS2 = shutil.which('ros2')

pytestmark = pytest.mark.skipif(
    ROS2 is None or 'ros2_subset' not in Path(ROS2).read_text(errors='replace'),
    reason='the pip-only ros2 subset is installed in wheel mode only (scripts/setup_venv.sh)')

NODE_WAIT = ['--timeout', '60']          # ros2param's own option: wait for the node
CALL_TIMEOUT_S = 120.0


def ros2(*args: str, timeout_s: float = CALL_TIMEOUT_S, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([ROS2, *args], capture_output=True, text=True, timeout=timeout_s,
                          env=child_environment(), cwd=REPO, **kwargs)


def ros2_until(condition, *args: str, deadline_s: float = 60.0) -> subprocess.CompletedProcess:
    """Repeat a graph-listing call until ``condition(result)``: discovery in a fresh process
    takes its time, the default ``--spin-time`` (0.5 s) is not always enough."""
    deadline = time.monotonic() + deadline_s
    while True:
        result = ros2(*args)
        if condition(result) or time.monotonic() > deadline:
            return result


@pytest.fixture(scope='module')
def graph(tmp_path_factory):
    with ProcessGroup(tmp_path_factory.mktemp('ros2_subset') / 'logs') as group:
        group.start('plant_sim', 'hydraulic_plant_sim', 'plant_sim', ros_args(
            {'start_paused': True, 'sample_rate_hz': 100.0}))
        group.start('force_controller', 'hydraulic_controllers', 'force_controller')
        group.start('identifier', 'hydraulic_identification', 'identifier')
        expected = {'/plant_sim', '/force_controller', '/identifier'}
        listed = ros2_until(lambda r: expected <= set(r.stdout.split()), 'node', 'list')
        group.check_alive()
        assert expected <= set(listed.stdout.split()), listed
        yield group


# --- what the subset is -------------------------------------------------------------------

def test_help_says_it_is_the_pip_only_subset_and_lists_the_commands() -> None:
    result = ros2('--help')
    assert result.returncode == 0
    assert 'pip-only' in result.stdout
    for command in ('bag', 'interface', 'node', 'param', 'pkg', 'run', 'service', 'topic'):
        assert f'\n  {command} ' in result.stdout
    verb_help = ros2('param', '--help')
    assert verb_help.returncode == 0 and 'pip-only' in verb_help.stdout
    for verb in ('delete', 'describe', 'dump', 'get', 'list', 'load', 'set'):
        assert verb in verb_help.stdout


@pytest.mark.parametrize('command', [['launch', 'pkg', 'file.launch.py'], ['topic', 'bw', '/x'],
                                     ['pkg', 'create', 'x'], ['bag', 'reindex', 'x'],
                                     ['no_such_command']])
def test_what_the_subset_lacks_is_refused_in_one_line_with_exit_code_1(command) -> None:
    result = ros2(*command)
    assert result.returncode == 1
    assert result.stdout == ''
    assert len(result.stderr.strip().splitlines()) == 1, result.stderr
    if command[0] == 'no_such_command':
        assert "unknown command 'no_such_command'" in result.stderr
    else:
        # the real command, that it is not here, and why
        words = ' '.join(command[:1 if command[0] == 'launch' else 2])
        assert result.stderr.startswith(f'ros2 {words}: not provided by this pip-only subset; '
                                        'use a ROS 2 install from apt ('), result.stderr


# --- run ------------------------------------------------------------------------------------

@pytest.fixture
def prefix_with_a_script(tmp_path, monkeypatch):
    """A prefix with package ``cli_probe`` and executable ``report`` (prints its arguments,
    exits with the first) on AMENT_PREFIX_PATH."""
    index = tmp_path / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True)
    (index / 'cli_probe').touch()
    script = tmp_path / 'lib' / 'cli_probe' / 'report'
    script.parent.mkdir(parents=True)
    script.write_text('#!/bin/sh\necho "args: $*"\nexit "$1"\n')
    script.chmod(0o755)
    monkeypatch.setenv('AMENT_PREFIX_PATH',
                       f'{tmp_path}{os.pathsep}{os.environ.get("AMENT_PREFIX_PATH", "")}')
    return tmp_path


def test_run_passes_the_arguments_and_returns_the_exit_code(prefix_with_a_script) -> None:
    result = ros2('run', 'cli_probe', 'report', '3', '--ros-args', '-p', 'a:=1')
    assert result.returncode == 3
    assert 'args: 3 --ros-args -p a:=1' in result.stdout
    assert '[ros2run]: Process exited with failure 3' in result.stdout
    assert ros2('run', 'cli_probe', 'report', '0').returncode == 0


def test_run_reports_a_missing_package_or_executable_as_ros2run_does(
        prefix_with_a_script) -> None:
    missing_package = ros2('run', 'no_such_package', 'x')
    assert (missing_package.returncode, missing_package.stderr.strip()) == \
        (1, "Package 'no_such_package' not found")
    missing_executable = ros2('run', 'cli_probe', 'no_such_executable')
    assert (missing_executable.returncode, missing_executable.stderr.strip()) == \
        (1, 'No executable found')


def test_run_imports_no_rclpy_before_it_starts_the_child() -> None:
    probe = ('import sys, ros2_subset.cli as cli; cli.command_parser("run"); '
             'print(sorted(m for m in sys.modules if m.split(".")[0] in '
             '("rclpy", "yaml", "rosbags", "numpy")))')
    result = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                            timeout=60)
    assert result.stdout.strip() == '[]', result


@pytest.mark.parametrize('stop_signal', [signal.SIGINT, signal.SIGTERM], ids=['INT', 'TERM'])
def test_run_waits_for_its_child_on_a_signal_to_the_group(prefix_with_a_script,
                                                          stop_signal) -> None:
    # SIGINT as ros2run; SIGTERM too (ros2run would die of it, its child's exit code lost).
    script = prefix_with_a_script / 'lib' / 'cli_probe' / 'trap'
    script.write_text('#!/bin/sh\ntrap "echo child got the signal; exit 0" INT TERM\n'
                      'echo ready\nwhile :; do sleep 0.05; done\n')
    script.chmod(0o755)
    process = subprocess.Popen([ROS2, 'run', 'cli_probe', 'trap'], stdout=subprocess.PIPE,
                               text=True, env=child_environment(), start_new_session=True)
    try:
        assert process.stdout.readline().strip() == 'ready'
        os.kill(process.pid, stop_signal)            # ros2 alone: it must not end
        with pytest.raises(subprocess.TimeoutExpired):
            process.wait(1.0)
        os.killpg(process.pid, stop_signal)          # as Ctrl-C / ProcessGroup: both get it
        assert process.wait(30) == 0
        assert 'child got the signal' in process.stdout.read()
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()


# --- node -------------------------------------------------------------------------------------

def test_node_list_shows_the_running_nodes_and_hides_hidden_ones(graph) -> None:
    expected = {'/plant_sim', '/force_controller', '/identifier'}
    result = ros2_until(lambda r: expected <= set(r.stdout.split()), 'node', 'list')
    names = result.stdout.split()
    assert expected <= set(names), result
    assert names == sorted(names)
    assert not any(name.split('/')[-1].startswith('_') for name in names)   # its own node
    hidden = ros2('node', 'list', '-a', '--no-daemon')
    assert any(n.startswith('/_ros2cli_') for n in hidden.stdout.split()), hidden


def test_node_info_lists_the_node_s_topics_and_services(graph) -> None:
    result = ros2_until(lambda r: r.returncode == 0, 'node', 'info', '/force_controller')
    assert result.returncode == 0, result
    lines = result.stdout.splitlines()
    assert lines[0] == '/force_controller'
    for section in ('  Subscribers:', '  Publishers:', '  Service Servers:',
                    '  Service Clients:', '  Action Servers:', '  Action Clients:'):
        assert section in lines
    assert '    /valve_command: hydraulic_interfaces/msg/ValveCommand' in lines
    assert '    /force_controller/set_parameters: rcl_interfaces/srv/SetParameters' in lines
    unknown = ros2('node', 'info', '/no_such_node')
    assert (unknown.returncode, unknown.stderr.strip()) == \
        (1, "Unable to find node '/no_such_node'")


# --- param ------------------------------------------------------------------------------------

def test_param_set_then_get_returns_the_value(graph) -> None:
    result = ros2('param', 'set', '/force_controller', 'proportional_gain_a_per_n', '1.0e-6',
                  *NODE_WAIT)
    assert (result.returncode, result.stdout.strip()) == (0, 'Set parameter successful'), result
    got = ros2('param', 'get', '/force_controller', 'proportional_gain_a_per_n', *NODE_WAIT)
    assert got.stdout.strip() == 'Double value is: 1e-06', got
    hidden = ros2('param', 'get', '/force_controller', 'proportional_gain_a_per_n',
                  '--hide-type', *NODE_WAIT)
    assert hidden.stdout.strip() == '1e-06'
    strategy = ros2('param', 'get', 'force_controller', 'strategy', *NODE_WAIT)
    assert strategy.stdout.strip() == 'String value is: force_feedback'


def test_param_set_out_of_range_is_refused_with_the_node_s_reason(graph) -> None:
    result = ros2('param', 'set', '/force_controller', 'proportional_gain_a_per_n', '5.0',
                  *NODE_WAIT)
    assert result.stderr.strip().startswith(
        'Setting parameter failed: Parameter proportional_gain_a_per_n out of range'), result
    assert 'Max: 0.001' in result.stderr
    wrong_type = ros2('param', 'set', '/force_controller', 'strategy', 'true', *NODE_WAIT)
    assert wrong_type.stderr.startswith('Setting parameter failed: '), wrong_type


def test_param_list_describe_and_a_missing_name_or_node(graph) -> None:
    listed = ros2('param', 'list', '/force_controller', '--spin-time', '0.5')
    listed = listed if 'proportional_gain_a_per_n' in listed.stdout else ros2_until(
        lambda r: 'proportional_gain_a_per_n' in r.stdout, 'param', 'list', '/force_controller')
    assert '  proportional_gain_a_per_n' in listed.stdout.splitlines()
    typed = ros2_until(lambda r: 'strategy (type: string)' in r.stdout,
                       'param', 'list', '/force_controller', '--param-type')
    assert '  strategy (type: string)' in typed.stdout.splitlines(), typed
    described = ros2('param', 'describe', '/force_controller', 'proportional_gain_a_per_n',
                     *NODE_WAIT)
    assert described.stdout.splitlines() == [
        'Parameter name: proportional_gain_a_per_n',
        '  Type: double',
        '  Description: Force feedback gain Kp (default: 3.5e-4 V/N over the 470 ohm coil). '
        '[A/N]',
        '  Constraints:',
        '    Min value: 0.0',
        '    Max value: 0.001'], described
    read_only = ros2('param', 'describe', '/plant_sim', 'mode', *NODE_WAIT)
    assert '    Read only: true' in read_only.stdout.splitlines(), read_only
    missing = ros2('param', 'get', '/force_controller', 'no_such_parameter', *NODE_WAIT)
    assert (missing.returncode, missing.stderr.strip()) == (1, 'Parameter not set')
    no_node = ros2('param', 'get', '/no_such_node', 'x', '--timeout', '1')
    assert (no_node.returncode, no_node.stderr.strip()) == (1, 'Node not found')


def test_param_delete_of_a_declared_parameter_is_refused_by_the_node(graph) -> None:
    # The project's parameters are statically typed: rclpy refuses to undeclare them, and
    # ros2param reports that on stderr with exit code 0.
    result = ros2('param', 'delete', '/force_controller', 'reference_timeout_s', *NODE_WAIT)
    assert (result.returncode, result.stdout, result.stderr) == (
        0, '', 'Deleting parameter failed: Static parameter cannot be undeclared\n'), result
    kept = ros2('param', 'get', '/force_controller', 'reference_timeout_s', *NODE_WAIT)
    assert kept.stdout.strip() == 'Double value is: 0.5', kept
    no_node = ros2('param', 'delete', '/no_such_node', 'x', '--timeout', '1')
    assert (no_node.returncode, no_node.stderr.strip()) == (1, 'Node not found')


def test_param_dump_is_a_params_file_that_load_takes_back(graph, tmp_path) -> None:
    dumped = ros2('param', 'dump', '/force_controller', *NODE_WAIT)
    assert dumped.returncode == 0, dumped
    parameters = yaml.safe_load(dumped.stdout)['/force_controller']['ros__parameters']
    assert parameters['strategy'] == 'force_feedback'
    assert isinstance(parameters['controller_poles_rad_s'], list)
    parameters['integral_gain_a_per_n_s'] = 0.25
    params_file = tmp_path / 'force_controller.yaml'
    params_file.write_text(yaml.dump({'/force_controller': {
        'ros__parameters': {'integral_gain_a_per_n_s': 0.25}}}))
    loaded = ros2('param', 'load', '/force_controller', str(params_file), *NODE_WAIT)
    assert loaded.stdout.strip() == 'Set parameter integral_gain_a_per_n_s successful', loaded
    got = ros2('param', 'get', '/force_controller', 'integral_gain_a_per_n_s', *NODE_WAIT)
    assert got.stdout.strip() == 'Double value is: 0.25'


# --- service, topic -------------------------------------------------------------------------

def test_service_list_shows_the_plant_s_start_service_with_its_type(graph) -> None:
    result = ros2_until(lambda r: '/plant_sim/start [std_srvs/srv/Trigger]' in r.stdout,
                        'service', 'list', '-t')
    assert '/plant_sim/start [std_srvs/srv/Trigger]' in result.stdout.splitlines(), result
    plain = ros2_until(lambda r: '/plant_sim/start' in r.stdout, 'service', 'list')
    assert '/plant_sim/start' in plain.stdout.splitlines()


def test_service_type_prints_the_type_or_exits_1(graph) -> None:
    result = ros2_until(lambda r: r.returncode == 0, 'service', 'type', '/plant_sim/start')
    assert (result.returncode, result.stdout) == (0, 'std_srvs/srv/Trigger\n'), result
    missing = ros2('service', 'type', '/no/such/service')
    assert (missing.returncode, missing.stdout, missing.stderr) == (1, '', '')


def test_service_call_trigger_starts_the_paused_plant(graph) -> None:
    result = ros2('service', 'call', '/plant_sim/start', 'std_srvs/srv/Trigger')
    assert result.returncode == 0, result
    assert 'requester: making request: std_srvs.srv.Trigger_Request()' in result.stdout
    assert "response:\nstd_srvs.srv.Trigger_Response(success=True, message='started')" \
        in result.stdout, result
    again = ros2('service', 'call', '/plant_sim/start', 'std_srvs/srv/Trigger', '{}')
    assert "success=False, message='already running'" in again.stdout, again


def test_service_call_identify_takes_its_request_as_a_yaml_dict(graph) -> None:
    bag = REPO / 'bags' / 'crane_excitation_0p2hz'
    result = ros2('service', 'call', '/identifier/identify',
                  'hydraulic_interfaces/srv/IdentifyMinimalModel',
                  f'{{bag_path: {bag}, joint: lift, valve_index: 0}}')
    assert result.returncode == 0, result
    assert f"bag_path='{bag}'" in result.stdout and "joint='lift'" in result.stdout
    assert 'hydraulic_interfaces.srv.IdentifyMinimalModel_Response(success=True' \
        in result.stdout, result
    bad_field = ros2('service', 'call', '/identifier/identify',
                     'hydraulic_interfaces/srv/IdentifyMinimalModel', '{no_such_field: 1}')
    assert bad_field.returncode == 1
    assert bad_field.stderr.startswith('Failed to populate field: '), bad_field


def test_topic_list_and_info(graph) -> None:
    listed = ros2_until(
        lambda r: '/actuator_state [hydraulic_interfaces/msg/ActuatorState]' in r.stdout,
        'topic', 'list', '-t')
    assert '/actuator_state [hydraulic_interfaces/msg/ActuatorState]' in \
        listed.stdout.splitlines(), listed
    expected = ['Type: hydraulic_interfaces/msg/ValveCommand', 'Publisher count: 1',
                'Subscription count: 1']
    info = ros2_until(lambda r: r.stdout.splitlines() == expected,
                      'topic', 'info', '/valve_command')
    assert info.stdout.splitlines() == expected, info
    verbose = ros2_until(lambda r: 'Node name: force_controller' in r.stdout,
                         'topic', 'info', '/valve_command', '-v')
    # The graph runs in realtime: the controller's commands are best effort (hydraulic_common.qos).
    assert 'Endpoint type: PUBLISHER' in verbose.stdout and 'Reliability: BEST_EFFORT' \
        in verbose.stdout, verbose
    unknown = ros2('topic', 'info', '/no_such_topic')
    assert (unknown.returncode, unknown.stderr.strip()) == (1, "Unknown topic '/no_such_topic'")


def test_topic_echo_once_prints_one_message_as_yaml(graph) -> None:
    result = ros2_until(lambda r: r.returncode == 0, 'topic', 'echo', '/actuator_state',
                        '--once')
    assert result.returncode == 0, result
    assert result.stdout.endswith('\n---\n')
    message = yaml.safe_load(result.stdout[:-len('---\n')])
    assert list(message) == ['header', 'sequence', 'position', 'velocity', 'pressure_a',
                             'pressure_b', 'force', 'valve_current', 'command_timed_out',
                             'limits_active']
    assert set(message['header']) == {'stamp', 'frame_id'}
    assert result.stdout.count('---') == 1
    field = ros2_until(lambda r: r.returncode == 0, 'topic', 'echo', '/valve_command',
                       '--once', '--field', 'current')
    # A field that is no message is printed as Python prints it, as ros2topic does.
    assert field.stdout.startswith("array('d', [") and field.stdout.endswith('])\n---\n'), field
    csv = ros2_until(lambda r: r.returncode == 0, 'topic', 'echo', '/actuator_state', '--once',
                     '--csv')
    cells = csv.stdout.rstrip('\n').split(',')
    # stamp sec, nanosec, frame_id, sequence, six floats, command_timed_out, limits_active
    assert csv.stdout.count('\n') == 1 and len(cells) == 12, csv
    assert int(cells[3]) >= 0 and all(float(cell) == float(cell) for cell in cells[4:10])
    assert cells[10] in ('True', 'False') and int(cells[11]) >= 0


def test_topic_hz_prints_the_rate_statistics(graph) -> None:
    process = subprocess.Popen([ROS2, 'topic', 'hz', '/actuator_state'], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, env=child_environment(),
                               start_new_session=True)
    try:
        first = process.stdout.readline()
        while first.startswith('WARNING'):
            first = process.stdout.readline()
        second = process.stdout.readline()
    finally:
        os.killpg(process.pid, signal.SIGINT)
        try:
            process.wait(30)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    assert first.startswith('average rate: '), (first, process.stderr.read())
    rate = float(first.split(':')[1])
    assert rate > 0.0
    fields = second.strip().split()
    assert second.startswith('\tmin: ') and fields[2] == 'max:' and fields[4:7] == [
        'std', 'dev:', fields[6]] and fields[7] == 'window:', second


# --- pkg, interface, bag (no graph needed) ------------------------------------------------

PROJECT_PACKAGES = ['hydraulic_common', 'hydraulic_controllers', 'hydraulic_identification',
                    'hydraulic_interfaces', 'hydraulic_models', 'hydraulic_plant_sim',
                    'hydraulic_recording', 'hydraulic_scenarios', 'stewart_observer']


def test_pkg_list_and_prefix_find_the_project_s_packages() -> None:
    listed = ros2('pkg', 'list')
    assert listed.returncode == 0, listed
    names = listed.stdout.splitlines()
    assert names == sorted(names) and set(PROJECT_PACKAGES) <= set(names)
    assert 'rclpy' in names                # the venv's ROS packages too, as ros2pkg lists them
    prefix = ros2('pkg', 'prefix', 'hydraulic_controllers')
    assert prefix.returncode == 0
    assert (Path(prefix.stdout.strip()) / 'lib' / 'hydraulic_controllers').is_dir(), prefix
    share = ros2('pkg', 'prefix', '--share', 'hydraulic_interfaces')
    assert (Path(share.stdout.strip()) / 'msg' / 'Reference.msg').is_file(), share
    missing = ros2('pkg', 'prefix', 'no_such_package')
    assert (missing.returncode, missing.stderr.strip()) == (1, 'Package not found')


def test_pkg_executables_lists_what_ros2_run_finds() -> None:
    prefix = Path(ros2('pkg', 'prefix', 'hydraulic_controllers').stdout.strip())
    on_disk = sorted(path for path in (prefix / 'lib' / 'hydraulic_controllers').iterdir()
                     if path.is_file() and os.access(path, os.X_OK))
    result = ros2('pkg', 'executables', 'hydraulic_controllers')
    assert result.returncode == 0, result
    assert result.stdout.splitlines() == [f'hydraulic_controllers {path.name}'
                                          for path in on_disk]
    assert 'hydraulic_controllers force_controller' in result.stdout.splitlines()
    full = ros2('pkg', 'executables', 'hydraulic_controllers', '--full-path')
    assert full.stdout.splitlines() == [str(path) for path in on_disk]
    every = ros2('pkg', 'executables').stdout.splitlines()
    assert [line.split()[0] for line in every] == sorted(line.split()[0] for line in every)
    assert set(result.stdout.splitlines()) <= set(every)
    assert {line.split()[0] for line in every} >= set(PROJECT_PACKAGES) - {
        'hydraulic_interfaces', 'hydraulic_models', 'hydraulic_common'}
    missing = ros2('pkg', 'executables', 'no_such_package')
    assert (missing.returncode, missing.stderr.strip()) == \
        (1, "Package 'no_such_package' not found")


# --- interface, bag (no graph needed) -----------------------------------------------------

def test_interface_show_prints_the_msg_file_with_nested_types_expanded() -> None:
    result = ros2('interface', 'show', 'hydraulic_interfaces/msg/ValveCommand')
    assert result.returncode == 0, result
    source = (REPO / 'hydraulic_interfaces' / 'msg' / 'ValveCommand.msg').read_text()
    lines = result.stdout.splitlines()
    header = lines.index('std_msgs/Header header     # stamp: that of the sensor sample '
                         'answered (controller), else issue time')
    assert lines[header + 1:header + 5] == ['\tbuiltin_interfaces/Time stamp', '\t\tint32 sec',
                                            '\t\tuint32 nanosec', '\tstring frame_id']
    assert [line for line in lines if not line.startswith('\t')] == source.rstrip().splitlines()
    service = ros2('interface', 'show', 'hydraulic_interfaces/srv/IdentifyMinimalModel')
    assert '---' in service.stdout.splitlines() and '\tfloat64 gain' in service.stdout
    unknown = ros2('interface', 'show', 'hydraulic_interfaces/msg/NoSuchMessage')
    assert unknown.returncode == 1 and 'Could not find the interface' in unknown.stderr


def test_interface_list_package_and_packages_read_the_ament_index() -> None:
    ours = sorted(f'hydraulic_interfaces/msg/{path.stem}'
                  for path in (REPO / 'hydraulic_interfaces' / 'msg').glob('*.msg'))
    package = ros2('interface', 'package', 'hydraulic_interfaces', '-m')
    assert package.returncode == 0, package
    assert package.stdout.splitlines() == ours
    listing = ros2('interface', 'list').stdout.splitlines()
    assert listing.index('Messages:') < listing.index('Services:') < listing.index('Actions:')
    assert '    std_msgs/msg/Header' in listing and '    std_srvs/srv/Trigger' in listing
    assert all(f'    {name}' in listing for name in ours)
    services = ros2('interface', 'list', '--only-srvs').stdout.splitlines()
    assert services[0] == 'Services:' and '    std_srvs/srv/Trigger' in services
    assert not any('/msg/' in line for line in services)
    packages = ros2('interface', 'packages').stdout.splitlines()
    assert packages == sorted(packages) and {'hydraulic_interfaces', 'std_msgs'} <= set(packages)
    unknown = ros2('interface', 'package', 'no_such_package')
    assert (unknown.returncode, unknown.stderr) == (1, "Unknown package 'no_such_package'\n")


def test_bag_info_prints_rosbag2_s_layout() -> None:
    result = ros2('bag', 'info', 'bags/force_feedback_lockstep')
    assert result.returncode == 0, result
    lines = result.stdout.splitlines()
    assert lines[0] == ''
    assert lines[1] == 'Files:             bag.mcap'
    assert re.fullmatch(r'Bag size:          [0-9.]+ (KiB|MiB)', lines[2]), lines[2]
    assert lines[3:6] == ['Storage id:        mcap', 'ROS Distro:        jazzy',
                          'Duration:          4.000000000s']
    assert lines[6].startswith('Start:             ') and lines[6].endswith('(0.000000000)')
    assert lines[7].endswith('(4.000000000)')
    topics = [lines[9][len('Topic information: '):]] + [line[19:] for line in lines[10:13]]
    assert lines[10:13] == [' ' * 19 + topic for topic in topics[1:]]
    counts = {}
    for topic in topics:
        name, kind, count, form = topic.split(' | ')
        assert kind.startswith('Type: hydraulic_interfaces/msg/') and \
            form == 'Serialization Format: cdr', topic
        counts[name.removeprefix('Topic: ')] = int(count.removeprefix('Count: '))
    assert set(counts) == {recorded(ACTUATOR_STATE), recorded(PLANT_STATUS),
                           recorded(VALVE_COMMAND), '/force_controller/status'}
    assert counts[recorded(ACTUATOR_STATE)] == 4001 and counts[recorded(PLANT_STATUS)] == 41
    assert lines[8] == f'Messages:          {sum(counts.values())}'
    assert lines[13:] == ['Service:           0', 'Service information: ']
    names = ros2('bag', 'info', '-t', 'bags/crane_excitation_0p1hz')
    assert sorted(names.stdout.split()) == [recorded(CRANE_JOINT_MEASUREMENT),
                                            recorded(VALVE_COMMAND)], names
    missing = ros2('bag', 'info', 'no_such_bag')
    assert missing.returncode == 1 and 'no_such_bag' in missing.stderr
