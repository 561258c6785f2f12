"""Shared fixtures of the test tiers.

Node tier (in-process): ``ros_context`` gives each test a fresh rclpy ``Context`` on the run's
own domain (``ROS_DOMAIN_ID``, set by scripts/test.sh or scripts/env.sh), DDS on loopback UDP;
``ros_executor`` a ``SingleThreadedExecutor`` in it; ``spin_until`` spins that executor until a
condition holds. rclpy is imported inside the fixtures so the core tier never loads it.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import Callable

import pytest

from hydraulic_common.core.dds_transport import loopback_configured

# The benchmarks (bench/) are imported from the repository's root, which `python -m pytest`
# puts on the path only when run from there; colcon test runs it in hydraulic_scenarios/.
_REPO = str(Path(__file__).resolve().parents[1])
if _REPO not in sys.path:
    sys.path.insert(0, _REPO)

_SPIN_TIMEOUT_S = 10.0  # generous: a slow machine must not fail a test, only a wrong answer


@pytest.fixture(scope='session')
def ros_domain_id() -> int:
    """The run's ROS domain (from ``ROS_DOMAIN_ID``); DDS is confined to loopback UDP."""
    if not loopback_configured():
        pytest.fail('DDS is not on the loopback-UDP profile: run the tests through `make test` '
                    'or source scripts/env.sh (hydraulic_common/dds/loopback.sh)')
    value = os.environ.get('ROS_DOMAIN_ID')
    if value is None:
        pytest.fail('ROS_DOMAIN_ID is not set: source scripts/env.sh or run scripts/test.sh')
    return int(value)


@pytest.fixture
def ros_context(ros_domain_id: int):
    """A fresh, initialised rclpy Context; shut down after the test (nodes first)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    context = Context()
    rclpy.init(context=context, domain_id=ros_domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@pytest.fixture
def ros_executor(ros_context):
    """A SingleThreadedExecutor of ``ros_context``; node fixtures add and remove their nodes."""
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=ros_context)
    try:
        yield executor
    finally:
        executor.shutdown(timeout_sec=1.0)


@pytest.fixture
def spin_until(ros_executor) -> Callable[..., bool]:
    """``spin_until(condition, timeout_s=10)``: spin ``ros_executor`` until ``condition()``.

    Returns whether the condition became true; callers assert on it, so a timeout fails the
    test with the condition's own message instead of hanging.
    """

    def spin(condition: Callable[[], bool], timeout_s: float = _SPIN_TIMEOUT_S) -> bool:
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline:
                return False
            ros_executor.spin_once(timeout_sec=0.01)
        return True

    return spin
