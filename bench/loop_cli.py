"""The command line every measured loop process of the bench shares (ping, pong, floor)."""

from __future__ import annotations

import argparse
import os

__all__ = ['loop_arguments']


def loop_arguments(description: str, argv: list[str] | None, roles: tuple[str, ...] = (),
                   port: bool = False) -> argparse.Namespace:
    """Parse ``[role] [--port] --duration --rate --out --started-file``, then apply the
    scheduling ``HYDRAULIC_REALTIME_PRIORITY`` asks for - the same as the nodes compared with."""
    from hydraulic_common.core.realtime import apply_realtime_priority

    parser = argparse.ArgumentParser(description=description.split('\n\n')[0])
    if roles:
        parser.add_argument('role', choices=roles)
    if port:
        parser.add_argument('--port', type=int, required=True)
    parser.add_argument('--duration', type=float, default=60.0, help='[s]')
    parser.add_argument('--rate', type=float, default=1000.0, help='[Hz]')
    parser.add_argument('--out', default=os.devnull, help='timing log (.npz)')
    parser.add_argument('--started-file', default=None,
                        help='created when the measured loop begins')
    args = parser.parse_args(argv)
    apply_realtime_priority()
    return args
