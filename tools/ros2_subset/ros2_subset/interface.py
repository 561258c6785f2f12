"""``ros2 interface``: ``show TYPE`` (the ``.msg``/``.srv`` text, nested types expanded below
their field with one tab more, as ros2interface prints it; comments of nested types left out
unless ``--all-comments``), and ``list``, ``package PKG``, ``packages`` (the interfaces the
ament index's ``rosidl_interfaces`` resource names, as rosidl_runtime_py reads it)."""

import argparse
import os
import sys

__all__ = ['VERBS', 'add_arguments', 'interface_path']

VERBS = {'list': 'List all interface types available',
         'package': 'Output a list of available interface types within one package',
         'packages': 'Output a list of packages which contain msgs and srvs',
         'show': 'Output the interface definition'}
KINDS = (('msg', 'Messages', '-m', '--only-msgs', 'message'),
         ('srv', 'Services', '-s', '--only-srvs', 'service'),
         ('action', 'Actions', '-a', '--only-actions', 'action'))

SEPARATORS = ('---',)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    verbs = parser.add_subparsers(title='Commands', metavar='')
    sub = verbs.add_parser('show', help=VERBS['show'], description=VERBS['show'])
    comments = sub.add_mutually_exclusive_group()
    comments.add_argument('--all-comments', action='store_true',
                          help='Show all comments, including for nested interface definitions')
    comments.add_argument('--no-comments', action='store_true',
                          help='Show no comments or whitespace')
    sub.add_argument('type', help="Show an interface definition (e.g. "
                     "'example_interfaces/msg/String'). Passing '-' reads the argument from "
                     'stdin.')
    sub.set_defaults(main=show_main)

    sub = verbs.add_parser('list', help=VERBS['list'], description=VERBS['list'])
    _add_only_flags(sub)
    sub.set_defaults(main=list_main)
    sub = verbs.add_parser('package', help=VERBS['package'], description=VERBS['package'])
    _add_only_flags(sub)
    sub.add_argument('package_name', help="Name of the ROS package (e.g. 'example_interfaces')")
    sub.set_defaults(main=package_main)
    sub = verbs.add_parser('packages', help=VERBS['packages'], description=VERBS['packages'])
    _add_only_flags(sub, packages=True)
    sub.set_defaults(main=packages_main)


def _add_only_flags(parser: argparse.ArgumentParser, packages: bool = False) -> None:
    """ros2interface's -m/-s/-a (``packages``: -m/-s, which filter packages, not types)."""
    for kind, _title, short, long, word in (KINDS[:2] if packages else KINDS):
        text = (f'Only list packages that generate {word}s' if packages
                else f'Print out only the {word} types')
        parser.add_argument(short, long, dest=f'only_{kind}', action='store_true', help=text)


def interfaces(packages=None) -> dict[str, list[str]]:
    """``{package: ['msg/Name', 'srv/Name', ...]}`` (sorted) of ``packages`` (default: every
    package the ament index lists with interfaces); ``LookupError`` for an unknown package."""
    from ament_index_python import get_resource, get_resources, has_resource

    out = {}
    for package in sorted(get_resources('rosidl_interfaces') if packages is None else packages):
        if not has_resource('packages', package):
            raise LookupError(f"Unknown package '{package}'")
        try:
            content, _path = get_resource('rosidl_interfaces', package)
        except LookupError:
            out[package] = []
            continue
        out[package] = sorted({line.rsplit('.', 1)[0] for line in content.splitlines()
                               if '/' in line and '_' not in line.rsplit('/', 1)[-1]})
    return out


def _wanted(args: argparse.Namespace, kinds=KINDS) -> list[str]:
    chosen = [kind for kind, *_rest in kinds if getattr(args, f'only_{kind}', False)]
    return chosen or [kind for kind, *_rest in kinds]


def list_main(args: argparse.Namespace) -> None:
    found = interfaces()
    for kind, title, *_rest in KINDS:
        if kind in _wanted(args):
            print(f'{title}:')
            for package, names in found.items():
                for name in names:
                    if name.startswith(kind + '/'):
                        print(f'    {package}/{name}')


def package_main(args: argparse.Namespace) -> str | None:
    try:
        found = interfaces([args.package_name])
    except LookupError as error:
        return str(error)
    wanted = _wanted(args)
    for package, names in found.items():
        for name in names:
            if name.split('/', 1)[0] in wanted:
                print(f'{package}/{name}')
    return None


def packages_main(args: argparse.Namespace) -> None:
    wanted = _wanted(args, KINDS[:2]) if (args.only_msg or args.only_srv) else None
    for package, names in interfaces().items():
        if wanted is None or any(name.split('/', 1)[0] in wanted for name in names):
            print(package)


def interface_path(name: str) -> str:
    """``pkg/msg/Name`` -> ``<prefix>/share/pkg/msg/Name.msg`` through the ament index."""
    parts = name.split('/')
    if len(parts) < 2:
        raise ValueError(f"Invalid name '{name}'. Expected at least two parts separated by '/'")
    if not all(parts):
        raise ValueError(f"Invalid name '{name}'. Must not contain empty parts")
    if '..' in parts:
        raise ValueError(f"Invalid name '{name}'. Must not contain '..'")
    from ros2_subset.run import PackageNotFound, package_prefix
    try:
        prefix = package_prefix(parts[0])
    except PackageNotFound:
        raise LookupError(f"Unknown package '{parts[0]}'") from None
    path = os.path.join(prefix, 'share', name)
    if len(parts[-1].rsplit('.', 1)) == 1:
        if os.path.exists(f'{path}.{parts[-2]}'):
            return f'{path}.{parts[-2]}'
        path += '.idl'
    if not os.path.exists(path):
        raise LookupError(f"Could not find the interface '{path}'")
    return path


class _Line:
    """One line of an interface file, parsed as rosidl_adapter parses it."""

    def __init__(self, package: str, message: str, text: str) -> None:
        from rosidl_adapter.parser import parse_message_string

        self.text = text
        self.spec = None if text in SEPARATORS else parse_message_string(
            pkg_name=package, msg_name=message, message_string=text)

    def is_comment(self) -> bool:
        return bool(self.spec and self.spec.annotations['comment'])

    def _element(self):
        if self.spec is None:
            return None
        return (self.spec.fields or self.spec.constants or [None])[0]

    def trailing_comment(self) -> str | None:
        element = self._element()
        comment = element.annotations.get('comment') if element is not None else None
        return comment[0] if comment else None

    def nested_type(self) -> str | None:
        if not (self.spec and self.spec.fields) or '/' not in str(self.spec.fields[0].type):
            return None
        field_type = self.spec.fields[0].type
        text = str(field_type)
        if field_type.is_array:
            text = text[:text.find('[')]
        return text.replace('/', '/msg/')


def _show(name: str, comments: bool, nested_comments: bool, indent: int = 0) -> None:
    parts = name.split('/')
    if len(parts) != 3:
        raise ValueError(f"Invalid name '{name}'. Expected three parts separated by '/'")
    with open(interface_path(name)) as source:
        lines = [_Line(parts[0], parts[2], raw.rstrip()) for raw in source]
    for line in lines:
        text = line.text
        if not comments:
            if not text or line.is_comment():
                continue
            trailing = line.trailing_comment()
            if trailing:
                # ros2interface cuts one character before the comment text: keeps the '#'
                text = text[:text.find(trailing) - 1].strip()
        print(indent * '\t' + text if text else '')
        nested = line.nested_type()
        if nested:
            _show(nested, nested_comments, nested_comments, indent + 1)


def show_main(args: argparse.Namespace) -> str | None:
    name = args.type
    if name == '-':
        name = sys.stdin.readline().strip()
    try:
        _show(name, comments=not args.no_comments, nested_comments=args.all_comments)
    except (ValueError, LookupError) as error:
        return str(error)
    return None
