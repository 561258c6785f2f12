"""Identification of K, Td, W on simulated crane experiments (seeded, ROS-free)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from crane_experiments import open_loop

from hydraulic_identification.core.fit_quality import (IdentificationError,
                                                       InsufficientExcitationError)
from hydraulic_identification.core.minimal_model import (IdentificationData, identify_minimal_model,
                                                         simulate_minimal_model)
from hydraulic_plant_sim.core.crane_joint import CraneJointConfig

MINIMAL = CraneJointConfig(residual_dynamics=False)


def test_noise_free_minimal_plant_is_recovered_exactly():
    config = dataclasses.replace(MINIMAL, encoder_noise_m=0.0, encoder_vibration_amplitude_m=0.0)
    fit = identify_minimal_model(open_loop(config, 0.2, 1.0, 15.0))
    assert fit.success
    assert fit.gain == pytest.approx(config.gain_m_per_s, rel=1e-6)
    assert fit.dead_zone_width == pytest.approx(config.dead_zone_width, abs=1e-6)
    assert fit.dead_time_s == pytest.approx(config.transport_delay_s, abs=1e-6)
    assert fit.residual_rms_m < 1e-9


@pytest.mark.parametrize('changes', [
    {},
    {'no_load_gain_m_per_s': 0.08, 'dead_zone_width': 0.3, 'seed': 5},
    {'no_load_gain_m_per_s': 0.02, 'dead_zone_width': 0.7, 'transport_delay_s': 0.15,
     'seed': 9},
    {'payload_kg': 400.0, 'transport_delay_s': 0.01, 'encoder_noise_m': 5e-4, 'seed': 21},
])
@pytest.mark.parametrize('frequency_hz', [0.2, 0.1])
def test_minimal_plants_with_other_parameters_give_k_and_w_within_5_percent(changes,
                                                                            frequency_hz):
    config = dataclasses.replace(MINIMAL, **changes)
    fit = identify_minimal_model(open_loop(config, frequency_hz, 1.0, 4.0 / frequency_hz))
    assert fit.success
    assert fit.gain == pytest.approx(config.gain_m_per_s, rel=0.05)
    assert fit.dead_zone_width == pytest.approx(config.dead_zone_width, rel=0.05)
    assert fit.dead_time_s == pytest.approx(config.transport_delay_s, abs=0.01)


def test_regression_calibrated_default_plant_fits_near_table_one_and_its_own_lag():
    # The default plant was calibrated to Table I: a drift check, not a reproduction.
    config = CraneJointConfig()
    fit = identify_minimal_model(open_loop(config, 0.2, 1.0, 25.0))
    assert fit.gain == pytest.approx(0.033, rel=0.10)
    assert fit.dead_zone_width == pytest.approx(0.52, rel=0.10)
    assert fit.dead_time_s == pytest.approx(0.093, abs=0.02)
    # Td aggregates delay, spool and hydraulic mode: within 5 ms of their linear phase lag.
    assert fit.dead_time_s == pytest.approx(config.aggregated_lag_s(0.2), abs=0.005)


def test_white_noise_only_truth_lies_within_a_few_standard_errors():
    config = dataclasses.replace(MINIMAL, encoder_vibration_amplitude_m=0.0, seed=3)
    fit = identify_minimal_model(open_loop(config, 0.2, 1.0, 20.0))
    assert 0.0 < fit.gain_stderr < 0.01 * fit.gain
    assert abs(fit.gain - config.gain_m_per_s) < 4.0 * fit.gain_stderr
    assert abs(fit.dead_zone_width - config.dead_zone_width) < 4.0 * fit.dead_zone_width_stderr
    assert abs(fit.dead_time_s - config.transport_delay_s) < 4.0 * fit.dead_time_stderr_s
    assert fit.residual_rms_m == pytest.approx(config.encoder_noise_m, rel=0.1)


def test_levenberg_marquardt_and_trust_region_agree():
    data = open_loop(CraneJointConfig(), 0.2, 1.0, 15.0)
    trf = identify_minimal_model(data, method='trf')
    lm = identify_minimal_model(data, method='lm')
    assert lm.success and trf.success
    for name in ('gain', 'dead_time_s', 'dead_zone_width'):
        assert getattr(lm, name) == pytest.approx(getattr(trf, name), rel=1e-4), name


def test_history_runs_from_the_initial_guess_to_the_result():
    data = open_loop(CraneJointConfig(), 0.2, 1.0, 15.0)
    fit = identify_minimal_model(data, initial_guess=(0.01, 0.3, 0.1, 0.3))
    assert fit.history.shape == (fit.iterations + 1, 4)
    np.testing.assert_allclose(fit.history[0], [0.01, 0.3, 0.1, 0.3])
    np.testing.assert_allclose(fit.history[-1][:3],
                               [fit.gain, fit.dead_time_s, fit.dead_zone_width])
    assert fit.iterations >= 3
    assert fit.gain == pytest.approx(0.0333, rel=0.05)


def test_fitted_response_is_the_model_at_the_result():
    data = open_loop(CraneJointConfig(), 0.2, 1.0, 10.0)
    fit = identify_minimal_model(data)
    np.testing.assert_allclose(fit.fitted_m, simulate_minimal_model(
        data, fit.gain, fit.dead_time_s, fit.dead_zone_width, fit.initial_stroke_m))


def test_publish_times_instead_of_encoder_times_bias_the_dead_time():
    # The held encoder value is on average 4.5 ms old at a publish time (uniform 6-12 ms).
    config = dataclasses.replace(MINIMAL, encoder_noise_m=0.0, encoder_vibration_amplitude_m=0.0)
    right = identify_minimal_model(open_loop(config, 0.2, 1.0, 15.0))
    wrong = identify_minimal_model(open_loop(config, 0.2, 1.0, 15.0, encoder_times=False))
    assert wrong.dead_time_s - right.dead_time_s == pytest.approx(0.0045, abs=0.0015)


def test_input_inside_the_dead_zone_is_too_little_excitation():
    with pytest.raises(InsufficientExcitationError, match='dead zone'):
        identify_minimal_model(open_loop(CraneJointConfig(), 0.2, 0.24, 10.0))


def test_zero_input_is_too_little_excitation():
    data = open_loop(CraneJointConfig(), 0.2, 0.0, 2.0)
    with pytest.raises(InsufficientExcitationError, match='zero'):
        identify_minimal_model(data)


@pytest.mark.parametrize('fields, words', [
    ({'sample_time_s': [0.0] * 20}, 'strictly increasing'),
    ({'stroke_m': [np.nan] * 20}, 'non-finite'),
    ({'stroke_m': [0.0] * 5, 'sample_time_s': np.arange(5.0)}, 'at least 10'),
])
def test_malformed_data_is_refused_naming_the_defect(fields, words):
    base = {'command_time_s': np.arange(20.0), 'command': np.ones(20),
            'sample_time_s': np.arange(20.0), 'stroke_m': np.arange(20.0)}
    base.update(fields)
    with pytest.raises(IdentificationError, match=words):
        IdentificationData(**base)


def test_unknown_method_is_refused():
    data = open_loop(CraneJointConfig(), 0.2, 1.0, 2.0)
    with pytest.raises(IdentificationError, match='method'):
        identify_minimal_model(data, method='nelder-mead')


def test_lost_commands_start_a_new_segment_instead_of_biasing_the_fit():
    from hydraulic_identification.core.minimal_model import segment_by_command_gaps

    config = CraneJointConfig()
    full = open_loop(config, 0.2, 0.9, 20.0)
    # A recorder that fell behind lost 1 s of commands around a zero crossing of the input.
    lost = (full.command_time_s > 7.0) & (full.command_time_s < 8.0)
    commands, times = full.command[~lost], full.command_time_s[~lost]
    segment, usable, gaps = segment_by_command_gaps(times, full.sample_time_s)
    assert gaps == 1
    assert not usable[(full.sample_time_s > 7.001) & (full.sample_time_s < 9.0)].any()
    assert usable[full.sample_time_s > 9.0].all() and usable[full.sample_time_s < 7.0].all()
    naive = identify_minimal_model(IdentificationData(times, commands, full.sample_time_s,
                                                      full.stroke_m))
    segmented = identify_minimal_model(IdentificationData(
        times, commands, full.sample_time_s[usable], full.stroke_m[usable],
        segment=segment[usable]))
    reference = identify_minimal_model(full)
    assert segmented.segment_count == 2
    # Holding the last input over the gap misleads the fit.
    assert max(abs(naive.gain / reference.gain - 1.0),
               abs(naive.dead_zone_width / reference.dead_zone_width - 1.0)) > 0.05
    for name in ('gain', 'dead_time_s', 'dead_zone_width'):
        assert getattr(segmented, name) == pytest.approx(getattr(reference, name), rel=0.02)


# --- fit quality: does the minimal model explain the data? ---------------------------------

#: +-5 % direction-dependent gain on the default plant: K out 0.95 K, K in 1.05 K.
DIRECTION_DEPENDENT = CraneJointConfig(no_load_gain_m_per_s=0.95 * 0.040,
                                       area_ratio=0.95 / 1.05)


def test_noise_floor_is_the_encoders_white_noise_whatever_the_motion_and_vibration():
    from hydraulic_identification.core.fit_quality import estimate_noise_floor

    for vibration_m in (0.0, 3e-4):
        config = dataclasses.replace(CraneJointConfig(), encoder_vibration_amplitude_m=vibration_m,
                                     seed=4)
        data = open_loop(config, 0.2, 0.8, 25.0)
        assert estimate_noise_floor(data.sample_time_s, data.stroke_m) == pytest.approx(
            config.encoder_noise_m, rel=0.05), vibration_m


@pytest.mark.parametrize('frequency_hz', [0.2, 0.1])
def test_default_plant_minimal_model_is_adequate(frequency_hz):
    fit = identify_minimal_model(open_loop(CraneJointConfig(), frequency_hz, 0.8,
                                           5.0 / frequency_hz))
    quality = fit.quality
    assert fit.success and fit.adequate and quality.verdict == 'adequate', quality.reason
    # The vibration (0.21 mm RMS) on the white 0.2 mm: sqrt(1 + 0.21^2 / 0.2^2) = 1.45.
    assert quality.residual_to_noise_ratio == pytest.approx(1.45, abs=0.05)
    assert quality.ljung_box_p_value > 0.01
    assert quality.sample_autocorrelation[0] > 0.3     # raw residuals are coloured anyway
    correlation = quality.parameter_correlation
    np.testing.assert_allclose(np.diag(correlation), 1.0)
    np.testing.assert_allclose(correlation, correlation.T)
    assert correlation[0, 2] > 0.9                      # K and W trade against each other


@pytest.mark.parametrize('frequency_hz', [0.2, 0.1])
def test_direction_dependent_gain_converges_but_is_judged_inadequate(frequency_hz):
    fit = identify_minimal_model(open_loop(DIRECTION_DEPENDENT, frequency_hz, 0.8,
                                           5.0 / frequency_hz))
    quality = fit.quality
    assert fit.success                                  # the optimiser is content ...
    assert not fit.adequate and quality.verdict == 'inadequate'   # ... the check is not
    assert quality.residual_to_noise_ratio > 10.0
    assert quality.ljung_box_p_value < 1e-10
    assert quality.block_autocorrelation[0] > 0.8
    assert 'noise floor' in quality.reason and 'not white' in quality.reason


def test_friction_is_found_by_whiteness_though_the_residual_is_near_the_noise():
    fit = identify_minimal_model(open_loop(
        CraneJointConfig(coulomb_friction_n=2000.0, stiction_force_n=3000.0), 0.2, 0.8, 25.0))
    assert fit.quality.residual_to_noise_ratio < 2.0
    assert not fit.adequate and 'not white' in fit.quality.reason


def test_loader_crane_preset_is_inadequate_for_the_minimal_model():
    fit = identify_minimal_model(open_loop(CraneJointConfig.loader_crane(), 0.2, 0.8, 25.0))
    assert fit.success and not fit.adequate


def test_white_noise_residuals_are_adequate_and_noise_free_ones_exact():
    config = dataclasses.replace(MINIMAL, encoder_vibration_amplitude_m=0.0, seed=3)
    fit = identify_minimal_model(open_loop(config, 0.2, 1.0, 20.0))
    assert fit.adequate
    assert fit.quality.residual_to_noise_ratio == pytest.approx(1.0, abs=0.1)
    quiet = dataclasses.replace(MINIMAL, encoder_noise_m=0.0, encoder_vibration_amplitude_m=0.0)
    exact = identify_minimal_model(open_loop(quiet, 0.2, 1.0, 15.0))
    assert exact.adequate and 'rounding' in exact.quality.reason


def test_too_short_a_record_is_judged_without_the_whiteness_test():
    from hydraulic_identification.core.fit_quality import assess_fit

    t = np.arange(0.0, 1.5, 0.009)
    rng = np.random.default_rng(2)
    quality = assess_fit(t, np.sin(t) + 2e-4 * rng.standard_normal(len(t)),
                         2e-4 * rng.standard_normal(len(t)))
    assert quality.whiteness_lags == 0 and np.isnan(quality.ljung_box_p_value)
    assert quality.adequate and 'not tested' in quality.reason
    assert np.all(np.isnan(quality.parameter_correlation))     # no covariance given


def test_quality_is_in_the_result_dictionary():
    fit = identify_minimal_model(open_loop(CraneJointConfig(), 0.2, 1.0, 10.0))
    result = fit.as_dict()
    assert result['verdict'] == 'adequate'
    assert result['quality']['noise_floor_m'] > 0.0
    assert len(result['quality']['parameter_correlation']) == 3
