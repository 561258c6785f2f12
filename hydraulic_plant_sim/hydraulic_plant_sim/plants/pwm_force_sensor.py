"""plant_sim adapter of the ``pwm_force_sensor`` model (Yaman 2024): parameters, config and
the ``force_sensor_state`` message (hydraulic_interfaces/ForceSensorState).

Beside it, ``wrench`` (geometry_msgs/WrenchStamped, frame ``force_sensor``): the spring force
``ForceSensorState.force`` (spring rate x measured deflection) as ``force.x`` [N]; the other
components 0.

Parameter names are unique across models (plant_sim's table lists every model's rows).
"""

from __future__ import annotations

import dataclasses
from operator import attrgetter
from typing import Any, Mapping

from hydraulic_common.core.topics import FORCE_SENSOR_STATE
from hydraulic_models.yaman import YamanParameters
from hydraulic_common.parameters import ParameterSpec
from hydraulic_interfaces.msg import ForceSensorState

from hydraulic_plant_sim.core.pwm import PWM_MODES, PwmConfig
from hydraulic_plant_sim.core.pwm_force_sensor import (PwmForceSensorConfig,
                                                       PwmForceSensorMeasurement,
                                                       PwmForceSensorModel)
from hydraulic_plant_sim.plants.adapter import PlantAdapter
from hydraulic_plant_sim.plants.standard import wrench_output

__all__ = ['PARAMETERS', 'PLANT', 'build_config', 'fill_state']

_Y = YamanParameters()
_DEFAULTS = PwmForceSensorConfig()

PARAMETERS = (
    ParameterSpec('pwm_enabled', True,
                  'pwm_force_sensor: drive the valve coil with the PWM pulse train (false: the '
                  'mean current itself, an analog amplifier).'),
    ParameterSpec('pwm_frequency_hz', 200.0,
                  'pwm_force_sensor: PWM carrier (pulse) frequency; a change starts a new '
                  'period at once.', 'Hz', 1.0, 2000.0),
    ParameterSpec('pwm_mode', 'two_level',
                  'pwm_force_sensor: two_level (the paper: +-H/2) or three_level (beyond the '
                  'paper: one pulse of +-H/2 per period, 0 A for the rest).',
                  choices=PWM_MODES),
    ParameterSpec('pwm_amplitude_a', _Y.rated_current_a,
                  'pwm_force_sensor: half pulse height H/2 (coil switches between +-this; '
                  'default the rated current, so the full duty range spans +-rated).', 'A',
                  1e-5, 0.1),
    ParameterSpec('spring_rate_n_per_m', _Y.spring_rate_n_per_m,
                  'pwm_force_sensor: spring rate (1 kgf/mm, Fig. 5; 0 decouples the pistons, '
                  'Table 1 K3 = 0).', 'N/m', 0.0, 1e7),
    ParameterSpec('lvdt_resolution_m', _Y.lvdt_resolution_m,
                  'pwm_force_sensor: deflection per LVDT count (12 bits over +-10 V at '
                  '2.5 V/cm; 0 = no quantisation).', 'm', 0.0, 1e-3),
    ParameterSpec('disturbance_piston_enabled', False,
                  'pwm_force_sensor: disturbance piston follows r = amplitude sin(2 pi f '
                  '(t - start)) from start on (else holds 0).'),
    ParameterSpec('disturbance_piston_amplitude_m', _DEFAULTS.disturbance_amplitude_m,
                  'pwm_force_sensor: amplitude of the disturbance piston reference.', 'm',
                  0.0, 0.03),
    ParameterSpec('disturbance_piston_frequency_hz', 1.0,
                  'pwm_force_sensor: frequency of the disturbance piston reference.', 'Hz',
                  0.0, 1000.0),
    ParameterSpec('disturbance_piston_start_s', 0.0,
                  'pwm_force_sensor: simulated time at which the disturbance starts.', 's',
                  0.0, 1e6),
    ParameterSpec('disturbance_piston_gain_a_per_m', _DEFAULTS.disturbance_gain_a_per_m,
                  'pwm_force_sensor: disturbance position loop gain (default: 200 1/s loop '
                  'bandwidth; plus velocity feed-forward).', 'A/m', 0.0, 1e4),
    ParameterSpec('pwm_cylinder_stroke_m', _DEFAULTS.cylinder_stroke_m,
                  'pwm_force_sensor: stroke of each cylinder (71.2 mm, the source\'s cylinder '
                  'data; position 0 at mid stroke, end stops at +-half of it).', 'm', 1e-3, 1.0),
    ParameterSpec('pwm_flow_saturation_current_a', _DEFAULTS.flow_saturation_current_a,
                  'pwm_force_sensor: spool position (as equivalent current) of full opening, '
                  'beyond which the flow saturates (the source: 13.6 mA).', 'A', 1e-4, 0.1),
    ParameterSpec('pwm_single_rod_areas', False,
                  'pwm_force_sensor: model the single-rod cylinders (445 / 318 mm^2 piston / '
                  'annulus side, two chamber pressures) instead of Table 1\'s one 269 mm^2 '
                  'area.', read_only=True),
)


def build_config(values: Mapping[str, Any]) -> PwmForceSensorConfig:
    params = dataclasses.replace(_Y, spring_rate_n_per_m=float(values['spring_rate_n_per_m']))
    return PwmForceSensorConfig(
        params=params,
        pwm=PwmConfig(enabled=bool(values['pwm_enabled']),
                      frequency_hz=float(values['pwm_frequency_hz']),
                      amplitude_a=float(values['pwm_amplitude_a']),
                      mode=str(values['pwm_mode'])),
        lvdt_resolution_m=float(values['lvdt_resolution_m']),
        disturbance_enabled=bool(values['disturbance_piston_enabled']),
        disturbance_amplitude_m=float(values['disturbance_piston_amplitude_m']),
        disturbance_frequency_hz=float(values['disturbance_piston_frequency_hz']),
        disturbance_start_s=float(values['disturbance_piston_start_s']),
        disturbance_gain_a_per_m=float(values['disturbance_piston_gain_a_per_m']),
        cylinder_stroke_m=float(values['pwm_cylinder_stroke_m']),
        flow_saturation_current_a=float(values['pwm_flow_saturation_current_a']),
        single_rod_areas=bool(values['pwm_single_rod_areas']))


def fill_state(message: ForceSensorState, measurement: PwmForceSensorMeasurement) -> None:
    message.deflection = measurement.deflection_m
    message.force = measurement.force_n
    message.control_position = measurement.control_position_m
    message.disturbance_position = measurement.disturbance_position_m
    message.valve_current = measurement.valve_current_a
    message.valve_current_mean = measurement.valve_current_mean_a
    message.limits_active = measurement.limits_active


PLANT = PlantAdapter(
    name='pwm_force_sensor',
    description='Yaman (2024) spring-and-LVDT force sensor between a PWM-driven controlled '
                'piston and a disturbance piston.',
    parameters=PARAMETERS,
    build_config=build_config,
    make_model=PwmForceSensorModel,
    valve_count=1,
    rated_current_a=lambda config: config.params.rated_current_a,
    state_topic=FORCE_SENSOR_STATE,
    state_type=ForceSensorState,
    fill_state=fill_state,
    extra_outputs=(wrench_output('force_sensor', attrgetter('force_n')),),
)
