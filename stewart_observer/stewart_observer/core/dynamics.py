"""Rigid-body dynamics of the platform in posture coordinates: ``M q'' + C q' + G = J^T tau``.

Thesis (4.9) with the geometry of :mod:`.geometry` (legs massless, centre of mass at the
platform origin). With the body angular velocity ``w_b = E_b(th) th'`` (``th`` = roll, pitch,
yaw; ``E_b = R^T E``) the kinetic energy is ``m |p'|^2 / 2 + th'^T E_b^T I_b E_b th' / 2``, so

* ``M = blockdiag(m I, E_b^T I_b E_b)``
* ``C = blockdiag(0, E_b^T (I_b E_b' - S(I_b w_b) E_b))``: Euler's equation
  ``I_b w_b' + w_b x I_b w_b = tau_b`` projected by ``E_b^T``, with ``w_b x I_b w_b`` written
  as ``-S(I_b w_b) w_b``; this choice makes ``M' - 2 C`` skew-symmetric (a core test checks);
* ``G = [0, 0, m g, 0, 0, 0]``.
"""

from __future__ import annotations

import math

import numpy as np

from stewart_observer.core.geometry import StewartGeometry

__all__ = ['body_rate_matrix', 'coriolis_matrix', 'gravity_vector', 'inertia_matrix',
           'kinetic_energy', 'potential_energy']


def body_rate_matrix(roll: float, pitch: float) -> np.ndarray:
    """``E_b`` with body angular velocity ``w_b = E_b [roll', pitch', yaw']``."""
    ca, sa = math.cos(roll), math.sin(roll)
    cb, sb = math.cos(pitch), math.sin(pitch)
    return np.array([[1.0, 0.0, -sb], [0.0, ca, sa * cb], [0.0, -sa, ca * cb]])


def _body_rate_matrix_rate(roll, pitch, roll_rate, pitch_rate) -> np.ndarray:
    ca, sa = math.cos(roll), math.sin(roll)
    cb, sb = math.cos(pitch), math.sin(pitch)
    return np.array([
        [0.0, 0.0, -cb * pitch_rate],
        [0.0, -sa * roll_rate, ca * cb * roll_rate - sa * sb * pitch_rate],
        [0.0, -ca * roll_rate, -sa * cb * roll_rate - ca * sb * pitch_rate],
    ])


def inertia_matrix(geometry: StewartGeometry, q) -> np.ndarray:
    """``M(q)`` (6 x 6), symmetric positive definite away from ``|pitch| = pi/2``."""
    e_b = body_rate_matrix(q[3], q[4])
    out = np.zeros((6, 6))
    out[0, 0] = out[1, 1] = out[2, 2] = geometry.mass_kg
    out[3:, 3:] = e_b.T @ (np.asarray(geometry.inertia_kg_m2)[:, None] * e_b)
    return out


def coriolis_matrix(geometry: StewartGeometry, q, q_rate) -> np.ndarray:
    """``C(q, q')`` (6 x 6) of the form above (``M' - 2C`` skew-symmetric)."""
    inertia = np.asarray(geometry.inertia_kg_m2)
    e_b = body_rate_matrix(q[3], q[4])
    e_b_rate = _body_rate_matrix_rate(q[3], q[4], q_rate[3], q_rate[4])
    momentum = inertia * (e_b @ np.asarray(q_rate[3:], dtype=float))   # I_b w_b
    s = np.array([[0.0, -momentum[2], momentum[1]],
                  [momentum[2], 0.0, -momentum[0]],
                  [-momentum[1], momentum[0], 0.0]])
    out = np.zeros((6, 6))
    out[3:, 3:] = e_b.T @ (inertia[:, None] * e_b_rate - s @ e_b)
    return out


def gravity_vector(geometry: StewartGeometry, q=None) -> np.ndarray:
    """``G = [0, 0, m g, 0, 0, 0]`` (centre of mass at the platform origin)."""
    return np.array([0.0, 0.0, geometry.mass_kg * geometry.gravity_m_s2, 0.0, 0.0, 0.0])


def kinetic_energy(geometry: StewartGeometry, q, q_rate) -> float:
    """``q'^T M q' / 2`` [J]."""
    q_rate = np.asarray(q_rate, dtype=float)
    return 0.5 * float(q_rate @ inertia_matrix(geometry, q) @ q_rate)


def potential_energy(geometry: StewartGeometry, q) -> float:
    """``m g z`` [J]."""
    return geometry.mass_kg * geometry.gravity_m_s2 * float(q[2])
