"""The diagnostics core: counters -> OK/WARN/ERROR, message and key/values, per status."""

from __future__ import annotations

import dataclasses

from hydraulic_common.core.diagnostics import (ERROR, OK, WARN, ControllerCounters,
                                               ControllerDiagnostics, CounterDeltas,
                                               PlantCounters, PlantDiagnostics)
from hydraulic_common.core.topics import ACTUATOR_STATE, recorded

PLANT_QUIET = PlantCounters(
    mode='lockstep', step=1000, watchdog_active=False, watchdog_trips=0, commands_accepted=1000,
    commands_rejected={'malformed': 0, 'stale': 0, 'future': 0}, commands_clamped=0,
    overruns=0, max_lateness_s=0.0, samples_skipped=0, lockstep_timeouts=0,
    limits_active=(), limit_steps={'relief': 0, 'valve_saturated': 0})

CONTROLLER_QUIET = ControllerCounters(
    sensor_topic=recorded(ACTUATOR_STATE), sensor_state='running', stale_sensor_events=0,
    samples_rejected={}, incompatible_qos_publishers=0, cycles=1000, last_cycle_state='running',
    cycle_time_total_s=0.1, cycle_time_max_s=0.0005, references_rejected={})


def _by_what(reports) -> dict:
    return {report.what: report for report in reports}


def test_counter_deltas_count_the_increase_since_the_previous_call() -> None:
    deltas = CounterDeltas()
    assert deltas.increase('a', 3) == 3
    assert deltas.increase('a', 3) == 0
    assert deltas.increase('a', 5) == 2
    assert deltas.increase('a', 1) == 1          # a restarted counter counts from zero
    assert deltas.increases('k', {'x': 2, 'y': 0}) == {'x': 2, 'y': 0}


def test_a_quiet_plant_is_ok_everywhere_with_its_totals_as_values() -> None:
    reports = _by_what(PlantDiagnostics().reports(PLANT_QUIET))
    assert list(reports) == ['command watchdog', 'valve commands', 'schedule', 'physical limits']
    assert all(report.level == OK for report in reports.values())
    assert reports['valve commands'].value('accepted') == '1000'
    assert reports['valve commands'].value('rejected stale') == '0'
    assert reports['schedule'].value('mode') == 'lockstep'
    assert reports['physical limits'].value('active') == 'none'


def test_watchdog_is_error_when_commands_stopped_and_warn_before_the_first() -> None:
    diagnostics = PlantDiagnostics()
    first = _by_what(diagnostics.reports(dataclasses.replace(
        PLANT_QUIET, watchdog_active=True, commands_accepted=0)))['command watchdog']
    assert first.level == WARN and 'first valve command' in first.message
    tripped = _by_what(diagnostics.reports(dataclasses.replace(
        PLANT_QUIET, watchdog_active=True, watchdog_trips=1)))['command watchdog']
    assert tripped.level == ERROR and tripped.value('trips') == '1'
    recovered = _by_what(diagnostics.reports(dataclasses.replace(
        PLANT_QUIET, watchdog_trips=2)))['command watchdog']
    assert recovered.level == WARN and 'tripped 1 times' in recovered.message
    quiet = _by_what(diagnostics.reports(dataclasses.replace(
        PLANT_QUIET, watchdog_trips=2)))['command watchdog']
    assert quiet.level == OK and quiet.value('trips') == '2'   # the total stays


def test_rejected_commands_warn_per_kind_once_then_the_status_returns_to_ok() -> None:
    diagnostics = PlantDiagnostics()
    rejected = dataclasses.replace(PLANT_QUIET, commands_rejected={'malformed': 0, 'stale': 3,
                                                                   'future': 1})
    report = _by_what(diagnostics.reports(rejected))['valve commands']
    assert report.level == WARN
    assert 'future 1' in report.message and 'stale 3' in report.message
    assert report.value('rejected') == '4' and report.value('rejected stale') == '3'
    assert _by_what(diagnostics.reports(rejected))['valve commands'].level == OK
    clamped = dataclasses.replace(rejected, commands_clamped=7)
    report = _by_what(diagnostics.reports(clamped))['valve commands']
    assert report.level == WARN and '7 clamped' in report.message


def test_skipped_samples_are_an_error_overruns_and_lockstep_timeouts_a_warning() -> None:
    diagnostics = PlantDiagnostics()
    skipped = dataclasses.replace(PLANT_QUIET, mode='realtime', overruns=2, samples_skipped=5,
                                  max_lateness_s=0.012)
    report = _by_what(diagnostics.reports(skipped))['schedule']
    assert report.level == ERROR and '5 samples skipped' in report.message
    assert report.value('max lateness [ms]') == '12'
    overrun = dataclasses.replace(skipped, overruns=3)
    assert _by_what(diagnostics.reports(overrun))['schedule'].level == WARN
    timeout = dataclasses.replace(overrun, lockstep_timeouts=1)
    report = _by_what(diagnostics.reports(timeout))['schedule']
    assert report.level == WARN and 'lockstep timeouts' in report.message
    assert _by_what(diagnostics.reports(timeout))['schedule'].level == OK


def test_physical_limits_warn_while_active_and_once_after() -> None:
    diagnostics = PlantDiagnostics()
    active = dataclasses.replace(PLANT_QUIET, limits_active=('relief',),
                                 limit_steps={'relief': 10, 'valve_saturated': 0})
    report = _by_what(diagnostics.reports(active))['physical limits']
    assert report.level == WARN and report.message == 'active: relief'
    assert report.value('steps relief') == '10'
    passed = dataclasses.replace(active, limits_active=(),
                                 limit_steps={'relief': 12, 'valve_saturated': 0})
    report = _by_what(diagnostics.reports(passed))['physical limits']
    assert report.level == WARN and 'since the last report: relief' in report.message
    assert _by_what(diagnostics.reports(passed))['physical limits'].level == OK


def test_a_running_controller_is_ok_and_reports_its_cycle_times() -> None:
    reports = _by_what(ControllerDiagnostics().reports(CONTROLLER_QUIET))
    assert list(reports) == ['sensor', 'reference', 'control cycle']
    assert all(report.level == OK for report in reports.values())
    assert reports['control cycle'].value('mean cycle time [ms]') == '0.1'
    assert reports['control cycle'].value('max cycle time [ms]') == '0.5'
    without = dataclasses.replace(CONTROLLER_QUIET, has_reference=False)
    assert [r.what for r in ControllerDiagnostics().reports(without)] == ['sensor',
                                                                          'control cycle']


def test_sensor_status_follows_the_watchdog_and_names_incompatible_publishers() -> None:
    diagnostics = ControllerDiagnostics()
    waiting = dataclasses.replace(CONTROLLER_QUIET, sensor_state='waiting_for_sensor', cycles=0,
                                  last_cycle_state='', incompatible_qos_publishers=1)
    reports = _by_what(diagnostics.reports(waiting))
    assert reports['sensor'].level == WARN and 'incompatible QoS' in reports['sensor'].message
    assert reports['control cycle'].message == 'no cycle yet'
    stale = dataclasses.replace(CONTROLLER_QUIET, sensor_state='stale_sensor',
                                stale_sensor_events=1)
    report = _by_what(diagnostics.reports(stale))['sensor']
    assert report.level == ERROR and report.value('stale sensor events') == '1'


def test_rejected_samples_and_references_warn_per_kind() -> None:
    diagnostics = ControllerDiagnostics()
    rejected = dataclasses.replace(CONTROLLER_QUIET, samples_rejected={'future': 2},
                                   references_rejected={'non_finite': 1})
    reports = _by_what(diagnostics.reports(rejected))
    assert reports['sensor'].level == WARN and 'future 2' in reports['sensor'].message
    assert reports['sensor'].value('samples rejected future') == '2'
    assert reports['reference'].level == WARN
    assert reports['reference'].value('references rejected non_finite') == '1'
    again = _by_what(diagnostics.reports(rejected))
    assert again['sensor'].level == OK and again['reference'].level == OK


def test_a_degraded_latest_cycle_warns() -> None:
    for state, level in (('invalid_sensor', WARN), ('stale_reference', WARN), ('holding', OK)):
        counters = dataclasses.replace(CONTROLLER_QUIET, last_cycle_state=state)
        report = _by_what(ControllerDiagnostics().reports(counters))['control cycle']
        assert report.level == level, state
