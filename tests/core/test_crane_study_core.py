"""Crane study and cross-validation, ROS-free: plant draws, truth, comparison, prediction."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from crane_experiments import open_loop

from hydraulic_identification.core.cross_validation import cross_validate
from hydraulic_identification.core.minimal_model import identify_minimal_model
from hydraulic_plant_sim.core.crane_joint import CraneJointConfig
from hydraulic_scenarios.core.crane_study import (PLANT_RANGES, compare, draw_plants,
                                                  plant_config, plant_parameters, summarise,
                                                  truth)

MINIMAL = CraneJointConfig(residual_dynamics=False)


def test_plants_are_drawn_from_one_seed_within_the_stated_ranges():
    plants = draw_plants(20, 1)
    assert plants == draw_plants(20, 1)
    assert plants != draw_plants(20, 2)
    for fields in plants:
        plant_config(fields)                       # every draw is a valid plant
        for name, low, high, _why in PLANT_RANGES:
            if name == 'load_dependent_gain':
                assert isinstance(fields[name], bool)
            elif name == 'stiction_force_n':
                assert low <= fields[name] / fields['coulomb_friction_n'] <= high
            else:
                assert low <= fields[name] <= high
    assert len({p['seed'] for p in plants}) == 20
    assert plant_parameters(plants[0])['crane_area_ratio'] == plants[0]['area_ratio']


def test_truth_and_errors_of_a_drawn_plant():
    fields = draw_plants(1, 4)[0]
    config = plant_config(fields)
    true = truth(fields, 0.2)
    assert true['gain'] == pytest.approx(0.5 * config.gain_m_per_s * (1 + 1 / config.area_ratio))
    assert true['dead_time_s'] == pytest.approx(config.aggregated_lag_s(0.2) + 0.001)
    estimate = {'gain': 1.1 * true['gain'], 'dead_time_s': true['dead_time_s'] - 0.02,
                'dead_zone_width': 0.9 * true['dead_zone_width'], 'verdict': 'inadequate',
                'success': True, 'quality': {'residual_to_noise_ratio': 12.0}}
    result = compare(true, estimate)
    assert result['model'] == 'minimal' and result['verdict'] == 'inadequate'
    assert result['errors'] == pytest.approx({'gain_rel': 0.1, 'dead_time_s': -0.02,
                                              'dead_zone_width_rel': -0.1})
    # A result that names its model and reports gains per direction is counted as such.
    richer = compare(true, estimate | {'model': 'extended', 'verdict': 'adequate',
                                       'gain_extend': true['gain_extend'],
                                       'gain_retract': 0.5 * true['gain_retract']})
    assert richer['errors']['gain_extend_rel'] == pytest.approx(0.0)
    assert richer['errors']['gain_retract_rel'] == pytest.approx(-0.5)
    summary = summarise([{'index': 0, 'comparison': result},
                         {'index': 1, 'comparison': richer},
                         {'index': 2, 'error': 'bag empty'}])
    assert summary['verdict_counts'] == {'extended: adequate': 1, 'minimal: inadequate': 1}
    assert summary['failed'] == [{'index': 2, 'error': 'bag empty'}]
    assert summary['errors']['gain_rel']['mean'] == pytest.approx(0.1)
    assert summary['errors']['gain_retract_rel']['count'] == 1


@pytest.fixture(scope='module')
def records():
    """One period at 0.2 Hz and at 0.1 Hz of the minimal plant, and their fits."""
    high = open_loop(MINIMAL, 0.2, 0.8, 5.0)
    low = open_loop(dataclasses.replace(MINIMAL, seed=7), 0.1, 0.8, 10.0)
    return high, low, identify_minimal_model(high), identify_minimal_model(low)


def test_a_model_from_one_frequency_predicts_the_other_to_the_noise(records):
    _high, low, fit_high, fit_low = records
    check = cross_validate(fit_high, low, fit_low)
    # The minimal plant: the other frequency's model predicts about as well as its own fit.
    assert check['prediction_to_own_residual_ratio'] < 1.2
    assert check['prediction_to_noise_ratio'] == pytest.approx(
        fit_low.residual_rms_m / fit_low.quality.noise_floor_m, rel=0.2)
    assert check['model']['gain'] == fit_high.gain


def test_a_wrong_gain_shows_in_the_prediction_error(records):
    _high, low, _fit_high, fit = records
    wrong = dataclasses.replace(fit, gain=1.05 * fit.gain)
    check = cross_validate(wrong, low, fit)
    assert check['prediction_to_own_residual_ratio'] > 3.0
    assert math.isfinite(check['prediction_rms_m'])


def test_a_result_with_its_own_model_predicts_with_it(records):
    data, _low, fit, _fit_low = records

    class Richer:
        def __init__(self, offset):
            self.offset = offset

        def predict(self, d):
            return np.full(len(d.sample_time_s), self.offset) + d.stroke_m

        def as_dict(self):
            return {'model': 'richer', 'verdict': 'adequate'}

    check = cross_validate(Richer(0.3), data, fit)
    assert check['prediction_rms_m'] == pytest.approx(0.0, abs=1e-12)   # offset is removed
    assert check['model'] == {'model': 'richer', 'verdict': 'adequate'}
