"""Hydraulic Stewart platform for the simulator: six valve-driven cylinders and a rigid platform.

Thesis [1]_ section 4.1 and eq. (4.9), with the geometry and the actuator definition of
:mod:`hydraulic_models.stewart` (one definition for plant, observer and controller):

* actuators: :mod:`hydraulic_models.stewart.hydraulics` (Table 4.1, the source's orifice sign
  logic, pressure build-up over volumes with a documented dead volume, pressures kept in
  ``[0, relief]``: 0 Pa tank pressure as the cavitation floor (anti-cavitation check valve),
  ``relief = relief_pressure_ratio * Ps`` the chambers' relief valves, default ratio 1.0);
* stroke limits: one-sided spring-dampers at ``xL = 0`` and ``xL = stroke`` (the stroke is
  the geometry's ``stroke_m``, 0.6079 m: the thesis' ``V20 = A2 l0``);
* valve saturation: the current clamp at the rated current (valve dynamics neglected, spool
  ``xv = ka i``, so the spool cannot pass full opening);
* every limit is reported per leg and per step (:mod:`hydraulic_plant_sim.core.limits`) and
  counted;
* platform: Newton-Euler in base coordinates (position, linear velocity, fixed-axis X-Y-Z
  angles, body angular velocity) - deliberately *not* the ``M, C, G`` form the observer and
  the controller use, so the plant checks that form instead of sharing its mistakes;
* sensors: leg lengths (LVDTs), actuator forces and both chamber pressures, with optional
  Gaussian noise (seeded); the true posture is reported separately (ground truth).

Integration, per sub-step ``h``: pressures by linearly implicit Euler (each chamber's own
stiffness ``dP'/dP`` is implicit, so a wide-open valve near ``Ps`` or a small dead volume
cannot make the step unstable), then the velocities from the new forces, then the posture
from the new velocities (symplectic Euler for the hydraulic spring and the platform mass,
stable for ``omega h < 2``; the stiffest oil column, at the bottom of the stroke, has
``omega`` about 1e3 rad/s). One force/kinematics evaluation per sub-step keeps a 1 ms step
with ten sub-steps cheap in Python (see ``docs/performance.md`` for measured times); a core test
compares it with a twice finer step.

The class holds state but no clock: the caller passes each step's length.

References
----------
.. [1] Thesis on the output-feedback posture control of a hydraulic Stewart platform,
   chapters 3-4 (author not given in our copy, see ``docs/references.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from hydraulic_models.stewart.geometry import StewartGeometry
from hydraulic_models.stewart.hydraulics import StewartActuatorParameters
from hydraulic_models.stewart.kinematics import (MIN_LEG_LENGTH_M, leg_lengths,
                                                  rotation_entries, rotation_matrix)

from hydraulic_plant_sim.core.limits import (LIMIT_END_STOP_EXTENDED, LIMIT_END_STOP_RETRACTED,
                                             LIMIT_VALVE_SATURATED, LimitCounter,
                                             clamp_pressure)
from hydraulic_plant_sim.core.plant_model import require_step_length

__all__ = ['StewartPlatformConfig', 'StewartPlatformMeasurement', 'StewartPlatformModel',
           'holding_pressures']


def _finite(name, value, low=None):
    number = float(value)
    if not math.isfinite(number) or (low is not None and number < low):
        raise ValueError(f'{name} must be finite' + (f' and >= {low}' if low is not None else '')
                         + f', got {value!r}')
    return number


@dataclass(frozen=True)
class StewartPlatformConfig:
    """Configuration of :class:`StewartPlatformModel`.

    Attributes
    ----------
    geometry : StewartGeometry
    actuator : StewartActuatorParameters
    max_substep_s : float
        Longest internal sub-step [s] (1e-4: ten per 1 ms sample).
    end_stop_stiffness_n_per_m, end_stop_damping_n_s_per_m : float
        Spring-damper of each leg's end stops (our choice: 2e7 N/m, 4e4 N s/m - about
        critically damped for 25 kg per leg; the full 5.2 kN cylinder force presses a stop
        in by 0.26 mm).
    initial_rod_pressure_pa : float
        ``P2`` at the start; ``P1`` is set so the legs hold the platform at rest at the
        fully contracted posture (:func:`holding_pressures`) [Pa].
    leg_length_noise_m, force_noise_n, pressure_noise_pa : float
        Standard deviations of the Gaussian sensor noise (0: exact sensors).
    noise_seed : int
        Seed of the sensor noise.
    relief_pressure_ratio : float
        Cracking pressure of the chambers' relief valves as a multiple of ``Ps`` (>= 1;
        default 1.0: 6.5 MPa).
    """

    geometry: StewartGeometry = field(default_factory=StewartGeometry)
    actuator: StewartActuatorParameters = field(default_factory=StewartActuatorParameters)
    max_substep_s: float = 1e-4
    end_stop_stiffness_n_per_m: float = 2e7
    end_stop_damping_n_s_per_m: float = 4e4
    initial_rod_pressure_pa: float = 2e6
    leg_length_noise_m: float = 0.0
    force_noise_n: float = 0.0
    pressure_noise_pa: float = 0.0
    noise_seed: int = 0
    relief_pressure_ratio: float = 1.0

    def __post_init__(self) -> None:
        if not isinstance(self.geometry, StewartGeometry):
            raise ValueError(f'geometry must be StewartGeometry, got {self.geometry!r}')
        if not isinstance(self.actuator, StewartActuatorParameters):
            raise ValueError(f'actuator must be StewartActuatorParameters, got {self.actuator!r}')
        if not 0.0 < _finite('max_substep_s', self.max_substep_s) <= 1e-3:
            raise ValueError(f'max_substep_s must be in (0, 1e-3], got {self.max_substep_s!r}')
        _finite('end_stop_stiffness_n_per_m', self.end_stop_stiffness_n_per_m, 0.0)
        _finite('end_stop_damping_n_s_per_m', self.end_stop_damping_n_s_per_m, 0.0)
        for name in ('leg_length_noise_m', 'force_noise_n', 'pressure_noise_pa'):
            _finite(name, getattr(self, name), 0.0)
        if _finite('relief_pressure_ratio', self.relief_pressure_ratio) < 1.0:
            raise ValueError(f'relief_pressure_ratio must be >= 1, got '
                             f'{self.relief_pressure_ratio!r}')
        rod = _finite('initial_rod_pressure_pa', self.initial_rod_pressure_pa, 0.0)
        if rod > self.actuator.supply_pressure_pa:
            raise ValueError('initial_rod_pressure_pa must not exceed the supply pressure')
        if abs(self.geometry.stroke_m - self.actuator.stroke_m) > 1e-12:
            raise ValueError('geometry.stroke_m and actuator.stroke_m differ')
        cap = holding_pressures(self)[0]
        if not 0.0 <= cap[0] <= self.actuator.supply_pressure_pa:
            raise ValueError(f'initial_rod_pressure_pa = {rod!r} needs a cap pressure of '
                             f'{cap[0]!r} Pa to hold the platform, outside [0, Ps]')
        if not isinstance(self.noise_seed, int) or self.noise_seed < 0:
            raise ValueError(f'noise_seed must be an int >= 0, got {self.noise_seed!r}')


def holding_pressures(config: StewartPlatformConfig):
    """Chamber pressures ``(P1, P2)`` (each (6,)) holding the platform at rest at home."""
    geometry, actuator = config.geometry, config.actuator
    q = geometry.home_posture
    rotation = rotation_matrix(0.0, 0.0, 0.0)
    vectors = rotation @ geometry.platform_joints_m.T + (q[:3, None] - geometry.base_joints_m.T)
    directions = vectors / np.linalg.norm(vectors, axis=0)
    # Vertical balance of six equal forces (the home posture is symmetric): sum n_z f = m g.
    force = geometry.mass_kg * geometry.gravity_m_s2 / directions[2].sum()
    rod = np.full(6, config.initial_rod_pressure_pa)
    cap = (force + rod * actuator.rod_area_m2) / actuator.cap_area_m2
    return cap, rod


class StewartPlatformMeasurement(NamedTuple):
    """What the simulator publishes at one instant (SI; arrays of 6 per leg).

    ``leg_length_m``, ``actuator_force_n``, ``pressure_cap_pa``, ``pressure_rod_pa`` carry the
    sensor noise; ``posture`` and ``posture_rate`` are the truth.
    """

    time_s: float
    leg_length_m: np.ndarray
    actuator_force_n: np.ndarray
    pressure_cap_pa: np.ndarray
    pressure_rod_pa: np.ndarray
    valve_current_a: np.ndarray
    posture: np.ndarray            # x y z [m] roll pitch yaw [rad]
    posture_rate: np.ndarray       # [m/s, rad/s]
    angular_velocity_rad_s: np.ndarray   # base axes
    leg_velocity_m_s: np.ndarray
    end_stop_contacts: int
    limits_active: tuple = (0,) * 6   # per leg, over the last step (core.limits bits)


class StewartPlatformModel:
    """The plant; ``step(currents, dt_s)`` with six valve currents [A]."""

    def __init__(self, config: StewartPlatformConfig) -> None:
        self._load_config(config)
        self.limit_counter = LimitCounter()
        self.reset()

    def reconfigure(self, config: StewartPlatformConfig) -> None:
        """Use ``config`` from now on, keeping the state (the noise stream restarts)."""
        self._load_config(config)

    def _load_config(self, config: StewartPlatformConfig) -> None:
        if not isinstance(config, StewartPlatformConfig):
            raise ValueError(f'config must be StewartPlatformConfig, got {config!r}')
        self._config = config
        g, a = config.geometry, config.actuator
        self._base_rows = [tuple(row) for row in g.base_joints_m.tolist()]
        self._platform_rows = [tuple(row) for row in g.platform_joints_m.tolist()]
        # StewartGeometry puts the joints in the z = 0 planes of base and platform; the
        # sub-step loop leans on it (no z terms in the arms and legs).
        if any(row[2] != 0.0 for row in self._base_rows + self._platform_rows):
            raise ValueError('the plant needs base and platform joints at z = 0')
        self._l0 = g.nominal_leg_length_m
        self._stroke = g.stroke_m
        self._mass = g.mass_kg
        self._gravity = g.gravity_m_s2
        self._inertia = g.inertia_kg_m2
        self._a1, self._a2 = a.cap_area_m2, a.rod_area_m2
        self._beta = a.bulk_modulus_pa
        self._ps, self._pr = a.supply_pressure_pa, a.return_pressure_pa
        self._relief = config.relief_pressure_ratio * a.supply_pressure_pa
        self._vd = a.dead_volume_m3
        self._orifice = a.orifice_coefficient
        self._ka = a.servo_gain_m_per_a
        self._rated = a.rated_current_a
        self._leak = a.internal_leakage_m3_per_s_pa
        self._transition = a.laminar_transition_pa
        self._k_stop = config.end_stop_stiffness_n_per_m
        self._c_stop = config.end_stop_damping_n_s_per_m
        self._rng = np.random.default_rng(config.noise_seed)
        self._noise_cache = None

    @property
    def config(self) -> StewartPlatformConfig:
        return self._config

    @property
    def time_s(self) -> float:
        return self._time_s

    def reset(self, posture=None, cap_pressure_pa=None, rod_pressure_pa=None) -> None:
        """Platform at rest at ``posture`` (default home) with the given (default holding)
        chamber pressures."""
        cap, rod = holding_pressures(self._config)
        q = self._config.geometry.home_posture if posture is None else np.array(posture, float)
        if q.shape != (6,) or not np.all(np.isfinite(q)):
            raise ValueError(f'posture must be 6 finite values, got {posture!r}')
        shortest = float(np.min(leg_lengths(self._config.geometry, q)))
        if not shortest >= MIN_LEG_LENGTH_M:
            raise ValueError(f'posture {q.tolist()} puts a leg at length {shortest:.3g} m: '
                             f'the platform has no kinematics there')
        self._position = tuple(q[:3].tolist())
        self._angles = tuple(q[3:].tolist())
        self._velocity = (0.0, 0.0, 0.0)
        self._body_rate = (0.0, 0.0, 0.0)
        self._p1 = cap.copy() if cap_pressure_pa is None else np.array(cap_pressure_pa, float)
        self._p2 = rod.copy() if rod_pressure_pa is None else np.array(rod_pressure_pa, float)
        self._current = np.zeros(6)
        self._time_s = 0.0
        self._contacts = 0
        self._leg_limits = [0] * 6
        self._noise_cache = None
        self._evaluate()

    def step(self, valve_current_a, dt_s: float) -> None:
        """Advance by ``dt_s`` (> 0) with the six currents held (clipped to the rated
        current)."""
        current = np.asarray(valve_current_a, dtype=float)
        currents = current.tolist() if current.shape == (6,) else None
        if currents is None or not all(map(math.isfinite, currents)):
            raise ValueError(f'valve_current_a must be 6 finite currents, got {valve_current_a!r}')
        dt_s = require_step_length(dt_s)
        rated = self._rated
        currents = [min(max(value, -rated), rated) for value in currents]   # np.clip
        self._current = np.array(currents)
        self._leg_limits = [LIMIT_VALVE_SATURATED if abs(value) >= rated else 0
                            for value in currents]
        count = max(1, math.ceil(dt_s / self._config.max_substep_s - 1e-9))
        h = dt_s / count
        spool = [self._ka * value for value in currents]
        opening = [abs(value) * self._orifice for value in spool]
        self._p1, self._p2 = self._p1.tolist(), self._p2.tolist()
        self._substeps(h, count, spool, opening)
        self._p1, self._p2 = np.array(self._p1), np.array(self._p2)
        self._time_s += dt_s
        self.limit_counter.record(self._leg_limits)
        self._evaluate()

    def _substeps(self, h, count, spool, opening) -> None:
        """``count`` sub-steps of ``h`` with the spool openings held.

        Plain floats, one leg at a time: at six legs this is about five times faster than
        numpy, whose per-call overhead dominates arrays this small; the parameters are read
        once for all sub-steps.
        """
        a1, a2, beta, ps, pr = self._a1, self._a2, self._beta, self._ps, self._pr
        relief = self._relief
        leg_limits = self._leg_limits
        vd, stroke, l0, leak = self._vd, self._stroke, self._l0, self._leak
        k_stop, c_stop = self._k_stop, self._c_stop
        pt = self._transition
        root_pt = math.sqrt(pt)
        sqrt, cos, sin = math.sqrt, math.cos, math.sin
        ixx, iyy, izz = self._inertia
        inverse_mass = 1.0 / self._mass
        gravity = self._gravity
        p1s, p2s = self._p1, self._p2
        # Per leg, constant over the step: joints, whether the spool feeds chamber 1 (the
        # source's sign logic), signed and unsigned orifice gain Cd w sqrt(2/rho) |xv|.
        # The joints' z is 0 (:meth:`_load_config` checks), so it drops out of the arms.
        legs = [(i, qx, qy, gx, gy, spool[i] >= 0.0,
                 (1.0 if spool[i] >= 0.0 else -1.0) * opening[i], opening[i])
                for i, ((qx, qy, _), (gx, gy, _)) in enumerate(zip(self._platform_rows,
                                                                   self._base_rows))]
        px, py, pz = self._position
        vx, vy, vz = self._velocity
        roll, pitch, yaw = self._angles
        bx, by, bz = self._body_rate
        contacts = 0
        for _ in range(count):
            ca, sa = cos(roll), sin(roll)
            cb, sb = cos(pitch), sin(pitch)
            cg, sg = cos(yaw), sin(yaw)
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_entries(
                ca, sa, cb, sb, cg, sg)
            wx = r00 * bx + r01 * by + r02 * bz          # angular velocity, base axes
            wy = r10 * bx + r11 * by + r12 * bz
            wz = r20 * bx + r21 * by + r22 * bz
            fx = fy = fz = tx = ty = tz = 0.0
            contacts = 0
            for i, qx, qy, gx, gy, feeds_cap, signed_gain, gain in legs:
                ax = r00 * qx + r01 * qy                 # arm R P_i
                ay = r10 * qx + r11 * qy
                az = r20 * qx + r21 * qy
                lx, ly, lz = px + ax - gx, py + ay - gy, pz + az
                length = sqrt(lx * lx + ly * ly + lz * lz)
                nx, ny, nz = lx / length, ly / length, lz / length
                rate = (nx * (vx + wy * az - wz * ay) + ny * (vy + wz * ax - wx * az)
                        + nz * (vz + wx * ay - wy * ax))
                displacement = length - l0
                p1, p2 = p1s[i], p2s[i]
                # Source's sign logic: xv >= 0 feeds chamber 1 from supply, drains 2 to return.
                if feeds_cap:
                    drop1, drop2 = ps - p1, p2 - pr
                else:
                    drop1, drop2 = p1 - pr, ps - p2
                # Orifice roots sign(dp) sqrt(|dp|) and their slopes, regularised below pt:
                # hydraulic_models.orifice.signed_root_and_slope written out (called twice
                # per leg and sub-step it cost a tenth of the step); tests/core/test_orifice.py
                # checks that this copy equals the function.
                if drop1 >= pt:
                    root1 = sqrt(drop1)
                    slope1 = 0.5 / root1
                elif drop1 <= -pt:
                    root1 = sqrt(-drop1)
                    slope1 = 0.5 / root1
                    root1 = -root1
                else:
                    ratio = drop1 / pt
                    root1 = root_pt * ratio * (5.0 - ratio * ratio) * 0.25
                    slope1 = root_pt * (5.0 - 3.0 * ratio * ratio) * 0.25 / pt
                if drop2 >= pt:
                    root2 = sqrt(drop2)
                    slope2 = 0.5 / root2
                elif drop2 <= -pt:
                    root2 = sqrt(-drop2)
                    slope2 = 0.5 / root2
                    root2 = -root2
                else:
                    ratio = drop2 / pt
                    root2 = root_pt * ratio * (5.0 - ratio * ratio) * 0.25
                    slope2 = root_pt * (5.0 - 3.0 * ratio * ratio) * 0.25 / pt
                flow_leak = leak * (p1 - p2)
                stiff1 = beta / (vd + a1 * displacement)
                stiff2 = beta / (vd + a2 * (stroke - displacement))
                dp1 = stiff1 * (signed_gain * root1 - a1 * rate - flow_leak)
                dp2 = stiff2 * (-signed_gain * root2 + a2 * rate + flow_leak)
                # Linearly implicit Euler on each chamber's own stiffness dP'/dP <= 0.
                p1 += h * dp1 / (1.0 + h * stiff1 * (gain * slope1 + leak))
                p2 += h * dp2 / (1.0 + h * stiff2 * (gain * slope2 + leak))
                if not (0.0 <= p1 <= relief and 0.0 <= p2 <= relief):   # relief valve, floor
                    p1, bit1 = clamp_pressure(p1, relief)
                    p2, bit2 = clamp_pressure(p2, relief)
                    leg_limits[i] |= bit1 | bit2
                p1s[i], p2s[i] = p1, p2
                force = a1 * p1 - a2 * p2
                if displacement < 0.0:
                    contacts += 1
                    leg_limits[i] |= LIMIT_END_STOP_RETRACTED
                    force += max(-k_stop * displacement - c_stop * rate, 0.0)
                elif displacement > stroke:
                    contacts += 1
                    leg_limits[i] |= LIMIT_END_STOP_EXTENDED
                    force -= max(k_stop * (displacement - stroke) + c_stop * rate, 0.0)
                ex, ey, ez = nx * force, ny * force, nz * force
                fx += ex
                fy += ey
                fz += ez
                tx += ay * ez - az * ey
                ty += az * ex - ax * ez
                tz += ax * ey - ay * ex
            # Torque to body axes (R^T), Euler's equations I w' = tau_b - w x I w.
            ux = r00 * tx + r10 * ty + r20 * tz
            uy = r01 * tx + r11 * ty + r21 * tz
            uz = r02 * tx + r12 * ty + r22 * tz
            bx, by, bz = (bx + h * (ux + (iyy - izz) * by * bz) / ixx,
                          by + h * (uy + (izz - ixx) * bz * bx) / iyy,
                          bz + h * (uz + (ixx - iyy) * bx * by) / izz)
            vx += h * fx * inverse_mass
            vy += h * fy * inverse_mass
            vz += h * (fz * inverse_mass - gravity)
            # Symplectic: the posture moves with the new velocities.
            yaw_rate = (sa * by + ca * bz) / cb
            roll, pitch, yaw = (roll + h * (bx + sb * yaw_rate), pitch + h * (ca * by - sa * bz),
                                yaw + h * yaw_rate)
            px, py, pz = px + h * vx, py + h * vy, pz + h * vz
        self._contacts = contacts
        self._angles = (roll, pitch, yaw)
        self._position = (px, py, pz)
        self._velocity = (vx, vy, vz)
        self._body_rate = (bx, by, bz)

    def _evaluate(self) -> None:
        """Leg lengths and rates, angular velocity (base axes) and angle rates at the state.

        Plain floats, the leg geometry of :meth:`_substeps` without the forces.
        """
        px, py, pz = self._position
        vx, vy, vz = self._velocity
        roll, pitch, yaw = self._angles
        bx, by, bz = self._body_rate
        ca, sa = math.cos(roll), math.sin(roll)
        cb, sb = math.cos(pitch), math.sin(pitch)
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_entries(
            ca, sa, cb, sb, math.cos(yaw), math.sin(yaw))
        wx = r00 * bx + r01 * by + r02 * bz          # angular velocity, base axes
        wy = r10 * bx + r11 * by + r12 * bz
        wz = r20 * bx + r21 * by + r22 * bz
        lengths, rates = [], []
        for (qx, qy, qz), (gx, gy, gz) in zip(self._platform_rows, self._base_rows):
            ax = r00 * qx + r01 * qy + r02 * qz      # arm R P_i
            ay = r10 * qx + r11 * qy + r12 * qz
            az = r20 * qx + r21 * qy + r22 * qz
            lx, ly, lz = ax + (px - gx), ay + (py - gy), az + (pz - gz)
            length = math.sqrt(lx * lx + ly * ly + lz * lz)
            lengths.append(length)
            rates.append((lx * (vx + (wy * az - wz * ay)) + ly * (vy + (wz * ax - wx * az))
                          + lz * (vz + (wx * ay - wy * ax))) / length)
        yaw_rate = (sa * by + ca * bz) / cb          # fixed-axis angle rates from w_b
        self._lengths, self._rates = np.array(lengths), np.array(rates)
        self._angular_velocity = np.array([wx, wy, wz])
        self._posture_rate = np.array([vx, vy, vz, bx + sb * yaw_rate, ca * by - sa * bz,
                                       yaw_rate])

    def measurement(self) -> StewartPlatformMeasurement:
        """Sensors (with noise, drawn once per instant) and the true posture."""
        config = self._config
        force = self._a1 * self._p1 - self._a2 * self._p2
        if self._noise_cache is None or self._noise_cache[0] != self._time_s:
            noise = np.zeros((4, 6))
            if config.leg_length_noise_m > 0.0:
                noise[0] = self._rng.normal(0.0, config.leg_length_noise_m, 6)
            if config.pressure_noise_pa > 0.0:
                noise[1] = self._rng.normal(0.0, config.pressure_noise_pa, 6)
                noise[2] = self._rng.normal(0.0, config.pressure_noise_pa, 6)
            if config.force_noise_n > 0.0:
                noise[3] = self._rng.normal(0.0, config.force_noise_n, 6)
            self._noise_cache = (self._time_s, noise)
        noise = self._noise_cache[1]
        return StewartPlatformMeasurement(
            time_s=self._time_s,
            leg_length_m=self._lengths + noise[0],
            actuator_force_n=force + noise[3],
            pressure_cap_pa=self._p1 + noise[1],
            pressure_rod_pa=self._p2 + noise[2],
            valve_current_a=self._current.copy(),
            posture=np.array(self._position + self._angles),
            posture_rate=self._posture_rate.copy(),
            angular_velocity_rad_s=self._angular_velocity.copy(),
            leg_velocity_m_s=self._rates.copy(),
            end_stop_contacts=self._contacts,
            limits_active=tuple(self._leg_limits),
        )
