"""plant_sim adapter of the ``force_actuator`` model (Conrad & Jensen 1987): parameters,
config and the ``actuator_state`` message (hydraulic_interfaces/ActuatorState).

Beside it, ``wrench`` (geometry_msgs/WrenchStamped, frame ``rod``): the load cell's rod force
``ActuatorState.force`` as ``force.x`` [N], x along the cylinder axis with the sign of
``ActuatorState.position``; the other components 0.
"""

from __future__ import annotations

import dataclasses
from operator import attrgetter
from typing import Any, Mapping

from hydraulic_common.core.topics import ACTUATOR_STATE
from hydraulic_common.parameters import ParameterSpec
from hydraulic_interfaces.msg import ActuatorState
from hydraulic_models.conrad_jensen import ConradJensenParameters

from hydraulic_plant_sim.core.force_actuator import ForceActuatorConfig, ForceActuatorModel
from hydraulic_plant_sim.plants.adapter import PlantAdapter
from hydraulic_plant_sim.plants.standard import wrench_output

__all__ = ['PARAMETERS', 'PLANT', 'build_config', 'fill_state']

_CJ = ConradJensenParameters()
_FA = ForceActuatorConfig()
#: ConradJensenParameters fields that are plant_sim parameters of the same name.
_PAPER_CONSTANT_OPTIONS = ('valve_time_constant_1_s', 'valve_time_constant_2_s',
                           'flow_gain_coefficient', 'total_leakage_m3_per_s_pa',
                           'bulk_modulus_pa', 'pressure_time_constant_s', 'piston_area_m2',
                           'moving_mass_kg')

PARAMETERS = (
    ParameterSpec('supply_pressure_pa', _CJ.supply_pressure_pa,
                  'Supply pressure (paper working point: 70 bar; the model is set up around the '
                  '500 N working point, which needs more than 25.5 bar).', 'Pa', 30e5, 400e5),
    ParameterSpec('viscous_friction_n_s_per_m', _CJ.viscous_friction_n_s_per_m,
                  'Viscous friction of piston and seals (not given by the paper: our choice).',
                  'N s/m', 0.0, 1e5),
    ParameterSpec('transport_delay_s', _CJ.transport_delay_s,
                  'Delay of the fluid channels between valve and cylinder.', 's', 0.0, 0.01),
    # The paper's constants as options (defaults: the paper's), e.g. for a plant that differs
    # from the one the controller was designed for (the identification scenario).
    ParameterSpec('valve_time_constant_1_s', _CJ.valve_time_constant_1_s,
                  'First servovalve time constant T1 (paper: 5.7 ms).', 's', 1e-5, 1.0),
    ParameterSpec('valve_time_constant_2_s', _CJ.valve_time_constant_2_s,
                  'Second servovalve time constant T2 (paper: 1.2 ms).', 's', 1e-5, 1.0),
    ParameterSpec('flow_gain_coefficient', _CJ.flow_gain_coefficient,
                  'Servovalve flow gain coefficient, kq = coeff sqrt(ps - pm) (paper: 2.79e-5).',
                  '(m^3/s)/(A Pa^0.5)', 1e-8, 1e-2),
    ParameterSpec('total_leakage_m3_per_s_pa', _CJ.total_leakage_m3_per_s_pa,
                  'Total leakage ct incl. the valve\'s kqp at the working point (paper: 3.5e-12).',
                  '(m^3/s)/Pa', 1e-15, 1e-9),
    ParameterSpec('bulk_modulus_pa', _CJ.bulk_modulus_pa,
                  'Effective bulk modulus beta (paper: 7e8 Pa).', 'Pa', 1e7, 1e10),
    ParameterSpec('pressure_time_constant_s', _CJ.pressure_time_constant_s,
                  'Pressure time constant T3 = Vt / (4 beta ct), which fixes the oil volume Vt '
                  '(paper: 11.2 ms).', 's', 1e-4, 1.0),
    ParameterSpec('piston_area_m2', _CJ.piston_area_m2, 'Effective piston area a.', 'm^2',
                  1e-6, 1e-1),
    ParameterSpec('moving_mass_kg', _CJ.moving_mass_kg, 'Mass of piston and rods m.', 'kg',
                  1e-3, 1e4),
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


def build_config(values: Mapping[str, Any]) -> ForceActuatorConfig:
    params = dataclasses.replace(
        _CJ,
        supply_pressure_pa=float(values['supply_pressure_pa']),
        **{name: float(values[name]) for name in _PAPER_CONSTANT_OPTIONS},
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


def fill_state(message: ActuatorState, measurement) -> None:
    message.position = measurement.position_m
    message.velocity = measurement.velocity_m_s
    message.pressure_a = measurement.pressure_a_pa
    message.pressure_b = measurement.pressure_b_pa
    message.force = measurement.force_n
    message.valve_current = measurement.valve_current_a
    message.limits_active = measurement.limits_active


PLANT = PlantAdapter(
    name='force_actuator',
    description='Conrad & Jensen (1987) servovalve + cylinder pushing on a load; the '
                'environment moves the rod.',
    parameters=PARAMETERS,
    build_config=build_config,
    make_model=ForceActuatorModel,
    valve_count=1,
    rated_current_a=lambda config: config.params.rated_current_a,
    state_topic=ACTUATOR_STATE,
    state_type=ActuatorState,
    fill_state=fill_state,
    extra_outputs=(wrench_output('rod', attrgetter('force_n')),),
)
