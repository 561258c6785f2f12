"""Verifying MCAP files: every CRC (each chunk's content, the data section, the summary) in one
pass with the ``mcap`` package's stream reader, each damaged chunk named with its topics and
the time range of its messages. :func:`scan_mcap` is also the salvage's reader: it hands the
records of every intact chunk on."""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, NamedTuple

from mcap.reader import make_reader
from mcap.records import Channel, Chunk, DataEnd, Footer, MessageIndex, Schema
from mcap.stream_reader import (CRCValidationError, StreamReader, breakup_chunk,
                                get_chunk_data_stream)

from hydraulic_recording.bag.errors import BagError, one_line

__all__ = ['DamagedChunk', 'McapCheck', 'scan_mcap', 'verify_mcap', 'FOOTER_SIZE', 'MAGIC_SIZE']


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
FOOTER_SIZE = 1 + 8 + 8 + 8 + 4
MAGIC_SIZE = 8


def _summary_crc_ok(storage: Path, footer: Footer) -> bool | None:
    """The footer's CRC over the summary section and the footer's own leading fields."""
    if not footer.summary_crc or not footer.summary_start:
        return None
    footer_start = storage.stat().st_size - MAGIC_SIZE - FOOTER_SIZE
    with storage.open('rb') as stream:
        stream.seek(footer.summary_start)
        covered = stream.read(footer_start + FOOTER_SIZE - 4 - footer.summary_start)
    return zlib.crc32(covered) == footer.summary_crc


def _summary_topics(storage: Path) -> dict[int, str]:
    """Channel id -> topic from the file's summary, if it has a readable one."""
    try:
        with storage.open('rb') as stream:
            summary = make_reader(stream).get_summary()
    except Exception:  # noqa: BLE001 - a damaged or missing summary: no names from it
        return {}
    return {} if summary is None else {i: c.topic for i, c in summary.channels.items()}


def scan_mcap(storage: Path, take: Callable[[list], None] | None = None) -> McapCheck:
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
                        damaged.append((offset, record, one_line(error), last_damaged))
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
                check.stopped = one_line(error)
        except Exception as error:  # noqa: BLE001 - where the damage starts, reading stops
            # A record cut by the end of the file (a killed writer) is no damage: the file
            # ends there.
            cut = type(error).__name__ == 'EndOfFile' or stream.tell() >= size
            check.stopped = 'end of the complete chunks' if cut else one_line(error)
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
    check = scan_mcap(Path(path))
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
