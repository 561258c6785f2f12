"""Feed-forward + P stroke control with an inverse dead zone, tuned from the minimal model.

The loader-crane paper [1]_ (§V, Fig. 6) controls each joint by

    u* = F dx_ref/dt + P (x_ref - x),      u = sat(Psi(u*)),
    Psi(u*) = u* + 0.5 W (1 - exp(-alpha u*)) / (1 + exp(-alpha u*))          eq. (4)
            = u* + 0.5 W tanh(alpha u* / 2)   (the same function, overflow-free)

with ``sat`` the valve's range [-1, 1]. The tuning comes from the identified minimal model
``(K / s) exp(-Td s) Phi(u)``: with Psi cancelling Phi, the loop is ``P K / s exp(-Td s)``,
so the crossover is ``wc = P K`` and the phase margin ``pi - pi/2 - wc Td`` (eq. (3)).
The paper puts ``wc`` at the bandwidth (``P = 1/K = 30``, 84.5 deg), then uses ``P = 50``
(82.3 deg), and ``F = 1/K = 30`` (the feed-forward inverts the integrator's gain).

**Direction-dependent model** (``direction_dependent``; the identifier's extended model
``K+ / K-``, ``W+ / W-``): ``u*`` is a velocity demand in units of the nominal gain ``K``
(``K u*`` [m/s]), so each direction rescales it by ``K / K+`` (``u* >= 0``) or ``K / K-``
(``u* < 0``) - the feed-forward becomes ``F K / K+-`` and the loop gain stays ``P K`` both ways -
and the inverse dead zone uses that direction's width::

    u1 = u* K / K+-,      u = sat(u1 + 0.5 W+- tanh(alpha u1 / 2))

continuous at ``u* = 0``. Off (the default) the law is eq. (4) as above, operation for
operation, so results without it stay bit-identical.

References
----------
.. [1] "Minimal-model for robust control design of large-scale hydraulic machines" (HMF 2020-K4
   loader crane; authors and venue not given in our copy, see ``docs/references.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ['TUNINGS', 'CraneControllerConfig', 'CraneController', 'inverse_dead_zone',
           'asymmetric_inverse_dead_zone', 'SinusoidTrajectory', 'TRAJECTORIES', 'PAPER_TUNING']

TUNINGS = ('manual', 'crossover', 'phase_margin')

# Paper §V: K = 0.033 (Table I, 0.2 Hz), Td = 0.093 s, W = 0.52, P = 50, F = 30, alpha = 400.
PAPER_TUNING = {'gain': 0.033, 'dead_time_s': 0.093, 'dead_zone_width': 0.52,
                'proportional_gain': 50.0, 'feedforward_gain': 30.0, 'alpha': 400.0}


def inverse_dead_zone(u_star: float, width: float, alpha: float) -> float:
    """Sigmoid inverse dead zone, paper eq. (4)."""
    return u_star + 0.5 * width * math.tanh(0.5 * alpha * u_star)


def asymmetric_inverse_dead_zone(u_star: float, width_extending: float,
                                 width_retracting: float, alpha: float) -> float:
    """Eq. (4) with the width of the direction of ``u_star`` (``W+`` for ``u* >= 0``)."""
    width = width_extending if u_star >= 0.0 else width_retracting
    return u_star + 0.5 * width * math.tanh(0.5 * alpha * u_star)


@dataclass(frozen=True)
class SinusoidTrajectory:
    """``x_ref(t) = center + amplitude sin(2 pi f t)`` and its derivative."""

    amplitude_m: float
    frequency_hz: float

    def at(self, t_s: float, center_m: float) -> tuple[float, float]:
        omega = 2.0 * math.pi * self.frequency_hz
        return (center_m + self.amplitude_m * math.sin(omega * t_s),
                self.amplitude_m * omega * math.cos(omega * t_s))


# Paper §V: trajectory A 0.02 Hz, 0.12 m; trajectory B 0.04 Hz, 0.04 m.
TRAJECTORIES = {'A': SinusoidTrajectory(0.12, 0.02), 'B': SinusoidTrajectory(0.04, 0.04)}


def _positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f'{name} must be finite and > 0, got {value!r}')


@dataclass(frozen=True)
class CraneControllerConfig:
    """Model, tuning and structure of :class:`CraneController`.

    Attributes
    ----------
    gain : float
        Identified K [m/s per unit input].
    dead_time_s : float
        Identified Td [s] (used for the phase margin and ``phase_margin`` tuning).
    dead_zone_width : float
        Identified W [1], 0 <= W < 2 (the inverse dead zone's width).
    proportional_gain : float
        P [1/m] (``tuning='manual'``; otherwise derived).
    feedforward_gain : float
        F [s/m] (used unless ``feedforward_from_gain``).
    alpha : float
        Sharpness of the sigmoid in eq. (4) [1/unit input].
    feedforward_enabled : bool
        False: feedback only (with the inverse dead zone), the paper's comparison.
    feedforward_from_gain : bool
        True: ``F = 1/K`` from the current K.
    tuning : str
        ``manual`` (P as given), ``crossover`` (``P = 2 pi crossover_hz / K``) or
        ``phase_margin`` (``wc = (pi/2 - margin) / Td``, ``P = wc / K``).
    crossover_hz, phase_margin_deg : float
        Targets of the two derived tunings.
    direction_dependent : bool
        True: use ``gain_extending`` / ``gain_retracting`` and the two widths (module notes);
        False: ``gain`` and ``dead_zone_width`` both ways (paper eq. (4)).
    gain_extending, gain_retracting : float
        ``K+`` (``u > 0``) and ``K-`` (``u < 0``) [m/s per unit input].
    dead_zone_width_extending, dead_zone_width_retracting : float
        ``W+`` and ``W-`` [1], each in [0, 2).
    """

    gain: float = PAPER_TUNING['gain']
    dead_time_s: float = PAPER_TUNING['dead_time_s']
    dead_zone_width: float = PAPER_TUNING['dead_zone_width']
    proportional_gain: float = PAPER_TUNING['proportional_gain']
    feedforward_gain: float = PAPER_TUNING['feedforward_gain']
    alpha: float = PAPER_TUNING['alpha']
    feedforward_enabled: bool = True
    feedforward_from_gain: bool = False
    tuning: str = 'manual'
    crossover_hz: float = 0.2
    phase_margin_deg: float = 80.0
    direction_dependent: bool = False
    gain_extending: float = PAPER_TUNING['gain']
    gain_retracting: float = PAPER_TUNING['gain']
    dead_zone_width_extending: float = PAPER_TUNING['dead_zone_width']
    dead_zone_width_retracting: float = PAPER_TUNING['dead_zone_width']

    def __post_init__(self) -> None:
        _positive('gain', self.gain)
        _positive('gain_extending', self.gain_extending)
        _positive('gain_retracting', self.gain_retracting)
        for name in ('dead_zone_width_extending', 'dead_zone_width_retracting'):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value < 2.0):
                raise ValueError(f'{name} must be in [0, 2), got {value!r}')
        _positive('alpha', self.alpha)
        _positive('crossover_hz', self.crossover_hz)
        if not (math.isfinite(self.dead_time_s) and self.dead_time_s >= 0.0):
            raise ValueError(f'dead_time_s must be finite and >= 0, got {self.dead_time_s!r}')
        if not (math.isfinite(self.dead_zone_width) and 0.0 <= self.dead_zone_width < 2.0):
            raise ValueError(f'dead_zone_width must be in [0, 2), got {self.dead_zone_width!r}')
        for name in ('proportional_gain', 'feedforward_gain'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'{name} must be finite and >= 0, got {value!r}')
        if self.tuning not in TUNINGS:
            raise ValueError(f'tuning must be one of {", ".join(TUNINGS)}, got {self.tuning!r}')
        if not (math.isfinite(self.phase_margin_deg) and 0.0 < self.phase_margin_deg < 90.0):
            raise ValueError(f'phase_margin_deg must be in (0, 90), got {self.phase_margin_deg!r}')
        if self.tuning == 'phase_margin' and self.dead_time_s <= 0.0:
            raise ValueError('tuning phase_margin needs dead_time_s > 0 (with no dead time '
                             'every P has a 90 deg margin)')

    @property
    def effective_proportional_gain(self) -> float:
        """P in use [1/m]."""
        if self.tuning == 'crossover':
            return 2.0 * math.pi * self.crossover_hz / self.gain
        if self.tuning == 'phase_margin':
            return (0.5 * math.pi - math.radians(self.phase_margin_deg)) \
                / self.dead_time_s / self.gain
        return self.proportional_gain

    @property
    def effective_feedforward_gain(self) -> float:
        """F in use [s/m] (0 with the feed-forward disabled)."""
        if not self.feedforward_enabled:
            return 0.0
        return 1.0 / self.gain if self.feedforward_from_gain else self.feedforward_gain

    @property
    def crossover_rad_s(self) -> float:
        """``wc = P K`` of the loop with the minimal model [rad/s]."""
        return self.effective_proportional_gain * self.gain

    @property
    def phase_margin_rad(self) -> float:
        """``pi - pi/2 - wc Td`` (eq. (3)) [rad]; negative: the model loop is unstable."""
        return 0.5 * math.pi - self.crossover_rad_s * self.dead_time_s


class CraneController:
    """One control cycle: ``u = sat(Psi(F v_ref + P (x_ref - x)))``; stateless apart from config."""

    def __init__(self, config: CraneControllerConfig) -> None:
        self.config = config

    def update(self, reference_m: float, reference_velocity_m_s: float,
               measured_m: float) -> tuple[float, float]:
        """Return ``(u, u_star)``: the saturated valve input and the pre-compensation signal.

        A non-finite argument gives ``u = 0`` (valve closed: the joint holds), never a NaN that
        a clamp would turn into full opening.
        """
        if not (math.isfinite(reference_m) and math.isfinite(reference_velocity_m_s)
                and math.isfinite(measured_m)):
            return 0.0, 0.0
        config = self.config
        u_star = (config.effective_feedforward_gain * reference_velocity_m_s
                  + config.effective_proportional_gain * (reference_m - measured_m))
        if config.direction_dependent:
            scaled = u_star * (config.gain / (config.gain_extending if u_star >= 0.0
                                              else config.gain_retracting))
            u = asymmetric_inverse_dead_zone(scaled, config.dead_zone_width_extending,
                                             config.dead_zone_width_retracting, config.alpha)
        else:
            u = inverse_dead_zone(u_star, config.dead_zone_width, config.alpha)
        if math.isnan(u):
            # Finite but absurd inputs can overflow to inf - inf; max(-1, nan) would be -1.
            return 0.0, 0.0
        return min(1.0, max(-1.0, u)), u_star
