"""Batches of runs over designs, speeds, seeds and payloads, on any executor.

A :class:`Case` names everything a run needs (design, vehicle, road, seed...);
:func:`run_batch` builds each design where the case runs, so cases cross process
boundaries as plain data (no CasADi object is pickled) and any
``concurrent.futures.Executor`` can run them: a ``ProcessPoolExecutor`` across
cores, or a ``dask.distributed`` client's executor across machines.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sequence
from concurrent.futures import Executor
from typing import Any

from ..exceptions import SimulationError
from ..params import VehicleParams
from ..progress import Progress
from ..road import DEFAULT_ROAD_DT, DEFAULT_ROAD_METHOD, road_from_name
from ..sim.simulate import simulate
from .designs import build_design

__all__ = ["Case", "CaseResult", "run_case", "run_batch", "grid"]


@dataclasses.dataclass(frozen=True)
class Case:
    """One simulation, as data.

    Attributes
    ----------
    design : str
        Name for :func:`~suspension_ocp.studies.designs.build_design`.
    road : str
        ``"iso-a"`` .. ``"iso-h"`` or ``"bump"``.
    speed : float
        Vehicle speed (m/s).
    duration : float
        Simulated time (s).
    seed : int
        Random road seed.
    sprung_mass_factor : float
        Payload: the sprung mass is ``factor * m_s`` of ``vehicle``; the design is
        the nominal vehicle's (a fixed controller on a loaded vehicle).
    vehicle : VehicleParams or None
        Nominal vehicle (None: Table 4).
    ideal_force : bool
        Ideal force actuator instead of the hydraulic cylinder.
    tire : str
        ``"linear"`` or ``"unilateral"``.
    road_dt : float
        Step of the random road (s); default the study's 5 ms
        (:data:`~suspension_ocp.road.DEFAULT_ROAD_DT`).
    road_method : str
        Generator of the random road: ``"spectral"`` (default, the study's:
        the ISO 8608 spectrum in the paper's band, converged in the road step)
        or ``"filtered-noise"`` (the paper's (9), with ``road_dt=0.01``);
        ``docs/convergence.md``.
    """

    design: str
    road: str = "iso-c"
    speed: float = 10.0
    duration: float = 10.0
    seed: int = 0
    sprung_mass_factor: float = 1.0
    vehicle: VehicleParams | None = None
    ideal_force: bool = False
    tire: str = "linear"
    road_dt: float = DEFAULT_ROAD_DT
    road_method: str = DEFAULT_ROAD_METHOD


@dataclasses.dataclass(frozen=True)
class CaseResult:
    """A case and the metrics of its run.

    Attributes
    ----------
    case : Case
        The case that ran.
    metrics : dict
        The run's :attr:`~suspension_ocp.sim.result.SimulationResult.metrics`
        (names and units in :data:`~suspension_ocp.metrics.METRIC_UNITS`).
    """

    case: Case
    metrics: dict[str, Any]


def run_case(case: Case) -> CaseResult:
    """Build the case's design, generate its road and simulate it.

    Parameters
    ----------
    case : Case
        What to run.

    Returns
    -------
    CaseResult
    """
    nominal = case.vehicle or VehicleParams.paper()
    if not case.sprung_mass_factor > 0:
        raise SimulationError(
            f"sprung_mass_factor must be > 0; got {case.sprung_mass_factor!r}")
    loaded = dataclasses.replace(nominal, sprung_mass=nominal.sprung_mass
                                 * case.sprung_mass_factor)
    road_class = case.road[4:].upper() if case.road.startswith("iso-") else "C"
    design = build_design(case.design, vehicle=nominal, speed=case.speed,
                          road_class=road_class, ideal_force=case.ideal_force, tire=case.tire)
    plant = design.plant
    if case.sprung_mass_factor != 1.0:
        # The loaded vehicle under the nominal controller: rebuild the plant only.
        plant = build_design(case.design, vehicle=loaded, speed=case.speed,
                             road_class=road_class, ideal_force=case.ideal_force,
                             tire=case.tire).plant
    dt_road = case.road_dt if case.road.startswith("iso-") else design.dt
    road = road_from_name(case.road, speed=case.speed, duration=case.duration, dt=dt_road,
                          seed=case.seed, method=case.road_method)
    result = simulate(plant, design.controller, road, dt=design.dt)
    return CaseResult(case, dict(result.metrics))


def run_batch(
    cases: Sequence[Case], *, executor: Executor | None = None, progress: bool = True
) -> list[CaseResult]:
    """Run cases, in order, serially or on ``executor``; results keep the case order.

    Cases are plain data and every case builds its design where it runs, so
    any ``concurrent.futures.Executor`` serves: a ``ProcessPoolExecutor``
    across cores, or ``dask.distributed.Client(...).get_executor()`` across a
    cluster. The compiled closed-loop steps are shared through the on-disk
    cache of :mod:`~suspension_ocp.sim.compile`, so each design compiles once
    per machine, not once per worker.

    Parameters
    ----------
    cases : sequence of Case
        What to run, e.g. from :func:`grid`.
    executor : concurrent.futures.Executor, optional
        E.g. ``ProcessPoolExecutor(max_workers=2)``; None runs in this process.
    progress : bool
        Show the finished cases on stderr (:class:`~suspension_ocp.progress.Progress`).

    Returns
    -------
    list of CaseResult
        One per case, in the order of ``cases``.
    """
    cases = list(cases)
    bar = Progress("batch", len(cases), enabled=progress)
    if executor is None:
        out = []
        for case in cases:
            out.append(run_case(case))
            bar.advance(_describe(case))
        return out
    futures = [executor.submit(run_case, case) for case in cases]
    out = []
    for case, fut in zip(cases, futures):
        out.append(fut.result())
        bar.advance(_describe(case))
    return out


def grid(
    *,
    design: Iterable[str] | None = None,
    road: Iterable[str] = ("iso-c",),
    speed: Iterable[float] = (10.0,),
    duration: Iterable[float] = (10.0,),
    seed: Iterable[int] = (0,),
    sprung_mass_factor: Iterable[float] = (1.0,),
    vehicle: Iterable[VehicleParams | None] = (None,),
    ideal_force: Iterable[bool] = (False,),
    tire: Iterable[str] = ("linear",),
    road_dt: Iterable[float] = (DEFAULT_ROAD_DT,),
    road_method: Iterable[str] = (DEFAULT_ROAD_METHOD,),
) -> list[Case]:
    """Every combination of the given values of the :class:`Case` fields.

    ``grid(design=["lqr", "fpl"], seed=range(3))`` gives six cases, the last
    axis varying fastest. Every parameter is an iterable of values of the
    :class:`Case` field of the same name (a string is not: wrap it in a list);
    the defaults hold the field's default alone.

    Parameters
    ----------
    design : iterable of str
        Design names (:func:`~suspension_ocp.studies.designs.design_names`); required.
    road : iterable of str
        ``"iso-a"`` .. ``"iso-h"`` or ``"bump"``.
    speed : iterable of float
        Vehicle speeds (m/s).
    duration : iterable of float
        Simulated times (s).
    seed : iterable of int
        Random road seeds.
    sprung_mass_factor : iterable of float
        Payload factors on the sprung mass (the controller stays the nominal one).
    vehicle : iterable of VehicleParams or None
        Nominal vehicles (None: Table 4).
    ideal_force : iterable of bool
        Ideal force actuator instead of the hydraulic cylinder.
    tire : iterable of str
        ``"linear"`` or ``"unilateral"``.
    road_dt : iterable of float
        Steps of the random road (s).
    road_method : iterable of str
        Generators of the random road (``"spectral"``, ``"filtered-noise"``).

    Returns
    -------
    list of Case

    Raises
    ------
    SimulationError
        If ``design`` is missing, or an axis is a string or not iterable.
    """
    if design is None:
        raise SimulationError("grid needs design=[...] (a design name for every case)")
    axes = {"design": design, "road": road, "speed": speed, "duration": duration,
            "seed": seed, "sprung_mass_factor": sprung_mass_factor, "vehicle": vehicle,
            "ideal_force": ideal_force, "tire": tire, "road_dt": road_dt,
            "road_method": road_method}
    values: dict[str, list[Any]] = {}
    for key, axis in axes.items():
        if isinstance(axis, (str, bytes)) or not isinstance(axis, Iterable):
            raise SimulationError(
                f"{key} must be an iterable of values (e.g. {key}=[...]); got {axis!r}")
        values[key] = list(axis)
    combos: list[dict[str, Any]] = [{}]
    for key, vals in values.items():
        combos = [{**c, key: v} for c in combos for v in vals]
    return [Case(**c) for c in combos]


def _describe(case: Case) -> str:
    return (f"{case.design} on {case.road} at {case.speed:g} m/s, seed {case.seed}, "
            f"m_s x{case.sprung_mass_factor:g}")
