"""A small node of the scenario's own: wait until the graph is connected, follow its clock.

Never a fixed sleep: :meth:`GraphProbe.wait_until` spins until a condition holds (a latched
flag, a matched reader, a service) and names what it waited for when it times out.
"""

from __future__ import annotations

import time
from typing import Callable

from hydraulic_scenarios.processes import LaunchError, ProcessGroup, WaitTimeout

__all__ = ['GraphProbe']


class GraphProbe:
    """A node of the scenario itself, to wait for connections and follow simulated time."""

    def __init__(self, name: str = 'scenario_probe', sim_time_topic: str | None = '/clock') -> None:
        """``sim_time_topic``: where :attr:`clock_s` comes from - ``/clock`` (every step in
        lockstep), a ``PlantStatus`` topic (its stamps are simulated time; a few per simulated
        second, so the plant has one reader fewer at its step rate), or None."""
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions
        from rosgraph_msgs.msg import Clock

        self._rclpy = rclpy
        self.context = Context()
        # No rclpy signal handlers: theirs would take Ctrl-C to shut this context down, and
        # the scenario waiting on it would never hear of it. Python's own raises
        # KeyboardInterrupt, and the ProcessGroup around the probe stops the nodes.
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.clock_s = 0.0
        self.plant_step = -1       # the latest PlantStatus.step (sim_time_topic a status)

        from hydraulic_common.conversions import stamp_to_seconds

        def on_clock(message) -> None:
            self.clock_s = stamp_to_seconds(message.clock)

        def on_status(message) -> None:
            self.clock_s = stamp_to_seconds(message.header.stamp)
            self.plant_step = max(self.plant_step, int(message.step))

        if sim_time_topic == '/clock':
            self.node.create_subscription(Clock, '/clock', on_clock, 10)
        elif sim_time_topic is not None:
            # Best effort: it matches the plant's status in both modes (reliable in lockstep,
            # best effort in realtime: hydraulic_common.qos).
            from hydraulic_common.qos import stream_subscriber_qos
            from hydraulic_interfaces.msg import PlantStatus
            self.node.create_subscription(PlantStatus, sim_time_topic, on_status,
                                          stream_subscriber_qos(realtime=True))

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return
            self.executor.spin_once(timeout_sec=min(remaining, 0.05))

    def wait_until(self, condition: Callable[[], bool], timeout_s: float, what: str,
                   group: ProcessGroup | None = None) -> None:
        """Spin until ``condition()`` holds; raise :class:`LaunchError` naming ``what``."""
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline:
                raise WaitTimeout(f'timed out after {timeout_s:g} s waiting for {what}')
            if group is not None:
                group.check_alive()
            self.spin_for(0.05)

    def latched_flag(self, topic: str) -> Callable[[], bool]:
        """A condition for :meth:`wait_until`: the latest std_msgs/Bool on ``topic`` is true."""
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Bool

        state = {'value': False}

        def on_flag(message: Bool) -> None:
            state['value'] = message.data

        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.node.create_subscription(Bool, topic, on_flag, qos)
        return lambda: state['value']

    def call_trigger(self, service: str, timeout_s: float, retry_s: float = 1.0,
                     already_done: str = 'already running',
                     group: ProcessGroup | None = None,
                     got_through: Callable[[], bool] | None = None) -> str:
        """Call a std_srvs/Trigger service and return its message; raise if it refuses.

        A client can see the service before its response reader is matched, and then the
        first answer is lost: the request is repeated every ``retry_s`` until one answer
        arrives. An answer ``already_done`` to a repeat means an earlier request got through;
        so does ``got_through()`` turning true (e.g. a short run that started on the first
        request and ended before a repeat could be answered) - then ``already_done`` is
        returned. With ``group``, a node of it that dies meanwhile is reported at once.
        """
        from std_srvs.srv import Trigger

        client = self.node.create_client(Trigger, service)
        self.wait_until(client.service_is_ready, timeout_s, f'service {service}', group)
        deadline = time.monotonic() + timeout_s
        attempts = 0
        while True:
            future = client.call_async(Trigger.Request())
            attempts += 1
            try:
                self.wait_until(lambda: future.done() or (got_through is not None
                                                          and got_through()),
                                min(retry_s, max(0.0, deadline - time.monotonic())),
                                f'the answer of {service}', group)
                if not future.done():
                    return already_done
                break
            except WaitTimeout:             # (a node of ``group`` that died is not retried)
                if time.monotonic() >= deadline:
                    raise LaunchError(f'no answer from {service} after {attempts} requests '
                                      f'in {timeout_s:g} s') from None
        response = future.result()
        if not response.success and not (attempts > 1 and response.message == already_done):
            raise LaunchError(f'{service} refused: {response.message}')
        return response.message

    def subscribers(self, topic: str) -> set[str]:
        return {info.node_name for info in self.node.get_subscriptions_info_by_topic(topic)}

    def publishers(self, topic: str) -> set[str]:
        return {info.node_name for info in self.node.get_publishers_info_by_topic(topic)}

    def close(self) -> None:
        self.node.destroy_node()
        self._rclpy.shutdown(context=self.context)
