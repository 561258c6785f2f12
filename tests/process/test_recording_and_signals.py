"""Recording survives Ctrl-C; every node exits cleanly on SIGINT/SIGTERM; the ros2 run layout."""

from __future__ import annotations

import configparser
import os
import signal
from pathlib import Path

import numpy as np
import pytest

from hydraulic_common.core.topics import ACTUATOR_STATE, PLANT_STATUS, recorded
from hydraulic_scenarios.launch_free import GraphProbe, ProcessGroup, executable_command, ros_args
from hydraulic_recording.bag import read_messages
from plant_parameters import EVERY_SAMPLE

REPO = Path(__file__).resolve().parents[2]
PYTHON_PACKAGES = ['hydraulic_models', 'hydraulic_common', 'hydraulic_plant_sim',
                   'hydraulic_controllers', 'stewart_observer', 'hydraulic_recording',
                   'hydraulic_identification', 'hydraulic_scenarios']


def console_scripts(package: str) -> list[str]:
    """The executables a package declares (its setup.py entry points, as installed)."""
    site = REPO / 'install' / package / 'lib'
    found = list(site.glob(f'python3.*/site-packages/{package}-*.egg-info/entry_points.txt'))
    if not found:
        return []
    parser = configparser.ConfigParser()
    parser.read(found[0])
    return list(parser['console_scripts']) if parser.has_section('console_scripts') else []


def test_every_executable_is_where_ros2_run_looks():
    executables = {package: console_scripts(package) for package in PYTHON_PACKAGES}
    # The executables the manual names, by package (``ros2 run <package> <executable>``).
    assert {package: sorted(names) for package, names in executables.items() if names} == {
        'hydraulic_plant_sim': ['plant_sim'],
        'hydraulic_controllers': ['crane_controller', 'force_controller', 'pwm_force_controller',
                                  'stewart_controller'],
        'stewart_observer': ['pose_observer'],
        'hydraulic_recording': ['bag_recorder', 'salvage_bag'],
        # bag_recorder and salvage_bag (hydraulic_recording's), excitation and identify_bag
        # (crane_excitation, crane_identify_bag): old names, aliases for one release
        'hydraulic_identification': ['bag_recorder', 'crane_excitation', 'crane_identify_bag',
                                     'excitation', 'force_excitation', 'identifier',
                                     'identify_bag', 'identify_force_bag', 'salvage_bag'],
        'hydraulic_scenarios': ['compose', 'crane_scenario', 'crane_study',
                                'force_identification', 'force_scenario', 'pwm_scenario',
                                'reproduce',
                                'stewart_scenario'],
    }
    for package, names in executables.items():
        marker = REPO / 'install' / package / 'share' / 'ament_index' / 'resource_index' / \
            'packages' / package
        assert marker.is_file(), f'{package} is not in the ament index'
        for name in names:
            path = REPO / 'install' / package / 'lib' / package / name
            assert os.access(path, os.X_OK), f'{path} missing or not executable'
            if not __import__('shutil').which('ros2'):
                assert executable_command(package, name) == [str(path)]


def _record_realtime_plant(tmp_path: Path, storage: str, stop_signal: int):
    bag = tmp_path / f'bag_{storage}'
    probe = GraphProbe()
    try:
        with ProcessGroup(tmp_path / 'logs') as group:
            recorder = group.start('bag_recorder', 'hydraulic_recording', 'bag_recorder',
                                   ros_args({'topics': [recorded(ACTUATOR_STATE),
                                                        recorded(PLANT_STATUS)],
                                             'output_path': str(bag), 'storage': storage}))
            plant = group.start('plant_sim', 'hydraulic_plant_sim', 'plant_sim',
                                ros_args(EVERY_SAMPLE))
            probe.wait_until(probe.latched_flag('/bag_recorder/ready'), 60.0,
                             'the recorder to be ready', group)
            probe.spin_for(1.0)  # about 1000 samples recorded
            assert group.stop(recorder, stop_signal) == 0, recorder.log_tail()
            assert group.stop(plant, signal.SIGINT) == 0, plant.log_tail()
            log = recorder.log_path.read_text()
    finally:
        probe.close()
    return bag, log


def _assert_complete(bag: Path, log: str) -> None:
    """A closed bag holding an unbroken run of samples, as many as the recorder says it got."""
    assert (bag / 'metadata.yaml').is_file()
    messages = read_messages(bag, [recorded(ACTUATOR_STATE)])[recorded(ACTUATOR_STATE)]
    sequences = np.array([message.sequence for _, message in messages])
    assert len(sequences) > 200
    # Nothing lost between the first and the last recorded sample, and the recorder's own
    # count agrees with what the bag holds.
    assert np.array_equal(sequences, np.arange(sequences[0], sequences[0] + len(sequences)))
    assert f'/actuator_state [hydraulic_interfaces/msg/ActuatorState]: received ' \
           f'{len(sequences)}, written {len(sequences)}' in log


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_ctrl_c_during_recording_leaves_a_complete_bag(tmp_path, storage):
    _assert_complete(*_record_realtime_plant(tmp_path, storage, signal.SIGINT))


def test_sigterm_during_recording_leaves_a_complete_bag(tmp_path):
    _assert_complete(*_record_realtime_plant(tmp_path, 'mcap', signal.SIGTERM))


@pytest.mark.parametrize('stop_signal', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_nodes_exit_with_zero_on_sigint_and_sigterm(tmp_path, stop_signal):
    # Both started at once (one start-up wait instead of two), each alone: the controller in a
    # namespace of its own, where no plant publishes.
    nodes = {'plant_sim': ('hydraulic_plant_sim', {}),
             'force_controller': ('hydraulic_controllers', {'__ns': '/alone'})}
    probe = GraphProbe()
    try:
        with ProcessGroup(tmp_path / 'logs') as group:
            started = {executable: group.start(executable, package, executable,
                                               ros_args({}, remappings))
                       for executable, (package, remappings) in nodes.items()}
            probe.wait_until(lambda: set(nodes) <= set(probe.node.get_node_names()), 60.0,
                             'plant_sim and force_controller to appear', group)
            codes = {executable: group.stop(node, stop_signal)
                     for executable, node in started.items()}
            assert codes == dict.fromkeys(nodes, 0), \
                '\n'.join(node.log_tail() for node in started.values())
    finally:
        probe.close()


@pytest.mark.parametrize('package, executable', [
    ('hydraulic_plant_sim', 'plant_sim'),
    ('hydraulic_controllers', 'force_controller'),
    ('hydraulic_recording', 'bag_recorder'),
])
def test_installed_params_file_is_accepted(tmp_path, package, executable):
    params = REPO / 'install' / package / 'share' / package / 'config' / f'{executable}.yaml'
    assert params.is_file()
    arguments = ['--ros-args', '--params-file', str(params)]
    if executable == 'bag_recorder':
        arguments += ['-p', f'output_path:={tmp_path / "bag"}']
    probe = GraphProbe()
    try:
        with ProcessGroup(tmp_path / 'logs') as group:
            node = group.start(executable, package, executable, arguments)
            probe.wait_until(lambda: executable in probe.node.get_node_names(), 60.0,
                             f'{executable} to appear', group)
            assert group.stop(node, signal.SIGINT) == 0, node.log_tail()
    finally:
        probe.close()
