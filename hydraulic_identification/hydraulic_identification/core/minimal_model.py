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
* every fit is judged (:class:`FitQuality`, :func:`assess_fit`): is what the model leaves
  unexplained only the encoder's noise? Two checks, both of which an adequate fit passes:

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
from scipy.stats import chi2

__all__ = ['FitQuality', 'IdentificationData', 'IdentificationError', 'JudgedFit',
           'InsufficientExcitationError', 'MinimalModelFit', 'assess_fit',
           'estimate_noise_floor', 'identify_minimal_model', 'simulate_minimal_model',
           'dead_zone_array', 'segment_by_command_gaps', 'MAX_DEAD_TIME_S', 'PARAMETER_NAMES',
           'MAX_RESIDUAL_TO_NOISE', 'WHITENESS_BLOCK_S', 'WHITENESS_LAGS',
           'WHITENESS_SIGNIFICANCE']

MAX_DEAD_TIME_S = 1.0          # upper bound of Td [s] (the 0 <= Td < 1 s)
MAX_DEAD_ZONE_WIDTH = 2.0      # W < 2: a wider band would swallow the whole input range
PARAMETER_NAMES = ('gain', 'dead_time_s', 'dead_zone_width', 'initial_stroke_m')
_MIN_GAIN = 1e-9               # K > 0 as a closed bound [m/s]
_BOUND_MARGIN = 1e-6           # keeps the start strictly inside the bounds
_MIN_EXPLAINED_VARIANCE = 0.5  # below: the stroke does not follow the input at all

# Adequacy thresholds, chosen on the default crane_joint (white noise 0.2 mm, 4 Hz vibration
# 0.3 mm amplitude; figures in docs/hydraulic_identification.md): its fits give a ratio of
# 1.40-1.46 (the vibration's 0.21 mm RMS on top of the white 0.20 mm) and Ljung-Box p-values
# of 0.06-0.92; a +-5 % direction-dependent gain gives a ratio of 17-34 and p < 1e-150.
MAX_RESIDUAL_TO_NOISE = 2.0    # residual RMS / noise floor
WHITENESS_BLOCK_S = 0.25       # one period of the 4 Hz vibration; excitation periods are 5-10 s
WHITENESS_LAGS = 10            # lags of the block means in the Ljung-Box statistic (2.5 s)
WHITENESS_SIGNIFICANCE = 0.01  # reject whiteness below this p-value
_NEGLIGIBLE_RESIDUAL_M = 1e-6  # a residual RMS below this is rounding, not a model error


class IdentificationError(ValueError):
    """The data cannot give a minimal model; the message says why and what to do."""


class InsufficientExcitationError(IdentificationError):
    """The input never (or hardly) leaves the dead zone, so the stroke does not follow it."""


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


def estimate_noise_floor(sample_time_s: np.ndarray, stroke_m: np.ndarray,
                         segment: np.ndarray | None = None) -> float:
    """Standard deviation of the encoder's white noise, from the samples alone [m].

    Each sample is compared with the straight line through its two neighbours (the
    interpolation weights follow the irregular update times); for independent noise of
    standard deviation sigma that difference has standard deviation
    ``sigma sqrt(1 + w1^2 + w2^2)``. The scale is the median absolute deviation (times
    1.4826), so the few samples at a kink of the motion (a dead-zone edge, a stick) do not
    count. Motion that is smooth on the scale of two update intervals cancels, so does a
    vibration much slower than the update rate (it stays in the residuals, not here).
    """
    t = np.asarray(sample_time_s, dtype=float)
    x = np.asarray(stroke_m, dtype=float)
    if len(t) < 3:
        return math.nan
    same = np.ones(len(t) - 2, dtype=bool)
    if segment is not None:
        segment = np.asarray(segment)
        same = (segment[:-2] == segment[1:-1]) & (segment[1:-1] == segment[2:])
    later = (t[1:-1] - t[:-2]) / (t[2:] - t[:-2])
    earlier = 1.0 - later
    difference = (x[1:-1] - (earlier * x[:-2] + later * x[2:])) \
        / np.sqrt(1.0 + earlier ** 2 + later ** 2)
    difference = difference[same]
    if len(difference) == 0:
        return math.nan
    return float(1.4826 * np.median(np.abs(difference - np.median(difference))))


def _block_means(sample_time_s: np.ndarray, values: np.ndarray, segment: np.ndarray,
                 block_s: float) -> np.ndarray:
    """Means of ``values`` over consecutive blocks of ``block_s`` (never across segments)."""
    first = np.concatenate([[True], np.diff(segment) > 0])
    start_s = sample_time_s[first][segment]
    block = np.floor((sample_time_s - start_s) / block_s).astype(np.int64)
    _keys, index = np.unique(np.column_stack([segment, block]), axis=0, return_inverse=True)
    index = index.ravel()
    return np.bincount(index, values) / np.bincount(index)


def _autocorrelation(values: np.ndarray, lags: int) -> np.ndarray:
    """Normalised autocorrelation ``r_k = sum e_t e_{t+k} / sum e_t^2``, k = 1 .. lags."""
    centred = values - values.mean()
    energy = float(centred @ centred)
    if energy == 0.0:
        return np.zeros(lags)
    return np.array([float(centred[:-k] @ centred[k:]) / energy for k in range(1, lags + 1)])


@dataclass(frozen=True)
class FitQuality:
    """How well the minimal model explains the data (see the module notes).

    Attributes
    ----------
    noise_floor_m : float
        White-noise standard deviation of the encoder, estimated from the samples alone [m].
    residual_rms_m : float
        RMS of measured - model stroke [m].
    residual_to_noise_ratio : float
        ``residual_rms_m / noise_floor_m`` [1].
    sample_autocorrelation : ndarray, shape (5,)
        Normalised autocorrelation of the raw residuals at lags 1..5 samples (informative: the
        vibration keeps it near 0.5 on any fit; ``2 / sqrt(n)`` would be white).
    block_s : float
        Block length of the means the whiteness test uses [s].
    block_count : int
    block_autocorrelation : ndarray, shape (whiteness_lags,)
        Normalised autocorrelation of the block means at lags 1.. (white: ``|r_k| < 2 /
        sqrt(block_count)``).
    whiteness_lags : int
        Lags in the Ljung-Box statistic (0: too few blocks to test).
    ljung_box_q : float
        ``Q = n (n + 2) sum r_k^2 / (n - k)`` of the block means [1].
    ljung_box_p_value : float
        ``P(chi^2(whiteness_lags) > Q)``; NaN when not tested.
    parameter_correlation : ndarray, shape (3, 3)
        Correlations of K, Td, W from the covariance at the solution (the extended model's:
        shape (5, 5), K+, K-, Td, W+, W-).
    adequate : bool
    verdict : str
        ``'adequate'`` or ``'inadequate'``.
    reason : str
        The figures behind the verdict.
    """

    noise_floor_m: float
    residual_rms_m: float
    residual_to_noise_ratio: float
    sample_autocorrelation: np.ndarray
    block_s: float
    block_count: int
    block_autocorrelation: np.ndarray
    whiteness_lags: int
    ljung_box_q: float
    ljung_box_p_value: float
    parameter_correlation: np.ndarray
    adequate: bool
    verdict: str
    reason: str

    def as_dict(self) -> dict:
        return {
            'noise_floor_m': self.noise_floor_m, 'residual_rms_m': self.residual_rms_m,
            'residual_to_noise_ratio': self.residual_to_noise_ratio,
            'sample_autocorrelation': self.sample_autocorrelation.tolist(),
            'block_s': self.block_s, 'block_count': self.block_count,
            'block_autocorrelation': self.block_autocorrelation.tolist(),
            'whiteness_lags': self.whiteness_lags, 'ljung_box_q': self.ljung_box_q,
            'ljung_box_p_value': self.ljung_box_p_value,
            'parameter_correlation': self.parameter_correlation.tolist(),
            'adequate': self.adequate, 'verdict': self.verdict, 'reason': self.reason,
        }


def assess_fit(sample_time_s: np.ndarray, measured_m: np.ndarray, residuals_m: np.ndarray,
               segment: np.ndarray | None = None, covariance: np.ndarray | None = None,
               max_residual_to_noise: float = MAX_RESIDUAL_TO_NOISE,
               block_s: float = WHITENESS_BLOCK_S, lags: int = WHITENESS_LAGS,
               significance: float = WHITENESS_SIGNIFICANCE, noise_floor: float = 0.0,
               unit: tuple[str, float] = ('mm', 1e3), parameter_count: int = 3,
               model: str = 'minimal', model_name: str | None = None,
               negligible_residual: float = _NEGLIGIBLE_RESIDUAL_M) -> FitQuality:
    """Judge a fit by its residuals: noise floor, residual ratio, whiteness, correlations.

    Parameters
    ----------
    sample_time_s, measured_m, residuals_m : ndarray, shape (n,)
        Encoder times [s], values [m] and measured - model [m].
    segment : ndarray of int, shape (n,), optional
        Segments of the samples (see :class:`IdentificationData`).
    covariance : ndarray, shape (p, p), optional
        Of the parameters, K, Td, W first (NaN correlations without it).
    max_residual_to_noise, block_s, lags, significance
        Thresholds (module constants by default; see the module notes).
    noise_floor : float
        Least noise floor (a sensor's resolution, in the unit of ``measured_m``): the floor is
        the larger of it and the estimate (a noise-free record would have a floor of ~0).
    unit : (name, scale)
        How the reason prints the values (``value * scale`` then the name).
    parameter_count : int
        How many leading parameters of ``covariance`` the correlations cover (3: K, Td, W;
        the extended model's 5: K+, K-, Td, W+, W-).
    model : str
        The crane model's name in the reason (``'minimal'``, ``'extended'``).
    model_name, negligible_residual
        For the reason: the model's full name (default ``f'the {model} model'``); a residual
        RMS at or below ``negligible_residual`` is rounding.
    """
    t = np.asarray(sample_time_s, dtype=float)
    residuals = np.asarray(residuals_m, dtype=float)
    segment = np.zeros(len(t), dtype=np.int64) if segment is None else np.asarray(segment)
    floor = estimate_noise_floor(t, measured_m, segment)
    if noise_floor > 0.0:
        floor = max(floor, noise_floor) if math.isfinite(floor) else noise_floor
    unit_name, unit_scale = unit
    rms = float(math.sqrt(np.mean(residuals ** 2)))
    ratio = rms / floor if floor > 0.0 else (0.0 if rms == 0.0 else math.inf)
    means = _block_means(t, residuals, segment, block_s)
    count = len(means)
    used_lags = min(lags, count // 4)
    if used_lags >= 2:
        block_r = _autocorrelation(means, used_lags)
        k = np.arange(1, used_lags + 1)
        q = float(count * (count + 2) * np.sum(block_r ** 2 / (count - k)))
        p_value = float(chi2.sf(q, used_lags))
    else:
        used_lags, block_r, q, p_value = 0, np.zeros(0), math.nan, math.nan
    p = parameter_count
    correlation = np.full((p, p), np.nan)
    if covariance is not None and np.all(np.isfinite(covariance[:p, :p])):
        scale = np.sqrt(np.clip(np.diag(covariance)[:p], 0.0, None))
        with np.errstate(divide='ignore', invalid='ignore'):
            correlation = covariance[:p, :p] / np.outer(scale, scale)
    sample_r = _autocorrelation(residuals, 5) if len(residuals) > 5 else np.zeros(0)

    ratio_text = (f'residual RMS {rms * unit_scale:.3g} {unit_name} = {ratio:.3g} x the noise '
                  f'floor {floor * unit_scale:.3g} {unit_name} (limit {max_residual_to_noise:g})')
    white_text = (f'Ljung-Box Q = {q:.3g} over {used_lags} lags of {block_s:g} s residual '
                  f'means, p = {p_value:.2g} (limit {significance:g})' if used_lags else
                  f'whiteness not tested ({count} blocks of {block_s:g} s)')
    if rms <= negligible_residual:
        adequate, reason = True, (f'residual RMS {rms * unit_scale:.2g} {unit_name}: exact up '
                                  f'to rounding')
    else:
        problems = []
        if not ratio <= max_residual_to_noise:
            problems.append(ratio_text)
        if used_lags and not p_value >= significance:
            problems.append('residuals not white: ' + white_text)
        adequate = not problems
        name = model_name or f'the {model} model'
        reason = ('; '.join(problems) + f': {name} does not explain the data'
                  if problems else f'{ratio_text}; {white_text}')
    return FitQuality(
        noise_floor_m=floor, residual_rms_m=rms, residual_to_noise_ratio=ratio,
        sample_autocorrelation=sample_r, block_s=block_s, block_count=count,
        block_autocorrelation=block_r, whiteness_lags=used_lags, ljung_box_q=q,
        ljung_box_p_value=p_value, parameter_correlation=correlation, adequate=adequate,
        verdict='adequate' if adequate else 'inadequate', reason=reason)


class JudgedFit:
    """``adequate`` and ``verdict`` of a fit result from its ``quality`` (:class:`FitQuality`
    or None: not assessed); shared by the crane's and the force actuator's fit results."""

    @property
    def adequate(self) -> bool:
        return bool(self.quality is not None and self.quality.adequate)

    @property
    def verdict(self) -> str:
        return self.quality.verdict if self.quality is not None else 'not assessed'


@dataclass(frozen=True)
class MinimalModelFit(JudgedFit):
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

    @property
    def residuals_m(self) -> np.ndarray:
        return self.measured_m - self.fitted_m

    @property
    def sample_count(self) -> int:
        return len(self.sample_time_s)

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
    span = upper[:3] - lower[:3]
    guess[:3] = np.clip(guess[:3], lower[:3] + _BOUND_MARGIN * np.minimum(span, 1.0),
                        upper[:3] - _BOUND_MARGIN * np.minimum(span, 1.0))
    stroke = data.stroke_m
    history: list[np.ndarray] = []
    cache: dict = {}

    def evaluate(theta: np.ndarray):
        key = theta.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = _model(data, theta)
        return cache[key]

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
    try:
        covariance = np.linalg.inv(jac.T @ jac) * ssr / dof
        stderr = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    except np.linalg.LinAlgError:
        covariance = None
        stderr = np.full(parameter_count, np.nan)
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
