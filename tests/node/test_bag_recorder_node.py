"""bag_recorder in-process: a latched topic's message and a stream's samples published before
the recorder started are in the bag, each once (transient-local subscription), and each topic's
publishers' QoS is recorded; its start-up imports only the writing side."""

from __future__ import annotations

import json
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path

from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from ruamel.yaml import YAML
from std_msgs.msg import String

from hydraulic_common.qos import LATCHED_QOS, READER_HISTORY, STREAM_PUBLISHER_QOS
from hydraulic_recording.bag_recorder_node import BagRecorderNode, request_qos
from hydraulic_recording.bag import read_bag

LATCHED = '/recorder_test/design'
STREAM = '/recorder_test/stream'
EARLY_SAMPLES = 300


@contextmanager
def _recording(ros_executor, ros_context, publisher_node, bag: Path, topics: list[str]):
    """A BagRecorderNode of ``topics`` into ``bag`` beside ``publisher_node``, both on
    ``ros_executor``; both gone afterwards (the test calls ``on_shutdown`` itself)."""
    recorder = BagRecorderNode(context=ros_context, parameter_overrides=[
        Parameter('output_path', value=str(bag)), Parameter('topics', value=topics)])
    ros_executor.add_node(publisher_node)
    ros_executor.add_node(recorder)
    try:
        yield recorder
    finally:
        ros_executor.remove_node(recorder)
        ros_executor.remove_node(publisher_node)
        recorder.destroy_node()
        publisher_node.destroy_node()


def _offered(bag: Path) -> dict[str, list[dict]]:
    info = YAML(typ='safe').load((bag / 'metadata.yaml').read_text())
    return {t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles']
            for t in info['rosbag2_bagfile_information']['topics_with_message_count']}


def test_messages_from_before_the_start_are_recorded_once_with_their_qos(
        ros_context, ros_executor, spin_until, tmp_path):
    import rclpy

    publisher_node = rclpy.create_node('recorder_test_publisher', context=ros_context)
    latched = publisher_node.create_publisher(String, LATCHED, LATCHED_QOS)
    stream = publisher_node.create_publisher(String, STREAM, STREAM_PUBLISHER_QOS)
    latched.publish(String(data='design 1'))     # before the recorder exists
    # A stream publisher that started before the recorder matched it (a controller restarted
    # during a recording): its samples from before are in the bag too, in order and once.
    early = [f'sample {i}' for i in range(EARLY_SAMPLES)]
    for text in early:
        stream.publish(String(data=text))
    bag = tmp_path / 'bag'
    with _recording(ros_executor, ros_context, publisher_node, bag, [LATCHED, STREAM]) as recorder:
        assert spin_until(lambda: recorder._ready), 'recorder not ready'
        durability = {sub.topic_name: sub.qos_profile.durability
                      for sub in recorder._recordings}
        assert durability == {LATCHED: DurabilityPolicy.TRANSIENT_LOCAL,
                              STREAM: DurabilityPolicy.TRANSIENT_LOCAL}
        stream.publish(String(data='sample last'))
        assert spin_until(lambda: [c.written for c in recorder._sink.counts]
                          == [1, EARLY_SAMPLES + 1]), \
            [(c.topic, c.written) for c in recorder._sink.counts]
        recorder.on_shutdown()
    messages = read_bag(bag, [LATCHED, STREAM]).messages
    assert [m.data for m in messages[LATCHED]] == ['design 1']
    assert [m.data for m in messages[STREAM]] == [*early, 'sample last']
    offered = _offered(bag)
    assert [(q['reliability'], q['durability']) for q in offered[LATCHED]] == [
        ('reliable', 'transient_local')]
    assert [(q['reliability'], q['durability']) for q in offered[STREAM]] == [
        ('reliable', 'transient_local')]


def test_the_bag_stores_each_type_s_msg_text_with_its_comments_as_rosbag2(
        ros_context, ros_executor, spin_until, tmp_path):
    import rclpy
    from ament_index_python.packages import get_package_share_directory
    from mcap.reader import make_reader

    from hydraulic_interfaces.msg import ValveCommand
    from hydraulic_recording.bag import full_definition

    def read_msg(package: str, name: str) -> str:
        return (Path(get_package_share_directory(package)) / 'msg' / f'{name}.msg').read_text()

    publisher_node = rclpy.create_node('recorder_test_publisher', context=ros_context)
    commands = publisher_node.create_publisher(ValveCommand, STREAM, STREAM_PUBLISHER_QOS)
    bag = tmp_path / 'bag'
    with _recording(ros_executor, ros_context, publisher_node, bag, [STREAM]) as recorder:
        assert spin_until(lambda: recorder._ready), 'recorder not ready'
        commands.publish(ValveCommand(current=[0.5]))
        assert spin_until(lambda: recorder._sink.counts[0].written == 1)
        recorder.on_shutdown()
    [storage] = bag.glob('*.mcap')
    with storage.open('rb') as stream:
        schemas = {s.name: s for s in make_reader(stream).get_summary().schemas.values()}
    schema = schemas['hydraulic_interfaces/msg/ValveCommand']
    assert schema.encoding == 'ros2msg'
    text = schema.data.decode()
    assert text == full_definition('hydraulic_interfaces/msg/ValveCommand', read_msg)
    assert text.startswith(read_msg('hydraulic_interfaces', 'ValveCommand'))
    assert '# per-valve drive current in `unit` ([A] or [1])' in text
    assert '\nMSG: std_msgs/Header\n' in text and '\nMSG: builtin_interfaces/Time\n' in text
    assert [m.current[0] for m in read_bag(bag, [STREAM]).messages[STREAM]] == [0.5]


def test_the_request_matches_every_publisher_as_ros2_bag_record_does():
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    volatile = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                          durability=DurabilityPolicy.VOLATILE)
    only_latched = request_qos([latched, latched])
    assert (only_latched.reliability, only_latched.durability) == (
        ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)
    mixed = request_qos([latched, volatile])
    assert (mixed.reliability, mixed.durability) == (ReliabilityPolicy.BEST_EFFORT,
                                                     DurabilityPolicy.VOLATILE)
    assert mixed.depth == only_latched.depth == READER_HISTORY


def test_a_stop_drains_what_waits_in_the_readers_after_a_quiet_spell(
        ros_context, ros_executor, spin_until, tmp_path):
    """A recorder far behind (a loaded machine) holds samples in its readers' caches when it is
    asked to stop, possibly long after it last took one: the drain must take them all."""
    import time

    import rclpy

    publisher_node = rclpy.create_node('recorder_drain_publisher', context=ros_context)
    stream = publisher_node.create_publisher(String, STREAM, STREAM_PUBLISHER_QOS)
    bag = tmp_path / 'bag'
    with _recording(ros_executor, ros_context, publisher_node, bag, [STREAM]) as recorder:
        assert spin_until(lambda: recorder._ready), 'recorder not ready'
        for number in range(50):
            stream.publish(String(data=f'sample {number}'))
        assert stream.wait_for_all_acked(rclpy.duration.Duration(seconds=5.0))
        time.sleep(0.3)                 # longer than the 0.2 s quiet spell, nothing taken
        deadline = time.monotonic() + recorder.drain_limit_s
        while recorder.still_receiving() and time.monotonic() < deadline:
            ros_executor.spin_once(timeout_sec=0.01)      # as run_node drains after a stop
        recorder.on_shutdown()
    messages = read_bag(bag, [STREAM]).messages
    assert [m.data for m in messages[STREAM]] == [f'sample {n}' for n in range(50)]


def test_a_stop_beside_a_live_stamped_stream_takes_the_backlog_and_ends(
        ros_context, ros_executor, spin_until, tmp_path):
    """A plant that runs on after the recorder's stop: its samples never go quiet, so the quiet
    rule alone would drain until ``drain_limit_s``. The first one stamped after the stop ends
    the topic's drain; everything published before it is in the bag."""
    import rclpy

    from hydraulic_interfaces.msg import ActuatorState

    live = '/recorder_test/live'
    publisher_node = rclpy.create_node('recorder_live_publisher', context=ros_context)
    stream = publisher_node.create_publisher(ActuatorState, live, STREAM_PUBLISHER_QOS)
    clock = publisher_node.get_clock()
    bag = tmp_path / 'bag'
    sequence = 0

    def publish() -> None:
        nonlocal sequence
        sample = ActuatorState(sequence=sequence)
        sample.header.stamp = clock.now().to_msg()
        stream.publish(sample)
        sequence += 1

    with _recording(ros_executor, ros_context, publisher_node, bag, [live]) as recorder:
        assert spin_until(lambda: recorder._ready), 'recorder not ready'
        for _ in range(50):             # the backlog: published, none taken yet
            publish()
        assert stream.wait_for_all_acked(rclpy.duration.Duration(seconds=5.0))
        before_stop = sequence
        polls, drained_by_rule = 0, False
        while polls < 10_000:           # the stop; the stream runs on, one sample per poll
            if not recorder.still_receiving():
                drained_by_rule = True
                break
            publish()
            ros_executor.spin_once(timeout_sec=0.001)
            polls += 1
        recorder.on_shutdown()
    assert drained_by_rule and live in recorder._drained
    sequences = [m.sequence for m in read_bag(bag, [live]).messages[live]]
    assert sequences[:before_stop] == list(range(before_stop))
    assert sequences == list(range(len(sequences)))      # in order, none twice


def test_the_recorder_starts_without_the_reading_side():
    # rosbags.highlevel (the reader) and mcap's readers cost every recorder start about a second
    # on a loaded machine: importing the node must not load them.
    probe = ('import json, sys; import hydraulic_recording.bag_recorder_node; '
             'print(json.dumps(sorted(sys.modules)))')
    result = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                            timeout=120, check=True)
    modules = set(json.loads(result.stdout.strip().splitlines()[-1]))
    assert 'hydraulic_recording.bag.writer' in modules
    reading = {'rosbags.highlevel', 'mcap.reader', 'mcap.stream_reader',
               'hydraulic_recording.bag.reader', 'hydraulic_recording.bag.verify',
               'hydraulic_recording.bag.columns', 'hydraulic_recording.bag.salvage'}
    assert modules & reading == set()
