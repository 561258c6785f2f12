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
* ``HYDRAULIC_REALTIME_PRIORITY`` asks for SCHED_FIFO (:mod:`hydraulic_common.core.realtime`);
* composed, a node whose callbacks are long and rare (``StoppableNode.own_thread``: the
  identifier, a fit per service call) spins on an executor of its own in a thread of its own,
  so that such a callback does not hold the loop for its whole length (the two threads still
  share the GIL: the loop's thread gets it back at the interpreter's switch interval, 5 ms).
  Short, frequent callbacks (the recorder's, one per message) stay on the loop's executor:
  in a thread of their own each would cost a GIL hand-over (see docs/performance.md).
"""

from __future__ import annotations

import gc
import os
import signal
import sys
import threading
import time
import traceback
from typing import Callable, Sequence

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from hydraulic_common.core.dds_transport import transport_problems
from hydraulic_common.core.local_delivery import LOCAL, Sink
from hydraulic_common.noncritical_publisher import NonCriticalPublisher
from hydraulic_common.core.realtime import apply_realtime_priority

__all__ = ['run_node', 'run_nodes', 'StoppableNode', 'make_executor', 'EXECUTOR_VARIABLE',
           'check_transport_once']

_POLL_S = 0.05  # [s] latency from a signal to the start of the shutdown
_DRAIN_LIMIT_S = 2.0  # [s] longest a node may keep draining its subscriptions after a stop
_SETTLE_S = 0.05      # [s] composed: spin at least this long before a node's drain is judged


_transport_checked = False
_composed = False     # several nodes in this process (run_nodes): create_noncritical_publisher


def check_transport_once(logger) -> None:
    """Warn, once per process, if its DDS transport is not the loopback-UDP profile's: shared
    memory mapped (a dead peer can then block ``publish()`` for up to 1 s) or UDP sockets off
    loopback. The node keeps working either way."""
    global _transport_checked
    if _transport_checked:
        return
    _transport_checked = True
    try:
        problems = transport_problems()
    except OSError:                 # no /proc (not Linux): nothing to check
        return
    if problems:
        logger.warn('; '.join(problems) + '. Source scripts/env.sh or '
                    'share/hydraulic_common/dds/loopback.sh before starting nodes '
                    '(docs/safety.md, "A dead peer")')


class StoppableNode(Node):
    """A node that can end its own run (``finish()``) and clean up (``on_shutdown()``)."""

    #: Composed with other nodes: spin on an executor of its own in a thread of its own (a
    #: node off the control loop whose callbacks are long, e.g. a fit per service call: the
    #: identifier). Alone in its process it makes no difference.
    own_thread = False

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        check_transport_once(self.get_logger())
        self.finished = threading.Event()
        self.exit_code = 0
        self._noncritical: list[NonCriticalPublisher] = []

    def streams_realtime(self) -> bool:
        """Whether this node's 1 kHz streams are a realtime loop's - best effort - or a lockstep
        run's - reliable (:func:`hydraulic_common.qos.stream_qos`): on the wall clock, i.e.
        not ``use_sim_time``. The plant, which keeps the wall clock in lockstep too, says by
        its ``mode``."""
        return not self.get_parameter('use_sim_time').value

    def create_noncritical_publisher(self, message_type, topic: str, qos,
                                     mode: str | None = None) -> NonCriticalPublisher:
        """A publisher off the loop's critical path (:mod:`hydraulic_common.noncritical_publisher`):
        a writer thread for a node alone in its process in realtime; inline under
        ``use_sim_time`` (lockstep recordings must not depend on the load) and in a composed
        process, unless ``mode`` says otherwise. Composed, the writer threads share the one
        process's GIL with every node's callbacks: in paired bench runs with the recorder
        composed they dropped 323 of 21372 statuses and left 35.8 % stale steps against 14.3 %
        inline (docs/performance.md). Closed by :meth:`destroy_node`."""
        if mode is None:
            inline = _composed or self.get_parameter('use_sim_time').value
            mode = 'inline' if inline else 'thread'
        publisher = NonCriticalPublisher(self, message_type, topic, qos, mode)
        self._noncritical.append(publisher)
        return publisher

    def noncritical_dropped(self) -> int:
        """Messages its non-critical publishers have dropped so far (writer behind)."""
        return sum(p.dropped for p in self._noncritical)

    def add_local_sink(self, subscription, handler: Callable, key: Callable) -> Sink | None:
        """Composed: let a publisher of ``subscription``'s topic in this process call
        ``handler`` directly (:mod:`hydraulic_common.core.local_delivery`); None when the
        process does not deliver directly. The subscription's own callback must then drop
        the DDS copies (``sink.seen(message)``). Removed with the node."""
        return LOCAL.add_sink(subscription.topic_name, subscription.msg_type, handler, key,
                              self)

    def destroy_node(self) -> None:
        LOCAL.remove(self)
        for publisher in self._noncritical:
            publisher.close()
        super().destroy_node()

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
    return run_nodes([node_factory], args)


def _owns_loop(node) -> bool:
    """Whether ``node`` runs a loop of its own in :meth:`StoppableNode.spin` (the plant)."""
    return type(node).spin is not StoppableNode.spin


def run_nodes(node_factories: Sequence[Callable[[], StoppableNode]],
              args: list[str] | None = None, direct: bool = True) -> int:
    """Create every node, spin them on ONE executor in this thread, stop them on
    SIGINT/SIGTERM; return the first non-zero exit code of a node, else 0.

    One node (``run_node``) is the ordinary process. Several are a composed process
    (``hydraulic_scenarios``' ``compose``): each factory builds its node with its own
    arguments. A node that finishes by itself (``finish(0)``, e.g. the plant at its
    ``duration_s``) is shut down and removed alone, as if its process had exited, and the
    others run on; the process ends when no node is left, on a signal (every node drains and
    shuts down, the last created first), or when a node finishes with a non-zero code (it takes
    the others with it: the price of sharing a process). A node with a loop of its own (the
    realtime plant) runs it in this thread, and the executor's wait inside it dispatches every
    node's callbacks; at most one such node drives the loop, a second one falls back to a
    thread of its own (``PlantSimNode``'s fallback). Composed, the nodes that ask for it
    (``own_thread``: the identifier) spin on a second executor in a second thread
    (:class:`_SideSpinner`); their shutdowns still run in this thread, in the same order.

    Composed and ``direct`` (``compose``'s default), publishers call the subscribers of the
    nodes spun in this thread directly before their DDS write
    (:mod:`hydraulic_common.core.local_delivery`): the plant's sample reaches the controller,
    and its command the plant, within the step; the DDS copies still reach every reader."""
    # Before rclpy.init: the DDS threads inherit the scheduling policy.
    scheduling = apply_realtime_priority()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()

    def on_signal(signum, _frame) -> None:
        stop.set()

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    nodes: list[StoppableNode] = []
    executor = None
    side = None
    exit_codes: list[int] = []
    global _composed
    _composed = len(node_factories) > 1
    LOCAL.enable(_composed and direct)
    try:
        try:
            for factory in node_factories:
                nodes.append(factory())
        except (ValueError, ParameterException) as error:
            # A bad start-up configuration (our validation, or rclpy's range/type checks of
            # the descriptors): say why, do not run with it.
            print(f'[FATAL] {error}', file=sys.stderr, flush=True)
            return 2
        if scheduling:
            nodes[0].get_logger().info(f'scheduling: {scheduling}')
        # What start-up built lives as long as the node: keep it out of every later collection.
        gc.collect()
        gc.freeze()
        executor = make_executor()
        apart = [node for node in nodes if node.own_thread]
        if len(apart) == len(nodes):        # alone, or nothing else to keep off: one thread
            apart = []
        if apart:
            for node in apart:             # their callbacks run in the side thread
                LOCAL.remove(node)
            side = _SideSpinner(make_executor(), apart, stop)
        for node in nodes:
            if node not in apart:
                executor.add_node(node)
        if side is not None:
            side.start()
        live = list(nodes)

        def executor_of(node):
            return side.executor if side is not None and node in side.nodes else executor

        def shut_down(node) -> None:
            """``node`` out of ``live``: drained and shut down in this thread, its executor's
            spinning thread (the side one) held meanwhile."""
            if executor_of(node) is executor:
                _shut_down(executor, node, [n for n in live if executor_of(n) is executor])
                return
            side.pause()
            side.nodes.remove(node)
            _shut_down(side.executor, node, side.nodes)
            if side.nodes:
                side.start()

        def retire_finished(keep=None) -> bool:
            """Shut down the nodes that finished by themselves (all but ``keep``, whose loop
            is running); False once the process should end (a failed node, or none left)."""
            for node in [n for n in live if n.finished.is_set() and n is not keep]:
                if node.exit_code != 0:
                    return False            # shut down below, with the others
                live.remove(node)
                exit_codes.append(node.exit_code)
                # Destroyed at the end with the others: the EventsExecutor may still hold an
                # event of its (cancelled) timers, which must not find its handles gone.
                shut_down(node)
            return bool(live)

        def running(keep=None) -> bool:
            return not stop.is_set() and rclpy.ok() and retire_finished(keep)

        while running():
            owner = next((n for n in live if _owns_loop(n) and executor_of(n) is executor),
                         None)
            if owner is None:
                while running():
                    executor.spin_once(timeout_sec=_POLL_S)
                break
            # The owner's loop sees the others' ends through running(); its own ends it.
            owner.spin(executor, lambda: running(owner) and not owner.finished.is_set())
            if not owner.finished.is_set():
                break
        while live:                         # the last created first
            node = live.pop()
            if node.finished.is_set():
                exit_codes.append(node.exit_code)
            shut_down(node)
        if side is not None and side.failed:
            exit_codes.append(1)
    finally:
        if side is not None:
            side.pause()
            side.executor.shutdown()
        if executor is not None:
            executor.shutdown()
        for node in reversed(nodes):
            node.destroy_node()
        LOCAL.clear()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return next((code for code in exit_codes if code != 0), 0)


class _SideSpinner:
    """Composed: the nodes off the control loop on an executor of their own, spun by a thread
    of their own between :meth:`start` and :meth:`pause` (the main thread shuts them down,
    with the thread held). A callback that raises ends the process as in the main thread:
    the traceback is printed, ``stop`` is set, :attr:`failed` says so (exit code 1)."""

    def __init__(self, executor, nodes: Sequence[StoppableNode], stop: threading.Event) -> None:
        self.executor = executor
        self.nodes = list(nodes)
        self.failed = False
        self._stop = stop
        self._paused = threading.Event()
        self._thread: threading.Thread | None = None
        for node in self.nodes:
            executor.add_node(node)

    def start(self) -> None:
        self._paused.clear()
        self._thread = threading.Thread(target=self._spin, name='composed_side', daemon=True)
        self._thread.start()

    def pause(self) -> None:
        """Stop spinning (within ``_POLL_S``) and wait for the thread to end."""
        self._paused.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None

    def _spin(self) -> None:
        try:
            while not self._paused.is_set() and rclpy.ok():
                self.executor.spin_once(timeout_sec=_POLL_S)
        except Exception:  # noqa: BLE001 - reported, then the process stops
            traceback.print_exc()
            self.failed = True
            self._stop.set()


def _shut_down(executor, node: StoppableNode, others: Sequence[StoppableNode]) -> None:
    """Drain ``node``, run its ``on_shutdown`` in this thread (no callback of its own runs
    meanwhile, as in a process of its own) and, with ``others`` still running, take it out of
    the executor (its timers cancelled). The others' messages that arrived meanwhile are
    taken before any of them is judged quiet (:func:`_drain`)."""
    _drain(executor, [node])
    node.on_shutdown()
    if others:
        for timer in node.timers:
            timer.cancel()
        executor.remove_node(node)


def _drain(executor, nodes: Sequence[StoppableNode]) -> None:
    """Keep spinning while any of ``nodes`` still receives (a recorder), at most
    the longest of their ``drain_limit_s``; in a process of several nodes, first for
    ``_SETTLE_S`` whatever they say (a node's shutdown may have held the executor while
    messages arrived)."""
    now = time.monotonic()
    drain_deadline = now + max(node.drain_limit_s for node in nodes)
    if len(executor.get_nodes()) > 1:
        while time.monotonic() < now + _SETTLE_S and rclpy.ok():
            executor.spin_once(timeout_sec=0.01)
    while (any(node.still_receiving() for node in nodes) and time.monotonic() < drain_deadline
           and rclpy.ok()):
        executor.spin_once(timeout_sec=0.01)
