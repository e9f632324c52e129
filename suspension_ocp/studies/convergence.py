"""Numerical convergence of the study's RMS indicators: road step, plant step, duration, seeds.

A Table 5 figure should not move when the road is sampled finer or the plant
integrated with a smaller step. Two road forms are compared:

- ``"filtered-noise"``: the paper's (9), an Ornstein-Uhlenbeck height whose
  velocity is white. Sampled at ``dt`` and interpolated linearly, the road
  velocity is white noise averaged over ``dt``: its variance grows as
  ``1/dt``, and so does the ``c_t dz_r`` part of the dynamic tire load (7).
  The tire-load RMS then depends on the road step by construction; the body
  acceleration and deflection, low-pass in the road velocity, converge.
- ``"spectral"``: the ISO 8608 spectrum (8) inside the band 0.011-2.83 1/m the
  paper names (its physical content: no road wavelength shorter than 0.35 m),
  as a sum of harmonics. Its velocity has finite variance, and every
  indicator converges in the road step.

The study's default road is the spectral one at
:data:`~suspension_ocp.road.DEFAULT_ROAD_DT`; :func:`halving_markdown` shows
what halving that road step and the plant step does to every Table 5 figure.
Every record leaves out the Monte Carlo's run-in
(:attr:`~suspension_ocp.studies.monte_carlo.MonteCarloSettings.run_in`) as the
study does.

To change only the step, each road is made once at the finest step and
decimated: the exact discretisation of (9) decimated is the exact
discretisation at the coarser step (the same realisation), and the spectral
road is the same sum of harmonics sampled less often.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..exceptions import SimulationError
from ..road import RoadProfile, iso8608_road
from ..sim.simulate import simulate
from .monte_carlo import TABLE_INDICATORS, build_row, record_indicators, t_interval

__all__ = ["ROAD_METHODS", "decimated_road", "step_convergence", "duration_convergence",
           "convergence_markdown", "halving_markdown", "HALVING_TARGET_PCT"]

HALVING_TARGET_PCT = 0.5
"""Issue 12's target: halving the road step and the plant step moves no figure by more (%)."""

ROAD_METHODS = ("filtered-noise", "spectral")
"""Road forms compared: the paper's (9) and the band-limited ISO 8608 spectrum."""


def decimated_road(road: RoadProfile, factor: int) -> RoadProfile:
    """Every ``factor``-th sample of ``road``: the same road at a coarser step.

    Parameters
    ----------
    road : RoadProfile
        The fine road.
    factor : int
        Decimation factor (>= 1).

    Returns
    -------
    RoadProfile
    """
    if isinstance(factor, bool) or not isinstance(factor, int) or factor < 1:
        raise SimulationError(f"factor must be an integer >= 1; got {factor!r}")
    meta = {**road.metadata, "decimated_by": factor}
    return RoadProfile(road.time[::factor], road.height[::factor], road.speed, road.name, meta)


def _fine_road(method: str, seed: int, *, road_class: str, speed: float, duration: float,
               dt: float) -> RoadProfile:
    if method not in ROAD_METHODS:
        raise SimulationError(f"method must be one of {', '.join(ROAD_METHODS)}; got "
                              f"{method!r}")
    return iso8608_road(road_class, speed=speed, duration=duration, dt=dt, seed=seed,
                        method=method)


def step_convergence(rows: Sequence[str], *, method: str, seeds: Sequence[int],
                     road_steps: Sequence[float] = (0.01, 0.005, 0.002, 0.001),
                     plant_step_divisors: Sequence[int] = (1, 2), road_class: str = "C",
                     speed: float = 10.0, duration: float = 10.0,
                     source: Mapping[str, Any] | None = None,
                     run_in: float = 0.0) -> list[dict[str, Any]]:
    """Mean RMS indicators over ``seeds`` for each road step and plant step.

    Parameters
    ----------
    rows : sequence of str
        Study rows (:data:`~suspension_ocp.studies.monte_carlo.STUDY_ROWS`).
    method : str
        Road form, one of :data:`ROAD_METHODS`.
    seeds : sequence of int
        Road seeds; every step sees the same realisations.
    road_steps : sequence of float
        Road sample steps (s); each an integer multiple of the finest.
    plant_step_divisors : sequence of int
        The plant step is the design's divided by each (1: the design's).
    road_class : str
        ISO 8608 class.
    speed : float
        Vehicle speed (m/s).
    duration : float
        Record length (s).
    source : mapping, optional
        The study's vehicle, actuator and design.
    run_in : float
        Start of every record left out (s), >= 0; the record is ``run_in +
        duration`` long.

    Returns
    -------
    list of dict
        ``{"row", "method", "road_dt", "plant_dt", <indicator>: mean}`` per case.
    """
    finest = min(road_steps)
    factors = []
    for s in road_steps:
        k = int(round(s / finest))
        if abs(k * finest - s) > 1e-9 * s:
            raise SimulationError(f"road_steps must be integer multiples of the finest "
                                  f"({finest:g} s); got {s:g} s")
        factors.append(k)
    fine = [_fine_road(method, int(sd), road_class=road_class, speed=speed,
                       duration=run_in + duration, dt=finest) for sd in seeds]
    out = []
    for row in rows:
        design = build_row(row, speed=speed, road_class=road_class, source=source)
        for div in plant_step_divisors:
            for s, k in zip(road_steps, factors):
                vals = [record_indicators(simulate(design.plant, design.controller,
                                                   decimated_road(r, k), dt=design.dt / div),
                                          discard=run_in)
                        for r in fine]
                out.append({"row": row, "method": method, "road_dt": s,
                            "plant_dt": design.dt / div,
                            **{key: float(np.mean([v[key] for v in vals]))
                               for key in TABLE_INDICATORS}})
    return out


def duration_convergence(rows: Sequence[str], *, seeds: Sequence[int],
                         durations: Sequence[float] = (10.0, 20.0, 40.0),
                         method: str = "filtered-noise", road_dt: float = 0.01,
                         road_class: str = "C", speed: float = 10.0,
                         source: Mapping[str, Any] | None = None) -> list[dict[str, Any]]:
    """Mean and 95 % interval of the RMS indicators over seeds for each record length.

    Parameters
    ----------
    rows : sequence of str
        Study rows.
    seeds : sequence of int
        Road seeds (at least 2).
    durations : sequence of float
        Record lengths (s).
    method : str
        Road form.
    road_dt : float
        Road step (s).
    road_class : str
        ISO 8608 class.
    speed : float
        Vehicle speed (m/s).
    source : mapping, optional
        The study's vehicle, actuator and design.

    Returns
    -------
    list of dict
        ``{"row", "duration", <indicator>: Interval}`` per case.
    """
    out = []
    for row in rows:
        design = build_row(row, speed=speed, road_class=road_class, source=source)
        for T in durations:
            vals = [record_indicators(simulate(
                design.plant, design.controller,
                iso8608_road(road_class, speed=speed, duration=T, dt=road_dt, seed=int(sd),
                             method=method), dt=design.dt)) for sd in seeds]
            out.append({"row": row, "duration": T,
                        **{k: t_interval([v[k] for v in vals]) for k in TABLE_INDICATORS}})
    return out


def convergence_markdown(steps: Sequence[Mapping[str, Any]],
                         durations: Sequence[Mapping[str, Any]]) -> list[str]:
    """Markdown tables of :func:`step_convergence` and :func:`duration_convergence`.

    Parameters
    ----------
    steps : sequence of mapping
        :func:`step_convergence`'s rows (any methods).
    durations : sequence of mapping
        :func:`duration_convergence`'s rows.

    Returns
    -------
    list of str
    """
    lines = ["| road | control | road step ms | plant step ms | accel m/s^2 | deflection mm | "
             "tire load kN | change vs finest: accel / defl / tire % |",
             "|---|---|---|---|---|---|---|---|"]
    for s in steps:
        ref = min((r for r in steps if r["row"] == s["row"] and r["method"] == s["method"]),
                  key=lambda r: (r["road_dt"], r["plant_dt"]))
        ch = " / ".join(f"{100 * (s[k] / ref[k] - 1):+.2f}" for k in TABLE_INDICATORS)
        lines.append(f"| {s['method']} | {s['row']} | {1e3 * s['road_dt']:g} | "
                     f"{1e3 * s['plant_dt']:g} | {s['rms_body_accel']:.4g} | "
                     f"{1e3 * s['rms_suspension_deflection']:.4g} | "
                     f"{1e-3 * s['rms_dynamic_tire_load']:.4g} | {ch} |")
    lines += ["", "| control | duration s | accel m/s^2 | deflection mm | tire load kN |",
              "|---|---|---|---|---|"]
    for d in durations:
        cells = [f"{d[k].mean * s:.4g} +/- {d[k].half_width * s:.2g}"
                 for k, s in zip(TABLE_INDICATORS, (1.0, 1e3, 1e-3))]
        lines.append(f"| {d['row']} | {d['duration']:g} | " + " | ".join(cells) + " |")
    return lines


def _case(steps: Sequence[Mapping[str, Any]], row: str, road_dt: float,
          plant_dt: float) -> Mapping[str, Any]:
    for s in steps:
        if abs(s["road_dt"] - road_dt) <= 1e-9 * road_dt and \
                abs(s["plant_dt"] - plant_dt) <= 1e-9 * plant_dt:
            return s
    raise SimulationError(f"steps lack the case road step {road_dt:g} s, plant step "
                          f"{plant_dt:g} s of row {row!r}")


def halving_markdown(steps: Sequence[Mapping[str, Any]], *, road_dt: float,
                     target_pct: float = HALVING_TARGET_PCT) -> list[str]:
    """Markdown table: each row's figures at ``road_dt`` and the design's plant step, and
    how far halving the road step, the plant step, or both moves them.

    Parameters
    ----------
    steps : sequence of mapping
        :func:`step_convergence`'s rows of one road method, holding ``road_dt``
        and ``road_dt / 2`` with plant-step divisors 1 and 2.
    road_dt : float
        The study's road step (s).
    target_pct : float
        The largest move allowed (%); the last line says whether every figure met it.

    Returns
    -------
    list of str
    """
    lines = ["| control | accel m/s^2 | deflection mm | tire load kN | halve road step % | "
             "halve plant step % | halve both % |", "|---|---|---|---|---|---|---|"]
    worst = 0.0
    for row in dict.fromkeys(s["row"] for s in steps):
        mine = [s for s in steps if s["row"] == row]
        plant = max(s["plant_dt"] for s in mine)

        base = _case(mine, row, road_dt, plant)
        cells = []
        for r, p in ((road_dt / 2, plant), (road_dt, plant / 2), (road_dt / 2, plant / 2)):
            ch = [100 * (_case(mine, row, r, p)[k] / base[k] - 1) for k in TABLE_INDICATORS]
            worst = max(worst, *(abs(c) for c in ch))
            cells.append(" / ".join(f"{c:+.2f}" for c in ch))
        lines.append(f"| {row} | {base['rms_body_accel']:.4g} | "
                     f"{1e3 * base['rms_suspension_deflection']:.4g} | "
                     f"{1e-3 * base['rms_dynamic_tire_load']:.4g} | " + " | ".join(cells) + " |")
    verdict = "met" if worst <= target_pct else "NOT met"
    return lines + ["", f"Largest move {worst:.2f} %: the {target_pct:g} % target is {verdict}."]
