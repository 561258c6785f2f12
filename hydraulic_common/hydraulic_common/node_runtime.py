"""``main()`` for every node: spin until SIGINT/SIGTERM or the node finishes, then stop cleanly.

rclpy's own signal handlers shut the context down at once, so a node could no longer publish
its final zero valve command. We install our own: a signal only sets a flag, the spin loop
notices it within ``_POLL_S``, the node's ``on_shutdown()`` runs while the context still works,
and the process exits with code 0.

Why the runtime looks as it does:

* one executor for the node's life, rclpy's ``EventsExecutor`` (C++): it dispatches a callback
  without rebuilding a wait set in Python, a large share of a 1 kHz node's CPU.
  ``HYDRAULIC_EXECUTOR=single`` selects the ``SingleThreadedExecutor`` instead;
* the garbage collector's view of everything built at start-up is frozen (``gc.freeze()``): a
  full collection over rclpy, numpy and scipy's objects would stall the loop for tens of ms;
* ``HYDRAULIC_REALTIME_PRIORITY`` asks for SCHED_FIFO (:mod:`hydraulic_common.realtime`).
"""

from __future__ import annotations

import gc
import os
import signal
import sys
import threading
import time
from typing import Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from hydraulic_common.realtime import apply_realtime_priority

__all__ = ['run_node', 'StoppableNode', 'make_executor', 'EXECUTOR_VARIABLE']

_POLL_S = 0.05  # [s] latency from a signal to the start of the shutdown
_DRAIN_LIMIT_S = 2.0  # [s] longest a node may keep draining its subscriptions after a stop


class StoppableNode(Node):
    """A node that can end its own run (``finish()``) and clean up (``on_shutdown()``)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.finished = threading.Event()
        self.exit_code = 0

    def finish(self, exit_code: int = 0) -> None:
        """Ask the spin loop to stop after the current callback (thread-safe)."""
        self.exit_code = exit_code
        self.finished.set()

    def on_shutdown(self) -> None:
        """Last words while the context still works (e.g. a final zero valve command)."""

    def spin(self, executor, running: Callable[[], bool]) -> None:
        """Run the node's callbacks while ``running()``; a node with a loop of its own (the
        plant's realtime schedule) overrides this to run it in the executor's thread."""
        while running():
            executor.spin_once(timeout_sec=_POLL_S)

    #: [s] longest the node keeps draining after a stop request (see :meth:`still_receiving`).
    drain_limit_s = _DRAIN_LIMIT_S

    def still_receiving(self) -> bool:
        """After a stop request: keep spinning while this is true (a recorder draining what
        was sent before the stop). Polled for at most :attr:`drain_limit_s`."""
        return False


EXECUTOR_VARIABLE = 'HYDRAULIC_EXECUTOR'


def make_executor(context=None):
    """The executor of a node process: rclpy's EventsExecutor unless the environment asks
    for the ``single`` (SingleThreadedExecutor)."""
    if os.environ.get(EXECUTOR_VARIABLE, 'events') == 'single':
        return SingleThreadedExecutor(context=context)
    from rclpy.experimental import EventsExecutor
    return EventsExecutor(context=context)


def run_node(node_factory: Callable[[], StoppableNode], args: list[str] | None = None) -> int:
    """Create the node, spin it, stop it on SIGINT/SIGTERM or ``finish()``; return the exit code."""
    # Before rclpy.init: the DDS threads inherit the scheduling policy.
    scheduling = apply_realtime_priority()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()

    def on_signal(signum, _frame) -> None:
        stop.set()

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    node = None
    executor = None
    exit_code = 0
    try:
        try:
            node = node_factory()
        except (ValueError, ParameterException) as error:
            # A bad start-up configuration (our validation, or rclpy's range/type checks of
            # the descriptors): say why, do not run with it.
            print(f'[FATAL] {error}', file=sys.stderr, flush=True)
            return 2
        if scheduling:
            node.get_logger().info(f'scheduling: {scheduling}')
        # What start-up built lives as long as the node: keep it out of every later collection.
        gc.collect()
        gc.freeze()
        executor = make_executor()
        executor.add_node(node)
        node.spin(executor,
                  lambda: not stop.is_set() and not node.finished.is_set() and rclpy.ok())
        exit_code = node.exit_code
        drain_deadline = time.monotonic() + node.drain_limit_s
        while node.still_receiving() and time.monotonic() < drain_deadline and rclpy.ok():
            executor.spin_once(timeout_sec=0.01)
        node.on_shutdown()
    finally:
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return exit_code
