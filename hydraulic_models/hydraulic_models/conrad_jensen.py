"""Constants and linear model of the Conrad & Jensen hydraulic force actuator.

Source: Conrad and Jensen (1987) [1]_; readings of its garbled values are noted next to
the constants and summarised in ``docs/references.md``.

The actuator is an electro-hydraulic servovalve feeding a cylinder whose rod pushes on a
load; the output is the rod force ``F``, and the environment moves the rod (position
``v(t)``, the disturbance). The paper's linear model, eqs. (3)-(5), is::

    (1 + T1 s)(1 + T2 s) q = kq i                      valve, i = u / R
    (Vt / (4 beta)) dpm/dt = q - a dv/dt - ct pm       pressure build-up
    F = a pm - m d2v/dt2                               output

with states (eqs. (6)-(8)) ``x1 = q + T2 dq/dt``, ``x2 = q``, ``x3 = pm`` and the
matrices of eqs. (12)-(14). This module holds the constants (SI) and that model. It is
shared by the plant simulator (which builds its nonlinear model on the same constants)
and the controller design, and imports neither ROS nor anything beyond numpy.

Input convention: the paper drives the valve through a current amplifier with input
voltage ``u``, and its ``B`` carries ``kq / R``. Our valve commands are *currents*, so the
input of :func:`linear_state_space` is the valve current ``i`` [A] and ``B`` has no
``1/R``; the paper's input voltage is ``u = R i``.

References
----------
.. [1] F. Conrad and C. J. D. Jensen, "Design of hydraulic force control systems with state
   estimate feedback", IFAC 10th Triennial World Congress, Munich, 1987
   (see ``docs/references.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from hydraulic_models.validation import require_real as _require_real
import numpy.typing as npt

__all__ = [
    'ConradJensenParameters',
    'DESIGN_MODEL_FIELDS',
    'LinearModel',
    'dc_gain_force_per_current',
    'linear_state_space',
]

#: Working-point force of the paper's experiments (set point 500 N) [N].
_DEFAULT_WORKING_FORCE_N = 500.0




@dataclass(frozen=True)
class ConradJensenParameters:
    """Physical constants of the Conrad & Jensen actuator, in SI units.

    Defaults are the paper's values at its working point (system pressure 70 bar).
    Where the OCR of the paper is damaged the default is a *reading*, noted next to the
    field; where the paper gives no value the default is our *choice*, also noted.

    Attributes
    ----------
    piston_area_m2 : float
        Effective piston area ``a`` [m^2].
    bulk_modulus_pa : float
        Effective bulk modulus ``beta`` of oil, hoses and cylinder [Pa].
    total_leakage_m3_per_s_pa : float
        Total leakage plus the valve's flow-pressure coefficient, ``ct`` (incl. ``kqp``)
        [(m^3/s)/Pa]. *Reading*: printed as "3.5 . 10- 12" next to the garbled symbol
        "CI+k qp".
    flow_gain_coefficient : float
        Coefficient of the servovalve flow gain, ``kq = coeff * sqrt(ps - pm)``
        [(m^3/s)/(A Pa^0.5)].
    moving_mass_kg : float
        Mass of piston and rods ``m`` [kg].
    coil_resistance_ohm : float
        Torque-motor coil resistance ``R`` [ohm]; only needed to convert to the paper's
        input voltage ``u = R i``.
    valve_time_constant_1_s : float
        First servovalve time constant ``T1`` [s].
    valve_time_constant_2_s : float
        Second servovalve time constant ``T2`` [s].
    pressure_time_constant_s : float
        Pressure time constant ``T3 = 1 / alpha3 = Vt / (4 beta ct)`` [s]. *Reading*: the
        paper lists "T3 11.2 ms" but gives no total volume ``Vt``; we take T3 as given and
        derive ``Vt = 4 beta ct T3`` (about 1.1e-4 m^3), see :attr:`total_volume_m3`.
    supply_pressure_pa : float
        Supply (system) pressure ``ps`` [Pa]; the paper's working point is 70 bar.
    return_pressure_pa : float
        Return (tank) pressure ``pr`` [Pa]; the paper's ``kq`` formula implies 0.
    transport_delay_s : float
        Transport delay of the fluid channels between servovalve and cylinder [s]
        ("about 0.3 ms"); used by the nonlinear model only.
    viscous_friction_n_s_per_m : float
        Viscous friction coefficient ``b`` of the piston seals [N s/m]. *Choice*: the paper
        says the models include only viscous friction but gives no value. 20 N s/m is small
        on purpose: at the disturbance's peak velocity 0.03 m * 2 pi * 1 Hz = 0.19 m/s it
        makes 3.8 N, less than 1 % of the 500 N set point, so it cannot mask the results.
    rated_current_a : float
        Rated (saturation) valve current [A]. *Reading/choice*: not stated in the paper; a
        +-10 V amplifier input over the 470 ohm coil gives about 21 mA, so 20 mA.
    """

    piston_area_m2: float = 2.13e-4  # a [m^2]
    bulk_modulus_pa: float = 7e8  # beta [Pa]
    # ct incl. kqp [(m^3/s)/Pa]; reading of "3.5 . 10- 12" beside the garbled "CI+k qp".
    total_leakage_m3_per_s_pa: float = 3.5e-12
    # kq = coeff * sqrt(ps - pm) [(m^3/s)/(A Pa^0.5)]; paper: "(ps - pm) . 2.79 . 10-5".
    flow_gain_coefficient: float = 2.79e-5
    moving_mass_kg: float = 1.3  # m [kg]
    coil_resistance_ohm: float = 470.0  # R [ohm]
    valve_time_constant_1_s: float = 5.7e-3  # T1 [s]
    valve_time_constant_2_s: float = 1.2e-3  # T2 [s]
    # T3 [s]; reading: Vt is not printed, so Vt = 4 beta ct T3 is derived from it.
    pressure_time_constant_s: float = 11.2e-3
    supply_pressure_pa: float = 70e5  # ps [Pa], paper's working point 70 bar
    return_pressure_pa: float = 0.0  # pr [Pa], 0 as implied by kq = coeff*sqrt(ps - pm)
    transport_delay_s: float = 0.3e-3  # valve -> cylinder fluid channels [s], "about 0.3 ms"
    # b [N s/m]; our choice (not in the paper): 3.8 N at 0.19 m/s, < 1 % of 500 N.
    viscous_friction_n_s_per_m: float = 20.0
    # [A]; reading/choice: not stated; +-10 V amplifier input / 470 ohm is about 21 mA.
    rated_current_a: float = 0.02

    def __post_init__(self) -> None:
        """Check every field is a finite real, and positive where physics demands it.

        Raises
        ------
        ValueError
            Naming the first offending field.
        """
        non_negative = {
            'return_pressure_pa',
            'transport_delay_s',
            'viscous_friction_n_s_per_m',
        }
        for item in fields(self):
            value = _require_real(item.name, getattr(self, item.name))
            if item.name in non_negative:
                if value < 0.0:
                    raise ValueError(f'{item.name} must be >= 0, got {value!r}')
            elif value <= 0.0:
                raise ValueError(f'{item.name} must be > 0, got {value!r}')
        if self.return_pressure_pa >= self.supply_pressure_pa:
            raise ValueError(
                f'return_pressure_pa ({self.return_pressure_pa!r}) must be below '
                f'supply_pressure_pa ({self.supply_pressure_pa!r})'
            )

    @property
    def total_volume_m3(self) -> float:
        """Total oil volume of both chambers ``Vt = 4 beta ct T3`` [m^3] (from alpha3 = 1/T3)."""
        return (
            4.0
            * self.bulk_modulus_pa
            * self.total_leakage_m3_per_s_pa
            * self.pressure_time_constant_s
        )

    @property
    def alpha1(self) -> float:
        """``alpha1 = 1/T1`` [1/s], eq. (9)."""
        return 1.0 / self.valve_time_constant_1_s

    @property
    def alpha2(self) -> float:
        """``alpha2 = 1/T2`` [1/s], eq. (9)."""
        return 1.0 / self.valve_time_constant_2_s

    @property
    def alpha3(self) -> float:
        """``alpha3 = 1/T3 = 4 beta ct / Vt`` [1/s], eq. (10)."""
        return 4.0 * self.bulk_modulus_pa * self.total_leakage_m3_per_s_pa / self.total_volume_m3

    @property
    def alpha4(self) -> float:
        """``alpha4 = 4 beta / Vt`` [Pa/m^3], eq. (11)."""
        return 4.0 * self.bulk_modulus_pa / self.total_volume_m3

    def flow_gain_at(self, pressure_difference_pa: float) -> float:
        """Servovalve flow gain ``kq`` at a load pressure difference.

        ``kq = coeff * sqrt(ps - pr - pm)``: the paper's ``coeff * sqrt(ps - pm)`` with the
        return pressure included (identical for the paper's ``pr = 0``).

        Parameters
        ----------
        pressure_difference_pa : float
            Load pressure difference ``pm = p1 - p2`` [Pa], ``pm < ps - pr``.

        Returns
        -------
        float
            Flow gain ``kq`` [(m^3/s)/A].

        Raises
        ------
        ValueError
            If ``pm`` is not finite or not below ``ps - pr`` (no flow into the loaded side).
        """
        pressure_difference = _require_real('pressure_difference_pa', pressure_difference_pa)
        drop_pa = self.supply_pressure_pa - self.return_pressure_pa - pressure_difference
        if drop_pa <= 0.0:
            raise ValueError(
                f'pressure_difference_pa ({pressure_difference!r}) must be below '
                f'ps - pr ({self.supply_pressure_pa - self.return_pressure_pa!r})'
            )
        return self.flow_gain_coefficient * math.sqrt(drop_pa)


#: The design model's constants as ``force_controller`` parameters: parameter name ->
#: ConradJensenParameters field (the controller declares them, the force identification
#: pushes them).
DESIGN_MODEL_FIELDS = {
    'model_valve_time_constant_1_s': 'valve_time_constant_1_s',
    'model_valve_time_constant_2_s': 'valve_time_constant_2_s',
    'model_pressure_time_constant_s': 'pressure_time_constant_s',
    'model_total_leakage_m3_per_s_pa': 'total_leakage_m3_per_s_pa',
    'model_flow_gain_coefficient': 'flow_gain_coefficient',
    'model_piston_area_m2': 'piston_area_m2',
    'model_supply_pressure_pa': 'supply_pressure_pa',
}


def _read_only(array: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Return a float64 copy of ``array`` that cannot be written, so frozen means frozen."""
    result = np.array(array, dtype=np.float64)
    result.setflags(write=False)
    return result


@dataclass(frozen=True)
class LinearModel:
    """The paper's linear state-space model at one working point, eqs. (1), (2), (12)-(14).

    ``dx/dt = A x + B i + E_velocity dv/dt``,
    ``F = C x + D_acceleration d2v/dt2``,
    with ``x = [q + T2 dq/dt, q, pm]`` ([m^3/s], [m^3/s], [Pa]) and input the valve current
    ``i`` [A]. For the paper's voltage input ``u = R i`` use ``B / R``.

    Attributes
    ----------
    A : ndarray, shape (3, 3)
        ``[[-a1, 0, 0], [a2, -a2, 0], [0, a4, -a3]]``; rows in [1/s] except
        ``A[2, 1] = alpha4`` [Pa/m^3].
    B : ndarray, shape (3, 1)
        ``[a1 kq, 0, 0]^T`` [(m^3/s^2)/A].
    C : ndarray, shape (1, 3)
        ``[0, 0, a]`` [m^2] (force from ``pm``).
    E_velocity : ndarray, shape (3, 1)
        ``[0, 0, -alpha4 a]^T`` [Pa/m]: rod velocity disturbance ``dv/dt`` [m/s].
    D_acceleration : ndarray, shape (1, 1)
        ``[[-m]]`` [kg]: rod acceleration ``d2v/dt2`` [m/s^2] acting on the output.
    working_force_n : float
        Force of the working point [N].
    pressure_difference_pa : float
        ``pm0 = working_force / a`` [Pa] at which ``kq`` is evaluated.
    flow_gain_m3_per_s_a : float
        ``kq`` at the working point [(m^3/s)/A].
    """

    A: npt.NDArray[np.float64]
    B: npt.NDArray[np.float64]
    C: npt.NDArray[np.float64]
    E_velocity: npt.NDArray[np.float64]
    D_acceleration: npt.NDArray[np.float64]
    working_force_n: float
    pressure_difference_pa: float
    flow_gain_m3_per_s_a: float


def linear_state_space(
    params: ConradJensenParameters,
    working_force_n: float = _DEFAULT_WORKING_FORCE_N,
) -> LinearModel:
    """Build the paper's linear model with the valve current as input.

    Parameters
    ----------
    params : ConradJensenParameters
        Actuator constants.
    working_force_n : float, optional
        Rod force of the working point [N] (default 500 N, the paper's set point); ``kq``
        is evaluated at ``pm0 = working_force_n / a``.

    Returns
    -------
    LinearModel
        ``A`` (3, 3), ``B`` (3, 1), ``C`` (1, 3), ``E_velocity`` (3, 1),
        ``D_acceleration`` (1, 1) and the working point.

    Raises
    ------
    ValueError
        If the working force is not finite or ``pm0`` is not below ``ps - pr``.

    Notes
    -----
    Model of eqs. (3)-(5) in the states of eqs. (6)-(8)::

        dx1/dt = -a1 x1 + a1 kq i             ((1 + T1 s) x1 = kq i)
        dx2/dt = a2 x1 - a2 x2                ((1 + T2 s) q = x1)
        dx3/dt = a4 x2 - a3 x3 - a4 a dv/dt   (eq. (5) times 4 beta / Vt)

    This is an incremental (small-signal) model: ``ct`` contains the valve's flow-pressure
    coefficient ``kqp``, so absolute steady values (e.g. the current that holds 500 N) are
    only approximate; increments about the working point are what it predicts.
    """
    force = _require_real('working_force_n', working_force_n)
    pressure_difference_pa = force / params.piston_area_m2
    try:
        flow_gain = params.flow_gain_at(pressure_difference_pa)
    except ValueError as error:
        raise ValueError(
            f'working_force_n ({force!r}) needs pm = {pressure_difference_pa!r} Pa, '
            f'which is not below ps - pr: {error}'
        ) from None
    a1, a2, a3, a4 = params.alpha1, params.alpha2, params.alpha3, params.alpha4
    area = params.piston_area_m2
    return LinearModel(
        A=_read_only([[-a1, 0.0, 0.0], [a2, -a2, 0.0], [0.0, a4, -a3]]),  # eq. (12)
        B=_read_only([[a1 * flow_gain], [0.0], [0.0]]),  # eq. (13), input i = u / R
        C=_read_only([[0.0, 0.0, area]]),  # eq. (14)
        E_velocity=_read_only([[0.0], [0.0], [-a4 * area]]),  # -a dv/dt in eq. (5)
        D_acceleration=_read_only([[-params.moving_mass_kg]]),  # -m d2v/dt2 in eq. (4)
        working_force_n=force,
        pressure_difference_pa=pressure_difference_pa,
        flow_gain_m3_per_s_a=flow_gain,
    )


def dc_gain_force_per_current(
    params: ConradJensenParameters,
    working_force_n: float = _DEFAULT_WORKING_FORCE_N,
) -> float:
    """Static gain of the linear model from valve current to rod force.

    ``-C A^-1 B = a kq / ct``: at rest the valve flow ``kq i`` equals the leakage ``ct pm``.

    Parameters
    ----------
    params : ConradJensenParameters
        Actuator constants.
    working_force_n : float, optional
        Working-point force [N] at which ``kq`` is evaluated (default 500 N).

    Returns
    -------
    float
        ``a kq / ct`` [N/A].
    """
    model = linear_state_space(params, working_force_n)
    return (
        params.piston_area_m2 * model.flow_gain_m3_per_s_a / params.total_leakage_m3_per_s_pa
    )
