"""Writing rosbag2 bags (ROS-free: ``mcap`` and ``rosbags``).

:class:`BagSink` writes what the recorder receives. MCAP (the default) goes through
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
computer). What a killed recording left is turned into an ordinary bag by
:func:`~hydraulic_recording.bag.salvage.salvage_bag`.

This module imports only the writing side (no reader, no verifier: ``rosbags.highlevel`` and
``mcap.reader`` cost the recorder a second of start-up on a loaded machine); keep it so.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from io import StringIO
from pathlib import Path
from typing import Callable, Mapping, Sequence

from mcap.data_stream import RecordBuilder
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType
from mcap.writer import Writer as McapWriter
from rosbags.interfaces import Qos
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.typesys.store import Typestore
from ruamel.yaml import YAML

from hydraulic_common.core.atomic_file import write_atomically
from hydraulic_recording.bag.errors import BagError, one_line
from hydraulic_recording.bag.layout import COUNTS_FILE
from hydraulic_recording.bag.message_types import default_typestore

__all__ = ['STORAGES', 'BagSink', 'TopicCount', 'McapBagWriter']

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}


# --- one MCAP file --------------------------------------------------------------------------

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


# --- the recorder's sink -------------------------------------------------------------------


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
                  offered_qos_profiles: Sequence[Qos] = (), msgdef: str | None = None) -> int:
        """Register a topic; returns the handle for :meth:`write`.

        ``offered_qos_profiles``: the QoS of the topic's publishers (``metadata.yaml`` and the
        MCAP channel carry them, as rosbag2 does, so that a player can offer the same).
        ``msgdef``: the definition to store (the recorder gives rosbag2's, ``.msg`` comments
        included: :func:`~hydraulic_recording.bag.message_types.full_definition`); None: the
        one the typestore generates, without comments.
        """
        if msgdef is None:
            msgdef, _ = self.typestore.generate_msgdef(msgtype, ros_version=2)
        rihs01 = self.typestore.hash_rihs01(msgtype)
        if self._mcap is not None:
            connection = self._mcap.add_connection(topic, msgtype, msgdef, rihs01,
                                                   offered_qos_profiles)
        else:
            connection = self._writer.add_connection(topic, msgtype, msgdef=msgdef,
                                                     rihs01=rihs01,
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
                           f'{one_line(error)}') from error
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
