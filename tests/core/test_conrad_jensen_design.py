"""Conrad & Jensen designs: where the poles go, what the observer does, what the paper predicts."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from hydraulic_models.conrad_jensen import ConradJensenParameters, linear_state_space
from hydraulic_controllers.core.conrad_jensen_force import (STRATEGIES,
                                                            ConradJensenForceController,
                                                            DesignError, ForceControlSpec,
                                                            continuous_disturbance_amplitude_pct,
                                                            design_force_control)
from hydraulic_controllers.core.force_feedback import ForceFeedbackConfig
from hydraulic_common.core.sampled import zoh_with_input_delay
from hydraulic_controllers.core.pole_placement import Scaling, ackermann, observer_gain

T = 1e-3
PAPER_GAIN_A_PER_N = 3.5e-4 / 470.0


@pytest.fixture(scope='module')
def design():
    return design_force_control(ForceControlSpec())


# --- pole placement tools ---------------------------------------------------------------------

def test_ackermann_places_repeated_poles_of_a_third_order_system():
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-6.0, -11.0, -6.0]])
    B = np.array([[0.0], [0.0], [1.0]])
    K = ackermann(A, B, [-2.0, -2.0, -2.0])
    np.testing.assert_allclose(np.poly(np.linalg.eigvals(A - B @ K)), np.poly([-2.0] * 3),
                               atol=1e-9)


def test_observer_gain_is_the_dual_placement():
    A = np.array([[0.0, 1.0], [-2.0, -3.0]])
    C = np.array([[1.0, 0.0]])
    L = observer_gain(A, C, [-10.0, -12.0])
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(A - L @ C).real), [-12.0, -10.0])


def test_ackermann_refuses_the_unscaled_si_model():
    model = linear_state_space(ConradJensenParameters())
    with pytest.raises(ValueError, match='scale'):
        ackermann(np.asarray(model.A), np.asarray(model.B), [-500.0] * 3)


def test_zoh_with_delay_matches_fine_integration():
    A = np.array([[-3.0, 1.0], [0.0, -7.0]])
    B = np.array([[0.0], [2.0]])
    Ad, B0, B1 = zoh_with_input_delay(A, B, 0.1, 0.03)
    # x[k+1] for u[k-1] = 1, u[k] = -2: the input switches from 1 to -2 at t = 0.03.
    fine = scipy.linalg.expm
    x = np.array([[0.5], [-1.0]])
    h = 1e-5
    blk = np.zeros((3, 3))
    blk[:2, :2], blk[:2, 2:] = A, B
    step = fine(blk * h)
    state = x.copy()
    for i in range(10000):
        u = 1.0 if i * h < 0.03 - 1e-12 else -2.0
        state = step[:2, :2] @ state + step[:2, 2:] * u
    np.testing.assert_allclose(Ad @ x + B0 * -2.0 + B1 * 1.0, state, rtol=1e-9, atol=1e-12)


# --- the paper in continuous time ------------------------------------------------------------

@pytest.mark.parametrize('strategy, expected_pct, tolerance_pct', [
    # The seed reference's frequency-domain reading of the linear model (section 1).
    ('force_feedback', 131.0, 1.0),
    ('force_feedback_velocity_ff', 5.7, 0.1),
    ('state_feedback', 120.0, 1.0),
    ('state_feedback_integral', 2.9, 0.1),
    ('state_feedback_integral_velocity_ff', 0.1, 0.05),
])
def test_continuous_theory_gives_the_seed_reference_figures(strategy, expected_pct,
                                                            tolerance_pct):
    assert continuous_disturbance_amplitude_pct(strategy) == pytest.approx(
        expected_pct, abs=tolerance_pct)


def test_continuous_theory_orders_the_strategies_as_the_paper():
    pct = {s: continuous_disturbance_amplitude_pct(s) for s in STRATEGIES}
    assert pct['force_feedback'] > pct['state_feedback'] > pct['force_feedback_velocity_ff'] \
        > pct['state_feedback_integral'] >= pct['state_feedback_integral_velocity_ff']


# --- discrete design ------------------------------------------------------------------------

def test_closed_loop_eigenvalues_are_the_mapped_poles(design):
    z_controller = math.exp(-500.0 * T)
    z_observer = math.exp(-1000.0 * T)
    # State feedback with the delay state and the current observer (separation principle):
    # three at exp(-0.5), three at exp(-1), the delay state's at 0.
    expected = np.sort([z_controller] * 3 + [z_observer] * 3 + [0.0])
    np.testing.assert_allclose(np.sort(np.abs(design.state_feedback_eigenvalues)), expected,
                               atol=2e-3)
    expected_costate = np.sort([z_controller] * 4 + [z_observer] * 3 + [0.0])
    np.testing.assert_allclose(np.sort(np.abs(design.costate_eigenvalues)), expected_costate,
                               atol=2e-3)


def test_observer_error_decays_at_the_observer_poles(design):
    # Current estimator error: e[k+1] = (I - M C) Ad e[k] in design units.
    M = (design.observer_gain * np.array([6e4, 6e4, 1e-5])).reshape(3, 1)
    error_map = (np.eye(3) - M @ design.C) @ design.Ad
    np.testing.assert_allclose(np.poly(np.linalg.eigvals(error_map)),
                               np.poly([math.exp(-1000.0 * T)] * 3), atol=1e-6)
    error = np.array([[1.0], [-2.0], [3.0]])
    for _ in range(40):
        error = error_map @ error
    # A triple pole at exp(-1) ~ 0.368: after 40 samples the error is ~1e-17 * poly(40).
    assert np.linalg.norm(error) < 1e-12


def test_costate_design_has_zero_static_error_on_the_linear_model(design):
    controller = ConradJensenForceController(design, 'state_feedback_integral',
                                             ForceFeedbackConfig(PAPER_GAIN_A_PER_N))
    model = linear_state_space(ConradJensenParameters())
    scaling = Scaling(np.array([6e4, 6e4, 1e-5]), 1e-3)
    A, B, C = scaling.system(np.asarray(model.A), np.asarray(model.B), np.asarray(model.C))
    Ad, B0, B1 = zoh_with_input_delay(A, B, T, T)
    x = np.zeros((3, 1))
    previous = 0.0
    for _ in range(400):
        force = float((C @ x)[0, 0])
        current_ma = controller.update(300.0, force) / 1e-3
        x = Ad @ x + B0 * current_ma + B1 * previous
        previous = current_ma
    assert float((C @ x)[0, 0]) == pytest.approx(300.0, abs=1e-6)


def test_delay_unaware_design_fails_near_the_papers_ceiling_and_the_aware_one_does_not():
    spec = dict(controller_poles_rad_s=(-800.0,) * 3, costate_pole_rad_s=-800.0)
    with pytest.raises(DesignError, match='unstable'):
        design_force_control(ForceControlSpec(**spec, delay_compensation=False))
    assert design_force_control(ForceControlSpec(**spec)).spectral_radius(
        'state_feedback_integral') < 0.5
    # At the paper's -500 rad/s both are stable.
    assert design_force_control(ForceControlSpec(delay_compensation=False)).spectral_radius(
        'state_feedback_integral') < 1.0


@pytest.mark.parametrize('spec, message', [
    (dict(controller_poles_rad_s=(-500.0, -500.0, 10.0)), 'controller_poles'),
    (dict(controller_poles_rad_s=(-500.0, -500.0)), 'controller_poles'),
    (dict(controller_poles_rad_s=(-900.0, -500.0, -500.0)), 'limit'),
    (dict(observer_poles_rad_s=(-1000.0, math.nan, -1000.0)), 'observer_poles'),
    (dict(costate_pole_rad_s=0.0), 'costate_pole'),
    (dict(command_delay_s=0.002), 'command_delay_s'),
    (dict(sample_period_s=0.0), 'sample_period_s'),
])
def test_invalid_designs_are_refused_naming_the_culprit(spec, message):
    with pytest.raises(DesignError, match=message):
        ForceControlSpec(**spec)


def test_gains_are_reported_in_si_and_match_the_papers_feedforward(design):
    params = ConradJensenParameters()
    kq = params.flow_gain_at(500.0 / params.piston_area_m2)
    # The paper's R a / kq [V per m/s] divided by R: our input is the current.
    assert design.feedforward_gain == pytest.approx(params.piston_area_m2 / kq, rel=1e-12)
    assert design.state_gain.shape == (3,) and np.all(np.isfinite(design.state_gain))
    assert design.costate_gain > 0.0



def test_the_no_load_feedforward_takes_kq_at_zero_load_pressure(design):
    params = ConradJensenParameters()
    controller = ConradJensenForceController(design, 'force_feedback_velocity_ff',
                                             ForceFeedbackConfig(PAPER_GAIN_A_PER_N),
                                             'linear_no_load')
    no_load = params.piston_area_m2 * 0.1 / (params.flow_gain_coefficient
                                             * math.sqrt(params.supply_pressure_pa))
    # Independent of the measured load pressure, and below the working point's a / kq.
    for pressure_pa in (0.0, 2.3e6, -2.3e6):
        assert controller.feedforward_current(0.1, pressure_pa) == pytest.approx(no_load,
                                                                                 rel=1e-12)
    assert no_load < design.feedforward_gain * 0.1

# --- switching --------------------------------------------------------------------------------

def test_switching_into_a_costate_strategy_does_not_move_the_command(design):
    controller = ConradJensenForceController(design, 'force_feedback',
                                             ForceFeedbackConfig(PAPER_GAIN_A_PER_N))
    # Run force feedback against a steady force, then switch.
    for _ in range(200):
        before = controller.update(500.0, 391.0, 0.0, 0.0)
    for strategy in ('state_feedback_integral', 'state_feedback_integral_velocity_ff'):
        controller.set_strategy('force_feedback')
        for _ in range(50):
            before = controller.update(500.0, 391.0, 0.0, 0.0)
        controller.set_strategy(strategy)
        after = controller.update(500.0, 391.0, 0.0, 0.0)
        assert after == pytest.approx(before, abs=2e-3 * abs(before)), strategy


def test_unknown_strategy_is_refused_with_the_valid_ones(design):
    controller = ConradJensenForceController(design, 'force_feedback',
                                             ForceFeedbackConfig(PAPER_GAIN_A_PER_N))
    with pytest.raises(ValueError, match='state_feedback_integral_velocity_ff'):
        controller.set_strategy('bang_bang')
    assert controller.strategy == 'force_feedback'
