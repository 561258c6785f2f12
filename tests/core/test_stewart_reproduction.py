"""hydraulic_scenarios.reproduction.stewart: the run list and the doc blocks rendered from
synthetic metrics.json files (no scenario is run here)."""

from __future__ import annotations

import json
import math

import pytest

from hydraulic_scenarios.reproduction import stewart
from hydraulic_scenarios.stewart_scenario import main as scenario_main

AXES = ('x', 'y', 'z', 'roll', 'pitch', 'yaw')


def _metrics(name: str, index: int) -> dict:
    """Distinct numbers per run: axis i of run k has error (k + 1) * 1e-3 * (i + 1)."""
    scale = (index + 1) * 1e-3
    per_axis = {axis: scale * (i + 1) for i, axis in enumerate(AXES)}
    heavy = name.startswith('heavy')
    integral = name != 'heavy_thesis_law'
    return {
        'samples': 4001,
        'scenario': {'duration_s': 4.0, 'leg_length_noise_m': 1e-5, 'force_noise_n': 10.0,
                     'pressure_noise_pa': 1e4,
                     'plant_parameters': {
                         'stewart_platform_mass_kg': 200.0 if heavy else 180.0,
                         'stewart_platform_inertia_kg_m2': [9.0, 9.0, 15.0],
                         'stewart_servo_gain_m_per_a': 0.09, 'stewart_platform_radius_m': 0.2525,
                         'stewart_base_half_angle_rad': math.radians(15.5)},
                     'controller_parameters': {
                         'kp': [157528.0] * 3 + [7876.0] * 2 + [13127.0],
                         'kd': [9186.0] * 6, 'lam': [12.25] * 6,
                         'ki': [2205141.0 if integral else 0.0] * 6, 'k_tau': 73.5,
                         'integral_limit': [1471.5] * 3 + [367.9] * 3}},
        'conditions': {'plant': 'mismatch', 'gains': 'oil_column',
                       'gain_rule': {'posture': [0.0, 0.0, 0.85, 0.0, 0.0, 0.0], 'ratio': 3.0,
                                     'oil_column_rad_s': 73.49, 'omega_rad_s': 24.50,
                                     'integral': integral},
                       'model': {'mass_kg': 150.0, 'inertia_kg_m2': [7.5, 7.5, 12.5],
                                 'servo_gain_m_per_a': 0.1, 'platform_radius_m': 0.25,
                                 'base_half_angle_rad': math.radians(15.0),
                                 'gravity_m_s2': 9.81},
                       'observer_eigenvalues_per_s': [-45.0, -96.0]},
        'estimation': {'below_1mm_xz_from_s': 0.104 if index != 2 else None,
                       'max_abs_error_after_0_2_s': per_axis},
        'tracking': {'max_abs_error': per_axis, 'mean_error': {a: -v for a, v in per_axis.items()}},
        'force_tracking_leg_1': {'rms_error_n': 100.0 * (index + 1),
                                 'desired_range_n': [-500.0, 900.0]},
        'observer_vs_newton_raphson': {
            'max_abs_difference_after_0_2_s': per_axis,
            'observer_max_abs_error_after_0_2_s': per_axis,
            'newton_raphson_max_abs_error': per_axis,
            'newton_raphson_failures': index, 'observer_invalid_after_0_2_s': 10 * index},
    }


@pytest.fixture
def out_dir(tmp_path):
    for index, name in enumerate(stewart.RUN_NAMES):
        (tmp_path / name).mkdir()
        (tmp_path / name / 'metrics.json').write_text(json.dumps(_metrics(name, index)))
    return tmp_path


def test_every_run_writes_into_its_own_subdirectory_of_out():
    assert len(stewart.RUNS) == len(stewart.RUN_NAMES) == len(set(stewart.RUN_NAMES))
    for name, run in zip(stewart.RUN_NAMES, stewart.RUNS):
        assert run[0] == 'stewart_scenario'
        out = run[run.index('--out') + 1]
        assert out == '{out}/' + name
        assert out.format(out='/x') == f'/x/{name}'


def test_every_run_is_a_command_line_the_scenario_accepts(monkeypatch):
    # Parse each run's arguments with the scenario's own parser, stopping before it runs.
    import hydraulic_scenarios.stewart_scenario as scenario

    seen = []

    def stop(scenario_config, out, progress=True):
        seen.append((scenario_config, out))
        raise SystemExit(0)

    monkeypatch.setattr(scenario, 'run_stewart_scenario', stop)
    for run in stewart.RUNS:
        with pytest.raises(SystemExit):
            scenario_main([arg.format(out='/tmp/nowhere') for arg in run[1:]])
    assert len(seen) == len(stewart.RUNS)
    headline = dict(zip(stewart.RUN_NAMES, seen))['mismatch_tracking'][0]
    assert headline.plant_parameters == scenario.PLANT_MISMATCH
    assert headline.leg_length_noise_m > 0 and headline.pressure_noise_pa > 0
    assert max(headline.controller_parameters['ki']) > 0


def test_render_gives_every_block_from_the_metrics_files(out_dir):
    blocks = stewart.render(out_dir)
    assert set(blocks) == {'conditions', 'tracking', 'estimation', 'observer_vs_newton_raphson',
                           'gravity'}
    # Headline (run 0) x error 1.00 mm, matched (run 2) 3.00 mm, exact valve (run 4) 5.00 mm.
    row = next(line for line in blocks['tracking'].splitlines() if line.startswith('| x |'))
    assert row == '| x | +-4 mm | 1.00 mm | 3.00 mm | 5.00 mm |'
    assert 'x 0.25' in blocks['tracking']                     # 1 mm / 4 mm
    # Headline errors 1, 2, 3, 4, 5, 6 mm / mrad: x 0.25, y 0.4, roll 0.13, pitch 0.17, yaw 0.6.
    assert 'missed on x, roll, pitch (why' in blocks['tracking']
    assert '**prediction**' in blocks['tracking']
    assert '0.104 s | never |' in blocks['estimation']       # matched run 2 never settled
    assert '**built in by a calibration**' in blocks['estimation']
    # Observer vs NR: mismatch_pitch is run 1 (pitch 5 * 2e-3 rad), matched_pitch run 3.
    assert '| max \\|observer - NR\\|, pitch | ~0.01 rad | 10.00 mrad | 20.00 mrad |' \
        in blocks['observer_vs_newton_raphson']
    assert '| 180 kg |' in blocks['conditions'] and '0.09 m/A' in blocks['conditions']
    assert '73.5 rad/s' in blocks['conditions']
    assert '200 kg plant on the 150 kg model' in blocks['gravity']
    for block in blocks.values():
        assert 'nan' not in block and 'None' not in block


def test_the_gravity_block_shows_the_prediction_beside_the_run(out_dir):
    from hydraulic_controllers.core.stewart_backstepping import steady_heave_error

    predicted = steady_heave_error(200.0, 150.0, 157528.0, 9186.0, 12.25, (-45.0, -96.0))
    row = next(line for line in stewart.render(out_dir)['gravity'].splitlines()
               if line.startswith("| thesis' law"))
    index = stewart.RUN_NAMES.index('heavy_thesis_law')
    assert f'| {predicted * 1e3:.2f} mm | {-(index + 1) * 3:.2f} mm |' in row


def test_render_names_a_missing_run(out_dir):
    (out_dir / 'matched_pitch' / 'metrics.json').unlink()
    with pytest.raises(FileNotFoundError, match='matched_pitch'):
        stewart.render(out_dir)


def test_the_page_states_the_gain_rule_and_the_predicted_heave_errors():
    # docs/reproduction/stewart.md: the gains and the two predicted steady z errors are
    # computed (no run); they must be what the rule and steady_heave_error give today, to the
    # printed digit. (The figures of the lockstep runs beside them are not pinned: seven
    # four-process runs of 4-6 s simulated, too slow for the suite.)
    import re

    from hydraulic_controllers.core.stewart_backstepping import steady_heave_error
    from hydraulic_scenarios.stewart_scenario import _MODEL, rule_gains
    from page_figures import page_block, states
    from stewart_observer.core.observer import ObserverConfig

    text = ' '.join(page_block('reproduction/stewart.md', 'conditions').split())
    gains, rule = rule_gains(integral=True)
    stated = re.search(
        r'omega_h = ([\d.]+) rad/s, so K_tau = ([\d.]+) 1/s and every axis at a triple pole '
        r'-omega_h / 3 = -([\d.]+) rad/s: Kp = (\d+) N/m \(x y z\), (\d+) / (\d+) N m/rad '
        r'\(roll pitch / yaw\), Kd = (\d+) N s/m, lam = ([\d.]+) 1/s, Ki = (\d+) N/\(m s\)',
        text)
    assert stated, 'the gain rule sentence'
    for printed, value in zip(stated.groups(), (
            rule['oil_column_rad_s'], gains['k_tau'], rule['omega_rad_s'], gains['kp'][0],
            gains['kp'][3], gains['kp'][5], gains['kd'][0], gains['lam'][0], gains['ki'][0]),
            strict=True):
        assert states(printed, value), (printed, value)
    rows = [line for line in page_block('reproduction/stewart.md', 'gravity').splitlines()
            if line.startswith("| thesis' law") or line.startswith('| with integral')]
    for row, integral in zip(rows, (False, True), strict=True):
        law, _rule = rule_gains(integral=integral)
        predicted = steady_heave_error(
            200.0, _MODEL.mass_kg, law['kp'][2], law['kd'][2], law['lam'][2],
            ObserverConfig().eigenvalues_per_s, integral=integral,
            gravity_m_s2=_MODEL.gravity_m_s2, integral_limit_n=law['integral_limit'][2])
        kp_z = re.search(r'Kp_z = (\d+) N/m', row)[1]
        assert states(kp_z, law['kp'][2]), row
        assert states(row.split('|')[2].strip().removesuffix(' mm'), predicted, scale=1e3), row
        if integral:
            assert states(re.search(r'clamped at (\d+) N', row)[1], law['integral_limit'][2])
