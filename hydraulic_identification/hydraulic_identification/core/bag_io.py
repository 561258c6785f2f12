"""Writing and reading rosbag2 bags with ``rosbags`` (ROS-free).

Writing: :class:`BagSink` opens and closes the ``rosbags`` writer explicitly. Its context
manager is avoided on purpose: in rosbags 0.11.9 ``Writer.__exit__`` *aborts* the bag when the
block is left by an exception (KeyboardInterrupt included), which loses the whole recording on
Ctrl-C. The recorder node closes the sink from its shutdown path instead.

Reading: :func:`read_messages` deserialises chosen topics with the message definitions stored
in the bag itself, so bags of our custom types open anywhere ``rosbags`` is installed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Sequence

from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

__all__ = ['BagError', 'BagSink', 'TopicCount', 'read_messages', 'register_type',
           'default_typestore', 'read_samples_and_answers']

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
_BASE_TYPES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
               'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}


class BagError(Exception):
    """A bag cannot be written or read as asked; the message names the culprit."""


def default_typestore() -> Typestore:
    """The ROS 2 Jazzy standard message types."""
    return get_typestore(Stores.ROS2_JAZZY)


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


@dataclass
class TopicCount:
    topic: str
    msgtype: str
    written: int = 0


@dataclass
class BagSink:
    """A rosbag2 bag being written (``storage``: ``mcap`` or ``sqlite3``)."""

    path: Path
    storage: str = 'mcap'
    typestore: Typestore = field(default_factory=default_typestore)

    def __post_init__(self) -> None:
        self.path = Path(self.path)
        if self.storage not in STORAGES:
            raise BagError(f'storage {self.storage!r} is not one of {", ".join(STORAGES)}')
        if self.path.exists():
            raise BagError(f'{self.path} exists already, not overwriting.')
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = Writer(self.path, version=9, storage_plugin=STORAGES[self.storage])
        self._writer.open()
        self._connections: list = []
        self.counts: list[TopicCount] = []
        self.closed = False

    def add_topic(self, topic: str, msgtype: str) -> int:
        """Register a topic; returns the handle for :meth:`write`."""
        connection = self._writer.add_connection(topic, msgtype, typestore=self.typestore)
        self._connections.append(connection)
        self.counts.append(TopicCount(topic, msgtype))
        return len(self._connections) - 1

    def write(self, handle: int, timestamp_ns: int, rawdata: bytes) -> None:
        """Write one CDR-serialised message (as it travelled over DDS)."""
        self._writer.write(self._connections[handle], timestamp_ns, rawdata)
        self.counts[handle].written += 1

    def close(self) -> list[TopicCount]:
        """Finish the bag: flush, write the index and ``metadata.yaml``. Idempotent."""
        if not self.closed:
            self.closed = True
            self._writer.close()
        return self.counts


def read_messages(path: Path | str, topics: Sequence[str]) -> dict[str, list[tuple[int, object]]]:
    """All messages of ``topics`` as ``{topic: [(bag timestamp ns, message), ...]}``.

    A topic missing from the bag raises :class:`BagError` listing what the bag has.
    """
    path = Path(path)
    if not (path / 'metadata.yaml').exists():
        raise BagError(f'{path} is not a rosbag2 bag (no metadata.yaml)')
    out: dict[str, list[tuple[int, object]]] = {topic: [] for topic in topics}
    with AnyReader([path], default_typestore=default_typestore()) as reader:
        available = {connection.topic for connection in reader.connections}
        missing = [topic for topic in topics if topic not in available]
        if missing:
            raise BagError(f'{path} has no topic {", ".join(missing)}; it has '
                           f'{", ".join(sorted(available))}')
        connections = [c for c in reader.connections if c.topic in out]
        for connection, timestamp, rawdata in reader.messages(connections=connections):
            out[connection.topic].append((timestamp, reader.deserialize(rawdata,
                                                                        connection.msgtype)))
    return out


def read_samples_and_answers(path: Path | str, state_topic: str,
                             command_topic: str) -> tuple[list, list]:
    """A closed-loop run: its sensor samples and the commands answering them, each in sequence
    order with one message per sequence number (the plant may repeat its first sample while it
    waits for the controller, and the controller answers each repetition)."""
    messages = read_messages(path, [state_topic, command_topic])
    states: dict[int, object] = {}
    for _stamp, state in messages[state_topic]:
        states.setdefault(state.sequence, state)
    commands: dict[int, object] = {}
    for _stamp, command in messages[command_topic]:
        commands.setdefault(command.sensor_sequence, command)
    return ([states[key] for key in sorted(states)],
            [commands[key] for key in sorted(commands)])
