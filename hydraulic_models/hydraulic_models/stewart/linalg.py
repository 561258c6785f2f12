"""LU factorisation and solves of the 6 x 6 Jacobian straight through LAPACK.

``numpy.linalg.inv`` and ``numpy.linalg.solve`` run the LU factorisation with partial
pivoting of LAPACK's ``dgetrf`` (and ``dgetrs`` / ``dgetri``); on a 6 x 6 matrix nearly all of
their cost per call is Python-level argument handling. scipy's direct LAPACK wrappers do the
same arithmetic at a fraction of it, and one factorisation serves several solves (the
observer's two corrections, the controller's two right-hand sides). Same algorithm as numpy:
the results agree to rounding.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

__all__ = ['LuFactors', 'condition_number', 'lu_factor', 'lu_inverse', 'lu_solve']

_LAPACK = None


def _lapack():
    """``scipy.linalg.lapack``, imported at the first factorisation: every node imports these
    kinematics (through ``hydraulic_common.conversions``), few factorise, and importing
    ``scipy.linalg`` is most of a node's start-up."""
    global _LAPACK
    if _LAPACK is None:
        from scipy.linalg import lapack
        _LAPACK = lapack
    return _LAPACK


class LuFactors(NamedTuple):
    """``dgetrf``'s packed ``L U`` (Fortran order) and its row pivots."""

    lu: np.ndarray
    pivots: np.ndarray


def lu_factor(matrix) -> LuFactors:
    """LU factors of the square ``matrix``; ``numpy.linalg.LinAlgError`` if it is exactly
    singular (a zero pivot), as ``numpy.linalg.inv`` raises."""
    lu, pivots, info = _lapack().dgetrf(matrix)
    if info != 0:
        if info < 0:
            raise ValueError(f'dgetrf: argument {-info} is invalid')
        raise np.linalg.LinAlgError('Singular matrix')
    return LuFactors(lu, pivots)


def lu_solve(factors: LuFactors, rhs, transposed: bool = False) -> np.ndarray:
    """``A^-1 rhs`` (``transposed``: ``A^-T rhs``) for ``rhs`` of shape (n,) or (n, k)."""
    solution, info = _lapack().dgetrs(factors.lu, factors.pivots, rhs, trans=1 if transposed else 0)
    if info != 0:
        raise ValueError(f'dgetrs: argument {-info} is invalid')
    return solution


def lu_inverse(factors: LuFactors) -> np.ndarray:
    """``A^-1`` from the factors (``dgetri``; ``numpy.linalg.inv`` solves against the identity
    instead: the same to rounding)."""
    inverse, info = _lapack().dgetri(factors.lu, factors.pivots)
    if info != 0:
        raise np.linalg.LinAlgError('Singular matrix')
    return inverse


def condition_number(matrix) -> float:
    """2-norm condition number, as ``numpy.linalg.cond`` (largest over smallest singular value;
    inf if singular) without its checks for stacks and NaNs (for a finite matrix)."""
    singular = np.linalg.svd(matrix, compute_uv=False)
    return float(singular[0] / singular[-1]) if singular[-1] > 0.0 else math.inf
