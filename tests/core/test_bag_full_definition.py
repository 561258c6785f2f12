"""The message definition a bag stores, as rosbag2 (Jazzy) writes it: the type's ``.msg`` text
with its comments, then every type it uses once, depth first in sorted order, each after a
line of 80 ``=`` and ``MSG: pkg/Name``."""

from __future__ import annotations

import pytest

from hydraulic_recording.bag import BagError, full_definition
from hydraulic_recording.bag.message_types import DEFINITION_DELIMITER as BAR

FILES = {
    ('rig', 'Sample'): ('# A sample.\nstd_msgs/Header header  # stamp: sample time\n'
                        'float64 force   # [N]\nuint16 LIMIT=1\nPose pose\nPose[2] corners\n'
                        'geometry/Point[] path\nstring<=8 name\n'),
    ('rig', 'Pose'): 'geometry/Point position\nfloat64 yaw  # [rad]\n',
    ('geometry', 'Point'): 'float64 x\nfloat64 y\n',
    ('std_msgs', 'Header'): 'builtin_interfaces/Time stamp\nstring frame_id\n',
    ('builtin_interfaces', 'Time'): 'int32 sec\nuint32 nanosec\n',
}


def _read(package: str, name: str) -> str:
    try:
        return FILES[(package, name)]
    except KeyError:
        raise FileNotFoundError(f'{package}/msg/{name}.msg') from None


def test_the_text_comes_first_then_each_used_type_once_depth_first_sorted():
    text = full_definition('rig/msg/Sample', _read)
    assert text == (
        FILES[('rig', 'Sample')]
        # sorted: geometry/Point, rig/Pose (relative "Pose"), std_msgs/Header
        + '\n' + BAR + 'MSG: geometry/Point\n' + FILES[('geometry', 'Point')]
        + '\n' + BAR + 'MSG: rig/Pose\n' + FILES[('rig', 'Pose')]
        + '\n' + BAR + 'MSG: std_msgs/Header\n' + FILES[('std_msgs', 'Header')]
        + '\n' + BAR + 'MSG: builtin_interfaces/Time\n' + FILES[('builtin_interfaces', 'Time')])
    assert '# stamp: sample time' in text and '# [rad]' in text


def test_a_type_without_a_msg_file_is_a_bag_error():
    with pytest.raises(BagError, match='no message definition for rig/msg/Missing'):
        full_definition('rig/msg/Missing', _read)
    FILES[('rig', 'Broken')] = 'rig/Missing part\n'
    try:
        with pytest.raises(BagError, match='rig/msg/Missing'):
            full_definition('rig/msg/Broken', _read)
    finally:
        del FILES[('rig', 'Broken')]
