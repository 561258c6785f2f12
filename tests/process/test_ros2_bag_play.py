"""``ros2 bag play`` of the pip-only subset (tools/ros2_subset) as a user calls it.

A shipped bag (bags/force_feedback_lockstep, recorded from a lockstep run) is replayed with
``--clock`` into a lockstep graph without a plant: ``force_controller`` and ``bag_recorder``
on simulated time (``use_sim_time``). The recorder records the replayed ``/actuator_state``
again and the controller's answers: the new bag must hold every sample of the old one, byte
for byte and in order, stamped with the player's /clock (the bag's own time, 0..4 s), and one
``/valve_command`` answering nearly each of them - the bag drove the controller.

Deterministic: the recorder subscribes (reliable, transient local) before the player starts -
a publisher of the test's own probe makes it subscribe and report ``~/ready`` - and the
player's ``--delay`` gives its publisher time to match that existing reader; the player
keeps all it sent, latched (``--qos-profile-overrides-path``: ``keep_all``,
``transient_local``, where rosbag2's adapted offer keeps 10, volatile), so that whatever a
loaded machine drops is resent and a match later than the delay still gets everything;
``--wait-for-all-acked`` keeps the player until the recorder has acknowledged every message,
and the recorder is stopped once it has taken them all. No assertion is on wall-clock
speed. The options, their checks and the playback loop are
tested without ROS in tests/core/test_ros2_subset_bag_play.py.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
from pathlib import Path

import pytest

from hydraulic_recording.bag.layout import COUNTS_FILE
from hydraulic_scenarios.launch_free import GraphProbe, ProcessGroup, child_environment, ros_args

REPO = Path(__file__).resolve().parents[2]
ROS2 = shutil.which('ros2')
BAG = REPO / 'bags' / 'force_feedback_lockstep'
TOPIC = '/actuator_state'
COMMANDS = '/valve_command'
CALL_TIMEOUT_S = 120.0

pytestmark = pytest.mark.skipif(
    ROS2 is None or 'ros2_subset' not in Path(ROS2).read_text(errors='replace'),
    reason='the pip-only ros2 subset is installed in wheel mode only (scripts/setup_venv.sh)')


def ros2(*args: str, timeout_s: float = CALL_TIMEOUT_S) -> subprocess.CompletedProcess:
    return subprocess.run([ROS2, *args], capture_output=True, text=True, timeout=timeout_s,
                          env=child_environment(), cwd=REPO)


def raw_messages(bag: Path, topic: str) -> list[tuple[int, bytes]]:
    from rosbags.rosbag2 import Reader

    with Reader(bag) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        return [(timestamp, bytes(data))
                for _, timestamp, data in reader.messages(connections=connections)]


def received(bag: Path, topic: str = TOPIC) -> int:
    try:
        counts = json.loads((bag / COUNTS_FILE).read_text())
    except (OSError, ValueError):
        return 0
    return counts['topics'].get(topic, {}).get('received', 0)


def test_replay_drives_a_controller_and_a_recorder_gets_every_sample_unchanged(
        tmp_path) -> None:
    from hydraulic_interfaces.msg import ActuatorState
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    original = raw_messages(BAG, TOPIC)
    assert len(original) == 4001            # bags/index.json: samples
    out = tmp_path / 'replayed'
    # rosbag2's adapted offer (reliable, volatile, the last 10 samples) loses samples on a
    # loaded machine: a datagram dropped at 2 kHz is gone from the writer's history before
    # the reader's NACK comes, and a match later than the --delay loses the start (2.75 s
    # after the player's start once, at nice 19 beside a full test run). Keeping all, latched:
    # every loss is resent, and a late match still gets every message.
    overrides = tmp_path / 'qos.yaml'
    overrides.write_text(f'{TOPIC}:\n  history: keep_all\n  reliability: reliable\n'
                         '  durability: transient_local\n')
    probe = GraphProbe('bag_play_probe', sim_time_topic=None)
    try:
        with ProcessGroup(tmp_path / 'logs') as group:
            recorder = group.start('bag_recorder', 'hydraulic_recording', 'bag_recorder',
                                   ros_args({'topics': [TOPIC, COMMANDS],
                                             'output_path': str(out), 'use_sim_time': True}))
            # The player's /clock (100 Hz, twice the bag's speed) trails the samples by up to
            # 20 ms of bag time: more than the guard's default tolerances, which are for a
            # plant's clock - wider ones here, so that every sample is admitted.
            controller = group.start('force_controller', 'hydraulic_controllers',
                                     'force_controller',
                                     ros_args({'use_sim_time': True,
                                               'stamp_tolerance_s': 1.0,
                                               'sensor_timeout_s': 1.0}))
            # The recorder subscribes once the topic has a publisher: this one, with the
            # player's offer (reliable, transient local), so that it is ready before the play
            # and subscribed latched (it takes the player's history when it matches).
            probe.node.create_publisher(ActuatorState, TOPIC, QoSProfile(
                depth=10, reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL))
            probe.wait_until(probe.latched_flag('/bag_recorder/ready'), 60.0,
                             'the recorder to be ready', group)
            played = ros2('bag', 'play', str(BAG), '--topics', TOPIC, '--clock', '100',
                          '--rate', '2', '--delay', '5', '--wait-for-all-acked', '10000',
                          '--qos-profile-overrides-path', str(overrides),
                          '--disable-keyboard-controls')
            # Every message is acknowledged, so in the recorder's reader: wait until it has
            # taken them all (its counts sidecar, rewritten at each flush) - a recorder
            # behind a loaded machine may need a while - then stop it.
            probe.wait_until(lambda: received(out) >= len(original), 60.0,
                             'the recorder to take every replayed sample', group)
            assert group.stop(controller, signal.SIGINT) == 0, controller.log_tail()
            assert group.stop(recorder, signal.SIGINT) == 0, recorder.log_tail()
            log = recorder.log_path.read_text()
    finally:
        probe.close()
    assert played.returncode == 0, played
    assert played.stdout == ''
    lines = [line.split(']: ', 1)[1] for line in played.stderr.splitlines()]
    assert lines == ['Set rate to 2', f'Overriding QoS profile for topic {TOPIC}',
                     'Playback until timestamp: -1', 'Sleep 5000000000 ns'], played.stderr
    replayed = raw_messages(out, TOPIC)
    assert f'{TOPIC} [hydraulic_interfaces/msg/ActuatorState]: received 4001, written 4001' \
        in log, log
    # every sample, in order, its serialised bytes unchanged
    assert len(replayed) == len(original)
    assert [data for _, data in replayed] == [data for _, data in original]
    # received on the player's /clock - the bag's time from 0 s, never going back - not on
    # the wall clock (the /clock runs on while the player waits for the acknowledgements,
    # as rosbag2's, so a late reception may be stamped after the bag's 4 s)
    stamps = [stamp for stamp, _ in replayed]
    assert stamps == sorted(stamps)
    assert 0 < stamps[-1] < 3600 * 10**9, (stamps[0], stamps[-1])
    # The controller answered the replayed samples: a control loop's reader keeps the newest
    # 5 (control_subscriber_qos), so a player that does not wait for answers, at 2 kHz, can
    # overtake it in a slow callback and those samples go unanswered - nothing else may. The
    # 5-s --delay is for its match with the player: a sample sent before it is not answered
    # (once, at 2 s, the first 1808 were not).
    from hydraulic_recording.bag import read_bag

    sequences = [m.sequence for m in read_bag(BAG, [TOPIC]).messages[TOPIC]]
    commands = read_bag(out, [COMMANDS]).messages[COMMANDS]
    # in order, each once; after the last answer only zero commands repeating its number (the
    # guard's once the /clock has run on 1 s past the bag's end, and the node's at its stop)
    answers = list(commands)
    while len(answers) > 1 and answers[-1].sensor_sequence == answers[-2].sensor_sequence:
        assert list(answers.pop().current) == [0.0]
    answered = [c.sensor_sequence for c in answers]
    assert answered == sorted(set(answered)) and set(answered) <= set(sequences)
    assert f'answered {len(answered)} samples' in controller.log_tail(), controller.log_tail()
    assert len(answered) >= 0.9 * len(sequences), (len(answered), len(sequences))
    assert all(len(c.current) == 1 and math.isfinite(c.current[0]) for c in commands)
    assert any(c.current[0] != 0.0 for c in commands)       # it controlled, not only held


def test_ctrl_c_stops_a_looping_play_with_exit_code_0() -> None:
    player = subprocess.Popen([ROS2, 'bag', 'play', str(BAG), '--loop', '--clock'],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env=child_environment(), cwd=REPO, start_new_session=True)
    try:
        seen = ''
        while 'Playback until timestamp' not in seen:       # playing
            line = player.stderr.readline()
            assert line, seen
            seen += line
        os.killpg(player.pid, signal.SIGINT)
        _, rest = player.communicate(timeout=60)
    finally:
        if player.poll() is None:
            os.killpg(player.pid, signal.SIGKILL)
            player.wait()
    assert player.returncode == 0, seen + rest
    assert rest.rstrip().endswith('Stopping playback.'), rest
    assert 'Traceback' not in rest


@pytest.mark.parametrize(('arguments', 'line'), [
    (['no_such_bag'], 'Bag path no_such_bag does not exist.'),
    ([str(BAG), '--rate', '0'], 'argument -r/--rate: 0 is not in the valid range (> 0.0)'),
    ([str(BAG), '--topics', '/nope'], 'topic /nope not in the bag (it has /actuator_state, '
                                      '/force_controller/status, /plant_status, '
                                      '/valve_command)'),
])
def test_bad_input_is_one_line_and_exit_code_1(arguments, line) -> None:
    result = ros2('bag', 'play', *arguments)
    assert (result.returncode, result.stdout, result.stderr) == (1, '', line + '\n'), result
