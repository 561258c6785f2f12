"""The direct delivery of a composed process: who is called, and which DDS copies are dropped."""

from __future__ import annotations

import threading
from types import SimpleNamespace

from hydraulic_common.core.local_delivery import SEEN_KEYS, LocalDelivery


def _message(sequence: int) -> SimpleNamespace:
    return SimpleNamespace(sequence=sequence)


def _key(message) -> int:
    return message.sequence


def test_nothing_is_registered_unless_the_process_enabled_it():
    links = LocalDelivery()
    taken = []
    assert links.add_sink('/a', SimpleNamespace, taken.append, _key, owner='n') is None
    assert not links.has_sinks('/a', SimpleNamespace)
    assert links.deliver('/a', SimpleNamespace, _message(1)) == 0 and taken == []


def test_a_publisher_calls_the_sinks_of_its_topic_and_type_only():
    links = LocalDelivery()
    links.enable()
    a, b, other_type = [], [], []
    links.add_sink('/a', SimpleNamespace, a.append, _key, owner='n1')
    links.add_sink('/a', SimpleNamespace, b.append, _key, owner='n2')
    links.add_sink('/a', dict, other_type.append, _key, owner='n3')
    message = _message(7)
    assert links.deliver('/a', SimpleNamespace, message) == 2
    assert a == [message] and b == [message] and other_type == []
    assert links.deliver('/b', SimpleNamespace, message) == 0


def test_a_sink_registered_in_another_thread_is_not_called_from_this_one():
    # Its node's callbacks run in that thread: a call from here would race them.
    links = LocalDelivery()
    links.enable()
    taken = []
    thread = threading.Thread(target=links.add_sink,
                              args=('/a', SimpleNamespace, taken.append, _key, 'n'))
    thread.start()
    thread.join()
    assert links.has_sinks('/a', SimpleNamespace)
    assert links.deliver('/a', SimpleNamespace, _message(1)) == 0 and taken == []


def test_the_dds_copy_of_a_direct_delivery_is_dropped_once_and_nothing_else():
    links = LocalDelivery()
    links.enable()
    sink = links.add_sink('/a', SimpleNamespace, lambda m: None, _key, owner='n')
    for sequence in range(3):
        links.deliver('/a', SimpleNamespace, _message(sequence))
    assert not sink.seen(_message(99))            # another publisher's message
    assert [sink.seen(_message(s)) for s in (1, 0, 2)] == [True, True, True]
    assert not sink.seen(_message(1))             # recognised once: a true repeat passes
    assert (sink.delivered, sink.copies_dropped) == (3, 3)


def test_a_sink_remembers_only_the_latest_deliveries():
    links = LocalDelivery()
    links.enable()
    sink = links.add_sink('/a', SimpleNamespace, lambda m: None, _key, owner='n')
    for sequence in range(SEEN_KEYS + 10):
        links.deliver('/a', SimpleNamespace, _message(sequence))
    assert not sink.seen(_message(0))
    assert sink.seen(_message(SEEN_KEYS + 9)) and sink.seen(_message(10))


def test_a_destroyed_node_takes_its_sinks_along_and_clear_disables():
    links = LocalDelivery()
    links.enable()
    kept = []
    links.add_sink('/a', SimpleNamespace, lambda m: None, _key, owner='gone')
    links.add_sink('/a', SimpleNamespace, kept.append, _key, owner='stays')
    links.remove('gone')
    assert links.deliver('/a', SimpleNamespace, _message(1)) == 1 and len(kept) == 1
    links.remove('stays')
    assert not links.has_sinks('/a', SimpleNamespace)
    links.clear()
    assert not links.enabled
