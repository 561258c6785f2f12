"""How well a fit explains its data: the judgement every identification here shares (ROS-free).

A fit's residuals are judged against the sensor's own noise (:func:`assess_fit`,
:class:`FitQuality`; :class:`JudgedFit` gives a fit result its ``adequate`` and ``verdict``):

- *residual vs noise floor*: the noise floor is estimated from the samples alone
  (:func:`estimate_noise_floor`: each sample against the straight line through its two
  neighbours - the motion, smooth on the scale of two update intervals, cancels; white noise
  does not), independent of any model. The residual RMS may be at most
  :data:`MAX_RESIDUAL_TO_NOISE` times it;
- *whiteness*: the Ljung-Box statistic of the residuals' means over blocks of
  :data:`WHITENESS_BLOCK_S` (first :data:`WHITENESS_LAGS` lags), at significance
  :data:`WHITENESS_SIGNIFICANCE`; block means average out a sensor's vibration and white
  noise, while what a model misses at the excitation's periods of seconds stays, correlated
  from block to block.

The crane's minimal and extended models (:mod:`.minimal_model`, :mod:`.extended_model`) and the
force actuator's (:mod:`.force_model`) are all judged so; why the thresholds are what they
are: :mod:`.minimal_model`'s notes and docs/hydraulic_identification.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

__all__ = ['IdentificationError', 'InsufficientExcitationError', 'FitQuality', 'JudgedFit',
           'assess_fit', 'estimate_noise_floor', 'MAX_RESIDUAL_TO_NOISE', 'WHITENESS_BLOCK_S',
           'WHITENESS_LAGS', 'WHITENESS_SIGNIFICANCE']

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
    """How well a model explains the data (see the module notes).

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
