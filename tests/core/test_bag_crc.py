"""MCAP bags as the recorder writes them: zstd-compressed chunks with CRCs that the reader
checks, rosbag2 Jazzy's metadata.yaml (QoS per topic), readable by the mcap package directly;
a flipped byte in a chunk is reported naming the file, the topics and the time range, and
salvage_bag keeps every intact chunk."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from bag_corpus import chunk_data_span, flip_in_chunk, make_message, typestore
from mcap.reader import make_reader
from mcap.records import Chunk, DataEnd, Footer
from mcap.stream_reader import StreamReader
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, \
    QosTime
from rosbags.rosbag2 import Reader
from ruamel.yaml import YAML

from hydraulic_common.core.topics import ACTUATOR_STATE, recorded
from hydraulic_recording.bag import writer as bag_writer
from hydraulic_recording.bag import BagError, BagSink, read_bag, salvage_bag, verify_mcap

STATE = 'hydraulic_interfaces/msg/ActuatorState'
TOPIC = recorded(ACTUATOR_STATE)
NOTE = '/note'
RATE_HZ = 1000
INFINITE = QosTime(9223372036, 854775807)
LATCHED = Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL,
              INFINITE, INFINITE, QosLiveliness.AUTOMATIC, INFINITE, False)
STREAM = Qos(QosHistory.KEEP_LAST, 10000, QosReliability.RELIABLE, QosDurability.VOLATILE,
             INFINITE, INFINITE, QosLiveliness.AUTOMATIC, INFINITE, False)


class FakeClock:
    now_s = 0.0

    def __call__(self) -> float:
        return self.now_s


def _record(path: Path, seconds: float = 2.2, close: bool = True) -> BagSink:
    """A 1 kHz topic flushed every 0.5 s (chunks 0..500, 501..1000, ... ms) and one latched
    message on a second topic."""
    clock = FakeClock()
    store = typestore(STATE)
    sink = BagSink(path, 'mcap', typestore=store, flush_period_s=0.5, clock=clock)
    state = sink.add_topic(TOPIC, STATE, [STREAM])
    note = sink.add_topic(NOTE, 'std_msgs/msg/String', [LATCHED])
    string = store.types['std_msgs/msg/String'](data='design')
    sink.write(note, 0, bytes(store.serialize_cdr(string, 'std_msgs/msg/String')))
    for k in range(int(seconds * RATE_HZ)):
        clock.now_s = k / RATE_HZ
        message = make_message(store, STATE, sequence=k, force=float(k))
        sink.write(state, k * 1_000_000, bytes(store.serialize_cdr(message, STATE)))
    if close:
        sink.close()
    return sink


def _storage(bag: Path) -> Path:
    return next(bag.glob('*.mcap'))


def _sequences(bag: Path) -> list[int]:
    return [message.sequence for message in read_bag(bag, [TOPIC]).messages[TOPIC]]


def test_the_mcap_file_has_zstd_chunks_with_crcs_and_a_crc_of_data_and_summary(tmp_path):
    bag = tmp_path / 'bag'
    _record(bag)
    assert sorted(p.name for p in bag.iterdir()) == ['bag.mcap', 'metadata.yaml',
                                                     'recorder_counts.json']
    chunks, data_end, footer = [], None, None
    with _storage(bag).open('rb') as stream:
        for record in StreamReader(stream, emit_chunks=True).records:
            if isinstance(record, Chunk):
                chunks.append(record)
            elif isinstance(record, DataEnd):
                data_end = record
            elif isinstance(record, Footer):
                footer = record
    assert len(chunks) == 5      # flushed at 0.5, 1.0, 1.5, 2.0 s and on close
    assert all(chunk.compression == 'zstd' and chunk.uncompressed_crc for chunk in chunks)
    assert all(len(chunk.data) < chunk.uncompressed_size / 2 for chunk in chunks)
    assert data_end.data_section_crc and footer.summary_crc
    check = verify_mcap(_storage(bag))
    assert (check.chunks, check.data_crc_ok, check.summary_crc_ok) == (5, True, True)


def test_the_mcap_package_reads_the_recorded_file_as_it_is(tmp_path):
    bag = tmp_path / 'bag'
    _record(bag)
    with _storage(bag).open('rb') as stream:
        reader = make_reader(stream, validate_crcs=True)
        summary = reader.get_summary()
        topics = [channel.topic for _, channel, _ in reader.iter_messages()]
    assert summary.statistics.message_count == 2201
    assert {c.topic: c.message_encoding for c in summary.channels.values()} == {
        TOPIC: 'cdr', NOTE: 'cdr'}
    assert {s.name: s.encoding for s in summary.schemas.values()} == {
        STATE: 'ros2msg', 'std_msgs/msg/String': 'ros2msg'}
    assert (topics.count(TOPIC), topics.count(NOTE)) == (2200, 1)
    assert all(c.compression == 'zstd' for c in summary.chunk_indexes)
    channel = next(c for c in summary.channels.values() if c.topic == NOTE)
    assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
    assert YAML(typ='safe').load(channel.metadata['offered_qos_profiles'])[0][
        'durability'] == 'transient_local'


def test_metadata_yaml_is_rosbag2_jazzys_with_the_offered_qos_per_topic(tmp_path):
    bag = tmp_path / 'bag'
    _record(bag)
    info = YAML(typ='safe').load((bag / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information']
    assert (info['version'], info['storage_identifier'], info['relative_file_paths']) == (
        9, 'mcap', ['bag.mcap'])
    assert (info['compression_format'], info['compression_mode']) == ('', '')
    note = next(t['topic_metadata'] for t in info['topics_with_message_count']
                if t['topic_metadata']['name'] == NOTE)
    # Version 9: a list of mappings, the policies by name (rosbag2_storage/qos.cpp).
    assert note['offered_qos_profiles'] == [{
        'history': 'keep_last', 'depth': 1, 'reliability': 'reliable',
        'durability': 'transient_local', 'deadline': {'sec': 9223372036, 'nsec': 854775807},
        'lifespan': {'sec': 9223372036, 'nsec': 854775807}, 'liveliness': 'automatic',
        'liveliness_lease_duration': {'sec': 9223372036, 'nsec': 854775807},
        'avoid_ros_namespace_conventions': False}]
    with Reader(bag) as reader:   # rosbags' reader of metadata.yaml
        assert reader.message_count == 2201
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
        hashes = {c.topic: c.digest for c in reader.connections}
    assert qos == {TOPIC: [STREAM], NOTE: [LATCHED]}
    assert hashes[TOPIC] == typestore(STATE).hash_rihs01(STATE)


def test_metadata_and_sidecar_are_written_atomically(tmp_path, monkeypatch):
    written = []
    original = bag_writer.write_atomically

    def spy(path, data):
        written.append(Path(path).name)
        return original(path, data)

    monkeypatch.setattr(bag_writer, 'write_atomically', spy)
    _record(tmp_path / 'bag', seconds=0.6)
    assert written[0] == written[-1] == 'recorder_counts.json'
    assert written[-2] == 'metadata.yaml'
    assert set(written) == {'recorder_counts.json', 'metadata.yaml'}
    umask = os.umask(0)
    os.umask(umask)
    for name in written:   # the mode of an ordinary write, not mkstemp's 0600
        assert (tmp_path / 'bag' / name).stat().st_mode & 0o777 == 0o666 & ~umask


@pytest.mark.parametrize('fraction', [0.0, 0.25, 0.5, 0.75, 1.0])
def test_a_flipped_byte_in_a_chunk_is_a_bag_error_naming_file_topics_and_time(tmp_path,
                                                                             fraction):
    bag = tmp_path / 'bag'
    _record(bag)
    flip_in_chunk(_storage(bag), fraction, index=1)
    with pytest.raises(BagError) as caught:
        read_bag(bag, [NOTE])     # any topic: every chunk is checked
    message = str(caught.value)
    assert str(_storage(bag)) in message and '\n' not in message
    assert f'({TOPIC}; 0.501 .. 1.000 s after the first message)' in message, message
    assert 'salvage_bag' in message


def test_salvage_keeps_every_intact_chunk_and_reports_the_damaged_one(tmp_path):
    bag = tmp_path / 'bag'
    _record(bag)
    flip_in_chunk(_storage(bag), 0.5, index=1)
    report = salvage_bag(bag)
    assert report.stopped == 'end of the data section'   # its CRC fails too: the chunk
    [damaged] = report.damaged
    assert (damaged.topics, damaged.start_ns, damaged.end_ns) == ((TOPIC,), 501_000_000,
                                                                  1_000_000_000)
    assert report.messages == {TOPIC: 2200 - 500, NOTE: 1}
    assert _sequences(report.target) == list(range(501)) + list(range(1001, 2200))
    verify_mcap(_storage(report.target))


def test_salvage_of_a_killed_recording_keeps_the_chunks_after_a_damaged_one(tmp_path):
    bag = tmp_path / 'bag'
    sink = _record(bag, close=False)
    killed = tmp_path / 'killed'
    shutil.copytree(bag, killed)            # what a SIGKILL leaves: four flushed chunks
    sink.close()
    start, end = chunk_data_span(_storage(bag), 2)   # same offsets: the kill left a prefix
    data = bytearray(_storage(killed).read_bytes())
    data[(start + end) // 2] ^= 0xFF
    _storage(killed).write_bytes(bytes(data))
    report = salvage_bag(killed)
    assert report.stopped == 'end of the complete chunks'
    assert [(c.topics, c.start_ns) for c in report.damaged] == [((TOPIC,), 1_001_000_000)]
    assert _sequences(report.target) == list(range(1001)) + list(range(1501, 2001))


def test_packed_chunk_indexes_give_the_file_the_writers_own_list_gives(tmp_path, monkeypatch):
    # 2.2 s flushed every 0.5 s: 5 chunks. The packed store must not change a byte of the file
    # (the summary's chunk indexes included) and must hold far less than the objects would
    # (same bag name: metadata names the file).
    packed_bag, plain_bag = tmp_path / 'packed' / 'bag', tmp_path / 'plain' / 'bag'
    sink = _record(packed_bag, close=False)
    store = sink._mcap._chunk_indexes
    sink.close()
    assert len(store) == 5
    assert store.nbytes / len(store) < 150          # the objects took about 760 B each
    monkeypatch.setattr(bag_writer, '_pack_chunk_indexes', lambda writer: None)
    _record(plain_bag)
    assert _storage(packed_bag).read_bytes() == _storage(plain_bag).read_bytes()
    with _storage(packed_bag).open('rb') as stream:
        summary = make_reader(stream).get_summary()
    assert len(summary.chunk_indexes) == 5
    assert [index.message_start_time for index in summary.chunk_indexes] == \
        [0, 501_000_000, 1_001_000_000, 1_501_000_000, 2_001_000_000]


def test_packing_refuses_a_writer_that_keeps_its_indexes_otherwise() -> None:
    class Other:
        pass
    with pytest.raises(RuntimeError, match='mcap 1.6.0'):
        bag_writer._pack_chunk_indexes(Other())
