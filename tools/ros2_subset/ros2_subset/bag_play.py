"""``ros2 bag play BAG``: rosbag2 Jazzy's player (``ros2bag/verb/play.py`` and
``rosbag2_transport``'s ``Player``) for the options this subset has, read with ``rosbags``.

Each message is published as it is in the bag (its serialised bytes, unchanged) on its topic
with its type, at its recorded time scaled by ``--rate``: the due time of every message is
computed from the moment playback (re)started, on the monotonic clock, so that lateness never
accumulates. The publisher of a topic offers the QoS that rosbag2 adapts from the recorded
offers (``offered_qos_profiles``): the recorded profile with rosbag2's default history
(keep last 10) if every recorded publisher offered the same compatibility policies, else
rosbag2's default offer and a warning; ``--qos-profile-overrides-path`` replaces it per topic.
``--clock HZ`` publishes ``rosgraph_msgs/Clock`` on ``/clock`` at HZ (wall time) with the
playback time, which is the bag's time.

The pure parts (option checks, topic selection, QoS adaptation, the schedule and the
playback loop itself, with its clock and sleep injected) import nothing of ROS; rclpy is
imported by :func:`play_main` only.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Iterator, NamedTuple

from ros2_subset.bag_qos import (RELIABILITY, QosOverrideError, QosSpec,
                                 adapt_offer_to_recorded_offers, qos_overrides_from_yaml,
                                 qos_spec_from_recorded)

__all__ = ['DESCRIPTION', 'add_play_arguments', 'PlayError', 'PlayOptions', 'play_options',
           'select_topics', 'Schedule', 'play', 'play_main']

DESCRIPTION = 'Play back ROS data from a bag'

NS_PER_S = 1_000_000_000
DEFAULT_CLOCK_HZ = 40.0          # rosbag2: ``--clock`` without a value
CLOCK_TOPIC = '/clock'
#: rosbag2's ``playback until`` (never: this subset has no --playback-until-*)
PLAY_UNTIL = -1


class PlayError(ValueError):
    """Bad input to ``ros2 bag play``: its one line is the message."""


# --- options --------------------------------------------------------------------------------

def add_play_arguments(parser: argparse.ArgumentParser) -> None:
    """rosbag2 Jazzy's options that this subset has (values checked by :func:`play_options`,
    so that a bad one is one line and exit code 1)."""
    parser.add_argument('bag_path', help='Bag to open')
    parser.add_argument('-s', '--storage', default='',
                        help='Storage implementation of bag (accepted; found from the bag)')
    parser.add_argument('-r', '--rate', default='1.0',
                        help='rate at which to play back messages. Valid range > 0.0.')
    parser.add_argument('--topics', type=str, default=[], metavar='topic', nargs='+',
                        help='Space-delimited list of topics to play.')
    parser.add_argument('--qos-profile-overrides-path', metavar='QOS_PROFILE_OVERRIDES_PATH',
                        help='Path to a yaml file defining overrides of the QoS profile for '
                             'specific topics.')
    parser.add_argument('-l', '--loop', action='store_true',
                        help='enables loop playback when playing a bagfile: it starts back at '
                             'the beginning on reaching the end and plays indefinitely.')
    parser.add_argument('--clock', nargs='?', const=str(DEFAULT_CLOCK_HZ), default=None,
                        metavar='CLOCK',
                        help='Publish to /clock at a specific frequency in Hz, to act as a ROS '
                             'Time Source. Value must be positive. Defaults to not publishing. '
                             'If specified, /clock topic in the bag file is excluded to '
                             f'publish. Without a value: {DEFAULT_CLOCK_HZ:g} Hz.')
    parser.add_argument('-d', '--delay', default='0',
                        help='Sleep duration before play (each loop), in seconds. Negative '
                             'durations invalid.')
    parser.add_argument('--disable-keyboard-controls', action='store_true',
                        help='disables keyboard controls for playback (accepted: this subset '
                             'has no keyboard controls)')
    parser.add_argument('-p', '--start-paused', action='store_true',
                        help='Start the playback player in a paused state (refused: this '
                             'subset has neither keyboard controls nor player services to '
                             'resume it)')
    parser.add_argument('--start-offset', default='0',
                        help='Start the playback player this many seconds into the bag file.')
    parser.add_argument('--wait-for-all-acked', default=None, metavar='TIMEOUT',
                        help='Wait until all published messages are acknowledged by all '
                             'subscribers or until the timeout elapses in millisecond before '
                             'play is terminated. Negative timeout is invalid. 0 means wait '
                             'forever. Note that this option is valid only if the '
                             "publisher's QOS profile is RELIABLE.")


class PlayOptions(NamedTuple):
    """The checked options of one ``ros2 bag play``."""

    bag_path: Path
    rate: float = 1.0
    topics: tuple[str, ...] = ()
    loop: bool = False
    clock_hz: float = 0.0              # 0: no /clock
    delay_s: float = 0.0
    start_offset_ns: int = 0
    wait_acked_ms: int = -1            # -1: no wait, 0: forever
    qos_overrides_path: Path | None = None


def _float(option: str, text: str) -> float:
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise PlayError(f'argument {option}: {text} is not the valid type (float)') from None
    if not math.isfinite(value):
        raise PlayError(f'argument {option}: {text} is not a finite number')
    return value


def _positive(option: str, text: str) -> float:
    value = _float(option, text)
    if value <= 0.0:
        raise PlayError(f'argument {option}: {text} is not in the valid range (> 0.0)')
    return value


def _not_negative(option: str, text: str) -> float:
    value = _float(option, text)
    if value < 0.0:
        raise PlayError(f'argument {option}: Value {value} is less than zero.')
    return value


def play_options(args: argparse.Namespace) -> PlayOptions:
    """The options of ``args`` checked as rosbag2 checks them (its texts); :class:`PlayError`
    with one line otherwise."""
    if getattr(args, 'start_paused', False):
        raise PlayError('argument -p/--start-paused: not provided by this pip-only subset '
                        '(no keyboard controls or player services could resume playback)')
    rate = _positive('-r/--rate', args.rate)
    clock_hz = 0.0 if args.clock is None else _positive('--clock', args.clock)
    delay_s = _not_negative('-d/--delay', args.delay)
    offset_s = _not_negative('--start-offset', args.start_offset)
    wait_acked_ms = -1
    if args.wait_for_all_acked is not None:
        try:
            wait_acked_ms = int(args.wait_for_all_acked)
        except ValueError:
            raise PlayError(f'argument --wait-for-all-acked: {args.wait_for_all_acked} is not '
                            'the valid type (int)') from None
        if wait_acked_ms < 0:
            raise PlayError(f'argument --wait-for-all-acked: Value {wait_acked_ms} is less '
                            'than zero.')
    path = Path(args.bag_path)
    if not path.exists():
        raise PlayError(f'Bag path {path} does not exist.')
    overrides = None
    if args.qos_profile_overrides_path:
        overrides = Path(args.qos_profile_overrides_path)
        if not overrides.is_file():
            raise PlayError(f"argument --qos-profile-overrides-path: can't open "
                            f"'{overrides}': no such file")
    return PlayOptions(path, rate, tuple(args.topics), bool(args.loop), clock_hz, delay_s,
                       round(offset_s * NS_PER_S), wait_acked_ms, overrides)


def select_topics(bag_topics: Iterable[str], requested: Iterable[str],
                  clock: bool) -> list[str]:
    """The bag's topics to play: those ``requested`` (all if none), without ``/clock`` when the
    player publishes its own (rosbag2 excludes it then). A requested topic that is not in the
    bag is an error here (rosbag2 plays nothing of it, silently)."""
    bag_topics = list(dict.fromkeys(bag_topics))
    requested = list(dict.fromkeys(requested))
    missing = [topic for topic in requested if topic not in bag_topics]
    if missing:
        raise PlayError(f'topic {", ".join(missing)} not in the bag (it has '
                        f'{", ".join(sorted(bag_topics)) or "no topics"})')
    chosen = [t for t in bag_topics if not requested or t in requested]
    return [t for t in chosen if not (clock and t == CLOCK_TOPIC)]


# --- the schedule and the loop ---------------------------------------------------------------

@dataclass
class Schedule:
    """Playback time against the monotonic clock: bag time ``start_ns`` at monotonic
    ``origin_s``, running at ``rate``. Every due time comes from this one origin (no drift)."""

    start_ns: int
    rate: float
    origin_s: float = 0.0

    def due_s(self, bag_ns: int) -> float:
        """The monotonic time at which the message of bag time ``bag_ns`` is due."""
        return self.origin_s + (bag_ns - self.start_ns) / NS_PER_S / self.rate

    def bag_ns(self, now_s: float) -> int:
        """The playback (bag) time at monotonic ``now_s`` (the start time before the origin)."""
        return self.start_ns + max(0, round((now_s - self.origin_s) * self.rate * NS_PER_S))


class BagMessage(NamedTuple):
    topic: str
    bag_ns: int
    rawdata: bytes


@dataclass
class PlayStats:
    """What one :func:`play` did: messages published per topic, /clock messages, passes."""

    published: dict[str, int] = field(default_factory=dict)
    clock_messages: int = 0
    passes: int = 0
    stopped: bool = False


def play(messages: Callable[[], Iterable[BagMessage]], start_ns: int, options: PlayOptions,
         publish: Callable[[str, bytes], None], *,
         publish_clock: Callable[[int], None] | None = None,
         now: Callable[[], float] = time.monotonic,
         wait: Callable[[float], bool] = lambda s: (time.sleep(max(0.0, s)), False)[1],
         log: Callable[[str], None] = lambda line: None) -> PlayStats:
    """rosbag2's playback loop: per pass (forever with ``loop``), sleep ``delay_s``, then
    publish the messages of ``messages()`` (bag order, those from ``start_ns`` on) each at its
    due time, and ``/clock`` (``publish_clock(bag_ns)``) every 1/``clock_hz`` s of wall time,
    also during the delay, where it holds the start time.

    ``wait(seconds)`` sleeps and returns True to stop (a signal); ``now`` is monotonic.
    """
    stats = PlayStats()
    clock_period_s = 1.0 / options.clock_hz if options.clock_hz > 0 and publish_clock else None
    next_clock_s = now()
    schedule = Schedule(start_ns, options.rate, float('inf'))   # holds start_ns until origin

    def sleep_until(deadline_s: float) -> bool:
        """Publish /clock until ``deadline_s``; True if told to stop."""
        nonlocal next_clock_s
        while True:
            current = now()
            if clock_period_s is not None and current >= next_clock_s:
                publish_clock(schedule.bag_ns(current) if current >= schedule.origin_s
                              else start_ns)
                stats.clock_messages += 1
                # the next tick of the wall-time grid (ticks missed while late are skipped)
                next_clock_s += clock_period_s * max(1, math.floor(
                    (current - next_clock_s) / clock_period_s) + 1)
                continue
            until = deadline_s if clock_period_s is None else min(deadline_s, next_clock_s)
            if current >= deadline_s:
                return False
            if wait(until - current):
                return True

    while True:
        stats.passes += 1
        schedule.origin_s = float('inf')
        if options.delay_s > 0:
            log(f'Sleep {round(options.delay_s * NS_PER_S)} ns')
            if sleep_until(now() + options.delay_s):
                stats.stopped = True
                return stats
        schedule.origin_s = now()
        played = 0
        for message in messages():
            if sleep_until(schedule.due_s(message.bag_ns)):
                stats.stopped = True
                return stats
            publish(message.topic, message.rawdata)
            stats.published[message.topic] = stats.published.get(message.topic, 0) + 1
            played += 1
        if not options.loop:
            return stats
        if not played and options.delay_s <= 0 and sleep_until(now() + 0.1):
            stats.stopped = True     # nothing to play: no busy loop
            return stats


# --- the verb --------------------------------------------------------------------------------

class _Bag:
    """The bag's topics, types, offers and messages (rosbags)."""

    def __init__(self, path: Path) -> None:
        from rosbags.rosbag2 import Reader

        self.path = path
        self._reader = Reader(path)
        self._reader.open()
        self.start_ns = self._reader.start_time if self._reader.message_count else 0
        self.connections = list(self._reader.connections)

    def topics(self) -> dict[str, str]:
        return {c.topic: c.msgtype for c in self.connections}

    def offers(self, topic: str) -> list[QosSpec]:
        return [qos_spec_from_recorded(q) for c in self.connections if c.topic == topic
                for q in getattr(c.ext, 'offered_qos_profiles', [])]

    def messages(self, topics: list[str], start_ns: int) -> Iterator[BagMessage]:
        connections = [c for c in self.connections if c.topic in topics]
        if not connections:
            return
        for connection, timestamp, rawdata in self._reader.messages(connections=connections,
                                                                   start=start_ns):
            yield BagMessage(connection.topic, timestamp, bytes(rawdata))

    def close(self) -> None:
        self._reader.close()


def _open_bag(path: Path) -> _Bag:
    from rosbags.rosbag2 import ReaderError

    try:
        return _Bag(path)
    except (ReaderError, KeyError, OSError, ValueError) as error:
        raise PlayError(f"Failed to read the bag '{path}': {error}") from None


def play_main(args: argparse.Namespace) -> str | None:
    """``ros2 bag play``: the options and the bag checked first (one line, exit code 1), then
    a node ``rosbag2_player`` plays; SIGINT or SIGTERM stops it with exit code 0."""
    try:
        options = play_options(args)
        overrides = {}
        if options.qos_overrides_path is not None:
            import yaml
            try:
                document = yaml.safe_load(options.qos_overrides_path.read_text())
            except (OSError, yaml.YAMLError) as error:
                raise PlayError(f'argument --qos-profile-overrides-path: {error}') from None
            try:
                overrides = qos_overrides_from_yaml(document)
            except QosOverrideError as error:
                return f'[ERROR] [ros2bag]: {error}'       # rosbag2's print_error
        bag = _open_bag(options.bag_path)
        topics = select_topics(bag.topics(), options.topics, options.clock_hz > 0)
    except PlayError as error:
        return str(error)
    try:
        return _play_with_node(bag, topics, options, overrides)
    finally:
        bag.close()


def _play_with_node(bag: _Bag, topics: list[str], options: PlayOptions,
                    overrides: dict[str, QosSpec]) -> str | None:
    import signal
    import threading

    import rclpy
    import rclpy.logging
    from rclpy.duration import Duration
    from rclpy.signals import SignalHandlerOptions

    from ros2_subset.graph import interface_class

    stop = threading.Event()
    previous = {}

    def on_signal(signum, _frame) -> None:
        stop.set()

    for signum in (signal.SIGINT, signal.SIGTERM):
        previous[signum] = signal.signal(signum, on_signal)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = rclpy.create_node('rosbag2_player', start_parameter_services=False)
        logger = node.get_logger()
        storage_logger = rclpy.logging.get_logger('rosbag2_storage')
        logger.info(f'Set rate to {options.rate:g}')
        publishers = {}
        best_effort = []
        types = bag.topics()
        for topic in topics:
            if topic in overrides:
                logger.info(f'Overriding QoS profile for topic {topic}')
                qos = overrides[topic]
            else:
                qos, warning = adapt_offer_to_recorded_offers(topic, bag.offers(topic))
                if warning:
                    storage_logger.warning(warning)
            try:
                publishers[topic] = node.create_publisher(
                    interface_class(types[topic]), topic, qos.to_rclpy())
            except (ImportError, AttributeError, ValueError) as error:
                logger.warning(f"Ignoring a topic '{topic}', reason: {error}.")
                continue
            if options.wait_acked_ms >= 0 and qos.reliability == RELIABILITY['best_effort']:
                best_effort.append(topic)
        if best_effort:
            logger.warning('--wait-for-all-acked is invalid for the below topics since '
                           f'reliability of QOS is BestEffort.\n{", ".join(best_effort)}')
        clock_publisher = None
        if options.clock_hz > 0:
            from rclpy.qos import QoSProfile, ReliabilityPolicy
            from rosgraph_msgs.msg import Clock

            # rclcpp::ClockQoS: keep last 1, best effort, volatile
            clock_publisher = node.create_publisher(
                Clock, CLOCK_TOPIC, QoSProfile(depth=1,
                                               reliability=ReliabilityPolicy.BEST_EFFORT))
            clock_message = Clock()

            def publish_clock(bag_ns: int) -> None:
                clock_message.clock.sec, clock_message.clock.nanosec = divmod(bag_ns, NS_PER_S)
                clock_publisher.publish(clock_message)
        else:
            publish_clock = None
        logger.info(f'Playback until timestamp: {PLAY_UNTIL}')
        start_ns = bag.start_ns + options.start_offset_ns
        played = [t for t in topics if t in publishers]
        stats = play(lambda: bag.messages(played, start_ns), start_ns, options,
                     lambda topic, data: publishers[topic].publish(data),
                     publish_clock=publish_clock, wait=stop.wait,
                     log=logger.info)
        if stats.stopped:
            logger.info('Stopping playback.')
        elif options.wait_acked_ms >= 0:
            # In slices, so that a signal ends the wait too (0: wait forever, as rosbag2).
            deadline = time.monotonic() + (options.wait_acked_ms / 1000.0
                                           if options.wait_acked_ms else float('inf'))
            for topic, publisher in publishers.items():
                while not publisher.wait_for_all_acked(Duration(seconds=0.05)):
                    if stop.is_set():
                        break
                    if time.monotonic() > deadline:
                        logger.error('Timed out while waiting for all published messages to '
                                     f'be acknowledged for topic {topic}')
                        break
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    return None
