"""Cross-validation of an identified crane model: does it predict an experiment it never saw?

A fit's own residual shows how well the model *can* be made to match one record; what a
controller needs is a model that predicts the joint's response to another input. The loader-
crane paper [1]_ identifies at the bandwidth (0.2 Hz) and checks at 0.1 Hz; here the model
identified from one record is run, open loop, on the other record's input and compared with
its encoder samples:

* the model is the one the fit reports: :func:`predict` uses the fit's own ``predict(data)``
  when the result object has one (a richer model than the minimal one brings its own), else
  the minimal model ``x_hat = (K/s) exp(-Td s) Phi(u)`` with the fit's ``K, Td, W``;
* the only quantity taken from the validation record itself is the stroke offset of each
  segment (the joint's position when the record starts is not a model parameter): the mean
  of measured - predicted per segment, the least-squares offset;
* the error is reported as an RMS and against the validation record's noise floor
  (:func:`~hydraulic_identification.core.minimal_model.estimate_noise_floor`), beside the
  validation record's own fit residual when given. An integrating model's prediction error
  grows with a gain error over the record, so the ratio is a strict test: a ratio near the own
  fit's means the model transfers between the frequencies.

References
----------
.. [1] "Minimal-model for robust control design of large-scale hydraulic machines" (HMF 2020-K4
   loader crane; see ``docs/references.md``).
"""

from __future__ import annotations

import math

import numpy as np

from hydraulic_identification.core.fit_quality import estimate_noise_floor
from hydraulic_identification.core.minimal_model import IdentificationData, simulate_minimal_model

__all__ = ['cross_validate', 'predict']


def predict(fit, data: IdentificationData) -> np.ndarray:
    """The stroke the model of ``fit`` predicts at ``data.sample_time_s``, offsets 0 [m]."""
    own = getattr(fit, 'predict', None)
    if callable(own):
        return np.asarray(own(data), dtype=float)
    return simulate_minimal_model(data, fit.gain, fit.dead_time_s, fit.dead_zone_width, 0.0)


def cross_validate(fit, data: IdentificationData, own_fit=None) -> dict:
    """Prediction error of the model of ``fit`` on ``data`` (see the module notes).

    Parameters
    ----------
    fit
        The identification result whose model predicts (a
        :class:`~hydraulic_identification.core.minimal_model.MinimalModelFit` or a result with
        a ``predict(data)`` method).
    data : IdentificationData
        The validation record.
    own_fit, optional
        The fit of ``data`` itself, for its residual RMS beside the prediction error.

    Returns
    -------
    dict
        ``prediction_rms_m``, ``noise_floor_m``, ``prediction_to_noise_ratio``,
        ``prediction_max_abs_m``, ``sample_count``, ``model`` (the model's parameters as the
        fit reports them) and, with ``own_fit``, ``own_residual_rms_m`` and
        ``prediction_to_own_residual_ratio``.
    """
    raw = predict(fit, data)
    error = data.stroke_m - raw
    offsets = np.bincount(data.segment, error) / np.bincount(data.segment)
    error = error - offsets[data.segment]
    rms = float(math.sqrt(np.mean(error ** 2)))
    floor = estimate_noise_floor(data.sample_time_s, data.stroke_m, data.segment)
    result = {
        'model': {key: value for key, value in fit.as_dict().items()
                  if key in ('model', 'gain', 'dead_time_s', 'dead_zone_width', 'verdict')},
        'validation_source': data.source,
        'sample_count': int(len(error)),
        'prediction_rms_m': rms,
        'prediction_max_abs_m': float(np.max(np.abs(error))),
        'noise_floor_m': floor,
        'prediction_to_noise_ratio': rms / floor if floor > 0.0 else math.inf,
    }
    if own_fit is not None:
        own = float(own_fit.residual_rms_m)
        result['own_residual_rms_m'] = own
        result['prediction_to_own_residual_ratio'] = rms / own if own > 0.0 else math.inf
    return result
