"""Configuration of the Conrad & Jensen force actuator's simulator model, and its states at rest.

:class:`ForceActuatorConfig` (the paper's constants plus the simulator's choices, validated
in ``__post_init__``, and what they imply: orifice coefficient, internal leakage) and
:func:`steady_operating_point`, the closed-form state at rest that holds a force. The model
itself, which steps these equations, is :mod:`hydraulic_plant_sim.core.force_actuator`
(which re-exports every name of this module).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

from hydraulic_models.conrad_jensen import ConradJensenParameters
from hydraulic_models.orifice import signed_root
from hydraulic_models.validation import require_real as _require_real

__all__ = [
    'ForceActuatorConfig',
    'ForceActuatorOperatingPoint',
    'steady_operating_point',
]

#: Largest real-axis ``|lambda| h`` for which classical RK4 is stable (about 2.785).
_RK4_REAL_STABILITY_LIMIT = 2.785


@dataclass(frozen=True)
class ForceActuatorConfig:
    """Configuration of :class:`~hydraulic_plant_sim.core.force_actuator.ForceActuatorModel`.

    Attributes
    ----------
    params : ConradJensenParameters
        The paper's constants (SI).
    max_substep_s : float
        Longest internal RK4 sub-step [s]. At 1e-4 s (10 sub-steps per 1 ms step) halving
        it moves the force by 0.025 % of its range in a 0.2 s run with random currents up to
        the rated current and the disturbance on (the convergence test; the issue asks for
        < 0.1 %).
    disturbance_amplitude_m : float
        Amplitude of the prescribed rod motion [m]; the paper's 0.03 m. ``a * amplitude``
        must stay below the half volume ``V0``.
    disturbance_frequency_hz : float
        Frequency of the prescribed rod motion [Hz]; the paper's 1 Hz.
    disturbance_enabled : bool
        Whether the rod moves at all; if not, ``v = 0``.
    disturbance_start_s : float
        Model time at which the motion ``v = A sin(2 pi f (t - start))`` starts [s]; the
        velocity jumps from 0 to ``2 pi f A`` there, and the integration is split at it.
    disturbance_ramp_velocity_m_s : float
        A constant rod velocity added to the motion from ``disturbance_start_s`` on, when the
        disturbance is enabled [m/s]: the rod pushed in (or drawn out) at constant speed is a
        constant flow demand ``a v`` on the force loop - a constant load offset. Keep
        ``|ramp| * duration`` small against the stroke (the chamber volumes follow ``v``).
    laminar_transition_pa : float
        Pressure drop below which the orifice ``sqrt`` is replaced by a smooth odd cubic with
        finite slope (:func:`hydraulic_models.orifice.signed_root`) [Pa]. 1 bar = 1e5 Pa:
        1.4 % of ``ps``, far below the 23 bar each orifice sees at 500 N (so the working point
        is exactly turbulent), and large enough to bound the stiffness of a chamber pressed against
        supply or return pressure at rated current.
    stiffness_limit : float
        Largest ``|lambda| h`` allowed for a sub-step, ``lambda`` a bound on the model's
        fastest eigenvalue over the sub-step (dimensionless, 0 < value <= 2.785). At rated
        current ``|lambda|`` reaches about 4.5e4 1/s and the sub-step is shortened below
        ``max_substep_s``; without that, RK4 at 1e-4 s settles a wide-open chamber about
        25 N away from its converged force. 2.0 stays inside RK4's stability
        region, where RK4 decays monotonically (no pressure chatter).
    working_force_n : float
        Force of the working point at which the model's linearisation must reproduce the
        paper's total ``ct`` [N]; the paper's set point, 500 N. Fixes
        :attr:`internal_leakage_m3_per_s_pa`.
    relief_pressure_ratio : float
        Cracking pressure of the chambers' relief valves as a multiple of the supply pressure
        (>= 1; 1.0, the default: no chamber ever exceeds ``ps``, 70 bar).
    half_stroke_m : float
        End stops at ``+-half_stroke_m`` from mid stroke [m] (our choice, 0.1 m: the paper
        gives no stroke). ``a * half_stroke_m`` must stay below ``V0``.
    end_stop_stiffness_n_per_m, end_stop_damping_n_s_per_m : float
        The end stop's contact, ``k e + c de/dt`` for a penetration ``e`` of the prescribed
        motion beyond the stop (only pushing). 1e8 N/m: about ``E A / L`` of a 16 mm steel rod
        0.4 m long; 2.3e4 N s/m critically damps the 1.3 kg piston on it.
    """

    params: ConradJensenParameters = field(default_factory=ConradJensenParameters)
    max_substep_s: float = 1e-4
    disturbance_amplitude_m: float = 0.03
    disturbance_frequency_hz: float = 1.0
    disturbance_enabled: bool = False
    disturbance_start_s: float = 0.0
    disturbance_ramp_velocity_m_s: float = 0.0
    laminar_transition_pa: float = 1e5
    stiffness_limit: float = 2.0
    working_force_n: float = 500.0
    relief_pressure_ratio: float = 1.0
    half_stroke_m: float = 0.1
    end_stop_stiffness_n_per_m: float = 1e8
    end_stop_damping_n_s_per_m: float = 2.3e4

    def __post_init__(self) -> None:
        """Validate the fields.

        Raises
        ------
        ValueError
            Naming the first offending field.
        """
        if not isinstance(self.params, ConradJensenParameters):
            raise ValueError(f'params must be ConradJensenParameters, got {self.params!r}')
        if not isinstance(self.disturbance_enabled, bool):
            raise ValueError(
                f'disturbance_enabled must be a bool, got {self.disturbance_enabled!r}'
            )
        params = self.params
        if _require_real('max_substep_s', self.max_substep_s) <= 0.0:
            raise ValueError(f'max_substep_s must be > 0, got {self.max_substep_s!r}')
        amplitude = _require_real('disturbance_amplitude_m', self.disturbance_amplitude_m)
        if amplitude < 0.0:
            raise ValueError(f'disturbance_amplitude_m must be >= 0, got {amplitude!r}')
        if params.piston_area_m2 * amplitude >= 0.5 * params.total_volume_m3:
            raise ValueError(
                f'disturbance_amplitude_m ({amplitude!r}) would empty a chamber: a * amplitude '
                f'must stay below V0 = {0.5 * params.total_volume_m3!r} m^3'
            )
        frequency = _require_real('disturbance_frequency_hz', self.disturbance_frequency_hz)
        if frequency < 0.0:
            raise ValueError(f'disturbance_frequency_hz must be >= 0, got {frequency!r}')
        _require_real('disturbance_ramp_velocity_m_s', self.disturbance_ramp_velocity_m_s)
        start = _require_real('disturbance_start_s', self.disturbance_start_s)
        if start < 0.0:
            raise ValueError(f'disturbance_start_s must be >= 0, got {start!r}')
        stiffness = _require_real('stiffness_limit', self.stiffness_limit)
        if not 0.0 < stiffness <= _RK4_REAL_STABILITY_LIMIT:
            raise ValueError(
                f'stiffness_limit must be in (0, {_RK4_REAL_STABILITY_LIMIT}], got {stiffness!r}'
            )
        force = _require_real('working_force_n', self.working_force_n)
        available_pa = params.supply_pressure_pa - params.return_pressure_pa
        if not 0.0 <= force < params.piston_area_m2 * available_pa:
            raise ValueError(
                f'working_force_n must be in [0, a (ps - pr)) = '
                f'[0, {params.piston_area_m2 * available_pa!r}), got {force!r}'
            )
        if _require_real('relief_pressure_ratio', self.relief_pressure_ratio) < 1.0:
            raise ValueError(
                f'relief_pressure_ratio must be >= 1 (a relief valve below the supply pressure '
                f'would vent the supply), got {self.relief_pressure_ratio!r}')
        half_stroke = _require_real('half_stroke_m', self.half_stroke_m)
        if not 0.0 < half_stroke or params.piston_area_m2 * half_stroke >= \
                0.5 * params.total_volume_m3:
            raise ValueError(
                f'half_stroke_m must be > 0 and a * half_stroke_m below V0 = '
                f'{0.5 * params.total_volume_m3!r} m^3, got {half_stroke!r}')
        for name in ('end_stop_stiffness_n_per_m', 'end_stop_damping_n_s_per_m'):
            if _require_real(name, getattr(self, name)) < 0.0:
                raise ValueError(f'{name} must be >= 0, got {getattr(self, name)!r}')
        transition = _require_real('laminar_transition_pa', self.laminar_transition_pa)
        # The orifices must be turbulent at the working point, or the linearisation there
        # (and with it internal_leakage_m3_per_s_pa) would not be the paper's.
        orifice_drop_pa = 0.5 * (available_pa - force / params.piston_area_m2)
        if not 0.0 < transition <= orifice_drop_pa:
            raise ValueError(
                f'laminar_transition_pa must be in (0, {orifice_drop_pa!r}] (the orifice drop '
                f'at working_force_n), got {transition!r}'
            )

    @property
    def chamber_volume_m3(self) -> float:
        """Volume of each chamber at mid stroke ``V0 = Vt / 2`` [m^3]."""
        return 0.5 * self.params.total_volume_m3

    @property
    def orifice_coefficient(self) -> float:
        """Orifice coefficient ``kc = sqrt(2) coeff`` [(m^3/s)/(A Pa^0.5)].

        With ``p1 + p2 = ps + pr`` each orifice drop is ``(ps - pr - pm) / 2``, so
        ``kc i sqrt((ps - pr - pm) / 2) = coeff sqrt(ps - pr - pm) i = kq i`` (paper's kq).
        """
        return math.sqrt(2.0) * self.params.flow_gain_coefficient

    @property
    def internal_leakage_m3_per_s_pa(self) -> float:
        """Cross-piston leakage ``c_il`` [(m^3/s)/Pa] that reproduces the paper's ``ct``.

        The paper's ``ct`` is leakage *plus* the valve's flow-pressure coefficient ``kqp``.
        Our orifices produce their own ``kqp = dq/dpm = q0 / (2 (ps - pr - pm0))``, with
        ``q0 = c_il pm0`` at steady state, so the linearisation at ``pm0 = F0 / a`` has
        ``c_il + kqp = c_il (1 + pm0 / (2 (ps - pr - pm0)))``; setting that to ``ct`` gives
        ``c_il = ct / (1 + pm0 / (2 (ps - pr - pm0)))``.
        """
        params = self.params
        working_pressure_pa = self.working_force_n / params.piston_area_m2
        available_pa = params.supply_pressure_pa - params.return_pressure_pa
        return params.total_leakage_m3_per_s_pa / (
            1.0 + working_pressure_pa / (2.0 * (available_pa - working_pressure_pa))
        )


class ForceActuatorOperatingPoint(NamedTuple):
    """A state of the actuator at rest: valve settled at a current, two chamber pressures.

    Attributes
    ----------
    valve_current_a : float
        Valve current held [A] (the delay line and both valve lags are filled with it).
    pressure_a_pa : float
        Chamber A pressure [Pa].
    pressure_b_pa : float
        Chamber B pressure [Pa].
    """

    valve_current_a: float
    pressure_a_pa: float
    pressure_b_pa: float


def steady_operating_point(
    config: ForceActuatorConfig, force_n: float | None = None
) -> ForceActuatorOperatingPoint:
    """Steady state of the nonlinear model, rod at rest, that holds a given force.

    With ``v = 0`` the valve keeps ``p1 + p2 = ps + pr``, each orifice sees
    ``dp = (ps - pr - pm) / 2``, and the flow balance ``kc i root(dp) = c_il pm`` gives the
    current in closed form (``root`` the model's regularised square root). Note this is
    *not* ``ct pm / kq`` of the linear model: the paper's ``ct`` contains ``kqp``, an
    incremental quantity.

    Parameters
    ----------
    config : ForceActuatorConfig
        Model configuration.
    force_n : float, optional
        Force to hold [N], ``0 <= F < a (ps - pr)``; default ``config.working_force_n``.

    Returns
    -------
    ForceActuatorOperatingPoint
        Current [A] and chamber pressures [Pa]; pass it to
        :meth:`~hydraulic_plant_sim.core.force_actuator.ForceActuatorModel.reset`.

    Raises
    ------
    ValueError
        If the force is out of range or needs more than the rated current.
    """
    params = config.params
    force = config.working_force_n if force_n is None else _require_real('force_n', force_n)
    available_pa = params.supply_pressure_pa - params.return_pressure_pa
    if not 0.0 <= force < params.piston_area_m2 * available_pa:
        raise ValueError(
            f'force_n must be in [0, {params.piston_area_m2 * available_pa!r}), got {force!r}'
        )
    pressure_difference_pa = force / params.piston_area_m2
    orifice_drop_pa = 0.5 * (available_pa - pressure_difference_pa)
    orifice_root = signed_root(orifice_drop_pa, config.laminar_transition_pa)
    current_a = (
        config.internal_leakage_m3_per_s_pa
        * pressure_difference_pa
        / (config.orifice_coefficient * orifice_root)
    )
    if current_a > params.rated_current_a:
        raise ValueError(
            f'force_n ({force!r}) needs {current_a!r} A, above rated_current_a '
            f'({params.rated_current_a!r})'
        )
    pressure_mean_pa = 0.5 * (params.supply_pressure_pa + params.return_pressure_pa)
    return ForceActuatorOperatingPoint(
        valve_current_a=current_a,
        pressure_a_pa=pressure_mean_pa + 0.5 * pressure_difference_pa,
        pressure_b_pa=pressure_mean_pa - 0.5 * pressure_difference_pa,
    )
