"""Sample bags in bags/ open without ROS; their analysis gives the figures of bags/index.json."""

import json
from pathlib import Path

import numpy as np
import pytest

from hydraulic_common.core.topics import ACTUATOR_STATE, VALVE_COMMAND, recorded
from hydraulic_recording.bag import read_messages
from hydraulic_scenarios.core.force_run_analysis import analyse_force_run, load_force_run
from hydraulic_scenarios.force_scenario import ForceScenario

BAGS = Path(__file__).resolve().parents[2] / 'bags'
INDEX = json.loads((BAGS / 'index.json').read_text())


def test_force_feedback_sample_bag_is_complete_and_contiguous():
    bag = BAGS / 'force_feedback_lockstep'
    assert (bag / 'metadata.yaml').is_file()
    messages = read_messages(bag, [recorded(ACTUATOR_STATE), recorded(VALVE_COMMAND)])
    sequences = sorted({state.sequence for _, state in messages[recorded(ACTUATOR_STATE)]})
    assert sequences == list(range(4001))
    answered = {command.sensor_sequence for _, command in messages[recorded(VALVE_COMMAND)]}
    assert set(sequences) <= answered


def test_force_feedback_sample_bag_reproduces_its_recorded_figures():
    expected = INDEX['force_feedback_lockstep']
    scenario_fields = dict(expected['scenario'])
    scenario = ForceScenario(**scenario_fields)
    metrics = analyse_force_run(load_force_run(BAGS / 'force_feedback_lockstep'), scenario)
    # A direct analysis of the recorded samples (a linear least-squares sinusoid fit, step
    # read-offs): another CPU's rounding moves it by about 1e-13; 1e-9 leaves room for that and
    # still pins every printed digit.
    assert metrics['step'] == pytest.approx(expected['step'], rel=1e-9)
    for key in ('amplitude', 'amplitude_pct_of_reference', 'offset'):
        assert metrics['disturbance'][key] == pytest.approx(expected['disturbance'][key],
                                                            rel=1e-9)
    # And the figure itself is the one the README quotes (lockstep is deterministic).
    assert np.round(metrics['disturbance']['amplitude_pct_of_reference'], 1) == 109.0
