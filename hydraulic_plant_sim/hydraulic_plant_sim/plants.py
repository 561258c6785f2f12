"""The plant models the simulator can run, each with its parameters, topic and message.

A :class:`PlantAdapter` ties one ROS-free core model to ROS: its rows of the node's parameter
table, how those values become the model's config, and how a measurement fills the message.
Adding a plant model means adding one adapter to :data:`PLANTS`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable, Mapping

from hydraulic_common.core.conrad_jensen import ConradJensenParameters
from hydraulic_common.parameters import ParameterSpec
from hydraulic_interfaces.msg import (ActuatorState, ForceSensorState, PlatformPoseEstimate,
                                      StewartSensors)

from hydraulic_plant_sim import pwm_force_sensor_adapter as _pwm
from hydraulic_plant_sim.core.force_actuator import ForceActuatorConfig, ForceActuatorModel
from hydraulic_plant_sim.core.stewart_platform import StewartPlatformModel
from hydraulic_plant_sim.stewart_plant import (STEWART_PLATFORM_PARAMETERS, fill_ground_truth,
                                              fill_stewart_sensors, stewart_platform_config)
from hydraulic_plant_sim.core.pwm_force_sensor import PwmForceSensorModel

__all__ = ['ExtraOutput', 'PlantAdapter', 'PLANTS']


@dataclass(frozen=True)
class ExtraOutput:
    """A further per-sample topic of a plant (e.g. ground truth used only for evaluation)."""

    topic: str
    message_type: type
    fill: Callable[[Any, Any], None]                   # (message, measurement) -> None


@dataclass(frozen=True)
class PlantAdapter:
    """How plant_sim runs one core model.

    The model must offer ``step(current_a, dt_s)`` (``current_a``: a float for one valve, a
    tuple of floats for several; in A, already sanitised and clamped), ``measurement()``,
    ``reconfigure(config)`` (keep the state, take new parameters) and may be given any
    parameters it declares in ``parameters``; seeds of random sources belong there too.
    Its measurement carries ``limits_active`` (a :mod:`hydraulic_plant_sim.core.limits`
    bitmask, or one per actuator) and the model a ``limit_counter``
    (:class:`~hydraulic_plant_sim.core.limits.LimitCounter`): plant_sim logs active limits
    from them, and ``fill_state`` copies the mask into the message.
    """

    name: str
    description: str
    parameters: tuple[ParameterSpec, ...]
    build_config: Callable[[Mapping[str, Any]], Any]   # parameter values -> model config
    make_model: Callable[[Any], Any]                   # config -> model
    valve_count: int
    rated_current_a: Callable[[Any], float]            # config -> rated current [A]
    state_topic: str
    state_type: type
    fill_state: Callable[[Any, Any], None]             # (message, measurement) -> None
    extra_outputs: tuple[ExtraOutput, ...] = ()


# --- force_actuator: Conrad & Jensen (1987) -----------------------------------------------

_CJ = ConradJensenParameters()
_FA = ForceActuatorConfig()

FORCE_ACTUATOR_PARAMETERS = (
    ParameterSpec('supply_pressure_pa', _CJ.supply_pressure_pa,
                  'Supply pressure (paper working point: 70 bar; the model is set up around the '
                  '500 N working point, which needs more than 25.5 bar).', 'Pa', 30e5, 400e5),
    ParameterSpec('viscous_friction_n_s_per_m', _CJ.viscous_friction_n_s_per_m,
                  'Viscous friction of piston and seals (not given by the paper: our choice).',
                  'N s/m', 0.0, 1e5),
    ParameterSpec('transport_delay_s', _CJ.transport_delay_s,
                  'Delay of the fluid channels between valve and cylinder.', 's', 0.0, 0.01),
    ParameterSpec('disturbance_enabled', False,
                  'Move the rod by v(t) = amplitude sin(2 pi f (t - start)) from start on.'),
    ParameterSpec('disturbance_amplitude_m', 0.03, 'Amplitude of the rod-position disturbance.',
                  'm', 0.0, 0.1),
    ParameterSpec('disturbance_frequency_hz', 1.0, 'Frequency of the rod-position disturbance.',
                  'Hz', 0.0, 50.0),
    ParameterSpec('disturbance_start_s', 0.0,
                  'Simulated time at which the disturbance starts.', 's', 0.0, 1e6),
    ParameterSpec('disturbance_ramp_velocity_m_s', 0.0,
                  'Constant rod velocity added to the disturbance (a constant load offset on '
                  'the force loop).', 'm/s', -0.1, 0.1),
    ParameterSpec('max_substep_s', 1e-4,
                  'Largest internal integration step (convergence-tested at 1e-4 s).', 's',
                  1e-6, 1e-3),
    ParameterSpec('relief_pressure_ratio', _FA.relief_pressure_ratio,
                  'Relief valves of the chambers: cracking pressure / supply pressure (1: no '
                  'chamber exceeds supply; the floor is 0 Pa, tank, by anti-cavitation check '
                  'valves).', '', 1.0, 2.0),
    ParameterSpec('half_stroke_m', _FA.half_stroke_m,
                  'End stops at +-this from mid stroke (not in the paper: our choice); at a stop '
                  'the piston rests and the load cell sees the stop\'s spring-damper reaction.',
                  'm', 0.01, 0.25),
)


def _force_actuator_config(values: Mapping[str, Any]) -> ForceActuatorConfig:
    params = dataclasses.replace(
        _CJ,
        supply_pressure_pa=float(values['supply_pressure_pa']),
        viscous_friction_n_s_per_m=float(values['viscous_friction_n_s_per_m']),
        transport_delay_s=float(values['transport_delay_s']))
    return ForceActuatorConfig(
        params=params,
        max_substep_s=float(values['max_substep_s']),
        disturbance_enabled=bool(values['disturbance_enabled']),
        disturbance_amplitude_m=float(values['disturbance_amplitude_m']),
        disturbance_frequency_hz=float(values['disturbance_frequency_hz']),
        disturbance_start_s=float(values['disturbance_start_s']),
        disturbance_ramp_velocity_m_s=float(values['disturbance_ramp_velocity_m_s']),
        relief_pressure_ratio=float(values['relief_pressure_ratio']),
        half_stroke_m=float(values['half_stroke_m']))


def _fill_actuator_state(message: ActuatorState, measurement) -> None:
    message.position = measurement.position_m
    message.velocity = measurement.velocity_m_s
    message.pressure_a = measurement.pressure_a_pa
    message.pressure_b = measurement.pressure_b_pa
    message.force = measurement.force_n
    message.valve_current = measurement.valve_current_a
    message.limits_active = measurement.limits_active


PLANTS: dict[str, PlantAdapter] = {
    'force_actuator': PlantAdapter(
        name='force_actuator',
        description='Conrad & Jensen (1987) servovalve + cylinder pushing on a load; the '
                    'environment moves the rod.',
        parameters=FORCE_ACTUATOR_PARAMETERS,
        build_config=_force_actuator_config,
        make_model=ForceActuatorModel,
        valve_count=1,
        rated_current_a=lambda config: config.params.rated_current_a,
        state_topic='actuator_state',
        state_type=ActuatorState,
        fill_state=_fill_actuator_state,
    ),
    'stewart_platform': PlantAdapter(
        name='stewart_platform',
        description='Hydraulic Stewart platform (thesis ch. 4): six valve-driven single-rod '
                    'cylinders, rigid platform; ground truth on stewart_ground_truth.',
        parameters=STEWART_PLATFORM_PARAMETERS,
        build_config=stewart_platform_config,
        make_model=StewartPlatformModel,
        valve_count=6,
        rated_current_a=lambda config: config.actuator.rated_current_a,
        state_topic='stewart_sensors',
        state_type=StewartSensors,
        fill_state=fill_stewart_sensors,
        extra_outputs=(ExtraOutput('stewart_ground_truth', PlatformPoseEstimate,
                                   fill_ground_truth),),
    ),
    'pwm_force_sensor': PlantAdapter(
        name='pwm_force_sensor',
        description='Yaman (2024) spring-and-LVDT force sensor between a PWM-driven controlled '
                    'piston and a disturbance piston.',
        parameters=_pwm.PARAMETERS,
        build_config=_pwm.build_config,
        make_model=PwmForceSensorModel,
        valve_count=1,
        rated_current_a=lambda config: config.params.rated_current_a,
        state_topic='force_sensor_state',
        state_type=ForceSensorState,
        fill_state=_pwm.fill_state,
    ),
}

# --- crane_joint: loader-crane joint (minimal-model paper); defined in its own module, which
# imports PlantAdapter from here, so it is registered after the classes above exist.
from hydraulic_plant_sim.crane_joint_adapter import CRANE_JOINT_PLANT  # noqa: E402

PLANTS[CRANE_JOINT_PLANT.name] = CRANE_JOINT_PLANT
