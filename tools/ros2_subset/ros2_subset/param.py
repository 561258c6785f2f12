"""``ros2 param list|get|set|delete|describe|dump|load`` through the rcl_interfaces services.

Values are parsed as ros2param does (YAML: ``1.0e-6`` a double, ``true`` a bool, ``[1, 2]`` an
integer array, anything else a string) and the answers printed in its words.
"""

import argparse
import re
import sys

from ros2_subset.graph import CliNode, absolute_node_name, add_node_arguments, node_names, \
    wait_for_node

__all__ = ['VERBS', 'add_arguments', 'type_string', 'delete_parameter', 'delete_report']

VERBS = {
    'delete': 'Delete parameter',
    'describe': 'Show descriptive information about declared parameters',
    'dump': 'Show all of the parameters of a node in a YAML file format',
    'get': 'Get parameter',
    'list': 'Output a list of available parameters',
    'load': 'Load parameter file for a node',
    'set': 'Set parameter',
}

SERVICE_WAIT_S = 5.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    verbs = parser.add_subparsers(title='Commands', metavar='')

    def verb(name, main, node_optional=False, timeout=True):
        sub = verbs.add_parser(name, help=VERBS[name], description=VERBS[name])
        add_node_arguments(sub)
        sub.add_argument('node_name', nargs='?' if node_optional else None,
                         help='Name of the ROS node')
        sub.add_argument('--include-hidden-nodes', action='store_true',
                         help='Consider hidden nodes as well')
        if timeout:
            # The real default is 1 s, which its daemon rarely needs; without one, discovery
            # of a fresh process can take longer. It waits only until the node is found.
            sub.add_argument('--timeout', metavar='N', type=int, default=5,
                             help='Wait for N seconds until node becomes available '
                                  '(default %(default)s sec)')
        sub.set_defaults(main=main)
        return sub

    sub = verb('list', list_main, node_optional=True, timeout=False)
    sub.add_argument('--filter', nargs=1, help='Only parameters matching the regex expression '
                     'will be showed. Supports `re` regex syntax.')
    sub.add_argument('--param-prefixes', nargs='+', default=[],
                     help='Only list parameters with the provided prefixes')
    sub.add_argument('--param-type', action='store_true',
                     help='Print parameter types with parameter names')
    sub = verb('get', get_main)
    sub.add_argument('parameter_name', help='Name of the parameter')
    sub.add_argument('--hide-type', action='store_true', help='Hide the type information')
    sub = verb('set', set_main)
    sub.add_argument('parameter_name', help='Name of the parameter')
    sub.add_argument('value', help='Value of the parameter')
    sub = verb('delete', delete_main)
    sub.add_argument('parameter_name', help='Name of the parameter')
    sub = verb('describe', describe_main)
    sub.add_argument('parameter_names', nargs='+', help='Names of the parameters')
    verb('dump', dump_main)
    sub = verb('load', load_main)
    sub.add_argument('parameter_file', help='Parameter file')
    sub.add_argument('--no-use-wildcard', action='store_true',
                     help="Do not load parameters in the '/**' namespace into the node")


def type_string(parameter_type: int) -> str:
    from rcl_interfaces.msg import ParameterType as T
    return {T.PARAMETER_BOOL: 'boolean', T.PARAMETER_INTEGER: 'integer',
            T.PARAMETER_DOUBLE: 'double', T.PARAMETER_STRING: 'string',
            T.PARAMETER_BYTE_ARRAY: 'byte array', T.PARAMETER_BOOL_ARRAY: 'boolean array',
            T.PARAMETER_INTEGER_ARRAY: 'integer array',
            T.PARAMETER_DOUBLE_ARRAY: 'double array',
            T.PARAMETER_STRING_ARRAY: 'string array',
            T.PARAMETER_NOT_SET: 'not set'}[parameter_type]


def _client(cli: CliNode, node_name: str, required: bool = True):
    from rclpy.parameter_client import AsyncParameterClient
    client = AsyncParameterClient(cli.node, node_name)
    if not client.wait_for_services(timeout_sec=SERVICE_WAIT_S):
        if not required:
            return None
        raise RuntimeError('Wait for service timed out waiting for parameter services for '
                           f'node {node_name}')
    return client


def _call(cli: CliNode, node_name: str, future):
    cli.spin_until_future_complete(future)
    response = future.result()
    if response is None:
        raise RuntimeError(f'Exception while calling service of node {node_name}: '
                           f'{future.exception()}')
    return response


class _NodeNotFound(Exception):
    pass


def _node_ready(cli: CliNode, args: argparse.Namespace) -> str:
    name = absolute_node_name(args.node_name)
    if not wait_for_node(cli.node, name, args.include_hidden_nodes, args.timeout):
        raise _NodeNotFound
    return name


def _with_node(body):
    """Run ``body(cli, node_name, args)`` once the node is in the graph (else 'Node not found')."""
    def main(args: argparse.Namespace):
        with CliNode(args) as cli:
            try:
                node_name = _node_ready(cli, args)
            except _NodeNotFound:
                return 'Node not found'
            return body(cli, node_name, args)
    return main


def list_main(args: argparse.Namespace) -> str | None:
    with CliNode(args) as cli:
        nodes = node_names(cli.node, args.include_hidden_nodes)
        wanted = absolute_node_name(args.node_name)
        if wanted:
            if wanted not in [n.full_name for n in nodes]:
                return 'Node not found'
            nodes = [n for n in nodes if n.full_name == wanted]
        pattern = re.compile(args.filter[0]) if args.filter else None
        for node in sorted(nodes):
            client = _client(cli, node.full_name, required=False)
            if client is None:
                print('Wait for service timed out waiting for parameter services for node '
                      f'{node.full_name}')
                continue
            future = client.list_parameters(prefixes=args.param_prefixes)
            cli.spin_until_future_complete(future)
            if future.result() is None:
                print(f"Exception while calling service of node '{node.full_name}': "
                      f'{future.exception()}', file=sys.stderr)
                continue
            names = sorted(future.result().result.names)
            if pattern is not None:
                names = [n for n in names if pattern.match(n)]
            if not args.node_name and names:
                print(f'{node.full_name}:')
            types = {}
            if args.param_type:
                described = _call(cli, node.full_name, client.describe_parameters(names))
                types = {d.name: type_string(d.type) for d in described.descriptors}
            for name in names:
                print(f'  {name} (type: {types[name]})' if args.param_type else f'  {name}')
    return None


@_with_node
def get_main(cli: CliNode, node_name: str, args: argparse.Namespace) -> str | None:
    from rcl_interfaces.msg import ParameterType as T

    response = _call(cli, node_name, _client(cli, node_name).get_parameters(
        [args.parameter_name]))
    if not response.values:
        return 'Parameter not set'
    value = response.values[0]
    labels = {
        T.PARAMETER_BOOL: ('Boolean value is:', lambda v: v.bool_value),
        T.PARAMETER_INTEGER: ('Integer value is:', lambda v: v.integer_value),
        T.PARAMETER_DOUBLE: ('Double value is:', lambda v: v.double_value),
        T.PARAMETER_STRING: ('String value is:', lambda v: v.string_value),
        T.PARAMETER_BYTE_ARRAY: ('Byte values are:', lambda v: v.byte_array_value),
        T.PARAMETER_BOOL_ARRAY: ('Boolean values are:', lambda v: v.bool_array_value),
        T.PARAMETER_INTEGER_ARRAY: ('Integer values are:',
                                    lambda v: v.integer_array_value.tolist()),
        T.PARAMETER_DOUBLE_ARRAY: ('Double values are:',
                                   lambda v: v.double_array_value.tolist()),
        T.PARAMETER_STRING_ARRAY: ('String values are:', lambda v: v.string_array_value),
        T.PARAMETER_NOT_SET: ('Parameter not set.', lambda v: None),
    }
    if value.type not in labels:
        return f"Unknown parameter type '{value.type}'"
    label, extract = labels[value.type]
    python_value = extract(value)
    if args.hide_type:
        print(python_value)
    elif python_value is None:
        print(label)
    else:
        print(label, python_value)
    return None


@_with_node
def set_main(cli: CliNode, node_name: str, args: argparse.Namespace) -> None:
    from rcl_interfaces.msg import Parameter
    from rclpy.parameter import get_parameter_value

    parameter = Parameter(name=args.parameter_name,
                          value=get_parameter_value(string_value=args.value))
    response = _call(cli, node_name, _client(cli, node_name).set_parameters([parameter]))
    result = response.results[0]
    if result.successful:
        print('Set parameter successful' + (f': {result.reason}' if result.reason else ''))
    else:
        print('Setting parameter failed' + (f': {result.reason}' if result.reason else ''),
              file=sys.stderr)


def delete_parameter(cli: CliNode, node_name: str, parameter_name: str):
    """Ask ``node_name`` to delete a parameter, as ros2param does: ``set_parameters`` with
    the type NOT_SET. Returns the node's SetParametersResult (rclpy refuses to undeclare a
    statically typed parameter: ``Static parameter cannot be undeclared``)."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue

    parameter = Parameter(name=parameter_name,
                          value=ParameterValue(type=ParameterType.PARAMETER_NOT_SET))
    response = _call(cli, node_name, _client(cli, node_name).set_parameters([parameter]))
    return response.results[0]


def delete_report(result) -> tuple[str, bool]:
    """``(text, to_stderr)``: ros2param's words for the result of a delete."""
    reason = f': {result.reason}' if result.reason else ''
    if result.successful:
        return 'Deleted parameter successfully' + reason, False
    return 'Deleting parameter failed' + reason, True


@_with_node
def delete_main(cli: CliNode, node_name: str, args: argparse.Namespace) -> None:
    # Exit code 0 either way, as ros2param.
    text, to_stderr = delete_report(delete_parameter(cli, node_name, args.parameter_name))
    print(text, file=sys.stderr if to_stderr else sys.stdout)


@_with_node
def describe_main(cli: CliNode, node_name: str, args: argparse.Namespace) -> None:
    response = _call(cli, node_name, _client(cli, node_name).describe_parameters(
        args.parameter_names))
    for descriptor in response.descriptors:
        print('Parameter name:', descriptor.name)
        print('  Type:', type_string(descriptor.type))
        if descriptor.description:
            print('  Description:', descriptor.description)
        print('  Constraints:')
        if descriptor.read_only:
            print('    Read only: true')
        ranges = list(descriptor.floating_point_range) + list(descriptor.integer_range)
        if ranges:
            print('    Min value:', ranges[0].from_value)
            print('    Max value:', ranges[0].to_value)
            if ranges[0].step:
                print('    Step:', ranges[0].step)
        if descriptor.additional_constraints:
            print('    Additional constraints:', descriptor.additional_constraints)


def _insert(tree: dict, dotted_name: str, value) -> None:
    head, _, rest = dotted_name.partition('.')
    if rest:
        _insert(tree.setdefault(head, {}), rest, value)
    else:
        tree[dotted_name] = value


@_with_node
def dump_main(cli: CliNode, node_name: str, args: argparse.Namespace) -> str | None:
    import yaml
    from rclpy.parameter import parameter_value_to_python

    client = _client(cli, node_name)
    listed = client.list_parameters()
    cli.spin_until_future_complete(listed)
    if listed.result() is None:
        print(f"Exception while calling list_parameters service of node '{node_name}': "
              f'{listed.exception()}', file=sys.stderr)
        return None
    names = sorted(listed.result().result.names)
    response = _call(cli, node_name, client.get_parameters(names))
    parameters: dict = {}
    for name, value in zip(names, response.values):
        _insert(parameters, name, parameter_value_to_python(value))
    print(yaml.dump({node_name: {'ros__parameters': parameters}}, default_flow_style=False))
    return None


@_with_node
def load_main(cli: CliNode, node_name: str, args: argparse.Namespace) -> None:
    from rclpy.parameter import parameter_dict_from_yaml_file

    use_wildcard = not args.no_use_wildcard
    client = _client(cli, node_name)
    # As ros2param: every node's section of the file is sent, not only this node's.
    names = [p.name for p in parameter_dict_from_yaml_file(
        args.parameter_file, use_wildcard).values()]
    response = _call(cli, node_name, client.load_parameter_file(
        args.parameter_file, use_wildcard))
    for name, result in zip(names, response.results):
        reason = f': {result.reason}' if result.reason else ''
        if result.successful:
            print(f'Set parameter {name} successful{reason}')
        else:
            print(f'Set parameter {name} failed{reason}', file=sys.stderr)
