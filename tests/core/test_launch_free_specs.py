"""launch_free without ROS: node command lines and the exit-code verdict of a scenario run."""

from __future__ import annotations

from pathlib import Path

import pytest

from hydraulic_common.core.topics import VALVE_COMMAND
from hydraulic_scenarios.launch_free import LaunchError, NodeSpec, check_exit_codes, ros_args


class RecordingGroup:
    """Stands in for ProcessGroup: keeps what would have been started."""

    def __init__(self) -> None:
        self.started: list[tuple] = []

    def start(self, name, package, executable, arguments):
        self.started.append((name, package, executable, list(arguments)))
        return name


def test_node_parameters_sit_over_the_defaults_and_under_the_overrides():
    spec = NodeSpec('plant_sim_excite', 'hydraulic_plant_sim', 'plant_sim',
                    {'model': 'crane_joint', 'use_sim_time': False, 'mode': 'realtime'},
                    {VALVE_COMMAND: '/other'})
    group = RecordingGroup()
    spec.start(group, defaults={'use_sim_time': True, 'sample_rate_hz': 1000.0},
               overrides={'mode': 'lockstep', 'duration_s': 2.5})
    name, package, executable, arguments = group.started[0]
    assert (name, package, executable) == ('plant_sim_excite', 'hydraulic_plant_sim',
                                           'plant_sim')
    assert arguments == ros_args({'use_sim_time': False, 'sample_rate_hz': 1000.0,
                                  'model': 'crane_joint', 'mode': 'lockstep',
                                  'duration_s': 2.5}, {VALVE_COMMAND: '/other'})
    assert arguments[:1] == ['--ros-args'] and '-r' in arguments
    assert 'mode:=\'lockstep\'' in arguments and 'use_sim_time:=false' in arguments


def test_all_zero_exit_codes_pass():
    check_exit_codes({'bag_recorder': 0, 'plant_sim': 0}, Path('logs'))


def test_every_bad_exit_code_is_named_and_a_signal_is_spelled_out():
    with pytest.raises(LaunchError) as raised:
        check_exit_codes({'bag_recorder': 0, 'force_controller': 2, 'plant_sim': -9},
                         Path('out/logs'))
    assert str(raised.value) == ("nodes exited with errors {'force_controller': 2, "
                                 "'plant_sim': -9} (force_controller exited with 2, plant_sim "
                                 "was killed by SIGKILL (-9)); logs in out/logs")
