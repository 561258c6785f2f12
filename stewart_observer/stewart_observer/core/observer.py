"""Nonlinear pose observer of the Stewart platform: thesis eq. (4.16) (design of its section 3.1).

State ``x = [q, q']`` (posture and its rate), inputs the measured leg lengths ``y`` and the
actuator forces ``tau``. The platform ``M q'' + C q' + G = J^T tau`` is ``x' = f(x) + g(x) tau``
with ``f = [q', -M^-1 (C q' + G)]``, ``g = [0, M^-1 J^T]``, output ``h(x) = l(q)``. Its
observability map ``Phi(x) = [h, L_f h] = [l(q), J(q) q']`` has the Jacobian

    Q(x) = dPhi/dx = [[J, 0], [H, J]],    H = d(J q')/dq

and the observer (4.16) is ``x_hat' = f(x_hat) + g(x_hat) tau + Q(x_hat)^-1 K (y - h(x_hat))``.
In the coordinates ``z = Phi(x)`` (leg lengths and leg rates) every leg is a double integrator
and ``K = [k1 I; k2 I]`` places the error eigenvalues of each of the six 2 x 2 blocks at the
roots of ``s^2 + k1 s + k2``: ``k1 = -(l1 + l2)``, ``k2 = l1 l2``. With ``Q^-1 = [[J^-1, 0],
[-J^-1 H J^-1, J^-1]]`` the correction is two solves with ``J`` (one LU factorisation).

Eigenvalues: the thesis prints them garbled, as "lambda = - x 15 3 32 T", for all six blocks.
Read as ``-[15, 32]`` alone, a 0.1 m initial error would need 0.30 s to fall below 1 mm,
against the thesis' "converge to zero in about 0.1 sec" (its Fig. 4.6); the reading
``-3 x [15, 32] = [-45, -96]`` 1/s (the stray "3" taken as the lost factor) gives 0.10 s
and is our default. A leg-length error ``e0`` evolves as
``e0 (l1 e^(l1 t) - l2 e^(l2 t)) / (l1 - l2)`` (:func:`predicted_leg_error`): an undershoot
of 45/51 of ``e0`` carried by the slow mode, below 1 % of ``e0`` for good after
``ln(0.88 / 0.01) / 45 = 0.0996 s``.

Discretisation: the inputs are held over a step (the sensor sample), the state is integrated
by Heun's method (``|lambda| dt = 0.096`` at 1 kHz: its one-step factor differs from the exact
exponential by 1.5e-4) or classical RK4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from hydraulic_models.stewart.dynamics import forward_dynamics
from hydraulic_models.stewart.geometry import StewartGeometry
from hydraulic_models.stewart.kinematics import (SingularPostureError, forward_kinematics,
                                                  kinematic_terms, leg_lengths)
from hydraulic_models.stewart.linalg import condition_number, lu_factor, lu_inverse, lu_solve

__all__ = ['ObserverConfig', 'ObserverEstimate', 'PoseObserver', 'observer_gains',
           'predicted_leg_error']

INTEGRATORS = ('heun', 'rk4', 'euler')


def observer_gains(eigenvalues_per_s) -> tuple[float, float]:
    """``(k1, k2)`` of ``s^2 + k1 s + k2`` with the two given real, negative roots [1/s]."""
    first, second = (float(v) for v in eigenvalues_per_s)
    if not (math.isfinite(first) and math.isfinite(second) and first < 0 and second < 0):
        raise ValueError(f'observer eigenvalues must be finite and negative, got '
                         f'{eigenvalues_per_s!r}')
    return -(first + second), first * second


def predicted_leg_error(eigenvalues_per_s, time_s, initial_error_m=1.0):
    """Leg-length error of one linear error block after an initial posture error.

    A posture error with the right rate (``z2`` error 0) starts the block at ``e(0) = e0``,
    ``e'(0) = -k1 e0`` (the innovation drives ``z1`` directly), so
    ``e(t) = e0 (l1 e^(l1 t) - l2 e^(l2 t)) / (l1 - l2)``: it undershoots by
    ``|l1| / (|l2| - |l1|)`` of the slow mode and then decays at ``l1``.
    """
    first, second = (float(v) for v in eigenvalues_per_s)
    t = np.asarray(time_s, dtype=float)
    if math.isclose(first, second):
        return initial_error_m * (1.0 + first * t) * np.exp(first * t)
    return initial_error_m * (first * np.exp(first * t) - second * np.exp(second * t)) / (
        first - second)


@dataclass(frozen=True)
class ObserverConfig:
    """Configuration of :class:`PoseObserver`.

    Attributes
    ----------
    geometry : StewartGeometry
        The platform model the observer uses.
    eigenvalues_per_s : tuple of 2 floats
        Error eigenvalues of every leg's 2 x 2 block [1/s] (see the module docstring).
    integrator : str
        ``'heun'`` (default), ``'rk4'`` or ``'euler'``.
    max_condition_number : float
        Above this condition number of ``J`` the estimate is reported unhealthy and the
        observer restarts from Newton-Raphson forward kinematics at the next sample.
    converged_innovation_m : float
        The estimate is reported converged once ``|y - l(q_hat)|`` (2-norm) has stayed below
        this for ``converged_samples`` steps in a row [m] (the innovation of a decaying error
        passes through zero on its way: one small value proves nothing).
    converged_samples : int
        See ``converged_innovation_m``.
    """

    geometry: StewartGeometry = field(default_factory=StewartGeometry)
    eigenvalues_per_s: tuple = (-45.0, -96.0)
    integrator: str = 'heun'
    max_condition_number: float = 1e4
    converged_innovation_m: float = 1e-3
    converged_samples: int = 20

    def __post_init__(self) -> None:
        if not isinstance(self.geometry, StewartGeometry):
            raise ValueError(f'geometry must be StewartGeometry, got {self.geometry!r}')
        if len(self.eigenvalues_per_s) != 2:
            raise ValueError(f'eigenvalues_per_s needs 2 values, got {self.eigenvalues_per_s!r}')
        observer_gains(self.eigenvalues_per_s)
        if self.integrator not in INTEGRATORS:
            raise ValueError(f'integrator must be one of {INTEGRATORS}, got {self.integrator!r}')
        if not (math.isfinite(self.max_condition_number) and self.max_condition_number > 1.0):
            raise ValueError(f'max_condition_number must be > 1, got {self.max_condition_number!r}')
        if not (isinstance(self.converged_samples, int) and self.converged_samples >= 1):
            raise ValueError(f'converged_samples must be an int >= 1, got '
                             f'{self.converged_samples!r}')
        if not (math.isfinite(self.converged_innovation_m) and self.converged_innovation_m > 0):
            raise ValueError(f'converged_innovation_m must be > 0, got '
                             f'{self.converged_innovation_m!r}')


class ObserverEstimate(NamedTuple):
    """One observer output.

    Attributes
    ----------
    posture, posture_rate : numpy.ndarray
        ``q_hat``, ``q_hat'`` (6,) [m, rad], [m/s, rad/s].
    healthy : bool
        Finite and well-conditioned; if false the posture is not to be used.
    converged : bool
        Innovation below ``converged_innovation_m`` for ``converged_samples`` steps in a row.
    innovation_m : float
        ``|y - l(q_hat)|`` before the step [m].
    message : str
        ``'ok'`` or what went wrong.
    """

    posture: np.ndarray
    posture_rate: np.ndarray
    healthy: bool
    converged: bool
    innovation_m: float
    message: str


def _all_finite(vector: np.ndarray) -> bool:
    """``np.all(np.isfinite(vector))`` for a 6-vector, at a third of the cost."""
    return all(map(math.isfinite, vector.tolist()))


def _norm(array: np.ndarray) -> float:
    """``np.linalg.norm(array)`` (2-norm, Frobenius for a matrix) as it computes it - the square
    root of the flattened array's dot product - without its dispatch (half the cost)."""
    flat = array.ravel()
    return math.sqrt(flat.dot(flat))


class PoseObserver:
    """The observer (4.16); holds ``x_hat``, no clock: the caller passes each step's length."""

    def __init__(self, config: ObserverConfig, initial_posture=None,
                 initial_rate=None) -> None:
        self.reconfigure(config)
        self.reset(config.geometry.home_posture if initial_posture is None else initial_posture,
                   np.zeros(6) if initial_rate is None else initial_rate)

    def reconfigure(self, config: ObserverConfig) -> None:
        """Use ``config`` from now on, keeping the estimate."""
        if not isinstance(config, ObserverConfig):
            raise ValueError(f'config must be ObserverConfig, got {config!r}')
        self._config = config
        self._geometry = config.geometry
        self._k1, self._k2 = observer_gains(config.eigenvalues_per_s)
        self._terms = None

    @property
    def config(self) -> ObserverConfig:
        return self._config

    @property
    def restarts(self) -> int:
        """How often the estimate was restarted from Newton-Raphson after going unhealthy."""
        return self._restarts

    def reset(self, posture, rate=None) -> None:
        """Set ``x_hat = [posture, rate]``."""
        posture = np.array(posture, dtype=float)
        rate = np.zeros(6) if rate is None else np.array(rate, dtype=float)
        if posture.shape != (6,) or rate.shape != (6,):
            raise ValueError('posture and rate must be 6-vectors')
        self._q = posture
        self._v = rate
        # (q, v, kinematic_terms(q, v), LU factors of J) at the estimate, evaluated at the end
        # of the last step for the condition check and reused by the next step's first stage.
        self._terms = None
        self._restart_pending = False
        self._restarts = getattr(self, '_restarts', 0)
        self._quiet_steps = 0

    def rate(self, q, v, lengths, forces, terms=None, factors=None):
        """``x_hat'`` of (4.16) at ``x_hat = [q, v]``, inputs ``y = lengths``, ``tau = forces``
        (``terms``: ``kinematic_terms(geometry, q, v)`` and ``factors``: the LU factors of
        its ``J`` (:func:`hydraulic_models.stewart.linalg.lu_factor`), if already
        evaluated)."""
        geometry = self._geometry
        model_lengths, jac, rate_derivative = (kinematic_terms(geometry, q, v) if terms is None
                                               else terms)
        # q'' = M^-1 (J^T tau - C q' - G), M^-1 in closed form (dynamics.forward_dynamics).
        accel = forward_dynamics(geometry, q, v, jac.T @ forces)
        innovation = lengths - model_lengths
        # Q^-1 K e = [J^-1 k1 e, J^-1 (k2 e - H J^-1 k1 e)]
        if factors is None:
            factors = lu_factor(jac)
        correction_q = lu_solve(factors, self._k1 * innovation)
        correction_v = lu_solve(factors, self._k2 * innovation - rate_derivative @ correction_q)
        return v + correction_q, accel + correction_v

    def estimate(self, lengths=None) -> ObserverEstimate:
        """The current estimate (innovation against ``lengths`` if given)."""
        innovation = math.nan
        if lengths is not None:
            innovation = float(np.linalg.norm(np.asarray(lengths, dtype=float)
                                              - leg_lengths(self._geometry, self._q)))
        return self._result(innovation, 'ok')

    def _result(self, innovation, message, healthy=True, count=False) -> ObserverEstimate:
        if count:
            small = healthy and innovation < self._config.converged_innovation_m
            self._quiet_steps = self._quiet_steps + 1 if small else 0
        elif not healthy:
            self._quiet_steps = 0
        converged = healthy and self._quiet_steps >= self._config.converged_samples
        return ObserverEstimate(self._q.copy(), self._v.copy(), healthy, bool(converged),
                                innovation, message)

    def step(self, lengths, forces, dt_s: float) -> ObserverEstimate:
        """Advance ``x_hat`` by ``dt_s`` with the inputs held; return the new estimate.

        Non-finite or wrongly sized inputs leave the estimate unchanged and come back
        unhealthy. If the estimate itself becomes non-finite or near-singular it is reported
        unhealthy, and the next step restarts it from Newton-Raphson forward kinematics of
        the measured lengths (counted in :attr:`restarts`).
        """
        lengths = np.asarray(lengths, dtype=float)
        forces = np.asarray(forces, dtype=float)
        if lengths.shape != (6,) or forces.shape != (6,):
            return self._result(math.nan, f'inputs need 6 values each, got {lengths.shape} '
                                          f'and {forces.shape}', healthy=False)
        if not (_all_finite(lengths) and _all_finite(forces)):
            return self._result(math.nan, 'non-finite leg lengths or forces', healthy=False)
        if not min(lengths.tolist()) > 0.0:
            return self._result(math.nan, f'non-positive leg length '
                                          f'{min(lengths.tolist()):.3g} m', healthy=False)
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ValueError(f'dt_s must be finite and > 0, got {dt_s!r}')
        if self._restart_pending:
            solution = forward_kinematics(self._geometry, lengths, self._geometry.home_posture)
            if not solution.success:
                return self._result(math.nan, f'restart failed: {solution.message}',
                                    healthy=False)
            self._q, self._v = solution.posture, np.zeros(6)
            self._restart_pending = False
            self._restarts += 1
        q, v = self._q, self._v
        cached = self._terms
        terms, factors = (cached[2:] if cached is not None and cached[0] is q
                              and cached[1] is v else (None, None))
        model_lengths = leg_lengths(self._geometry, q) if terms is None else terms[0]
        innovation = _norm(lengths - model_lengths)
        try:
            if self._config.integrator == 'euler':
                dq, dv = self.rate(q, v, lengths, forces, terms, factors)
                q, v = q + dt_s * dq, v + dt_s * dv
            elif self._config.integrator == 'heun':
                dq1, dv1 = self.rate(q, v, lengths, forces, terms, factors)
                dq2, dv2 = self.rate(q + dt_s * dq1, v + dt_s * dv1, lengths, forces)
                q, v = q + 0.5 * dt_s * (dq1 + dq2), v + 0.5 * dt_s * (dv1 + dv2)
            else:
                dq1, dv1 = self.rate(q, v, lengths, forces, terms, factors)
                half = 0.5 * dt_s
                dq2, dv2 = self.rate(q + half * dq1, v + half * dv1, lengths, forces)
                dq3, dv3 = self.rate(q + half * dq2, v + half * dv2, lengths, forces)
                dq4, dv4 = self.rate(q + dt_s * dq3, v + dt_s * dv3, lengths, forces)
                q = q + dt_s / 6.0 * (dq1 + 2 * dq2 + 2 * dq3 + dq4)
                v = v + dt_s / 6.0 * (dv1 + 2 * dv2 + 2 * dv3 + dv4)
        except (np.linalg.LinAlgError, ValueError, ArithmeticError):
            # Singular, or finite but absurd inputs (1e300 N) that overflow into math.cos(inf)
            # (or a zero leg length in the scalar kinematics): the estimate is lost, not the
            # node.
            q = np.full(6, math.nan)
        if not (_all_finite(q) and _all_finite(v)):
            self._restart_pending = True
            return self._result(innovation, 'estimate became non-finite; restarting from '
                                            'Newton-Raphson', healthy=False)
        try:
            terms = kinematic_terms(self._geometry, q, v)
        except SingularPostureError as error:
            self._restart_pending = True
            return self._result(innovation, f'{error}; restarting from Newton-Raphson',
                                healthy=False)
        jac = terms[1]
        try:
            factors = lu_factor(jac)     # the next step's first stage needs them too
            jac_inverse = lu_inverse(factors)
        except np.linalg.LinAlgError:
            factors = jac_inverse = None
        self._q, self._v = q, v
        self._terms = (q, v, terms, factors)
        limit = self._config.max_condition_number
        # cond(J) <= |J|_F |J^-1|_F: that bound below the limit settles the check without
        # the SVD (a tenth of the step's cost), which decides only near the limit - with the
        # same outcome as always asking it (near the limit the bound exceeds cond(J) by far
        # more than rounding).
        if jac_inverse is None or not _norm(jac) * _norm(jac_inverse) < limit:
            condition = condition_number(jac)
            if not condition < limit:
                self._restart_pending = True
                return self._result(innovation, f'near-singular estimate (condition '
                                                f'{condition:.3g}); restarting from '
                                                f'Newton-Raphson', healthy=False)
        return self._result(innovation, 'ok', count=True)
