"""Inverse kinematics, Jacobian and Newton-Raphson forward kinematics of the Stewart platform.

Posture ``q = [x, y, z, roll, pitch, yaw]`` (see :mod:`.geometry`), ``R = Rz(yaw) Ry(pitch)
Rx(roll)``. Leg ``i`` is the vector ``L_i = p + R P_i - B_i`` (``B_i``, ``P_i`` the base and
platform joints), of length ``l_i`` and direction ``n_i``. Its rate is
``l_i' = n_i . (p' + w x R P_i)`` with the angular velocity ``w = E(q) [roll', pitch', yaw']``,
so ``l' = J(q) q'`` with row ``i`` of the Jacobian ``J = [n_i^T, ((R P_i) x n_i)^T E]``.
By virtual work, leg forces ``tau`` act on the posture coordinates as ``J^T tau``: the
``J^T(q) tau`` of the thesis' (4.9).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from stewart_observer.core.geometry import StewartGeometry

__all__ = [
    'ForwardKinematicsResult',
    'angular_velocity_matrix',
    'forward_kinematics',
    'jacobian',
    'kinematic_terms',
    'leg_lengths',
    'leg_rate_jacobian_derivative',
    'rotation_matrix',
]


def rotation_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``R = Rz(yaw) Ry(pitch) Rx(roll)`` (fixed-axis X-Y-Z), platform to base axes."""
    ca, sa = math.cos(roll), math.sin(roll)
    cb, sb = math.cos(pitch), math.sin(pitch)
    cg, sg = math.cos(yaw), math.sin(yaw)
    return np.array([
        [cg * cb, cg * sb * sa - sg * ca, cg * sb * ca + sg * sa],
        [sg * cb, sg * sb * sa + cg * ca, sg * sb * ca - cg * sa],
        [-sb, cb * sa, cb * ca],
    ])


def angular_velocity_matrix(pitch: float, yaw: float) -> np.ndarray:
    """``E`` with ``w = E [roll', pitch', yaw']``, ``w`` in base axes.

    Columns: the roll axis ``Rz Ry e_x``, the pitch axis ``Rz e_y`` and the yaw axis ``e_z``.
    Singular at ``|pitch| = pi/2`` (far outside the workspace).
    """
    cb, sb = math.cos(pitch), math.sin(pitch)
    cg, sg = math.cos(yaw), math.sin(yaw)
    return np.array([[cb * cg, -sg, 0.0], [cb * sg, cg, 0.0], [-sb, 0.0, 1.0]])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Column-wise cross product of (3, n) arrays (np.cross is ~5x slower at this size)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _legs(geometry: StewartGeometry, q: np.ndarray):
    """Arms ``R P_i``, leg vectors ``L_i`` (both (3, 6), one leg per column) and lengths (6,)."""
    rotation = rotation_matrix(q[3], q[4], q[5])
    arms = rotation @ geometry.platform_joints_m.T
    vectors = arms + (q[:3, None] - geometry.base_joints_m.T)
    lengths = np.sqrt(vectors[0] * vectors[0] + vectors[1] * vectors[1]
                      + vectors[2] * vectors[2])
    return arms, vectors, lengths


def leg_lengths(geometry: StewartGeometry, q) -> np.ndarray:
    """Inverse kinematics: the six leg lengths ``l(q)`` [m], shape (6,)."""
    return _legs(geometry, np.asarray(q, dtype=float))[2]


def _jacobian(arms, vectors, lengths, e_matrix):
    directions = vectors / lengths
    out = np.empty((6, 6))
    out[:, :3] = directions.T
    out[:, 3:] = _cross(arms, directions).T @ e_matrix
    return out, directions


def jacobian(geometry: StewartGeometry, q) -> np.ndarray:
    """Leg-rate Jacobian ``J(q) = dl/dq`` (6 x 6): ``l' = J q'``, generalised force ``J^T tau``."""
    q = np.asarray(q, dtype=float)
    arms, vectors, lengths = _legs(geometry, q)
    return _jacobian(arms, vectors, lengths, angular_velocity_matrix(q[4], q[5]))[0]


def _rate_derivative(arms, directions, lengths, e_matrix, pitch, yaw, q_rate):
    angle_rate = q_rate[3:]
    omega = e_matrix @ angle_rate
    cb, sb = math.cos(pitch), math.sin(pitch)
    cg, sg = math.cos(yaw), math.sin(yaw)
    ra, rb, _ = angle_rate
    # D = d(E th')/d th: E depends on pitch and yaw only.
    d_matrix = np.array([
        [0.0, -sb * cg * ra, -cb * sg * ra - cg * rb],
        [0.0, -sb * sg * ra, cb * cg * ra - sg * rb],
        [0.0, -cb * ra, 0.0],
    ])
    omega_column = omega[:, None]
    velocities = q_rate[:3, None] + _cross(np.broadcast_to(omega_column, arms.shape), arms)
    # Row i, written with cross products (a^T S(r) = -(r x a)^T), vectorised over the legs:
    # [p_i, (r_i x p_i) E + (r_i x n_i) D - (r_i x (w x n_i)) E], p_i = (I - n n^T) u_i / l_i.
    along = (directions * velocities).sum(axis=0)
    projected = (velocities - directions * along) / lengths
    swirl = _cross(np.broadcast_to(omega_column, arms.shape), directions)
    out = np.empty((6, 6))
    out[:, :3] = projected.T
    out[:, 3:] = ((_cross(arms, projected) - _cross(arms, swirl)).T @ e_matrix
                  + _cross(arms, directions).T @ d_matrix)
    return out


def leg_rate_jacobian_derivative(geometry: StewartGeometry, q, q_rate) -> np.ndarray:
    """``H(q, q') = d(J(q) q')/dq`` (6 x 6), the lower-left block of the observability Jacobian.

    With the joint velocity ``u_i = p' + w x r_i`` (``r_i = R P_i``) the leg rate is
    ``l_i' = n_i . u_i``, so ``d l_i'/dq = u_i^T (I - n_i n_i^T) / l_i dL_i/dq + n_i^T du_i/dq``
    with ``dL_i/dq = [I, -S(r_i) E]`` and ``du_i/dq = [0, -S(r_i) D + S(w) (-S(r_i) E)]``,
    ``D = d(E th')/d th`` (``S`` the cross-product matrix, ``th`` the three angles).
    """
    q = np.asarray(q, dtype=float)
    q_rate = np.asarray(q_rate, dtype=float)
    arms, vectors, lengths = _legs(geometry, q)
    e_matrix = angular_velocity_matrix(q[4], q[5])
    directions = vectors / lengths
    return _rate_derivative(arms, directions, lengths, e_matrix, q[4], q[5], q_rate)


def kinematic_terms(geometry: StewartGeometry, q, q_rate):
    """``l(q)``, ``J(q)`` and ``H(q, q')`` from one evaluation of the legs (the observer's need)."""
    arms, vectors, lengths = _legs(geometry, q)
    e_matrix = angular_velocity_matrix(q[4], q[5])
    jac, directions = _jacobian(arms, vectors, lengths, e_matrix)
    return lengths, jac, _rate_derivative(arms, directions, lengths, e_matrix, q[4], q[5],
                                          q_rate)


class ForwardKinematicsResult(NamedTuple):
    """Outcome of :func:`forward_kinematics` (like scipy's ``OptimizeResult``).

    Attributes
    ----------
    posture : numpy.ndarray
        The last iterate, shape (6,); meaningful only if ``success``.
    success : bool
        Converged (residual and step below tolerance) at a well-conditioned posture.
    iterations : int
        Newton-Raphson iterations taken.
    residual_m : float
        ``|l(q) - l_measured|`` (2-norm) at ``posture`` [m].
    condition_number : float
        2-norm condition number of ``J`` at ``posture``.
    message : str
        Why it stopped.
    """

    posture: np.ndarray
    success: bool
    iterations: int
    residual_m: float
    condition_number: float
    message: str


def forward_kinematics(geometry: StewartGeometry, measured_lengths, initial_posture,
                       tolerance_m: float = 1e-11, max_iterations: int = 20,
                       max_condition_number: float = 1e6,
                       max_step: float = 0.5) -> ForwardKinematicsResult:
    """Newton-Raphson forward kinematics: the posture whose leg lengths are ``measured_lengths``.

    Iterates ``q <- q - J(q)^-1 (l(q) - l_measured)`` from ``initial_posture`` (typically the
    previous solution). It never returns a silent wrong answer: ``success`` is false, with the
    reason in ``message``, if the lengths are not finite, the iteration does not reach
    ``tolerance_m`` within ``max_iterations``, a step exceeds ``max_step`` (divergence), or
    ``J`` is near-singular (condition number above ``max_condition_number``).

    Parameters
    ----------
    geometry : StewartGeometry
    measured_lengths : array_like, shape (6,)
        Leg lengths [m].
    initial_posture : array_like, shape (6,)
        Starting posture.
    tolerance_m : float
        Converged when the leg-length residual 2-norm is below this [m].

    Returns
    -------
    ForwardKinematicsResult
    """
    measured = np.asarray(measured_lengths, dtype=float)
    q = np.array(initial_posture, dtype=float)
    if measured.shape != (6,) or q.shape != (6,):
        raise ValueError(f'need 6 leg lengths and a 6-vector posture, got shapes '
                         f'{measured.shape} and {q.shape}')
    if not (np.all(np.isfinite(measured)) and np.all(np.isfinite(q))):
        return ForwardKinematicsResult(q, False, 0, math.inf, math.inf,
                                       'non-finite leg lengths or initial posture')
    residual = leg_lengths(geometry, q) - measured
    residual_norm = float(np.linalg.norm(residual))
    for iteration in range(1, max_iterations + 1):
        try:
            step = np.linalg.solve(jacobian(geometry, q), residual)
        except np.linalg.LinAlgError:
            return ForwardKinematicsResult(q, False, iteration, residual_norm, math.inf,
                                           'singular Jacobian')
        step_norm = float(np.max(np.abs(step)))
        if not step_norm <= max_step:
            return ForwardKinematicsResult(q, False, iteration, residual_norm, math.inf,
                                           f'diverging: step {step_norm:.3g} > {max_step:g}')
        q = q - step
        residual = leg_lengths(geometry, q) - measured
        residual_norm = float(np.linalg.norm(residual))
        if residual_norm <= tolerance_m:
            # Near a singularity Newton can still reach a small residual, at a posture far
            # from the true one (the leg lengths no longer pin it down): refuse it.
            condition = float(np.linalg.cond(jacobian(geometry, q)))
            if not condition < max_condition_number:
                return ForwardKinematicsResult(q, False, iteration, residual_norm, condition,
                                               f'converged to a near-singular posture '
                                               f'(condition {condition:.3g})')
            return ForwardKinematicsResult(q, True, iteration, residual_norm, condition,
                                           'converged')
    return ForwardKinematicsResult(q, False, max_iterations, residual_norm, math.inf,
                                   f'no convergence in {max_iterations} iterations '
                                   f'(residual {residual_norm:.3g} m)')
