"""The non-critical publisher (hydraulic_common.noncritical_publisher): hands over, drops
rather than blocks, delivers in order, inline under use_sim_time, reported in /diagnostics."""

from __future__ import annotations

import threading

import pytest
from rclpy.parameter import Parameter
from std_msgs.msg import String

from hydraulic_common.core.diagnostics import OK, WARN, noncritical_report
from hydraulic_common.node_runtime import StoppableNode
from hydraulic_common.noncritical_publisher import (MODE_VARIABLE, NonCriticalPublisher,
                                                    _rcl_function)

TOPIC = '/noncritical_test'


@pytest.fixture
def node(ros_context, ros_executor):
    made = []

    def make(name='noncritical_node', **kwargs):
        created = StoppableNode(name, context=ros_context, **kwargs)
        ros_executor.add_node(created)
        made.append(created)
        return created

    yield make
    for created in made:
        ros_executor.remove_node(created)
        created.destroy_node()


def _subscriber(node, received):
    return node.create_subscription(String, TOPIC, lambda m: received.append(m.data), 1000)


def test_librcl_is_reachable_through_ctypes():
    # The thread mode's point: the DDS write runs with the GIL released (ctypes), not through
    # rclpy's publish, which keeps it. Both installs (wheels, apt) load librcl.
    assert _rcl_function() is not None


def test_thread_mode_delivers_every_message_in_order(node, spin_until, monkeypatch):
    monkeypatch.delenv(MODE_VARIABLE, raising=False)
    publisher_node = node()
    received: list[str] = []
    _subscriber(node('noncritical_listener'), received)
    publisher = publisher_node.create_noncritical_publisher(String, TOPIC, 1000)
    assert publisher.mode == 'thread'
    assert spin_until(lambda: publisher.get_subscription_count() == 1)
    message = String()
    for index in range(50):
        message.data = f'm{index}'       # reused: publish() serialises at once
        publisher.publish(message)
    assert spin_until(lambda: len(received) == 50), received
    assert received == [f'm{index}' for index in range(50)]
    # The writer counts a write once it has returned, which may be after the delivery.
    assert spin_until(lambda: publisher.published == 50), publisher.published
    assert (publisher.dropped, publisher.failed) == (0, 0)


def test_a_blocked_writer_drops_the_oldest_and_never_blocks_the_caller(node, monkeypatch):
    monkeypatch.delenv(MODE_VARIABLE, raising=False)
    publisher = NonCriticalPublisher(node(), String, TOPIC, 10, queue_depth=20)
    entered, release = threading.Event(), threading.Event()
    written: list[bytes] = []

    def stuck_write(data: bytes) -> bool:   # a DDS write that does not return
        entered.set()
        release.wait()
        written.append(data)
        return True

    publisher._write_one = stuck_write
    publisher.publish(String(data='first'))
    assert entered.wait(10.0), 'the writer never took the first message'
    # The writer is stuck: every publish() below must return at once (the test would hang
    # here otherwise), the queue holds 20, the 10 oldest beyond that are dropped.
    for index in range(30):
        publisher.publish(String(data=f'm{index}'))
    assert publisher.dropped == 10
    release.set()
    publisher.close()
    assert len(written) == 21                # 'first' + the newest 20
    assert written[-1].endswith(b'm29\x00')  # CDR string: NUL-terminated, newest last


def test_inline_under_use_sim_time_and_by_the_environment(node, monkeypatch):
    monkeypatch.delenv(MODE_VARIABLE, raising=False)
    sim_time = node('sim_time_node',
                    parameter_overrides=[Parameter('use_sim_time', value=True)])
    assert sim_time.create_noncritical_publisher(String, TOPIC, 10).mode == 'inline'
    monkeypatch.setenv(MODE_VARIABLE, 'inline')
    assert node('forced_inline').create_noncritical_publisher(String, TOPIC, 10).mode == 'inline'
    monkeypatch.setenv(MODE_VARIABLE, 'sideways')
    with pytest.raises(ValueError, match='thread or inline'):
        node('bad_mode').create_noncritical_publisher(String, TOPIC, 10)


def test_after_close_a_publish_is_dropped_not_written(node, monkeypatch):
    monkeypatch.delenv(MODE_VARIABLE, raising=False)
    publisher = node().create_noncritical_publisher(String, TOPIC, 10)
    publisher.close()
    publisher.close()                        # twice is fine
    publisher.publish(String(data='late'))
    assert (publisher.dropped, publisher.published) == (1, 0)


def test_drops_are_reported_in_diagnostics():
    assert noncritical_report({'/a': 0, '/b': 0}).level == OK
    report = noncritical_report({'/a': 0, '/b': 3})
    assert report.level == WARN
    assert '3 dropped (most on /b)' in report.message
    assert report.value('dropped /b') == '3'


def test_inline_in_a_composed_process(node, monkeypatch):
    # Composed, the writer threads would share the process's GIL with every node's callbacks.
    import hydraulic_common.node_runtime as runtime

    monkeypatch.delenv(MODE_VARIABLE, raising=False)
    monkeypatch.setattr(runtime, '_composed', True)
    assert node('composed_node').create_noncritical_publisher(String, TOPIC, 10).mode == 'inline'
    monkeypatch.setattr(runtime, '_composed', False)
    assert node('alone_node').create_noncritical_publisher(String, TOPIC, 10).mode == 'thread'
