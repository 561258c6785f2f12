"""The Yaman PWM force-sensor page's lockstep runs in-process (plant core + controller law, as
the lockstep graph runs them, through ``pwm_scenario``'s own option handling and analysis):
the figures of docs/reproduction/yaman_pwm.md's ``reproduce:pulse`` and ``reproduce:step``
blocks against ``tests/yaman_pwm_reference_runs.json`` (see
``tests/yaman_pwm_reference_runs.py``), and the same figures beside the paper at the page's
tolerances.

Pinned here: all seven runs (25 lockstep runs of 1.5 or 4 s; about 7 s on an idle 2-core
machine). Each figure may move by what another CPU's rounding can do to it - the file's
tolerance - and no more. The comparisons with the paper read the file's figures (what the
cores give, by the pins); where the page reports a miss, the comparison is an expected
failure, strict: a figure that starts to match fails here until the page and this file are
brought up to date. The disturbance table (from the committed run before the physical
limits) stays with ``test_yaman_pwm_page.py``.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import yaman_pwm_reference_runs as reference_runs
from hydraulic_scenarios.core.pwm_run_analysis import (PAPER_BAND_UM, PAPER_PISTON_BAND_MM,
                                                       PAPER_TIME_CONSTANT_S)
from page_figures import DOCS, page_block
from yaman_pwm_reference_runs import PATH, RUNS, deviations, reference_run, study

REFERENCE = json.loads(PATH.read_text())
PAGE = 'reproduction/yaman_pwm.md'
PULSE_RUNS = [name for name in RUNS if study(name) == 'pulse']
STEP_RUNS = [name for name in RUNS if study(name) == 'step']


def stored(name: str, key: str):
    """A figure as the reference file holds it."""
    return REFERENCE['runs'][name]['figures'][key]


def test_the_reference_file_matches_the_runs_it_describes():
    assert set(REFERENCE['runs']) == set(RUNS)
    assert (REFERENCE['perturbations'], REFERENCE['margin'], REFERENCE['floor_ulps']) \
        == (reference_runs.PERTURBATIONS, reference_runs.MARGIN, reference_runs.FLOOR_ULPS)
    for name, entry in REFERENCE['runs'].items():
        numeric = {k for k, v in entry['figures'].items() if not reference_runs._exact(v)}
        assert set(entry['tolerance']) == numeric, name
        assert all(value > 0 for value in entry['tolerance'].values()), name
        assert all(entry['figures'][k] is True for k in entry['figures']
                   if k.endswith('/complete')), name
        if study(name) == 'pulse':
            # The count-valued figures are pinned by the floor because no reading lies near a
            # count's boundary (what --write checks before it writes).
            for run, margin in entry['quantization_margin_m'].items():
                assert margin > reference_runs.MARGIN * entry['true_deflection_spread_m'][run]


@pytest.mark.parametrize('name', sorted(RUNS))
def test_lockstep_run_gives_its_reference_figures(name):
    got = reference_run(name)[0]
    assert set(got) == set(REFERENCE['runs'][name]['figures'])
    assert deviations(got, REFERENCE['runs'][name]) == []


def test_a_last_bit_perturbation_moves_the_run_and_stays_within_the_tolerances():
    # The tolerances rest on this: a rounding-sized difference does move the piston step (else
    # they would be the floor alone), and it stays within what the file allows.
    name = 'range_step'
    perturbed, _records = reference_runs.compute(name, (50.0,), perturbation_seed=99)
    assert perturbed['50/time_constant_s'] != stored(name, '50/time_constant_s')
    assert deviations(perturbed, REFERENCE['runs'][name]) == []


def test_a_physically_small_change_of_the_plant_exceeds_the_tolerances():
    # Table 1's valve flow gain Kh 1e-6 higher must show in the piston's tau63: the tolerances
    # leave room for rounding, not for a change of the model.
    from hydraulic_models.yaman import YamanParameters

    name = 'range_step'
    kh = YamanParameters().valve_flow_gain_m3_per_s_a
    changed, _records = reference_runs.compute(
        name, (50.0,), plant_constants={'valve_flow_gain_m3_per_s_a': kh * 1.000001})
    expected = REFERENCE['runs'][name]
    assert abs(changed['50/time_constant_s'] - expected['figures']['50/time_constant_s']) \
        > 100 * expected['tolerance']['50/time_constant_s']


def test_tolerances_are_derived_from_the_perturbed_spread_plus_a_floor(monkeypatch):
    # tolerances() on stand-in runs: a deviation of 3e-6 s -> MARGIN x 3e-6 + floor there; a
    # count-valued pulse figure gets the floor; a perturbation that changes an exact figure,
    # or a true deflection within rounding of a count's boundary, is an error.
    resolution = reference_runs.LVDT_RESOLUTION_M
    floor = reference_runs.FLOOR_ULPS * reference_runs.ULP
    step = {'50/time_constant_s': 0.09, '50/band_mm': 1.1, '50/in_paper_range': False,
            '50/complete': True}
    seeds = []

    def stand_in(name, frequencies=None, perturbation_seed=None):
        seeds.append(perturbation_seed)
        return {**step, '50/time_constant_s': 0.09 + 3e-6}, {}

    monkeypatch.setattr(reference_runs, 'compute', stand_in)
    tolerance = reference_runs.tolerances('range_step', step, {})['tolerance']
    assert seeds == list(range(reference_runs.PERTURBATIONS))
    assert set(tolerance) == {'50/time_constant_s', '50/band_mm'}
    assert tolerance['50/time_constant_s'] == pytest.approx(16 * 3e-6 + floor * 0.09)
    assert tolerance['50/band_mm'] == pytest.approx(floor * 1.1)

    pulse = {'50/band_um': 254.0, '50/settling_time_s': None, '50/complete': True}
    true = np.array([0.0, 100.0, 100.3]) * resolution
    readings = np.round(true / resolution) * resolution

    def record(deflection_m):
        return {'run': {'true_deflection_m': deflection_m,
                        'states': [type('S', (), {'deflection': r})() for r in readings]}}

    monkeypatch.setattr(reference_runs, 'compute', lambda name, perturbation_seed=None: (
        pulse, record(true + 1e-15)))
    result = reference_runs.tolerances('range_fitted', pulse, {'run': (true, readings)})
    assert result['tolerance'] == {'50/band_um': pytest.approx(floor * 254.0)}
    assert result['quantization_margin_m']['run'] == pytest.approx(0.2 * resolution)
    near = true.copy()
    near[1] = (round(near[1] / resolution) + 0.5) * resolution - 1e-18
    monkeypatch.setattr(reference_runs, 'compute', lambda name, perturbation_seed=None: (
        pulse, record(near + 1e-15)))
    with pytest.raises(SystemExit, match='within rounding of an LVDT'):
        reference_runs.tolerances('range_fitted', pulse, {'run': (near, readings)})
    monkeypatch.setattr(reference_runs, 'compute', lambda name, perturbation_seed=None: (
        {**pulse, '50/settling_time_s': 0.21}, record(true)))
    with pytest.raises(SystemExit, match='changes 50/settling_time_s'):
        reference_runs.tolerances('range_fitted', pulse, {'run': (true, readings)})


def test_the_runs_are_the_pages_command_lines():
    # reference_runs hands each of reproduction/yaman_pwm.py's RUNS lines to pwm_scenario.main;
    # every run render reads is one of them.
    from hydraulic_scenarios.reproduction import yaman_pwm

    assert list(RUNS.values()) == yaman_pwm.RUNS
    assert {run for run, _label, _kind in yaman_pwm.CONFIGURATIONS} == set(PULSE_RUNS)
    assert set(STEP_RUNS) == {'identified_step', 'range_step', 'range_step_single_rod'}


# --- the page states these figures -----------------------------------------------------------

@pytest.mark.parametrize('block', ['pulse', 'step'])
def test_the_page_states_the_reference_figures(block):
    # reproduction/yaman_pwm.py's render, fed the reference file's figures (the in-process
    # runs'), writes the page's block digit for digit: the graph's runs gave these figures.
    figures = {name: entry['figures'] for name, entry in REFERENCE['runs'].items()}
    assert reference_runs.render_blocks(figures)[block].strip() \
        == page_block(PAGE, block).strip()


def _text() -> str:
    return ' '.join((DOCS / PAGE).read_text().split())


def _um(name: str, frequency: float) -> str:
    return f'{stored(name, f"{frequency:g}/band_um"):.0f}'


def _ratio(name: str, frequency: float) -> str:
    return f'{stored(name, f"{frequency:g}/band_um") / PAPER_BAND_UM[frequency]:.2f}x'


def _ms(name: str, frequency: float) -> float:
    return 1e3 * stored(name, f'{frequency:g}/time_constant_s')


def _joined(values) -> str:
    return ' / '.join(values)


def test_the_pages_prose_repeats_the_blocks_figures():
    # The sentences under the tables quote their figures: the same figures, as printed.
    text = _text()
    paper = (50.0, 100.0, 200.0)
    counts_um = reference_runs.LVDT_RESOLUTION_M * 1e6
    band = {name: {f: stored(name, f'{f:g}/band_um') for f in paper} for name in PULSE_RUNS}
    assert f'that adds a loop oscillation: {_joined(_um("range_rated", f) for f in paper)} um' \
        in text
    assert (f'brings 100 and 200 Hz within 2x** ({_ratio("range_fitted", 100.0)}, '
            f'{_ratio("range_fitted", 200.0)}); 50 Hz stays at {_ratio("range_fitted", 50.0)}') \
        in text
    assert (f'with the loop\'s delays {_ms("range_step", 200.0):.1f} ms at 200 Hz, '
            f'{_ms("range_step", 100.0):.0f}-{_ms("range_step", 50.0):.0f} ms at 100 / 50 Hz, '
            f'{_ms("range_step", 10.0):.0f} ms at 10 Hz') in text
    single, fitted = band['range_fitted_single_rod'], band['range_fitted']
    assert (f'The carrier bands shrink: {_joined(f"{single[f]:.0f}" for f in paper)} um at '
            f'50 / 100 / 200 Hz against {_joined(f"{fitted[f]:.0f}" for f in paper)} um ('
            + _joined(f'{100 * (single[f] / fitted[f] - 1):.0f}' for f in paper) + ' %') in text
    assert (f'19.5 um: {_joined(f"{single[f] / counts_um:.0f}" for f in paper)} against '
            f'{_joined(f"{fitted[f] / counts_um:.0f}" for f in paper)}') in text
    ratios = _joined(_ratio('range_fitted_single_rod', f) for f in paper)
    assert f'all three come within 2x ({ratios})' in text
    order = (200.0, 100.0, 50.0)
    single_ms = _joined(f'{_ms("range_step_single_rod", f):.1f}' for f in order)
    range_ms = _joined(f'{_ms("range_step", f):.1f}' for f in order)
    assert (f'{single_ms} ms at 200 / 100 / 50 Hz ({_ms("range_step_single_rod", 10.0):.0f} ms '
            f'at 10 Hz) against {range_ms} ms') in text
    # The pulse-frequency study of the paper's P (the bands' first row).
    ten, two_hundred = stored('identified', '10/band_um'), stored('identified', '200/band_um')
    assert f'a limit cycle of {ten:.0f} um, {ten / two_hundred:.1f} times the 200 Hz band' in text
    assert f'{ten:.0f} / {two_hundred:.0f} um in the first row above' in text
    # The piston step with the identified Ga.
    bands = {f: stored('identified_step', f'{f:g}/band_mm') for f in (10.0, 50.0)}
    assert (f'matched ({bands[10.0]:.2f} mm vs 6 mm at 10 Hz; {bands[50.0]:.2f} mm vs 1.5 mm at '
            f'50 Hz, {100 * (bands[50.0] / 1.5 - 1):.0f} %)') in text
    identified = [_ms('identified_step', f) for f in paper]
    assert f'Time constant: {min(identified):.0f}-{max(identified):.0f} ms at 50-200 Hz' in text
    assert f'(by {100 * (_ms("identified_step", 200.0) / 75.0 - 1):.0f} % at 200 Hz)' in text
    settles = [stored(name, f'{f:g}/settling_time_s') for name in PULSE_RUNS for f in paper]
    assert f'Every configuration settles in {min(settles):.2f}-{max(settles):.2f} s' in text


# --- against the paper, at the page's tolerances ----------------------------------------------

RATED_MISS = ('all as stated: the carrier ripple of the integrating piston at the rated pulse '
              'height, 12-20x the paper\'s bands (page: "With every parameter as stated the '
              'bands cannot be reached")')
IDENTIFIED_MISS = ('old default: the 50-200 Hz bands miss the paper by a factor of 4-10, the '
                   'rated current\'s carrier ripple (page: "Not met: the 50-200 Hz bands miss '
                   'the paper by a factor of 4-10")')
FITTED_50_MISS = ('the fit at 100 Hz leaves 50 Hz at 2.12x, just outside (page: "50 Hz stays at '
                  '2.12x, just outside")')
TAU_MISS = {
    'identified_step': 'the identification assumed an unsaturated first-order loop; the valve '
                       'saturates and the loop adds delays: 83-94 ms (page: "Servovalve-piston '
                       'step", Time constant)',
    'range_step': 'a prediction: the saturated piston ramps at Kh Imax / A, tau63 >= 72.6 ms '
                  'before any delay; 79-94 ms (page: "Piston time constant")',
    'range_step_single_rod': 'the two areas move the piston like 392 mm^2: tau63 >= 106 ms, '
                             'away from the paper (page: "Single-rod areas")',
}
TAU_10HZ_MISS = ('at 10 Hz the first 100 ms carrier period is latched before the first command '
                 'arrives: 174 ms and more (page: "Servovalve-piston step")')
SETTLING_MISS = ('"marginally stable about 8 s after power-up": not reproduced, every '
                 'configuration settles in 0.03-0.86 s; nothing in the model takes seconds '
                 '(page)')


def _band_cases(name: str, low: float, high: float, reason: str | None = None,
                exceptions: dict | None = None):
    cases = []
    for frequency in (50.0, 100.0, 200.0):
        why = (exceptions or {}).get(frequency, reason)
        marks = [pytest.mark.xfail(strict=True, reason=why)] if why else []
        cases.append(pytest.param(name, frequency, low, high, marks=marks,
                                  id=f'{name}-{frequency:g}Hz'))
    return cases


@pytest.mark.parametrize('name, frequency, low, high', [
    # The page's "Tolerance aimed for: within 2x of the paper's bands" (the gain chain).
    *_band_cases('range_fitted', 0.5, 2.0, exceptions={50.0: FITTED_50_MISS}),
    *_band_cases('range_fitted_single_rod', 0.5, 2.0),
    *_band_cases('range_rated', 0.5, 2.0, RATED_MISS),
    # The pulse-frequency study's "Tolerance asked: within 30 % of the paper".
    *_band_cases('identified', 0.7, 1.3, IDENTIFIED_MISS),
])
def test_band_within_the_pages_tolerance_of_fig_14(name, frequency, low, high):
    ratio = stored(name, f'{frequency:g}/band_um') / PAPER_BAND_UM[frequency]
    assert low <= ratio <= high


def test_identified_band_falls_with_the_pulse_frequency_and_10hz_limit_cycles():
    # The page: monotonic, and 10 Hz at least 4x the 200 Hz band (no equilibrium) - met.
    bands = [stored('identified', f'{f:g}/band_um') for f in (10.0, 50.0, 100.0, 200.0)]
    assert all(a > b for a, b in zip(bands, bands[1:]))
    assert bands[0] >= 4.0 * bands[-1]


@pytest.mark.parametrize('name', PULSE_RUNS)
@pytest.mark.xfail(strict=True, reason=SETTLING_MISS)
def test_settles_about_8_s_after_the_start_as_the_paper_within_2x(name):
    # The page states no tolerance for it; within 2x, the one it aims for on the bands.
    for frequency in (50.0, 100.0, 200.0):
        settle = stored(name, f'{frequency:g}/settling_time_s')
        assert settle is not None and 4.0 <= settle <= 16.0


def _tau_cases():
    cases = []
    for name in STEP_RUNS:
        for frequency in (10.0, 50.0, 100.0, 200.0):
            reason = TAU_10HZ_MISS if frequency == 10.0 else TAU_MISS[name]
            cases.append(pytest.param(name, frequency, marks=pytest.mark.xfail(
                strict=True, reason=reason), id=f'{name}-{frequency:g}Hz'))
    return cases


@pytest.mark.parametrize('name, frequency', _tau_cases())
def test_piston_tau63_in_the_papers_65_to_75_ms(name, frequency):
    tau = stored(name, f'{frequency:g}/time_constant_s')
    assert tau is not None and PAPER_TIME_CONSTANT_S[0] <= tau <= PAPER_TIME_CONSTANT_S[1]


@pytest.mark.parametrize('frequency', sorted(PAPER_PISTON_BAND_MM))
def test_identified_piston_band_within_30_percent_of_fig_11(frequency):
    # The page: "the paper's Fig. 11 values are matched" (-0.2 % and -25 %), at the pulse
    # study's 30 %.
    band = stored('identified_step', f'{frequency:g}/band_mm')
    assert band == pytest.approx(PAPER_PISTON_BAND_MM[frequency], rel=0.30)
