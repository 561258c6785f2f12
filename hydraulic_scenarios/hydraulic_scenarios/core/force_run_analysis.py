"""Offline analysis of a recorded force-control run (Conrad & Jensen experiment); ROS-free.

Reads the bag with ``rosbags`` only, so it works on any machine with the bag.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np

from hydraulic_common.core.topics import ACTUATOR_STATE, VALVE_COMMAND, recorded
from hydraulic_identification.core.force_bag import load_force_actuator_run
from hydraulic_scenarios.core.response_metrics import fit_sinusoid, step_metrics, window

__all__ = ['PAPER_DISTURBANCE_PCT', 'PAPER_SETTLING_S', 'STATE_TOPIC', 'COMMAND_TOPIC',
           'load_force_run', 'analyse_force_run', 'report']

# Published results (seed reference section 1, Conrad & Jensen): the force amplitude the 1 Hz,
# 0.03 m rod disturbance causes, % of the 500 N set point, per strategy (strategy 5: "nearly
# insignificant", about 2 % or less - 2 is its upper bound), and the settling times of the
# step responses where the paper gives them.
PAPER_DISTURBANCE_PCT = {'force_feedback': 130.0, 'force_feedback_velocity_ff': 5.0,
                         'state_feedback': 110.0, 'state_feedback_integral': 2.0,
                         'state_feedback_integral_velocity_ff': 2.0}
PAPER_SETTLING_S = {'state_feedback': 0.015, 'state_feedback_integral': 0.020,
                    'state_feedback_integral_velocity_ff': 0.020}

STATE_TOPIC = recorded(ACTUATOR_STATE)
COMMAND_TOPIC = recorded(VALVE_COMMAND)


def load_force_run(bag_path: Path) -> dict[str, np.ndarray]:
    """Arrays of the recorded run, one entry per sample (duplicates of a sample dropped).

    Raises :class:`~hydraulic_recording.bag.BagError` for any unusable bag.
    """
    return load_force_actuator_run(bag_path, ('force_n', 'position_m', 'valve_current_a',
                                              'pressure_a_pa', 'pressure_b_pa'),
                                   STATE_TOPIC, COMMAND_TOPIC)


def analyse_force_run(run: dict[str, np.ndarray], scenario) -> dict:
    """The paper's figures from the recorded arrays; ``scenario``: a ForceScenario."""
    t, force = run['time_s'], run['force_n']
    reference = scenario.reference_force_n
    step = step_metrics(t, force, reference, 0.0, scenario.step_duration_s)
    result = {
        'strategy': scenario.strategy,
        'samples': int(len(t)),
        # Samples 0 .. duration * rate were published: any not in the bag is missing.
        'missing_samples': int(round(scenario.duration_s * scenario.sample_rate_hz)) + 1 - len(t),
        'unanswered_samples': int(len(set(run['sequence']) - set(run['command_sequence']))),
        'scenario': asdict(scenario),
        'step': step.as_dict(),
    }
    if scenario.disturbance_periods >= 2:
        # Skip the first disturbance period: the transient of the disturbance's onset.
        start = scenario.step_duration_s + 1.0 / scenario.disturbance_frequency_hz
        mask = window(t, start, scenario.duration_s)
        fit = fit_sinusoid(t[mask], force[mask], scenario.disturbance_frequency_hz)
        paper = PAPER_DISTURBANCE_PCT.get(scenario.strategy)
        result['disturbance'] = {
            **fit.as_dict(),
            'window_s': [start, scenario.duration_s],
            'amplitude_pct_of_reference': fit.amplitude / abs(reference) * 100.0,
            'paper_amplitude_pct_of_reference': paper,
        }
    return result


def report(metrics: dict) -> str:
    step = metrics['step']
    lines = [f'strategy {metrics["strategy"]}: {metrics["samples"]} samples, '
             f'{metrics["missing_samples"]} missing, {metrics["unanswered_samples"]} unanswered',
             f'  step to {step["reference"]:g} N: final {step["final_value"]:.1f} N '
             f'(static error {step["static_error_pct"]:.1f} %), overshoot '
             f'{step["overshoot_pct"]:.1f} %, settling time (2 % band) '
             + (f'{step["settling_time_s"] * 1e3:.1f} ms' if step['settling_time_s'] is not None
                else 'not settled')]
    disturbance = metrics.get('disturbance')
    if disturbance:
        paper = disturbance['paper_amplitude_pct_of_reference']
        lines.append(
            f'  disturbance {disturbance["frequency_hz"]:g} Hz: force amplitude '
            f'{disturbance["amplitude"]:.1f} N = {disturbance["amplitude_pct_of_reference"]:.1f} %'
            f' of the set point' + (f'   (paper: about {paper:g} %)' if paper else ''))
    return '\n'.join(lines)
