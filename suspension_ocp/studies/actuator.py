"""The hydraulic actuator on its own: force-step response, force-velocity envelope, limits.

Three library calls behind ``suspension-ocp actuator``:

* :func:`force_step_response` runs the inner force loop (27)-(29) of
  :func:`~suspension_ocp.control.force_loop.force_loop` on the hydraulic quarter car
  on a flat road while an outer block demands a step of the incremental force
  ``F_d`` at :data:`STEP_TIME`. The loop's error law (27) with a constant demand is
  ``e(t) = e(0) exp(-k_p t)``, so the force should rise as ``F_d (1 - exp(-k_p t))``.
* :func:`force_velocity_envelope` gives the steady-state force the cylinder can hold
  at each piston velocity with the spool fully open either way.
* :func:`report_text` formats :func:`~suspension_ocp.models.coupled.actuator_report`
  as a table.

Force-velocity envelope: method
-------------------------------
A steady-state solve of the model's own chamber equations: the two-chamber
continuity (17)-(18) of :func:`~suspension_ocp.models.hydraulic.hydraulic_expressions`
(orifice law (11)-(12) with its laminar core, leakage, relief and make-up check
valves) at mid-stroke, the spool held at ``+x_v,max`` (push) or ``-x_v,max`` (pull)
and the piston moving at constant ``v_p``, solved for ``dp_1 = dp_2 = 0``. Each
chamber's net inflow is strictly decreasing in its own pressure, so each has one
root, found by bisection on a bracket; the chambers couple only through the
cross-piston leakage ``C_a (p_1 - p_2)``, resolved by Gauss-Seidel sweeps (a
contraction: ``C_a`` is small against the port's ``dq/dp``). The force is the one
on the masses, ``A1 p_1 - A2 p_2 - B_p v_p``.

For the ideal orifice (no laminar core, no leakage, ``p_o = 0``, no friction) the
solve has the closed form (from (11)-(12) with ``q_1 = A1 v``, ``q_2 = A2 v``)::

    push (v >= 0):  F = A1 p_s (1 - (v / v_push)^2),   v_push^2 = (K x_v,max)^2 p_s / (A1^2 (1+n^3))
    pull (v <= 0):  |F| = A2 p_s (1 - (v / v_pull)^2), v_pull^2 = n v_push^2

with ``K = C_d w sqrt(2/rho)``: the force margin over the stall force falls with
the square of the velocity in the pumping direction. The solved envelope follows
it to within ``(A1 + A2) x`` the orifice transition pressure (the laminar core)
where a land's drop is below it, and to leakage accuracy elsewhere. Against the
pumping direction (the load drives the piston back) the chamber being compressed
rises above ``p_s`` until its relief valve opens, so the force exceeds the stall
force there.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

import casadi as ca
import numpy as np

from ..control.base import cascade, make_controller
from ..control.force_loop import force_loop
from ..exceptions import ParameterError
from ..models.coupled import actuator_report, hydraulic_quarter_car
from ..models.hydraulic.chamber import hydraulic_expressions, operating_point
from ..models.hydraulic.params import ActuatorParams
from ..params import VehicleParams
from ..road import flat_road
from ..sim.result import SimulationResult
from ..sim.simulate import simulate
from ..sim.steps import choose_step
from ..validation import check_number
from .designs import FORCE_LOOP_GAIN, FORCE_LOOP_PERIOD

__all__ = [
    "STEP_TIME",
    "FORCE_DEMAND",
    "force_step_response",
    "force_velocity_envelope",
    "ideal_envelope",
    "report_text",
]

STEP_TIME = 0.01
"""Time (s) at which :func:`force_step_response` steps the force demand."""

FORCE_DEMAND = "force_step.force_demand [N]"
"""Label of the stepped demand F_d in the step response's aux signals."""

_BISECTION_STEPS = 80
"""Halvings of each pressure bracket (a 50 MPa bracket ends below 1e-16 Pa)."""

_SWEEPS = 30
"""Most Gauss-Seidel sweeps over the two chambers (converges in 2-3 with the defaults)."""


_number = functools.partial(check_number, error=ParameterError)

def _step_demand(plant: Any, *, level: float, t_on: float, period: float) -> Any:
    """Outer block: a constant demand ``level`` (N) from ``t_on`` (s) on, zero before.

    Its one state is the sample clock ``t_k = k T``; the step is switched at the
    first sample with ``t_k >= t_on`` (half a period of slack against rounding).
    """
    clock = ca.SX.sym("clock", 1)
    y = ca.SX.sym("y", len(plant.output_names))
    demand = ca.if_else(clock[0] >= t_on - 0.5 * period, level, 0.0)
    return make_controller(
        "force_step",
        xc=clock,
        y=y,
        r=ca.SX.sym("r", 0),
        xc_next=clock + period,
        u=demand,
        x0=np.zeros(1),
        period=period,
        measurement_names=plant.output_names,
        command_names=("force_demand [N]",),
        state_names=("clock [s]",),
        settings={"level [N]": level, "step_time [s]": t_on},
        y_op=plant.y_eq,
    )


def force_step_response(
    *,
    vehicle: VehicleParams | None = None,
    actuator: ActuatorParams | None = None,
    k_p: float = 300.0,
    step: float = 30e3,
    duration: float = 0.1,
    period: float = FORCE_LOOP_PERIOD,
    dt: float | None = None,
    integrator: str = "auto",
) -> SimulationResult:
    """The force loop (27) tracking a step of the incremental force demand, flat road.

    An outer block demands ``F_d = 0`` until :data:`STEP_TIME` and ``F_d = step``
    after it; :func:`~suspension_ocp.control.force_loop.force_loop` (without the
    ``dF_d/dt`` feedforward, which for a step is an impulse) makes the cylinder's
    incremental force ``F = A1 p_1 - A2 p_2 - B_p v_p - F_0`` follow it. By (27)
    the ideal response is ``F(t) = step (1 - exp(-k_p (t - STEP_TIME)))``: the
    63 % rise time is ``1 / k_p``. The loop runs every ``period`` (the designs'
    :data:`~suspension_ocp.studies.designs.FORCE_LOOP_PERIOD` by default); the
    plant step is, unless given, the one
    :func:`~suspension_ocp.sim.steps.choose_step` finds for the force loop on
    this plant.

    Parameters
    ----------
    vehicle : VehicleParams, optional
        Default :meth:`VehicleParams.paper` (Table 4).
    actuator : ActuatorParams, optional
        Default :meth:`ActuatorParams.paper`.
    k_p : float
        Force-error gain of (27) (1/s), > 0, with ``k_p T <= 1``.
    step : float
        Demanded force increment (N) about the static force F_0; positive pushes
        body and wheel apart. Inside the authority (about +87/-86 kN with the
        defaults) the response is first order; beyond it the loop saturates.
    duration : float
        Simulated time (s), longer than :data:`STEP_TIME`.
    period : float
        Sampling period of the force loop (s).
    dt : float, optional
        Plant step (s), dividing ``period``; default chosen by
        :func:`~suspension_ocp.sim.steps.choose_step`.
    integrator : str
        Plant integrator (:data:`~suspension_ocp.sim.integrators.INTEGRATORS`).

    Returns
    -------
    SimulationResult
        The demand is the aux signal :data:`FORCE_DEMAND`, the force the output
        ``actuator_force [N]``; ``metadata["force_step"]`` holds ``k_p``, ``step``
        and ``step_time``.

    Raises
    ------
    ParameterError
        For a non-finite ``step`` or a ``duration`` not beyond :data:`STEP_TIME`.
    ControllerError
        For a bad ``k_p`` (see :func:`~suspension_ocp.control.force_loop.force_loop`).
    """
    step = _number("step", step, "N", minimum=None)
    duration = _number("duration", duration, "s")
    if duration <= 2 * STEP_TIME:
        raise ParameterError(
            f"duration must be > {2 * STEP_TIME:g} s (the step comes at {STEP_TIME:g} s); "
            f"got {duration:g} s"
        )
    plant = hydraulic_quarter_car(vehicle, actuator)
    inner = force_loop(plant, k_p=k_p, period=period, feedforward=False)
    if dt is None:
        dt = choose_step(plant, inner, integrator=integrator).dt
    outer = _step_demand(plant, level=step, t_on=STEP_TIME, period=period)
    controller = cascade(outer, inner, name="force_step_loop")
    # No duration= : the run ends at the last whole period within the road, which
    # ends at the last multiple of dt <= duration, i.e. the last whole period <= duration.
    result = simulate(plant, controller, flat_road(duration, dt), dt=dt, integrator=integrator)
    meta = dict(result.metadata)
    meta["label"] = f"force loop, k_p = {k_p:g} 1/s"
    meta["force_step"] = {"k_p": float(k_p), "step": step, "step_time": STEP_TIME}
    return dataclasses.replace(result, metadata=meta)


def _check_velocities(velocities: Any) -> np.ndarray:
    try:
        v = np.array(velocities, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(
            f"velocities must be a 1-D array of piston velocities (m/s); got {velocities!r}"
        ) from None
    if v.ndim == 0:
        v = v.reshape(1)
    if v.ndim != 1 or v.size == 0 or not np.all(np.isfinite(v)):
        raise ParameterError(
            "velocities must be a non-empty 1-D array of finite piston velocities (m/s); "
            f"got shape {v.shape}"
        )
    return v


def _flow_rates(actuator: ActuatorParams, n: int) -> ca.Function:
    v, xv, p1, p2 = (ca.SX.sym(s) for s in ("v", "xv", "p1", "p2"))
    ex = hydraulic_expressions(actuator, 0.0, v, xv, p1, p2, xv, static_force=0.0)
    fun = ca.Function("rates", [v, xv, p1, p2],
                      [ex.pressure_rate_1, ex.pressure_rate_2, ex.force])
    return fun.map(n)


def _bisect(rate: Any, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Root of a decreasing function, vectorised; ``rate(lo) >= 0 >= rate(hi)``."""
    for _ in range(_BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        pos = rate(mid) > 0.0
        lo = np.where(pos, mid, lo)
        hi = np.where(pos, hi, mid)
    return 0.5 * (lo + hi)


def _bracket(rate: Any, center: float, span: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = np.full(n, center - span), np.full(n, center + span)
    for _ in range(40):
        bad_lo, bad_hi = rate(lo) < 0.0, rate(hi) > 0.0
        if not (bad_lo.any() or bad_hi.any()):
            return lo, hi
        lo = np.where(bad_lo, center - 2 * (center - lo), lo)
        hi = np.where(bad_hi, center + 2 * (hi - center), hi)
    raise ParameterError(
        "force_velocity_envelope: no steady chamber pressure found (the relief and "
        "make-up conductances cannot pass the piston flow); check check_valve_conductance"
    )


def _steady_pressures(rates: ca.Function, a: ActuatorParams, v: np.ndarray,
                      xv: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = v.size
    xvs = np.full(n, xv)
    span = a.supply_pressure - a.return_pressure
    center = 0.5 * (a.supply_pressure + a.return_pressure)

    def r1(p1: np.ndarray, p2: np.ndarray) -> np.ndarray:
        return np.array(rates(v, xvs, p1, p2)[0]).ravel()

    def r2(p1: np.ndarray, p2: np.ndarray) -> np.ndarray:
        return np.array(rates(v, xvs, p1, p2)[1]).ravel()

    # Start from the stall pressures of the open lands (supply side at p_s).
    p1 = np.full(n, a.supply_pressure if xv > 0 else a.return_pressure)
    p2 = np.full(n, a.return_pressure if xv > 0 else a.supply_pressure)
    for _ in range(_SWEEPS):
        f1 = lambda p, p2=p2: r1(p, p2)  # noqa: E731
        p1_new = _bisect(f1, *_bracket(f1, center, span, n))
        f2 = lambda p, p1=p1_new: r2(p1, p)  # noqa: E731
        p2_new = _bisect(f2, *_bracket(f2, center, span, n))
        change = max(np.max(np.abs(p1_new - p1)), np.max(np.abs(p2_new - p2)))
        p1, p2 = p1_new, p2_new
        if change <= 1e-6 * span:
            break
    force = np.array(rates(v, xvs, p1, p2)[2]).ravel()
    return p1, p2, force


def ideal_envelope(actuator: ActuatorParams | None = None) -> dict[str, float]:
    """Closed-form stall forces and no-load velocities of the ideal orifice (p_o = 0).

    Parameters
    ----------
    actuator : ActuatorParams, optional
        Defaults to :meth:`ActuatorParams.paper`.

    Returns
    -------
    dict
        ``stall_push_force [N]`` A1 p_s, ``stall_pull_force [N]`` A2 p_s,
        ``no_load_velocity_push [m/s]`` ``K x_v,max sqrt(p_s/(A1^2 (1+n^3)))`` and
        ``no_load_velocity_pull [m/s]`` ``K x_v,max sqrt(n p_s/(A1^2 (1+n^3)))``
        (see the module docstring; p_o is taken as 0 whatever its value).
    """
    a = ActuatorParams.paper() if actuator is None else actuator
    kx = a.valve_flow_constant * a.spool_travel
    n, ps, a1 = a.area_ratio, a.supply_pressure, a.piston_area
    return {
        "stall_push_force [N]": a1 * ps,
        "stall_pull_force [N]": a.annulus_area * ps,
        "no_load_velocity_push [m/s]": kx * math.sqrt(ps / (a1**2 * (1 + n**3))),
        "no_load_velocity_pull [m/s]": kx * math.sqrt(n * ps / (a1**2 * (1 + n**3))),
    }


def force_velocity_envelope(
    actuator: ActuatorParams | None = None,
    *,
    velocities: Any,
    vehicle: VehicleParams | None = None,
) -> dict[str, Any]:
    """Steady-state maximum push and pull force at each piston velocity, full spool.

    A steady-state solve of the model's chamber equations (method in the module
    docstring), the spool at ``+x_v,max`` for push and ``-x_v,max`` for pull, at
    mid-stroke.

    Parameters
    ----------
    actuator : ActuatorParams, optional
        Default :meth:`ActuatorParams.paper`.
    velocities : array_like
        Piston velocities ``v_p = dz_s - dz_u`` (m/s, extension positive). Push
        pumps in extension (``v_p > 0``), pull in retraction (``v_p < 0``).
    vehicle : VehicleParams, optional
        Fixes the static force F_0 = share m_s g the increments are taken about;
        default Table 4.

    Returns
    -------
    dict
        ``velocity [m/s]``; total forces on the masses ``push_force [N]``
        (``A1 p_1 - A2 p_2 - B_p v_p`` with the spool at +x_v,max) and
        ``pull_force [N]`` (its magnitude with the spool at -x_v,max), and the
        increments about F_0, ``push_authority [N]`` = push - F_0 and
        ``pull_authority [N]`` = pull + F_0; the chamber pressures
        ``push_pressure_1 [Pa]``, ``push_pressure_2 [Pa]``, ``pull_pressure_1 [Pa]``,
        ``pull_pressure_2 [Pa]``; ``static_force [N]``; the closed forms of
        :func:`ideal_envelope`; and ``method`` (str).

    Raises
    ------
    ParameterError
        For velocities that are not a non-empty 1-D finite array.
    """
    a = ActuatorParams.paper() if actuator is None else actuator
    vehicle = VehicleParams.paper() if vehicle is None else vehicle
    v = _check_velocities(velocities)
    f0 = operating_point(vehicle, a).static_force
    rates = _flow_rates(a, v.size)
    p1_push, p2_push, f_push = _steady_pressures(rates, a, v, a.spool_travel)
    p1_pull, p2_pull, f_pull = _steady_pressures(rates, a, v, -a.spool_travel)
    pull = -f_pull
    return {
        "velocity [m/s]": v,
        "push_force [N]": f_push,
        "pull_force [N]": pull,
        "push_authority [N]": f_push - f0,
        "pull_authority [N]": pull + f0,
        "push_pressure_1 [Pa]": p1_push,
        "push_pressure_2 [Pa]": p2_push,
        "pull_pressure_1 [Pa]": p1_pull,
        "pull_pressure_2 [Pa]": p2_pull,
        "static_force [N]": f0,
        **ideal_envelope(a),
        "method": "steady-state solve of the two-chamber continuity (17)-(18) at "
                  "mid-stroke, spool at +/-x_v,max, constant piston velocity",
    }


_REPORT_ROWS = (
    ("max_push_force", "max_push_force [N]", "N", "max push, total: A1 p_s - A2 p_o"),
    ("max_pull_force", "max_pull_force [N]", "N", "max pull, total: A2 p_s - A1 p_o"),
    ("static_force", "static_force [N]", "N", "static force F_0 = share m_s g"),
    ("push_authority", "push_authority [N]", "N", "max push, increment about F_0"),
    ("pull_authority", "pull_authority [N]", "N", "max pull, increment about F_0"),
    ("static_load_pressure", "static_load_pressure [Pa]", "Pa",
     "static load pressure p_L0 = F_0 / A1"),
    ("max_velocity", "max_velocity [m/s]", "m/s", "max velocity, full spool, rated drop"),
    ("rated_pressure_drop", "rated_pressure_drop [Pa]", "Pa", "rated drop per land"),
    ("hydraulic_stiffness", "hydraulic_stiffness [N/m]", "N/m",
     "oil spring beta_e (A1^2/V_a + A2^2/V_b), mid-stroke"),
    ("hydraulic_natural_frequency", "hydraulic_natural_frequency [Hz]", "Hz",
     "hydraulic natural frequency, mid-stroke"),
    ("coupled_hydraulic_mode", "coupled_hydraulic_mode [Hz]", "Hz",
     "hydraulic mode of the coupled plant"),
    ("fastest_mode_stress", "fastest_mode_stress [1/s]", "1/s",
     "stiffest mode, check valves open (stiffness_survey)"),
    ("force_loop_period", "force_loop_period [s]", "s", "force-loop period of the designs"),
    ("plant_step", "plant_step [s]", "s",
     "plant step chosen for the force loop (ROS2, convergence check)"),
)


def report_text(
    vehicle: VehicleParams | None = None, actuator: ActuatorParams | None = None
) -> str:
    """The actuator's limits as a plain-text table (one quantity a line, SI units).

    Each row is ``key value unit description``, with the values of
    :func:`~suspension_ocp.models.coupled.actuator_report`: the total push and pull
    limits and the authority about the operating point, the velocity at full
    spool and the rated drop, the hydraulic natural frequency at mid-stroke, the
    stiffest mode, the designs' force-loop period and the plant step
    :func:`~suspension_ocp.sim.steps.choose_step` finds for the force loop
    (``k_p`` = :data:`~suspension_ocp.studies.designs.FORCE_LOOP_GAIN`, zero
    demand) on this vehicle and actuator.

    Parameters
    ----------
    vehicle : VehicleParams, optional
        Default Table 4.
    actuator : ActuatorParams, optional
        Default :meth:`ActuatorParams.paper`.
    """
    vehicle = VehicleParams.paper() if vehicle is None else vehicle
    actuator = ActuatorParams.paper() if actuator is None else actuator
    rep = actuator_report(vehicle, actuator)
    plant = hydraulic_quarter_car(vehicle, actuator)
    loop = force_loop(plant, k_p=FORCE_LOOP_GAIN, period=FORCE_LOOP_PERIOD)
    rep["force_loop_period [s]"] = FORCE_LOOP_PERIOD
    rep["plant_step [s]"] = choose_step(plant, loop).dt
    lines = [
        "hydraulic actuator (valve-controlled asymmetric cylinder, paper section 2.3)",
        f"  {'quantity':<28} {'value':>12} {'unit':<4}  description",
    ]
    for key, field, unit, text in _REPORT_ROWS:
        lines.append(f"  {key:<28} {rep[field]:>12.6g} {unit:<4}  {text}")
    return "\n".join(lines)
