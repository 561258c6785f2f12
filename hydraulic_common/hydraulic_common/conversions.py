"""Message <-> number conversions shared by every node (stamps, durations)."""

from __future__ import annotations

from builtin_interfaces.msg import Time

__all__ = ['stamp_to_seconds', 'seconds_to_stamp', 'stamp_to_nanoseconds']


def stamp_to_nanoseconds(stamp: Time) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def stamp_to_seconds(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def seconds_to_stamp(seconds: float, out: Time | None = None) -> Time:
    """A stamp for ``seconds`` (>= 0), rounded to the nanosecond; fills ``out`` if given."""
    nanoseconds = int(round(seconds * 1e9))
    stamp = out if out is not None else Time()
    stamp.sec, stamp.nanosec = divmod(nanoseconds, 1_000_000_000)
    return stamp
