"""A cylinder-driven loader-crane joint, richer than the minimal model it is identified with.

The source [1]_ (the HMF 2020-K4 loader crane's 3rd joint) gives
no model of the machine: it identifies the *minimal model*
``x_hat = (K / s) exp(-Td s) Phi(u)`` from open-loop experiments. To make that identification a
real test, this simulator has the residual dynamics the minimal model aggregates into ``Td``:

* transport delay ``Tt`` of the input (UDP interface, control cabinet, valve electronics): the
  normalised valve input ``u in [-1, 1]`` (saturated at ``|u| = 1``) reaches the valve late;
* valve spool as a second-order lag (``omega_v``, ``zeta_v``) acting on ``u``; its position
  ``y`` is normalised like ``u``;
* dead zone of total width ``W`` on the spool position, ``Phi(y)`` (paper eq. (1));
* load flow ``q = A K(load) Phi(y)``, with the flow gain of a turbulent orifice
  ``K(load) = K0 sqrt(1 - pL / ps)``: ``pL = F_load / A`` the static load pressure. The same
  law is used extending and retracting (a pressure-compensated directional valve of a loader
  crane meters both directions against the same margin; our simplification);
* hydraulic compliance plus boom inertia: ``(V / beta) dp/dt = q - A v``,
  ``m dv/dt = A p - F_load - b v`` with the gravity load ``F_load`` (boom weight plus
  payload, reflected onto the rod): a lightly damped mode of natural frequency
  ``omega_h = A sqrt(beta / (V m))`` and damping ``zeta_h = b / (2 sqrt(k_h m))``,
  ``k_h = beta A^2 / V``;
* a stroke encoder that updates at random intervals uniform in [6, 12] ms (the paper's
  measured range) and holds its value in between; each value carries white noise and a
  vibration component (the wire-driven encoder's oscillation: a sinusoid whose phase random
  walks). Every random source comes from one seed; update times and noise use separate
  streams, so changing a noise level does not move the update times.

With ``residual_dynamics=False`` the plant *is* the minimal model: ``dx/dt = K Phi(u(t - Tt))``
(no spool, no compliance), the case in which identification must recover ``K`` and ``W``
exactly (up to noise).

The defaults are benign on purpose: they make the paper's experiment yield about its Table I, so
that recovering Table I tests the identifier. Options (all off by default) add what a real
loader crane has and the minimal model does not (:meth:`CraneJointConfig.loader_crane` turns
them on together at plausible values):

* Coulomb friction ``Fc sign(v)`` and stiction (breakaway force ``Fs >= Fc``): a joint at rest
  stays at rest while ``|A p - F_load| <= Fs`` (stick, Karnopp's model, decided at every
  sub-step), so a reversal costs the pressure swing ``(Fc + Fs) / A`` - lost motion;
* single-rod cylinder, ``area_ratio = A_rod side / A_piston``: the valve meters the same flow
  into either port (symmetric spool, meter-in with pressure compensation), so retracting is
  ``1 / area_ratio`` times faster than extending at equal ``|u|``;
* load-dependent gain: the orifice law uses the chamber pressure at each instant,
  ``K0 sqrt(1 - p / ps)``, instead of the static load pressure - acceleration, friction and
  the hydraulic mode then move the gain (no pressure compensator).

Not modelled: cross-coupling with the other joints, a gain that varies along the stroke.

Physical limits (:mod:`hydraulic_plant_sim.core.limits`; each reported per step and counted):

* end stops at ``stroke_min_m`` and ``stroke_max_m`` (the paper gives no stroke: our choice,
  0 .. 0.6 m, the default start 0.3 m at mid stroke; trajectory A spans 0.18 .. 0.42 m). The
  contact is a stiff one-sided spring-damper ``k e + c de/dt`` (penetration ``e``, only
  pushing) on the boom mass; the sub-step is shortened while a stop is in reach so that
  ``omega_c h <= 0.5`` (``omega_c = sqrt(k / m) + c / (2 m)``), which keeps RK4 accurate and
  stable in the contact. With ``residual_dynamics=False`` (no mass) the stop is inelastic:
  the stroke stays on it;
* chamber pressure kept in ``[0, relief]``: 0 Pa is tank pressure (anti-cavitation check
  valve); ``relief = relief_pressure_ratio * ps`` the relief valve's cracking pressure
  (ideal: the valve's flow escapes above it). The valve meters flow without pressure feedback
  (``K`` fixed by the static load), so against a stop the pressure rises to the relief;
* spool travel: full opening at ``|y| = 1``; the spool lag may overshoot beyond (a step to
  ``|u| = 1`` by 4.6 % at ``zeta_v = 0.7``), but the flow saturates there: ``Phi(sat(y))``.
  The input clamp ``|u| <= 1`` is the valve saturation.

The class holds state but no clock: the caller passes each step's length.

References
----------
.. [1] "Minimal-model for robust control design of large-scale hydraulic machines" (HMF 2020-K4
   loader crane; authors and venue not given in our copy, see ``docs/references.md``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from hydraulic_models.validation import require_real as _require_real

from hydraulic_plant_sim.core.crane_joint_config import (GRAVITY_M_S2, LOADER_CRANE_REALISM,
                                                         CraneJointConfig)
from hydraulic_plant_sim.core.delay_line import DelayLine
from hydraulic_plant_sim.core.limits import (LIMIT_END_STOP_EXTENDED, LIMIT_END_STOP_RETRACTED,
                                             LIMIT_SPOOL_SATURATED, LIMIT_VALVE_SATURATED,
                                             LimitCounter, clamp_pressure)
from hydraulic_plant_sim.core.plant_model import require_step_length

# CraneJointConfig, GRAVITY_M_S2 and LOADER_CRANE_REALISM live in crane_joint_config (the
# configuration); imported from here as before.
__all__ = ['CraneJointConfig', 'CraneJointMeasurement', 'CraneJointModel', 'dead_zone',
           'GRAVITY_M_S2', 'LOADER_CRANE_REALISM']

#: Two instants closer than this are the same instant [s].
_TIME_TOLERANCE_S = 1e-9

#: Spool position above which the flow saturation is reported [1]: a spool settled at
#: ``u = 1`` lands on 1 only to rounding, which is no overshoot.
_FULL_OPENING_REPORTED = 1.0 + 1e-6


def dead_zone(u: float, width: float) -> float:
    """Paper eq. (1): ``u - 0.5 W sign(u)`` outside the band ``|u| <= 0.5 W``, else 0."""
    half = 0.5 * width
    if u > half:
        return u - half
    if u < -half:
        return u + half
    return 0.0


def _end_stop_force(stroke_m: float, velocity_m_s: float, stroke_min_m: float,
                    stroke_max_m: float, stiffness_n_per_m: float,
                    damping_n_s_per_m: float) -> float:
    """The end stops' one-sided spring-damper ``k e + c de/dt`` on the rod [N].

    ``e`` the penetration beyond the nearer stop; the force pushes back into the stroke and
    never pulls (0 while the damping would). 0 within the stroke.
    """
    if stroke_m < stroke_min_m:
        return max(stiffness_n_per_m * (stroke_min_m - stroke_m)
                   - damping_n_s_per_m * velocity_m_s, 0.0)
    if stroke_m > stroke_max_m:
        return -max(stiffness_n_per_m * (stroke_m - stroke_max_m)
                    + damping_n_s_per_m * velocity_m_s, 0.0)
    return 0.0


class CraneJointMeasurement(NamedTuple):
    """What the simulator publishes about the joint at one instant (SI).

    Attributes
    ----------
    time_s : float
        Model time [s].
    stroke_m : float
        Encoder value (held since its last update, with noise) [m].
    stroke_time_s : float
        Model time at which the encoder took that value [s].
    stroke_update_count : int
        Encoder updates so far (the value at time 0 is update 0).
    valve_input : float
        Normalised input applied over the last step, before the transport delay [1].
    true_stroke_m : float
        Noise-free stroke now [m] (ground truth, for evaluation only).
    true_velocity_m_s : float
        Stroke velocity now [m/s].
    pressure_pa : float
        Load-chamber pressure now [Pa] (the load pressure for ``residual_dynamics=False``).
    spool_position : float
        Normalised spool position ``y`` now [1] (the delayed input without spool dynamics).
    net_force_n : float
        ``A p - F_load`` now [N]: what accelerates the boom (plus friction and end stops).
    limits_active : int
        Physical limits active at any instant of the step that ended here (bitmask of
        :mod:`hydraulic_plant_sim.core.limits`).
    """

    time_s: float
    stroke_m: float
    stroke_time_s: float
    stroke_update_count: int
    valve_input: float
    true_stroke_m: float
    true_velocity_m_s: float
    pressure_pa: float
    spool_position: float
    net_force_n: float
    limits_active: int = 0


class CraneJointModel:
    """The crane joint of :class:`CraneJointConfig`, integrated by RK4; holds state, no clock.

    State: spool position and velocity ``y, dy/dt``, chamber pressure ``p``, stroke ``x`` and
    velocity ``v``, the delay line of inputs, the encoder (held value, next update time,
    vibration phase) and the model time.
    """

    def __init__(self, config: CraneJointConfig) -> None:
        self._delay_line = DelayLine(0.0, tolerance_s=_TIME_TOLERANCE_S)
        self._load_config(config)
        self.limit_counter = LimitCounter()
        self.reset()

    @property
    def config(self) -> CraneJointConfig:
        return self._config

    @property
    def time_s(self) -> float:
        return self._time_s

    def reconfigure(self, config: CraneJointConfig) -> None:
        """Use ``config`` from now on, keeping the state (a payload change mid-run, say).

        The random streams are re-seeded only if ``seed`` changed. The chamber pressure is
        kept, so a new load makes the joint sag or rise until it balances again.
        """
        old_seed = self._config.seed
        self._load_config(config)
        if config.seed != old_seed:
            self._seed_streams()

    def _load_config(self, config: CraneJointConfig) -> None:
        if not isinstance(config, CraneJointConfig):
            raise ValueError(f'config must be CraneJointConfig, got {config!r}')
        self._config = config
        self._gain = config.gain_m_per_s
        self._no_load_gain = config.no_load_gain_m_per_s
        self._retract_scale = 1.0 / config.area_ratio
        self._load_dependent = config.load_dependent_gain
        self._supply = config.supply_pressure_pa
        self._coulomb = config.coulomb_friction_n
        self._breakaway = config.breakaway_force_n
        self._width = config.dead_zone_width
        self._delay_line.delay_s = config.transport_delay_s
        self._omega_v = 2.0 * math.pi * config.valve_natural_frequency_hz
        self._zeta_v = config.valve_damping
        self._area = config.piston_area_m2
        self._compliance = config.chamber_volume_m3 / config.bulk_modulus_pa  # V / beta
        self._mass = config.moving_mass_kg
        self._load_n = config.load_force_n
        self._friction = config.viscous_friction_n_s_per_m
        self._residual = config.residual_dynamics
        self._stroke_min = config.stroke_min_m
        self._stroke_max = config.stroke_max_m
        self._stop_stiffness = config.end_stop_stiffness_n_per_m
        self._stop_damping = config.end_stop_damping_n_s_per_m
        self._relief = config.relief_pressure_ratio * config.supply_pressure_pa
        # Sub-step in reach of a stop: omega_c h <= 0.5 (RK4 accurate in the contact).
        contact_rate = math.sqrt(self._stop_stiffness / self._mass) \
            + 0.5 * self._stop_damping / self._mass
        self._contact_substep_s = 0.5 / contact_rate if contact_rate > 0.0 else math.inf

    def _seed_streams(self) -> None:
        timing, noise = np.random.SeedSequence(self._config.seed).spawn(2)
        self._timing_rng = np.random.default_rng(timing)
        self._noise_rng = np.random.default_rng(noise)

    def reset(self) -> None:
        """Time 0, at rest under the load at ``initial_stroke_m``, valve closed."""
        config = self._config
        self._time_s = 0.0
        self._spool = 0.0
        self._spool_rate = 0.0
        self._pressure = config.load_pressure_pa
        self._stroke = config.initial_stroke_m
        self._velocity = 0.0
        self._stuck = self._config.breakaway_force_n > 0.0   # at rest, held by stiction
        self._input = 0.0          # input applied over the last step (before the delay)
        self._delay_line.reset(0.0)   # its output: the delayed input now at the valve
        self._limits_active = 0
        self._seed_streams()
        self._vibration_phase = float(self._noise_rng.uniform(0.0, 2.0 * math.pi))
        self._update_count = -1
        self._encoder_sample(0.0)
        self._next_update_s = self._draw_interval()

    # --- the encoder -----------------------------------------------------------------------
    def _draw_interval(self) -> float:
        config = self._config
        return float(self._timing_rng.uniform(config.encoder_min_interval_s,
                                              config.encoder_max_interval_s))

    def _encoder_sample(self, time_s: float) -> None:
        config = self._config
        if self._update_count >= 0:
            elapsed_s = time_s - self._stroke_time_s
            self._vibration_phase += (
                2.0 * math.pi * config.encoder_vibration_frequency_hz * elapsed_s
                + config.encoder_vibration_phase_walk_rad * math.sqrt(elapsed_s)
                * float(self._noise_rng.standard_normal()))
        white = float(self._noise_rng.standard_normal()) * config.encoder_noise_m
        vibration = config.encoder_vibration_amplitude_m * math.sin(self._vibration_phase)
        self._stroke_value = self._stroke + white + vibration
        self._stroke_time_s = time_s
        self._update_count += 1

    # --- dynamics --------------------------------------------------------------------------
    def step(self, valve_input: float, dt_s: float) -> None:
        """Advance by ``dt_s`` with ``valve_input`` (normalised, clipped to [-1, 1]) held.

        The input reaches the valve ``transport_delay_s`` later. The step is split where a
        delayed input arrives and where the encoder updates, so each encoder value is the
        stroke at its own update time.

        Raises
        ------
        ValueError
            If the input is not finite or ``dt_s`` is not a positive finite number.
        """
        command = _require_real('valve_input', valve_input)
        length_s = require_step_length(dt_s)
        command = min(max(command, -1.0), 1.0)   # the valve saturates at |u| = 1
        self._input = command
        self._limits_active = 0
        start_s = self._time_s
        end_s = start_s + length_s
        delay_line = self._delay_line
        delay_line.push(start_s, command)

        # (time, is an encoder update)
        events: list[tuple[float, bool]] = [(t, False) for t in delay_line.arrivals_before(end_s)]
        update_s = self._next_update_s
        while update_s <= end_s + _TIME_TOLERANCE_S:
            events.append((update_s, True))
            update_s += self._draw_interval()
        self._next_update_s = update_s
        events.sort()

        time_s = start_s
        for event_s, is_update in events:
            delay_line.advance(time_s)
            if event_s - time_s > _TIME_TOLERANCE_S:
                self._integrate(event_s - time_s)
                time_s = event_s
            if is_update:
                self._encoder_sample(event_s)
        delay_line.advance(time_s)
        if end_s - time_s > _TIME_TOLERANCE_S:
            self._integrate(end_s - time_s)
        self._time_s = end_s
        delay_line.advance(end_s)
        if abs(delay_line.output) >= 1.0:
            self._limits_active |= LIMIT_VALVE_SATURATED
        self.limit_counter.record(self._limits_active)

    def _derivative(self, state: tuple[float, float, float, float, float]):
        spool, spool_rate, pressure, _stroke, velocity = state
        omega_v = self._omega_v
        spool_accel = omega_v * omega_v * (self._delay_line.output - spool) \
            - 2.0 * self._zeta_v * omega_v * spool_rate
        # Full opening at |y| = 1: an overshooting spool adds no flow.
        opening = 1.0 if spool > 1.0 else (-1.0 if spool < -1.0 else spool)
        metered = dead_zone(opening, self._width)
        if self._load_dependent:   # orifice law at the present chamber pressure
            gain = self._no_load_gain * math.sqrt(max(1.0 - pressure / self._supply, 0.0))
        else:
            gain = self._gain
        if metered < 0.0:
            gain *= self._retract_scale
        flow = self._area * gain * metered
        if self._stuck:            # held by stiction: the chamber fills, nothing moves
            return (spool_rate, spool_accel, (flow - self._area * velocity) / self._compliance,
                    0.0, 0.0)
        pressure_rate = (flow - self._area * velocity) / self._compliance
        force = self._area * pressure - self._load_n - self._friction * velocity
        if self._coulomb > 0.0:
            if velocity != 0.0:
                force -= math.copysign(self._coulomb, velocity)
            else:                  # just broken away: friction opposes the driving force
                force -= math.copysign(min(self._coulomb, abs(force)), force)
        if _stroke < self._stroke_min or _stroke > self._stroke_max:
            force += _end_stop_force(_stroke, velocity, self._stroke_min, self._stroke_max,
                                     self._stop_stiffness, self._stop_damping)
        return spool_rate, spool_accel, pressure_rate, velocity, force / self._mass

    def _integrate(self, length_s: float) -> None:
        if not self._residual:
            # Minimal model: exact, the input is constant over the piece; the stops are
            # inelastic (no mass to bounce).
            self._spool = valve_input = self._delay_line.output
            metered = dead_zone(valve_input, self._width)
            self._velocity = self._gain * metered * (self._retract_scale if metered < 0.0
                                                     else 1.0)
            stroke = self._stroke + self._velocity * length_s
            if stroke >= self._stroke_max and self._velocity > 0.0:
                stroke, self._velocity = self._stroke_max, 0.0
                self._limits_active |= LIMIT_END_STOP_EXTENDED
            elif stroke <= self._stroke_min and self._velocity < 0.0:
                stroke, self._velocity = self._stroke_min, 0.0
                self._limits_active |= LIMIT_END_STOP_RETRACTED
            self._stroke = stroke
            return
        substep_s = self._config.max_substep_s
        # A stop within reach of this piece (at up to 1 m/s more than the present speed):
        # resolve the contact's stiffness.
        reach_m = (abs(self._velocity) + 1.0) * length_s
        if self._stroke - reach_m < self._stroke_min or self._stroke + reach_m > self._stroke_max:
            substep_s = min(substep_s, self._contact_substep_s)
        pieces = max(1, math.ceil(length_s / substep_s - 1e-9))
        h = length_s / pieces
        state = (self._spool, self._spool_rate, self._pressure, self._stroke, self._velocity)
        derivative = self._derivative
        relief = self._relief
        limits = 0
        velocity_before = self._velocity
        for _ in range(pieces):
            if self._stuck and abs(self._driving_force(state)) > self._breakaway:
                self._stuck = False        # breakaway
            k1 = derivative(state)
            k2 = derivative(tuple(s + 0.5 * h * k for s, k in zip(state, k1)))
            k3 = derivative(tuple(s + 0.5 * h * k for s, k in zip(state, k2)))
            k4 = derivative(tuple(s + h * k for s, k in zip(state, k3)))
            state = tuple(s + h / 6.0 * (a + 2.0 * b + 2.0 * c + d)
                          for s, a, b, c, d in zip(state, k1, k2, k3, k4))
            spool, spool_rate, pressure, stroke, velocity = state
            # Cavitation floor (anti-cavitation check valve) and ideal relief valve.
            if not 0.0 <= pressure <= relief:
                pressure, bit = clamp_pressure(pressure, relief)
                state = (spool, spool_rate, pressure, stroke, velocity)
                limits |= bit
            if stroke < self._stroke_min:
                limits |= LIMIT_END_STOP_RETRACTED
            elif stroke > self._stroke_max:
                limits |= LIMIT_END_STOP_EXTENDED
            if abs(spool) > _FULL_OPENING_REPORTED:
                limits |= LIMIT_SPOOL_SATURATED
            if self._breakaway > 0.0:
                state = self._stick_or_slip(state, velocity_before)
            velocity_before = state[4]
        self._limits_active |= limits
        self._spool, self._spool_rate, self._pressure, self._stroke, self._velocity = state

    def _driving_force(self, state) -> float:
        """Force on the boom apart from friction: ``A p - F_load`` plus the end stops [N]."""
        _spool, _rate, pressure, stroke, velocity = state
        force = self._area * pressure - self._load_n
        if stroke < self._stroke_min or stroke > self._stroke_max:
            force += _end_stop_force(stroke, velocity, self._stroke_min, self._stroke_max,
                                     self._stop_stiffness, self._stop_damping)
        return force

    def _stick_or_slip(self, state, velocity_before: float):
        """Karnopp: a velocity that reached or crossed zero sticks while the drive is <= Fs."""
        velocity = state[4]
        if self._stuck or velocity * velocity_before > 0.0 \
                or (velocity_before == 0.0 and velocity != 0.0):   # sliding, or just broke away
            return state
        if abs(self._driving_force(state)) <= self._breakaway:
            self._stuck = True
            return state[:4] + (0.0,)
        return state

    def measurement(self) -> CraneJointMeasurement:
        return CraneJointMeasurement(
            time_s=self._time_s,
            stroke_m=self._stroke_value,
            stroke_time_s=self._stroke_time_s,
            stroke_update_count=self._update_count,
            valve_input=self._input,
            true_stroke_m=self._stroke,
            true_velocity_m_s=self._velocity,
            pressure_pa=self._pressure,
            spool_position=self._spool,
            net_force_n=self._area * self._pressure - self._load_n,
            limits_active=self._limits_active,
        )
