"""The one gate between a ``ValveCommand`` message and a valve current: the receiving side's
rule, ROS-free (plain numbers in, no message types). The sending side, the controllers' ROS
publisher, is :mod:`hydraulic_common.valve_output`.

Every plant and every consumer of valve commands goes through :func:`sanitize_valve_command`:
wrong size, unknown unit or any non-finite entry rejects the whole message (a partly valid
command is not a command); finite entries are clamped to the rated current.

:class:`CommandGate` is the plant's whole decision on one message (ROS-free, so it is tested
directly and at volume): the sanitiser, then its place in time -

* ``sensor_sequence`` older than the latest accepted command's (``stale``) or naming a sample
  not published yet (``future``) is rejected;
* the stamp must lie in [now - max_age_s, now + tolerance_s] on the plant's clock: simulated
  time in lockstep (a controller answers with the sample's stamp), the ROS clock in realtime;
  older is ``stale``, later is ``future``. ``max_age_s`` is the watchdog timeout: a command
  older than that would have timed out already. A command of all zeros - the fail-safe, e.g.
  a stopping controller's last command stamped with its own clock - is exempt from the stamp
  window (not from the sequence order).

Rejections are counted per kind (``malformed``, ``stale``, ``future``), clamps separately.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

__all__ = ['UNIT_AMPERE', 'UNIT_NORMALIZED', 'CommandGate', 'CommandRejected',
           'sanitize_valve_command']

UNIT_AMPERE = 0      # mirrors hydraulic_interfaces/msg/ValveCommand.UNIT_AMPERE
UNIT_NORMALIZED = 1  # mirrors hydraulic_interfaces/msg/ValveCommand.UNIT_NORMALIZED


@dataclass(frozen=True)
class CommandRejected(Exception):
    """Why a valve command was not applied; ``kind``: malformed, stale or future."""

    reason: str
    kind: str = 'malformed'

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


class CommandGate:
    """Admission of valve commands into one plant (see the module docstring).

    Not thread-safe: the caller serialises :meth:`admit` with whatever reads the counters.
    """

    KINDS = ('malformed', 'stale', 'future')

    def __init__(self, valve_count: int, rated_current_a: float) -> None:
        if valve_count < 1:
            raise ValueError(f'valve_count must be >= 1, got {valve_count}')
        self.valve_count = valve_count
        self.rated_current_a = rated_current_a
        self.last_sequence = -1          # sensor_sequence of the latest accepted command
        self.accepted = 0
        self.clamped = 0
        self.rejected = {kind: 0 for kind in self.KINDS}

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    def admit(self, current: Sequence[float], unit: int, sequence: int, stamp_s: float,
              now_s: float, latest_sample: int, max_age_s: float,
              tolerance_s: float) -> tuple[list[float], bool]:
        """Currents [A] to apply and whether any was clamped; raises :class:`CommandRejected`
        (counted) if the command must not be applied."""
        try:
            currents, clamped = sanitize_valve_command(current, unit, self.valve_count,
                                                       self.rated_current_a)
            if sequence < self.last_sequence:
                raise CommandRejected(
                    f'answers sample {sequence}, older than {self.last_sequence}', 'stale')
            if sequence > latest_sample:
                raise CommandRejected(
                    f'answers sample {sequence}, which is not published yet ({latest_sample})',
                    'future')
            if any(currents):
                if not math.isfinite(stamp_s):
                    raise CommandRejected(f'non-finite stamp {stamp_s}')
                if stamp_s > now_s + tolerance_s:
                    raise CommandRejected(
                        f'stamped {stamp_s - now_s:.6f} s after the plant time {now_s:.6f} s '
                        f'(tolerance {tolerance_s:g} s)', 'future')
                if stamp_s < now_s - max_age_s:
                    raise CommandRejected(
                        f'stamped {now_s - stamp_s:.6f} s before the plant time {now_s:.6f} s '
                        f'(older than the {max_age_s:g} s watchdog timeout)', 'stale')
        except CommandRejected as error:
            self.rejected[error.kind] += 1
            raise
        self.last_sequence = sequence
        self.accepted += 1
        self.clamped += clamped
        return currents, clamped
