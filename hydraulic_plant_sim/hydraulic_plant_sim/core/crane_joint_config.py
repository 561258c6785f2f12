"""Configuration (the true parameters) of the loader-crane joint's simulator model.

:class:`CraneJointConfig`, validated in ``__post_init__``, with what its physical parameters
imply (the true minimal-model gain ``K``, the aggregated lag, the hydraulic mode), and
:data:`LOADER_CRANE_REALISM`, the options a loader crane plausibly has. The model that steps
it is :mod:`hydraulic_plant_sim.core.crane_joint` (which re-exports every name of this
module; its docstring describes the physics).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from hydraulic_models.validation import require_real as _require_real

__all__ = ['CraneJointConfig', 'GRAVITY_M_S2', 'LOADER_CRANE_REALISM']

GRAVITY_M_S2 = 9.81

#: Plant options at values a loader crane plausibly has (:meth:`CraneJointConfig.loader_crane`).
LOADER_CRANE_REALISM = {
    # Seal friction of a 100 mm cylinder of the order of 1 % of its rated force (196 kN at
    # 250 bar), breakaway 1.5 x the sliding value: our reading of the usual range.
    'coulomb_friction_n': 2000.0,
    'stiction_force_n': 3000.0,
    # 100 mm bore, 60 mm rod: annulus / piston = 1 - 0.6^2 = 0.64 with a symmetric spool; a
    # valve whose flows are matched to the cylinder cancels it (1.0). 0.9 is our choice
    # between the two: a valve partly matched to the cylinder.
    'area_ratio': 0.9,
    # Metering edge without pressure compensator: the gain follows the chamber pressure.
    'load_dependent_gain': True,
}


@dataclass(frozen=True)
class CraneJointConfig:
    """Configuration (true parameters) of
    :class:`~hydraulic_plant_sim.core.crane_joint.CraneJointModel`; SI units.

    The defaults are our choice for the HMF 2020-K4's 3rd joint (the paper gives none of them):
    they make the paper's experiment yield about the paper's Table I. The *true* minimal-model
    quantities they imply are :attr:`gain_m_per_s` (K = 0.0333 m/s),
    :attr:`aggregated_lag_s` (about 0.10 s) and ``dead_zone_width`` (W = 0.5).

    Attributes
    ----------
    no_load_gain_m_per_s : float
        ``K0``: stroke velocity per unit of dead-zone output with no load pressure [m/s].
        0.040 gives K = 0.0333 m/s at the default load (Table I: 0.033 / 0.032).
    dead_zone_width : float
        ``W``: total dead-zone width on the normalised spool position [1], 0 <= W < 2
        (Table I: 0.52 / 0.50).
    transport_delay_s : float
        ``Tt``: delay of the input before it reaches the valve [s].
    valve_natural_frequency_hz, valve_damping : float
        Spool as ``omega_v^2 / (s^2 + 2 zeta_v omega_v s + omega_v^2)``: a mobile proportional
        valve of about 5 Hz bandwidth, damping 0.7 (its low-frequency lag is
        ``2 zeta_v / omega_v`` = 44.6 ms).
    supply_pressure_pa : float
        ``ps``, 250 bar (typical of loader cranes).
    piston_area_m2 : float
        ``A``, 100 mm bore: 7.85e-3 m^2.
    chamber_volume_m3 : float
        ``V``, oil volume under compression (chamber plus hoses), 4 l.
    bulk_modulus_pa : float
        Effective ``beta`` including hoses and entrained air, 7e8 Pa.
    boom_mass_kg : float
        Boom inertia reflected onto the rod [kg] (15 t: with the compliance above the
        hydraulic mode is at 4.3 Hz).
    boom_weight_n : float
        Boom weight reflected onto the rod [N] (60 kN: 76 bar load pressure).
    payload_kg : float
        Payload at the boom tip [kg]; reflected onto the rod through ``payload_lever_ratio``
        (force x ratio, inertia x ratio^2). A heavier payload lowers ``K`` and ``omega_h``.
    payload_lever_ratio : float
        Ratio of the payload's lever arm to the cylinder's lever arm about the joint [1].
    viscous_friction_n_s_per_m : float
        ``b`` (seals, bearings, the valve's flow-pressure coefficient lumped in): 1e5 N s/m
        gives ``zeta_h`` = 0.12 (lightly damped).
    initial_stroke_m : float
        Stroke at time 0, at rest under the load [m].
    residual_dynamics : bool
        False: the plant is the minimal model ``dx/dt = K Phi(u(t - Tt))`` exactly.
    encoder_min_interval_s, encoder_max_interval_s : float
        Encoder update intervals are uniform in this range [s] (paper: 6 and 12 ms).
    encoder_noise_m : float
        Standard deviation of the white noise on each encoder value [m].
    encoder_vibration_amplitude_m : float
        Amplitude of the encoder wire's vibration [m].
    encoder_vibration_frequency_hz : float
        Its frequency [Hz].
    encoder_vibration_phase_walk_rad : float
        Standard deviation of the vibration phase's random walk per sqrt(second) [rad/s^0.5]:
        a narrow-band oscillation instead of a pure tone.
    seed : int
        Seed of every random source (encoder timing, noise, vibration phase).
    max_substep_s : float
        Longest RK4 sub-step [s]; the fastest mode (spool, 31 rad/s) is resolved well at 1 ms.
    stroke_min_m, stroke_max_m : float
        End stops: the stroke's range [m] (our choice, 0 .. 0.6 m; the paper gives none).
    end_stop_stiffness_n_per_m, end_stop_damping_n_s_per_m : float
        Contact of the end stops (1e9 N/m and 5e6 N s/m: damping ratio 0.65 on the 15 t boom;
        the full 196 kN the relief pressure makes presses a stop in by 0.2 mm).
    relief_pressure_ratio : float
        Relief valve cracking pressure as a multiple of ``ps`` (>= 1; default 1.0: 250 bar).
    coulomb_friction_n : float
        ``Fc``: sliding (Coulomb) friction of seals and bearings [N] (0: none). Needs
        ``residual_dynamics`` (the minimal model has no forces).
    stiction_force_n : float
        ``Fs``: breakaway force [N], 0 (none: breakaway at ``Fc``) or ``>= Fc``.
    area_ratio : float
        Rod-side annulus / piston area, in (0, 1] (1: equal areas). Retracting velocity per
        unit input is ``1 / area_ratio`` times the extending one.
    load_dependent_gain : bool
        True: the flow gain is ``K0 sqrt(1 - p / ps)`` with the chamber pressure ``p`` at each
        instant (False: with the static load pressure ``pL``).
    """

    no_load_gain_m_per_s: float = 0.040
    dead_zone_width: float = 0.5
    transport_delay_s: float = 0.045
    valve_natural_frequency_hz: float = 5.0
    valve_damping: float = 0.7
    supply_pressure_pa: float = 250e5
    piston_area_m2: float = 7.85e-3
    chamber_volume_m3: float = 4e-3
    bulk_modulus_pa: float = 7e8
    boom_mass_kg: float = 15000.0
    boom_weight_n: float = 60000.0
    payload_kg: float = 0.0
    payload_lever_ratio: float = 6.0
    viscous_friction_n_s_per_m: float = 1.0e5
    initial_stroke_m: float = 0.3
    residual_dynamics: bool = True
    encoder_min_interval_s: float = 0.006
    encoder_max_interval_s: float = 0.012
    encoder_noise_m: float = 2e-4
    encoder_vibration_amplitude_m: float = 3e-4
    encoder_vibration_frequency_hz: float = 4.0
    encoder_vibration_phase_walk_rad: float = 1.0
    seed: int = 1
    max_substep_s: float = 1e-3
    stroke_min_m: float = 0.0
    stroke_max_m: float = 0.6
    end_stop_stiffness_n_per_m: float = 1e9
    end_stop_damping_n_s_per_m: float = 5e6
    relief_pressure_ratio: float = 1.0
    coulomb_friction_n: float = 0.0
    stiction_force_n: float = 0.0
    area_ratio: float = 1.0
    load_dependent_gain: bool = False

    @classmethod
    def loader_crane(cls, **changes) -> 'CraneJointConfig':
        """The defaults plus :data:`LOADER_CRANE_REALISM` (friction, stiction, single-rod
        cylinder, load-dependent gain), then ``changes``."""
        return cls(**{**LOADER_CRANE_REALISM, **changes})

    def __post_init__(self) -> None:
        for name in ('no_load_gain_m_per_s', 'valve_natural_frequency_hz', 'valve_damping',
                     'supply_pressure_pa', 'piston_area_m2', 'chamber_volume_m3',
                     'bulk_modulus_pa', 'boom_mass_kg', 'payload_lever_ratio',
                     'encoder_min_interval_s', 'max_substep_s'):
            if _require_real(name, getattr(self, name)) <= 0.0:
                raise ValueError(f'{name} must be > 0, got {getattr(self, name)!r}')
        for name in ('transport_delay_s', 'boom_weight_n', 'payload_kg',
                     'viscous_friction_n_s_per_m', 'encoder_noise_m',
                     'encoder_vibration_amplitude_m', 'encoder_vibration_frequency_hz',
                     'encoder_vibration_phase_walk_rad'):
            if _require_real(name, getattr(self, name)) < 0.0:
                raise ValueError(f'{name} must be >= 0, got {getattr(self, name)!r}')
        for name in ('end_stop_stiffness_n_per_m', 'end_stop_damping_n_s_per_m'):
            if _require_real(name, getattr(self, name)) < 0.0:
                raise ValueError(f'{name} must be >= 0, got {getattr(self, name)!r}')
        if _require_real('relief_pressure_ratio', self.relief_pressure_ratio) < 1.0:
            raise ValueError(f'relief_pressure_ratio must be >= 1, got '
                             f'{self.relief_pressure_ratio!r}')
        if _require_real('stroke_min_m', self.stroke_min_m) >= \
                _require_real('stroke_max_m', self.stroke_max_m):
            raise ValueError(f'stroke_min_m ({self.stroke_min_m!r}) must be below stroke_max_m '
                             f'({self.stroke_max_m!r})')
        if not self.stroke_min_m <= _require_real('initial_stroke_m', self.initial_stroke_m) \
                <= self.stroke_max_m:
            raise ValueError(f'initial_stroke_m ({self.initial_stroke_m!r}) must be within the '
                             f'stroke [{self.stroke_min_m!r}, {self.stroke_max_m!r}]')
        if not 0.0 <= _require_real('dead_zone_width', self.dead_zone_width) < 2.0:
            raise ValueError(f'dead_zone_width must be in [0, 2), got {self.dead_zone_width!r}')
        if _require_real('encoder_max_interval_s', self.encoder_max_interval_s) \
                < self.encoder_min_interval_s:
            raise ValueError(
                f'encoder_max_interval_s ({self.encoder_max_interval_s!r}) must be >= '
                f'encoder_min_interval_s ({self.encoder_min_interval_s!r})')
        for name in ('residual_dynamics', 'load_dependent_gain'):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f'{name} must be a bool, got {getattr(self, name)!r}')
        for name in ('coulomb_friction_n', 'stiction_force_n'):
            if _require_real(name, getattr(self, name)) < 0.0:
                raise ValueError(f'{name} must be >= 0, got {getattr(self, name)!r}')
        if 0.0 < self.stiction_force_n < self.coulomb_friction_n:
            raise ValueError(f'stiction_force_n ({self.stiction_force_n!r}) must be 0 or >= '
                             f'coulomb_friction_n ({self.coulomb_friction_n!r})')
        if self.breakaway_force_n > 0.0 and not self.residual_dynamics:
            raise ValueError('coulomb_friction_n and stiction_force_n need residual_dynamics '
                             '(the minimal model has no forces)')
        if not 0.0 < _require_real('area_ratio', self.area_ratio) <= 1.0:
            raise ValueError(f'area_ratio must be in (0, 1], got {self.area_ratio!r}')
        if isinstance(self.seed, bool) or not isinstance(self.seed, numbers.Integral) \
                or self.seed < 0:
            raise ValueError(f'seed must be an integer >= 0, got {self.seed!r}')
        if self.load_pressure_pa >= self.supply_pressure_pa:
            raise ValueError(
                f'the load ({self.load_force_n:.0f} N on {self.piston_area_m2} m^2 = '
                f'{self.load_pressure_pa / 1e5:.1f} bar) needs more than the supply pressure '
                f'({self.supply_pressure_pa / 1e5:.1f} bar): the joint cannot hold it')

    # --- what the physical parameters imply ------------------------------------------------
    @property
    def load_force_n(self) -> float:
        """Gravity load on the rod: boom weight plus reflected payload weight [N]."""
        return self.boom_weight_n + self.payload_kg * GRAVITY_M_S2 * self.payload_lever_ratio

    @property
    def moving_mass_kg(self) -> float:
        """Inertia reflected onto the rod: boom plus payload x lever ratio^2 [kg]."""
        return self.boom_mass_kg + self.payload_kg * self.payload_lever_ratio ** 2

    @property
    def load_pressure_pa(self) -> float:
        """Static chamber pressure holding the load, ``pL = F_load / A`` [Pa]."""
        return self.load_force_n / self.piston_area_m2

    @property
    def gain_m_per_s(self) -> float:
        """True minimal-model gain ``K = K0 sqrt(1 - pL / ps)`` [m/s] (extending)."""
        return self.no_load_gain_m_per_s * math.sqrt(
            1.0 - self.load_pressure_pa / self.supply_pressure_pa)

    @property
    def retracting_gain_m_per_s(self) -> float:
        """True gain retracting, ``K / area_ratio`` [m/s] (:attr:`gain_m_per_s`: extending)."""
        return self.gain_m_per_s / self.area_ratio

    @property
    def breakaway_force_n(self) -> float:
        """Force that starts a joint at rest, ``max(Fs, Fc)`` [N] (0: no friction)."""
        return max(self.stiction_force_n, self.coulomb_friction_n)

    @property
    def hydraulic_stiffness_n_per_m(self) -> float:
        """``k_h = beta A^2 / V`` [N/m]."""
        return self.bulk_modulus_pa * self.piston_area_m2 ** 2 / self.chamber_volume_m3

    @property
    def hydraulic_natural_frequency_hz(self) -> float:
        return math.sqrt(self.hydraulic_stiffness_n_per_m / self.moving_mass_kg) / (2 * math.pi)

    @property
    def hydraulic_damping(self) -> float:
        return self.viscous_friction_n_s_per_m / (
            2.0 * math.sqrt(self.hydraulic_stiffness_n_per_m * self.moving_mass_kg))

    def aggregated_lag_s(self, frequency_hz: float = 0.0) -> float:
        """Phase lag of the linear residual dynamics at ``frequency_hz``, as a delay [s].

        ``Tt + (phase lag of spool and hydraulic mode) / omega``; at 0 Hz the limit
        ``Tt + 2 zeta_v / omega_v + 2 zeta_h / omega_h``. This is what ``Td`` of the
        minimal model aggregates (the dead zone and the noise move the fitted value a little).
        """
        if not self.residual_dynamics:
            return self.transport_delay_s
        lag_s = self.transport_delay_s
        for natural_hz, damping in ((self.valve_natural_frequency_hz, self.valve_damping),
                                    (self.hydraulic_natural_frequency_hz,
                                     self.hydraulic_damping)):
            omega_n = 2.0 * math.pi * natural_hz
            if frequency_hz <= 0.0:
                lag_s += 2.0 * damping / omega_n
            else:
                omega = 2.0 * math.pi * frequency_hz
                lag_s += math.atan2(2.0 * damping * omega_n * omega,
                                    omega_n ** 2 - omega ** 2) / omega
        return lag_s
