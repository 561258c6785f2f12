"""BagSink flushes bounded chunks, so a killed writer loses at most flush_period_s; salvage_bag
turns what it left into a complete bag; per-topic counts in metadata.yaml and the sidecar.

A copy of the bag directory taken while the sink is open is exactly what a SIGKILL leaves: the
operating system has every byte the process handed it (tests/process/test_recorder_kill.py
kills a real recorder).
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import pytest
from bag_corpus import make_message, typestore
from ruamel.yaml import YAML

from hydraulic_common.core.topics import ACTUATOR_STATE, recorded
from hydraulic_recording.bag import (COUNTS_FILE, BagError, BagSink, read_bag,
                                     salvage_bag)

STATE = 'hydraulic_interfaces/msg/ActuatorState'
TOPIC = recorded(ACTUATOR_STATE)
RATE_HZ = 1000


class FakeClock:
    def __init__(self) -> None:
        self.now_s = 0.0

    def __call__(self) -> float:
        return self.now_s


def _record(path: Path, storage: str, seconds: float, flush_period_s: float,
            clock: FakeClock | None = None) -> BagSink:
    """``seconds`` of a 1 kHz topic, the clock advancing with the samples; left open."""
    clock = clock or FakeClock()
    store = typestore(STATE)
    sink = BagSink(path, storage, typestore=store, flush_period_s=flush_period_s, clock=clock)
    sink.add_topic(TOPIC, STATE)
    _continue(sink, clock, 0.0, seconds)
    return sink


def _continue(sink: BagSink, clock: FakeClock, from_s: float, to_s: float) -> None:
    """Samples from ``from_s`` to ``to_s`` on the sink's one topic."""
    store = sink.typestore
    for k in range(round(from_s * RATE_HZ), round(to_s * RATE_HZ)):
        clock.now_s = k / RATE_HZ
        message = make_message(store, STATE, sequence=k, force=float(k))
        sink.write(0, k * 1_000_000, bytes(store.serialize_cdr(message, STATE)))


def _killed_copy(bag: Path) -> Path:
    copy = bag.with_name(bag.name + '_killed')
    shutil.copytree(bag, copy)
    return copy


def _sequences(bag: Path) -> list[int]:
    return [message.sequence for message in read_bag(bag, [TOPIC]).messages[TOPIC]]


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_a_kill_loses_at_most_one_flush_period(tmp_path, storage):
    sink = _record(tmp_path / 'bag', storage, seconds=3.3, flush_period_s=0.5)
    killed = _killed_copy(tmp_path / 'bag')
    report = salvage_bag(killed)
    assert report.target == tmp_path / 'bag_killed_salvaged'
    sequences = _sequences(report.target)
    # Flushed at 0.5, 1.0, ... 3.0 s: everything up to the last flush, nothing after it.
    assert sequences == list(range(3001))
    lost_s = (3300 - len(sequences)) / RATE_HZ
    assert lost_s <= 0.5
    # The sidecar of the last flush says what is in the file.
    counts = json.loads((report.target / COUNTS_FILE).read_text())
    assert counts['complete'] is False
    assert counts['topics'][TOPIC] == {'type': STATE, 'received': 3001, 'written': 3001}
    sink.close()
    assert _sequences(tmp_path / 'bag') == list(range(3300))


def test_without_flushes_the_open_chunk_keeps_a_kill_from_leaving_anything(tmp_path):
    # Why BagSink flushes: the MCAP writer holds up to 1 MiB (here 3 s) in its open chunk.
    _record(tmp_path / 'bag', 'mcap', seconds=3.0, flush_period_s=0.0)
    killed = _killed_copy(tmp_path / 'bag')
    with pytest.raises(BagError, match='nothing to salvage'):
        salvage_bag(killed)
    assert not (tmp_path / 'bag_killed_salvaged').exists()


def test_flush_if_due_flushes_while_no_message_arrives(tmp_path):
    clock = FakeClock()
    sink = _record(tmp_path / 'bag', 'mcap', seconds=0.3, flush_period_s=0.5, clock=clock)
    assert not sink.flush_if_due()            # 0.299 s since the start: not due
    clock.now_s = 0.6
    assert sink.flush_if_due()                # a timer's call, no new message
    assert salvage_bag(_killed_copy(tmp_path / 'bag')).messages == {TOPIC: 300}


def test_the_kill_read_back_reads_only_the_complete_chunks_of_a_cut_file(tmp_path):
    clock = FakeClock()
    sink = _record(tmp_path / 'bag', 'mcap', seconds=1.9, flush_period_s=0.5, clock=clock)
    storage = next((tmp_path / 'bag').glob('*.mcap'))
    flushed_at_1p5_s = storage.stat().st_size     # chunks up to the flush at 1.5 s
    _continue(sink, clock, 1.9, 2.2)              # flushed at 2.0 s: a fourth chunk
    killed = _killed_copy(tmp_path / 'bag')
    storage = next(killed.glob('*.mcap'))
    assert storage.stat().st_size > flushed_at_1p5_s + 100
    # The kill cut the fourth chunk 100 bytes into its record.
    storage.write_bytes(storage.read_bytes()[:flushed_at_1p5_s + 100])
    report = salvage_bag(killed)
    assert report.stopped == 'end of the complete chunks'
    assert report.damaged == ()
    assert _sequences(report.target) == list(range(1501))
    sink.close()


def test_counts_go_into_metadata_and_the_sidecar_on_close(tmp_path):
    sink = _record(tmp_path / 'bag', 'mcap', seconds=0.2, flush_period_s=0.5)
    with pytest.raises(BagError, match='closed'):
        sink.close()
        sink.write(0, 0, b'')
    assert [(c.received, c.written) for c in sink.counts] == [(201, 200)]
    counts = json.loads((tmp_path / 'bag' / COUNTS_FILE).read_text())
    assert counts['complete'] is True
    assert counts['topics'][TOPIC] == {'type': STATE, 'received': 200, 'written': 200}
    metadata = YAML(typ='safe').load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    custom = metadata['rosbag2_bagfile_information']['custom_data']
    assert json.loads(custom['recorder_counts']) == {TOPIC: {'received': 200, 'written': 200}}


def test_salvage_leaves_the_source_alone_and_refuses_an_existing_target(tmp_path):
    _record(tmp_path / 'bag', 'sqlite3', seconds=1.2, flush_period_s=0.5)
    killed = _killed_copy(tmp_path / 'bag')

    def digest() -> dict[str, str]:
        return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in killed.iterdir()}

    before = digest()
    target = tmp_path / 'recovered'
    report = salvage_bag(killed, target)
    assert report.target == target and report.total == 1001
    assert digest() == before
    with pytest.raises(BagError, match='exists already'):
        salvage_bag(killed, target)


def test_salvage_of_a_closed_bag_copies_every_message(tmp_path):
    _record(tmp_path / 'bag', 'mcap', seconds=0.7, flush_period_s=0.5).close()
    report = salvage_bag(tmp_path / 'bag')
    assert report.stopped == 'end of file'
    assert _sequences(report.target) == list(range(700))
