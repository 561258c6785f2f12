"""Backstepping control of the hydraulic Stewart platform (thesis (4.14), (4.15), (4.17))."""

from __future__ import annotations

import numpy as np
import pytest

from hydraulic_controllers.core.stewart_backstepping import (BacksteppingConfig,
                                                             BacksteppingController,
                                                             ReferenceSample, blended_reference,
                                                             default_gains, table_4_2_reference)
from hydraulic_plant_sim.core.stewart_platform import (StewartPlatformConfig, StewartPlatformModel,
                                                       holding_pressures)
from hydraulic_models.stewart.geometry import StewartGeometry
from stewart_observer.core.observer import ObserverConfig, PoseObserver

PLANT = StewartPlatformConfig()
GEOMETRY = PLANT.geometry
HOME = GEOMETRY.home_posture


def _at_rest(reference_value):
    cap, rod = holding_pressures(PLANT)
    force = PLANT.actuator.cap_area_m2 * cap - PLANT.actuator.rod_area_m2 * rod
    controller = BacksteppingController(BacksteppingConfig())
    reference = ReferenceSample(np.asarray(reference_value, float), np.zeros(6), np.zeros(6))
    return controller.step(HOME, np.zeros(6), reference, np.full(6, 0.6079), force, cap, rod,
                           1e-3), force


def test_at_the_reference_at_rest_the_desired_forces_hold_the_weight_and_valves_stay_shut():
    output, force = _at_rest(HOME)
    np.testing.assert_allclose(output.desired_force_n, force, rtol=1e-9)
    np.testing.assert_allclose(output.current_a, 0.0, atol=1e-15)


def test_a_reference_above_asks_for_more_force_and_opens_the_valves_to_supply():
    output, force = _at_rest(HOME + [0, 0, 0.01, 0, 0, 0])
    assert np.all(output.desired_force_n > force)
    assert np.all(output.current_a > 0.0)
    output, force = _at_rest(HOME + [0, 0, -0.01, 0, 0, 0])
    assert np.all(output.current_a < 0.0)


def test_desired_forces_are_kept_within_what_a_cylinder_can_make():
    output, _ = _at_rest(HOME + [0, 0, 1.0, 0, 0, 0])
    assert np.all(output.desired_force_n <= PLANT.actuator.max_force_n + 1e-9)
    assert np.all(np.abs(output.current_a) <= 0.01)


def test_default_gains_give_each_axis_a_double_pole():
    kp, kd, lam = default_gains(StewartGeometry(), omega_rad_s=40.0)
    mass = 150.0
    # m e'' + (m lam + kd) e' + (kd lam + kp) e = 0  ->  (s + 40)^2 m
    assert mass * lam[0] + kd[0] == pytest.approx(2 * 40 * mass)
    assert kd[0] * lam[0] + kp[0] == pytest.approx(40 ** 2 * mass)


def test_blended_reference_starts_at_the_start_posture_and_joins_table_4_2():
    start = HOME
    at_zero = blended_reference(table_4_2_reference(0.0), start, 0.0, 1.0)
    np.testing.assert_allclose(at_zero.value, start)
    np.testing.assert_allclose(at_zero.rate, 0.0, atol=1e-12)
    later = blended_reference(table_4_2_reference(1.5), start, 1.5, 1.0)
    np.testing.assert_allclose(later.value, table_4_2_reference(1.5).value)
    # Derivatives are consistent with the value (central differences).
    h = 1e-6
    plus = blended_reference(table_4_2_reference(0.4 + h), start, 0.4 + h, 1.0)
    minus = blended_reference(table_4_2_reference(0.4 - h), start, 0.4 - h, 1.0)
    middle = blended_reference(table_4_2_reference(0.4), start, 0.4, 1.0)
    np.testing.assert_allclose((plus.value - minus.value) / (2 * h), middle.rate, atol=1e-6)
    np.testing.assert_allclose((plus.rate - minus.rate) / (2 * h), middle.acceleration,
                               atol=1e-5)


def test_closed_loop_with_observer_tracks_table_4_2_after_the_blend():
    # Plant, observer and controller cores at 1 kHz with the command acting one sample late
    # (what the lockstep loop does); the observer starts 0.1 m off in x and z and control
    # starts once it has converged.
    plant = StewartPlatformModel(PLANT)
    observer = PoseObserver(ObserverConfig(), HOME + [0.1, 0, 0.1, 0, 0, 0])
    controller = BacksteppingController(BacksteppingConfig())
    dt, pending, start, errors = 1e-3, np.zeros(6), None, []
    for k in range(1600):
        t = k * dt
        measurement = plant.measurement()
        estimate = observer.step(measurement.leg_length_m, measurement.actuator_force_n, dt)
        current = np.zeros(6)
        if start is None and estimate.converged:
            start = (t, estimate.posture)
        if start is not None:
            elapsed = t - start[0]
            reference = blended_reference(table_4_2_reference(elapsed), start[1], elapsed, 1.0)
            current = controller.step(estimate.posture, estimate.posture_rate, reference,
                                      measurement.leg_length_m, measurement.actuator_force_n,
                                      measurement.pressure_cap_pa, measurement.pressure_rod_pa,
                                      dt).current_a
            if elapsed > 1.2:
                errors.append(measurement.posture - reference.value)
        plant.step(pending, dt)
        pending = current
    assert start is not None and 0.08 < start[0] < 0.2
    worst = np.max(np.abs(errors), axis=0)
    assert np.all(worst[:3] < 0.004)          # the thesis: 4 mm (x), 5 mm (y), z -> 0
    assert np.all(worst[3:5] < 0.03)          # roll, pitch 0.03 rad
    assert worst[5] < 0.01                    # yaw 0.01 rad


# --- the oil-column gain rule and integral action (issue 17) ---

def test_oil_column_frequencies_contain_the_pure_heave_mode():
    from hydraulic_controllers.core.stewart_backstepping import oil_column_frequencies
    from hydraulic_models.stewart.kinematics import jacobian, leg_lengths

    actuator = PLANT.actuator
    posture = np.array([0.0, 0.0, 0.85, 0.0, 0.0, 0.0])
    # By hand: at a symmetric posture heave decouples; k_z = sum_i k_i J_iz^2 over m.
    v1, v2 = actuator.volumes(leg_lengths(GEOMETRY, posture) - GEOMETRY.nominal_leg_length_m)
    leg_stiffness = actuator.bulk_modulus_pa * (actuator.cap_area_m2 ** 2 / v1
                                                + actuator.rod_area_m2 ** 2 / v2)
    heave = np.sqrt(np.sum(leg_stiffness * jacobian(GEOMETRY, posture)[:, 2] ** 2)
                    / GEOMETRY.mass_kg)
    frequencies = oil_column_frequencies(GEOMETRY, actuator, posture)
    assert np.all(np.diff(frequencies) >= 0.0)
    assert np.min(np.abs(frequencies - heave)) < 1e-9 * heave
    # Longer legs, more oil, softer columns.
    assert oil_column_frequencies(GEOMETRY, actuator, HOME)[0] > frequencies[0]


@pytest.mark.parametrize('integral', [True, False])
def test_oil_column_gains_place_every_axis_at_the_stated_pole(integral):
    from hydraulic_controllers.core.stewart_backstepping import (oil_column_frequencies,
                                                                 oil_column_gains)
    from hydraulic_models.stewart.dynamics import inertia_matrix

    posture = np.array([0.0, 0.0, 0.85, 0.0, 0.0, 0.0])
    gains = oil_column_gains(GEOMETRY, PLANT.actuator, posture, ratio=3.0, integral=integral)
    slowest = oil_column_frequencies(GEOMETRY, PLANT.actuator, posture)[0]
    assert gains.k_tau == pytest.approx(slowest)
    assert gains.omega_rad_s == pytest.approx(slowest / 3.0)
    inertia = np.diag(inertia_matrix(GEOMETRY, posture))
    for axis in range(6):
        m, kp, kd, lam, ki = (inertia[axis], gains.kp[axis], gains.kd[axis], gains.lam[axis],
                              gains.ki[axis])
        # M s^3 + (M lam + Kd) s^2 + (Kd lam + Kp) s + Ki (without Ki: one s less).
        poly = [m, m * lam + kd, kd * lam + kp, ki] if integral else [m, m * lam + kd,
                                                                      kd * lam + kp]
        roots = np.roots(poly)
        np.testing.assert_allclose(roots, -gains.omega_rad_s, rtol=1e-3)
    assert (min(gains.ki) > 0.0) == integral


def test_integral_action_grows_with_a_held_error_and_stops_at_its_limit():
    cap, rod = holding_pressures(PLANT)
    force = PLANT.actuator.cap_area_m2 * cap - PLANT.actuator.rod_area_m2 * rod
    ki, limit = 1000.0, 0.5
    controller = BacksteppingController(BacksteppingConfig(ki=(0, 0, ki, 0, 0, 0),
                                                           integral_limit=(limit,) * 6))
    reference = ReferenceSample(HOME + [0, 0, 0.01, 0, 0, 0], np.zeros(6), np.zeros(6))
    terms = []
    for _ in range(10):
        controller.step(HOME, np.zeros(6), reference, np.full(6, 0.6079), force, cap, rod, 1e-3)
        terms.append(controller.integral_term[2])
    # e = -0.01 m held: Ki e dt per sample, the other axes untouched.
    np.testing.assert_allclose(terms, -ki * 0.01 * 1e-3 * np.arange(1, 11), rtol=1e-9)
    assert np.all(controller.integral_term[[0, 1, 3, 4, 5]] == 0.0)
    for _ in range(100):
        controller.step(HOME, np.zeros(6), reference, np.full(6, 0.6079), force, cap, rod, 1e-3)
    assert controller.integral_term[2] == pytest.approx(-limit)
    controller.reset()
    assert np.all(controller.integral_term == 0.0)


def test_config_rejects_negative_or_malformed_integral_gains():
    with pytest.raises(ValueError, match='ki'):
        BacksteppingConfig(ki=(0, 0, -1.0, 0, 0, 0))
    with pytest.raises(ValueError, match='integral_limit'):
        BacksteppingConfig(integral_limit=(1.0, 2.0))


def _held_heave(plant_mass_kg, integral, seconds=2.5):
    """Closed loop (lockstep, one sample of command delay), a 150 kg model and a heavier plant
    lifted 0.1 m; mean z error over the last 0.5 s and the rule's Kp_z."""
    import dataclasses

    from hydraulic_controllers.core.stewart_backstepping import oil_column_gains

    plant = StewartPlatformModel(dataclasses.replace(
        PLANT, geometry=dataclasses.replace(GEOMETRY, mass_kg=plant_mass_kg)))
    gains = oil_column_gains(GEOMETRY, PLANT.actuator, [0, 0, 0.85, 0, 0, 0], integral=integral)
    # The clamp wide enough for this payload (the default m g carries 44 kg here).
    controller = BacksteppingController(BacksteppingConfig(
        kp=gains.kp, kd=gains.kd, lam=gains.lam, ki=gains.ki, k_tau=gains.k_tau,
        integral_limit=tuple(2.0 * value for value in BacksteppingConfig().integral_limit)))
    observer = PoseObserver(ObserverConfig(), HOME)
    target = ReferenceSample(HOME + [0, 0, 0.1, 0, 0, 0], np.zeros(6), np.zeros(6))
    pending, errors = np.zeros(6), []
    steps = round(seconds * 1000)
    for k in range(steps):
        m = plant.measurement()
        estimate = observer.step(m.leg_length_m, m.actuator_force_n, 1e-3)
        reference = blended_reference(target, HOME, k * 1e-3, 0.5)
        output = controller.step(estimate.posture, estimate.posture_rate, reference,
                                 m.leg_length_m, m.actuator_force_n, m.pressure_cap_pa,
                                 m.pressure_rod_pa, 1e-3)
        plant.step(pending, 1e-3)
        pending = output.current_a
        if k >= steps - 500:
            errors.append(m.posture[2] - reference.value[2])
    return float(np.mean(errors)), gains.kp[2]


def test_a_heavier_plant_settles_where_the_linear_analysis_predicts_and_integral_action_helps():
    from hydraulic_controllers.core.stewart_backstepping import (oil_column_gains,
                                                                 steady_heave_error)

    gains = oil_column_gains(GEOMETRY, PLANT.actuator, [0, 0, 0.85, 0, 0, 0], integral=False)
    predicted = steady_heave_error(200.0, 150.0, gains.kp[2], gains.kd[2], gains.lam[2],
                                   ObserverConfig().eigenvalues_per_s)
    offset, _ = _held_heave(200.0, integral=False)
    # The thesis' law on the oil-column gains: 15 mm low, 5.4 mm of it gravity, the rest the
    # observer's velocity bias.
    assert offset == pytest.approx(predicted, rel=0.05)
    # Integral action: what is left is the observer's own a / k2 (0.76 mm) and a slowly
    # decaying ring after the lift (about -1.1 mm mean over the last 0.5 s of 2.5 s).
    offset_integral, _ = _held_heave(200.0, integral=True)
    floor = steady_heave_error(200.0, 150.0, 1.0, 1.0, 1.0, ObserverConfig().eigenvalues_per_s,
                               integral=True)
    assert abs(offset_integral) < 0.15 * abs(predicted)
    assert abs(offset_integral) > 0.5 * abs(floor)


def test_the_heave_prediction_counts_only_what_the_integral_clamp_lets_it_carry():
    from hydraulic_controllers.core.stewart_backstepping import steady_heave_error

    args = (200.0, 150.0, 1e5, 5e3, 10.0, (-45.0, -96.0))
    free = steady_heave_error(*args, integral=True)
    without = steady_heave_error(*args)
    assert steady_heave_error(*args, integral=True, integral_limit_n=1e9) == free
    assert steady_heave_error(*args, integral=True, integral_limit_n=0.0) == pytest.approx(
        without)
    assert without < steady_heave_error(*args, integral=True, integral_limit_n=500.0) < free
