"""FF + P crane control with inverse dead zone: the law, the tuning, and loops tuned from fits."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from crane_experiments import closed_loop, open_loop

from hydraulic_controllers.core.crane_feedforward import (TRAJECTORIES, CraneController,
                                                          CraneControllerConfig,
                                                          inverse_dead_zone)
from hydraulic_identification.core.minimal_model import dead_zone_array, identify_minimal_model
from hydraulic_plant_sim.core.crane_joint import CraneJointConfig


def test_inverse_dead_zone_is_eq_4_and_cancels_the_dead_zone_away_from_zero():
    u_star, width, alpha = 0.1, 0.5, 400.0
    exact = u_star + 0.5 * width * (1 - math.exp(-alpha * u_star)) / (1 + math.exp(-alpha * u_star))
    assert inverse_dead_zone(u_star, width, alpha) == pytest.approx(exact, rel=1e-12)
    for value in (-0.4, -0.05, 0.05, 0.3):
        restored = dead_zone_array(np.array([inverse_dead_zone(value, width, alpha)]), width)[0]
        assert restored == pytest.approx(value, abs=1e-7)
    assert inverse_dead_zone(0.0, width, alpha) == 0.0
    assert math.isfinite(inverse_dead_zone(-1e6, width, alpha))       # no exp overflow


def test_paper_tuning_has_the_papers_crossover_and_margin():
    config = CraneControllerConfig()
    assert config.effective_proportional_gain == 50.0
    assert config.effective_feedforward_gain == 30.0
    assert config.crossover_rad_s == pytest.approx(50 * 0.033)
    assert math.degrees(config.phase_margin_rad) == pytest.approx(
        90.0 - math.degrees(50 * 0.033 * 0.093))
    # P = 1/K puts the crossover at 1 rad/s: the paper's 84.5 deg with its rounded figures.
    reference = dataclasses.replace(config, proportional_gain=1 / 0.033)
    assert math.degrees(reference.phase_margin_rad) == pytest.approx(84.7, abs=0.1)


def test_derived_tunings_meet_their_targets():
    crossover = CraneControllerConfig(tuning='crossover', crossover_hz=0.2, gain=0.04)
    assert crossover.crossover_rad_s == pytest.approx(2 * math.pi * 0.2)
    margin = CraneControllerConfig(tuning='phase_margin', phase_margin_deg=70.0)
    assert math.degrees(margin.phase_margin_rad) == pytest.approx(70.0)
    assert CraneControllerConfig(feedforward_from_gain=True, gain=0.025) \
        .effective_feedforward_gain == pytest.approx(40.0)
    assert CraneControllerConfig(feedforward_enabled=False).effective_feedforward_gain == 0.0


@pytest.mark.parametrize('fields, words', [
    ({'gain': 0.0}, 'gain'), ({'dead_zone_width': 2.0}, 'dead_zone_width'),
    ({'tuning': 'magic'}, 'tuning'), ({'tuning': 'phase_margin', 'dead_time_s': 0.0}, 'dead_time'),
    ({'phase_margin_deg': 95.0}, 'phase_margin_deg'), ({'alpha': math.nan}, 'alpha'),
])
def test_invalid_configurations_are_refused(fields, words):
    with pytest.raises(ValueError, match=words):
        CraneControllerConfig(**fields)


def test_law_is_ff_plus_p_through_the_inverse_dead_zone_and_saturates():
    controller = CraneController(CraneControllerConfig(dead_zone_width=0.4))
    u, u_star = controller.update(0.301, 0.002, 0.3)
    assert u_star == pytest.approx(30 * 0.002 + 50 * 0.001)
    assert u == pytest.approx(u_star + 0.2 * math.tanh(200 * u_star))
    assert controller.update(1.0, 0.0, 0.0)[0] == 1.0
    assert controller.update(0.0, 0.0, math.nan) == (0.0, 0.0)


@pytest.mark.parametrize('changes', [
    {},
    {'payload_kg': 600.0},
    {'transport_delay_s': 0.1, 'dead_zone_width': 0.3, 'seed': 4},
    {'no_load_gain_m_per_s': 0.06, 'dead_zone_width': 0.7, 'seed': 8},
])
def test_loop_tuned_from_the_fit_is_stable_and_the_feedforward_helps(changes):
    plant = dataclasses.replace(CraneJointConfig(), **changes)
    fit = identify_minimal_model(open_loop(plant, 0.2, 1.0, 20.0))
    tuned = CraneControllerConfig(gain=fit.gain, dead_time_s=fit.dead_time_s,
                                  dead_zone_width=fit.dead_zone_width, feedforward_from_gain=True,
                                  tuning='phase_margin', phase_margin_deg=80.0)
    assert math.degrees(tuned.phase_margin_rad) == pytest.approx(80.0)
    trajectory = dataclasses.replace(TRAJECTORIES['B'], frequency_hz=0.1)   # 2 periods in 20 s
    errors = {}
    for enabled in (False, True):
        config = dataclasses.replace(tuned, feedforward_enabled=enabled)
        t, reference, stroke, _u = closed_loop(plant, CraneController(config), trajectory, 20.0)
        error = np.abs(reference - stroke)
        first, second = error[(t > 2) & (t < 10)].max(), error[t >= 10].max()
        assert second < 1.2 * first + 1e-3, 'the error grows: unstable'
        errors[enabled] = second
    assert errors[True] < 0.6 * errors[False]


def test_direction_dependent_law_with_symmetric_values_is_the_symmetric_law_bit_for_bit():
    from hydraulic_controllers.core.crane_feedforward import (CraneController,
                                                              CraneControllerConfig)

    plain = CraneController(CraneControllerConfig())
    switched = CraneController(CraneControllerConfig(direction_dependent=True))
    for x_ref, v_ref, x in [(0.31, 0.01, 0.3), (0.29, -0.012, 0.3), (0.3, 0.0, 0.3),
                            (0.3, 1e-5, 0.30001), (0.5, 0.1, 0.1), (0.1, -0.1, 0.5)]:
        assert switched.update(x_ref, v_ref, x) == plain.update(x_ref, v_ref, x)


def test_direction_dependent_law_scales_each_direction_and_uses_its_width():
    import math

    from hydraulic_controllers.core.crane_feedforward import (CraneController,
                                                              CraneControllerConfig)

    config = CraneControllerConfig(gain=0.033, direction_dependent=True, gain_extending=0.030,
                                   gain_retracting=0.036, dead_zone_width_extending=0.4,
                                   dead_zone_width_retracting=0.6, proportional_gain=0.0,
                                   feedforward_from_gain=True)
    controller = CraneController(config)
    for v_ref, gain, width in ((0.005, 0.030, 0.4), (-0.005, 0.036, 0.6)):
        u, u_star = controller.update(0.3, v_ref, 0.3)
        assert u_star == pytest.approx(v_ref / 0.033)
        # F K / K+- = 1 / K+-: the feed-forward inverts that direction's gain.
        scaled = v_ref / gain
        assert u == pytest.approx(scaled + 0.5 * width * math.tanh(0.5 * config.alpha * scaled))


@pytest.mark.parametrize('name, value', [
    ('gain_extending', 0.0), ('gain_retracting', float('nan')), ('gain_extending', float('inf')),
    ('dead_zone_width_extending', 2.0), ('dead_zone_width_retracting', -0.1),
    ('dead_zone_width_retracting', float('nan')),
])
def test_bad_direction_dependent_parameters_are_refused(name, value):
    from hydraulic_controllers.core.crane_feedforward import CraneControllerConfig

    with pytest.raises(ValueError, match=name):
        CraneControllerConfig(direction_dependent=True, **{name: value})
