"""The one scenario spec: what it refuses, what it fills in, and the keyword form beside it."""

import pytest

from hydraulic_scenarios import scenario_runner
from hydraulic_scenarios.launch_free import LaunchError, NodeSpec, RunHooks, ScenarioSpec

PLANT = NodeSpec('plant_sim', 'hydraulic_plant_sim', 'plant_sim', {'model': 'force_actuator'})


def test_a_spec_refuses_an_unknown_mode_and_a_duration_that_is_not_positive():
    with pytest.raises(LaunchError, match="mode 'wallclock'"):
        ScenarioSpec(PLANT, 1.0, ['/actuator_state'], mode='wallclock')
    for duration_s in (0.0, -1.0, float('nan')):
        with pytest.raises(LaunchError, match='duration_s'):
            ScenarioSpec(PLANT, duration_s, ['/actuator_state'])


def test_a_spec_holds_its_lists_as_tuples_and_copies_with_changes():
    topics, nodes = ['/actuator_state'], [NodeSpec('c', 'p', 'e')]
    spec = ScenarioSpec(PLANT, 1.0, topics, nodes)
    topics.append('/later')                    # the caller's list changes; the spec does not
    assert spec.record_topics == ('/actuator_state',) and spec.nodes == tuple(nodes)
    assert spec.recorder.executable == 'bag_recorder' and spec.mode == 'lockstep'
    realtime = spec.with_options(mode='realtime', drain_s=1.0)
    assert (realtime.mode, realtime.drain_s, spec.mode) == ('realtime', 1.0, 'lockstep')


def test_the_keyword_form_builds_the_same_spec_and_hooks(monkeypatch, tmp_path):
    seen = {}

    def fake_run(spec, out_dir, hooks, progress, progress_stream):
        seen.update(spec=spec, out_dir=out_dir, hooks=hooks, progress=progress)
        return 'ran'

    monkeypatch.setattr(scenario_runner, 'run_scenario', fake_run)

    def before(probe):
        return None

    result = scenario_runner.run_lockstep_scenario(
        tmp_path, PLANT, 2.0, ['/a'], [], label='x', drain_s=0.5, before_start=before,
        progress=False)
    assert result == 'ran' and seen['out_dir'] == tmp_path and seen['progress'] is False
    assert seen['spec'] == ScenarioSpec(PLANT, 2.0, ('/a',), (), label='x', drain_s=0.5)
    assert seen['hooks'] == RunHooks(before_start=before)
    with pytest.raises(TypeError):             # a misspelt option is not silently ignored
        scenario_runner.run_lockstep_scenario(tmp_path, PLANT, 2.0, ['/a'], drian_s=0.5)
