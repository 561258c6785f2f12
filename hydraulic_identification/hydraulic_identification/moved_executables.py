"""Executables under their old names, kept for one release.

Each old name prints one line on stderr naming the new command, then runs the new executable
with the same arguments:

* ``bag_recorder``, ``salvage_bag``: moved to ``hydraulic_recording`` (same names);
* ``excitation``, ``identify_bag``: the crane's, renamed ``crane_excitation`` and
  ``crane_identify_bag`` (the force actuator's carry ``force_``). ``excitation`` keeps its
  node's old name (``-r __node:=excitation``, unless the command line names the node), so
  that a params file keyed ``excitation:`` and ``/excitation/status`` keep working for the
  release.
"""

from __future__ import annotations

import importlib
import sys

__all__ = ['RENAMED', 'deprecation_line', 'keep_node_name', 'bag_recorder', 'salvage_bag',
           'excitation', 'identify_bag']

#: old executable of hydraulic_identification -> (package, executable) that replaces it.
RENAMED = {
    'bag_recorder': ('hydraulic_recording', 'bag_recorder'),
    'salvage_bag': ('hydraulic_recording', 'salvage_bag'),
    'excitation': ('hydraulic_identification', 'crane_excitation'),
    'identify_bag': ('hydraulic_identification', 'crane_identify_bag'),
}


def deprecation_line(old: str) -> str:
    """The one line an old name prints: what to type instead."""
    package, new = RENAMED[old]
    return (f'{old}: "ros2 run hydraulic_identification {old}" is deprecated and goes in the '
            f'next release; use "ros2 run {package} {new}"')


def _run(old: str, module: str, *args) -> int:
    print(deprecation_line(old), file=sys.stderr, flush=True)
    return importlib.import_module(module).main(*args)


def keep_node_name(argv: list[str], name: str) -> list[str]:
    """``argv`` with ``-r __node:=name`` after it, unless it names the node itself."""
    if any(word.startswith(('__node:=', '__name:=')) for word in argv):
        return list(argv)
    return [*argv, '--ros-args', '-r', f'__node:={name}']


def bag_recorder() -> int:
    return _run('bag_recorder', 'hydraulic_recording.bag_recorder_node')


def salvage_bag() -> int:
    return _run('salvage_bag', 'hydraulic_recording.salvage_bag')


def excitation() -> int:
    return _run('excitation', 'hydraulic_identification.crane_excitation_node',
                keep_node_name(sys.argv, 'excitation'))


def identify_bag() -> int:
    return _run('identify_bag', 'hydraulic_identification.crane_identify_bag')
