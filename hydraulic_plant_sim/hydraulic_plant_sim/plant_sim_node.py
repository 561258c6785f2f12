"""``plant_sim``: a hydraulic plant simulated at a fixed sample rate, driven by valve commands.

Publishes the model's state topic once per sample (and its further topics: standard
``joint_states`` / ``wrench`` beside ours, ground truth), ``plant_status`` at ``status_rate_hz``,
``/diagnostics`` every ``diagnostics_period_s`` and, in lockstep, ``/clock``; subscribes
``valve_command``. The node wires topics, parameters and status to the ROS-free cores, and
steps the model: its step driver (:mod:`hydraulic_plant_sim.drivers`, one per ``mode``:
``realtime`` on the wall clock, ``lockstep`` with the controller) says when and on which clock,
:class:`~hydraulic_plant_sim.core.command_schedule.CommandSchedule` which current acts when.

(Just over 500 lines: one node, whose methods - the command path, the step, the sample and
status publications, the shutdown - share its state: the step index, the command gate and
schedule (under one lock), the publishers and counters. What can stand alone already does: the
step drivers in :mod:`hydraulic_plant_sim.drivers`, schedules, models and limits in ``core/``,
each model's topics and parameters in ``plants/``. About a hundred lines are the node's
parameter table and its config, kept in the node's module as every node's ``*_PARAMETERS``
table is (CONTRIBUTING.md), so that the node reads with its interface.)
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Any, Mapping

from hydraulic_common.core.topics import PLANT_STATUS, VALVE_COMMAND
from hydraulic_common.conversions import stamp_to_seconds
from hydraulic_common.core.diagnostics import PlantCounters, PlantDiagnostics
from hydraulic_common.core.local_delivery import LOCAL
from hydraulic_common.diagnostics import DiagnosticsPublisher, diagnostics_parameter_rows
from hydraulic_common.core.log_throttle import LogThrottle
from hydraulic_common.node_runtime import StoppableNode, run_node
from hydraulic_common.parameters import ParameterSpec, ParameterTable, declare_table
from hydraulic_common.qos import control_subscriber_qos, stream_qos
from hydraulic_common.stream_codec import create_stream_subscription, stream_writer
from hydraulic_common.core.timing_log import StepTimingLog
from hydraulic_common.core.valve_command import CommandGate, CommandRejected
from hydraulic_interfaces.msg import PlantStatus, ValveCommand
from rclpy.duration import Duration
from rclpy.qos_overriding_options import QoSOverridingOptions
from std_srvs.srv import Trigger

from hydraulic_plant_sim.core.command_schedule import CommandSchedule
from hydraulic_plant_sim.core.limits import combined_mask, limit_names
from hydraulic_plant_sim.core.realtime_schedule import RealtimeConfig
from hydraulic_plant_sim.drivers import DRIVERS
from hydraulic_plant_sim.plants import PLANTS

__all__ = ['PlantSimNode', 'SIM_PARAMETERS', 'main']

# [s] shutdown: the longest wait for readers' acknowledgements, all writers together; shorter
# when no controller is commanding (see PlantSimNode._wait_for_readers).
_ACK_BUDGET_S = 1.0
_ACK_BUDGET_NO_COMMANDS_S = 0.25
# [s] the same after a run that reached its duration_s while commanded (a lockstep experiment):
# a recorder on a loaded machine can be more than a second behind, and the run's end must not
# cost it the last samples.
_ACK_BUDGET_FINISHED_S = 10.0

SIM_PARAMETERS = ParameterTable([
    ParameterSpec('model', 'force_actuator', 'Plant model to simulate.',
                  choices=tuple(PLANTS), read_only=True),
    ParameterSpec('mode', 'realtime', 'Wall-clock schedule or lockstep with the controller.',
                  choices=tuple(DRIVERS), read_only=True),
    ParameterSpec('sample_rate_hz', 1000.0, 'Sensor sample rate = simulation step rate.', 'Hz',
                  10.0, 10000.0, read_only=True),
    ParameterSpec('duration_s', 0.0,
                  'Simulated time after which the node exits (0: run until stopped).', 's',
                  0.0, 1e7),
    ParameterSpec('command_timeout_s', 0.02,
                  'Watchdog: no valid valve command for this long -> valves at 0 A; a command '
                  'stamped longer ago than this is refused as stale.', 's', 0.001, 10.0),
    ParameterSpec('stamp_tolerance_s', 0.005,
                  'A valve command stamped later than the plant clock (lockstep: simulated '
                  'time) by more than this is refused (clock offset between hosts).', 's',
                  0.0, 10.0),
    ParameterSpec('lockstep_command_delay_s', 0.001,
                  'Lockstep: the command answering sample k acts from t_k + this delay.', 's',
                  0.0, 0.1),
    ParameterSpec('lockstep_timeout_s', 1.0,
                  'Lockstep: wall time to wait for the answering command before stepping '
                  'without it (counted as a lockstep timeout).', 's', 0.001, 600.0),
    ParameterSpec('lockstep_wait_for_subscribers', 1,
                  'Lockstep: subscribers the sensor topic needs before the first step '
                  '(e.g. 2 = controller + recorder).', '', 0, 100),
    ParameterSpec('start_paused', False,
                  'Hold before the first step until the ~/start service (std_srvs/Trigger) is '
                  'called, e.g. once a recorder is ready.', read_only=True),
    ParameterSpec('status_rate_hz', 10.0, 'Rate of plant_status (simulated time).', 'Hz',
                  0.1, 1000.0),
    ParameterSpec('realtime_overrun_policy', 'catch_up',
                  'Realtime, after a wake-up more than one period late (the machine stalled): '
                  '"catch_up" publishes the missed samples (nothing lost within '
                  'realtime_max_lag_s: a recording is complete); "skip" simulates them '
                  'without publishing and '
                  'publishes the sample due now (counted in plant_status.samples_skipped; '
                  'the choice of rclpy timers and ros2_control).',
                  choices=('skip', 'catch_up')),
    ParameterSpec('realtime_catch_up_spacing', 0.5,
                  'Realtime: successive samples are published at least this fraction of a '
                  'period apart, taking commands in between; after a stall (catch_up) the '
                  'missed samples follow at up to 1/spacing times the sample rate (0.5: '
                  'twice), so that the controller can answer them. 0: back to back.',
                  '', 0.0, 0.9),
    ParameterSpec('realtime_catch_up_paced_lag_s', 0.1,
                  'Realtime, catch_up: the spacing applies while the plant is behind the wall '
                  'clock by less than this; further behind, the samples follow back to back.',
                  's', 0.0, 10.0),
    ParameterSpec('realtime_max_lag_s', 0.25,
                  'Realtime, catch_up: the most the simulation may fall behind the wall clock; '
                  'samples due longer ago are simulated without being published (counted in '
                  'plant_status.samples_skipped), so that a starved CPU cannot leave the plant '
                  '- and its watchdog - running late.', 's', 0.001, 10.0),
    ParameterSpec('realtime_loop', 'executor',
                  'Realtime: run the step loop in the executor\'s thread, taking commands while '
                  'it waits for the next deadline ("executor"), or in a thread of its own '
                  '("thread").', choices=('executor', 'thread'), read_only=True),
    ParameterSpec('realtime_spin_s', 0.0,
                  'Realtime: sleep until this long before each step is due, then busy-wait '
                  '(a dedicated core wakes on time; costs CPU).', 's', 0.0, 0.001),
    ParameterSpec('timing_log_path', '',
                  'Write every step\'s publication, step and command-arrival times (monotonic '
                  'clock) to this .npz at exit, for `make bench` ("": off).', read_only=True),
    ParameterSpec('publish_joint_states', True,
                  'Publish sensor_msgs/JointState on joint_states every sample (models with '
                  'joints: crane_joint, stewart_platform).', read_only=True),
    ParameterSpec('publish_wrench', True,
                  'Publish the force reading as geometry_msgs/WrenchStamped on wrench every '
                  'sample (force_actuator, pwm_force_sensor).', read_only=True),
] + diagnostics_parameter_rows())


@dataclass(frozen=True)
class SimConfig:
    model: str
    mode: str
    sample_rate_hz: float
    duration_s: float
    command_timeout_s: float
    stamp_tolerance_s: float
    lockstep_command_delay_s: float
    lockstep_timeout_s: float
    lockstep_wait_for_subscribers: int
    start_paused: bool
    status_rate_hz: float
    realtime_overrun_policy: str
    realtime_catch_up_spacing: float
    realtime_catch_up_paced_lag_s: float
    realtime_max_lag_s: float
    realtime_loop: str
    realtime_spin_s: float
    timing_log_path: str
    publish_joint_states: bool
    publish_wrench: bool
    publish_diagnostics: bool
    diagnostics_period_s: float

    @property
    def period_s(self) -> float:
        return 1.0 / self.sample_rate_hz

    @property
    def status_every_steps(self) -> int:
        return max(1, round(self.sample_rate_hz / self.status_rate_hz))

    @property
    def realtime(self) -> RealtimeConfig:
        """The realtime loop's timing."""
        return self._realtime_config

    def __post_init__(self) -> None:
        # Made once, not per step; a bad value fails here, naming the culprit.
        object.__setattr__(self, '_realtime_config', RealtimeConfig(
            period_s=self.period_s, overrun_policy=self.realtime_overrun_policy,
            catch_up_spacing=self.realtime_catch_up_spacing,
            catch_up_paced_lag_s=self.realtime_catch_up_paced_lag_s,
            max_lag_s=self.realtime_max_lag_s, spin_s=self.realtime_spin_s,
            duration_s=self.duration_s))


def _sim_config(values: Mapping[str, Any]) -> SimConfig:
    return SimConfig(**{name: values[name] for name in SimConfig.__dataclass_fields__})


def _start_up_model(node) -> str:
    """The ``model`` start-up value (read-only), declared before the rest of the table, which
    depends on it. An unknown name fails like any bad value: ValueError naming the culprit."""
    spec = SIM_PARAMETERS.by_name['model']
    value = node.declare_parameter(spec.name, spec.default, spec.descriptor()).value
    if value not in PLANTS:
        raise ValueError(f'model: {value!r} is not one of {", ".join(PLANTS)}')
    return value


class PlantSimNode(StoppableNode):
    def __init__(self, **kwargs) -> None:
        super().__init__('plant_sim', **kwargs)
        self._lock = threading.Lock()
        self._pending_model_config = None    # set by a parameter change, taken by the loop
        # The model is chosen by a start-up value; its rows join the simulator's in ONE table,
        # so a request touching both (SetParametersAtomically) is applied by one callback
        # under the loop's lock: no step sees half of it.
        self._plant = PLANTS[_start_up_model(self)]
        table = ParameterTable(list(SIM_PARAMETERS) + list(self._plant.parameters))
        self._sim, self._model_config = declare_table(self, table, self._build_configs,
                                                      self._apply_configs)
        self._model_parameter_names = frozenset(spec.name for spec in self._plant.parameters)
        self._model = self._plant.make_model(self._model_config)
        self._rated_current_a = self._plant.rated_current_a(self._model_config)
        driver_type = DRIVERS[self._sim.mode]
        self._schedule = CommandSchedule(self._plant.valve_count, self._sim.command_timeout_s)
        self._gate = CommandGate(self._plant.valve_count, self._rated_current_a)

        self._state_msg = self._plant.state_type()
        realtime = self.streams_realtime()
        # qos_overrides.<topic>.publisher.* (read-only): e.g. reliable, for a recording that
        # must be complete at the price the qos module describes.
        self._state_pub = self.create_publisher(
            self._plant.state_type, self._plant.state_topic, stream_qos(realtime),
            qos_overriding_options=QoSOverridingOptions.with_default_policies())
        # Everything but the sample goes off the critical path, as the driver says.
        noncritical_mode = driver_type.noncritical_mode
        self._extra = [(output, self._extra_message(output),
                        self.create_noncritical_publisher(output.message_type, output.topic,
                                                          stream_qos(realtime), noncritical_mode))
                       for output in self._plant.extra_outputs
                       if not output.switch or getattr(self._sim, output.switch)]
        # Its history spans STREAM_HISTORY_S at the initial status_rate_hz (transient local: a
        # deeper one would fill the plant's memory for minutes at 10 Hz).
        self._status_pub = self.create_noncritical_publisher(
            PlantStatus, PLANT_STATUS, stream_qos(realtime, self._sim.status_rate_hz),
            noncritical_mode)
        self._timing = (StepTimingLog(self._sim.timing_log_path, self._sim.period_s)
                        if self._sim.timing_log_path else None)
        self._take_command = self._on_command if self._timing is None \
            else self._on_command_timed
        self._stop = threading.Event()
        self._step = 0                       # index of the latest published sample
        self._published_wall_s = 0.0         # monotonic time of that publication
        self._driver = driver_type(self)
        self._wall_start_s = time.monotonic()
        command_subscription = create_stream_subscription(
            self, ValveCommand, VALVE_COMMAND, self._driver.on_command,
            control_subscriber_qos(realtime))
        self._state_topic = self._state_pub.topic_name
        self._publish_state = stream_writer(self._state_pub)   # as CDR bytes (stream_codec)

        self._started = threading.Event()
        if not self._sim.start_paused:
            self._started.set()
        self.create_service(Trigger, '~/start', self._on_start)
        self._commands_accepted = 0
        self._commands_rejected = 0
        # Warnings at most once a second each; LogThrottle, as rclpy's throttle_duration_sec
        # is costly even when it drops the message.
        self._rejected_log = LogThrottle(1.0)
        self._clamped_log = LogThrottle(1.0)
        self._limits_log = LogThrottle(1.0)
        self._next_status_step = self._sim.status_every_steps
        self._statuses_published = 0
        self._limits_mask = 0                # of the latest sample, for /diagnostics
        self._diagnostics = PlantDiagnostics()
        self._diagnostics_publisher = DiagnosticsPublisher(
            self, f'simulated_{self._plant.name}', self._diagnostic_reports,
            self._sim.diagnostics_period_s) if self._sim.publish_diagnostics else None
        self._thread = None          # the loop's own thread, if it has one (the driver's choice)
        self._ran_to_end = False     # duration_s reached (not stopped by a signal)
        self._driver.start(command_subscription)
        self.get_logger().info(
            f'simulating {self._plant.name} in {self._sim.mode} mode at '
            f'{self._sim.sample_rate_hz:g} Hz; state on {self._state_pub.topic_name}')

    @staticmethod
    def _extra_message(output):
        message = output.message_type()
        if output.init is not None:
            output.init(message)
        return message

    # --- parameters ------------------------------------------------------------------------
    def _build_configs(self, values: Mapping[str, Any]):
        return _sim_config(values), self._plant.build_config(values)

    def _apply_configs(self, configs, changed: frozenset[str]) -> None:
        sim, model = configs
        with self._lock:
            self._sim = sim
            self._schedule.timeout_s = sim.command_timeout_s
            if changed & self._model_parameter_names:
                self._pending_model_config = model

    def _on_start(self, _request, response):
        response.success = not self._started.is_set()
        response.message = 'started' if response.success else 'already running'
        self._started.set()
        return response

    # --- commands ----------------------------------------------------------------------------
    def _on_command_timed(self, message: ValveCommand) -> None:
        timing = self._timing
        timing.command_s.append(time.monotonic())
        timing.command_sequence.append(message.sensor_sequence)
        self._on_command(message)

    def _on_command(self, message: ValveCommand) -> None:
        stamp_s = stamp_to_seconds(message.header.stamp)
        try:
            with self._lock:
                config = self._sim
                now_s = self._step * config.period_s   # simulated time of the latest sample
                # The stamp window is judged on the clock the stamps come from (the driver's:
                # simulated time in lockstep, the ROS clock in realtime); the driver says
                # from when the command acts.
                driver = self._driver
                currents, clamped = self._gate.admit(
                    message.current, message.unit, message.sensor_sequence, stamp_s,
                    driver.command_clock_s(now_s), self._step, config.command_timeout_s,
                    config.stamp_tolerance_s)
                driver.schedule_command(tuple(currents), message.sensor_sequence, config, now_s)
                self._commands_accepted = self._gate.accepted
        except CommandRejected as error:
            self._commands_rejected = self._gate.rejected_total
            if self._rejected_log.due():
                self.get_logger().warn(f'valve command rejected ({error.kind}): {error} '
                                       f'({self._commands_rejected} so far)')
            return
        if clamped and self._clamped_log.due():
            self.get_logger().warn(f'valve command clamped to +-{self._rated_current_a} A')

    # --- simulation loop ---------------------------------------------------------------------
    def _start_loop_thread(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, args=(self._stop.wait,),
                                            name='plant_sim_loop', daemon=True)
            self._thread.start()

    def streams_realtime(self) -> bool:
        """Its streams are a realtime loop's in ``mode:=realtime`` (the plant keeps the wall
        clock in lockstep too; :func:`hydraulic_common.qos.stream_qos`)."""
        return self._sim.mode == 'realtime'

    def spin(self, executor, running) -> None:
        if not self._driver.spin(executor, running):   # realtime_loop 'executor': loop there
            super().spin(executor, running)

    def _run(self, wait) -> None:
        """The loop; ``wait(timeout_s)`` passes the time until the next deadline."""
        try:
            self._loop(wait)
        except Exception as error:  # noqa: BLE001 - report, then stop the node
            self._fail(error)

    def _fail(self, error: Exception) -> None:
        self.get_logger().error(f'simulation loop failed: {error!r}')
        self.finish(1)

    def _loop(self, wait) -> None:
        while not self._started.is_set():
            wait(0.05)
            if self._stop.is_set():
                return
        self._driver.run(wait)

    def _start_run(self) -> float:
        """The run starts now: sample 0 is published; returns the start [s, monotonic]."""
        wall_start_s = time.monotonic()
        self._wall_start_s = wall_start_s
        if self._timing is not None:
            self._timing.start_s = wall_start_s
        self._publish_sample()
        return wall_start_s

    def _duration_reached(self, config: SimConfig) -> bool:
        """At the end of ``duration_s``: last status, report, finish the node."""
        period_s = config.period_s
        if not (config.duration_s > 0.0 and self._step * period_s >= config.duration_s - 1e-12):
            return False
        self._publish_status()
        self._ran_to_end = True
        wall_s = time.monotonic() - self._wall_start_s
        self.get_logger().info(
            f'simulated {self._step * period_s:g} s in {self._step} steps and '
            f'{wall_s:.3f} s of wall time (real-time factor '
            f'{self._step * period_s / max(wall_s, 1e-9):.3f}); finished')
        self.finish(0)
        return True

    def _advance(self, config: SimConfig, publish: bool = True) -> None:
        """Simulate step k -> k+1 with the commands due in it, publish sample k+1 (unless
        skipped: ``publish`` False)."""
        period_s = config.period_s
        timing = self._timing
        with self._lock:
            segments = self._schedule.segments(self._step * period_s,
                                               (self._step + 1) * period_s)
            new_model_config = self._pending_model_config
            self._pending_model_config = None
            if timing is not None:
                timing.step_s.append(time.monotonic())
                timing.step_index.append(self._step)
                timing.step_watchdog.append(segments[-1].watchdog)
        if new_model_config is not None:
            self._model.reconfigure(new_model_config)
        single_valve = self._plant.valve_count == 1
        for segment in segments:
            self._model.step(segment.current_a[0] if single_valve else segment.current_a,
                             segment.duration_s)
        with self._lock:
            self._step += 1
            self._driver.note_step()
        if not publish:
            return
        self._publish_sample()
        if self._step >= self._next_status_step:
            self._publish_status()

    def _publish_sample(self) -> None:
        state_type = self._plant.state_type
        local = self._driver.local_delivery and LOCAL.has_sinks(self._state_topic, state_type)
        # A direct reader gets the message object itself and may keep parts of it (a stamp):
        # a new one per sample then; over DDS the one message is refilled.
        message = state_type() if local else self._state_msg
        self._driver.stamp_sample(message.header.stamp)     # lockstep: /clock first
        message.sequence = self._step
        measurement = self._model.measurement()
        self._plant.fill_state(message, measurement)
        limits = combined_mask(measurement.limits_active)
        self._limits_mask = limits
        if limits and self._limits_log.due():   # counted in the model, logged once a second
            self.get_logger().warn(f'physical limits active: {", ".join(limit_names(limits))} '
                                   f'(steps so far: {self._model.limit_counter.active()})')
        message.command_timed_out = self._schedule.watchdog_active
        self._published_wall_s = time.monotonic()
        if self._timing is not None:
            self._timing.publish_s.append(self._published_wall_s)
            self._timing.publish_sequence.append(self._step)
        if local:                                  # composed: the controller, by a call
            LOCAL.deliver(self._state_topic, state_type, message)
        self._publish_state(message)               # the critical write first
        for output, extra_message, publisher in self._extra:
            if output.when_subscribed and not publisher.get_subscription_count():
                continue
            extra_message.header.stamp = message.header.stamp
            output.fill(extra_message, measurement)
            publisher.publish(extra_message)

    def _publish_status(self) -> None:
        every = self._sim.status_every_steps
        self._next_status_step = (self._step // every + 1) * every
        self._statuses_published += 1
        status = PlantStatus()
        self._driver.stamp(status.header.stamp)
        status.model = self._plant.name
        status.mode = self._sim.mode
        status.step = self._step
        counters = self._driver.counters()
        status.overruns = counters.overruns
        status.max_lateness = counters.max_lateness_s
        status.samples_skipped = counters.samples_skipped
        status.lockstep_timeouts = counters.lockstep_timeouts
        status.commands_accepted = self._commands_accepted
        status.commands_rejected = self._commands_rejected
        status.commands_rejected_malformed = self._gate.rejected['malformed']
        status.commands_rejected_stale = self._gate.rejected['stale']
        status.commands_rejected_future = self._gate.rejected['future']
        status.commands_clamped = self._gate.clamped
        status.watchdog_trips = self._schedule.watchdog_trips
        status.command_timed_out = self._schedule.watchdog_active
        self._status_pub.publish(status)

    def _diagnostic_reports(self):
        """/diagnostics, about once a second: the counters plant_status carries, judged."""
        counters = self._driver.counters()
        return self._diagnostics.reports(PlantCounters(
            mode=self._sim.mode, step=self._step,
            watchdog_active=self._schedule.watchdog_active,
            watchdog_trips=self._schedule.watchdog_trips,
            commands_accepted=self._gate.accepted, commands_rejected=dict(self._gate.rejected),
            commands_clamped=self._gate.clamped, overruns=counters.overruns,
            max_lateness_s=counters.max_lateness_s, samples_skipped=counters.samples_skipped,
            lockstep_timeouts=counters.lockstep_timeouts,
            limits_active=tuple(limit_names(self._limits_mask)),
            limit_steps=dict(self._model.limit_counter.counts)))

    def _wait_for_readers(self) -> None:
        """Let every reader acknowledge what was published before the writers go (a destroyed
        reliable writer drops the rest: a recorder a few ms behind would lose the run's last
        samples). A reader killed without leaving stays matched until its DDS lease ends and
        never acknowledges, so the wait has one budget for all writers:
        :data:`_ACK_BUDGET_S`, shorter once the commands have stopped (the controller, one
        of the readers, is likely gone), longer after a commanded run that reached its
        ``duration_s`` (:data:`_ACK_BUDGET_FINISHED_S`)."""
        if self._schedule.watchdog_active:
            budget_s = _ACK_BUDGET_NO_COMMANDS_S
        else:
            budget_s = _ACK_BUDGET_FINISHED_S if self._ran_to_end else _ACK_BUDGET_S
        deadline_s = time.monotonic() + budget_s
        unacknowledged = []
        for publisher in [self._state_pub, self._status_pub] + [p for _o, _m, p in self._extra]:
            remaining_s = max(0.0, deadline_s - time.monotonic())
            if not publisher.wait_for_all_acked(Duration(seconds=remaining_s)):
                unacknowledged.append(publisher.topic_name)
        if unacknowledged:
            self.get_logger().warn(
                f'not acknowledged by every reader within {budget_s:g} s: '
                f'{", ".join(unacknowledged)} (a reader gone without leaving, or far behind)')

    def on_shutdown(self) -> None:
        self._stop.set()
        self._started.set()
        self._driver.stop()
        if (self._thread is not None and self._thread.is_alive()
                and threading.current_thread() is not self._thread):
            self._thread.join(timeout=2.0)
        self._wait_for_readers()
        counters = self._driver.counters()
        by_call = counters.commands_by_call
        if self._timing is not None:
            path = self._timing.save(commands_accepted=self._commands_accepted,
                                     commands_by_call=by_call or 0,
                                     commands_rejected=self._commands_rejected,
                                     overruns=counters.overruns,
                                     samples_skipped=counters.samples_skipped,
                                     statuses_published=self._statuses_published,
                                     watchdog_trips=self._schedule.watchdog_trips)
            self.get_logger().info(f'timing log written to {path}')
        self.get_logger().info(
            f'stopped at step {self._step}: {self._commands_accepted} commands accepted'
            + ('' if by_call is None else f' ({by_call} taken by a call, composed)')
            + f', {self._commands_rejected} rejected, {counters.overruns} overruns, '
            f'{counters.samples_skipped} samples skipped, '
            f'{counters.lockstep_timeouts} lockstep timeouts, '
            f'{self._schedule.watchdog_trips} watchdog trips')


def main(args: list[str] | None = None) -> int:
    return run_node(PlantSimNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
