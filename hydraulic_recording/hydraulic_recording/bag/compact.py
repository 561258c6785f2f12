"""A smaller copy of a bag: chosen topics, unchanged, into a compressed MCAP bag (ROS-free)."""

from __future__ import annotations

from pathlib import Path

from hydraulic_recording.bag.errors import BagError
from hydraulic_recording.bag.writer import McapBagWriter

__all__ = ['compact_bag']


def compact_bag(source: Path | str, target: Path | str, topics: list[str]) -> Path:
    """Copy ``topics`` of ``source`` into a new MCAP bag ``target`` (zstd-compressed chunks with
    CRCs: :class:`~hydraulic_recording.bag.McapBagWriter`).

    For the small sample bags in ``bags/``: the messages (serialised bytes, timestamps,
    definitions, type hashes, QoS) are copied unchanged; ``ros2 bag``, ``rosbags`` and the
    ``mcap`` tools read the result.
    """
    from rosbags.rosbag2 import Reader

    source, target = Path(source), Path(target)
    if target.exists():
        raise BagError(f'{target} exists already, not overwriting.')
    with Reader(source) as reader:
        present = {c.topic for c in reader.connections}
        missing = [topic for topic in topics if topic not in present]
        if missing:
            raise BagError(f'{source} has no topic {", ".join(missing)}')
        writer = McapBagWriter(target)
        try:
            channels = {}
            for connection in reader.connections:
                if connection.topic in topics:
                    channels[connection.id] = writer.add_connection(
                        connection.topic, connection.msgtype, connection.msgdef.data,
                        connection.digest, connection.ext.offered_qos_profiles)
            chosen = [c for c in reader.connections if c.id in channels]
            for connection, timestamp, rawdata in reader.messages(connections=chosen):
                writer.write(channels[connection.id], timestamp, rawdata)
        except BaseException:
            writer.abort()
            raise
        writer.close({'compacted_from': str(source)})
    return target
