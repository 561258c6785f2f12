"""The extended crane-joint model and the choice between it and the minimal one (ROS-free).

The minimal model ``x_hat = (K / s) exp(-Td s) Phi(u)`` (:mod:`.minimal_model`) has one gain and
a symmetric dead zone. A single-rod cylinder meters the same flow into two different areas, so
it moves faster one way than the other; valve spools are often not centred exactly. The
extended model gives each direction its own gain and dead-zone edge::

    dx/dt = K+ (u(t - Td) - W+/2)   for u > W+/2          (extending, u > 0)
          = K- (u(t - Td) + W-/2)   for u < -W-/2         (retracting, u < 0)
          = 0                       in between

(with ``K+ = K-``, ``W+ = W-`` it is the minimal model). Its stroke is
``x0 + K+ [C+(t - Td) - C+(t_ref - Td)] + K- [C-(t - Td) - C-(t_ref - Td)]`` with ``C+`` and
``C-`` the running integrals of the two branches of the held input - piecewise linear, exactly
as in the minimal model, with an analytic Jacobian, fitted by ``least_squares(method='trf')``
from the minimal model's solution.

Coulomb friction is not part of it: with a flow-metering valve the friction force changes the
chamber pressure, not the velocity the valve sets, so in the input-to-stroke data it shows only
through the load-dependent gain and as a short lost motion at reversals (stiction), which a
friction parameter of this kinematic model cannot separate from ``W+``, ``W-`` and ``Td``
(their sum is what the data fix). We therefore leave it out rather than fit a number the data
do not determine.

**Choice.** :func:`identify_crane_model` fits both and keeps the minimal model when it is
adequate (the simpler model that explains the data); otherwise the one of lower BIC,
``n ln(SSR / n) + p ln n`` (``p`` parameters including the stroke offsets). BIC rather than
AIC (``2 p``): the residuals are correlated (the encoder vibration), so ``n`` overstates the
evidence; AIC's fixed penalty of 2 per parameter then picks the larger model for gains far
below the noise, BIC's ``ln n`` (about 9 for 10^4 samples) less so, and BIC is consistent
(it picks the true model as ``n`` grows). Both values are reported; each model carries its own
fit-quality verdict (:func:`~.minimal_model.assess_fit`).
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
                                                       InsufficientExcitationError,
                                                       assess_fit)
from hydraulic_identification.core.minimal_model import (MAX_DEAD_TIME_S, MAX_DEAD_ZONE_WIDTH,
                                                         IdentificationData, MinimalModelFit,
                                                         StrokeFit, identify_minimal_model)

__all__ = ['EXTENDED_PARAMETER_NAMES', 'EXTENDED_MODES', 'CRITERION', 'ExtendedModelFit',
           'CraneModelSelection', 'identify_extended_model', 'identify_crane_model',
           'simulate_extended_model', 'information_criteria']

EXTENDED_PARAMETER_NAMES = ('gain_extending', 'gain_retracting', 'dead_time_s',
                            'dead_zone_width_extending', 'dead_zone_width_retracting',
                            'initial_stroke_m')
#: When :func:`identify_crane_model` fits the extended model.
EXTENDED_MODES = ('always', 'auto', 'never')
CRITERION = 'BIC'
_MIN_GAIN = 1e-9


class _BranchIntegrals:
    """Running integrals of the two branches of the held input, for one ``(W+, W-)``."""

    def __init__(self, data: IdentificationData, width_extending: float,
                 width_retracting: float) -> None:
        end_s = max(data.sample_time_s[-1], data.command_time_s[-1]) + 1.0
        self.knots = np.append(data.command_time_s, end_s)
        u = data.command
        up = u > 0.5 * width_extending
        down = u < -0.5 * width_retracting
        self.phi_p = np.where(up, u - 0.5 * width_extending, 0.0)
        self.phi_m = np.where(down, u + 0.5 * width_retracting, 0.0)
        lengths = np.diff(self.knots)
        self.tables = np.column_stack([
            np.concatenate([[0.0], np.cumsum(values * lengths)])
            for values in (self.phi_p, self.phi_m, np.where(up, -0.5, 0.0),
                           np.where(down, 0.5, 0.0))])

    def at(self, times_s: np.ndarray):
        """``(C+, C-, D+, D-)`` as columns, and ``Phi+``, ``Phi-`` at ``times_s``."""
        index = np.searchsorted(self.knots, times_s, side='right') - 1
        inside = index >= 0
        index = np.clip(index, 0, len(self.phi_p) - 1)
        fraction = np.where(inside, (times_s - self.knots[index])
                            / (self.knots[index + 1] - self.knots[index]), 0.0)
        below = self.tables[index]
        tables = below + fraction[:, None] * (self.tables[index + 1] - below)
        tables[~inside] = 0.0
        return (tables, np.where(inside, self.phi_p[index], 0.0),
                np.where(inside, self.phi_m[index], 0.0))


def _extended_model(data: IdentificationData, theta: np.ndarray):
    """Prediction and Jacobian; ``theta = [K+, K-, Td, W+, W-, x0 of each segment]``."""
    gain_p, gain_m, dead_time_s, width_p, width_m = theta[:5]
    offsets = theta[5:]
    integrals = _BranchIntegrals(data, width_p, width_m)
    segment = data.segment
    tables, phi_p, phi_m = integrals.at(data.sample_time_s - dead_time_s)
    tables_ref, phi_p_ref, phi_m_ref = integrals.at(data.segment_start_s - dead_time_s)
    delta = tables - tables_ref[segment]
    prediction = offsets[segment] + gain_p * delta[:, 0] + gain_m * delta[:, 1]
    jacobian = np.zeros((len(data.sample_time_s), 5 + data.segment_count))
    jacobian[:, 0] = delta[:, 0]
    jacobian[:, 1] = delta[:, 1]
    jacobian[:, 2] = -(gain_p * (phi_p - phi_p_ref[segment])
                       + gain_m * (phi_m - phi_m_ref[segment]))
    jacobian[:, 3] = gain_p * delta[:, 2]
    jacobian[:, 4] = gain_m * delta[:, 3]
    jacobian[np.arange(len(segment)), 5 + segment] = 1.0
    return prediction, jacobian


def simulate_extended_model(data: IdentificationData, gain_extending: float,
                            gain_retracting: float, dead_time_s: float,
                            dead_zone_width_extending: float, dead_zone_width_retracting: float,
                            initial_stroke_m) -> np.ndarray:
    """Model stroke at ``data.sample_time_s`` [m] (``initial_stroke_m``: one per segment)."""
    offsets = np.broadcast_to(np.asarray(initial_stroke_m, dtype=float), (data.segment_count,))
    return _extended_model(data, np.concatenate([[gain_extending, gain_retracting, dead_time_s,
                                                  dead_zone_width_extending,
                                                  dead_zone_width_retracting], offsets]))[0]


def information_criteria(ssr: float, samples: int, parameters: int) -> tuple[float, float]:
    """``(AIC, BIC)`` of a least-squares fit with Gaussian residuals [1] (lower is better)."""
    if samples <= 0 or not ssr > 0.0:
        return -math.inf, -math.inf
    fit_term = samples * math.log(ssr / samples)
    return fit_term + 2.0 * parameters, fit_term + parameters * math.log(samples)


@dataclass(frozen=True)
class ExtendedModelFit(StrokeFit):
    """Result of :func:`identify_extended_model`.

    ``gain`` and ``dead_zone_width`` are the means of the two directions (what a user of the
    minimal model reads); ``history`` has columns :data:`EXTENDED_PARAMETER_NAMES`.
    """

    gain_extending: float             # K+ [m/s], u > 0
    gain_retracting: float            # K- [m/s], u < 0
    dead_time_s: float                # Td [s]
    dead_zone_width_extending: float  # W+ [1]: the band's edge at u = W+/2
    dead_zone_width_retracting: float  # W- [1]: the band's edge at u = -W-/2
    initial_stroke_m: float
    gain_extending_stderr: float
    gain_retracting_stderr: float
    dead_time_stderr_s: float
    dead_zone_width_extending_stderr: float
    dead_zone_width_retracting_stderr: float
    residual_rms_m: float
    iterations: int
    function_evaluations: int
    success: bool
    message: str
    history: np.ndarray = field(repr=False)
    sample_time_s: np.ndarray = field(repr=False)
    measured_m: np.ndarray = field(repr=False)
    fitted_m: np.ndarray = field(repr=False)
    compute_time_s: float = 0.0
    source: str = ''
    segment_count: int = 1
    quality: FitQuality | None = field(default=None, repr=False)
    method: str = 'trf'
    parameter_count: int = 6          # with the stroke offsets

    @property
    def gain(self) -> float:
        return 0.5 * (self.gain_extending + self.gain_retracting)

    @property
    def dead_zone_width(self) -> float:
        return 0.5 * (self.dead_zone_width_extending + self.dead_zone_width_retracting)

    def as_dict(self) -> dict:
        return {
            'gain_extending': self.gain_extending, 'gain_retracting': self.gain_retracting,
            'dead_time_s': self.dead_time_s,
            'dead_zone_width_extending': self.dead_zone_width_extending,
            'dead_zone_width_retracting': self.dead_zone_width_retracting,
            'initial_stroke_m': self.initial_stroke_m,
            'gain_extending_stderr': self.gain_extending_stderr,
            'gain_retracting_stderr': self.gain_retracting_stderr,
            'dead_time_stderr_s': self.dead_time_stderr_s,
            'dead_zone_width_extending_stderr': self.dead_zone_width_extending_stderr,
            'dead_zone_width_retracting_stderr': self.dead_zone_width_retracting_stderr,
            'residual_rms_m': self.residual_rms_m, 'iterations': self.iterations,
            'function_evaluations': self.function_evaluations, 'success': self.success,
            'message': self.message, 'method': self.method, 'sample_count': self.sample_count,
            'compute_time_s': self.compute_time_s, 'source': self.source,
            'segment_count': self.segment_count, 'verdict': self.verdict,
            'quality': self.quality.as_dict() if self.quality is not None else None,
        }


def _segment_offsets(data: IdentificationData, theta5: np.ndarray) -> np.ndarray:
    """The stroke offsets that fit best for the five model parameters (they enter linearly)."""
    zero = np.concatenate([theta5, np.zeros(data.segment_count)])
    rest = data.stroke_m - _extended_model(data, zero)[0]
    return np.bincount(data.segment, rest) / np.bincount(data.segment)


def identify_extended_model(data: IdentificationData, start: MinimalModelFit | None = None,
                            max_function_evaluations: int = 500) -> ExtendedModelFit:
    """Fit ``K+, K-, Td, W+, W-`` (and the stroke offsets) to ``data``.

    Starts from ``start`` (a minimal fit of the same data; fitted here if not given) with
    ``K+ = K- = K``, ``W+ = W- = W``. Bounds: ``K+, K- > 0``, ``0 <= Td < 1 s``,
    ``0 <= W+ < min(2, 2 max u)``, ``0 <= W- < min(2, 2 max(-u))``.

    Raises
    ------
    InsufficientExcitationError
        If the input never goes both ways (one gain and one edge would be unknown), or the fit
        puts one direction's whole input inside the dead zone.
    """
    started = time.perf_counter()
    peak_up = float(np.max(data.command))
    peak_down = float(-np.min(data.command))
    if not (peak_up > 0.0 and peak_down > 0.0):
        raise InsufficientExcitationError(
            f'the input does not go both ways (max u = {peak_up:.3g}, min u = {-peak_down:.3g}):'
            f' the extended model needs both directions')
    if start is None:
        start = identify_minimal_model(data)
    limits = np.array([min(MAX_DEAD_ZONE_WIDTH, 2.0 * peak_up),
                       min(MAX_DEAD_ZONE_WIDTH, 2.0 * peak_down)])
    guess5 = np.array([start.gain, start.gain, start.dead_time_s,
                       start.dead_zone_width, start.dead_zone_width])
    lower = np.concatenate([[_MIN_GAIN, _MIN_GAIN, 0.0, 0.0, 0.0],
                            np.full(data.segment_count, -np.inf)])
    upper = np.concatenate([[np.inf, np.inf, MAX_DEAD_TIME_S, limits[0], limits[1]],
                            np.full(data.segment_count, np.inf)])
    guess5 = start_inside_bounds(guess5, lower[:5], upper[:5])
    guess = np.concatenate([guess5, _segment_offsets(data, guess5)])
    stroke = data.stroke_m
    history: list[np.ndarray] = []
    evaluate = last_evaluation(lambda theta: _extended_model(data, theta))

    def residual(theta):
        return evaluate(theta)[0] - stroke

    def jacobian(theta):
        history.append(theta[:6].copy())
        return evaluate(theta)[1]

    result = least_squares(residual, guess, jac=jacobian, bounds=(lower, upper), method='trf',
                           x_scale='jac', max_nfev=max_function_evaluations)
    theta = result.x
    fitted, jac = _extended_model(data, theta)
    residuals = stroke - fitted
    parameter_count = 5 + data.segment_count
    ssr = float(residuals @ residuals)
    covariance, stderr = parameter_covariance(jac, residuals,
                                              max(1, len(stroke) - parameter_count))
    for width, peak, name in ((theta[3], peak_up, 'W+/2'), (theta[4], peak_down, 'W-/2')):
        if width / 2.0 >= 0.99 * peak:
            raise InsufficientExcitationError(
                f'the extended fit puts one direction\'s whole input inside the dead zone '
                f'({name} = {width / 2:.3g} >= {peak:.3g}): excite with a larger amplitude')
    if not history or not np.array_equal(history[-1], theta[:6]):
        history.append(theta[:6].copy())
    quality = assess_fit(data.sample_time_s, stroke, residuals, data.segment, covariance,
                         parameter_count=5, model='extended')
    return ExtendedModelFit(
        gain_extending=float(theta[0]), gain_retracting=float(theta[1]),
        dead_time_s=float(theta[2]), dead_zone_width_extending=float(theta[3]),
        dead_zone_width_retracting=float(theta[4]), initial_stroke_m=float(theta[5]),
        gain_extending_stderr=float(stderr[0]), gain_retracting_stderr=float(stderr[1]),
        dead_time_stderr_s=float(stderr[2]), dead_zone_width_extending_stderr=float(stderr[3]),
        dead_zone_width_retracting_stderr=float(stderr[4]),
        residual_rms_m=math.sqrt(ssr / len(stroke)), iterations=len(history) - 1,
        function_evaluations=int(result.nfev), success=bool(result.success),
        message=str(result.message), history=np.array(history),
        sample_time_s=data.sample_time_s, measured_m=stroke, fitted_m=fitted,
        compute_time_s=time.perf_counter() - started, source=data.source,
        segment_count=data.segment_count, quality=quality, parameter_count=parameter_count)


@dataclass(frozen=True)
class CraneModelSelection:
    """Result of :func:`identify_crane_model`: both fits, the criteria and the choice.

    ``chosen`` is ``'minimal'`` or ``'extended'``; :attr:`model` is that fit. The criteria are
    NaN for a model that was not fitted (``extended_note`` says why).
    """

    minimal: MinimalModelFit
    extended: ExtendedModelFit | None
    chosen: str
    reason: str
    minimal_aic: float
    minimal_bic: float
    extended_aic: float = math.nan
    extended_bic: float = math.nan
    extended_note: str = ''
    criterion: str = CRITERION

    @property
    def model(self) -> MinimalModelFit | ExtendedModelFit:
        return self.extended if self.chosen == 'extended' else self.minimal

    @property
    def adequate(self) -> bool:
        return self.model.adequate

    @property
    def verdict(self) -> str:
        return self.model.verdict

    @property
    def extended_verdict(self) -> str:
        return self.extended.verdict if self.extended is not None else 'not fitted'

    def as_dict(self) -> dict:
        return {
            'chosen': self.chosen, 'reason': self.reason, 'criterion': self.criterion,
            'verdict': self.verdict, 'adequate': self.adequate,
            'minimal_verdict': self.minimal.verdict, 'extended_verdict': self.extended_verdict,
            'minimal_aic': self.minimal_aic, 'minimal_bic': self.minimal_bic,
            'extended_aic': self.extended_aic, 'extended_bic': self.extended_bic,
            'extended_note': self.extended_note,
            'minimal': self.minimal.as_dict(),
            'extended': self.extended.as_dict() if self.extended is not None else None,
        }


def identify_crane_model(data: IdentificationData, method: str = 'trf',
                         initial_guess: tuple[float, float, float, float] | None = None,
                         extended: str = 'always',
                         max_function_evaluations: int = 500) -> CraneModelSelection:
    """Fit the minimal model (and the extended one) and choose (see the module notes).

    ``method`` and ``initial_guess`` are the minimal fit's (:func:`identify_minimal_model`;
    the extended fit starts from its result, always with ``trf``). ``extended``: ``'always'``
    fit it (default: both verdicts and criteria are reported), ``'auto'`` only when the
    minimal model is inadequate, ``'never'``.

    Raises what :func:`identify_minimal_model` raises; a failed extended fit (an input that
    never goes both ways) is not an error: the minimal model is kept and ``extended_note``
    says why.
    """
    if extended not in EXTENDED_MODES:
        raise IdentificationError(f'extended must be one of {", ".join(EXTENDED_MODES)}, '
                                  f'got {extended!r}')
    minimal = identify_minimal_model(data, method=method, initial_guess=initial_guess,
                                     max_function_evaluations=max_function_evaluations)
    n = minimal.sample_count
    minimal_ssr = float(minimal.residuals_m @ minimal.residuals_m)
    minimal_aic, minimal_bic = information_criteria(minimal_ssr, n, 3 + data.segment_count)
    fit = None
    note = ''
    if extended == 'never' or (extended == 'auto' and minimal.adequate):
        note = f'not fitted (extended={extended!r})'
    else:
        try:
            fit = identify_extended_model(data, start=minimal,
                                          max_function_evaluations=max_function_evaluations)
        except IdentificationError as error:
            note = f'not fitted: {error}'
    if fit is None:
        return CraneModelSelection(
            minimal, None, 'minimal', f'minimal model ({note.split(":")[0]} extended model)',
            minimal_aic, minimal_bic, extended_note=note)
    ssr = float(fit.residuals_m @ fit.residuals_m)
    aic, bic = information_criteria(ssr, n, fit.parameter_count)
    if minimal.adequate:
        chosen = 'minimal'
        reason = (f'the minimal model is adequate (BIC {minimal_bic:.6g}; extended '
                  f'{bic:.6g}): the simpler model that explains the data')
    elif bic < minimal_bic:
        chosen = 'extended'
        reason = (f'the minimal model is inadequate; BIC {bic:.6g} of the extended model < '
                  f'{minimal_bic:.6g} of the minimal one'
                  + ('' if fit.adequate else ' (but the extended model is inadequate too)'))
    else:
        chosen = 'minimal'
        reason = (f'the minimal model is inadequate, but the extended one does not lower the '
                  f'BIC ({bic:.6g} >= {minimal_bic:.6g})')
    return CraneModelSelection(minimal, fit, chosen, reason, minimal_aic, minimal_bic, aic,
                               bic)
