"""compose's command line (no ROS): which node gets which arguments."""

from __future__ import annotations

import pytest

from hydraulic_scenarios.compose import ComposedNode, parse_command_line
from hydraulic_scenarios.launch_free import (LAYOUT_VARIABLE, LaunchError, NodeSpec,
                                             compose_arguments, scenario_layout)


def test_each_node_gets_the_ros_args_after_it_and_only_those():
    words = ['plant_sim', '--ros-args', '-p', 'mode:=lockstep', '-r', '__ns:=/a', '--',
             'force_controller', 'bag_recorder', '--ros-args', '--params-file', 'x.yaml']
    assert parse_command_line(words) == [
        ComposedNode('plant_sim', ('--ros-args', '-p', 'mode:=lockstep', '-r', '__ns:=/a')),
        ComposedNode('force_controller', ()),
        ComposedNode('bag_recorder', ('--ros-args', '--params-file', 'x.yaml'))]


def test_the_same_node_twice_and_a_trailing_separator():
    words = ['force_controller', '--', 'force_controller', '--ros-args', '-r',
             '__node:=b', '--']
    assert [n.ros_args for n in parse_command_line(words)] == [
        (), ('--ros-args', '-r', '__node:=b')]


@pytest.mark.parametrize('words, message', [
    ([], 'no node given'),
    (['plant'], "'plant' is not a node"),
    (['plant_sim', '-p', 'mode:=lockstep'], 'start with --ros-args'),
])
def test_bad_command_lines_name_the_culprit(words, message):
    with pytest.raises(ValueError, match=message):
        parse_command_line(words)


def test_the_runner_writes_a_command_line_compose_reads_back():
    specs = [(NodeSpec('plant_sim_x', 'hydraulic_plant_sim', 'plant_sim', {'mode': 'lockstep'}),
              ['--ros-args', '-p', 'mode:=lockstep']),
             (NodeSpec('c', 'hydraulic_controllers', 'force_controller'), ['--ros-args'])]
    nodes = parse_command_line(compose_arguments(specs))
    assert [(n.name, n.ros_args) for n in nodes] == [
        ('plant_sim', ('--ros-args', '-p', 'mode:=lockstep')),
        ('force_controller', ('--ros-args',))]


def test_layout_comes_from_the_environment():
    assert scenario_layout({}) == 'separate'
    assert scenario_layout({LAYOUT_VARIABLE: 'composed'}) == 'composed'
    with pytest.raises(LaunchError, match='not one of'):
        scenario_layout({LAYOUT_VARIABLE: 'both'})


def test_an_old_node_name_loads_the_new_node_under_its_old_name():
    nodes = parse_command_line(['excitation', '--ros-args', '-p', 'amplitude:=0.5', '--',
                                'excitation', '--ros-args', '-r', '__node:=other'])
    assert nodes == [
        ComposedNode('crane_excitation', ('--ros-args', '-p', 'amplitude:=0.5', '--ros-args',
                                          '-r', '__node:=excitation'), old_name='excitation'),
        ComposedNode('crane_excitation', ('--ros-args', '-r', '__node:=other'),
                     old_name='excitation')]
