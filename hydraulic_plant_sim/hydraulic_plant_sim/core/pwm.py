"""Two-level pulse-width modulation of a servovalve coil current, with exact edge times.

The valve coil of the Yaman (2024) / Keles & Ercan (2002) rig does not see the commanded
current ``i`` itself but a pulse train of carrier period ``T = 1 / f``: in each period the coil
is at ``+H/2`` for ``T/2 + a`` and at ``-H/2`` for ``T/2 - a``, where the centre shift is

    a = T i / H                                    (Yaman eq. (11), Keles & Ercan)

so the mean over a period is ``(H/2)(T/2 + a - T/2 + a) / T = H a / T = i``. ``H`` is the
peak-to-peak pulse height; ``a`` spans ``[-T/2, T/2]`` for ``i`` in ``[-H/2, H/2]``, so the
natural ``H`` is twice the rated current (the coil switches between +-rated current, and the
full command range maps onto the full duty range). Our reading of "centre shift": the switch
from ``+H/2`` to ``-H/2`` sits at the centre of the period for ``i = 0`` and moves by ``a``.

Beyond the paper, ``mode = 'three_level'``: each period carries one pulse of ``sign(i) H/2``
and width ``T |i| / (H/2)`` from the period start, and 0 A for the rest (an H-bridge that can
also short the coil). Same mean, but no carrier ripple at zero command, where the two-level
drive has its largest.

Timing (what a hardware PWM timer does): the duty of a period is latched at the start of the
period from the commanded mean current at that instant ("regular sampling"); a new command
takes effect at the next carrier period. Pulse edges generally fall inside the simulator's
1 ms steps: :meth:`PwmModulator.pieces` splits an interval at every period start and every
switching instant so the plant can integrate each constant piece exactly.

Pure Python, no clock: the caller passes model time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ['PWM_MODES', 'PwmConfig', 'PwmModulator', 'pulse_train_level']

PWM_MODES = ('two_level', 'three_level')

#: Two instants closer than this are one instant [s] (far below any pulse, far above the
#: rounding of model time accumulated over hours of 1 ms steps).
EDGE_TOLERANCE_S = 1e-12


@dataclass(frozen=True)
class PwmConfig:
    """Carrier of the PWM drive.

    Attributes
    ----------
    enabled : bool
        False: the coil gets the commanded mean current directly (an analog amplifier).
    frequency_hz : float
        Carrier (pulse) frequency ``f = 1/T`` [Hz]; the paper's 10, 50, 100 and 200 Hz.
    amplitude_a : float
        Half the pulse height, ``H/2`` [A]: the coil switches between ``+amplitude_a`` and
        ``-amplitude_a``. Mean commands beyond it are clamped to it (100 % duty).
    mode : str
        ``'two_level'`` (the paper's, +-H/2) or ``'three_level'`` (pulse or 0, see above).
    """

    enabled: bool = True
    frequency_hz: float = 200.0
    amplitude_a: float = 13.25e-3
    mode: str = 'two_level'

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ValueError(f'enabled must be a bool, got {self.enabled!r}')
        if not (math.isfinite(self.frequency_hz) and self.frequency_hz > 0.0):
            raise ValueError(f'frequency_hz must be finite and > 0, got {self.frequency_hz!r}')
        if not (math.isfinite(self.amplitude_a) and self.amplitude_a > 0.0):
            raise ValueError(f'amplitude_a must be finite and > 0, got {self.amplitude_a!r}')
        if self.mode not in PWM_MODES:
            raise ValueError(f'mode must be one of {PWM_MODES}, got {self.mode!r}')

    @property
    def period_s(self) -> float:
        return 1.0 / self.frequency_hz

    def saturates(self, mean_current_a: float) -> bool:
        """Whether a mean current is at or beyond what the drive delivers (100 % duty)."""
        return abs(mean_current_a) >= self.amplitude_a

    def high_time_s(self, mean_current_a: float) -> float:
        """Time at ``+H/2`` in one period for a mean current: ``T/2 + a``, ``a = T i / H``."""
        ratio = max(-1.0, min(1.0, mean_current_a / self.amplitude_a))   # i / (H/2)
        period = self.period_s
        return 0.5 * period + 0.5 * period * ratio                        # T/2 + T i / H

    def pulse(self, mean_current_a: float) -> tuple[float, float, float]:
        """One period: ``(first level [A], its duration [s], level for the rest [A])``."""
        amplitude = self.amplitude_a
        if self.mode == 'two_level':
            return amplitude, self.high_time_s(mean_current_a), -amplitude
        ratio = max(-1.0, min(1.0, mean_current_a / amplitude))
        return math.copysign(amplitude, ratio), abs(ratio) * self.period_s, 0.0


def pulse_train_level(config: PwmConfig, mean_current_a: float, t_s: float,
                      origin_s: float = 0.0) -> float:
    """Analytic coil current at ``t_s`` for a constant mean current (reference for tests)."""
    phase = (t_s - origin_s) % config.period_s
    first, duration, rest = config.pulse(mean_current_a)
    return first if phase < duration else rest


class PwmModulator:
    """Turns a piecewise-constant mean current into the coil's pulse train, piece by piece.

    Parameters
    ----------
    config
        The carrier.
    origin_s
        Model time at which the first carrier period starts.
    """

    def __init__(self, config: PwmConfig, origin_s: float = 0.0) -> None:
        self._config = config
        self._period_start_s = origin_s      # start of the current carrier period
        self._first_end_s = origin_s         # end of its first part (latched duty)
        self._first_level_a = 0.0
        self._rest_level_a = 0.0
        self._latched = False                # duty of the current period latched yet?
        self.latched_mean_a = 0.0            # mean current of the current period [A]

    @property
    def config(self) -> PwmConfig:
        return self._config

    def reconfigure(self, config: PwmConfig, now_s: float) -> None:
        """Take a new carrier; if its frequency changed, a new period starts at ``now_s``."""
        if config.frequency_hz != self._config.frequency_hz or \
                config.amplitude_a != self._config.amplitude_a or \
                config.mode != self._config.mode:
            self._period_start_s = now_s
            self._latched = False
        self._config = config

    def level_at(self, t_s: float, mean_current_a: float) -> float:
        """Coil current from ``t_s`` on, without latching anything (for measurements)."""
        config = self._config
        if not config.enabled:
            return max(-config.amplitude_a, min(config.amplitude_a, mean_current_a))
        period = config.period_s
        start, latched = self._period_start_s, self._latched
        first_end, first, rest = self._first_end_s, self._first_level_a, self._rest_level_a
        if t_s >= start + period - EDGE_TOLERANCE_S:
            start += max(1, math.floor((t_s - start) / period + EDGE_TOLERANCE_S)) * period
            latched = False
        if not latched:
            first, duration, rest = config.pulse(mean_current_a)
            first_end = start + duration
        return first if t_s < first_end - EDGE_TOLERANCE_S else rest

    def pieces(self, start_s: float, end_s: float,
               mean_current_a: float) -> list[tuple[float, float]]:
        """Split ``[start_s, end_s)`` into ``(duration_s, coil_current_a)`` pieces.

        ``mean_current_a`` is the commanded mean over the whole interval (the caller splits at
        command changes). Without PWM it is one piece at the commanded (clamped) current.
        """
        config = self._config
        if end_s - start_s <= EDGE_TOLERANCE_S:
            return []
        if not config.enabled:
            amplitude = config.amplitude_a
            return [(end_s - start_s, max(-amplitude, min(amplitude, mean_current_a)))]
        period = config.period_s
        result: list[tuple[float, float]] = []
        t = start_s
        while end_s - t > EDGE_TOLERANCE_S:
            next_period_s = self._period_start_s + period
            if t >= next_period_s - EDGE_TOLERANCE_S:
                # A new carrier period starts: count whole periods from the latest start, so
                # a long interval (or a gap) never accumulates rounding in the phase.
                periods = math.floor((t - self._period_start_s) / period + EDGE_TOLERANCE_S)
                self._period_start_s += max(1, periods) * period
                self._latched = False
                continue
            if not self._latched:
                self.latched_mean_a = mean_current_a
                self._first_level_a, duration, self._rest_level_a = config.pulse(mean_current_a)
                self._first_end_s = self._period_start_s + duration
                self._latched = True
            if t < self._first_end_s - EDGE_TOLERANCE_S:
                boundary, level = self._first_end_s, self._first_level_a
            else:
                boundary, level = next_period_s, self._rest_level_a
            piece_end = min(boundary, end_s)
            if piece_end - t > EDGE_TOLERANCE_S:
                if result and result[-1][1] == level:
                    result[-1] = (result[-1][0] + piece_end - t, level)
                else:
                    result.append((piece_end - t, level))
            t = piece_end
            if abs(t - boundary) <= EDGE_TOLERANCE_S:
                t = boundary
        return result
