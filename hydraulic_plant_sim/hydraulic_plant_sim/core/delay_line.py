"""Transport delay of a piecewise-constant input: :class:`DelayLine` (ROS-free).

A plant's input (valve current, normalised valve command) is held constant over each step,
so its delayed copy is piecewise constant too: the line keeps only the changes still in
flight, as (arrival time, value) pairs in time order, and the value now at its outlet.
The model splits its integration at :meth:`DelayLine.arrivals_before` and moves the outlet
on with :meth:`DelayLine.advance` at each split, so a change takes effect exactly
``delay_s`` after the step that commanded it. Used by the force actuator and the crane joint.
"""

from __future__ import annotations

import bisect

__all__ = ['DelayLine']


class DelayLine:
    """A pure delay ``y(t) = u(t - delay_s)`` of a piecewise-constant input.

    Parameters
    ----------
    delay_s : float
        The delay [s], ``>= 0``; 0 passes every input straight to the outlet.
    output : float
        The value at the outlet at the start (the input held since before time 0).
    tolerance_s : float
        Two instants closer than this are the same instant [s].

    Attributes
    ----------
    delay_s : float
        May change between steps (a reconfiguration); changes in flight keep their
        arrival times.
    output : float
        The value now at the outlet.
    """

    def __init__(self, delay_s: float, output: float = 0.0, tolerance_s: float = 1e-9) -> None:
        self.delay_s = delay_s
        self.tolerance_s = tolerance_s
        self.reset(output)

    def reset(self, output: float = 0.0) -> None:
        """Empty the line; ``output`` is at the outlet (held since before now)."""
        self.output = output
        self._times_s: list[float] = []     # arrival times, ascending
        self._values: list[float] = []

    def push(self, time_s: float, value: float) -> None:
        """The input is ``value`` from ``time_s`` on (calls in time order).

        With a delay it arrives at ``time_s + delay_s``; a value equal to the last one in
        flight (or, with none in flight, to the outlet) is no change and is not queued.
        Without a delay it is at the outlet at once.
        """
        if self.delay_s > 0.0:
            last = self._values[-1] if self._values else self.output
            if value != last:
                self._times_s.append(time_s + self.delay_s)
                self._values.append(value)
        else:
            self.output = value

    def arrivals_before(self, end_s: float) -> list[float]:
        """Arrival times in flight before ``end_s`` (less the tolerance), ascending [s]."""
        times_s = self._times_s
        return times_s[:bisect.bisect_left(times_s, end_s - self.tolerance_s)]

    def advance(self, time_s: float) -> None:
        """Move every change that has arrived by ``time_s`` (within the tolerance) to the
        outlet."""
        times_s = self._times_s
        arrived = bisect.bisect_right(times_s, time_s + self.tolerance_s)
        if arrived:
            self.output = self._values[arrived - 1]
            del times_s[:arrived]
            del self._values[:arrived]
