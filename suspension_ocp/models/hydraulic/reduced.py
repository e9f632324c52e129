"""The paper's reduced load-pressure form of the actuator, equations (13)-(16), (19), (23)-(24).

The paper reduces the two chambers to one load pressure ``p_L = p_1 - n p_2``
(14) and one load flow ``q_L = (q_1 + n q_2)/(1 + n^2)`` (13), on the
steady-flow manifold ``q_2 = n q_1`` (15)-(16) (:func:`manifold_chamber_pressures`)::

    q_L = A1 dx_p + V_t/(4 beta_e) dp_L + C_t p_L + C_{1,2} p_s      (19), (23)

:func:`printed_reduced_coefficients` gives ``V_t``, ``C_t``, ``C_1``, ``C_2`` as
printed; :func:`derive_reduced_coefficients` derives them symbolically from the
two-chamber continuity (17)-(18) of
:mod:`suspension_ocp.models.hydraulic.chamber` on that manifold, and they agree.
The reduced model :func:`reduced_load_pressure_rate` agrees with the
two-chamber one while the pressures ride that manifold: spool of one sign and
well outside the underlap, pressure drops above the transition pressure,
signals slow compared with the chamber pressure poles, ``|x_p|`` small against
the chamber lengths, and negligible leakage next to the valve flow. The plant
integrates the two-chamber model; this form serves the analysis
(:func:`~suspension_ocp.models.hydraulic.chamber.valve_coefficients`) and the
tests that tie the reading of the paper's signs to its printed coefficients.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import casadi as ca
import numpy as np

from ...exceptions import ParameterError
from .params import ActuatorParams
from .smoothing import signed_sqrt

__all__ = [
    "load_flow",
    "load_pressure",
    "manifold_chamber_pressures",
    "printed_reduced_coefficients",
    "derive_reduced_coefficients",
    "reduced_load_flow",
    "reduced_load_pressure_rate",
]


def load_flow(q1: Any, q2: Any, n: float) -> Any:
    """q_L = (q_1 + n q_2) / (1 + n^2), equation (13) (m^3/s).

    Parameters
    ----------
    q1, q2 : expression or float
        Valve flow into chamber 1 and out of chamber 2 (m^3/s), (11)-(12).
    n : float
        Area ratio A2/A1 (-).
    """
    return (q1 + n * q2) / (1.0 + n**2)


def load_pressure(p1: Any, p2: Any, n: float) -> Any:
    """p_L = p_1 - n p_2, equation (14) (Pa).

    Parameters
    ----------
    p1, p2 : expression or float
        Chamber pressures (Pa).
    n : float
        Area ratio A2/A1 (-).
    """
    return p1 - n * p2


def manifold_chamber_pressures(
    actuator: ActuatorParams, p_l: Any, *, direction: str = "extend"
) -> tuple[Any, Any]:
    """Chamber pressures on the steady-flow manifold ``q_2 = n q_1`` for load pressure p_L.

    ``direction="extend"`` (x_v > 0) is (15)-(16) with ``p_o`` kept,
    ``p_1 = (p_L + n^3 p_s + n p_o)/(1+n^3)``, ``p_2 = (n^2 (p_s - p_L) + p_o)/(1+n^3)``;
    ``"retract"`` (x_v < 0) is its counterpart, which the paper uses for (23)-(24)
    but does not print, ``p_1 = (p_L + n p_s + n^3 p_o)/(1+n^3)``,
    ``p_2 = (p_s - n^2 p_L + n^2 p_o)/(1+n^3)``. With ``p_o = 0``::

        extend:  p_1 = (p_L + n^3 p_s)/(1+n^3),  p_2 = n^2 (p_s - p_L)/(1+n^3)
        retract: p_1 = (p_L + n p_s)/(1+n^3),    p_2 = (p_s - n^2 p_L)/(1+n^3)

    Parameters
    ----------
    actuator : ActuatorParams
        Supplies n, p_s and p_o.
    p_l : expression or float
        Load pressure p_L (Pa).
    direction : str
        ``"extend"`` (x_v > 0) or ``"retract"`` (x_v < 0).

    Returns
    -------
    p1, p2 : expression or float
        Chamber pressures (Pa).

    Raises
    ------
    ParameterError
        If ``direction`` is neither.
    """
    a = actuator
    n, ps, po = a.area_ratio, a.supply_pressure, a.return_pressure
    d = 1.0 + n**3
    if direction == "extend":
        # p_s - p_1 = (p_2 - p_o)/n^2 and p_L = p_1 - n p_2.
        p1 = (p_l + n**3 * ps + n * po) / d
        p2 = (n**2 * (ps - p_l) + po) / d
    elif direction == "retract":
        # p_1 - p_o = (p_s - p_2)/n^2 and p_L = p_1 - n p_2.
        p1 = (p_l + n * ps + n**3 * po) / d
        p2 = (ps - n**2 * p_l + n**2 * po) / d
    else:
        raise ParameterError(f"direction must be 'extend' or 'retract'; got {direction!r}")
    return p1, p2


def printed_reduced_coefficients(actuator: ActuatorParams) -> dict[str, float]:
    """V_t, C_t, C_1, C_2 of (19) and (24) exactly as printed.

    Parameters
    ----------
    actuator : ActuatorParams
        Supplies n, V_a, V_b, C_a and C_b.

    Returns
    -------
    dict
        ``total_volume`` V_t = 4 (V_a + n^3 V_b)/((1+n^3)(1+n^2)) (m^3),
        ``leakage_coefficient`` C_t = (1+n) C_a/(1+n^3) + C_b/(1+n^2),
        ``supply_coefficient_extend`` C_1 = n^2 (n^2-1) C_a/((1+n^2)(1+n^3)),
        ``supply_coefficient_retract`` C_2 = (n^2-1) C_a/((1+n^2)(1+n^3)) (m^3/(s Pa)).
    """
    a = actuator
    n = a.area_ratio
    ca_, cb = a.internal_leakage, a.external_leakage
    d2, d3 = 1.0 + n**2, 1.0 + n**3
    return {
        "total_volume": 4.0 * (a.chamber_volume_1 + n**3 * a.chamber_volume_2) / (d3 * d2),
        "leakage_coefficient": (1.0 + n) / d3 * ca_ + cb / d2,
        "supply_coefficient_extend": n**2 * (n**2 - 1.0) / (d2 * d3) * ca_,
        "supply_coefficient_retract": (n**2 - 1.0) / (d2 * d3) * ca_,
    }


def derive_reduced_coefficients(
    actuator: ActuatorParams, *, direction: str = "extend"
) -> dict[str, float]:
    """Derive the coefficients of (19)/(23) from the two-chamber continuity.

    Substitutes the steady-flow manifold (:func:`manifold_chamber_pressures`)
    into the chamber equations (17)-(18) at mid-stroke, forms q_L by (13) and
    reads the coefficients off by CasADi differentiation::

        q_L = A_eff dx_p + V_t/(4 beta_e) dp_L + C_t p_L + C_s p_s

    Parameters
    ----------
    actuator : ActuatorParams
        The two-chamber parameters (its ``return_pressure`` is replaced by 0).
    direction : str
        ``"extend"`` for (19) with C_1, ``"retract"`` for (23) with C_2.

    Returns
    -------
    dict
        ``effective_area`` (m^2, = A1), ``total_volume`` V_t (m^3),
        ``leakage_coefficient`` C_t and ``supply_coefficient`` C_s (C_1 or C_2),
        in m^3/(s Pa); derived with ``p_o = 0`` as in the paper.
    """
    a = actuator
    n = a.area_ratio
    v, p_l, dp_l, ps = (ca.SX.sym(s) for s in ("v", "p_L", "dp_L", "p_s"))
    sub = dataclasses.replace(a, return_pressure=0.0)
    # Rebuild the manifold with a symbolic p_s (the formulas are linear in it).
    d = 1.0 + n**3
    if direction == "extend":
        p1, p2 = (p_l + n**3 * ps) / d, n**2 * (ps - p_l) / d
    elif direction == "retract":
        p1, p2 = (p_l + n * ps) / d, (ps - n**2 * p_l) / d
    else:
        raise ParameterError(f"direction must be 'extend' or 'retract'; got {direction!r}")
    dp1 = ca.jacobian(p1, p_l) * dp_l
    dp2 = ca.jacobian(p2, p_l) * dp_l
    beta = sub.bulk_modulus
    leak_i = sub.internal_leakage * (p1 - p2)
    q1 = (sub.piston_area * v + sub.chamber_volume_1 / beta * dp1 + leak_i
          + sub.external_leakage * p1)
    q2 = (sub.annulus_area * v - sub.chamber_volume_2 / beta * dp2 + leak_i
          - sub.external_leakage * p2)
    q_l = load_flow(q1, q2, n)
    grads = ca.Function("g", [v, p_l, dp_l, ps], [ca.gradient(q_l, ca.vertcat(v, p_l, dp_l, ps))])
    g = np.array(grads(0.0, 0.0, 0.0, 0.0)).ravel()
    return {
        "effective_area": float(g[0]),
        "total_volume": float(4.0 * beta * g[2]),
        "leakage_coefficient": float(g[1]),
        "supply_coefficient": float(g[3]),
    }


def reduced_load_flow(actuator: ActuatorParams, x_v: Any, p_l: Any) -> Any:
    """Valve load flow q_L (m^3/s) on the steady-flow manifold, both spool signs.

    Extension (x_v > 0): ``q_L = q_1 = C_d w x_v sqrt(2 (p_s - p_L)/(rho (1+n^3)))``;
    retraction: ``q_L = C_d w x_v sqrt(2 (p_L + n p_s)/(rho (1+n^3)))`` (p_o = 0).
    With n = 1 these are the textbook symmetric ``C_d w x_v sqrt((p_s -/+ p_L)/rho)``.
    The square roots use
    :func:`~suspension_ocp.models.hydraulic.smoothing.signed_sqrt` (same
    transition pressure as the plant).

    Parameters
    ----------
    actuator : ActuatorParams
        Valve and cylinder parameters.
    x_v : expression
        Spool position (m).
    p_l : expression or float
        Load pressure p_L (Pa).
    """
    a = actuator
    k = a.valve_flow_constant
    dpt = a.orifice_transition_pressure
    p1e, _ = manifold_chamber_pressures(a, p_l, direction="extend")
    p1r, _ = manifold_chamber_pressures(a, p_l, direction="retract")
    ext = k * x_v * signed_sqrt(a.supply_pressure - p1e, dpt)
    ret = k * x_v * signed_sqrt(p1r - a.return_pressure, dpt)
    return ca.if_else(x_v >= 0, ext, ret)


def reduced_load_pressure_rate(actuator: ActuatorParams, x_v: Any, v_p: Any, p_l: Any) -> Any:
    """dp_L/dt (Pa/s) of the reduced form (19)/(23) with the printed coefficients.

    ``dp_L = 4 beta_e / V_t (q_L - A1 v_p - C_t p_L - C_{1,2} p_s)``, with C_1
    for x_v >= 0 and C_2 otherwise.

    Parameters
    ----------
    actuator : ActuatorParams
        Valve and cylinder parameters.
    x_v : expression
        Spool position (m).
    v_p : expression or float
        Piston velocity (m/s, extension positive).
    p_l : expression or float
        Load pressure p_L (Pa).
    """
    a = actuator
    c = printed_reduced_coefficients(a)
    q_l = reduced_load_flow(a, x_v, p_l)
    c_s = ca.if_else(x_v >= 0, c["supply_coefficient_extend"], c["supply_coefficient_retract"])
    return 4.0 * a.bulk_modulus / c["total_volume"] * (
        q_l - a.piston_area * v_p - c["leakage_coefficient"] * p_l - c_s * a.supply_pressure
    )
