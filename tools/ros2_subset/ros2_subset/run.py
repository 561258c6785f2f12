"""``ros2 run PACKAGE EXECUTABLE [args]``, as ros2run does it, without importing rclpy.

ros2run finds ``<prefix>/lib/<package>/`` through the ament index (the ``packages`` resource
under a prefix of AMENT_PREFIX_PATH), picks the executable file of that name in it (sub
folders included, hidden ones not), and runs it as a child in the same process group. On
KeyboardInterrupt it keeps waiting: the child gets the terminal's SIGINT itself. Its exit code
is the child's.
"""

import argparse
import os
import shlex
import signal
import subprocess

__all__ = ['PackageNotFound', 'package_prefix', 'package_prefixes', 'executable_paths',
           'run_executable']

MESSAGE_PREFIX = '[ros2run]:'
PACKAGES_INDEX = os.path.join('share', 'ament_index', 'resource_index', 'packages')


class PackageNotFound(LookupError):
    """No prefix of AMENT_PREFIX_PATH registers the package in the ament index."""


def _search_paths() -> list[str]:
    return [prefix for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)
            if prefix and os.path.exists(prefix)]


def package_prefix(package: str) -> str:
    """The first prefix of AMENT_PREFIX_PATH whose ament index has ``package``."""
    for prefix in _search_paths():
        if os.path.isfile(os.path.join(prefix, PACKAGES_INDEX, package)):
            return prefix
    raise PackageNotFound(package)


def package_prefixes() -> dict[str, str]:
    """Every package in the ament index of AMENT_PREFIX_PATH and its prefix (the first that
    has it), as ament_index_python's ``get_packages_with_prefixes``."""
    found: dict[str, str] = {}
    for prefix in _search_paths():
        index = os.path.join(prefix, PACKAGES_INDEX)
        if not os.path.isdir(index):
            continue
        for name in os.listdir(index):
            if not name.startswith('.') and not os.path.isdir(os.path.join(index, name)):
                found.setdefault(name, prefix)
    return found


def executable_paths(package: str) -> list[str]:
    """Every executable file under ``<prefix>/lib/<package>``, as ros2pkg lists them: what
    ``ros2 run`` picks from and ``ros2 pkg executables`` prints."""
    base = os.path.join(package_prefix(package), 'lib', package)
    paths = []
    for directory, subdirectories, files in os.walk(base):
        subdirectories[:] = sorted(d for d in subdirectories if not d.startswith('.'))
        for name in sorted(files):
            path = os.path.join(directory, name)
            if os.access(path, os.X_OK):
                paths.append(path)
    return paths


def _wait_out_the_signal(signum, frame) -> None:
    """The child has the signal too (one process group): ``ros2 run`` only waits for its end."""


def run_executable(path: str, argv: list[str], prefix: list[str] | None = None) -> int:
    # ros2run waits out SIGINT by catching KeyboardInterrupt around communicate(), and dies of
    # SIGTERM, leaving the node (which got it too) orphaned with its exit code lost. Here both
    # are waited out, by a handler that raises nothing: waitpid resumes after it (PEP 475).
    # A KeyboardInterrupt could land before that try (ros2 ends, the child is orphaned) or
    # inside Popen.wait while it holds its lock (the next wait blocks on it for good); both
    # happen to a signal sent as soon as the child has started.
    # Handlers are reset to the default in the child by exec, so the node keeps its own.
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, _wait_out_the_signal)
    process = subprocess.Popen((prefix or []) + [path] + argv)
    process.wait()
    if process.returncode != 0:
        if process.returncode < 0 and -process.returncode in signal.valid_signals():
            print(MESSAGE_PREFIX, signal.strsignal(-process.returncode))
        else:
            print(MESSAGE_PREFIX, 'Process exited with failure %d' % process.returncode)
    return process.returncode


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        '--prefix',
        help='Prefix command, which should go before the executable. Command must be wrapped '
             "in quotes if it contains spaces (e.g. --prefix 'gdb -ex run --args').")
    parser.add_argument('package_name', help='Name of the ROS package')
    parser.add_argument('executable_name', help='Name of the executable')
    parser.add_argument('argv', nargs=argparse.REMAINDER,
                        help='Pass arbitrary arguments to the executable')
    parser.set_defaults(main=main)


def main(args: argparse.Namespace) -> int | str:
    try:
        paths = [p for p in executable_paths(args.package_name)
                 if os.path.basename(p) == args.executable_name]
    except PackageNotFound:
        raise RuntimeError(f"Package '{args.package_name}' not found") from None
    if not paths:
        return 'No executable found'
    if len(paths) > 1:
        raise RuntimeError('Multiple executables found:' + ''.join(f'\n- {p}' for p in paths))
    prefix = shlex.split(args.prefix) if args.prefix is not None else None
    return run_executable(paths[0], args.argv, prefix)
