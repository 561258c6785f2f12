"""When which valve current acts on the plant: command delay, zero-order hold and watchdog.

The simulator integrates one sample interval [t0, t1) at a time. Over that interval the valve
current is piecewise constant: the latest valid command holds (zero-order hold) until the next
one takes effect, and if no valid command has been *received* for ``timeout_s`` the watchdog
forces every valve to 0 A until one arrives. :meth:`CommandSchedule.segments` returns those
pieces, so a model can integrate across a switch exactly instead of rounding it to a step.

How a command's time of effect is chosen is the caller's business:

* lockstep: the command answering the sample taken at t_k takes effect at t_k + delay, the
  configurable stand-in for the controller's computation and transport time;
* realtime: it takes effect at the simulated time it actually arrived.

Everything here is in simulated seconds; no clock is read.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

__all__ = ['CommandSchedule', 'Segment']


@dataclass(frozen=True)
class Segment:
    """Valve currents ``current_a`` held over [start_s, end_s); ``watchdog`` if forced to 0."""

    start_s: float
    end_s: float
    current_a: tuple[float, ...]
    watchdog: bool

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


class CommandSchedule:
    """Pending and active valve commands of one plant.

    Parameters
    ----------
    valve_count
        Number of valves (length of every current tuple).
    timeout_s
        Watchdog: with no command received for this long, the valves get 0 A. Must be > 0.
    """

    def __init__(self, valve_count: int, timeout_s: float) -> None:
        if valve_count < 1:
            raise ValueError(f'valve_count must be >= 1, got {valve_count}')
        self.valve_count = valve_count
        self.timeout_s = timeout_s
        self._zero = (0.0,) * valve_count
        self._active = self._zero
        self._pending_times: list[float] = []  # effect times, sorted
        self._pending: list[tuple[float, ...]] = []
        self._last_received_s: float | None = None  # None: nothing received yet
        self.watchdog_trips = 0
        self._watchdog_active = True  # no command yet: the valves are at 0 by the same rule

    @property
    def timeout_s(self) -> float:
        return self._timeout_s

    @timeout_s.setter
    def timeout_s(self, value: float) -> None:
        if not value > 0.0:
            raise ValueError(f'timeout_s must be > 0, got {value}')
        self._timeout_s = value

    @property
    def watchdog_active(self) -> bool:
        return self._watchdog_active

    def submit(self, current_a: tuple[float, ...], received_s: float, effect_s: float) -> None:
        """Queue a validated command received at ``received_s``, acting from ``effect_s``."""
        if len(current_a) != self.valve_count:
            raise ValueError(f'expected {self.valve_count} currents, got {len(current_a)}')
        index = bisect.bisect_right(self._pending_times, effect_s)
        self._pending_times.insert(index, effect_s)
        self._pending.insert(index, tuple(current_a))
        if self._last_received_s is None or received_s > self._last_received_s:
            self._last_received_s = received_s

    def segments(self, start_s: float, end_s: float) -> list[Segment]:
        """Split [start_s, end_s) into pieces of constant current, consuming due commands."""
        pieces: list[Segment] = []
        t = start_s
        while t < end_s:
            # Next event: a pending command taking effect, or the watchdog deadline.
            next_command = self._pending_times[0] if self._pending_times else float('inf')
            if self._last_received_s is None:
                deadline = float('inf')
            else:
                deadline = self._last_received_s + self._timeout_s
            if next_command <= t:
                self._active = self._pending.pop(0)
                self._pending_times.pop(0)
                continue
            tripped = self._last_received_s is None or deadline <= t
            if tripped and not self._watchdog_active:
                self.watchdog_trips += 1
            if tripped:
                # A trip forgets the held command: until a new one takes effect the valves stay
                # at 0, never back at the stale current from before the trip.
                self._active = self._zero
            self._watchdog_active = tripped
            # A command received after `t` can still take effect before it was received only
            # in lockstep with a zero delay; the watchdog judges by reception, so it re-arms
            # as soon as a reception is recorded.
            stop = min(end_s, next_command, deadline if not tripped else float('inf'))
            current = self._zero if tripped else self._active
            if pieces and pieces[-1].current_a == current and pieces[-1].watchdog == tripped:
                last = pieces.pop()
                pieces.append(Segment(last.start_s, stop, current, tripped))
            else:
                pieces.append(Segment(t, stop, current, tripped))
            t = stop
        return pieces
