"""The one gate between a ``ValveCommand`` message and a valve current.

Every plant and every consumer of valve commands goes through :func:`sanitize_valve_command`:
wrong size, unknown unit or any non-finite entry rejects the whole message (a partly valid
command is not a command); finite entries are clamped to the rated current.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

__all__ = ['UNIT_AMPERE', 'UNIT_NORMALIZED', 'CommandRejected', 'sanitize_valve_command']

UNIT_AMPERE = 0      # mirrors hydraulic_interfaces/msg/ValveCommand.UNIT_AMPERE
UNIT_NORMALIZED = 1  # mirrors hydraulic_interfaces/msg/ValveCommand.UNIT_NORMALIZED


@dataclass(frozen=True)
class CommandRejected(Exception):
    """Why a valve command was not applied."""

    reason: str

    def __str__(self) -> str:
        return self.reason


def sanitize_valve_command(current: Sequence[float], unit: int, valve_count: int,
                           rated_current_a: float) -> tuple[list[float], bool]:
    """Validate one command; return (currents in A clamped to +-rated, whether any was clamped).

    Raises :class:`CommandRejected` naming the defect, and ``ValueError`` if the caller's
    ``rated_current_a`` is not a finite positive number (a NaN rating would disable clamping).
    """
    if not (math.isfinite(rated_current_a) and rated_current_a > 0.0):
        raise ValueError(f'rated_current_a must be finite and > 0, got {rated_current_a}')
    if len(current) != valve_count:
        raise CommandRejected(f'expected {valve_count} valve current(s), got {len(current)}')
    if unit == UNIT_AMPERE:
        scale = 1.0
    elif unit == UNIT_NORMALIZED:
        scale = rated_current_a
    else:
        raise CommandRejected(f'unknown unit {unit}')
    out = []
    clamped = False
    for index, value in enumerate(current):
        if not math.isfinite(value):
            raise CommandRejected(f'valve {index}: non-finite current {value}')
        amps = value * scale
        if amps > rated_current_a:
            amps, clamped = rated_current_a, True
        elif amps < -rated_current_a:
            amps, clamped = -rated_current_a, True
        out.append(amps)
    return out, clamped
