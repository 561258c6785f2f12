"""Run inside a network namespace: exit 0 once ``count`` valve commands have arrived, else 1.

The across-hosts test cannot spin a probe in another namespace, so it starts this in the
I/O host's namespace to learn when the loop runs over the link (commands come from the other
host). Usage: ``python netns_waiter.py COUNT TIMEOUT_S``.
"""

from __future__ import annotations

import sys
import time

import rclpy
from hydraulic_common.qos import RECORDER_QOS
from hydraulic_interfaces.msg import ValveCommand


def main() -> int:
    wanted, timeout_s = int(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node('netns_waiter')
    received = [0]
    node.create_subscription(ValveCommand, '/valve_command',
                             lambda _message: received.__setitem__(0, received[0] + 1),
                             RECORDER_QOS)
    deadline = time.monotonic() + timeout_s
    while received[0] < wanted and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(f'received {received[0]} valve commands', flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0 if received[0] >= wanted else 1


if __name__ == '__main__':
    raise SystemExit(main())
