"""hydraulic_recording.bag: BagSink writes rosbag2 bags (MCAP, sqlite3) that read_messages gives
back; the package's names are its modules'."""

from __future__ import annotations

from pathlib import Path

import pytest

from hydraulic_common.core.topics import ACTUATOR_STATE, VALVE_COMMAND, recorded
from hydraulic_recording import bag
from hydraulic_recording.bag import (BagError, BagSink, default_typestore, read_messages,
                                     register_type)

REPO = Path(__file__).resolve().parents[2]
MSG_DIR = REPO / 'hydraulic_interfaces' / 'msg'
ACTUATOR_STATE_TYPE = 'hydraulic_interfaces/msg/ActuatorState'
TOPIC = recorded(ACTUATOR_STATE)


def _repo_definition(msgtype: str) -> str:
    """The .msg text of one of our types from the source tree; others are not ours to give."""
    package, kind, name = msgtype.split('/')
    if package != 'hydraulic_interfaces':
        raise LookupError(f'{msgtype} is not in {MSG_DIR}')
    return (REPO / package / kind / f'{name}.msg').read_text()


def _typestore():
    store = default_typestore()
    register_type(store, ACTUATOR_STATE_TYPE, _repo_definition)
    return store


def _actuator_state(store, sequence: int):
    types = store.types
    stamp = types['builtin_interfaces/msg/Time'](sec=sequence // 1000,
                                                 nanosec=(sequence % 1000) * 1_000_000)
    header = types['std_msgs/msg/Header'](stamp=stamp, frame_id='cylinder')
    return types[ACTUATOR_STATE_TYPE](
        header=header, sequence=sequence, position=0.001 * sequence, velocity=-0.5 * sequence,
        pressure_a=70e5 - sequence, pressure_b=1e5 + sequence, force=500.0 + 0.25 * sequence,
        valve_current=1e-4 * sequence, command_timed_out=sequence % 2 == 1,
        limits_active=sequence % 64)


def _write_bag(path: Path, storage: str, count: int) -> BagSink:
    store = _typestore()
    sink = BagSink(path, storage, typestore=store)
    handle = sink.add_topic(TOPIC, ACTUATOR_STATE_TYPE)
    for sequence in range(count):
        rawdata = store.serialize_cdr(_actuator_state(store, sequence), ACTUATOR_STATE_TYPE)
        sink.write(handle, 1_000_000 * sequence + 5, bytes(rawdata))
    return sink


# --- registering our types ------------------------------------------------------------------

def test_register_type_makes_the_type_known_and_leaves_std_msgs_to_the_store() -> None:
    asked = []

    def find(msgtype: str) -> str:
        asked.append(msgtype)
        return _repo_definition(msgtype)

    store = default_typestore()
    assert ACTUATOR_STATE_TYPE not in store.fielddefs
    register_type(store, ACTUATOR_STATE_TYPE, find)
    assert ACTUATOR_STATE_TYPE in store.fielddefs
    assert asked == [ACTUATOR_STATE_TYPE]  # std_msgs/Header came from the default store
    register_type(store, ACTUATOR_STATE_TYPE, find)  # already known: nothing asked
    assert asked == [ACTUATOR_STATE_TYPE]


def test_register_type_asks_for_every_type_the_store_lacks() -> None:
    definitions = {
        'demo_msgs/msg/Outer': 'demo_msgs/Inner inner\ndemo_msgs/Inner[2] pair\nfloat64 x\n',
        'demo_msgs/msg/Inner': 'std_msgs/Header header\nint32 value\n',
    }
    store = default_typestore()
    register_type(store, 'demo_msgs/msg/Outer', definitions.__getitem__)
    assert {'demo_msgs/msg/Outer', 'demo_msgs/msg/Inner'} <= set(store.fielddefs)


def test_register_type_without_a_definition_raises_bag_error_naming_the_type() -> None:
    store = default_typestore()
    with pytest.raises(BagError, match='hydraulic_interfaces/msg/NoSuchType'):
        register_type(store, 'hydraulic_interfaces/msg/NoSuchType', _repo_definition)  # OSError
    with pytest.raises(BagError, match='demo_msgs/msg/Unknown'):
        register_type(store, 'demo_msgs/msg/Unknown', _repo_definition)  # LookupError


# --- writing and reading --------------------------------------------------------------------

@pytest.mark.parametrize('storage, data_file', [('mcap', '.mcap'), ('sqlite3', '.db3')])
def test_sink_writes_a_bag_that_read_messages_gives_back_in_order(tmp_path: Path, storage: str,
                                                                   data_file: str) -> None:
    path = tmp_path / f'bag_{storage}'
    sink = _write_bag(path, storage, count=50)
    counts = sink.close()
    assert [(c.topic, c.msgtype, c.written) for c in counts] == [(TOPIC, ACTUATOR_STATE_TYPE, 50)]
    assert (path / 'metadata.yaml').is_file()
    assert any(child.name.endswith(data_file) for child in path.iterdir())

    messages = read_messages(path, [TOPIC])[TOPIC]
    assert [timestamp for timestamp, _ in messages] == [1_000_000 * k + 5 for k in range(50)]
    for sequence, (_, message) in enumerate(messages):
        assert message.sequence == sequence
        assert (message.header.stamp.sec, message.header.stamp.nanosec) == (
            sequence // 1000, (sequence % 1000) * 1_000_000)
        assert message.header.frame_id == 'cylinder'
        assert message.position == 0.001 * sequence
        assert message.velocity == -0.5 * sequence
        assert message.pressure_a == 70e5 - sequence
        assert message.pressure_b == 1e5 + sequence
        assert message.force == 500.0 + 0.25 * sequence
        assert message.valve_current == 1e-4 * sequence
        assert message.command_timed_out is (sequence % 2 == 1)
        assert message.limits_active == sequence % 64


def test_bag_of_our_type_reads_back_without_registering_it_again(tmp_path: Path) -> None:
    # read_messages uses the definitions stored in the bag, not the writer's typestore.
    path = tmp_path / 'bag'
    _write_bag(path, 'mcap', count=3).close()
    messages = read_messages(path, [TOPIC])[TOPIC]
    assert [message.force for _, message in messages] == [500.0, 500.25, 500.5]


def test_sink_records_several_topics_and_counts_each(tmp_path: Path) -> None:
    store = _typestore()
    path = tmp_path / 'bag'
    sink = BagSink(path, 'mcap', typestore=store)
    state = sink.add_topic(TOPIC, ACTUATOR_STATE_TYPE)
    note = sink.add_topic('/note', 'std_msgs/msg/String')
    string = store.types['std_msgs/msg/String']
    for k in range(4):
        sink.write(state, 10 * k, bytes(store.serialize_cdr(_actuator_state(store, k),
                                                            ACTUATOR_STATE_TYPE)))
    sink.write(note, 7, bytes(store.serialize_cdr(string(data='hello'), 'std_msgs/msg/String')))
    counts = sink.close()
    assert [(c.topic, c.written) for c in counts] == [(TOPIC, 4), ('/note', 1)]
    out = read_messages(path, ['/note', TOPIC])
    assert [message.data for _, message in out['/note']] == ['hello']
    assert [message.sequence for _, message in out[TOPIC]] == [0, 1, 2, 3]


def test_sink_creates_missing_parent_directories(tmp_path: Path) -> None:
    path = tmp_path / 'a' / 'b' / 'bag'
    _write_bag(path, 'mcap', count=1).close()
    assert (path / 'metadata.yaml').is_file()


def test_close_is_idempotent(tmp_path: Path) -> None:
    path = tmp_path / 'bag'
    sink = _write_bag(path, 'mcap', count=2)
    first = sink.close()
    metadata = (path / 'metadata.yaml').read_text()
    second = sink.close()
    assert sink.closed
    assert second is first and [c.written for c in second] == [2]
    assert (path / 'metadata.yaml').read_text() == metadata
    assert len(read_messages(path, [TOPIC])[TOPIC]) == 2


# --- refusals -------------------------------------------------------------------------------

def test_existing_path_is_refused_with_a_message_naming_it(tmp_path: Path) -> None:
    path = tmp_path / 'bag'
    _write_bag(path, 'mcap', count=3).close()
    before = {child.name: child.read_bytes() for child in path.iterdir()}
    with pytest.raises(BagError, match='exists already') as caught:
        BagSink(path, 'mcap')
    assert str(path) in str(caught.value)
    assert {child.name: child.read_bytes() for child in path.iterdir()} == before


def test_unknown_storage_is_refused_naming_it_and_the_choices(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="'bogus' is not one of mcap, sqlite3"):
        BagSink(tmp_path / 'bag', 'bogus')
    assert not (tmp_path / 'bag').exists()


def test_missing_topic_raises_bag_error_listing_the_available_ones(tmp_path: Path) -> None:
    path = tmp_path / 'bag'
    _write_bag(path, 'mcap', count=1).close()
    with pytest.raises(BagError) as caught:
        read_messages(path, [TOPIC, recorded(VALVE_COMMAND)])
    message = str(caught.value)
    assert 'no topic /valve_command' in message
    assert message.endswith(f'it has {TOPIC}')
    assert str(path) in message


def test_reading_a_directory_that_is_not_a_bag_raises_bag_error_naming_it(
        tmp_path: Path) -> None:
    with pytest.raises(BagError, match='no metadata.yaml') as caught:
        read_messages(tmp_path, [TOPIC])
    assert str(tmp_path) in str(caught.value)


def test_every_name_of_the_package_is_its_modules_own():
    import importlib

    for name in bag.__all__:
        home = importlib.import_module(f'hydraulic_recording.bag.{bag._HOMES[name]}')
        assert getattr(bag, name) is getattr(home, name), name
        assert name in home.__all__, name
    with pytest.raises(AttributeError, match='no_such_name'):
        bag.no_such_name
