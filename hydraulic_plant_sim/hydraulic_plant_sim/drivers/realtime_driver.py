"""plant_sim's ``realtime`` mode: steps on the wall clock, whatever the controller does.

Sample k is due at t0 + k periods (:class:`~hydraulic_plant_sim.core.realtime_schedule.
RealtimeSchedule`: absolute deadlines, catch-up pacing, the overrun policy). The loop runs in
the executor's thread, taking commands while it waits for the next deadline
(``realtime_loop`` ``executor``, when the node is spun by its own ``spin``), or in a thread of
its own. Samples and statuses are stamped on the ROS clock, a command is judged on it and acts
from the simulated time at which it arrived (its real latency is simulated). Composed with the
controller, samples and commands go by a call (:mod:`hydraulic_common.core.local_delivery`).
"""

from __future__ import annotations

import time

from hydraulic_common.core.log_throttle import LogThrottle
from hydraulic_common.valve_output import command_key

from hydraulic_plant_sim.core.realtime_schedule import RealtimeSchedule
from hydraulic_plant_sim.core.step_driver import DriverCounters

__all__ = ['RealtimeDriver']


class RealtimeDriver:
    """The :class:`~hydraulic_plant_sim.core.step_driver.StepDriver` of ``mode`` ``realtime``.

    Parameters
    ----------
    node
        The :class:`~hydraulic_plant_sim.plant_sim_node.PlantSimNode` it steps (see
        :mod:`hydraulic_plant_sim.drivers` for what of it the driver uses).
    """

    # Everything but the sample goes off the critical path: a writer thread that drops
    # rather than blocks.
    noncritical_mode = 'thread'
    local_delivery = True

    def __init__(self, node) -> None:
        self._node = node
        self._clock = node.get_clock()
        self._commands = node._schedule
        self._take = node._take_command
        self._schedule = RealtimeSchedule(time.monotonic, node._stop.is_set)
        # At most once a second; LogThrottle, as rclpy's throttle_duration_sec is costly even
        # when it drops the message.
        self._lag_log = LogThrottle(1.0)
        self._local_commands = None
        self._loop_fallback = None

    # --- life cycle ---------------------------------------------------------------------------
    def start(self, commands) -> None:
        node = self._node
        # Composed: the controller's command arrives as a call, and the node's samples go to
        # the controller the same way (hydraulic_common.core.local_delivery).
        self._local_commands = node.add_local_sink(commands, self._take, command_key)
        if node._sim.realtime_loop == 'thread':
            node._start_loop_thread()
        else:
            # Spun by an executor of someone else's (in-process use, tests) rather than by
            # spin(): this fires at once and the loop runs in a thread of its own instead.
            self._loop_fallback = node.create_timer(0.0, self._start_loop_thread)

    def _cancel_loop_fallback(self) -> None:
        if self._loop_fallback is not None:
            self._node.destroy_timer(self._loop_fallback)
            self._loop_fallback = None

    def _start_loop_thread(self) -> None:
        self._cancel_loop_fallback()
        self._node._start_loop_thread()

    def spin(self, executor, running) -> bool:
        self._cancel_loop_fallback()             # realtime_loop 'executor': the loop is here
        node = self._node
        if node._thread is not None:
            return False
        # The loop's wait is the executor's: a command is taken the moment it arrives, in this
        # thread, with no hand-over between two threads per step. A spin_once runs one
        # callback; sharing the executor with other nodes (compose), "take what has arrived"
        # (a zero wait, when behind) runs as many as a step gives rise to: one per node and
        # one per node's answer.
        polls = 2 * len(executor.get_nodes()) - 1
        stop = node._stop

        def wait(timeout_s: float) -> None:   # take commands until the timeout
            if timeout_s > 0.0 or polls == 1:
                executor.spin_once(timeout_sec=timeout_s)
            else:
                for _ in range(polls):
                    executor.spin_once(timeout_sec=0.0)
            if not running():
                stop.set()

        node._run(wait)
        return True

    def run(self, wait) -> None:
        node = self._node
        start_s = node._start_run()
        schedule = self._schedule
        stopped = node._stop.is_set
        while not stopped():
            config = node._sim
            if node._duration_reached(config):
                return
            deadline_s = schedule.deadline_s(config.realtime, start_s, node._step + 1)
            schedule.wait_until(config.realtime, deadline_s, wait,
                                self.not_before_s(config, deadline_s))
            if stopped():
                return
            self.apply_overrun_policy(config, start_s)
            node._advance(config)

    def stop(self) -> None:
        """Nothing to release: the loop's waits end on the node's stop flag."""

    # --- the schedule in the node's terms (config, start time) ---------------------------------
    def not_before_s(self, config, deadline_s: float) -> float:
        """[s] The catch-up spacing's earliest time for the sample due at ``deadline_s``."""
        return self._schedule.not_before_s(config.realtime, deadline_s,
                                           self._node._published_wall_s)

    def apply_overrun_policy(self, config, start_s: float) -> None:
        """Before a step: simulate without publishing what the overrun policy skips (a loop
        started at ``start_s``), warn about it at most once a second (``catch_up``)."""
        node = self._node
        outcome = self._schedule.apply_overrun_policy(
            config.realtime, start_s, node._step, lambda: node._advance(config, False))
        if (outcome.samples_skipped and config.realtime_overrun_policy == 'catch_up'
                and self._lag_log.due()):
            node.get_logger().warn(
                f'{outcome.lag_s * 1e3:.0f} ms behind the wall clock: '
                f'{outcome.samples_skipped} samples simulated without publishing '
                f'them (realtime_max_lag_s {config.realtime_max_lag_s:g} s; '
                f'{self._schedule.samples_skipped} so far)')

    # --- per step and per command ------------------------------------------------------------
    def on_command(self, message) -> None:
        local = self._local_commands
        if local is not None and local.seen(message):
            return                       # the DDS copy of a command delivered directly
        self._take(message)

    def command_clock_s(self, now_s: float) -> float:
        """The ROS clock, which stamps the samples a controller answers."""
        return self._clock.now().nanoseconds * 1e-9

    def schedule_command(self, currents: tuple, sequence: int, config,
                         now_s: float) -> None:
        """From the simulated time at which it arrived: that of the latest sample plus the
        wall time since it was published."""
        effect_s = now_s + (time.monotonic() - self._node._published_wall_s)
        self._commands.submit(currents, effect_s, effect_s)

    def stamp(self, out) -> None:
        out.sec, out.nanosec = self._clock.now().seconds_nanoseconds()

    stamp_sample = stamp

    def note_step(self) -> None:
        """Nothing to note: the schedule waits for no answer."""

    # --- status ------------------------------------------------------------------------------
    def counters(self) -> DriverCounters:
        schedule = self._schedule
        local = self._local_commands
        return DriverCounters(schedule.overruns, schedule.max_lateness_s,
                              schedule.samples_skipped, 0,
                              None if local is None else local.delivered)
