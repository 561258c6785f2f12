"""Core-only closed loop (plant core + controller core at 1 kHz, lockstep as plant_sim runs it):
the figures of docs/reproduction/conrad_jensen.md against
``tests/conrad_jensen_reference_runs.json`` (see ``tests/conrad_jensen_reference_runs.py``),
and what the command delay does.

Each figure may move by what another CPU's rounding can do to it - the file's tolerance,
derived from runs with a last-bit perturbation at every step - and no more. The same loop runs
through the ROS graph in tests/process/test_force_strategies_lockstep.py (against the same
file); the comparison with the paper at the page's tolerances is test_conrad_jensen_paper.py.
"""

from __future__ import annotations

import json
import re

import pytest

import conrad_jensen_reference_runs as reference_runs
from conrad_jensen_reference_runs import (PATH, RUNS, SCENARIO, STRATEGIES, deviations, figures,
                                          reference_run, run, scenario_of)
from hydraulic_controllers.core.conrad_jensen_force import continuous_disturbance_amplitude_pct
from page_figures import page_block as _page_block
from page_figures import states, table_rows

REFERENCE = json.loads(PATH.read_text())


def page_block(name: str) -> str:
    return _page_block('reproduction/conrad_jensen.md', name)


def pct(name: str) -> float:
    return reference_run(name)[1]['amplitude_pct']


def test_the_reference_file_matches_the_runs_it_describes():
    assert set(REFERENCE['runs']) == set(RUNS)
    assert REFERENCE['scenario'] == {'step_duration_s': SCENARIO.step_duration_s,
                                     'disturbance_periods': SCENARIO.disturbance_periods}
    for entry in REFERENCE['runs'].values():
        assert set(entry['tolerance']) == set(entry['figures'])
        assert all(value > 0 for value in entry['tolerance'].values())


@pytest.mark.parametrize('name', sorted(RUNS))
def test_lockstep_run_gives_its_reference_figures(name):
    assert deviations(reference_run(name)[1], REFERENCE['runs'][name]) == []


def test_a_last_bit_perturbation_moves_the_run_and_stays_within_the_tolerances():
    # The tolerances rest on this: a rounding-sized difference does move the loop (else they
    # would be the floor alone), and it stays within what the file allows.
    name = 'networked/state_feedback_integral'
    scenario = scenario_of(name)
    perturbed = figures(run(scenario, perturbation_seed=99), scenario)
    assert perturbed['amplitude_pct'] != REFERENCE['runs'][name]['figures']['amplitude_pct']
    assert deviations(perturbed, REFERENCE['runs'][name]) == []


def test_a_physically_small_change_of_the_plant_exceeds_the_tolerances():
    # A supply pressure 1e-6 higher (7 Pa of 7 MPa) must show: the tolerances leave room for
    # rounding, not for a change of the model.
    from hydraulic_plant_sim.plants import PLANTS

    name = 'networked/state_feedback_integral'
    supply = PLANTS['force_actuator'].parameters[0]
    assert supply.name == 'supply_pressure_pa'
    scenario = scenario_of(name)
    changed = figures(run(scenario, plant_overrides={'supply_pressure_pa':
                                                     supply.default * 1.000001}), scenario)
    assert deviations(changed, REFERENCE['runs'][name]) != []


def test_tolerances_are_derived_from_the_perturbed_spread_plus_a_floor(monkeypatch):
    # tolerances() on stand-in runs: amplitude deviation 3 -> MARGIN x 3 + floor there; a
    # settling time whose deciding sample sits within the perturbation of the band edge gets
    # one sample of room.
    import numpy as np

    reference = {'amplitude_pct': 100.0, 'settling_time_s': 0.015}
    perturbed = {'amplitude_pct': 103.0, 'settling_time_s': 0.015}
    calls = []

    def stand_in_run(scenario, perturbation_seed=None):
        calls.append(perturbation_seed)
        return perturbation_seed

    monkeypatch.setattr(reference_runs, 'run', stand_in_run)
    monkeypatch.setattr(reference_runs, 'figures',
                        lambda samples, scenario: reference if samples is None else perturbed)
    normalised = np.array([0.0, 0.5, 0.979, 0.99, 1.0, 1.0])     # edge 0.001 from the last out
    monkeypatch.setattr(reference_runs, 'normalised_step',
                        lambda samples, scenario: normalised if samples is None
                        else normalised + 1e-3)
    result = reference_runs.tolerances('paper/state_feedback', reference)
    floor = reference_runs.FLOOR_ULPS * reference_runs.ULP
    assert calls == [None, *range(reference_runs.PERTURBATIONS)]
    assert result['tolerance']['amplitude_pct'] == pytest.approx(
        reference_runs.MARGIN * 3 + floor * 100.0)
    assert result['settling_band_margin'] == pytest.approx(0.001)
    assert result['tolerance']['settling_time_s'] == 1e-3


# --- the page states these figures -----------------------------------------------------------

@pytest.mark.parametrize('block, run_name', [('paper_conditions', 'paper'),
                                             ('networked', 'networked')])
def test_the_page_states_the_reference_figures(block, run_name):
    rows = {row[0]: row for row in table_rows(page_block(block))}
    assert list(rows) == [f'{number} {strategy}' for number, strategy in
                          enumerate(STRATEGIES, 1)]
    for number, strategy in enumerate(STRATEGIES, 1):
        _name, ours, half_pp, theory, _paper, _kind, _tol, _met, settling, static = \
            rows[f'{number} {strategy}']
        entry = REFERENCE['runs'][f'{run_name}/{strategy}']
        got, tolerance = entry['figures'], entry['tolerance']
        assert states(ours, got['amplitude_pct'], tolerance['amplitude_pct']), strategy
        assert states(half_pp, got['half_peak_to_peak_pct'],
                       tolerance['half_peak_to_peak_pct']), strategy
        assert states(theory, continuous_disturbance_amplitude_pct(strategy)), strategy
        assert states(settling.split()[0], got['settling_time_s'],
                       tolerance['settling_time_s'], scale=1e3), strategy
        offset = REFERENCE['runs'].get(f'{run_name}/{strategy}/static_offset')
        if offset is None:
            assert static == '-'
        else:
            assert states(static, offset['figures']['static_offset_error_n'],
                           offset['tolerance']['static_offset_error_n']), strategy
    order = sorted(STRATEGIES, key=lambda s: -REFERENCE['runs'][f'{run_name}/{s}']['figures']
                   ['amplitude_pct'])
    stated = re.search(r'largest amplitude first: ((?:\d > )+\d)', page_block(block)).group(1)
    assert stated == ' > '.join(str(STRATEGIES.index(s) + 1) for s in order)


def test_the_page_states_the_reference_figures_of_the_feedforward_readings():
    rows = table_rows(page_block('feedforward'))
    assert len(rows) == 4
    for row, run_name in zip(rows, ('paper', 'ff_no_load', 'ff_orifice')):
        _label, two, two_half_pp, five, _within = row
        two_entry = REFERENCE['runs'][f'{run_name}/force_feedback_velocity_ff']
        five_entry = REFERENCE['runs'][f'{run_name}/state_feedback_integral_velocity_ff']
        assert states(two, two_entry['figures']['amplitude_pct']), run_name
        assert states(two_half_pp, two_entry['figures']['half_peak_to_peak_pct']), run_name
        assert states(five, five_entry['figures']['amplitude_pct']), run_name
    _label, two, _dash, five, _within = rows[3]
    assert states(two, continuous_disturbance_amplitude_pct('force_feedback_velocity_ff'))
    assert states(five, continuous_disturbance_amplitude_pct(
        'state_feedback_integral_velocity_ff'))


# --- what the delay does ---------------------------------------------------------------------

def test_a_one_sample_command_delay_lifts_state_feedback_above_force_feedback():
    # Force feedback hardly notices the delay at 1 Hz; the delay-compensated state feedback
    # loses disturbance rejection (its low-frequency gain drops).
    assert pct('networked/force_feedback') == pytest.approx(pct('paper/force_feedback'),
                                                            rel=0.01)
    assert pct('networked/state_feedback') > 1.1 * pct('paper/state_feedback')
    assert pct('networked/state_feedback') > pct('networked/force_feedback')
    assert pct('paper/state_feedback') < pct('paper/force_feedback')
