"""What every least-squares fit of a model that gives its prediction and Jacobian together
needs around ``scipy.optimize.least_squares``: a start strictly inside the bounds, the model
evaluated once per point, and the parameters' covariance at the optimum. ROS-free.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

__all__ = ['BOUND_MARGIN', 'last_evaluation', 'parameter_covariance', 'start_inside_bounds']

BOUND_MARGIN = 1e-6    # of the span (at most 1): how far inside its bounds a start is put


def start_inside_bounds(guess: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                        margin: float = BOUND_MARGIN) -> np.ndarray:
    """Clip a start into the open box between ``lower`` and ``upper``.

    Parameters
    ----------
    guess, lower, upper : ndarray
        Start and bounds, of one shape (a bound may be infinite).
    margin : float, optional
        Distance from each bound, as a share of the bound's span capped at 1.

    Returns
    -------
    ndarray
        ``guess`` clipped to ``[lower + margin * s, upper - margin * s]``, ``s = min(upper -
        lower, 1)``: the trust-region solver (``method='trf'``) needs a strictly feasible start.
    """
    span = np.minimum(upper - lower, 1.0)
    return np.clip(guess, lower + margin * span, upper - margin * span)


def last_evaluation(model: Callable[[np.ndarray], tuple]) -> Callable[[np.ndarray], tuple]:
    """``model`` remembered for the latest parameter vector only.

    ``least_squares`` asks for the residual and then the Jacobian of the same point; a model
    that computes both at once (a sensitivity simulation) then runs once per point.
    """
    cache: dict[bytes, tuple] = {}

    def evaluate(theta: np.ndarray) -> tuple:
        key = theta.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = model(theta)
        return cache[key]

    return evaluate


def parameter_covariance(jacobian: np.ndarray, residuals: np.ndarray,
                         dof: int) -> tuple[np.ndarray | None, np.ndarray]:
    """Covariance and standard errors of least-squares parameters at the optimum.

    Parameters
    ----------
    jacobian : ndarray, shape (n, p)
        Jacobian of the model's prediction with respect to the parameters.
    residuals : ndarray, shape (n,)
        Measured minus predicted.
    dof : int
        Degrees of freedom of the residuals (samples minus fitted parameters, at least 1).

    Returns
    -------
    covariance : ndarray, shape (p, p), or None
        ``(J^T J)^-1 s^2`` with ``s^2 = sum(residuals^2) / dof``; None if ``J^T J`` is
        singular.
    stderr : ndarray, shape (p,)
        Square roots of the covariance's diagonal (negative rounding clipped to 0); nan where
        the covariance is None.
    """
    ssr = float(residuals @ residuals)
    try:
        covariance = np.linalg.inv(jacobian.T @ jacobian) * ssr / dof
    except np.linalg.LinAlgError:
        return None, np.full(jacobian.shape[1], np.nan)
    return covariance, np.sqrt(np.clip(np.diag(covariance), 0.0, None))
