"""Nonlinear model of the Conrad & Jensen hydraulic force actuator, for the simulator.

(Just over 500 lines: the physics below and the hand-flattened RK4 step that integrates it are
one concept and stay together; the configuration and the states at rest are in
:mod:`hydraulic_plant_sim.core.force_actuator_config`, re-exported here.)

The paper (IFAC 1987 [1]_) designs its controllers on the
linear model of :mod:`hydraulic_models.conrad_jensen` and evaluates them on a nonlinear
model it describes only in words: orifice flow equations, viscous friction only (stiction
removed by fluorocarbon seals) and a 0.3 ms transport delay in the fluid channels between
servovalve and cylinder. This module is our version of that nonlinear model:

* valve: the paper's two first-order lags ``(1 + T1 s)(1 + T2 s)`` (eq. (3)), acting on the
  current, so their output is an effective spool current ``i_s`` [A];
* transport delay: the commanded current reaches the valve ``0.3 ms`` late. The paper puts
  the delay in the fluid channels (between valve and cylinder); since the valve lags are
  linear and time-invariant, delaying their input is the same as delaying their output, and
  the input is piecewise constant, so a delay of the input is exact and cheap;
* a symmetric, critically centred four-way valve with turbulent orifices,
  ``q = kc i_s sqrt(dp)``, ``kc = sqrt(2) coeff``: with ``p1 + p2 = ps + pr`` each orifice
  sees ``(ps - pr - pm) / 2`` and the load flow is the paper's ``kq i`` with
  ``kq = coeff sqrt(ps - pr - pm)``;
* two chambers ``V1 = V0 + a v``, ``V2 = V0 - a v`` (``V0 = Vt / 2``) with pressure build-up
  by the bulk modulus (the two-chamber form of eq. (5)) and internal leakage
  ``c_il (p1 - p2)``;
* the rod position ``v(t)`` is prescribed (the environment moves it): ``A sin(2 pi f t)``;
* output force ``F = a (p1 - p2) - m d2v/dt2 - b dv/dt`` (eq. (4) plus viscous friction).

Physical limits (:mod:`hydraulic_plant_sim.core.limits`; each reported per step and counted):

* chamber pressures kept in ``[0, relief]``: 0 Pa is tank pressure, below which an
  anti-cavitation check valve refills the chamber (the cavitation floor); ``relief =
  relief_pressure_ratio * ps`` is the cracking pressure of the chambers' relief valves, an
  ideal relief (any flow above the setting escapes). Default ratio 1.0: never above supply;
* end stops at ``+-half_stroke_m`` (the paper gives no stroke: our choice, 0.1 m either side of
  mid stroke, the largest disturbance amplitude plant_sim accepts; each chamber keeps 61 % of
  ``V0`` as dead volume there). The rod motion is prescribed, so at a stop the piston rests on
  it (an inelastic stop: zero velocity, the chambers' volumes frozen) while the environment
  presses the rod on into the stop: a stiff spring-damper ``k e + c de/dt`` (e the prescribed
  motion beyond the stop, only pushing) whose reaction the load cell sees, opposing the
  motion into the stop;
* valve saturation: the current clamp at the rated current (the two lags cannot overshoot it,
  so the spool never passes full opening).

The class holds state but no clock: the caller passes each step's length.

References
----------
.. [1] F. Conrad and C. J. D. Jensen, "Design of hydraulic force control systems with state
   estimate feedback", IFAC 10th Triennial World Congress, Munich, 1987
   (see ``docs/references.md``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from hydraulic_models.validation import require_real as _require_real

from hydraulic_plant_sim.core.delay_line import DelayLine
from hydraulic_plant_sim.core.force_actuator_config import (ForceActuatorConfig,
                                                            ForceActuatorOperatingPoint,
                                                            steady_operating_point)
from hydraulic_plant_sim.core.limits import (LIMIT_END_STOP_EXTENDED, LIMIT_END_STOP_RETRACTED,
                                             LIMIT_VALVE_SATURATED, LimitCounter,
                                             clamp_pressure)
from hydraulic_plant_sim.core.plant_model import require_step_length

# ForceActuatorConfig, ForceActuatorOperatingPoint and steady_operating_point live in
# force_actuator_config (configuration and states at rest); imported from here as before.
__all__ = [
    'ForceActuatorConfig',
    'ForceActuatorMeasurement',
    'ForceActuatorModel',
    'ForceActuatorOperatingPoint',
    'steady_operating_point',
]

#: Two instants closer than this are the same instant [s]; far below any sub-step, far
#: above the rounding of a clock accumulated over hours of 1 ms steps.
_TIME_TOLERANCE_S = 1e-9


class ForceActuatorMeasurement(NamedTuple):
    """Everything the simulator publishes about the actuator at one instant (SI).

    Attributes
    ----------
    time_s : float
        Model time [s].
    position_m : float
        Piston (rod) position [m] (positive enlarges chamber A): the prescribed ``v``, or the
        end stop it rests on while ``v`` is beyond it.
    velocity_m_s : float
        Piston velocity [m/s] (``dv/dt``; 0 on a stop).
    pressure_a_pa : float
        Chamber A (chamber 1, ``V1 = V0 + a v``) pressure [Pa].
    pressure_b_pa : float
        Chamber B (chamber 2, ``V2 = V0 - a v``) pressure [Pa].
    force_n : float
        Rod force ``a (p1 - p2) - m d2v/dt2 - b dv/dt`` [N], plus the end stop's reaction
        while the environment presses the rod into a stop.
    valve_current_a : float
        Commanded current now arriving at the valve, i.e. after the transport delay and
        after clipping to the rated current [A].
    spool_current_a : float
        Effective spool current ``i_s``, output of both valve lags [A].
    limits_active : int
        Physical limits active at any instant of the step that ended here (bitmask of
        :mod:`hydraulic_plant_sim.core.limits`).
    """

    time_s: float
    position_m: float
    velocity_m_s: float
    pressure_a_pa: float
    pressure_b_pa: float
    force_n: float
    valve_current_a: float
    spool_current_a: float
    limits_active: int = 0


class ForceActuatorModel:
    """Nonlinear force actuator integrated by fixed-step RK4; holds state, no clock.

    State: first valve lag ``i1`` [A], spool current ``i_s`` [A], chamber pressures
    ``p1``, ``p2`` [Pa], model time [s], and the transport-delay line of commanded currents.

    Parameters
    ----------
    config : ForceActuatorConfig
        Model configuration (immutable).

    Notes
    -----
    Equations (t model time, u the delayed current, v(t) the prescribed rod motion)::

        di1/dt = (u - i1) / T1,   di_s/dt = (i1 - i_s) / T2                     eq. (3)
        i_s >= 0:  q1 = kc i_s root(ps - p1),  q2 = kc i_s root(p2 - pr)
        i_s <  0:  q1 = kc i_s root(p1 - pr),  q2 = kc i_s root(ps - p2)
        dp1/dt = beta / V1 (q1 - a dv/dt - c_il (p1 - p2))                      eq. (5)
        dp2/dt = beta / V2 (-q2 + a dv/dt + c_il (p1 - p2))
        F = a (p1 - p2) - m d2v/dt2 - b dv/dt                                   eq. (4)

    ``q1`` is the flow into chamber 1, ``q2`` the flow out of chamber 2. ``root`` is signed,
    so a chamber pushed beyond supply (or below return) pressure by the rod flows back
    through the open orifice instead of leaving the range. What remains (valve nearly
    closed while the rod compresses a chamber) is cut by clipping each pressure to
    ``[0, relief]`` after every sub-step, standing for the relief valve and for cavitation.
    """

    def __init__(self, config: ForceActuatorConfig) -> None:
        self._delay_line = DelayLine(0.0, tolerance_s=_TIME_TOLERANCE_S)
        self._load_config(config)
        self.limit_counter = LimitCounter()
        self.reset()

    def reconfigure(self, config: ForceActuatorConfig) -> None:
        """Use ``config`` from now on, keeping the state (pressures, valve, time, delay line).

        This is how a running simulator applies a parameter change: no jump in any state.
        """
        self._load_config(config)

    def _load_config(self, config: ForceActuatorConfig) -> None:
        if not isinstance(config, ForceActuatorConfig):
            raise ValueError(f'config must be ForceActuatorConfig, got {config!r}')
        self._config = config
        params = config.params
        # Constants the hot loop reads, flattened to floats once.
        self._area_m2 = params.piston_area_m2
        self._bulk_modulus_pa = params.bulk_modulus_pa
        self._half_volume_m3 = config.chamber_volume_m3
        self._orifice_coefficient = config.orifice_coefficient
        self._internal_leakage = config.internal_leakage_m3_per_s_pa
        self._supply_pa = params.supply_pressure_pa
        self._return_pa = params.return_pressure_pa
        self._relief_pa = config.relief_pressure_ratio * params.supply_pressure_pa
        self._half_stroke_m = config.half_stroke_m
        self._stop_stiffness = config.end_stop_stiffness_n_per_m
        self._stop_damping = config.end_stop_damping_n_s_per_m
        self._transition_pa = config.laminar_transition_pa
        self._inverse_t1_per_s = 1.0 / params.valve_time_constant_1_s
        self._inverse_t2_per_s = 1.0 / params.valve_time_constant_2_s
        self._delay_line.delay_s = params.transport_delay_s
        self._rated_current_a = params.rated_current_a
        self._mass_kg = params.moving_mass_kg
        self._friction_n_s_per_m = params.viscous_friction_n_s_per_m
        self._amplitude_m = config.disturbance_amplitude_m if config.disturbance_enabled else 0.0
        self._omega_rad_s = 2.0 * math.pi * config.disturbance_frequency_hz
        self._disturbance_start_s = config.disturbance_start_s
        self._ramp_m_s = config.disturbance_ramp_velocity_m_s if config.disturbance_enabled \
            else 0.0
        # Gershgorin bound on the pressure Jacobian: per ampere of spool current (largest
        # orifice slope 1.25 / sqrt(pt) of signed_root, smallest chamber volume), plus the
        # leakage part; the valve lags are triangular and add their own rates 1/T1, 1/T2.
        smallest_volume_m3 = self._half_volume_m3 - self._area_m2 * min(
            self._amplitude_m, self._half_stroke_m)
        stiffness_pa_per_m3 = self._bulk_modulus_pa / smallest_volume_m3
        self._stiffness_per_s_a = (
            stiffness_pa_per_m3 * self._orifice_coefficient * 1.25 / math.sqrt(self._transition_pa)
        )
        self._stiffness_leakage_per_s = stiffness_pa_per_m3 * 2.0 * self._internal_leakage
        self._stiffness_valve_per_s = max(self._inverse_t1_per_s, self._inverse_t2_per_s)

    @property
    def config(self) -> ForceActuatorConfig:
        """The model's configuration."""
        return self._config

    @property
    def time_s(self) -> float:
        """Model time [s], 0 after :meth:`reset`, advanced by :meth:`step`."""
        return self._time_s

    def reset(self, operating_point: ForceActuatorOperatingPoint | None = None) -> None:
        """Return to time 0 and an initial state.

        Parameters
        ----------
        operating_point : ForceActuatorOperatingPoint, optional
            State to start from, e.g. :func:`steady_operating_point`; its current fills the
            delay line and both valve lags (valve settled). Default: valve at rest (0 A),
            ``p1 = p2 = (ps + pr) / 2``.

        Raises
        ------
        ValueError
            If the operating point has a non-finite value, a current beyond the rated
            current or a pressure outside ``[0, relief]``.
        """
        if operating_point is None:
            mean_pa = 0.5 * (self._supply_pa + self._return_pa)
            operating_point = ForceActuatorOperatingPoint(0.0, mean_pa, mean_pa)
        current_a = _require_real('valve_current_a', operating_point.valve_current_a)
        if abs(current_a) > self._rated_current_a:
            raise ValueError(
                f'valve_current_a ({current_a!r}) is beyond rated_current_a '
                f'({self._rated_current_a!r})'
            )
        pressures = []
        for name in ('pressure_a_pa', 'pressure_b_pa'):
            pressure = _require_real(name, getattr(operating_point, name))
            if not 0.0 <= pressure <= self._relief_pa:
                raise ValueError(f'{name} ({pressure!r}) must be in [0, {self._relief_pa!r}]')
            pressures.append(pressure)
        self._time_s = 0.0
        self._lag_current_a = current_a  # i1, output of the T1 lag
        self._spool_current_a = current_a  # i_s, output of the T2 lag
        self._pressure_a_pa, self._pressure_b_pa = pressures
        self._delay_line.reset(current_a)  # its output: the delayed command now at the valve
        self._limits_active = 0

    def step(self, valve_current_a: float, dt_s: float) -> None:
        """Advance the model by ``dt_s`` with the commanded current held.

        Parameters
        ----------
        valve_current_a : float
            Commanded valve current [A], held for the whole step; clipped to
            ``+-rated_current_a``. It reaches the valve ``transport_delay_s`` later.
        dt_s : float
            Step length [s], any positive value (e.g. 1e-3 or a fraction of it).

        Raises
        ------
        ValueError
            If the current is not finite or ``dt_s`` is not a positive finite number.

        Notes
        -----
        The step is split where the delayed command changes and where the disturbance
        starts; each piece gets ``ceil(length / h)`` equal RK4 sub-steps, with ``h`` the
        smaller of ``max_substep_s`` and ``stiffness_limit / |lambda|max``.
        """
        command_a = _require_real('valve_current_a', valve_current_a)
        length_s = require_step_length(dt_s)
        rated_a = self._rated_current_a
        command_a = min(max(command_a, -rated_a), rated_a)

        start_s = self._time_s
        end_s = start_s + length_s
        self._limits_active = 0
        delay_line = self._delay_line
        delay_line.push(start_s, command_a)

        # Breakpoints inside (start, end): delayed-command arrivals and the disturbance start.
        breakpoints_s = delay_line.arrivals_before(end_s)
        disturbance_start_s = self._disturbance_start_s
        if (self._amplitude_m > 0.0 or self._ramp_m_s != 0.0) and \
                start_s < disturbance_start_s < end_s:
            breakpoints_s.append(disturbance_start_s)
        breakpoints_s.sort()
        breakpoints_s.append(end_s)

        time_s = start_s
        for segment_end_s in breakpoints_s:
            delay_line.advance(time_s)
            segment_s = segment_end_s - time_s
            if segment_s > _TIME_TOLERANCE_S:
                self._integrate(time_s, segment_s)
            time_s = segment_end_s
        self._time_s = end_s
        delay_line.advance(end_s)
        if abs(delay_line.output) >= rated_a:
            self._limits_active |= LIMIT_VALVE_SATURATED
        self._limits_active |= self._stop_bits(self._rod_motion(end_s)[0])
        self.limit_counter.record(self._limits_active)

    def measurement(self) -> ForceActuatorMeasurement:
        """The actuator's outputs at the current model time.

        Returns
        -------
        ForceActuatorMeasurement
            Time, rod motion, chamber pressures, force and valve currents (SI).
        """
        time_s = self._time_s
        position_m, velocity_m_s, acceleration_m_s2 = self._rod_motion(time_s)
        stop_force_n = 0.0
        if abs(position_m) > self._half_stroke_m:
            # On the stop: the piston rests there; the environment presses on (penetration
            # e = |v| - s, rate de/dt), and the stop's push opposes that motion.
            side = 1.0 if position_m > 0.0 else -1.0
            penetration_m = abs(position_m) - self._half_stroke_m
            stop_force_n = -side * max(
                self._stop_stiffness * penetration_m
                + self._stop_damping * side * velocity_m_s, 0.0)
            position_m, velocity_m_s, acceleration_m_s2 = side * self._half_stroke_m, 0.0, 0.0
        force_n = (
            self._area_m2 * (self._pressure_a_pa - self._pressure_b_pa)
            - self._mass_kg * acceleration_m_s2
            - self._friction_n_s_per_m * velocity_m_s
            + stop_force_n
        )
        return ForceActuatorMeasurement(
            time_s=time_s,
            position_m=position_m,
            velocity_m_s=velocity_m_s,
            pressure_a_pa=self._pressure_a_pa,
            pressure_b_pa=self._pressure_b_pa,
            force_n=force_n,
            valve_current_a=self._delay_line.output,
            spool_current_a=self._spool_current_a,
            limits_active=self._limits_active,
        )

    def _stop_bits(self, position_m: float) -> int:
        if position_m > self._half_stroke_m:
            return LIMIT_END_STOP_EXTENDED
        if position_m < -self._half_stroke_m:
            return LIMIT_END_STOP_RETRACTED
        return 0

    def _rod_motion(self, time_s: float) -> tuple[float, float, float]:
        """Prescribed rod position [m], velocity [m/s] and acceleration [m/s^2] at ``time_s``."""
        if (self._amplitude_m == 0.0 and self._ramp_m_s == 0.0) or \
                time_s < self._disturbance_start_s - _TIME_TOLERANCE_S:
            return 0.0, 0.0, 0.0
        elapsed_s = time_s - self._disturbance_start_s
        phase = self._omega_rad_s * elapsed_s
        amplitude_m = self._amplitude_m
        omega = self._omega_rad_s
        return (
            amplitude_m * math.sin(phase) + self._ramp_m_s * elapsed_s,
            amplitude_m * omega * math.cos(phase) + self._ramp_m_s,
            -amplitude_m * omega * omega * math.sin(phase),
        )

    def _integrate(self, start_s: float, length_s: float) -> None:
        """Integrate over a piece with constant valve input by equal RK4 sub-steps.

        Written with plain floats and local names: the simulator calls it at 1 kHz in Python.
        """
        valve_input_a = self._delay_line.output
        lag_a = self._lag_current_a
        spool_a = self._spool_current_a
        pressure_a = self._pressure_a_pa
        pressure_b = self._pressure_b_pa

        # Sub-step: |lambda| h <= stiffness_limit with |lambda| bounded over the piece (the
        # lags keep |i_s| within the hull of i1, i_s and the input), and h <= max_substep_s.
        current_bound_a = max(abs(valve_input_a), abs(lag_a), abs(spool_a))
        stiffness_per_s = max(
            self._stiffness_per_s_a * current_bound_a + self._stiffness_leakage_per_s,
            self._stiffness_valve_per_s,
        )
        count = max(
            math.ceil(length_s / self._config.max_substep_s - 1e-9),
            math.ceil(length_s * stiffness_per_s / self._config.stiffness_limit - 1e-9),
            1,
        )
        h = length_s / count
        half_h = 0.5 * h
        sixth_h = h / 6.0

        inverse_t1 = self._inverse_t1_per_s
        inverse_t2 = self._inverse_t2_per_s
        area = self._area_m2
        beta = self._bulk_modulus_pa
        half_volume = self._half_volume_m3
        kc = self._orifice_coefficient
        leakage = self._internal_leakage
        supply = self._supply_pa
        relief = self._relief_pa
        ret = self._return_pa
        transition = self._transition_pa
        cubic_scale = 0.25 * math.sqrt(transition)
        sqrt = math.sqrt

        def root(drop: float) -> float:
            # hydraulic_models.orifice.signed_root, inlined (one argument, constants bound:
            # 16 calls per sub-step); tests/core/test_orifice.py checks it equals the function.
            if drop >= transition:
                return sqrt(drop)
            if drop <= -transition:
                return -sqrt(-drop)
            ratio = drop / transition
            return cubic_scale * ratio * (5.0 - ratio * ratio)

        def pressure_rates(
            spool: float, p1: float, p2: float, position: float, velocity: float
        ) -> tuple[float, float]:
            if spool >= 0.0:
                flow_1 = kc * spool * root(supply - p1)  # supply -> chamber 1
                flow_2 = kc * spool * root(p2 - ret)  # chamber 2 -> return
            else:
                flow_1 = kc * spool * root(p1 - ret)  # (negative) chamber 1 -> return
                flow_2 = kc * spool * root(supply - p2)  # (negative) supply -> chamber 2
            displaced = area * velocity
            cross = leakage * (p1 - p2)
            return (
                beta / (half_volume + area * position) * (flow_1 - displaced - cross),
                beta / (half_volume - area * position) * (-flow_2 + displaced + cross),
            )

        ramp = self._ramp_m_s
        moving = (
            (self._amplitude_m > 0.0 or ramp != 0.0)
            and start_s >= self._disturbance_start_s - _TIME_TOLERANCE_S
        )
        amplitude = self._amplitude_m
        omega = self._omega_rad_s
        phase_origin = self._disturbance_start_s
        sin = math.sin
        cos = math.cos
        x0 = v0 = xm = vm = x1 = v1 = 0.0
        stroke = self._half_stroke_m
        limits = 0
        if moving:
            phase = omega * (start_s - phase_origin)
            x1 = amplitude * sin(phase) + ramp * (start_s - phase_origin)
            v1 = amplitude * omega * cos(phase) + ramp
            if x1 > stroke or x1 < -stroke:
                x1, v1 = (stroke if x1 > 0.0 else -stroke), 0.0

        for index in range(count):
            if moving:
                # Rod motion at the sub-step's start, middle and end (RK4 stage times).
                x0, v0 = x1, v1
                elapsed = start_s + index * h - phase_origin
                phase = omega * elapsed
                xm = amplitude * sin(phase + omega * half_h) + ramp * (elapsed + half_h)
                vm = amplitude * omega * cos(phase + omega * half_h) + ramp
                x1 = amplitude * sin(phase + omega * h) + ramp * (elapsed + h)
                v1 = amplitude * omega * cos(phase + omega * h) + ramp
                # End stops: the piston rests on a stop while the prescribed motion is beyond.
                if xm > stroke or xm < -stroke:
                    xm, vm = (stroke if xm > 0.0 else -stroke), 0.0
                if x1 > stroke or x1 < -stroke:
                    limits |= LIMIT_END_STOP_EXTENDED if x1 > 0.0 else LIMIT_END_STOP_RETRACTED
                    x1, v1 = (stroke if x1 > 0.0 else -stroke), 0.0

            # Stage 1
            k1_lag = (valve_input_a - lag_a) * inverse_t1
            k1_spool = (lag_a - spool_a) * inverse_t2
            k1_pa, k1_pb = pressure_rates(spool_a, pressure_a, pressure_b, x0, v0)
            # Stage 2
            lag_2 = lag_a + half_h * k1_lag
            spool_2 = spool_a + half_h * k1_spool
            k2_lag = (valve_input_a - lag_2) * inverse_t1
            k2_spool = (lag_2 - spool_2) * inverse_t2
            k2_pa, k2_pb = pressure_rates(
                spool_2, pressure_a + half_h * k1_pa, pressure_b + half_h * k1_pb, xm, vm
            )
            # Stage 3
            lag_3 = lag_a + half_h * k2_lag
            spool_3 = spool_a + half_h * k2_spool
            k3_lag = (valve_input_a - lag_3) * inverse_t1
            k3_spool = (lag_3 - spool_3) * inverse_t2
            k3_pa, k3_pb = pressure_rates(
                spool_3, pressure_a + half_h * k2_pa, pressure_b + half_h * k2_pb, xm, vm
            )
            # Stage 4
            lag_4 = lag_a + h * k3_lag
            spool_4 = spool_a + h * k3_spool
            k4_lag = (valve_input_a - lag_4) * inverse_t1
            k4_spool = (lag_4 - spool_4) * inverse_t2
            k4_pa, k4_pb = pressure_rates(
                spool_4, pressure_a + h * k3_pa, pressure_b + h * k3_pb, x1, v1
            )

            lag_a += sixth_h * (k1_lag + 2.0 * (k2_lag + k3_lag) + k4_lag)
            spool_a += sixth_h * (k1_spool + 2.0 * (k2_spool + k3_spool) + k4_spool)
            pressure_a += sixth_h * (k1_pa + 2.0 * (k2_pa + k3_pa) + k4_pa)
            pressure_b += sixth_h * (k1_pb + 2.0 * (k2_pb + k3_pb) + k4_pb)
            # Physical range (relief valve, cavitation floor at 0); rarely active because
            # the signed orifice flows already push back towards the range (so the call only
            # when out of it: this loop is the model's cost).
            if not (0.0 <= pressure_a <= relief and 0.0 <= pressure_b <= relief):
                pressure_a, bit_a = clamp_pressure(pressure_a, relief)
                pressure_b, bit_b = clamp_pressure(pressure_b, relief)
                limits |= bit_a | bit_b

        self._limits_active |= limits
        self._lag_current_a = lag_a
        self._spool_current_a = spool_a
        self._pressure_a_pa = pressure_a
        self._pressure_b_pa = pressure_b
