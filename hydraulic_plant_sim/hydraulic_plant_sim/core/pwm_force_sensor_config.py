"""Configuration of the PWM-driven spring-and-LVDT force sensor's simulator model (Yaman 2024).

:class:`PwmForceSensorConfig`: Table 1 (:class:`~hydraulic_models.yaman.YamanParameters`), the
PWM carrier, the disturbance piston's reference and loop, the limits, validated in
``__post_init__``. The model that steps it is :mod:`hydraulic_plant_sim.core.pwm_force_sensor`
(which re-exports :class:`PwmForceSensorConfig`; its docstring describes the physics).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from hydraulic_models.yaman import YamanParameters

from hydraulic_plant_sim.core.pwm import PwmConfig

__all__ = ['PwmForceSensorConfig']


def _finite(name: str, value: float, low: float = -math.inf, high: float = math.inf,
            low_open: bool = False) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value):
        raise ValueError(f'{name} must be a finite number, got {value!r}')
    if value < low or value > high or (low_open and value == low):
        bound = f'> {low}' if low_open else f'in [{low}, {high}]'
        raise ValueError(f'{name} must be {bound}, got {value!r}')


@dataclass(frozen=True)
class PwmForceSensorConfig:
    """Configuration of :class:`~hydraulic_plant_sim.core.pwm_force_sensor.PwmForceSensorModel`
    (SI).

    Attributes
    ----------
    params : YamanParameters
        Table 1, valve data, spring, instruments. ``spring_rate_n_per_m = 0`` decouples the
        pistons (Table 1's K3 = 0: the servovalve-piston subsystem alone).
    pwm : PwmConfig
        Carrier of the controlled valve.
    lvdt_resolution_m : float
        Deflection per LVDT count [m]; 0 = no quantisation.
    disturbance_enabled, disturbance_amplitude_m, disturbance_frequency_hz, disturbance_start_s
        The disturbance piston's sinusoidal position reference.
    disturbance_gain_a_per_m : float
        Its position loop gain [A/m]; default: loop bandwidth 200 1/s (21.7 A/m).
    disturbance_loop_rate_hz : float
        Rate of its digital loop [Hz].
    cylinder_stroke_m : float
        Stroke of each cylinder [m] (source: 71.2 mm); ``y = 0`` is mid stroke.
    end_stop_stiffness_n_per_m, end_stop_damping_n_s_per_m : float
        Contact of the end stops.
    flow_saturation_current_a : float
        Spool position (as equivalent current) of full opening [A] (source: 13.6 mA).
    limit_substep_s : float
        Longest sub-piece while a limit is active [s].
    single_rod_areas : bool
        Model the single-rod cylinders (``params.piston_side_area_m2`` /
        ``params.annulus_area_m2``, two chamber pressures per unit) instead of Table 1's one
        area ``params.piston_area_m2``.
    """

    params: YamanParameters = field(default_factory=YamanParameters)
    pwm: PwmConfig = field(default_factory=PwmConfig)
    lvdt_resolution_m: float = YamanParameters().lvdt_resolution_m
    disturbance_enabled: bool = False
    disturbance_amplitude_m: float = 0.5e-3
    disturbance_frequency_hz: float = 1.0
    disturbance_start_s: float = 0.0
    disturbance_gain_a_per_m: float = 200.0 / YamanParameters().piston_speed_per_current_m_s_a
    disturbance_loop_rate_hz: float = 1000.0
    cylinder_stroke_m: float = 0.0712
    end_stop_stiffness_n_per_m: float = 1e7
    end_stop_damping_n_s_per_m: float = 5.8e3
    flow_saturation_current_a: float = 13.6e-3
    limit_substep_s: float = 2e-5
    single_rod_areas: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.params, YamanParameters):
            raise ValueError(f'params must be YamanParameters, got {self.params!r}')
        if not isinstance(self.pwm, PwmConfig):
            raise ValueError(f'pwm must be PwmConfig, got {self.pwm!r}')
        if not isinstance(self.single_rod_areas, bool):
            raise ValueError(f'single_rod_areas must be a bool, got {self.single_rod_areas!r}')
        if not isinstance(self.disturbance_enabled, bool):
            raise ValueError(f'disturbance_enabled must be a bool, got '
                             f'{self.disturbance_enabled!r}')
        p = self.params
        for name in ('piston_area_m2', 'piston_side_area_m2', 'annulus_area_m2',
                     'half_volume_m3', 'bulk_modulus_pa', 'piston_mass_kg',
                     'valve_flow_gain_m3_per_s_a', 'valve_natural_frequency_rad_s',
                     'valve_damping_ratio', 'rated_current_a'):
            _finite(f'params.{name}', getattr(p, name), 0.0, low_open=True)
        for name in ('load_damping_n_s_per_m', 'pressure_sensitivity_m3_per_s_pa',
                     'spring_rate_n_per_m'):
            _finite(f'params.{name}', getattr(p, name), 0.0)
        _finite('lvdt_resolution_m', self.lvdt_resolution_m, 0.0, 1e-3)
        _finite('disturbance_amplitude_m', self.disturbance_amplitude_m, 0.0, 0.03)
        _finite('disturbance_frequency_hz', self.disturbance_frequency_hz, 0.0, 1000.0)
        _finite('disturbance_start_s', self.disturbance_start_s, 0.0)
        _finite('disturbance_gain_a_per_m', self.disturbance_gain_a_per_m, 0.0)
        _finite('disturbance_loop_rate_hz', self.disturbance_loop_rate_hz, 0.0, 1e5,
                low_open=True)
        _finite('cylinder_stroke_m', self.cylinder_stroke_m, 0.0, 10.0, low_open=True)
        _finite('end_stop_stiffness_n_per_m', self.end_stop_stiffness_n_per_m, 0.0)
        _finite('end_stop_damping_n_s_per_m', self.end_stop_damping_n_s_per_m, 0.0)
        _finite('flow_saturation_current_a', self.flow_saturation_current_a, 0.0,
                low_open=True)
        _finite('limit_substep_s', self.limit_substep_s, 0.0, 1e-3, low_open=True)
