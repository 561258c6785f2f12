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
