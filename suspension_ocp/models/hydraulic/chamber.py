"""Two-chamber model of the valve-controlled asymmetric cylinder, paper (11)-(12), (17)-(18).

A four-way servo valve feeds an asymmetric cylinder (rodless chamber 1, area
``A1``; rod chamber 2, area ``A2 = n A1``) mounted between body and wheel.
Pressures are in Pa relative to the return line datum (``p_o``, 0 in the
paper); the piston displacement is the suspension deflection ``x_p = z_s - z_u``
(extension positive) and its velocity ``v_p = dz_s - dz_u``. This is the model
the plant integrates (:func:`hydraulic_expressions`):

* Servo valve, first order: ``dx_v = (sat(x_v_cmd) - x_v) / tau_v``; ``sat`` is
  :func:`~suspension_ocp.models.hydraulic.smoothing.smooth_clip`, exact for
  ``|x_v_cmd| <= 0.98 x_v,max`` and never above ``x_v,max``.
* Orifice flows (11)-(12) and their retracting counterparts, both lands of each
  chamber at once::

      q_1 = K [ r(x_v) s(p_s - p_1) - r(-x_v) s(p_1 - p_o) ]   (into chamber 1)
      q_2 = K [ r(x_v) s(p_2 - p_o) - r(-x_v) s(p_s - p_2) ]   (out of chamber 2)

  with ``K = C_d w sqrt(2/rho)``, ``r`` the positive part of the spool opening
  (:func:`~suspension_ocp.models.hydraulic.smoothing.smooth_ramp` over the spool
  underlap, which is also the valve's null leakage) and ``s`` the signed square
  root (:func:`~suspension_ocp.models.hydraulic.smoothing.signed_sqrt`, laminar
  below the transition pressure). For ``x_v > underlap`` and pressure drops
  above the transition pressure these are (11)-(12) exactly.
* Continuity (17)-(18), read with the signs that make the printed reduced form
  (19) follow (extension grows chamber 1 and shrinks chamber 2; the paper's
  (18) prints ``V_b + A2 x_p`` and ``+ dp_2``, and (17) prints ``- C_b p_2``
  where ``(19)``'s ``C_t`` and ``C_1`` need ``- C_a p_2``)::

      (V_a + A1 x_p)/beta_e dp_1 =  q_1 - A1 v_p - C_a (p_1 - p_2) - C_b p_1 - q_r1 + q_c1
      (V_b - A2 x_p)/beta_e dp_2 = -q_2 + A2 v_p + C_a (p_1 - p_2) - C_b p_2 - q_r2 + q_c2

  ``C_a`` is the internal (cross-piston) leakage, ``C_b`` the external
  leakage of each chamber to the drain (at 0 Pa).
* Relief (``q_r``, chamber to supply line) and anti-cavitation make-up
  (``q_c``, return line to chamber) check valves: smooth stiff conductances
  ``g A_i`` that are exactly zero for ``p_o <= p_i <= p_s`` and open over a band
  ``delta`` beyond it. A chamber driven at piston velocity ``v`` with the servo
  valve closed settles at ``p_s + delta + v/g`` (or ``p_o - delta - v/g``), so the
  pressures stay in ``[p_o - m, p_s + m]`` with ``m = 2 delta + v/g``
  (:func:`check_valve_margin`); with the defaults ``m`` is about 1.4 MPa at the
  bump's 3.56 m/s.
* Stroke ends. The chamber volumes are floored smoothly at the dead volumes
  left at the ends (``ActuatorParams.chamber_end_volumes()``, the manifold and
  hose, 1.5e-4 m^3 each by default), so they stay positive at
  any piston position, and the continuity equations use the volumes' own rate
  of change ``dV_i/dt = V_i'(x_p) v_p`` (``A_i v_p`` away from the floors, 0
  beyond them): a piston pushed past an end displaces no more oil, so the
  pressures stay where the valve, the leakage and the check valves hold them,
  within ``[p_o - m, p_s + m]``. The end caps themselves are elastic stops at
  ``x_p = +/- stroke/2`` (:func:`~suspension_ocp.models.stops.two_sided_stop_force`
  with ``end_stop_stiffness``, ``end_stop_damping``, ``end_stop_engagement``),
  zero inside the stroke.
* Force on body and wheel: ``F = A1 p_1 - A2 p_2 - B_p v_p - F_0 + F_e``. The
  quarter-car coordinates are deviations from static equilibrium, where the
  cylinder carries ``F_0 = share m_s g`` (:func:`operating_point`); ``F`` is
  the increment about it. ``F_e`` is the end-cap contact (0 inside the stroke),
  transmitted through the cylinder like its pressure force.
* ``m_t`` (piston and rod) moves with the wheel and is part of Table 4's
  unsprung mass ``m_u``; it is not added again. It appears only in the reduced
  force balance (20)/(26).

:func:`valve_coefficients` gives the small-signal valve and cylinder
coefficients at the operating point, both of this model and of the paper's
reduced form (:mod:`suspension_ocp.models.hydraulic.reduced`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import casadi as ca
import numpy as np

from ...exceptions import ParameterError
from ...params import GRAVITY, VehicleParams
from ..stops import two_sided_stop_force
from .params import ActuatorParams
from .reduced import manifold_chamber_pressures, printed_reduced_coefficients
from .smoothing import signed_sqrt, smooth_clip, smooth_ramp, smooth_ramp_slope

__all__ = [
    "HydraulicExpressions",
    "OperatingPoint",
    "hydraulic_expressions",
    "hydraulic_function",
    "check_valve_margin",
    "operating_point",
    "valve_coefficients",
]


@dataclasses.dataclass(frozen=True)
class HydraulicExpressions:
    """Symbolic signals of the two-chamber model (CasADi expressions, SI units).

    Attributes
    ----------
    spool_rate : expression
        dx_v/dt (m/s).
    pressure_rate_1, pressure_rate_2 : expression
        dp_1/dt, dp_2/dt (Pa/s), continuity (17)-(18).
    valve_flow_1 : expression
        q_1, valve flow into chamber 1 (m^3/s), (11).
    valve_flow_2 : expression
        q_2, valve flow out of chamber 2 (m^3/s), (12).
    internal_leakage : expression
        C_a (p_1 - p_2), chamber 1 to chamber 2 (m^3/s).
    relief_flow_1, relief_flow_2 : expression
        Chamber to supply line through the relief check valves (m^3/s).
    makeup_flow_1, makeup_flow_2 : expression
        Return line to chamber through the anti-cavitation check valves (m^3/s).
    volume_1, volume_2 : expression
        Chamber volumes (m^3), floored at the stroke-end volumes.
    volume_rate_1, volume_rate_2 : expression
        dV_1/dt, dV_2/dt (m^3/s): ``A1 v_p`` and ``-A2 v_p`` away from the
        floors, 0 beyond the stroke ends.
    end_stop_force : expression
        F_e, the end caps' contact force on the piston (N), positive pushing it
        out of a retracted end (the actuator's sign), 0 inside the stroke.
    pressure_force : expression
        A1 p_1 - A2 p_2, total cylinder pressure force (N).
    force : expression
        A1 p_1 - A2 p_2 - B_p v_p - F_0 + F_e, the increment on the masses (N).
    load_pressure : expression
        p_L = p_1 - n p_2 (Pa), (14).
    spool_command : expression
        The smoothly saturated spool command (m).
    """

    spool_rate: Any
    pressure_rate_1: Any
    pressure_rate_2: Any
    valve_flow_1: Any
    valve_flow_2: Any
    internal_leakage: Any
    relief_flow_1: Any
    relief_flow_2: Any
    makeup_flow_1: Any
    makeup_flow_2: Any
    volume_1: Any
    volume_2: Any
    volume_rate_1: Any
    volume_rate_2: Any
    end_stop_force: Any
    pressure_force: Any
    force: Any
    load_pressure: Any
    spool_command: Any


_SPOOL_CLIP_BAND = 0.02
"""Smooth-saturation band of the spool command, as a fraction of the travel."""


def hydraulic_expressions(
    actuator: ActuatorParams,
    x_p: Any,
    v_p: Any,
    x_v: Any,
    p1: Any,
    p2: Any,
    command: Any,
    *,
    static_force: float = 0.0,
) -> HydraulicExpressions:
    """Symbolic two-chamber valve-cylinder model (see the module docstring).

    Parameters
    ----------
    actuator : ActuatorParams
        Valve and cylinder parameters.
    x_p, v_p : expression
        Piston displacement from mid-stroke (m, extension positive) and velocity (m/s).
    x_v : expression
        Spool position (m); positive connects supply to chamber 1.
    p1, p2 : expression
        Chamber pressures (Pa).
    command : expression
        Spool position command (m), saturated smoothly at the spool travel.
    static_force : float
        F_0 (N), the static share of the sprung weight the cylinder carries;
        subtracted so that ``force`` is the increment on the masses.

    Returns
    -------
    HydraulicExpressions
    """
    a = actuator
    k = a.valve_flow_constant
    ps, po = a.supply_pressure, a.return_pressure
    dpt = a.orifice_transition_pressure
    x_max = a.spool_travel

    x_cmd = smooth_clip(command, x_max, _SPOOL_CLIP_BAND * x_max)
    spool_rate = (x_cmd - x_v) / a.valve_time_constant

    open_pos = smooth_ramp(x_v, a.spool_underlap)
    open_neg = smooth_ramp(-x_v, a.spool_underlap)
    q1 = k * (open_pos * signed_sqrt(ps - p1, dpt) - open_neg * signed_sqrt(p1 - po, dpt))
    q2 = k * (open_pos * signed_sqrt(p2 - po, dpt) - open_neg * signed_sqrt(ps - p2, dpt))

    v1_end, v2_end = a.chamber_end_volumes()
    # Volume floors at the stroke ends (the piston meets the end cap there), so a
    # deflection beyond the stroke cannot make a volume vanish; the volume rates are
    # the floors' own derivatives, so oil is conserved where the floors bend.
    swept1 = a.chamber_volume_1 + a.piston_area * x_p - v1_end
    swept2 = a.chamber_volume_2 - a.annulus_area * x_p - v2_end
    vol1 = v1_end + smooth_ramp(swept1, 0.1 * v1_end)
    vol2 = v2_end + smooth_ramp(swept2, 0.1 * v2_end)
    dvol1 = a.piston_area * smooth_ramp_slope(swept1, 0.1 * v1_end) * v_p
    dvol2 = -a.annulus_area * smooth_ramp_slope(swept2, 0.1 * v2_end) * v_p
    end_stop = two_sided_stop_force(
        x_p, v_p, clearance=0.5 * a.stroke, stiffness=a.end_stop_stiffness,
        damping=a.end_stop_damping, engagement=a.end_stop_engagement,
    )

    band = a.check_valve_band
    g1 = a.check_valve_conductance * a.piston_area
    g2 = a.check_valve_conductance * a.annulus_area
    relief1 = g1 * smooth_ramp(p1 - ps - band, band)
    relief2 = g2 * smooth_ramp(p2 - ps - band, band)
    makeup1 = g1 * smooth_ramp(po - band - p1, band)
    makeup2 = g2 * smooth_ramp(po - band - p2, band)

    leak_i = a.internal_leakage * (p1 - p2)
    dp1 = a.bulk_modulus / vol1 * (
        q1 - dvol1 - leak_i - a.external_leakage * p1 - relief1 + makeup1
    )
    dp2 = a.bulk_modulus / vol2 * (
        -q2 - dvol2 + leak_i - a.external_leakage * p2 - relief2 + makeup2
    )
    f_press = a.piston_area * p1 - a.annulus_area * p2
    return HydraulicExpressions(
        spool_rate=spool_rate,
        pressure_rate_1=dp1,
        pressure_rate_2=dp2,
        valve_flow_1=q1,
        valve_flow_2=q2,
        internal_leakage=leak_i,
        relief_flow_1=relief1,
        relief_flow_2=relief2,
        makeup_flow_1=makeup1,
        makeup_flow_2=makeup2,
        volume_1=vol1,
        volume_2=vol2,
        volume_rate_1=dvol1,
        volume_rate_2=dvol2,
        end_stop_force=end_stop,
        pressure_force=f_press,
        force=f_press - a.viscous_friction * v_p - static_force + end_stop,
        load_pressure=p1 - a.area_ratio * p2,
        spool_command=x_cmd,
    )


_FUNCTION_OUTPUTS = (
    "spool_rate",
    "pressure_rate_1",
    "pressure_rate_2",
    "valve_flow_1",
    "valve_flow_2",
    "internal_leakage",
    "relief_flow_1",
    "relief_flow_2",
    "makeup_flow_1",
    "makeup_flow_2",
    "volume_1",
    "volume_2",
    "volume_rate_1",
    "volume_rate_2",
    "end_stop_force",
    "pressure_force",
    "force",
    "load_pressure",
    "spool_command",
)


def hydraulic_function(actuator: ActuatorParams, *, static_force: float = 0.0) -> ca.Function:
    """:func:`hydraulic_expressions` wrapped as a CasADi Function.

    Inputs ``(x_p, v_p, x_v, p1, p2, command)``, outputs named after the fields
    of :class:`HydraulicExpressions`; it maps over columns for batch evaluation.

    Parameters
    ----------
    actuator : ActuatorParams
        Valve and cylinder parameters.
    static_force : float
        F_0 (N), subtracted from the ``force`` output (see :func:`hydraulic_expressions`).
    """
    ins = [ca.SX.sym(n) for n in ("x_p", "v_p", "x_v", "p1", "p2", "command")]
    ex = hydraulic_expressions(actuator, *ins, static_force=static_force)
    return ca.Function(
        "hydraulics",
        ins,
        [getattr(ex, n) for n in _FUNCTION_OUTPUTS],
        ["x_p", "v_p", "x_v", "p1", "p2", "command"],
        list(_FUNCTION_OUTPUTS),
    )


def check_valve_margin(actuator: ActuatorParams, velocity: float) -> float:
    """Pressure margin m (Pa) beyond [p_o, p_s] for a closed-valve chamber at ``velocity``.

    A chamber of area A driven at piston velocity v with no valve flow settles
    where the check valve passes ``A v``: ``g A (p - p_s - delta) = A v``, so the
    overshoot is at most ``m = 2 delta + |v| / g`` (the band adds up to ``delta``).

    Parameters
    ----------
    actuator : ActuatorParams
        Supplies the check-valve conductance g and band delta.
    velocity : float
        Piston velocity (m/s); only its magnitude matters.
    """
    return 2.0 * actuator.check_valve_band + abs(velocity) / actuator.check_valve_conductance


# ----------------------------------------------------------------------------
# Operating point and small-signal coefficients
# ----------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class OperatingPoint:
    """Static equilibrium of the cylinder carrying its share of the sprung weight.

    Attributes
    ----------
    static_force : float
        F_0 = share m_s g (N).
    chamber_pressure_1, chamber_pressure_2 : float
        Equilibrium p_1, p_2 (Pa), with leakage and null flows balanced.
    spool_position : float
        Equilibrium spool x_v0 (m) that balances leakage and the bridge.
    load_pressure : float
        p_L0 = p_1 - n p_2 = F_0 / A1 (Pa).
    max_push_force, max_pull_force : float
        Total envelope A1 p_s - A2 p_o and A2 p_s - A1 p_o (N, magnitudes).
    push_authority, pull_authority : float
        Incremental authority about F_0: max_push - F_0 and max_pull + F_0 (N).
    max_velocity : float
        Piston velocity at full spool and the rated per-land drop,
        ``K x_v,max sqrt(dp_rated) / A1`` (m/s), either direction.
    load_mass : float
        Mass the hydraulic spring oscillates, the reduced mass of m_s and m_u
        (m_t is part of m_u) (kg).
    """

    static_force: float
    chamber_pressure_1: float
    chamber_pressure_2: float
    spool_position: float
    load_pressure: float
    max_push_force: float
    max_pull_force: float
    push_authority: float
    pull_authority: float
    max_velocity: float
    load_mass: float


_NEWTON_OPTIONS = {"abstol": 1e-14, "abstolStep": 0.0, "max_iter": 200, "error_on_fail": False}
"""Newton on the scaled equilibrium: it stops on the residual only. CasADi's default
step tolerance (1e-12) ends the iteration early where the spool column of the
Jacobian is large (~1e4 at null), leaving a residual ~1e4 times the step."""

_ROUNDING_FACTOR = 1.0e3
"""Safety factor on the residual's rounding floor (see :func:`_equilibrium_tolerance`)."""


def _equilibrium_tolerance(jacobian: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Largest scaled residual of each equation that rounding alone explains.

    A residual is a sum of flows (or forces) that cancel at the equilibrium, so
    double precision evaluates it only to ``eps`` times the sum of their
    magnitudes, and no Newton iterate gets below that floor. The Jacobian
    bounds those magnitudes: every orifice land satisfies ``|q| <= 2 |dp| |dq/dp|``
    (the square root exactly, its laminar core within the factor 2) with
    ``|dp| <= p_s - p_o`` (one unit of the scaled pressures), the leakage terms
    are linear in the pressures, and the pressure derivatives of all the terms
    of one chamber have one sign, so they do not cancel in the Jacobian. The
    spool enters through its own magnitude (rounding of ``x_v`` is ``eps |x_v|``).
    Hence the floor of equation ``i`` is about ``eps sum_j |J_ij| s_j`` with
    ``s = (|z_0|, 1, 1)``; each residual takes some thirty roundings, and
    :data:`_ROUNDING_FACTOR` (1e3) covers them with margin (over 1000 random
    vehicles and actuators, masses, leakages, underlaps, load shares and supply
    pressures varied, every converged residual above ``abstol`` measured at
    most 1.1 times the floor). A Newton run that did not converge leaves
    residuals orders of magnitude above it. The solver's own ``abstol`` (1e-14)
    is the lower bound.
    """
    s = np.array([abs(float(z[0])), 1.0, 1.0])
    floor = np.finfo(float).eps * (np.abs(jacobian) @ s)
    return np.maximum(_NEWTON_OPTIONS["abstol"], _ROUNDING_FACTOR * floor)


def operating_point(vehicle: VehicleParams, actuator: ActuatorParams) -> OperatingPoint:
    """Solve the static equilibrium of the two-chamber model at mid-stroke.

    With the piston at rest at ``x_p = 0`` the unknowns ``(x_v, p_1, p_2)`` solve
    ``dp_1 = dp_2 = 0`` and ``A1 p_1 - A2 p_2 = F_0`` (Newton on the model itself,
    so the plant's ``x_eq`` is an exact equilibrium). The unknowns are scaled by
    the spool travel and the pressure span ``p_s - p_o``, the pressure rates by
    ``beta_e K x_v,max / V_a`` and the force by ``A1 p_s - A2 p_o``; a solution is
    accepted when every scaled residual is within the rounding floor its flows
    and forces allow (:func:`_equilibrium_tolerance`) and both pressures lie
    inside ``(p_o, p_s)``.

    Parameters
    ----------
    vehicle : VehicleParams
        Supplies m_s (for F_0), m_u (for the load mass) and the travel limit.
    actuator : ActuatorParams
        Valve and cylinder parameters.

    Raises
    ------
    ParameterError
        If ``F_0`` is outside the force envelope, the stroke does not cover the
        travel limit, or no equilibrium with ``p_o < p_i < p_s`` exists.
    """
    a = actuator
    f0 = a.static_load_share * vehicle.sprung_mass * GRAVITY
    lo, hi = -a.max_pull_force, a.max_push_force
    if not (lo < f0 < hi):
        raise ParameterError(
            f"static force share*m_s*g = {f0:g} N must lie inside the cylinder envelope "
            f"({lo:g}, {hi:g}) N; lower static_load_share or raise supply_pressure/areas"
        )
    if 0.5 * a.stroke < vehicle.travel_limit:
        raise ParameterError(
            f"stroke must be >= 2 x travel_limit = {2 * vehicle.travel_limit:g} m so the "
            f"cylinder covers the suspension travel; got {a.stroke:g} m"
        )
    z = ca.SX.sym("z", 3)  # scaled unknowns
    xv = z[0] * a.spool_travel
    p1 = a.return_pressure + z[1] * (a.supply_pressure - a.return_pressure)
    p2 = a.return_pressure + z[2] * (a.supply_pressure - a.return_pressure)
    ex = hydraulic_expressions(a, 0.0, 0.0, xv, p1, p2, xv, static_force=f0)
    scale = a.bulk_modulus / a.chamber_volume_1 * a.valve_flow_constant * a.spool_travel
    res = ca.vertcat(
        ex.pressure_rate_1 / scale, ex.pressure_rate_2 / scale, ex.force / a.max_push_force
    )
    newton = ca.rootfinder("op", "newton", ca.Function("g", [z], [res]), dict(_NEWTON_OPTIONS))
    span = a.supply_pressure - a.return_pressure
    # The null bridge balances each chamber's two lands, which gives p1 + p2 = p_s + p_o
    # (leakage aside); start there, carrying F0.
    p1_guess = (f0 + a.annulus_area * (a.supply_pressure + a.return_pressure)) / (
        a.piston_area + a.annulus_area
    )
    p2_guess = a.supply_pressure + a.return_pressure - p1_guess
    guess = [0.0, (p1_guess - a.return_pressure) / span, (p2_guess - a.return_pressure) / span]
    z0 = np.clip(np.array(guess), [-1.0, 0.01, 0.01], [1.0, 0.99, 0.99])
    sol = np.array(newton(z0)).ravel()
    res_jac = ca.Function("g_jac", [z], [res, ca.jacobian(res, z)])
    r_sol, j_sol = (np.array(m, dtype=float) for m in res_jac(sol))
    resid = np.abs(r_sol.ravel())
    tol = _equilibrium_tolerance(j_sol, sol)
    xv0 = float(sol[0] * a.spool_travel)
    p10 = float(a.return_pressure + sol[1] * span)
    p20 = float(a.return_pressure + sol[2] * span)
    inside = all(a.return_pressure < p < a.supply_pressure for p in (p10, p20))
    converged = bool(np.all(np.isfinite(resid)) and np.all(resid <= tol))
    if not (converged and inside and abs(xv0) < a.spool_travel):
        raise ParameterError(
            f"no static equilibrium with p_o < p_1, p_2 < p_s for F_0 = {f0:g} N "
            f"(found p_1 = {p10:g} Pa, p_2 = {p20:g} Pa, x_v = {xv0:g} m, scaled residual "
            f"{np.max(resid):.2g} against a rounding tolerance of {np.min(tol):.2g}); check "
            "leakage (C_b large against C_a needs x_v < 0 with no balance) and the envelope"
        )
    k_max = a.valve_flow_constant * a.spool_travel
    m_s, m_u = vehicle.sprung_mass, vehicle.unsprung_mass
    return OperatingPoint(
        static_force=f0,
        chamber_pressure_1=p10,
        chamber_pressure_2=p20,
        spool_position=xv0,
        load_pressure=p10 - a.area_ratio * p20,
        max_push_force=a.max_push_force,
        max_pull_force=a.max_pull_force,
        push_authority=a.max_push_force - f0,
        pull_authority=a.max_pull_force + f0,
        max_velocity=k_max * math.sqrt(a.valve_rated_pressure_drop) / a.piston_area,
        load_mass=m_s * m_u / (m_s + m_u),
    )


def valve_coefficients(actuator: ActuatorParams, op: OperatingPoint) -> dict[str, float]:
    """Small-signal valve and cylinder coefficients at the operating point.

    Parameters
    ----------
    actuator : ActuatorParams
        Valve and cylinder parameters.
    op : OperatingPoint
        The static equilibrium (:func:`operating_point`) to linearise about.

    Returns
    -------
    dict
        ``flow_gain [m^2/s]``: K_q = dq_L/dx_v of the reduced form at null (x_v -> 0+),
        ``C_d w sqrt(2 (p_s - p_L)/(rho (1 + n^3)))``;
        ``flow_gain_retract [m^2/s]``: the same for x_v -> 0-;
        ``flow_pressure_coefficient [m^3/(s Pa)]``: K_c = -dq_L/dp_L at x_v0
        (zero for an ideal critically lapped valve at null);
        ``total_flow_pressure_coefficient [m^3/(s Pa)]``: K_ce = K_c + C_t;
        ``hydraulic_stiffness [N/m]``: beta_e (A1^2/V_a + A2^2/V_b), two chambers
        trapped at mid-stroke;
        ``reduced_hydraulic_stiffness [N/m]``: 4 beta_e A1^2 / V_t of (19);
        ``hydraulic_natural_frequency [Hz]``: sqrt(k_h / load_mass) / (2 pi);
        ``reduced_natural_frequency [Hz]``: the same with the reduced stiffness.
    """
    a = actuator
    n = a.area_ratio
    ps, po = a.supply_pressure, a.return_pressure
    cw = a.discharge_coefficient * a.port_area_gradient
    p_l = op.load_pressure
    # Manifold (15)-(16): p_s - p_1 = (p_s - p_L)/(1+n^3) in extension;
    # retraction: p_1 - p_o = (p_L + n p_s)/(1+n^3) with p_o = 0 (see manifold_chamber_pressures).
    p1e, _ = manifold_chamber_pressures(a, p_l, direction="extend")
    p1r, _ = manifold_chamber_pressures(a, p_l, direction="retract")
    kq = cw * math.sqrt(2.0 / a.oil_density * (ps - p1e))
    kq_r = cw * math.sqrt(2.0 / a.oil_density * (p1r - po))
    xv = abs(op.spool_position)
    kc = cw * xv * math.sqrt(2.0 / a.oil_density) / (2.0 * math.sqrt(ps - p1e)) / (1.0 + n**3)
    coeff = printed_reduced_coefficients(a)
    k_h = a.bulk_modulus * (a.piston_area**2 / a.chamber_volume_1
                            + a.annulus_area**2 / a.chamber_volume_2)
    k_red = 4.0 * a.bulk_modulus * a.piston_area**2 / coeff["total_volume"]
    return {
        "flow_gain [m^2/s]": kq,
        "flow_gain_retract [m^2/s]": kq_r,
        "flow_pressure_coefficient [m^3/(s Pa)]": kc,
        "total_flow_pressure_coefficient [m^3/(s Pa)]": kc + coeff["leakage_coefficient"],
        "hydraulic_stiffness [N/m]": k_h,
        "reduced_hydraulic_stiffness [N/m]": k_red,
        "hydraulic_natural_frequency [Hz]": math.sqrt(k_h / op.load_mass) / (2 * math.pi),
        "reduced_natural_frequency [Hz]": math.sqrt(k_red / op.load_mass) / (2 * math.pi),
    }
