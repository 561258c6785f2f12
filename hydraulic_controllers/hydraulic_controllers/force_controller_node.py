"""``force_controller``: force control of a hydraulic actuator (Conrad & Jensen, 1987).

Answers every ``actuator_state`` sample with one ``valve_command`` (``sensor_sequence`` = the
sample's ``sequence``, so a lockstep plant knows the answer has arrived) and one
``~/status``. The force reference is the parameter ``reference_force_n``, or the latest
``~/reference`` message (``value[0]`` in N), whichever was set last.

Strategies (parameter ``strategy``): ``force_feedback`` - P or PI on the measured force, the
paper's conventional baseline (strategy 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from hydraulic_common.conversions import stamp_to_seconds
from hydraulic_common.node_runtime import StoppableNode, run_node
from hydraulic_common.parameters import ParameterSpec, ParameterTable, declare_table
from hydraulic_common.qos import CONTROL_SUBSCRIBER_QOS, STATUS_QOS, STREAM_PUBLISHER_QOS
from hydraulic_interfaces.msg import ActuatorState, ControllerStatus, Reference, ValveCommand

from hydraulic_controllers.core.force_feedback import (ForceFeedbackConfig,
                                                       ForceFeedbackController,
                                                       paper_gain_in_amperes)

__all__ = ['ForceControllerNode', 'FORCE_CONTROLLER_PARAMETERS', 'main']

STRATEGIES = ('force_feedback',)

FORCE_CONTROLLER_PARAMETERS = ParameterTable([
    ParameterSpec('strategy', 'force_feedback', 'Control strategy.', choices=STRATEGIES),
    ParameterSpec('reference_force_n', 0.0,
                  'Force set point (a ~/reference message overrides it until set again).', 'N',
                  -1e6, 1e6),
    ParameterSpec('proportional_gain_a_per_n', paper_gain_in_amperes(),
                  'Force feedback gain Kp (default: 3.5e-4 V/N over the 470 ohm coil).', 'A/N',
                  0.0, 1e-3),
    ParameterSpec('integral_gain_a_per_n_s', 0.0,
                  'Force feedback integral gain Ki (0: proportional only, as the paper).',
                  'A/(N s)', 0.0, 1.0),
    ParameterSpec('current_limit_a', 0.02, 'Largest valve current commanded.', 'A', 1e-6, 1.0),
    ParameterSpec('max_sample_interval_s', 0.1,
                  'Integration step cap: a longer gap between samples counts as this long.', 's',
                  1e-4, 10.0),
])


@dataclass(frozen=True)
class ForceControllerConfig:
    strategy: str
    reference_force_n: float
    max_sample_interval_s: float
    feedback: ForceFeedbackConfig


def _build_config(values: Mapping[str, Any]) -> ForceControllerConfig:
    return ForceControllerConfig(
        strategy=values['strategy'],
        reference_force_n=float(values['reference_force_n']),
        max_sample_interval_s=float(values['max_sample_interval_s']),
        feedback=ForceFeedbackConfig(
            proportional_gain_a_per_n=float(values['proportional_gain_a_per_n']),
            integral_gain_a_per_n_s=float(values['integral_gain_a_per_n_s']),
            current_limit_a=float(values['current_limit_a'])))


class ForceControllerNode(StoppableNode):
    def __init__(self, **kwargs) -> None:
        super().__init__('force_controller', **kwargs)
        self._config = declare_table(self, FORCE_CONTROLLER_PARAMETERS, _build_config,
                                     self._apply_config)
        self._controller = ForceFeedbackController(self._config.feedback)
        self._reference_n = self._config.reference_force_n
        self._last_stamp_s: float | None = None
        self._last_sequence = 0
        self._samples = 0
        self._command = ValveCommand(unit=ValveCommand.UNIT_AMPERE, current=[0.0])
        self._status = ControllerStatus(reference=[0.0], measured=[0.0], error=[0.0],
                                        command=[0.0])
        self._command_pub = self.create_publisher(ValveCommand, 'valve_command',
                                                  STREAM_PUBLISHER_QOS)
        self._status_pub = self.create_publisher(ControllerStatus, '~/status', STATUS_QOS)
        self.create_subscription(ActuatorState, 'actuator_state', self._on_state,
                                 CONTROL_SUBSCRIBER_QOS)
        self.create_subscription(Reference, '~/reference', self._on_reference, STATUS_QOS)

    def _apply_config(self, config: ForceControllerConfig, changed: frozenset[str]) -> None:
        # Runs between callbacks of this single-threaded node: a cycle sees all of it or none.
        if 'reference_force_n' in changed:  # set, even to its old value: the parameter wins
            self._reference_n = config.reference_force_n
        self._controller.config = config.feedback
        self._config = config

    def _on_reference(self, message: Reference) -> None:
        if len(message.value) != 1 or not math.isfinite(message.value[0]):
            self.get_logger().warn(
                f'reference rejected: need one finite value [N], got {list(message.value)}',
                throttle_duration_sec=1.0)
            return
        self._reference_n = float(message.value[0])

    def _on_state(self, message: ActuatorState) -> None:
        stamp_s = stamp_to_seconds(message.header.stamp)
        if self._last_stamp_s is None:
            dt_s = 0.0
        else:
            dt_s = min(max(stamp_s - self._last_stamp_s, 0.0), self._config.max_sample_interval_s)
        self._last_stamp_s = stamp_s
        measured = message.force
        if math.isfinite(measured):
            current = self._controller.update(self._reference_n, measured, dt_s)
            state = 'running'
        else:
            current = 0.0
            state = 'invalid_sensor'
            self.get_logger().warn(f'non-finite force {measured}: commanding 0 A',
                                   throttle_duration_sec=1.0)
        self._publish(message.header.stamp, message.sequence, current)
        status = self._status
        status.header.stamp = message.header.stamp
        status.sensor_sequence = message.sequence
        status.strategy = self._config.strategy
        status.state = state
        status.reference[0] = self._reference_n
        status.measured[0] = measured
        status.error[0] = self._reference_n - measured
        status.command[0] = current
        self._status_pub.publish(status)
        self._samples += 1

    def _publish(self, stamp, sequence: int, current_a: float) -> None:
        command = self._command
        command.header.stamp = stamp
        command.sensor_sequence = sequence
        command.current[0] = current_a
        self._command_pub.publish(command)
        self._last_sequence = sequence

    def on_shutdown(self) -> None:
        # A controller that stops leaves its valve closed, not at the last current.
        if self._samples:
            self._publish(self.get_clock().now().to_msg(), self._last_sequence, 0.0)
        self.get_logger().info(f'answered {self._samples} samples; final command 0 A')


def main(args: list[str] | None = None) -> int:
    return run_node(ForceControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
