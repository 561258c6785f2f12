"""Every bag shipped in bags/ matches the current interfaces and the live graph: its recorded
type hashes are those of today's message definitions, every message decodes with them to the
end of its payload, each schema is today's ``.msg`` text as rosbag2 stores it (comments
included), and each topic's recorded QoS is what its lockstep publishers offer. Regenerate with
scripts/make_sample_bags.sh when an interface or a QoS changes."""

from __future__ import annotations

from pathlib import Path

import pytest
from bag_corpus import repo_definition
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from ament_index_python.packages import get_package_share_directory
from hydraulic_recording.bag import default_typestore, full_definition, register_type, verify_mcap
from ruamel.yaml import YAML

REPO = Path(__file__).resolve().parents[2]

BAGS = sorted(path.parent for path in
              (Path(__file__).resolve().parents[2] / 'bags').glob('*/metadata.yaml'))


def _current_store(msgtypes):
    store = default_typestore()
    for msgtype in msgtypes:
        register_type(store, msgtype, repo_definition)
    return store


def test_there_are_shipped_bags():
    assert {bag.name for bag in BAGS} == {'force_feedback_lockstep', 'crane_excitation_0p2hz',
                                          'crane_excitation_0p1hz'}


@pytest.mark.parametrize('bag', BAGS, ids=lambda bag: bag.name)
def test_shipped_bag_is_a_small_verified_chunk_compressed_mcap(bag):
    [storage] = [p for p in bag.iterdir() if p.name != 'metadata.yaml']
    assert storage.suffix == '.mcap'
    assert storage.stat().st_size < 3_500_000
    assert verify_mcap(storage).chunks >= 1
    with storage.open('rb') as stream:
        summary = make_reader(stream).get_summary()
    assert {chunk.compression for chunk in summary.chunk_indexes} == {'zstd'}


@pytest.mark.parametrize('bag', BAGS, ids=lambda bag: bag.name)
def test_shipped_bag_type_hashes_are_the_current_definitions(bag):
    with AnyReader([bag], default_typestore=default_typestore()) as reader:
        connections = {c.topic: c for c in reader.connections}
        store = _current_store(c.msgtype for c in connections.values())
        for topic, connection in connections.items():
            current = store.hash_rihs01(connection.msgtype)
            # metadata.yaml's hash, and the hash of the definition the bag carries
            assert connection.digest == current, (topic, connection.msgtype)
            assert reader.typestore.hash_rihs01(connection.msgtype) == current, topic


@pytest.mark.parametrize('bag', BAGS, ids=lambda bag: bag.name)
def test_every_message_of_a_shipped_bag_decodes_with_the_current_types(bag):
    with AnyReader([bag], default_typestore=default_typestore()) as reader:
        store = _current_store({c.msgtype for c in reader.connections})
        counts: dict[str, int] = {}
        for connection, _timestamp, rawdata in reader.messages():
            message = store.deserialize_cdr(rawdata, connection.msgtype)
            # The definition spans the whole payload: encoded back it has the same length (DDS
            # pads the payload to 4 bytes, rosbags does not; alignment bytes are not compared,
            # Fast DDS leaves them as its buffer held them).
            again = bytes(store.serialize_cdr(message, connection.msgtype))
            assert 0 <= len(rawdata) - len(again) < 4, connection.topic
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
        assert counts == {c.topic: c.msgcount for c in reader.connections}
        assert all(counts.values())


def _read_msg(package: str, name: str) -> str:
    """Today's .msg text: ours from the source tree, the standard types' from the install."""
    if package == 'hydraulic_interfaces':
        return (REPO / package / 'msg' / f'{name}.msg').read_text()
    return (Path(get_package_share_directory(package)) / 'msg' / f'{name}.msg').read_text()


@pytest.mark.parametrize('bag', BAGS, ids=lambda bag: bag.name)
def test_shipped_bag_schemas_are_today_s_msg_text_as_rosbag2_stores_it(bag):
    [storage] = [p for p in bag.iterdir() if p.name != 'metadata.yaml']
    with storage.open('rb') as stream:
        schemas = make_reader(stream).get_summary().schemas.values()
    assert schemas
    for schema in schemas:
        assert schema.encoding == 'ros2msg', schema.name
        assert schema.data.decode() == full_definition(schema.name, _read_msg), schema.name


@pytest.mark.parametrize('bag', BAGS, ids=lambda bag: bag.name)
def test_shipped_bag_qos_is_what_the_lockstep_publishers_offer(bag):
    """A lockstep run's streams and latched topics are all reliable and transient local
    (``hydraulic_common.qos``: ``stream_qos(realtime=False)``, ``LATCHED_QOS``; what the
    nodes offer by their clock is pinned in tests/node/test_stream_qos_by_clock.py)."""
    live = {('reliable', 'transient_local')}
    info = YAML(typ='safe').load((bag / 'metadata.yaml').read_text())
    for entry in info['rosbag2_bagfile_information']['topics_with_message_count']:
        topic = entry['topic_metadata']
        offered = topic['offered_qos_profiles']
        assert offered, topic['name']
        assert {(q['reliability'], q['durability']) for q in offered} == live, topic['name']
