"""``compose``: several of the project's nodes in ONE process, on one executor.

    ros2 run hydraulic_scenarios compose [--dds-only] plant_sim --ros-args -p mode:=realtime -- \\
        force_controller --ros-args -p reference_force_n:=500.0 -- bag_recorder

Each word naming a node (:data:`NODES`: its executable's name) loads one node; the
``--ros-args ... --`` after it are that node's alone, exactly what it would get as
``ros2 run <pkg> <node> --ros-args ...`` (parameters, ``--params-file``, remappings,
``__node`` / ``__ns``): every node is built with ``cli_args`` and
``use_global_arguments=False``, so nothing leaks from one to the next. The same node may be
loaded twice under two names (``-r __node:=other``). Names, topics, parameters and services
are the same as in separate processes; what changes is the transport. The loop's critical
path becomes two calls (:mod:`hydraulic_common.core.local_delivery`, as ros2_control's
controller manager calls its controllers): the realtime plant hands each sample to the
controller within its step, and the controller's command reaches the plant the same way, before
either is written to DDS; every other reader (the recorder, ``ros2 topic echo``, another
process) still gets both over DDS, and the nodes drop the DDS copies of what they took by a
call. ``--dds-only`` keeps every message on DDS (Fast DDS hands it to a reader of the same
process without the network stack): the A/B of ``make bench``. A node whose
callbacks are long and rare (``identifier``: a fit per service call) spins on an executor and
a thread of its own, so that a fit does not hold the loop (``StoppableNode.own_thread``); the
recorder's many short callbacks are cheaper on the loop's executor.

Run like one node (:func:`hydraulic_common.node_runtime.run_nodes`): SIGINT/SIGTERM stops all
(the recorder drains, the last loaded first); a node that finishes by itself (the plant at
``duration_s``) is shut down alone and the others run on; the process exits once none is left,
with the first non-zero exit code, and a node that fails takes the others with it.
"""

from __future__ import annotations

import importlib
import sys
from dataclasses import dataclass

from hydraulic_common.core.cli import fail
from hydraulic_identification.moved_executables import keep_node_name

__all__ = ['NODES', 'OLD_NAMES', 'ComposedNode', 'parse_command_line', 'main']

PROGRAM = 'compose'

#: node (= executable) name -> (module, class), imported only when loaded.
NODES = {
    'plant_sim': ('hydraulic_plant_sim.plant_sim_node', 'PlantSimNode'),
    'force_controller': ('hydraulic_controllers.force_controller_node', 'ForceControllerNode'),
    'pwm_force_controller': ('hydraulic_controllers.pwm_force_controller_node',
                             'PwmForceControllerNode'),
    'crane_controller': ('hydraulic_controllers.crane_controller_node', 'CraneControllerNode'),
    'stewart_controller': ('hydraulic_controllers.stewart_controller_node',
                           'StewartControllerNode'),
    'pose_observer': ('stewart_observer.pose_observer_node', 'PoseObserverNode'),
    'bag_recorder': ('hydraulic_recording.bag_recorder_node', 'BagRecorderNode'),
    'crane_excitation': ('hydraulic_identification.crane_excitation_node',
                         'CraneExcitationNode'),
    'identifier': ('hydraulic_identification.identifier_node', 'IdentifierNode'),
}

#: old name -> node of :data:`NODES`, for one release: one line on stderr, and the node keeps
#: its old name (as the old executable does, :mod:`hydraulic_identification.moved_executables`).
OLD_NAMES = {'excitation': 'crane_excitation'}


@dataclass(frozen=True)
class ComposedNode:
    """One node to load: its executable's name and its own ``--ros-args ...`` words
    (``old_name``: the deprecated name it was asked for by)."""

    name: str
    ros_args: tuple[str, ...] = ()
    old_name: str = ''

    def node_class(self):
        module, cls = NODES[self.name]
        return getattr(importlib.import_module(module), cls)

    def factory(self):
        """Builds the node with its own arguments only."""
        node_class = self.node_class()
        cli_args = list(self.ros_args)
        return lambda: node_class(cli_args=cli_args, use_global_arguments=False)


def parse_command_line(words: list[str]) -> list[ComposedNode]:
    """``NODE [--ros-args ... [--]] NODE ...`` -> the nodes; ValueError names a bad word."""
    nodes: list[ComposedNode] = []
    i = 0
    while i < len(words):
        word = words[i]
        if word == '--':                       # a stray separator between nodes
            i += 1
            continue
        if word not in NODES and word not in OLD_NAMES:
            raise ValueError(f'{word!r} is not a node (one of {", ".join(NODES)})'
                             if not word.startswith('-') or not nodes
                             else f'{word!r}: a node\'s arguments start with --ros-args')
        i += 1
        arguments: list[str] = []
        if i < len(words) and words[i] == '--ros-args':
            end = words.index('--', i) if '--' in words[i:] else len(words)
            arguments = words[i:end]
            i = end + 1
        if word in OLD_NAMES:
            nodes.append(ComposedNode(OLD_NAMES[word], tuple(keep_node_name(arguments, word)),
                                      old_name=word))
        else:
            nodes.append(ComposedNode(word, tuple(arguments)))
    if not nodes:
        raise ValueError(f'no node given (one or more of {", ".join(NODES)})')
    return nodes


_USAGE = __doc__.split('\n\n')[1]


def main(args: list[str] | None = None) -> int:
    words = list(sys.argv[1:] if args is None else args)
    if words and words[0] in ('-h', '--help'):
        print(f'usage:\n{_USAGE}\nnodes: {", ".join(NODES)}')
        return 0
    direct = True
    if words and words[0] == '--dds-only':
        direct = False
        words = words[1:]
    try:
        nodes = parse_command_line(words)
    except ValueError as error:
        fail(PROGRAM, error)
    for node in nodes:
        if node.old_name:
            print(f'{PROGRAM}: node "{node.old_name}" is deprecated and goes in the next '
                  f'release; use "{node.name}"', file=sys.stderr, flush=True)
    from hydraulic_common.node_runtime import run_nodes

    # No global ROS arguments: each node has its own (rclpy.init would take sys.argv's).
    return run_nodes([node.factory() for node in nodes], args=[PROGRAM], direct=direct)


if __name__ == '__main__':
    raise SystemExit(main())
