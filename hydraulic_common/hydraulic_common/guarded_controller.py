"""The node side of :mod:`hydraulic_common.core.controller_guard`, shared by every controller.

That module decides (ROS-free: stamps and values in, a verdict out); this one wires those
decisions into a node (rclpy: parameters, a timer, logs, status messages).

:class:`InputGuard` owns a controller's sensor watchdog: the parameter rows
(:func:`guard_parameter_rows`), a timer on the *steady* clock that polls for stale samples (no
callback fires when samples stop; a ROS-time timer would also stop with ``/clock``), the
rejection counters and their rate-limited log lines, and the status messages a controller
publishes without a cycle (``waiting_for_sensor`` at most once per second, ``stale_sensor``
once per outage). :class:`hydraulic_common.controller_node.ControllerNode` drives it for every
controller; a node that only estimates (pose_observer) uses it directly:

* ``restart = guard.admit_sample(stamp)`` first thing in its sample callback: ``None`` means
  rejected (do nothing, not even answer), ``True`` restart the law as at start-up;
* ``guard.reject_sample(kind, reason)`` / ``guard.reject_reference(error)`` for its own
  checks of a message's values;
* ``value = guard.admit_scalar_reference(message, name, timeout_s)`` (or
  ``guard.admit_scalar_fields`` for more than one field) for a one-value ``~/reference``:
  ``None`` means rejected (counted, logged), else the value;
* ``guard.fill(status)`` on each status it publishes.

On ``stale_sensor`` the guard calls the node's ``on_stale()`` (a controller's sends one zero
command, answering the last sample it saw).
"""

from __future__ import annotations

import time
from typing import Any, Callable, Mapping, Sequence

from builtin_interfaces.msg import Time
from hydraulic_interfaces.msg import ControllerStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from hydraulic_common.core.controller_guard import (RUNNING, STALE_SENSOR, GuardConfig,
                                                    InputRejected, ReferenceAge, RejectionCounts,
                                                    SensorWatchdog, require_finite)
from hydraulic_common.conversions import stamp_to_seconds
from hydraulic_common.parameters import ParameterSpec
from hydraulic_common.core.log_throttle import LogThrottle

__all__ = ['InputGuard', 'guard_parameter_rows', 'guard_config', 'REFERENCE_TIMEOUT_ROW']

_POLL_PERIOD_S = 0.005   # [s] wall time between stale checks (adds to the detection latency)
_IDLE_STATUS_PERIOD_S = 1.0  # [s] wall time between status messages while not running
_LOG_THROTTLE_S = 1.0


_SENSOR_TIMEOUT_TEXT = ('No fresh sensor sample for this long (node clock: simulated time '
                        'under use_sim_time) -> one zero command, state stale_sensor, then '
                        'nothing until a fresh sample; also the largest age of a sample on '
                        'arrival.')


def guard_parameter_rows(sensor_timeout_s: float = 0.1,
                         sensor_timeout_text: str = _SENSOR_TIMEOUT_TEXT) -> list[ParameterSpec]:
    """The watchdog rows every controller's table includes (pose_observer: its own default)."""
    return [
        ParameterSpec('sensor_timeout_s', sensor_timeout_s, sensor_timeout_text, 's',
                      1e-3, 60.0),
        ParameterSpec('sensor_wall_timeout_s', 5.0,
                      'The same on the wall clock (under use_sim_time a stopped plant also '
                      'stops /clock); keep it above the plant\'s lockstep_timeout_s and the '
                      'longest stall of a loaded machine, or a lockstep run would depend on '
                      'the load.', 's', 1e-3, 600.0),
        ParameterSpec('stamp_tolerance_s', 0.005,
                      'Samples and references stamped later than the node clock by more than '
                      'this are rejected (clock offset between hosts, /clock delivery order).',
                      's', 0.0, 10.0),
    ]


# For the controllers that took no streamed-reference timeout before (crane and stewart have
# their own rows with their own defaults and behaviour).
REFERENCE_TIMEOUT_ROW = ParameterSpec(
    'reference_timeout_s', 0.5,
    'A ~/reference older than this (sample time) is held, reported as stale_reference.', 's',
    1e-3, 1e6)


def guard_config(values: Mapping[str, Any]) -> GuardConfig:
    return GuardConfig(sensor_timeout_s=float(values['sensor_timeout_s']),
                       wall_timeout_s=float(values['sensor_wall_timeout_s']),
                       stamp_tolerance_s=float(values['stamp_tolerance_s']))


class InputGuard:
    """Sensor watchdog, input rejections and idle status of one controller node."""

    def __init__(self, node: Node, config: GuardConfig, on_stale: Callable[[], None],
                 status_publisher=None, strategy: Callable[[], str] = lambda: '',
                 channels: int = 1, valves: int = 1) -> None:
        self._node = node
        self._channels, self._valves = channels, valves
        self._on_stale = on_stale
        self._status_publisher = status_publisher
        self._strategy = strategy
        self.watchdog = SensorWatchdog(config)
        self.samples_rejected = RejectionCounts()
        self.references_rejected = RejectionCounts()
        self._sample_log = LogThrottle(_LOG_THROTTLE_S)      # one warning a second each
        self._reference_log = LogThrottle(_LOG_THROTTLE_S)
        self.reference = ReferenceAge()
        self.latest_sample_s: float | None = None   # stamp of the latest admitted sample
        self._idle_status_wall_s = -float('inf')
        self._timer = node.create_timer(_POLL_PERIOD_S, self._poll,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    @property
    def config(self) -> GuardConfig:
        return self.watchdog.config

    @config.setter
    def config(self, config: GuardConfig) -> None:
        self.watchdog.config = config

    @property
    def state(self) -> str:
        return self.watchdog.state

    def now_s(self) -> float:
        return self._node.get_clock().now().nanoseconds * 1e-9

    # --- samples ---------------------------------------------------------------------------
    def admit_sample(self, stamp: Time) -> bool | None:
        """None: rejected (counted, logged); True: first fresh sample or first after a stale
        period (restart the law); False: carry on."""
        stamp_s = stamp_to_seconds(stamp)
        try:
            restart = self.watchdog.admit(stamp_s, self.now_s(), time.monotonic())
        except InputRejected as error:
            self.reject_sample(error.kind, str(error))
            return None
        if restart and self.watchdog.stale_events:
            self._node.get_logger().info(f'fresh sensor sample at {stamp_s:.6f} s: restarting')
        self.latest_sample_s = stamp_s
        return restart

    def reject_sample(self, kind: str, reason: str) -> None:
        self.samples_rejected.add(kind)
        if self._sample_log.due():
            self._node.get_logger().warn(
                f'sensor sample rejected: {reason} ({self.samples_rejected.total} so far)')

    # --- references ------------------------------------------------------------------------
    def admit_reference(self, stamp: Time, timeout_s: float) -> bool:
        """Judge a ``~/reference``'s stamp (its values are the caller's); False if rejected."""
        try:
            self.reference.admit(stamp_to_seconds(stamp), self.now_s(), timeout_s,
                                 self.config.stamp_tolerance_s, self.latest_sample_s)
        except InputRejected as error:
            self.reject_reference(error)
            return False
        return True

    def admit_scalar_fields(self, stamp: Time, timeout_s: float,
                            *fields: tuple[str, Sequence[float]]) -> tuple[float, ...] | None:
        """Check each ``(name, values)`` field holds one finite value (in order, the first
        failure is the rejection), then judge ``stamp``; None if rejected, else the values."""
        try:
            for name, values in fields:
                require_finite(name, values, 1)
        except InputRejected as error:
            self.reject_reference(error)
            return None
        if not self.admit_reference(stamp, timeout_s):
            return None
        return tuple(float(values[0]) for _, values in fields)

    def admit_scalar_reference(self, message: Any, name: str, timeout_s: float) -> float | None:
        """A one-value ``~/reference`` (its ``value`` field, named ``name`` in rejections):
        None if rejected, else the value."""
        admitted = self.admit_scalar_fields(message.header.stamp, timeout_s,
                                            (name, message.value))
        return None if admitted is None else admitted[0]

    def reject_reference(self, error: InputRejected | str) -> None:
        kind = error.kind if isinstance(error, InputRejected) else 'value'
        self.references_rejected.add(kind)
        if self._reference_log.due():
            self._node.get_logger().warn(
                f'reference rejected: {error} ({self.references_rejected.total} so far)')

    # --- status ----------------------------------------------------------------------------
    def fill(self, status: ControllerStatus) -> None:
        status.samples_rejected = self.samples_rejected.total
        status.references_rejected = self.references_rejected.total
        status.stale_sensor_events = self.watchdog.stale_events

    def _publish_idle_status(self) -> None:
        self._idle_status_wall_s = time.monotonic()
        if self._status_publisher is None:
            return
        status = ControllerStatus()
        status.header.stamp = self._node.get_clock().now().to_msg()
        status.strategy = self._strategy()
        status.state = self.watchdog.state
        nan = [float('nan')] * self._channels
        status.reference, status.measured, status.error = nan, nan, nan
        status.command = [0.0] * self._valves       # nothing, or the one zero, is commanded
        self.fill(status)
        self._status_publisher.publish(status)

    def _poll(self) -> None:
        if self.watchdog.poll(self.now_s(), time.monotonic()):
            self._node.get_logger().warn(
                f'no fresh sensor sample for {self.config.sensor_timeout_s:g} s (node clock) '
                f'or {self.config.wall_timeout_s:g} s (wall): stale_sensor')
            self._on_stale()
            self._publish_idle_status()
        elif self.watchdog.state != RUNNING \
                and time.monotonic() - self._idle_status_wall_s >= _IDLE_STATUS_PERIOD_S:
            self._publish_idle_status()

    def stale(self) -> bool:
        return self.watchdog.state == STALE_SENSOR
