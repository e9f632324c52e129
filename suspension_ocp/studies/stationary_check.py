"""Monte Carlo records against their stationary prediction, on the ideal-force car.

:func:`stationary_check` runs each study row's ideal-force design (an FPL also
with its fuzzy gains held at the operating point,
:func:`~suspension_ocp.studies.stationary.held_fuzzy_gains`) over the Monte
Carlo seeds and sets the pooled RMS (:func:`rms_interval`) against the
stationary RMS of its linearised loop on the same band-limited road
(:func:`~suspension_ocp.studies.monte_carlo.stationary_indicators`). The study
queues the same tasks (:func:`add_check_records`) next to its others and
assembles the rows with :func:`check_rows`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..sim.simulate import simulate
from .monte_carlo import (
    ROW_LABELS,
    TABLE_INDICATORS,
    Interval,
    MonteCarloSettings,
    build_row,
    record_indicators,
    stationary_indicators,
    t_interval,
)
from .records import record_road
from .stationary import held_fuzzy_gains
from .tasks import Pending, TaskQueue, results

__all__ = ["stationary_check", "rms_interval", "check_design", "add_check_records",
           "check_rows", "stationary_task", "CHECK_CHUNK"]

CHECK_CHUNK = 16
"""Seeds per task of the check's records."""


def stationary_task(row: str, settings: Any, source: Mapping[str, Any],
                     road_method: str) -> dict[str, float]:
    """:func:`stationary_indicators` of ``row`` at the study's speed; worker-safe.

    Parameters
    ----------
    row : str
        A study row.
    settings : StudySettings
        The study's speed and road class.
    source : mapping
        The study's vehicle, actuator and design.
    road_method : str
        ``"filtered-noise"`` or ``"spectral"``.
    """
    return stationary_indicators(row, speed=settings.speed, road_class=settings.road_class,
                                 source=source, road_method=road_method)


def rms_interval(rms: Sequence[float], confidence: float = 0.95) -> Interval:
    """The RMS of pooled records, ``sqrt(mean(rms^2))``, with its interval.

    The mean of the records' mean squares estimates the stationary variance without
    bias (after the run-in); the mean of their RMS values sits below the stationary
    RMS by about ``CV^2 / 8`` of the mean squares' coefficient of variation ``CV``
    (Jensen: about 2 % for 10 s passive records, whose mean square scatters by
    40 %). The half-width is the mean square's mapped by the square root's
    derivative, ``h / (2 sqrt(m))`` (delta method).

    Parameters
    ----------
    rms : sequence of float
        Per-record RMS values.
    confidence : float
        Confidence level.

    Returns
    -------
    Interval
        On the RMS scale (``std`` that of the mean squares mapped the same way).
    """
    ms = t_interval(np.square(np.asarray(rms, dtype=float)), confidence)
    root = float(np.sqrt(ms.mean))
    return Interval(root, ms.half_width / (2 * root), ms.n, ms.std / (2 * root), ms.confidence)


def stationary_check(rows: Sequence[str], settings: Any, mc: MonteCarloSettings,
                     source: Mapping[str, Any] | None = None) -> list[dict[str, Any]]:
    """Monte Carlo against the stationary prediction, on the ideal-force car.

    Each row's ideal-force design (and, for an FPL, the same design with its
    fuzzy gains held at the operating point,
    :func:`~suspension_ocp.studies.stationary.held_fuzzy_gains`) on ``mc.n_seeds``
    records of the study's band-limited road after the run-in,
    against :func:`~suspension_ocp.studies.stationary.band_limited_rms` of its
    linearised loop: whether the mean's interval holds the prediction. An FPL
    as designed (gains scheduled) is predicted by its statistically linearised
    loop (:func:`~suspension_ocp.studies.fpl_statistical.fpl_statistical_linearisation`),
    the equilibrium linearisation kept next to it; held, by the equilibrium
    linearisation (the loop it simulates).

    Parameters
    ----------
    rows : sequence of str
        Study rows with a linear or FPL controller.
    settings : StudySettings
        Road class, step, duration, speed (the road ``"spectral"``).
    mc : MonteCarloSettings
        Seeds, run-in, confidence.
    source : mapping, optional
        The study's vehicle, actuator and design.

    Returns
    -------
    list of dict
        ``{"row", "gains", "indicator", "interval", "predicted", "equilibrium"}``
        (``equilibrium``: the equilibrium linearisation's value where ``predicted``
        is the statistically linearised one, else None).
    """
    source = dict(source or {})
    queue = TaskQueue()
    records = add_check_records(queue, rows, settings, mc, source)
    predicted = {r: queue.add(f"stationary {ROW_LABELS.get(r, r)} on the band-limited road",
                              stationary_task, r, settings, source, "spectral") for r in rows}
    queue.run()
    return check_rows(records, {r: p.result() for r, p in predicted.items()}, mc.confidence)


_HELD = "held at the operating point"
_HELD_BUILT: dict[tuple[Any, ...], Any] = {}


def check_design(row: str, held: bool, settings: Any, source: Mapping[str, Any]) -> Any:
    """The ideal-force design of ``row``, its fuzzy gains held if ``held`` (once per process).

    Parameters
    ----------
    row : str
        A study row.
    held : bool
        Hold an FPL's fuzzy gains at the operating point.
    settings : StudySettings
        The study's speed and road class.
    source : mapping
        The study's vehicle, actuator and design.
    """
    d = build_row(row, ideal_force=True, speed=settings.speed, road_class=settings.road_class,
                  source=source)
    if not held:
        return d
    key = (row, float(settings.speed), str(settings.road_class), repr(sorted(
        (k, repr(v)) for k, v in source.items())))
    if key not in _HELD_BUILT:
        _HELD_BUILT[key] = held_fuzzy_gains(d)
    return _HELD_BUILT[key]


def _check_task(row: str, held: bool, seeds: Sequence[int], settings: Any,
                mc: MonteCarloSettings, source: Mapping[str, Any]) -> list[dict[str, float]]:
    """The check's records of one row and gains case over ``seeds``; worker-safe."""
    design = check_design(row, held, settings, source)
    out = []
    for seed in seeds:
        road = record_road(settings.road_class, float(settings.speed),
                           float(mc.run_in + settings.duration), float(settings.road_dt),
                           int(seed), settings.road_method)
        rec = record_indicators(simulate(design.plant, design.controller, road, dt=design.dt),
                                discard=mc.run_in)
        out.append({k: rec[k] for k in TABLE_INDICATORS})
    return out


def add_check_records(queue: TaskQueue, rows: Sequence[str], settings: Any,
                       mc: MonteCarloSettings, source: Mapping[str, Any]
                       ) -> dict[tuple[str, str], list[Pending]]:
    """Queue the check's records: ``{(row, gains case): chunks}``, an FPL held as well.

    Parameters
    ----------
    queue : TaskQueue
        Where the tasks go.
    rows : sequence of str
        Study rows with a linear or FPL controller.
    settings : StudySettings
        Road class, step, duration, speed.
    mc : MonteCarloSettings
        Seeds and run-in.
    source : mapping
        The study's vehicle, actuator and design.
    """
    out: dict[tuple[str, str], list[Pending]] = {}
    seeds = list(mc.seeds)
    for row in rows:
        d = check_design(row, False, settings, source)
        cases = [("as designed", False)]
        if d.spec.name == "fpl":
            cases.append((_HELD, True))
        for gains, held in cases:
            out[(row, gains)] = [
                queue.add(f"stationary check {ROW_LABELS.get(row, row)} ({gains})", _check_task,
                          row, held, seeds[i:i + CHECK_CHUNK], settings, mc, source)
                for i in range(0, len(seeds), CHECK_CHUNK)]
    return out


def check_rows(records: Mapping[tuple[str, str], Sequence[Pending]],
                predicted: Mapping[str, Mapping[str, float]], confidence: float
                ) -> list[dict[str, Any]]:
    """:func:`stationary_check`'s rows from its records and the rows' stationary values.

    ``predicted[row]`` is :func:`stationary_indicators` on the band-limited road:
    an FPL's scheduled prediction is its statistically linearised loop, and its
    equilibrium linearisation (``equilibrium_rms_*``) predicts it held.

    Parameters
    ----------
    records : mapping
        :func:`add_check_records`'s pending chunks, after the queue ran.
    predicted : mapping
        ``{row: stationary values}``.
    confidence : float
        Confidence level of the intervals.
    """
    out = []
    for (row, gains), parts in records.items():
        recs = results(parts)
        p = predicted[row]
        fpl = "equilibrium_rms_body_accel" in p
        for k in TABLE_INDICATORS:
            eq = p.get(f"equilibrium_{k}")
            out.append({"row": row, "gains": gains, "indicator": k,
                        "interval": rms_interval([r[k] for r in recs], confidence),
                        "predicted": eq if gains == _HELD else p[k],
                        "equilibrium": eq if fpl and gains != _HELD else None})
    return out


