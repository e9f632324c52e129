"""Closed-loop simulation speed: the CasADi roll-out of ``simulate`` against scipy loops.

Run::

    .venv/bin/python benchmarks/simulation.py [--repeat 3] [--quick] [--no-fuzzy]

Every case runs the closed loop on the ISO 8608 class C road at 10 m/s
(``iso8608_road("C", speed=10.0, duration=10.0, dt=0.01, seed=2024)``):

* ``passive`` and ``lqr`` on the ideal-force quarter car (dt = controller
  period = 1 ms), ``lqr`` on the hydraulic plant (its ``Design.dt``, 0.1 ms,
  behind the force loop at 0.2 ms), and ``fpl`` on both when the design
  registry has it (otherwise a note is printed).

Each case is timed three ways, all with ``time.perf_counter`` in this process:

(a) ``simulate``: the first call (it builds the CasADi roll-out block), then
    the median of ``--repeat`` further calls;
(b) the same loop in plain Python + scipy (:func:`scipy_closed_loop`): one
    ``scipy.integrate.solve_ivp`` call (RK45, ``rtol = 1e-8``) per controller
    period. On the quarter car the right-hand side is hand-written numpy on the
    matrices of ``plant.linearize()`` (exact: the model is linear) and the
    passive and state-feedback laws are numpy too; on the hydraulic plant every
    right-hand-side evaluation calls the CasADi ``plant.dynamics`` Function and
    the controller (LQR + force loop) is its CasADi ``step`` called once per
    period, as a user without the roll-out would write it;
(c) for a controller whose name contains ``fpl``: (b) with the fuzzy gains of
    every sample computed by scikit-fuzzy's ``ControlSystemSimulation``
    (:func:`skfuzzy_fpl_controller`). scikit-fuzzy takes ~50 ms per sample, so
    (c) runs over 1 s of simulated time on the ideal-force car (1000 samples)
    and 0.01 s on the hydraulic plant (50 samples), and its wall time is
    extrapolated linearly to the full 10 s. The scipy loop (b) on the
    hydraulic plant runs over 1 s, extrapolated likewise. Extrapolated rows
    are marked ``*``; ``--quick`` shortens the windows (quarter car 1 s,
    hydraulic 0.1 s, scikit-fuzzy 0.05 s and 0.002 s) and makes one repeated
    call. Default run about 1.5-2 min on a quiet machine, ``--quick`` about 15 s.

The table reports the wall time, plant steps of ``dt`` per wall-clock second,
the ratio baseline / project (project: median of the repeated calls), and the
largest absolute difference of the body acceleration between the baseline and
``simulate`` at the controller samples: RK4 at a fixed step against an adaptive
``solve_ivp`` solve the same equations, so it must be small (and it is printed
next to the largest body acceleration for scale).

Figures, not a pass/fail test. BLAS/OpenMP threads are pinned to one before
numpy loads so that the figures are single-core figures.
"""

from __future__ import annotations

import os

os.environ["OMP_NUM_THREADS"] = "1"
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import datetime  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from collections.abc import Callable, Mapping, Sequence  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

from suspension_ocp.control.base import Controller  # noqa: E402
from suspension_ocp.exceptions import SimulationError  # noqa: E402
from suspension_ocp.models.plant import Plant  # noqa: E402

__all__ = [
    "BaselineRun",
    "road_segments",
    "linear_plant_functions",
    "casadi_plant_functions",
    "numpy_controller",
    "casadi_controller",
    "skfuzzy_fpl_controller",
    "scipy_closed_loop",
]

PlantRHS = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""``(x, u, w) -> xdot`` on numpy arrays, ``w = [z_r (m), dz_r (m/s)]``."""
PlantOutputs = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""``(x, u, w) -> y`` on numpy arrays, in ``plant.output_names`` order."""
ControlLaw = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
"""``(xc, y) -> (xc_next, u)``: one controller sample, numpy in and out."""


# --------------------------------------------------------------------------- baseline
@dataclasses.dataclass(frozen=True)
class BaselineRun:
    """Closed loop of :func:`scipy_closed_loop`, sampled at the controller samples.

    Attributes
    ----------
    time : ndarray, shape (n,)
        Sample times ``t_k = k T`` (s).
    states : ndarray, shape (n, n_x)
        Plant state ``x_k`` at each sample.
    outputs : ndarray, shape (n, n_y)
        ``outputs(x_k, u_k, w_k)``: the outputs under the command applied from
        ``t_k`` on (what ``simulate`` records at a period's first plant step).
    commands : ndarray, shape (n, n_u)
        ``u_k``, held over ``[t_k, t_k + T)``.
    wall_time : float
        Wall-clock time of the loop (s).
    rhs_evaluations : int
        Right-hand-side evaluations of all ``solve_ivp`` calls.
    """

    time: np.ndarray
    states: np.ndarray
    outputs: np.ndarray
    commands: np.ndarray
    wall_time: float
    rhs_evaluations: int


def road_segments(road: Any, dt: float, n_steps: int) -> tuple[np.ndarray, np.ndarray]:
    """The road as ``simulate`` sees it: heights on the plant grid and segment slopes.

    Returns ``z`` (n_steps + 1,) in m at ``t = j dt`` (linear interpolation of
    ``road.height``) and ``slope`` (n_steps,) in m/s, the road velocity over
    ``[j dt, (j+1) dt]``; between grid points the road is linear.
    """
    t_grid = np.arange(n_steps + 1) * dt
    z = np.interp(t_grid, np.asarray(road.time, float), np.asarray(road.height, float))
    return z, np.diff(z) / dt


def linear_plant_functions(plant: Plant) -> tuple[PlantRHS, PlantOutputs]:
    """Hand-written numpy ``dx = A dx + B du + E w``, ``y = y_eq + C dx + D du + F w``.

    Exact for a plant that is linear in ``(x, u, w)`` (the ideal-force quarter
    car, (2)); the matrices are ``plant.linearize()`` at the equilibrium.
    """
    lin = plant.linearize()
    A, B, E, C, D, F = (np.asarray(m, float) for m in (lin.A, lin.B, lin.E, lin.C, lin.D, lin.F))
    x_eq, u_eq = plant.x_eq, plant.u_eq
    y_eq = np.array(plant.outputs(x_eq, u_eq, np.zeros(E.shape[1])), float).ravel()

    def rhs(x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        return A @ (x - x_eq) + B @ (u - u_eq) + E @ w

    def outputs(x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        return y_eq + C @ (x - x_eq) + D @ (u - u_eq) + F @ w

    return rhs, outputs


def casadi_plant_functions(plant: Plant) -> tuple[PlantRHS, PlantOutputs]:
    """``plant.dynamics`` and ``plant.outputs`` called numerically, one call per evaluation."""
    f, g = plant.dynamics, plant.outputs

    def rhs(x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        return np.asarray(f(x, u, w), float).ravel()

    def outputs(x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        return np.asarray(g(x, u, w), float).ravel()

    return rhs, outputs


def numpy_controller(controller: Controller, plant: Plant) -> ControlLaw | None:
    """The passive and static state-feedback laws (32) in numpy, else ``None``.

    Passive: ``u = u_eq``. State feedback (``settings`` with ``K``,
    ``state_outputs``, ``force_limit``; no state): ``u = sat(-K (y_s - y_s,eq))``.
    """
    w0 = np.zeros(len(plant.disturbance_names))
    if controller.name == "passive" and controller.n_states == 0:
        u_eq = plant.u_eq.copy()
        empty = np.zeros(0)
        return lambda xc, y: (empty, u_eq)
    s = controller.settings
    if controller.n_states == 0 and {"K", "state_outputs", "force_limit"} <= set(s):
        K = np.atleast_2d(np.asarray(s["K"], float))
        idx = np.array([plant.output_index(n) for n in s["state_outputs"]])
        y_eq = np.array(plant.outputs(plant.x_eq, plant.u_eq, w0), float).ravel()[idx]
        limit = math.inf if s["force_limit"] is None else float(s["force_limit"])
        empty = np.zeros(0)

        def law(xc: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return empty, np.clip(-K @ (y[idx] - y_eq), -limit, limit)

        return law
    return None


def casadi_inner(block: Controller) -> Callable[..., tuple[np.ndarray, np.ndarray]]:
    """The inner block of a cascade, ``(xi, y, r) -> (xi_next, u)``, by ``block.step``.

    Parameters
    ----------
    block : Controller
        The inner block (``cascade(...).blocks[1]``).

    Returns
    -------
    callable
    """
    step = block.step

    def law(xi: np.ndarray, y: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xi_next, u, _ = step(xi, y, r)
        return np.asarray(xi_next, float).ravel(), np.asarray(u, float).ravel()

    return law


def casadi_controller(controller: Controller) -> ControlLaw:
    """``controller.step`` called numerically once per sample (zero reference)."""
    step = controller.step
    r = np.zeros(len(controller.reference_names))

    def law(xc: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xc_next, u, _ = step(xc, y, r)
        return np.asarray(xc_next, float).ravel(), np.asarray(u, float).ravel()

    return law


def scipy_closed_loop(
    rhs: PlantRHS,
    outputs: PlantOutputs,
    control: ControlLaw,
    *,
    x0: Sequence[float],
    xc0: Sequence[float],
    u0: Sequence[float],
    period: float,
    dt: float,
    road: Any,
    duration: float,
    method: str = "RK45",
    rtol: float = 1e-8,
    atol: float | Sequence[float] | None = None,
    inner: Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
    | None = None,
    xi0: Sequence[float] = (),
    ticks: int = 1,
) -> BaselineRun:
    """The closed loop of ``simulate`` as a Python loop over ``solve_ivp`` calls.

    Same timing as :func:`~suspension_ocp.sim.simulate.simulate`: at ``t_k``
    the controller reads ``y_k = outputs(x_k, u_{k-1}, w_k)`` (``u_{-1} = u0``),
    returns ``u_k``, which is held while ``solve_ivp`` integrates the plant
    from ``t_k`` to ``t_k + period``. The road is the one ``simulate`` uses:
    linear between the points of the ``dt`` grid (:func:`road_segments`).

    Parameters
    ----------
    rhs, outputs : callable
        Plant ``(x, u, w) -> xdot`` and ``(x, u, w) -> y`` on numpy arrays.
    control : callable
        ``(xc, y) -> (xc_next, u)``.
    x0, xc0, u0 : array_like
        Initial plant state, controller state and previous command.
    period : float
        Controller period ``T`` (s), an integer multiple of ``dt``.
    dt : float
        Plant step of ``simulate`` (s): fixes the road grid only.
    road : RoadProfile
    duration : float
        Simulated time (s), rounded down to whole periods.
    method, rtol, atol
        Passed to ``solve_ivp``; ``atol`` default ``1e-3 rtol max(|x0_i|, 1)``.
    inner : callable, optional
        For a multi-rate cascade: the inner block ``(xi, y, r) -> (xi_next, u)``,
        run at each of the ``ticks`` ticks of a period on that tick's measurement
        with ``control``'s command as its reference (``simulate``'s timing);
        ``control`` is then the outer block, run on the first tick's measurement.
    xi0 : array_like
        Initial state of ``inner``.
    ticks : int
        Inner ticks per period (1 without ``inner``).

    Returns
    -------
    BaselineRun
    """
    n_sub = int(round(period / dt))
    if n_sub < 1 or abs(period / dt - n_sub) > 1e-9 * max(1.0, period / dt):
        raise SimulationError(
            f"period {period} s must be an integer multiple of dt = {dt} s; choose dt = period/k"
        )
    n_ctrl = int(math.floor(duration / period + 1e-9))
    if n_ctrl < 1:
        raise SimulationError(f"duration {duration} s is shorter than one period ({period} s)")
    z, slope = road_segments(road, dt, n_ctrl * n_sub)
    x = np.array(x0, float).ravel()
    xc = np.array(xc0, float).ravel()
    u = np.array(u0, float).ravel()
    if atol is None:
        atol = 1e-3 * rtol * np.maximum(np.abs(x), 1.0)
    n_x = x.size
    times = np.arange(n_ctrl) * period
    states = np.empty((n_ctrl, n_x))
    outs: list[np.ndarray] = []
    cmds: list[np.ndarray] = []
    n_rhs = 0
    t_start = time.perf_counter()
    xi = np.array(xi0, float).ravel()
    m = n_sub // ticks  # plant steps per tick
    tick = period / ticks
    for k in range(n_ctrl):
        for j in range(ticks):
            t_j = k * period + j * tick
            j0 = k * n_sub + j * m
            w_j = np.array([z[j0], slope[j0]])
            y = outputs(x, u, w_j)  # y_j under the command still applied
            if j == 0:
                xc, demand = control(xc, y)
            if inner is None:
                u = demand
            else:
                xi, u = inner(xi, y, demand)
            if j == 0:
                states[k] = x
                outs.append(outputs(x, u, w_j))
                cmds.append(u)

            def f(t: float, xs: np.ndarray, u=u, t_j=t_j, j0=j0) -> np.ndarray:
                i = j0 + min(max(int((t - t_j) / dt), 0), m - 1)
                w = np.array([z[i] + (t - i * dt) * slope[i], slope[i]])
                return rhs(xs, u, w)

            sol = solve_ivp(f, (t_j, t_j + tick), x, method=method, rtol=rtol, atol=atol)
            if not sol.success:
                raise SimulationError(f"solve_ivp failed at t = {t_j:.6g} s: {sol.message}")
            n_rhs += sol.nfev
            x = sol.y[:, -1]
    wall = time.perf_counter() - t_start
    return BaselineRun(time=times, states=states, outputs=np.array(outs),
                       commands=np.array(cmds), wall_time=wall, rhs_evaluations=n_rhs)


# --------------------------------------------------------------------------- fuzzy
def _find(names: Sequence[str], suffix: str) -> int:
    hits = [i for i, n in enumerate(names) if n == suffix or n.endswith("." + suffix)]
    if len(hits) != 1:
        raise SimulationError(f"expected one signal named like {suffix!r}; found {len(hits)}")
    return hits[0]


def _find_settings(settings: Any, key: str) -> Mapping[str, Any] | None:
    """Depth-first search of nested settings for a mapping under ``key``."""
    if isinstance(settings, Mapping):
        if isinstance(settings.get(key), Mapping):
            return settings[key]
        for value in settings.values():
            found = _find_settings(value, key)
            if found is not None:
                return found
    return None


def _skfuzzy_engine(rule_bases: Mapping[str, Sequence[Sequence[str]]],
                    n_output_points: int) -> Callable[[float, float], np.ndarray]:
    """scikit-fuzzy ``ControlSystemSimulation`` of the three rule bases: ``(e_q, ec_q) -> dK``.

    Sets (42) written out by hand: triangles of half-width 2 centred on -6, -4,
    ..., 6 over the universe [-6, 6] (the end ones are shoulders inside it);
    rules ``ec = A_i and e = B_j -> table[i][j]``; centroid defuzzification on
    ``n_output_points`` output elements.
    """
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    labels = ("NB", "NM", "NS", "ZE", "PS", "PM", "PB")
    abc = {lab: (max(c - 2.0, -6.0), c, min(c + 2.0, 6.0))
           for lab, c in zip(labels, np.arange(-6.0, 7.0, 2.0))}
    ant_e = ctrl.Antecedent(np.linspace(-6.0, 6.0, 121), "e")  # holds every breakpoint
    ant_ec = ctrl.Antecedent(np.linspace(-6.0, 6.0, 121), "ec")
    names = list(rule_bases)
    outs = [ctrl.Consequent(np.linspace(-6.0, 6.0, n_output_points), n,
                            defuzzify_method="centroid") for n in names]
    for var in (ant_e, ant_ec, *outs):
        for lab in labels:
            var[lab] = fuzz.trimf(var.universe, list(abc[lab]))
    tables = [rule_bases[n] for n in names]
    rules = [ctrl.Rule(ant_ec[labels[i]] & ant_e[labels[j]],
                       tuple(o[tab[i][j].replace("ZO", "ZE")] for o, tab in zip(outs, tables)))
             for i in range(7) for j in range(7)]
    sim = ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))

    def evaluate(e_q: float, ec_q: float) -> np.ndarray:
        sim.input["e"] = float(np.clip(e_q, -6.0, 6.0))
        sim.input["ec"] = float(np.clip(ec_q, -6.0, 6.0))
        sim.compute()
        return np.array([float(sim.output[n]) for n in names])

    return evaluate


def skfuzzy_fpl_controller(
    controller: Controller,
    *,
    gain_engine: Callable[[float, float], np.ndarray] | None = None,
) -> tuple[ControlLaw, dict[str, Any]]:
    """The FPL step with its fuzzy gains (41) computed by scikit-fuzzy every sample.

    The impedance filter (35) and the LQG (30)-(34) evolve from the
    measurements alone, so their part comes from ``controller.step``; the
    fuzzy PID (39)-(41) is re-implemented in numpy (filtered derivative,
    conditional integration, saturation, as in
    :mod:`~suspension_ocp.control.fuzzy_pid`, leak included) with ``dKp, dKi, dKd`` from
    scikit-fuzzy, and its force replaces the compiled one in the demand
    ``F_d = sat(F_lqg + F_pid)``. That substitution needs the bare FPL block
    (its command is ``F_d``); for a cascade (FPL behind a force loop) the
    command stays the compiled one and scikit-fuzzy only evaluates the gains
    (same cost). ``stats["max_gain_diff"]`` is the largest ``|K_skfuzzy -
    K_compiled| / q`` seen (universe units; the grid centroid (43) and
    scikit-fuzzy's trapezoid centroid differ by up to ~1.5 grid spacings).

    Parameters
    ----------
    controller : Controller
        An FPL block (:func:`~suspension_ocp.control.fpl.fpl`) or a cascade
        holding one.
    gain_engine : callable, optional
        ``(e_q, ec_q) -> [dKp, dKi, dKd]`` (universe units); default
        scikit-fuzzy's ``ControlSystemSimulation`` of the controller's rule
        bases (a test passes the compiled engine to check the numpy PID).

    Returns
    -------
    law : callable
        ``(xc, y) -> (xc_next, u)``.
    stats : dict
        ``max_gain_diff``, ``substituted`` (bool), ``samples`` (updated as it runs).
    """
    from suspension_ocp.control.fpl import FPL_AUX

    pos = _find_settings(controller.settings, "position")
    if pos is None or "gains" not in pos or "rule_bases" not in pos:
        raise SimulationError(
            f"controller {controller.name!r} has no fuzzy-PID 'position' settings with gains "
            "and rule_bases; build it with fpl(..., position=fuzzy_pid(...))"
        )
    g = pos["gains"]
    engine = gain_engine if gain_engine is not None else _skfuzzy_engine(
        pos["rule_bases"], int(pos.get("n_output_points", 101)))
    k0 = np.array([g["proportional_gain"], g["integral_gain"], g["derivative_gain"]], float)
    q = np.array([g["proportional_correction"], g["integral_correction"],
                  g["derivative_correction"]], float)
    k_e, k_ec = float(g["error_quantization"]), float(g["error_rate_quantization"])
    f_max, t_f = float(g["force_limit"]), float(g["derivative_filter_time"])
    period = controller.period
    leak = math.exp(-2.0 * math.pi * float(g.get("integral_leak_frequency", 0.0)) * period)
    sn, an = controller.state_names, controller.aux_names
    i_int = _find(sn, "position.integral_error [m s]")
    i_prev = _find(sn, "position.previous_error [m]")
    i_rate = _find(sn, "position.error_rate [m/s]")
    i_err = _find(an, "position_error [m]")
    i_lqg = _find(an, "F_lqg [N]")
    i_k = [_find(an, "Kp [N/m]"), _find(an, "Ki [N/(m s)]"), _find(an, "Kd [N s/m]")]
    substitute = tuple(an) == FPL_AUX
    limit = float(controller.settings.get("force_limit", math.inf))
    step = controller.step
    r = np.zeros(len(controller.reference_names))
    stats: dict[str, Any] = {"max_gain_diff": 0.0, "substituted": substitute, "samples": 0}

    def law(xc: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xc_next, u, aux = (np.asarray(v, float).ravel() for v in step(xc, y, r))
        e = aux[i_err]
        d = (t_f * xc[i_rate] + e - xc[i_prev]) / (t_f + period)
        gains = k0 + engine(k_e * e, k_ec * d) * q
        stats["max_gain_diff"] = max(stats["max_gain_diff"],
                                     float(np.max(np.abs(gains - aux[i_k]) / q)))
        stats["samples"] += 1
        if not substitute:
            return xc_next, u
        kp, ki, kd = gains
        integral_c = leak * xc[i_int] + period * e  # leaky when the design asks for it
        v_c = kp * e + ki * integral_c + kd * d
        hold = abs(v_c) > f_max and e * v_c > 0  # conditional integration (anti-windup)
        integral = leak * xc[i_int] if hold else integral_c
        f_pid = float(np.clip(kp * e + ki * integral + kd * d, -f_max, f_max))
        xc_next[[i_int, i_prev, i_rate]] = integral, e, d
        return xc_next, np.array([np.clip(aux[i_lqg] + f_pid, -limit, limit)])

    return law, stats


# --------------------------------------------------------------------------- bench
@dataclasses.dataclass
class _Row:
    case: str
    what: str
    simulated: float
    wall: float
    steps_per_s: float
    ratio: float | None = None
    diff: float | None = None
    scale: float | None = None
    extrapolated: bool = False


def _time_project(design: Any, road: Any, repeat: int) -> tuple[float, float, Any]:
    from suspension_ocp.sim.simulate import simulate

    t0 = time.perf_counter()
    result = simulate(design.plant, design.controller, road, dt=design.dt)
    first = time.perf_counter() - t0
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = simulate(design.plant, design.controller, road, dt=design.dt)
        walls.append(time.perf_counter() - t0)
    return first, statistics.median(walls), result


def _baseline(design: Any, road: Any, seconds: float, control: ControlLaw,
              linear: bool) -> BaselineRun:
    plant = design.plant
    rhs, outs = linear_plant_functions(plant) if linear else casadi_plant_functions(plant)
    return scipy_closed_loop(rhs, outs, control, x0=plant.x_eq, xc0=design.controller.x0,
                             u0=plant.u_eq, period=design.controller.period, dt=design.dt,
                             road=road, duration=seconds)


def _max_diff(run: BaselineRun, result: Any, design: Any) -> tuple[float, float]:
    """max |a_baseline - a_simulate| at the controller samples, and max |a_simulate|."""
    n_sub = int(round(design.controller.period / design.dt))
    i_a = design.plant.output_index("body_accel")
    a_sim = np.asarray(result.outputs)[::n_sub, i_a][: run.time.size]
    a_base = run.outputs[:, i_a]
    return float(np.max(np.abs(a_base - a_sim))), float(np.max(np.abs(a_sim)))


def _run_case(label: str, design: Any, road: Any, *, duration: float, repeat: int,
              baseline_s: float, fuzzy_s: float | None, rows: list[_Row]) -> str | None:
    plant, ctrl = design.plant, design.controller
    n_steps = int(round(duration / design.dt))
    first, median, result = _time_project(design, road, repeat)
    rows.append(_Row(label, "simulate, first call (builds)", duration, first, n_steps / first))
    rows.append(_Row(label, f"simulate, median of {repeat}", duration, median,
                     n_steps / median, ratio=1.0))
    linear = plant.name == "quarter_car"
    law = numpy_controller(ctrl, plant) if linear else None
    how = "numpy RHS + numpy law" if law is not None else (
        "numpy RHS + CasADi step" if linear else "CasADi RHS + CasADi step")
    law = law if law is not None else casadi_controller(ctrl)
    base_s = min(baseline_s, duration)
    run = _baseline(design, road, base_s, law, linear)
    full = run.wall_time * duration / base_s
    diff, scale = _max_diff(run, result, design)
    rows.append(_Row(label, f"scipy RK45 loop ({how})", base_s, full, n_steps / full,
                     ratio=full / median, diff=diff, scale=scale,
                     extrapolated=base_s < duration - 1e-12))
    if "fpl" not in ctrl.name:
        return None
    if fuzzy_s is None:
        return f"{label}: scikit-fuzzy baseline skipped (--no-fuzzy)"
    fz_s = min(fuzzy_s, duration)
    fz_law, stats = skfuzzy_fpl_controller(ctrl)
    with warnings.catch_warnings():
        # skfuzzy 0.5 calls np.maximum with three positional arguments (numpy 2 warns)
        warnings.simplefilter("ignore", DeprecationWarning)
        run = _baseline(design, road, fz_s, fz_law, linear)
    full = run.wall_time * duration / fz_s
    diff, scale = _max_diff(run, result, design)
    mode = "gains used" if stats["substituted"] else "gains evaluated, command compiled"
    rows.append(_Row(label, f"scipy + skfuzzy ({mode})", fz_s, full, n_steps / full,
                     ratio=full / median, diff=diff, scale=scale, extrapolated=True))
    return (f"{label}: scikit-fuzzy gains vs compiled Mamdani engine, max |dK|/q = "
            f"{stats['max_gain_diff']:.3f} universe units over {stats['samples']} samples")


def _print_table(rows: list[_Row]) -> None:
    head = (f"{'case':<18}{'implementation':<50}{'sim. s':>8}{'wall s':>11}{'steps/s':>11}"
            f"{'base/proj':>11}{'max|da| m/s^2':>15}{'max|a| m/s^2':>14}")
    print(head)
    print("-" * len(head))
    last = None
    for r in rows:
        case = r.case if r.case != last else ""
        last = r.case
        star = "*" if r.extrapolated else " "
        ratio = "" if r.ratio is None else f"{r.ratio:.3g}"
        diff = "" if r.diff is None else f"{r.diff:.2e}"
        scale = "" if r.scale is None else f"{r.scale:.3g}"
        print(f"{case:<18}{r.what:<50}{r.simulated:>8.3g}{r.wall:>10.4g}{star}"
              f"{r.steps_per_s:>11.3g}{ratio:>11}{diff:>15}{scale:>14}")


def main(argv: Sequence[str] | None = None) -> None:
    """Command-line entry point: time every case and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3,
                        help="repeated simulate calls after the first (median reported)")
    parser.add_argument("--quick", action="store_true",
                        help="short baseline windows (extrapolated), --repeat 1: ~20 s")
    parser.add_argument("--no-fuzzy", action="store_true",
                        help="skip the scikit-fuzzy baseline (~50 ms per sample)")
    args = parser.parse_args(argv)
    if args.repeat < 1:
        parser.error(f"--repeat must be >= 1; got {args.repeat}")
    repeat = 1 if args.quick else args.repeat
    # baseline windows (s of simulated time); beyond them the wall time is extrapolated
    qc_s, hyd_s, fuzzy_s, fuzzy_hyd_s = (1.0, 0.1, 0.05, 0.002) if args.quick else \
        (10.0, 1.0, 1.0, 0.01)

    from suspension_ocp.road import iso8608_road
    from suspension_ocp.studies.designs import build_design, design_names

    duration = 10.0
    road = iso8608_road("C", speed=10.0, duration=duration, dt=0.01, seed=2024)
    cases: list[tuple[str, str, bool]] = [
        ("passive (ideal)", "passive", True),
        ("lqr (ideal)", "lqr", True),
        ("lqr (hydraulic)", "lqr", False),
    ]
    notes: list[str] = []
    if "fpl" in design_names():
        cases += [("fpl (ideal)", "fpl", True), ("fpl (hydraulic)", "fpl", False)]
    else:
        notes.append("fpl: not in the design registry yet (build_design has "
                     f"{', '.join(design_names())}); FPL and scikit-fuzzy rows skipped")
    print(f"suspension_ocp simulation benchmark, {datetime.date.today().isoformat()}, "
          f"python {platform.python_version()}, {os.cpu_count()} cores, OMP_NUM_THREADS="
          f"{os.environ['OMP_NUM_THREADS']}")
    print(f"road: ISO 8608 class C, 10 m/s, {duration:g} s, seed 2024"
          + (" (quick)" if args.quick else ""))
    print()
    rows: list[_Row] = []
    for label, name, ideal in cases:
        t0 = time.perf_counter()
        design = build_design(name, ideal_force=ideal)
        built = time.perf_counter() - t0
        hyd = design.plant.name != "quarter_car"
        base_s = hyd_s if hyd else qc_s
        fz = None if args.no_fuzzy else (fuzzy_hyd_s if hyd else fuzzy_s)
        note = _run_case(label, design, road, duration=duration, repeat=repeat,
                         baseline_s=base_s, fuzzy_s=fz, rows=rows)
        notes.append(f"{label}: dt = {design.dt * 1e3:g} ms, controller period "
                     f"{design.controller.period * 1e3:g} ms, design built in {built:.2f} s "
                     "(not timed)")
        if note:
            notes.append(note)
    _print_table(rows)
    print()
    print("* wall time measured over 'sim. s' of simulated time and extrapolated linearly "
          f"to {duration:g} s; steps/s and base/proj use the extrapolated time")
    print("steps/s: plant steps of dt per wall-clock second; base/proj: baseline wall time "
          "over the median simulate call")
    print("max|da|: largest |body accel baseline - simulate| at the controller samples "
          "(RK4 at dt vs solve_ivp rtol 1e-8)")
    for n in notes:
        print(f"note: {n}")


if __name__ == "__main__":
    main()
