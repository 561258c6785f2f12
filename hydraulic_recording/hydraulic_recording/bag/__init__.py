"""Writing, reading, verifying and salvaging rosbag2 bags (ROS-free: ``rosbags`` and ``mcap``).

Writing: :class:`BagSink` writes what the recorder receives. MCAP (the default) goes through
:class:`McapBagWriter`, the ``mcap`` package's writer: zstd compression inside each chunk (the
file stays an ordinary ``.mcap`` that every MCAP tool reads directly, unlike rosbag2's
whole-file ``.mcap.zstd``), a CRC32 of every chunk's uncompressed content, of the data section
and of the summary, and rosbag2's own records (the ``rosbag2`` metadata record, per channel
``offered_qos_profiles`` and ``topic_type_hash``), beside a ``metadata.yaml`` in rosbag2 Jazzy's
format (version 9: ``offered_qos_profiles`` a list of QoS mappings with the policies by name),
written through :func:`write_atomically`. (rosbags 0.11.9 writes MCAP chunks without CRCs.)
sqlite3 goes through the ``rosbags`` writer, opened and closed explicitly: in rosbags 0.11.9
``Writer.__exit__`` *aborts* the bag when the block is left by an exception (KeyboardInterrupt
included), which would lose the whole recording on Ctrl-C.

A process that is killed (SIGKILL, the OOM killer, a crash) never closes its bag. Left alone,
the MCAP writer holds up to 1 MiB of messages in its open chunk (about 8 s of one 1 kHz topic)
and the rosbags sqlite3 writer commits only once, at the end (a kill loses *everything*).
:meth:`BagSink.flush` bounds that: it ends the open MCAP chunk and hands it to the operating
system, or commits the sqlite3 transaction, and rewrites the counts sidecar
(:data:`COUNTS_FILE`). The sink flushes at least every ``flush_period_s`` while messages
arrive, and the recorder node also calls :meth:`BagSink.flush_if_due` from a timer, so a kill
loses at most the messages of the last ``flush_period_s`` (plus what the recorder had not yet
taken from DDS; a flush hands the data to the operating system without ``fsync``, for MCAP and
sqlite3 alike: that protects against the death of the process, not against a power cut of the
computer). What a killed recording left - a bag directory without ``metadata.yaml``, an MCAP
file without its summary, a sqlite3 file without metadata - is turned into an ordinary bag by
:func:`salvage_bag` (CLI: ``salvage_bag``), which keeps every intact chunk (the ``mcap``
package's stream reader) or every committed row, and reports the damaged chunks it left out.

Reading: :func:`read_bag` is the one reader of every analysis. It first verifies every MCAP
file it opens (:func:`verify_mcap`: the CRC of every chunk, of the data section and of the
summary), then deserialises the chosen topics with the message definitions stored in the bag
itself (so bags of our custom types open anywhere ``rosbags`` is installed). Every way a bag
can be unusable - missing, not a bag, never closed, truncated, corrupt (a damaged chunk is
named with its topics and time range), a topic missing, of the wrong type or empty - is one
:class:`BagError` whose message names the file and the defect.
"""

from __future__ import annotations

import functools
import json
import shutil
import sqlite3
import sys
import tempfile
import time
import zlib
from dataclasses import dataclass, field
from io import StringIO
from pathlib import Path
from typing import Callable, Iterable, Mapping, NamedTuple, Sequence

import numpy as np
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, DataEnd, Footer, Message, MessageIndex, Schema
from mcap.stream_reader import (CRCValidationError, StreamReader, breakup_chunk,
                                get_chunk_data_stream)
from mcap.data_stream import RecordBuilder
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType
from mcap.writer import Writer as McapWriter
from hydraulic_common.atomic_file import atomic_output, write_atomically
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Qos
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore
from ruamel.yaml import YAML

__all__ = ['BagError', 'BagSink', 'McapBagWriter', 'TopicCount', 'BagContents', 'DamagedChunk',
           'McapCheck', 'SalvageReport', 'COUNTS_FILE', 'read_bag', 'read_messages',
           'BagColumns', 'read_bag_columns',
           'stamp_s', 'require_finite',
           'register_type', 'default_typestore', 'verify_mcap', 'salvage_bag',
           'write_atomically', 'atomic_output', 'reports_bag_errors']

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
#: Sidecar in the bag directory: per topic, messages received and written (JSON).
COUNTS_FILE = 'recorder_counts.json'
_STORAGE_SUFFIXES = ('.mcap', '.db3')
_BASE_TYPES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
               'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}


class BagError(Exception):
    """A bag cannot be written or read as asked; the message names the file and the defect."""


def default_typestore() -> Typestore:
    """The ROS 2 Jazzy standard message types."""
    return get_typestore(Stores.ROS2_JAZZY)


def reports_bag_errors(program: str, *also: type[BaseException]):
    """Decorator for a command-line ``main``: a :class:`BagError` (or one of ``also``) becomes
    one line ``program: message`` on stderr and exit code 2 - never a traceback."""
    errors = (BagError, *also)

    def decorate(main: Callable[..., int]) -> Callable[..., int]:
        @functools.wraps(main)
        def guarded(*args, **kwargs) -> int:
            try:
                return main(*args, **kwargs)
            except errors as error:
                print(f'{program}: {" ".join(str(error).split())}', file=sys.stderr)
                return 2
        return guarded
    return decorate


# --- message types --------------------------------------------------------------------------

def _referenced_types(fielddefs) -> Iterable[str]:
    for _name, (_kind, detail) in fielddefs:
        # detail is a type name, or (type, size) for base types, or ((kind, type), count).
        candidates = [detail]
        while candidates:
            item = candidates.pop()
            if isinstance(item, str):
                if item not in _BASE_TYPES and '/' in item:
                    yield item
            elif isinstance(item, tuple):
                candidates.extend(item)


def register_type(typestore: Typestore, msgtype: str,
                  find_definition: Callable[[str], str]) -> None:
    """Make ``msgtype`` (``pkg/msg/Name``) and every type it uses known to ``typestore``.

    ``find_definition(msgtype)`` returns the ``.msg`` text of a type the store lacks.
    """
    pending = [msgtype]
    while pending:
        name = pending.pop()
        if name in typestore.fielddefs:
            continue
        try:
            text = find_definition(name)
        except (OSError, LookupError) as error:
            raise BagError(f'no message definition for {name}: {error}') from error
        types = get_types_from_msg(text, name)
        typestore.register(types)
        for _constants, fielddefs in types.values():
            pending.extend(t for t in _referenced_types(fielddefs)
                           if t not in typestore.fielddefs)


# --- the MCAP storage ------------------------------------------------------------------------

#: MCAP header profile and rosbag2's distribution name in ``metadata.yaml``.
_MCAP_PROFILE = 'ros2'
_ROS_DISTRO = 'jazzy'
_IDL_PREFIX = '=' * 80 + '\nIDL: '


def _yaml_text(data) -> str:
    yaml = YAML(typ='safe')
    yaml.default_flow_style = False
    text = StringIO()
    yaml.dump(data, text)
    return text.getvalue()


def _qos_yaml(profiles: Sequence[Qos]) -> str:
    """``offered_qos_profiles`` of an MCAP channel: the version-9 list as a YAML string (what
    rosbag2 Jazzy's ``serialize_rclcpp_qos_vector`` writes; ``[]`` for none)."""
    return _yaml_text(dump_qos_v9(list(profiles))).strip()


class _PackedChunkIndexes:
    """The chunk indexes an MCAP writer keeps for its summary, held as their serialised records.

    ``mcap.writer.Writer`` keeps one ``ChunkIndex`` object per chunk until :meth:`finish`
    writes the summary: about 760 B each as Python objects, against about 100 B as the record
    the summary will contain. A recorder that flushes every 0.5 s makes 7200 chunks an hour, so
    the objects alone grew a 30-min recording's RSS by 2.7 MB (``make soak``). This list
    stand-in serialises each index as it is appended and gives the summary back the same bytes
    (one item whose ``write`` emits every record), so the file is byte for byte the one the
    writer's own list would give (``tests/core/test_bag_crc.py``).
    """

    def __init__(self) -> None:
        self._records = bytearray()
        self._count = 0

    def append(self, index) -> None:
        builder = RecordBuilder()
        index.write(builder)
        self._records += builder.end()
        self._count += 1

    def __len__(self) -> int:
        return self._count

    @property
    def nbytes(self) -> int:
        """Bytes held (the records' size)."""
        return len(self._records)

    def __iter__(self):
        if self._count:
            yield self

    def write(self, builder: RecordBuilder) -> None:
        builder.write(self._records)


def _pack_chunk_indexes(writer: McapWriter) -> _PackedChunkIndexes:
    """Replace ``writer``'s chunk index list (mcap 1.6.0's private ``__chunk_indices``, used
    only by its ``__finalize_chunk`` to append and by ``finish`` to iterate) by a
    :class:`_PackedChunkIndexes`; fails loudly if a new mcap version renamed it."""
    name = '_Writer__chunk_indices'
    if not isinstance(getattr(writer, name, None), list) or getattr(writer, name):
        raise RuntimeError('mcap.writer.Writer keeps its chunk indexes differently than '
                           'mcap 1.6.0 (requirements.txt pins it): update _pack_chunk_indexes')
    packed = _PackedChunkIndexes()
    setattr(writer, name, packed)
    return packed


@dataclass
class _McapTopic:
    topic: str
    msgtype: str
    rihs01: str
    qos: tuple
    messages: int = 0


class McapBagWriter:
    """A rosbag2 bag of one MCAP file, written with the ``mcap`` package.

    Chunks are zstd-compressed and carry the CRC32 of their uncompressed content; the data
    section and the summary carry theirs; ``metadata.yaml`` (rosbag2 Jazzy, version 9) is
    written, atomically, by :meth:`close`. :meth:`flush` ends the open chunk and hands it to
    the operating system. Raises :class:`BagError` if ``path`` exists.
    """

    def __init__(self, path: Path | str, chunk_size: int = 1024 * 1024) -> None:
        self.path = Path(path)
        try:
            self.path.mkdir(parents=True)
        except FileExistsError:
            raise BagError(f'{self.path} exists already, not overwriting.') from None
        self.storage_path = self.path / f'{self.path.name}.mcap'
        self._file = self.storage_path.open('xb')
        self._mcap = McapWriter(self._file, chunk_size=chunk_size,
                                compression=CompressionType.ZSTD, enable_crcs=True,
                                enable_data_crcs=True)
        self._chunk_indexes = _pack_chunk_indexes(self._mcap)
        self._mcap.start(profile=_MCAP_PROFILE,
                         library=f'{LIBRARY_IDENTIFIER} (hydraulic_recording)')
        self._schemas: dict[str, int] = {}
        self._topics: dict[int, _McapTopic] = {}
        self._start_ns = 2**63 - 1
        self._end_ns = 0
        self.closed = False

    def add_connection(self, topic: str, msgtype: str, msgdef: str, rihs01: str,
                       offered_qos_profiles: Sequence[Qos] = ()) -> int:
        """Register a topic (a channel; its type's schema once); returns the channel id."""
        if msgtype not in self._schemas:
            encoding = 'ros2idl' if msgdef.startswith(_IDL_PREFIX) else 'ros2msg'
            self._schemas[msgtype] = self._mcap.register_schema(msgtype, encoding,
                                                                msgdef.encode())
        channel = self._mcap.register_channel(
            topic, 'cdr', self._schemas[msgtype],
            {'offered_qos_profiles': _qos_yaml(offered_qos_profiles),
             'topic_type_hash': rihs01})
        self._topics[channel] = _McapTopic(topic, msgtype, rihs01, tuple(offered_qos_profiles))
        return channel

    def write(self, channel: int, timestamp_ns: int, rawdata: bytes) -> None:
        """One serialised message; ``timestamp_ns`` is its log (receive) and publish time."""
        self._mcap.add_message(channel, log_time=timestamp_ns, data=rawdata,
                               publish_time=timestamp_ns)
        self._topics[channel].messages += 1
        self._start_ns = min(self._start_ns, timestamp_ns)
        self._end_ns = max(self._end_ns, timestamp_ns)

    def flush(self) -> None:
        self._mcap.flush()

    def metadata(self, custom_data: Mapping[str, str]) -> dict:
        """The ``rosbag2_bagfile_information`` of the bag as it stands."""
        count = sum(topic.messages for topic in self._topics.values())
        start = self._start_ns if count else 2**63 - 1
        duration = max(0, self._end_ns - self._start_ns) if count else 0
        return {
            'version': 9,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': count,
            'topics_with_message_count': [
                {'topic_metadata': {'name': t.topic, 'type': t.msgtype,
                                    'serialization_format': 'cdr',
                                    'offered_qos_profiles': dump_qos_v9(list(t.qos)),
                                    'type_description_hash': t.rihs01},
                 'message_count': t.messages} for t in self._topics.values()],
            # Chunk compression is a property of the MCAP file, not rosbag2's compression.
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [self.storage_path.name],
            'files': [{'path': self.storage_path.name,
                       'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration}, 'message_count': count}],
            'custom_data': dict(custom_data),
            'ros_distro': _ROS_DISTRO,
        }

    def close(self, custom_data: Mapping[str, str] | None = None) -> None:
        """Write the last chunk, the ``rosbag2`` metadata record, the summary and
        ``metadata.yaml``. Idempotent."""
        if self.closed:
            return
        self.closed = True
        metadata = self.metadata(custom_data or {})
        self._mcap.add_metadata('rosbag2', {'serialized_metadata': _yaml_text(metadata)})
        self._mcap.finish()
        self._file.close()
        write_atomically(self.path / 'metadata.yaml',
                         _yaml_text({'rosbag2_bagfile_information': metadata}))

    def abort(self) -> None:
        """Close the file as it stands (no summary, no ``metadata.yaml``)."""
        self.closed = True
        self._file.close()


# --- writing --------------------------------------------------------------------------------

@dataclass
class TopicCount:
    """Per topic: messages handed to the sink and messages the writer took."""

    topic: str
    msgtype: str
    written: int = 0
    received: int = 0


@dataclass
class BagSink:
    """A rosbag2 bag being written (``storage``: ``mcap`` or ``sqlite3``).

    ``flush_period_s``: longest time written messages stay in memory (0: flush only on
    :meth:`flush` and :meth:`close`); ``clock``: monotonic time [s] (injectable for tests).
    """

    path: Path
    storage: str = 'mcap'
    typestore: Typestore = field(default_factory=default_typestore)
    flush_period_s: float = 0.5
    clock: Callable[[], float] = time.monotonic

    def __post_init__(self) -> None:
        self.path = Path(self.path)
        if self.storage not in STORAGES:
            raise BagError(f'storage {self.storage!r} is not one of {", ".join(STORAGES)}')
        if not self.flush_period_s >= 0.0:
            raise BagError(f'flush_period_s must be >= 0, got {self.flush_period_s}')
        if self.path.exists():
            raise BagError(f'{self.path} exists already, not overwriting.')
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._mcap: McapBagWriter | None = None
        self._writer: Writer | None = None
        if self.storage == 'mcap':
            self._mcap = McapBagWriter(self.path)
        else:
            self._writer = Writer(self.path, version=9, storage_plugin=STORAGES[self.storage])
            self._writer.open()
            # A commit hands the rows to the operating system without fsync (as rosbag2's own
            # default preset): what a killed process committed survives, and a flush never
            # stalls the recorder on a busy disk. The rollback journal stays, so a kill in the
            # middle of a transaction leaves the last committed state.
            self._writer.storage.conn.execute('PRAGMA synchronous=OFF')
        self._connections: list = []
        self.counts: list[TopicCount] = []
        self.closed = False
        self.flushes = 0
        self._last_flush_s = self.clock()
        self._unflushed = 0
        self._write_counts(complete=False)

    def add_topic(self, topic: str, msgtype: str,
                  offered_qos_profiles: Sequence[Qos] = ()) -> int:
        """Register a topic; returns the handle for :meth:`write`.

        ``offered_qos_profiles``: the QoS of the topic's publishers (``metadata.yaml`` and the
        MCAP channel carry them, as rosbag2 does, so that a player can offer the same).
        """
        if self._mcap is not None:
            msgdef, _ = self.typestore.generate_msgdef(msgtype, ros_version=2)
            connection = self._mcap.add_connection(topic, msgtype, msgdef,
                                                   self.typestore.hash_rihs01(msgtype),
                                                   offered_qos_profiles)
        else:
            connection = self._writer.add_connection(topic, msgtype, typestore=self.typestore,
                                                     offered_qos_profiles=offered_qos_profiles)
        self._connections.append(connection)
        self.counts.append(TopicCount(topic, msgtype))
        return len(self._connections) - 1

    def write(self, handle: int, timestamp_ns: int, rawdata: bytes) -> None:
        """Write one CDR-serialised message (as it travelled over DDS); flush when due.

        Raises :class:`BagError` if the writer fails (the message then counts as received,
        not written).
        """
        count = self.counts[handle]
        count.received += 1
        if self.closed:
            raise BagError(f'{self.path} is closed; a message on {count.topic} was dropped')
        try:
            (self._mcap or self._writer).write(self._connections[handle], timestamp_ns, rawdata)
        except Exception as error:  # noqa: BLE001 - disk full, I/O error: reported, counted
            raise BagError(f'{self.path}: writing a message on {count.topic} failed: '
                           f'{_one_line(error)}') from error
        count.written += 1
        self._unflushed += 1
        self.flush_if_due()

    def flush_if_due(self) -> bool:
        """Flush if ``flush_period_s`` has passed since the last flush; True if it did."""
        if (self.closed or not self.flush_period_s
                or self.clock() - self._last_flush_s < self.flush_period_s):
            return False
        self.flush()
        return True

    def flush(self) -> None:
        """Put everything written so far into the storage file, where a kill cannot lose it."""
        if self.closed:
            return
        self._last_flush_s = self.clock()
        if self._unflushed:
            if self._mcap is not None:
                self._mcap.flush()
            else:
                # rosbags 0.11.9's Sqlite3Writer commits only when it closes.
                self._writer.storage.conn.commit()
            self._unflushed = 0
            self.flushes += 1
        self._write_counts(complete=False)

    def _write_counts(self, complete: bool) -> None:
        write_atomically(self.path / COUNTS_FILE, json.dumps({
            'complete': complete,
            'storage': self.storage,
            'flush_period_s': self.flush_period_s,
            'topics': {c.topic: {'type': c.msgtype, 'received': c.received,
                                 'written': c.written} for c in self.counts},
        }, indent=2) + '\n')

    def close(self) -> list[TopicCount]:
        """Finish the bag: flush, write the index and ``metadata.yaml``. Idempotent.

        The per-topic counts go into ``metadata.yaml`` (``custom_data``, key
        ``recorder_counts``, JSON) and into the sidecar :data:`COUNTS_FILE`.
        """
        if not self.closed:
            self.closed = True
            custom = {'recorder_counts': json.dumps(
                {c.topic: {'received': c.received, 'written': c.written} for c in self.counts})}
            if self._mcap is not None:
                self._mcap.close(custom)
            else:
                for key, value in custom.items():
                    self._writer.set_custom_data(key, value)
                self._writer.close()
            self._write_counts(complete=True)
        return self.counts


# --- verifying MCAP files -------------------------------------------------------------------

class DamagedChunk(NamedTuple):
    """An MCAP chunk whose content does not decompress or does not match its CRC."""

    offset: int                # byte offset of the chunk record in the file
    start_ns: int              # log time of its first and last message [ns]
    end_ns: int
    topics: tuple[str, ...]    # the topics its message index lists
    defect: str

    def describe(self, origin_ns: int) -> str:
        """One line; times in seconds after ``origin_ns`` (the bag's first message)."""
        topics = ', '.join(self.topics) or 'topics unknown'
        return (f'chunk at byte {self.offset} ({topics}; {(self.start_ns - origin_ns) * 1e-9:.3f}'
                f' .. {(self.end_ns - origin_ns) * 1e-9:.3f} s after the first message): '
                f'{self.defect}')


@dataclass
class McapCheck:
    """What one pass through an MCAP file found (:func:`verify_mcap`)."""

    path: Path
    chunks: int = 0                        # chunk records read, intact or not
    damaged: list[DamagedChunk] = field(default_factory=list)
    data_crc_ok: bool | None = None        # None: no data section CRC (or not reached)
    summary_crc_ok: bool | None = None     # None: no summary CRC (or no footer)
    complete: bool = False                 # the footer was reached
    stopped: str = 'end of file'           # where and why reading stopped
    origin_ns: int = 2**63 - 1             # earliest message start time of its chunks [ns]

    def defects(self) -> list[str]:
        found = [chunk.describe(self.origin_ns) for chunk in self.damaged]
        if self.data_crc_ok is False and not self.damaged:
            found.append('data section CRC mismatch outside the chunks (a message index or '
                         'metadata record damaged)')
        if self.summary_crc_ok is False:
            found.append('summary CRC mismatch (the index at the end of the file is damaged)')
        return found


#: Chunk record fields before the compressed data (times, size, CRC, compression string
#: length, data length) plus the record's opcode and length [bytes].
_CHUNK_OVERHEAD = 1 + 8 + 8 + 8 + 8 + 4 + 4 + 8
_FOOTER_SIZE = 1 + 8 + 8 + 8 + 4
_MAGIC_SIZE = 8


def _summary_crc_ok(storage: Path, footer: Footer) -> bool | None:
    """The footer's CRC over the summary section and the footer's own leading fields."""
    if not footer.summary_crc or not footer.summary_start:
        return None
    footer_start = storage.stat().st_size - _MAGIC_SIZE - _FOOTER_SIZE
    with storage.open('rb') as stream:
        stream.seek(footer.summary_start)
        covered = stream.read(footer_start + _FOOTER_SIZE - 4 - footer.summary_start)
    return zlib.crc32(covered) == footer.summary_crc


def _summary_topics(storage: Path) -> dict[int, str]:
    """Channel id -> topic from the file's summary, if it has a readable one."""
    try:
        with storage.open('rb') as stream:
            summary = make_reader(stream).get_summary()
    except Exception:  # noqa: BLE001 - a damaged or missing summary: no names from it
        return {}
    return {} if summary is None else {i: c.topic for i, c in summary.channels.items()}


def _scan_mcap(storage: Path, take: Callable[[list], None] | None = None) -> McapCheck:
    """Read ``storage`` from the start, checking every CRC on the way; ``take`` gets the
    records (schemas, channels, messages) of every intact chunk and those outside chunks."""
    check = McapCheck(storage)
    topics: dict[int, str] = {}
    damaged: list[tuple[int, Chunk, str, set[int]]] = []
    last_damaged: set[int] | None = None   # channel ids in the message index of that chunk
    size = storage.stat().st_size
    with storage.open('rb') as stream:
        reader = StreamReader(stream, emit_chunks=True, validate_crcs=True)
        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    check.chunks += 1
                    check.origin_ns = min(check.origin_ns, record.message_start_time)
                    offset = stream.tell() - _CHUNK_OVERHEAD - len(record.compression.encode()) \
                        - len(record.data)
                    last_damaged = None
                    try:
                        if take is None:   # verifying only: decompress and check, no parsing
                            get_chunk_data_stream(record, validate_crc=True)
                            continue
                        records = breakup_chunk(record, validate_crc=True)
                    except Exception as error:  # noqa: BLE001 - a CRC, zstd or lz4 error
                        last_damaged = set()
                        damaged.append((offset, record, _one_line(error), last_damaged))
                        continue
                    topics.update((r.id, r.topic) for r in records if isinstance(r, Channel))
                    take(records)
                elif isinstance(record, MessageIndex):
                    if last_damaged is not None:
                        last_damaged.add(record.channel_id)
                elif isinstance(record, (Schema, Channel)):
                    if isinstance(record, Channel):
                        topics[record.id] = record.topic
                    if take is not None:
                        take([record])
                elif isinstance(record, DataEnd):
                    check.data_crc_ok = True if record.data_section_crc else None
                elif isinstance(record, Footer):
                    check.complete = True
                    check.summary_crc_ok = _summary_crc_ok(storage, record)
        except CRCValidationError as error:
            if isinstance(error.record, DataEnd):
                check.data_crc_ok = False
                check.stopped = 'end of the data section'
            else:
                check.stopped = _one_line(error)
        except Exception as error:  # noqa: BLE001 - where the damage starts, reading stops
            # A record cut by the end of the file (a killed writer) is no damage: the file
            # ends there.
            cut = type(error).__name__ == 'EndOfFile' or stream.tell() >= size
            check.stopped = 'end of the complete chunks' if cut else _one_line(error)
    if any(not ids <= topics.keys() for *_, ids in damaged):
        topics = {**_summary_topics(storage), **topics}
    check.damaged = [
        DamagedChunk(offset, chunk.message_start_time, chunk.message_end_time,
                     tuple(sorted(topics.get(i, f'channel {i}') for i in ids)), defect)
        for offset, chunk, defect, ids in damaged]
    return check


def verify_mcap(path: Path | str) -> McapCheck:
    """Check every CRC of an MCAP file: of each chunk's content, of the data section and of
    the summary; the file must be complete (end with its footer).

    Raises
    ------
    BagError
        Naming the file and each defect: a damaged chunk with its topics and the time range
        of its messages (seconds after the bag's first message), a damaged index, or where
        reading stopped in a truncated or corrupt file.
    """
    check = _scan_mcap(Path(path))
    defects = check.defects()
    if defects:
        raise BagError(f'{path}: {len(defects)} defect(s) found by the CRCs: '
                       f'{"; ".join(defects)}; "salvage_bag" copies the intact chunks')
    if not check.complete:
        where = (f'the file ends after {check.chunks} complete chunk(s), without its summary'
                 if check.stopped == 'end of the complete chunks'
                 else f'reading stopped at {check.stopped}')
        raise BagError(f'{path} cannot be read (truncated or corrupt?): {where}')
    return check


# --- reading --------------------------------------------------------------------------------

class BagContents(NamedTuple):
    """Messages of the topics asked for, each in bag order, with their bag timestamps."""

    messages: dict[str, list]         # topic -> deserialised messages
    timestamps: dict[str, list[int]]  # topic -> bag (receive) time of each message [ns]
    start_ns: int                     # bag time of the bag's first message [ns]


def _one_line(error: BaseException, limit: int = 300) -> str:
    """``Type: message`` on one line, at most ``limit`` characters (YAML errors span many)."""
    text = ' '.join(f'{type(error).__name__}: {error}'.split())
    return text if len(text) <= limit else text[:limit - 3] + '...'


def _storage_files(path: Path) -> list[Path]:
    return sorted(p for p in path.iterdir() if p.suffix in _STORAGE_SUFFIXES and p.is_file())


def _check_is_bag(path: Path) -> None:
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    if path.is_dir():
        if not (path / 'metadata.yaml').is_file():
            if _storage_files(path):
                raise BagError(f'{path} has no metadata.yaml: the recording was never closed '
                               f'(recorder killed?); "salvage_bag {path}" makes a readable '
                               f'copy of what it holds')
            raise BagError(f'{path} is not a rosbag2 bag (no metadata.yaml)')
    elif path.suffix not in _STORAGE_SUFFIXES:
        raise BagError(f'{path} is not a rosbag2 bag (a directory with metadata.yaml, or an '
                       f'.mcap or .db3 file)')


def read_bag(path: Path | str, topics: Mapping[str, str | None] | Sequence[str],
             require_messages: bool = True) -> BagContents:
    """Read ``topics`` of the bag at ``path`` (a rosbag2 directory or one storage file).

    ``topics``: names, or a mapping name -> expected message type (``None``: any type).
    ``require_messages``: a topic without messages is an error too.

    Every MCAP file of the bag is verified first (:func:`verify_mcap`), whichever topics are
    asked for.

    Raises
    ------
    BagError
        Naming the file and the defect: missing path, no bag, never closed, unreadable
        (truncated or corrupt), a damaged chunk (its topics and time range), a topic missing
        (listing those present), of the wrong type, or empty.
    """
    path = Path(path)
    expected = dict(topics) if isinstance(topics, Mapping) else dict.fromkeys(topics)
    _check_is_bag(path)
    for storage in _storage_files(path) if path.is_dir() else [path]:
        if storage.suffix == '.mcap':
            verify_mcap(storage)
    messages: dict[str, list] = {topic: [] for topic in expected}
    timestamps: dict[str, list[int]] = {topic: [] for topic in expected}
    try:
        with AnyReader([path], default_typestore=default_typestore()) as reader:
            present = {c.topic: c.msgtype for c in reader.connections}
            missing = [topic for topic in expected if topic not in present]
            if missing:
                raise BagError(f'{path} has no topic {", ".join(missing)}; it has '
                               f'{", ".join(sorted(present)) or "no topics"}')
            for topic, msgtype in expected.items():
                if msgtype is not None and present[topic] != msgtype:
                    raise BagError(f'{path}: topic {topic} is {present[topic]}, expected '
                                   f'{msgtype}')
            connections = [c for c in reader.connections if c.topic in expected]
            # (rosbags reads every connection when given none)
            for connection, timestamp, rawdata in (reader.messages(connections=connections)
                                                   if connections else ()):
                messages[connection.topic].append(reader.deserialize(rawdata,
                                                                     connection.msgtype))
                timestamps[connection.topic].append(timestamp)
            start_ns = reader.start_time
    except BagError:
        raise
    except Exception as error:  # noqa: BLE001 - rosbags raises many types for a damaged file
        raise BagError(f'{path} cannot be read (truncated or corrupt?): '
                       f'{_one_line(error)}') from None
    if require_messages:
        empty = [topic for topic in expected if not messages[topic]]
        if empty:
            raise BagError(f'{path}: no messages on {", ".join(empty)}')
    return BagContents(messages, timestamps, start_ns)


# --- reading chosen fields fast -------------------------------------------------------------
#
# read_bag deserialises every message into an object (rosbags: about 100 us each, so 20 s for
# the 200 000 messages of a 100 s crane bag on a loaded 2-core machine) after verify_mcap has
# decompressed and parsed every chunk once (the mcap package's Python record parser: several
# seconds for the message indexes alone). read_bag_columns reads each MCAP file once into
# memory, checks the same CRCs on the way (each chunk decompressed once, zlib.crc32 over the
# content, the data section and the summary), and decodes only the asked-for fields of all
# messages of a topic at once with numpy, from the CDR layout the bag's own message definition
# gives. Anything it does not handle itself - a defect, an unusual file, a type it cannot lay
# out - goes to read_bag, so every error is read_bag's own, word for word.

class BagColumns(NamedTuple):
    """Chosen fields of the topics asked for, one array entry per message, in bag order."""

    columns: dict[str, dict[str, np.ndarray]]   # topic -> field path -> values
    timestamps: dict[str, np.ndarray]           # topic -> bag (receive) time [ns], int64
    start_ns: int                               # bag time of the bag's first message [ns]


_CDR_PRIMITIVES = {'bool': ('?', 1), 'byte': ('u1', 1), 'char': ('u1', 1), 'int8': ('i1', 1),
                   'uint8': ('u1', 1), 'int16': ('i2', 2), 'uint16': ('u2', 2),
                   'int32': ('i4', 4), 'uint32': ('u4', 4), 'int64': ('i8', 8),
                   'uint64': ('u8', 8), 'float32': ('f4', 4), 'float64': ('f8', 8)}
_OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_MESSAGE_INDEX = 2, 3, 4, 5, 6, 7
_OP_STATISTICS, _OP_DATA_END = 11, 15
_MCAP_MAGIC = b'\x89MCAP0\r\n'


class _NotFast(Exception):
    """The fast path does not handle this file or type: read_bag does."""


def _cdr_layout(store: Typestore, msgtype: str, body: memoryview, pos: int, prefix: str,
                fields: dict, checks: list) -> int:
    """Walk one CDR message body from ``pos``: offsets of its primitive fields into
    ``fields`` (path -> (offset, type, count or None)), the offsets and values of its length
    prefixes into ``checks``; returns the end offset."""
    from rosbags.interfaces import Nodetype

    def length_at(position: int) -> tuple[int, int]:
        position = (position + 3) & ~3
        if position + 4 > len(body):
            raise _NotFast('truncated message')
        value = int.from_bytes(body[position:position + 4], 'little')
        checks.append((position, value))
        return position + 4, value

    for name, (kind, detail) in store.fielddefs[msgtype][1]:
        path = prefix + name
        if kind == Nodetype.NAME:
            pos = _cdr_layout(store, detail, body, pos, path + '.', fields, checks)
            continue
        count = None
        if kind == Nodetype.BASE:
            element = detail[0]
        elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            (sub_kind, sub_detail), count = detail
            if sub_kind != Nodetype.BASE:
                raise _NotFast('array of messages')
            element = sub_detail[0]
            if kind == Nodetype.SEQUENCE:
                pos, count = length_at(pos)
        else:
            raise _NotFast(f'field kind {kind}')
        if element == 'string':
            for _ in range(1 if count is None else count):
                pos, size = length_at(pos)
                pos += size
            continue
        if element not in _CDR_PRIMITIVES:
            raise _NotFast(f'type {element}')
        code, size = _CDR_PRIMITIVES[element]
        pos = (pos + size - 1) & ~(size - 1) if size > 1 and (count is None or count) else pos
        fields[path] = (pos, code, size, count)
        pos += size * (1 if count is None else count)
    return pos


def _columns_of(store: Typestore, msgtype: str, buffer: np.ndarray, starts: np.ndarray,
                lengths: np.ndarray, wanted: Sequence[str]) -> dict:
    """The ``wanted`` fields of the CDR messages ``buffer[starts[i]:starts[i] + lengths[i]]``
    as arrays (2-D for arrays and sequences).

    Messages of equal length whose length prefixes (strings, sequences) are those of a
    template message have its layout; they are decoded together, the rest in further groups.
    """
    count = len(starts)
    remaining = np.arange(count)
    pieces: list[tuple[np.ndarray, dict]] = []
    while len(remaining):
        first = remaining[0]
        size = int(lengths[first])
        template = memoryview(buffer[starts[first]:starts[first] + size].tobytes())
        if bytes(template[:2]) != b'\x00\x01':          # CDR little endian only
            raise _NotFast('not little-endian CDR')
        layout: dict = {}
        checks: list = []
        end = _cdr_layout(store, msgtype, template[4:], 0, '', layout, checks)
        if end > size - 4:
            raise _NotFast('message shorter than its layout')
        same = remaining[lengths[remaining] == size]
        block = buffer[starts[same][:, None] + np.arange(size)]
        keep = (block[:, 0] == 0) & (block[:, 1] == 1)
        for offset, value in checks:
            keep &= block[:, 4 + offset:8 + offset].copy().view('<u4')[:, 0] == value
        chosen = same[keep]
        block = block[keep]
        values = {}
        for path in wanted:
            if path not in layout:
                raise _NotFast(f'no primitive field {path}')
            offset, code, item_size, items = layout[path]
            width = item_size * (1 if items is None else items)
            column = block[:, 4 + offset:4 + offset + width].copy().view(
                '<' + code if item_size > 1 else code)
            values[path] = column[:, 0] if items is None else column
        pieces.append((chosen, values))
        remaining = np.setdiff1d(remaining, chosen, assume_unique=True)
    out: dict[str, np.ndarray] = {}
    for path in wanted:
        shapes = {values[path].shape[1:] for _chosen, values in pieces}
        if len(shapes) != 1:
            raise _NotFast(f'{path}: sequences of different lengths')
        first_values = pieces[0][1][path]
        column = np.empty((count,) + first_values.shape[1:], dtype=first_values.dtype)
        for chosen, values in pieces:
            column[chosen] = values[path]
        out[path] = column
    return out


def _decompress(compression: str, data: memoryview, size: int) -> bytes:
    if compression == 'zstd':
        import zstandard
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == '':
        return bytes(data)
    raise _NotFast(f'compression {compression!r}')


def _records(buffer, start: int, end: int):
    """``(opcode, body start, body end)`` of the records in ``buffer[start:end]``."""
    import struct

    pos = start
    while pos < end:
        opcode, length = struct.unpack_from('<BQ', buffer, pos)
        body = pos + 9
        pos = body + length
        if pos > end:
            raise _NotFast('record beyond its section')
        yield opcode, body, pos


def _mcap_string(buffer, at: int) -> tuple[str, int]:
    size = int.from_bytes(buffer[at:at + 4], 'little')
    return bytes(buffer[at + 4:at + 4 + size]).decode(), at + 4 + size


def _scan_mcap_fast(storage: Path, topics: Iterable[str]):
    """One pass over an MCAP file, verifying every CRC; the raw messages of ``topics``.

    Each chunk is decompressed once and checked against its CRC; its messages are found
    through the message index records after it (covered by the data section's CRC), checked
    against the records they point to and counted against the summary's statistics.
    Returns ``(schemas, channels, messages)``: schema id -> (name, encoding, text), channel id
    -> (topic, schema id), channel id -> (log times, payload starts in ``buffer``, payload
    lengths), and ``buffer``: the decompressed chunks one after the other (uint8). Raises
    :class:`_NotFast` for anything unusual, a damaged CRC included (read_bag then names the
    defect).
    """
    import struct

    data = storage.read_bytes()
    view = memoryview(data)
    if len(data) < 2 * _MAGIC_SIZE + _FOOTER_SIZE or data[:8] != _MCAP_MAGIC \
            or data[-8:] != _MCAP_MAGIC:
        raise _NotFast('no magic')
    footer_at = len(data) - _MAGIC_SIZE - _FOOTER_SIZE
    opcode, length, summary_start, _offsets, summary_crc = struct.unpack_from(
        '<BQQQI', data, footer_at)
    if opcode != _OP_FOOTER or length != _FOOTER_SIZE - 9 or not summary_start:
        raise _NotFast('no footer or no summary')
    if summary_crc and zlib.crc32(view[summary_start:footer_at + _FOOTER_SIZE - 4]) \
            != summary_crc:
        raise _NotFast('summary CRC')
    schemas: dict[int, tuple] = {}
    channels: dict[int, tuple] = {}
    counts: dict[int, int] | None = None
    for opcode, body, _end in _records(view, summary_start, footer_at):
        if opcode == _OP_SCHEMA:
            (schema,) = struct.unpack_from('<H', data, body)
            name, at = _mcap_string(view, body + 2)
            encoding, at = _mcap_string(view, at)
            schemas[schema] = (name, encoding, _mcap_string(view, at)[0])
        elif opcode == _OP_CHANNEL:
            channel, schema = struct.unpack_from('<HH', data, body)
            channels[channel] = (_mcap_string(view, body + 4)[0], schema)
        elif opcode == _OP_STATISTICS:
            at = body + 8 + 2 + 4 * 4 + 8 + 8
            (size,) = struct.unpack_from('<I', data, at)
            pairs = struct.iter_unpack('<HQ', view[at + 4:at + 4 + size])
            counts = dict(pairs)
    if counts is None:
        raise _NotFast('no statistics')
    wanted = {channel for channel, (topic, _schema) in channels.items() if topic in topics}
    found: dict[int, list] = {channel: [] for channel in wanted}
    content = None
    contents: list[bytes] = []
    base = 0                     # offset of the current chunk in the concatenated contents
    pos = _MAGIC_SIZE
    while True:
        if pos + 9 > summary_start:
            raise _NotFast('no data end')
        opcode, length = struct.unpack_from('<BQ', data, pos)
        body = pos + 9
        if opcode == _OP_DATA_END:
            (crc,) = struct.unpack_from('<I', data, body)
            if crc and zlib.crc32(view[:pos]) != crc:
                raise _NotFast('data section CRC')
            break
        if body + length > summary_start:
            raise _NotFast('record beyond the data section')
        if opcode == _OP_CHUNK:
            _start, _end, size, crc, name_size = struct.unpack_from('<QQQII', data, body)
            compression = bytes(view[body + 32:body + 32 + name_size]).decode()
            at = body + 32 + name_size
            (stored,) = struct.unpack_from('<Q', data, at)
            if content is not None:
                base += len(content)
            content = _decompress(compression, view[at + 8:at + 8 + stored], size)
            if len(content) != size or (crc and zlib.crc32(content) != crc):
                raise _NotFast('chunk CRC')
            contents.append(content)
        elif opcode == _OP_MESSAGE_INDEX:
            (channel,) = struct.unpack_from('<H', data, body)
            if channel in wanted:
                if content is None:
                    raise _NotFast('message index before any chunk')
                (size,) = struct.unpack_from('<I', data, body + 2)
                entries = np.frombuffer(view[body + 6:body + 6 + size], dtype='<u8')
                found[channel].append((base, len(content),
                                       entries.reshape(-1, 2)[:, 1].astype(np.int64)))
        elif opcode == _OP_MESSAGE:
            raise _NotFast('a message outside the chunks')
        pos = body + length
    buffer = np.frombuffer(b''.join(contents), dtype=np.uint8)
    messages: dict[int, tuple] = {}
    for channel, pieces in found.items():
        times, starts, sizes = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)], \
            [np.zeros(0, np.int64)]
        for chunk_base, chunk_size, offsets in pieces:
            if len(offsets) == 0:
                continue
            if offsets.max() + 31 > chunk_size or offsets.min() < 0:
                raise _NotFast('message index beyond its chunk')
            at = chunk_base + offsets
            head = buffer[at[:, None] + np.arange(31)]       # opcode .. publish time
            lengths = head[:, 1:9].copy().view('<u8')[:, 0].astype(np.int64)
            if np.any(head[:, 0] != _OP_MESSAGE) or np.any(
                    head[:, 9:11].copy().view('<u2')[:, 0] != channel) \
                    or np.any(offsets + 9 + lengths > chunk_size) or np.any(lengths < 22):
                raise _NotFast('message index does not match its chunk')
            times.append(head[:, 15:23].copy().view('<u8')[:, 0].astype(np.int64))
            starts.append(at + 31)
            sizes.append(lengths - 22)
        starts_all = np.concatenate(starts)
        if len(starts_all) != counts.get(channel, 0):
            raise _NotFast('message count differs from the statistics')
        messages[channel] = (np.concatenate(times), starts_all, np.concatenate(sizes))
    return schemas, channels, messages, buffer


def _fast_columns(path: Path, expected: Mapping[str, str],
                  fields: Mapping[str, Sequence[str]]) -> BagColumns:
    if not path.is_dir():
        raise _NotFast('a single storage file')
    files = _storage_files(path)
    if not files or any(f.suffix != '.mcap' for f in files):
        raise _NotFast('not MCAP')
    try:
        # What rosbags' reader takes from metadata.yaml, checked as strictly as it does.
        info = YAML(typ='safe').load((path / 'metadata.yaml').read_text())
        info = info['rosbag2_bagfile_information']
        listed = sorted(info['relative_file_paths'])
        if not (int(info['version']) <= 9 and info['storage_identifier'] == 'mcap'
                and (info.get('compression_mode', '') or 'none').lower() == 'none'):
            raise _NotFast('metadata: version, storage or compression')
        declared = {}
        for entry in info['topics_with_message_count']:
            topic = entry['topic_metadata']
            if topic['serialization_format'] != 'cdr':
                raise _NotFast('metadata: not CDR')
            parse_qos(topic.get('offered_qos_profiles', []))
            declared[topic['name']] = (topic['type'], int(entry['message_count']))
        int(info['duration']['nanoseconds'])
        start_ns = int(info['starting_time']['nanoseconds_since_epoch'])
        if not int(info['message_count']):
            start_ns = 2**63 - 1
    except Exception as error:  # noqa: BLE001 - read_bag names a garbled metadata.yaml
        raise _NotFast('metadata') from error
    if listed != sorted(f.name for f in files):
        raise _NotFast('files differ from metadata.yaml')
    found: dict[str, list] = {topic: [] for topic in expected}
    types: dict[str, tuple[str, str, str]] = {}
    buffers: list[np.ndarray] = []
    base = 0
    for storage in files:
        schemas, channels, messages, buffer = _scan_mcap_fast(storage, expected)
        for channel, (topic, schema) in channels.items():
            if topic in expected:
                if schema not in schemas:
                    raise _NotFast('channel without schema')
                if types.setdefault(topic, schemas[schema]) != schemas[schema]:
                    raise _NotFast('a topic of two types')
                times, starts, sizes = messages[channel]
                found[topic].append((times, starts + base, sizes))
        buffers.append(buffer)
        base += len(buffer)
    buffer = buffers[0] if len(buffers) == 1 else np.concatenate(buffers)
    # The topics, types and counts of metadata.yaml (what read_bag sees) must be the file's.
    if any(topic not in declared for topic in expected):
        raise _NotFast('a topic metadata.yaml does not list')
    for topic, (msgtype, count) in declared.items():
        if topic in expected and (types.get(topic, ('',))[0] != msgtype or count != sum(
                len(piece[0]) for piece in found[topic])):
            raise _NotFast('metadata.yaml differs from the MCAP file')
    columns: dict[str, dict[str, np.ndarray]] = {}
    timestamps: dict[str, np.ndarray] = {}
    for topic, msgtype in expected.items():
        times, starts, sizes = (np.concatenate([piece[k] for piece in found[topic]])
                                if found[topic] else np.zeros(0, np.int64) for k in range(3))
        if topic not in types or (msgtype is not None and types[topic][0] != msgtype) \
                or types[topic][1] != 'ros2msg' or not len(times):
            raise _NotFast('missing, mistyped or empty topic')   # read_bag's message
        name, _encoding, text = types[topic]
        store = get_typestore(Stores.EMPTY)
        store.register(get_types_from_msg(text, name))
        order = np.argsort(times, kind='stable')
        columns[topic] = _columns_of(store, name, buffer, starts[order], sizes[order],
                                     fields.get(topic, ()))
        timestamps[topic] = times[order]
    return BagColumns(columns, timestamps, start_ns)


def _field_of(message, path: str):
    for part in path.split('.'):
        message = getattr(message, part)
    return message


def read_bag_columns(path: Path | str, topics: Mapping[str, str | None],
                     fields: Mapping[str, Sequence[str]]) -> BagColumns:
    """Fields ``fields[topic]`` (dotted paths of primitive fields or primitive arrays, e.g.
    ``header.stamp.sec``, ``current``) of every message of ``topics`` (name -> expected type)
    as arrays: one entry per message in bag-time order, 2-D for an array field.

    The same checks and errors as :func:`read_bag` (every CRC of every MCAP file, topics
    present, of the type and not empty); much faster on MCAP bags (see the notes above), the
    same values as read_bag's messages. An array field whose length varies between messages
    is padded with NaN to the longest.
    """
    path = Path(path)
    expected = dict(topics)
    _check_is_bag(path)
    try:
        return _fast_columns(path, expected, fields)
    except _NotFast:
        pass
    contents = read_bag(path, expected)
    columns: dict[str, dict[str, np.ndarray]] = {}
    for topic in expected:
        columns[topic] = {}
        for field_path in fields.get(topic, ()):
            values = [_field_of(message, field_path) for message in contents.messages[topic]]
            if values and isinstance(values[0], (np.ndarray, list, tuple)):
                width = max(len(v) for v in values)
                array = np.full((len(values), width), np.nan)
                for row, value in enumerate(values):
                    array[row, :len(value)] = value
            else:
                array = np.asarray(values)
            columns[topic][field_path] = array
    return BagColumns(columns, {t: np.asarray(v, dtype=np.int64)
                                for t, v in contents.timestamps.items()}, contents.start_ns)


def read_messages(path: Path | str, topics: Mapping[str, str | None] | Sequence[str],
                  require_messages: bool = True) -> dict[str, list[tuple[int, object]]]:
    """:func:`read_bag` as ``{topic: [(bag timestamp ns, message), ...]}``."""
    contents = read_bag(path, topics, require_messages)
    return {topic: list(zip(contents.timestamps[topic], contents.messages[topic]))
            for topic in contents.messages}


def stamp_s(stamp) -> float:
    """A ``builtin_interfaces/Time`` in seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def require_finite(path: Path | str, what: str, values) -> np.ndarray:
    """``values`` as a float array; :class:`BagError` naming ``what`` if any entry is not finite
    (a recorded plant state or command never is: the command path rejects non-finite values)."""
    array = np.asarray(values, dtype=float)
    bad = np.count_nonzero(~np.isfinite(array))
    if bad:
        raise BagError(f'{path}: {bad} non-finite value(s) in {what} (corrupt bag?)')
    return array


# --- salvaging a recording that was never closed --------------------------------------------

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
        if source.suffix not in _STORAGE_SUFFIXES:
            raise BagError(f'{source} is not an .mcap or .db3 storage file')
        return source
    if not source.is_dir():
        raise BagError(f'{source}: no such bag')
    files = _storage_files(source)
    if len(files) != 1:
        raise BagError(f'{source} holds {len(files)} storage files (.mcap/.db3), expected one')
    return files[0]


def _rihs01(msgtype: str, msgdef: str) -> str:
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(msgdef, msgtype))
    return store.hash_rihs01(msgtype)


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

    check = _scan_mcap(storage, take)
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
            return _one_line(error)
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
