"""Inner force loop of the hydraulic actuator, paper section 3.1(1), equations (26)-(29).

The loop makes the cylinder's force on the masses,
``F = A1 p_1 - A2 p_2 - B_p v_p - F_0`` (the increment about the static share),
follow the desired increment ``F_d`` that any outer controller commands (the
same ``F_d`` it would send to the ideal-force :func:`quarter_car`), with the
first-order error dynamics (27)-(28)::

    dF/dt = dF_d/dt + k_p (F_d - F)      =>     e = F_d - F decays as exp(-k_p t)

(29) as printed, ``P_L = (dF_d + k_p F_d)/(A1 (1 + k_p)) + ...``, adds a rate
to a force and is not used; the loop instead inverts the valve and chamber
equations (11)-(12), (17)-(18), which is what (27) requires of the hydraulics.

One sample (period T)
---------------------
1. Measure ``p_1``, ``p_2``, ``v_p`` and ``x_p`` (the suspension deflection, for
   the chamber volumes) from the plant outputs.
2. Demand on the pressure force: ``F_p,d = F_d + B_p v_p + F_0``, clipped to the
   envelope ``[A1 p_lo - A2 p_hi, A1 p_hi - A2 p_lo]`` of the pressure band
   ``[p_lo, p_hi] = [p_o + m, p_s - m]``, ``m = pressure_margin (p_s - p_o)`` (the
   pressures reach p_o and p_s only asymptotically).
3. Force change wanted over the period, the exact discretisation of (27):
   ``dF = (1 - exp(-k_p T)) (F_p,d - F_p) + (F_p,d - F_p,d,prev)`` (the second term,
   the feedforward ``dF_d T``, from the loop's own state).
4. Chamber flows that give it at the (predicted) piston velocity: with
   ``c_i = beta_e A_i / V_i(x_p)``, ``dF_p/dt = c_1 q_1 + c_2 q_2 - (c_1 A1 + c_2 A2) v_p
   - leakage terms``; the one spool sets both flows, ``c_1 q_1 + c_2 q_2 = K x_v G``
   with ``G = c_1 sqrt(p_s - p_1) + c_2 sqrt(p_2 - p_o)`` for ``x_v > 0`` and
   ``c_1 sqrt(p_1 - p_o) + c_2 sqrt(p_s - p_2)`` for ``x_v < 0`` (the orifice
   equation at the measured pressures, with the plant's laminar core, each root
   floored at a tenth of the laminar root so that G > 0); the underlap's null
   flows are included and the map inverted by Newton steps, so the required
   spool ``x_v,req`` matches the plant's valve.
5. Valve lag: the loop keeps its own model of the first-order spool (state
   ``x_v,model``) and commands ``(x_v,req - a x_v,model)/(1 - a)``, ``a = exp(-T/tau_v)``,
   so the modelled spool reaches ``x_v,req`` at the end of the period; the command
   is clipped to ``+/-x_v,max``. The spool therefore acts one period late, and
   the piston velocity in step 4 is extrapolated to the middle of the next period,
   ``v_p + 1.5 (v_p - v_p,prev)``; without it a force step on the quarter car
   (where the piston accelerates with the force) is 12 % slow at T = 0.2 ms
   and 28 % at T = 0.5 ms (63 % rise time, k_p = 100 1/s).

6. Pressure limits: each chamber may approach ``[p_lo, p_hi]`` no faster than
   ``exp(-t / 4T)``; through (17)-(18) this bounds ``q_1`` and ``q_2`` and so the
   spool, and the force's spool is clipped into those bounds (a chamber that the
   piston expands faster than the force allows is fed instead of cavitating).

Near a pressure limit ``G`` shrinks and the required spool grows until the
command clips: the loop saturates gracefully, never commanding more than the
full spool, and flags ``saturated [-] = 1`` whenever the spool command, the
force demand or a pressure bound hits a limit.

Measured on the default plant (force step of 30 kN, flat road, time constant
from a log-linear fit over two time constants): at ``T = 0.2 ms`` it is within
3 % of ``1/k_p`` for ``k_p`` = 50, 100, 300 1/s; at ``T = 0.5 ms`` within 10 %.
With ``F_d = 0`` the cylinder is transparent: on the bump and a class C road at
10 m/s the body-acceleration RMS is within 0.5 % of the passive quarter car's (at
0.2 ms; at the designs' 0.5 ms the loop saturates on the bump, docs/simulation.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import casadi as ca
import numpy as np

from ..exceptions import ControllerError
from ..models.hydraulic.chamber import operating_point
from ..models.hydraulic.params import ActuatorParams
from ..models.hydraulic.smoothing import signed_sqrt
from ..models.plant import Plant
from .base import Controller, check_period, check_plant, make_controller

__all__ = ["force_loop", "spool_inversion", "FORCE_LOOP_AUX"]

FORCE_LOOP_AUX = (
    "saturated [-]",
    "force_error [N]",
    "force [N]",
    "force_demand_limited [N]",
    "spool_command_required [m]",
)
"""Aux signals: saturation flag, F_d - F, the loop's measured F, the demand after
clipping to the envelope (as an increment), the spool the inversion asked for."""

_NEWTON_STEPS = 6
"""Newton steps of the spool inversion inside the underlap (exact outside it)."""

_GUARD_PERIODS = 4.0
"""Time constant, in periods, at which a chamber may approach its pressure limit."""

_SPOOL_GUARD = 1.0e3
"""Bound on the required spool, in spool travels, against a vanishing gain."""

_NEEDED = (
    "chamber_pressure_1 [Pa]",
    "chamber_pressure_2 [Pa]",
    "piston_velocity [m/s]",
    "suspension_deflection [m]",
)


def force_loop(
    plant: Plant,
    actuator: ActuatorParams | None = None,
    *,
    k_p: float,
    period: float,
    name: str = "force_loop",
    feedforward: bool = True,
    valve_lag_compensation: bool = True,
    velocity_prediction: bool = True,
    pressure_margin: float = 0.002,
) -> Controller:
    """Inner force loop (27): reference ``F_d`` (N), command the spool position (m).

    One sample runs the numbered steps of the module docstring, each a private
    function of this module.

    Parameters
    ----------
    plant : Plant
        A :func:`~suspension_ocp.models.coupled.hydraulic_quarter_car`; fixes the
        measurement labels and supplies the vehicle (for F_0).
    actuator : ActuatorParams, optional
        The loop's model of the actuator; default the plant's own (pass another
        to study model mismatch).
    k_p : float
        Force-error gain of (27) (1/s), > 0; ``k_p * period`` must be <= 1.
    period : float
        Sampling period T (s).
    name : str
        Controller name.
    feedforward : bool
        Include the ``dF_d/dt`` term of (27) (from the previous demand).
    valve_lag_compensation : bool
        Invert the servo valve's first-order lag (step 5 of the module docstring).
    velocity_prediction : bool
        Take the piston velocity of step 4 at the middle of the next period,
        extrapolated from the last two samples (step 5); ``False`` uses the
        measured one.
    pressure_margin : float
        Chamber pressures are held in ``[p_o + m, p_s - m]`` with ``m`` this
        fraction of ``p_s - p_o``, in [0, 0.2); the force demand is clipped to
        the envelope these pressures allow.

    Returns
    -------
    Controller
        Reference ``force_demand [N]``, command the plant's spool command, aux
        :data:`FORCE_LOOP_AUX`, state ``[previous pressure-force demand (N),
        spool model (m), previous piston velocity (m/s)]``.

    Raises
    ------
    ControllerError
        If the plant is not a hydraulic quarter car, carries no actuator, or a
        gain, period or margin is out of range.
    """
    check_plant(plant)
    a, period = _check_arguments(plant, actuator, k_p, period, pressure_margin)
    f0 = operating_point(plant.params["vehicle"], a).static_force
    y = ca.SX.sym("y", len(plant.output_names))
    r = ca.SX.sym("r", 1)
    xc = ca.SX.sym("xc", 3)
    m = _measure(plant, y)
    f_d = r[0]
    fp_prev, xv_model, v_prev = xc[0], xc[1], xc[2]
    v_mid = _mid_period_velocity(m.v_p, v_prev, velocity_prediction)
    p_lo, p_hi = _pressure_band(a, pressure_margin)
    fp_d, demand_clipped = _pressure_force_demand(a, f_d, m.v_p, f0, p_lo, p_hi)
    fp = a.piston_area * m.p1 - a.annulus_area * m.p2
    d_force = _force_change(fp_d, fp, fp_prev, k_p=k_p, period=period, feedforward=feedforward)
    ch = _chambers(a, m)
    need = _flow_requirement(a, ch, m, d_force, v_mid, period)
    invert = spool_inversion(a)
    roots = _orifice_roots(a, m)
    xv_force = invert(need, ch.c1 * roots.s1p + ch.c2 * roots.s2p,
                      ch.c1 * roots.s1n + ch.c2 * roots.s2n)
    x_lo, x_hi = _pressure_guard(a, invert, ch, roots, m, v_mid, p_lo, p_hi, period)
    xv_req = ca.fmin(ca.fmax(xv_force, x_lo), x_hi)
    pressure_limited = ca.fabs(xv_req - xv_force) > 1e-12
    u, u_raw, xv_model_next = _valve_lag_command(
        a, xv_req, xv_model, period, compensate=valve_lag_compensation
    )
    saturated = _saturation_flag(u_raw, a.spool_travel, demand_clipped, pressure_limited)
    force = fp - a.viscous_friction * m.v_p - f0

    return make_controller(
        name,
        xc=xc,
        y=y,
        r=r,
        xc_next=ca.vertcat(fp_d, xv_model_next, m.v_p),
        u=u,
        aux=[saturated, f_d - force, force, fp_d - a.viscous_friction * m.v_p - f0, xv_req],
        x0=np.array([f0, plant.u_eq[0], 0.0]),
        period=period,
        measurement_names=plant.output_names,
        command_names=plant.input_names,
        reference_names=("force_demand [N]",),
        state_names=(
            "pressure_force_demand_prev [N]",
            "spool_model [m]",
            "piston_velocity_prev [m/s]",
        ),
        aux_names=FORCE_LOOP_AUX,
        settings={
            "k_p": float(k_p),
            "period": period,
            "feedforward": bool(feedforward),
            "valve_lag_compensation": bool(valve_lag_compensation),
            "velocity_prediction": bool(velocity_prediction),
            "pressure_margin": float(pressure_margin),
            "static_force": f0,
            "actuator": a.to_dict(),
        },
        y_op=plant.y_eq,
    )


def _check_arguments(
    plant: Plant,
    actuator: ActuatorParams | None,
    k_p: float,
    period: float,
    pressure_margin: float,
) -> tuple[ActuatorParams, float]:
    """Validate the arguments; returns the actuator (default: the plant's) and the period."""
    missing = [n for n in _NEEDED if n not in plant.output_names]
    if missing or plant.n_inputs != 1:
        raise ControllerError(
            f"force_loop needs a hydraulic plant with one spool input and outputs "
            f"{', '.join(_NEEDED)}; plant {plant.name!r} lacks {', '.join(missing) or 'one input'}"
            "; build it with hydraulic_quarter_car()"
        )
    if actuator is None:
        actuator = plant.params.get("actuator") if plant.params else None
        if not isinstance(actuator, ActuatorParams):
            raise ControllerError(
                f"plant {plant.name!r} carries no ActuatorParams; pass actuator=..."
            )
    if not isinstance(actuator, ActuatorParams):
        raise ControllerError(
            f"actuator must be an ActuatorParams; got {type(actuator).__name__}"
        )
    period = check_period(period)
    if isinstance(k_p, bool) or not isinstance(k_p, (int, float)) or not math.isfinite(k_p) \
            or k_p <= 0:
        raise ControllerError(f"k_p must be a finite number of 1/s > 0; got {k_p!r}")
    if k_p * period > 1.0:
        raise ControllerError(
            f"k_p * period must be <= 1 (the loop samples its own error dynamics); got "
            f"{k_p} 1/s x {period} s = {k_p * period:g}; lower k_p or the period"
        )
    if isinstance(pressure_margin, bool) or not isinstance(pressure_margin, (int, float)) \
            or not 0.0 <= pressure_margin < 0.2:
        raise ControllerError(
            f"pressure_margin must be a fraction in [0, 0.2); got {pressure_margin!r}"
        )
    return actuator, period


class _Measured(NamedTuple):
    """Step 1: the plant outputs the loop reads (symbolic)."""

    p1: ca.SX  # chamber pressure 1 (Pa)
    p2: ca.SX  # chamber pressure 2 (Pa)
    v_p: ca.SX  # piston velocity (m/s)
    x_p: ca.SX  # suspension deflection = piston displacement (m)


def _measure(plant: Plant, y: ca.SX) -> _Measured:
    """Step 1: pick p_1, p_2, v_p and x_p out of the measurement vector by label."""
    return _Measured(
        p1=y[plant.output_index("chamber_pressure_1")],
        p2=y[plant.output_index("chamber_pressure_2")],
        v_p=y[plant.output_index("piston_velocity")],
        x_p=y[plant.output_index("suspension_deflection")],
    )


def _mid_period_velocity(v_p: ca.SX, v_prev: ca.SX, predict: bool) -> ca.SX:
    """Piston velocity at which step 4 balances the displaced flow (m/s).

    The spool commanded now reaches x_v,req at the end of this period and acts
    over the next one, so the flow the piston displaces is taken at the middle
    of the next period, t_k + 1.5 T, extrapolated from the last two samples.
    """
    return v_p + 1.5 * (v_p - v_prev) if predict else v_p


def _pressure_band(a: ActuatorParams, pressure_margin: float) -> tuple[float, float]:
    """``[p_lo, p_hi] = [p_o + m, p_s - m]``, ``m = pressure_margin (p_s - p_o)`` (Pa)."""
    ps, po = a.supply_pressure, a.return_pressure
    return po + pressure_margin * (ps - po), ps - pressure_margin * (ps - po)


def _pressure_force_demand(
    a: ActuatorParams, f_d: ca.SX, v_p: ca.SX, f0: float, p_lo: float, p_hi: float
) -> tuple[ca.SX, ca.SX]:
    """Step 2: demand on the pressure force ``F_p,d = F_d + B_p v_p + F_0``, clipped.

    Returns the demand clipped to the envelope ``[A1 p_lo - A2 p_hi, A1 p_hi -
    A2 p_lo]`` of the pressure band (N) and the flag that the clip was active.
    """
    a1, a2 = a.piston_area, a.annulus_area
    fp_hi, fp_lo = a1 * p_hi - a2 * p_lo, a1 * p_lo - a2 * p_hi
    fp_d_raw = f_d + a.viscous_friction * v_p + f0
    fp_d = ca.fmin(ca.fmax(fp_d_raw, fp_lo), fp_hi)
    return fp_d, ca.fabs(fp_d - fp_d_raw) > 1e-9 * fp_hi


def _force_change(
    fp_d: ca.SX, fp: ca.SX, fp_prev: ca.SX, *, k_p: float, period: float, feedforward: bool
) -> ca.SX:
    """Step 3: pressure-force change over the period, the exact discretisation of (27) (N).

    ``(1 - exp(-k_p T)) (F_p,d - F_p)``, plus the feedforward ``dF_d T =
    F_p,d - F_p,d,prev`` from the loop's own state.
    """
    d_force = (1.0 - math.exp(-k_p * period)) * (fp_d - fp)
    if feedforward:
        d_force = d_force + (fp_d - fp_prev)
    return d_force


class _Chambers(NamedTuple):
    """Chamber quantities at the measured piston position (symbolic)."""

    vol1: ca.SX  # chamber volumes (m^3), floored at the stroke ends
    vol2: ca.SX
    c1: ca.SX  # c_i = beta_e A_i / V_i (N/m^3 = Pa/m)
    c2: ca.SX
    leak_i: ca.SX  # internal leakage C_a (p_1 - p_2) (m^3/s)


def _chambers(a: ActuatorParams, m: _Measured) -> _Chambers:
    """Volumes, force-rate coefficients c_i and internal leakage at the measured state."""
    a1, a2 = a.piston_area, a.annulus_area
    v1_end, v2_end = a.chamber_end_volumes()
    vol1 = ca.fmax(a.chamber_volume_1 + a1 * m.x_p, v1_end)
    vol2 = ca.fmax(a.chamber_volume_2 - a2 * m.x_p, v2_end)
    return _Chambers(
        vol1=vol1,
        vol2=vol2,
        c1=a.bulk_modulus * a1 / vol1,
        c2=a.bulk_modulus * a2 / vol2,
        leak_i=a.internal_leakage * (m.p1 - m.p2),
    )


def _flow_requirement(
    a: ActuatorParams, ch: _Chambers, m: _Measured, d_force: ca.SX, v_mid: ca.SX,
    period: float,
) -> ca.SX:
    """Step 4: the weighted valve flow ``c_1 q_1 + c_2 q_2`` that gives ``d_force`` (N/s).

    From ``dF_p/dt = c_1 q_1 + c_2 q_2 - (c_1 A1 + c_2 A2) v_p - leakage terms``
    at the predicted piston velocity.
    """
    a1, a2 = a.piston_area, a.annulus_area
    return (
        d_force / period
        + (ch.c1 * a1 + ch.c2 * a2) * v_mid
        + ch.c1 * (ch.leak_i + a.external_leakage * m.p1)
        + ch.c2 * (ch.leak_i - a.external_leakage * m.p2)
    )


class _Roots(NamedTuple):
    """Orifice roots of the four lands at the measured pressures (sqrt(Pa))."""

    s1p: ca.SX  # supply -> 1 (x_v > 0)
    s1n: ca.SX  # 1 -> return (x_v < 0)
    s2p: ca.SX  # 2 -> return (x_v > 0)
    s2n: ca.SX  # supply -> 2 (x_v < 0)


def _orifice_roots(a: ActuatorParams, m: _Measured) -> _Roots:
    """Step 4: the plant's orifice roots, floored at a tenth of the laminar root so G > 0."""
    ps, po = a.supply_pressure, a.return_pressure
    dpt = a.orifice_transition_pressure
    root_floor = 0.1 * math.sqrt(dpt)

    def root(dp: ca.SX) -> ca.SX:
        return ca.fmax(signed_sqrt(dp, dpt), root_floor)

    s1p, s1n = root(ps - m.p1), root(m.p1 - po)
    s2p, s2n = root(m.p2 - po), root(ps - m.p2)
    return _Roots(s1p=s1p, s1n=s1n, s2p=s2p, s2n=s2n)


def spool_inversion(a: ActuatorParams) -> Callable[[ca.SX, ca.SX, ca.SX], ca.SX]:
    """Step 4: the spool that passes a target flow ``K (r(x) g+ - r(-x) g-)``.

    ``r`` is the plant's underlap ramp (``smooth_ramp`` of half-width ``w``),
    so its null flows are included. The map is monotone in ``x`` and linear
    outside the underlap, where its inverse is closed: ``x = Q/(K g+)`` for
    ``Q >= K w g+`` and ``x = Q/(K g-)`` for ``Q <= -K w g-``. Inside it, with
    ``s = x/w``, the flow is the quartic ``K w (s (g+ + g-)/2 + (g+ - g-) E(s))``,
    ``E(s) = 3/16 + 3/8 s^2 - 1/16 s^4`` (the ramp's even part), solved by
    :data:`_NEWTON_STEPS` Newton steps on the polynomial, each kept in ``[-1, 1]``
    and started from the linear guess ``Q/(K g)``. Its slope is at least
    ``K min(g+, g-) > 0``. The result is bounded by :data:`_SPOOL_GUARD` spool
    travels against a vanishing gain.

    Parameters
    ----------
    a : ActuatorParams
        The actuator whose valve flow constant ``K`` and underlap ``w`` are inverted.

    Returns
    -------
    callable
        ``invert(target, g_pos, g_neg) -> x_v`` on CasADi expressions or numbers:
        the target weighted flow (the unit of ``K g``), the positive gains ``g+``,
        ``g-`` of the two spool directions, the spool position (m).
    """
    k_v = a.valve_flow_constant
    lap = a.spool_underlap
    x_guard = _SPOOL_GUARD * a.spool_travel

    def invert(target: ca.SX, g_pos: ca.SX, g_neg: ca.SX) -> ca.SX:
        x_pos, x_neg = target / (k_v * g_pos), target / (k_v * g_neg)
        x_lin = ca.if_else(target >= 0, x_pos, x_neg)
        if lap <= 0.0:  # the ideal critically lapped valve: two linear branches
            return ca.fmin(ca.fmax(x_lin, -x_guard), x_guard)
        mean, diff = 0.5 * (g_pos + g_neg), g_pos - g_neg
        tau = target / (k_v * lap)
        s = x_lin / lap
        for _ in range(_NEWTON_STEPS):
            s = ca.fmin(ca.fmax(s, -1.0), 1.0)
            s2 = s * s
            resid = mean * s + diff * (3.0 / 16.0 + s2 * (3.0 / 8.0 - s2 / 16.0)) - tau
            s = s - resid / (mean + diff * s * (0.75 - 0.25 * s2))
        x = ca.if_else(x_pos >= lap, x_pos, ca.if_else(x_neg <= -lap, x_neg, lap * s))
        return ca.fmin(ca.fmax(x, -x_guard), x_guard)

    return invert


def _pressure_guard(
    a: ActuatorParams,
    invert: Callable[[ca.SX, ca.SX, ca.SX], ca.SX],
    ch: _Chambers,
    roots: _Roots,
    m: _Measured,
    v_mid: ca.SX,
    p_lo: float,
    p_hi: float,
    period: float,
) -> tuple[ca.SX, ca.SX]:
    """Step 6: spool bounds ``[x_lo, x_hi]`` (m) that keep both chambers in the band.

    Each chamber may approach ``[p_lo, p_hi]`` no faster than ``exp(-t / tau_g)``,
    ``tau_g`` = :data:`_GUARD_PERIODS` periods (and is pushed back if beyond); the
    chamber equations (17)-(18) turn that into bounds on ``q_1`` and ``q_2``, both
    increasing in the spool, and so into spool bounds. Where they conflict both
    become their midpoint.
    """
    tau_g = _GUARD_PERIODS * period
    base1 = a.piston_area * v_mid + ch.leak_i + a.external_leakage * m.p1  # q1 with dp1 = 0
    base2 = a.annulus_area * v_mid + ch.leak_i - a.external_leakage * m.p2  # q2 with dp2 = 0
    q1_min = base1 + ch.vol1 / a.bulk_modulus * (p_lo - m.p1) / tau_g
    q1_max = base1 + ch.vol1 / a.bulk_modulus * (p_hi - m.p1) / tau_g
    q2_max = base2 - ch.vol2 / a.bulk_modulus * (p_lo - m.p2) / tau_g
    q2_min = base2 - ch.vol2 / a.bulk_modulus * (p_hi - m.p2) / tau_g
    x_lo = ca.fmax(invert(q1_min, roots.s1p, roots.s1n), invert(q2_min, roots.s2p, roots.s2n))
    x_hi = ca.fmin(invert(q1_max, roots.s1p, roots.s1n), invert(q2_max, roots.s2p, roots.s2n))
    conflict = x_lo > x_hi
    mid = 0.5 * (x_lo + x_hi)
    return ca.if_else(conflict, mid, x_lo), ca.if_else(conflict, mid, x_hi)


def _valve_lag_command(
    a: ActuatorParams, xv_req: ca.SX, xv_model: ca.SX, period: float, *, compensate: bool
) -> tuple[ca.SX, ca.SX, ca.SX]:
    """Step 5: spool command that brings the modelled spool to ``x_v,req`` in one period.

    ``(x_v,req - a x_v,model)/(1 - a)``, ``a = exp(-T/tau_v)`` (or ``x_v,req`` without
    compensation), clipped to ``+/-x_v,max``. Returns the clipped command, the
    unclipped one and the spool model's next state (m).
    """
    lag = math.exp(-period / a.valve_time_constant)
    u_raw = (xv_req - lag * xv_model) / (1.0 - lag) if compensate else xv_req
    x_max = a.spool_travel
    u = ca.fmin(ca.fmax(u_raw, -x_max), x_max)
    return u, u_raw, lag * xv_model + (1.0 - lag) * u


def _saturation_flag(
    u_raw: ca.SX, x_max: float, demand_clipped: ca.SX, pressure_limited: ca.SX
) -> ca.SX:
    """``saturated [-]``: 1 when the spool command, the force demand or a pressure bound clips."""
    hit = ca.logic_or(ca.logic_or(ca.fabs(u_raw) >= x_max, demand_clipped), pressure_limited)
    return ca.if_else(hit, 1.0, 0.0)
