"""The loader-crane joint simulator: closed-form checks of each part of the model."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hydraulic_scenarios.core.response_metrics import fit_sinusoid
from hydraulic_plant_sim.core.crane_joint import (CraneJointConfig, CraneJointModel,
                                                  dead_zone)

DT_S = 1e-3


def run(config: CraneJointConfig, inputs, dt_s: float = DT_S):
    model = CraneJointModel(config)
    out = []
    for u in inputs:
        model.step(u, dt_s)
        out.append(model.measurement())
    return model, out


def test_dead_zone_is_the_papers_eq_1():
    assert dead_zone(0.2, 0.5) == 0.0
    assert dead_zone(-0.25, 0.5) == 0.0
    assert dead_zone(0.8, 0.5) == pytest.approx(0.55)
    assert dead_zone(-0.8, 0.5) == pytest.approx(-0.55)
    assert dead_zone(0.3, 0.0) == 0.3


def test_regression_default_parameters_keep_their_calibration_to_table_one():
    # The defaults were chosen to land near Table I (calibrated, not predicted).
    config = CraneJointConfig()
    assert config.gain_m_per_s == pytest.approx(0.0333, abs=5e-5)
    assert config.dead_zone_width == 0.5
    assert 0.09 <= config.aggregated_lag_s(0.2) <= 0.11
    assert 0.09 <= config.aggregated_lag_s(0.1) <= 0.11
    assert 0.05 < config.hydraulic_damping < 0.2      # lightly damped mode
    assert 2.0 < config.hydraulic_natural_frequency_hz < 8.0


def test_minimal_model_plant_integrates_the_delayed_dead_zone_output_exactly():
    config = CraneJointConfig(residual_dynamics=False, transport_delay_s=0.05)
    model, out = run(config, [0.8] * 2000)
    expected = config.initial_stroke_m + config.gain_m_per_s * (0.8 - 0.25) * (2.0 - 0.05)
    assert out[-1].true_stroke_m == pytest.approx(expected, rel=1e-9)
    # Nothing moves before the delay has passed.
    assert out[48].true_stroke_m == config.initial_stroke_m


def test_input_inside_the_dead_zone_moves_nothing_with_or_without_residual_dynamics():
    for residual in (True, False):
        config = CraneJointConfig(residual_dynamics=residual)
        _model, out = run(config, [0.24 * math.sin(2 * math.pi * 0.5 * k * DT_S)
                                   for k in range(3000)])
        strokes = np.array([m.true_stroke_m for m in out])
        # The gravity load settles the compliance by a few micrometres at most.
        assert np.ptp(strokes) < 1e-5, residual


def test_input_beyond_one_saturates():
    config = CraneJointConfig(residual_dynamics=False, transport_delay_s=0.0)
    _m, saturated = run(config, [3.0] * 500)
    _m, full = run(config, [1.0] * 500)
    assert saturated[-1].true_stroke_m == full[-1].true_stroke_m
    assert saturated[-1].valve_input == 1.0


def test_residual_dynamics_reach_the_minimal_models_velocity_in_steady_state():
    config = CraneJointConfig()
    _model, out = run(config, [0.7] * 4000)
    assert out[-1].true_velocity_m_s == pytest.approx(config.gain_m_per_s * (0.7 - 0.25),
                                                      rel=1e-3)


def test_a_heavier_payload_lowers_the_gain_by_the_orifice_law():
    light = CraneJointConfig()
    heavy = CraneJointConfig(payload_kg=500.0)
    ratio = math.sqrt((heavy.supply_pressure_pa - heavy.load_pressure_pa)
                      / (light.supply_pressure_pa - light.load_pressure_pa))
    assert heavy.gain_m_per_s == pytest.approx(light.gain_m_per_s * ratio, rel=1e-12)
    assert heavy.gain_m_per_s < 0.95 * light.gain_m_per_s
    _m, out = run(heavy, [0.9] * 4000)
    assert out[-1].true_velocity_m_s == pytest.approx(heavy.gain_m_per_s * 0.65, rel=2e-3)


def test_phase_lag_of_the_linear_part_is_the_aggregated_lag():
    # Without the dead zone the joint is linear: velocity / input has the phase of the delay,
    # the spool and the hydraulic mode; aggregated_lag_s is that phase as a delay.
    config = CraneJointConfig(dead_zone_width=0.0, encoder_noise_m=0.0,
                              encoder_vibration_amplitude_m=0.0)
    frequency_hz = 0.2
    steps = 15000
    inputs = [0.5 * math.sin(2 * math.pi * frequency_hz * (k + 1) * DT_S) for k in range(steps)]
    _m, out = run(config, inputs)
    t = np.array([m.time_s for m in out])
    velocity = np.array([m.true_velocity_m_s for m in out])
    keep = t > 5.0
    fit = fit_sinusoid(t[keep], velocity[keep], frequency_hz)
    # u = 0.5 sin(w t): velocity = K 0.5 |G| sin(w t - phase).
    lag_s = -fit.phase_rad / (2 * math.pi * frequency_hz)
    assert lag_s == pytest.approx(config.aggregated_lag_s(frequency_hz), abs=1e-3)
    assert fit.amplitude == pytest.approx(0.5 * config.gain_m_per_s, rel=5e-3)


def test_encoder_updates_every_6_to_12_ms_and_holds_its_value_in_between():
    config = CraneJointConfig(seed=7)
    _m, out = run(config, [0.9] * 3000)
    stamps = np.array([m.stroke_time_s for m in out])
    counts = np.array([m.stroke_update_count for m in out])
    update_times = np.unique(stamps)
    intervals = np.diff(update_times)
    assert intervals.min() >= 0.006 - 1e-12 and intervals.max() <= 0.012 + 1e-12
    assert 0.0085 < intervals.mean() < 0.0095               # uniform: mean 9 ms
    assert np.all(stamps <= np.array([m.time_s for m in out]) + 1e-12)
    changed = np.diff(counts) > 0
    strokes = np.array([m.stroke_m for m in out])
    assert np.all(np.diff(strokes)[~changed] == 0.0)         # held between updates
    assert np.all(np.diff(counts) <= 1)


def test_encoder_value_is_the_stroke_at_its_own_update_time():
    config = CraneJointConfig(residual_dynamics=False, transport_delay_s=0.0,
                              encoder_noise_m=0.0, encoder_vibration_amplitude_m=0.0)
    _m, out = run(config, [1.0] * 500)
    velocity = config.gain_m_per_s * 0.75
    for m in out[20:]:
        assert m.stroke_m == pytest.approx(config.initial_stroke_m + velocity * m.stroke_time_s,
                                           abs=1e-12)


def test_same_seed_same_run_and_noise_levels_do_not_move_the_update_times():
    base = CraneJointConfig(seed=3)
    _m, first = run(base, [0.6] * 1500)
    _m, again = run(base, [0.6] * 1500)
    assert [m.stroke_m for m in first] == [m.stroke_m for m in again]
    _m, other_seed = run(dataclasses.replace(base, seed=4), [0.6] * 1500)
    assert [m.stroke_time_s for m in first] != [m.stroke_time_s for m in other_seed]
    _m, quieter = run(dataclasses.replace(base, encoder_noise_m=0.0), [0.6] * 1500)
    assert [m.stroke_time_s for m in first] == [m.stroke_time_s for m in quieter]


def test_encoder_noise_has_the_configured_spread():
    config = CraneJointConfig(encoder_noise_m=2e-4, encoder_vibration_amplitude_m=3e-4, seed=11)
    _m, out = run(config, [0.0] * 60000)
    values = {m.stroke_update_count: m.stroke_m - m.true_stroke_m for m in out}
    spread = np.std(list(values.values()))
    expected = math.sqrt(2e-4 ** 2 + 3e-4 ** 2 / 2)   # white + sinusoid of random phase
    assert spread == pytest.approx(expected, rel=0.1)


def test_reconfigure_keeps_the_state():
    model = CraneJointModel(CraneJointConfig())
    for _ in range(500):
        model.step(0.9, DT_S)
    before = model.measurement()
    model.reconfigure(CraneJointConfig(payload_kg=300.0))
    after = model.measurement()
    assert after.true_stroke_m == before.true_stroke_m and after.time_s == before.time_s


def test_the_realism_options_are_off_by_default():
    config = CraneJointConfig()
    assert (config.coulomb_friction_n, config.stiction_force_n, config.area_ratio,
            config.load_dependent_gain) == (0.0, 0.0, 1.0, False)
    assert config.retracting_gain_m_per_s == config.gain_m_per_s


def _at_rest_then_loaded(config: CraneJointConfig, extra_load_n: float, steps: int = 3000):
    model = CraneJointModel(config)
    for _ in range(200):
        model.step(0.0, DT_S)
    before = model.measurement()
    model.reconfigure(dataclasses.replace(config, boom_weight_n=config.boom_weight_n
                                          + extra_load_n))
    for _ in range(steps):
        model.step(0.0, DT_S)
    return before, model.measurement()


def test_stiction_holds_the_joint_while_the_load_change_is_below_the_breakaway_force():
    config = CraneJointConfig(coulomb_friction_n=2000.0, stiction_force_n=3000.0)
    before, after = _at_rest_then_loaded(config, 2900.0)
    assert after.true_stroke_m == before.true_stroke_m      # stuck: not a micrometre
    assert after.true_velocity_m_s == 0.0
    assert after.pressure_pa == before.pressure_pa          # valve closed, nothing moves
    # Beyond the breakaway force it slides; without friction any load change sags it.
    _b, slid = _at_rest_then_loaded(config, 3100.0)
    _b, free = _at_rest_then_loaded(CraneJointConfig(), 2900.0)
    assert slid.true_stroke_m < before.true_stroke_m - 1e-6
    assert free.true_stroke_m < before.true_stroke_m - 1e-6


def test_coulomb_friction_adds_its_force_to_the_steady_chamber_pressure():
    config = CraneJointConfig(coulomb_friction_n=2000.0, stiction_force_n=3000.0)
    _m, out = run(config, [0.7] * 4000)
    v = out[-1].true_velocity_m_s
    assert v == pytest.approx(config.gain_m_per_s * (0.7 - 0.25), rel=1e-3)
    # Steady: A p = F_load + b v + Fc.
    expected_pa = (config.load_force_n + config.viscous_friction_n_s_per_m * v
                   + config.coulomb_friction_n) / config.piston_area_m2
    assert out[-1].pressure_pa == pytest.approx(expected_pa, rel=1e-4)


def test_friction_needs_the_residual_dynamics():
    with pytest.raises(ValueError, match='residual_dynamics'):
        CraneJointConfig(residual_dynamics=False, coulomb_friction_n=10.0)
    with pytest.raises(ValueError, match='stiction_force_n'):
        CraneJointConfig(coulomb_friction_n=2000.0, stiction_force_n=1000.0)


@pytest.mark.parametrize('ratio', [0.64, 0.9])
def test_single_rod_cylinder_retracts_faster_by_the_inverse_area_ratio(ratio):
    minimal = CraneJointConfig(residual_dynamics=False, area_ratio=ratio)
    _m, out_ = run(minimal, [0.8] * 200)
    _m, in_ = run(minimal, [-0.8] * 200)
    assert -in_[-1].true_velocity_m_s / out_[-1].true_velocity_m_s == pytest.approx(
        1.0 / ratio, rel=1e-12)
    assert minimal.retracting_gain_m_per_s == pytest.approx(minimal.gain_m_per_s / ratio)
    full = CraneJointConfig(area_ratio=ratio)
    _m, out_ = run(full, [0.8] * 4000)
    _m, in_ = run(full, [-0.8] * 4000)
    assert out_[-1].true_velocity_m_s == pytest.approx(full.gain_m_per_s * 0.55, rel=1e-3)
    assert in_[-1].true_velocity_m_s == pytest.approx(-full.retracting_gain_m_per_s * 0.55,
                                                      rel=1e-3)


def test_load_dependent_gain_follows_the_chamber_pressure():
    config = CraneJointConfig(load_dependent_gain=True, viscous_friction_n_s_per_m=1e6)
    # Steady extension: v = K0 phi sqrt(1 - p / ps) with A p = F_load + b v (fixed point).
    phi = 0.9 - 0.25
    v = config.gain_m_per_s * phi
    for _ in range(50):
        pressure = (config.load_force_n + config.viscous_friction_n_s_per_m * v) \
            / config.piston_area_m2
        v = config.no_load_gain_m_per_s * phi * math.sqrt(1.0 - pressure
                                                          / config.supply_pressure_pa)
    _m, out = run(config, [0.9] * 4000)
    assert out[-1].true_velocity_m_s == pytest.approx(v, rel=1e-4)
    assert out[-1].true_velocity_m_s < 0.99 * config.gain_m_per_s * phi   # the friction costs
    _m, static = run(dataclasses.replace(config, load_dependent_gain=False), [0.9] * 4000)
    assert static[-1].true_velocity_m_s == pytest.approx(config.gain_m_per_s * phi, rel=1e-3)


def test_loader_crane_preset_turns_every_option_on():
    config = CraneJointConfig.loader_crane(payload_kg=200.0)
    assert config.coulomb_friction_n > 0.0 and config.stiction_force_n > config.coulomb_friction_n
    assert config.area_ratio < 1.0 and config.load_dependent_gain
    assert config.payload_kg == 200.0 and config.dead_zone_width == 0.5


def test_adapter_preset_refuses_a_row_it_would_override():
    from hydraulic_plant_sim.plants.crane_joint import PARAMETERS, build_config

    values = {spec.name: spec.default for spec in PARAMETERS}
    assert build_config(values) == CraneJointConfig()
    assert build_config({**values, 'crane_preset': 'loader_crane'}) \
        == CraneJointConfig.loader_crane()
    with pytest.raises(ValueError, match='crane_area_ratio is set by crane_preset'):
        build_config({**values, 'crane_preset': 'loader_crane', 'crane_area_ratio': 0.5})


@pytest.mark.parametrize('field, value, words', [
    ('dead_zone_width', 2.0, 'dead_zone_width'),
    ('encoder_max_interval_s', 0.001, 'encoder_max_interval_s'),
    ('payload_kg', 1e5, 'supply pressure'),
    ('seed', -1, 'seed'),
    ('transport_delay_s', float('nan'), 'transport_delay_s'),
    ('area_ratio', 0.0, 'area_ratio'),
    ('area_ratio', 1.5, 'area_ratio'),
    ('load_dependent_gain', 1, 'load_dependent_gain'),
])
def test_invalid_configurations_are_refused_naming_the_culprit(field, value, words):
    with pytest.raises(ValueError, match=words):
        CraneJointConfig(**{field: value})


def test_step_refuses_non_finite_input():
    model = CraneJointModel(CraneJointConfig())
    with pytest.raises(ValueError, match='valve_input'):
        model.step(float('nan'), DT_S)
