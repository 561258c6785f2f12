"""The thin ``/diagnostics`` publisher of every node: :mod:`hydraulic_common.core.diagnostics`
reports into a ``diagnostic_msgs/DiagnosticArray``, on a timer of the node's clock.

As ``diagnostic_updater`` does, each status is named ``'<node name>: <what>'`` and carries the
node's ``hardware_id``; the array is stamped with the node clock. Nothing here runs per sample:
``collect()`` reads the node's counters once per period.
"""

from __future__ import annotations

from typing import Callable, Sequence

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

from hydraulic_common.core.diagnostics import Report, noncritical_report
from hydraulic_common.parameters import ParameterSpec

__all__ = ['DIAGNOSTICS_TOPIC', 'DiagnosticsPublisher', 'diagnostics_parameter_rows',
           'diagnostics_array']

DIAGNOSTICS_TOPIC = '/diagnostics'   # absolute, as diagnostic_aggregator expects
_DIAGNOSTICS_DEPTH = 10


def diagnostics_parameter_rows() -> list[ParameterSpec]:
    """The rows every node with a :class:`DiagnosticsPublisher` has in its table."""
    return [
        ParameterSpec('publish_diagnostics', True,
                      'Publish diagnostic_msgs/DiagnosticArray on /diagnostics (counters as '
                      'OK/WARN/ERROR statuses).', read_only=True),
        ParameterSpec('diagnostics_period_s', 1.0,
                      'Period of /diagnostics (node clock: simulated time under use_sim_time).',
                      's', 0.05, 60.0, read_only=True),
    ]


def diagnostics_array(node_name: str, hardware_id: str, reports: Sequence[Report],
                      out: DiagnosticArray | None = None) -> DiagnosticArray:
    """The statuses of ``reports`` (the header is the caller's)."""
    array = out if out is not None else DiagnosticArray()
    array.status = [
        DiagnosticStatus(level=bytes((report.level,)), name=f'{node_name}: {report.what}',
                         message=report.message, hardware_id=hardware_id,
                         values=[KeyValue(key=key, value=value) for key, value in report.values])
        for report in reports]
    return array


class DiagnosticsPublisher:
    """Publish ``collect()``'s reports every ``period_s`` on the node clock."""

    def __init__(self, node: Node, hardware_id: str, collect: Callable[[], Sequence[Report]],
                 period_s: float) -> None:
        self._node = node
        self._name = node.get_name()
        self._hardware_id = hardware_id
        self._collect = collect
        # Off the loop's critical path where the node offers it (StoppableNode).
        create = getattr(node, 'create_noncritical_publisher', node.create_publisher)
        self._publisher = create(DiagnosticArray, DIAGNOSTICS_TOPIC, _DIAGNOSTICS_DEPTH)
        self._timer = node.create_timer(period_s, self.publish)
        self.published = 0

    def publish(self) -> None:
        reports = list(self._collect())
        noncritical = getattr(self._node, '_noncritical', None)
        if noncritical:
            reports.append(noncritical_report({p.topic_name: p.dropped for p in noncritical}))
        array = diagnostics_array(self._name, self._hardware_id, reports)
        array.header.stamp = self._node.get_clock().now().to_msg()
        self._publisher.publish(array)
        self.published += 1
