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

from hydraulic_models.stewart.geometry import StewartGeometry
from hydraulic_models.stewart.linalg import condition_number, lu_factor, lu_solve

__all__ = [
    'ForwardKinematicsResult',
    'MIN_LEG_LENGTH_M',
    'SingularPostureError',
    'angular_velocity_matrix',
    'forward_kinematics',
    'jacobian',
    'kinematic_terms',
    'leg_lengths',
    'leg_rate_jacobian_derivative',
    'rotation_entries',
    'rotation_matrix',
]


#: A leg shorter than this has no direction: J, H and the leg forces are undefined there.
MIN_LEG_LENGTH_M = 1e-9


class SingularPostureError(ValueError):
    """A posture at which a leg has (near) zero length, so its direction is undefined."""


def rotation_entries(ca: float, sa: float, cb: float, sb: float, cg: float, sg: float):
    """The nine entries of ``R``, row by row, from the cosines and sines of roll (``ca``,
    ``sa``), pitch (``cb``, ``sb``) and yaw (``cg``, ``sg``): for loops in plain floats."""
    return (cg * cb, cg * sb * sa - sg * ca, cg * sb * ca + sg * sa,
            sg * cb, sg * sb * sa + cg * ca, sg * sb * ca - cg * sa,
            -sb, cb * sa, cb * ca)


def rotation_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``R = Rz(yaw) Ry(pitch) Rx(roll)`` (fixed-axis X-Y-Z), platform to base axes."""
    return np.array(rotation_entries(math.cos(roll), math.sin(roll), math.cos(pitch),
                                     math.sin(pitch), math.cos(yaw), math.sin(yaw))).reshape(3, 3)


def angular_velocity_matrix(pitch: float, yaw: float) -> np.ndarray:
    """``E`` with ``w = E [roll', pitch', yaw']``, ``w`` in base axes.

    Columns: the roll axis ``Rz Ry e_x``, the pitch axis ``Rz e_y`` and the yaw axis ``e_z``.
    Singular at ``|pitch| = pi/2`` (far outside the workspace).
    """
    cb, sb = math.cos(pitch), math.sin(pitch)
    cg, sg = math.cos(yaw), math.sin(yaw)
    return np.array([[cb * cg, -sg, 0.0], [cb * sg, cg, 0.0], [-sb, 0.0, 1.0]])


def _leg_terms(geometry: StewartGeometry, q, q_rate=None, jacobian_rows=True):
    """Lengths, Jacobian rows and (with ``q_rate``) rows of ``H`` of the six legs, as floats.

    Plain floats, one leg at a time: on six legs the per-call overhead of numpy on (3, 6)
    arrays cost several times the arithmetic. Returns ``(lengths, j_rows, h_rows)``: six
    lengths, and (or ``None``) the 36 entries of ``J`` and of ``H`` row by row.
    """
    x, y, z, roll, pitch, yaw = np.asarray(q, dtype=float).tolist()
    ca, sa = math.cos(roll), math.sin(roll)
    cb, sb = math.cos(pitch), math.sin(pitch)
    cg, sg = math.cos(yaw), math.sin(yaw)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_entries(ca, sa, cb, sb, cg, sg)
    # E (angular_velocity_matrix): [[e00, e01, 0], [e10, e11, 0], [e20, 0, 1]].
    e00, e01, e10, e11, e20 = cb * cg, -sg, cb * sg, cg, -sb
    with_rate = q_rate is not None
    if with_rate:
        dx, dy, dz, ra, rb, ry = np.asarray(q_rate, dtype=float).tolist()
        # w = E th' and D = d(E th')/d th (E depends on pitch and yaw only; column 0 of D
        # is zero): [[0, d01, d02], [0, d11, d12], [0, d21, 0]].
        wx, wy, wz = e00 * ra + e01 * rb, e10 * ra + e11 * rb, e20 * ra + ry
        d01, d02 = -sb * cg * ra, -cb * sg * ra - cg * rb
        d11, d12 = -sb * sg * ra, cb * cg * ra - sg * rb
        d21 = -cb * ra
    lengths = []
    j_rows = [] if jacobian_rows else None
    h_rows = [] if with_rate else None
    # StewartGeometry puts every joint in the z = 0 plane of its frame: no z terms below.
    for (bx, by, _), (px, py, _) in geometry.leg_joints_m:
        ax = r00 * px + r01 * py                     # arm r_i = R P_i
        ay = r10 * px + r11 * py
        az = r20 * px + r21 * py
        lx, ly, lz = ax + (x - bx), ay + (y - by), az + z   # L_i = p + R P_i - B_i
        length = math.sqrt(lx * lx + ly * ly + lz * lz)
        lengths.append(length)
        if not (jacobian_rows or with_rate):
            continue
        if not length >= MIN_LEG_LENGTH_M:            # (also NaN)
            raise SingularPostureError(
                f'leg {len(lengths)} has length {length:.3g} m at posture '
                f'{[round(v, 6) for v in (x, y, z, roll, pitch, yaw)]}: its direction, and so '
                f'the Jacobian, is undefined')
        nx, ny, nz = lx / length, ly / length, lz / length
        cx, cy, cz = ay * nz - az * ny, az * nx - ax * nz, ax * ny - ay * nx   # r_i x n_i
        if jacobian_rows:
            # Row i of J = [n_i^T, (r_i x n_i)^T E].
            j_rows += (nx, ny, nz, cx * e00 + cy * e10 + cz * e20, cx * e01 + cy * e11, cz)
        if with_rate:
            # Row i of H, with u_i = p' + w x r_i and p_i = (I - n n^T) u_i / l_i:
            # [p_i, (r_i x p_i) E + (r_i x n_i) D - (r_i x (w x n_i)) E].
            ux = dx + (wy * az - wz * ay)
            uy = dy + (wz * ax - wx * az)
            uz = dz + (wx * ay - wy * ax)
            along = nx * ux + ny * uy + nz * uz
            qx, qy, qz = (ux - nx * along) / length, (uy - ny * along) / length, \
                (uz - nz * along) / length
            sx, sy, sz = wy * nz - wz * ny, wz * nx - wx * nz, wx * ny - wy * nx   # w x n_i
            mx = (ay * qz - az * qy) - (ay * sz - az * sy)    # r_i x p_i - r_i x (w x n_i)
            my = (az * qx - ax * qz) - (az * sx - ax * sz)
            mz = (ax * qy - ay * qx) - (ax * sy - ay * sx)
            h_rows += (qx, qy, qz, mx * e00 + my * e10 + mz * e20,
                       mx * e01 + my * e11 + (cx * d01 + cy * d11 + cz * d21),
                       mz + (cx * d02 + cy * d12))
    return lengths, j_rows, h_rows


def _matrix(rows) -> np.ndarray:
    return np.array(rows, dtype=float).reshape(6, 6)   # dtype given: half the cost


def leg_lengths(geometry: StewartGeometry, q) -> np.ndarray:
    """Inverse kinematics: the six leg lengths ``l(q)`` [m], shape (6,)."""
    return np.array(_leg_terms(geometry, q, jacobian_rows=False)[0])


# The last Jacobian evaluated, ``(joints, posture bytes, J)``: the controller asks for J at the
# observer's estimate right after the observer has evaluated it there (kinematic_terms at the
# end of its step), so the second evaluation is a look-up. Keyed on what J depends on (the
# joints and the posture, bit for bit); one tuple, replaced whole, so a reader never sees a
# J with another posture's key.
_last_jacobian = None


def _remember_jacobian(geometry: StewartGeometry, q, matrix: np.ndarray) -> None:
    global _last_jacobian
    _last_jacobian = (geometry.leg_joints_m, np.asarray(q, dtype=float).tobytes(), matrix)


def jacobian(geometry: StewartGeometry, q) -> np.ndarray:
    """Leg-rate Jacobian ``J(q) = dl/dq`` (6 x 6): ``l' = J q'``, generalised force ``J^T tau``.

    Raises :class:`SingularPostureError` (a ``ValueError``) where a leg has zero length."""
    key = np.asarray(q, dtype=float).tobytes()
    last = _last_jacobian
    if last is not None and last[1] == key and last[0] == geometry.leg_joints_m:
        return last[2].copy()
    matrix = _matrix(_leg_terms(geometry, q)[1])
    _remember_jacobian(geometry, q, matrix)
    return matrix.copy()


def leg_rate_jacobian_derivative(geometry: StewartGeometry, q, q_rate) -> np.ndarray:
    """``H(q, q') = d(J(q) q')/dq`` (6 x 6), the lower-left block of the observability Jacobian.

    With the joint velocity ``u_i = p' + w x r_i`` (``r_i = R P_i``) the leg rate is
    ``l_i' = n_i . u_i``, so ``d l_i'/dq = u_i^T (I - n_i n_i^T) / l_i dL_i/dq + n_i^T du_i/dq``
    with ``dL_i/dq = [I, -S(r_i) E]`` and ``du_i/dq = [0, -S(r_i) D + S(w) (-S(r_i) E)]``,
    ``D = d(E th')/d th`` (``S`` the cross-product matrix, ``th`` the three angles).
    """
    return _matrix(_leg_terms(geometry, q, q_rate, jacobian_rows=False)[2])


def kinematic_terms(geometry: StewartGeometry, q, q_rate):
    """``l(q)``, ``J(q)`` and ``H(q, q')`` from one evaluation of the legs (the observer's need).

    The three are views of one array (one conversion from floats instead of three).
    Raises :class:`SingularPostureError` (a ``ValueError``) where a leg has zero length."""
    lengths, j_rows, h_rows = _leg_terms(geometry, q, q_rate)
    values = np.array(lengths + j_rows + h_rows, dtype=float)
    matrix = values[6:42].reshape(6, 6)
    _remember_jacobian(geometry, q, matrix.copy())
    return values[:6], matrix, values[42:].reshape(6, 6)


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
    reason in ``message``, if the lengths are not finite or not positive, an iterate puts a
    leg at zero length, the iteration does not reach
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
    if not np.all(measured >= MIN_LEG_LENGTH_M):
        return ForwardKinematicsResult(q, False, 0, math.inf, math.inf,
                                       f'leg lengths must be positive, got '
                                       f'{np.round(measured, 6).tolist()} m')

    def residual_and_jacobian(posture):
        # One pass over the legs for both (J's rows need the lengths anyway).
        lengths, j_rows, _ = _leg_terms(geometry, posture)
        return np.array(lengths) - measured, _matrix(j_rows)

    def norm(vector):    # np.linalg.norm of a vector, without its dispatch
        return math.sqrt(vector.dot(vector))

    try:
        residual, jac = residual_and_jacobian(q)
    except SingularPostureError as error:
        return ForwardKinematicsResult(q, False, 0, math.inf, math.inf, str(error))
    residual_norm = norm(residual)
    for iteration in range(1, max_iterations + 1):
        try:
            step = lu_solve(lu_factor(jac), residual)   # np.linalg.solve's LAPACK calls
        except np.linalg.LinAlgError:
            return ForwardKinematicsResult(q, False, iteration, residual_norm, math.inf,
                                           'singular Jacobian')
        step_norm = float(np.max(np.abs(step)))
        if not step_norm <= max_step:
            return ForwardKinematicsResult(q, False, iteration, residual_norm, math.inf,
                                           f'diverging: step {step_norm:.3g} > {max_step:g}')
        q = q - step
        try:
            residual, jac = residual_and_jacobian(q)
        except SingularPostureError as error:
            return ForwardKinematicsResult(q, False, iteration, math.inf, math.inf, str(error))
        residual_norm = norm(residual)
        if residual_norm <= tolerance_m:
            # Near a singularity Newton can still reach a small residual, at a posture far
            # from the true one (the leg lengths no longer pin it down): refuse it.
            condition = condition_number(jac)
            if not condition < max_condition_number:
                return ForwardKinematicsResult(q, False, iteration, residual_norm, condition,
                                               f'converged to a near-singular posture '
                                               f'(condition {condition:.3g})')
            return ForwardKinematicsResult(q, True, iteration, residual_norm, condition,
                                           'converged')
    return ForwardKinematicsResult(q, False, max_iterations, residual_norm, math.inf,
                                   f'no convergence in {max_iterations} iterations '
                                   f'(residual {residual_norm:.3g} m)')
