"""``ros2``: the dispatcher. Imports nothing heavy: ``ros2 run`` must start its child fast."""

import argparse
import importlib
import os
import signal
import sys

__all__ = ['COMMANDS', 'main', 'verb_table']

PROVIDED_BY = ('This is the subset of the ros2 command line that the hydraulic control project '
               'provides for pip-only installs (ROS 2 Jazzy from PyPI wheels, which carry no '
               'ros2cli). A ROS 2 install from apt has the real ros2 with every command.')

#: command: (module, help). The help texts are ros2cli's, with what this subset covers.
COMMANDS = {
    'bag': ('bag', 'Various rosbag related sub-commands (info, play, record)'),
    'interface': ('interface', 'Show information about ROS interfaces (show)'),
    'node': ('node', 'Various node related sub-commands (info, list)'),
    'param': ('param', 'Various param related sub-commands '
              '(delete, describe, dump, get, list, load, set)'),
    'pkg': ('pkg', 'Various package related sub-commands (executables, list, prefix)'),
    'run': ('run', 'Run a package specific executable'),
    'service': ('service', 'Various service related sub-commands (call, list)'),
    'topic': ('topic', 'Various topic related sub-commands (echo, hz, info, list, pub)'),
}

#: Commands of the real ros2 (Jazzy, with the usual extensions) that this subset leaves out.
REAL_COMMANDS = {'action', 'component', 'control', 'daemon', 'doctor', 'extension_points',
                 'extensions', 'launch', 'lifecycle', 'multicast', 'security', 'wtf'}

#: The verbs of the real commands (ros2cli and rosbag2, Jazzy): one of these that the subset
#: lacks is refused with a reason; any other word is left to argparse ("invalid choice").
REAL_VERBS = {
    'bag': {'burst', 'convert', 'info', 'list', 'play', 'record', 'reindex'},
    'interface': {'list', 'package', 'packages', 'proto', 'show'},
    'node': {'info', 'list'},
    'param': {'delete', 'describe', 'dump', 'get', 'list', 'load', 'set'},
    'pkg': {'create', 'executables', 'list', 'prefix', 'xml'},
    'service': {'call', 'echo', 'find', 'info', 'list', 'type'},
    'topic': {'bw', 'delay', 'echo', 'find', 'hz', 'info', 'list', 'pub', 'type'},
}

NOT_PROVIDED = 'not provided by this pip-only subset; use a ROS 2 install from apt'

#: Why a command ('launch') or verb ('pkg create') is left out; others get DEFAULT_WHY.
WHY = {
    'action': 'the project has no actions',
    'component': 'the ROS 2 wheels of requirements-ros-wheels.txt have no component '
                 'container; the project composes its nodes with ros2 run hydraulic_scenarios '
                 'compose',
    'control': 'ros2_control is not part of this project',
    'daemon': 'this subset has no daemon: every call discovers the graph itself',
    'extension_points': 'this subset has a fixed set of commands, no plugin system',
    'extensions': 'this subset has a fixed set of commands, no plugin system',
    'launch': 'launch and launch_ros are not among the ROS 2 wheels of '
              'requirements-ros-wheels.txt; the project starts its graphs with '
              'hydraulic_scenarios.launch_free',
    'lifecycle': 'no node of the project is a lifecycle node',
    'multicast': 'the project keeps DDS on loopback UDP and finds peers by unicast, see '
                 'hydraulic_common/dds/loopback_udp.xml',
    'security': 'sros2 is not among the ROS 2 wheels of requirements-ros-wheels.txt',
    'bag record -a': 'bag_recorder records the topics it is given: name them',
    'doctor': "ros2doctor checks a ROS 2 install's setup and network; the subset has no checks",
    'wtf': "ros2doctor checks a ROS 2 install's setup and network; the subset has no checks",
    'pkg create': 'its package templates come with ros2pkg; a new package of this project is '
                  'a copy of an existing one, see CONTRIBUTING.md',
}
DEFAULT_WHY = 'this subset has only what the documentation of the project uses'


def verb_table() -> str:
    """Every command and verb of the real ``ros2`` (ros2cli and rosbag2, Jazzy) and of this
    subset, as a Markdown table: provided here, or refused with the reason and the real
    command to use (docs/ros2_cli_subset.md holds it, written by scripts/generate_docs.py)."""
    rows = ['| Command | In the subset | Why not (the real ros2 has it) |', '|---|---|---|']
    for command in sorted(set(COMMANDS) | REAL_COMMANDS):
        if command in REAL_COMMANDS:
            rows.append(f'| `ros2 {command}` | refused | {WHY.get(command, DEFAULT_WHY)} |')
            continue
        module = importlib.import_module(f'ros2_subset.{COMMANDS[command][0]}')
        verbs = getattr(module, 'VERBS', None)
        if verbs is None:
            rows.append(f'| `ros2 {command}` | provided | |')
            continue
        for verb in sorted(set(verbs) | REAL_VERBS.get(command, set())):
            if verb in verbs:
                rows.append(f'| `ros2 {command} {verb}` | provided | |')
            else:
                why = WHY.get(f'{command} {verb}', DEFAULT_WHY)
                rows.append(f'| `ros2 {command} {verb}` | refused | {why} |')
    return '\n'.join(rows)


def refusal(words: str, provided: list[str] | None = None) -> str:
    """The one line that refuses ``ros2 <words>``, with the reason (and what is provided)."""
    why = WHY.get(words, DEFAULT_WHY)
    if provided:
        why += f'; provided: {", ".join(sorted(provided))}'
    return f'ros2 {words}: {NOT_PROVIDED} ({why})'


def _top_parser() -> argparse.ArgumentParser:
    lines = [f'  {name:<10} {text}' for name, (_, text) in sorted(COMMANDS.items())]
    parser = argparse.ArgumentParser(
        prog='ros2', formatter_class=argparse.RawDescriptionHelpFormatter,
        usage='ros2 [-h] [--use-python-default-buffering] <command> ...',
        description='ros2 is an extensible command-line tool for ROS 2.\n\n' + PROVIDED_BY,
        epilog='Commands:\n' + '\n'.join(lines)
        + '\n\n  Call `ros2 <command> -h` for more detailed usage.')
    parser.add_argument(
        '--use-python-default-buffering', action='store_true',
        help='Do not force line buffering in stdout and instead use the python default '
             'buffering')
    return parser


def command_parser(command: str) -> argparse.ArgumentParser:
    """The parser of one command, its verbs added by the command's module."""
    module_name, text = COMMANDS[command]
    module = importlib.import_module(f'ros2_subset.{module_name}')
    parser = argparse.ArgumentParser(
        prog=f'ros2 {command}', formatter_class=argparse.RawDescriptionHelpFormatter,
        description=f'{text}.\n\n{PROVIDED_BY}')
    module.add_arguments(parser)
    return parser


def _run(argv: list[str]) -> int | str | None:
    top = _top_parser()
    index = 0
    while index < len(argv) and argv[index].startswith('-'):
        index += 1
    options, rest = argv[:index], argv[index:]
    top_args = top.parse_args(options)
    if not top_args.use_python_default_buffering:
        sys.stdout.reconfigure(line_buffering=True)
    if not rest:
        top.print_help()
        return 0
    command = rest[0]
    if command not in COMMANDS:
        if command in REAL_COMMANDS:
            return refusal(command)
        return (f"ros2: unknown command '{command}' (this pip-only subset provides "
                f"{', '.join(sorted(COMMANDS))}; see ros2 --help)")
    module_name = COMMANDS[command][0]
    module = importlib.import_module(f'ros2_subset.{module_name}')
    verbs = getattr(module, 'VERBS', None)
    if verbs is not None:
        verb_args = rest[1:]
        verb = next((a for a in verb_args if not a.startswith('-')), None)
        if verb is not None and verb not in verbs and verb in REAL_VERBS.get(command, ()):
            return refusal(f'{command} {verb}', list(verbs))
    parser = command_parser(command)
    args = parser.parse_args(rest[1:])
    if getattr(args, 'main', None) is None:
        parser.print_help()
        return 0
    return args.main(args)


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``ros2`` console script; exits as ros2cli does (a string: exit 1)."""
    try:
        rc = _run(sys.argv[1:] if argv is None else argv)
    except KeyboardInterrupt:
        rc = signal.SIGINT
    except RuntimeError as error:
        rc = str(error)
    except BrokenPipeError:
        # The reader went away (``ros2 topic list | head``): no traceback, as grep would.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        rc = 1
    sys.exit(rc)
