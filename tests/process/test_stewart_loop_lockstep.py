"""plant_sim (stewart_platform) + stewart_controller + pose_observer + bag_recorder, lockstep."""

from __future__ import annotations

import numpy as np

from hydraulic_identification.core.stewart_run_analysis import (analyse_stewart_run,
                                                                load_stewart_run)
from hydraulic_identification.stewart_scenario import (StewartScenario, plot_stewart_run,
                                                       run_stewart_scenario)


def test_observer_converges_through_the_graph_and_every_sample_is_recorded(tmp_path):
    # Table 4.2 from q(0) = home, observers 0.1 m off in x and z; 0.4 s of simulated time.
    scenario = StewartScenario(experiment='tracking', duration_s=0.4)
    run = run_stewart_scenario(scenario, tmp_path, progress=False)
    data = load_stewart_run(run.bag_path)
    metrics = analyse_stewart_run(data, transient_s=0.3)
    assert metrics['missing_samples'] == 0 and metrics['unanswered_samples'] == 0
    # bag_recorder drops what is still queued when it is stopped (a machine under load can
    # lose the last few samples of a run): no gaps, but allow a short tail.
    assert metrics['samples'] >= 350
    estimation = metrics['estimation']
    assert estimation['initial_error']['x'] == np.float64(0.1)
    assert 0.08 <= estimation['below_1mm_xz_from_s'] <= 0.13
    assert 0.1 < estimation['control_started_at_s'] < 0.2
    comparison = metrics['observer_vs_newton_raphson']
    assert comparison['samples_missing'] == 0
    assert comparison['newton_raphson_failures'] == 0
    assert comparison['observer_invalid_after_0_2_s'] == 0
    assert max(comparison['newton_raphson_max_abs_error'].values()) < 1e-8
    # Once running, the platform follows the blended reference closely.
    assert max(metrics['tracking']['max_abs_error'].values()) < 0.01
    paths = plot_stewart_run(data, metrics, tmp_path)
    assert all(path.stat().st_size > 10_000 for path in paths)
