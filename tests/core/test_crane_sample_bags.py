"""Crane sample bags in bags/: small, readable without ROS, what today's plant records, and
they give Table I (the default plant's column of docs/reproduction/crane.md)."""

import functools
import json
import re
from pathlib import Path

import numpy as np
import pytest

from hydraulic_identification.core.crane_bag import load_crane_experiment
from hydraulic_identification.core.minimal_model import identify_minimal_model
from hydraulic_models.crane import PAPER_TABLE_I

BAGS = Path(__file__).resolve().parents[2] / 'bags'
INDEX = json.loads((BAGS / 'crane_index.json').read_text())
FREQUENCY_HZ = {'crane_excitation_0p2hz': 0.2, 'crane_excitation_0p1hz': 0.1}


@functools.lru_cache(maxsize=None)
def loaded(name: str):
    return load_crane_experiment(BAGS / name)


@functools.lru_cache(maxsize=None)
def fitted(name: str):
    return identify_minimal_model(loaded(name))


@pytest.mark.parametrize('name', sorted(FREQUENCY_HZ))
def test_sample_bag_is_small_and_holds_the_identification_topics(name):
    bag = BAGS / name
    assert sum(path.stat().st_size for path in bag.iterdir()) < 3_500_000
    data = loaded(name)                  # both topics present, with the expected types
    duration_s = INDEX[name]['run']['duration_s']
    assert len(data.command) == round(duration_s * 1000) + 1     # complete: every answer
    assert data.segment_count == 1                                # no gap anywhere
    assert duration_s / 0.012 <= len(data.sample_time_s) <= duration_s / 0.006


@pytest.mark.parametrize('name', sorted(FREQUENCY_HZ))
def test_sample_bag_reproduces_its_recorded_fit(name):
    fit = fitted(name).as_dict()
    expected = INDEX[name]['fit']
    # least_squares stops once a step is below xtol = 1e-8 of the parameters: another CPU's
    # rounding may stop it one iterate earlier or later, within that. 1e-7 allows ten times
    # that and still pins every digit the docs print.
    for key in ('gain', 'dead_time_s', 'dead_zone_width', 'gain_stderr', 'residual_rms_m'):
        assert fit[key] == pytest.approx(expected[key], rel=1e-7), key
    assert fit['sample_count'] == expected['sample_count']


@pytest.mark.parametrize('name', sorted(FREQUENCY_HZ))
def test_regression_sample_bag_fit_stays_near_table_one_its_plant_was_calibrated_to(name):
    """A regression check, not a reproduction: the default crane plant was calibrated so that
    its fit lands near Table I, so this catches drift of that calibration and nothing more
    (the uncalibrated plants are in ``crane_study``)."""
    fit = fitted(name)
    paper = PAPER_TABLE_I[FREQUENCY_HZ[name]]
    assert fit.gain == pytest.approx(paper['gain'], rel=0.10)
    assert fit.dead_zone_width == pytest.approx(paper['dead_zone_width'], rel=0.10)
    assert fit.dead_time_s == pytest.approx(paper['dead_time_s'], abs=0.020)


@pytest.mark.parametrize('name', sorted(FREQUENCY_HZ))
def test_sample_bag_minimal_model_is_adequate(name):
    quality = fitted(name).quality
    assert quality.verdict == 'adequate', quality.reason
    assert quality.residual_to_noise_ratio < 1.6
    assert quality.ljung_box_p_value > 0.1


#: How far an encoder value of the bag may lie from today's plant's [m]. The plant core is
#: scalar code (math, and numpy's integer-based seeded generators for the encoder's noise and
#: update times), and on one machine it gives the bag to the bit. Another CPU's rounding, bounded
#: without cancellation: a last-bit change of the stroke (0.33 m at most) at each of the 50 000
#: steps is 50 000 x 2^-52 x 0.33 m = 3.7e-12 m; this is 270 times that, and 5e-6 of the
#: encoder's 0.2 mm noise floor. A no-load gain 1e-6 higher moves the 0.2 Hz bag's stroke by
#: up to 2.4e-8 m (measured), 24 times this.
STROKE_TOLERANCE_M = 1e-9


def _replay(name: str):
    """Today's default plant on the bag's inputs, in lockstep as plant_sim ran it: the encoder's
    updates (time [s], value [m])."""
    from hydraulic_plant_sim.core.command_schedule import CommandSchedule
    from hydraulic_plant_sim.core.lockstep import command_effect_s
    from hydraulic_plant_sim.plant_sim_node import SIM_PARAMETERS
    from hydraulic_plant_sim.plants import PLANTS

    run, data = INDEX[name]['run'], loaded(name)
    plant = PLANTS['crane_joint']
    config = plant.build_config({**{spec.name: spec.default for spec in plant.parameters},
                                 **run['plant_parameters']})
    model = plant.make_model(config)
    period_s, delay_s = 1e-3, run['lockstep_command_delay_s']
    schedule = CommandSchedule(plant.valve_count, SIM_PARAMETERS.defaults()['command_timeout_s'])
    # The answer to sample k, normalised (rated current 1: the same number in A).
    commands = dict(zip(np.rint(data.command_time_s / period_s).astype(int), data.command))
    steps = round(run['duration_s'] / period_s)
    times, strokes, count = [], [], -1
    for k in range(steps + 1):
        m = model.measurement()
        if m.stroke_update_count != count:
            count = m.stroke_update_count
            times.append(m.stroke_time_s)
            strokes.append(m.stroke_m)
        if k == steps:
            break
        current = commands[k] * plant.rated_current_a(config)
        schedule.submit((current,), k * period_s, command_effect_s(k, period_s, delay_s))
        for segment in schedule.segments(k * period_s, (k + 1) * period_s):
            model.step(segment.current_a[0], segment.duration_s)
    return np.array(times), np.array(strokes)


@pytest.mark.parametrize('name', sorted(FREQUENCY_HZ))
def test_sample_bag_is_what_todays_plant_gives_for_its_inputs(name):
    # The fits above pin the identifier on the bag; this pins the plant behind the bag, so
    # that Table I's default column follows a change of the plant.
    times, strokes = _replay(name)
    data = loaded(name)
    assert len(times) == len(data.sample_time_s)
    # Stamps are stored to the nanosecond.
    np.testing.assert_allclose(times, data.sample_time_s, rtol=0, atol=1e-9)
    np.testing.assert_allclose(strokes, data.stroke_m, rtol=0, atol=STROKE_TOLERANCE_M)


def test_the_page_states_the_sample_bags_figures():
    # docs/reproduction/crane.md: Table I's default column, its verdicts and cross-validation
    # come from `crane_scenario table1` on the default plant, the runs these bags were cut
    # from; the page prints what their fits give.
    from hydraulic_identification.core.cross_validation import cross_validate
    from page_figures import DOCS, page_block, states, table_rows

    names = {0.2: 'crane_excitation_0p2hz', 0.1: 'crane_excitation_0p1hz'}
    rows = {row[0]: row for row in table_rows(page_block('reproduction/crane.md',
                                                         'crane_table1_default'))}
    for column, frequency in ((1, 0.2), (3, 0.1)):
        fit = INDEX[names[frequency]]['fit']
        for row, key in (('K [m/s]', 'gain'), ('Td [s]', 'dead_time_s'), ('W', 'dead_zone_width')):
            assert states(rows[row][column], fit[key], 1e-7 * fit[key]), (row, frequency)
        quality = fitted(names[frequency]).quality
        verdict = re.fullmatch(r'(\w+): residual ([\d.]+) mm = ([\d.]+) x floor ([\d.]+) mm',
                               rows[f'verdict {frequency:g} Hz'][1])
        assert verdict[1] == quality.verdict
        assert states(verdict[2], fit['residual_rms_m'], scale=1e3)
        assert states(verdict[3], quality.residual_to_noise_ratio)
        assert states(verdict[4], quality.noise_floor_m, scale=1e3)
    difference = rows['Td(0.1 Hz) - Td(0.2 Hz)'][1].removesuffix(' s')
    assert states(difference, INDEX[names[0.1]]['fit']['dead_time_s']
                  - INDEX[names[0.2]]['fit']['dead_time_s'])
    crossing = [row for row in table_rows(page_block('reproduction/crane.md',
                                                     'crane_cross_validation'))
                if row[0] == 'default']
    for row, (source, target) in zip(crossing, ((0.2, 0.1), (0.1, 0.2)), strict=True):
        assert row[1] == f'{source:g} Hz -> {target:g} Hz'
        check = cross_validate(fitted(names[source]), loaded(names[target]),
                               fitted(names[target]))
        assert states(row[2].removesuffix(' mm'), check['prediction_rms_m'], scale=1e3)
        assert states(row[3], check['prediction_to_noise_ratio'])
        assert states(row[4].removesuffix(' mm'), check['own_residual_rms_m'], scale=1e3)
        assert states(row[5], check['prediction_to_own_residual_ratio'])
    # "When the minimal model is wrong": the shipped bags' judgement, 0.2 / 0.1 Hz.
    text = ' '.join((DOCS / 'reproduction' / 'crane.md').read_text().split())
    stated = re.search(r'The shipped bags: residual ([\d.]+) / ([\d.]+) mm = ([\d.]+) / ([\d.]+) '
                       r'x the floor \(([\d.]+) / ([\d.]+) mm\), Q = ([\d.]+) / ([\d.]+) '
                       r'\(p = ([\d.]+) / ([\d.]+)\)', text)
    assert stated, 'the sentence on the shipped bags\' judgement'
    for offset, frequency in ((0, 0.2), (1, 0.1)):
        quality = fitted(names[frequency]).quality
        assert states(stated[1 + offset], quality.residual_rms_m, scale=1e3)
        assert states(stated[3 + offset], quality.residual_to_noise_ratio)
        assert states(stated[5 + offset], quality.noise_floor_m, scale=1e3)
        assert states(stated[7 + offset], quality.ljung_box_q)
        assert states(stated[9 + offset], quality.ljung_box_p_value)
