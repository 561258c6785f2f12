"""``ros2 bag record`` of the pip-only subset without ROS: rosbag2's options as bag_recorder's
arguments, and the refusals (one line, exit code 1). The recording itself is
tests/process/test_ros2_bag_record.py.

The subset is imported from its source tree (tools/ros2_subset), not from the venv's copy.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pytest

SUBSET = Path(__file__).resolve().parents[2] / 'tools' / 'ros2_subset'
sys.path.insert(0, str(SUBSET))

from ros2_subset import cli  # noqa: E402
from ros2_subset.bag_record import default_output, recorder_arguments  # noqa: E402

NOW_S = time.mktime((2026, 12, 24, 14, 5, 9, 0, 0, -1))


def parse(*words: str):
    return cli.command_parser('bag').parse_args(['record', *words])


def test_topics_output_storage_and_sim_time_become_the_recorder_s_parameters(tmp_path):
    out = tmp_path / 'run1'
    words = recorder_arguments(parse('/a', '/b', '--topics', '/c', '/a', '-o', str(out), '-s',
                                     'sqlite3', '--use-sim-time'), NOW_S)
    assert words == ['--ros-args', '-p', 'topics:=["/a", "/b", "/c"]',
                     '-p', f'output_path:="{out}"', '-p', 'storage:=sqlite3',
                     '-r', '__node:=rosbag2_recorder', '-p', 'use_sim_time:=true']


def test_without_output_the_bag_is_named_as_rosbag2_names_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert default_output(NOW_S) == 'rosbag2_2026_12_24-14_05_09'
    words = recorder_arguments(parse('/a', '--node-name', 'rec'), NOW_S)
    assert words[3:7] == ['-p', 'output_path:="rosbag2_2026_12_24-14_05_09"', '-p',
                          'storage:=mcap']
    assert words[-1] == '__node:=rec'


@pytest.mark.parametrize('words, message', [
    ((), 'Need to specify at least one topic to record'),
    (('-a',), 'ros2 bag record -a: not provided by this pip-only subset; use a ROS 2 install '
              'from apt (bag_recorder records the topics it is given: name them)'),
])
def test_nothing_to_record_and_all_are_refused_in_one_line(words, message):
    refusal = recorder_arguments(parse(*words), NOW_S)
    assert isinstance(refusal, str) and refusal.startswith(message) and '\n' not in refusal


def test_an_existing_output_is_refused_as_rosbag2_does(tmp_path):
    assert recorder_arguments(parse('/a', '-o', str(tmp_path)), NOW_S) == \
        f"Output folder '{tmp_path}' already exists."


def test_a_storage_other_than_mcap_or_sqlite3_is_an_argparse_error(capsys):
    with pytest.raises(SystemExit) as stop:
        parse('/a', '-s', 'rosbag_v2')
    assert stop.value.code == 2 and "invalid choice: 'rosbag_v2'" in capsys.readouterr().err
