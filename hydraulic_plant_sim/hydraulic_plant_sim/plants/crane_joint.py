"""plant_sim adapter of the loader-crane joint (:mod:`hydraulic_plant_sim.core.crane_joint`).

The valve input of this plant is the normalised ``u in [-1, 1]`` of the paper. Its rated
current is 1.0, so a ``ValveCommand`` in ``UNIT_NORMALIZED`` and one in ``UNIT_AMPERE`` mean the
same number: the "current" of this plant *is* the normalised input (no coil is modelled).

Topics: ``crane_joint_measurement`` (hydraulic_interfaces/CraneJointMeasurement) every sample,
with the encoder's own update time in ``stroke_stamp``; ``crane_joint_truth``
(hydraulic_interfaces/ActuatorState, ground truth for evaluation only: ``position`` the
noise-free stroke [m], ``velocity`` [m/s], ``pressure_a`` the load-chamber pressure [Pa],
``force`` the net cylinder force ``A p - F_load`` [N], ``valve_current`` the normalised spool
position [1]); ``joint_states`` (sensor_msgs/JointState, one joint ``crane_cylinder``, the
cylinder as a prismatic joint): the simulated joint as ``crane_joint_truth`` has it, ``position``
the noise-free stroke [m], ``velocity`` [m/s], ``effort`` the net force [N] - the encoder value
(held for 6-12 ms, noisy) has no velocity or force to go with it and stays on
``crane_joint_measurement``.
"""

from __future__ import annotations

from typing import Any, Mapping

from hydraulic_common.core.topics import CRANE_JOINT_MEASUREMENT
from hydraulic_common.conversions import seconds_to_stamp, stamp_to_nanoseconds
from hydraulic_common.parameters import ParameterSpec
from hydraulic_interfaces.msg import ActuatorState, CraneJointMeasurement

from hydraulic_plant_sim.core.crane_joint import (LOADER_CRANE_REALISM, CraneJointConfig,
                                                  CraneJointModel)
from hydraulic_plant_sim.plants.adapter import ExtraOutput, PlantAdapter
from hydraulic_plant_sim.plants.standard import joint_state_output

__all__ = ['PARAMETERS', 'PLANT', 'build_config', 'fill_joint_state', 'fill_state', 'fill_truth']

_D = CraneJointConfig()

# (parameter name, config field, description, unit, min, max)
_ROWS = (
    ('crane_no_load_gain_m_per_s', 'no_load_gain_m_per_s',
     'K0: stroke velocity per unit dead-zone output without load pressure (true K = K0 '
     'sqrt(1 - pL/ps) = 0.0333 m/s at the default load).', 'm/s', 1e-5, 1.0),
    ('crane_dead_zone_width', 'dead_zone_width',
     'W: total dead-zone width on the normalised spool position (true value).', '', 0.0, 1.99),
    ('crane_transport_delay_s', 'transport_delay_s',
     'Delay of the input before the valve (interface, cabinet, valve electronics).', 's',
     0.0, 0.5),
    ('crane_valve_natural_frequency_hz', 'valve_natural_frequency_hz',
     'Spool dynamics: natural frequency of the second-order lag.', 'Hz', 0.1, 1000.0),
    ('crane_valve_damping', 'valve_damping', 'Spool dynamics: damping ratio.', '', 0.05, 5.0),
    ('crane_supply_pressure_pa', 'supply_pressure_pa', 'Supply pressure ps.', 'Pa', 1e6, 1e8),
    ('crane_boom_mass_kg', 'boom_mass_kg', 'Boom inertia reflected onto the rod.', 'kg',
     1.0, 1e7),
    ('crane_boom_weight_n', 'boom_weight_n', 'Boom weight reflected onto the rod (gravity load).',
     'N', 0.0, 1e7),
    ('crane_payload_kg', 'payload_kg',
     'Payload at the boom tip (adds ratio x weight to the load, ratio^2 x mass to the inertia; '
     'lowers K).', 'kg', 0.0, 1e5),
    ('crane_payload_lever_ratio', 'payload_lever_ratio',
     'Payload lever arm / cylinder lever arm about the joint.', '', 0.01, 100.0),
    ('crane_viscous_friction_n_s_per_m', 'viscous_friction_n_s_per_m',
     'Viscous friction b (damping of the hydraulic mode).', 'N s/m', 0.0, 1e8),
    ('crane_initial_stroke_m', 'initial_stroke_m', 'Stroke at time 0.', 'm', -10.0, 10.0),
    ('crane_residual_dynamics', 'residual_dynamics',
     'Spool, compliance and inertia on (false: the plant is the minimal model exactly).',
     '', None, None),
    ('crane_encoder_min_interval_s', 'encoder_min_interval_s',
     'Shortest encoder update interval (paper: 6 ms).', 's', 1e-4, 1.0),
    ('crane_encoder_max_interval_s', 'encoder_max_interval_s',
     'Longest encoder update interval (paper: 12 ms).', 's', 1e-4, 1.0),
    ('crane_encoder_noise_m', 'encoder_noise_m', 'Encoder white noise, standard deviation.', 'm',
     0.0, 0.1),
    ('crane_encoder_vibration_amplitude_m', 'encoder_vibration_amplitude_m',
     'Amplitude of the encoder wire vibration.', 'm', 0.0, 0.1),
    ('crane_encoder_vibration_frequency_hz', 'encoder_vibration_frequency_hz',
     'Frequency of the encoder wire vibration.', 'Hz', 0.0, 100.0),
    ('crane_stroke_min_m', 'stroke_min_m',
     'Retracted end stop (not in the paper: our choice, the default start at mid stroke).',
     'm', -10.0, 10.0),
    ('crane_stroke_max_m', 'stroke_max_m',
     'Extended end stop (not in the paper: our choice).', 'm', -10.0, 10.0),
    ('crane_relief_pressure_ratio', 'relief_pressure_ratio',
     'Relief valve cracking pressure / supply pressure (1: the chamber never exceeds ps; the '
     'floor is 0 Pa, tank).', '', 1.0, 2.0),
    ('crane_seed', 'seed',
     'Seed of every random source (encoder update times, noise, vibration phase).', '',
     0, 2**31 - 1),
    ('crane_coulomb_friction_n', 'coulomb_friction_n',
     'Coulomb (sliding) friction Fc of the cylinder (needs crane_residual_dynamics).', 'N',
     0.0, 1e7),
    ('crane_stiction_force_n', 'stiction_force_n',
     'Breakaway force Fs (0: none, else >= Fc): at rest the joint sticks while abs(A p - F_load) '
     '<= Fs.', 'N', 0.0, 1e7),
    ('crane_area_ratio', 'area_ratio',
     'Single-rod cylinder: annulus / piston area (1: equal); retracting is 1/ratio times '
     'faster at equal input magnitude.', '', 0.05, 1.0),
    ('crane_load_dependent_gain', 'load_dependent_gain',
     'Flow gain K0 sqrt(1 - p/ps) at the chamber pressure of each instant (false: at the '
     'static load pressure).', '', None, None),
)

#: crane_preset: 'paper' uses the rows above; 'loader_crane' the realism of
#: CraneJointConfig.loader_crane() (its rows must then stay at their defaults).
PRESETS = {'paper': {}, 'loader_crane': LOADER_CRANE_REALISM}

PARAMETERS = tuple(
    ParameterSpec(name, getattr(_D, field), description, unit, low, high)
    for name, field, description, unit, low, high in _ROWS) + (
    ParameterSpec('crane_preset', 'paper',
                  'paper: the plant of the rows above (defaults: Table I); loader_crane: adds '
                  'friction, stiction, single-rod cylinder and load-dependent gain at plausible '
                  'values (leave those four rows at their defaults).',
                  choices=tuple(PRESETS)),)


def build_config(values: Mapping[str, Any]) -> CraneJointConfig:
    """Parameter values (``crane_*``) -> :class:`CraneJointConfig`; ValueError names the culprit."""
    fields = {}
    for name, field, *_rest in _ROWS:
        default = getattr(_D, field)
        value = values[name]
        fields[field] = bool(value) if isinstance(default, bool) else (
            int(value) if isinstance(default, int) else float(value))
    preset = values.get('crane_preset', 'paper')
    if preset not in PRESETS:
        raise ValueError(f'crane_preset must be one of {", ".join(PRESETS)}, got {preset!r}')
    for field, value in PRESETS[preset].items():
        if fields[field] != getattr(_D, field):
            raise ValueError(f'crane_{field} is set by crane_preset {preset}; leave it at '
                             f'{getattr(_D, field)!r}')
        fields[field] = value
    try:
        return CraneJointConfig(**fields)
    except ValueError as error:
        # Name the parameter (crane_<field>), not the config field.
        text = str(error)
        if any(text.startswith(field) for _name, field, *_rest in _ROWS):
            text = 'crane_' + text
        raise ValueError(text) from None


def fill_state(message: CraneJointMeasurement, measurement) -> None:
    # The header stamp is the sample time (set by plant_sim first); the encoder value is
    # older by (model time - encoder time), in lockstep and realtime alike.
    age_ns = round((measurement.time_s - measurement.stroke_time_s) * 1e9)
    seconds_to_stamp(max(0, stamp_to_nanoseconds(message.header.stamp) - age_ns) * 1e-9,
                     message.stroke_stamp)
    message.stroke = measurement.stroke_m
    message.stroke_update_count = measurement.stroke_update_count
    message.valve_command = measurement.valve_input
    message.limits_active = measurement.limits_active


def fill_truth(message: ActuatorState, measurement) -> None:
    message.position = measurement.true_stroke_m
    message.velocity = measurement.true_velocity_m_s
    message.pressure_a = measurement.pressure_pa
    message.pressure_b = 0.0
    message.force = measurement.net_force_n
    message.valve_current = measurement.spool_position
    message.limits_active = measurement.limits_active


def fill_joint_state(message, measurement) -> None:
    message.position[0] = measurement.true_stroke_m
    message.velocity[0] = measurement.true_velocity_m_s
    message.effort[0] = measurement.net_force_n


PLANT = PlantAdapter(
    name='crane_joint',
    description='Loader-crane joint (HMF 2020-K4 3rd axis, minimal-model paper): valve with '
                'delay, spool lag and dead zone, compliance + boom inertia, gravity load, '
                'irregular noisy encoder.',
    parameters=PARAMETERS,
    build_config=build_config,
    make_model=CraneJointModel,
    valve_count=1,
    rated_current_a=lambda _config: 1.0,   # the "current" is the normalised input u
    state_topic=CRANE_JOINT_MEASUREMENT,
    state_type=CraneJointMeasurement,
    fill_state=fill_state,
    extra_outputs=(ExtraOutput('crane_joint_truth', ActuatorState, fill_truth),
                   joint_state_output(('crane_cylinder',), fill_joint_state)),
)
