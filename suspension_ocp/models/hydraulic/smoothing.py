"""C2 smoothing primitives of the two-chamber model: ramp, saturation, orifice root.

The plant's Jacobians must exist everywhere (linearisation, Newton on the
equilibrium, the force loop's spool inversion), so every kink of the ideal
valve is replaced by a C2 blend that is exact outside a narrow band:

* :func:`smooth_ramp`, ``max(x, 0)``: the spool sign, over the
  ``spool_underlap`` (20 um, which is also the valve's null leakage), the check
  valves' opening over ``check_valve_band`` (0.1 MPa) and the chamber-volume
  floors at the stroke ends (with its slope :func:`smooth_ramp_slope`, the
  volume's rate of change);
* :func:`smooth_clip`: the saturation of the spool command at its travel;
* :func:`signed_sqrt`, the orifice root ``sign(dp) sqrt(|dp|)``: laminar below
  ``orifice_transition_pressure`` (1 MPa). The blend bounds the stiffness
  ``dq/dp`` of a wide-open port near zero pressure drop, which would otherwise
  be unbounded, to keep fixed-step RK4 stable at 1e-4 s.

All take CasADi expressions (or numbers) and return CasADi expressions.
"""

from __future__ import annotations

import math
from typing import Any

import casadi as ca

__all__ = ["smooth_ramp", "smooth_ramp_slope", "smooth_clip", "signed_sqrt"]


def smooth_ramp(x: Any, width: float) -> Any:
    """C2 approximation of ``max(x, 0)``: exact for ``|x| >= width``.

    Inside the band it is ``x/2 + width (3/16 + 3/8 s^2 - 1/16 s^4)``, ``s = x/width``,
    which matches value, slope and curvature at ``s = +/-1``; ``smooth_ramp(0) =
    3 width/16``. ``width = 0`` gives the exact (kinked) ``max(x, 0)``.

    Parameters
    ----------
    x : expression or float
        Argument, in any unit.
    width : float
        Half-width of the blending band, in the unit of ``x``; ``<= 0`` for the
        exact ramp.
    """
    if width <= 0.0:
        return ca.fmax(x, 0.0)
    s = x / width
    inner = 0.5 * x + width * (3.0 / 16.0 + 3.0 / 8.0 * s**2 - 1.0 / 16.0 * s**4)
    return ca.if_else(x >= width, x, ca.if_else(x <= -width, 0.0 * x, inner))


def smooth_ramp_slope(x: Any, width: float) -> Any:
    """Derivative of :func:`smooth_ramp` in ``x`` (-): 1 for ``x >= width``, 0 for ``x <= -width``.

    Inside the band it is ``1/2 + 3/4 s - 1/4 s^3``, ``s = x/width`` (C1). The
    chamber model needs it for the rate of change of a floored volume,
    ``dV/dt = V'(x_p) v_p``, so that mass is conserved where the floor bends.

    Parameters
    ----------
    x : expression or float
        Argument, in any unit.
    width : float
        Half-width of the blending band, in the unit of ``x``; ``<= 0`` for the
        exact step of the exact ramp.
    """
    if width <= 0.0:
        return ca.if_else(x > 0.0, 1.0, 0.0)
    s = x / width
    inner = 0.5 + 0.75 * s - 0.25 * s**3
    return ca.if_else(x >= width, 1.0, ca.if_else(x <= -width, 0.0, inner))


def smooth_clip(u: Any, limit: float, band: float) -> Any:
    """Smooth saturation to ``[-limit, limit]``: exact for ``|u| <= limit - band``.

    ``u - r(u - limit) + r(-u - limit)`` with ``r`` = :func:`smooth_ramp` of width
    ``band``; monotone and never beyond ``limit``.

    Parameters
    ----------
    u : expression or float
        Signal to saturate, in any unit.
    limit : float
        Saturation level (> 0), in the unit of ``u``.
    band : float
        Width of the smooth region just inside ``+/-limit``, in the unit of ``u``.
    """
    return u - smooth_ramp(u - limit, band) + smooth_ramp(-u - limit, band)


def signed_sqrt(dp: Any, transition: float) -> Any:
    """Signed square root ``sign(dp) sqrt(|dp|)`` with a laminar core (sqrt(Pa)).

    Exact for ``|dp| >= transition``; inside it is the odd quintic
    ``sqrt(transition) (45 s - 18 s^3 + 5 s^5)/32``, ``s = dp/transition``, which
    matches value, slope and curvature at ``|s| = 1`` and has the finite slope
    ``45/(32 sqrt(transition))`` at zero (an orifice turns laminar at small drops).

    Parameters
    ----------
    dp : expression or float
        Pressure drop across the orifice (Pa).
    transition : float
        Laminar-turbulent transition pressure (Pa, > 0).
    """
    root_t = math.sqrt(transition)
    s = dp / transition
    inner = root_t * (45.0 * s - 18.0 * s**3 + 5.0 * s**5) / 32.0
    outer = ca.sign(dp) * ca.sqrt(ca.fmax(ca.fabs(dp), transition))
    return ca.if_else(ca.fabs(dp) >= transition, outer, inner)
