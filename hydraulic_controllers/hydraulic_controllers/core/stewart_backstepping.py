"""Observer-based task-space backstepping control of the hydraulic Stewart platform.

Thesis section 4.2, on the estimate ``q_hat, q_hat'`` of the observer (4.16):

* errors ``e = q_hat - q_d``, ``s = e' + Lambda e``, reference velocity ``q_r' = q_d' -
  Lambda e`` (so ``s = q_hat' - q_r'``), ``q_r'' = q_d'' - Lambda e'``;
* platform law (4.14): ``tau_d = J^-T(q_hat) [M(q_hat) q_r'' + C(q_hat, q_hat') q_r' +
  G(q_hat) - Kp e - Kd s]``;
* actuator law (4.15): the force rate ``tau' = f_A + g_A Q`` is made
  ``tau_d' - J^-T(q_hat) s - K_tau (tau - tau_d)``, ``tau_d'`` by a backward difference over
  the sample;
* solved for the valve current through the orifice equation (4.17) with the source's sign
  logic. Per leg ``tau' = beta (A1 Q1 / V1 + A2 Q2 / V2) - beta (A1^2/V1 + A2^2/V2) xL'``;
  both flows are ``Cd w xv sqrt(2/rho dP)`` with the drops of the sign of ``xv``, so
  ``tau' = f_A + xv g_+`` for ``xv >= 0`` and ``f_A + xv g_-`` for ``xv < 0`` with
  ``g_+-`` > 0: ``xv = (rhs - f_A) / g_sign``, ``u = xv / ka``. This uses both measured
  chamber pressures and is exact for the single-rod cylinder; the thesis' ``Q1 = Q2 = Q_L``
  with ``P1 + P2 = Ps`` is the special case it reduces to for a symmetric cylinder.
  The leg rate ``xL'`` is the backward difference of the measured leg lengths.

``Lambda`` is not printed in the source (its gains line is garbled); we give it as its own
parameter. The defaults place each axis' ideal closed loop ``M e'' + (M Lambda + Kd) e' +
(Kd Lambda + Kp) e = 0`` at a double pole ``-omega`` (``omega = 40 rad/s``) with
``Lambda = omega / 2``, for the home-posture inertia (see :func:`default_gains`).

Optional integral action (not in the thesis, whose (4.14) compensates gravity with the
model's ``G(q_hat)`` only, so a plant heavier than the model settles ``dm g / Kp`` low in z):
``- Ki integral(e)`` is added to the bracket of (4.14), the integral frozen while the
controller does not run and each axis' term clamped to ``integral_limit``. Default ``Ki = 0``
(the thesis' law).

Gains by a stated rule (:func:`oil_column_gains`): the slowest oil-column mode ``omega_h`` of
the platform at a working posture (generalised eigenvalues of ``J^T diag(k_i) J`` against
``M``, ``k_i = beta (A1^2 / V1 + A2^2 / V2)`` the oil-column stiffness of leg ``i``) sets the
force loop ``K_tau = omega_h`` and the posture loop a factor ``ratio`` (3) below it: every
axis at a triple pole ``-omega_h / ratio`` (``Lambda = omega / 2``, with integral action) or a
double pole (without).

Reference (Table 4.2): surge ``0.05 cos 7t``, sway ``0.05 sin 7t`` m, heave 0.85 m, roll
``0.262 cos 5t``, pitch ``0.262 sin 5t`` rad, yaw 0. From the fully contracted start it
jumps 0.3 m in heave; the controller blends from the posture at the start to the reference
with a quintic over ``blend_s`` (0: the jump as printed), derivatives included.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from hydraulic_models.orifice import signed_root
from hydraulic_models.stewart.dynamics import inertia_matrix, inverse_dynamics
from hydraulic_models.stewart.geometry import StewartGeometry
from hydraulic_models.stewart.hydraulics import StewartActuatorParameters
from hydraulic_models.stewart.kinematics import jacobian
from hydraulic_models.stewart.linalg import lu_factor, lu_solve

__all__ = ['BacksteppingConfig', 'BacksteppingController', 'BacksteppingOutput',
           'ReferenceSample', 'blended_reference', 'default_gains', 'default_integral_limit',
           'oil_column_frequencies',
           'oil_column_gains', 'OilColumnGains', 'pitch_oscillation_reference',
           'steady_heave_error',
           'table_4_2_reference']


class ReferenceSample(NamedTuple):
    """Posture reference and its first two time derivatives, (6,) each."""

    value: np.ndarray
    rate: np.ndarray
    acceleration: np.ndarray


def table_4_2_reference(time_s: float) -> ReferenceSample:
    """Table 4.2 at ``time_s``: [x, y, z, roll, pitch, yaw] and derivatives."""
    t = float(time_s)
    c7, s7, c5, s5 = math.cos(7 * t), math.sin(7 * t), math.cos(5 * t), math.sin(5 * t)
    value = np.array([0.05 * c7, 0.05 * s7, 0.85, 0.262 * c5, 0.262 * s5, 0.0])
    rate = np.array([-0.35 * s7, 0.35 * c7, 0.0, -1.31 * s5, 1.31 * c5, 0.0])
    acceleration = np.array([-2.45 * c7, -2.45 * s7, 0.0, -6.55 * c5, -6.55 * s5, 0.0])
    return ReferenceSample(value, rate, acceleration)


def blended_reference(reference: ReferenceSample, start_posture, time_s: float,
                      blend_s: float) -> ReferenceSample:
    """``q0 + sigma(t) (r(t) - q0)`` with the quintic ``sigma`` (0 -> 1 over ``blend_s``)."""
    if blend_s <= 0.0 or time_s >= blend_s:
        return reference
    x = max(time_s, 0.0) / blend_s
    sigma = x ** 3 * (10 - 15 * x + 6 * x * x)
    sigma_rate = 30 * x * x * (1 - x) ** 2 / blend_s
    sigma_accel = 60 * x * (1 - x) * (1 - 2 * x) / blend_s ** 2
    offset = reference.value - np.asarray(start_posture, dtype=float)
    return ReferenceSample(
        start_posture + sigma * offset,
        sigma_rate * offset + sigma * reference.rate,
        sigma_accel * offset + 2 * sigma_rate * reference.rate + sigma * reference.acceleration)


def default_gains(geometry: StewartGeometry, omega_rad_s: float = 40.0):
    """``(Kp, Kd, Lambda)`` placing each axis at a double pole ``-omega`` (home inertia)."""
    inertia = np.diag(inertia_matrix(geometry, geometry.home_posture))
    lam = np.full(6, 0.5 * omega_rad_s)
    kd = 2.0 * omega_rad_s * inertia - inertia * lam
    kp = omega_rad_s ** 2 * inertia - kd * lam
    return kp, kd, lam


def oil_column_frequencies(geometry: StewartGeometry, actuator: StewartActuatorParameters,
                           posture) -> np.ndarray:
    """Natural frequencies [rad/s] (6, ascending) of the platform on its six oil columns at
    ``posture`` (at rest, valves closed): ``sqrt`` of the generalised eigenvalues of
    ``K = J^T diag(k_i) J`` against ``M(q)``, ``k_i = beta (A1^2 / V1 + A2^2 / V2)``."""
    from hydraulic_models.stewart.kinematics import leg_lengths

    q = np.asarray(posture, dtype=float)
    jac = jacobian(geometry, q)
    displacement = np.clip(leg_lengths(geometry, q) - geometry.nominal_leg_length_m, 0.0,
                           actuator.stroke_m)
    volume_1, volume_2 = actuator.volumes(displacement)
    stiffness = actuator.bulk_modulus_pa * (actuator.cap_area_m2 ** 2 / volume_1
                                            + actuator.rod_area_m2 ** 2 / volume_2)
    inertia = inertia_matrix(geometry, q)
    # M^-1/2 K M^-1/2 (M is block-diagonal and positive definite): symmetric eigenproblem.
    root = np.linalg.cholesky(inertia)
    inverse_root = np.linalg.inv(root)
    eigenvalues = np.linalg.eigvalsh(inverse_root @ (jac.T * stiffness) @ jac @ inverse_root.T)
    return np.sqrt(np.maximum(eigenvalues, 0.0))


class OilColumnGains(NamedTuple):
    """Gains of :func:`oil_column_gains` and where they come from."""

    kp: tuple
    kd: tuple
    lam: tuple
    ki: tuple
    k_tau: float
    omega_rad_s: float              # the posture loop's pole
    oil_column_rad_s: float         # the slowest oil-column mode at the working posture


def oil_column_gains(geometry: StewartGeometry, actuator: StewartActuatorParameters, posture,
                     ratio: float = 3.0, integral: bool = True) -> OilColumnGains:
    """The stated gain rule: ``K_tau = omega_h`` (the slowest oil-column mode at ``posture``)
    and each axis of the ideal loop at a pole ``-omega``, ``omega = omega_h / ratio``,
    ``Lambda = omega / 2``, diagonal of ``M(posture)``. With ``integral``: a triple pole of
    ``M e''' + (M Lambda + Kd) e'' + (Kd Lambda + Kp) e' + Ki e = 0``, i.e. ``Kd = 2.5 omega M``,
    ``Kp = 1.75 omega^2 M``, ``Ki = omega^3 M``; without: the double pole of
    :func:`default_gains`."""
    if not (math.isfinite(ratio) and ratio >= 1.0):
        raise ValueError(f'ratio must be >= 1, got {ratio!r}')
    q = np.asarray(posture, dtype=float)
    omega_h = float(oil_column_frequencies(geometry, actuator, q)[0])
    omega = omega_h / ratio
    inertia = np.diag(inertia_matrix(geometry, q))
    lam = np.full(6, 0.5 * omega)
    if integral:
        kd = 3.0 * omega * inertia - inertia * lam
        kp = 3.0 * omega ** 2 * inertia - kd * lam
        ki = omega ** 3 * inertia
    else:
        kd = 2.0 * omega * inertia - inertia * lam
        kp = omega ** 2 * inertia - kd * lam
        ki = np.zeros(6)
    return OilColumnGains(tuple(kp.tolist()), tuple(kd.tolist()), tuple(lam.tolist()),
                          tuple(ki.tolist()), omega_h, omega, omega_h)


def steady_heave_error(plant_mass_kg: float, model_mass_kg: float, kp_z: float, kd_z: float,
                       lam_z: float, observer_eigenvalues_per_s, integral: bool = False,
                       gravity_m_s2: float = 9.81, integral_limit_n: float = math.inf) -> float:
    """Predicted steady z error (truth - reference) [m] of a plant of ``plant_mass_kg`` held
    at rest by the law (4.14) + (4.15) with a ``model_mass_kg`` model, on the observer (4.16).

    The observer, whose model is the lighter platform, reads the unbalanced force as an
    acceleration ``a = dm g / m``: in steady state its estimate lies ``a / k2`` above the
    truth and its velocity estimate is ``b = k1 a / k2`` (``s^2 + k1 s + k2`` its error
    polynomial). The law then balances ``dm g`` with ``Kp e_hat + Kd (b + lam e_hat)`` and the
    ``M q_r''`` term's ``- m lam b``: ``e_hat = -(dm g + (Kd + m lam) b) / (Kp + Kd lam)``.
    Integral action makes ``e_hat = 0`` as long as the force it has to carry,
    ``dm g + (Kd + m lam) b``, is within ``integral_limit_n``; beyond, the rest is balanced as
    without it. The observer's ``a / k2`` stays.
    """
    first, second = (float(v) for v in observer_eigenvalues_per_s)
    k1, k2 = -(first + second), first * second
    weight_error = (plant_mass_kg - model_mass_kg) * gravity_m_s2
    acceleration = weight_error / model_mass_kg
    estimate_above_truth = acceleration / k2
    rate_bias = k1 * acceleration / k2
    needed = weight_error + (kd_z + model_mass_kg * lam_z) * rate_bias
    if integral:
        needed = math.copysign(max(abs(needed) - integral_limit_n, 0.0), needed)
    estimate_error = -needed / (kp_z + kd_z * lam_z)
    return estimate_error - estimate_above_truth


def default_integral_limit(geometry: StewartGeometry) -> tuple:
    """The model's weight ``m g`` [N] per translation and its moment at the platform radius
    ``m g r_p`` [N m] per rotation. A payload needs more than its weight: the integral also
    carries the ``Kd`` and ``M q_r''`` terms of the observer's velocity bias
    (:func:`steady_heave_error`), so this covers a payload of about 30 % of the model's
    mass with the oil-column gains (44 kg; 50 kg on 150 kg needs 1.7 kN). Twice this made the
    mismatched Table 4.2 run ring (CHANGELOG, issue 17)."""
    weight = geometry.mass_kg * geometry.gravity_m_s2
    moment = weight * geometry.platform_radius_m
    return (weight,) * 3 + (moment,) * 3


def _vector(name, value, positive=True):
    array = np.array(value, dtype=float).reshape(-1)
    if array.size == 1:
        array = np.full(6, array[0])
    if array.shape != (6,) or not np.all(np.isfinite(array)) or (
            positive and np.any(array <= 0.0)):
        raise ValueError(f'{name} must be 1 or 6 finite{" positive" if positive else ""} '
                         f'values, got {value!r}')
    return array


@dataclass(frozen=True)
class BacksteppingConfig:
    """Configuration of :class:`BacksteppingController`.

    Attributes
    ----------
    kp, kd, lam : tuple of 6 floats
        ``Kp`` [N/m, N m/rad], ``Kd`` [N s/m, N m s/rad], ``Lambda`` [1/s] (diagonals).
    ki : tuple of 6 floats
        ``Ki`` [N/(m s), N m/(rad s)] of the optional integral action (0: the thesis' law).
    integral_limit : tuple of 6 floats
        Largest ``|Ki integral(e)|`` per axis [N, N m].
    k_tau : float or tuple of 6
        ``K_tau`` [1/s], the force-loop rate.
    geometry, actuator : the model the controller uses.
    current_limit_a : float
        Largest commanded current [A] (default the rated current).
    leg_rate_filter_hz : float
        Cut-off of a first-order low-pass on the differenced leg lengths (0: none) [Hz].
        The f_A term multiplies the leg rate by the oil-column stiffness (about 1.8e7 N/m at
        the bottom of the stroke), so LVDT noise reaches the valve amplified.
    """

    kp: tuple = tuple(default_gains(StewartGeometry())[0])
    ki: tuple = (0.0,) * 6
    integral_limit: tuple = default_integral_limit(StewartGeometry())
    kd: tuple = tuple(default_gains(StewartGeometry())[1])
    lam: tuple = tuple(default_gains(StewartGeometry())[2])
    k_tau: float = 150.0
    geometry: StewartGeometry = field(default_factory=StewartGeometry)
    actuator: StewartActuatorParameters = field(default_factory=StewartActuatorParameters)
    current_limit_a: float = 0.01
    leg_rate_filter_hz: float = 0.0

    def __post_init__(self) -> None:
        for name in ('kp', 'kd', 'lam', 'k_tau', 'integral_limit'):
            _vector(name, getattr(self, name))
        if np.any(_vector('ki', self.ki, positive=False) < 0.0):
            raise ValueError(f'ki must be >= 0, got {self.ki!r}')
        if not (math.isfinite(self.leg_rate_filter_hz) and self.leg_rate_filter_hz >= 0.0):
            raise ValueError(f'leg_rate_filter_hz must be >= 0, got {self.leg_rate_filter_hz!r}')
        if not (math.isfinite(self.current_limit_a) and self.current_limit_a > 0.0):
            raise ValueError(f'current_limit_a must be > 0, got {self.current_limit_a!r}')


class BacksteppingOutput(NamedTuple):
    """One control cycle: currents [A] (6,), desired forces [N] (6,), errors (6,)."""

    current_a: np.ndarray
    desired_force_n: np.ndarray
    tracking_error: np.ndarray       # q_hat - q_d
    saturated: int                   # legs whose current was clamped


class BacksteppingController:
    """(4.14) + (4.15) + (4.17); holds the previous desired force for its derivative."""

    def __init__(self, config: BacksteppingConfig) -> None:
        self.reconfigure(config)
        self.reset()

    def reconfigure(self, config: BacksteppingConfig) -> None:
        """New gains (between two cycles), keeping the derivative memory."""
        if not isinstance(config, BacksteppingConfig):
            raise ValueError(f'config must be BacksteppingConfig, got {config!r}')
        self._config = config
        self._kp, self._kd = _vector('kp', config.kp), _vector('kd', config.kd)
        self._lam, self._k_tau = _vector('lam', config.lam), _vector('k_tau', config.k_tau)
        self._k_tau_list = self._k_tau.tolist()
        self._ki = _vector('ki', config.ki, positive=False)
        self._integral_limit = _vector('integral_limit', config.integral_limit)
        self._integrating = bool(np.any(self._ki > 0.0))
        actuator = config.actuator
        self._force_range = (-actuator.supply_pressure_pa * actuator.rod_area_m2,
                             actuator.supply_pressure_pa * actuator.cap_area_m2)

    @property
    def config(self) -> BacksteppingConfig:
        return self._config

    def reset(self) -> None:
        """Forget the previous desired force (the next ``tau_d'`` is 0)."""
        self._previous_desired = None
        self._previous_lengths = None
        self._integral = np.zeros(6)

    def desired_force(self, posture, rate, reference: ReferenceSample):
        """Platform law (4.14): ``(tau_d, e, s, J)``."""
        desired, error, sliding, jac, _ = self._platform_law(
            np.asarray(posture, float), np.asarray(rate, float), reference)
        return np.array(desired), error, sliding, jac

    def _platform_law(self, posture, rate, reference: ReferenceSample):
        """(4.14) and ``J^-T s`` of (4.15) from one solve: ``(tau_d, e, s, J, J^-T s)``, the
        forces as lists of floats."""
        geometry = self._config.geometry
        error = posture - reference.value
        error_rate = rate - reference.rate
        lam_error = self._lam * error
        sliding = error_rate + lam_error
        reference_rate = reference.rate - lam_error
        reference_accel = reference.acceleration - self._lam * error_rate
        jac = jacobian(geometry, posture)
        # M q_r'' + C q_r' + G (dynamics.inverse_dynamics: M, C in products, closed form).
        generalised = (inverse_dynamics(geometry, posture, rate, reference_accel, reference_rate)
                       - self._kp * error - self._kd * sliding)
        if self._integrating:
            generalised = generalised - self._integral_term()
        # J^T tau_d = generalised and J^T x = s, one factorisation for both (LinAlgError if J
        # is singular, as numpy.linalg.solve). One right-hand side per solve: with two, the
        # LAPACK call goes through OpenBLAS' threaded dtrsm (100 times slower at 6 x 6).
        factors = lu_factor(jac)
        forces = lu_solve(factors, generalised, transposed=True)
        # Ask for no force the cylinder cannot make ([-Ps A2, Ps A1]): beyond it the actuator
        # law would only wind the valve against its limit.
        low, high = self._force_range
        desired = [min(max(value, low), high) for value in forces.tolist()]
        return (desired, error, sliding, jac,
                lu_solve(factors, sliding, transposed=True).tolist())

    def step(self, posture, rate, reference: ReferenceSample, leg_length_m, force_n,
             pressure_cap_pa, pressure_rod_pa, dt_s: float) -> BacksteppingOutput:
        """One cycle on the estimate ``posture, rate`` and the measured legs."""
        config = self._config
        actuator = config.actuator
        rate = np.asarray(rate, float)
        posture = np.asarray(posture, float)
        if self._integrating:
            # Integral of e up to this sample (rectangle rule), clamped so that no axis' term
            # exceeds its limit (anti-windup).
            bound = self._integral_limit / np.maximum(self._ki, 1e-300)
            self._integral = np.clip(self._integral + (posture - reference.value) * dt_s,
                                     -bound, bound)
        desired, error, sliding, jac, jts = self._platform_law(posture, rate, reference)
        if self._previous_desired is None:
            desired_rate = [0.0] * 6
        else:
            desired_rate = [(new - old) / dt_s
                            for new, old in zip(desired, self._previous_desired)]
        self._previous_desired = desired
        # Leg rate for f_A: the backward difference of the *measured* lengths (the thesis: f_A
        # is known "with the measured actuator lengths"). The observer's J(q_hat) q_hat' would
        # close a loop through the observer around the oil column (about 800 rad/s at the
        # bottom of the stroke, far faster than the observer) and destabilise it.
        lengths = np.asarray(leg_length_m, float).tolist()
        if self._previous_lengths is None:
            leg_rate = (jac @ rate).tolist()
        else:
            leg_rate = [(new - old) / dt_s for new, old in zip(lengths, self._previous_lengths)]
            if config.leg_rate_filter_hz > 0.0:
                weight = 1.0 - math.exp(-2.0 * math.pi * config.leg_rate_filter_hz * dt_s)
                leg_rate = [old + weight * (new - old)
                            for new, old in zip(leg_rate, self._filtered_rate)]
        self._filtered_rate = leg_rate
        self._previous_lengths = lengths
        # Per leg in plain floats (six legs: numpy's per-call overhead would dominate).
        a1, a2 = actuator.cap_area_m2, actuator.rod_area_m2
        beta, leak_coefficient = actuator.bulk_modulus_pa, actuator.internal_leakage_m3_per_s_pa
        ps, pr, pt = actuator.supply_pressure_pa, actuator.return_pressure_pa, \
            actuator.laminar_transition_pa
        l0, stroke, vd = config.geometry.nominal_leg_length_m, actuator.stroke_m, \
            actuator.dead_volume_m3
        orifice, ka = actuator.orifice_coefficient, actuator.servo_gain_m_per_a
        limit = config.current_limit_a
        current, saturated = [], 0
        for tau_d, tau_d_rate, s_term, k_tau, tau, length, xl_rate, p1, p2 in zip(
                desired, desired_rate, jts, self._k_tau_list, np.asarray(force_n, float).tolist(),
                lengths, leg_rate, np.asarray(pressure_cap_pa, float).tolist(),
                np.asarray(pressure_rod_pa, float).tolist()):
            # (4.15): the force rate we want.
            wanted_rate = tau_d_rate - s_term - k_tau * (tau - tau_d)
            displacement = min(max(length - l0, 0.0), stroke)
            volume_1 = vd + a1 * displacement                    # actuator.volumes
            volume_2 = vd + a2 * (stroke - displacement)
            leak = leak_coefficient * (p1 - p2)
            drift = (-beta * (a1 ** 2 / volume_1 + a2 ** 2 / volume_2) * xl_rate
                     - beta * leak * (a1 / volume_1 + a2 / volume_2))
            weight_1 = beta * a1 / volume_1
            weight_2 = beta * a2 / volume_2
            needed = wanted_rate - drift
            # The drops of the sign of xv (source's sign logic), as for the plant.
            if needed >= 0.0:
                gain = orifice * (weight_1 * _root(ps - p1, pt) + weight_2 * _root(p2 - pr, pt))
            else:
                gain = orifice * (weight_1 * _root(p1 - pr, pt) + weight_2 * _root(ps - p2, pt))
            try:
                value = needed / (max(gain, 1e-30) * ka)
            except ZeroDivisionError:   # ka * 1e-30 underflowing: as numpy's inf, dropped
                value = math.inf
            if not math.isfinite(value):
                value = 0.0
            if abs(value) > limit:
                saturated += 1
            current.append(min(max(value, -limit), limit))
        return BacksteppingOutput(np.array(current), np.array(desired), error, saturated)


    def _integral_term(self) -> np.ndarray:
        """``Ki integral(e)`` [N, N m] (6,)."""
        return self._ki * self._integral

    @property
    def integral_term(self) -> np.ndarray:
        """The integral action's current generalised force ``Ki integral(e)`` (6,)."""
        return self._integral_term().copy()


def _root(drop: float, transition: float) -> float:
    """The orifice root of a drop that the controller's model never lets reverse (a reversed
    drop, a chamber beyond supply, gives no flow in the inverse): ``signed_root`` of
    ``max(drop, 0)``."""
    return signed_root(max(drop, 0.0), transition)


def pitch_oscillation_reference(time_s: float, start_posture, lift_m: float = 0.1,
                                amplitude_rad: float = 0.0873, omega_rad_s: float = 2.0,
                                blend_s: float = 1.0) -> ReferenceSample:
    """The thesis' observer experiment (sections 3.4, 4.4.1): heave up by ``lift_m`` (quintic
    over ``blend_s``), then pitch ``amplitude sin(omega (t - blend_s))``, its amplitude ramped
    in by a quintic over one ``blend_s`` so the reference stays smooth."""
    start = np.asarray(start_posture, dtype=float)
    target = start.copy()
    target[2] += lift_m
    lifted = blended_reference(ReferenceSample(target, np.zeros(6), np.zeros(6)), start,
                               time_s, blend_s)
    tau = time_s - blend_s
    if tau <= 0.0:
        return lifted
    wave = ReferenceSample(np.zeros(6), np.zeros(6), np.zeros(6))
    wave.value[4] = amplitude_rad * math.sin(omega_rad_s * tau)
    wave.rate[4] = amplitude_rad * omega_rad_s * math.cos(omega_rad_s * tau)
    wave.acceleration[4] = -amplitude_rad * omega_rad_s ** 2 * math.sin(omega_rad_s * tau)
    ramped = blended_reference(wave, np.zeros(6), tau, blend_s)
    return ReferenceSample(lifted.value + ramped.value, lifted.rate + ramped.rate,
                           lifted.acceleration + ramped.acceleration)
