"""hydraulic_common.core.sampled: the one zero-order-hold sampling (with input delay) of the
project, against scipy's matrix exponential and closed forms."""

from __future__ import annotations

import doctest
import math

import numpy as np
import pytest
import scipy.linalg

from hydraulic_common.core import sampled
from hydraulic_common.core.sampled import expm, zoh, zoh_with_input_delay


def _random_system(seed: int, n: int = 4, m: int = 1):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n)) * 50.0 - 80.0 * np.eye(n)     # stiff-ish, like the actuator
    B = rng.normal(size=(n, m))
    return A, B


@pytest.mark.parametrize('seed', range(5))
def test_expm_agrees_with_scipy(seed):
    A, _ = _random_system(seed)
    for scale in (1e-4, 1e-3, 1e-2, 0.1):
        np.testing.assert_allclose(expm(A * scale), scipy.linalg.expm(A * scale),
                                   rtol=1e-12, atol=1e-14)


def test_expm_refuses_a_non_square_matrix():
    with pytest.raises(ValueError, match='square'):
        expm(np.zeros((2, 3)))


@pytest.mark.parametrize('seed', range(3))
def test_zoh_matches_the_integral_by_scipy(seed):
    A, B = _random_system(seed, m=2)
    T = 1e-3
    Ad, Bd = zoh(A, B, T)
    block = scipy.linalg.expm(np.block([[A, B], [np.zeros((2, 6))]]) * T)
    np.testing.assert_allclose(Ad, block[:4, :4], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(Bd, block[:4, 4:], rtol=1e-12, atol=1e-15)


def test_first_order_lag_in_closed_form():
    tau, T, d = 0.5, 0.1, 0.03
    a, b = -1.0 / tau, 1.0 / tau
    Ad, B0, B1 = zoh_with_input_delay([[a]], [b], T, d)
    assert Ad[0, 0] == pytest.approx(math.exp(-T / tau), rel=1e-14)
    # u[k] acts over the last T - d, u[k - 1] over the first d, carried on by e^(a (T - d))
    assert B0[0, 0] == pytest.approx(1.0 - math.exp(-(T - d) / tau), rel=1e-13)
    assert B1[0, 0] == pytest.approx(math.exp(-(T - d) / tau) * (1.0 - math.exp(-d / tau)),
                                     rel=1e-13)
    # the two parts make up the undelayed hold
    _, Bd = zoh([[a]], [b], T)
    assert B0[0, 0] + B1[0, 0] == pytest.approx(Bd[0, 0], rel=1e-13)


@pytest.mark.parametrize('seed', range(3))
def test_delay_at_the_ends_of_the_period(seed):
    A, B = _random_system(seed)
    T = 1e-3
    Ad, Bd = zoh(A, B, T)
    Ad0, B0, B1 = zoh_with_input_delay(A, B, T, 0.0)
    np.testing.assert_array_equal(Ad0, Ad)
    np.testing.assert_allclose(B0, Bd, rtol=1e-13, atol=1e-18)
    assert not np.any(B1)
    _, B0, B1 = zoh_with_input_delay(A, B, T, T)
    assert not np.any(B0)
    np.testing.assert_allclose(B1, Bd, rtol=1e-13, atol=1e-18)


@pytest.mark.parametrize('call, match', [
    (lambda: zoh_with_input_delay([[-1.0]], [1.0], 1e-3, 2e-3), 'within'),
    (lambda: zoh_with_input_delay([[-1.0]], [1.0], 1e-3, -1e-6), 'within'),
    (lambda: zoh([[-1.0]], [1.0], 0.0), 'positive'),
    (lambda: zoh([[-1.0]], [1.0], math.nan), 'positive'),
    (lambda: zoh([[-1.0, 0.0]], [1.0], 1e-3), 'square'),
    (lambda: zoh([[-1.0]], [1.0, 2.0], 1e-3), 'rows'),
    (lambda: zoh_with_input_delay([[-1.0]], [[1.0, 2.0]], 1e-3, 0.0), 'one input'),
])
def test_bad_input_is_refused_naming_it(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_the_docstring_examples_hold():
    failures, tried = doctest.testmod(sampled, verbose=False)
    assert tried >= 2 and failures == 0
