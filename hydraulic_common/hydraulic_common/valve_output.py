"""The one way a controller sends valve commands: answer a sample, close the valves at the end.

The sending side, a ROS writer (a publisher of ``ValveCommand``, the direct delivery between
composed nodes, the acknowledged last command); what a plant accepts of a command is the
ROS-free rule of :mod:`hydraulic_common.core.valve_command`.

Every controller answers each sensor sample with one ``ValveCommand`` carrying the sample's
``sequence`` (so a lockstep plant knows the answer has arrived), and when it stops it sends a
final command of 0 for every valve, answering the last sample it saw, and waits until the plant
has it: a controller that stops leaves its valves closed, never at the last current.
"""

from __future__ import annotations

from typing import Sequence

from hydraulic_common.core.local_delivery import LOCAL
from hydraulic_common.core.topics import VALVE_COMMAND
from hydraulic_interfaces.msg import ValveCommand
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos_overriding_options import QoSOverridingOptions

from hydraulic_common.qos import STREAM_PUBLISHER_QOS
from hydraulic_common.stream_codec import stream_writer

__all__ = ['PLANT_GONE_ACK_TIMEOUT_S', 'ValveCommandOutput', 'command_key']

PLANT_GONE_ACK_TIMEOUT_S = 1.0  # [s] shutdown wait for acknowledgements once the plant is quiet


def command_key(command: ValveCommand) -> tuple:
    """What tells one valve command from another: every field."""
    stamp = command.header.stamp
    return (command.sensor_sequence, stamp.sec, stamp.nanosec, command.unit,
            tuple(command.current))


class ValveCommandOutput:
    """Publisher of ``valve_command`` for ``valve_count`` valves in ``unit``."""

    def __init__(self, node: Node, valve_count: int, unit: int = ValveCommand.UNIT_AMPERE,
                 topic: str = VALVE_COMMAND, qos=STREAM_PUBLISHER_QOS) -> None:
        self._node = node
        self._valve_count = valve_count
        self._message = ValveCommand(unit=unit, current=[0.0] * valve_count)
        # qos_overrides.<topic>.publisher.* (read-only), as the plant's samples.
        self.publisher = node.create_publisher(
            ValveCommand, topic, qos,
            qos_overriding_options=QoSOverridingOptions.with_default_policies())
        self._topic = self.publisher.topic_name
        self._publish = stream_writer(self.publisher)    # as CDR bytes (the critical write)
        self.last_sequence = 0
        self.sent = 0

    @property
    def last_current(self) -> list[float]:
        """The currents of the latest command sent (0 before any)."""
        return list(self._message.current)

    def send(self, stamp, sequence: int, current: Sequence[float]) -> None:
        """Answer sample ``sequence`` (stamp: the sample's) with one current per valve."""
        message = self._message
        message.header.stamp = stamp
        message.sensor_sequence = sequence
        message.current = [float(value) for value in current]
        # Composed with the plant: it takes the command by a call first (no DDS hop), then
        # the DDS write reaches every other reader.
        if LOCAL.has_sinks(self._topic, ValveCommand):
            LOCAL.deliver(self._topic, ValveCommand, message)
        self._publish(message)
        self.last_sequence = sequence
        self.sent += 1

    def send_zero(self) -> None:
        """0 for every valve, answering the last sample seen, stamped now (a stale sensor)."""
        self.send(self._node.get_clock().now().to_msg(), self.last_sequence,
                  [0.0] * self._valve_count)

    def close_valves(self, timeout_s: float = 1.0, plant_gone: bool = False) -> bool:
        """The final 0 command (if anything was sent); True once every reader acknowledged it.

        ``plant_gone``: the sensor stream had stopped (a dead plant). A killed reader stays
        matched until its DDS lease ends and would hold the wait for all of ``timeout_s``, so
        then wait at most :data:`PLANT_GONE_ACK_TIMEOUT_S`.
        """
        if not self.sent:
            return True
        self.send_zero()
        return self.publisher.wait_for_all_acked(
            Duration(seconds=self.ack_timeout_s(timeout_s, plant_gone)))

    @staticmethod
    def ack_timeout_s(timeout_s: float, plant_gone: bool) -> float:
        """How long to wait for acknowledgements at shutdown (see :meth:`close_valves`)."""
        return min(timeout_s, PLANT_GONE_ACK_TIMEOUT_S) if plant_gone else timeout_s
