"""Salvaging a recording that was never closed: :func:`salvage_bag` (CLI ``salvage_bag``).

A process that is killed (SIGKILL, the OOM killer, a crash) never closes its bag. What it left
- a bag directory without ``metadata.yaml``, an MCAP file without its summary, a sqlite3 file
without metadata - is turned into an ordinary MCAP bag: every intact chunk is kept (the
``mcap`` package's stream reader, :func:`~hydraulic_recording.bag.verify.scan_mcap`) or every
committed row, and the damaged chunks left out are reported.
"""

from __future__ import annotations

import json
import shutil
import sqlite3
import tempfile
from dataclasses import dataclass
from pathlib import Path

from mcap.records import Channel, Message, Schema
from rosbags.rosbag2.metadata import parse_qos

from hydraulic_recording.bag.errors import BagError, one_line
from hydraulic_recording.bag.layout import COUNTS_FILE, STORAGE_SUFFIXES, storage_files
from hydraulic_recording.bag.message_types import definition_store
from hydraulic_recording.bag.verify import DamagedChunk, McapCheck, scan_mcap
from hydraulic_recording.bag.writer import McapBagWriter

__all__ = ['SalvageReport', 'salvage_bag']


@dataclass(frozen=True)
class SalvageReport:
    """What :func:`salvage_bag` recovered."""

    source: Path
    target: Path
    messages: dict[str, int]    # topic -> messages recovered
    stopped: str                # why reading stopped ('end of file' or the damage found)
    damaged: tuple[DamagedChunk, ...] = ()   # chunks left out (CRC mismatch, undecodable)
    origin_ns: int = 0          # the source's first message [ns] (for the damaged chunks)

    @property
    def total(self) -> int:
        return sum(self.messages.values())


def _salvage_storage_file(source: Path) -> Path:
    if source.is_file():
        if source.suffix not in STORAGE_SUFFIXES:
            raise BagError(f'{source} is not an .mcap or .db3 storage file')
        return source
    if not source.is_dir():
        raise BagError(f'{source}: no such bag')
    files = storage_files(source)
    if len(files) != 1:
        raise BagError(f'{source} holds {len(files)} storage files (.mcap/.db3), expected one')
    return files[0]


def _rihs01(msgtype: str, msgdef: str) -> str:
    return definition_store(msgtype, msgdef).hash_rihs01(msgtype)


class _SalvageWriter:
    """The new bag: connections made on first use, messages counted per topic."""

    def __init__(self, target: Path) -> None:
        self.writer = McapBagWriter(target)
        self.connections: dict[object, int] = {}
        self.topics: dict[int, str] = {}
        self.counts: dict[str, int] = {}

    def connect(self, key, topic: str, msgtype: str, msgdef: str, qos: str,
                rihs01: str | None = None) -> None:
        if key in self.connections:
            return
        channel = self.writer.add_connection(topic, msgtype, msgdef,
                                             rihs01 or _rihs01(msgtype, msgdef),
                                             parse_qos(qos) if qos else ())
        self.connections[key] = channel
        self.topics[channel] = topic
        self.counts.setdefault(topic, 0)

    def write(self, key, timestamp_ns: int, data: bytes) -> None:
        channel = self.connections[key]
        self.writer.write(channel, timestamp_ns, data)
        self.counts[self.topics[channel]] += 1


def _salvage_mcap(storage: Path, out: _SalvageWriter) -> McapCheck:
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    orphans = 0   # messages of a channel defined only in a damaged chunk

    def take(records: list) -> None:
        nonlocal orphans
        for record in records:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                channel = channels.get(record.channel_id)
                schema = schemas.get(channel.schema_id) if channel else None
                if schema is None:
                    orphans += 1
                    continue
                out.connect(channel.id, channel.topic, schema.name, schema.data.decode(),
                            channel.metadata.get('offered_qos_profiles', ''),
                            channel.metadata.get('topic_type_hash'))
                out.write(channel.id, record.log_time, record.data)

    check = scan_mcap(storage, take)
    if orphans:
        check.stopped += (f' ({orphans} message(s) skipped: their channel is defined in a '
                          f'damaged chunk)')
    return check


def _salvage_sqlite3(storage: Path, out: _SalvageWriter) -> str:
    # A killed writer leaves a hot journal: opening the database rolls back the transaction
    # it had not committed. Do that on a copy, never on the recording itself.
    with tempfile.TemporaryDirectory() as scratch:
        copy = Path(scratch) / storage.name
        shutil.copyfile(storage, copy)
        journal = storage.with_name(storage.name + '-journal')
        if journal.exists():
            shutil.copyfile(journal, copy.with_name(journal.name))
        connection = sqlite3.connect(copy)
        try:
            definitions = {row[0]: row[1] for row in connection.execute(
                'SELECT topic_type, encoded_message_definition FROM message_definitions')}
            for topic_id, name, msgtype, qos in connection.execute(
                    'SELECT id, name, type, offered_qos_profiles FROM topics'):
                out.connect(topic_id, name, msgtype, definitions[msgtype], qos)
            for topic_id, timestamp, data in connection.execute(
                    'SELECT topic_id, timestamp, data FROM messages ORDER BY id'):
                out.write(topic_id, timestamp, data)
        except (sqlite3.Error, KeyError) as error:
            return one_line(error)
        finally:
            connection.close()
    return 'end of file'


def salvage_bag(source: Path | str, target: Path | str | None = None) -> SalvageReport:
    """Copy what a recording that was never closed holds into a new, complete MCAP bag.

    ``source``: the bag directory (or its ``.mcap``/``.db3`` file); ``target``: the new bag
    (default: ``<source>_salvaged`` beside it). The source is left unchanged. From an MCAP
    file every complete, intact chunk is recovered: a chunk whose content fails its CRC (or
    does not decompress) is left out and reported (``damaged``), and reading stops at the
    first incomplete record or broken record framing; from a sqlite3 file every committed
    message. The recorder's counts sidecar is copied along.

    Raises :class:`BagError` if the source is not a recording, the target exists, or nothing
    at all could be recovered (no target is left behind then).
    """
    source = Path(source)
    storage = _salvage_storage_file(source)
    bag_dir = source if source.is_dir() else source.parent
    target = Path(target) if target is not None else bag_dir.with_name(
        bag_dir.name + '_salvaged')
    if target.exists():
        raise BagError(f'{target} exists already, not overwriting.')
    out = _SalvageWriter(target)
    damaged: tuple[DamagedChunk, ...] = ()
    origin_ns = 0
    try:
        if storage.suffix == '.mcap':
            check = _salvage_mcap(storage, out)
            stopped, damaged = check.stopped, tuple(check.damaged)
            origin_ns = check.origin_ns if check.chunks else 0
        else:
            stopped = _salvage_sqlite3(storage, out)
        if not out.connections:
            raise BagError(f'{storage}: nothing to salvage ({stopped}'
                           f'{f", {len(damaged)} damaged chunk(s)" if damaged else ""})')
        custom = {'salvaged_from': str(storage), 'salvage_stopped': stopped}
        if damaged:
            custom['salvage_damaged_chunks'] = json.dumps(
                [chunk.describe(origin_ns) for chunk in damaged])
        out.writer.close(custom)
    except BaseException:
        out.writer.abort()
        shutil.rmtree(target, ignore_errors=True)
        raise
    counts = bag_dir / COUNTS_FILE
    if counts.is_file():
        shutil.copyfile(counts, target / COUNTS_FILE)
    return SalvageReport(source, target, dict(out.counts), stopped, damaged, origin_ns)
