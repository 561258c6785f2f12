"""``force_excitation``: valve-current excitation of a force actuator for identification.

Answers every ``actuator_state`` sample (hydraulic_interfaces/ActuatorState) with one
``valve_command`` in A (``sensor_sequence`` = the sample's, so a lockstep plant steps on)::

    i = Kp (F0 - F) + Ki int (F0 - F) dt + e(t),   t = sample time - first sample time

a weak PI force loop holding the working force ``F0`` plus a multisine or PRBS ``e(t)``
(:mod:`hydraulic_identification.core.force_excitation`): the hold loop alone for
``settle_s``, then the excitation for ``duration_s``, then 0 A; with ``exit_when_done`` the
node exits (code 0) after answering the first sample past the end with 0. Every command is
clamped to ``current_limit_a``; a non-finite force is answered with 0 A. To make the
hydraulic capacitance (and with it kq and ct) identifiable, move the rod meanwhile (plant_sim's
``disturbance_*`` parameters; on a rig, the load) - see docs/hydraulic_identification.md.

Inputs as every controller (:mod:`hydraulic_common.controller_node`): nothing before the
first fresh sample; future or stale samples are rejected; no fresh sample for
``sensor_timeout_s`` -> one 0 A command, ``stale_sensor``, then nothing. A sibling of
``crane_excitation`` (the crane's, normalised input on ``CraneJointMeasurement``) rather than a mode
of it: sample type, unit and law all differ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Mapping

from hydraulic_common.core.controller_guard import GuardConfig, InputRejected
from hydraulic_common.controller_node import ControllerNode, Cycle
from hydraulic_common.diagnostics import diagnostics_parameter_rows
from hydraulic_common.output_readers import reader_wait_parameter_rows
from hydraulic_common.guarded_controller import guard_config, guard_parameter_rows
from hydraulic_common.node_runtime import run_node
from hydraulic_common.parameters import ParameterSpec, ParameterTable
from hydraulic_interfaces.msg import ActuatorState

from hydraulic_identification.core.force_excitation import (SIGNALS, ForceExcitationConfig,
                                                            ForceExcitationSignal)

__all__ = ['FORCE_EXCITATION_PARAMETERS', 'ForceExcitationNode', 'main']

_ACK_TIMEOUT_S = 5.0  # wall time to let the readers (a recorder) take every command [s]
_DEFAULTS = ForceExcitationConfig()

FORCE_EXCITATION_PARAMETERS = ParameterTable([
    ParameterSpec('signal', _DEFAULTS.signal, 'Excitation signal.', choices=SIGNALS),
    ParameterSpec('working_force_n', _DEFAULTS.working_force_n,
                  'Working force the hold loop keeps (the linearisation point).', 'N',
                  0.0, 1e6),
    ParameterSpec('hold_gain_a_per_n', _DEFAULTS.hold_gain_a_per_n,
                  'Proportional gain of the hold loop (default: the paper\'s 3.5e-4 V/N over '
                  '470 ohm).', 'A/N', 0.0, 1e-3),
    ParameterSpec('hold_integral_gain_a_per_n_s', _DEFAULTS.hold_integral_gain_a_per_n_s,
                  'Integral gain of the hold loop (the mean force becomes the working force).',
                  'A/(N s)', 0.0, 1.0),
    ParameterSpec('amplitude_a', _DEFAULTS.amplitude_a,
                  'Peak of the excitation current (keep the force swing well inside the '
                  'supply pressure: the model is linear about the working point).', 'A',
                  0.0, 1.0),
    ParameterSpec('band_low_hz', _DEFAULTS.band_low_hz,
                  'Lowest tone (multisine: also the frequency resolution and the inverse '
                  'period).', 'Hz', 0.01, 1000.0),
    ParameterSpec('band_high_hz', _DEFAULTS.band_high_hz,
                  'Highest tone (multisine) or half the switching rate (PRBS); cover the '
                  'valve lags (paper: 1 / (2 pi T2) = 133 Hz).', 'Hz', 0.1, 5000.0),
    ParameterSpec('tones', _DEFAULTS.tones, 'Multisine tones, log-spaced in the band.', '',
                  1, 1000),
    ParameterSpec('settle_s', _DEFAULTS.settle_s,
                  'Hold loop alone from the first sample before the excitation starts.', 's',
                  0.0, 1e4),
    ParameterSpec('duration_s', _DEFAULTS.duration_s, 'Excitation time; then 0 A.', 's',
                  0.0, 1e6),
    ParameterSpec('seed', _DEFAULTS.seed, 'Seed of the PRBS.', '', 0, 2 ** 31 - 1),
    ParameterSpec('current_limit_a', _DEFAULTS.current_limit_a, 'Largest valve current '
                  'commanded.', 'A', 1e-6, 1.0),
    ParameterSpec('exit_when_done', True,
                  'Exit (code 0) after the first sample past the end has been answered with 0.',
                  read_only=True),
] + guard_parameter_rows() + diagnostics_parameter_rows()
    + reader_wait_parameter_rows())


@dataclass(frozen=True)
class ForceExcitationNodeConfig:
    excitation: ForceExcitationConfig
    exit_when_done: bool
    guard: GuardConfig


class ForceExcitationNode(ControllerNode):
    parameters = FORCE_EXCITATION_PARAMETERS
    sample_type, sample_topic = ActuatorState, 'actuator_state'
    has_reference = False
    cycle_status = False              # ~/status: only the guard's waiting / stale messages
    shutdown_ack_timeout_s = _ACK_TIMEOUT_S

    def __init__(self, **kwargs) -> None:
        super().__init__('force_excitation', **kwargs)

    @staticmethod
    def build_config(values: Mapping[str, Any]) -> ForceExcitationNodeConfig:
        excitation = ForceExcitationConfig(**{
            item.name: values[item.name] for item in fields(ForceExcitationConfig)})
        return ForceExcitationNodeConfig(excitation, bool(values['exit_when_done']),
                                         guard_config(values))

    def on_configure(self, config: ForceExcitationNodeConfig) -> None:
        self._start_s: float | None = None
        self._last_s: float | None = None
        self._done = False
        self._signal = ForceExcitationSignal(config.excitation)
        e = config.excitation
        self.get_logger().info(
            f'force excitation: {e.signal} of {e.amplitude_a * 1e3:g} mA peak, '
            f'{e.band_low_hz:g}-{e.band_high_hz:g} Hz, about {e.working_force_n:g} N, from '
            f'{e.settle_s:g} s for {e.duration_s:g} s')

    def on_reconfigure(self, config, previous, changed) -> None:
        # A new signal from the next sample on, on the same time line (the integral kept).
        integral = self._signal.integral_a
        self._signal = ForceExcitationSignal(config.excitation)
        self._signal.integral_a = integral

    def strategy(self) -> str:
        return 'force_excitation'

    def command_limit(self) -> float:
        return self._config.excitation.current_limit_a

    def compute(self, sample: ActuatorState, stamp_s: float) -> Cycle:
        if not math.isfinite(sample.force):
            raise InputRejected('non_finite', f'non-finite force {sample.force}: commanding 0 A')
        if self._start_s is None:
            self._start_s = stamp_s
        t_s = stamp_s - self._start_s
        period_s = 0.0 if self._last_s is None else max(0.0, stamp_s - self._last_s)
        self._last_s = stamp_s
        current = self._signal.command(t_s, sample.force, period_s)
        if t_s >= self._config.excitation.end_s and not self._done:
            self._done = True
            self.get_logger().info(f'force excitation finished at t = {t_s:g} s; 0 A')
            if self._config.exit_when_done:
                self.finish(0)
        return Cycle((current,))

    def on_stop(self, acked: bool, plant_gone: bool) -> None:
        if not acked:
            self.get_logger().warn('not every command was acknowledged')
        self.get_logger().info(f'answered {self._cycles} samples; final command 0 A')


def main(args: list[str] | None = None) -> int:
    return run_node(ForceExcitationNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
