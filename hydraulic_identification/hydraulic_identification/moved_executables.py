"""``bag_recorder`` and ``salvage_bag`` under their old package, kept for one release.

Both moved to ``hydraulic_recording``; ``ros2 run hydraulic_identification bag_recorder`` (and
``salvage_bag``) still works, with one line on stderr naming the new command, then runs the
executable of ``hydraulic_recording`` with the same arguments.
"""

from __future__ import annotations

import sys

__all__ = ['bag_recorder', 'salvage_bag']


def _warn(executable: str) -> None:
    print(f'{executable}: "ros2 run hydraulic_identification {executable}" is deprecated and '
          f'goes in the next release; use "ros2 run hydraulic_recording {executable}"',
          file=sys.stderr, flush=True)


def bag_recorder() -> int:
    _warn('bag_recorder')
    from hydraulic_recording.bag_recorder_node import main
    return main()


def salvage_bag() -> int:
    _warn('salvage_bag')
    from hydraulic_recording.salvage_bag import main
    return main()
