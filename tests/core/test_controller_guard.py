"""The controllers' input guard without ROS: stamp window, sensor watchdog, reference age."""

from __future__ import annotations

import math

import pytest

from hydraulic_common.core.controller_guard import (RUNNING, STALE_SENSOR, WAITING_FOR_SENSOR,
                                                    GuardConfig, InputRejected, ReferenceAge,
                                                    RejectionCounts, SensorWatchdog, check_stamp,
                                                    require_finite, safe_command)

CONFIG = GuardConfig(sensor_timeout_s=0.1, wall_timeout_s=2.0, stamp_tolerance_s=0.005)


@pytest.mark.parametrize('stamp_s, kind', [(10.006, 'future'), (9.899, 'too_old'),
                                           (math.nan, 'non_finite'), (math.inf, 'non_finite')])
def test_stamps_outside_the_window_are_rejected_by_kind(stamp_s, kind) -> None:
    with pytest.raises(InputRejected) as caught:
        check_stamp(stamp_s, 10.0, 0.1, 0.005)
    assert caught.value.kind == kind


@pytest.mark.parametrize('stamp_s', [10.005, 10.0, 9.9])
def test_stamps_inside_the_window_pass(stamp_s) -> None:
    check_stamp(stamp_s, 10.0, 0.1, 0.005)


def test_watchdog_waits_for_a_fresh_sample_then_runs() -> None:
    watchdog = SensorWatchdog(CONFIG)
    assert watchdog.state == WAITING_FOR_SENSOR
    assert not watchdog.poll(100.0, 100.0)          # never stale before any sample
    with pytest.raises(InputRejected):
        watchdog.admit(0.5, 10.0, 0.0)               # an old sample does not start it
    assert watchdog.state == WAITING_FOR_SENSOR
    assert watchdog.admit(10.0, 10.0, 0.0) is True   # the first fresh one (re)starts the law
    assert watchdog.state == RUNNING
    assert watchdog.admit(10.001, 10.001, 0.001) is False


def test_watchdog_goes_stale_once_on_the_node_clock_and_restarts_on_a_fresh_sample() -> None:
    # 0.125 s: exact in binary, so "exactly the timeout" is exact.
    watchdog = SensorWatchdog(GuardConfig(sensor_timeout_s=0.125))
    watchdog.admit(1.0, 1.0, 50.0)
    assert not watchdog.poll(1.125, 50.0)              # exactly the timeout: still fresh
    assert watchdog.poll(1.1251, 50.0)
    assert watchdog.state == STALE_SENSOR and watchdog.stale_events == 1
    assert not watchdog.poll(5.0, 60.0)                # once per outage
    assert watchdog.admit(5.0, 5.0, 60.0) is True      # restart
    assert watchdog.state == RUNNING


def test_watchdog_goes_stale_on_the_wall_clock_when_simulated_time_stops() -> None:
    watchdog = SensorWatchdog(CONFIG)
    watchdog.admit(3.0, 3.0, 100.0)
    assert not watchdog.poll(3.0, 101.9)
    assert watchdog.poll(3.0, 102.01)                  # /clock stopped, wall time went on


def test_watchdog_never_expires_on_a_clock_that_jumped_back() -> None:
    watchdog = SensorWatchdog(CONFIG)
    watchdog.admit(30.0, 30.0, 1.0)
    assert not watchdog.poll(0.0, 1.5)                 # restarted plant reset /clock


@pytest.mark.parametrize('field, value', [('sensor_timeout_s', 0.0), ('sensor_timeout_s', math.nan),
                                          ('wall_timeout_s', -1.0), ('stamp_tolerance_s', -1e-3),
                                          ('stamp_tolerance_s', math.inf)])
def test_guard_config_refuses_bad_limits_naming_them(field, value) -> None:
    with pytest.raises(ValueError, match=field):
        GuardConfig(**{field: value})


def test_reference_age_counts_in_sample_time_from_arrival() -> None:
    age = ReferenceAge()
    assert not age.stale(1.0, 0.5)                    # no reference: nothing to be stale
    age.admit(0.0, 100.0, 0.5, 0.005, latest_sample_s=None)   # unstamped, before any sample
    assert not age.stale(2.0, 0.5)                    # fresh from the first sample on
    assert not age.stale(2.5, 0.5)
    assert age.stale(2.5001, 0.5)
    age.admit(0.0, 100.0, 0.5, 0.005, latest_sample_s=3.0)
    assert not age.stale(3.4, 0.5)
    age.clear()
    assert not age.stale(100.0, 0.5)


@pytest.mark.parametrize('stamp_s, kind', [(100.01, 'future'), (99.4, 'too_old')])
def test_stamped_reference_outside_the_window_is_rejected(stamp_s, kind) -> None:
    age = ReferenceAge()
    with pytest.raises(InputRejected) as caught:
        age.admit(stamp_s, 100.0, 0.5, 0.005, latest_sample_s=1.0)
    assert caught.value.kind == kind
    assert not age.present


def test_safe_command_clamps_and_zeroes_a_partly_non_finite_command() -> None:
    assert safe_command([0.5, -3.0, 0.1], 1.0) == ((0.5, -1.0, 0.1), False)
    assert safe_command([0.5, math.nan, 0.1], 1.0) == ((0.0, 0.0, 0.0), True)
    assert safe_command([math.inf], 1.0) == ((0.0,), True)
    with pytest.raises(ValueError):
        safe_command([0.0], math.nan)


def test_require_finite_names_size_and_value_defects() -> None:
    with pytest.raises(InputRejected, match='expected 6') as caught:
        require_finite('leg_length', [0.6] * 5, 6)
    assert caught.value.kind == 'size'
    with pytest.raises(InputRejected) as caught:
        require_finite('value', [math.nan])
    assert caught.value.kind == 'non_finite'


def test_rejection_counts_by_kind() -> None:
    counts = RejectionCounts()
    for kind in ('future', 'too_old', 'future'):
        counts.add(kind)
    assert counts.total == 3 and counts.by_kind == {'future': 2, 'too_old': 1}
    assert counts.summary() == 'future 2, too_old 1'
