"""The pip-only ``ros2`` (tools/ros2_subset) in-process: ``topic pub``'s YAML-to-message fill
and QoS options, and ``param delete`` against a node in this process.

The subset is imported from its source tree (tools/ros2_subset), not from the venv's copy,
so these tests see the code as it is in the checkout. The fill follows rosidl_runtime_py's
``set_message_fields`` (Jazzy), including its errors; the processes that call it are in
tests/process/test_ros2_topic_pub.py.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'tools' / 'ros2_subset'))

from ros2_subset import cli, param  # noqa: E402
from ros2_subset.messages import set_message_fields  # noqa: E402
from ros2_subset.qos import qos_profile_from_arguments  # noqa: E402
from ros2_subset.topic import message_from_values  # noqa: E402

REFERENCE = 'hydraulic_interfaces/msg/Reference'


# --- YAML -> message ------------------------------------------------------------------------

def test_values_fill_nested_fields_arrays_and_strings() -> None:
    message, setters = message_from_values(
        REFERENCE, '{header: {stamp: {sec: 3, nanosec: 4}, frame_id: base}, value: [321, 2.5], '
                   'first_derivative: [1.0, -1.0]}')
    assert setters == []
    assert (message.header.stamp.sec, message.header.stamp.nanosec) == (3, 4)
    assert message.header.frame_id == 'base'
    assert list(message.value) == [321.0, 2.5]          # YAML ints into float64[]
    assert list(message.first_derivative) == [1.0, -1.0]
    assert list(message.second_derivative) == []         # left at its default
    # the short type form (pkg/Name) as ros2topic takes it; no values: the defaults
    short, _ = message_from_values('hydraulic_interfaces/Reference', '{}')
    assert list(short.value) == [] and short.header.stamp.sec == 0


def test_values_fill_sequences_of_messages_and_fixed_arrays() -> None:
    array_message, _ = message_from_values(
        'diagnostic_msgs/msg/DiagnosticArray',
        '{status: [{name: a, values: [{key: k, value: v}]}, {name: b}]}')
    assert [status.name for status in array_message.status] == ['a', 'b']
    assert (array_message.status[0].values[0].key, array_message.status[0].values[0].value) \
        == ('k', 'v')
    covariance = list(range(36))
    pose, _ = message_from_values('geometry_msgs/msg/PoseWithCovariance',
                                  f'{{pose: {{position: {{x: 1.5}}}}, covariance: {covariance}}}')
    assert pose.pose.position.x == 1.5
    assert pose.covariance.tolist() == [float(c) for c in covariance]   # numpy float64[36]


def test_header_auto_and_time_now_are_stamped_with_the_publishing_clock(ros_context) -> None:
    import rclpy

    message, setters = message_from_values(REFERENCE, '{header: auto, value: [1.0]}')
    assert len(setters) == 1 and message.header.stamp.sec == 0
    node = rclpy.create_node('stamp_probe', context=ros_context)
    try:
        now = node.get_clock().now().to_msg()
        for setter in setters:
            setter(now)
        assert message.header.stamp == now and now.sec > 0
        header, time_setters = message_from_values('std_msgs/msg/Header',
                                                   '{stamp: now, frame_id: probe}')
        assert len(time_setters) == 1 and header.frame_id == 'probe'
        later = node.get_clock().now().to_msg()
        time_setters[0](later)
        assert header.stamp == later
    finally:
        node.destroy_node()


def test_auto_and_now_are_pub_only_a_service_request_takes_them_as_values() -> None:
    from hydraulic_interfaces.msg import Reference

    # As rosidl_runtime_py without expand_header_auto (ros2 service call): not a dict.
    with pytest.raises(TypeError, match="Value 'auto' is expected to be a dictionary but is a "
                                        'str'):
        set_message_fields(Reference(), {'header': 'auto'})


@pytest.mark.parametrize(('message_type', 'values', 'error'), [
    (REFERENCE, '{no_such_field: 1}',
     "Failed to populate field: 'Reference' object has no attribute 'no_such_field'"),
    (REFERENCE, '{value: abc}',
     "Failed to populate field: cannot use a str to initialize an array with typecode 'd'"),
    ('std_msgs/msg/Float64', '{data: abc}',
     "Failed to populate field: could not convert string to float: 'abc'"),
    (REFERENCE, '{header: {stamp: {sec: 99999999999}}}',
     "Failed to populate field: The 'sec' field must be an integer in "
     '[-2147483648, 2147483647]'),
    ('std_msgs/msg/UInt8', '{data: -1}',
     "Failed to populate field: The 'data' field must be an unsigned integer in [0, 255]"),
    ('geometry_msgs/msg/PoseWithCovariance', '{covariance: [1.0, 2.0]}',
     "Failed to populate field: The 'covariance' numpy.ndarray() must have a size of 36"),
    (REFERENCE, '{header: 5}',
     "Failed to populate field: Value '5' is expected to be a dictionary but is a int"),
    (REFERENCE, 'hello', 'The passed value needs to be a dictionary in YAML format'),
    (REFERENCE, '[1, 2]', 'The passed value needs to be a dictionary in YAML format'),
    (REFERENCE, '{value: [1, 2}',
     "The passed value is not valid YAML: expected ',' or ']', but got '}' "
     '(line 1, column 14)'),
    ('hydraulic_interfaces/msg/NoSuchMessage', '{}', 'The passed message type is invalid'),
    ('no_such_package/msg/X', '{}', 'The passed message type is invalid'),
    ('std_srvs/srv/Trigger', '{}', 'The passed message type is invalid'),
    ('Reference', '{}', 'The passed message type is invalid'),
])
def test_bad_values_or_types_are_refused_in_one_line(message_type, values, error) -> None:
    # The range and size checks are the message classes' own, which Jazzy runs only under
    # ROS_PYTHON_CHECK_FIELDS=1: the subset runs them always (its ros2 topic pub would
    # otherwise publish 99999999999 s wrapped, or fail in the C conversion with a traceback).
    with pytest.raises(RuntimeError) as raised:
        message_from_values(message_type, values)
    assert str(raised.value) == error
    assert '\n' not in str(raised.value)


def test_conversions_are_rosidl_runtime_py_s() -> None:
    # A value goes through its field's type, as in the real ros2 topic pub: 2.7 into an
    # integer field is 2, a YAML string into a string field stays, a number into one is text.
    header, _ = message_from_values('std_msgs/msg/Header',
                                    '{stamp: {sec: 2.7}, frame_id: 12}')
    assert header.stamp.sec == 2 and header.frame_id == '12'
    flag, _ = message_from_values('std_msgs/msg/Bool', '{data: true}')
    assert flag.data is True
    nan, _ = message_from_values('std_msgs/msg/Float64', '{data: .nan}')
    assert math.isnan(nan.data)


# --- options --------------------------------------------------------------------------------

def _pub_args(*options: str):
    return cli.command_parser('topic').parse_args(['pub', *options, '/x', 'std_msgs/msg/String'])


def test_pub_defaults_are_ros2topic_s() -> None:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

    args = _pub_args()
    assert (args.rate, args.print, args.once, args.times, args.keep_alive) == \
        (1.0, 1, False, 0, 0.1)
    assert args.wait_matching_subscriptions is None   # 1 with --once/--times, else 0
    assert args.values == '{}' and args.node_name is None and args.spin_time == 0.5
    profile = qos_profile_from_arguments(args)
    assert (profile.history, profile.depth, profile.reliability, profile.durability) == \
        (HistoryPolicy.KEEP_LAST, 10, ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE)


def test_pub_qos_options_override_the_preset() -> None:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSPresetProfiles, ReliabilityPolicy

    args = _pub_args('--qos-profile', 'sensor_data', '--qos-reliability', 'reliable',
                     '--qos-durability', 'transient_local', '--qos-depth', '3',
                     '--qos-history', 'keep_all')
    profile = qos_profile_from_arguments(args)
    assert (profile.history, profile.depth, profile.reliability, profile.durability) == \
        (HistoryPolicy.KEEP_ALL, 3, ReliabilityPolicy.RELIABLE,
         DurabilityPolicy.TRANSIENT_LOCAL)
    # the preset itself is left alone (rclpy hands out one shared object per preset)
    assert QoSPresetProfiles.get_from_short_key('sensor_data').reliability == \
        ReliabilityPolicy.BEST_EFFORT


@pytest.mark.parametrize('options', [['-1', '-t', '2'], ['-r', '0'], ['-t', '-1'],
                                     ['--qos-reliability', 'sometimes'], ['-r', 'fast']])
def test_pub_option_errors_are_argparse_s(options, capsys) -> None:
    with pytest.raises(SystemExit) as raised:
        _pub_args(*options)
    assert raised.value.code == 2
    assert 'ros2 topic pub: error: ' in capsys.readouterr().err


# --- param delete ---------------------------------------------------------------------------

class _Cli:
    """What param's verbs take of a CliNode: a node and a way to wait for a future."""

    def __init__(self, node, spin_until) -> None:
        self.node = node
        self._spin_until = spin_until

    def spin_until_future_complete(self, future, timeout_s=None) -> None:
        assert self._spin_until(future.done), 'the parameter service did not answer'


def test_param_delete_undeclares_a_dynamic_parameter_and_refuses_a_static_one(
        ros_context, node_graph, spin_until) -> None:
    import rclpy
    from rcl_interfaces.msg import ParameterDescriptor

    from hydraulic_controllers.force_controller_node import ForceControllerNode

    target = rclpy.create_node('delete_probe', context=ros_context)
    target.declare_parameter('loose', 1.0, ParameterDescriptor(dynamic_typing=True))
    target.declare_parameter('fixed', 2.0)
    controller = ForceControllerNode(context=ros_context)
    client = rclpy.create_node('_ros2cli_delete', context=ros_context,
                               start_parameter_services=False)
    node_graph([target, controller, client])
    cli_node = _Cli(client, spin_until)

    deleted = param.delete_parameter(cli_node, '/delete_probe', 'loose')
    assert param.delete_report(deleted) == ('Deleted parameter successfully', False)
    assert not target.has_parameter('loose')
    static = param.delete_parameter(cli_node, '/delete_probe', 'fixed')
    assert param.delete_report(static) == \
        ('Deleting parameter failed: Static parameter cannot be undeclared', True)
    assert target.get_parameter('fixed').value == 2.0
    # A project node's table is statically typed: nothing of it can be deleted.
    refused = param.delete_parameter(cli_node, '/force_controller', 'reference_force_n')
    assert param.delete_report(refused) == \
        ('Deleting parameter failed: Static parameter cannot be undeclared', True)
    assert controller.get_parameter('reference_force_n').value == 0.0
    undeclared = param.delete_parameter(cli_node, '/delete_probe', 'no_such_parameter')
    text, to_stderr = param.delete_report(undeclared)
    assert to_stderr and text.startswith(
        'Deleting parameter failed: Invalid access to undeclared parameter(s)')
