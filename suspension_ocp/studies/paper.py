"""The paper's study end to end: Table 5, Figures 2, 3 and 8-11.

``run_paper_study(out_dir)`` simulates every available design ("passive",
"lqr", "fpl") on the ISO 8608 class C road and on the 0.11 m bump at 36 km/h,
sweeps the class C road over 5, 15, 25 and 35 km/h, and writes CSV, Markdown
and PNG files to ``out_dir``. Everything written is a pure function of the
code and the fixed seeds below, so two runs give identical files.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import time
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from ..exceptions import SimulationError
from ..metrics import METRIC_UNITS, decline_ratio
from ..models.hydraulic.params import ActuatorParams
from ..outputs import atomic_directory, check_output_dir
from ..params import VehicleParams
from ..plotting import (
    plot_road,
    plot_speed_sweep,
    plot_time_series,
    save_figure,
)
from ..progress import Progress
from ..road import DEFAULT_ROAD_DT, DEFAULT_ROAD_METHOD, bump_road, iso8608_road
from ..sim.simulate import simulate
from ..version import __version__
from .design_file import DesignSpec
from .design_rules import force_limit
from .designs import DESIGNS, FORCE_LOOP_PERIOD, OUTER_PERIOD, build_design
from .monte_carlo import MonteCarloSettings
from .study_tables import (
    add_study_tables,
    build_study_rows,
    readme_findings,
    sweep_means,
    write_study_tables,
)
from .tasks import TaskQueue

__all__ = ["StudySettings", "PAPER_TABLE5", "LABELS", "STUDY_WRITER", "run_paper_study",
           "run_paper_case", "design_scores", "study_design"]

STUDY_WRITER = "suspension-ocp reproduce"
"""Marker of a folder written by :func:`run_paper_study` (``suspension-ocp reproduce``)."""

INDICATORS = ("rms_body_accel", "rms_suspension_deflection", "rms_dynamic_tire_load")
"""The three indicators of Table 5."""

PAPER_TABLE5: dict[str, dict[str, tuple[float, float, float]]] = {
    "iso-c": {
        "passive": (0.5273, 0.009932, 49.2491e3),
        "lqr": (0.4125, 0.006751, 37.2455e3),
        "fpl": (0.3028, 0.004158, 33.8156e3),
    },
    "bump": {
        "passive": (1.3542, 0.02191, 48.4185e3),
        "lqr": (0.8924, 0.01352, 36.5326e3),
        "fpl": (0.6512, 0.00904, 23.6748e3),
    },
}
"""Table 5 of the paper: RMS body accel (m/s^2), deflection (m), dynamic tire load (N)."""

LABELS = {"passive": "PS", "lqr": "LQR", "fpl": "FPL", "lqg": "LQG"}
"""Display names of the designs in tables and figures (the paper's PS, LQR, FPL)."""


@dataclasses.dataclass(frozen=True)
class StudySettings:
    """Settings of the paper's study (section 2.2 and 4).

    Attributes
    ----------
    speed : float
        Vehicle speed (m/s): 36 km/h.
    duration : float
        Simulated time (s): the paper's 10 s.
    road_class : str
        ISO 8608 class of the random road.
    seed : int
        Seed of the random road (fixed so results are reproducible).
    road_dt : float
        Step of the random road (s), linearly interpolated by the simulator:
        :data:`~suspension_ocp.road.DEFAULT_ROAD_DT` (5 ms), where halving it
        and the plant step moves no Table 5 figure by more than 0.5 %
        (``docs/convergence.md``); the paper samples (9) at 10 ms.
    road_method : str
        ``"spectral"`` (default, :data:`~suspension_ocp.road.DEFAULT_ROAD_METHOD`):
        the ISO 8608 spectrum (8) inside the paper's band 0.011-2.83 1/m, whose
        figures converge in the road step. A departure from the printed paper,
        whose road is ``"filtered-noise"``, the filtered white noise (9): its
        road velocity is white, so the dynamic tire load (which holds
        ``c_t dz_r``) grows without bound as the step shrinks and no step is
        converged (``docs/paper-reading.md``). Pass ``"filtered-noise"`` (with
        ``road_dt=0.01``) for the paper's reading.
    bump_onset : float
        Time the wheel meets the bump (s): the paper's text places it after 1 s.
    sweep_speeds_kmh : tuple of float
        Figure 8's speeds.
    controllers : tuple of str
        Designs compared, in table order.
    """

    speed: float = 10.0
    duration: float = 10.0
    road_class: str = "C"
    seed: int = 2024
    road_dt: float = DEFAULT_ROAD_DT
    road_method: str = DEFAULT_ROAD_METHOD
    bump_onset: float = 1.0
    sweep_speeds_kmh: tuple[float, ...] = (5.0, 15.0, 25.0, 35.0)
    controllers: tuple[str, ...] = ("passive", "lqr", "fpl")


def study_design(name: str, *, vehicle: Any = None, actuator: Any = None,
                 design: DesignSpec | None = None, speed: float = 10.0, road_class: str = "C",
                 ideal_force: bool = False, tire: str = "linear") -> Any:
    """One design of a study: for ``vehicle`` and ``actuator``, or a design file's.

    With ``design`` (a :class:`~suspension_ocp.studies.design_file.DesignSpec`)
    its vehicle and actuator serve every design, and the design it names keeps
    its own choices (weights, impedance, gains, washout, force-loop gain) at the
    study's speed, tire and actuator model.

    Parameters
    ----------
    name : str
        Design name.
    vehicle, actuator : optional
        VehicleParams and ActuatorParams (default the paper's); not with ``design``.
    design : DesignSpec, optional
        A design file's contents.
    speed : float
        Design speed (m/s).
    road_class : str
        Design road class.
    ideal_force : bool
        Ideal force actuator.
    tire : str
        Tire model.

    Returns
    -------
    Design
        Built once per process for each set of arguments, then reused: a study's
        records of one design share its compiled loop.
    """
    key = repr((name, vehicle, actuator, design, float(speed), str(road_class),
                bool(ideal_force), str(tire)))
    hit = _STUDY_DESIGNS.get(key)
    if hit is None:
        hit = _STUDY_DESIGNS[key] = _build_study_design(
            name, vehicle=vehicle, actuator=actuator, design=design, speed=speed,
            road_class=road_class, ideal_force=ideal_force, tire=tire)
    return hit


_STUDY_DESIGNS: dict[str, Any] = {}


def _build_study_design(name: str, *, vehicle: Any, actuator: Any, design: DesignSpec | None,
                        speed: float, road_class: str, ideal_force: bool, tire: str) -> Any:
    kw: dict[str, Any] = dict(speed=speed, road_class=road_class, ideal_force=ideal_force,
                              tire=tire, vehicle=vehicle, actuator=actuator)
    if design is not None:
        kw.update(vehicle=design.vehicle, actuator=design.actuator)
        if design.name == name:
            kw.update(weights=design.weights, impedance=design.impedance,
                      position_gains=design.position_gains,
                      washout_frequency=design.washout_frequency)
            if not ideal_force:
                kw["force_loop_gain"] = design.force_loop_gain
    if name == "passive":
        kw["actuator"] = None
    return build_design(name, **kw)


def design_scores(road: Any, *, names: Iterable[str] = ("passive", "lqr", "lqg", "fpl"),
                  duration: float | None = None, vehicle: Any = None, actuator: Any = None,
                  design: DesignSpec | None = None) -> tuple[Any, dict[str, float]]:
    """The optimal bound on ``road`` and each design's score on the same objective.

    Designs run on the ideal-force car at 1 ms, the bound's actuator and period,
    so no design can score below the bound (:mod:`~suspension_ocp.synthesis.bound`).
    The bound's force limit is the designs' (the actuator's incremental authority).

    Parameters
    ----------
    road : RoadProfile
        The record.
    names : iterable of str
        Designs to score (:func:`~suspension_ocp.studies.designs.design_names`).
    duration : float, optional
        Length of the record used (s); default the whole road.
    vehicle, actuator : optional
        VehicleParams and ActuatorParams (default the paper's, or sized for the vehicle).
    design : DesignSpec, optional
        A design file's contents (:func:`study_design`).

    Returns
    -------
    bound : OptimalBound
    scores : dict
        ``{design name: objective}`` (passive = 1 on this record).
    """
    from ..models.quarter_car import quarter_car
    from ..synthesis.bound import BOUND_SIGNALS, bound_objective, optimal_bound

    designs = {name: study_design(name, vehicle=vehicle, actuator=actuator, design=design,
                                  ideal_force=True) for name in names}
    ref = next((d for d in designs.values() if d.spec.actuator is not None), None)
    if ref is None:  # only passive: the limit of the default actuator of this vehicle
        ref = study_design("lqr", vehicle=vehicle, actuator=actuator, design=design,
                           ideal_force=True)
    veh = ref.spec.vehicle
    limit = force_limit(veh, ref.spec.actuator)
    bound = optimal_bound(quarter_car(veh).linearize(), road, period=1e-3, duration=duration,
                          vehicle=veh, force_limit=limit)
    scores = {}
    for name, d in designs.items():
        res = simulate(d.plant, d.controller, road, dt=d.dt, duration=bound.time[-1] + 1e-3)
        scores[name] = bound_objective(
            {k: res.signal(k)[:bound.time.size] for k in BOUND_SIGNALS}, bound.normalisers)
    return bound, scores


def run_paper_case(name: str, road_name: str, *, speed: float, settings: StudySettings,
                   vehicle: Any = None, actuator: Any = None,
                   design: DesignSpec | None = None) -> Any:
    """Simulate one design of the study on one of its roads.

    Parameters
    ----------
    name : str
        Design name.
    road_name : str
        ``"iso-c"`` (the random road of ``settings``) or ``"bump"``.
    speed : float
        Vehicle speed (m/s).
    settings : StudySettings
        Duration, seed, road class and step, bump onset.
    vehicle, actuator : optional
        VehicleParams and ActuatorParams (default the paper's).
    design : DesignSpec, optional
        A design file's contents (:func:`study_design`).

    Returns
    -------
    design : Design
    road : RoadProfile
    result : SimulationResult
    """
    design = study_design(name, vehicle=vehicle, actuator=actuator, design=design, speed=speed,
                          road_class=settings.road_class)
    road = _study_road(road_name, speed, settings, design.dt)
    result = simulate(design.plant, design.controller, road, dt=design.dt)
    return design, road, result


def _available(names: Iterable[str]) -> list[str]:
    return [n for n in names if n in DESIGNS]


def _study_road(road_name: str, speed: float, settings: StudySettings, dt: float) -> Any:
    """The study's random road, or its bump sampled at ``dt`` (s)."""
    if road_name == "bump":
        return bump_road(speed=speed, onset=settings.bump_onset, duration=settings.duration,
                         dt=dt)
    return iso8608_road(settings.road_class, speed=speed, duration=settings.duration,
                        dt=settings.road_dt, seed=settings.seed, method=settings.road_method)


def _study_task(task: tuple[Any, ...], settings: StudySettings, names: tuple[str, ...],
                source: dict[str, Any]) -> Any:
    """One unit of the study, run here or in a worker process; plain data in and out.

    ``("table", road, design)`` returns ``(road profile, result)``;
    ``("sweep", km/h, design)`` and ``("unilateral", design)`` the metrics;
    ``("bound", road)`` the optimal bound on Table 5's record and the designs'
    scores on it.
    """
    kind = task[0]
    if kind == "table":
        _, road, result = run_paper_case(task[2], task[1], speed=settings.speed,
                                         settings=settings, **source)
        return road, result
    if kind == "sweep":
        return dict(run_paper_case(task[2], "iso-c", speed=task[1] / 3.6,
                                   settings=settings, **source)[2].metrics)
    if kind == "unilateral":
        case = study_design(task[1], speed=settings.speed, road_class=settings.road_class,
                            tire="unilateral", **source)
        road = _study_road("bump", settings.speed, settings, case.dt)
        return dict(simulate(case.plant, case.controller, road, dt=case.dt).metrics)
    # ("bound", road name): the same record as Table 5 (the bump sampled at the last
    # design's step, as the table's records are)
    dt = study_design(names[-1], speed=settings.speed, road_class=settings.road_class,
                      **source).dt
    return design_scores(_study_road(task[1], settings.speed, settings, dt), names=names,
                         **source)


def _describe_task(task: tuple[Any, ...]) -> str:
    if task[0] == "table":
        return f"{LABELS.get(task[2], task[2])} on {task[1]}"
    if task[0] == "sweep":
        return f"{LABELS.get(task[2], task[2])} on iso-c at {task[1]:g} km/h"
    if task[0] == "unilateral":
        return f"{LABELS.get(task[1], task[1])} on bump, unilateral tire"
    return f"optimal bound on {task[1]}"


def _check_jobs(jobs: Any) -> int:
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise SimulationError(
            f"jobs must be an integer >= 1 (worker processes; 1 runs in this process); "
            f"got {jobs!r}")
    return jobs


def run_paper_study(
    out_dir: str | Path = "results",
    *,
    settings: StudySettings | None = None,
    fast: bool = False,
    progress: bool = True,
    jobs: int = 1,
    vehicle: Any = None,
    actuator: Any = None,
    design: DesignSpec | None = None,
    monte_carlo: MonteCarloSettings | None = None,
) -> dict[str, Any]:
    """Run the study and write its files to ``out_dir``.

    The folder is written atomically
    (:func:`~suspension_ocp.outputs.atomic_directory`): every file goes into a
    hidden sibling first, renamed to ``out_dir`` once all are written, so an
    interrupted run leaves the previous results intact and no half-written file
    under ``out_dir``. An existing ``out_dir`` is replaced as a whole if it is
    empty or was written by this study before (its marker says so); any other
    folder is refused before the simulations start.

    Parameters
    ----------
    out_dir : path
        Output folder.
    settings : StudySettings, optional
    fast : bool
        Shorter records (2 s) for smoke tests; the files say so.
    progress : bool
        Show a progress bar of the runs on stderr.
    jobs : int
        Worker processes (``concurrent.futures.ProcessPoolExecutor``); 1
        (default) runs everything in this process. The files do not depend on it.
    vehicle, actuator : optional
        VehicleParams and ActuatorParams of the study (default the paper's; the
        paper's Table 5 values are printed beside the model's either way).
    design : DesignSpec, optional
        A design file's contents: its vehicle and actuator, and its design's
        choices (:func:`study_design`).
    monte_carlo : MonteCarloSettings, optional
        Seeds of the Monte Carlo Table 5 and speed sweep
        (:mod:`~suspension_ocp.studies.study_tables`); default
        ``MonteCarloSettings()``, or 3 and 2 seeds with ``fast``.

    Returns
    -------
    dict
        ``{"table5": {road: {controller: metrics}}, "sweep": {...}, "monte_carlo":
        StudyTables}``.

    Raises
    ------
    OutputError
        If ``out_dir`` may not be replaced or written (before any simulation).
    """
    settings = settings or StudySettings()
    jobs = _check_jobs(jobs)
    if fast:
        settings = dataclasses.replace(settings, duration=2.0)
    if monte_carlo is None:
        monte_carlo = MonteCarloSettings(n_seeds=3, sweep_seeds=2) if fast else \
            MonteCarloSettings()
    if not isinstance(monte_carlo, MonteCarloSettings):
        raise SimulationError(f"monte_carlo must be a MonteCarloSettings; got "
                              f"{type(monte_carlo).__name__}")
    out = check_output_dir("out_dir", out_dir, command=STUDY_WRITER)
    names = _available(settings.controllers)
    source = dict(vehicle=vehicle, actuator=actuator, design=design)
    started = time.perf_counter()

    # One queue for the whole study, the long tasks first: the optimal bounds (an IPOPT
    # solve each), the Monte Carlo chunks, then the single records.
    queue = TaskQueue()
    tasks: list[tuple[Any, ...]] = [("bound", r) for r in ("iso-c", "bump")]
    pending = [queue.add(_describe_task(t), _study_task, t, settings, tuple(names), source)
               for t in tasks]
    collect_tables = add_study_tables(queue, settings, monte_carlo, controllers=names,
                                      source=source)
    singles: list[tuple[Any, ...]] = [("table", r, n) for r in ("iso-c", "bump") for n in names]
    singles += [("sweep", kmh, n) for kmh in settings.sweep_speeds_kmh for n in names]
    singles += [("unilateral", n) for n in ("passive", "fpl") if n in names]
    pending += [queue.add(_describe_task(t), _study_task, t, settings, tuple(names), source)
                for t in singles]
    tasks += singles
    bar = Progress("study", len(queue), enabled=progress)
    if jobs > 1:
        # Build each design once here: workers forked from this process inherit the
        # designs (study_design and build_row keep one per process) instead of each
        # building them.
        for name in names:
            study_design(name, speed=settings.speed, road_class=settings.road_class, **source)
        build_study_rows(settings, names, source)
    pool = ProcessPoolExecutor(max_workers=jobs) if jobs > 1 else None
    try:
        queue.run(executor=pool, progress=bar)
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    tables = collect_tables()
    done = [p.result() for p in pending]

    table: dict[str, dict[str, dict[str, Any]]] = {"iso-c": {}, "bump": {}}
    runs: dict[str, dict[str, Any]] = {"iso-c": {}, "bump": {}}
    roads: dict[str, Any] = {}
    sweep: dict[str, dict[str, list[float]]] = {n: {k: [] for k in INDICATORS} for n in names}
    unilateral: dict[str, dict[str, Any]] = {}
    bounds: dict[str, Any] = {}
    for task, value in zip(tasks, done):
        if task[0] == "table":
            roads[task[1]], runs[task[1]][task[2]] = value
            table[task[1]][task[2]] = dict(value[1].metrics)
        elif task[0] == "sweep":
            for k in INDICATORS:
                sweep[task[2]][k].append(value[k])
        elif task[0] == "unilateral":
            unilateral[task[1]] = value
        else:
            bounds[task[1]] = value
    ref = study_design("lqr", speed=settings.speed, road_class=settings.road_class,
                       ideal_force=True, **source).spec
    context = {
        "vehicle": "Table 4" if ref.vehicle == VehicleParams.paper() and (
            ref.actuator == ActuatorParams.paper()) else "given (see metrics.json)",
        "envelope": (-ref.actuator.max_pull_force, ref.actuator.max_push_force),
        "travel": ref.vehicle.travel_limit,
        "force_limit": force_limit(ref.vehicle, ref.actuator),
    }
    with atomic_directory(out, command=STUDY_WRITER, name="out_dir") as tmp:
        _write_bound(tmp, bounds, context)
        _write_table5(tmp, table, names)
        extra = write_study_tables(tmp, tables, road_class=settings.road_class,
                                   duration=settings.duration)
        with open(tmp / "table5.md", "a", encoding="utf-8") as fh:
            fh.write("\n" + "\n".join(extra))
        _write_sweep(tmp, settings, sweep, names)
        _write_figures(tmp, settings, roads, runs, sweep_means(tables), names)
        _write_metrics_json(tmp, settings, table, sweep, runs, fast, unilateral)
        _write_readme(tmp, settings, table, sweep, names, fast, unilateral, context, tables)
    Progress("study", enabled=progress).note(
        f"done in {time.perf_counter() - started:.1f} s; wrote {out}/")
    return {"table5": table, "sweep": sweep, "monte_carlo": tables}


def _write_table5(out: Path, table: dict, names: list[str]) -> None:
    rows = []
    for road_name, by_ctrl in table.items():
        for name in names:
            m = by_ctrl[name]
            paper = PAPER_TABLE5[road_name].get(name)
            row = {"road": road_name, "controller": LABELS.get(name, name)}
            for i, k in enumerate(INDICATORS):
                row[k] = m[k]
                row[f"paper_{k}"] = paper[i] if paper else ""
                if name != "passive":
                    row[f"decline_{k}_pct"] = decline_ratio(m[k], by_ctrl["passive"][k])
                    pp = PAPER_TABLE5[road_name]
                    row[f"paper_decline_{k}_pct"] = decline_ratio(pp[name][i], pp["passive"][i]) \
                        if name in pp else ""
                else:
                    row[f"decline_{k}_pct"] = 0.0
                    row[f"paper_decline_{k}_pct"] = 0.0
            row["max_travel"] = m["max_travel"]
            row["travel_ok"] = m["travel_ok"]
            row["tire_lift_off_fraction"] = m["tire_lift_off_fraction"]
            row["max_actuator_force"] = m.get("max_actuator_force", 0.0)
            row["min_actuator_force"] = m.get("min_actuator_force", 0.0)
            row["actuator_saturation_fraction"] = m.get("actuator_saturation_fraction", 0.0)
            rows.append(row)
    with open(out / "table5.csv", "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)

    lines = ["# Table 5: RMS indicators, this model against the paper", "",
             "Body acceleration in m/s^2, suspension deflection in m, dynamic tire load in kN. "
             "Decline ratios are against PS on the same road, in %.", ""]
    for road_name, by_ctrl in table.items():
        title = "Class C road" if road_name == "iso-c" else "0.11 m raised road (bump)"
        lines += [f"## {title}", "",
                  "| control | accel (model) | accel (paper) | deflection (model) | "
                  "deflection (paper) | tire load kN (model) | tire load kN (paper) |",
                  "|---|---|---|---|---|---|---|"]
        for name in names:
            m, p = by_ctrl[name], PAPER_TABLE5[road_name].get(name)
            cells = []
            for i, k in enumerate(INDICATORS):
                scale = 1e-3 if k == "rms_dynamic_tire_load" else 1.0
                cells += [f"{m[k] * scale:.4g}", f"{p[i] * scale:.4g}" if p else "-"]
            lines.append(f"| {LABELS.get(name, name)} | " + " | ".join(cells) + " |")
        lines += ["", "| decline vs PS | accel (model) | accel (paper) | deflection (model) | "
                      "deflection (paper) | tire load (model) | tire load (paper) |",
                  "|---|---|---|---|---|---|---|"]
        for name in names:
            if name == "passive":
                continue
            cells = []
            pp = PAPER_TABLE5[road_name]
            for i, k in enumerate(INDICATORS):
                cells.append(f"{decline_ratio(by_ctrl[name][k], by_ctrl['passive'][k]):.2f} %")
                cells.append(f"{decline_ratio(pp[name][i], pp['passive'][i]):.2f} %"
                             if name in pp else "-")
            lines.append(f"| {LABELS.get(name, name)} vs PS | " + " | ".join(cells) + " |")
        lines += [""]
    (out / "table5.md").write_text("\n".join(lines), encoding="utf-8")


def _write_bound(out: Path, bounds: dict, context: dict) -> None:
    import matplotlib.pyplot as plt

    lines = ["# The optimal bound: how far each design is from the best possible", "",
             "Full-preview optimal control (CasADi Opti + IPOPT) on the ideal-force quarter "
             f"car, force held over 1 ms, |F| <= {context['force_limit'] / 1e3:.3g} kN, travel "
             f"within {1e3 * context['travel']:.3g} mm, tire on the road. "
             "Objective: the mean over body acceleration, deflection and tire load of "
             "mean(x^2) / RMS_passive^2 on the same record (passive = 1). The designs run on "
             "the same ideal actuator here; no causal controller can score below the bound.",
             "", "| road | bound | " + " | ".join(LABELS.get(n, n) for n in
                                                  next(iter(bounds.values()))[1]) + " |",
             "|---|---|" + "---|" * len(next(iter(bounds.values()))[1])]
    for road_name, (bound, scores) in bounds.items():
        lines.append(f"| {road_name} | {bound.objective:.4f} | "
                     + " | ".join(f"{v:.4f}" for v in scores.values()) + " |")
    lines += ["", "RMS of the optimal trajectory:", ""]
    for road_name, (bound, _) in bounds.items():
        r = bound.rms
        lines.append(f"- {road_name}: accel {r['body_accel']:.4g} m/s^2, deflection "
                     f"{r['suspension_deflection']:.4g} m, tire load "
                     f"{r['dynamic_tire_load']:.4g} N, force {r['actuator_force']:.4g} N")
    (out / "optimal_bound.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    fig, axes = plt.subplots(2, 1, figsize=(8, 4.4), sharex=False, layout="constrained")
    for ax, (road_name, (bound, _)) in zip(axes, bounds.items()):
        ax.plot(bound.time, bound.force / 1e3, lw=0.8)
        ax.set_ylabel("optimal force [kN]")
        ax.set_title(f"{road_name}: objective {bound.objective:.3f} (passive 1)",
                     fontsize="medium")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    save_figure(fig, out / "optimal_bound_force.png")


def _write_sweep(out: Path, settings: StudySettings, sweep: dict, names: list[str]) -> None:
    with open(out / "speed_sweep.csv", "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(["speed_kmh", "controller", *INDICATORS])
        for i, kmh in enumerate(settings.sweep_speeds_kmh):
            for name in names:
                writer.writerow([kmh, LABELS.get(name, name),
                                 *[sweep[name][k][i] for k in INDICATORS]])


def _write_figures(out: Path, settings, roads, runs, sweep, names) -> None:
    title = f"Figure 2: ISO 8608 class C road at {settings.speed:g} m/s (seed {settings.seed})"
    save_figure(plot_road(roads["iso-c"], title=title), out / "fig2_road_c.png")
    save_figure(plot_road(roads["bump"], title="Figure 3: 0.11 m raised road at "
                          f"{settings.speed:g} m/s"), out / "fig3_bump.png")
    labels = [LABELS.get(n, n) for n in names]
    means, errors = sweep  # over the sweep's seeds (study_tables.sweep_means)
    save_figure(plot_speed_sweep(settings.sweep_speeds_kmh, means, intervals=errors,
                                 title="Figure 8: RMS indicators on the class C road over "
                                       "speed (mean over seeds, 95 % interval)"),
                out / "fig8_speed_sweep.png")
    for fig_no, signal, what in ((9, "body_accel [m/s^2]", "body vertical acceleration"),
                                 (10, "suspension_deflection [m]", "suspension deflection"),
                                 (11, "dynamic_tire_load [N]", "wheel dynamic load")):
        for road_name, tag in (("iso-c", "a_road_c"), ("bump", "b_bump")):
            window = (0.0, settings.duration) if road_name == "iso-c" else \
                (max(0.0, settings.bump_onset - 0.2), min(settings.duration,
                                                          settings.bump_onset + 2.0))
            fig = plot_time_series([runs[road_name][n] for n in names], signals=[signal],
                                   labels=labels, time_window=window,
                                   title=f"Figure {fig_no}{tag[0]}: {what}, "
                                         f"{'class C road' if road_name == 'iso-c' else 'bump'}")
            save_figure(fig, out / f"fig{fig_no}{tag}.png")
    if any(runs["bump"][n].has_signal("total_actuator_force") for n in names):
        active = [n for n in names if runs["bump"][n].has_signal("total_actuator_force")]
        fig = plot_time_series([runs["bump"][n] for n in active],
                               signals=["total_actuator_force [N]", "actuator_force [N]"],
                               labels=[LABELS.get(n, n) for n in active],
                               time_window=(settings.bump_onset - 0.2, settings.bump_onset + 2.0),
                               title="Actuator force on the bump")
        save_figure(fig, out / "actuator_force_bump.png")


def _write_metrics_json(out: Path, settings, table, sweep, runs, fast, unilateral) -> None:
    meta = {}
    for road_name, by_ctrl in runs.items():
        for name, res in by_ctrl.items():
            md = {k: v for k, v in res.metadata.items() if k != "wall_time_s"}
            meta[f"{road_name}/{name}"] = md
    payload = {
        "package": "suspension_ocp",
        "version": __version__,
        "settings": dataclasses.asdict(settings),
        "fast": fast,
        "units": METRIC_UNITS,
        "table5": table,
        "speed_sweep": sweep,
        "runs": meta,
        "bump_unilateral_tire": unilateral,
    }
    (out / "metrics.json").write_text(json.dumps(payload, indent=1, sort_keys=True,
                                                 default=str), encoding="utf-8")


def _write_readme(out: Path, settings, table, sweep, names, fast, unilateral,
                  context: dict, tables: Any) -> None:
    c, b = table["iso-c"], table["bump"]
    lines = [
        "# Results: the paper's study reproduced with suspension_ocp",
        "",
        "Written by `make reproduce` (`suspension-ocp reproduce`); never edited by hand.",
        "" if not fast else "**FAST MODE: 2 s records, smoke test only.**",
        "",
        f"Settings: {settings.speed:g} m/s (36 km/h), {settings.duration:g} s records, "
        f"ISO 8608 class {settings.road_class} road (seed {settings.seed}; "
        f"{_road_words(settings)}), 0.11 m x 0.6 m "
        f"cosine bump met at t = {settings.bump_onset:g} s; controllers: "
        f"{', '.join(LABELS.get(n, n) for n in names)}. Vehicle: {context['vehicle']}. "
        "See `table5.md` for the numbers and `../docs/paper-reading.md` for every place "
        "where the model departs from the printed paper.",
        "",
        "## What agrees with the paper and what does not",
        "",
    ]
    lines += _findings(c, b, names, context)
    lines += readme_findings(tables)
    lines += _sweep_findings(settings, sweep, names)
    for name, m in unilateral.items():
        lin = table["bump"][name]
        lines.append(
            f"- With a unilateral tire (it cannot pull; `--tire unilateral`) the bump lifts "
            f"the {LABELS.get(name, name)} wheel off {100 * m['tire_lift_off_fraction']:.2f} % "
            "of the time (linear tire: load beyond static "
            f"{100 * lin['tire_lift_off_fraction']:.2f} %); RMS accel "
            f"{m['rms_body_accel']:.3g} vs {lin['rms_body_accel']:.3g} m/s^2, "
            f"tire load {m['rms_dynamic_tire_load'] / 1e3:.3g} vs "
            f"{lin['rms_dynamic_tire_load'] / 1e3:.3g} kN. Table 5 keeps the paper's linear tire."
        )
    lines += ["", "## How the designs were made", "",
              "See `../docs/architecture.md` and `../docs/design-rules.md`: LQR weights from a "
              "normalised grid search with a margin floor (the paper's NSGA-II stand-in), "
              "LQG with the measured actuator force as "
              "the filter input, FPL = LQG + fuzzy PID on the washout-filtered body "
              "displacement tracking the impedance correction, all driving the "
              "valve-controlled cylinder through the inner force loop (its gain from the "
              f"coupled hydraulic mode, `../docs/design-rules.md`; every "
              f"{FORCE_LOOP_PERIOD * 1e3:g} ms; the outer controllers every "
              f"{OUTER_PERIOD * 1e3:g} ms; `../docs/simulation.md`).", "", "## Files", "",
              "- `table5.csv`, `table5.md`: Table 5 (model and paper side by side).",
              "- `speed_sweep.csv`, `fig8_speed_sweep.png`: Figure 8.",
              "- `fig2_road_c.png`, `fig3_bump.png`: Figures 2 and 3.",
              "- `fig9*`, `fig10*`, `fig11*`: Figures 9-11 (a: class C road, b: bump).",
              "- `optimal_bound.md`, `optimal_bound_force.png`: the full-preview optimum and "
              "each design's distance from it.",
              "- `metrics.json`: every metric, the settings and the run metadata.",
              "- `monte_carlo.csv`: every Monte Carlo record (design, speed, seed); "
              "`speed_sweep_ci.csv`: the sweep's means and reductions with intervals; "
              "`bump_sensitivity.csv`: the bump over heights and speeds.",
              "- `fairness.md`, `fairness_front.png`: force, power, the acceleration-force "
              "front, the equal-force and paper-bounds comparisons."]
    (out / "README.md").write_text("\n".join(lines) + "\n", encoding="utf-8")


def _road_words(settings: StudySettings) -> str:
    """How the random road was made, and whether that is the paper's reading."""
    step = f"sampled every {1e3 * settings.road_dt:g} ms and interpolated linearly"
    if settings.road_method == "filtered-noise":
        return (f"the paper's filtered white noise (9), {step}; its road velocity is white, "
                "so the tire load depends on the road step, `../docs/convergence.md`")
    return (f"the ISO 8608 spectrum (8) inside the paper's band 0.011-2.83 1/m, {step}: a "
            "departure from the paper's filtered white noise (9), whose white road velocity "
            "leaves the tire load unconverged at any step; halving this road step and the "
            "plant step moves no Table 5 figure by more than 0.5 %, `../docs/convergence.md`; "
            "`--road-method filtered-noise --road-dt 0.01` gives the paper's reading")


def _findings(c: dict, b: dict, names: list[str], context: dict) -> list[str]:
    lines = []
    ps_c, ps_b = c["passive"], b["passive"]
    ratio = ps_c["rms_body_accel"] / ps_c["rms_suspension_deflection"]
    lines.append(
        f"- Absolute values differ, as expected: with Table 4's parameters the passive "
        f"vehicle's RMS body acceleration / RMS deflection on the class C road is "
        f"{ratio:.0f} 1/s^2 here, against about 53 1/s^2 in the paper's Table 5; no reading "
        "of Table 4's units makes the paper's absolute values consistent (see "
        "`../docs/paper-reading.md`). Compare orderings and decline ratios."
    )
    lines.append(
        f"- Passive on the bump: peak body acceleration {ps_b['peak_body_accel']:.3g} m/s^2, "
        f"tire lift-off {100 * ps_b['tire_lift_off_fraction']:.2f} % of the time "
        "(the paper assumes the tire never leaves the road)."
    )
    for name in names:
        if name == "passive":
            continue
        lab = LABELS.get(name, name)
        for road_name, by in (("class C road", c), ("bump", b)):
            parts = []
            for k, short in zip(INDICATORS, ("accel", "deflection", "tire load")):
                parts.append(f"{short} {decline_ratio(by[name][k], by['passive'][k]):+.1f} %")
            better = all(by[name][k] < by["passive"][k] for k in INDICATORS)
            lines.append(f"- {lab} vs PS on the {road_name} (reduction): {', '.join(parts)}; "
                         f"{'all three reduced' if better else 'NOT all three reduced'}; "
                         f"max travel {1e3 * by[name]['max_travel']:.1f} mm "
                         f"({'within' if by[name]['travel_ok'] else 'OUTSIDE'} "
                         f"+/-{1e3 * context['travel']:.3g} mm).")
    if "fpl" in names and "lqr" in names:
        for road_name, by in (("class C road", c), ("bump", b)):
            shorts = ("accel", "deflection", "tire load")
            lower = [s for k, s in zip(INDICATORS, shorts) if by["fpl"][k] < by["lqr"][k]]
            higher = [s for k, s in zip(INDICATORS, shorts) if by["fpl"][k] >= by["lqr"][k]]
            lines.append(f"- FPL vs LQR on the {road_name}: FPL is lower in "
                         f"{', '.join(lower) or 'none'}; not lower in {', '.join(higher) or 'none'}"
                         " (the paper has FPL lower in all three).")
    for name in names:
        if name == "passive":
            continue
        sat = [by[name].get("actuator_saturation_fraction", 0.0) for by in (c, b)]
        lines.append(f"- {LABELS.get(name, name)}: total cylinder force between "
                     f"{min(by[name]['min_actuator_force'] for by in (c, b)) / 1e3:.1f} and "
                     f"{max(by[name]['max_actuator_force'] for by in (c, b)) / 1e3:.1f} kN "
                     f"(envelope {context['envelope'][0] / 1e3:.4g} .. "
                     f"+{context['envelope'][1] / 1e3:.5g} kN); demand saturated "
                     f"{100 * sat[0]:.2f} % (class C) and {100 * sat[1]:.2f} % (bump) of the time.")
    return lines


def _sweep_findings(settings: StudySettings, sweep: dict, names: list[str]) -> list[str]:
    lines = []
    for name in names:
        if name == "passive":
            continue
        parts = []
        for i, kmh in enumerate(settings.sweep_speeds_kmh):
            red = [decline_ratio(sweep[name][k][i], sweep["passive"][k][i]) for k in INDICATORS]
            parts.append(f"{kmh:g} km/h: " + "/".join(f"{r:.1f}" for r in red))
        lines.append(f"- {LABELS.get(name, name)} reductions (accel/deflection/tire load, %) "
                     f"over speed: {'; '.join(parts)}.")
    if settings.road_method == "filtered-noise":
        why = ("in (9) with f0 fixed in hertz the speed only scales the noise, so for one seed "
               "the road at speed v is the 10 m/s road times sqrt(v / 10), and a linear closed "
               "loop gives the same ratios to PS at every speed")
    else:
        why = ("the road velocity is white inside the band the speed maps the spatial band "
               "0.011-2.83 1/m to (0.11-28.3 Hz at 36 km/h, 0.015-3.9 Hz at 5 km/h), so a "
               "linear closed loop gives the same ratios to PS at every speed where that band "
               "covers the body and wheel modes; at 5 km/h its upper edge lies below the wheel "
               "mode, which the road then does not excite (the paper's (9), "
               "`--road-method filtered-noise`, has no upper edge)")
    lines.append(
        "- The paper reports reductions that grow with speed. The physics here: "
        f"{why}. The nonlinear parts (fuzzy gain scheduling, saturation, the orifice flows) "
        "move the ratios too."
    )
    return lines
