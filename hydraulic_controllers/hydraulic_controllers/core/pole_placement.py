"""Pole placement for single-input systems (numpy only; sampling is
:mod:`hydraulic_common.core.sampled`).

Ackermann's formula is exact but works through the controllability matrix, whose condition
number explodes with badly scaled states: the Conrad & Jensen model in SI units spans about
twenty orders of magnitude (alpha4 ~ 1e13, B ~ 1e-2) and is numerically rank-deficient. Callers
therefore design on a *scaled* model (see :class:`Scaling`) and every function here returns the
achieved eigenvalues so they can be checked against the request.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ['Scaling', 'ackermann', 'observer_gain', 'is_stable_discrete',
           'controllability_condition']


@dataclass(frozen=True)
class Scaling:
    """x_scaled = S x, u_scaled = u / u_unit; A_s = S A S^-1, B_s = S B u_unit, C_s = C S^-1."""

    state: np.ndarray   # diagonal of S (n,)
    input_unit: float   # one scaled input unit in SI (e.g. 1e-3 A for mA)

    def system(self, A: np.ndarray, B: np.ndarray, C: np.ndarray):
        S = np.diag(self.state)
        S_inv = np.diag(1.0 / self.state)
        return S @ A @ S_inv, S @ B * self.input_unit, C @ S_inv


def controllability_condition(A: np.ndarray, B: np.ndarray) -> float:
    n = A.shape[0]
    Q = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(n)])
    return float(np.linalg.cond(Q))


def ackermann(A: np.ndarray, B: np.ndarray, poles) -> np.ndarray:
    """State feedback K (1 x n) with eig(A - B K) = poles; single input, any multiplicity.

    Raises ``ValueError`` if (A, B) is not controllable to working precision.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(-1, 1)
    n = A.shape[0]
    poles = np.asarray(poles, dtype=complex)
    if poles.shape != (n,):
        raise ValueError(f'need {n} poles, got {poles.shape[0]}')
    Q = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(n)])
    if np.linalg.cond(Q) > 1e12:
        raise ValueError('system not controllable to working precision '
                         f'(cond {np.linalg.cond(Q):.2g}); scale the states')
    coefficients = np.real_if_close(np.poly(poles))
    if np.iscomplexobj(coefficients):
        raise ValueError('complex poles must come in conjugate pairs')
    phi = sum(c * np.linalg.matrix_power(A, n - k) for k, c in enumerate(coefficients))
    last_row = np.zeros((1, n))
    last_row[0, -1] = 1.0
    return last_row @ np.linalg.solve(Q, phi)


def observer_gain(A: np.ndarray, C: np.ndarray, poles) -> np.ndarray:
    """L (n x 1) with eig(A - L C) = poles: the dual of :func:`ackermann`."""
    return ackermann(np.asarray(A).T, np.asarray(C).reshape(1, -1).T, poles).T


def is_stable_discrete(eigenvalues, margin: float = 1e-9) -> bool:
    return bool(np.all(np.abs(eigenvalues) < 1.0 - margin))
