"""Two tiny ROS processes for the packet-capture test: ``talk`` publishes std_msgs/String on
``/netns_chat`` every 20 ms until stopped; ``listen COUNT TIMEOUT_S`` exits 0 once it has
received COUNT of them, else 1 after ``timeout_s``.

Usage: ``python netns_pubsub.py talk`` | ``python netns_pubsub.py listen COUNT TIMEOUT_S``.
"""

from __future__ import annotations

import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from std_msgs.msg import String


def main() -> int:
    rclpy.init()
    node = rclpy.create_node(f'netns_{sys.argv[1]}')
    try:
        if sys.argv[1] == 'talk':
            publisher = node.create_publisher(String, '/netns_chat', 10)
            sent = [0]

            def tick() -> None:
                sent[0] += 1
                publisher.publish(String(data=f'hello {sent[0]}'))

            node.create_timer(0.02, tick)
            rclpy.spin(node)
            return 0
        wanted, timeout_s = int(sys.argv[2]), float(sys.argv[3])
        received = [0]
        node.create_subscription(String, '/netns_chat',
                                 lambda _m: received.__setitem__(0, received[0] + 1), 10)
        deadline = time.monotonic() + timeout_s
        while received[0] < wanted and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        print(f'received {received[0]} messages', flush=True)
        return 0 if received[0] >= wanted else 1
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    raise SystemExit(main())
