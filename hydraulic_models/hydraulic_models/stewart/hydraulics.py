"""The six hydraulic actuators of the Stewart platform (thesis section 4.1, Table 4.1).

One definition shared by the simulated plant and the backstepping controller. Each leg is a
single-rod cylinder driven by a critically centred four-way servovalve whose dynamics the
thesis neglects: spool opening ``xv = ka u``. Orifice flows with the source's sign logic
(``Pr`` the return pressure, 0 in the thesis)::

    xv >= 0:  Q1 = Cd w xv sqrt(2/rho (Ps - P1)),   Q2 = Cd w xv sqrt(2/rho (P2 - Pr))
    xv <  0:  Q1 = Cd w xv sqrt(2/rho (P1 - Pr)),   Q2 = Cd w xv sqrt(2/rho (Ps - P2))

``Q1`` flows into the cap-side chamber 1, ``Q2`` out of the rod-side chamber 2. Pressure
build-up (``xL = l - l0`` the piston displacement, ``c_il`` optional internal leakage)::

    P1' = beta / V1 (Q1 - A1 xL' - c_il (P1 - P2)),   V1 = V10 + A1 xL
    P2' = beta / V2 (-Q2 + A2 xL' + c_il (P1 - P2)),  V2 = V20 - A2 xL
    FL = P1 A1 - P2 A2

The thesis sets ``V10 = 0``, ``V20 = A2 l0``: chamber 1 would be infinitely stiff with the
piston at the bottom, where the platform starts. We add a dead volume (valve block, hoses)
to both chambers: ``V10 = Vd``, ``V20 = A2 stroke + Vd``, ``Vd = 5e-5 m^3`` (50 cm^3; our
choice, about 1 m of 8 mm hose). Neither the servo amplifier gain ``ka`` nor a rated
current is given: we choose a 10 mA rated current opening the spool by 1 mm
(``ka = 0.1 m/A``), enough for 0.6 m/s of leg speed at 2.5 MPa across each orifice.

``sqrt`` is regularised below ``laminar_transition_pa`` by the odd cubic of
:func:`hydraulic_models.orifice.signed_root` (value and slope match at the transition,
finite slope at zero), so the pressure Jacobian stays bounded at ``P = Ps`` or ``P = Pr``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ['StewartActuatorParameters']


@dataclass(frozen=True)
class StewartActuatorParameters:
    """Table 4.1 plus our documented choices (SI).

    Attributes
    ----------
    cap_area_m2, rod_area_m2 : float
        ``A1 = 8.0425e-4``, ``A2 = 3.9408e-4`` (Table 4.1) [m^2].
    bulk_modulus_pa : float
        ``beta_e = 1.379e9`` (Table 4.1) [Pa].
    discharge_coefficient : float
        ``Cd = 0.61`` (Table 4.1).
    area_gradient_m : float
        ``w = 0.02`` (Table 4.1) [m].
    density_kg_m3 : float
        ``rho = 800`` (Table 4.1) [kg/m^3].
    supply_pressure_pa : float
        ``Ps = 6.5e6`` (Table 4.1; 6.52e6 in the experiment) [Pa].
    return_pressure_pa : float
        ``Pr = 0`` (section 4.1) [Pa].
    stroke_m : float
        Piston stroke; ``V20 = A2 l0`` makes it ``l0 = 0.6079`` [m].
    dead_volume_m3 : float
        Dead volume added to each chamber (our choice, see module docstring) [m^3].
    servo_gain_m_per_a : float
        ``ka``: spool opening per ampere (our choice) [m/A].
    rated_current_a : float
        Largest valve current (our choice) [A].
    internal_leakage_m3_per_s_pa : float
        Cross-piston leakage ``c_il`` (not in Table 4.1: 0 by default) [(m^3/s)/Pa].
    laminar_transition_pa : float
        Below this pressure drop the orifice ``sqrt`` is regularised [Pa].
    """

    cap_area_m2: float = 8.0425e-4
    rod_area_m2: float = 3.9408e-4
    bulk_modulus_pa: float = 1.379e9
    discharge_coefficient: float = 0.61
    area_gradient_m: float = 0.02
    density_kg_m3: float = 800.0
    supply_pressure_pa: float = 6.5e6
    return_pressure_pa: float = 0.0
    stroke_m: float = 0.6079
    dead_volume_m3: float = 5e-5
    servo_gain_m_per_a: float = 0.1
    rated_current_a: float = 0.01
    internal_leakage_m3_per_s_pa: float = 0.0
    laminar_transition_pa: float = 1e5

    def __post_init__(self) -> None:
        for name in ('cap_area_m2', 'rod_area_m2', 'bulk_modulus_pa', 'discharge_coefficient',
                     'area_gradient_m', 'density_kg_m3', 'supply_pressure_pa', 'stroke_m',
                     'dead_volume_m3', 'servo_gain_m_per_a', 'rated_current_a',
                     'laminar_transition_pa'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be finite and > 0, got {value!r}')
        if not (math.isfinite(self.return_pressure_pa)
                and 0.0 <= self.return_pressure_pa < self.supply_pressure_pa):
            raise ValueError(f'return_pressure_pa must be in [0, supply_pressure_pa), got '
                             f'{self.return_pressure_pa!r}')
        if not (math.isfinite(self.internal_leakage_m3_per_s_pa)
                and self.internal_leakage_m3_per_s_pa >= 0):
            raise ValueError('internal_leakage_m3_per_s_pa must be finite and >= 0')
        if self.rod_area_m2 >= self.cap_area_m2:
            raise ValueError('rod_area_m2 must be below cap_area_m2 (single-rod cylinder)')

    @property
    def orifice_coefficient(self) -> float:
        """``Cd w sqrt(2 / rho)``: flow per metre of spool opening per sqrt(Pa)."""
        return self.discharge_coefficient * self.area_gradient_m * math.sqrt(
            2.0 / self.density_kg_m3)

    @property
    def max_force_n(self) -> float:
        """``Ps A1``: largest extending force (5228 N; the thesis quotes 5244 N at 6.52 MPa)."""
        return self.supply_pressure_pa * self.cap_area_m2

    def volumes(self, displacement_m):
        """Chamber volumes ``(V1, V2)`` at piston displacement ``xL`` [m^3]."""
        v1 = self.dead_volume_m3 + self.cap_area_m2 * displacement_m
        v2 = self.dead_volume_m3 + self.rod_area_m2 * (self.stroke_m - displacement_m)
        return v1, v2

