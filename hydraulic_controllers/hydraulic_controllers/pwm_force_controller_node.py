"""``pwm_force_controller``: position-based force control of the Yaman spring force sensor.

Subscribes ``force_sensor_state`` (hydraulic_interfaces/ForceSensorState, from plant_sim's
``pwm_force_sensor`` model) and ``~/reference`` (Reference: ``value[0]`` in N with
``feedback = deflection``, in m with ``feedback = piston_position``); publishes one
``valve_command`` (the *mean* current; the plant's PWM drive makes the pulses) and one
``~/status`` per sample.

The control law (:mod:`hydraulic_controllers.core.pwm_force_control`) runs at
``control_rate_hz`` (default 400, the paper's PKON; 1000 for every 1 kHz sample). Between its
own instants the node re-sends the held current, answering every sample, so the lockstep plant
never waits and the recorded command stream has one entry per sample. ``~/status``'s ``state``
is ``running`` at a control instant, ``holding`` between instants, ``invalid_sensor`` on a
non-finite reading (0 A). Every parameter can be changed at runtime; a change takes effect
at the next sample, whole.

Inputs as every controller (:mod:`hydraulic_common.controller_node`): nothing commanded
before the first fresh sample; samples stamped in the future or older than
``sensor_timeout_s`` rejected, not answered; no fresh sample for ``sensor_timeout_s`` -> one
0 A command, ``stale_sensor``; the first fresh sample after that restarts the law from 0 A
(integral and schedule reset, as at start-up). A ``~/reference`` older than
``reference_timeout_s`` is held (``stale_reference``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from hydraulic_common.diagnostics import diagnostics_parameter_rows
from hydraulic_common.output_readers import reader_wait_parameter_rows
from hydraulic_common.core.controller_guard import (RUNNING, STALE_REFERENCE, GuardConfig,
                                                    InputRejected)
from hydraulic_common.controller_node import ControllerNode, Cycle
from hydraulic_common.guarded_controller import (REFERENCE_TIMEOUT_ROW, guard_config,
                                                 guard_parameter_rows)
from hydraulic_common.node_runtime import run_node
from hydraulic_common.parameters import ParameterSpec, ParameterTable
from hydraulic_models.yaman import YamanParameters, identified_amplifier_gain_a_per_v
from hydraulic_interfaces.msg import ControllerStatus, ForceSensorState, Reference

from hydraulic_controllers.core.pwm_force_control import (FEEDBACKS, STRATEGIES,
                                                          PwmForceControlConfig,
                                                          PwmForceController)

__all__ = ['PwmForceControllerNode', 'PWM_FORCE_CONTROLLER_PARAMETERS', 'main']

_Y = YamanParameters()

PWM_FORCE_CONTROLLER_PARAMETERS = ParameterTable([
    ParameterSpec('strategy', 'proportional',
                  'Control law: the paper\'s P, or PI with anti-windup (beyond the paper).',
                  choices=STRATEGIES),
    ParameterSpec('feedback', 'deflection',
                  'Fed-back signal: spring deflection (force control) or controlled piston '
                  'position (servovalve-piston step, Fig. 12).', choices=FEEDBACKS),
    ParameterSpec('reference_force_n', 0.0,
                  'Force set point, feedback = deflection (a ~/reference message overrides it '
                  'until set again; kgf = N / 9.80665).', 'N', -400.0, 400.0),
    ParameterSpec('reference_position_m', 0.0,
                  'Piston position set point, feedback = piston_position (a ~/reference '
                  'message overrides it until set again).', 'm', -0.04, 0.04),
    ParameterSpec('proportional_gain', _Y.proportional_gain,
                  'Kp of PKON, sensor volts to amplifier volts (paper: 20).', 'V/V', 0.0, 1e3),
    ParameterSpec('integral_time_s', 0.1, 'Integral time Ti of strategy pi.', 's', 1e-4, 1e3),
    ParameterSpec('amplifier_gain_a_per_v', identified_amplifier_gain_a_per_v(),
                  'Servo amplifier gain (not given by the paper: identified from its 0.07 s '
                  'piston time constant at Kp = 20).', 'A/V', 1e-7, 1.0),
    ParameterSpec('lvdt_gain_v_per_m', _Y.lvdt_gain_v_per_m,
                  'Deflection LVDT gain (HBM W20: 2.5 V/cm).', 'V/m', 1e-3, 1e5),
    ParameterSpec('position_transducer_gain_v_per_m', _Y.position_transducer_gain_v_per_m,
                  'Piston position transducer gain (DCDT: 1.716 V/inch).', 'V/m', 1e-3, 1e5),
    ParameterSpec('spring_rate_n_per_m', _Y.spring_rate_n_per_m,
                  'Spring rate turning the force reference into a deflection reference '
                  '(1 kgf/mm).', 'N/m', 1.0, 1e7),
    ParameterSpec('current_limit_a', _Y.rated_current_a,
                  'Largest mean valve current commanded (rated current).', 'A', 1e-6, 0.1),
    ParameterSpec('control_rate_hz', _Y.control_rate_hz,
                  'Rate of the control law (paper: about 400 samples/s; at or above the '
                  'sensor rate every sample is an instant).', 'Hz', 1.0, 10000.0),
    ParameterSpec('disturbance_feedforward', False,
                  'Add -(dy_d/dt)/(Kh/A) from the measured disturbance piston position '
                  '(beyond the paper).'),
    ParameterSpec('valve_speed_gain_m_per_s_a', _Y.piston_speed_per_current_m_s_a,
                  'Piston speed per valve current Kh/A, for the feed-forward.', 'm/(s A)',
                  1e-3, 1e4),
    REFERENCE_TIMEOUT_ROW,
] + guard_parameter_rows() + diagnostics_parameter_rows()
    + reader_wait_parameter_rows())


@dataclass(frozen=True)
class PwmForceControllerConfig:
    reference_force_n: float
    reference_position_m: float
    law: PwmForceControlConfig
    reference_timeout_s: float
    guard: GuardConfig


class PwmForceControllerNode(ControllerNode):
    parameters = PWM_FORCE_CONTROLLER_PARAMETERS
    sample_type, sample_topic = ForceSensorState, 'force_sensor_state'

    def __init__(self, **kwargs) -> None:
        super().__init__('pwm_force_controller', **kwargs)

    @staticmethod
    def build_config(values: Mapping[str, Any]) -> PwmForceControllerConfig:
        law_fields = PwmForceControlConfig.__dataclass_fields__
        return PwmForceControllerConfig(
            reference_force_n=float(values['reference_force_n']),
            reference_position_m=float(values['reference_position_m']),
            law=PwmForceControlConfig(**{name: values[name] for name in law_fields}),
            reference_timeout_s=float(values['reference_timeout_s']),
            guard=guard_config(values))

    @staticmethod
    def _parameter_reference(config: PwmForceControllerConfig) -> float:
        return config.reference_force_n if config.law.feedback == 'deflection' \
            else config.reference_position_m

    def on_configure(self, config: PwmForceControllerConfig) -> None:
        self._controller = PwmForceController(config.law)
        self._reference = self._parameter_reference(config)

    def on_reconfigure(self, config: PwmForceControllerConfig,
                       previous: PwmForceControllerConfig, changed: frozenset[str]) -> None:
        if changed & {'reference_force_n', 'reference_position_m', 'feedback'}:
            self._reference = self._parameter_reference(config)
            self._guard.reference.clear()    # a parameter reference never goes stale
        if 'feedback' in changed:
            self._controller.reset()
        self._controller.config = config.law

    def _on_reference(self, message: Reference) -> None:
        value = self._guard.admit_scalar_reference(message, 'value',
                                                   self._config.reference_timeout_s)
        if value is not None:
            self._reference = value

    def strategy(self) -> str:
        return self._config.law.strategy

    def command_limit(self) -> float:
        return self._config.law.current_limit_a

    def on_resume(self, sample: ForceSensorState, stamp_s: float) -> None:
        self._controller.reset()          # from the 0 A applied during the outage

    def _measured(self, sample: ForceSensorState) -> float:
        return sample.deflection if self._config.law.feedback == 'deflection' \
            else sample.control_position

    def compute(self, sample: ForceSensorState, stamp_s: float) -> Cycle:
        measured = self._measured(sample)
        # Called on a non-finite reading too: at a control instant the law resets itself.
        current, instant = self._controller.update(
            stamp_s, self._reference, measured, sample.disturbance_position)
        if not math.isfinite(measured):
            raise InputRejected('non_finite', f'non-finite {self._config.law.feedback} '
                                              f'{measured}: commanding 0 A')
        if self.reference_stale(stamp_s):
            return Cycle((current,), STALE_REFERENCE)
        return Cycle((current,), RUNNING if instant else 'holding')

    def fill_status(self, status: ControllerStatus, sample: ForceSensorState,
                    cycle: Cycle) -> None:
        law = self._config.law
        measured = self._measured(sample)
        status.reference[0] = self._reference
        # Force units (N) for deflection feedback, position units (m) for piston position.
        status.measured[0] = law.spring_rate_n_per_m * measured \
            if law.feedback == 'deflection' else measured
        status.error[0] = status.reference[0] - status.measured[0]

    def on_stop(self, acked: bool, plant_gone: bool) -> None:
        self.get_logger().info(
            f'answered {self._cycles} samples at {self._controller.control_instants} control '
            f'instants; final command 0 A')


def main(args: list[str] | None = None) -> int:
    return run_node(PwmForceControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
