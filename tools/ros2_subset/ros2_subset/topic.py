"""``ros2 topic list|info|echo|hz|pub`` in ros2topic's output format."""

import argparse
import math
import sys
import threading

from ros2_subset.qos import add_qos_arguments, qos_profile_from_arguments
from ros2_subset.graph import CliNode, add_node_arguments, interface_class
from ros2_subset.messages import DEFAULT_TRUNCATE_LENGTH, check_message_fields, message_to_csv, \
    message_to_yaml, set_message_fields

__all__ = ['VERBS', 'add_arguments', 'RateMeter', 'message_from_values']

VERBS = {
    'echo': 'Output messages from a topic',
    'hz': 'Print the average publishing rate to screen',
    'info': 'Print information about a topic',
    'list': 'Output a list of available topics',
    'pub': 'Publish a message to a topic',
}

DEFAULT_WINDOW_SIZE = 10000
PUB_WAIT_PERIOD_S = 0.1      # ros2topic pub: how often it looks for matching subscriptions


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError('Expects a floating point number') from None
    if value <= 0.0:
        raise argparse.ArgumentTypeError('Value must be positive')
    return value


def _positive_int(text: str) -> int:
    value = int(text)
    if value <= 0:
        raise argparse.ArgumentTypeError('value must be a positive integer')
    return value


def _nonnegative_int(text: str) -> int:
    value = int(text)
    if value < 0:
        raise ValueError('Value must be positive or zero')
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    verbs = parser.add_subparsers(title='Commands', metavar='')

    def verb(name, main):
        sub = verbs.add_parser(name, help=VERBS[name], description=VERBS[name])
        add_node_arguments(sub, daemon=name != 'hz')
        sub.add_argument('--include-hidden-topics', action='store_true',
                         help='Consider hidden topics as well')
        sub.set_defaults(main=main)
        return sub

    sub = verb('list', list_main)
    sub.add_argument('-t', '--show-types', action='store_true',
                     help='Additionally show the topic type')
    sub.add_argument('-c', '--count-topics', action='store_true',
                     help='Only display the number of topics discovered')
    sub.add_argument('-v', '--verbose', action='store_true',
                     help='List full details about each topic')

    sub = verb('info', info_main)
    sub.add_argument('topic_name', help="Name of the ROS topic to get info (e.g. '/chatter')")
    sub.add_argument('-v', '--verbose', action='store_true',
                     help='Prints detailed information like the node name, node namespace, '
                          'topic type, GUID and QoS Profile of the publishers and subscribers')

    sub = verb('echo', echo_main)
    sub.add_argument('topic_name', help="Name of the ROS topic to listen to (e.g. '/chatter')")
    sub.add_argument('message_type', nargs='?',
                     help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    sub.add_argument('--csv', action='store_true',
                     help='Output all recursive fields separated by commas (e.g. for plotting)')
    sub.add_argument('--field', help="Echo a selected field of a message. Use '.' to select "
                     'sub-fields.')
    sub.add_argument('--full-length', '-f', action='store_true',
                     help='Output all elements for arrays, bytes, and string')
    sub.add_argument('--truncate-length', '-l', type=int, default=DEFAULT_TRUNCATE_LENGTH,
                     help='The length to truncate arrays, bytes, and string to '
                          '(default: %(default)s)')
    sub.add_argument('--no-arr', action='store_true', help="Don't print array fields of messages")
    sub.add_argument('--no-str', action='store_true',
                     help="Don't print string fields of messages")
    sub.add_argument('--flow-style', action='store_true',
                     help='Print collections in the flow style')
    sub.add_argument('--once', action='store_true',
                     help='Print the first message received and then exit.')
    sub.add_argument('--timeout', metavar='N', type=_positive_float, default=None,
                     help='Set a timeout in seconds for waiting')

    sub = verb('hz', hz_main)
    sub.add_argument('topic_name', help="Name of the ROS topic to listen to (e.g. '/chatter')")
    sub.add_argument('--window', '-w', dest='window_size', type=_positive_int,
                     default=DEFAULT_WINDOW_SIZE, metavar='WINDOW',
                     help='window size, in # of messages, for calculating rate '
                          '(default: %(default)s)')
    sub.add_argument('--wall-time', dest='use_wtime', action='store_true',
                     help='calculates rate using wall time which can be helpful when clock is '
                          'not published during simulation')

    # ros2topic's pub takes only the direct node's options (no --no-daemon).
    sub = verbs.add_parser('pub', help=VERBS['pub'], description=VERBS['pub'])
    sub.add_argument('topic_name',
                     help="Name of the ROS topic to publish to (e.g. '/chatter')")
    sub.add_argument('message_type', help="Type of the ROS message (e.g. 'std_msgs/String')")
    group = sub.add_mutually_exclusive_group()
    group.add_argument('values', nargs='?', default='{}',
                       help="Values to fill the message with in YAML format (e.g. 'data: Hello "
                            "World'), otherwise the message will be published with default "
                            'values')
    group.add_argument('--stdin', action='store_true', help='Read values from standard input')
    sub.add_argument('-r', '--rate', metavar='N', type=_positive_float, default=1.0,
                     help='Publishing rate in Hz (default: 1)')
    sub.add_argument('-p', '--print', metavar='N', type=int, default=1,
                     help='Only print every N-th published message (default: 1)')
    group = sub.add_mutually_exclusive_group()
    group.add_argument('-1', '--once', action='store_true', help='Publish one message and exit')
    group.add_argument('-t', '--times', type=_nonnegative_int, default=0,
                       help='Publish this number of times and then exit')
    sub.add_argument('-w', '--wait-matching-subscriptions', type=_nonnegative_int, default=None,
                     help='Wait until finding the specified number of matching subscriptions. '
                          'Defaults to 1 when using "-1"/"--once"/"--times", otherwise defaults '
                          'to 0.')
    sub.add_argument('--max-wait-time-secs', type=_positive_float, default=None,
                     help='This sets the maximum wait time in seconds if '
                          '--wait-until-matching-subscriptions is set. By default, this flag is '
                          'not set meaning the subscriber will wait endlessly.')
    sub.add_argument('--keep-alive', metavar='N', type=_positive_float, default=0.1,
                     help='Keep publishing node alive for N seconds after the last msg '
                          '(default: 0.1)')
    sub.add_argument('-n', '--node-name', help='Name of the created publishing node')
    add_qos_arguments(sub, 'publish', 'default')
    add_node_arguments(sub, daemon=False)
    sub.add_argument('--include-hidden-topics', action='store_true',
                     help='Consider hidden topics as well')
    sub.set_defaults(main=pub_main)


def _names_and_types(node, include_hidden: bool):
    from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
    return [(n, t) for n, t in node.get_topic_names_and_types()
            if include_hidden or not topic_or_service_is_hidden(n)]


def list_main(args: argparse.Namespace) -> None:
    with CliNode(args) as cli:
        topics = _names_and_types(cli.node, args.include_hidden_topics)
        counts = {name: (cli.node.count_publishers(name), cli.node.count_subscribers(name))
                  for name, _ in topics} if args.verbose else {}
    if args.count_topics:
        print(len(topics))
    elif topics and args.verbose:
        for index, kind in enumerate(('publisher', 'subscriber')):
            lines = [('Published' if index == 0 else 'Subscribed') + ' topics:']
            for name, types in topics:
                count = counts[name][index]
                if count:
                    lines.append(f' * {name} [{", ".join(types)}] {count} {kind}'
                                 + ('s' if count > 1 else ''))
            print('\n'.join(lines) + '\n')
    else:
        for name, types in topics:
            print(f'{name} [{", ".join(types)}]' if args.show_types else name)


def info_main(args: argparse.Namespace) -> str | None:
    with CliNode(args) as cli:
        node = cli.node
        types = dict(_names_and_types(node, include_hidden=True)).get(args.topic_name)
        if types is None:
            return f"Unknown topic '{args.topic_name}'"
        end = '\n\n' if args.verbose else '\n'
        print(f'Type: {types[0] if len(types) == 1 else types}', end=end)
        print(f'Publisher count: {node.count_publishers(args.topic_name)}', end=end)
        if args.verbose:
            for info in node.get_publishers_info_by_topic(args.topic_name):
                print(info, end=end)
        print(f'Subscription count: {node.count_subscribers(args.topic_name)}', end=end)
        if args.verbose:
            for info in node.get_subscriptions_info_by_topic(args.topic_name):
                print(info, end=end)
    return None


def _message_class(node, topic: str, include_hidden: bool = True):
    """The class of ``topic``'s only type; None while nobody publishes it yet."""
    from rclpy.expand_topic_name import expand_topic_name

    name = expand_topic_name(topic, node.get_name(), node.get_namespace())
    for topic_name, types in _names_and_types(node, include_hidden):
        if topic_name == name:
            if len(types) > 1:
                raise RuntimeError(f"Cannot echo topic '{topic}', as it contains more than one "
                                   f"type: [{', '.join(types)}]")
            try:
                return interface_class(types[0])
            except (AttributeError, ModuleNotFoundError, ValueError):
                raise RuntimeError(f"The message type '{types[0]}' is invalid") from None
    return None


def _echo_qos(node, topic: str):
    """ros2topic's choice: sensor_data, made reliable / transient local where every publisher
    offers that, so that one subscription connects to all of them."""
    from rclpy.qos import QoSDurabilityPolicy, QoSPresetProfiles, QoSReliabilityPolicy

    profile = QoSPresetProfiles.get_from_short_key('sensor_data')
    publishers = node.get_publishers_info_by_topic(topic)
    if not publishers:
        return profile
    reliable = sum(p.qos_profile.reliability == QoSReliabilityPolicy.RELIABLE
                   for p in publishers)
    latched = sum(p.qos_profile.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL
                  for p in publishers)
    if reliable == len(publishers):
        profile.reliability = QoSReliabilityPolicy.RELIABLE
    else:
        if reliable:
            print('Some, but not all, publishers are offering QoSReliabilityPolicy.RELIABLE. '
                  'Falling back to QoSReliabilityPolicy.BEST_EFFORT as it will connect to all '
                  'publishers')
        profile.reliability = QoSReliabilityPolicy.BEST_EFFORT
    if latched == len(publishers):
        profile.durability = QoSDurabilityPolicy.TRANSIENT_LOCAL
    else:
        if latched:
            print('Some, but not all, publishers are offering '
                  'QoSDurabilityPolicy.TRANSIENT_LOCAL. Falling back to '
                  'QoSDurabilityPolicy.VOLATILE as it will connect to all publishers')
        profile.durability = QoSDurabilityPolicy.VOLATILE
    return profile


def echo_main(args: argparse.Namespace) -> str | None:
    from rclpy.task import Future

    fields = None
    if args.field is not None:
        fields = [f for f in args.field.split('.') if f]
        if not fields:
            raise RuntimeError(f"Invalid field value '{args.field}'")
    truncate_length = None if args.full_length else args.truncate_length
    done = Future() if (args.once or args.timeout) else None

    with CliNode(args) as cli:
        node = cli.node
        if args.message_type is not None:
            try:
                message_type = interface_class(args.message_type)
            except (AttributeError, ModuleNotFoundError, ValueError):
                raise RuntimeError('The passed message type is invalid') from None
        else:
            message_type = _message_class(node, args.topic_name)
            if message_type is None:
                print(f'WARNING: topic [{args.topic_name}] does not appear to be published yet')
                raise RuntimeError('Could not determine the type for the passed topic')

        def on_message(message) -> None:
            for field in fields or ():
                try:
                    message = getattr(message, field)
                except AttributeError as error:
                    raise RuntimeError(f"Invalid field '{'.'.join(fields)}': {error}") from None
            if done is not None and args.once:
                if done.done():
                    return
                done.set_result(True)
            if not hasattr(message, 'get_fields_and_field_types'):
                print(message, end='\n---\n')      # a field that is no message: as ros2topic
                return
            if args.csv:
                print(message_to_csv(message, truncate_length, args.no_arr, args.no_str))
                return
            print(message_to_yaml(message, truncate_length, args.no_arr, args.no_str,
                                  args.flow_style), end='---\n')

        node.create_subscription(message_type, args.topic_name, on_message,
                                 _echo_qos(node, args.topic_name))
        if args.timeout is not None:
            node.create_timer(args.timeout, lambda: done.done() or done.set_result(True))
        if done is not None:
            cli.spin_until_future_complete(done)
        else:
            import rclpy
            rclpy.spin(node)
    return None


class RateMeter:
    """ros2topic hz's statistics: intervals between arrivals over a window of messages."""

    def __init__(self, window_size: int) -> None:
        self.window_size = window_size
        self.lock = threading.Lock()
        self.first_ns = -1
        self.last_ns = 0
        self.last_printed_ns = 0
        self.intervals_ns: list[int] = []

    def arrived(self, now_ns: int) -> str | None:
        """Record an arrival at ``now_ns``; a message text on a time reset, else None."""
        with self.lock:
            if now_ns == 0:
                if self.intervals_ns:
                    self.intervals_ns = []
                    return 'time has reset, resetting counters'
                return None
            if self.first_ns < 0 or self.first_ns > now_ns:
                self.first_ns = self.last_ns = now_ns
                self.intervals_ns = []
            else:
                self.intervals_ns.append(now_ns - self.last_ns)
                self.last_ns = now_ns
            if len(self.intervals_ns) > self.window_size:
                self.intervals_ns.pop(0)
        return None

    def report(self) -> str | None:
        """The two report lines, at most once per second of arrivals; None in between."""
        if not self.intervals_ns:
            return None
        if self.last_printed_ns == 0:
            self.last_printed_ns = self.last_ns
            return None
        if self.last_ns < self.last_printed_ns + 1_000_000_000:
            return None
        with self.lock:
            intervals = self.intervals_ns
            count = len(intervals)
            mean = sum(intervals) / count
            rate = 1.0 / mean if mean > 0.0 else 0.0
            std_dev = math.sqrt(sum((x - mean) ** 2 for x in intervals) / count)
            self.last_printed_ns = self.last_ns
            return ('average rate: %.3f\n\tmin: %.3fs max: %.3fs std dev: %.5fs window: %s'
                    % (rate * 1e9, min(intervals) * 1e-9, max(intervals) * 1e-9,
                       std_dev * 1e-9, count))


def hz_main(args: argparse.Namespace) -> None:
    import time

    import rclpy
    from rclpy.clock import Clock, ClockType
    from rclpy.qos import qos_profile_sensor_data

    with CliNode(args) as cli:
        node = cli.node
        message_type = _message_class(node, args.topic_name)
        if message_type is None:
            print(f'WARNING: topic [{args.topic_name}] does not appear to be published yet')
            while rclpy.ok() and message_type is None:
                time.sleep(0.1)
                message_type = _message_class(node, args.topic_name)
            if message_type is None:          # interrupted while waiting
                return
        meter = RateMeter(args.window_size)
        clock = Clock(clock_type=ClockType.SYSTEM_TIME) if args.use_wtime else node.get_clock()

        def on_message(_message) -> None:
            text = meter.arrived(clock.now().nanoseconds)
            if text:
                print(text)

        node.create_subscription(message_type, args.topic_name, on_message,
                                 qos_profile_sensor_data)
        while rclpy.ok():
            rclpy.spin_once(node)
            text = meter.report()
            if text:
                print(text)


def _stdin_values() -> str:
    return sys.stdin.buffer.read().decode()


def message_from_values(message_type: str, values: str):
    """``(message, stamp_setters)``: the message of ``message_type`` filled from the YAML
    ``values`` as ros2topic pub fills it (``auto`` for a Header, ``now`` for a Time: the
    setters put the publish time there). RuntimeError with ros2topic's one-line text else."""
    import yaml

    try:
        message_class = interface_class(message_type, kind='msg')
        if not hasattr(message_class, 'SLOT_TYPES'):
            raise ValueError(message_type)
    except (AttributeError, ModuleNotFoundError, ValueError):
        raise RuntimeError('The passed message type is invalid') from None
    try:
        values_dictionary = yaml.safe_load(values)
    except yaml.YAMLError as error:
        # ros2topic lets the parser's error out as a traceback; one line here.
        mark = getattr(error, 'problem_mark', None)
        where = f' (line {mark.line + 1}, column {mark.column + 1})' if mark else ''
        problem = getattr(error, 'problem', None) or str(error).splitlines()[0]
        raise RuntimeError(f'The passed value is not valid YAML: {problem}{where}') from None
    if not isinstance(values_dictionary, dict):
        raise RuntimeError('The passed value needs to be a dictionary in YAML format')
    message = message_class()
    try:
        setters = set_message_fields(message, values_dictionary, expand_header_auto=True,
                                     expand_time_now=True)
        check_message_fields(message)      # not in ros2topic (Jazzy): see the function
    except Exception as error:
        raise RuntimeError(f'Failed to populate field: {error}') from None
    return message, setters


def pub_main(args: argparse.Namespace) -> str | None:
    import time

    import rclpy

    times = 1 if args.once else args.times
    wait_matching = args.wait_matching_subscriptions \
        if args.wait_matching_subscriptions is not None else int(times != 0)
    qos_profile = qos_profile_from_arguments(args)
    # Unlike ros2topic, which looks at the values only once its node is up and the wait for
    # subscriptions is over (so that a typo under --once waits forever where nobody listens),
    # bad input is refused here before any node starts; the texts are the same.
    message, stamp_setters = message_from_values(
        args.message_type, _stdin_values() if args.stdin else args.values)
    if wait_matching == 0 and args.max_wait_time_secs is not None:
        return ('--max-wait-time-secs option is only effective with '
                '--wait-matching-subscriptions, --once or --times')

    with CliNode(args, node_name=args.node_name) as cli:
        node = cli.node
        publisher = node.create_publisher(type(message), args.topic_name, qos_profile)
        waited_s, polls = 0.0, 0
        while publisher.get_subscription_count() < wait_matching:
            if not polls:           # one line a second, a look every 0.1 s (as ros2topic)
                print(f'Waiting for at least {wait_matching} matching subscription(s)...')
            if args.max_wait_time_secs is not None and args.max_wait_time_secs <= waited_s:
                return (f'Timed out waiting for subscribers: Expected {wait_matching} '
                        f'subcribers but only got {publisher.get_subscription_count()} '
                        'subscribers')     # sic: ros2topic's spelling
            polls = (polls + 1) % 10
            time.sleep(PUB_WAIT_PERIOD_S)
            waited_s += PUB_WAIT_PERIOD_S
        print('publisher: beginning loop')
        count = 0

        def publish() -> None:
            nonlocal count
            now = node.get_clock().now().to_msg()
            for setter in stamp_setters:
                setter(now)
            count += 1
            if args.print and count % args.print == 0:
                print('publishing #%d: %r\n' % (count, message))
            publisher.publish(message)

        publish()
        if times != 1:
            timer = node.create_timer(1.0 / args.rate, publish)
            while times == 0 or count < times:
                rclpy.spin_once(node)
            time.sleep(args.keep_alive)       # for the last messages to reach the wire
            node.destroy_timer(timer)
        else:
            time.sleep(args.keep_alive)
    return None
