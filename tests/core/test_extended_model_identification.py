"""The extended model (K+/K-, W+/W-) and the choice between it and the minimal one (seeded)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from crane_experiments import open_loop

from hydraulic_identification.core.extended_model import (identify_crane_model,
                                                          identify_extended_model,
                                                          information_criteria,
                                                          simulate_extended_model)
from hydraulic_identification.core.fit_quality import InsufficientExcitationError
from hydraulic_identification.core.minimal_model import identify_minimal_model
from hydraulic_plant_sim.core.crane_joint import CraneJointConfig

#: +-5 % direction-dependent gain on the default plant: K out 0.95 K, K in 1.05 K.
DIRECTION_DEPENDENT = CraneJointConfig(no_load_gain_m_per_s=0.95 * 0.040,
                                       area_ratio=0.95 / 1.05)


def test_direction_dependent_gain_minimal_inadequate_extended_adequate_at_the_floor():
    selection = identify_crane_model(open_loop(DIRECTION_DEPENDENT, 0.2, 0.8, 25.0))
    assert selection.minimal.success and selection.minimal.verdict == 'inadequate'
    extended = selection.extended
    assert extended.success and extended.verdict == 'adequate', extended.quality.reason
    assert selection.chosen == 'extended' and selection.adequate
    assert selection.extended_bic < selection.minimal_bic
    # At the noise floor: the same ratio as a perfect fit of the default plant (1.40-1.46).
    assert extended.quality.residual_to_noise_ratio < 1.5
    assert extended.gain_extending == pytest.approx(DIRECTION_DEPENDENT.gain_m_per_s, rel=0.02)
    assert extended.gain_retracting == pytest.approx(
        DIRECTION_DEPENDENT.retracting_gain_m_per_s, rel=0.02)
    for width in (extended.dead_zone_width_extending, extended.dead_zone_width_retracting):
        assert width == pytest.approx(DIRECTION_DEPENDENT.dead_zone_width, abs=0.02)
    assert extended.dead_time_s == pytest.approx(DIRECTION_DEPENDENT.aggregated_lag_s(0.2),
                                                 abs=0.005)
    assert extended.quality.parameter_correlation.shape == (5, 5)
    assert 'extended' in selection.as_dict()['chosen']


def test_default_plant_keeps_the_adequate_minimal_model():
    selection = identify_crane_model(open_loop(CraneJointConfig(), 0.2, 0.8, 25.0))
    assert selection.minimal.verdict == 'adequate', selection.minimal.quality.reason
    assert selection.chosen == 'minimal' and selection.model is selection.minimal
    # Both directions come out equal within their standard errors.
    extended = selection.extended
    assert abs(extended.gain_extending - extended.gain_retracting) < 4.0 * np.hypot(
        extended.gain_extending_stderr, extended.gain_retracting_stderr)
    assert np.isfinite(selection.minimal_bic) and np.isfinite(selection.extended_bic)
    result = selection.as_dict()
    assert result['minimal_verdict'] == 'adequate' and result['extended_verdict'] == 'adequate'


def test_auto_fits_the_extended_model_only_when_the_minimal_one_is_inadequate():
    default = identify_crane_model(open_loop(CraneJointConfig(), 0.2, 0.8, 15.0),
                                   extended='auto')
    assert default.extended is None and np.isnan(default.extended_bic)
    assert default.extended_verdict == 'not fitted' and default.chosen == 'minimal'
    asymmetric = identify_crane_model(open_loop(DIRECTION_DEPENDENT, 0.2, 0.8, 15.0),
                                      extended='auto')
    assert asymmetric.chosen == 'extended'


def test_noise_free_asymmetric_minimal_plant_is_recovered_exactly():
    # residual_dynamics=False: the plant is the extended model; with a symmetric spool the
    # edges are equal, the gains differ by the area ratio.
    config = CraneJointConfig(residual_dynamics=False, encoder_noise_m=0.0,
                              encoder_vibration_amplitude_m=0.0, area_ratio=0.8)
    data = open_loop(config, 0.2, 1.0, 15.0)
    fit = identify_extended_model(data)
    assert fit.gain_extending == pytest.approx(config.gain_m_per_s, rel=1e-6)
    assert fit.gain_retracting == pytest.approx(config.retracting_gain_m_per_s, rel=1e-6)
    assert fit.dead_time_s == pytest.approx(config.transport_delay_s, abs=1e-6)
    assert fit.dead_zone_width_extending == pytest.approx(config.dead_zone_width, abs=1e-6)
    assert fit.dead_zone_width_retracting == pytest.approx(config.dead_zone_width, abs=1e-6)
    np.testing.assert_allclose(fit.fitted_m, simulate_extended_model(
        data, fit.gain_extending, fit.gain_retracting, fit.dead_time_s,
        fit.dead_zone_width_extending, fit.dead_zone_width_retracting, fit.initial_stroke_m))


def test_symmetric_parameters_give_the_minimal_models_stroke():
    from hydraulic_identification.core.minimal_model import simulate_minimal_model

    data = open_loop(CraneJointConfig(), 0.2, 0.8, 10.0)
    np.testing.assert_allclose(
        simulate_extended_model(data, 0.033, 0.033, 0.1, 0.5, 0.5, 0.3),
        simulate_minimal_model(data, 0.033, 0.1, 0.5, 0.3), atol=1e-12)


def test_an_input_that_never_reverses_cannot_give_the_extended_model():
    from hydraulic_identification.core.minimal_model import simulate_minimal_model

    data = open_loop(CraneJointConfig(residual_dynamics=False), 0.2, 0.5, 10.0)
    one_way = dataclasses.replace(data, command=np.abs(data.command) + 0.3)
    one_way = dataclasses.replace(one_way, stroke_m=simulate_minimal_model(
        one_way, 0.03, 0.05, 0.5, 0.1) + 1e-4 * np.random.default_rng(1).standard_normal(
            len(one_way.stroke_m)))
    with pytest.raises(InsufficientExcitationError, match='both ways'):
        identify_extended_model(one_way, start=identify_minimal_model(one_way))
    selection = identify_crane_model(one_way)
    assert selection.chosen == 'minimal' and 'both ways' in selection.extended_note


def test_criteria_penalise_parameters():
    aic, bic = information_criteria(1.0, 1000, 4)
    aic6, bic6 = information_criteria(1.0, 1000, 6)
    assert aic6 - aic == pytest.approx(4.0)
    assert bic6 - bic == pytest.approx(2.0 * np.log(1000))
