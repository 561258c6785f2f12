"""Process tier: executables started as a user would (``ros2 run`` layout), talking over DDS."""

import os

import pytest

from hydraulic_common.core.dds_transport import loopback_configured


@pytest.fixture(autouse=True)
def _dds_stays_on_loopback():
    # Every child inherits this process's environment (hydraulic_scenarios.launch_free sets
    # the loopback-UDP profile again); refuse to run a process test that could leave loopback.
    assert loopback_configured(), \
        'run the process tests through `make test` (scripts/env.sh selects the loopback profile)'
    assert os.environ.get('ROS_DOMAIN_ID'), 'each test run needs its own ROS_DOMAIN_ID'
    yield


def pytest_collection_modifyitems(items):
    for item in items:
        if '/process/' in str(item.fspath):
            item.add_marker(pytest.mark.process)


@pytest.fixture(scope='session')
def separate_lockstep_run(tmp_path_factory):
    """``(scenario, run)``: one short lockstep force run as separate processes, which both
    bit-identity tests compare against (test_force_loop_lockstep.py: a second separate run;
    test_compose.py: the composed run), so that it runs once."""
    from hydraulic_scenarios.force_scenario import ForceScenario, run_force_scenario
    from hydraulic_scenarios.launch_free import LAYOUT_VARIABLE

    scenario = ForceScenario(reference_force_n=500.0, step_duration_s=0.1,
                             disturbance_periods=2, disturbance_frequency_hz=10.0,
                             controller_parameters={'strategy': 'state_feedback_integral'})
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(LAYOUT_VARIABLE, 'separate')
        run = run_force_scenario(scenario, tmp_path_factory.mktemp('separate_lockstep'),
                                 progress=False)
    return scenario, run
