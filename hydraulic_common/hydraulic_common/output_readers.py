"""Which of a node's outputs are not yet matched by the readers that want them.

The ROS side of :mod:`hydraulic_common.core.reader_wait`: for each publisher, the readers the
ROS graph lists on its topic (those whose QoS can match it; an incompatible one never will) and
a minimum of the caller's, against the readers its writer has matched.
"""

from __future__ import annotations

from typing import Sequence

from rclpy.node import Node
from rclpy.qos import QoSCompatibility, qos_check_compatible

from hydraulic_common.parameters import ParameterSpec

__all__ = ['matched_readers', 'reader_wait_parameter_rows', 'unmatched_outputs']


def reader_wait_parameter_rows() -> list[ParameterSpec]:
    """The rows every controller's table has (:mod:`hydraulic_common.core.reader_wait`)."""
    return [
        ParameterSpec('command_readers_min', 0,
                      'Realtime: answer no sample until at least this many readers of '
                      'valve_command are matched (e.g. 2: the plant or valve driver, and '
                      'bag_recorder), besides every reader the graph lists on valve_command and '
                      '~/status; the valves stay at 0 meanwhile. 0: only those listed.',
                      '', 0, 100, read_only=True),
        ParameterSpec('reader_wait_timeout_s', 2.0,
                      'Realtime: the longest that wait lasts (wall time from the first sample); '
                      'then the controller starts anyway and warns what is missing. 0: never '
                      'wait. Lockstep (use_sim_time) never waits: its streams are reliable and '
                      'transient-local.', 's', 0.0, 60.0, read_only=True),
        ParameterSpec('reader_settle_s', 0.1,
                      'Realtime: once every reader is matched, wait until that has held this '
                      'long (wall time from the match) before the first answer: each reader\'s '
                      'own participant matches the controller\'s writer later, and drops what '
                      'arrives before. A match older than this at the first sample holds nothing, '
                      'nor does a controller no reader listens to.',
                      's', 0.0, 10.0, read_only=True),
    ]


def unmatched_outputs(node: Node, outputs: Sequence[tuple[object, int]]) -> list[str]:
    """One line per publisher in ``outputs`` (``(publisher, minimum readers)``) whose writer
    has matched fewer readers than the graph lists compatible ones on its topic, or fewer than
    its minimum; empty when all are matched."""
    missing = []
    for publisher, minimum in outputs:
        topic = publisher.topic_name
        offered = publisher.qos_profile
        listed = sum(1 for info in node.get_subscriptions_info_by_topic(topic)
                     if qos_check_compatible(offered, info.qos_profile)[0]
                     != QoSCompatibility.ERROR)
        wanted = max(int(minimum), listed)
        matched = publisher.get_subscription_count()
        if matched < wanted:
            missing.append(f'{topic}: {matched} of {wanted} readers matched')
    return missing


def matched_readers(outputs: Sequence[tuple[object, int]]) -> int:
    """How many readers the writers of ``outputs`` (``(publisher, minimum readers)``) have
    matched, all together."""
    return sum(publisher.get_subscription_count() for publisher, _minimum in outputs)
