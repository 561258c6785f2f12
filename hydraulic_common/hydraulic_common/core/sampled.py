"""Exact sampling of linear systems under a zero-order hold, with an input delay (ROS-free).

One implementation for the controllers, which design on the sampled Conrad & Jensen model
(:mod:`hydraulic_controllers.core.conrad_jensen_force`), and the force-model fit, which
simulates its candidates with it (:mod:`hydraulic_identification.core.force_model`).

The matrix exponential is numpy's own (:func:`expm`): the matrices are small and well scaled
(a few states, the controllers' in design units), and scipy's ``expm`` goes through LAPACK,
whose thread pool cost 50 ms a call on a loaded machine - too much for a design that runs in a
controller's loop thread when a parameter changes. The PWM plant's 12-state single-rod model
(:mod:`hydraulic_plant_sim.core.pwm_force_sensor`) is in SI units, badly scaled, and keeps
scipy's Pade-based ``expm``: with numpy's its equal-area case does not match the single-area
model to 1e-9 (``tests/core/test_pwm_force_sensor_single_rod.py``).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ['expm', 'zoh', 'zoh_with_input_delay']

_TAYLOR_TERMS = 16


def expm(matrix) -> np.ndarray:
    """Matrix exponential of a small square matrix.

    Parameters
    ----------
    matrix : array_like, shape (n, n)
        Real square matrix.

    Returns
    -------
    ndarray, shape (n, n)
        ``e^matrix`` (NaN where the matrix holds NaN or infinity: a fit's search may try such
        a candidate and must see it fail, not raise).

    Notes
    -----
    Scaling and squaring: the matrix is divided by ``2**s`` until its 1-norm is at most 0.5,
    its exponential summed from a 16-term Taylor series (truncation error below ``0.5**17 /
    17!``, far under double precision) and squared ``s`` times. Agrees with
    ``scipy.linalg.expm`` to rounding on the small, well-scaled matrices used here.
    """
    matrix = np.asarray(matrix, dtype=float)
    if matrix.ndim != 2 or matrix.shape[0] != matrix.shape[1]:
        raise ValueError(f'expm needs a square matrix, got shape {matrix.shape}')
    norm = float(np.max(np.sum(np.abs(matrix), axis=0))) if matrix.size else 0.0
    squarings = max(0, int(math.ceil(math.log2(norm))) + 1) if norm > 0.5 else 0
    scaled = matrix / 2.0 ** squarings
    result = np.eye(len(matrix))
    term = np.eye(len(matrix))
    for k in range(1, _TAYLOR_TERMS + 1):
        term = term @ scaled / k
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


def _hold_integrals(A: np.ndarray, B: np.ndarray, duration_s: float):
    """``(e^(A t), int_0^t e^(A s) ds B)`` at ``t = duration_s``, from one exponential of the
    block matrix ``[[A, B], [0, 0]] t``."""
    n, m = A.shape[0], B.shape[1]
    block = np.zeros((n + m, n + m))
    block[:n, :n] = A * duration_s
    block[:n, n:] = B * duration_s
    exponential = expm(block)
    return exponential[:n, :n], exponential[:n, n:]


def _system(A, B) -> tuple[np.ndarray, np.ndarray]:
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f'A must be square, got shape {A.shape}')
    if B.ndim == 1:
        B = B.reshape(-1, 1)
    if B.ndim != 2 or B.shape[0] != A.shape[0]:
        raise ValueError(f'B must have {A.shape[0]} rows, got shape {B.shape}')
    return A, B


def zoh(A, B, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Sample ``x' = A x + B u`` exactly for an input held constant over each period.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n,) or (n, m)
        Input matrix (a vector: one input).
    period_s : float
        Hold time [s], positive.

    Returns
    -------
    Ad : ndarray, shape (n, n)
        ``e^(A T)``.
    Bd : ndarray, shape (n, m)
        ``int_0^T e^(A s) ds B``: ``x[k+1] = Ad x[k] + Bd u[k]``.

    Raises
    ------
    ValueError
        If the shapes do not fit or ``period_s`` is not positive and finite.

    Examples
    --------
    A first-order lag ``1 / (1 + tau s)`` held over ``T``:

    >>> Ad, Bd = zoh([[-1.0 / 0.5]], [1.0 / 0.5], 0.1)
    >>> round(float(Ad[0, 0]), 6), round(float(Bd[0, 0]), 6)   # e^(-T/tau), 1 - e^(-T/tau)
    (0.818731, 0.181269)
    """
    if not (math.isfinite(period_s) and period_s > 0.0):
        raise ValueError(f'period_s must be positive and finite, got {period_s!r}')
    A, B = _system(A, B)
    return _hold_integrals(A, B, period_s)


def zoh_with_input_delay(A, B, period_s: float, delay_s: float):
    """Sample ``x' = A x + B u(t - d)`` exactly for a held input delayed by ``0 <= d <= T``.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n,) or (n, 1)
        Input matrix of the single input.
    period_s : float
        Hold time ``T`` [s], positive.
    delay_s : float
        Input delay ``d`` [s], within ``[0, T]`` (a longer delay: whole periods of it as a
        shift register of past inputs, the rest here).

    Returns
    -------
    Ad : ndarray, shape (n, n)
        ``e^(A T)``.
    B0 : ndarray, shape (n, 1)
        ``int_0^(T-d) e^(A s) ds B``, the weight of ``u[k]``.
    B1 : ndarray, shape (n, 1)
        ``e^(A (T-d)) int_0^d e^(A s) ds B``, the weight of ``u[k-1]``:
        ``x[k+1] = Ad x[k] + B0 u[k] + B1 u[k-1]``.

    Raises
    ------
    ValueError
        If the shapes do not fit, ``period_s`` is not positive or ``delay_s`` is outside
        ``[0, period_s]``.

    See Also
    --------
    zoh : the same without delay (``B0 = Bd``, ``B1 = 0`` at ``d = 0``).

    Notes
    -----
    Over one period the input is ``u[k-1]`` for the first ``d`` seconds and ``u[k]`` for the
    remaining ``T - d``; each part is the block-matrix exponential of :func:`zoh` over its
    length, the first carried to the period's end by ``e^(A (T-d))`` [1]_.

    References
    ----------
    .. [1] G. F. Franklin, J. D. Powell and M. L. Workman, *Digital Control of Dynamic
       Systems*, 3rd ed., Addison-Wesley, 1998 (sampling systems with a time delay).

    Examples
    --------
    >>> Ad, B0, B1 = zoh_with_input_delay([[-2.0]], [2.0], 0.1, 0.1)   # one whole period
    >>> float(B0[0, 0]), round(float(B1[0, 0]), 6)
    (0.0, 0.181269)
    """
    if not (math.isfinite(period_s) and period_s > 0.0):
        raise ValueError(f'period_s must be positive and finite, got {period_s!r}')
    if not 0.0 <= delay_s <= period_s:
        raise ValueError(f'delay {delay_s} s must be within [0, {period_s}] s')
    A, B = _system(A, B)
    if B.shape[1] != 1:
        raise ValueError(f'zoh_with_input_delay samples one input, B has {B.shape[1]} columns')
    Ad, _ = _hold_integrals(A, B, period_s)
    phi_rest, gamma_rest = _hold_integrals(A, B, period_s - delay_s)
    _, gamma_delay = _hold_integrals(A, B, delay_s)
    return Ad, gamma_rest, phi_rest @ gamma_delay
