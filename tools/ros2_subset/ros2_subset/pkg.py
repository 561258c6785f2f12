"""``ros2 pkg list|executables|prefix``, as ros2pkg prints them, from the ament index that
``ros2 run`` looks in (:mod:`ros2_subset.run`: one lookup for both). Standard library only."""

import argparse
import os

from ros2_subset.run import PackageNotFound, executable_paths, package_prefix, package_prefixes

__all__ = ['VERBS', 'add_arguments', 'executables_lines']

VERBS = {
    'executables': 'Output a list of package specific executables',
    'list': 'Output a list of available packages',
    'prefix': 'Output the prefix path of a package',
}

PACKAGE_NOT_FOUND = 'Package not found'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    verbs = parser.add_subparsers(title='Commands', metavar='')
    sub = verbs.add_parser('executables', help=VERBS['executables'],
                           description=VERBS['executables'])
    sub.add_argument('package_name', nargs='?', help='The package name')
    sub.add_argument('--full-path', action='store_true', default=False,
                     help='Show full path of each executable')
    sub.set_defaults(main=executables_main)
    sub = verbs.add_parser('list', help=VERBS['list'], description=VERBS['list'])
    sub.set_defaults(main=list_main)
    sub = verbs.add_parser('prefix', help=VERBS['prefix'], description=VERBS['prefix'])
    sub.add_argument('package_name', help='The package name')
    sub.add_argument('--share', action='store_true',
                     help='Show share directory for the package')
    sub.set_defaults(main=prefix_main)


def _packages() -> dict[str, str]:
    if not os.environ.get('AMENT_PREFIX_PATH'):
        # ament_index_python's words (ros2pkg lets them out as a traceback).
        raise RuntimeError("Environment variable 'AMENT_PREFIX_PATH' is not set or empty")
    return package_prefixes()


def executables_lines(package_name: str | None = None, full_path: bool = False) -> list[str]:
    """What ``ros2 pkg executables [PACKAGE] [--full-path]`` prints: ``<package> <executable>``
    (or the path) for every executable, packages sorted, each package's paths sorted."""
    names = [package_name] if package_name is not None else list(_packages())
    lines = []
    for name in sorted(names):
        try:
            paths = executable_paths(name)
        except PackageNotFound:
            raise RuntimeError(f"Package '{name}' not found") from None
        lines += [path if full_path else f'{name} {os.path.basename(path)}'
                  for path in sorted(paths)]
    return lines


def executables_main(args: argparse.Namespace) -> None:
    for line in executables_lines(args.package_name, args.full_path):
        print(line)


def list_main(args: argparse.Namespace) -> None:
    for name in sorted(_packages()):
        print(name)


def prefix_main(args: argparse.Namespace) -> str | None:
    try:
        prefix = package_prefix(args.package_name)
    except PackageNotFound:
        return PACKAGE_NOT_FOUND
    print(os.path.join(prefix, 'share', args.package_name) if args.share else prefix)
    return None
