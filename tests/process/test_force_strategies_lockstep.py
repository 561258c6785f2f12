"""The five Conrad & Jensen strategies through the ROS graph, in lockstep.

Each strategy's figures - those of docs/reproduction/conrad_jensen.md's networked table - must
be what the in-process loop of ``tests/conrad_jensen_reference_runs.py`` gave, within the
tolerances of its file (what rounding can do): the graph adds no numerics of its own. How
they compare with the paper is tests/core/test_conrad_jensen_paper.py, on the same figures.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters

import conrad_jensen_reference_runs as reference_runs
from hydraulic_controllers.core.conrad_jensen_force import STRATEGIES
from hydraulic_recording.bag import read_messages
from hydraulic_scenarios.core.force_run_analysis import analyse_force_run, load_force_run
from hydraulic_scenarios.core.response_metrics import fit_sinusoid
from hydraulic_scenarios.force_scenario import ForceScenario, run_force_scenario

SHORT = reference_runs.scenario_of('networked/force_feedback')   # 0.2 s step, two periods
REFERENCE = json.loads(reference_runs.PATH.read_text())


@pytest.fixture(scope='module')
def amplitudes(tmp_path_factory):
    """Disturbance amplitude [% of 500 N] and step metrics per strategy (one run each)."""
    out = tmp_path_factory.mktemp('strategies')
    results = {}
    for strategy in STRATEGIES:
        scenario = SHORT.with_strategy(strategy)
        run = run_force_scenario(scenario, out / strategy, progress=False)
        metrics = analyse_force_run(load_force_run(run.bag_path), scenario)
        assert metrics['missing_samples'] == 0 and metrics['unanswered_samples'] == 0
        results[strategy] = metrics
    return results


def pct(amplitudes, strategy):
    return amplitudes[strategy]['disturbance']['amplitude_pct_of_reference']


def test_feedforward_and_costate_order_the_strategies_as_the_paper(amplitudes):
    # Paper: 1 > 3 > 2 > 4 >= 5. With the 1 ms command delay 1 and 3 swap (109 % vs 127 %):
    # the delay-compensated state feedback loses low-frequency gain; without the delay the
    # full order holds (tests/core/test_conrad_jensen_paper.py). The rest of the order holds.
    assert pct(amplitudes, 'force_feedback_velocity_ff') < min(
        pct(amplitudes, 'force_feedback'), pct(amplitudes, 'state_feedback'))
    assert pct(amplitudes, 'state_feedback_integral') < pct(amplitudes,
                                                            'force_feedback_velocity_ff')
    assert pct(amplitudes, 'state_feedback_integral_velocity_ff') <= pct(
        amplitudes, 'state_feedback_integral')


@pytest.mark.parametrize('strategy', STRATEGIES)
def test_graph_run_gives_the_reference_figures(amplitudes, strategy):
    # 109.02 / 19.35 / 126.91 / 3.81 / 0.54 % and 67 / 67 / 15 / 23 / 23 ms on the page.
    assert SHORT.with_strategy(strategy) == reference_runs.scenario_of(f'networked/{strategy}')
    got = reference_runs.metrics_figures(amplitudes[strategy])
    assert reference_runs.deviations(got, REFERENCE['runs'][f'networked/{strategy}']) == []


def test_switching_strategy_through_set_parameters_changes_the_amplitude_mid_run(tmp_path):
    scenario = ForceScenario(step_duration_s=0.2, disturbance_periods=4)
    switch_at_s = 2.2
    sent = {}

    def discover(probe) -> None:
        client = probe.node.create_client(SetParameters, '/force_controller/set_parameters')
        probe.wait_until(client.service_is_ready, 30.0, 'the controller\'s parameter service')
        sent['client'] = client

    def switch(probe, sim_time_s: float) -> None:
        if sim_time_s < switch_at_s or 'future' in sent:
            return
        client = sent['client']
        sent['future'] = client.call_async(SetParameters.Request(parameters=[Parameter(
            name='strategy', value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                  string_value='state_feedback_integral'))]))
        sent['sim_time_s'] = sim_time_s

    bag = run_force_scenario(scenario, tmp_path, progress=False, during_run=switch,
                             before_start=discover).bag_path
    run = load_force_run(bag)
    assert sent['future'].result().results[0].successful
    t, force, current = run['time_s'], run['force_n'], run['command_current_a']
    before = (t >= 1.2) & (t < switch_at_s)
    after = t >= 3.2
    amplitude_before = fit_sinusoid(t[before], force[before], 1.0).amplitude / 5.0
    amplitude_after = fit_sinusoid(t[after], force[after], 1.0).amplitude / 5.0
    assert amplitude_before > 80.0 and amplitude_after < 10.0
    # Bumpless: on the sample where the new strategy takes over (the controller's status says
    # which), the command moves no more than it does from sample to sample anyway.
    statuses = read_messages(bag, ['/force_controller/status'])['/force_controller/status']
    first_new = min(status.sensor_sequence for _, status in statuses
                    if status.strategy == 'state_feedback_integral')
    assert first_new / 1000.0 >= sent['sim_time_s']
    command_t = run['command_sequence'] / 1000.0
    index = int(np.searchsorted(run['command_sequence'], first_new))
    jump = abs(current[index] - current[index - 1])
    typical = np.percentile(np.abs(np.diff(current[(command_t > 1.2) & (command_t < 2.0)])),
                            99)
    # (A switch without initialising the co-state jumps by the difference of the two laws,
    # some 1e-4 A here: 30 times the typical step.)
    assert jump < 4.0 * typical, (jump, typical)
