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
10 m/s the body-acceleration RMS is within 0.5 % of the passive quarter car's.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..exceptions import ControllerError
from ..models.hydraulic.chamber import operating_point
from ..models.hydraulic.params import ActuatorParams
from ..models.hydraulic.smoothing import signed_sqrt, smooth_ramp
from ..models.plant import Plant
from .base import Controller, check_period, make_controller

__all__ = ["force_loop", "FORCE_LOOP_AUX"]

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
    pressure_margin : float
        Chamber pressures are held in ``[p_o + m, p_s - m]`` with ``m`` this
        fraction of ``p_s - p_o``, in [0, 0.2); the force demand is clipped to
        the envelope these pressures allow.

    Returns
    -------
    Controller
        Reference ``force_demand [N]``, command the plant's spool command, aux
        :data:`FORCE_LOOP_AUX`, state ``[previous pressure-force demand (N),
        spool model (m)]``.
    """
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

    a = actuator
    f0 = operating_point(plant.params["vehicle"], a).static_force
    y = ca.SX.sym("y", len(plant.output_names))
    r = ca.SX.sym("r", 1)
    xc = ca.SX.sym("xc", 3)
    p1 = y[plant.output_index("chamber_pressure_1")]
    p2 = y[plant.output_index("chamber_pressure_2")]
    v_p = y[plant.output_index("piston_velocity")]
    x_p = y[plant.output_index("suspension_deflection")]
    f_d = r[0]
    fp_prev, xv_model, v_prev = xc[0], xc[1], xc[2]
    # The spool commanded now reaches x_v,req at the end of this period and acts over
    # the next one, so the flow the piston displaces is taken at the middle of the
    # next period, t_k + 1.5 T, extrapolated from the last two velocity samples.
    v_mid = v_p + 1.5 * (v_p - v_prev) if velocity_prediction else v_p

    ps, po = a.supply_pressure, a.return_pressure
    a1, a2 = a.piston_area, a.annulus_area
    p_lo = po + pressure_margin * (ps - po)
    p_hi = ps - pressure_margin * (ps - po)
    fp_hi, fp_lo = a1 * p_hi - a2 * p_lo, a1 * p_lo - a2 * p_hi
    fp_d_raw = f_d + a.viscous_friction * v_p + f0
    fp_d = ca.fmin(ca.fmax(fp_d_raw, fp_lo), fp_hi)
    demand_clipped = ca.fabs(fp_d - fp_d_raw) > 1e-9 * fp_hi

    fp = a1 * p1 - a2 * p2
    d_force = (1.0 - math.exp(-k_p * period)) * (fp_d - fp)
    if feedforward:
        d_force = d_force + (fp_d - fp_prev)

    v1_end, v2_end = a.chamber_end_volumes()
    vol1 = ca.fmax(a.chamber_volume_1 + a1 * x_p, v1_end)
    vol2 = ca.fmax(a.chamber_volume_2 - a2 * x_p, v2_end)
    c1 = a.bulk_modulus * a1 / vol1
    c2 = a.bulk_modulus * a2 / vol2
    leak_i = a.internal_leakage * (p1 - p2)
    need = (
        d_force / period
        + (c1 * a1 + c2 * a2) * v_mid
        + c1 * (leak_i + a.external_leakage * p1)
        + c2 * (leak_i - a.external_leakage * p2)
    )
    k_v = a.valve_flow_constant
    dpt = a.orifice_transition_pressure
    # Orifice roots as in the plant, floored so that G > 0 even beyond the limits.
    root_floor = 0.1 * math.sqrt(dpt)

    def root(dp: ca.SX) -> ca.SX:
        return ca.fmax(signed_sqrt(dp, dpt), root_floor)

    lap = a.spool_underlap
    # Every valve flow here has the form K (r(x) g+ - r(-x) g-) (r the underlap ramp
    # of the plant, so its null flows are included); it is monotone in x, exact
    # on the linear branches and inverted by Newton steps inside the underlap.
    xs, gp, gn = ca.SX.sym("xs"), ca.SX.sym("gp"), ca.SX.sym("gn")
    flow = k_v * (smooth_ramp(xs, lap) * gp - smooth_ramp(-xs, lap) * gn)
    phi = ca.Function("phi", [xs, gp, gn], [flow, ca.jacobian(flow, xs)])

    def invert(target: ca.SX, g_pos: ca.SX, g_neg: ca.SX) -> ca.SX:
        x = ca.if_else(target >= 0, target / (k_v * g_pos), target / (k_v * g_neg))
        for _ in range(_NEWTON_STEPS):
            val, slope = phi(x, g_pos, g_neg)
            x = x - (val - target) / slope
        return ca.fmin(ca.fmax(x, -_SPOOL_GUARD * a.spool_travel), _SPOOL_GUARD * a.spool_travel)

    # Force: c1 q1 + c2 q2 = K x G (the one spool sets both chamber flows).
    s1p, s1n = root(ps - p1), root(p1 - po)
    s2p, s2n = root(p2 - po), root(ps - p2)
    xv_force = invert(need, c1 * s1p + c2 * s2p, c1 * s1n + c2 * s2n)

    # Pressure limits: each chamber may approach [p_o + m, p_s - m] no faster than
    # exp(-t / tau_g) (and is pushed back if beyond); the chamber equations give
    # bounds on q1 (increasing in x) and q2 (increasing in x).
    tau_g = _GUARD_PERIODS * period
    base1 = a1 * v_mid + leak_i + a.external_leakage * p1  # q1 with dp1 = 0
    base2 = a2 * v_mid + leak_i - a.external_leakage * p2  # q2 with dp2 = 0
    q1_min = base1 + vol1 / a.bulk_modulus * (p_lo - p1) / tau_g
    q1_max = base1 + vol1 / a.bulk_modulus * (p_hi - p1) / tau_g
    q2_max = base2 - vol2 / a.bulk_modulus * (p_lo - p2) / tau_g
    q2_min = base2 - vol2 / a.bulk_modulus * (p_hi - p2) / tau_g
    x_lo = ca.fmax(invert(q1_min, s1p, s1n), invert(q2_min, s2p, s2n))
    x_hi = ca.fmin(invert(q1_max, s1p, s1n), invert(q2_max, s2p, s2n))
    conflict = x_lo > x_hi
    mid = 0.5 * (x_lo + x_hi)
    x_lo, x_hi = ca.if_else(conflict, mid, x_lo), ca.if_else(conflict, mid, x_hi)
    xv_req = ca.fmin(ca.fmax(xv_force, x_lo), x_hi)
    pressure_limited = ca.fabs(xv_req - xv_force) > 1e-12

    lag = math.exp(-period / a.valve_time_constant)
    if valve_lag_compensation:
        u_raw = (xv_req - lag * xv_model) / (1.0 - lag)
    else:
        u_raw = xv_req
    x_max = a.spool_travel
    u = ca.fmin(ca.fmax(u_raw, -x_max), x_max)
    xv_model_next = lag * xv_model + (1.0 - lag) * u
    hit = ca.logic_or(ca.logic_or(ca.fabs(u_raw) >= x_max, demand_clipped), pressure_limited)
    saturated = ca.if_else(hit, 1.0, 0.0)
    force = fp - a.viscous_friction * v_p - f0

    return make_controller(
        name,
        xc=xc,
        y=y,
        r=r,
        xc_next=ca.vertcat(fp_d, xv_model_next, v_p),
        u=u,
        aux=[saturated, f_d - force, force, fp_d - a.viscous_friction * v_p - f0, xv_req],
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
    )
