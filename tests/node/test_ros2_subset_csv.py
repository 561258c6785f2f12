"""``ros2 topic echo --csv``'s line (tools/ros2_subset ``message_to_csv``) for messages with
nested messages, sequences, fixed arrays and strings, and its truncation and ``--no-*`` forms,
in rosidl_runtime_py's format."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'tools' / 'ros2_subset'))

from ros2_subset.messages import message_to_csv  # noqa: E402

from hydraulic_interfaces.msg import ControllerStatus, StewartSensors  # noqa: E402


def _status() -> ControllerStatus:
    status = ControllerStatus(sensor_sequence=7, strategy='force_feedback', state='running',
                              reference=[500.0, 1.5], command=[0.25])
    status.header.stamp.sec, status.header.stamp.nanosec = 3, 40
    status.header.frame_id = 'rod'
    return status


def test_every_field_in_msg_order_nested_ones_flattened():
    assert message_to_csv(_status()) == (
        '3,40,rod,7,force_feedback,running,500.0,1.5,,,0.25,0,0,0')


def test_fixed_arrays_are_flattened_and_long_values_truncated():
    sensors = StewartSensors(leg_length=np.arange(6.0), limits_active=np.full(6, 2, np.uint16))
    cells = message_to_csv(sensors).split(',')
    assert cells[4:10] == ['0.0', '1.0', '2.0', '3.0', '4.0', '5.0']
    assert cells[-6:] == ['2'] * 6
    short = message_to_csv(sensors, truncate_length=2).split(',')
    assert short[4:7] == ['0.0', '1.0', '...']
    assert message_to_csv(_status(), truncate_length=3).split(',')[4:6] == ['for...', 'run...']


def test_no_arr_and_no_str_abbreviate_as_rosidl_runtime_py():
    line = message_to_csv(_status(), no_arr=True, no_str=True)
    assert line == ('3,40,<string length: <3>>,7,<string length: <14>>,<string length: <7>>,'
                    '<sequence type: double, length: 2>,<sequence type: double, length: 0>,'
                    '<sequence type: double, length: 0>,<sequence type: double, length: 1>,'
                    '0,0,0')
    assert '<array type: double[6]>' in message_to_csv(StewartSensors(), no_arr=True)
