"""The one callback chain of every controller node: a sensor sample in, a valve command out.

As ros2_controllers' ``controller_interface`` fixes a controller's hooks and leaves each
controller to write only those, :class:`ControllerNode` owns everything the controllers share
and calls the hooks a controller writes. It owns:

* the parameter table (``parameters``): declared with :func:`declare_table`, validated by the
  controller's ``build_config(values) -> config`` (a ``ValueError`` is the rejection reason);
  a change reaches ``on_reconfigure`` whole, between two samples;
* the sensor subscription (``sample_type`` on ``sample_topic``; reliable, or whatever the
  standard ``qos_overrides.<topic>.subscription.*`` parameters say, e.g. best effort for a
  driver that publishes so; a publisher whose QoS cannot match is counted and logged) and, if
  ``has_reference``, the ``~/reference`` subscription (``Reference``, handled by
  ``_on_reference``);
* composed with the plant (``compose``), the direct entry for its samples
  (:mod:`hydraulic_common.core.local_delivery`): a sample reaches ``_on_sample`` as a call from
  the plant's step, and its DDS copy is dropped on arrival;
* the input guard (:class:`InputGuard`: stale, future and non-finite stamps, the sensor
  watchdog, rejection counters, the idle ``~/status``);
* the cycle, once per admitted sample (:meth:`ControllerNode._on_sample`)::

      repeat of the last answered sample (same sequence and stamp): the same command again,
                                      the law not run (a lockstep plant republishes its first
                                      sample until it is answered)
      screen(sample)                  InputRejected: counted, not answered
      reader wait (realtime, once)    until the outputs' readers are matched: not answered
                                      (:mod:`hydraulic_common.core.reader_wait`)
      guard.admit_sample(stamp)       rejected: counted, not answered
      on_resume(sample, stamp_s)      only on the first fresh sample after stale_sensor
      compute(sample, stamp_s)        -> Cycle(command, state, detail); InputRejected:
                                         counted, answered with 0, state invalid_sensor
      safe_command(command, command_limit())   non-finite -> all 0, else clamped
      send                            if commanding()
      ~/status                        header, sequence, strategy(), state, command, counters
                                      + fill_status(status, sample, cycle); if cycle_status
      publish_extra(sample, cycle)

* ``/diagnostics`` (``publish_diagnostics``, every ``diagnostics_period_s`` on the node clock):
  the sensor watchdog, rejected samples and references per kind, the latest cycle's state and
  the cycle times, judged by :class:`~hydraulic_common.core.diagnostics.ControllerDiagnostics`;
* one zero command when the sensor goes stale (if ``commanding()`` and anything was sent);
* the final zero command at shutdown (waiting for its acknowledgement up to
  ``shutdown_ack_timeout_s``), then ``on_stop(acked, plant_gone)`` for the last log line.

A controller subclasses it, sets the class attributes, passes its node name to ``__init__`` and
writes ``build_config``, ``on_configure``, ``compute``, ``fill_status``, ``strategy`` and
``command_limit`` (the rest have defaults). See CONTRIBUTING.md, "Adding a controller".
"""

from __future__ import annotations

import copy
import time
from typing import Any, Mapping, NamedTuple, Sequence

from hydraulic_interfaces.msg import ControllerStatus, Reference, ValveCommand
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.qos_overriding_options import QoSOverridingOptions

from hydraulic_common.core.controller_guard import RUNNING, InputRejected, safe_command
from hydraulic_common.core.diagnostics import ControllerCounters, ControllerDiagnostics
from hydraulic_common.core.reader_wait import ReaderWait, ReaderWaitConfig
from hydraulic_common.diagnostics import DiagnosticsPublisher, diagnostics_parameter_rows
from hydraulic_common.core.log_throttle import LogThrottle
from hydraulic_common.guarded_controller import InputGuard
from hydraulic_common.node_runtime import StoppableNode
from hydraulic_common.output_readers import (matched_readers, reader_wait_parameter_rows,
                                             unmatched_outputs)
from hydraulic_common.parameters import ParameterTable, declare_table
from hydraulic_common.qos import control_subscriber_qos, stream_qos, stream_subscriber_qos
from hydraulic_common.stream_codec import create_stream_subscription
from hydraulic_common.valve_output import ValveCommandOutput

__all__ = ['ControllerNode', 'Cycle', 'INVALID_SENSOR', 'sample_key']

INVALID_SENSOR = 'invalid_sensor'
_READER_POLL_PERIOD_S = 0.005   # [s, wall] how often a closed reader wait looks at the graph
_SHARED_ROWS = tuple(spec.name for spec in diagnostics_parameter_rows()
                     + reader_wait_parameter_rows())


def sample_key(sample: Any) -> tuple[int, int, int]:
    """What tells one sensor sample from another: sequence and stamp."""
    stamp = sample.header.stamp
    return sample.sequence, stamp.sec, stamp.nanosec


class Cycle(NamedTuple):
    """What ``compute`` decided for one sample."""

    command: Sequence[float]     # one value per valve, in the node's unit
    state: str = RUNNING         # ~/status state
    detail: Any = None           # whatever the node's fill_status / publish_extra need


class ControllerNode(StoppableNode):
    """Base of every controller node (see the module docstring for the chain and hooks).

    Subclasses set ``parameters``, ``sample_type`` and ``sample_topic``; the defaults below
    fit a one-valve, one-channel controller in amperes with a ``~/reference``.
    """

    parameters: ParameterTable
    sample_type: type
    sample_topic: str
    valve_count: int = 1                  # entries of each ValveCommand
    channels: int = 1                     # entries of ~/status reference, measured, error
    unit: int = ValveCommand.UNIT_AMPERE
    has_reference = True                  # subscribe ~/reference (Reference)
    cycle_status = True                   # one ~/status per cycle (else only the idle ones)
    shutdown_ack_timeout_s = 1.0          # [s] wall time for the final 0 to be acknowledged

    def __init__(self, node_name: str, **kwargs) -> None:
        missing = [name for name in _SHARED_ROWS if name not in self.parameters.by_name]
        if missing:
            raise TypeError(f'{type(self).__name__}.parameters lacks {missing}: add '
                            'diagnostics_parameter_rows() and reader_wait_parameter_rows() '
                            'to its table')
        super().__init__(node_name, **kwargs)
        self._config = declare_table(self, self.parameters, self.build_config,
                                     self._apply_parameters)
        self._cycles = 0                 # samples the law answered (valid or not)
        self.samples_repeated = 0        # repeats answered again without running the law
        self._answered: tuple[int, int, int] | None = None   # (sequence, sec, nanosec)
        self._answer: Sequence[float] = ()
        self._last_cycle_state = ''      # of the latest cycle, for /diagnostics
        self.incompatible_qos_publishers = 0
        self._incompatible_qos_log = LogThrottle(1.0)
        self.cycle_time_s = 0.0          # [s] summed over the cycles, callback to last publish
        self.cycle_time_max_s = 0.0
        realtime = self.streams_realtime()
        self._output = ValveCommandOutput(self, self.valve_count, unit=self.unit,
                                          qos=stream_qos(realtime))
        self._status = ControllerStatus(reference=[0.0] * self.channels,
                                        measured=[0.0] * self.channels,
                                        error=[0.0] * self.channels,
                                        command=[0.0] * self.valve_count)
        # Off the critical path: the command goes out first, the status through a writer that
        # drops rather than blocks (realtime; inline under use_sim_time).
        self._status_pub = self.create_noncritical_publisher(ControllerStatus, '~/status',
                                                             stream_qos(realtime))
        self._guard = InputGuard(self, self._config.guard, self._on_stale, self._status_pub,
                                 self.strategy, channels=self.channels, valves=self.valve_count)
        # Realtime: no answer before the readers of the outputs (the recorder) are matched;
        # best-effort volatile streams would never deliver what went out before.
        self._reader_wait = ReaderWait(ReaderWaitConfig(
            command_readers_min=self.get_parameter('command_readers_min').value,
            timeout_s=self.get_parameter('reader_wait_timeout_s').value,
            settle_s=self.get_parameter('reader_settle_s').value), enabled=realtime)
        self._outputs = ((self._output.publisher, self.get_parameter('command_readers_min').value),
                         (self._status_pub.publisher, 0))
        # Between samples too, so that the settle counts from the match (a steady clock: the
        # wait is in wall time); gone once the latch is open.
        self._reader_poll = None if self._reader_wait.is_open else self.create_timer(
            _READER_POLL_PERIOD_S, self._observe_readers,
            clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._observe_readers()
        # The law exists before the first sample can arrive.
        self.on_configure(self._config)
        # Real drivers often publish best effort: qos_overrides.<topic>.subscription.* (the
        # standard parameters, declared read-only here) let a launch file match them. A copy:
        # rclpy writes the overrides into the profile it is given (the shared one would carry
        # them to every later subscription of the process).
        # Decoded by our CDR codec, not rclpy's conversion (hydraulic_common.stream_codec).
        self._sample_subscription = create_stream_subscription(
            self, self.sample_type, self.sample_topic, self._on_sample_received,
            copy.copy(control_subscriber_qos(realtime)),
            qos_overriding_options=QoSOverridingOptions.with_default_policies(),
            event_callbacks=SubscriptionEventCallbacks(
                incompatible_qos=self._on_incompatible_qos))
        # Composed with the plant: its sample arrives as a call, within its step.
        self._local_samples = self.add_local_sink(self._sample_subscription, self._on_sample,
                                                  sample_key)
        if self.has_reference:
            self.create_subscription(Reference, '~/reference', self._on_reference,
                                     stream_subscriber_qos(realtime))
        self._diagnostics = ControllerDiagnostics()
        self._diagnostics_publisher = DiagnosticsPublisher(
            self, self.get_fully_qualified_name(), self._diagnostic_reports,
            self.get_parameter('diagnostics_period_s').value) \
            if self.get_parameter('publish_diagnostics').value else None

    # --- hooks a controller writes ----------------------------------------------------------
    @staticmethod
    def build_config(values: Mapping[str, Any]) -> Any:
        """The node's frozen config (with a ``guard`` field) from a complete name -> value
        mapping; ``ValueError`` naming the culprit if the values do not make one."""
        raise NotImplementedError

    def on_configure(self, config: Any) -> None:
        """Start-up: build the control law (and any publishers of its own) from ``config``."""

    def on_reconfigure(self, config: Any, previous: Any, changed: frozenset[str]) -> None:
        """A parameter change, whole; ``self._config`` is ``config`` already."""

    def strategy(self) -> str:
        """The ``strategy`` field of ``~/status``."""
        return ''

    def command_limit(self) -> float:
        """Largest magnitude a command entry may have (every entry is clamped to it)."""
        raise NotImplementedError

    def screen(self, sample: Any) -> bool:
        """Before the stamp is judged: raise :class:`InputRejected` to reject the sample (not
        answered); return False if it is handled already (e.g. answered by a repeat)."""
        return True

    def on_resume(self, sample: Any, stamp_s: float) -> None:
        """The first fresh sample after ``stale_sensor``: restart the law as at start-up
        (the valves have been at 0 meanwhile)."""

    def compute(self, sample: Any, stamp_s: float) -> Cycle:
        """The control law for one admitted sample; raise :class:`InputRejected` if its values
        cannot be used (the sample is then answered with 0)."""
        raise NotImplementedError

    def commanding(self) -> bool:
        """Whether the node sends commands at all (else status only)."""
        return True

    def fill_status(self, status: ControllerStatus, sample: Any, cycle: Cycle) -> None:
        """Set ``reference``, ``measured`` and ``error`` of this cycle's status (``cycle.detail``
        is None for an invalid sample)."""

    def publish_extra(self, sample: Any, cycle: Cycle) -> None:
        """Further per-cycle messages, after the command and the status."""

    def on_stop(self, acked: bool, plant_gone: bool) -> None:
        """Last words after the final zero command (``acked``: every reader has it)."""
        self.get_logger().info(f'answered {self._cycles} samples; final command 0')

    # --- the chain --------------------------------------------------------------------------
    def _apply_parameters(self, config: Any, changed: frozenset[str]) -> None:
        # Runs between callbacks of this single-threaded node: a cycle sees all of it or none.
        previous, self._config = self._config, config
        self._guard.config = config.guard
        self.on_reconfigure(config, previous, changed)

    def reference_stale(self, stamp_s: float) -> bool:
        """Whether the ``~/reference`` is older than ``reference_timeout_s`` at this sample."""
        return self._guard.reference.stale(stamp_s, self._config.reference_timeout_s)

    def _on_reference(self, message: Reference) -> None:
        raise NotImplementedError(f'{type(self).__name__} has a ~/reference but no handler')

    def _on_incompatible_qos(self, info) -> None:
        self.incompatible_qos_publishers = info.total_count
        if self._incompatible_qos_log.due():
            topic = self._sample_subscription.topic_name
            self.get_logger().warn(
                f'a publisher of {topic} offers a QoS this subscription cannot match '
                f'({info.last_policy_kind.name}): no samples from it; set '
                f'qos_overrides.{topic}.subscription.reliability (etc.) to match')

    def _diagnostic_reports(self):
        guard = self._guard
        return self._diagnostics.reports(ControllerCounters(
            sensor_topic=self._sample_subscription.topic_name, sensor_state=guard.state,
            stale_sensor_events=guard.watchdog.stale_events,
            samples_rejected=dict(guard.samples_rejected.by_kind),
            incompatible_qos_publishers=self.incompatible_qos_publishers, cycles=self._cycles,
            last_cycle_state=self._last_cycle_state, cycle_time_total_s=self.cycle_time_s,
            cycle_time_max_s=self.cycle_time_max_s, has_reference=self.has_reference,
            references_rejected=dict(guard.references_rejected.by_kind)))

    def _on_stale(self) -> None:
        if self.commanding() and self._output.sent:
            self._output.send_zero()

    def _observe_readers(self) -> None:
        wait = self._reader_wait
        wait.observe(time.monotonic(), lambda: unmatched_outputs(self, self._outputs))
        if wait.is_open:
            self._cancel_reader_poll()

    def _cancel_reader_poll(self) -> None:
        if self._reader_poll is not None:
            self.destroy_timer(self._reader_poll)
            self._reader_poll = None

    def _readers_ready(self) -> bool:
        wait = self._reader_wait
        if not wait.admit(time.monotonic(), lambda: unmatched_outputs(self, self._outputs),
                          lambda: matched_readers(self._outputs)):
            return False
        self._cancel_reader_poll()
        if wait.missing_at_timeout:
            self.get_logger().warn(
                f'started after waiting {wait.waited_s:.3f} s for readers, without: '
                + '; '.join(wait.missing_at_timeout) + ' (what went out before they matched '
                'is not theirs: best-effort volatile streams)')
        elif wait.held:
            self.get_logger().info(f'readers matched after {wait.waited_s:.3f} s '
                                   f'({wait.held} samples not answered meanwhile)')
        return True

    def _on_sample_received(self, sample: Any) -> None:
        local = self._local_samples
        if local is not None and local.seen(sample):
            return                       # the DDS copy of a sample delivered directly
        self._on_sample(sample)

    def _on_sample(self, sample: Any) -> None:
        started = time.perf_counter()
        stamp = sample.header.stamp
        if self._answered == (sample.sequence, stamp.sec, stamp.nanosec):
            # Running the law again would advance its state (observer, co-state, integral)
            # twice for one sample, and a lockstep result would depend on the load.
            self.samples_repeated += 1
            if self.commanding():
                self._output.send(stamp, sample.sequence, self._answer)
            return
        try:
            if not self.screen(sample):
                return
        except InputRejected as error:
            self._guard.reject_sample(error.kind, str(error))
            return
        if not self._reader_wait.is_open and not self._readers_ready():
            return
        guard = self._guard
        restart = guard.admit_sample(sample.header.stamp)
        if restart is None:
            return
        stamp_s = guard.latest_sample_s
        if restart and guard.watchdog.stale_events:
            self.on_resume(sample, stamp_s)
        try:
            cycle = self.compute(sample, stamp_s)
        except InputRejected as error:
            guard.reject_sample(error.kind, str(error))
            cycle = Cycle((0.0,) * self.valve_count, INVALID_SENSOR)
        command, _zeroed = safe_command(cycle.command, self.command_limit())
        self._answered, self._answer = (sample.sequence, stamp.sec, stamp.nanosec), command
        if self.commanding():
            self._output.send(sample.header.stamp, sample.sequence, command)
        if self.cycle_status:
            status = self._status
            status.header.stamp = sample.header.stamp
            status.sensor_sequence = sample.sequence
            status.strategy = self.strategy()
            status.state = cycle.state
            status.command = command
            self.fill_status(status, sample, cycle)
            guard.fill(status)
            self._status_pub.publish(status)
        self.publish_extra(sample, cycle)
        self._last_cycle_state = cycle.state
        self._cycles += 1
        elapsed = time.perf_counter() - started
        self.cycle_time_s += elapsed
        self.cycle_time_max_s = max(self.cycle_time_max_s, elapsed)

    def on_shutdown(self) -> None:
        # A controller that stops leaves its valves closed, never at the last command.
        plant_gone = self._guard.stale()
        acked = self._output.close_valves(self.shutdown_ack_timeout_s, plant_gone=plant_gone)
        self.on_stop(acked, plant_gone)
