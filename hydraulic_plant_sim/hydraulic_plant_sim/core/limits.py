"""Physical limits of the plant models: one bitmask scheme and one counter for all of them.

Every plant model reports, with each measurement, which of its physical limits were active at
any instant of the step that ended there (a bitmask; the Stewart platform one per leg), and
counts per limit the steps in which it was. The bits are the same in every model and in every
state message (the ``LIMIT_*`` constants of ``ActuatorState``, ``ForceSensorState``,
``CraneJointMeasurement`` and ``StewartSensors`` carry these values; a test keeps them equal):

==========================  =====  ==========================================================
bit                         value  meaning
==========================  =====  ==========================================================
``LIMIT_CAVITATION``          1    a chamber pressure held at the cavitation floor (0 Pa =
                                   tank pressure: an anti-cavitation check valve refills it)
``LIMIT_RELIEF``              2    a chamber pressure held at the relief valve's setting
``LIMIT_END_STOP_RETRACTED``  4    the piston on (or pressed into) its retracted end stop
``LIMIT_END_STOP_EXTENDED``   8    the piston on (or pressed into) its extended end stop
``LIMIT_VALVE_SATURATED``    16    the valve input at its rated limit (rated current, or
                                   ``|u| = 1`` of a normalised input): more is not possible
``LIMIT_SPOOL_SATURATED``    32    the spool beyond full opening: the flow saturated although
                                   the spool dynamics overshoot (models with a spool only)
==========================  =====  ==========================================================

ROS-free: plain ints, so a node copies the mask into its message unchanged.
"""

from __future__ import annotations

from typing import Iterable

__all__ = [
    'LIMIT_BITS',
    'LIMIT_CAVITATION',
    'LIMIT_END_STOP_EXTENDED',
    'LIMIT_END_STOP_RETRACTED',
    'LIMIT_RELIEF',
    'LIMIT_SPOOL_SATURATED',
    'LIMIT_VALVE_SATURATED',
    'LimitCounter',
    'clamp_pressure',
    'combined_mask',
    'limit_names',
]

LIMIT_CAVITATION = 1
LIMIT_RELIEF = 2
LIMIT_END_STOP_RETRACTED = 4
LIMIT_END_STOP_EXTENDED = 8
LIMIT_VALVE_SATURATED = 16
LIMIT_SPOOL_SATURATED = 32

#: Name of every bit, in bit order (the names are the message constants without ``LIMIT_``).
LIMIT_BITS: dict[int, str] = {
    LIMIT_CAVITATION: 'cavitation',
    LIMIT_RELIEF: 'relief',
    LIMIT_END_STOP_RETRACTED: 'end_stop_retracted',
    LIMIT_END_STOP_EXTENDED: 'end_stop_extended',
    LIMIT_VALVE_SATURATED: 'valve_saturated',
    LIMIT_SPOOL_SATURATED: 'spool_saturated',
}


def clamp_pressure(pressure: float, relief: float) -> tuple[float, int]:
    """A chamber pressure held in ``[0, relief]`` (``relief >= 0``) and the bit of the limit
    that held it: ``(0.0, LIMIT_CAVITATION)`` below the cavitation floor, ``(relief,
    LIMIT_RELIEF)`` above the relief valve's setting, else ``(pressure, 0)`` (also a NaN:
    the caller's own checks report it). No arithmetic: the value is one of the three inputs."""
    if pressure < 0.0:
        return 0.0, LIMIT_CAVITATION
    if pressure > relief:
        return relief, LIMIT_RELIEF
    return pressure, 0


def combined_mask(masks: int | Iterable[int]) -> int:
    """One mask, or the union of per-actuator masks (e.g. the Stewart platform's six legs)."""
    if isinstance(masks, int):
        return masks
    combined = 0
    for mask in masks:
        combined |= int(mask)
    return combined


def limit_names(mask: int) -> list[str]:
    """Names of the bits set in ``mask``, in bit order (``['relief', 'end_stop_extended']``)."""
    return [name for bit, name in LIMIT_BITS.items() if mask & bit]


class LimitCounter:
    """Steps in which each limit was active, over the model's life (not reset by ``reset``).

    ``record(mask)`` once per step (per leg for a multi-actuator model); ``counts`` maps each
    limit name to its count, ``total_steps`` counts the recorded steps.
    """

    def __init__(self) -> None:
        self.counts: dict[str, int] = {name: 0 for name in LIMIT_BITS.values()}
        self.total_steps = 0

    def record(self, masks: int | Iterable[int]) -> None:
        """Count one step; ``masks``: the step's mask, or one mask per actuator."""
        self.total_steps += 1
        combined = combined_mask(masks)
        if combined:
            for bit, name in LIMIT_BITS.items():
                if combined & bit:
                    self.counts[name] += 1

    def active(self) -> dict[str, int]:
        """Counts of the limits that were active at least once."""
        return {name: count for name, count in self.counts.items() if count}
