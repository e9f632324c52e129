"""Many roads through one design in one call, on threads.

:func:`simulate_batch` runs one plant and one controller over many roads
(seeds, speeds, road classes of equal length). Each road is
:func:`~suspension_ocp.sim.simulate.simulate` on that road: the same
whole-record loop (:mod:`~suspension_ocp.sim.rollout`), compiled where a C
compiler exists, so each road's result equals ``simulate`` on that road alone
to the last bit, single-rate or multi-rate. The compiled loop releases the
GIL, so ``threads`` roads run at once with no process start-up; the first
road runs alone first, so the plant step is chosen and the loop built once.

Roads are processed in groups of ``group`` roads (default four per thread);
``metrics_only=True`` keeps only each road's metrics, so memory holds one
group's time series at a time. Before anything runs, the memory of the time
series the batch keeps is estimated
(:func:`~suspension_ocp.sim.rollout.record_bytes`) and a batch that would not
fit is refused.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from ..control.base import Controller
from ..exceptions import DivergenceError, SimulationError
from ..models.plant import Plant
from ..progress import Progress
from ..road import RoadProfile
from ..validation import check_instance, check_number
from .compile import check_compile
from .integrators import resolve_integrator
from .result import SimulationResult
from .rollout import check_memory, check_store_every, loop_shape, record_bytes
from .simulate import simulate
from .steps import choose_step

__all__ = ["simulate_batch"]


def _positive_int(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise SimulationError(f"{name} must be an integer >= 1; got {value!r}")
    return int(value)


def _default_threads() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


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


def _step_of(plant: Plant, controller: Controller, dt: Any, integrator: str) -> float:
    """The plant step every road runs at: ``dt``, or the one ``simulate`` would choose."""
    if dt is None:
        used = resolve_integrator(plant, integrator)
        return choose_step(plant, controller, integrator=used).dt  # cached: simulate reuses it
    return check_number("dt", dt, "seconds", error=SimulationError)


def simulate_batch(
    plant: Plant,
    controller: Controller,
    roads: Sequence[RoadProfile],
    *,
    dt: float | None = None,
    integrator: str = "auto",
    duration: float | None = None,
    x0: Any = None,
    threads: int | None = None,
    group: int | None = None,
    metrics_only: bool = False,
    compile: bool | str = "auto",
    progress: bool = False,
    store_every: int = 1,
    memory_limit: float | None = None,
) -> list[SimulationResult] | list[dict[str, Any]]:
    """Simulate ``controller`` on ``plant`` over each of ``roads``, many roads at once.

    Parameters
    ----------
    plant : Plant
        The plant, as for :func:`~suspension_ocp.sim.simulate.simulate`.
    controller : Controller
        Built for ``plant``, single- or multi-rate.
    roads : sequence of RoadProfile
        The roads (e.g. one ISO 8608 class at many seeds or speeds); all run
        over the same duration.
    dt : float, optional
        Plant step (s), as for ``simulate``; default the step ``simulate``
        chooses (:func:`~suspension_ocp.sim.steps.choose_step`, once for all roads).
    integrator : str
        Plant integrator, as for ``simulate``.
    duration : float, optional
        Simulated time (s), rounded down to whole controller periods; default
        the roads' common duration (roads of different lengths need it).
    x0 : array_like, optional
        Initial plant state of every run; default the plant's equilibrium.
    threads : int, optional
        Roads run at once (>= 1); default the cores this process may use.
    group : int, optional
        Roads evaluated together (>= 1); default ``4 * threads``. With
        ``metrics_only`` memory holds one group's time series.
    metrics_only : bool
        Return each run's metrics (a dict) instead of the whole result.
    compile : bool or str
        ``"auto"`` (default), ``True`` or ``False``, as for ``simulate``.
    progress : bool
        Report the finished roads on stderr
        (:class:`~suspension_ocp.progress.Progress`).
    store_every : int
        Keep every ``store_every``-th plant step of each run, as for ``simulate``.
    memory_limit : float, optional
        Bytes the batch's kept time series may take (all the roads' results, or
        one group's with ``metrics_only``); default half the available memory.

    Returns
    -------
    list of SimulationResult, or list of dict
        One per road, in order; each equals ``simulate`` of that road alone
        (its metadata adds ``"batch": {"index", "size", "threads"}``).

    Raises
    ------
    SimulationError
        For an empty ``roads``, an entry that is not a ``RoadProfile``, roads
        of different lengths without ``duration``, bad options, a batch that
        would exceed ``memory_limit``, or a run that fails (the message names
        the road; a state that becomes non-finite gives the time).
    DivergenceError
        (a ``SimulationError``) for a run that is not physical, as ``simulate``'s
        divergence guard (:mod:`~suspension_ocp.sim.guard`); the message names the road.
    ControllerError
        If ``controller`` was built for another plant.
    """
    compile = check_compile(compile)
    check_instance("plant", plant, Plant, error=SimulationError, what="a Plant")
    check_instance("controller", controller, Controller, error=SimulationError,
                   what="a Controller built for the plant")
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
    store_every = check_store_every(store_every)
    n_ctrl = _periods(roads, controller.period, duration)
    step = _step_of(plant, controller, dt, integrator)
    n_sub = max(1, int(round(controller.period / step)))  # simulate checks the ratio
    held = group if metrics_only else len(roads)
    check_memory(held * record_bytes(loop_shape(plant, controller, n_sub), n_ctrl,
                                     store_every), memory_limit,
                 what=f"{held} record(s) of {n_ctrl * controller.period:g} s in "
                      f"{n_ctrl * n_sub} plant steps of {step:g} s")

    def one(i: int) -> Any:
        try:
            result = simulate(plant, controller, roads[i], dt=dt, integrator=integrator,
                              duration=duration, x0=x0, compile=compile,
                              store_every=store_every, memory_limit=memory_limit)
        except DivergenceError as err:  # keeps its type, signal, time and record
            raise DivergenceError(f"roads[{i}] ({roads[i].name}): {err}", signal=err.signal,
                                  time=err.time, cause=err.cause, result=err.result) from None
        except SimulationError as exc:
            raise SimulationError(f"roads[{i}] ({roads[i].name}): {exc}") from None
        if metrics_only:
            return dict(result.metrics)
        # the metadata dict is the result's own (built for it by simulate)
        result.metadata["batch"] = {"index": i, "size": len(roads), "threads": threads}
        return result

    bar = Progress("batch", len(roads), enabled=progress)
    out: list[Any] = [one(0)]  # alone: chooses the step and builds the loop once
    bar.advance(f"road 1 of {len(roads)}")
    with ThreadPoolExecutor(max_workers=threads) as pool:
        for start in range(1, len(roads), group):
            members = range(start, min(start + group, len(roads)))
            out.extend(pool.map(one, members))
            bar.advance(f"roads {start + 1}-{members[-1] + 1}", steps=len(members))
    bar.close()
    return out
