"""Direct delivery between the nodes of one composed process: the loop's critical path as calls.

Composed (``compose plant_sim ... -- force_controller ...``), the plant's sample and the
controller's command still cross DDS inside the process: serialised, queued for the executor,
deserialised, one callback each way. Measured with ``bench.hop_breakdown --composed``, those two
hand-overs were 60 % of the round trip (184 + 131 of 489 us at the median). ros2_control's
controller manager has no such hop: it calls each controller's ``update()`` in its own loop and
keeps topics for the outside. This module does the same for our topics, without changing them:

* a subscriber that can take a message by a call registers a **sink** for its topic (resolved
  name and message type): :meth:`LocalDelivery.add_sink`;
* a publisher of that topic in the same process calls :meth:`LocalDelivery.deliver` *before*
  its DDS ``publish``; every sink registered from the calling thread gets the message object at
  once (a sink registered from another thread is skipped: its node's callbacks run there, and a
  call from here would race them);
* the DDS copy still goes out (the recorder, ``ros2 topic echo``, other processes), and also
  reaches the sink's own DDS subscription a little later. The sink's :meth:`Sink.seen` drops
  exactly those copies: it keeps the keys of the last :data:`SEEN_KEYS` direct deliveries, and a
  DDS message with one of them was handled already. Any other message - another publisher, a
  restarted plant - goes the usual way.

Nothing is delivered directly unless the process enabled it (:meth:`LocalDelivery.enable`,
``run_nodes`` for a composed process, off with ``compose --dds-only``), and a node removes its
sinks when it is destroyed. The payload is the publisher's message object, valid only during
the call: a sink that keeps it must copy it (the plant hands out a new sample message per step).
ROS-free: a sink is any callable, a key any hashable value.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from typing import Any, Callable, Hashable

__all__ = ['LocalDelivery', 'Sink', 'SEEN_KEYS', 'LOCAL']

#: direct deliveries whose DDS copy a sink still recognises; the copy normally arrives within a
#: step or two, so 256 covers a quarter of a second of backlog at 1 kHz.
SEEN_KEYS = 256


class Sink:
    """One subscriber's direct entry: ``handler(message)`` plus the keys of what it took."""

    __slots__ = ('topic', 'message_type', 'handler', 'key', 'thread', 'owner', 'delivered',
                 'copies_dropped', '_seen')

    def __init__(self, topic: str, message_type: type, handler: Callable[[Any], None],
                 key: Callable[[Any], Hashable], thread: int, owner: object) -> None:
        self.topic = topic
        self.message_type = message_type
        self.handler = handler
        self.key = key
        self.thread = thread
        self.owner = owner
        self.delivered = 0          # messages taken by a call
        self.copies_dropped = 0     # their DDS copies, recognised and dropped
        self._seen: OrderedDict[Hashable, None] = OrderedDict()

    def take(self, message: Any) -> None:
        """A direct delivery: note its key, run the handler."""
        seen = self._seen
        seen[self.key(message)] = None
        if len(seen) > SEEN_KEYS:
            seen.popitem(last=False)
        self.delivered += 1
        self.handler(message)

    def seen(self, message: Any) -> bool:
        """Whether ``message`` (from DDS) is the copy of a direct delivery; such a copy is
        forgotten once recognised, so a second identical message would pass."""
        if not self._seen:
            return False
        key = self.key(message)
        if key in self._seen:
            del self._seen[key]
            self.copies_dropped += 1
            return True
        return False


class LocalDelivery:
    """The process's sinks by ``(topic, message type)``; see the module docstring."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._sinks: dict[tuple[str, type], tuple[Sink, ...]] = {}
        self.enabled = False

    def enable(self, enabled: bool = True) -> None:
        """Direct delivery on (a composed process) or off (every sink added later is inert)."""
        self.enabled = enabled

    def add_sink(self, topic: str, message_type: type, handler: Callable[[Any], None],
                 key: Callable[[Any], Hashable], owner: object) -> Sink | None:
        """Register ``handler`` for ``topic``; None (nothing registered) unless enabled. The
        calling thread is the one whose publishers may call it."""
        if not self.enabled:
            return None
        sink = Sink(topic, message_type, handler, key, threading.get_ident(), owner)
        with self._lock:
            entry = (topic, message_type)
            self._sinks[entry] = self._sinks.get(entry, ()) + (sink,)
        return sink

    def remove(self, owner: object) -> None:
        """Every sink of ``owner`` out (its node is destroyed, or spins in another thread)."""
        with self._lock:
            self._sinks = {entry: kept for entry, sinks in self._sinks.items()
                           if (kept := tuple(s for s in sinks if s.owner is not owner))}

    def has_sinks(self, topic: str, message_type: type) -> bool:
        """Whether a publisher of ``topic`` has anyone to call (cheap; per publish)."""
        return (topic, message_type) in self._sinks

    def deliver(self, topic: str, message_type: type, message: Any) -> int:
        """Call every sink of ``topic`` registered from this thread; how many took it."""
        sinks = self._sinks.get((topic, message_type))
        if not sinks:
            return 0
        here = threading.get_ident()
        taken = 0
        for sink in sinks:
            if sink.thread == here:
                sink.take(message)
                taken += 1
        return taken

    def clear(self) -> None:
        """No sinks, disabled (the process's nodes are gone)."""
        with self._lock:
            self._sinks = {}
        self.enabled = False


#: the process's registry (one per process, as the nodes of one process share one executor).
LOCAL = LocalDelivery()
