"""Identification of the minimal model ``x_hat = (K / s) exp(-Td s) Phi(u)`` (ROS-free).

The loader-crane paper [1]_ (§IV) fits gain ``K``, dead time
``Td`` and dead-zone width ``W`` to measured ``(t, u, x)`` of an open-loop sinusoidal
experiment by Levenberg-Marquardt. This module does that:

* the input is piecewise constant between command times (zero-order hold, as the valve sees
  it); its dead-zone output ``Phi(u)`` (eq. (1)) is integrated *exactly*, so the model stroke
  at any instant is ``x0 + K [C(t - Td) - C(t_ref - Td)]`` with ``C`` the running integral of
  ``Phi(u)`` - piecewise linear, evaluated by linear interpolation. The dead time is a
  continuous parameter, not a whole number of samples.
* the stroke samples are taken at the encoder's own update times (``stroke_stamp``), not
  at the 1 kHz publish times: the encoder holds its value for 6-12 ms, and fitting the held
  value at the publish time would add an average 4.5 ms of false dead time.
* the unknowns are ``K, Td, W`` and the stroke ``x0`` at the first sample (a nuisance
  parameter; one per segment when a recording gap leaves the input unknown for a while).
  The Jacobian is analytic: ``dx/dK = C(t - Td) - C(t_ref - Td)``,
  ``dx/dTd = -K [Phi(u(t - Td)) - Phi(u(t_ref - Td))]``, ``dx/dW = K [D(t - Td) - D(t_ref - Td)]``
  with ``D`` the running integral of ``dPhi/dW = -sign(u)/2`` outside the band, ``dx/dx0 = 1``.
* bounds ``K > 0``, ``0 <= Td < 1 s``, ``0 <= W < min(2, 2 max|u|)``. ``method='trf'``
  (default) is scipy's trust-region reflective least squares, which honours bounds and reduces
  to a Levenberg-Marquardt-like step inside them; ``method='lm'`` is MINPACK's
  Levenberg-Marquardt proper, which takes no bounds, so it runs on the reparameterisation
  ``K = exp(a)``, ``Td = Td_max sigmoid(b)``, ``W = W_max sigmoid(c)``.
* initial guess from the data: the best point of a coarse grid over ``(Td, W)``, with ``K``
  and ``x0`` solved by linear least squares at each point (they enter linearly).
* standard errors from the Jacobian at the solution, ``cov = s^2 (J^T J)^-1``,
  ``s^2 = SSR / (n - 4)``. They assume independent residuals; the encoder's vibration and
  the residual dynamics make the residuals correlated, so the true uncertainty is larger.
* every fit is judged (:mod:`.fit_quality`: :class:`FitQuality`, :func:`assess_fit`): is
  what the model leaves unexplained only the encoder's noise? Two checks, both of which an
  adequate fit passes:

  - *residual vs noise floor*: the noise floor is estimated from the encoder samples alone
    (each sample against the straight line through its two neighbours: the motion, smooth on
    the 6-12 ms scale, cancels; white noise does not), independent of any model. The
    residual RMS may be at most :data:`MAX_RESIDUAL_TO_NOISE` times it: the encoder's wire
    vibration (a few Hz, slow on that scale) is in the residual but not in the floor;
  - *whiteness*: the Ljung-Box statistic of the residuals' means over blocks of
    :data:`WHITENESS_BLOCK_S` (first :data:`WHITENESS_LAGS` lags), at significance
    :data:`WHITENESS_SIGNIFICANCE`. The raw residuals are never white here (the vibration
    correlates neighbouring samples: lag-1 autocorrelation about 0.5 on a perfect model);
    a block of one vibration period averages it (and the white noise) out, while what the
    model misses - at the excitation frequency and its first harmonics, periods of seconds -
    stays, strongly correlated from block to block.

  ``success`` still means only that the optimiser converged; a converged fit the checks
  reject has ``quality.verdict == 'inadequate'`` and the reason.

References
----------
.. [1] "Minimal-model for robust control design of large-scale hydraulic machines" (HMF 2020-K4
   loader crane; authors and venue not given in our copy, see ``docs/references.md``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from hydraulic_identification.core.model_fit import (last_evaluation, parameter_covariance,
                                                     start_inside_bounds)
from hydraulic_identification.core.fit_quality import (FitQuality, IdentificationError,
                                                        InsufficientExcitationError, JudgedFit,
                                                        assess_fit)

__all__ = ['IdentificationData', 'MinimalModelFit', 'StrokeFit', 'identify_minimal_model',
           'simulate_minimal_model', 'dead_zone_array', 'segment_by_command_gaps',
           'MAX_DEAD_TIME_S', 'PARAMETER_NAMES']

MAX_DEAD_TIME_S = 1.0          # upper bound of Td [s] (the 0 <= Td < 1 s)
MAX_DEAD_ZONE_WIDTH = 2.0      # W < 2: a wider band would swallow the whole input range
PARAMETER_NAMES = ('gain', 'dead_time_s', 'dead_zone_width', 'initial_stroke_m')
_MIN_GAIN = 1e-9               # K > 0 as a closed bound [m/s]
_MIN_EXPLAINED_VARIANCE = 0.5  # below: the stroke does not follow the input at all



def dead_zone_array(u: np.ndarray, width: float) -> np.ndarray:
    """Paper eq. (1) element-wise: ``u - 0.5 W sign(u)`` for ``|u| > 0.5 W``, else 0."""
    u = np.asarray(u, dtype=float)
    half = 0.5 * width
    return np.where(u > half, u - half, np.where(u < -half, u + half, 0.0))


@dataclass(frozen=True)
class IdentificationData:
    """One experiment: the held input and the encoder samples.

    Attributes
    ----------
    command_time_s : ndarray, shape (m,)
        Times from which each input value holds [s], strictly increasing.
    command : ndarray, shape (m,)
        Normalised input ``u`` from that time until the next [1]; 0 before the first.
    sample_time_s : ndarray, shape (n,)
        Encoder update times [s], strictly increasing.
    stroke_m : ndarray, shape (n,)
        Encoder values [m].
    source : str
        Where the data came from (for reports).
    segment : ndarray of int, shape (n,), optional
        Segment of each sample, non-decreasing from 0 (default: all 0). Where the input is
        unknown for a while (a recording gap), the samples after it form a new segment with
        a stroke offset of its own: the model integrates the input only from each segment's
        first sample on.
    """

    command_time_s: np.ndarray
    command: np.ndarray
    sample_time_s: np.ndarray
    stroke_m: np.ndarray
    source: str = ''
    segment: np.ndarray | None = None

    def __post_init__(self) -> None:
        arrays = {}
        for name in ('command_time_s', 'command', 'sample_time_s', 'stroke_m'):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.ndim != 1:
                raise IdentificationError(f'{name} must be one-dimensional, got {value.shape}')
            if not np.all(np.isfinite(value)):
                raise IdentificationError(f'{name} has non-finite entries')
            arrays[name] = value
            object.__setattr__(self, name, value)
        if len(arrays['command']) != len(arrays['command_time_s']):
            raise IdentificationError('command and command_time_s differ in length')
        if len(arrays['stroke_m']) != len(arrays['sample_time_s']):
            raise IdentificationError('stroke_m and sample_time_s differ in length')
        if len(arrays['command']) < 2:
            raise IdentificationError(f'need at least 2 input values, got {len(self.command)}')
        if len(arrays['stroke_m']) < 10:
            raise IdentificationError(
                f'need at least 10 encoder samples, got {len(self.stroke_m)}')
        for name in ('command_time_s', 'sample_time_s'):
            if np.any(np.diff(arrays[name]) <= 0.0):
                raise IdentificationError(f'{name} must be strictly increasing')
        segment = (np.zeros(len(self.stroke_m), dtype=np.int64) if self.segment is None
                   else np.asarray(self.segment, dtype=np.int64))
        if segment.shape != self.stroke_m.shape or segment[0] != 0 \
                or np.any(np.diff(segment) < 0) or np.any(np.diff(segment) > 1):
            raise IdentificationError('segment must number the samples 0, 1, ... in order')
        object.__setattr__(self, 'segment', segment)

    @property
    def segment_count(self) -> int:
        return int(self.segment[-1]) + 1

    @property
    def segment_start_s(self) -> np.ndarray:
        """Time of each segment's first sample [s]."""
        first = np.concatenate([[True], np.diff(self.segment) > 0])
        return self.sample_time_s[first]

    @property
    def duration_s(self) -> float:
        return float(self.sample_time_s[-1] - self.sample_time_s[0])


class _Integrals:
    """Running integrals of ``Phi(u)`` and ``dPhi/dW`` at the command knots, for one ``W``."""

    def __init__(self, data: IdentificationData, width: float) -> None:
        knots = data.command_time_s
        # One knot beyond the last sample, so the last input's ramp is interpolated too.
        end_s = max(data.sample_time_s[-1], knots[-1]) + 1.0
        self.knots = np.append(knots, end_s)
        u = data.command
        self.phi = dead_zone_array(u, width)
        self.dphi_dw = np.where(np.abs(u) > 0.5 * width, -0.5 * np.sign(u), 0.0)
        lengths = np.diff(self.knots)
        self.c = np.concatenate([[0.0], np.cumsum(self.phi * lengths)])
        self.d = np.concatenate([[0.0], np.cumsum(self.dphi_dw * lengths)])

    def at(self, times_s: np.ndarray):
        """C, D, Phi and dPhi/dW at ``times_s`` (before the first command: all 0)."""
        c = np.interp(times_s, self.knots, self.c, left=0.0)
        d = np.interp(times_s, self.knots, self.d, left=0.0)
        index = np.searchsorted(self.knots, times_s, side='right') - 1
        inside = index >= 0
        index = np.clip(index, 0, len(self.phi) - 1)
        phi = np.where(inside, self.phi[index], 0.0)
        dphi = np.where(inside, self.dphi_dw[index], 0.0)
        return c, d, phi, dphi


def _model(data: IdentificationData, theta: np.ndarray, integrals: _Integrals | None = None):
    """Prediction and Jacobian; ``theta = [K, Td, W, x0 of each segment]``."""
    gain, dead_time_s, width = theta[:3]
    offsets = theta[3:]
    integrals = integrals or _Integrals(data, width)
    segment = data.segment
    c, d, phi, _ = integrals.at(data.sample_time_s - dead_time_s)
    c_ref, d_ref, phi_ref, _ = integrals.at(data.segment_start_s - dead_time_s)
    regressor = c - c_ref[segment]
    prediction = offsets[segment] + gain * regressor
    jacobian = np.zeros((len(data.sample_time_s), 3 + data.segment_count))
    jacobian[:, 0] = regressor
    jacobian[:, 1] = -gain * (phi - phi_ref[segment])
    jacobian[:, 2] = gain * (d - d_ref[segment])
    jacobian[np.arange(len(segment)), 3 + segment] = 1.0
    return prediction, jacobian


def segment_by_command_gaps(command_time_s: np.ndarray, sample_time_s: np.ndarray):
    """Segments of the samples around gaps in the commands (lost messages).

    A gap is a step between command times longer than 1.5 x their median. The input is unknown
    from one period after the last command before it until the first after it; samples whose
    model needs that input - those in the gap and up to :data:`MAX_DEAD_TIME_S` after it - are
    not usable, and the samples after that start a new segment.

    Returns
    -------
    segment : ndarray of int, shape (n,)
        Segment of each sample (0 up to the first gap, +1 after each).
    usable : ndarray of bool, shape (n,)
    gaps : int
        Number of gaps found.
    """
    command_time_s = np.asarray(command_time_s, dtype=float)
    sample_time_s = np.asarray(sample_time_s, dtype=float)
    segment = np.zeros(len(sample_time_s), dtype=np.int64)
    usable = np.ones(len(sample_time_s), dtype=bool)
    if len(command_time_s) < 3:
        return segment, usable, 0
    steps = np.diff(command_time_s)
    period_s = float(np.median(steps))
    gaps = np.flatnonzero(steps > 1.5 * period_s)
    for index in gaps:
        unknown_from_s = command_time_s[index] + period_s
        known_again_s = command_time_s[index + 1] + MAX_DEAD_TIME_S
        usable &= ~((sample_time_s > unknown_from_s) & (sample_time_s < known_again_s))
        segment += sample_time_s >= known_again_s
    return segment, usable, len(gaps)


def simulate_minimal_model(data: IdentificationData, gain: float, dead_time_s: float,
                           dead_zone_width: float, initial_stroke_m: float) -> np.ndarray:
    """Model stroke at ``data.sample_time_s`` [m] (``initial_stroke_m`` at the first sample).

    ``initial_stroke_m`` may be one value per segment of ``data``.
    """
    offsets = np.broadcast_to(np.asarray(initial_stroke_m, dtype=float), (data.segment_count,))
    prediction, _ = _model(data, np.concatenate([[gain, dead_time_s, dead_zone_width],
                                                  offsets]))
    return prediction


class StrokeFit(JudgedFit):
    """What every fit of the crane's stroke has beside its parameters: the encoder samples it
    was fitted to (``sample_time_s`` [s], ``measured_m``) and its simulation of them
    (``fitted_m``) [m]."""

    @property
    def residuals_m(self) -> np.ndarray:
        return self.measured_m - self.fitted_m

    @property
    def sample_count(self) -> int:
        return len(self.sample_time_s)


@dataclass(frozen=True)
class MinimalModelFit(StrokeFit):
    """Result of :func:`identify_minimal_model` (like scipy's ``OptimizeResult``).

    ``history`` has one row per iteration (the start first), columns :data:`PARAMETER_NAMES`
    (the initial stroke of the first segment).
    ``gain_stderr`` etc. are standard errors (see the module notes on what they assume).
    ``success``: the optimiser converged; ``quality``: whether the model explains the data
    (``quality.verdict``, ``'adequate'`` or ``'inadequate'``, and ``quality.reason``).
    """

    gain: float                       # K [m/s]
    dead_time_s: float                # Td [s]
    dead_zone_width: float            # W [1]
    initial_stroke_m: float           # x0 [m]
    gain_stderr: float
    dead_time_stderr_s: float
    dead_zone_width_stderr: float
    residual_rms_m: float
    iterations: int
    function_evaluations: int
    success: bool
    message: str
    method: str
    history: np.ndarray = field(repr=False)
    initial_guess: np.ndarray = field(repr=False)
    sample_time_s: np.ndarray = field(repr=False)
    measured_m: np.ndarray = field(repr=False)
    fitted_m: np.ndarray = field(repr=False)
    compute_time_s: float = 0.0       # wall time of the fit (informative only)
    source: str = ''
    segment_count: int = 1            # stretches of known input (see IdentificationData)
    quality: FitQuality | None = field(default=None, repr=False)

    def as_dict(self) -> dict:
        return {
            'gain': self.gain, 'dead_time_s': self.dead_time_s,
            'dead_zone_width': self.dead_zone_width, 'initial_stroke_m': self.initial_stroke_m,
            'gain_stderr': self.gain_stderr, 'dead_time_stderr_s': self.dead_time_stderr_s,
            'dead_zone_width_stderr': self.dead_zone_width_stderr,
            'residual_rms_m': self.residual_rms_m, 'iterations': self.iterations,
            'function_evaluations': self.function_evaluations, 'success': self.success,
            'message': self.message, 'method': self.method, 'sample_count': self.sample_count,
            'compute_time_s': self.compute_time_s, 'source': self.source,
            'segment_count': self.segment_count,
            'verdict': self.verdict,
            'quality': self.quality.as_dict() if self.quality is not None else None,
        }


def _width_limit(data: IdentificationData) -> float:
    return min(MAX_DEAD_ZONE_WIDTH, 2.0 * float(np.max(np.abs(data.command))))


def _initial_guess(data: IdentificationData) -> tuple[np.ndarray, float]:
    """Best (K, Td, W, x0...) of a coarse (Td, W) grid, K and the x0 by linear least squares.

    Returns the guess and the fraction of the stroke's variance it explains.
    """
    stroke = data.stroke_m
    segment = data.segment
    indicators = np.zeros((len(stroke), data.segment_count))
    indicators[np.arange(len(stroke)), segment] = 1.0
    means = (indicators.T @ stroke) / indicators.sum(axis=0)
    total = float(np.sum((stroke - means[segment]) ** 2))
    width_limit = _width_limit(data)
    best = (math.inf, None)
    for width in np.linspace(0.0, 0.9 * width_limit, 10):
        integrals = _Integrals(data, width)
        for dead_time_s in np.linspace(0.0, 0.5, 11):
            # Only C is needed here (the same interpolation as _Integrals.at's first output).
            c = np.interp(data.sample_time_s - dead_time_s, integrals.knots, integrals.c,
                          left=0.0)
            c_ref = np.interp(data.segment_start_s - dead_time_s, integrals.knots, integrals.c,
                              left=0.0)
            basis = np.column_stack([c - c_ref[segment], indicators])
            solution, *_ = np.linalg.lstsq(basis, stroke, rcond=None)
            if not solution[0] > 0.0:
                continue
            ssr = float(np.sum((stroke - basis @ solution) ** 2))
            if ssr < best[0]:
                best = (ssr, np.concatenate([[solution[0], dead_time_s, width], solution[1:]]))
    if best[1] is None:
        raise InsufficientExcitationError(
            'the stroke does not move with the input (no positive gain fits); check that '
            'the valve input drives this joint and leaves the dead zone')
    explained = 1.0 - best[0] / total if total > 0.0 else 0.0
    return best[1], explained


def identify_minimal_model(data: IdentificationData, method: str = 'trf',
                           initial_guess: tuple[float, float, float, float] | None = None,
                           max_function_evaluations: int = 500) -> MinimalModelFit:
    """Fit ``K, Td, W`` (and the initial stroke) of the minimal model to ``data``.

    Parameters
    ----------
    data : IdentificationData
        Held input and encoder samples.
    method : {'trf', 'lm'}
        ``trf``: bounded trust-region reflective; ``lm``: MINPACK Levenberg-Marquardt on the
        reparameterised, unbounded problem (see the module notes).
    initial_guess : (K, Td, W, x0), optional
        Start of the iteration; default: derived from the data (coarse grid).
    max_function_evaluations : int
        Cap on residual evaluations.

    Returns
    -------
    MinimalModelFit

    Raises
    ------
    InsufficientExcitationError
        If the input is zero, the stroke does not follow it, or the fit puts the whole
        input inside the dead zone.
    IdentificationError
        For malformed data or an unknown method.
    """
    if method not in ('trf', 'lm'):
        raise IdentificationError(f"method must be 'trf' or 'lm', got {method!r}")
    started = time.perf_counter()
    peak_input = float(np.max(np.abs(data.command)))
    if peak_input == 0.0:
        raise InsufficientExcitationError('the input is zero throughout: nothing to identify')
    width_limit = _width_limit(data)
    if initial_guess is None:
        guess, explained = _initial_guess(data)
        if explained < _MIN_EXPLAINED_VARIANCE:
            raise InsufficientExcitationError(
                f'the stroke does not follow the input (the best guess explains '
                f'{100 * explained:.0f} % of its variance): the input (max |u| = '
                f'{peak_input:.3g}) hardly leaves the dead zone, or the data is only noise '
                f'(excite with a larger amplitude), or the minimal model cannot describe this '
                f'joint at all (a drift the input does not explain)')
    else:
        given = np.array(initial_guess, dtype=float)
        if given.shape != (4,) or not np.all(np.isfinite(given)):
            raise IdentificationError('initial_guess must be four finite numbers (K, Td, W, x0)')
        # Later segments start from their first sample.
        first = np.concatenate([[True], np.diff(data.segment) > 0])
        guess = np.concatenate([given, data.stroke_m[first][1:]])
    parameter_count = 3 + data.segment_count
    lower = np.concatenate([[_MIN_GAIN, 0.0, 0.0], np.full(data.segment_count, -np.inf)])
    upper = np.concatenate([[np.inf, MAX_DEAD_TIME_S, width_limit],
                            np.full(data.segment_count, np.inf)])
    guess[:3] = start_inside_bounds(guess[:3], lower[:3], upper[:3])
    stroke = data.stroke_m
    history: list[np.ndarray] = []
    evaluate = last_evaluation(lambda theta: _model(data, theta))

    if method == 'trf':
        def residual(theta):
            return evaluate(theta)[0] - stroke

        def jacobian(theta):
            history.append(theta[:4].copy())  # trf evaluates J once per accepted iterate
            return evaluate(theta)[1]

        result = least_squares(residual, guess, jac=jacobian, bounds=(lower, upper),
                               method='trf', x_scale='jac', max_nfev=max_function_evaluations)
        theta = result.x
    else:
        def to_theta(z):
            return np.concatenate([[math.exp(z[0]), MAX_DEAD_TIME_S / (1.0 + math.exp(-z[1])),
                                    width_limit / (1.0 + math.exp(-z[2]))], z[3:]])

        def from_theta(theta):
            def logit(x, top):
                ratio = min(max(x / top, 1e-9), 1.0 - 1e-9)
                return math.log(ratio / (1.0 - ratio))
            return np.concatenate([[math.log(theta[0]), logit(theta[1], MAX_DEAD_TIME_S),
                                    logit(theta[2], width_limit)], theta[3:]])

        def residual(z):
            return evaluate(to_theta(z))[0] - stroke

        def jacobian(z):
            theta = to_theta(z)
            history.append(theta[:4].copy())
            chain = np.concatenate([[theta[0],
                                     theta[1] * (1.0 - theta[1] / MAX_DEAD_TIME_S),
                                     theta[2] * (1.0 - theta[2] / width_limit)],
                                    np.ones(data.segment_count)])
            return evaluate(theta)[1] * chain

        result = least_squares(residual, from_theta(guess), jac=jacobian, method='lm',
                               x_scale='jac', max_nfev=max_function_evaluations)
        theta = to_theta(result.x)
    fitted, jac = _model(data, theta)
    residuals = stroke - fitted
    dof = max(1, len(stroke) - parameter_count)
    ssr = float(residuals @ residuals)
    covariance, stderr = parameter_covariance(jac, residuals, dof)
    if theta[2] / 2.0 >= 0.99 * peak_input:
        raise InsufficientExcitationError(
            f'the fit puts the whole input inside the dead zone (W/2 = {theta[2] / 2:.3g} '
            f'>= max |u| = {peak_input:.3g}): excite with a larger amplitude')
    if not history or not np.array_equal(history[-1], theta[:4]):
        history.append(theta[:4].copy())
    quality = assess_fit(data.sample_time_s, stroke, residuals, data.segment, covariance)
    return MinimalModelFit(
        gain=float(theta[0]), dead_time_s=float(theta[1]), dead_zone_width=float(theta[2]),
        initial_stroke_m=float(theta[3]), gain_stderr=float(stderr[0]),
        dead_time_stderr_s=float(stderr[1]), dead_zone_width_stderr=float(stderr[2]),
        residual_rms_m=math.sqrt(ssr / len(stroke)), iterations=len(history) - 1,
        function_evaluations=int(result.nfev), success=bool(result.success),
        message=str(result.message), method=method,
        history=np.array(history), initial_guess=np.array(guess),
        sample_time_s=data.sample_time_s, measured_m=stroke, fitted_m=fitted,
        compute_time_s=time.perf_counter() - started, source=data.source,
        segment_count=data.segment_count, quality=quality)
