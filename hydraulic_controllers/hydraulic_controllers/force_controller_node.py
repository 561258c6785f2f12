"""``force_controller``: force control of a hydraulic actuator (Conrad & Jensen, 1987).

Answers every ``actuator_state`` sample with one ``valve_command`` (``sensor_sequence`` = the
sample's ``sequence``, so a lockstep plant knows the answer has arrived) and one ``~/status``.
The force reference is the parameter ``reference_force_n``, or the latest ``~/reference``
message (``value[0]`` in N), whichever was set last.

Strategies (parameter ``strategy``, switchable while running; see
:mod:`hydraulic_controllers.core.conrad_jensen_force`): ``force_feedback``,
``force_feedback_velocity_ff``, ``state_feedback``, ``state_feedback_integral``,
``state_feedback_integral_velocity_ff``. The gains are computed from the paper's linear model
at start-up and whenever a pole, the sample rate or the delay changes; a request whose design
would be invalid or unstable is refused with the reason. The design is published latched on
``~/design`` (hydraulic_interfaces/ForceControllerDesign).

Velocity feed-forward uses the rod velocity of the ``actuator_state`` message (the simulator
publishes the rod velocity as an ideal velocity sensor would).

Inputs (:mod:`hydraulic_common.controller_node`): nothing is commanded before the first
fresh sample (``waiting_for_sensor``); a sample stamped in the future or older than
``sensor_timeout_s`` on the node clock is rejected and not answered; no fresh sample for
``sensor_timeout_s`` -> one 0 A command, ``stale_sensor``, then nothing; the first fresh sample
after that resumes bumpless from the 0 A really applied. A ``~/reference`` older than
``reference_timeout_s`` (sample time) is held and reported as ``stale_reference`` (a force
reference that dropped to 0 could drop a load; the parameter reference never goes stale).
Every command passes :func:`hydraulic_common.core.controller_guard.safe_command`.
"""

from __future__ import annotations

import dataclasses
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
from hydraulic_common.qos import LATCHED_QOS
from hydraulic_models.conrad_jensen import (DESIGN_MODEL_FIELDS, ConradJensenParameters,
                                         linear_state_space)
from hydraulic_interfaces.msg import (ActuatorState, ControllerStatus, ForceControllerDesign,
                                      Reference)

from hydraulic_controllers.core.conrad_jensen_force import (FEEDFORWARD_MODELS, STRATEGIES,
                                                            ConradJensenForceController,
                                                            ForceControlDesign, ForceControlSpec,
                                                            design_force_control)
from hydraulic_controllers.core.force_feedback import ForceFeedbackConfig, paper_gain_in_amperes

__all__ = ['ForceControllerNode', 'FORCE_CONTROLLER_PARAMETERS', 'DESIGN_MODEL_FIELDS',
           'design_model', 'main']

_CJ = ConradJensenParameters()


def design_model(values: Mapping[str, Any]) -> ConradJensenParameters:
    """The design model from the ``model_*`` parameters (the paper's constants otherwise)."""
    return dataclasses.replace(_CJ, **{field: float(values[name])
                                       for name, field in DESIGN_MODEL_FIELDS.items()})


FORCE_CONTROLLER_PARAMETERS = ParameterTable([
    ParameterSpec('strategy', 'force_feedback', 'Control strategy (Conrad & Jensen 1-5).',
                  choices=STRATEGIES),
    ParameterSpec('reference_force_n', 0.0,
                  'Force set point (a ~/reference message overrides it until set again).', 'N',
                  -1e6, 1e6),
    ParameterSpec('proportional_gain_a_per_n', paper_gain_in_amperes(),
                  'Force feedback gain Kp (default: 3.5e-4 V/N over the 470 ohm coil).', 'A/N',
                  0.0, 1e-3),
    ParameterSpec('integral_gain_a_per_n_s', 0.0,
                  'Force feedback integral gain Ki (0: proportional only, as the paper).',
                  'A/(N s)', 0.0, 1.0),
    ParameterSpec('controller_poles_rad_s', [-500.0, -500.0, -500.0],
                  'State-feedback poles, three negative reals (paper: all at -500; faster '
                  'than -800 refused).', 'rad/s'),
    ParameterSpec('costate_pole_rad_s', -500.0, 'Pole of the co-state (integral) mode.',
                  'rad/s', -800.0, -1.0),
    ParameterSpec('observer_poles_rad_s', [-1000.0, -1000.0, -1000.0],
                  'Observer poles, three negative reals (default 2x the controller poles: '
                  'a 1 ms time constant, over 3x the 0.3 ms transport delay).', 'rad/s'),
    ParameterSpec('sample_rate_hz', 1000.0, 'Rate of the sensor samples the design assumes.',
                  'Hz', 10.0, 10000.0),
    ParameterSpec('command_delay_s', 0.001,
                  'Time from a sample to its command acting on the valve (lockstep default: '
                  'one sample); at most one sample period.', 's', 0.0, 0.1),
    ParameterSpec('delay_compensation', True,
                  'Design on the delay-augmented model (false: as if there were no delay).'),
    ParameterSpec('working_force_n', 500.0, 'Working point of the linearised design model.',
                  'N', 1.0, 1e4),
    # The design model (Conrad & Jensen's linear model): the paper's constants by default; an
    # identification (hydraulic_identification's identifier, IdentifyForceModel with apply)
    # pushes its values here, all in one set_parameters_atomically call.
    ParameterSpec('model_valve_time_constant_1_s', _CJ.valve_time_constant_1_s,
                  'Design model: first valve time constant T1 (paper: 5.7 ms).', 's', 1e-5, 1.0),
    ParameterSpec('model_valve_time_constant_2_s', _CJ.valve_time_constant_2_s,
                  'Design model: second valve time constant T2 (paper: 1.2 ms).', 's',
                  1e-5, 1.0),
    ParameterSpec('model_pressure_time_constant_s', _CJ.pressure_time_constant_s,
                  'Design model: pressure time constant T3 = Vt / (4 beta ct) (paper: 11.2 ms).',
                  's', 1e-4, 1.0),
    ParameterSpec('model_total_leakage_m3_per_s_pa', _CJ.total_leakage_m3_per_s_pa,
                  'Design model: total leakage ct incl. kqp (paper: 3.5e-12).', '(m^3/s)/Pa',
                  1e-15, 1e-9),
    ParameterSpec('model_flow_gain_coefficient', _CJ.flow_gain_coefficient,
                  'Design model: flow gain coefficient, kq = coeff sqrt(ps - pm) (paper: '
                  '2.79e-5).', '(m^3/s)/(A Pa^0.5)', 1e-8, 1e-2),
    ParameterSpec('model_piston_area_m2', _CJ.piston_area_m2,
                  'Design model: piston area a (paper: 2.13e-4).', 'm^2', 1e-6, 1e-1),
    ParameterSpec('model_supply_pressure_pa', _CJ.supply_pressure_pa,
                  'Design model: supply pressure ps (paper: 70 bar).', 'Pa', 1e5, 1e8),
    ParameterSpec('feedforward_model', 'linear',
                  'Velocity feed-forward: the paper\'s constant a/kq (kq at the working point, '
                  'or at no load: linear_no_load), or the orifice equation with the measured '
                  'load pressure.', choices=FEEDFORWARD_MODELS),
    ParameterSpec('current_limit_a', 0.02, 'Largest valve current commanded.', 'A', 1e-6, 1.0),
    REFERENCE_TIMEOUT_ROW,
] + guard_parameter_rows() + diagnostics_parameter_rows()
    + reader_wait_parameter_rows())


@dataclass(frozen=True)
class ForceControllerConfig:
    strategy: str
    reference_force_n: float
    feedback: ForceFeedbackConfig
    design: ForceControlDesign
    feedforward_model: str
    reference_timeout_s: float
    guard: GuardConfig


class ForceControllerNode(ControllerNode):
    parameters = FORCE_CONTROLLER_PARAMETERS
    sample_type, sample_topic = ActuatorState, 'actuator_state'

    def __init__(self, **kwargs) -> None:
        super().__init__('force_controller', **kwargs)

    @staticmethod
    def build_config(values: Mapping[str, Any]) -> ForceControllerConfig:
        period_s = 1.0 / float(values['sample_rate_hz'])
        spec = ForceControlSpec(
            controller_poles_rad_s=tuple(values['controller_poles_rad_s']),
            costate_pole_rad_s=float(values['costate_pole_rad_s']),
            observer_poles_rad_s=tuple(values['observer_poles_rad_s']),
            sample_period_s=period_s,
            command_delay_s=float(values['command_delay_s']),
            delay_compensation=bool(values['delay_compensation']),
            working_force_n=float(values['working_force_n']),
            params=design_model(values))
        return ForceControllerConfig(
            strategy=values['strategy'],
            reference_force_n=float(values['reference_force_n']),
            feedback=ForceFeedbackConfig(
                proportional_gain_a_per_n=float(values['proportional_gain_a_per_n']),
                integral_gain_a_per_n_s=float(values['integral_gain_a_per_n_s']),
                current_limit_a=float(values['current_limit_a'])),
            design=design_force_control(spec),
            feedforward_model=values['feedforward_model'],
            reference_timeout_s=float(values['reference_timeout_s']),
            guard=guard_config(values))

    def on_configure(self, config: ForceControllerConfig) -> None:
        self._controller = ConradJensenForceController(config.design, config.strategy,
                                                       config.feedback, config.feedforward_model)
        self._reference_n = config.reference_force_n
        self._design_pub = self.create_noncritical_publisher(ForceControllerDesign, '~/design',
                                                             LATCHED_QOS)
        self._publish_design()

    def on_reconfigure(self, config: ForceControllerConfig, previous: ForceControllerConfig,
                       changed: frozenset[str]) -> None:
        if 'reference_force_n' in changed:  # set, even to its old value: the parameter wins
            self._reference_n = config.reference_force_n
            self._guard.reference.clear()    # ... and a parameter never goes stale
        controller = self._controller
        controller.set_feedforward_model(config.feedforward_model)
        if config.feedback != previous.feedback:
            controller.set_feedback(config.feedback)
        if config.design is not previous.design:
            controller.set_design(config.design)
        if config.strategy != controller.strategy:
            controller.set_strategy(config.strategy)
        self._publish_design()
        self.get_logger().info(f'strategy {config.strategy}; parameters {sorted(changed)} set')

    def _publish_design(self) -> None:
        config = self._config
        design, spec = config.design, config.design.spec
        eigenvalues = design.costate_eigenvalues if 'integral' in config.strategy \
            else design.state_feedback_eigenvalues
        message = ForceControllerDesign(
            strategy=config.strategy, sample_period=spec.sample_period_s,
            command_delay=spec.command_delay_s, delay_compensation=spec.delay_compensation,
            controller_poles=list(spec.controller_poles_rad_s),
            costate_pole=spec.costate_pole_rad_s,
            observer_poles=list(spec.observer_poles_rad_s),
            state_gain=design.state_gain.tolist(), delay_gain=design.delay_gain,
            reference_gain=design.reference_gain,
            costate_state_gain=design.costate_state_gain.tolist(),
            costate_delay_gain=design.costate_delay_gain, costate_gain=design.costate_gain,
            observer_gain=design.observer_gain.tolist(),
            feedforward_gain=design.feedforward_gain,
            feedforward_model=config.feedforward_model,
            proportional_gain=config.feedback.proportional_gain_a_per_n,
            integral_gain=config.feedback.integral_gain_a_per_n_s,
            closed_loop_eigenvalue_magnitudes=sorted(abs(z) for z in eigenvalues),
            model_source='paper' if spec.params == _CJ else 'parameters',
            model_valve_time_constants=[spec.params.valve_time_constant_1_s,
                                        spec.params.valve_time_constant_2_s],
            model_pressure_time_constant=spec.params.pressure_time_constant_s,
            model_total_leakage=spec.params.total_leakage_m3_per_s_pa,
            model_flow_gain=linear_state_space(spec.params,
                                               spec.working_force_n).flow_gain_m3_per_s_a,
            model_piston_area=spec.params.piston_area_m2,
            model_working_force=spec.working_force_n)
        message.header.stamp = self.get_clock().now().to_msg()
        self._design_pub.publish(message)

    def _on_reference(self, message: Reference) -> None:
        value = self._guard.admit_scalar_reference(message, 'value [N]',
                                                   self._config.reference_timeout_s)
        if value is not None:
            self._reference_n = value

    def strategy(self) -> str:
        return self._config.strategy

    def command_limit(self) -> float:
        return self._config.feedback.current_limit_a

    def on_resume(self, sample: ActuatorState, stamp_s: float) -> None:
        self._controller.resume_from_zero(sample.force)

    def compute(self, sample: ActuatorState, stamp_s: float) -> Cycle:
        inputs = (sample.force, sample.velocity, sample.pressure_a - sample.pressure_b)
        if not all(math.isfinite(value) for value in inputs):
            raise InputRejected('non_finite',
                                f'non-finite sensor value in {inputs}: commanding 0 A')
        current = self._controller.update(self._reference_n, *inputs)
        return Cycle((current,), STALE_REFERENCE if self.reference_stale(stamp_s) else RUNNING)

    def fill_status(self, status: ControllerStatus, sample: ActuatorState, cycle: Cycle) -> None:
        status.reference[0] = self._reference_n
        status.measured[0] = sample.force
        status.error[0] = self._reference_n - sample.force

    def on_stop(self, acked: bool, plant_gone: bool) -> None:
        self.get_logger().info(f'answered {self._cycles} samples; final command 0 A')


def main(args: list[str] | None = None) -> int:
    return run_node(ForceControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
