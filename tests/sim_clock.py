"""Simulated time for node tests: fake plants drive ``/clock`` as a lockstep plant_sim does.

Controllers judge sample stamps against their node clock, so a test that stamps samples in
simulated seconds runs the controller with ``use_sim_time`` and advances ``/clock`` to each
sample's stamp first (and waits until the controller's clock has it: the order in which one
executor delivers ``/clock`` and the sample is not fixed).
"""

from __future__ import annotations

from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from hydraulic_common.conversions import seconds_to_stamp

__all__ = ['SIM_TIME', 'SimClock']

SIM_TIME = Parameter('use_sim_time', value=True)


class SimClock:
    """A ``/clock`` publisher on ``node``; :meth:`advance` moves the watched nodes' clocks."""

    def __init__(self, node, spin_until) -> None:
        self._publisher = node.create_publisher(Clock, '/clock', 10)
        self._spin_until = spin_until
        self.watched: list = []

    def advance(self, seconds: float) -> None:
        message = Clock()
        seconds_to_stamp(seconds, message.clock)
        nanoseconds = message.clock.sec * 1_000_000_000 + message.clock.nanosec

        def arrived() -> bool:
            return all(node.get_clock().now().nanoseconds == nanoseconds
                       for node in self.watched)

        while True:
            self._publisher.publish(message)
            if self._spin_until(arrived, timeout_s=0.2):
                return
            assert self._publisher.get_subscription_count(), 'nobody subscribes /clock'
