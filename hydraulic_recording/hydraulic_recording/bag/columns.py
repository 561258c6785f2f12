"""Reading chosen fields of a bag fast: :func:`read_bag_columns`, a hand-written MCAP/CDR
column scanner (ROS-free: numpy).

``read_bag`` deserialises every message into an object (rosbags: about 100 us each, so 20 s for
the 200 000 messages of a 100 s crane bag on a loaded 2-core machine) after verify_mcap has
decompressed and parsed every chunk once (the mcap package's Python record parser: several
seconds for the message indexes alone). :func:`read_bag_columns` reads each MCAP file once into
memory, checks the same CRCs on the way (each chunk decompressed once, zlib.crc32 over the
content, the data section and the summary), and decodes only the asked-for fields of all
messages of a topic at once with numpy, from the CDR layout the bag's own message definition
gives. Anything it does not handle itself - a defect, an unusual file, a type it cannot lay
out - goes to ``read_bag``, so every error is ``read_bag``'s own, word for word.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path
from typing import Iterable, Mapping, NamedTuple, Sequence

import numpy as np
from rosbags.interfaces import Nodetype
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys.store import Typestore
from ruamel.yaml import YAML

from hydraulic_recording.bag.layout import check_is_bag, storage_files
from hydraulic_recording.bag.message_types import definition_store
from hydraulic_recording.bag.reader import read_bag
from hydraulic_recording.bag.verify import FOOTER_SIZE, MAGIC_SIZE

__all__ = ['BagColumns', 'read_bag_columns']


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
    data = storage.read_bytes()
    view = memoryview(data)
    if len(data) < 2 * MAGIC_SIZE + FOOTER_SIZE or data[:8] != _MCAP_MAGIC \
            or data[-8:] != _MCAP_MAGIC:
        raise _NotFast('no magic')
    footer_at = len(data) - MAGIC_SIZE - FOOTER_SIZE
    opcode, length, summary_start, _offsets, summary_crc = struct.unpack_from(
        '<BQQQI', data, footer_at)
    if opcode != _OP_FOOTER or length != FOOTER_SIZE - 9 or not summary_start:
        raise _NotFast('no footer or no summary')
    if summary_crc and zlib.crc32(view[summary_start:footer_at + FOOTER_SIZE - 4]) \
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
    pos = MAGIC_SIZE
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
    files = storage_files(path)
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
        store = definition_store(name, text)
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
    check_is_bag(path)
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
