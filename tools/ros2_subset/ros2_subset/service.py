"""``ros2 service list``, ``type`` and ``call`` in ros2service's output format."""

import argparse
import time

from ros2_subset.graph import NODE_NAME_PREFIX, CliNode, add_node_arguments, interface_class
from ros2_subset.messages import set_message_fields

__all__ = ['VERBS', 'add_arguments']

VERBS = {'call': 'Call a service', 'list': 'Output a list of available services',
         'type': "Output a service's type"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    verbs = parser.add_subparsers(title='Commands', metavar='')
    sub = verbs.add_parser('list', help=VERBS['list'], description=VERBS['list'])
    add_node_arguments(sub)
    sub.add_argument('-t', '--show-types', action='store_true',
                     help='Additionally show the service type')
    sub.add_argument('-c', '--count-services', action='store_true',
                     help='Only display the number of services discovered')
    sub.add_argument('--include-hidden-services', action='store_true',
                     help='Consider hidden services as well')
    sub.set_defaults(main=list_main)

    sub = verbs.add_parser('type', help=VERBS['type'], description=VERBS['type'])
    add_node_arguments(sub)
    sub.add_argument('--include-hidden-services', action='store_true',
                     help='Consider hidden services as well')
    sub.add_argument('service_name', help="Name of the ROS service to get type (e.g. "
                                          "'/talker/list_parameters')")
    sub.set_defaults(main=type_main)

    sub = verbs.add_parser('call', help=VERBS['call'], description=VERBS['call'])
    sub.add_argument('service_name',
                     help="Name of the ROS service to call to (e.g. '/add_two_ints')")
    sub.add_argument('service_type', help="Type of the ROS service (e.g. 'std_srvs/srv/Empty')")
    sub.add_argument('values', nargs='?', default='{}',
                     help="Values to fill the service request with in YAML format (e.g. "
                          "'{a: 1, b: 2}'), otherwise the service request will be published "
                          'with default values')
    sub.add_argument('-r', '--rate', metavar='N', type=float,
                     help='Repeat the call at a specific rate in Hz')
    sub.set_defaults(main=call_main)


def list_main(args: argparse.Namespace) -> None:
    services = _services(args)
    if args.count_services:
        print(len(services))
    else:
        for name, types in services:
            print(f'{name} [{", ".join(types)}]' if args.show_types else name)


def _services(args: argparse.Namespace) -> list[tuple[str, list[str]]]:
    from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

    with CliNode(args) as cli:
        return [(n, t) for n, t in cli.node.get_service_names_and_types()
                if args.include_hidden_services or not topic_or_service_is_hidden(n)]


def type_main(args: argparse.Namespace) -> int:
    """Print the type of ``service_name`` (exit 0), or nothing (exit 1), as ros2service."""
    for name, types in _services(args):
        if name == args.service_name:
            print(types[0])
            return 0
    return 1


def call_main(args: argparse.Namespace) -> str | None:
    import yaml

    if args.rate is not None and args.rate <= 0:
        raise RuntimeError('rate must be greater than zero')
    period_s = 1.0 / args.rate if args.rate else None
    try:
        service_type = interface_class(args.service_type, kind='srv')
    except (AttributeError, ModuleNotFoundError, ValueError):
        raise RuntimeError('The passed service type is invalid') from None
    if not (hasattr(service_type, 'Request') and hasattr(service_type, 'Response')):
        raise RuntimeError('The passed type is not a service')
    values = yaml.safe_load(args.values)

    package, name = args.service_type.split('/')[0], args.service_type.split('/')[-1]
    with CliNode(args, node_name=f'{NODE_NAME_PREFIX}_requester_{package}_{name}',
                 spin=False) as cli:
        client = cli.node.create_client(service_type, args.service_name)
        request = service_type.Request()
        try:
            set_message_fields(request, values)
        except Exception as error:
            return f'Failed to populate field: {error}'
        if not client.service_is_ready():
            print('waiting for service to become available...')
            client.wait_for_service()
        while True:
            print(f'requester: making request: {request!r}\n')
            last_call = time.time()
            future = client.call_async(request)
            cli.spin_until_future_complete(future)
            if future.result() is None:
                raise RuntimeError(f'Exception while calling service: {future.exception()!r}')
            print(f'response:\n{future.result()!r}\n')
            if period_s is None or not cli.ok():
                break
            time.sleep(max(0.0, last_call + period_s - time.time()))
    return None
