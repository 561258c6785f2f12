"""The one way every scenario runs through the ROS graph: a :class:`ScenarioSpec` and
:func:`run_scenario`.

A scenario (force, PWM, Stewart, crane, identification) says *what* to run in a
:class:`ScenarioSpec` - the plant, its nodes, for how long, what to record - and analyses the
bag :func:`run_scenario` leaves behind. The runner does the same for all of them: recorder, the
scenario's nodes and a paused plant as processes (or one composed process); wait for the
recorder's latched ``~/ready``; release the plant (``~/start``); follow it to its end; stop the
others; check every exit code. What a scenario must do on the way (wait for an observer, push
an identified model into a controller) goes into :class:`RunHooks`.
"""

from __future__ import annotations

import shutil
import sys
import time
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Callable, Mapping, Sequence, TextIO

from hydraulic_scenarios.graph_probe import GraphProbe
from hydraulic_scenarios.node_spec import BAG_RECORDER, ComposedStart, NodeSpec, scenario_layout
from hydraulic_scenarios.processes import LaunchError, ProcessGroup, WaitTimeout, exit_text
from hydraulic_scenarios.progress_bar import ProgressBar

__all__ = ['ScenarioSpec', 'RunHooks', 'ScenarioRun', 'run_scenario', 'run_lockstep_scenario',
           'check_exit_codes', 'MODES']

MODES = ('lockstep', 'realtime')


@dataclass(frozen=True)
class ScenarioSpec:
    """One run through the graph: what to start, for how long, what to record.

    ``plant`` is started with ``mode``, ``start_paused:=true`` and ``duration_s`` [s of
    simulated time]; ``nodes`` (controllers, observers, excitations) before it, each with
    ``use_sim_time:=true`` in lockstep unless it sets it; ``recorder`` first, recording
    ``record_topics``. ``mode`` ``realtime``: the plant on the wall clock and the nodes on
    their system clock (no ``use_sim_time``, no progress bar). ``composed`` (default: what
    :data:`~hydraulic_scenarios.node_spec.LAYOUT_VARIABLE` says): every node in one
    ``compose`` process (same names, topics, parameters; the log ``logs/composed.log``).

    Timeouts [s]: ``connect_timeout_s`` for the recorder to be ready and the plant's start
    service; ``run_timeout_s`` for the plant to finish (default 60 x ``duration_s`` + 60:
    lockstep runs at whatever speed the machine manages); ``exit_timeout_s`` for the nodes that
    exit by themselves (``NodeSpec.exits_by_itself``); then ``drain_s`` of wall time lets the
    recorder take what it still holds.

    ``label`` names the progress bar, ``probe_name`` the runner's own node;
    ``ready_topic``, ``start_service`` and ``progress_topic`` (the plant's status, whose stamps
    are simulated time) are the recorder's and plant's names.
    """

    plant: NodeSpec
    duration_s: float
    record_topics: Sequence[str]
    nodes: Sequence[NodeSpec] = ()
    recorder: NodeSpec = BAG_RECORDER
    mode: str = 'lockstep'
    composed: bool | None = None
    label: str = 'simulating'
    probe_name: str = 'scenario_probe'
    connect_timeout_s: float = 60.0
    run_timeout_s: float | None = None
    exit_timeout_s: float = 30.0
    drain_s: float = 0.0
    ready_topic: str = '/bag_recorder/ready'
    start_service: str = '/plant_sim/start'
    progress_topic: str = '/plant_status'

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise LaunchError(f'mode {self.mode!r}: not lockstep or realtime')
        if not self.duration_s > 0.0:
            raise LaunchError(f'duration_s {self.duration_s!r}: must be > 0 s')
        object.__setattr__(self, 'record_topics', tuple(self.record_topics))
        object.__setattr__(self, 'nodes', tuple(self.nodes))

    def with_options(self, **changes) -> 'ScenarioSpec':
        """A copy with ``changes`` (``dataclasses.replace``)."""
        return replace(self, **changes)


@dataclass(frozen=True)
class RunHooks:
    """What a scenario does on the way, each optional.

    ``on_probe(probe)`` before any process starts (e.g. a subscription of the probe's own,
    matched before the run); ``before_start(probe)`` once connected, before the plant's first
    step; ``during_run(probe, sim_time_s)`` polled while it runs; ``after_plant(probe, group)``
    when the plant has finished, before the others are stopped.
    """

    on_probe: Callable[[GraphProbe], None] | None = None
    before_start: Callable[[GraphProbe], None] | None = None
    during_run: Callable[[GraphProbe, float], None] | None = None
    after_plant: Callable[[GraphProbe, ProcessGroup], None] | None = None


@dataclass
class ScenarioRun:
    """What one run left behind: the bag, one log per node, every node's exit code."""

    out_dir: Path
    bag_path: Path
    exit_codes: dict[str, int]
    wall_time_s: float

    @property
    def log_dir(self) -> Path:
        return self.out_dir / 'logs'


def check_exit_codes(exit_codes: Mapping[str, int], log_dir: Path) -> None:
    """Raise :class:`LaunchError` naming every node that did not exit with 0."""
    bad = {name: code for name, code in exit_codes.items() if code != 0}
    if bad:
        detail = ', '.join(f'{name} {exit_text(code)}' for name, code in bad.items())
        raise LaunchError(f'nodes exited with errors {bad} ({detail}); logs in {log_dir}')


def run_scenario(spec: ScenarioSpec, out_dir: Path, hooks: RunHooks = RunHooks(), *,
                 progress: bool = True, progress_stream: TextIO | None = None) -> ScenarioRun:
    """Run ``spec`` through the ROS graph; its bag is ``out_dir/bag`` (replaced if there).

    In order: the recorder, each of ``spec.nodes``, then the plant, each a process with its
    log in ``out_dir/logs`` (or all in one ``compose`` process). The plant is released only
    once the recorder's latched ready topic is true, so the bag misses nothing; the run then
    lasts until the plant exits by itself - composed: until its status reports the last step -
    then the nodes that exit by themselves are waited for, then ``drain_s`` passes, and
    everything else is stopped with SIGINT (last started first).

    Any node that dies on the way is reported at once by name, exit code and log tail, and the
    others are stopped; so is a recorder that is not ready within ``connect_timeout_s``. Every
    node must exit with 0, or :class:`LaunchError` names each that did not.

    With ``progress`` (lockstep only) the simulated time is shown as a :class:`ProgressBar` on
    ``progress_stream`` (default stderr); ``hooks.during_run`` gets the same time.
    """
    lockstep = spec.mode == 'lockstep'
    progress = progress and lockstep
    composed = scenario_layout() == 'composed' if spec.composed is None else spec.composed
    recorder, plant = spec.recorder, spec.plant
    out_dir = Path(out_dir)
    bag_path = out_dir / 'bag'
    if bag_path.exists():
        shutil.rmtree(bag_path)
    out_dir.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    # Progress from plant_status (10 Hz of simulated time), not /clock: a /clock reader would
    # be one more delivery per step on the lockstep's critical path and a 1 kHz callback here.
    probe = GraphProbe(spec.probe_name, sim_time_topic=spec.progress_topic)
    try:
        if hooks.on_probe is not None:
            hooks.on_probe(probe)
        with ProcessGroup(out_dir / 'logs') as group:
            sim_time = {'use_sim_time': True} if lockstep else {}
            recorder_overrides = {'topics': list(spec.record_topics),
                                  'output_path': str(bag_path)}
            plant_overrides = {'mode': spec.mode, 'start_paused': True,
                               'duration_s': spec.duration_s}
            waited_for = []
            if composed:
                # One process: recorder, nodes, plant in the order they start separately.
                composition = ComposedStart()
                composition.add(recorder, sim_time, recorder_overrides)
                for node in spec.nodes:
                    composition.add(node, sim_time)
                composition.add(plant, overrides=plant_overrides)
                recorder_process = plant_process = composition.start(group)
            else:
                recorder_process = recorder.start(group, sim_time, recorder_overrides)
                for node in spec.nodes:
                    process = node.start(group, sim_time)
                    if node.exits_by_itself:
                        waited_for.append(process)
                plant_process = plant.start(group, overrides=plant_overrides)

            final_step = round(spec.duration_s
                               * float(plant.parameters.get('sample_rate_hz', 1000.0)))

            def plant_done() -> bool:
                if composed:   # its last plant_status: the run's last step
                    return probe.plant_step >= final_step
                return plant_process.process.poll() == 0

            try:
                probe.wait_until(probe.latched_flag(spec.ready_topic), spec.connect_timeout_s,
                                 f'{recorder.name} to be ready ({spec.ready_topic} true)',
                                 group)
            except WaitTimeout as error:
                raise WaitTimeout(f'{error}; {recorder.name} log '
                                  f'{recorder_process.log_path}:\n'
                                  f'{recorder_process.log_tail()}') from None
            if hooks.before_start is not None:
                hooks.before_start(probe)
            # The plant has started if its simulated time moves or it has finished already.
            probe.call_trigger(spec.start_service, spec.connect_timeout_s, group=group,
                               got_through=lambda: (lockstep and probe.clock_s > 0.0)
                               or plant_done())
            bar = ProgressBar(spec.duration_s, spec.label, progress_stream or sys.stderr) \
                if progress else None

            def poll() -> None:
                probe.spin_for(0.05)
                if bar is not None:
                    bar.show(probe.clock_s)
                if hooks.during_run is not None:
                    hooks.during_run(probe, probe.clock_s)

            run_timeout = (60.0 * spec.duration_s + 60.0 if spec.run_timeout_s is None
                           else spec.run_timeout_s)
            if composed:
                deadline_s = time.monotonic() + run_timeout
                while not plant_done():
                    if time.monotonic() > deadline_s:
                        raise LaunchError(f'the plant has not finished after {run_timeout:g} '
                                          f's:\n{plant_process.log_tail()}')
                    group.check_alive()
                    poll()
            else:
                group.wait(plant_process, run_timeout, poll)
            for process in waited_for:
                group.wait(process, spec.exit_timeout_s)
            if hooks.after_plant is not None:
                hooks.after_plant(probe, group)
            if bar is not None:
                bar.show(spec.duration_s)
                bar.close()
            if spec.drain_s > 0.0:
                probe.spin_for(spec.drain_s)          # let the recorder write what it holds
            exit_codes = group.stop_all()
    finally:
        probe.close()
    check_exit_codes(exit_codes, out_dir / 'logs')
    return ScenarioRun(out_dir, bag_path, exit_codes, time.monotonic() - started)


_HOOK_NAMES = tuple(hook.name for hook in fields(RunHooks))


def run_lockstep_scenario(out_dir: Path, plant: NodeSpec, duration_s: float,
                          record_topics: Sequence[str], nodes: Sequence[NodeSpec] = (), *,
                          progress: bool = True, progress_stream: TextIO | None = None,
                          **options) -> ScenarioRun:
    """:func:`run_scenario` in keywords: ``options`` are :class:`ScenarioSpec` fields and
    :class:`RunHooks` callbacks (kept for callers written before the spec)."""
    hooks = RunHooks(**{name: options.pop(name) for name in _HOOK_NAMES if name in options})
    spec = ScenarioSpec(plant, duration_s, record_topics, nodes, **options)
    return run_scenario(spec, out_dir, hooks, progress=progress,
                        progress_stream=progress_stream)
