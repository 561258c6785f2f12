"""QoS of the project's topics, in one place so publishers, subscribers and the recorder agree.

The 1 kHz streams (sensor samples, valve commands, controller status) are RELIABLE:

* publishers keep the last ``STREAM_HISTORY`` samples, so a reader that falls behind for a
  moment - the bag recorder while it writes a chunk - still receives every sample (a reliable
  KEEP_LAST writer resends only what is still in its history);
* publishers are TRANSIENT_LOCAL: a reader that asks for it (the bag recorder does when every
  publisher of a topic offers it, as ``ros2 bag record`` does) receives on matching what the
  writer published before, up to that history. A controller restarted while a recording runs
  commands the plant before the recorder's DDS participant has matched its writers (2.8 s on
  a loaded machine, ``make soak``); with VOLATILE writers those samples were lost to the bag;
* controllers and plants subscribe VOLATILE with a short queue: in lockstep only one sample is
  ever outstanding, and in realtime a backlog of old samples is worth nothing to a control
  loop. Other subscribers of a whole stream (a probe of ``plant_status``, a controller's
  ``~/reference``) use ``STREAM_SUBSCRIBER_QOS``: volatile, so they match any publisher and
  take nothing from before they subscribed.

A reliable transient-local publisher is compatible with reliable and best-effort, volatile and
transient-local subscribers (``ros2 bag record`` and ``ros2 topic echo`` included: both then
subscribe transient-local and first receive up to their queue depth of older samples).

Why not best effort for the streams: it saves little per publish, but a lost sample or answer
would be a lockstep timeout and a different result, and a hole in the recording.

What TRANSIENT_LOCAL costs (Fast DDS 2.14; ``python -m bench.writer_history``, figures in
``docs/safety.md``, Soak, measured with the 10-s history used before): a volatile writer drops
a sample once every reader has acknowledged it, a transient-local one keeps its full history -
about 4 MB more per 1 kHz writer with the 10-s history, filled in its first
``STREAM_HISTORY_S``, and 7-16 us more thread CPU per publish (it removes its oldest
sample each time; less with a shallower history). A volatile writer also keeps up to that
history for a reader that died (a controller killed) until its DDS lease ends: the same kind of
memory, taken at the first kills instead of at the start. ``plant_status`` uses
:func:`stream_publisher_qos` of its rate, so that its history too spans ``STREAM_HISTORY_S``
and is full within it.
"""

import math

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ['STREAM_HISTORY_S', 'STREAM_HISTORY', 'READER_HISTORY', 'STREAM_PUBLISHER_QOS',
           'STREAM_SUBSCRIBER_QOS',
           'CONTROL_SUBSCRIBER_QOS', 'RECORDER_QOS', 'STATUS_QOS', 'LATCHED_QOS',
           'stream_publisher_qos']

#: [s] A stream writer's history: long enough for a recorder that falls behind or matches a
#: new writer late, short enough that matching a new reader does not hold the writer (the
#: loop) for long. Fast DDS works through the whole history under the writer's lock when a
#: reader matches; kill storms (``bench.kill_storm``, 9 kills, loop under SCHED_FIFO) measured
#: the plant's longest gap at a kill median 15.6-51 ms, max 123 ms with 10 s; 1.8 ms, max
#: 14 ms with 1 s; 2.3 ms, max 9 ms with 0.2 s (the machine's own stalls from there down).
STREAM_HISTORY_S = 1.0
STREAM_HISTORY = 1000    # samples: STREAM_HISTORY_S at 1 kHz
#: A whole-stream subscriber's queue (the recorder's): what it has received but not yet taken.
#: It covers the recorder's lag - 1019 ms once in the 30-min soak of 2026-12-23 with the
#: recorder at normal priority under a SCHED_FIFO loop, which lost 770 samples per stream to
#: a 1000-deep queue - and costs the reader's memory only: a writer's match works through
#: the writer's history, not the reader's.
READER_HISTORY = 10000


def stream_publisher_qos(rate_hz: float) -> QoSProfile:
    """``STREAM_PUBLISHER_QOS`` for a topic published at ``rate_hz``: a history of
    ``STREAM_HISTORY_S`` (at least one sample, at most ``STREAM_HISTORY``)."""
    depth = min(STREAM_HISTORY, max(1, math.ceil(STREAM_HISTORY_S * rate_hz)))
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


STREAM_PUBLISHER_QOS = stream_publisher_qos(1000.0)
STREAM_SUBSCRIBER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=READER_HISTORY,
                                   reliability=ReliabilityPolicy.RELIABLE,
                                   durability=DurabilityPolicy.VOLATILE)
CONTROL_SUBSCRIBER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5,
                                    reliability=ReliabilityPolicy.RELIABLE,
                                    durability=DurabilityPolicy.VOLATILE)
# The recorder adapts reliability and durability to the publishers' offers (bag_recorder).
RECORDER_QOS = STREAM_SUBSCRIBER_QOS
STATUS_QOS = STREAM_PUBLISHER_QOS
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
