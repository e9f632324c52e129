"""Many roads through one design in one call: the roll-out block mapped over threads.

:func:`simulate_batch` runs one plant and one controller over many roads
(seeds, speeds, road classes of equal length) as one CasADi evaluation per
block of periods: the roll-out block of
:func:`~suspension_ocp.sim.simulate.rollout_function` (its period step
compiled as :func:`~suspension_ocp.sim.simulate.simulate` compiles it) is
wrapped with ``Function.map(n, "thread", threads)``, so the roads of a group
run on ``threads`` cores at once, with no Python between periods and no
process start-up. Each road's result equals ``simulate`` on that road alone,
to the last bit: the same compiled step runs the same operations.

Roads are processed in groups of ``group`` roads (default four per thread),
so memory holds one group's time series at a time; ``metrics_only=True``
keeps only each road's metrics.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time as _time
from collections import OrderedDict
from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from ..control.base import Controller
from ..exceptions import ControllerError, DivergenceError, SimulationError
from ..models.plant import Plant
from ..progress import Progress
from ..road import RoadProfile
from ..validation import check_number
from ..version import __version__
from .compile import check_compile, will_compile
from .guard import check_result, guard_limits
from .result import SimulationResult
from .simulate import BLOCK_PERIODS, rollout_function

__all__ = ["simulate_batch"]

_CACHE: OrderedDict[tuple, tuple] = OrderedDict()
_CACHE_SIZE = 16


def _positive_int(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise SimulationError(f"{name} must be an integer >= 1; got {value!r}")
    return int(value)


def _default_threads() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _n_sub(plant: Plant, controller: Controller, dt: float) -> int:
    """Plant steps per controller period; the pair checks ``simulate`` makes too."""
    if not isinstance(plant, Plant):
        raise SimulationError(f"plant must be a Plant; got {type(plant).__name__}")
    if not isinstance(controller, Controller):
        raise SimulationError(f"controller must be a Controller; got {type(controller).__name__}")
    if controller.measurement_names != plant.output_names or \
            len(controller.command_names) != plant.n_inputs:
        raise ControllerError(
            f"controller {controller.name!r} was not built for plant {plant.name!r}: its "
            "measurements or commands do not match the plant's outputs and inputs; build it "
            "with this plant (simulate() names the mismatch)"
        )
    ratio = controller.period / dt
    n_sub = int(round(ratio))
    if n_sub < 1 or abs(ratio - n_sub) > 1e-9 * max(1.0, ratio):
        raise SimulationError(
            f"controller period {controller.period} s must be an integer multiple of "
            f"dt = {dt} s; choose dt = period / k"
        )
    return n_sub


def _periods(roads: Sequence[RoadProfile], period: float, duration: float | None) -> int:
    ends = np.array([r.duration for r in roads])
    if duration is None:
        if np.ptp(ends) > 1e-9:
            raise SimulationError(
                f"roads last from {ends.min():g} s to {ends.max():g} s; a batch runs one "
                "length: pass duration= (at most the shortest road)"
            )
        duration = float(ends.min())
    duration = check_number("duration", duration, "seconds", error=SimulationError)
    if duration > ends.min() + 1e-9:
        raise SimulationError(f"duration {duration} s is longer than the shortest road "
                              f"({ends.min()} s); shorten the run or the batch")
    n_ctrl = int(math.floor(duration / period + 1e-9))
    if n_ctrl < 1:
        raise SimulationError(f"duration {duration} s is shorter than one controller period "
                              f"({period} s)")
    return n_ctrl


def _mapped(plant: Plant, controller: Controller, dt: float, n_sub: int, block: int,
            size: int, threads: int, compile: bool | str) -> ca.Function:
    """The roll-out block mapped over ``size`` roads, built once per process and reused."""
    key = (id(plant), id(controller), dt, n_sub, block, size, threads, compile)
    hit = _CACHE.get(key)
    if hit is not None and hit[0] is plant and hit[1] is controller:
        _CACHE.move_to_end(key)
        return hit[2]
    base = rollout_function(plant, controller, dt, n_sub, block, compile=compile)
    fun = base.map(size, "thread", threads) if size > 1 else base
    _CACHE[key] = (plant, controller, fun)
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return fun


def _segments(road: RoadProfile, dt: float, n_plant: int, padded: int) -> tuple[np.ndarray, ...]:
    """Grid times and heights of the run, and the road segments padded with a level road."""
    t_grid = np.arange(n_plant + 1) * dt
    z = np.interp(t_grid, road.time, road.height)
    segments = np.zeros((2, padded))
    segments[0, :n_plant] = z[:-1]
    segments[1, :n_plant] = np.diff(z) / dt
    segments[0, n_plant:] = z[-1]
    return t_grid, z, segments


def _metadata(plant: Plant, controller: Controller, road: RoadProfile, *, dt: float,
              duration: float, wall: float, compiled: bool, index: int, size: int,
              threads: int) -> dict[str, Any]:
    vehicle = plant.params["vehicle"]
    return {
        "package": "suspension_ocp",
        "version": __version__,
        "plant": plant.name,
        "plant_notes": list(plant.notes),
        "params": {k: v.to_dict() for k, v in plant.params.items() if hasattr(v, "to_dict")},
        "controller": controller.name,
        "controller_settings": dict(controller.settings),
        "road": {"name": road.name, "speed_m_s": road.speed, **road.metadata},
        "dt_s": dt,
        "controller_period_s": controller.period,
        "duration_s": duration,
        "travel_limit_m": vehicle.travel_limit,
        "static_wheel_load_N": vehicle.static_wheel_load,
        "wall_time_s": wall,
        "compiled": compiled,
        "sensor_noise": {},
        "batch": {"index": index, "size": size, "threads": threads},
    }


def simulate_batch(
    plant: Plant,
    controller: Controller,
    roads: Sequence[RoadProfile],
    *,
    dt: float = 1e-3,
    duration: float | None = None,
    x0: Any = None,
    threads: int | None = None,
    group: int | None = None,
    metrics_only: bool = False,
    compile: bool | str = "auto",
    progress: bool = False,
) -> list[SimulationResult] | list[dict[str, Any]]:
    """Simulate ``controller`` on ``plant`` over each of ``roads``, many roads at once.

    Parameters
    ----------
    plant : Plant
        The plant, as for :func:`~suspension_ocp.sim.simulate.simulate`.
    controller : Controller
        Built for ``plant``.
    roads : sequence of RoadProfile
        The roads (e.g. one ISO 8608 class at many seeds or speeds); all run
        over the same duration.
    dt : float
        Plant step (s); the controller period must be an integer multiple.
    duration : float, optional
        Simulated time (s), rounded down to whole controller periods; default
        the roads' common duration (roads of different lengths need it).
    x0 : array_like, optional
        Initial plant state of every run; default the plant's equilibrium.
    threads : int, optional
        Threads of the CasADi map (>= 1); default the cores this process may use.
    group : int, optional
        Roads evaluated together (>= 1); default ``4 * threads``. Memory holds
        one group's time series.
    metrics_only : bool
        Return each run's metrics (a dict) instead of the whole result.
    compile : bool or str
        ``"auto"`` (default), ``True`` or ``False``, as for ``simulate``.
    progress : bool
        Report the finished roads on stderr
        (:class:`~suspension_ocp.progress.Progress`).

    Returns
    -------
    list of SimulationResult, or list of dict
        One per road, in order; each equals ``simulate`` of that road alone
        (its metadata adds ``"batch": {"index", "size", "threads"}``).

    Raises
    ------
    SimulationError
        For an empty ``roads``, an entry that is not a ``RoadProfile``, roads
        of different lengths without ``duration``, bad options, or a run whose
        state becomes non-finite (the message names the road and the time).
    DivergenceError
        (a ``SimulationError``) for a run that is not physical, as ``simulate``'s
        divergence guard (:mod:`~suspension_ocp.sim.guard`); the message names the road.
    ControllerError
        If ``controller`` was built for another plant.
    """
    compile = check_compile(compile)
    dt = check_number("dt", dt, "seconds", error=SimulationError)
    n_sub = _n_sub(plant, controller, dt)
    if isinstance(roads, RoadProfile) or not isinstance(roads, Sequence) or not roads:
        raise SimulationError("roads must be a non-empty sequence of RoadProfile; got "
                              f"{type(roads).__name__}" + (" (empty)" if not roads else ""))
    for i, road in enumerate(roads):
        if not isinstance(road, RoadProfile):
            raise SimulationError(f"roads[{i}] must be a RoadProfile; got "
                                  f"{type(road).__name__}")
    threads = _default_threads() if threads is None else _positive_int("threads", threads)
    group = 4 * threads if group is None else _positive_int("group", group)
    group = min(group, len(roads))
    xp0 = plant.x_eq if x0 is None else np.asarray(x0, float).ravel()
    if xp0.size != plant.n_states:
        raise SimulationError(f"x0 must have {plant.n_states} entries; got {xp0.size}")
    n_ctrl = _periods(roads, controller.period, duration)
    block = min(BLOCK_PERIODS, n_ctrl)
    n_blocks = math.ceil(n_ctrl / block)
    n_plant = n_ctrl * n_sub
    compiled = will_compile(compile)
    bar = Progress("batch", len(roads), enabled=progress)
    out: list[Any] = []
    for start in range(0, len(roads), group):
        members = list(roads[start:start + group])
        fun = _mapped(plant, controller, dt, n_sub, block, len(members), threads, compile)
        runs, wall = _roll_out(fun, plant, controller, members, start, xp0, n_blocks, block,
                               n_sub, n_plant, dt)
        for k, (road, (t_grid, z, signals)) in enumerate(zip(members, runs)):
            meta = _metadata(plant, controller, road, dt=dt, duration=n_plant * dt,
                             wall=wall / len(members), compiled=compiled, index=start + k,
                             size=len(roads), threads=threads)
            result = _result(plant, controller, t_grid, z, signals, meta)
            try:
                check_result(result, guard_limits(plant))
            except DivergenceError as err:
                raise DivergenceError(f"roads[{start + k}]: {err}", signal=err.signal,
                                      time=err.time, cause=err.cause, result=result) from None
            out.append(dict(result.metrics) if metrics_only else result)
        bar.advance(f"roads {start + 1}-{start + len(members)}", steps=len(members))
    bar.close()
    return out


def _roll_out(fun: ca.Function, plant: Plant, controller: Controller,
              roads: list[RoadProfile], offset: int, xp0: np.ndarray, n_blocks: int,
              block: int, n_sub: int, n_plant: int,
              dt: float) -> tuple[list[tuple[Any, ...]], float]:
    """Every block of a group of roads, carrying each road's state; arrays per road.

    The mapped Function reads and writes numpy arrays in place through
    CasADi's ``Function.buffer`` (converting its DM results to numpy would
    cost as much as the compiled roll-out). A CasADi matrix (n, m) is stored
    column-major, which is a C-ordered numpy array (m, n): time runs down the
    rows, and road ``k`` owns rows ``k * block ...`` of every output. ``offset``
    is the index of the group's first road in the batch (for messages).
    """
    g = len(roads)
    steps = block * n_sub
    grids = [_segments(r, dt, n_plant, n_blocks * steps) for r in roads]
    sizes_in = [(g, plant.n_states), (g, controller.n_states), (g, plant.n_inputs),
                (g * steps, 2), (g * block, len(controller.reference_names)),
                (g * block, len(plant.output_names))]
    args = [np.zeros(shape) for shape in sizes_in]
    args[0][:] = xp0
    args[1][:] = controller.x0
    args[2][:] = plant.u_eq
    sizes_out = [(g * block, plant.n_states), (g * block, controller.n_states),
                 (g * block, plant.n_inputs), (g * steps, len(plant.output_names)),
                 (g * steps, plant.n_states), (g * block, len(controller.aux_names))]
    res = [np.zeros(shape) for shape in sizes_out]
    buffer, evaluate = fun.buffer()
    for i, a in enumerate(args):
        buffer.set_arg(i, memoryview(a))
    for i, r in enumerate(res):
        buffer.set_res(i, memoryview(r))
    n_ctrl = n_plant // n_sub
    U, Y, X, A = ([np.zeros((n_blocks * rows, res[j].shape[1])) for _ in range(g)]
                  for j, rows in ((2, block), (3, steps), (4, steps), (5, block)))
    last = np.arange(1, g + 1) * block - 1
    done = 0
    t0 = _time.perf_counter()
    for b in range(n_blocks):
        for k in range(g):
            args[3][k * steps:(k + 1) * steps] = grids[k][2][:, b * steps:(b + 1) * steps].T
        evaluate()
        for k in range(g):
            per, rows = slice(k * block, (k + 1) * block), slice(k * steps, (k + 1) * steps)
            U[k][b * block:(b + 1) * block] = res[2][per]
            A[k][b * block:(b + 1) * block] = res[5][per]
            Y[k][b * steps:(b + 1) * steps] = res[3][rows]
            X[k][b * steps:(b + 1) * steps] = res[4][rows]
        args[0][:], args[1][:], args[2][:] = res[0][last], res[1][last], res[2][last]
        done = (b + 1) * steps
        if not np.all(np.isfinite(res[4])):
            break
    wall = _time.perf_counter() - t0
    runs = []
    for k, road in enumerate(roads):
        states = X[k][:min(done, n_plant)]
        bad = ~np.all(np.isfinite(states), axis=1)
        if bad.any():
            raise SimulationError(
                f"roads[{offset + k}] ({road.name}): integration failed at t = "
                f"{int(np.argmax(bad)) * dt:.6g} s: the state became NaN or inf; reduce dt "
                f"(now {dt} s) or check the parameters"
            )
        if done < n_plant:  # another road of the group failed first; this one is cut short
            continue
        t_grid, z, _ = grids[k]
        runs.append((t_grid, z, (states, Y[k][:n_plant],
                                 np.repeat(U[k][:n_ctrl], n_sub, axis=0),
                                 np.repeat(A[k][:n_ctrl], n_sub, axis=0))))
    if len(runs) < g:
        raise SimulationError("a run of the batch failed; see the roads named above")
    return runs, wall


def _result(plant: Plant, controller: Controller, t_grid: np.ndarray, z: np.ndarray,
            signals: tuple[np.ndarray, ...], metadata: dict[str, Any]) -> SimulationResult:
    X, Y, U, A = signals
    result = SimulationResult(
        time=t_grid[:-1], states=X, outputs=Y, commands=U, aux=A, road_height=z[:-1],
        state_names=plant.state_names, output_names=plant.output_names,
        command_names=controller.command_names, aux_names=controller.aux_names,
        metrics={}, metadata=metadata,
    )
    return dataclasses.replace(result, metrics=result.compute_metrics())
