"""``bag_recorder``: record topics into a rosbag2 bag (MCAP or sqlite3) without rosbag2.

Subscribes to each topic of ``topics`` as soon as it appears in the graph (its type is taken
from the graph, as ``ros2 bag record`` does) and writes the serialised messages unchanged, with
the receive time of the node's clock (simulated time under ``use_sim_time``). On SIGINT or
SIGTERM the recorder first writes what was sent before the stop and is still arriving or
waiting in its readers, then closes the bag properly - index and ``metadata.yaml`` written - and
prints, per topic, how many messages it received and wrote (also in ``metadata.yaml``,
``custom_data.recorder_counts``, and in the sidecar ``recorder_counts.json``).

Killed (SIGKILL, OOM): what was written up to ``flush_period_s`` before the kill is in the bag
file (:meth:`~hydraulic_recording.bag.writer.BagSink.flush`; the sidecar then holds the
counts of the last flush), and ``salvage_bag BAG`` turns it into a complete bag. A message the
writer fails on (disk full) is counted as received, not written, and logged at most once per
second; the recorder keeps running.

A topic is subscribed once it has a publisher, with the QoS that ``ros2 bag record`` would
request from its publishers' offers (``get_publishers_info_by_topic``): reliable if every
publisher is, and transient-local if every publisher is, so that the message a latched topic
(``/force_controller/design``, ``/identifier/model``, another recorder's ``~/ready``) published
before the recorder started is in the bag. The offers themselves are recorded per topic
(``offered_qos_profiles`` in ``metadata.yaml`` and in the MCAP channel), as rosbag2 does.

That drain ends when no topic still owes anything: a topic whose messages begin with a
``std_msgs/Header`` is done at its first message stamped after the stop (in the node's clock;
each writer's messages come in order, and a stamp is never later than its publication), any
other once it has been quiet for 0.2 s; at most ``drain_limit_s`` (5 s). So a recorder stopped
beside a running plant stops within a fraction of a second, not after its limit.

``~/ready`` (std_msgs/Bool, latched) turns true once every topic is subscribed *and* matched
with at least one publisher: a scenario waits for it before it lets data flow, so that nothing
from the start of a run is missed.
"""

from __future__ import annotations

import importlib
import struct
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from hydraulic_common.core.topics import ACTUATOR_STATE, PLANT_STATUS, VALVE_COMMAND
from hydraulic_common.node_runtime import StoppableNode, run_node
from hydraulic_common.parameters import ParameterSpec, ParameterTable, declare_table
from hydraulic_common.qos import LATCHED_QOS, RECORDER_QOS
from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)
from std_msgs.msg import Bool

# The writing side only (the package's lazy names would do too; these say so).
from hydraulic_recording.bag.errors import BagError
from hydraulic_recording.bag.message_types import full_definition, register_type
from hydraulic_recording.bag.writer import STORAGES, BagSink

__all__ = ['BagRecorderNode', 'RECORDER_PARAMETERS', 'offered_qos', 'request_qos', 'main']

RECORDER_PARAMETERS = ParameterTable([
    ParameterSpec('topics', [ACTUATOR_STATE, VALVE_COMMAND, PLANT_STATUS],
                  'Topics to record (relative names resolve in the node namespace).',
                  read_only=True),
    ParameterSpec('output_path', '',
                  'Bag directory to create ("": bags/recording_<date>_<time>).', read_only=True),
    ParameterSpec('storage', 'mcap', 'rosbag2 storage format.', choices=tuple(STORAGES),
                  read_only=True),
    ParameterSpec('flush_period_s', 0.5,
                  'Longest time recorded messages stay in memory before they are in the bag '
                  'file (what a kill -9 can lose).', 's', 0.05, 60.0, read_only=True),
    ParameterSpec('missing_topic_report_s', 5.0,
                  'Log the topics not yet seen in the graph this often.', 's', 0.1, 3600.0),
])


@dataclass(frozen=True)
class RecorderConfig:
    topics: tuple[str, ...]
    output_path: str
    storage: str
    flush_period_s: float
    missing_topic_report_s: float


def _build_config(values: Mapping[str, Any]) -> RecorderConfig:
    topics = tuple(values['topics'])
    if not topics or any(not topic for topic in topics):
        raise ValueError(f'topics must be a non-empty list of names, got {list(topics)}')
    return RecorderConfig(topics, values['output_path'], values['storage'],
                          float(values['flush_period_s']), float(values['missing_topic_report_s']))


def _read_msg(package: str, name: str) -> str:
    """``<share of package>/msg/<name>.msg`` (``LookupError`` for an unknown package)."""
    try:
        share = get_package_share_directory(package)
    except PackageNotFoundError as error:
        raise LookupError(str(error)) from None
    return (Path(share) / 'msg' / f'{name}.msg').read_text()


def _message_definition(msgtype: str) -> str:
    package, _kind, name = msgtype.split('/')
    return _read_msg(package, name)


def _qos_time(duration) -> QosTime:
    seconds, nanoseconds = divmod(duration.nanoseconds, 1_000_000_000)
    return QosTime(seconds, nanoseconds)


def offered_qos(profile: QoSProfile) -> Qos:
    """A publisher's QoS as discovered (history and depth are not part of DDS discovery: they
    come as UNKNOWN and 0, which rosbag2 records alike) in the bag's terms."""
    return Qos(QosHistory(int(profile.history)), profile.depth,
               QosReliability(int(profile.reliability)), QosDurability(int(profile.durability)),
               _qos_time(profile.deadline), _qos_time(profile.lifespan),
               QosLiveliness(int(profile.liveliness)),
               _qos_time(profile.liveliness_lease_duration),
               profile.avoid_ros_namespace_conventions)


def request_qos(offers: list[QoSProfile]) -> QoSProfile:
    """The recorder's subscription for these publishers (rosbag2's ``adapt_request_to_offers``):
    reliable and transient-local only where every publisher offers it, so that it matches them
    all; the deep history of ``RECORDER_QOS``."""
    reliable = all(o.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    latched = all(o.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers)
    return QoSProfile(
        history=RECORDER_QOS.history, depth=RECORDER_QOS.depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def _header_stamp_ns(rawdata: bytes) -> int | None:
    """``header.stamp`` [ns] of a serialised message whose first field is a std_msgs/Header:
    after the 4-byte CDR encapsulation (its second byte 1: little endian), int32 sec and uint32
    nanosec. None if the buffer is too short."""
    if len(rawdata) < 12:
        return None
    sec, nanosec = struct.unpack_from('<iI' if rawdata[1] == 1 else '>iI', rawdata, 4)
    return sec * 1_000_000_000 + nanosec


def _starts_with_header(message_class) -> bool:
    fields = iter(message_class.get_fields_and_field_types().items())
    return next(fields, None) == ('header', 'std_msgs/Header')


def _message_class(msgtype: str):
    package, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


class BagRecorderNode(StoppableNode):
    # Composed, it spins on the loop's executor (``own_thread`` False): its callbacks are many
    # and short (a message each), and in a thread of its own each would cost a GIL hand-over
    # with the loop's thread - slower round trips and lockstep (docs/performance.md).

    def __init__(self, **kwargs) -> None:
        super().__init__('bag_recorder', **kwargs)
        self._config = declare_table(self, RECORDER_PARAMETERS, _build_config,
                                     self._apply_config)
        path = self._config.output_path or time.strftime('bags/recording_%Y%m%d_%H%M%S')
        try:
            self._sink = BagSink(Path(path), self._config.storage,
                                 flush_period_s=self._config.flush_period_s)
        except BagError as error:   # e.g. the bag exists already: a start-up error, exit 2
            raise ValueError(str(error)) from None
        self._wanted = {self.resolve_topic_name(topic) for topic in self._config.topics}
        self._handles: dict[str, int] = {}   # topic -> sink handle
        self._unrecordable: set[str] = set()
        self._write_failures = 0
        self._last_failure_log_s = -1e9
        self._recordings = []
        self._last_report_s = time.monotonic()
        self._ready = False
        self._drain_seen = 0        # self._owed at the previous drain poll
        self._drain_started_s = None  # monotonic time of the first drain poll
        self._stop_clock_ns: int | None = None   # node clock at the first drain poll
        self._drained: set[str] = set()   # stamped topics with a message stamped after it
        self._owed = 0                 # messages taken on topics not yet drained (progress)
        self._last_owed_s = 0.0        # monotonic time of the latest of them
        self._ready_pub = self.create_publisher(Bool, '~/ready', LATCHED_QOS)
        self._ready_pub.publish(Bool(data=False))
        # Graph discovery runs on the steady clock: under use_sim_time, a ROS-time timer would
        # wait for /clock, which a lockstep plant only publishes once the recorder is subscribed.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.05, self._discover, clock=steady)
        # Flushes also while no message arrives (the last ones before a pause must not wait
        # in memory for the next).
        self.create_timer(min(0.1, self._config.flush_period_s / 2), self._sink.flush_if_due,
                          clock=steady)
        self.get_logger().info(
            f'recording {", ".join(sorted(self._wanted))} into {self._sink.path} '
            f'({self._config.storage})')

    def _apply_config(self, config: RecorderConfig, _changed: frozenset[str]) -> None:
        self._config = config

    def _discover(self) -> None:
        missing = self._wanted - set(self._handles)
        if not missing:
            if not self._ready and all(sub.get_publisher_count() > 0
                                       for sub in self._recordings):
                self._ready = True
                self._ready_pub.publish(Bool(data=True))
                self.get_logger().info('ready: every topic subscribed and matched')
            return
        for topic, types in self.get_topic_names_and_types():
            if topic in missing and topic not in self._unrecordable:
                # Without a publisher its QoS (latched or not) is unknown: wait for one.
                offers = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
                if not offers:
                    continue
                try:
                    self._subscribe(topic, types[0], offers)
                except (BagError, ImportError, AttributeError, ValueError) as error:
                    # A type this machine does not know: say so once, record the others.
                    self._unrecordable.add(topic)
                    self.get_logger().error(f'cannot record {topic} [{types[0]}]: {error}')
        still_missing = self._wanted - set(self._handles)
        now = time.monotonic()
        if still_missing and now - self._last_report_s > self._config.missing_topic_report_s:
            self._last_report_s = now
            self.get_logger().info(f'waiting for topics: {", ".join(sorted(still_missing))}')

    def _subscribe(self, topic: str, msgtype: str, offers: list[QoSProfile]) -> None:
        message_class = _message_class(msgtype)
        register_type(self._sink.typestore, msgtype, _message_definition)
        # The .msg text with its comments (units), as rosbag2 stores it; a type without .msg
        # files (an .idl-only package) gets the typestore's definition instead.
        try:
            msgdef = full_definition(msgtype, _read_msg)
        except BagError:
            msgdef = None
        handle = self._sink.add_topic(topic, msgtype, [offered_qos(o) for o in offers], msgdef)
        self._handles[topic] = handle
        clock = self.get_clock()
        stamped = _starts_with_header(message_class)
        drained = self._drained

        def write(rawdata: bytes) -> None:
            if self._stop_clock_ns is not None and topic not in drained:
                stamp_ns = _header_stamp_ns(rawdata) if stamped else None
                if stamp_ns is not None and stamp_ns > self._stop_clock_ns:
                    drained.add(topic)        # sent after the stop: all before it is in
                else:
                    self._owed += 1
                    self._last_owed_s = time.monotonic()
            try:
                self._sink.write(handle, clock.now().nanoseconds, rawdata)
            except BagError as error:
                self._write_failed(error)

        qos = request_qos(offers)
        self._recordings.append(self.create_subscription(
            message_class, topic, write, qos, raw=True))
        self.get_logger().info(f'subscribed to {topic} [{msgtype}] ({qos.reliability.name}, '
                               f'{qos.durability.name})')

    def _write_failed(self, error: BagError) -> None:
        self._write_failures += 1
        now = time.monotonic()
        if now - self._last_failure_log_s >= 1.0:
            self._last_failure_log_s = now
            self.get_logger().error(f'{error} ({self._write_failures} message(s) lost so far)')

    #: [s] a recorder far behind (a loaded machine) may need long to take what its readers
    #: hold (bounded below ProcessGroup's 10 s stop timeout, closing the bag included).
    drain_limit_s = 5.0

    def still_receiving(self) -> bool:
        # Drain: messages sent before the stop may still be on their way (a controller's answer
        # to the plant's last sample) or wait in the readers' caches (a recorder behind the
        # graph, whose last take may be long ago). Keep spinning while the previous poll took
        # anything a topic still owes, and until nothing owed has come for 0.2 s counted from
        # the stop at the earliest (module docstring).
        now = time.monotonic()
        if self._drain_started_s is None:
            self._drain_started_s = now
            self._stop_clock_ns = self.get_clock().now().nanoseconds
            self._drain_seen = self._owed = 0
        progressed = self._owed != self._drain_seen
        self._drain_seen = self._owed
        quiet_since_s = max(self._last_owed_s, self._drain_started_s)
        return progressed or now - quiet_since_s < 0.2

    def on_shutdown(self) -> None:
        for subscription in self._recordings:
            self.destroy_subscription(subscription)
        self._recordings.clear()
        counts = self._sink.close()
        lines = [f'  {count.topic} [{count.msgtype}]: received {count.received}, '
                 f'written {count.written}' for count in counts]
        never = sorted(self._wanted - set(self._handles))
        if never:
            lines.append(f'  never seen: {", ".join(never)}')
        self.get_logger().info(f'bag {self._sink.path} closed\n' + '\n'.join(lines))


def main(args: list[str] | None = None) -> int:
    return run_node(BagRecorderNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
