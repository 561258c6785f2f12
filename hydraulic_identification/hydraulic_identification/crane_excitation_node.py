"""``crane_excitation``: open-loop sinusoidal valve input for identification (loader-crane
paper §IV).

Answers every ``crane_joint_measurement`` sample with one ``valve_command``
(``UNIT_NORMALIZED``, ``sensor_sequence`` = the sample's, so a lockstep plant steps on)::

    u(t) = offset + amplitude sin(2 pi frequency t),   t = sample time - first sample time

(``waveform:=ramp``: ``u(t) = offset + amplitude t / duration_s``, the paper's low-rate input
ramp of Fig. 7) for ``duration_s``; from then on ``u = 0``, and with ``exit_when_done`` the node
exits (code 0) after answering the first sample past the end with 0. On SIGINT/SIGTERM it
sends a final 0. A non-finite sample time is answered with 0.

Inputs as every controller (:mod:`hydraulic_common.controller_node`): nothing is sent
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

from hydraulic_common.diagnostics import diagnostics_parameter_rows
from hydraulic_common.output_readers import reader_wait_parameter_rows
from hydraulic_common.core.controller_guard import GuardConfig
from hydraulic_common.controller_node import ControllerNode, Cycle
from hydraulic_common.guarded_controller import guard_config, guard_parameter_rows
from hydraulic_common.node_runtime import run_node
from hydraulic_common.parameters import ParameterSpec, ParameterTable
from hydraulic_interfaces.msg import CraneJointMeasurement, ValveCommand

__all__ = ['CRANE_EXCITATION_PARAMETERS', 'CraneExcitationConfig', 'CraneExcitationNode', 'main']

_ACK_TIMEOUT_S = 5.0  # wall time to let the readers (a recorder) take every command [s]

CRANE_EXCITATION_PARAMETERS = ParameterTable([
    ParameterSpec('amplitude', 0.8, 'Amplitude of the sinusoidal valve input (normalised).', '',
                  0.0, 1.0),
    ParameterSpec('frequency_hz', 0.2,
                  'Frequency of the input (paper: the bandwidth 0.2 Hz, and 0.1 Hz as a check).',
                  'Hz', 1e-4, 100.0),
    ParameterSpec('waveform', 'sine',
                  'sine: offset + amplitude sin(2 pi frequency_hz t); ramp: offset + amplitude '
                  't / duration_s (frequency_hz unused; paper Fig. 7).',
                  choices=('sine', 'ramp')),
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
] + guard_parameter_rows() + diagnostics_parameter_rows()
    + reader_wait_parameter_rows())


@dataclass(frozen=True)
class CraneExcitationConfig:
    amplitude: float
    frequency_hz: float
    offset: float
    duration_s: float
    valve_count: int
    valve_index: int
    exit_when_done: bool
    waveform: str = 'sine'
    guard: GuardConfig = GuardConfig()

    def __post_init__(self) -> None:
        if self.amplitude + abs(self.offset) > 1.0 + 1e-12:
            raise ValueError(f'amplitude + |offset| = {self.amplitude + abs(self.offset):g} '
                             f'exceeds the valve range 1')
        if self.waveform not in ('sine', 'ramp'):
            raise ValueError(f"waveform must be 'sine' or 'ramp', got {self.waveform!r}")
        if self.valve_index >= self.valve_count:
            raise ValueError(f'valve_index {self.valve_index} needs valve_count > '
                             f'{self.valve_index}, got {self.valve_count}')

    def input_at(self, t_s: float) -> float:
        """The normalised input at time ``t_s`` since the start (0 outside [0, duration))."""
        if not (math.isfinite(t_s) and 0.0 <= t_s < self.duration_s):
            return 0.0
        if self.waveform == 'ramp':
            return self.offset + self.amplitude * t_s / self.duration_s
        return self.offset + self.amplitude * math.sin(2.0 * math.pi * self.frequency_hz * t_s)


class CraneExcitationNode(ControllerNode):
    parameters = CRANE_EXCITATION_PARAMETERS
    sample_type, sample_topic = CraneJointMeasurement, 'crane_joint_measurement'
    unit = ValveCommand.UNIT_NORMALIZED
    has_reference = False
    cycle_status = False              # ~/status: only the guard's waiting / stale messages
    # A reliable writer that is destroyed drops what its readers have not acknowledged: wait
    # long enough for a recorder a few hundred samples behind to take the end and the final 0.
    shutdown_ack_timeout_s = _ACK_TIMEOUT_S

    def __init__(self, **kwargs) -> None:
        super().__init__('crane_excitation', **kwargs)

    @property
    def valve_count(self) -> int:     # read-only parameter: fixed at start-up
        return self._config.valve_count

    @staticmethod
    def build_config(values: Mapping[str, Any]) -> CraneExcitationConfig:
        return CraneExcitationConfig(guard=guard_config(values), **{
            name: values[name] for name in CraneExcitationConfig.__dataclass_fields__
            if name != 'guard'})

    def on_configure(self, config: CraneExcitationConfig) -> None:
        self._start_s: float | None = None
        self._done = False
        shape = (f'{config.amplitude:g} t / {config.duration_s:g}' if config.waveform == 'ramp'
                 else f'{config.amplitude:g} sin(2 pi {config.frequency_hz:g} t)')
        self.get_logger().info(f'excitation u = {config.offset:g} + {shape} for '
                               f'{config.duration_s:g} s from the first sample')

    def strategy(self) -> str:
        return 'excitation'

    def command_limit(self) -> float:
        return 1.0                    # normalised: the valve's rated range

    def compute(self, sample: CraneJointMeasurement, stamp_s: float) -> Cycle:
        # No on_resume: the time line goes on over a gap (see the module docstring).
        if self._start_s is None:
            self._start_s = stamp_s
        t_s = stamp_s - self._start_s
        command = [0.0] * self._config.valve_count
        command[self._config.valve_index] = self._config.input_at(t_s)
        if t_s >= self._config.duration_s and not self._done:
            self._done = True
            self.get_logger().info(f'excitation finished at t = {t_s:g} s; input 0')
            if self._config.exit_when_done:
                self.finish(0)        # after this sample's answer: the spin loop stops next
        return Cycle(command)

    def on_stop(self, acked: bool, plant_gone: bool) -> None:
        if not acked:
            self.get_logger().warn('not every command was acknowledged')
        self.get_logger().info(f'answered {self._cycles} samples; final input 0')


def main(args: list[str] | None = None) -> int:
    return run_node(CraneExcitationNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
