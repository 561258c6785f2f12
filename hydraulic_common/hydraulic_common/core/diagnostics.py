"""Counters -> diagnostics: the level, message and key/values of each ``/diagnostics`` status.

ROS-free: a node collects its counters into a snapshot (:class:`PlantCounters`,
:class:`ControllerCounters`) about once a second, and :class:`PlantDiagnostics` /
:class:`ControllerDiagnostics` turn it into :class:`Report` s; the thin publisher
(:mod:`hydraulic_common.diagnostics`) only copies them into a ``DiagnosticArray``. The levels are
those of ``diagnostic_msgs/DiagnosticStatus``. Counters are cumulative; a level judges what
changed since the previous report (``increase``), so a fault from an hour ago does not keep a
status at WARN, while the totals stay in the key/values.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

__all__ = ['OK', 'WARN', 'ERROR', 'STALE', 'LEVEL_NAMES', 'Report', 'noncritical_report',
           'CounterDeltas',
           'PlantCounters', 'PlantDiagnostics', 'ControllerCounters', 'ControllerDiagnostics']

# The values of DiagnosticStatus.OK / WARN / ERROR / STALE.
OK, WARN, ERROR, STALE = 0, 1, 2, 3
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', STALE: 'STALE'}


@dataclass(frozen=True)
class Report:
    """One status: ``what`` follows ``'<node name>: '`` in the status name."""

    what: str
    level: int
    message: str
    values: tuple[tuple[str, str], ...] = ()

    def value(self, key: str) -> str:
        return dict(self.values)[key]


def _text(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return f'{value:.6g}'
    return str(value)


def _values(*pairs: tuple[str, object]) -> tuple[tuple[str, str], ...]:
    return tuple((key, _text(value)) for key, value in pairs)


def _per_kind(prefix: str, counts: Mapping[str, int]) -> tuple[tuple[str, object], ...]:
    return tuple((f'{prefix} {kind}', count) for kind, count in sorted(counts.items()))


def _kinds(increases: Mapping[str, int]) -> str:
    return ', '.join(f'{kind} {count}' for kind, count in sorted(increases.items()) if count)


class CounterDeltas:
    """The increase of named cumulative counters since the previous call for the same name."""

    def __init__(self) -> None:
        self._previous: dict[str, int] = {}

    def increase(self, name: str, value: int) -> int:
        previous = self._previous.get(name, 0)
        self._previous[name] = value
        # A counter that went back (a restarted count) counts from zero again.
        return value - previous if value >= previous else value

    def increases(self, prefix: str, counts: Mapping[str, int]) -> dict[str, int]:
        return {kind: self.increase(f'{prefix}/{kind}', count) for kind, count in counts.items()}


# --- plant_sim ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class PlantCounters:
    """What plant_sim counts, at one instant (times in s)."""

    mode: str                               # 'realtime' or 'lockstep'
    step: int
    watchdog_active: bool                   # valves held at 0 A now (no valid command)
    watchdog_trips: int
    commands_accepted: int
    commands_rejected: Mapping[str, int]    # per kind: malformed, stale, future
    commands_clamped: int
    overruns: int
    max_lateness_s: float
    samples_skipped: int
    lockstep_timeouts: int
    limits_active: Sequence[str] = ()       # names of the limits active at the latest sample
    limit_steps: Mapping[str, int] = field(default_factory=dict)   # steps per limit so far


class PlantDiagnostics:
    """plant_sim's statuses: ``command watchdog``, ``valve commands``, ``schedule``,
    ``physical limits``.

    Rules (``increase``: since the previous report):

    * command watchdog: ERROR while it holds the valves at 0 after commands had been accepted
      (the controller fell silent); WARN while it does so before the first command, or if it
      tripped since the previous report; else OK;
    * valve commands: WARN if commands were rejected or clamped since the previous report;
    * schedule: ERROR if samples were skipped (simulated, not published: a recording has a
      hole), WARN on overruns (realtime) or lockstep timeouts since the previous report;
    * physical limits: WARN while a limit is active or if one was since the previous report.
    """

    def __init__(self) -> None:
        self._deltas = CounterDeltas()

    def reports(self, counters: PlantCounters) -> list[Report]:
        return [self._watchdog(counters), self._commands(counters), self._schedule(counters),
                self._limits(counters)]

    def _watchdog(self, c: PlantCounters) -> Report:
        trips = self._deltas.increase('watchdog_trips', c.watchdog_trips)
        if c.watchdog_active and c.commands_accepted:
            level, message = ERROR, 'tripped: no valid valve command, valves at 0'
        elif c.watchdog_active:
            level, message = WARN, 'waiting for a first valve command, valves at 0'
        elif trips:
            level, message = WARN, f'tripped {trips} times since the last report, commanded now'
        else:
            level, message = OK, 'commanded'
        return Report('command watchdog', level, message, _values(
            ('active', c.watchdog_active), ('trips', c.watchdog_trips),
            ('commands accepted', c.commands_accepted)))

    def _commands(self, c: PlantCounters) -> Report:
        rejected = self._deltas.increases('rejected', c.commands_rejected)
        clamped = self._deltas.increase('clamped', c.commands_clamped)
        notes = []
        if any(rejected.values()):
            notes.append(f'rejected since the last report: {_kinds(rejected)}')
        if clamped:
            notes.append(f'{clamped} clamped to the rated current')
        return Report('valve commands', WARN if notes else OK, '; '.join(notes) or 'ok', _values(
            ('accepted', c.commands_accepted),
            ('rejected', sum(c.commands_rejected.values())),
            *_per_kind('rejected', c.commands_rejected),
            ('clamped', c.commands_clamped)))

    def _schedule(self, c: PlantCounters) -> Report:
        overruns = self._deltas.increase('overruns', c.overruns)
        skipped = self._deltas.increase('samples_skipped', c.samples_skipped)
        timeouts = self._deltas.increase('lockstep_timeouts', c.lockstep_timeouts)
        if skipped:
            level, message = ERROR, f'{skipped} samples skipped since the last report'
        elif overruns or timeouts:
            level = WARN
            message = (f'{timeouts} lockstep timeouts since the last report' if timeouts
                       else f'{overruns} overruns since the last report')
        else:
            level, message = OK, f'{c.mode}, on time'
        return Report('schedule', level, message, _values(
            ('mode', c.mode), ('step', c.step), ('overruns', c.overruns),
            ('max lateness [ms]', c.max_lateness_s * 1e3),
            ('samples skipped', c.samples_skipped), ('lockstep timeouts', c.lockstep_timeouts)))

    def _limits(self, c: PlantCounters) -> Report:
        increased = [name for name, count in self._deltas.increases('limit', c.limit_steps).items()
                     if count]
        if c.limits_active:
            level, message = WARN, 'active: ' + ', '.join(c.limits_active)
        elif increased:
            level, message = WARN, 'active since the last report: ' + ', '.join(increased)
        else:
            level, message = OK, 'none active'
        return Report('physical limits', level, message, _values(
            ('active', ' '.join(c.limits_active) or 'none'),
            *((f'steps {name}', count) for name, count in c.limit_steps.items())))


# --- controllers -------------------------------------------------------------------------------
@dataclass(frozen=True)
class ControllerCounters:
    """What a controller (ControllerNode) counts, at one instant."""

    sensor_topic: str
    sensor_state: str                       # waiting_for_sensor, running, stale_sensor
    stale_sensor_events: int
    samples_rejected: Mapping[str, int]     # per kind: future, too_old, non_finite, ...
    incompatible_qos_publishers: int        # sensor publishers whose QoS cannot match
    cycles: int                             # samples the law answered
    last_cycle_state: str                   # ~/status state of the latest cycle ('' if none)
    cycle_time_total_s: float
    cycle_time_max_s: float
    has_reference: bool = True
    references_rejected: Mapping[str, int] = field(default_factory=dict)


# Cycle states that mean the law could not do its job with what it was given.
_DEGRADED_CYCLE_STATES = frozenset({'invalid_sensor', 'stale_reference'})


class ControllerDiagnostics:
    """A controller's statuses: ``sensor``, ``reference`` (if it has one), ``control cycle``.

    Rules (``increase``: since the previous report):

    * sensor: ERROR in ``stale_sensor``; WARN while ``waiting_for_sensor`` (a publisher with
      an incompatible QoS is named in the message), or if samples were rejected since the
      previous report; else OK;
    * reference: WARN if references were rejected since the previous report;
    * control cycle: WARN if the latest cycle's state was ``invalid_sensor`` or
      ``stale_reference``; else OK.
    """

    def __init__(self) -> None:
        self._deltas = CounterDeltas()

    def reports(self, counters: ControllerCounters) -> list[Report]:
        out = [self._sensor(counters)]
        if counters.has_reference:
            out.append(self._reference(counters))
        out.append(self._cycle(counters))
        return out

    def _sensor(self, c: ControllerCounters) -> Report:
        rejected = self._deltas.increases('samples', c.samples_rejected)
        if c.sensor_state == 'stale_sensor':
            level, message = ERROR, f'stale: no fresh sample on {c.sensor_topic}, valves at 0'
        elif c.sensor_state == 'waiting_for_sensor':
            level, message = WARN, f'waiting for a first sample on {c.sensor_topic}'
            if c.incompatible_qos_publishers:
                message += (f' ({c.incompatible_qos_publishers} publishers with incompatible '
                            'QoS: see qos_overrides)')
        elif any(rejected.values()):
            level = WARN
            message = f'samples rejected since the last report: {_kinds(rejected)}'
        else:
            level, message = OK, 'fresh samples'
        return Report('sensor', level, message, _values(
            ('topic', c.sensor_topic), ('state', c.sensor_state),
            ('stale sensor events', c.stale_sensor_events),
            ('samples rejected', sum(c.samples_rejected.values())),
            *_per_kind('samples rejected', c.samples_rejected),
            ('incompatible QoS publishers', c.incompatible_qos_publishers)))

    def _reference(self, c: ControllerCounters) -> Report:
        rejected = self._deltas.increases('references', c.references_rejected)
        if any(rejected.values()):
            level = WARN
            message = f'references rejected since the last report: {_kinds(rejected)}'
        else:
            level, message = OK, 'ok'
        return Report('reference', level, message, _values(
            ('references rejected', sum(c.references_rejected.values())),
            *_per_kind('references rejected', c.references_rejected)))

    def _cycle(self, c: ControllerCounters) -> Report:
        if c.last_cycle_state in _DEGRADED_CYCLE_STATES:
            level, message = WARN, f'latest cycle: {c.last_cycle_state}'
        else:
            level = OK
            message = f'latest cycle: {c.last_cycle_state}' if c.cycles else 'no cycle yet'
        mean_ms = c.cycle_time_total_s / c.cycles * 1e3 if c.cycles else 0.0
        return Report('control cycle', level, message, _values(
            ('cycles', c.cycles), ('latest state', c.last_cycle_state or 'none'),
            ('mean cycle time [ms]', mean_ms), ('max cycle time [ms]', c.cycle_time_max_s * 1e3)))


def noncritical_report(dropped_by_topic: dict[str, int]) -> Report:
    """The node's non-critical publications (status, mirrors, diagnostics): OK while none was
    dropped, WARN once any was (its writer thread fell a whole queue behind the loop)."""
    dropped = sum(dropped_by_topic.values())
    values = tuple((f'dropped {topic}', _text(count))
                   for topic, count in sorted(dropped_by_topic.items()))
    if dropped:
        worst = max(dropped_by_topic, key=dropped_by_topic.get)
        return Report('non-critical publications', WARN,
                      f'{dropped} dropped (most on {worst}): their writer fell behind', values)
    return Report('non-critical publications', OK, 'none dropped', values)
