"""Spring-and-LVDT active force sensor between two servovalve pistons (Yaman 2024), PWM-driven.

Two identical valve-cylinder units (Table 1, :class:`~hydraulic_models.yaman.YamanParameters`)
face each other; a spring sits between their rods. Positions ``y_c`` (controlled piston) and
``y_d`` (disturbance piston) are both counted positive *towards* the spring, so the spring
deflection (compression) is ``delta = y_c + y_d`` and each piston feels ``-k delta``.
Per unit, the paper's linear model (eqs. (1)-(4)), with ``C2 = Ke' = K3 = 0`` of Table 1 and
the spring as the external force ``Fe = -k delta``::

    x'' = wn^2 (u - x) - 2 zeta wn x'           valve, eq. (2); x: spool as equivalent current [A]
    QL  = Kh x - K2 PL                           eq. (1)
    PL' = (2 beta / V) (QL - A y')               eq. (3)
    M y'' + B y' = PL A - k delta                eq. (4)

``u`` is the coil current, saturated at the rated current (the flow saturation the text
reports from 13.6 mA; saturating the coil current rather than the spool keeps the model
linear between input switches and differs only while the spool overshoots, 4.6 % at
zeta = 0.7).

* Controlled unit: its coil is driven by the PWM pulse train of the commanded mean current
  (:mod:`hydraulic_plant_sim.core.pwm`), or by the mean current itself with PWM off.
* Disturbance unit: its own digital position loop at ``disturbance_loop_rate_hz`` follows
  ``r(t) = amplitude sin(2 pi f (t - start))`` (0 before ``start``), with velocity feed-forward
  ``(A / Kh) r'``, gain ``disturbance_gain_a_per_m``, clamped to the rated current, on the
  exact position (it is the test input, not the object of study).
* LVDT: the deflection read by a 12-bit channel, rounded to ``lvdt_resolution_m`` (19.53 um)
  and limited to the +-20 mm stroke. Force = spring rate x *measured* deflection.

Single-rod option (``single_rod_areas``, off by default): the rig's cylinders are single-rod
(piston side ``A1`` = 445 mm^2, annulus ``A2`` = 318 mm^2, the source's cylinder data) where
Table 1 gives one area. Each unit then carries both chamber pressures (deviations ``p1, p2``
from the operating point) instead of ``PL``; the valve is the same symmetric linearised valve,
split per port with ``Kc = 2 K2`` (so that ``QL = (Q1 + Q2) / 2 = Kh x - K2 PL``)::

    Q1  = Kh x - Kc p1,          p1' = (beta / V) (Q1 - A1 y')
    Q2  = Kh x + Kc p2,          p2' = (beta / V) (A2 y' - Q2)
    M y'' + B y' = A1 p1 - A2 p2 - k delta

with ``V`` = Table 1's half volume for either chamber (the line volumes are not given, and the
half-stroke oil alone, 15.8 / 11.3 cm^3, is under half of it). With ``A1 = A2 = A`` this is the
single-area model exactly (``p1 - p2`` obeys eq. (3), ``p1 + p2`` decays unseen). It stays
linear, so the exact integration below holds unchanged (12 states). Operating point: ``x = 0``
with the chambers at ``p1,0 = ps A2 / (A1 + A2)``, ``p2,0 = ps A1 / (A1 + A2)`` (force balance,
sum ``ps`` as in the symmetric case); each chamber's absolute pressure is kept in ``[0, ps]``.
The unloaded speed per spool is then ``Kh (A1 + A2) / (A1^2 + A2^2)``: the piston moves like
one of 392 mm^2, not 269 mm^2. The disturbance loop's feed-forward keeps Table 1's ``A``.

Physical limits (:mod:`hydraulic_plant_sim.core.limits`; reported per step for either unit,
and counted):

* end stops: the cylinders' 71.2 mm stroke (the source's cylinder data), read as
  ``y = 0`` at mid stroke, so each piston is free in ``+-35.6 mm``; beyond, a stiff one-sided
  spring-damper ``k e + c de/dt`` on the piston (1e7 N/m, 5.8e3 N s/m: critically damped for
  the 0.85 kg piston);
* flow saturation: the text's "flow constant from 13.6 mA" read as the spool's full opening:
  the spool (as equivalent current) may overshoot it, the flow ``Kh sat(x)`` does not;
* pressures: with the model's symmetric chambers ``p1,2 = (ps +- PL) / 2`` both stay in
  ``[0, ps]`` while ``|PL| <= ps``. At that bound the low chamber is at the cavitation floor
  (0 Pa, tank) and the high one at supply, so the load pressure is clamped to ``+-ps``
  (flagged as cavitation). A relief valve set at or above supply cannot act before that in
  this linear model (the high chamber reaches ``ps`` only with the low one at 0), so this
  model has no relief parameter;
* valve saturation: the coil current clamp at the rated current and, with PWM, a mean
  command at 100 % duty (:meth:`PwmConfig.saturates`).

Integration: the model is linear time-invariant with inputs piecewise constant between
events (PWM edges, carrier period starts, disturbance-loop samples, command changes), so each
constant piece is advanced *exactly* with the matrix exponential of the augmented system
``[[A, B], [0, 0]]`` - no sub-step error, whatever the edge times. Pieces of common lengths
(whole steps) reuse cached exponentials. A piece that starts or ends beyond a limit is
redone in exact sub-pieces of at most ``limit_substep_s`` with the limits applied between
them (operator splitting: first order in the sub-piece, converged at the 20 us default, see
the core tests); so wherever no limit is active the result is the exact one, unchanged.
(Limits are detected at piece ends, at most one simulator step apart and closer at every PWM
edge.)
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hydraulic_models.yaman import YamanParameters

from hydraulic_plant_sim.core.limits import (LIMIT_CAVITATION, LIMIT_END_STOP_EXTENDED,
                                             LIMIT_END_STOP_RETRACTED, LIMIT_SPOOL_SATURATED,
                                             LIMIT_VALVE_SATURATED, LimitCounter)
from hydraulic_plant_sim.core.plant_model import require_step_length
from hydraulic_plant_sim.core.pwm import EDGE_TOLERANCE_S, PwmModulator
from hydraulic_plant_sim.core.pwm_force_sensor_config import PwmForceSensorConfig

# PwmForceSensorConfig lives in pwm_force_sensor_config (the configuration); imported from
# here as before.
__all__ = ['PwmForceSensorConfig', 'PwmForceSensorMeasurement', 'PwmForceSensorModel',
           'state_matrices', 'STATE_NAMES', 'SINGLE_ROD_STATE_NAMES', 'chamber_operating_point']

#: Order of the 10 states: controlled unit then disturbance unit.
STATE_NAMES = ('spool_c', 'spool_rate_c', 'position_c', 'velocity_c', 'pressure_c',
               'spool_d', 'spool_rate_d', 'position_d', 'velocity_d', 'pressure_d')
#: With ``single_rod_areas``: ``pressure_*`` is the piston-side chamber ``p1`` and two states
#: follow, the annulus chambers ``p2`` (all deviations from the operating point).
SINGLE_ROD_STATE_NAMES = STATE_NAMES + ('annulus_pressure_c', 'annulus_pressure_d')
_X, _XD, _Y, _V, _P = range(5)
_D = 5  # offset of the disturbance unit
_P2 = 10  # annulus pressure of the controlled unit (single-rod); + 1: disturbance unit


class PwmForceSensorMeasurement(NamedTuple):
    time_s: float
    deflection_m: float              # LVDT reading (quantised, limited to the stroke) [m]
    true_deflection_m: float         # y_c + y_d [m]
    force_n: float                   # spring rate x measured deflection [N]
    control_position_m: float        # y_c [m]
    disturbance_position_m: float    # y_d [m]
    disturbance_reference_m: float   # r(t) of the disturbance loop [m]
    valve_current_a: float           # controlled coil current at this instant (PWM output) [A]
    valve_current_mean_a: float      # commanded mean current [A]
    disturbance_current_a: float     # disturbance valve current [A]
    pressure_c_pa: float             # load pressure of the controlled unit [Pa] (p1 - p2)
    limits_active: int = 0           # either unit, over the last step (core.limits bits)


def chamber_operating_point(params: YamanParameters) -> tuple[float, float]:
    """Single-rod: the chambers' absolute pressures ``(p1,0, p2,0)`` at rest [Pa]."""
    a1, a2 = params.piston_side_area_m2, params.annulus_area_m2
    return (params.supply_pressure_pa * a2 / (a1 + a2),
            params.supply_pressure_pa * a1 / (a1 + a2))


def state_matrices(params: YamanParameters,
                   single_rod_areas: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of ``s' = A s + B [u_c, u_d]`` in the order of :data:`STATE_NAMES`
    (:data:`SINGLE_ROD_STATE_NAMES` with ``single_rod_areas``)."""
    if single_rod_areas:
        return _single_rod_matrices(params)
    wn, zeta = params.valve_natural_frequency_rad_s, params.valve_damping_ratio
    hydraulic = 2.0 * params.bulk_modulus_pa / params.half_volume_m3    # 2 beta / V, eq. (3)
    area, mass = params.piston_area_m2, params.piston_mass_kg
    k = params.spring_rate_n_per_m
    a = np.zeros((10, 10))
    b = np.zeros((10, 2))
    for unit, offset in enumerate((0, _D)):
        other = _D - offset
        x, xd, y, v, p = (offset + i for i in (_X, _XD, _Y, _V, _P))
        a[x, xd] = 1.0
        a[xd, x] = -wn * wn
        a[xd, xd] = -2.0 * zeta * wn
        b[xd, unit] = wn * wn
        a[y, v] = 1.0
        a[v, v] = -params.load_damping_n_s_per_m / mass
        a[v, p] = area / mass
        a[v, y] = -k / mass                      # spring: -k (y_c + y_d)
        a[v, other + _Y] = -k / mass
        a[p, x] = hydraulic * params.valve_flow_gain_m3_per_s_a
        a[p, p] = -hydraulic * params.pressure_sensitivity_m3_per_s_pa
        a[p, v] = -hydraulic * area
    return a, b


def _single_rod_matrices(params: YamanParameters) -> tuple[np.ndarray, np.ndarray]:
    wn, zeta = params.valve_natural_frequency_rad_s, params.valve_damping_ratio
    chamber = params.bulk_modulus_pa / params.half_volume_m3           # beta / V per chamber
    a1, a2, mass = params.piston_side_area_m2, params.annulus_area_m2, params.piston_mass_kg
    kh, kc = params.valve_flow_gain_m3_per_s_a, 2.0 * params.pressure_sensitivity_m3_per_s_pa
    k = params.spring_rate_n_per_m
    a = np.zeros((12, 12))
    b = np.zeros((12, 2))
    for unit, offset in enumerate((0, _D)):
        other = _D - offset
        x, xd, y, v, p1 = (offset + i for i in (_X, _XD, _Y, _V, _P))
        p2 = _P2 + unit
        a[x, xd] = 1.0
        a[xd, x] = -wn * wn
        a[xd, xd] = -2.0 * zeta * wn
        b[xd, unit] = wn * wn
        a[y, v] = 1.0
        a[v, v] = -params.load_damping_n_s_per_m / mass
        a[v, p1] = a1 / mass
        a[v, p2] = -a2 / mass
        a[v, y] = -k / mass
        a[v, other + _Y] = -k / mass
        a[p1, x] = chamber * kh
        a[p1, p1] = -chamber * kc
        a[p1, v] = -chamber * a1
        a[p2, x] = -chamber * kh
        a[p2, p2] = -chamber * kc
        a[p2, v] = chamber * a2
    return a, b


class PwmForceSensorModel:
    """The rig, stepped by the simulator: ``step(mean_current_a, dt_s)``, ``measurement()``."""

    def __init__(self, config: PwmForceSensorConfig) -> None:
        self.state = np.zeros(12 if config.single_rod_areas else 10)
        self._time_s = 0.0
        self._mean_current_a = 0.0
        self._coil_current_a = 0.0
        self._disturbance_current_a = 0.0
        self._next_disturbance_sample_s = 0.0
        self._config = config
        self._pwm = PwmModulator(config.pwm, 0.0)
        self._limits_active = 0
        self.limit_counter = LimitCounter()
        self._build(config)

    # --- configuration -------------------------------------------------------------------
    def _build(self, config: PwmForceSensorConfig) -> None:
        self._a, self._b = state_matrices(config.params, config.single_rod_areas)
        self._single_rod = config.single_rod_areas
        self._cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        params = config.params
        self._half_stroke_m = 0.5 * config.cylinder_stroke_m
        self._spool_limit_a = config.flow_saturation_current_a
        self._pressure_limit_pa = params.supply_pressure_pa
        # Per unit of spool excess [A] the load pressure rate the saturated flow lacks.
        self._flow_pressure_gain = 2.0 * params.bulk_modulus_pa / params.half_volume_m3 \
            * params.valve_flow_gain_m3_per_s_a
        if self._single_rod:
            # Per chamber: beta Kh / V; deviations allowed between -p0 (0 Pa) and ps - p0.
            self._flow_pressure_gain *= 0.5
            p10, p20 = chamber_operating_point(params)
            self._chamber_bounds = ((_P, -p10, params.supply_pressure_pa - p10),
                                    (_D + _P, -p10, params.supply_pressure_pa - p10),
                                    (_P2, -p20, params.supply_pressure_pa - p20),
                                    (_P2 + 1, -p20, params.supply_pressure_pa - p20))

    @property
    def config(self) -> PwmForceSensorConfig:
        return self._config

    @property
    def time_s(self) -> float:
        """Model time [s], 0 at the start, advanced by :meth:`step`."""
        return self._time_s

    def reconfigure(self, config: PwmForceSensorConfig) -> None:
        """New parameters, same state; a new carrier frequency starts a period now."""
        if config.single_rod_areas != self._config.single_rod_areas:
            raise ValueError('single_rod_areas cannot change on a running model (the states '
                             'differ); build a new model')
        if config.params != self._config.params or \
                config.cylinder_stroke_m != self._config.cylinder_stroke_m or \
                config.flow_saturation_current_a != self._config.flow_saturation_current_a:
            self._build(config)
        self._pwm.reconfigure(config.pwm, self._time_s)
        if config.disturbance_loop_rate_hz != self._config.disturbance_loop_rate_hz:
            self._next_disturbance_sample_s = self._time_s
        self._config = config

    # --- disturbance piston ----------------------------------------------------------------
    def disturbance_reference(self, t_s: float) -> tuple[float, float]:
        """``(r, r')`` of the disturbance piston at ``t_s`` [m, m/s]."""
        config = self._config
        if not config.disturbance_enabled or t_s < config.disturbance_start_s:
            return 0.0, 0.0
        omega = 2.0 * math.pi * config.disturbance_frequency_hz
        phase = omega * (t_s - config.disturbance_start_s)
        return (config.disturbance_amplitude_m * math.sin(phase),
                config.disturbance_amplitude_m * omega * math.cos(phase))

    def _disturbance_sample(self) -> None:
        config, params = self._config, self._config.params
        reference, rate = self.disturbance_reference(self._time_s)
        feed_forward = rate / params.piston_speed_per_current_m_s_a
        current = config.disturbance_gain_a_per_m * (reference - self.state[_D + _Y]) \
            + feed_forward
        limit = params.rated_current_a
        self._disturbance_current_a = max(-limit, min(limit, current))
        if abs(current) >= limit:
            self._limits_active |= LIMIT_VALVE_SATURATED

    # --- integration -------------------------------------------------------------------------
    def _transition(self, duration_s: float) -> tuple[np.ndarray, np.ndarray]:
        key = round(duration_s, 12)
        cached = self._cache.get(key)
        if cached is not None:
            return cached
        n = len(self._a)
        augmented = np.zeros((n + 2, n + 2))
        augmented[:n, :n] = self._a * duration_s
        augmented[:n, n:] = self._b * duration_s
        from scipy.linalg import expm     # here: plant_sim's other models do not need scipy

        exponential = expm(augmented)
        result = (exponential[:n, :n].copy(), exponential[:n, n:].copy())
        if len(self._cache) < 256:
            self._cache[key] = result
        return result

    def _advance(self, duration_s: float, coil_current_a: float) -> None:
        limit = self._config.params.rated_current_a
        u = np.array([max(-limit, min(limit, coil_current_a)), self._disturbance_current_a])
        phi, gamma = self._transition(duration_s)
        start = self.state
        state = phi @ start + gamma @ u
        if self._beyond_limits(start) or self._beyond_limits(state):
            state = self._advance_limited(start, duration_s, u)
        self.state = state
        self._time_s += duration_s

    def _beyond_limits(self, state: np.ndarray) -> bool:
        """Whether a state is at or past a limit (then the exact linear step is not valid)."""
        stroke, spool, pressure = self._half_stroke_m, self._spool_limit_a, \
            self._pressure_limit_pa
        if self._single_rod:
            return (abs(state[_Y]) > stroke or abs(state[_D + _Y]) > stroke
                    or abs(state[_X]) > spool or abs(state[_D + _X]) > spool
                    or any(not low < state[i] < high for i, low, high in self._chamber_bounds))
        return (abs(state[_Y]) > stroke or abs(state[_D + _Y]) > stroke
                or abs(state[_X]) > spool or abs(state[_D + _X]) > spool
                or abs(state[_P]) >= pressure or abs(state[_D + _P]) >= pressure)

    def _advance_limited(self, state: np.ndarray, duration_s: float,
                         u: np.ndarray) -> np.ndarray:
        """Exact linear sub-pieces with the limits applied between them (operator splitting).

        After each sub-piece of length ``h``: the load pressure loses what the flow beyond
        full opening would have added (``2 beta Kh / V (x - sat(x)) h``, the spool taken at
        the sub-piece's mean), the end stop's spring-damper pushes the piston back (its impulse
        on the velocity, and the position advanced with that new velocity: semi-implicit
        Euler, stable for ``omega_c h < 2``, here 0.07) and the load pressure is kept in
        ``+-ps``.
        """
        config = self._config
        count = max(1, math.ceil(duration_s / config.limit_substep_s - 1e-9))
        h = duration_s / count
        phi, gamma = self._transition(h)
        forced = gamma @ u
        stroke, spool_limit = self._half_stroke_m, self._spool_limit_a
        pressure_limit = self._pressure_limit_pa
        flow_gain = self._flow_pressure_gain * h
        stiffness = config.end_stop_stiffness_n_per_m
        damping = config.end_stop_damping_n_s_per_m
        inverse_mass_h = h / config.params.piston_mass_kg
        limits = 0
        single_rod = self._single_rod
        # The limits are checked and applied on Python floats (``tolist``): the same IEEE
        # operations as on numpy scalars, bit for bit, at a fraction of the cost - this loop
        # runs 50 times per 1 ms piece wherever the spool overshoots full opening (most steps
        # at 100 Hz PWM), and numpy scalar indexing and arithmetic were most of its time.
        values = state.tolist()
        for _ in range(count):
            previous = values
            state = phi.dot(state)
            state += forced
            values = state.tolist()
            for offset in (0, _D):
                spool = 0.5 * (previous[offset + _X] + values[offset + _X])
                if abs(spool) > spool_limit:
                    limits |= LIMIT_SPOOL_SATURATED
                    excess = flow_gain * (spool - math.copysign(spool_limit, spool))
                    values[offset + _P] -= excess
                    state[offset + _P] = values[offset + _P]
                    if single_rod:             # the annulus port's flow saturates too
                        annulus = _P2 + offset // _D
                        values[annulus] += excess
                        state[annulus] = values[annulus]
                position = values[offset + _Y]
                if abs(position) > stroke:
                    side = 1.0 if position > 0.0 else -1.0
                    limits |= LIMIT_END_STOP_EXTENDED if side > 0.0 else LIMIT_END_STOP_RETRACTED
                    push = max(stiffness * (abs(position) - stroke)
                               + damping * side * values[offset + _V], 0.0)
                    values[offset + _V] -= side * push * inverse_mass_h
                    # Semi-implicit Euler in the contact: the position moves with the new
                    # velocity (the exact step's own advance would leave a phantom creep).
                    values[offset + _Y] = previous[offset + _Y] + h * values[offset + _V]
                    state[offset + _V] = values[offset + _V]
                    state[offset + _Y] = values[offset + _Y]
                if single_rod:
                    continue
                pressure = values[offset + _P]
                if abs(pressure) > pressure_limit:
                    limits |= LIMIT_CAVITATION
                    values[offset + _P] = math.copysign(pressure_limit, pressure)
                    state[offset + _P] = values[offset + _P]
            if single_rod:
                # Each chamber's absolute pressure in [0, ps]: at 0 the chamber cavitates, at
                # ps it cannot rise further (the valve cannot push above supply).
                for index, low, high in self._chamber_bounds:
                    pressure = values[index]
                    if not low <= pressure <= high:
                        limits |= LIMIT_CAVITATION
                        values[index] = min(high, max(low, pressure))
                        state[index] = values[index]
        self._limits_active |= limits
        return state

    def step(self, mean_current_a: float, dt_s: float) -> None:
        """Advance by ``dt_s`` (> 0) with the commanded mean current held (sanitised, in A)."""
        dt_s = require_step_length(dt_s)
        if not math.isfinite(mean_current_a):
            raise ValueError(f'mean_current_a must be finite, got {mean_current_a!r}')
        self._mean_current_a = mean_current_a
        self._limits_active = 0
        pwm = self._config.pwm
        if (pwm.enabled and pwm.saturates(mean_current_a)) or \
                abs(mean_current_a) >= self._config.params.rated_current_a:
            self._limits_active |= LIMIT_VALVE_SATURATED
        end_s = self._time_s + dt_s
        sample_period_s = 1.0 / self._config.disturbance_loop_rate_hz
        while end_s - self._time_s > EDGE_TOLERANCE_S:
            if self._time_s >= self._next_disturbance_sample_s - EDGE_TOLERANCE_S:
                self._disturbance_sample()
                self._next_disturbance_sample_s += sample_period_s
                if self._next_disturbance_sample_s <= self._time_s:   # after a rate change
                    self._next_disturbance_sample_s = self._time_s + sample_period_s
            chunk_end_s = min(end_s, self._next_disturbance_sample_s)
            for duration_s, coil_a in self._pwm.pieces(self._time_s, chunk_end_s,
                                                        mean_current_a):
                self._coil_current_a = coil_a
                self._advance(duration_s, coil_a)
            self._time_s = chunk_end_s     # absorb rounding: events land on their instants
        self._time_s = end_s
        self.limit_counter.record(self._limits_active)

    # --- output -------------------------------------------------------------------------------
    def coil_current_now(self) -> float:
        """Coil current at the current instant (the level of the piece that starts now)."""
        limit = self._config.params.rated_current_a
        level = self._pwm.level_at(self._time_s, self._mean_current_a)
        return max(-limit, min(limit, level))

    def measurement(self) -> PwmForceSensorMeasurement:
        config, params = self._config, self._config.params
        true_deflection = float(self.state[_Y] + self.state[_D + _Y])
        reading = true_deflection
        if config.lvdt_resolution_m > 0.0:
            reading = round(true_deflection / config.lvdt_resolution_m) \
                * config.lvdt_resolution_m
        stroke = params.lvdt_stroke_m
        reading = max(-stroke, min(stroke, reading))
        reference, _rate = self.disturbance_reference(self._time_s)
        return PwmForceSensorMeasurement(
            time_s=self._time_s,
            deflection_m=reading,
            true_deflection_m=true_deflection,
            force_n=params.spring_rate_n_per_m * reading,
            control_position_m=float(self.state[_Y]),
            disturbance_position_m=float(self.state[_D + _Y]),
            disturbance_reference_m=reference,
            valve_current_a=self.coil_current_now(),
            valve_current_mean_a=self._mean_current_a,
            disturbance_current_a=self._disturbance_current_a,
            pressure_c_pa=float(self.state[_P] - self.state[_P2]) if self._single_rod
            else float(self.state[_P]),
            limits_active=self._limits_active)
