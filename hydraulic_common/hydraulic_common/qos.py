"""QoS of the project's topics, in one place so publishers, subscribers and the recorder agree.

The 1 kHz streams (sensor samples, valve commands, controller status, the standard-message
mirrors) have two profiles, chosen by the node's clock (:func:`stream_qos`):

* **realtime** (wall clock): BEST_EFFORT, VOLATILE - as ROS's ``sensor_data`` profile and
  ros2_control's state streams. A reliable writer repairs what a reader lost: it answers
  negative acknowledgements and sends heartbeats from Fast DDS's service threads, under the
  participant's send lock that the loop's own ``publish()`` needs. A reader that fell behind
  (a recorder on a loaded machine) then held the loop: kill storms of 40 kills with a
  recorder, a second controller and an echo (2026-12-24 06:26-06:33 UTC, another test suite
  running beside them) gave 54-57 plant ``publish()`` calls over 5 ms (max 20-39 ms) with the
  kills and 585-600 without any kill, against 1 (max 5.1 ms) and 0 (max 2.2 ms) best effort.
  A repaired 1 kHz sample arrives too late to be used anyway; what a best-effort reader
  misses it counts by ``sequence``.
* **lockstep** (``use_sim_time``; the plant's ``mode:=lockstep``): RELIABLE, TRANSIENT_LOCAL,
  as before - a lost sample or answer would be a lockstep timeout and a different result, and a
  hole in the recording, and a lockstep run has no deadline to keep:

  * publishers keep the last ``STREAM_HISTORY`` samples, so a reader that falls behind for a
    moment - the bag recorder while it writes a chunk - still receives every sample (a
    reliable KEEP_LAST writer resends only what is still in its history);
  * publishers are TRANSIENT_LOCAL: a reader that asks for it (the bag recorder does when
    every publisher of a topic offers it, as ``ros2 bag record`` does) receives on matching
    what the writer published before, up to that history.

Subscribers follow their node's clock the same way (:func:`control_subscriber_qos`,
:func:`stream_subscriber_qos`): best effort in realtime, which also matches a reliable
publisher; reliable in lockstep. The recorder adapts to what the publishers offer
(``bag_recorder``), as ``ros2 bag record`` does. Controllers and plants subscribe VOLATILE with
a short queue: in lockstep only one sample is ever outstanding, and in realtime a backlog of
old samples is worth nothing to a control loop. Other subscribers of a whole stream (a probe of
``plant_status``, a controller's ``~/reference``) take nothing from before they subscribed.

What TRANSIENT_LOCAL costs (Fast DDS 2.14; ``python -m bench.writer_history``, figures in
``docs/safety.md``, Soak, measured with the 10-s history used before): a volatile writer drops
a sample once every reader has acknowledged it, a transient-local one keeps its full history -
about 4 MB more per 1 kHz writer with the 10-s history, filled in its first
``STREAM_HISTORY_S``, and 7-16 us more thread CPU per publish (it removes its oldest
sample each time; less with a shallower history). ``plant_status`` uses
:func:`stream_publisher_qos` of its rate, so that its history too spans ``STREAM_HISTORY_S``
and is full within it.
"""

import copy
import math

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ['STREAM_HISTORY_S', 'STREAM_HISTORY', 'READER_HISTORY', 'REALTIME_HISTORY',
           'STREAM_PUBLISHER_QOS', 'STREAM_SUBSCRIBER_QOS', 'CONTROL_SUBSCRIBER_QOS',
           'REALTIME_STREAM_QOS', 'RECORDER_QOS', 'LATCHED_QOS',
           'stream_publisher_qos', 'stream_qos', 'control_subscriber_qos',
           'stream_subscriber_qos']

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
#: A best-effort writer's history: nothing is ever resent from it, so it only needs to hold
#: the sample being sent.
REALTIME_HISTORY = 10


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
#: Every 1 kHz stream of a realtime node (module docstring).
REALTIME_STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=REALTIME_HISTORY,
                                 reliability=ReliabilityPolicy.BEST_EFFORT,
                                 durability=DurabilityPolicy.VOLATILE)


def _best_effort(profile: QoSProfile) -> QoSProfile:
    return QoSProfile(history=profile.history, depth=profile.depth,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


# Each function returns a profile of its own: rclpy writes a publisher's or subscription's
# qos_overrides parameters into the profile it is given, which must not reach other endpoints.

def stream_qos(realtime: bool, rate_hz: float = 1000.0) -> QoSProfile:
    """A stream writer's QoS: :data:`REALTIME_STREAM_QOS` in realtime, else
    :func:`stream_publisher_qos` of ``rate_hz`` (module docstring)."""
    return copy.copy(REALTIME_STREAM_QOS) if realtime else stream_publisher_qos(rate_hz)


def control_subscriber_qos(realtime: bool) -> QoSProfile:
    """A loop node's subscription to its partner's stream (samples, commands)."""
    return _best_effort(CONTROL_SUBSCRIBER_QOS) if realtime else copy.copy(CONTROL_SUBSCRIBER_QOS)


def stream_subscriber_qos(realtime: bool) -> QoSProfile:
    """A whole-stream subscription (a probe, a ``~/reference``)."""
    return _best_effort(STREAM_SUBSCRIBER_QOS) if realtime else copy.copy(STREAM_SUBSCRIBER_QOS)
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
