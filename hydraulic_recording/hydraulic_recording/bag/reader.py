"""Reading bags (ROS-free: ``rosbags``).

:func:`read_bag` is the one reader of every analysis. It first verifies every MCAP file it
opens (:func:`~hydraulic_recording.bag.verify.verify_mcap`: the CRC of every chunk, of the data
section and of the summary), then deserialises the chosen topics with the message definitions
stored in the bag itself (so bags of our custom types open anywhere ``rosbags`` is installed).
Every way a bag can be unusable - missing, not a bag, never closed, truncated, corrupt (a
damaged chunk is named with its topics and time range), a topic missing, of the wrong type or
empty - is one :class:`BagError` whose message names the file and the defect.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, NamedTuple, Sequence

import numpy as np
from rosbags.highlevel import AnyReader

from hydraulic_recording.bag.errors import BagError, one_line
from hydraulic_recording.bag.layout import check_is_bag, storage_files
from hydraulic_recording.bag.message_types import default_typestore
from hydraulic_recording.bag.verify import verify_mcap

__all__ = ['BagContents', 'read_bag', 'read_messages', 'stamp_s', 'require_finite']


class BagContents(NamedTuple):
    """Messages of the topics asked for, each in bag order, with their bag timestamps."""

    messages: dict[str, list]         # topic -> deserialised messages
    timestamps: dict[str, list[int]]  # topic -> bag (receive) time of each message [ns]
    start_ns: int                     # bag time of the bag's first message [ns]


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
    check_is_bag(path)
    for storage in storage_files(path) if path.is_dir() else [path]:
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
                       f'{one_line(error)}') from None
    if require_messages:
        empty = [topic for topic in expected if not messages[topic]]
        if empty:
            raise BagError(f'{path}: no messages on {", ".join(empty)}')
    return BagContents(messages, timestamps, start_ns)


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
