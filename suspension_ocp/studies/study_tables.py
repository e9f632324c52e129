"""The study's reviewer tables: Monte Carlo Table 5, speed sweep, bump sensitivity, fairness.

:func:`run_study_tables` runs, next to the paper's single records, what a
reader needs to tell a design difference from record noise and to compare
designs fairly:

- Table 5 over ``n_seeds`` seeds with intervals and the stationary column
  (:mod:`~suspension_ocp.studies.monte_carlo`), every row of
  :data:`TABLE_ROWS` (the paper-bounds LQR and the equal-force rows included);
- the speed sweep over ``sweep_seeds`` seeds: relative and absolute
  reductions with intervals;
- the bump's sensitivity to its height and to the speed (the controllers
  designed for the study's speed meet it);
- the acceleration-force front and each design's place against it
  (:mod:`~suspension_ocp.studies.fairness`).

:func:`write_study_tables` writes ``monte_carlo.csv``,
``speed_sweep_ci.csv``, ``bump_sensitivity.csv``, ``fairness.md`` and
``fairness_front.png`` and returns the Markdown appended to ``table5.md``.
"""

from __future__ import annotations

import csv
import dataclasses
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

import numpy as np

from ..metrics import decline_ratio
from ..plotting import save_figure
from ..road import bump_road
from ..sim.simulate import simulate
from .fairness import acceleration_force_front, h2_least_accel
from .monte_carlo import (
    ROW_LABELS,
    STUDY_ROWS,
    TABLE_INDICATORS,
    MonteCarloSettings,
    add_monte_carlo,
    build_row,
    monte_carlo_markdown,
    record_indicators,
    summarise,
    t_interval,
    write_monte_carlo_csv,
)
from .stationary_check import (
    add_check_records,
    check_design,
    check_rows,
    rms_interval,
    stationary_check,
    stationary_task,
)
from .tasks import TaskQueue, results

__all__ = ["TABLE_ROWS", "BUMP_HEIGHTS", "BUMP_SPEEDS_KMH", "StudyTables",
           "run_study_tables", "add_study_tables", "build_study_rows", "write_study_tables",
           "table_rows", "sweep_means", "MC_CHUNK", "readme_findings",
           "stationary_check", "rms_interval"]

MC_CHUNK = 16
"""Seeds per Monte Carlo task (each task builds its design once)."""

TABLE_ROWS = ("passive", "lqr", "fpl", "fpl-tuned", "lqr-paper", "fpl-paper",
              "lqr-at-fpl-force", "fpl-at-lqr-force")
"""Rows of the Monte Carlo Table 5, in order (those whose designs the study runs)."""

BUMP_HEIGHTS = (0.05, 0.08, 0.11, 0.15)
"""Bump heights of the sensitivity table (m): the issue's 0.05-0.15 m around the paper's 0.11."""

BUMP_SPEEDS_KMH = (18.0, 36.0, 54.0)
"""Speeds the 0.11 m bump is met at in the sensitivity table (km/h)."""

_BUMP_ROWS = ("passive", "lqr", "fpl", "fpl-tuned", "lqr-paper", "fpl-paper")


@dataclasses.dataclass(frozen=True)
class StudyTables:
    """Everything :func:`write_study_tables` writes, as data.

    Attributes
    ----------
    settings : MonteCarloSettings
    records : list of dict
        Every Table 5 record (:func:`~suspension_ocp.studies.monte_carlo.run_monte_carlo`).
    summary : dict
        ``summarise(records)`` at the study's speed: ``{row: {indicator: Interval}}``.
    stationary : dict
        ``{row: stationary_indicators(...)}``.
    sweep_records : list of dict
        The speed sweep's records.
    bump : list of dict
        ``{"row", "height_m", "speed_kmh", <indicators>}`` per bump run.
    front : dict
        :func:`~suspension_ocp.studies.fairness.acceleration_force_front`.
    speed_kmh : float
        The study's speed (km/h).
    h2 : dict
        ``{row: least RMS accel (m/s^2) or None}``
        (:func:`~suspension_ocp.studies.fairness.h2_least_accel`).
    road_stationary : dict
        ``{row: stationary_indicators(..., road_method=<the study's>)}``: the
        values the records estimate, Table 5's stationary column (``stationary``,
        the white road's, serves the H2 front and the fairness tables).
    road_method : str
        The study's random road.
    stationary_check : list of dict
        :func:`stationary_check`'s rows (empty on the paper's road (9)).
    """

    settings: MonteCarloSettings
    records: list[dict[str, Any]]
    summary: dict[str, Any]
    stationary: dict[str, dict[str, float]]
    sweep_records: list[dict[str, Any]]
    bump: list[dict[str, Any]]
    front: dict[str, np.ndarray]
    speed_kmh: float
    h2: dict[str, float | None] = dataclasses.field(default_factory=dict)
    road_stationary: dict[str, dict[str, float]] = dataclasses.field(default_factory=dict)
    road_method: str = "filtered-noise"
    stationary_check: list[dict[str, Any]] = dataclasses.field(default_factory=list)


def table_rows(controllers: Sequence[str]) -> list[str]:
    """The Monte Carlo rows for a study that runs ``controllers``.

    Parameters
    ----------
    controllers : sequence of str
        The study's designs (``StudySettings.controllers``).

    Returns
    -------
    list of str
        Rows of :data:`TABLE_ROWS` whose base designs are all in ``controllers``
        (the equal-force rows need both the LQR and the FPL), then every row
        added by :func:`~suspension_ocp.studies.monte_carlo.register_row` (the
        hook for a tuned FPL: registered before the study runs, it gets its
        Table 5 row, stationary value, fairness line and H2 distance).
    """
    have = set(controllers)
    need = {"passive": {"passive"}, "lqr": {"lqr"}, "fpl": {"fpl"}, "fpl-tuned": {"fpl"},
            "lqr-paper": {"lqr"},
            "fpl-paper": {"fpl"}, "lqr-at-fpl-force": {"lqr", "fpl"},
            "fpl-at-lqr-force": {"lqr", "fpl"}}
    return [r for r in TABLE_ROWS if need[r] <= have] + [
        r for r in STUDY_ROWS if r not in TABLE_ROWS]


def _bump_task(row: str, cases: Sequence[tuple[float, float]], design_speed: float,
               settings: Any, source: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One row over ``(height m, speed m/s)`` bump cases; plain data in and out."""
    design = build_row(row, speed=design_speed, road_class=settings.road_class, source=source)
    out = []
    for height, speed in cases:
        road = bump_road(height=height, speed=speed, onset=settings.bump_onset,
                         duration=settings.duration, dt=design.dt)
        res = simulate(design.plant, design.controller, road, dt=design.dt)
        out.append({"row": row, "height_m": height, "speed_kmh": round(3.6 * speed, 6),
                    **record_indicators(res, design.spec.actuator if design.spec else None)})
    return out


def run_study_tables(settings: Any, mc: MonteCarloSettings, *, controllers: Sequence[str],
                     source: Mapping[str, Any] | None = None,
                     executor: Executor | None = None, progress: Any = None) -> StudyTables:
    """Run the Monte Carlo Table 5, the sweep with intervals and the bump sensitivity.

    Parameters
    ----------
    settings : StudySettings
        The study's road, speed, duration and sweep speeds.
    mc : MonteCarloSettings
        Seeds and interval settings.
    controllers : sequence of str
        The study's designs (:func:`table_rows` picks the rows).
    source : mapping, optional
        ``{"vehicle", "actuator", "design"}`` of the study.
    executor : concurrent.futures.Executor, optional
        Runs the simulations (the study's process pool); default here.
    progress : Progress, optional
        Advanced once per task (``len(queue)`` of :func:`add_study_tables`).

    Returns
    -------
    StudyTables
    """
    queue = TaskQueue()
    collect = add_study_tables(queue, settings, mc, controllers=controllers, source=source)
    if executor is not None:
        build_study_rows(settings, controllers, source)
    queue.run(executor=executor, progress=progress)
    return collect()


def build_study_rows(settings: Any, controllers: Sequence[str],
                     source: Mapping[str, Any] | None = None) -> None:
    """Build every row's designs (hydraulic and ideal-force) in this process.

    Called before a process pool starts: forked workers inherit the designs
    (and their weight searches) instead of each building them again.

    Parameters
    ----------
    settings : StudySettings
        The study's speed and road class.
    controllers : sequence of str
        The study's designs.
    source : mapping, optional
        The study's vehicle, actuator and design.
    """
    source = dict(source or {})
    for r in table_rows(controllers):
        for ideal in (False, True):
            d = build_row(r, ideal_force=ideal, speed=settings.speed,
                          road_class=settings.road_class, source=source)
            if ideal and settings.road_method == "spectral" and d.spec is not None \
                    and d.spec.name == "fpl":
                check_design(r, True, settings, source)


def add_study_tables(queue: TaskQueue, settings: Any, mc: MonteCarloSettings, *,
                     controllers: Sequence[str], source: Mapping[str, Any] | None = None
                     ) -> Callable[[], StudyTables]:
    """Queue :func:`run_study_tables`'s runs on ``queue``; the same arguments.

    The Monte Carlo chunks go first (the long tasks), the stationary values
    last. Nothing runs here.

    Parameters
    ----------
    queue : TaskQueue
        Where the tasks go (:mod:`~suspension_ocp.studies.tasks`).
    settings, mc, controllers, source
        As :func:`run_study_tables`.

    Returns
    -------
    callable
        Called after ``queue.run()``: the :class:`StudyTables`.
    """
    source = dict(source or {})
    rows = table_rows(controllers)
    table = add_monte_carlo(queue, rows, settings, seeds=mc.seeds, source=source,
                            chunk=MC_CHUNK, run_in=mc.run_in)
    sweep_rows = [r for r in ("passive", "lqr", "fpl") if r in rows]
    sweep = add_monte_carlo(
        queue, sweep_rows, settings,
        seeds=list(range(mc.first_seed, mc.first_seed + mc.sweep_seeds)),
        speeds=[v / 3.6 for v in settings.sweep_speeds_kmh], source=source,
        chunk=mc.sweep_seeds, run_in=mc.run_in)
    checked = [] if settings.road_method != "spectral" else [
        r for r in ("passive", "lqr", "fpl", "fpl-tuned", "fpl-paper", "fpl-at-lqr-force")
        if r in rows]
    check = add_check_records(queue, checked, settings, mc, source)
    cases = [(h, settings.speed) for h in BUMP_HEIGHTS]
    cases += [(0.11, v / 3.6) for v in BUMP_SPEEDS_KMH if abs(v / 3.6 - settings.speed) > 1e-9]
    bump = [queue.add(f"bump sensitivity {ROW_LABELS.get(r, r)}", _bump_task, r, cases,
                      settings.speed, settings, source)
            for r in _BUMP_ROWS if r in rows]
    stationary = {r: queue.add(f"stationary {ROW_LABELS.get(r, r)}", stationary_task, r,
                               settings, source, "filtered-noise") for r in rows}
    road_stationary = stationary if settings.road_method == "filtered-noise" else {
        r: queue.add(f"stationary {ROW_LABELS.get(r, r)} on the band-limited road",
                     stationary_task, r, settings, source, settings.road_method)
        for r in rows}

    def collect() -> StudyTables:
        records = results(table)
        speed_kmh = round(3.6 * settings.speed, 6)
        summary = summarise(records, confidence=mc.confidence)[speed_kmh]
        values = {r: p.result() for r, p in stationary.items()}
        spec = source.get("design")
        vehicle = spec.vehicle if spec is not None else source.get("vehicle")
        front = acceleration_force_front(vehicle, road_class=settings.road_class,
                                         speed=settings.speed)
        h2 = {r: h2_least_accel(values[r], vehicle=vehicle, road_class=settings.road_class,
                                speed=settings.speed) for r in rows if r != "passive"}
        on_road = {r: p.result() for r, p in road_stationary.items()}
        return StudyTables(mc, records, summary, values, results(sweep), results(bump), front,
                           speed_kmh, h2, on_road, settings.road_method,
                           check_rows(check, on_road, mc.confidence))
    return collect


def _check_markdown(tables: StudyTables) -> list[str]:
    if not tables.stationary_check:
        return []
    mc = tables.settings
    lines = ["## Monte Carlo against the stationary prediction", "",
             f"The ideal-force designs on the same {mc.n_seeds} records (after the "
             f"{mc.run_in:g} s run-in), against the stationary RMS of their linearised loop on "
             "the same band-limited road. An FPL as designed (its fuzzy gains scheduled) "
             "against its statistically linearised loop (Booton's equivalent gains under the "
             "loop's own Gaussian error statistics, `studies/fpl_statistical.py`; the "
             "equilibrium linearisation, the gains at zero error, after the slash), and also "
             "with its fuzzy gains held at the operating point (quantisation factors a "
             "millionth of the design's: the loop the equilibrium linearisation describes). "
             "The RMS of the pooled records, `sqrt(mean of the mean squares)`, which "
             "estimates the stationary RMS without the Jensen bias of a mean of RMS values, "
             "+/- its 95 % half-width, and (the prediction):", "",
             "| control | fuzzy gains | accel m/s^2 | deflection mm | tire load kN | "
             "interval holds the prediction | holds the equilibrium linearisation |",
             "|---|---|---|---|---|---|---|"]
    keys = list(dict.fromkeys((c["row"], c["gains"]) for c in tables.stationary_check))
    for row, gains in keys:
        cells, held, eq = [], [], []
        for c in tables.stationary_check:
            if (c["row"], c["gains"]) != (row, gains):
                continue
            s = {"rms_body_accel": 1.0, "rms_suspension_deflection": 1e3}.get(
                c["indicator"], 1e-3)
            iv, e = c["interval"], c.get("equilibrium")
            cells.append(f"{iv.mean * s:.4g} +/- {iv.half_width * s:.2g} "
                         f"({c['predicted'] * s:.4g}"
                         + ("" if e is None else f" / {e * s:.4g}") + ")")
            held.append("yes" if iv.covers(c["predicted"]) else "no")
            if e is not None:
                eq.append("yes" if iv.covers(e) else "no")
        lines.append(f"| {ROW_LABELS.get(row, row)} | "
                     f"{gains if row.startswith('fpl') else '-'} | " + " | ".join(cells)
                     + " | " + " / ".join(held) + " | " + (" / ".join(eq) or "-") + " |")
    missed = sorted({ROW_LABELS.get(c["row"], c["row"]) + f" ({c['gains']})"
                     for c in tables.stationary_check
                     if not c["interval"].covers(c["predicted"])})
    verdict = ("Every interval holds its prediction." if not missed else
               "Not held for " + ", ".join(missed) + " (`../docs/fpl-tuning.md`).")
    eq_missed = sorted({ROW_LABELS.get(c["row"], c["row"]) for c in tables.stationary_check
                        if c.get("equilibrium") is not None
                        and not c["interval"].covers(c["equilibrium"])})
    if eq_missed:
        verdict += (" The equilibrium linearisation (the gains at zero error) misses the "
                    "scheduled records of " + ", ".join(eq_missed) + ": the fuzzy gain "
                    "scheduling away from zero error, which the statistical linearisation "
                    "takes in.")
    return lines + ["", verdict, ""]


# ------------------------------------------------------------------- writers

def _sweep_rows(tables: StudyTables) -> list[dict[str, Any]]:
    """Per speed and active row: means, relative and absolute reductions with intervals."""
    conf = tables.settings.confidence
    out = []
    speeds = sorted({r["speed_kmh"] for r in tables.sweep_records})
    for v in speeds:
        at = [r for r in tables.sweep_records if r["speed_kmh"] == v]
        ps = {r["seed"]: r for r in at if r["row"] == "passive"}
        for row in dict.fromkeys(r["row"] for r in at):
            mine = [r for r in at if r["row"] == row]
            line: dict[str, Any] = {"speed_kmh": v, "controller": ROW_LABELS.get(row, row),
                                    "n_seeds": len(mine)}
            for k in TABLE_INDICATORS:
                iv = t_interval([r[k] for r in mine], conf)
                line[f"{k}_mean"], line[f"{k}_half_width"] = iv.mean, iv.half_width
                if row != "passive":
                    rel = t_interval([decline_ratio(r[k], ps[r["seed"]][k]) for r in mine], conf)
                    ab = t_interval([ps[r["seed"]][k] - r[k] for r in mine], conf)
                    line[f"decline_{k}_pct"], line[f"decline_{k}_pct_half_width"] = \
                        rel.mean, rel.half_width
                    line[f"reduction_{k}"], line[f"reduction_{k}_half_width"] = \
                        ab.mean, ab.half_width
            out.append(line)
    return out


def sweep_means(tables: StudyTables) -> tuple[dict, dict]:
    """``(means, half-widths)`` as ``{label: {indicator: [per speed]}}`` for Figure 8.

    Parameters
    ----------
    tables : StudyTables
        The run.
    """
    means: dict[str, dict[str, list[float]]] = {}
    errs: dict[str, dict[str, list[float]]] = {}
    for line in _sweep_rows(tables):
        m = means.setdefault(line["controller"], {k: [] for k in TABLE_INDICATORS})
        e = errs.setdefault(line["controller"], {k: [] for k in TABLE_INDICATORS})
        for k in TABLE_INDICATORS:
            m[k].append(line[f"{k}_mean"])
            e[k].append(line[f"{k}_half_width"])
    return means, errs


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    fields: list[str] = []
    for r in rows:
        fields += [k for k in r if k not in fields]
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)


def _bump_markdown(tables: StudyTables) -> list[str]:
    lines = ["## Bump sensitivity", "",
             "Cosine bump of 0.6 m length, every design made for "
             f"{tables.speed_kmh:g} km/h (a fixed controller meets the bump at other speeds). "
             "RMS over the record and peaks (max abs); decline vs PS of the same case, %.", "",
             "| height m | speed km/h | control | accel RMS / peak m/s^2 | deflection RMS / "
             "peak mm | tire load RMS / peak kN | decline RMS accel / defl / tire | decline "
             "peak accel / defl / tire |", "|---|---|---|---|---|---|---|---|"]
    ps = {(r["height_m"], r["speed_kmh"]): r for r in tables.bump if r["row"] == "passive"}
    for r in sorted(tables.bump, key=lambda r: (r["speed_kmh"], r["height_m"])):
        p = ps[(r["height_m"], r["speed_kmh"])]
        dec = [decline_ratio(r[k], p[k]) if r["row"] != "passive" else 0.0 for k in (
            "rms_body_accel", "rms_suspension_deflection", "rms_dynamic_tire_load",
            "peak_body_accel", "peak_suspension_deflection", "peak_dynamic_tire_load")]
        lines.append(
            f"| {r['height_m']:g} | {r['speed_kmh']:g} | {ROW_LABELS.get(r['row'], r['row'])} | "
            f"{r['rms_body_accel']:.3g} / {r['peak_body_accel']:.3g} | "
            f"{1e3 * r['rms_suspension_deflection']:.3g} / "
            f"{1e3 * r['peak_suspension_deflection']:.3g} | "
            f"{1e-3 * r['rms_dynamic_tire_load']:.3g} / {1e-3 * r['peak_dynamic_tire_load']:.3g} | "
            + " / ".join(f"{d:.1f}" for d in dec[:3]) + " | "
            + " / ".join(f"{d:.1f}" for d in dec[3:]) + " |")
    return lines + [""]


def _lower(summary: Mapping[str, Any], a: str, b: str) -> tuple[list[str], list[str]]:
    """Indicators where row ``a``'s mean is below ``b``'s, and where it is not."""
    shorts = dict(zip(TABLE_INDICATORS, ("accel", "deflection", "tire load")))
    lower = [s for k, s in shorts.items() if summary[a][k].mean < summary[b][k].mean]
    return lower, [s for s in shorts.values() if s not in lower]


def _fairness_markdown(tables: StudyTables) -> list[str]:
    s, st = tables.summary, tables.stationary
    pct = int(round(100 * tables.settings.confidence))
    lines = ["# A fair comparison: force, power, the front, equal force", "",
             "Written by `suspension-ocp reproduce`; the reasoning is in "
             "`../docs/fairness.md`. Means over "
             f"{tables.settings.n_seeds} class C records at {tables.speed_kmh:g} km/h with "
             f"{pct} % Student-t intervals; `stationary` is the linearised loop on the "
             "ideal-force car (Lyapunov).", "",
             "## Force and power per design", "",
             "| control | force RMS kN | stationary force RMS kN | peak force kN | hydraulic "
             "power kW | accel m/s^2 | deflection mm | tire load kN |",
             "|---|---|---|---|---|---|---|---|"]
    for row, c in s.items():
        lines.append(
            f"| {ROW_LABELS.get(row, row)} | {c['rms_actuator_force'].mean / 1e3:.3g} +/- "
            f"{c['rms_actuator_force'].half_width / 1e3:.2g} | "
            f"{st[row]['rms_actuator_force'] / 1e3:.4g} | "
            f"{c['peak_actuator_force'].mean / 1e3:.3g} | "
            f"{c['hydraulic_power'].mean / 1e3:.3g} +/- {c['hydraulic_power'].half_width / 1e3:.2g}"
            f" | {c['rms_body_accel'].mean:.4g} | {1e3 * c['rms_suspension_deflection'].mean:.4g}"
            f" | {c['rms_dynamic_tire_load'].mean / 1e3:.4g} |")
    lines += ["", "Hydraulic power: supply pressure times the valve's flow from the supply "
                  "port (a pressure-compensated pump), mean over the record.", ""]
    pairs = [("fpl", "lqr", "(each at its own force)"),
             ("fpl", "lqr-at-fpl-force", "(equal force: the LQR retuned)"),
             ("fpl-at-lqr-force", "lqr", "(equal force: the FPL retuned)"),
             ("fpl-paper", "lqr-paper", "(the paper-bounds baseline)"),
             ("fpl-tuned", "fpl", "(equal force: the FPL tuned by gradients)"),
             ("fpl-tuned", "lqr-at-fpl-force", "(equal force)")]
    lines += ["## Orderings", "",
              "The retuned rows scale the LQR's acceleration weight q3 until the stationary "
              "force RMS of the ideal-force loop equals the other design's.", ""]
    for a, b, what in pairs:
        if a in s and b in s:
            lower, not_lower = _lower(s, a, b)
            lines.append(f"- {ROW_LABELS[a]} vs {ROW_LABELS[b]} {what}: lower in "
                         f"{', '.join(lower) or 'none'}; not lower in "
                         f"{', '.join(not_lower) or 'none'} (Monte Carlo means).")
    lines += ["", "## The acceleration-force front", "",
              "![front](fairness_front.png)", "",
              "The line is the least stationary RMS body acceleration any state feedback "
              "of the ideal-force car reaches at each RMS force (the acceleration-only LQR "
              "swept over its control weight, force held over 1 ms). Designs above it buy "
              "deflection or tire load with the acceleration they give up. Distance above "
              "the front at each design's stationary force:", "",
              "| control | stationary accel m/s^2 | front at its force m/s^2 | above the front |",
              "|---|---|---|---|"]
    f, a = tables.front["actuator_force"], tables.front["body_accel"]
    for row in s:
        force = st[row]["rms_actuator_force"]
        if row == "passive" or not f[0] <= force <= f[-1]:
            continue
        best = float(np.exp(np.interp(np.log(force), np.log(f), np.log(a))))
        lines.append(f"| {ROW_LABELS.get(row, row)} | {st[row]['rms_body_accel']:.4g} | "
                     f"{best:.4g} | {100 * (st[row]['rms_body_accel'] / best - 1):.1f} % |")
    lines += ["", "## Against the full Pareto front", "",
              "The least RMS acceleration of any state feedback of the continuous ideal-force "
              "car that keeps the design's stationary deflection, tire load and force (H2 "
              "LMI): a design on the (acceleration, deflection, tire load, force) front has "
              "none below it. `none` means no state feedback meets the three at once: the "
              "design is on the front's edge (or past the continuous front by its 1 ms "
              "sampling).", "",
              "| control | stationary accel m/s^2 | least accel at its other values m/s^2 | "
              "gap |", "|---|---|---|---|"]
    for row, best in tables.h2.items():
        acc = st[row]["rms_body_accel"]
        lines.append(f"| {ROW_LABELS.get(row, row)} | {acc:.4g} | "
                     + ("none | on the front |" if best is None else
                        f"{best:.4g} | {100 * (acc / best - 1):+.1f} % |"))
    return lines + [""]


def _front_figure(path: Path, tables: StudyTables) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
    fr = tables.front
    ax.plot(fr["actuator_force"] / 1e3, fr["body_accel"], "k-", lw=1,
            label="front: least accel at each force (state feedback)")
    for row, c in tables.summary.items():
        st = tables.stationary[row]
        lab = ROW_LABELS.get(row, row)
        line = ax.errorbar(c["rms_actuator_force"].mean / 1e3, c["rms_body_accel"].mean,
                           xerr=c["rms_actuator_force"].half_width / 1e3,
                           yerr=c["rms_body_accel"].half_width, fmt="o", capsize=3,
                           label=f"{lab} (records, 95 % interval)")
        ax.plot(st["rms_actuator_force"] / 1e3, st["rms_body_accel"], "x",
                color=line[0].get_color(), ms=8)
    ax.set_xlabel("RMS actuator force [kN]")
    ax.set_ylabel("RMS body acceleration [m/s^2]")
    ax.set_title("Comfort against force (x: stationary value of each design)",
                 fontsize="medium")
    ax.set_xlim(left=0.0)
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="x-small")
    save_figure(fig, path)


def write_study_tables(out: str | Path, tables: StudyTables, *, road_class: str,
                       duration: float) -> list[str]:
    """Write the tables' files into ``out``; return the Markdown for ``table5.md``.

    Parameters
    ----------
    out : str or Path
        The study's (temporary) output folder.
    tables : StudyTables
        :func:`run_study_tables`'s result.
    road_class : str
        ISO 8608 class of the records.
    duration : float
        Record length (s).

    Returns
    -------
    list of str
    """
    out = Path(out)
    write_monte_carlo_csv(out / "monte_carlo.csv", tables.records + tables.sweep_records)
    _write_csv(out / "speed_sweep_ci.csv", _sweep_rows(tables))
    _write_csv(out / "bump_sensitivity.csv",
               [{"label": ROW_LABELS.get(r["row"], r["row"]), **r} for r in tables.bump])
    (out / "fairness.md").write_text("\n".join(_fairness_markdown(tables)), encoding="utf-8")
    _front_figure(out / "fairness_front.png", tables)
    lines = monte_carlo_markdown(tables.summary, tables.road_stationary or tables.stationary,
                                 mc=tables.settings, speed_kmh=tables.speed_kmh,
                                 road_class=road_class, duration=duration,
                                 road_method=tables.road_method)
    return (lines + _check_markdown(tables) + _speed_markdown(tables)
            + _bump_markdown(tables))


def _speed_markdown(tables: StudyTables) -> list[str]:
    pct = int(round(100 * tables.settings.confidence))
    lines = ["## Speed sweep over seeds", "",
             f"{tables.settings.sweep_seeds} seeds per speed, each design made for its speed; "
             f"reductions against PS on the same record, mean +/- {pct} % half-width: "
             "relative (%) and absolute (PS minus the design, SI).", "",
             "| speed km/h | control | accel % | defl % | tire % | accel m/s^2 | defl mm | "
             "tire kN |", "|---|---|---|---|---|---|---|---|"]
    for ln in _sweep_rows(tables):
        if ln["controller"] == ROW_LABELS["passive"]:
            continue
        cells = [f"{ln[f'decline_{k}_pct']:.1f} +/- {ln[f'decline_{k}_pct_half_width']:.1f}"
                 for k in TABLE_INDICATORS]
        cells += [f"{ln[f'reduction_{k}'] * s:.3g} +/- {ln[f'reduction_{k}_half_width'] * s:.2g}"
                  for k, s in zip(TABLE_INDICATORS, (1.0, 1e3, 1e-3))]
        lines.append(f"| {ln['speed_kmh']:g} | {ln['controller']} | " + " | ".join(cells) + " |")
    return lines + [""]


def readme_findings(tables: StudyTables) -> list[str]:
    """The README's findings from the Monte Carlo, the bump peaks, the sweep and fairness.

    Parameters
    ----------
    tables : StudyTables
        The run.

    Returns
    -------
    list of str
        Markdown bullet lines.
    """
    s, st, mc = tables.summary, tables.road_stationary or tables.stationary, tables.settings
    pct = int(round(100 * mc.confidence))
    lines = [f"- Monte Carlo ({mc.n_seeds} seeds, `table5.md`): reductions against PS with "
             f"{pct} % intervals, and the stationary value of the linearised loop:"]
    for row, c in s.items():
        if row == "passive":
            continue
        parts = []
        for k, short in zip(TABLE_INDICATORS, ("accel", "deflection", "tire load")):
            iv = c[f"decline_{k}_pct"]
            parts.append(f"{short} {iv.mean:.1f} +/- {iv.half_width:.1f} % (stationary "
                         f"{decline_ratio(st[row][k], st['passive'][k]):.1f} %)")
        lines.append(f"  - {ROW_LABELS.get(row, row)}: " + ", ".join(parts) + ".")
    for a, b, what in (("fpl", "lqr", "the study's LQR (the normalised grid search)"),
                       ("fpl-paper", "lqr-paper", "the paper-bounds LQR (q1 = 10^3.5, q2 = 0, "
                                                  "q3 = q4 = 7e-4, r = 1e-9)")):
        if a in s and b in s:
            lower, not_lower = _lower(s, a, b)
            verdict = "the paper's ordering (FPL lower in all three) holds" if not not_lower \
                else "the paper's ordering does not hold"
            lines.append(f"- Against {what}: FPL lower in {', '.join(lower) or 'none'}, not "
                         f"lower in {', '.join(not_lower) or 'none'}: {verdict}. The FPL "
                         f"uses {s[a]['rms_actuator_force'].mean / 1e3:.3g} kN RMS force, the "
                         f"LQR {s[b]['rms_actuator_force'].mean / 1e3:.3g} kN (`fairness.md`).")
    if "lqr-at-fpl-force" in s:
        lower, not_lower = _lower(s, "fpl", "lqr-at-fpl-force")
        lines.append(f"- At equal force (the LQR's acceleration weight raised until its "
                     "stationary force RMS is the FPL's) the FPL is lower in "
                     f"{', '.join(lower) or 'none'} and not lower in "
                     f"{', '.join(not_lower) or 'none'}"
                     + (": what the FPL gains over the study's LQR comes with its larger "
                        "force." if not_lower else "."))
    at = {r["row"]: r for r in tables.bump
          if r["height_m"] == 0.11 and abs(r["speed_kmh"] - tables.speed_kmh) < 1e-6}
    if "passive" in at:
        ps = at["passive"]
        parts = []
        for row, r in at.items():
            if row == "passive":
                continue
            parts.append(f"{ROW_LABELS.get(row, row)} " + " / ".join(
                f"{decline_ratio(r[k], ps[k]):+.1f}" for k in
                ("peak_body_accel", "peak_suspension_deflection", "peak_dynamic_tire_load")))
        peak = ps["peak_dynamic_tire_load"]
        raised = [ROW_LABELS.get(row, row) for row, r in at.items()
                  if row != "passive" and r["peak_dynamic_tire_load"] > peak]
        lines.append(
            "- Peaks on the 0.11 m bump (max abs; reduction against PS, %, accel / deflection "
            f"/ tire load): {'; '.join(parts)}. PS peaks: {ps['peak_body_accel']:.3g} m/s^2, "
            f"{1e3 * ps['peak_suspension_deflection']:.3g} mm, "
            f"{ps['peak_dynamic_tire_load'] / 1e3:.3g} kN. The paper's text has the active "
            "designs lowering the peaks; here the peak dynamic tire load is "
            + (f"RAISED above passive by {', '.join(raised)}" if raised else
               "lowered by every active design")
            + " (`table5.md`, bump sensitivity, for other heights and speeds).")
    rows = [ln for ln in _sweep_rows(tables) if ln["controller"] != ROW_LABELS["passive"]]
    for label in dict.fromkeys(ln["controller"] for ln in rows):
        mine = [ln for ln in rows if ln["controller"] == label]
        rel = ", ".join(f"{ln['speed_kmh']:g} km/h {ln['decline_rms_body_accel_pct']:.1f} +/- "
                        f"{ln['decline_rms_body_accel_pct_half_width']:.1f} %" for ln in mine)
        ab = ", ".join(f"{ln['reduction_rms_body_accel']:.2f} +/- "
                       f"{ln['reduction_rms_body_accel_half_width']:.2f}" for ln in mine)
        rels = [ln["decline_rms_body_accel_pct"] for ln in mine]
        hws = [ln["decline_rms_body_accel_pct_half_width"] for ln in mine]
        abss = [ln["reduction_rms_body_accel"] for ln in mine]
        flat = max(rels) - min(rels) <= 2 * max(hws)
        grows = all(b > a for a, b in zip(abss, abss[1:]))
        lines.append(f"- Speed sweep, {label} ({mc.sweep_seeds} seeds per speed): relative "
                     f"acceleration reduction {rel}; absolute (PS minus {label}, m/s^2) {ab}. "
                     "The relative reductions "
                     + ("stay within their intervals of each other" if flat else
                        "change with speed beyond their intervals")
                     + "; the absolute ones " + ("grow with speed" if grows else
                                                 "do not grow steadily with speed")
                     + (", which is what the paper's sentence on speed can mean."
                        if flat and grows else "."))
    return lines
