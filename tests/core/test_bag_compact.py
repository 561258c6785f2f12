"""compact_bag: the chosen topics of a bag, unchanged, in a new MCAP bag; nothing overwritten."""

from __future__ import annotations

from pathlib import Path

import pytest

from hydraulic_recording.bag import BagError, compact_bag, verify_mcap

SOURCE = Path(__file__).resolve().parents[2] / 'bags' / 'crane_excitation_0p2hz'
KEPT = '/valve_command'


def _messages(path: Path, topic: str) -> list[tuple[int, bytes, str, str]]:
    from rosbags.rosbag2 import Reader

    with Reader(path) as reader:
        chosen = [c for c in reader.connections if c.topic == topic]
        return [(timestamp, bytes(raw), c.msgtype, c.digest)
                for c, timestamp, raw in reader.messages(connections=chosen)]


def test_the_copy_holds_the_chosen_topic_byte_for_byte_and_only_it(tmp_path: Path) -> None:
    target = compact_bag(SOURCE, tmp_path / 'small', [KEPT])
    from rosbags.rosbag2 import Reader

    with Reader(target) as reader:
        assert {c.topic for c in reader.connections} == {KEPT}
        (connection,) = reader.connections
    source_messages = _messages(SOURCE, KEPT)
    assert len(source_messages) > 1000
    assert _messages(target, KEPT) == source_messages     # stamps, bytes, type, hash
    (storage,) = target.glob('*.mcap')
    check = verify_mcap(storage)                          # compressed chunks with CRCs
    assert check.complete and check.chunks > 0 and check.data_crc_ok and not check.defects()
    with Reader(SOURCE) as reader:
        original = next(c for c in reader.connections if c.topic == KEPT)
    assert connection.ext.offered_qos_profiles == original.ext.offered_qos_profiles


def test_an_existing_target_and_a_missing_topic_are_refused(tmp_path: Path) -> None:
    existing = tmp_path / 'there'
    existing.mkdir()
    with pytest.raises(BagError, match='exists already'):
        compact_bag(SOURCE, existing, [KEPT])
    with pytest.raises(BagError, match='/no_such_topic'):
        compact_bag(SOURCE, tmp_path / 'new', ['/no_such_topic'])
    assert not (tmp_path / 'new').exists()
