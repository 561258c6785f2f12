"""The regularised orifice equation: the one ``sign(dp) sqrt(|dp|)`` every model uses.

A turbulent orifice passes ``q = k xv sqrt(dp)``; its slope ``dq/d(dp)`` grows without bound
as ``dp -> 0``, which makes a model's Jacobian unbounded wherever a chamber pressure reaches
supply or return pressure. Below a transition pressure ``pt`` we therefore replace the root
by the odd cubic ``sqrt(pt) x (5 - x^2) / 4``, ``x = dp / pt``: value and slope match the
root at ``|dp| = pt``, and the slope at ``dp = 0`` is the finite ``1.25 / sqrt(pt)``
(laminar-like flow at tiny pressure drops).

Users: the force actuator (:mod:`hydraulic_plant_sim.core.force_actuator`), the Stewart
platform's actuators (:mod:`hydraulic_models.stewart.hydraulics`, the plant
:mod:`hydraulic_plant_sim.core.stewart_platform`) and the Stewart backstepping controller.
The plants' sub-step loops keep inlined copies for speed; core tests check that they equal
these functions bit for bit (``tests/core/test_orifice.py``).

Not this law: the crane joint's load-dependent flow gain ``K0 sqrt(1 - p / ps)``
(:mod:`hydraulic_plant_sim.core.crane_joint`) is a gain on the metering edge's opening,
clipped at 0 instead of signed (the load never drives flow back through that valve), and
unregularised: that model is integrated by explicit RK4 at a fixed sub-step and needs no
Jacobian bound, and regularising it would move the gain its identification recovers.
"""

from __future__ import annotations

import math

__all__ = ['signed_root', 'signed_root_and_slope']

_sqrt = math.sqrt


def signed_root(pressure_drop_pa: float, transition_pa: float) -> float:
    """Regularised ``sign(dp) sqrt(|dp|)`` of the orifice equation [Pa^0.5].

    Parameters
    ----------
    pressure_drop_pa : float
        Pressure drop ``dp`` across the orifice [Pa], either sign.
    transition_pa : float
        ``pt > 0``: below ``|dp| = pt`` the root is replaced by the odd cubic
        ``sqrt(pt) x (5 - x^2) / 4``, ``x = dp / pt`` [Pa].

    Returns
    -------
    float
        Exact ``sign(dp) sqrt(|dp|)`` for ``|dp| >= pt`` (turbulent orifice), the cubic
        below (value and slope continuous at ``|dp| = pt``, slope ``1.25 / sqrt(pt)`` at 0).

    Notes
    -----
    Scalar and built on :mod:`math` for the simulator's 1 kHz loops (no user needs arrays).
    """
    if pressure_drop_pa >= transition_pa:
        return _sqrt(pressure_drop_pa)
    if pressure_drop_pa <= -transition_pa:
        return -_sqrt(-pressure_drop_pa)
    ratio = pressure_drop_pa / transition_pa
    return _sqrt(transition_pa) * ratio * (5.0 - ratio * ratio) * 0.25


def signed_root_and_slope(pressure_drop_pa: float, transition_pa: float) -> tuple[float, float]:
    """:func:`signed_root` and its slope ``d/d(dp)`` [Pa^0.5, Pa^-0.5].

    Parameters
    ----------
    pressure_drop_pa, transition_pa : float
        As for :func:`signed_root` [Pa].

    Returns
    -------
    tuple of float
        ``(root, slope)``: the slope is ``0.5 / sqrt(|dp|)`` for ``|dp| >= pt`` and
        ``sqrt(pt) (5 - 3 x^2) / (4 pt)`` below (positive everywhere, largest at 0).
    """
    if pressure_drop_pa >= transition_pa:
        root = _sqrt(pressure_drop_pa)
        return root, 0.5 / root
    if pressure_drop_pa <= -transition_pa:
        root = _sqrt(-pressure_drop_pa)
        return -root, 0.5 / root
    ratio = pressure_drop_pa / transition_pa
    scale = _sqrt(transition_pa)
    return (scale * ratio * (5.0 - ratio * ratio) * 0.25,
            scale * (5.0 - 3.0 * ratio * ratio) * 0.25 / transition_pa)
