"""plant_sim's ``lockstep`` mode: steps k -> k+1 once the command answering sample k has come.

The hand-shake is :class:`~hydraulic_plant_sim.core.lockstep.LockstepStepper`'s: the command
callback takes each step, a thread of the driver's own waits for the graph (the subscribers
and a commander), for the answer to the first sample, and then only steps on when an answer
is ``lockstep_timeout_s`` overdue. Time is simulated: published on ``/clock`` with each
sample, stamping samples and statuses, judging command stamps; the command answering sample k
acts from t_k + ``lockstep_command_delay_s`` (:func:`~hydraulic_plant_sim.core.lockstep.
command_effect_s`). Nothing goes by a call, even composed: the command callback takes the next
step, so a call would recurse through the whole run.
"""

from __future__ import annotations

import time

from hydraulic_common.conversions import seconds_to_stamp
from hydraulic_common.core.topics import VALVE_COMMAND
from hydraulic_common.core.log_throttle import LogThrottle
from rosgraph_msgs.msg import Clock

from hydraulic_plant_sim.core.lockstep import LockstepStepper, command_effect_s
from hydraulic_plant_sim.core.step_driver import DriverCounters

__all__ = ['LockstepDriver']


class LockstepDriver:
    """The :class:`~hydraulic_plant_sim.core.step_driver.StepDriver` of ``mode`` ``lockstep``.

    Parameters
    ----------
    node
        The :class:`~hydraulic_plant_sim.plant_sim_node.PlantSimNode` it steps (see
        :mod:`hydraulic_plant_sim.drivers` for what of it the driver uses); the driver adds
        its ``/clock`` publisher.
    """

    # Everything but the sample goes off the critical path, inline: recordings must not
    # depend on the load.
    noncritical_mode = 'inline'
    local_delivery = False

    def __init__(self, node) -> None:
        self._node = node
        self._commands = node._schedule
        self._take = node._take_command
        self._clock_pub = node.create_publisher(Clock, '/clock', 10)
        self._clock_msg = Clock()            # refilled per sample (publish serialises it)
        self._stepper = LockstepStepper(self._take_step, time.monotonic, node._stop.wait,
                                        node._stop.is_set)
        self._timeout_log = LogThrottle(1.0)   # at most once a second

    # --- life cycle ---------------------------------------------------------------------------
    def start(self, commands) -> None:
        # Steps are taken in the command callback, and in this thread when an answer is overdue.
        self._node._start_loop_thread()

    def spin(self, executor, running) -> bool:
        return False                             # the loop has its own thread

    def run(self, wait) -> None:
        node = self._node
        if not self._wait_for_graph():
            return
        node._start_run()
        if node._duration_reached(node._sim):
            return
        if not self._stepper.wait_for_first_answer(node._publish_sample):
            return
        self._stepper.start()
        # From here the command callback takes the steps; this thread only steps on when an
        # answer is overdue.
        self._stepper.watch(lambda: node._sim.lockstep_timeout_s, self._warn_timeout)

    def stop(self) -> None:
        self._stepper.release()

    def _wait_for_graph(self) -> bool:
        """Hold step 0 until enough subscribers and a command publisher exist."""
        node = self._node
        stop = node._stop
        while not stop.is_set():
            wanted = node._sim.lockstep_wait_for_subscribers
            if (node._state_pub.get_subscription_count() >= wanted
                    and node.count_publishers(node.resolve_topic_name(VALVE_COMMAND)) >= 1):
                return True
            stop.wait(0.01)
        return False

    def _take_step(self) -> bool:
        """One lockstep step (the stepper holds its lock); False at the end or on failure."""
        node = self._node
        try:
            config = node._sim
            node._advance(config)
            return not node._duration_reached(config)
        except Exception as error:  # noqa: BLE001 - report, then stop the node
            node._fail(error)
            return False

    def _warn_timeout(self, timeout_s: float) -> None:
        if self._timeout_log.due():
            self._node.get_logger().warn(f'lockstep: no command answered sample '
                                         f'{self._node._step} within {timeout_s:g} s; '
                                         f'stepping on')

    # --- per step and per command ------------------------------------------------------------
    def on_command(self, message) -> None:
        self._take(message)
        self._stepper.step_if_answered()

    def command_clock_s(self, now_s: float) -> float:
        """Simulated time, which a controller's answer carries as the sample's stamp."""
        return now_s

    def schedule_command(self, currents: tuple, sequence: int, config,
                         now_s: float) -> None:
        """From the answered sample's time plus ``lockstep_command_delay_s``; an answer to the
        latest sample lets the plant step."""
        self._commands.submit(currents, now_s, command_effect_s(
            sequence, config.period_s, config.lockstep_command_delay_s))
        self._stepper.note_answer(sequence, self._node._step)

    def stamp(self, out) -> None:
        node = self._node
        seconds_to_stamp(node._step * node._sim.period_s, out)

    def stamp_sample(self, out) -> None:
        """``/clock`` at the sample's time first, then the sample's stamp: the same."""
        clock = self._clock_msg
        self.stamp(clock.clock)
        self._clock_pub.publish(clock)
        self.stamp(out)

    def note_step(self) -> None:
        self._stepper.note_step()

    # --- status ------------------------------------------------------------------------------
    def counters(self) -> DriverCounters:
        return DriverCounters(0, 0.0, 0, self._stepper.timeouts, None)
