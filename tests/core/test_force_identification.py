"""Force-actuator identification (Conrad & Jensen's linear model): synthetic data, the
nonlinear plant under the force excitation, bad records, and the design from the result."""

from __future__ import annotations

import math

import numpy as np
import pytest
from force_experiments import excite, experiment, varied

from hydraulic_identification.core.force_excitation import (ForceExcitationConfig,
                                                            ForceExcitationSignal)
from hydraulic_identification.core.force_model import (ForceExperiment, controller_parameters,
                                                       design_parameters, identify_force_model,
                                                       simulate_force_model)
from hydraulic_identification.core.fit_quality import (IdentificationError,
                                                       InsufficientExcitationError)
from hydraulic_models.conrad_jensen import DESIGN_MODEL_FIELDS, ConradJensenParameters

PAPER = ConradJensenParameters()
TRUE_DELAY_S = 1.3e-3      # one 1 ms sample + the plant's 0.3 ms transport delay


def _synthetic(params, rod=True, seconds=3.0):
    t = np.arange(int(seconds / 1e-3)) * 1e-3
    signal = ForceExcitationSignal(ForceExcitationConfig())
    hold = 500.0 * params.total_leakage_m3_per_s_pa / (
        params.piston_area_m2 * params.flow_gain_at(500.0 / params.piston_area_m2))
    u = hold + np.array([signal.at(x) for x in t])
    v = (5e-4 * 2 * math.pi * 2 * np.cos(2 * math.pi * 2 * t)) if rod else np.zeros_like(t)
    force = simulate_force_model(params, t, u, v, dead_time_s=TRUE_DELAY_S)
    return ForceExperiment(t, u, force, v)


def test_recovers_a_known_linear_model_exactly():
    truth = varied({'valve_time_constant_1_s': 1.25, 'valve_time_constant_2_s': 0.8,
                    'pressure_time_constant_s': 0.75, 'total_leakage_m3_per_s_pa': 1.2,
                    'flow_gain_coefficient': 0.9})
    fit = identify_force_model(_synthetic(truth), truth.piston_area_m2, truth.supply_pressure_pa)
    assert fit.success and fit.adequate
    for name in ('valve_time_constant_1_s', 'valve_time_constant_2_s', 'pressure_time_constant_s',
                 'total_leakage_m3_per_s_pa'):
        assert getattr(fit, name) == pytest.approx(getattr(truth, name), rel=1e-6), name
    assert fit.dead_time_s == pytest.approx(TRUE_DELAY_S, rel=1e-6)
    assert fit.capacitance_m3_per_pa == pytest.approx(
        truth.total_leakage_m3_per_s_pa * truth.pressure_time_constant_s, rel=1e-6)
    kq = truth.flow_gain_at(500.0 / truth.piston_area_m2)
    assert fit.flow_gain_m3_per_s_a == pytest.approx(kq, rel=1e-6)
    assert fit.working_force_n == pytest.approx(500.0, abs=5.0)
    assert all(math.isfinite(e) for e in fit.stderr.values())


def test_with_the_rod_held_only_kq_over_c_and_the_lags_are_identified():
    fit = identify_force_model(_synthetic(PAPER, rod=False), PAPER.piston_area_m2,
                               PAPER.supply_pressure_pa)
    assert not fit.velocity_identified
    assert math.isnan(fit.flow_gain_m3_per_s_a) and math.isnan(fit.capacitance_m3_per_pa)
    capacitance = PAPER.total_leakage_m3_per_s_pa * PAPER.pressure_time_constant_s
    kq = PAPER.flow_gain_at(500.0 / PAPER.piston_area_m2)
    assert fit.flow_gain_per_capacitance == pytest.approx(kq / capacitance, rel=1e-6)
    assert fit.pressure_time_constant_s == pytest.approx(PAPER.pressure_time_constant_s,
                                                         rel=1e-6)
    # The design model keeps the paper's ct and scales kq to the identified kq / C.
    params = design_parameters(fit)
    assert params.total_leakage_m3_per_s_pa == PAPER.total_leakage_m3_per_s_pa
    assert params.flow_gain_coefficient == pytest.approx(PAPER.flow_gain_coefficient, rel=1e-3)


@pytest.fixture(scope='module')
def nonlinear_record():
    truth = varied({'valve_time_constant_1_s': 1.2, 'pressure_time_constant_s': 0.8,
                    'flow_gain_coefficient': 1.15, 'total_leakage_m3_per_s_pa': 0.85})
    return truth, excite(truth)


def test_nonlinear_plant_under_the_excitation_gives_the_parameters_within_10_percent(
        nonlinear_record):
    truth, rows = nonlinear_record
    fit = identify_force_model(experiment(rows), truth.piston_area_m2, truth.supply_pressure_pa)
    assert fit.success and fit.adequate, fit.quality.reason
    # Stated tolerance (docs/hydraulic_identification.md): 10 % on T1, T3, ct, C, kq; the sum
    # T1 + T2 within 10 % (T2 alone trades against the delay).
    for name in ('valve_time_constant_1_s', 'pressure_time_constant_s',
                 'total_leakage_m3_per_s_pa', 'flow_gain_coefficient'):
        assert getattr(fit, name) == pytest.approx(getattr(truth, name), rel=0.10), name
    assert fit.valve_time_constant_sum_s == pytest.approx(
        truth.valve_time_constant_1_s + truth.valve_time_constant_2_s, rel=0.10)
    assert fit.capacitance_m3_per_pa == pytest.approx(
        truth.total_leakage_m3_per_s_pa * truth.pressure_time_constant_s, rel=0.10)
    assert 0.5e-3 < fit.dead_time_s < 2.5e-3
    assert fit.explained_variance > 0.99
    frequency, measured, model, coherence = fit.frequency_response()
    band = (frequency > 3) & (frequency < 100) & (coherence > 0.9)
    assert np.count_nonzero(band) > 10
    assert np.median(np.abs(np.abs(measured[band]) / np.abs(model[band]) - 1)) < 0.1


def test_controller_parameters_are_the_design_model_under_the_controller_names(
        nonlinear_record):
    truth, rows = nonlinear_record
    fit = identify_force_model(experiment(rows), truth.piston_area_m2, truth.supply_pressure_pa)
    pushed = controller_parameters(fit)
    params = design_parameters(fit)
    assert set(pushed) == set(DESIGN_MODEL_FIELDS)
    assert pushed['model_valve_time_constant_1_s'] == params.valve_time_constant_1_s
    assert pushed['model_flow_gain_coefficient'] == params.flow_gain_coefficient


def test_a_record_without_excitation_is_refused_with_the_reason():
    t = np.arange(1000) * 1e-3
    data = ForceExperiment(t, np.full_like(t, 1.4e-4), np.full_like(t, 500.0), np.zeros_like(t))
    with pytest.raises(InsufficientExcitationError, match='no excitation'):
        identify_force_model(data, PAPER.piston_area_m2, PAPER.supply_pressure_pa)


def test_malformed_records_and_arguments_are_refused():
    t = np.arange(1000) * 1e-3
    with pytest.raises(IdentificationError, match='at least'):
        ForceExperiment(t[:50], t[:50], t[:50], t[:50])
    with pytest.raises(IdentificationError, match='equally spaced'):
        ForceExperiment(np.concatenate([t[:500], t[600:]]), t[:900], t[:900], t[:900])
    with pytest.raises(IdentificationError, match='non-finite'):
        ForceExperiment(t, np.full_like(t, np.nan), t, t)
    data = _synthetic(PAPER, seconds=1.0)
    with pytest.raises(IdentificationError, match='piston_area_m2'):
        identify_force_model(data, 0.0, PAPER.supply_pressure_pa)


def test_excitation_signal_peak_band_end_and_limit():
    config = ForceExcitationConfig(amplitude_a=1e-4, settle_s=0.1, duration_s=1.0)
    signal = ForceExcitationSignal(config)
    values = np.array([signal.at(t) for t in np.arange(0.0, 1.0, 1e-4)])
    assert np.max(np.abs(values)) == pytest.approx(1e-4, rel=1e-2)
    assert signal.at(1.0) == 0.0 and signal.at(-0.1) == 0.0 and signal.at(math.nan) == 0.0
    assert signal.command(1.1, 0.0, 1e-3) == 0.0          # past the end: 0 A
    assert signal.command(0.0, math.inf, 1e-3) == 0.0     # a bad force: 0 A
    hard = ForceExcitationSignal(ForceExcitationConfig(current_limit_a=1e-4,
                                                       amplitude_a=1e-4,
                                                       hold_gain_a_per_n=1e-3))
    assert hard.command(0.0, -1e6, 1e-3) == pytest.approx(1e-4)   # clamped
    prbs = ForceExcitationSignal(ForceExcitationConfig(signal='prbs', amplitude_a=2e-5))
    levels = {round(prbs.at(t) * 1e6, 6) for t in np.arange(0.0, 1.0, 1e-3)}
    assert levels == {-20.0, 20.0}
    with pytest.raises(ValueError, match='band_low_hz'):
        ForceExcitationConfig(band_low_hz=200.0)
    with pytest.raises(ValueError, match='exceeds current_limit_a'):
        ForceExcitationConfig(amplitude_a=0.1)


# --- the CLI: a bag in, table, figures and json out; every bad bag one line, exit 2 ---------

@pytest.fixture(scope='module')
def force_bag(tmp_path_factory, nonlinear_record):
    from force_experiments import write_force_bag
    path = tmp_path_factory.mktemp('bags') / 'force_excitation'
    write_force_bag(path, nonlinear_record[1])
    return path


def test_cli_identifies_a_bag_and_writes_json_and_three_figures(force_bag, nonlinear_record,
                                                                 tmp_path, capsys):
    import json

    from hydraulic_identification.identify_force_bag import main
    truth = nonlinear_record[0]
    assert main([str(force_bag), '--out', str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert 'fit quality: ADEQUATE' in out and 'model_flow_gain_coefficient:=' in out
    result = json.loads((tmp_path / 'force_identification.json').read_text())
    assert result['valve_time_constant_1_s'] == pytest.approx(truth.valve_time_constant_1_s,
                                                              rel=0.1)
    assert result['force_controller_parameters']['model_pressure_time_constant_s'] == \
        pytest.approx(truth.pressure_time_constant_s, rel=0.1)
    for name in ('force_fit.png', 'force_residuals.png', 'force_frequency_response.png'):
        assert (tmp_path / name).stat().st_size > 10_000


@pytest.mark.parametrize('case, expected', [
    ('missing', 'no such bag'),
    ('empty_dir', 'not a rosbag2 bag'),
    ('crane', 'has no topic /actuator_state'),
    ('no_excitation', 'no excitation'),
])
def test_cli_bad_bags_give_one_line_and_exit_2(case, expected, tmp_path, capsys):
    from pathlib import Path

    from force_experiments import write_force_bag

    from hydraulic_identification.identify_force_bag import main
    repo = Path(__file__).resolve().parents[2]
    bag = {'missing': tmp_path / 'nothing', 'empty_dir': tmp_path,
           'crane': repo / 'bags' / 'crane_excitation_0p2hz',
           'no_excitation': tmp_path / 'quiet'}[case]
    if case == 'no_excitation':
        rows = np.zeros((600, 5))
        rows[:, 0] = np.arange(600) * 1e-3
        rows[:, 1] = 1e-4
        rows[:, 2] = 500.0
        write_force_bag(bag, rows)
    out = tmp_path / 'out'
    assert main([str(bag), '--out', str(out)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], captured.err
    assert 'Traceback' not in captured.err
    assert not (out / 'force_identification.json').exists()


def test_the_five_strategies_design_from_the_identified_model(nonlinear_record):
    from hydraulic_controllers.core.conrad_jensen_force import (ForceControlSpec,
                                                                design_force_control)
    truth, rows = nonlinear_record
    fit = identify_force_model(experiment(rows), truth.piston_area_m2, truth.supply_pressure_pa)
    identified = design_force_control(ForceControlSpec(params=design_parameters(fit)))
    true = design_force_control(ForceControlSpec(params=truth))
    paper = design_force_control(ForceControlSpec())
    for design in (identified, true, paper):
        assert design.spectral_radius('state_feedback_integral') < 1.0
    # The identified design is nearer the true-model design than the paper's is.
    def distance(a, b):
        return float(np.linalg.norm((a.costate_state_gain - b.costate_state_gain)
                                    / b.costate_state_gain))
    assert distance(identified, true) < distance(paper, true)
    assert identified.feedforward_gain == pytest.approx(true.feedforward_gain, rel=0.05)
