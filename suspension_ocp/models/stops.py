"""Elastic end stops: the progressive contact law of the bump stops and the cylinder's end caps.

A stop engages when the travel passes its clearance; its penetration is
``delta = |x| - clearance`` (m) and its force, pushing back towards the middle of
the travel, is::

    F(delta, ddelta) = k e(delta) + c g(delta) ddelta          (delta > 0), else 0

with the engagement fraction ``g`` rising smoothly from 0 to 1 over the
engagement length ``delta_e`` (C1: ``g = s^2 (3 - 2 s)``, ``s = delta/delta_e``)
and the spring force its integral ``e(delta) = int_0^delta g``::

    e = delta_e (s^3 - s^4 / 2)       for 0 <= s <= 1
    e = delta - delta_e / 2           for s >= 1

so the contact stiffness ``k g(delta)`` rises from zero to ``k`` over ``delta_e``
(the progressive engagement of a rubber or polyurethane bumper whose contact
area grows as it is compressed) and is constant beyond. The spring force is C2
and the damping force C1 in the state, so Jacobians exist everywhere
(linearisation, Newton in implicit integrators), and both are exactly zero
within the clearance, so a run that stays inside it is unchanged by the stop.
The damping acts both ways (like Simscape's "smooth, damped rebound" hard
stop); scaled by ``g`` it vanishes where the contact starts, and it always
dissipates ``c g ddelta^2 >= 0``.

The stored elastic energy :func:`stop_energy` is ``k int_0^delta e``::

    E = k delta_e^2 (s^4 / 4 - s^5 / 10)                                for s <= 1
    E = k (3 delta_e^2 / 20 + (delta^2 - delta_e^2) / 2 - delta_e (delta - delta_e) / 2)  beyond

All functions take CasADi expressions or floats and return CasADi expressions
(``DM`` for floats).
"""

from __future__ import annotations

from typing import Any

import casadi as ca

__all__ = [
    "stop_engagement",
    "stop_spring_force",
    "stop_energy",
    "stop_force",
    "two_sided_stop_force",
]


def stop_engagement(penetration: Any, engagement: float) -> Any:
    """Engagement fraction ``g`` (-): 0 at contact, 1 beyond ``engagement``, C1 between.

    Parameters
    ----------
    penetration : expression or float
        delta (m), the travel beyond the stop's clearance; <= 0 out of contact.
    engagement : float
        delta_e (m), > 0, the compression over which the stiffness builds up.
    """
    s = penetration / engagement
    inner = s**2 * (3.0 - 2.0 * s)
    return ca.if_else(penetration <= 0.0, 0.0, ca.if_else(s >= 1.0, 1.0, inner))


def stop_spring_force(penetration: Any, stiffness: float, engagement: float) -> Any:
    """Elastic stop force ``k e(delta)`` (N), C2 in ``delta``, zero out of contact.

    Parameters
    ----------
    penetration : expression or float
        delta (m).
    stiffness : float
        k (N/m), the stiffness once fully engaged.
    engagement : float
        delta_e (m), > 0.
    """
    s = penetration / engagement
    inner = engagement * (s**3 - 0.5 * s**4)
    outer = penetration - 0.5 * engagement
    return stiffness * ca.if_else(penetration <= 0.0, 0.0, ca.if_else(s >= 1.0, outer, inner))


def stop_energy(penetration: Any, stiffness: float, engagement: float) -> Any:
    """Elastic energy stored in the stop (J), the integral of :func:`stop_spring_force`.

    Parameters
    ----------
    penetration : expression or float
        delta (m).
    stiffness : float
        k (N/m).
    engagement : float
        delta_e (m), > 0.
    """
    d, de = penetration, engagement
    s = d / de
    inner = de**2 * (0.25 * s**4 - 0.1 * s**5)
    outer = 0.15 * de**2 + 0.5 * (d**2 - de**2) - 0.5 * de * (d - de)
    return stiffness * ca.if_else(d <= 0.0, 0.0, ca.if_else(s >= 1.0, outer, inner))


def stop_force(
    penetration: Any, rate: Any, stiffness: float, damping: float, engagement: float
) -> Any:
    """Force of one stop ``k e(delta) + c g(delta) ddelta`` (N), pushing out of contact.

    Parameters
    ----------
    penetration : expression or float
        delta (m).
    rate : expression or float
        d delta / dt (m/s), positive while the stop is being compressed.
    stiffness : float
        k (N/m).
    damping : float
        c (N s/m), >= 0, at full engagement.
    engagement : float
        delta_e (m), > 0.
    """
    spring = stop_spring_force(penetration, stiffness, engagement)
    return spring + damping * stop_engagement(penetration, engagement) * rate


def two_sided_stop_force(
    deflection: Any,
    velocity: Any,
    *,
    clearance: float,
    stiffness: float,
    damping: float,
    engagement: float,
) -> Any:
    """Force of a pair of stops at ``+/- clearance`` on a deflection (N).

    The compression stop (``deflection < -clearance``) pushes the deflection
    back up (a positive force); the extension stop (``deflection > clearance``)
    pulls it back down (a negative force). Both have the same law.

    Parameters
    ----------
    deflection : expression or float
        x (m), extension positive.
    velocity : expression or float
        dx/dt (m/s).
    clearance : float
        Travel either way before a stop touches (m), > 0.
    stiffness, damping, engagement : float
        k (N/m), c (N s/m) and delta_e (m) of each stop.

    Returns
    -------
    expression
        ``F(-x - clearance, -dx) - F(x - clearance, dx)`` with ``F`` :func:`stop_force`.
    """
    compression = stop_force(-deflection - clearance, -velocity, stiffness, damping, engagement)
    extension = stop_force(deflection - clearance, velocity, stiffness, damping, engagement)
    return compression - extension
