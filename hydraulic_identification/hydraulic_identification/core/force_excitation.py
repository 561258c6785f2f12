"""Valve-current excitation of a force actuator about a working force (ROS-free).

``i = Kp (F0 - F) + Ki int (F0 - F) dt + e(t)``: a weak PI force loop holds the working force
``F0`` (the actuator's own working current is unknown before the identification; Kp is the
paper's force-feedback gain by default, Ki makes a slow 50 ms integral on the paper's plant so
the mean force is F0) and ``e(t)`` excites the valve over a band:

* ``multisine``: tones on a logarithmic grid of the record's frequency resolution between
  ``band_low_hz`` and ``band_high_hz``, Schroeder phases (low crest factor), scaled to the
  peak ``amplitude_a``; periodic in ``1 / resolution``;
* ``prbs``: a seeded random binary signal of +-``amplitude_a`` switching at most every
  ``1 / (2 band_high_hz)`` (its power is flat to about ``0.44 x`` the switching rate).

For ``settle_s`` only the hold loop acts (the force rises to ``F0``); then ``e(t)`` for
``duration_s``; then 0 A. The identification uses the commanded current, so the feedback
does not bias it (the force is measured without the excitation feeding back noise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ['SIGNALS', 'ForceExcitationConfig', 'ForceExcitationSignal']

SIGNALS = ('multisine', 'prbs')


@dataclass(frozen=True)
class ForceExcitationConfig:
    signal: str = 'multisine'
    working_force_n: float = 500.0
    hold_gain_a_per_n: float = 3.5e-4 / 470.0
    hold_integral_gain_a_per_n_s: float = 2e-5
    amplitude_a: float = 5e-5
    band_low_hz: float = 2.0
    band_high_hz: float = 150.0
    tones: int = 40
    settle_s: float = 0.3
    duration_s: float = 4.0
    seed: int = 1
    current_limit_a: float = 0.02

    def __post_init__(self) -> None:
        if self.signal not in SIGNALS:
            raise ValueError(f'signal must be one of {", ".join(SIGNALS)}, got {self.signal!r}')
        if not 0.0 < self.band_low_hz < self.band_high_hz:
            raise ValueError(f'need 0 < band_low_hz < band_high_hz, got {self.band_low_hz:g}, '
                             f'{self.band_high_hz:g}')
        if self.amplitude_a > self.current_limit_a:
            raise ValueError(f'amplitude_a {self.amplitude_a:g} A exceeds current_limit_a '
                             f'{self.current_limit_a:g} A')
        for name in ('working_force_n', 'hold_gain_a_per_n', 'hold_integral_gain_a_per_n_s',
                     'amplitude_a', 'settle_s',
                     'duration_s', 'current_limit_a'):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f'{name} must be finite and >= 0, got {value!r}')

    @property
    def end_s(self) -> float:
        return self.settle_s + self.duration_s


class ForceExcitationSignal:
    """``e(t)`` of a config: :meth:`at` for a time since the start of the excitation."""

    def __init__(self, config: ForceExcitationConfig) -> None:
        self.config = config
        self.integral_a = 0.0
        if config.signal == 'multisine':
            # Frequency resolution: the band's low end (at least one full period in the record).
            resolution = config.band_low_hz
            harmonics = np.unique(np.round(np.geomspace(
                1.0, config.band_high_hz / resolution, config.tones)).astype(int))
            self._frequencies = harmonics * resolution
            k = np.arange(1, len(harmonics) + 1)
            self._phases = -math.pi * k * (k - 1) / len(harmonics)      # Schroeder
            grid = np.arange(0.0, 1.0 / resolution, 1e-4)
            peak = float(np.max(np.abs(self._sum(grid))))
            self._scale = config.amplitude_a / peak
        else:
            hold_s = 0.5 / config.band_high_hz
            count = int(math.ceil(config.duration_s / hold_s)) + 1
            rng = np.random.default_rng(config.seed)
            self._hold_s = hold_s
            self._levels = config.amplitude_a * np.where(rng.random(count) < 0.5, -1.0, 1.0)

    def _sum(self, t: np.ndarray) -> np.ndarray:
        return np.cos(2 * math.pi * np.multiply.outer(t, self._frequencies)
                      + self._phases).sum(axis=-1)

    def at(self, t_s: float) -> float:
        """The excitation current [A] at ``t_s`` since its start (0 outside the duration)."""
        if not (math.isfinite(t_s) and 0.0 <= t_s < self.config.duration_s):
            return 0.0
        if self.config.signal == 'multisine':
            return float(self._scale * self._sum(np.array(t_s)))
        return float(self._levels[min(int(t_s / self._hold_s), len(self._levels) - 1)])

    def command(self, t_s: float, force_n: float, period_s: float) -> float:
        """The valve current [A] at ``t_s`` since the first sample, for a measured force.

        Hold loop plus excitation until the end, then 0; clamped to the current limit. Call
        once per sample (``period_s`` advances the hold loop's integral).
        """
        config = self.config
        if not math.isfinite(t_s) or t_s >= config.end_s or not math.isfinite(force_n):
            return 0.0
        error = config.working_force_n - force_n
        integral = self.integral_a + config.hold_integral_gain_a_per_n_s * error * period_s
        limit = config.current_limit_a
        self.integral_a = min(limit, max(-limit, integral))        # no wind-up beyond the limit
        current = config.hold_gain_a_per_n * error + self.integral_a
        if t_s >= config.settle_s:
            current += self.at(t_s - config.settle_s)
        return min(limit, max(-limit, current))
