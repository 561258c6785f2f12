"""plant_sim glue of the ``stewart_platform`` model: parameters, config, message filling.

The model's sensors go out as ``stewart_sensors`` (hydraulic_interfaces/StewartSensors); the
true posture as ``stewart_ground_truth`` (PlatformPoseEstimate, ``method = GROUND_TRUTH``),
which only evaluation may use (same stamp as the sensor sample it belongs to); the legs as
``joint_states`` (sensor_msgs/JointState, joints ``leg_1`` .. ``leg_6``: ``position`` the leg
length and ``effort`` the actuator force as ``stewart_sensors`` has them, with their noise;
``velocity`` the model's leg velocity, which has no sensor).
Parameter names carry a ``stewart_`` prefix: plant_sim's documented table lists the rows of
every model, so names must not collide with another model's.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping

from hydraulic_common.core.topics import STEWART_SENSORS
from hydraulic_common.parameters import ParameterSpec
from hydraulic_interfaces.msg import PlatformPoseEstimate, StewartSensors

from hydraulic_common.conversions import fill_pose_estimate

from hydraulic_plant_sim.core.stewart_platform import StewartPlatformConfig, StewartPlatformModel
from hydraulic_plant_sim.plants.adapter import ExtraOutput, PlantAdapter
from hydraulic_plant_sim.plants.standard import copy_into, joint_state_output

__all__ = ['LEG_NAMES', 'PARAMETERS', 'PLANT', 'build_config', 'fill_ground_truth',
           'fill_joint_state', 'fill_state']

_DEFAULT = StewartPlatformConfig()
LEG_NAMES = tuple(f'leg_{leg}' for leg in range(1, 7))

PARAMETERS = (
    ParameterSpec('stewart_supply_pressure_pa', _DEFAULT.actuator.supply_pressure_pa,
                  'Stewart platform: supply pressure Ps (Table 4.1).', 'Pa', 1e6, 3e7),
    ParameterSpec('stewart_dead_volume_m3', _DEFAULT.actuator.dead_volume_m3,
                  'Stewart platform: dead volume added to each chamber (the source\'s V10 = 0 '
                  'is singular; our choice).', 'm^3', 1e-6, 1e-3),
    ParameterSpec('stewart_internal_leakage_m3_per_s_pa',
                  _DEFAULT.actuator.internal_leakage_m3_per_s_pa,
                  'Stewart platform: cross-piston leakage per leg (not in Table 4.1).',
                  '(m^3/s)/Pa', 0.0, 1e-9),
    ParameterSpec('stewart_platform_mass_kg', _DEFAULT.geometry.mass_kg,
                  'Stewart platform: true platform mass (the observer and controller keep '
                  'their own model: set this to simulate a payload they do not know).', 'kg',
                  10.0, 2000.0, read_only=True),
    ParameterSpec('stewart_platform_inertia_kg_m2', list(_DEFAULT.geometry.inertia_kg_m2),
                  'Stewart platform: true principal moments of inertia about the centre of mass'
                  ', platform axes (observer and controller keep their own model).', 'kg m^2',
                  read_only=True),
    ParameterSpec('stewart_platform_radius_m', _DEFAULT.geometry.platform_radius_m,
                  'Stewart platform: true radius of the platform joint circle; the base radius '
                  'follows so that the legs stay l0 long at home (observer and controller keep '
                  'their own geometry).', 'm', 0.05, 0.5, read_only=True),
    ParameterSpec('stewart_base_half_angle_rad', _DEFAULT.geometry.base_half_angle_rad,
                  'Stewart platform: true half azimuth between the two base joints of a pair '
                  '(observer and controller keep their own geometry).', 'rad', 0.0, 1.0,
                  read_only=True),
    ParameterSpec('stewart_servo_gain_m_per_a', _DEFAULT.actuator.servo_gain_m_per_a,
                  'Stewart platform: true spool opening per valve current ka of every valve '
                  '(the controller keeps its own).', 'm/A', 1e-3, 10.0, read_only=True),
    ParameterSpec('stewart_initial_rod_pressure_pa', _DEFAULT.initial_rod_pressure_pa,
                  'Stewart platform: rod-side pressure at the start (cap side holds the '
                  'platform at rest at the fully contracted posture).', 'Pa', 0.0, 6.5e6,
                  read_only=True),
    ParameterSpec('stewart_leg_length_noise_m', 0.0,
                  'Stewart platform: standard deviation of the LVDT noise.', 'm', 0.0, 0.01),
    ParameterSpec('stewart_force_noise_n', 0.0,
                  'Stewart platform: standard deviation of the actuator-force noise.', 'N',
                  0.0, 1000.0),
    ParameterSpec('stewart_pressure_noise_pa', 0.0,
                  'Stewart platform: standard deviation of the chamber-pressure noise.', 'Pa',
                  0.0, 1e6),
    ParameterSpec('stewart_noise_seed', 0, 'Stewart platform: seed of the sensor noise.', '',
                  0, 2**31 - 1, read_only=True),
    ParameterSpec('stewart_relief_pressure_ratio', _DEFAULT.relief_pressure_ratio,
                  'Stewart platform: relief valves of the chambers, cracking pressure / Ps (1: no '
                  'chamber exceeds Ps; the floor is 0 Pa, tank).', '', 1.0, 2.0),
    ParameterSpec('stewart_stroke_m', _DEFAULT.geometry.stroke_m,
                  'Stewart platform: piston stroke of the plant\'s legs, end stops at 0 and '
                  'this (the thesis\' V20 = A2 l0 makes it l0; observer and controller keep '
                  'their own geometry).', 'm', 0.05, 2.0, read_only=True),
    ParameterSpec('stewart_max_substep_s', _DEFAULT.max_substep_s,
                  'Stewart platform: largest internal integration step (halving it moves the '
                  'posture by < 0.3 mm / mrad in a violent random run).', 's', 1e-6, 1e-3),
)


def build_config(values: Mapping[str, Any]) -> StewartPlatformConfig:
    """Parameter values -> :class:`StewartPlatformConfig` (ValueError names the culprit)."""
    actuator = dataclasses.replace(
        _DEFAULT.actuator,
        supply_pressure_pa=float(values['stewart_supply_pressure_pa']),
        dead_volume_m3=float(values['stewart_dead_volume_m3']),
        internal_leakage_m3_per_s_pa=float(values['stewart_internal_leakage_m3_per_s_pa']),
        stroke_m=float(values['stewart_stroke_m']),
        servo_gain_m_per_a=float(values['stewart_servo_gain_m_per_a']))
    inertia = values['stewart_platform_inertia_kg_m2']
    if len(inertia) != 3:
        raise ValueError(f'stewart_platform_inertia_kg_m2 needs 3 principal moments, got '
                         f'{len(inertia)}')
    geometry = dataclasses.replace(
        _DEFAULT.geometry, mass_kg=float(values['stewart_platform_mass_kg']),
        stroke_m=float(values['stewart_stroke_m']),
        inertia_kg_m2=tuple(float(v) for v in inertia),
        platform_radius_m=float(values['stewart_platform_radius_m']),
        base_half_angle_rad=float(values['stewart_base_half_angle_rad']))
    return StewartPlatformConfig(
        geometry=geometry, actuator=actuator,
        max_substep_s=float(values['stewart_max_substep_s']),
        initial_rod_pressure_pa=float(values['stewart_initial_rod_pressure_pa']),
        leg_length_noise_m=float(values['stewart_leg_length_noise_m']),
        force_noise_n=float(values['stewart_force_noise_n']),
        pressure_noise_pa=float(values['stewart_pressure_noise_pa']),
        noise_seed=int(values['stewart_noise_seed']),
        relief_pressure_ratio=float(values['stewart_relief_pressure_ratio']))


def fill_state(message: StewartSensors, measurement) -> None:
    """Sensors only: leg lengths, forces, pressures, applied currents."""
    message.leg_length = measurement.leg_length_m.tolist()
    message.actuator_force = measurement.actuator_force_n.tolist()
    message.valve_current = measurement.valve_current_a.tolist()
    message.pressure_cap = measurement.pressure_cap_pa.tolist()
    message.pressure_rod = measurement.pressure_rod_pa.tolist()
    message.limits_active = list(measurement.limits_active)


def fill_ground_truth(message: PlatformPoseEstimate, measurement) -> None:
    """The true posture (evaluation only)."""
    message.method = PlatformPoseEstimate.METHOD_GROUND_TRUTH
    fill_pose_estimate(message, measurement.posture, measurement.posture_rate,
                       measurement.angular_velocity_rad_s)
    message.valid = True
    message.iterations = 0
    message.residual = 0.0


def fill_joint_state(message, measurement) -> None:
    copy_into(message.position, measurement.leg_length_m)
    copy_into(message.velocity, measurement.leg_velocity_m_s)
    copy_into(message.effort, measurement.actuator_force_n)


PLANT = PlantAdapter(
    name='stewart_platform',
    description='Hydraulic Stewart platform (thesis ch. 4): six valve-driven single-rod '
                'cylinders, rigid platform; ground truth on stewart_ground_truth.',
    parameters=PARAMETERS,
    build_config=build_config,
    make_model=StewartPlatformModel,
    valve_count=6,
    rated_current_a=lambda config: config.actuator.rated_current_a,
    state_topic=STEWART_SENSORS,
    state_type=StewartSensors,
    fill_state=fill_state,
    extra_outputs=(ExtraOutput('stewart_ground_truth', PlatformPoseEstimate, fill_ground_truth),
                   joint_state_output(LEG_NAMES, fill_joint_state)),
)
