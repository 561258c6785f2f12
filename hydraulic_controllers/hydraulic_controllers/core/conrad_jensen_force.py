"""Conrad & Jensen (1987) force control: the five strategies, designed from the linear model.

Strategies (the paper's numbering):

1. ``force_feedback``: i = Kp (r - F) (+ Ki integral, 0 by default), eq. (17);
2. ``force_feedback_velocity_ff``: 1 plus velocity feed-forward i_ff = (a / kq) dv/dt, eq. (18)
   (the paper's gain R a / kq in V per m/s, divided by R because our input is the current);
3. ``state_feedback``: full-order Luenberger observer and i = -L x_hat + H r, eqs. (19)-(20);
4. ``state_feedback_integral``: 3 plus the co-state z, dz/dt = r - F, i = -L x_hat + L4 z,
   eqs. (26)-(27), the fourth-order augmented design;
5. ``state_feedback_integral_velocity_ff``: 4 plus the feed-forward of 2.

**Discrete-time design.** The loop runs at the sample period T (1 kHz) and a command acts a
delay d after the sample it answers (``command_delay_s``; one sample in the lockstep default).
The model is sampled exactly (zero-order hold with the delay, :func:`zoh_with_input_delay`):
x[k+1] = Ad x[k] + B0 u[k] + B1 u[k-1]. The previous command u[k-1] is a known state of the
controller, so the design is done on the augmented state [x; u[k-1]] (and the co-state), with
the paper's continuous poles mapped by z = exp(s T); the extra pole of the delay state is put at
z = 0 (its effect is compensated within one sample). ``delay_compensation=False`` designs as if
there were no delay (the paper's continuous design, sampled) - the resulting loop is checked
with the delay and refused if unstable. The observer is the *current* estimator
x_hat[k] = x_bar[k] + M (y[k] - C x_bar[k]) with eig((I - M C) Ad) at the mapped observer poles.

**Scaling.** Flows are designed in l/min, the pressure in bar and the current in mA: in SI the
model's entries span twenty orders of magnitude and Ackermann's formula is numerically
rank-deficient. Gains are converted back to SI for the caller.

**What the observer sees.** As in the paper's Fig. 4, the feed-forward is added after the
state-feedback law: the observer is driven by the command *minus* the feed-forward part, so it
does not attribute the feed-forward flow to the states. (Driving it with the whole command
gives 2.2 % instead of the 0.1 % of the continuous theory for strategy 5.)

**Bumpless switching.** The observer runs in every strategy. Switching to a co-state strategy
initialises z so the command does not jump; switching to a PI force loop initialises its
integral likewise. Strategies without such a state (P force feedback, plain state feedback)
start from their own law's value: the command can jump there, by the difference of the laws.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from hydraulic_common.core.sampled import zoh_with_input_delay
from hydraulic_models.conrad_jensen import ConradJensenParameters, linear_state_space

from hydraulic_controllers.core.force_feedback import (ForceFeedbackConfig,
                                                       ForceFeedbackController)
from hydraulic_controllers.core.pole_placement import (Scaling, ackermann, is_stable_discrete,
                                                       observer_gain)

__all__ = ['STRATEGIES', 'FEEDFORWARD_MODELS', 'ForceControlSpec', 'ForceControlDesign',
           'DesignError', 'design_force_control', 'ConradJensenForceController',
           'continuous_disturbance_amplitude_pct']

STRATEGIES = ('force_feedback', 'force_feedback_velocity_ff', 'state_feedback',
              'state_feedback_integral', 'state_feedback_integral_velocity_ff')
_USES_STATE_FEEDBACK = {'state_feedback', 'state_feedback_integral',
                        'state_feedback_integral_velocity_ff'}
_USES_COSTATE = {'state_feedback_integral', 'state_feedback_integral_velocity_ff'}
_USES_FEEDFORWARD = {'force_feedback_velocity_ff', 'state_feedback_integral_velocity_ff'}

# Design units: l/min for the two flow states, bar for the pressure, mA for the current.
_SCALING = Scaling(state=np.array([6e4, 6e4, 1e-5]), input_unit=1e-3)

#: The paper: the experiment could not go beyond -800 rad/s ("time constants at least 3-4
#: times the delay"). Controller poles faster than this are refused.
CONTROLLER_POLE_LIMIT_RAD_S = 800.0
#: Observer poles faster than this would put z = exp(s T) below 0.05 at 1 kHz: refused.
OBSERVER_POLE_LIMIT_RAD_S = 3000.0


class DesignError(ValueError):
    """A requested design is invalid or gives an unstable loop; the message says which."""


@dataclass(frozen=True)
class ForceControlSpec:
    """What to design: poles [rad/s], sampling and delay [s], the model's working point."""

    controller_poles_rad_s: tuple[float, float, float] = (-500.0, -500.0, -500.0)
    costate_pole_rad_s: float = -500.0
    observer_poles_rad_s: tuple[float, float, float] = (-1000.0, -1000.0, -1000.0)
    sample_period_s: float = 1e-3
    command_delay_s: float = 1e-3
    delay_compensation: bool = True
    working_force_n: float = 500.0
    params: ConradJensenParameters = field(default_factory=ConradJensenParameters)
    delay_pole_rad_s: float | None = None  # pole of the delay state; None: z = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, 'controller_poles_rad_s',
                           tuple(float(p) for p in self.controller_poles_rad_s))
        object.__setattr__(self, 'observer_poles_rad_s',
                           tuple(float(p) for p in self.observer_poles_rad_s))
        for name, poles, limit in (
                ('controller_poles', self.controller_poles_rad_s, CONTROLLER_POLE_LIMIT_RAD_S),
                ('costate_pole', (self.costate_pole_rad_s,), CONTROLLER_POLE_LIMIT_RAD_S),
                ('observer_poles', self.observer_poles_rad_s, OBSERVER_POLE_LIMIT_RAD_S)):
            if len(poles) != (1 if name == 'costate_pole' else 3):
                raise DesignError(f'{name}: need {1 if name == "costate_pole" else 3} real '
                                  f'poles [rad/s], got {len(poles)}')
            for pole in poles:
                if not math.isfinite(pole) or pole >= 0.0:
                    raise DesignError(f'{name}: {pole} rad/s is not a stable real pole (< 0)')
                if -pole > limit:
                    raise DesignError(f'{name}: {pole} rad/s is faster than the limit '
                                      f'-{limit:g} rad/s')
        if not self.sample_period_s > 0.0:
            raise DesignError(f'sample_period_s must be > 0, got {self.sample_period_s}')
        if not 0.0 <= self.command_delay_s <= self.sample_period_s:
            raise DesignError(f'command_delay_s must be within [0, {self.sample_period_s}] s, '
                              f'got {self.command_delay_s}')


class _StateColumn:
    """A (3, 1) column in design units (a copy) of three floats kept in attribute ``slot``."""

    def __init__(self, slot: str, what: str) -> None:
        self.slot = slot
        self.__doc__ = f'{what.capitalize()}, a (3, 1) column in design units (a copy).'

    def __get__(self, instance, owner=None):
        if instance is None:
            return self
        return np.array(getattr(instance, self.slot)).reshape(3, 1)

    def __set__(self, instance, value) -> None:
        setattr(instance, self.slot, [float(v) for v in np.asarray(value, dtype=float).ravel()])


@dataclass(frozen=True)
class ForceControlDesign:
    """Gains in SI (current in A), and the closed-loop eigenvalues they achieve."""

    spec: ForceControlSpec
    state_gain: np.ndarray            # L (3,): i = -L x_hat ... [A per state unit, SI]
    delay_gain: float                 # gain on the previous command u[k-1] [A/A]
    reference_gain: float             # H of strategy 3 [A/N]
    costate_state_gain: np.ndarray    # L of the co-state design (3,) [SI]
    costate_delay_gain: float         # its gain on u[k-1] [A/A]
    costate_gain: float               # L4 [A per (N s)]
    observer_gain: np.ndarray         # M (3,) of the current estimator [SI state per N]
    feedforward_gain: float           # a / kq [A per m/s]
    state_feedback_eigenvalues: np.ndarray  # discrete closed loop incl. delay and observer
    costate_eigenvalues: np.ndarray         # the same for the co-state design
    # The sampled model in design units (kept for the observer):
    Ad: np.ndarray
    B0: np.ndarray
    B1: np.ndarray
    C: np.ndarray

    def spectral_radius(self, strategy: str) -> float:
        values = self.costate_eigenvalues if strategy in _USES_COSTATE \
            else self.state_feedback_eigenvalues
        return float(np.max(np.abs(values)))


def _sampled_model(spec: ForceControlSpec):
    model = linear_state_space(spec.params, spec.working_force_n)
    A, B, C = _SCALING.system(np.asarray(model.A), np.asarray(model.B), np.asarray(model.C))
    delay = spec.command_delay_s if spec.delay_compensation else 0.0
    Ad, B0, B1 = zoh_with_input_delay(A, B, spec.sample_period_s, delay)
    return model, A, B, C, Ad, B0, B1


def _closed_loop(Ad, B0, B1, C, K, k_delay, M, costate: tuple[np.ndarray, float] | None,
                 period_s: float, true_B: tuple[np.ndarray, np.ndarray]):
    """Eigenvalues of plant (true B0, B1) + delay state + current observer (+ co-state)."""
    TB0, TB1 = true_B
    n = Ad.shape[0]
    identity = np.eye(n)
    # Controller state: x_bar (prediction), u_prev, (z). Plant: x. Command:
    # u = -K x_hat - k_delay u_prev (+ L4 z), x_hat = x_bar + M (C x - C x_bar).
    size = 2 * n + 1 + (1 if costate else 0)
    F = np.zeros((size, size))
    ix, ib, iu = slice(0, n), slice(n, 2 * n), 2 * n
    # u as a row over the full state
    u_row = np.zeros(size)
    u_row[ix] = (-K @ (M @ C)).ravel()
    u_row[ib] = (-K @ (identity - M @ C)).ravel()
    u_row[iu] = -k_delay
    if costate:
        _, L4 = costate
        u_row[2 * n + 1] = L4
    xhat_x = M @ C
    xhat_b = identity - M @ C
    # plant
    F[ix, ix] += Ad
    F[ix, :] += TB0 @ u_row[None, :]
    F[ix, iu] += TB1.ravel()
    # observer prediction x_bar+ = Ad x_hat + B0 u + B1 u_prev
    F[ib, ix] += Ad @ xhat_x
    F[ib, ib] += Ad @ xhat_b
    F[ib, :] += B0 @ u_row[None, :]
    F[ib, iu] += B1.ravel()
    # delay state
    F[iu, :] = u_row
    if costate:
        iz = 2 * n + 1
        F[iz, iz] = 1.0
        F[iz, ix] = (-period_s * C).ravel()
    return np.linalg.eigvals(F)


def design_force_control(spec: ForceControlSpec) -> ForceControlDesign:
    """All gains of the five strategies from the linear model; raises :class:`DesignError`."""
    model, A, B, C, Ad, B0, B1 = _sampled_model(spec)
    T = spec.sample_period_s
    mapped = np.exp(np.array(spec.controller_poles_rad_s) * T)
    z_costate = math.exp(spec.costate_pole_rad_s * T)
    z_observer = np.exp(np.array(spec.observer_poles_rad_s) * T)
    z_delay = 0.0 if spec.delay_pole_rad_s is None else math.exp(spec.delay_pole_rad_s * T)
    n = 3
    # State feedback on [x; u_prev]: x+ = Ad x + B0 u + B1 u_prev, u_prev+ = u.
    Aa = np.block([[Ad, B1], [np.zeros((1, n)), np.zeros((1, 1))]])
    Ba = np.vstack([B0, [[1.0]]])
    if spec.delay_compensation:
        Ka = ackermann(Aa, Ba, [*mapped, z_delay])
        K, k_delay = Ka[:, :n], float(Ka[0, n])
    else:
        K, k_delay = ackermann(Ad, B0 + B1, mapped), 0.0
    # Reference gain: unit DC gain r -> y of the state-feedback loop.
    if spec.delay_compensation:
        Acl = Aa - Ba @ np.hstack([K, [[k_delay]]])
        dc = (np.hstack([C, [[0.0]]]) @ np.linalg.solve(np.eye(n + 1) - Acl, Ba))[0, 0]
    else:
        Acl = Ad - (B0 + B1) @ K
        dc = (C @ np.linalg.solve(np.eye(n) - Acl, B0 + B1))[0, 0]
    H = 1.0 / dc
    # Co-state design on [x; u_prev; z], z+ = z + T (r - C x).
    Az = np.block([[Aa, np.zeros((n + 1, 1))],
                   [-T * np.hstack([C, [[0.0]]]), np.ones((1, 1))]])
    Bz = np.vstack([Ba, [[0.0]]])
    if spec.delay_compensation:
        Kz = ackermann(Az, Bz, [*mapped, z_costate, z_delay])
        Kc, kc_delay, L4 = Kz[:, :n], float(Kz[0, n]), -float(Kz[0, n + 1])
    else:
        Az0 = np.block([[Ad, np.zeros((n, 1))], [-T * C, np.ones((1, 1))]])
        Kz = ackermann(Az0, np.vstack([B0 + B1, [[0.0]]]), [*mapped, z_costate])
        Kc, kc_delay, L4 = Kz[:, :n], 0.0, -float(Kz[0, n])
    # Current estimator: eig((I - M C) Ad) = z_observer  <=>  dual pair (Ad^T, (C Ad)^T).
    M = observer_gain(Ad, C @ Ad, z_observer)
    # Check the real loop (delay always present with the spec's delay) for both designs.
    _, _, _, _, _, TB0, TB1 = _sampled_model(ForceControlSpec(
        spec.controller_poles_rad_s, spec.costate_pole_rad_s, spec.observer_poles_rad_s,
        spec.sample_period_s, spec.command_delay_s, True, spec.working_force_n, spec.params))
    eig_sf = _closed_loop(Ad, B0, B1, C, K, k_delay, M, None, T, (TB0, TB1))
    eig_cs = _closed_loop(Ad, B0, B1, C, Kc, kc_delay, M, (Kc, L4), T, (TB0, TB1))
    for label, values in (('state feedback', eig_sf), ('co-state', eig_cs)):
        if not is_stable_discrete(values):
            raise DesignError(
                f'the {label} loop with a {spec.command_delay_s * 1e3:g} ms command delay '
                f'would be unstable (largest |z| = {np.max(np.abs(values)):.3f})')
    # Back to SI: x_scaled = S x, u_scaled = u / unit  =>  u = -(unit K S) x.
    S = _SCALING.state
    unit = _SCALING.input_unit
    kq = spec.params.flow_gain_at(model.pressure_difference_pa)
    return ForceControlDesign(
        spec=spec,
        state_gain=(unit * K.ravel() * S),
        delay_gain=k_delay,
        reference_gain=unit * H,
        costate_state_gain=(unit * Kc.ravel() * S),
        costate_delay_gain=kc_delay,
        costate_gain=unit * L4,
        observer_gain=(M.ravel() / S),
        feedforward_gain=spec.params.piston_area_m2 / kq,
        state_feedback_eigenvalues=eig_sf,
        costate_eigenvalues=eig_cs,
        Ad=Ad, B0=B0, B1=B1, C=C)


FEEDFORWARD_MODELS = ('linear', 'linear_no_load', 'orifice')


class ConradJensenForceController:
    """One sample in, one valve current out, for any of the five strategies.

    Call :meth:`update` once per sample period; the design's sample period and delay must be
    the loop's. Strategies 1-2 use :class:`ForceFeedbackController` (P or PI).

    ``feedforward_model``: ``linear`` is the paper's constant gain a / kq (kq at the working
    point); ``linear_no_load`` the same constant gain with kq at pm = 0, the valve's no-load
    flow gain coeff sqrt(ps - pr) (a reading of the paper's "Ra/Kq"); ``orifice`` inverts the
    valve's orifice equation with the measured load pressure, kq = c sqrt(ps - sign(dv/dt) pm)
    - the flow gain of a four-way valve differs by direction under load, which the constant
    gain cannot follow (our extension, not the paper's).
    """

    def __init__(self, design: ForceControlDesign, strategy: str,
                 feedback: ForceFeedbackConfig, feedforward_model: str = 'linear') -> None:
        self._unit = _SCALING.input_unit
        self.design = design
        self.strategy = 'force_feedback'
        self.force_feedback = ForceFeedbackController(feedback)
        self.feedforward_model = feedforward_model
        self.reset()
        self.set_strategy(strategy)

    @property
    def current_limit_a(self) -> float:
        return self.force_feedback.config.current_limit_a

    # The observer's state is three Python floats, and :meth:`update` works on the design's
    # gains as floats (:class:`_StepGains`): with numpy arrays of three the step cost 56 us on
    # this machine, most of it in numpy's per-call overhead, against 12 us (docs/performance.md).
    x_bar = _StateColumn('_x_bar', "the observer's prediction")
    x_hat = _StateColumn('_x_hat', 'the current estimate')

    def reset(self) -> None:
        self._x_bar = [0.0, 0.0, 0.0]         # observer prediction (design units)
        self._x_hat = [0.0, 0.0, 0.0]         # current estimate (design units)
        self.previous_feedback = 0.0          # u[k-1] without feed-forward [mA]
        self.costate = 0.0                    # z [N s]
        self._gains: _StepGains | None = None  # of self.design, built at the first step
        self.force_feedback.reset()
        self.last_current_a = 0.0
        self.last_feedforward_a = 0.0
        self._last_error_n = 0.0

    def resume_from_zero(self, force_n: float) -> None:
        """The valve was held at 0 A while the sensor was stale: continue bumpless from 0 A.

        After an outage at 0 A the plant is at rest - valve flow q = 0 and dq/dt = 0, so
        x1 = q + T2 dq/dt = 0 and x2 = q = 0 - with the load pressure x3 that the measured
        force ``force_n`` [N] gives: the observer restarts from that state, not from its
        pre-outage prediction. The law's memory of its own output (u[k-1], the co-state or
        integral that reproduces the last command) is set to what was really applied, 0 A.
        """
        rest = [0.0, 0.0, 0.0]
        gain = float(self.design.C[0, 2])
        if math.isfinite(force_n) and gain != 0.0:
            rest[2] = force_n / gain
        self._x_bar = rest
        self._x_hat = list(rest)
        self.previous_feedback = 0.0
        self.last_current_a = 0.0
        self.last_feedforward_a = 0.0
        self._last_error_n = 0.0
        self.force_feedback.reset()
        self._initialise_for(self.strategy)

    def set_design(self, design: ForceControlDesign) -> None:
        """New gains; the observer state carries over, the co-state is re-initialised."""
        self.design = design
        self._initialise_for(self.strategy)

    def set_feedback(self, feedback: ForceFeedbackConfig) -> None:
        self.force_feedback.config = feedback
        self._initialise_for(self.strategy)

    def set_strategy(self, strategy: str) -> None:
        if strategy not in STRATEGIES:
            raise ValueError(f'unknown strategy {strategy!r}; valid: {", ".join(STRATEGIES)}')
        self.strategy = strategy
        self._initialise_for(strategy)

    def set_feedforward_model(self, model: str) -> None:
        if model not in FEEDFORWARD_MODELS:
            raise ValueError(f'unknown feed-forward model {model!r}; valid: '
                             f'{", ".join(FEEDFORWARD_MODELS)}')
        self.feedforward_model = model

    def _initialise_for(self, strategy: str) -> None:
        # Bumpless: give the new law's internal state the value that reproduces the last
        # feedback command (the command without its feed-forward part).
        feedback_a = self.last_current_a - self.last_feedforward_a
        design = self.design
        if strategy in _USES_COSTATE and design.costate_gain != 0.0:
            state_part = float(design.costate_state_gain @ self._x_hat_si()) + \
                design.costate_delay_gain * self.previous_feedback * self._unit
            self.costate = (feedback_a + state_part) / design.costate_gain
        elif strategy not in _USES_STATE_FEEDBACK:
            config = self.force_feedback.config
            if config.integral_gain_a_per_n_s > 0.0:
                self.force_feedback.integral_a = \
                    feedback_a - config.proportional_gain_a_per_n * self._last_error_n

    def _x_hat_si(self) -> np.ndarray:
        return np.array(self._x_hat) / _SCALING.state

    def feedforward_current(self, rod_velocity_m_s: float, load_pressure_pa: float) -> float:
        """The current whose valve flow matches the rod's displacement flow a dv/dt [A]."""
        if self.feedforward_model == 'linear':
            return self.design.feedforward_gain * rod_velocity_m_s
        params = self.design.spec.params
        if self.feedforward_model == 'linear_no_load':
            return params.piston_area_m2 * rod_velocity_m_s / params.flow_gain_at(0.0)
        drop = params.supply_pressure_pa - params.return_pressure_pa - \
            math.copysign(1.0, rod_velocity_m_s) * load_pressure_pa
        # Floor the pressure drop at 1 bar: near zero drop no current can make the flow.
        flow_gain = params.flow_gain_coefficient * math.sqrt(max(drop, 1e5))
        return params.piston_area_m2 * rod_velocity_m_s / flow_gain

    def update(self, reference_n: float, force_n: float, rod_velocity_m_s: float = 0.0,
               load_pressure_pa: float = 0.0) -> float:
        """Valve current [A] answering one sample (force [N], rod velocity [m/s], pm [Pa])."""
        design = self.design
        gains = self._gains
        if gains is None or gains.design is not design:
            gains = self._gains = _StepGains.of(design)
        period_s = design.spec.sample_period_s
        # Current estimator: correct the prediction with the new measurement.
        c0, c1, c2 = gains.C
        b0, b1, b2 = self._x_bar
        innovation = force_n - (c0 * b0 + c1 * b1 + c2 * b2)
        m0, m1, m2 = gains.M
        x0, x1, x2 = b0 + m0 * innovation, b1 + m1 * innovation, b2 + m2 * innovation
        self._x_hat = [x0, x1, x2]
        error = reference_n - force_n
        strategy = self.strategy
        if strategy in _USES_STATE_FEEDBACK:
            s0, s1, s2 = gains.scale
            x0_si, x1_si, x2_si = x0 / s0, x1 / s1, x2 / s2
            previous_a = self.previous_feedback * self._unit
            if strategy in _USES_COSTATE:
                l0, l1, l2 = gains.costate_state_gain
                feedback_a = -(l0 * x0_si + l1 * x1_si + l2 * x2_si) - \
                    design.costate_delay_gain * previous_a + design.costate_gain * self.costate
            else:
                l0, l1, l2 = gains.state_gain
                feedback_a = -(l0 * x0_si + l1 * x1_si + l2 * x2_si) - \
                    design.delay_gain * previous_a + design.reference_gain * reference_n
        else:
            feedback_a = self.force_feedback.update(reference_n, force_n, period_s)
        feedforward_a = self.feedforward_current(rod_velocity_m_s, load_pressure_pa) \
            if strategy in _USES_FEEDFORWARD else 0.0
        limit = self.current_limit_a
        wanted_a = feedback_a + feedforward_a
        if not (math.isfinite(wanted_a) and math.isfinite(x0) and math.isfinite(x1)
                and math.isfinite(x2)):
            # Finite but absurd inputs (1e300 N) can overflow the observer; a NaN would then
            # stay in its state for good and min/max below would turn it into +-limit. Start
            # over from rest instead and command 0 A.
            self.reset()
            return 0.0
        current_a = min(limit, max(-limit, wanted_a))
        # Co-state: dz/dt = r - F, held while saturated in the error's direction.
        if not (current_a != wanted_a and (error > 0.0) == (current_a > 0.0)):
            self.costate += period_s * error
        # The observer is driven by the command without its feed-forward part (paper, Fig. 4).
        applied_feedback_ma = (current_a - feedforward_a) / self._unit
        previous_ma = self.previous_feedback
        self._x_bar = [a0 * x0 + a1 * x1 + a2 * x2 + p * applied_feedback_ma + q * previous_ma
                       for (a0, a1, a2), p, q in gains.rows]
        self.previous_feedback = applied_feedback_ma
        self.last_current_a = current_a
        self.last_feedforward_a = feedforward_a
        self._last_error_n = error
        return current_a


class _StepGains(NamedTuple):
    """What :meth:`ConradJensenForceController.update` needs of a design, as Python floats."""

    design: ForceControlDesign
    C: tuple[float, float, float]                  # output row, design units
    M: tuple[float, float, float]                  # observer column, design units
    scale: tuple[float, float, float]              # design unit per SI unit of each state
    state_gain: tuple[float, float, float]         # L [SI]
    costate_state_gain: tuple[float, float, float]
    rows: tuple                                    # ((Ad row), B0, B1) per state

    @classmethod
    def of(cls, design: ForceControlDesign) -> '_StepGains':
        def floats(values) -> tuple:
            return tuple(float(v) for v in np.asarray(values, dtype=float).ravel())
        Ad, B0, B1 = (np.asarray(m, dtype=float) for m in (design.Ad, design.B0, design.B1))
        return cls(design, floats(design.C), floats(_observer_column(design)),
                   floats(_SCALING.state), floats(design.state_gain),
                   floats(design.costate_state_gain),
                   tuple((floats(Ad[i]), float(B0.ravel()[i]), float(B1.ravel()[i]))
                         for i in range(3)))


def _observer_column(design: ForceControlDesign) -> np.ndarray:
    """M as a column in design units (the stored gain is SI: state per N)."""
    return (design.observer_gain * _SCALING.state).reshape(3, 1)


def continuous_disturbance_amplitude_pct(strategy: str, spec: ForceControlSpec | None = None,
                                         proportional_gain_a_per_n: float = 3.5e-4 / 470.0,
                                         amplitude_m: float = 0.03, frequency_hz: float = 1.0,
                                         reference_n: float = 500.0) -> float:
    """The paper's figure in continuous time (ideal controller, linear model, no delay).

    Amplitude of the force the rod disturbance v = amplitude sin(2 pi f t) causes, in % of the
    set point, from the closed loop's frequency response. Controller and observer designed by
    Ackermann on the continuous model at the spec's poles.
    """
    spec = spec or ForceControlSpec()
    model = linear_state_space(spec.params, spec.working_force_n)
    A, B, C = _SCALING.system(np.asarray(model.A), np.asarray(model.B), np.asarray(model.C))
    E = np.diag(_SCALING.state) @ np.asarray(model.E_velocity)
    n = 3
    kq = spec.params.flow_gain_at(model.pressure_difference_pa)
    ff = spec.params.piston_area_m2 / kq / _SCALING.input_unit if strategy in _USES_FEEDFORWARD \
        else 0.0
    s = 2j * math.pi * frequency_hz
    Z = np.zeros
    if strategy in ('force_feedback', 'force_feedback_velocity_ff'):
        kp = proportional_gain_a_per_n / _SCALING.input_unit
        closed = A - kp * B @ C
        G = C @ np.linalg.solve(s * np.eye(n) - closed, E + B * ff)
    else:
        Ko = observer_gain(A, C, spec.observer_poles_rad_s)
        if strategy == 'state_feedback':
            L = ackermann(A, B, spec.controller_poles_rad_s)
            closed = np.block([[A, -B @ L], [Ko @ C, A - B @ L - Ko @ C]])
            inputs = np.vstack([E + B * ff, Z((n, 1))])
            output = np.hstack([C, Z((1, n))])
        else:
            Aa = np.block([[A, Z((n, 1))], [-C, Z((1, 1))]])
            La = ackermann(Aa, np.vstack([B, [[0.0]]]),
                           [*spec.controller_poles_rad_s, spec.costate_pole_rad_s])
            L, L4 = La[:, :n], -La[0, n]
            closed = np.block([[A, -B @ L, B * L4], [Ko @ C, A - B @ L - Ko @ C, B * L4],
                               [-C, Z((1, n)), Z((1, 1))]])
            inputs = np.vstack([E + B * ff, Z((n, 1)), Z((1, 1))])  # observer: no ff
            output = np.hstack([C, Z((1, n + 1))])
        G = output @ np.linalg.solve(s * np.eye(closed.shape[0]) - closed, inputs)
    velocity_amplitude = amplitude_m * 2 * math.pi * frequency_hz
    return float(abs(G[0, 0]) * velocity_amplitude / reference_n * 100.0)
