"""The simulated hydraulic Stewart platform (plant_sim model ``stewart_platform``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hydraulic_plant_sim.core.stewart_platform import (StewartPlatformConfig, StewartPlatformModel,
                                                       holding_pressures)
from hydraulic_models.stewart.dynamics import coriolis_matrix, gravity_vector, inertia_matrix
from hydraulic_models.stewart.kinematics import jacobian, leg_lengths

CONFIG = StewartPlatformConfig()
RATED_A = CONFIG.actuator.rated_current_a


def _random_run(config, steps=300, seed=3):
    model = StewartPlatformModel(config)
    rng = np.random.default_rng(seed)
    samples = []
    for k in range(steps):
        if k % 20 == 0:
            current = rng.uniform(-0.4, 0.4, 6) * RATED_A + 0.1 * RATED_A
        model.step(current, 1e-3)
        samples.append(model.measurement())
    return samples


def test_platform_rests_at_home_with_closed_valves_and_holding_pressures():
    model = StewartPlatformModel(CONFIG)
    for _ in range(200):
        model.step([0.0] * 6, 1e-3)
    measurement = model.measurement()
    np.testing.assert_allclose(measurement.posture, CONFIG.geometry.home_posture, atol=1e-12)
    np.testing.assert_allclose(measurement.leg_length_m, 0.6079, atol=1e-12)
    # Six equal forces carry m g: sum of their vertical components.
    cap, rod = holding_pressures(CONFIG)
    force = CONFIG.actuator.cap_area_m2 * cap - CONFIG.actuator.rod_area_m2 * rod
    np.testing.assert_allclose(measurement.actuator_force_n, force, rtol=1e-9)


def test_positive_current_opens_supply_to_the_cap_side_by_the_orifice_equation():
    model = StewartPlatformModel(dataclasses.replace(CONFIG, max_substep_s=1e-7))
    actuator = CONFIG.actuator
    cap, rod = holding_pressures(CONFIG)
    current = np.array([0.005, -0.005, 0.0, 0.0, 0.0, 0.0])
    dt = 1e-7
    model.step(current, dt)
    measurement = model.measurement()
    volume_1, volume_2 = actuator.volumes(0.0)
    coefficient = actuator.orifice_coefficient * actuator.servo_gain_m_per_a
    expected_cap_0 = cap[0] + dt * actuator.bulk_modulus_pa / volume_1 * coefficient * 0.005 * \
        np.sqrt(actuator.supply_pressure_pa - cap[0])
    expected_rod_0 = rod[0] - dt * actuator.bulk_modulus_pa / volume_2 * coefficient * 0.005 * \
        np.sqrt(rod[0] - actuator.return_pressure_pa)
    expected_cap_1 = cap[1] - dt * actuator.bulk_modulus_pa / volume_1 * coefficient * 0.005 * \
        np.sqrt(cap[1] - actuator.return_pressure_pa)
    assert measurement.pressure_cap_pa[0] == pytest.approx(expected_cap_0, rel=1e-6)
    assert measurement.pressure_rod_pa[0] == pytest.approx(expected_rod_0, rel=1e-6)
    assert measurement.pressure_cap_pa[1] == pytest.approx(expected_cap_1, rel=1e-6)
    assert measurement.pressure_cap_pa[2] == pytest.approx(cap[2], rel=1e-9)


def test_equal_positive_currents_lift_the_platform_straight_up():
    model = StewartPlatformModel(CONFIG)
    for _ in range(200):
        model.step([0.2 * RATED_A] * 6, 1e-3)
    measurement = model.measurement()
    assert measurement.posture[2] > 0.6
    np.testing.assert_allclose(measurement.posture[[0, 1, 3, 4, 5]], 0.0, atol=1e-9)


def test_pressures_stay_within_return_and_supply_pressure():
    for measurement in _random_run(CONFIG):
        assert np.all(measurement.pressure_cap_pa >= 0.0)
        assert np.all(measurement.pressure_cap_pa <= CONFIG.actuator.supply_pressure_pa)
        assert np.all(measurement.pressure_rod_pa >= 0.0)
        assert np.all(measurement.pressure_rod_pa <= CONFIG.actuator.supply_pressure_pa)


def test_end_stops_keep_the_legs_within_the_stroke():
    model = StewartPlatformModel(CONFIG)
    shortest = []
    for _ in range(300):
        model.step([-RATED_A] * 6, 1e-3)         # retract against the bottom stops
        shortest.append(model.measurement().leg_length_m.min())
    assert min(shortest) > CONFIG.geometry.min_leg_length_m - 1e-3
    longest = []
    for _ in range(2000):
        model.step([RATED_A] * 6, 1e-3)          # drive out to the top stops
        longest.append(model.measurement().leg_length_m.max())
    assert max(longest) > CONFIG.geometry.max_leg_length_m - 1e-2       # it did get there
    assert max(longest) < CONFIG.geometry.max_leg_length_m + 1e-3
    assert model.measurement().end_stop_contacts == 6


def test_newton_euler_plant_satisfies_the_observers_m_c_g_form():
    # The plant integrates Newton-Euler; the observer and controller use M q'' + C q' + G =
    # J^T tau. Along a plant trajectory (fine steps, central differences) the residual of
    # that form must vanish up to the discretisation (about 1 N here, 0.07 % of m g).
    config = dataclasses.replace(CONFIG, max_substep_s=1e-6)
    geometry = config.geometry
    model = StewartPlatformModel(config)
    rng = np.random.default_rng(4)
    window = 1e-5
    worst = 0.0
    for k in range(1500):
        if k % 300 == 0:
            current = rng.uniform(-0.3, 0.3, 6) * RATED_A + 0.2 * RATED_A
        before = model.measurement()
        model.step(current, window)
        if k % 300 != 299:
            continue
        middle = model.measurement()
        model.step(current, window)
        after = model.measurement()
        q, rate = middle.posture, middle.posture_rate
        accel = (after.posture_rate - before.posture_rate) / (2 * window)
        residual = (inertia_matrix(geometry, q) @ accel
                    + coriolis_matrix(geometry, q, rate) @ rate + gravity_vector(geometry)
                    - jacobian(geometry, q).T @ middle.actuator_force_n)
        worst = max(worst, float(np.max(np.abs(residual))))
    assert abs(after.posture_rate[3:]).max() > 0.01            # it did rotate
    assert worst < 0.01 * geometry.mass_kg * geometry.gravity_m_s2
    np.testing.assert_allclose(leg_lengths(geometry, after.posture), after.leg_length_m,
                               atol=1e-12)


def test_halving_the_substep_changes_the_motion_little():
    coarse = _random_run(CONFIG)
    fine = _random_run(dataclasses.replace(CONFIG, max_substep_s=5e-5))
    posture_difference = max(np.max(np.abs(a.posture - b.posture)) for a, b in zip(coarse, fine))
    force_difference = max(np.max(np.abs(a.actuator_force_n - b.actuator_force_n))
                           for a, b in zip(coarse, fine))
    force_range = np.ptp([b.actuator_force_n for b in fine])
    assert posture_difference < 5e-4
    assert force_difference < 0.01 * force_range


def test_sensor_noise_is_seeded_and_leaves_the_truth_alone():
    noisy = dataclasses.replace(CONFIG, leg_length_noise_m=1e-4, force_noise_n=5.0,
                                noise_seed=7)
    first, second = StewartPlatformModel(noisy), StewartPlatformModel(noisy)
    a, b = first.measurement(), second.measurement()
    np.testing.assert_array_equal(a.leg_length_m, b.leg_length_m)
    assert np.max(np.abs(a.leg_length_m - 0.6079)) > 0.0
    np.testing.assert_allclose(a.posture, CONFIG.geometry.home_posture, atol=1e-15)
    assert np.array_equal(first.measurement().leg_length_m, a.leg_length_m)   # same instant


def test_config_rejects_a_rod_pressure_that_cannot_hold_the_platform():
    with pytest.raises(ValueError, match='initial_rod_pressure_pa'):
        StewartPlatformConfig(initial_rod_pressure_pa=7e6)


def test_plant_parameters_default_to_the_model_and_can_make_the_plant_differ_from_it():
    import math

    from hydraulic_plant_sim.plants.stewart_platform import PARAMETERS, build_config

    values = {spec.name: spec.default for spec in PARAMETERS}
    assert build_config(values) == CONFIG
    mismatched = build_config({**values, 'stewart_platform_inertia_kg_m2': [9.0, 9.0, 15.0],
                               'stewart_servo_gain_m_per_a': 0.09,
                               'stewart_platform_radius_m': 0.2525,
                               'stewart_base_half_angle_rad': math.radians(15.5)})
    assert mismatched.geometry.inertia_kg_m2 == (9.0, 9.0, 15.0)
    assert mismatched.actuator.servo_gain_m_per_a == 0.09
    # Joints moved by millimetres, legs still l0 long at home.
    moved = np.linalg.norm(mismatched.geometry.base_joints_m - CONFIG.geometry.base_joints_m,
                           axis=1)
    np.testing.assert_allclose(moved, 5.3e-3, atol=0.05e-3)   # as PLANT_MISMATCH says
    np.testing.assert_allclose(leg_lengths(mismatched.geometry, mismatched.geometry.home_posture),
                               CONFIG.geometry.nominal_leg_length_m, rtol=1e-12)
    with pytest.raises(ValueError, match='inertia'):
        build_config({**values, 'stewart_platform_inertia_kg_m2': [9.0, 9.0]})
