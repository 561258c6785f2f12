"""The loader-crane page's lockstep runs in-process (plant core + excitation / controller law,
as the lockstep graph runs them): the figures of docs/reproduction/crane.md against
``tests/crane_reference_runs.json`` (see ``tests/crane_reference_runs.py``), and the same
figures beside the paper at the page's "What kind of match" tolerances.

Each figure may move by what another CPU's rounding can do to it - the file's tolerance,
derived from runs with a last-bit perturbation at every step - and no more. The default
plant's Table I column is calibrated into the plant: its checks are named recovery /
regression checks. The ``loader_crane`` figures are predictions; where the page explains a
miss, the comparison is an expected failure, strict: a figure that starts to match fails here
until the page and this file are brought up to date.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

import crane_reference_runs as reference_runs
from crane_reference_runs import (FREQUENCIES_HZ, PATH, RUNS, deviations, identification_data,
                                  identification_run, record_identification, reference_run)
from hydraulic_models.crane import PAPER_PEAK_ERROR_REDUCTION_PCT, PAPER_TABLE_I
from page_figures import DOCS, page_block

REFERENCE = json.loads(PATH.read_text())
BAGS = Path(__file__).resolve().parents[2] / 'bags'


def figure(name: str, key: str):
    return reference_run(name)[0][key]


def test_the_reference_file_matches_the_runs_it_describes():
    assert set(REFERENCE['runs']) == set(RUNS)
    assert REFERENCE['ramp_steps'] == reference_runs.RAMP_STEPS
    for entry in REFERENCE['runs'].values():
        numeric = {k for k in entry['figures']
                   if not reference_runs._exact(k) and not k.endswith('iterations')}
        assert set(entry['tolerance']) == numeric
        assert all(value > 0 for value in entry['tolerance'].values())


@pytest.mark.parametrize('name', sorted(RUNS))
def test_lockstep_run_gives_its_reference_figures(name):
    assert deviations(reference_run(name)[0], REFERENCE['runs'][name]) == []


@pytest.mark.parametrize('frequency_hz, bag', [(0.2, 'crane_excitation_0p2hz'),
                                               (0.1, 'crane_excitation_0p1hz')])
def test_the_in_process_excitation_is_the_graphs_recording(frequency_hz, bag):
    # The shipped bags were cut from `crane_scenario table1` through the graph: the in-process
    # run gives the same record (inputs and stamps exactly, the encoder's values within what
    # rounding allows, tests/core/test_crane_sample_bags.py's bound; on one machine: the bit).
    from hydraulic_identification.core.crane_bag import load_crane_experiment
    from test_crane_sample_bags import STROKE_TOLERANCE_M

    recorded = load_crane_experiment(BAGS / bag)
    data = reference_run('table1/default')[1][frequency_hz][0]
    np.testing.assert_array_equal(data.command_time_s, recorded.command_time_s)
    np.testing.assert_array_equal(data.command, recorded.command)
    np.testing.assert_array_equal(data.sample_time_s, recorded.sample_time_s)
    np.testing.assert_array_equal(data.segment, recorded.segment)
    np.testing.assert_allclose(data.stroke_m, recorded.stroke_m, rtol=0, atol=STROKE_TOLERANCE_M)


def test_a_last_bit_perturbation_moves_the_run_and_stays_within_the_tolerances():
    # The tolerances rest on this: a rounding-sized difference does move the fit (else they
    # would be the floor alone), and it stays within what the file allows.
    name = 'table1/loader_crane'
    perturbed, _records = reference_runs.compute(name, perturbation_seed=99)
    assert perturbed['0.2/gain'] != REFERENCE['runs'][name]['figures']['0.2/gain']
    assert deviations(perturbed, REFERENCE['runs'][name]) == []


def test_a_physically_small_change_of_the_plant_exceeds_the_tolerances():
    # A no-load flow gain 1e-6 higher must show in the identified K at 0.2 Hz: the
    # tolerances leave room for rounding, not for a change of the model.
    from hydraulic_identification.core.extended_model import identify_crane_model

    run = identification_run('default', 0.2)
    default = reference_runs._plant(run)[1].no_load_gain_m_per_s
    changed = identify_crane_model(identification_data(record_identification(
        run, plant_overrides={'crane_no_load_gain_m_per_s': default * 1.000001}))).minimal
    expected = REFERENCE['runs']['table1/default']
    assert abs(changed.gain - expected['figures']['0.2/gain']) \
        > expected['tolerance']['0.2/gain'] * 100


def test_tolerances_are_derived_from_the_perturbed_spread_plus_a_floor(monkeypatch):
    # tolerances() on stand-in runs: a deviation of 3 -> MARGIN x 3 + floor there; an onset
    # whose deciding sample lies within the perturbation of its threshold gets one sample of
    # room; a discrete figure that a perturbation changes is an error.
    reference = {'onset_input_true': 0.25, 'onset_beyond_minimal_model': 0.01,
                 'onset_time_true_s': 10.0, 'onset_input_encoder': 0.3,
                 'onset_time_encoder_s': 12.0, 'encoder_threshold_m': 1e-3}
    perturbed = {**reference, 'onset_input_true': 0.25 + 3e-12}
    data = {'input': np.array([0.0, 0.1, 0.2]), 'time_s': np.array([0.0, 1e-3, 2e-3]),
            'true_stroke_m': np.array([0.3, 0.3, 0.3 + 1.5e-4]),
            'encoder_time_s': np.array([0.0, 0.5, 0.9, 1.5]),
            'encoder_m': np.array([0.3, 0.3, 0.3, 0.31])}
    perturbed_data = {**data, 'true_stroke_m': data['true_stroke_m'] + [0.0, 0.0, 1e-4]}
    seeds = []

    def stand_in(name, perturbation_seed=None):
        seeds.append(perturbation_seed)
        return perturbed, perturbed_data

    monkeypatch.setattr(reference_runs, 'compute', stand_in)
    result = reference_runs.tolerances('ramp/default', reference, data)
    floor = reference_runs.FLOOR_ULPS * reference_runs.ULP
    assert seeds == list(range(reference_runs.PERTURBATIONS))
    tolerance = result['tolerance']
    # The true onset's margin 5e-5 m is within 16 x the perturbation's 1e-4: one sample.
    assert result['onset_pinned_exactly'] == {'true': False, 'encoder': True}
    assert tolerance['onset_input_true'] == pytest.approx(0.1)
    assert tolerance['onset_time_true_s'] == pytest.approx(1e-3)
    assert tolerance['onset_input_encoder'] == pytest.approx(floor * 0.3)
    assert tolerance['onset_time_encoder_s'] == pytest.approx(floor * 20.0)
    monkeypatch.setattr(reference_runs, 'compute', lambda name, perturbation_seed=None: (
        {'0.2/verdict': 'inadequate'}, None))
    with pytest.raises(SystemExit, match='changes 0.2/verdict'):
        reference_runs.tolerances('table1/default', {'0.2/verdict': 'adequate'}, None)


# --- the page states these figures -----------------------------------------------------------

@pytest.mark.parametrize('block', ['crane_table1_default', 'crane_table1_loader_crane',
                                   'crane_cross_validation', 'crane_tracking', 'crane_ramp'])
def test_the_page_states_the_reference_figures(block):
    # reproduction/crane.py's render, fed the reference file's figures, writes the page's
    # block digit for digit: the graph's runs gave these figures.
    figures = {name: entry['figures'] for name, entry in REFERENCE['runs'].items()}
    assert reference_runs.render_blocks(figures)[block].strip() \
        == page_block('reproduction/crane.md', block).strip()


def test_the_pages_command_lines_are_the_runs_computed_here(monkeypatch, tmp_path):
    # `reproduce crane` runs reproduction/crane.py's RUNS; each crane_scenario command line
    # must ask for the runs this file computes (its defaults: amplitude, periods, trajectory).
    from hydraulic_scenarios import crane_scenario
    from hydraulic_scenarios.reproduction.crane import command_lines

    asked = []
    monkeypatch.setattr(crane_scenario, 'run_table_one', lambda out, amplitude, periods, plant,
                        progress: asked.append(('table1', amplitude, periods, plant)))
    monkeypatch.setattr(crane_scenario, 'run_tracking',
                        lambda runs, out, progress: asked.append(('track', runs)))
    monkeypatch.setattr(crane_scenario, 'run_ramp',
                        lambda runs, out, progress: asked.append(('ramp', runs)))
    for line in command_lines(tmp_path):
        if line[0] == 'crane_scenario':
            assert crane_scenario.main(line[1:]) == 0
    loader = reference_runs.PLANTS_OF_THE_PAGE['loader_crane']
    for plant in ('default', 'loader_crane'):
        run = identification_run(plant, 0.2)
        assert ('table1', run.amplitude, run.periods, run.plant_parameters) in asked
        assert ('track', [reference_runs.tracking_run(plant, ff) for ff in (False, True)]) \
            in asked
    assert ('ramp', {'plant': reference_runs.ramp_run('loader_crane'),
                     'default': reference_runs.ramp_run('default')}) in asked
    assert reference_runs.ramp_run('loader_crane').plant_parameters == loader
    assert len(asked) == 5


# --- against the paper, at the page's tolerances ----------------------------------------------

LOADER_K_MISS = ('loader_crane: the minimal model is inadequate on this plant; K lies at or '
                 'above the retracting gain, pulled up together with W by the friction\'s lost '
                 'motion (page: "Table I on the realistic plant")')
LOADER_TD_MISS = ('loader_crane: the single-rod cylinder and the load-dependent gain make the '
                  'stroke drift in every period, which the fit trades against Td: Td falls at '
                  'the lower frequency where the paper\'s rises (page: "Table I on the '
                  'realistic plant")')
LOADER_TRACKING_MISS = ('loader_crane: retracting, the gain is 11 % above 1/F and the '
                        'feed-forward leaves only that to the feedback: 85 % less peak error '
                        'against the paper\'s about 50 % (page: "Tracking"; not tuned towards '
                        'it)')


def _table_cases():
    cases = []
    for plant in ('default', 'loader_crane'):
        for frequency in FREQUENCIES_HZ:
            cases.append(pytest.param(plant, frequency, 'gain', marks=pytest.mark.xfail(
                strict=True, reason=LOADER_K_MISS)) if plant == 'loader_crane'
                else (plant, frequency, 'gain'))
            cases.append((plant, frequency, 'dead_zone_width'))
    return cases


@pytest.mark.parametrize('plant, frequency, key', _table_cases())
def test_table_one_k_and_w_within_10_percent_of_the_paper(plant, frequency, key):
    # default: a recovery check of the calibration, not a reproduction (the plant was chosen
    # so that the paper's experiment gives about Table I). loader_crane: a prediction.
    got = figure(f'table1/{plant}', f'{frequency:g}/{key}')
    assert got == pytest.approx(PAPER_TABLE_I[frequency][key], rel=0.10)


@pytest.mark.parametrize('frequency', FREQUENCIES_HZ)
def test_recovery_default_plant_td_within_20_ms_of_table_one(frequency):
    got = figure('table1/default', f'{frequency:g}/dead_time_s')
    assert got == pytest.approx(PAPER_TABLE_I[frequency]['dead_time_s'], abs=0.020)


def test_recovery_default_plant_minimal_model_is_adequate_at_both_frequencies():
    for frequency in FREQUENCIES_HZ:
        assert figure('table1/default', f'{frequency:g}/verdict') == 'adequate'


def test_loader_crane_minimal_model_is_judged_inadequate_at_both_frequencies():
    # The page's point on this plant: the verdict says the minimal model does not explain it.
    for frequency in FREQUENCIES_HZ:
        assert figure('table1/loader_crane', f'{frequency:g}/verdict') == 'inadequate'


@pytest.mark.xfail(strict=True, reason=LOADER_TD_MISS)
def test_loader_crane_td_change_from_0p2_to_0p1_hz_has_the_papers_sign_within_10_ms():
    paper = PAPER_TABLE_I[0.1]['dead_time_s'] - PAPER_TABLE_I[0.2]['dead_time_s']
    ours = figure('table1/loader_crane', '0.1/dead_time_s') \
        - figure('table1/loader_crane', '0.2/dead_time_s')
    assert np.sign(ours) == np.sign(paper) and abs(ours - paper) <= 0.010


@pytest.mark.parametrize('plant', ['default', 'loader_crane'])
@pytest.mark.parametrize('crossing', ['0.2->0.1', '0.1->0.2'])
def test_cross_validation_prediction_within_1p2_times_the_records_own_fit(plant, crossing):
    ratio = figure(f'table1/{plant}', f'{crossing}/prediction_to_own_residual_ratio')
    assert ratio <= 1.2


def test_regression_default_plant_feedforward_cuts_the_peak_error_by_at_least_40_percent():
    # The calibrated plant with the paper's tuning: the issue's >= 40 %.
    assert figure('track/default', 'peak_error_reduction_true_pct') >= 40.0


@pytest.mark.xfail(strict=True, reason=LOADER_TRACKING_MISS)
def test_loader_crane_feedforward_cuts_the_peak_error_by_the_papers_50_within_15_points():
    got = figure('track/loader_crane', 'peak_error_reduction_true_pct')
    assert abs(got - PAPER_PEAK_ERROR_REDUCTION_PCT) <= 15.0


def test_ramp_onset_above_half_the_dead_zone_and_later_with_stiction():
    # Fig. 7 in kind (the paper gives no number): the joint starts beyond W/2, and the plant
    # with stiction later than the one without.
    for plant in ('default', 'loader_crane'):
        assert figure(f'ramp/{plant}', 'onset_input_true') \
            > figure(f'ramp/{plant}', 'true_half_dead_zone')
    assert figure('ramp/loader_crane', 'onset_input_true') \
        > figure('ramp/default', 'onset_input_true')


def test_the_pages_outcome_summary_is_what_these_comparisons_find():
    text = ' '.join((DOCS / 'reproduction' / 'crane.md').read_text().split())
    stated = re.search(r'`loader_crane` Table I: W met \(([+-][\d.]+) / ([+-][\d.]+) % from the '
                       r'paper\'s\), K not \(([+-]\d+) / ([+-]\d+) %\), the Td trend not \(it '
                       r'falls by (\d+) ms where the paper\'s rises by (\d+) ms\)', text)
    assert stated, 'the outcome sentence on loader_crane\'s Table I'

    def relative_pct(key, frequency):
        # As the page computes them: from the values as its table prints them (K to 4, W to 3
        # decimals; W at 0.1 Hz is +1.52 % unrounded, 0.508 / 0.500 is +1.6 %).
        digits = {'gain': 4, 'dead_zone_width': 3}[key]
        printed = round(figure('table1/loader_crane', f'{frequency:g}/{key}'), digits)
        return 100.0 * (printed / PAPER_TABLE_I[frequency][key] - 1.0)

    assert float(stated[1]) == round(relative_pct('dead_zone_width', 0.2), 1)
    assert float(stated[2]) == round(relative_pct('dead_zone_width', 0.1), 1)
    assert int(stated[3]) == round(relative_pct('gain', 0.2))
    assert int(stated[4]) == round(relative_pct('gain', 0.1))
    fall_ms = 1e3 * (figure('table1/loader_crane', '0.2/dead_time_s')
                     - figure('table1/loader_crane', '0.1/dead_time_s'))
    assert int(stated[5]) == round(fall_ms)
    assert int(stated[6]) == round(1e3 * (PAPER_TABLE_I[0.1]['dead_time_s']
                                          - PAPER_TABLE_I[0.2]['dead_time_s']))
    tracking = re.search(r'trajectory A met on the default plant \((\d+) %\), not on '
                         r'`loader_crane` \((\d+) % against about 50 %\)', text)
    assert tracking, 'the outcome sentence on trajectory A'
    assert int(tracking[1]) == round(figure('track/default', 'peak_error_reduction_true_pct'))
    assert int(tracking[2]) == round(figure('track/loader_crane',
                                            'peak_error_reduction_true_pct'))
