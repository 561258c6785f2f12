"""``excitation``: open-loop sinusoidal valve input for identification (loader-crane paper §IV).

Answers every ``crane_joint_measurement`` sample with one ``valve_command``
(``UNIT_NORMALIZED``, ``sensor_sequence`` = the sample's, so a lockstep plant steps on)::

    u(t) = offset + amplitude sin(2 pi frequency t),   t = sample time - first sample time

for ``duration_s``; from then on ``u = 0``, and with ``exit_when_done`` the node exits (code 0)
after answering the first sample past the end with 0. On SIGINT/SIGTERM it sends a final 0.
A non-finite sample time is answered with 0.

Inputs as every controller (:mod:`hydraulic_common.guarded_controller`): nothing is sent
before the first fresh sample; samples stamped in the future or older than
``sensor_timeout_s`` are rejected, not answered; no fresh sample for ``sensor_timeout_s`` ->
one 0 command, ``stale_sensor`` (logged), then nothing. The excitation keeps its time line:
when samples return it goes on with u(t) at their time (an identification record with a gap
is the experimenter's to discard; restarting the sinusoid would hide the gap).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from hydraulic_common.conversions import stamp_to_seconds
from hydraulic_common.guarded_controller import InputGuard, guard_config, guard_parameter_rows
from hydraulic_common.node_runtime import StoppableNode, run_node
from hydraulic_common.parameters import ParameterSpec, ParameterTable, declare_table
from hydraulic_common.qos import CONTROL_SUBSCRIBER_QOS, STREAM_PUBLISHER_QOS
from hydraulic_common.valve_output import ValveCommandOutput
from hydraulic_interfaces.msg import ControllerStatus, CraneJointMeasurement, ValveCommand

__all__ = ['EXCITATION_PARAMETERS', 'ExcitationConfig', 'ExcitationNode', 'main']

_ACK_TIMEOUT_S = 5.0  # wall time to let the readers (a recorder) take every command [s]

EXCITATION_PARAMETERS = ParameterTable([
    ParameterSpec('amplitude', 0.8, 'Amplitude of the sinusoidal valve input (normalised).', '',
                  0.0, 1.0),
    ParameterSpec('frequency_hz', 0.2,
                  'Frequency of the input (paper: the bandwidth 0.2 Hz, and 0.1 Hz as a check).',
                  'Hz', 1e-4, 100.0),
    ParameterSpec('offset', 0.0, 'Constant added to the sinusoid (normalised).', '', -1.0, 1.0),
    ParameterSpec('duration_s', 25.0,
                  'Excitation time from the first sample; then the input is 0.', 's',
                  0.0, 1e6),
    ParameterSpec('valve_count', 1, 'Entries of each ValveCommand (the plant\'s valves).', '',
                  1, 64, read_only=True),
    ParameterSpec('valve_index', 0, 'Entry that carries the excitation (others are 0).', '',
                  0, 63, read_only=True),
    ParameterSpec('exit_when_done', True,
                  'Exit (code 0) after the first sample past duration_s has been answered with 0.',
                  read_only=True),
] + guard_parameter_rows())


@dataclass(frozen=True)
class ExcitationConfig:
    amplitude: float
    frequency_hz: float
    offset: float
    duration_s: float
    valve_count: int
    valve_index: int
    exit_when_done: bool

    def __post_init__(self) -> None:
        if self.amplitude + abs(self.offset) > 1.0 + 1e-12:
            raise ValueError(f'amplitude + |offset| = {self.amplitude + abs(self.offset):g} '
                             f'exceeds the valve range 1')
        if self.valve_index >= self.valve_count:
            raise ValueError(f'valve_index {self.valve_index} needs valve_count > '
                             f'{self.valve_index}, got {self.valve_count}')

    def input_at(self, t_s: float) -> float:
        """The normalised input at time ``t_s`` since the start (0 outside [0, duration))."""
        if not (math.isfinite(t_s) and 0.0 <= t_s < self.duration_s):
            return 0.0
        return self.offset + self.amplitude * math.sin(2.0 * math.pi * self.frequency_hz * t_s)


def _build(values: Mapping[str, Any]) -> tuple[ExcitationConfig, Any]:
    return (ExcitationConfig(**{name: values[name]
                                for name in ExcitationConfig.__dataclass_fields__}),
            guard_config(values))


class ExcitationNode(StoppableNode):
    def __init__(self, **kwargs) -> None:
        super().__init__('excitation', **kwargs)
        self._config, guard = declare_table(self, EXCITATION_PARAMETERS, _build, self._apply)
        self._start_s: float | None = None
        self._done = False
        self._output = ValveCommandOutput(self, self._config.valve_count,
                                          unit=ValveCommand.UNIT_NORMALIZED)
        # ~/status: only the guard's waiting_for_sensor / stale_sensor messages.
        self._status_pub = self.create_publisher(ControllerStatus, '~/status',
                                                 STREAM_PUBLISHER_QOS)
        self._guard = InputGuard(self, guard, self._on_stale, self._status_pub,
                                 lambda: 'excitation')
        self.create_subscription(CraneJointMeasurement, 'crane_joint_measurement',
                                 self._on_sample, CONTROL_SUBSCRIBER_QOS)
        config = self._config
        self.get_logger().info(
            f'excitation u = {config.offset:g} + {config.amplitude:g} sin(2 pi '
            f'{config.frequency_hz:g} t) for {config.duration_s:g} s from the first sample')

    def _apply(self, configs, _changed: frozenset[str]) -> None:
        self._config, self._guard.config = configs

    def _on_stale(self) -> None:
        if self._output.sent:
            self._output.send_zero()

    def _on_sample(self, message: CraneJointMeasurement) -> None:
        if self._guard.admit_sample(message.header.stamp) is None:
            return
        stamp_s = stamp_to_seconds(message.header.stamp)
        if self._start_s is None:
            self._start_s = stamp_s
        t_s = stamp_s - self._start_s
        command = [0.0] * self._config.valve_count
        command[self._config.valve_index] = self._config.input_at(t_s)
        self._output.send(message.header.stamp, message.sequence, command)
        if t_s >= self._config.duration_s and not self._done:
            self._done = True
            self.get_logger().info(f'excitation finished at t = {t_s:g} s; input 0')
            if self._config.exit_when_done:
                self.finish(0)

    def on_shutdown(self) -> None:
        # A reliable writer that is destroyed drops what its readers have not acknowledged:
        # wait long enough for a recorder a few hundred samples behind to take the end of the
        # excitation and the final 0.
        answered = self._output.sent
        if not self._output.close_valves(_ACK_TIMEOUT_S, plant_gone=self._guard.stale()):
            self.get_logger().warn('not every command was acknowledged')
        self.get_logger().info(f'answered {answered} samples; final input 0')


def main(args: list[str] | None = None) -> int:
    return run_node(ExcitationNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
