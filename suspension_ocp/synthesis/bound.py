"""The optimal bound: the best force history for one road record, with full preview.

A non-causal optimal control problem (CasADi ``Opti`` + IPOPT) on the ideal-force
quarter car: given the whole road in advance, choose the actuator force at every
controller sample to minimise the paper's combined objective, the mean of the
squared body acceleration, suspension deflection and dynamic tire load, each
normalised by the passive suspension's RMS on the same record, subject to the
actuator's incremental authority, the +/-110 mm travel and (optionally) the tire
staying on the road. No causal controller with the same actuator, sampled at the
same period, can score lower on that record: the bound tells how far a design is
from the best possible.

The plant is the linearised quarter car discretised exactly for a force held over
each period and a road that is linear in time over it (the simulator's road), so
the optimum is evaluated on the simulator's own sampling grid.
"""

from __future__ import annotations

import dataclasses
import math
import time as _time
from typing import Any

import casadi as ca
import numpy as np

from ..exceptions import SynthesisError
from ..metrics import rms
from ..models.linear import LinearSystem
from ..params import VehicleParams
from ..validation import check_number

__all__ = ["OptimalBound", "optimal_bound", "bound_objective", "BOUND_SIGNALS"]

BOUND_SIGNALS = ("body_accel", "suspension_deflection", "dynamic_tire_load")
"""The three indicators of the objective (Table 5)."""


@dataclasses.dataclass(frozen=True)
class OptimalBound:
    """Result of :func:`optimal_bound`.

    Attributes
    ----------
    time : ndarray
        Sample instants (s).
    force : ndarray
        Optimal force held over each period (N).
    states : ndarray, shape (N, 4)
        Quarter-car state at each sample.
    signals : dict
        The three indicators at each sample (SI units).
    objective : float
        The normalised objective (:func:`bound_objective`); passive scores 1.
    rms : dict
        RMS of each indicator and of the force.
    normalisers : dict
        The passive RMS values used to normalise.
    solve_time : float
        Wall time of IPOPT (s).
    status : str
        IPOPT's return status.
    """

    time: np.ndarray
    force: np.ndarray
    states: np.ndarray
    signals: dict[str, np.ndarray]
    objective: float
    rms: dict[str, float]
    normalisers: dict[str, float]
    solve_time: float
    status: str


def bound_objective(signals: dict[str, Any], normalisers: dict[str, float]) -> float:
    """Mean over the three indicators of ``mean(signal^2) / normaliser^2``.

    The same number for the optimum and for any simulated design, so they can be
    compared: a design's score is ``bound_objective`` of its sampled outputs.

    Parameters
    ----------
    signals : dict of str to array_like
        Samples of each of :data:`BOUND_SIGNALS` (m/s^2, m, N) on a uniform grid;
        other keys are ignored.
    normalisers : dict of str to float
        The RMS of each of :data:`BOUND_SIGNALS` that scores 1, in the signal's
        unit (the passive suspension's in :func:`optimal_bound`).

    Returns
    -------
    float
        The objective (-); 1 for a design with the normalisers' RMS values.
    """
    return float(np.mean([np.mean(np.asarray(signals[k]) ** 2) / normalisers[k] ** 2
                          for k in BOUND_SIGNALS]))


def _discretise(lin: LinearSystem, period: float):
    """Exact discretisation for a held force and a road velocity held over a period."""
    i_v = lin.disturbance_index("road_velocity")
    d = lin.discretize(period)
    return d.A, d.B[:, 0], d.E[:, i_v], i_v


def optimal_bound(
    lin: LinearSystem,
    road: Any,
    *,
    period: float = 1e-3,
    duration: float | None = None,
    vehicle: VehicleParams | None = None,
    force_limit: float = 86e3,
    keep_contact: bool = True,
    normalisers: dict[str, float] | None = None,
    max_iter: int = 200,
) -> OptimalBound:
    """Solve the full-preview optimal control problem on one road record.

    Parameters
    ----------
    lin : LinearSystem
        The ideal-force quarter car, linearised (``quarter_car(v).linearize()``).
    road : RoadProfile
        The record (``.time`` s, ``.height`` m).
    period : float
        Control period (s): the force is held over it. Use the designs' period
        for a fair comparison (1 ms on the ideal-force car).
    duration : float, optional
        Length of the record used (s); default the whole road.
    vehicle : VehicleParams, optional
        For the travel limit and the static wheel load (default Table 4).
    force_limit : float
        Incremental force authority either way (N).
    keep_contact : bool
        Constrain the dynamic tire load below the static wheel load.
    normalisers : dict, optional
        RMS values the objective divides by; default the passive suspension's on
        this record (so passive scores 1).
    max_iter : int
        IPOPT iteration limit (the problem is a convex QP: a few tens suffice).

    Returns
    -------
    OptimalBound
    """
    vehicle = VehicleParams.paper() if vehicle is None else vehicle
    period = check_number("period", period, "s", error=SynthesisError)
    force_limit = check_number("force_limit", force_limit, "N", error=SynthesisError)
    t_road, z_road = np.asarray(road.time, float), np.asarray(road.height, float)
    duration = float(t_road[-1]) if duration is None else check_number(
        "duration", duration, "s", error=SynthesisError)
    n = int(math.floor(duration / period + 1e-9))
    if n < 2:
        raise SynthesisError(f"duration {duration} s holds fewer than 2 periods of {period} s")
    t = np.arange(n + 1) * period
    z = np.interp(t, t_road, z_road)
    v = np.diff(z) / period
    Ad, bu, bv, i_v = _discretise(lin, period)
    rows = {k: lin.output_index(k) for k in BOUND_SIGNALS}
    C = {k: lin.C[i] for k, i in rows.items()}
    D = {k: lin.D[i, 0] for k, i in rows.items()}
    Fv = {k: lin.F[i, i_v] for k, i in rows.items()}

    # Passive response on the same grid, for the normalisers.
    x = np.zeros(lin.n_states)
    passive = {k: np.empty(n) for k in BOUND_SIGNALS}
    for k in range(n):
        for name in BOUND_SIGNALS:
            passive[name][k] = C[name] @ x + Fv[name] * v[k]
        x = Ad @ x + bv * v[k]
    if normalisers is None:
        normalisers = {k: rms(passive[k]) for k in BOUND_SIGNALS}

    # Scale force (kN) and states (the passive RMS of each) for IPOPT.
    opti = ca.Opti()
    X = opti.variable(lin.n_states, n + 1)
    U = opti.variable(1, n)
    f_scale = 1e4
    opti.subject_to(X[:, 0] == 0)
    Ad_dm, bu_dm, bv_dm = ca.DM(Ad), ca.DM(bu), ca.DM(bv)
    opti.subject_to(X[:, 1:] == ca.mtimes(Ad_dm, X[:, :-1]) + ca.mtimes(bu_dm, U) * f_scale
                    + ca.mtimes(bv_dm, ca.DM(v).T))
    sig = {}
    for name in BOUND_SIGNALS:
        sig[name] = (ca.mtimes(ca.DM(C[name]).T, X[:, :-1]) + D[name] * f_scale * U
                     + Fv[name] * ca.DM(v).T)
    cost = sum(ca.sumsqr(sig[k]) / (n * normalisers[k] ** 2) for k in BOUND_SIGNALS) / 3
    opti.minimize(cost)
    opti.subject_to(opti.bounded(-force_limit / f_scale, U, force_limit / f_scale))
    i_d = lin.state_index("suspension_deflection")
    opti.subject_to(opti.bounded(-vehicle.travel_limit, X[i_d, :], vehicle.travel_limit))
    if keep_contact:
        opti.subject_to(sig["dynamic_tire_load"] <= vehicle.static_wheel_load)
    opti.solver("ipopt", {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"},
                {"max_iter": max_iter, "tol": 1e-10})
    t0 = _time.perf_counter()
    try:
        sol = opti.solve()
    except RuntimeError as exc:
        raise SynthesisError(
            f"the optimal-bound problem did not solve ({opti.stats()['return_status']}): "
            f"{str(exc).splitlines()[-1][:200]}; with keep_contact=True a road can make it "
            "infeasible: try keep_contact=False"
        ) from None
    wall = _time.perf_counter() - t0
    force = np.array(sol.value(U)).ravel() * f_scale
    states = np.array(sol.value(X)).T[:n]
    signals = {k: np.array(sol.value(sig[k])).ravel() for k in BOUND_SIGNALS}
    out_rms = {k: rms(signals[k]) for k in BOUND_SIGNALS}
    out_rms["actuator_force"] = rms(force)
    return OptimalBound(
        time=t[:n], force=force, states=states, signals=signals,
        objective=bound_objective(signals, normalisers), rms=out_rms,
        normalisers=dict(normalisers), solve_time=wall,
        status=str(opti.stats()["return_status"]),
    )
