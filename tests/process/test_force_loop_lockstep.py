"""plant_sim + force_controller + bag_recorder as separate processes, in lockstep."""

from __future__ import annotations

import numpy as np
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from scipy.optimize import brentq

from hydraulic_controllers.core.force_feedback import paper_gain_in_amperes
from hydraulic_plant_sim.core.force_actuator import steady_operating_point
from hydraulic_plant_sim.plants import PLANTS
from hydraulic_scenarios.launch_free import LAYOUT_VARIABLE
from hydraulic_scenarios.force_scenario import (ForceScenario, analyse_force_run, load_force_run,
                                                run_force_scenario)

REFERENCE_N = 500.0
KP = paper_gain_in_amperes()


def p_loop_static_force(gain_a_per_n: float, reference_n: float = REFERENCE_N) -> float:
    """Where a P force loop settles on the nonlinear plant: Kp (r - F) = i_steady(F)."""
    plant = PLANTS['force_actuator']
    config = plant.build_config({spec.name: spec.default for spec in plant.parameters})

    def residual(force_n: float) -> float:
        return gain_a_per_n * (reference_n - force_n) - \
            steady_operating_point(config, force_n).valve_current_a

    return brentq(residual, 0.0, reference_n)


def step_only(duration_s: float, **controller) -> ForceScenario:
    return ForceScenario(reference_force_n=REFERENCE_N, step_duration_s=duration_s,
                         disturbance_periods=0, controller_parameters=controller)


def test_closed_loop_step_settles_where_the_p_loop_must(tmp_path):
    scenario = step_only(0.4)
    run = load_force_run(run_force_scenario(scenario, tmp_path, progress=False).bag_path)
    metrics = analyse_force_run(run, scenario)
    assert metrics['samples'] == 401 and metrics['missing_samples'] == 0
    assert metrics['unanswered_samples'] == 0
    expected = p_loop_static_force(KP)
    # Settled: the last 100 ms sit on the static solution of the nonlinear loop.
    tail = run['force_n'][run['time_s'] >= 0.3]
    assert np.max(np.abs(tail - expected)) < 0.005 * expected
    # A real step response: starts at 0, reaches 90 % within 50 ms, settles (2 %) in 0.2 s.
    assert run['force_n'][0] == 0.0
    assert metrics['step']['rise_time_s'] < 0.05
    assert metrics['step']['settling_time_s'] < 0.2
    # The answer to sample k acts from t_k + 1 ms: the force cannot move before 1 ms + 0.3 ms
    # transport delay have passed.
    assert np.all(run['force_n'][run['time_s'] <= 0.0013] == 0.0)
    assert run['force_n'][run['time_s'] >= 0.003][0] > 0.0


def test_lockstep_runs_are_bit_identical(tmp_path, monkeypatch, separate_lockstep_run):
    # The first run is shared with test_compose.py's comparison (tests/process/conftest.py).
    scenario, first_run = separate_lockstep_run
    monkeypatch.setenv(LAYOUT_VARIABLE, 'separate')
    first = load_force_run(first_run.bag_path)
    second = load_force_run(run_force_scenario(scenario, tmp_path, progress=False).bag_path)
    assert len(first['force_n']) == 301
    for key in ('force_n', 'valve_current_a', 'pressure_a_pa', 'command_current_a'):
        np.testing.assert_array_equal(first[key], second[key], err_msg=key)


def test_gain_changed_through_set_parameters_changes_the_response_mid_run(tmp_path):
    scenario = step_only(1.2)
    request_at_s = 0.5
    sent = {}

    def discover(probe) -> None:
        client = probe.node.create_client(SetParameters, '/force_controller/set_parameters')
        probe.wait_until(client.service_is_ready, 30.0, 'the controller\'s parameter service')
        sent['client'] = client

    def change_gain(probe, sim_time_s: float) -> None:
        if sim_time_s < request_at_s or 'future' in sent:
            return
        client = sent['client']
        request = SetParameters.Request(parameters=[Parameter(
            name='proportional_gain_a_per_n',
            value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=1.5 * KP))])
        sent['future'] = client.call_async(request)
        sent['sim_time_s'] = sim_time_s

    run = load_force_run(run_force_scenario(scenario, tmp_path, progress=False,
                                            during_run=change_gain, before_start=discover).bag_path)
    result = sent['future'].result()
    assert result is not None and result.results[0].successful, result
    t, force = run['time_s'], run['force_n']
    before, after = p_loop_static_force(KP), p_loop_static_force(1.5 * KP)
    assert after > before * 1.05  # the two levels are distinguishable
    # Before the request: the old level; at the end: the new one.
    settled_before = force[(t > 0.35) & (t < request_at_s)]
    assert np.max(np.abs(settled_before - before)) < 0.005 * before
    settled_after = force[t > 1.1]
    assert np.max(np.abs(settled_after - after)) < 0.005 * after
    # The change took effect mid-run, after the request was sent.
    moved = t[(np.abs(force - before) > 0.01 * before) & (t > 0.35)]
    assert sent['sim_time_s'] <= moved[0] < 1.0
