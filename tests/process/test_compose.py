"""compose: several nodes in one process, each with exactly its own names, parameters and
services, the same lockstep results as separate processes, and (realtime) the loop's critical
path as direct calls while every DDS reader still gets each message once."""

from __future__ import annotations

import importlib.util
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
from hydraulic_common.core.topics import (ACTUATOR_STATE, PLANT_STATUS, VALVE_COMMAND,
                                          recorded)
from hydraulic_interfaces.msg import ActuatorState, PlantStatus, ValveCommand
from hydraulic_interfaces.srv import IdentifyMinimalModel
from rcl_interfaces.srv import GetParameters

from hydraulic_scenarios.compose import NODES
from hydraulic_scenarios.force_scenario import load_force_run, run_force_scenario
from hydraulic_scenarios.launch_free import (LAYOUT_VARIABLE, GraphProbe, ProcessGroup,
                                             executable_command, ros_args)
from hydraulic_common.qos import STREAM_SUBSCRIBER_QOS, stream_subscriber_qos


def _parameters(probe: GraphProbe, node: str, names: list[str]) -> dict[str, object]:
    client = probe.node.create_client(GetParameters, f'{node}/get_parameters')
    probe.wait_until(client.service_is_ready, 30.0, f'{node}/get_parameters')
    future = client.call_async(GetParameters.Request(names=names))
    probe.wait_until(future.done, 30.0, f'the parameters of {node}')
    values = {}
    for name, value in zip(names, future.result().values):
        values[name] = {1: value.bool_value, 2: value.integer_value, 3: value.double_value,
                        4: value.string_value}.get(value.type)
    probe.node.destroy_client(client)
    return values


def test_each_node_has_its_own_names_parameters_and_services(tmp_path):
    # A params file for every node (/**) given to ONE controller: the other must not see it.
    params = tmp_path / 'left.yaml'
    params.write_text('/**:\n  ros__parameters:\n    reference_force_n: 321.0\n')
    arguments = (['plant_sim'] + ros_args({'mode': 'lockstep', 'status_rate_hz': 5.0},
                                          {'__ns': '/left'}) + ['--']
                 + ['force_controller', '--ros-args', '--params-file', str(params),
                    '-r', '__ns:=/left', '--']
                 + ['force_controller'] + ros_args({'strategy': 'state_feedback'},
                                                   {'__node': 'other_controller'}))
    probe = GraphProbe('compose_probe', sim_time_topic=None)
    try:
        with ProcessGroup(tmp_path / 'logs') as group:
            composed = group.start('composed', 'hydraulic_scenarios', 'compose', arguments)
            wanted = {('plant_sim', '/left'), ('force_controller', '/left'),
                      ('other_controller', '/')}
            probe.wait_until(
                lambda: wanted <= set(probe.node.get_node_names_and_namespaces()),
                30.0, 'the three composed nodes', group)
            assert _parameters(probe, '/left/force_controller',
                               ['reference_force_n', 'strategy']) == {
                'reference_force_n': 321.0, 'strategy': 'force_feedback'}
            assert _parameters(probe, '/other_controller', ['reference_force_n', 'strategy']) == {
                'reference_force_n': 0.0, 'strategy': 'state_feedback'}
            assert _parameters(probe, '/left/plant_sim', ['mode', 'status_rate_hz']) == {
                'mode': 'lockstep', 'status_rate_hz': 5.0}
            services = {name for name, _types in probe.node.get_service_names_and_types()}
            assert {'/left/plant_sim/start', '/left/force_controller/set_parameters',
                    '/other_controller/set_parameters'} <= services
            assert '/plant_sim/start' not in services
            # Topics follow each node's own namespace: the renamed controller is at the root.
            probe.wait_until(lambda: probe.subscribers('/left/actuator_state')
                             == {'force_controller'} and probe.subscribers(recorded(ACTUATOR_STATE))
                             == {'other_controller'}, 30.0, 'the subscriptions', group)
            assert probe.publishers('/left/actuator_state') == {'plant_sim'}
            assert group.stop(composed, signal.SIGINT) == 0
    finally:
        probe.close()
    log = (tmp_path / 'logs' / 'composed.log').read_text()
    # Every node's shutdown ran (the controllers' final command, the plant's report).
    assert log.count('answered 0 samples; final command 0 A') == 2
    assert '[left.plant_sim]: stopped at step' in log


def test_the_identifier_composed_answers_while_the_loop_runs(tmp_path):
    """Composed with a realtime plant and its controller, the identifier (on an executor and
    a thread of its own, ``own_thread``) answers ``~/identify``, the loop goes on commanding,
    and the process stops with 0. How long a fit holds the loop is a timing figure, measured
    in docs/performance.md, not asserted here."""
    bag = Path(__file__).resolve().parents[2] / 'bags' / 'crane_excitation_0p1hz'
    arguments = (['plant_sim'] + ros_args({'mode': 'realtime'}) + ['--', 'force_controller']
                 + ros_args({'reference_force_n': 500.0}) + ['--', 'identifier'])
    probe = GraphProbe('compose_identify_probe', sim_time_topic=None)
    statuses: list[PlantStatus] = []
    probe.node.create_subscription(PlantStatus, recorded(PLANT_STATUS), statuses.append,
                                   stream_subscriber_qos(realtime=True))   # as the stream
    try:
        with ProcessGroup(tmp_path / 'logs') as group:
            composed = group.start('composed', 'hydraulic_scenarios', 'compose', arguments)
            client = probe.node.create_client(IdentifyMinimalModel, '/identifier/identify')
            probe.wait_until(client.service_is_ready, 30.0, '/identifier/identify', group)
            probe.wait_until(lambda: statuses and statuses[-1].commands_accepted > 100, 30.0,
                             'the controller commanding the plant', group)
            future = client.call_async(IdentifyMinimalModel.Request(bag_path=str(bag),
                                                                    joint='lift'))
            probe.wait_until(future.done, 60.0, 'the identification', group)
            response = future.result()
            assert response.success, response.message
            assert response.model.gain > 0.0 and response.model.dead_time >= 0.0
            # The loop goes on after the fit: more commands, no watchdog trip.
            accepted = statuses[-1].commands_accepted
            probe.wait_until(lambda: statuses[-1].commands_accepted > accepted + 100, 30.0,
                             'commands after the identification', group)
            assert statuses[-1].watchdog_trips == 0
            assert group.stop(composed, signal.SIGINT) == 0
    finally:
        probe.close()


def test_every_node_named_is_a_class_of_its_module():
    # Read, not imported (importing all nine nodes costs seconds): the class is defined there.
    for name, (module, cls) in NODES.items():
        source = Path(importlib.util.find_spec(module).origin).read_text()
        assert f'\nclass {cls}(' in source, name


def test_bad_command_lines_are_refused_with_one_line():
    command = executable_command('hydraulic_scenarios', 'compose')
    for arguments, expected in ((['no_such_node'], "'no_such_node' is not a node"),
                                ([], 'no node given')):
        result = subprocess.run(command + arguments, capture_output=True, text=True,
                                timeout=60)
        assert result.returncode == 2
        assert result.stderr.strip().count('\n') == 0 and expected in result.stderr
    # A bad parameter of one node: the process refuses to start, naming it.
    result = subprocess.run(command + ['force_controller', '--ros-args', '-p',
                                       'strategy:=nonsense'],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and 'strategy' in result.stderr


def test_lockstep_results_are_bit_identical_separate_or_composed(tmp_path, monkeypatch,
                                                                separate_lockstep_run):
    scenario, separate = separate_lockstep_run      # (tests/process/conftest.py)
    monkeypatch.setenv(LAYOUT_VARIABLE, 'composed')
    composed = run_force_scenario(scenario, tmp_path / 'composed', progress=False)
    assert set(separate.exit_codes) == {'bag_recorder', 'force_controller', 'plant_sim'}
    assert composed.exit_codes == {'composed': 0}
    first, second = load_force_run(separate.bag_path), load_force_run(composed.bag_path)
    assert len(first['force_n']) == 301
    for key in ('time_s', 'force_n', 'valve_current_a', 'pressure_a_pa', 'command_current_a'):
        np.testing.assert_array_equal(first[key], second[key], err_msg=key)


def test_composed_realtime_answers_every_sample_within_its_step_by_a_call(tmp_path):
    """Composed, the plant hands each sample to the controller by a call and takes its command
    the same way (hydraulic_common.core.local_delivery): every sample is answered before the
    next step, whatever the machine's load, since no DDS hop or wake-up is left between them.
    The nodes drop the DDS copies of what they took (each command taken once), and a reader in
    another process still gets every sample and every command exactly once - with both streams
    made reliable through their standard QoS overrides (best effort by default in realtime,
    hydraulic_common.qos), which this also checks."""
    timing_path = tmp_path / 'timing.npz'
    reliable = 'qos_overrides./{}.publisher.reliability'   # of the resolved topic name
    arguments = (['plant_sim'] + ros_args({'mode': 'realtime', 'start_paused': True,
                                           'duration_s': 1.0,
                                           'timing_log_path': str(timing_path),
                                           reliable.format(ACTUATOR_STATE): 'reliable'})
                 + ['--', 'force_controller'] + ros_args({
                     'reference_force_n': 500.0, reliable.format(VALVE_COMMAND): 'reliable'}))
    probe = GraphProbe('compose_direct_probe', sim_time_topic=None)
    states: list[int] = []
    commands: list[int] = []
    probe.node.create_subscription(ActuatorState, ACTUATOR_STATE,
                                   lambda m: states.append(m.sequence), STREAM_SUBSCRIBER_QOS)
    probe.node.create_subscription(ValveCommand, VALVE_COMMAND,
                                   lambda m: commands.append(m.sensor_sequence),
                                   STREAM_SUBSCRIBER_QOS)
    try:
        with ProcessGroup(tmp_path / 'logs') as group:
            composed = group.start('composed', 'hydraulic_scenarios', 'compose', arguments)
            probe.wait_until(lambda: probe.publishers(VALVE_COMMAND) == {'force_controller'}
                             and len(probe.subscribers(ACTUATOR_STATE)) == 2, 30.0,
                             'the composed nodes and the probe matched', group)
            probe.spin_for(0.5)
            probe.call_trigger('/plant_sim/start', 30.0)
            probe.wait_until(timing_path.exists, 30.0, 'the plant to finish', group)
            probe.spin_for(1.0)             # what was sent last reaches the probe
            assert group.stop(composed, signal.SIGINT) == 0
    finally:
        probe.close()
    with np.load(timing_path) as log:
        published = np.unique(log['publish_sequence'])
        taken, taken_s = log['command_sequence'], log['command_s']
        step_index, step_s = log['step_index'], log['step_s']
    # Samples 0..1000 of 1 s at 1 kHz; a stall of the machine may make the plant give some up.
    assert published[-1] == 1000 and published.size > 500
    # Each published sample's command taken once (its DDS copy dropped), before the next step.
    assert np.array_equal(taken, published)
    first_taken = dict(zip(taken.tolist(), taken_s.tolist()))
    late = [k for k, at in zip(step_index.tolist(), step_s.tolist())
            if k in first_taken and not first_taken[k] <= at]
    assert late == []
    # Another process's reader: every sample and every answer once (and the final 0 after
    # the plant has gone, answering the last sample again).
    assert sorted(states) == published.tolist()
    assert sorted(commands[:-1]) == published.tolist() and commands[-1] == published[-1]
    log_text = (tmp_path / 'logs' / 'composed.log').read_text()
    assert f'{published.size} commands accepted ({published.size} taken by a call' in log_text


def test_dds_only_keeps_the_composed_loop_on_dds(tmp_path):
    """``compose --dds-only``: no direct delivery (the A/B of ``make bench``); the loop runs."""
    arguments = ['--dds-only', 'plant_sim'] + ros_args({'mode': 'realtime', 'duration_s': 0.5}) + [
        '--', 'force_controller'] + ros_args({'reference_force_n': 500.0})
    log_path = tmp_path / 'logs' / 'composed.log'
    with ProcessGroup(tmp_path / 'logs') as group:
        composed = group.start('composed', 'hydraulic_scenarios', 'compose', arguments)
        deadline = time.monotonic() + 60.0       # the controller runs on after the plant
        while 'stopped at step' not in log_path.read_text() and time.monotonic() < deadline:
            group.check_alive()
            time.sleep(0.1)
        assert group.stop(composed, signal.SIGINT) == 0
    log_text = log_path.read_text()
    assert 'stopped at step 500: ' in log_text and 'taken by a call' not in log_text
