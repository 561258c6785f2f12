"""Core tests of the pwm_force_sensor plant's single-rod option (two chamber pressures)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hydraulic_models.yaman import YamanParameters
from hydraulic_plant_sim.core.limits import LIMIT_CAVITATION
from hydraulic_plant_sim.core.pwm import PwmConfig
from hydraulic_plant_sim.core.pwm_force_sensor import (SINGLE_ROD_STATE_NAMES,
                                                       PwmForceSensorConfig,
                                                       PwmForceSensorModel,
                                                       chamber_operating_point, state_matrices)

PARAMS = YamanParameters()
RATED = PARAMS.rated_current_a


def _run(config, means, step_s=1e-3):
    model = PwmForceSensorModel(config)
    rows = []
    for mean in means:
        model.step(mean, step_s)
        m = model.measurement()
        rows.append((m.control_position_m, m.pressure_c_pa))
    return model, np.array(rows)


def test_equal_areas_reproduce_the_single_area_model():
    # With A1 = A2 = A the two chambers' difference obeys eq. (3) exactly: same positions and
    # load pressure as the one-area model, through PWM edges and the spring coupling.
    equal = dataclasses.replace(PARAMS, piston_side_area_m2=PARAMS.piston_area_m2,
                                annulus_area_m2=PARAMS.piston_area_m2)
    base = PwmForceSensorConfig(params=equal, pwm=PwmConfig(frequency_hz=137.0),
                                lvdt_resolution_m=0.0)
    means = 0.3 * RATED * np.sin(np.linspace(0.0, 6.0, 150))
    _, one = _run(base, means)
    model, two = _run(dataclasses.replace(base, single_rod_areas=True), means)
    assert len(model.state) == len(SINGLE_ROD_STATE_NAMES) == 12
    assert np.max(np.abs(one[:, 0])) > 1e-4                   # the piston really moved
    np.testing.assert_allclose(two[:, 0], one[:, 0], rtol=0, atol=1e-9 * np.max(np.abs(one[:, 0])))
    np.testing.assert_allclose(two[:, 1], one[:, 1], rtol=0, atol=1e-7 * np.max(np.abs(one[:, 1])))


def test_exact_steps_match_a_fine_step_reference_of_the_chamber_equations():
    # Reference: the chamber equations written out here, integrated by an adaptive RK
    # (tight tolerances), with the model's piecewise-constant coil current (PWM off, a held
    # current per 1 ms step, inside the rated current and the limits; the disturbance loop's
    # gain 0, so its valve stays at 0 A while the spring couples the pistons).
    config = PwmForceSensorConfig(pwm=PwmConfig(enabled=False), lvdt_resolution_m=0.0,
                                  disturbance_gain_a_per_m=0.0, single_rod_areas=True)
    p = PARAMS
    a1, a2 = p.piston_side_area_m2, p.annulus_area_m2
    kh, kc = p.valve_flow_gain_m3_per_s_a, 2.0 * p.pressure_sensitivity_m3_per_s_pa
    chamber = p.bulk_modulus_pa / p.half_volume_m3
    wn, zeta, k = p.valve_natural_frequency_rad_s, p.valve_damping_ratio, p.spring_rate_n_per_m

    def rhs(_t, s, u_c):
        out = np.zeros(12)
        delta = s[2] + s[7]
        for unit, (o, u) in enumerate(((0, u_c), (5, 0.0))):
            x, xd, v, p1, p2 = s[o], s[o + 1], s[o + 3], s[o + 4], s[10 + unit]
            out[o], out[o + 1] = xd, wn * wn * (u - x) - 2.0 * zeta * wn * xd
            out[o + 2] = v
            out[o + 3] = (a1 * p1 - a2 * p2 - p.load_damping_n_s_per_m * v - k * delta) \
                / p.piston_mass_kg
            out[o + 4] = chamber * (kh * x - kc * p1 - a1 * v)
            out[10 + unit] = chamber * (a2 * v - kh * x - kc * p2)
        return out

    model = PwmForceSensorModel(config)
    state = np.zeros(12)
    for u in 0.2 * RATED * np.array([1.0, 1.0, 0.5, -0.3, -1.0, 0.0, 0.8, 0.8]):
        model.step(float(u), 1e-3)
        state = solve_ivp(rhs, (0.0, 1e-3), state, method='DOP853', args=(float(u),),
                          rtol=1e-12, atol=1e-15).y[:, -1]
        # Per state kind an absolute floor far below its size: spool [A], rate, position [m],
        # velocity, pressures [Pa].
        floor = np.array([1e-13, 1e-10, 1e-13, 1e-10, 1e-3] * 2 + [1e-3] * 2)
        error = np.abs(model.state - state)
        assert np.all(error <= 1e-7 * np.abs(state) + floor), error / np.maximum(floor, 1e-30)
    assert abs(state[2]) > 1e-7 and abs(state[4]) > 1e3      # moved, pressurised
    assert abs(state[7]) > 0.0 and abs(state[11]) > 0.0       # the spring moved the other unit


def test_unloaded_speed_is_that_of_the_effective_area():
    # Steady state with the spool held: Q1 = A1 v, Q2 = A2 v and A1 p1 - A2 p2 = B v give
    # v = Kh x (A1 + A2) / (A1^2 + A2^2 + B Kc): closed form from the matrices' steady state.
    p = dataclasses.replace(PARAMS, spring_rate_n_per_m=0.0)
    a, b = state_matrices(p, single_rod_areas=True)
    # Positions integrate; drop them (rows/columns 2 and 7) and solve 0 = A s + B u.
    keep = [i for i in range(12) if i not in (2, 7)]
    steady = np.linalg.solve(a[np.ix_(keep, keep)], -b[keep] @ np.array([1e-3, 0.0]))
    velocity = steady[keep.index(3)]
    a1, a2 = p.piston_side_area_m2, p.annulus_area_m2
    kc = 2.0 * p.pressure_sensitivity_m3_per_s_pa
    expected = p.valve_flow_gain_m3_per_s_a * 1e-3 * (a1 + a2) / (
        a1 * a1 + a2 * a2 + p.load_damping_n_s_per_m * kc)
    assert velocity == pytest.approx(expected, rel=1e-9)
    assert velocity < p.piston_speed_per_current_m_s_a * 1e-3 * 0.75    # slower than 269 mm^2


def test_chambers_stay_between_tank_and_supply():
    # Pushed against the spring at the rated current the piston side rises to supply and
    # the annulus falls to tank: each chamber is clamped, flagged as cavitation.
    config = PwmForceSensorConfig(pwm=PwmConfig(enabled=False), single_rod_areas=True,
                                  params=dataclasses.replace(PARAMS, spring_rate_n_per_m=1e6))
    model = PwmForceSensorModel(config)
    flagged = 0
    for _ in range(300):
        model.step(RATED, 1e-3)
        flagged |= model.measurement().limits_active
    p10, p20 = chamber_operating_point(PARAMS)
    p1, p2 = p10 + model.state[4], p20 + model.state[10]
    assert flagged & LIMIT_CAVITATION
    assert 0.0 <= p2 <= 1e-6 * PARAMS.supply_pressure_pa                       # at tank
    assert PARAMS.supply_pressure_pa * (1 - 1e-6) <= p1 <= PARAMS.supply_pressure_pa
    assert np.all(np.isfinite(model.state))


def test_single_rod_option_is_checked_and_fixed_for_a_model():
    with pytest.raises(ValueError, match='single_rod_areas'):
        PwmForceSensorConfig(single_rod_areas=1)
    model = PwmForceSensorModel(PwmForceSensorConfig())
    with pytest.raises(ValueError, match='single_rod_areas'):
        model.reconfigure(PwmForceSensorConfig(single_rod_areas=True))
