"""Crane joint through the ROS graph in lockstep: excitation -> bag -> identification; tracking."""

from __future__ import annotations

import numpy as np
import pytest

from hydraulic_common.core.topics import CRANE_JOINT_MEASUREMENT, VALVE_COMMAND, recorded
from hydraulic_recording.bag import read_bag
from hydraulic_scenarios.crane_runs import (IdentificationRun, TrackingRun, run_identification,
                                            run_tracking)
from hydraulic_plant_sim.core.crane_joint import CraneJointConfig


def test_excitation_recorded_in_lockstep_identifies_the_plant(tmp_path):
    # 0.25 Hz, well below the residual dynamics like the paper's 0.2 Hz (at 0.5 Hz the dead
    # zone's 3rd and 5th harmonics reach the 4.3 Hz hydraulic mode and bias K and W).
    run = IdentificationRun(frequency_hz=0.25, amplitude=0.8, periods=2)
    metrics = run_identification(run, tmp_path, progress=False)
    fit, truth = metrics['fit'], CraneJointConfig()
    assert fit['success']
    assert fit['gain'] == pytest.approx(truth.gain_m_per_s, rel=0.1)
    assert fit['dead_zone_width'] == pytest.approx(truth.dead_zone_width, rel=0.1)
    # Td aggregates the plant's lags plus the loop's 1 ms answer delay.
    assert fit['dead_time_s'] == pytest.approx(truth.aggregated_lag_s(0.25) + 0.001, abs=0.015)
    for name in ('fig3_stroke_fit.png', 'fig4_convergence.png', 'fig5_residuals.png'):
        assert (tmp_path / name).is_file()
    messages = read_bag(tmp_path / 'bag', {
        recorded(VALVE_COMMAND): 'hydraulic_interfaces/msg/ValveCommand',
        recorded(CRANE_JOINT_MEASUREMENT): 'hydraulic_interfaces/msg/CraneJointMeasurement',
    }).messages
    sequences = sorted({m.sequence for m in messages[recorded(CRANE_JOINT_MEASUREMENT)]})
    assert len(sequences) >= 7200 and sequences[0] == 0   # see the recorder note below
    answered = {}
    for command in messages[recorded(VALVE_COMMAND)]:
        answered.setdefault(command.sensor_sequence, command.current[0])
    assert max(answered) == 8000 and answered[8000] == 0.0   # ends with the valve closed
    assert max(abs(u) for u in answered.values()) == pytest.approx(0.8, rel=1e-3)


def test_feedforward_cuts_the_peak_tracking_error(tmp_path):
    runs = [TrackingRun('A', enabled, periods=0.06, analysis_start_s=1.5)
            for enabled in (False, True)]
    summary = run_tracking(runs, tmp_path, progress=False)
    fb, ff = summary['runs']
    # The foundation's recorder can drop messages on a loaded machine (it may fall more than
    # the publishers' 1000-sample history behind); the analysis uses what it has.
    assert fb['samples'] >= 2700 and ff['samples'] >= 2700
    # FB alone lags the ramp by about v / (P K) = 15.1 mm/s / 1.65 1/s = 9 mm.
    assert fb['peak_error_true_m'] == pytest.approx(0.0151 / (50 * 0.0333), rel=0.2)
    assert summary['peak_error_reduction_true_pct'] >= 40.0
    assert np.isfinite(summary['peak_error_reduction_measured_pct'])


def test_autotune_pushes_the_identified_model_into_the_running_controller(tmp_path):
    from hydraulic_scenarios.crane_autotune import UNTUNED_CONTROLLER, run_autotune

    # A changed load (the reason to re-identify): 500 kg payload, other encoder seed.
    plant = {'crane_payload_kg': 500.0, 'crane_seed': 17}
    truth = CraneJointConfig(payload_kg=500.0, seed=17)
    summary = run_autotune(tmp_path, IdentificationRun(frequency_hz=0.25, amplitude=0.8,
                                                       periods=2, plant_parameters=plant),
                           TrackingRun('A', True, periods=0.06, analysis_start_s=1.5,
                                       plant_parameters=plant),
                           progress=False)
    assert summary['controller_before']['gain_m_per_s'] == UNTUNED_CONTROLLER['gain_m_per_s']
    after, model = summary['controller_after'], summary['model']
    assert after == {'gain_m_per_s': model['gain'], 'dead_time_s': model['dead_time_s'],
                     'dead_zone_width': model['dead_zone_width']}
    assert truth.gain_m_per_s < 0.9 * CraneJointConfig().gain_m_per_s
    assert model['gain'] == pytest.approx(truth.gain_m_per_s, rel=0.1)
    # Tuned from the fit (F = 1/K, crossover 0.2 Hz) the loop tracks A within 2 mm.
    assert summary['tracking']['samples'] >= 2700       # see the recorder note above
    assert summary['tracking']['peak_error_true_m'] < 0.002
