"""``ros2 bag record``: rosbag2 Jazzy's syntax for the options this subset has, recorded by the
project's ``bag_recorder`` (package ``hydraulic_recording``) - the same rosbag2 bags, MCAP or
sqlite3, with each topic subscribed when it appears, at the QoS rosbag2 would request.

    ros2 bag record /actuator_state /valve_command -o run1 -s sqlite3

runs ``bag_recorder --ros-args -p topics:=[...] -p output_path:=run1 -p storage:=sqlite3 -r
__node:=rosbag2_recorder`` as ``ros2 run`` runs a node: in the same process group, SIGINT and
SIGTERM waited out (the recorder gets them too, closes the bag and exits 0), its exit code
``ros2``'s. Without ``-o`` the bag is named as rosbag2 names it, ``rosbag2_YYYY_MM_DD-HH_MM_SS``.
Imports nothing heavy: the recorder is a process of its own.
"""

from __future__ import annotations

import argparse
import json
import os
import time

__all__ = ['DESCRIPTION', 'add_record_arguments', 'recorder_arguments', 'record_main']

DESCRIPTION = 'Record ROS data to a bag'
RECORDER_PACKAGE, RECORDER = 'hydraulic_recording', 'bag_recorder'
NODE_NAME = 'rosbag2_recorder'         # rosbag2's --node-name default
STORAGES = ('mcap', 'sqlite3')


def add_record_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('topics', nargs='*', default=[], metavar='topics',
                        help='List of topics to record.')
    parser.add_argument('--topics', dest='topic_list', nargs='+', default=[], metavar='topic',
                        help='List of topics to record (as the positional ones).')
    parser.add_argument('-a', '--all', action='store_true',
                        help='Record all topics (not provided: bag_recorder records the '
                             'topics it is given)')
    parser.add_argument('-o', '--output',
                        help='Destination of the bagfile to create, defaults to a timestamped '
                             'folder in the current directory.')
    parser.add_argument('-s', '--storage', default='mcap', choices=STORAGES,
                        help="Storage identifier to be used, defaults to 'mcap'.")
    parser.add_argument('--use-sim-time', action='store_true',
                        help='Use simulation time for message timestamps by subscribing to '
                             'the /clock topic.')
    parser.add_argument('--node-name', default=NODE_NAME,
                        help=f'Specify the recorder node name. Default is {NODE_NAME}.')


def default_output(now_s: float) -> str:
    """rosbag2's bag name for a recording started at ``now_s`` (local time)."""
    return time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S', time.localtime(now_s))


def recorder_arguments(args: argparse.Namespace, now_s: float) -> list[str] | str:
    """``bag_recorder``'s command-line arguments for ``args``, or the one line that refuses
    them (exit code 1)."""
    if args.all:
        from ros2_subset.cli import refusal

        return refusal('bag record -a')
    topics = list(dict.fromkeys(args.topics + args.topic_list))
    if not topics:
        return ('Need to specify at least one topic to record (positional or --topics); '
                '-a is not provided by this subset')
    output = args.output or default_output(now_s)
    if os.path.exists(output):
        return f"Output folder '{output}' already exists."
    words = ['--ros-args', '-p', f'topics:={json.dumps(topics)}',
             '-p', f'output_path:={json.dumps(output)}', '-p', f'storage:={args.storage}',
             '-r', f'__node:={args.node_name}']
    if args.use_sim_time:
        words += ['-p', 'use_sim_time:=true']
    return words


def record_main(args: argparse.Namespace) -> int | str:
    from ros2_subset.run import PackageNotFound, executable_paths, run_executable

    words = recorder_arguments(args, time.time())
    if isinstance(words, str):
        return words
    try:
        paths = [p for p in executable_paths(RECORDER_PACKAGE)
                 if os.path.basename(p) == RECORDER]
    except PackageNotFound:
        paths = []
    if not paths:
        return (f'ros2 bag record: this subset records with {RECORDER_PACKAGE} {RECORDER}, '
                'which is not in the ament index (source install/setup.bash or '
                'scripts/env.sh)')
    return run_executable(paths[0], words)
