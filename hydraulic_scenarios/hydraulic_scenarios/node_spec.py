"""What a scenario starts: a :class:`NodeSpec` per node, one process each or all composed.

:data:`LAYOUT_VARIABLE` (or ``--composed`` on a scenario's command line) chooses between one
process per node (``separate``, the default) and one ``compose`` process holding them all.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Mapping, Sequence

from hydraulic_scenarios.processes import LaunchError, NodeProcess, ProcessGroup, ros_args

__all__ = ['NodeSpec', 'BAG_RECORDER', 'LAYOUT_VARIABLE', 'LAYOUTS', 'scenario_layout',
           'add_layout_option', 'apply_layout_option', 'compose_arguments', 'ComposedStart']


@dataclass(frozen=True)
class NodeSpec:
    """One node of a scenario: ``ros2 run package executable --ros-args -p ...``.

    ``name`` names the process and its log (``logs/<name>.log``), not the ROS node.
    ``exits_by_itself``: the node ends on its own once the plant is done (e.g. ``crane_excitation``
    with ``exit_when_done``); the runner waits for it instead of stopping it.
    """

    name: str
    package: str
    executable: str
    parameters: Mapping[str, object] = field(default_factory=dict)
    remappings: Mapping[str, str] = field(default_factory=dict)
    exits_by_itself: bool = False

    def arguments(self, defaults: Mapping[str, object] | None = None,
                  overrides: Mapping[str, object] | None = None) -> list[str]:
        """Its ``--ros-args``: its parameters over ``defaults``, under ``overrides``."""
        parameters = {**(defaults or {}), **self.parameters, **(overrides or {})}
        return ros_args(parameters, dict(self.remappings))

    def start(self, group: ProcessGroup, defaults: Mapping[str, object] | None = None,
              overrides: Mapping[str, object] | None = None) -> NodeProcess:
        """Start this node in ``group``: its parameters over ``defaults``, under ``overrides``."""
        return group.start(self.name, self.package, self.executable,
                           self.arguments(defaults, overrides))


#: Environment variable choosing how a scenario runs the nodes:
#: ``separate`` (the default: one process each) or ``composed`` (one process, ``compose``).
LAYOUT_VARIABLE = 'HYDRAULIC_SCENARIO_LAYOUT'
LAYOUTS = ('separate', 'composed')


def scenario_layout(environ: Mapping[str, str] = os.environ) -> str:
    """The layout :data:`LAYOUT_VARIABLE` asks for; LaunchError for an unknown one."""
    layout = environ.get(LAYOUT_VARIABLE, '') or 'separate'
    if layout not in LAYOUTS:
        raise LaunchError(f'{LAYOUT_VARIABLE}={layout!r}: not one of {", ".join(LAYOUTS)}')
    return layout


def add_layout_option(parser) -> None:
    """``--composed`` for a scenario's command line (see :func:`apply_layout_option`)."""
    parser.add_argument('--composed', action='store_true',
                        help='run the nodes in one process (compose) instead of one each')


def apply_layout_option(args) -> None:
    """``--composed`` given: every run of this process composed (:data:`LAYOUT_VARIABLE`)."""
    if getattr(args, 'composed', False):
        os.environ[LAYOUT_VARIABLE] = 'composed'


def compose_arguments(nodes: Sequence[tuple[NodeSpec, list[str]]]) -> list[str]:
    """The command line of ``compose`` loading each (spec, its ``--ros-args``) in order."""
    words: list[str] = []
    for spec, arguments in nodes:
        words += [spec.executable, *arguments, '--']
    return words


class ComposedStart:
    """Collects the nodes a scenario starts, to start them as one ``compose`` process."""

    def __init__(self) -> None:
        self.nodes: list[tuple[NodeSpec, list[str]]] = []

    def add(self, spec: NodeSpec, defaults=None, overrides=None) -> None:
        self.nodes.append((spec, spec.arguments(defaults, overrides)))

    def start(self, group: ProcessGroup) -> NodeProcess:
        return group.start('composed', 'hydraulic_scenarios', 'compose',
                           compose_arguments(self.nodes))


#: The recorder every scenario uses; the runner adds ``topics`` and ``output_path``.
BAG_RECORDER = NodeSpec('bag_recorder', 'hydraulic_recording', 'bag_recorder')
