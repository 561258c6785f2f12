"""``ros2 bag record`` of the pip-only subset as a user calls it: it records a running plant's
samples with bag_recorder, under the node name rosbag2 gives its recorder, and Ctrl-C (SIGINT
to the terminal's process group) leaves a complete bag and exit code 0. The options' mapping
is tests/core/test_ros2_subset_bag_record.py."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest

from hydraulic_recording.bag import read_bag
from hydraulic_scenarios.launch_free import GraphProbe, ProcessGroup, child_environment, ros_args
from plant_parameters import EVERY_SAMPLE

ROS2 = shutil.which('ros2')
TOPIC = '/actuator_state'

pytestmark = pytest.mark.skipif(
    ROS2 is None or 'ros2_subset' not in Path(ROS2).read_text(errors='replace'),
    reason='the pip-only ros2 subset is installed in wheel mode only (scripts/setup_venv.sh)')


def test_record_of_a_running_plant_then_ctrl_c_leaves_a_complete_bag(tmp_path) -> None:
    out = tmp_path / 'recorded'
    probe = GraphProbe()
    try:
        with ProcessGroup(tmp_path / 'logs') as group:
            group.start('plant_sim', 'hydraulic_plant_sim', 'plant_sim', ros_args(EVERY_SAMPLE))
            log = open(tmp_path / 'record.log', 'w')
            record = subprocess.Popen([ROS2, 'bag', 'record', TOPIC, '-o', str(out), '-s',
                                       'sqlite3'], stdout=log, stderr=subprocess.STDOUT,
                                      env=child_environment(), start_new_session=True)
            try:
                probe.wait_until(probe.latched_flag('/rosbag2_recorder/ready'), 60.0,
                                 'the recorder under rosbag2\'s node name to be ready', group)
                probe.spin_for(1.0)
                os.killpg(record.pid, signal.SIGINT)      # Ctrl-C at the terminal
                assert record.wait(30.0) == 0, (tmp_path / 'record.log').read_text()
            finally:
                if record.poll() is None:
                    os.killpg(record.pid, signal.SIGKILL)
                    record.wait()
                log.close()
    finally:
        probe.close()
    sequences = np.array([m.sequence for m in read_bag(out, [TOPIC]).messages[TOPIC]])
    assert len(sequences) > 100
    assert np.array_equal(sequences, np.arange(sequences[0], sequences[0] + len(sequences)))
    assert (out / 'metadata.yaml').is_file() and list(out.glob('*.db3'))
