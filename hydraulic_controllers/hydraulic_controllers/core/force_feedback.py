"""Conventional force feedback: P or PI on the measured force (Conrad & Jensen strategy 1).

The paper's baseline, eq. (17): the servovalve current follows the force error. With the
paper's linear model the force loop's DC gain is Kp * a * kq / ct, so a proportional loop keeps
a static error of 1 / (1 + Kp a kq / ct); the integral term (optional) removes it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ['ForceFeedbackConfig', 'ForceFeedbackController',
           'PAPER_PROPORTIONAL_GAIN_V_PER_N', 'paper_gain_in_amperes']

# The seed reference's reading: a proportional gain of about 3.5e-4 V/N reproduces both of the
# paper's figures for strategies 1 and 2 (131 % and 5.7 %); the paper does not state its gain.
PAPER_PROPORTIONAL_GAIN_V_PER_N = 3.5e-4


def paper_gain_in_amperes(gain_v_per_n: float = PAPER_PROPORTIONAL_GAIN_V_PER_N,
                          coil_resistance_ohm: float = 470.0) -> float:
    """The paper's voltage gain as a current gain [A/N]: its valve current is i = u / R."""
    return gain_v_per_n / coil_resistance_ohm


@dataclass(frozen=True)
class ForceFeedbackConfig:
    proportional_gain_a_per_n: float      # Kp [A/N]
    integral_gain_a_per_n_s: float = 0.0  # Ki [A/(N s)]; 0 = the paper's P controller
    current_limit_a: float = 0.02         # |i| <= this [A]

    def __post_init__(self) -> None:
        for name in ('proportional_gain_a_per_n', 'integral_gain_a_per_n_s', 'current_limit_a'):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f'{name} must be finite and >= 0, got {value}')
        if self.current_limit_a == 0.0:
            raise ValueError('current_limit_a must be > 0')


class ForceFeedbackController:
    """i = Kp e + Ki integral(e), e = reference - measured, with clamping anti-windup."""

    def __init__(self, config: ForceFeedbackConfig) -> None:
        self.config = config
        self.integral_a = 0.0  # Ki * integral of the error [A]

    def reset(self) -> None:
        self.integral_a = 0.0

    def update(self, reference_n: float, measured_n: float, dt_s: float) -> float:
        """The valve current [A] for one sample; ``dt_s`` is the time since the last one."""
        config = self.config
        error = reference_n - measured_n
        proportional = config.proportional_gain_a_per_n * error
        limit = config.current_limit_a
        if config.integral_gain_a_per_n_s == 0.0:
            self.integral_a = 0.0
        elif dt_s > 0.0:
            # Anti-windup: take the new integral only if the output stays within the limit, or
            # if it shrinks the integral; one that would cross zero while saturated stops at 0.
            integral = self.integral_a
            candidate = integral + config.integral_gain_a_per_n_s * error * dt_s
            if abs(proportional + candidate) <= limit or abs(candidate) < abs(integral):
                self.integral_a = candidate
            elif candidate * integral < 0.0:
                self.integral_a = 0.0
        return min(limit, max(-limit, proportional + self.integral_a))
