"""The one force-actuator loader: what each analysis asks for, and only that, from one pairing."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bag_corpus import RUNS, write_run_bag

from hydraulic_identification.core.force_bag import FORCE_ACTUATOR_FIELDS, load_force_actuator_run
from hydraulic_identification.core.force_model import load_force_experiment
from hydraulic_recording.bag import BagError
from hydraulic_scenarios.core.force_run_analysis import load_force_run


@pytest.fixture(scope='module')
def good(tmp_path_factory):
    return write_run_bag(tmp_path_factory.mktemp('force') / 'good', 'force')


def test_every_field_in_si_keys_and_the_answers_beside_the_samples(good):
    run = load_force_actuator_run(good)
    assert set(run) == {'sequence', 'time_s', 'command_sequence', 'command_current_a',
                        *FORCE_ACTUATOR_FIELDS}
    lengths = {len(run[key]) for key in ('sequence', 'time_s', *FORCE_ACTUATOR_FIELDS)}
    assert len(lengths) == 1 and lengths.pop() > 10
    assert np.all(np.diff(run['sequence']) > 0)
    with pytest.raises(KeyError):
        load_force_actuator_run(good, ('force_newtons',))


def test_both_analyses_read_the_same_samples_through_it(good):
    whole = load_force_actuator_run(good)
    scenario = load_force_run(good)
    for key in ('sequence', 'time_s', 'force_n', 'pressure_a_pa', 'command_current_a'):
        assert np.array_equal(scenario[key], whole[key]), key
    experiment = load_force_experiment(good)
    answered = np.isin(whole['sequence'], whole['command_sequence'])
    assert set(experiment.force_n) <= set(whole['force_n'][answered])


def test_a_field_not_asked_for_may_be_unusable(tmp_path):
    # A rig without pressure sensors: pressures NaN, force and velocity fine.
    topic = next(iter(RUNS['force']))
    msgtype, factory = RUNS['force'][topic]
    bag = write_run_bag(tmp_path / 'no_pressures', 'force', override={
        topic: (msgtype, lambda s, k: {**factory(s, k), 'pressure_a': math.nan})})
    run = load_force_actuator_run(bag, ('force_n', 'velocity_m_s'))
    assert np.all(np.isfinite(run['force_n']))
    assert load_force_experiment(bag).force_n.size > 0      # the identification still works
    with pytest.raises(BagError, match='pressure_a'):
        load_force_actuator_run(bag)
    with pytest.raises(BagError, match='pressure_a'):
        load_force_run(bag)                                # the scenario analysis needs them
