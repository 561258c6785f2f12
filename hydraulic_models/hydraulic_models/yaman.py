"""Constants of the Yaman (2024) spring-and-LVDT active force sensor rig, in SI units.

Source: Yaman (2024) [1]_ (readings summarised in ``docs/references.md``). The valve/cylinder
data (Table 1) are Keles & Ercan's (2002) rig, which the paper reuses. Shared by the plant
model and the controller; ROS-free.

Readings of garbled or contradictory values (each chosen, with the reason):

* Table 1 ``A = 2.69E4 m^2`` is read as ``2.69e-4 m^2``: the cylinder data (bore 24 mm, rod
  12.8 mm) give 445 / 318 mm^2 per side; 269 mm^2 is the order of an equal-area figure and
  a positive exponent is impossible for a 24 mm bore.
* Table 1's first ``B (Pa)`` column is the bulk modulus ``beta = 1.72e9 Pa`` (Pa cannot be
  a damping); the second ``B (N/m/s) = 295`` is the load damping.
* ``Kh = 2.48e-6 m^3/(s mA) = 2.48e-3 m^3/(s A)``: at the rated 13.25 mA the unloaded piston
  speed is ``Kh I / A = 0.122 m/s`` - the "125 cm/s" of the text read as 12.5 cm/s.
* Spring rate: Fig. 5 (the only measurement) gives about 1 kgf/mm; the text's "60 um of
  displacement ~ 1 kgf" would be 16.7 kgf/mm. We take **1 kgf/mm = 9806.65 N/m**: a coil
  spring of 3 mm wire on a 52 mm diameter has ``k = G d^4 / (8 D^3 n) ~ 6.8 kN/m / n``
  (G = 79 GPa, D = 49 mm mean, n active coils): even 1 kgf/mm needs n = 0.7 (the stated
  wire or coil size is probably off too), but 16.7 kgf/mm would need n = 0.04. The measured
  Fig. 5 wins; the "60 um ~ 1 kgf" most likely belongs to the display coefficient of Fig. 14.
* Rated current ``Imax = 13.25 mA`` (manufacturer); the text's "flow constant from 13.6 mA"
  is the measured saturation - within 3 %; we saturate at 13.25 mA.
* LVDT resolution: HBM W20, 2.5 V/cm, read by a 12-bit +-10 V channel (4.883 mV/count):
  ``20 V / 4096 / 250 V/m = 19.53 um`` per count.
* Kp = 20 of the PKON program is read as dimensionless (ADC counts in, DAC counts out, both
  4.88 mV per count, i.e. V/V): ``i = Kp * sensor_gain * amplifier_gain * error``.
* The servo amplifier's gain (5-190 mA/V adjustable) is not given for the experiments. We
  identify it from the one figure that fixes it, the piston step time constant (0.065-0.075 s
  at Kp = 20): ``tau = A / (Kh Kp Ks Ga)`` with the piston transducer ``Ks = 67.68 V/m``
  gives ``Ga = 1.145 mA/V`` at 0.070 s (below the amplifier's stated range: noted, not
  hidden). So the piston time constant is a *consistency check* of this identification,
  not an independent validation; the force-sensor results are predictions.

References
----------
.. [1] K. Yaman, "Design and testing of a cost-effective active force sensor with servo
   control", Journal of Polytechnic (Politeknik Dergisi) 27(6): 2105-2116, 2024,
   DOI 10.2339/politeknik.1337734 (see ``docs/references.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ['KGF_N', 'YamanParameters', 'identified_amplifier_gain_a_per_v']

#: One kilogram-force [N].
KGF_N = 9.80665


@dataclass(frozen=True)
class YamanParameters:
    """Table 1 and the rig's instruments (SI)."""

    piston_area_m2: float = 2.69e-4                 # A, Table 1 (reading of "2.69E4")
    piston_side_area_m2: float = 4.45e-4            # A1, cylinder data (single-rod)
    annulus_area_m2: float = 3.18e-4                # A2, cylinder data (rod side)
    half_volume_m3: float = 3.43e-5                 # V, half-cylinder volume, Table 1
    bulk_modulus_pa: float = 1.72e9                 # beta, Table 1 ("B (Pa)")
    load_damping_n_s_per_m: float = 295.0           # B, Table 1
    piston_mass_kg: float = 0.85                    # M, Table 1
    valve_flow_gain_m3_per_s_a: float = 2.48e-3     # Kh = 2.48e-6 m^3/(s mA), Table 1
    pressure_sensitivity_m3_per_s_pa: float = 1.72e-12  # K2, Table 1 (C2 = Ke' = K3 = 0)
    valve_natural_frequency_rad_s: float = 1256.64  # omega_n (200 Hz), manufacturer
    valve_damping_ratio: float = 0.7                # zeta, manufacturer
    rated_current_a: float = 13.25e-3               # Imax, manufacturer
    supply_pressure_pa: float = 100e5               # 100 bar
    spring_rate_n_per_m: float = 1.0 * KGF_N * 1e3  # 1 kgf/mm, Fig. 5 (see module notes)
    lvdt_gain_v_per_m: float = 250.0                # HBM W20: 2.5 V/cm
    lvdt_stroke_m: float = 0.02                     # +-2 cm
    position_transducer_gain_v_per_m: float = 67.68  # SENSOTEC DCDT: 1.716 V/inch
    adc_count_v: float = 20.0 / 4096                # 12 bits over +-10 V [V/count]
    proportional_gain: float = 20.0                 # Kp of PKON [V/V]
    control_rate_hz: float = 400.0                  # PKON: about 400 samples/s
    piston_time_constant_s: float = 0.070           # Fig. 12: 0.065-0.075 s at Kp = 20

    @property
    def lvdt_resolution_m(self) -> float:
        """Deflection per ADC count: 19.53 um."""
        return self.adc_count_v / self.lvdt_gain_v_per_m

    @property
    def piston_speed_per_current_m_s_a(self) -> float:
        """Unloaded piston speed per valve current, ``Kh / A`` [m/(s A)]."""
        return self.valve_flow_gain_m3_per_s_a / self.piston_area_m2


def identified_amplifier_gain_a_per_v(params: YamanParameters = YamanParameters()) -> float:
    """Servo amplifier gain [A/V] that gives the paper's piston time constant at Kp = 20.

    ``tau = 1 / (Kp Ks Ga Kh / A)`` for a proportional position loop around the
    integrating piston (valve dynamics neglected), solved for ``Ga``.
    """
    loop_per_ga = (params.proportional_gain * params.position_transducer_gain_v_per_m
                   * params.piston_speed_per_current_m_s_a)
    return 1.0 / (params.piston_time_constant_s * loop_per_ga)
