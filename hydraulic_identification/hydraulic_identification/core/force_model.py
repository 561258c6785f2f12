"""Identification of Conrad & Jensen's linear force-actuator model from a record (ROS-free).

(Over 500 lines on purpose: one fit is one module, as CONTRIBUTING.md's "Adding a fit" lays
out - experiment and loader, the model's responses that the fit and
:func:`simulate_force_model` share, the judged fit and what it gives the design.)

The model (the paper's eqs. (3)-(5), see :mod:`hydraulic_models.conrad_jensen`), with the
valve current ``i`` as input and an input delay ``Td`` (the loop's answer delay plus the
transport delay of the fluid channels)::

    (1 + T1 s)(1 + T2 s) q = kq i(t - Td)
    C dpm/dt = q - a dv/dt - ct pm          C = Vt / (4 beta), the hydraulic capacitance
    F = a pm

What a record of ``(i, F, dv/dt)`` determines, with the piston area ``a`` given (geometry,
measured with a caliper, not by the fit):

* ``T1, T2``: the two valve lags (ordered ``T1 >= T2``; their sum is better determined than
  each, and ``T2`` correlates with ``Td``: a short lag and a dead time look alike below
  ``1 / T2``);
* ``T3 = C / ct`` (the pressure pole) and the current-to-force gain ``a kq / C``;
* ``C`` (and with it ``kq`` and ``ct``) only if the rod moves: ``dv/dt`` enters through
  ``-a^2 / C``. With the rod held, only ``kq / C`` and ``ct / C`` are identifiable - and the
  controller design needs no more than these for strategies 1, 3 and 4 (a change of ``C``
  with ``kq`` and ``ct`` in proportion is a change of state coordinates); the velocity
  feed-forward ``a / kq`` of strategies 2 and 5 needs ``kq`` itself, hence the rod motion;
* the bulk modulus and the oil volume only as their ratio ``C``;
* viscous friction ``b dv/dt`` is not identifiable here: at the rod velocities of the
  excitation it is under 1 % of the pressure force the same motion causes and, below ``1/T3``,
  in phase with it; the moving mass ``m`` likewise (``m d2v/dt2`` is about 1 N). Both are left
  out (NaN in the result).

Method: output error. For given ``(T1, T2, T3, Td)`` the model force is linear in
``g = a kq / C``, ``h = a^2 / C`` and an offset: the two responses (to the held current with
its fractional delay, sampled exactly, and to the rod velocity) are computed by
``scipy.signal.lfilter`` and the three linear coefficients by least squares (variable
projection); ``scipy.optimize.least_squares`` searches the four nonlinear ones. The fit
starts ``burn_in_s`` into the window (the filters start at rest) and uses deviations from
the window means: the model is incremental about the working point. Standard errors from the
Jacobian of all seven parameters at the solution, ``cov = s^2 (J^T J)^-1``, and for the
derived ``kq, ct, C`` by the delta method; they assume independent residuals, which the
unmodelled nonlinearity (the orifice, kq ~ sqrt(ps - pm)) makes too optimistic.

The verdict is the shared :func:`~hydraulic_identification.core.fit_quality.assess_fit`
(residual vs noise floor, whiteness of block means) with the force's own resolution floor
(:data:`FORCE_RESOLUTION_N`), plus a share of the force variance the model must explain
(:data:`MIN_EXPLAINED_VARIANCE`); whiteness is reported but not judged
(:data:`WHITENESS_SIGNIFICANCE`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import csd, lfilter, welch

from hydraulic_common.core.sampled import zoh_with_input_delay
from hydraulic_models.conrad_jensen import DESIGN_MODEL_FIELDS, ConradJensenParameters

from hydraulic_recording.bag import BagError
from hydraulic_identification.core.force_bag import (DEFAULT_COMMAND_TOPIC, DEFAULT_STATE_TOPIC,
                                                     load_force_actuator_run)
from hydraulic_identification.core.fit_quality import (FitQuality, IdentificationError,
                                                       InsufficientExcitationError, JudgedFit,
                                                       assess_fit)

__all__ = ['DEFAULT_COMMAND_TOPIC', 'DEFAULT_STATE_TOPIC', 'ForceExperiment', 'ForceModelFit',
           'identify_force_model', 'load_force_experiment', 'simulate_force_model',
           'design_parameters', 'controller_parameters', 'FORCE_RESOLUTION_N',
           'MIN_EXPLAINED_VARIANCE']


#: The residual floor of the verdict [N]: a load cell's resolution (0.05 % of a 2 kN cell).
#: A simulated force has no noise, so the neighbour-based noise floor alone would be ~0.
FORCE_RESOLUTION_N = 1.0
#: An adequate fit explains at least this share of the force's variance in the window.
MIN_EXPLAINED_VARIANCE = 0.98
#: Residual RMS at most this many times max(noise floor, resolution).
MAX_RESIDUAL_TO_FLOOR = 5.0
#: Whiteness blocks: 20 ms (longer than the valve and pressure time constants).
WHITENESS_BLOCK_S = 0.02
#: Whiteness is reported, not judged (significance 0): the residual of a noise-free record
#: (the simulator) is the linear model's systematic error - the orifice nonlinearity - and is
#: never white; its size is what matters, judged against the floor and the explained variance.
WHITENESS_SIGNIFICANCE = 0.0
_MIN_SAMPLES = 200
_NONLINEAR = ('valve_time_constant_1_s', 'valve_time_constant_2_s', 'pressure_time_constant_s',
              'dead_time_s')


@dataclass(frozen=True)
class ForceExperiment:
    """Samples at a fixed period: the held valve current answering each, force, rod velocity.

    ``current_a[k]`` is the command answering sample ``k`` (it acts from ``time_s[k]`` on,
    plus the delay the fit identifies).
    """

    time_s: np.ndarray
    current_a: np.ndarray
    force_n: np.ndarray
    velocity_m_s: np.ndarray
    source: str = ''

    def __post_init__(self) -> None:
        arrays = [np.asarray(getattr(self, n), dtype=float)
                  for n in ('time_s', 'current_a', 'force_n', 'velocity_m_s')]
        if len({a.shape for a in arrays}) != 1 or arrays[0].ndim != 1:
            raise IdentificationError('time, current, force and velocity must be 1-D arrays '
                                      'of one length')
        if not all(np.all(np.isfinite(a)) for a in arrays):
            raise IdentificationError('non-finite values in the experiment')
        if len(arrays[0]) < _MIN_SAMPLES:
            raise IdentificationError(f'need at least {_MIN_SAMPLES} samples, got '
                                      f'{len(arrays[0])}')
        steps = np.diff(arrays[0])
        if np.any(steps <= 0.0) or np.ptp(steps) > 1e-3 * np.median(steps):
            raise IdentificationError('the samples must be equally spaced and increasing '
                                      '(a gap in the record? identify a window without it)')
        for name, value in zip(('time_s', 'current_a', 'force_n', 'velocity_m_s'), arrays):
            object.__setattr__(self, name, value)

    @property
    def period_s(self) -> float:
        return float(np.median(np.diff(self.time_s)))

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0])


def load_force_experiment(path: Path | str, state_topic: str = DEFAULT_STATE_TOPIC,
                          command_topic: str = DEFAULT_COMMAND_TOPIC, start_s: float = 0.0,
                          end_s: float = 0.0) -> ForceExperiment:
    """The samples and their answers from a bag (``plant_sim`` ``force_actuator`` or a rig).

    ``start_s``, ``end_s``: window in seconds after the first sample (``end_s = 0``: to the
    end). Samples without an answer (the end of the record) are dropped.
    """
    state_topic = state_topic or DEFAULT_STATE_TOPIC
    command_topic = command_topic or DEFAULT_COMMAND_TOPIC
    if start_s < 0.0 or end_s < 0.0 or (end_s and end_s <= start_s):
        raise IdentificationError(f'window [{start_s:g}, {end_s:g}] s is empty or negative')
    run = load_force_actuator_run(path, ('force_n', 'velocity_m_s'), state_topic, command_topic)
    answered = np.isin(run['sequence'], run['command_sequence'])
    if not np.any(answered):
        raise BagError(f'{path}: no command on {command_topic} answers a sample of '
                       f'{state_topic} (not a closed-loop or excitation record)')
    order = np.searchsorted(run['command_sequence'], run['sequence'][answered])
    current = run['command_current_a'][order]
    time_s = run['time_s'][answered]
    # The commanding node's final zeros (the end of an excitation) leave the working point:
    # they are not part of the experiment.
    nonzero = np.flatnonzero(current != 0.0)
    last = nonzero[-1] + 1 if len(nonzero) else len(current)
    answered[np.flatnonzero(answered)[last:]] = False
    current, time_s = current[:last], time_s[:last]
    relative = time_s - time_s[0]
    inside = relative >= start_s
    if end_s:
        inside &= relative <= end_s
    if np.count_nonzero(inside) < _MIN_SAMPLES:
        raise IdentificationError(
            f'only {np.count_nonzero(inside)} answered samples in the window [{start_s:g}, '
            f'{end_s or relative[-1]:g}] s of {path} (need {_MIN_SAMPLES}; it holds '
            f'{relative[-1]:.3g} s)')
    return ForceExperiment(time_s[inside], current[inside], run['force_n'][answered][inside],
                           run['velocity_m_s'][answered][inside],
                           source=f'{path} ({state_topic}, {command_topic})')


def _current_response(lags: np.ndarray, delay_s: float, period_s: float,
                      current: np.ndarray) -> np.ndarray:
    """Response of ``1 / ((1 + T1 s)(1 + T2 s)(1 + T3 s))`` to the held current delayed by
    ``delay_s``, at the sample instants (exact for a zero-order-held input)."""
    t1, t2, t3 = lags
    A = np.array([[-1 / t1, 0, 0], [1 / t2, -1 / t2, 0], [0, 1 / t3, -1 / t3]])
    B = np.array([1 / t1, 0.0, 0.0])
    whole = int(math.floor(delay_s / period_s))
    fraction = delay_s - whole * period_s
    n = 3
    # u[k - d] over [tau, T), u[k - d - 1] over [0, tau): the fraction of a period
    # (rounding may put the fraction a hair outside [0, T])
    Phi, gamma0, gamma1 = zoh_with_input_delay(A, B, period_s,
                                               min(max(fraction, 0.0), period_s))
    gamma0, gamma1 = gamma0[:, 0], gamma1[:, 0]
    # x[k+1] = Phi x[k] + gamma0 u[k-d] + gamma1 u[k-d-1], y = x3: transfer function in z^-1.
    den = np.poly(Phi)
    adj = _output_numerator(Phi, den)
    num0, num1 = adj @ gamma0, adj @ gamma1               # coefficients of z^-1 .. z^-n
    num = np.zeros(n + 2)
    num[1:n + 1] += num0
    num[2:n + 2] += num1
    shifted = np.concatenate([np.full(whole, current[0]), current[:len(current) - whole]])
    return lfilter(num, den, shifted - current[0]) + _dc(num, den) * current[0]


def _dc(num: np.ndarray, den: np.ndarray) -> float:
    return float(np.sum(num) / np.sum(den))


def _output_numerator(Phi: np.ndarray, den: np.ndarray) -> np.ndarray:
    """Rows r_j with ``e3^T (zI - Phi)^-1 b = sum_j (r_j b) z^-j / den(z^-1)`` (Faddeev)."""
    n = Phi.shape[0]
    rows = []
    M = np.eye(n)
    for j in range(1, n + 1):
        rows.append(M[2])                                  # coefficient of z^(n-j) in adj
        M = Phi @ M + den[j] * np.eye(n)
    return np.array(rows)


def _velocity_response(t3: float, period_s: float, velocity: np.ndarray) -> np.ndarray:
    """Response of ``T3 / (1 + T3 s)`` to the rod velocity (linear between samples: the
    first-order hold, trapezoid-like)."""
    pole = math.exp(-period_s / t3)
    gain = t3 * (1.0 - pole)
    # First-order hold on a first-order lag: y[k+1] = p y[k] + b0 v[k+1] + b1 v[k]
    b0 = t3 - t3 * t3 * (1.0 - pole) / period_s
    b1 = gain - b0
    return lfilter([b0, b1], [1.0, -pole], velocity - velocity[0]) + t3 * velocity[0]


@dataclass(frozen=True)
class _Projection:
    theta: np.ndarray      # T1, T2, T3, Td
    linear: np.ndarray     # g' = a kq T3 / C = a kq / ct, h' = a^2 / C, offset
    basis: np.ndarray
    predicted: np.ndarray


def _project(theta: np.ndarray, data: ForceExperiment, use: slice,
             with_velocity: bool) -> _Projection:
    period = data.period_s
    y_i = _current_response(theta[:3], theta[3], period, data.current_a)
    columns = [y_i]
    if with_velocity:
        columns.append(-_velocity_response(theta[2], period, data.velocity_m_s))
    columns.append(np.ones(len(y_i)))
    basis = np.column_stack(columns)[use]
    coefficients, *_ = np.linalg.lstsq(basis, data.force_n[use], rcond=None)
    if not with_velocity:
        coefficients = np.array([coefficients[0], math.nan, coefficients[1]])
    return _Projection(theta, coefficients, basis, basis @ coefficients[np.isfinite(
        coefficients)])


@dataclass(frozen=True)
class ForceModelFit(JudgedFit):
    """Result of :func:`identify_force_model`; SI units, names as ConradJensenParameters."""

    valve_time_constant_1_s: float
    valve_time_constant_2_s: float
    pressure_time_constant_s: float
    dead_time_s: float
    flow_gain_m3_per_s_a: float          # kq at the working point (NaN: rod held)
    total_leakage_m3_per_s_pa: float     # ct (NaN: rod held)
    capacitance_m3_per_pa: float         # C = Vt / (4 beta) (NaN: rod held)
    flow_gain_per_capacitance: float     # kq / C [Pa/(A s)], identifiable with the rod held
    force_gain_n_per_a: float            # static current-to-force gain a kq / ct [N/A]
    stderr: dict                         # name -> standard error (same names, incl. sum)
    working_force_n: float
    piston_area_m2: float
    supply_pressure_pa: float
    flow_gain_coefficient: float         # kq / sqrt(ps - F0 / a) (NaN: rod held)
    residual_rms_n: float
    explained_variance: float
    success: bool
    message: str
    function_evaluations: int
    time_s: np.ndarray = field(repr=False)
    measured_n: np.ndarray = field(repr=False)
    fitted_n: np.ndarray = field(repr=False)
    current_a: np.ndarray = field(repr=False)
    compute_time_s: float = 0.0
    source: str = ''
    quality: FitQuality | None = field(default=None, repr=False)
    correlation: np.ndarray | None = field(default=None, repr=False)  # of the 7 parameters

    @property
    def valve_time_constant_sum_s(self) -> float:
        return self.valve_time_constant_1_s + self.valve_time_constant_2_s

    @property
    def residuals_n(self) -> np.ndarray:
        return self.measured_n - self.fitted_n

    @property
    def sample_count(self) -> int:
        return len(self.time_s)

    @property
    def velocity_identified(self) -> bool:
        return math.isfinite(self.capacitance_m3_per_pa)

    def as_dict(self) -> dict:
        names = ('valve_time_constant_1_s', 'valve_time_constant_2_s',
                 'pressure_time_constant_s', 'dead_time_s', 'flow_gain_m3_per_s_a',
                 'total_leakage_m3_per_s_pa', 'capacitance_m3_per_pa',
                 'flow_gain_per_capacitance', 'force_gain_n_per_a', 'working_force_n',
                 'piston_area_m2', 'supply_pressure_pa', 'flow_gain_coefficient',
                 'residual_rms_n', 'explained_variance', 'success', 'message',
                 'function_evaluations', 'compute_time_s', 'source')
        result = {name: _plain(getattr(self, name)) for name in names}
        result['valve_time_constant_sum_s'] = self.valve_time_constant_sum_s
        result['stderr'] = {k: _plain(v) for k, v in self.stderr.items()}
        result['sample_count'] = self.sample_count
        result['verdict'] = self.verdict
        result['quality'] = self.quality.as_dict() if self.quality is not None else None
        result['not_identified'] = {
            'viscous_friction_n_s_per_m': 'under 1 % of the pressure force of the same rod '
                                          'motion, in phase with it below 1/T3',
            'moving_mass_kg': 'm d2v/dt2 is about 1 N',
            'bulk_modulus_pa and total volume': 'only their ratio, C = Vt / (4 beta)'}
        return result

    def frequency_response(self, points: int = 256):
        """Empirical current-to-force response (Welch H1 estimate) and the model's.

        Returns ``(frequency_hz, measured, model, coherence)`` (complex arrays), both with the
        identified delay. Under feedback the H1 estimate is unbiased here only because the
        force is noise-free; on a rig read it where the coherence is high.
        """
        period = float(np.median(np.diff(self.time_s)))
        rate = 1.0 / period
        u = self.current_a - self.current_a.mean()
        y = self.measured_n - self.measured_n.mean()
        segment = min(points * 2, len(u))
        frequency, p_uy = csd(u, y, fs=rate, nperseg=segment)
        _, p_uu = welch(u, fs=rate, nperseg=segment)
        _, p_yy = welch(y, fs=rate, nperseg=segment)
        with np.errstate(divide='ignore', invalid='ignore'):
            measured = p_uy / p_uu
            coherence = np.abs(p_uy) ** 2 / (p_uu * p_yy)
        s = 2j * math.pi * frequency
        model = (self.force_gain_n_per_a * np.exp(-s * self.dead_time_s)
                 / ((1 + self.valve_time_constant_1_s * s) * (1 + self.valve_time_constant_2_s
                                                               * s)
                    * (1 + self.pressure_time_constant_s * s)))
        return frequency, measured, model, coherence


def _plain(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return value


def identify_force_model(data: ForceExperiment, piston_area_m2: float,
                         supply_pressure_pa: float, burn_in_s: float = 0.1,
                         initial_guess: tuple[float, float, float, float] = (5e-3, 1e-3,
                                                                             1e-2, 1e-3),
                         max_function_evaluations: int = 400) -> ForceModelFit:
    """Fit the linear model to ``data``; see the module notes.

    Parameters
    ----------
    data : ForceExperiment
    piston_area_m2, supply_pressure_pa : float
        Given (not identified): ``a`` turns ``h = a^2 / C`` into ``C``; ``ps`` turns ``kq``
        at the working force into the paper's flow-gain coefficient.
    burn_in_s : float
        Start of the residuals after the window's start (the model's filters start at rest).
    initial_guess : (T1, T2, T3, Td)
        Start of the search [s]; the default is of the order of the paper's.

    Raises
    ------
    InsufficientExcitationError
        If the current or the force hardly varies.
    IdentificationError
        For bad arguments, or a fit with no positive gain.
    """
    for name, value in (('piston_area_m2', piston_area_m2),
                        ('supply_pressure_pa', supply_pressure_pa)):
        if not (math.isfinite(value) and value > 0.0):
            raise IdentificationError(f'{name} must be a finite positive number, got {value!r}')
    started = time.perf_counter()
    period = data.period_s
    first = int(round(burn_in_s / period))
    if len(data.time_s) - first < _MIN_SAMPLES:
        raise IdentificationError(f'too short a record: {data.duration_s:.3g} s with a '
                                  f'{burn_in_s:g} s burn-in')
    use = slice(first, None)
    force = data.force_n[use]
    current_span = float(np.ptp(data.current_a))
    force_spread = float(np.std(force))
    if current_span < 1e-7 or force_spread < 2.0 * FORCE_RESOLUTION_N:
        raise InsufficientExcitationError(
            f'no excitation in {data.source or "the record"}: the valve current varies by '
            f'{current_span * 1e3:.3g} mA and the force by {force_spread:.3g} N rms (run the '
            f'force excitation, or pick the window where it ran)')
    # The rod velocity helps only if the rod moved enough to matter (>= 1 mm/s rms).
    with_velocity = float(np.std(data.velocity_m_s[use])) > 1e-3
    lower = np.array([1e-5, 1e-5, 1e-4, 0.0])
    upper = np.array([0.2, 0.2, 1.0, 0.02])

    def residual(z):
        theta = np.concatenate([np.exp(z[:3]), [z[3]]])
        return _project(theta, data, use, with_velocity).predicted - force

    z0 = np.concatenate([np.log(initial_guess[:3]), [initial_guess[3]]])
    z_lower = np.concatenate([np.log(lower[:3]), [lower[3]]])
    z_upper = np.concatenate([np.log(upper[:3]), [upper[3]]])
    z0 = np.clip(z0, z_lower + 1e-9, z_upper - 1e-9)
    # The force scale makes the residual; the delay's step (1e-4 s) matches its size.
    result = least_squares(residual, z0, bounds=(z_lower, z_upper), method='trf',
                           x_scale=np.array([1.0, 1.0, 1.0, 1e-3]),
                           diff_step=np.array([1e-4, 1e-4, 1e-4, 1e-3]),
                           max_nfev=max_function_evaluations)
    theta = np.concatenate([np.exp(result.x[:3]), [result.x[3]]])
    if theta[1] > theta[0]:                                # T1 is the slower lag
        theta[[0, 1]] = theta[[1, 0]]
    projection = _project(theta, data, use, with_velocity)
    g_prime, h_prime, offset = projection.linear
    t3 = theta[2]
    if not g_prime > 0.0:
        raise IdentificationError(f'the fit gives no positive current-to-force gain '
                                  f'({g_prime:.3g} N/A): is the valve connected the right way?')
    fitted = projection.predicted
    residuals = force - fitted
    # Full covariance of (T1, T2, T3, Td, g', [h'], offset) by a numerical Jacobian.
    p_full = np.concatenate([theta, projection.linear[np.isfinite(projection.linear)]])

    def model_of(p):
        proj = _project(p[:4], data, use, with_velocity)
        return proj.basis @ p[4:]

    jac = np.empty((len(force), len(p_full)))
    for j, value in enumerate(p_full):
        step = 1e-6 * max(abs(value), 1e-9)
        plus, minus = p_full.copy(), p_full.copy()
        plus[j] += step
        minus[j] -= step
        jac[:, j] = (model_of(plus) - model_of(minus)) / (2 * step)
    dof = max(1, len(force) - len(p_full))
    ssr = float(residuals @ residuals)
    try:
        covariance = np.linalg.pinv(jac.T @ jac) * ssr / dof
    except np.linalg.LinAlgError:
        covariance = np.full((len(p_full), len(p_full)), np.nan)
    sd = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    with np.errstate(divide='ignore', invalid='ignore'):
        correlation = covariance / np.outer(sd, sd)
    area = float(piston_area_m2)
    working_force = float(np.mean(force))
    # g' = a kq T3 / C: force per current at DC = a kq / ct. h' = a^2 / C.
    static_gain = g_prime
    stderr = {'valve_time_constant_1_s': sd[0], 'valve_time_constant_2_s': sd[1],
              'pressure_time_constant_s': sd[2], 'dead_time_s': sd[3],
              'valve_time_constant_sum_s': math.sqrt(max(0.0, covariance[0, 0]
                                                         + covariance[1, 1]
                                                         + 2 * covariance[0, 1])),
              'force_gain_n_per_a': sd[4]}
    kq_per_c = g_prime / (area * t3)
    # delta method for kq / C = g' / (a T3)
    grad = np.zeros(len(p_full))
    grad[4], grad[2] = 1.0 / (area * t3), -g_prime / (area * t3 * t3)
    stderr['flow_gain_per_capacitance'] = math.sqrt(max(0.0, grad @ covariance @ grad))
    kq = ct = capacitance = coefficient = math.nan
    for name in ('flow_gain_m3_per_s_a', 'total_leakage_m3_per_s_pa', 'capacitance_m3_per_pa',
                 'flow_gain_coefficient'):
        stderr[name] = math.nan
    if with_velocity:
        if not h_prime > 0.0:
            raise IdentificationError(f'the rod velocity gives no positive capacitance term '
                                      f'({h_prime:.3g}): is the velocity sign right?')
        capacitance = area * area / h_prime
        kq = g_prime * area / (h_prime * t3)
        ct = capacitance / t3
        drop = supply_pressure_pa - working_force / area
        coefficient = kq / math.sqrt(drop) if drop > 0.0 else math.nan
        derived = {  # gradients with respect to (T3, g', h') at indices 2, 4, 5
            'capacitance_m3_per_pa': (capacitance, {5: -capacitance / h_prime}),
            'flow_gain_m3_per_s_a': (kq, {2: -kq / t3, 4: kq / g_prime, 5: -kq / h_prime}),
            'total_leakage_m3_per_s_pa': (ct, {2: -ct / t3, 5: -ct / h_prime}),
        }
        for name, (_value, parts) in derived.items():
            grad = np.zeros(len(p_full))
            for index, part in parts.items():
                grad[index] = part
            stderr[name] = math.sqrt(max(0.0, grad @ covariance @ grad))
        if math.isfinite(coefficient):
            stderr['flow_gain_coefficient'] = stderr['flow_gain_m3_per_s_a'] / math.sqrt(drop)
    variance = float(np.var(force))
    explained = 1.0 - float(np.var(residuals)) / variance if variance > 0 else 0.0
    quality = assess_fit(data.time_s[use], force, residuals, covariance=None,
                         max_residual_to_noise=MAX_RESIDUAL_TO_FLOOR,
                         block_s=WHITENESS_BLOCK_S, significance=WHITENESS_SIGNIFICANCE,
                         noise_floor=FORCE_RESOLUTION_N,
                         unit=('N', 1.0), model_name='the linear force model',
                         negligible_residual=1e-6)
    if quality.adequate and explained < MIN_EXPLAINED_VARIANCE:
        quality = dataclasses.replace(
            quality, adequate=False, verdict='inadequate',
            reason=f'the model explains {100 * explained:.1f} % of the force variance '
                   f'(limit {100 * MIN_EXPLAINED_VARIANCE:g} %)')
    elif quality.adequate:
        quality = dataclasses.replace(
            quality, reason=f'{quality.reason}; explains {100 * explained:.2f} % of the force '
                            f'variance')
    return ForceModelFit(
        valve_time_constant_1_s=float(theta[0]), valve_time_constant_2_s=float(theta[1]),
        pressure_time_constant_s=float(t3), dead_time_s=float(theta[3]),
        flow_gain_m3_per_s_a=kq, total_leakage_m3_per_s_pa=ct,
        capacitance_m3_per_pa=capacitance, flow_gain_per_capacitance=kq_per_c,
        force_gain_n_per_a=float(static_gain), stderr={k: float(v) for k, v in stderr.items()},
        working_force_n=working_force, piston_area_m2=area,
        supply_pressure_pa=float(supply_pressure_pa), flow_gain_coefficient=coefficient,
        residual_rms_n=math.sqrt(ssr / len(force)), explained_variance=explained,
        success=bool(result.success), message=str(result.message),
        function_evaluations=int(result.nfev), time_s=data.time_s[use], measured_n=force,
        fitted_n=fitted, current_a=data.current_a[use],
        compute_time_s=time.perf_counter() - started, source=data.source, quality=quality,
        correlation=correlation)


def simulate_force_model(params: ConradJensenParameters, time_s: np.ndarray,
                         current_a: np.ndarray, velocity_m_s: np.ndarray,
                         dead_time_s: float = 0.0, working_force_n: float = 500.0,
                         current_offset_a: float | None = None) -> np.ndarray:
    """The linear model's force [N] for a held current and a rod velocity (for tests).

    Incremental about the working point: ``working_force_n`` at ``current_offset_a``
    (default: the current that holds it, ``F0 ct / (a kq)``).
    """
    period = float(np.median(np.diff(time_s)))
    area = params.piston_area_m2
    kq = params.flow_gain_at(working_force_n / area)
    ct = params.total_leakage_m3_per_s_pa
    t3 = params.pressure_time_constant_s
    capacitance = ct * t3
    static_gain = area * kq / ct
    offset = working_force_n * ct / (area * kq) if current_offset_a is None else current_offset_a
    lags = np.array([params.valve_time_constant_1_s, params.valve_time_constant_2_s, t3])
    y_i = _current_response(lags, dead_time_s, period, np.asarray(current_a) - offset)
    y_v = _velocity_response(t3, period, np.asarray(velocity_m_s, dtype=float))
    return working_force_n + static_gain * y_i - area * area / capacitance * y_v


def design_parameters(fit: ForceModelFit,
                      base: ConradJensenParameters | None = None) -> ConradJensenParameters:
    """The paper's parameter set with the identified values in place (for the design).

    ``T1, T2, T3``, ``ct`` and the flow-gain coefficient from the fit; the piston area and the
    supply pressure the fit was given. With the rod held (no ``C``), ``ct`` keeps ``base``'s
    value and the coefficient is scaled so that ``kq / C`` is the identified one (what the
    state-feedback designs need; the feed-forward gain is then only as good as ``base``'s C).
    """
    base = base or ConradJensenParameters()
    replaced = {'valve_time_constant_1_s': fit.valve_time_constant_1_s,
                'valve_time_constant_2_s': fit.valve_time_constant_2_s,
                'pressure_time_constant_s': fit.pressure_time_constant_s,
                'piston_area_m2': fit.piston_area_m2,
                'supply_pressure_pa': fit.supply_pressure_pa}
    drop = fit.supply_pressure_pa - fit.working_force_n / fit.piston_area_m2
    if fit.velocity_identified:
        replaced['total_leakage_m3_per_s_pa'] = fit.total_leakage_m3_per_s_pa
        replaced['flow_gain_coefficient'] = fit.flow_gain_coefficient
    else:
        capacitance = base.total_leakage_m3_per_s_pa * fit.pressure_time_constant_s
        replaced['flow_gain_coefficient'] = (fit.flow_gain_per_capacitance * capacitance
                                             / math.sqrt(drop))
    return dataclasses.replace(base, **replaced)


def controller_parameters(fit: ForceModelFit,
                          base: ConradJensenParameters | None = None) -> dict[str, float]:
    """The ``force_controller`` parameters that make it design from ``fit``
    (:func:`design_parameters`), to set together (``set_parameters_atomically``)."""
    params = design_parameters(fit, base)
    return {name: float(getattr(params, field))
            for name, field in DESIGN_MODEL_FIELDS.items()}
