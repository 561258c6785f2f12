"""Run inside a network namespace: exit 0 once ``count`` valve commands have arrived (and,
if named, the latched std_msgs/Bool ``READY_TOPIC`` is true), else 1 after ``timeout_s``.

The across-hosts test cannot spin a probe in another namespace, so it starts this in the
I/O host's namespace to learn when the loop runs over the link (commands come from the other
host) and the recorder records. Usage: ``python netns_waiter.py COUNT TIMEOUT_S [READY_TOPIC]``.
"""

from __future__ import annotations

import sys
import time

import rclpy
from hydraulic_common.core.topics import VALVE_COMMAND, recorded
from hydraulic_common.qos import stream_subscriber_qos
from hydraulic_interfaces.msg import ValveCommand
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool


def main() -> int:
    wanted, timeout_s = int(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node('netns_waiter')
    received = [0]
    node.create_subscription(ValveCommand, recorded(VALVE_COMMAND),
                             lambda _message: received.__setitem__(0, received[0] + 1),
                             stream_subscriber_qos(realtime=True))
    ready = [len(sys.argv) < 4]
    if not ready[0]:
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(Bool, sys.argv[3],
                                 lambda message: ready.__setitem__(0, message.data), latched)
    deadline = time.monotonic() + timeout_s
    while not (received[0] >= wanted and ready[0]) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(f'received {received[0]} valve commands; ready: {ready[0]}', flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0 if received[0] >= wanted and ready[0] else 1


if __name__ == '__main__':
    raise SystemExit(main())
