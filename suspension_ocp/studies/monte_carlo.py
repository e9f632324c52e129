"""Table 5 over many road seeds: means, 95 % confidence intervals, the stationary value.

One 10 s record of a random road is one draw: across seeds the LQR's
acceleration reduction on class C moves by more than ten percentage points.
:func:`run_monte_carlo` runs every study row (a design, or a variant of one,
:data:`STUDY_ROWS`) on ``n_seeds`` independent ISO 8608 records and
:func:`summarise` gives each indicator's mean with a Student-t interval
(:func:`t_interval`): the records are independent and identically
distributed, and the mean of a few tens of RMS values is close to normal.
The decline ratios are paired: each seed's active record is compared with
the passive record on the same road, so road-to-road variation common to both
cancels, and the interval is that of the per-seed ratios.

:func:`stationary_indicators` gives the value the records scatter around
where the closed loop is linear: the design's outer controller linearised at
its operating point on the ideal-force quarter car, the road velocity white
with the ISO 8608 level (discrete Lyapunov equation,
:func:`~suspension_ocp.synthesis.covariance.controller_rms`). It differs from
the hydraulic records' mean by the force loop's lag, the 10 s record starting
at rest, and the tire load's ``c_t dz_r`` term, which the stationary value
leaves out (it has infinite variance under a white road velocity).

Rows and the tuned-FPL hook
---------------------------
:data:`STUDY_ROWS` maps a row name to a builder ``(ideal_force, speed,
road_class, source) -> Design``. The built-in rows are the study's designs,
the paper-bounds LQR (:data:`PAPER_BOUNDS_WEIGHTS`), the FPL built on it, and
the FPL tuned by gradients at the rule FPL's force (``"fpl-tuned"``,
:func:`~suspension_ocp.studies.fpl_tuning.tune_fpl`).
A new row (e.g. ``"my-fpl"``, the FPL of your own tuner) is added with
:func:`register_row`; the study (:func:`~suspension_ocp.studies.study_tables.table_rows`)
then runs it in the Monte Carlo, the stationary column, the fairness table and
the H2 distance like any other. For a tuner returning a design::

    def tuned_fpl_row(ideal_force, speed, road_class, source):
        return tune_fpl(...).design   # a Design built for ideal_force

    register_row("my-fpl", "FPL (my tuner)", tuned_fpl_row)
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from ..comfort import comfort_reactions
from ..exceptions import SimulationError
from ..metrics import decline_ratio
from ..models.quarter_car import quarter_car
from ..sim.memo import memoized
from ..sim.simulate import simulate
from ..synthesis.covariance import closed_loop_rms, controller_rms
from .designs import Design, build_design
from .fpl_statistical import fpl_statistical_linearisation
from .fpl_tuning import tune_fpl
from .records import (
    RECORD_INDICATORS,
    TABLE_INDICATORS,
    hydraulic_power,
    record_indicators,
    record_road,
)
from .stationary import band_limited_rms
from .tasks import Pending, TaskQueue, results

__all__ = ["Interval", "t_interval", "MonteCarloSettings", "PAPER_BOUNDS_WEIGHTS",
           "STUDY_ROWS", "ROW_LABELS", "register_row", "build_row", "record_indicators",
           "hydraulic_power", "run_monte_carlo", "add_monte_carlo", "summarise",
           "stationary_indicators",
           "RECORD_INDICATORS", "TABLE_INDICATORS", "write_monte_carlo_csv", "at_force_weights",
           "monte_carlo_markdown"]

PAPER_BOUNDS_WEIGHTS: dict[str, float] = {
    "q1": 10 ** 3.5, "q2": 0.0, "q3": 7e-4, "q4": 7e-4, "r": 1e-9,
}
"""LQR weights of (30)-(31) inside the paper's printed bounds (section 3.3:
``0 <= q1 <= 1e9``, ``0 <= q2 <= 2800``, the acceleration and wheel-velocity
weights fixed at ``7e-4``), in the units of
:func:`~suspension_ocp.synthesis.lqr.paper_lqr`: ``q1`` on the suspension
deflection (1/m^2), ``q2`` on the tire deflection (1/m^2), ``q3`` on the body
acceleration (s^4/m^2), ``q4`` on the wheel velocity (s^2/m^2), ``r`` on the
force (1/N^2). With these the stationary reductions against passive on class
C at 10 m/s are about 25 / 30 / 25 %, near the paper's LQR row
(``docs/fairness.md``)."""


@dataclasses.dataclass(frozen=True)
class Interval:
    """A sample mean and its two-sided confidence interval ``mean +/- half_width``.

    Attributes
    ----------
    mean : float
        Sample mean.
    half_width : float
        Half-width of the interval (the mean's unit); ``nan`` for one sample.
    n : int
        Number of samples.
    std : float
        Sample standard deviation (``ddof=1``).
    confidence : float
        Confidence level, e.g. 0.95.
    """

    mean: float
    half_width: float
    n: int
    std: float
    confidence: float

    @property
    def low(self) -> float:
        """Lower end of the interval."""
        return self.mean - self.half_width

    @property
    def high(self) -> float:
        """Upper end of the interval."""
        return self.mean + self.half_width

    def covers(self, value: float) -> bool:
        """Whether ``value`` lies inside the interval.

        Parameters
        ----------
        value : float
            The value to test, in the mean's unit.
        """
        return bool(self.low <= value <= self.high)


def t_interval(samples: Any, confidence: float = 0.95) -> Interval:
    """Student-t confidence interval of the mean of independent samples.

    ``mean +/- t_{1 - (1 - c)/2, n - 1} s / sqrt(n)``, ``s`` the sample
    standard deviation: exact for normal samples, and close for means of a
    few tens of samples of any finite-variance distribution.

    Parameters
    ----------
    samples : array_like
        One-dimensional finite samples, at least one.
    confidence : float
        Confidence level in (0, 1).

    Returns
    -------
    Interval
    """
    x = np.asarray(samples, dtype=float)
    if x.ndim != 1 or x.size < 1 or not np.all(np.isfinite(x)):
        raise SimulationError(f"samples must be a non-empty 1-D array of finite numbers; got "
                              f"shape {x.shape}")
    if not (isinstance(confidence, (int, float)) and 0.0 < confidence < 1.0):
        raise SimulationError(f"confidence must be a number in (0, 1); got {confidence!r}")
    n = int(x.size)
    if n == 1:
        return Interval(float(x[0]), math.nan, 1, math.nan, float(confidence))
    s = float(np.std(x, ddof=1))
    t = float(stats.t.ppf(0.5 + 0.5 * confidence, n - 1))
    return Interval(float(np.mean(x)), t * s / math.sqrt(n), n, s, float(confidence))


@dataclasses.dataclass(frozen=True)
class MonteCarloSettings:
    """How many records, which seeds, and the interval asked for.

    Attributes
    ----------
    n_seeds : int
        Records per row (>= 2). Per-seed decline ratios of 10 s class C
        records scatter by 5 to 10 percentage points (standard deviation; the
        deflection's most), so 64 seeds left four of the study's 18 intervals
        between +/-2.0 and +/-2.6 points, and 128 left the tuned FPL's
        deflection at +/-2.1; the default 160 brings every interval inside
        +/-2 (the table says whether every interval met the target).
    first_seed : int
        Seeds ``first_seed .. first_seed + n_seeds - 1``; Table 5's single
        record (seed 2024) is not among the defaults, so the two are independent.
    confidence : float
        Confidence level of the intervals.
    target_half_width : float
        Half-width the decline ratios' intervals should stay within
        (percentage points); the table says which do not.
    sweep_seeds : int
        Records per row and speed of the speed sweep (>= 2).
    run_in : float
        Start of every record left out (s), >= 0: each record is simulated
        for ``run_in`` plus the study's duration and its values are taken on
        the last ``duration`` seconds. A record starts at rest, and the
        lightly damped passive body needs a few of its periods (about 1 s
        each) to reach its stationary variance: from rest, 10 s records of
        the passive car sit about 10 % below the stationary acceleration.
        Default 2 s, beyond which the mean moves by less than its interval;
        0 gives the paper's records from rest.
    """

    n_seeds: int = 160
    first_seed: int = 0
    confidence: float = 0.95
    target_half_width: float = 2.0
    sweep_seeds: int = 16
    run_in: float = 2.0

    def __post_init__(self) -> None:
        if isinstance(self.run_in, bool) or not isinstance(self.run_in, (int, float)) or \
                not 0.0 <= self.run_in < math.inf:
            raise SimulationError(f"run_in must be a finite number >= 0 s (the start of every "
                                  f"record left out); got {self.run_in!r}")
        for name in ("n_seeds", "sweep_seeds"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 2:
                raise SimulationError(f"{name} must be an integer >= 2 (records); got {v!r}")
        if isinstance(self.first_seed, bool) or not isinstance(self.first_seed, int) or \
                self.first_seed < 0:
            raise SimulationError(f"first_seed must be an integer >= 0; got {self.first_seed!r}")
        if not 0.0 < self.confidence < 1.0:
            raise SimulationError(f"confidence must be in (0, 1); got {self.confidence!r}")
        if not self.target_half_width > 0:
            raise SimulationError("target_half_width must be > 0 percentage points; got "
                                  f"{self.target_half_width!r}")

    @property
    def seeds(self) -> list[int]:
        """The Table 5 seeds."""
        return list(range(self.first_seed, self.first_seed + self.n_seeds))


# ------------------------------------------------------------------------- rows

RowBuilder = Callable[[bool, float, str, Mapping[str, Any]], Design]


def _design_row(name: str, weights: Mapping[str, float] | None = None) -> RowBuilder:
    def build(ideal_force: bool, speed: float, road_class: str,
              source: Mapping[str, Any]) -> Design:
        spec = source.get("design")
        vehicle = spec.vehicle if spec is not None else source.get("vehicle")
        actuator = spec.actuator if spec is not None else source.get("actuator")
        kw: dict[str, Any] = dict(speed=speed, road_class=road_class,
                                  ideal_force=ideal_force, vehicle=vehicle,
                                  actuator=None if name == "passive" else actuator)
        if weights is not None:
            kw["weights"] = dict(weights)
        elif spec is not None and spec.name == name:
            kw.update(weights=spec.weights, impedance=spec.impedance,
                      position_gains=spec.position_gains,
                      washout_frequency=spec.washout_frequency)
            if not ideal_force:
                kw["force_loop_gain"] = spec.force_loop_gain
        return build_design(name, **{k: v for k, v in kw.items()
                                     if v is not None or k in ("vehicle", "actuator")})
    return build


def _tuned_fpl_row(ideal_force: bool, speed: float, road_class: str,
                   source: Mapping[str, Any]) -> Design:
    """The FPL tuned by gradients (:func:`~suspension_ocp.studies.fpl_tuning.tune_fpl`).

    Same vehicle, actuator, design road and force budget (the rule FPL's RMS
    force) as the ``"fpl"`` row, so the two compare at equal force.
    """
    spec = source.get("design")
    vehicle = spec.vehicle if spec is not None else source.get("vehicle")
    actuator = spec.actuator if spec is not None else source.get("actuator")
    return tune_fpl(vehicle, actuator=actuator, road_class=road_class, speed=speed,
                    ideal_force=ideal_force)


STUDY_ROWS: dict[str, RowBuilder] = {
    "passive": _design_row("passive"),
    "lqr": _design_row("lqr"),
    "fpl": _design_row("fpl"),
    "lqr-paper": _design_row("lqr", PAPER_BOUNDS_WEIGHTS),
    "fpl-paper": _design_row("fpl", PAPER_BOUNDS_WEIGHTS),
    "fpl-tuned": _tuned_fpl_row,
}
"""Row name -> builder ``(ideal_force, speed, road_class, source) -> Design``;
``source`` holds the study's ``vehicle``, ``actuator`` and ``design`` (a design
file's contents). Extend it with :func:`register_row`."""

ROW_LABELS: dict[str, str] = {
    "passive": "PS", "lqr": "LQR", "fpl": "FPL", "lqg": "LQG",
    "lqr-paper": "LQR (paper bounds)", "fpl-paper": "FPL (on paper-bounds LQR)",
    "fpl-tuned": "FPL (tuned by gradients)",
}
"""Display names of the rows."""


_BUILT: dict[tuple[Any, ...], Design] = {}


def register_row(name: str, label: str, builder: RowBuilder) -> None:
    """Add a study row, e.g. a tuned FPL, to :data:`STUDY_ROWS`.

    Parameters
    ----------
    name : str
        Row name (``"my-fpl"``); a name already there is refused.
    label : str
        Display name in tables and figures.
    builder : callable
        ``(ideal_force: bool, speed: float, road_class: str, source: Mapping)
        -> Design``; it must be importable in worker processes (a module-level
        function) when the study runs with ``jobs > 1``.
    """
    if not isinstance(name, str) or not name or name in STUDY_ROWS:
        raise SimulationError(f"name must be a new row name (not one of "
                              f"{', '.join(STUDY_ROWS)}); got {name!r}")
    if not callable(builder):
        raise SimulationError(f"builder must be callable; got {type(builder).__name__}")
    STUDY_ROWS[name] = builder
    ROW_LABELS[name] = str(label)


def build_row(name: str, *, ideal_force: bool = False, speed: float = 10.0,
              road_class: str = "C", source: Mapping[str, Any] | None = None) -> Design:
    """Build one study row's design.

    Parameters
    ----------
    name : str
        A key of :data:`STUDY_ROWS`.
    ideal_force : bool
        The ideal-force car instead of the hydraulic cylinder.
    speed : float
        Design speed (m/s).
    road_class : str
        Design road class.
    source : mapping, optional
        ``{"vehicle", "actuator", "design"}`` of the study (default the paper's).

    Returns
    -------
    Design
        Built once per process for each row, case and source, then reused.
    """
    if name not in STUDY_ROWS:
        raise SimulationError(f"unknown study row {name!r}; valid rows are: "
                              f"{', '.join(STUDY_ROWS)}")
    source = dict(source or {})
    # One design object per row and case in a process: simulate() reuses the roll-out it
    # built for that plant and controller, and forked workers inherit the designs.
    key = (name, bool(ideal_force), float(speed), str(road_class), _source_key(source))
    design = _BUILT.get(key)
    if design is None:
        design = _BUILT[key] = STUDY_ROWS[name](ideal_force, speed, road_class, source)
    return design


def _chunk_task(row: str, speed: float, seeds: Sequence[int], settings: Any,
                source: Mapping[str, Any], run_in: float) -> list[dict[str, Any]]:
    """One row at one speed over a few seeds; plain data in and out (worker-safe)."""
    design = build_row(row, speed=speed, road_class=settings.road_class, source=source)
    actuator = design.spec.actuator if design.spec is not None else None
    rows = []
    for seed in seeds:
        road = record_road(settings.road_class, float(speed),
                           float(run_in + settings.duration), float(settings.road_dt),
                           int(seed), settings.road_method)
        res = simulate(design.plant, design.controller, road, dt=design.dt)
        rows.append({"row": row, "speed_kmh": round(speed * 3.6, 6), "seed": int(seed),
                     **record_indicators(res, actuator, discard=run_in)})
    return rows


def run_monte_carlo(rows: Iterable[str], settings: Any, *, seeds: Sequence[int],
                    speeds: Sequence[float] | None = None,
                    source: Mapping[str, Any] | None = None,
                    executor: Executor | None = None, chunk: int = 10,
                    progress: Any = None, run_in: float = 0.0) -> list[dict[str, Any]]:
    """Every row on every seed (and speed): one dict of indicators per record.

    Parameters
    ----------
    rows : iterable of str
        Keys of :data:`STUDY_ROWS`; must include ``"passive"`` for the ratios.
    settings : StudySettings
        Road class, duration, road step, and the speed when ``speeds`` is None.
    seeds : sequence of int
        Road seeds.
    speeds : sequence of float, optional
        Vehicle speeds (m/s); each row is designed for each speed. Default
        ``[settings.speed]``.
    source : mapping, optional
        ``{"vehicle", "actuator", "design"}`` of the study.
    executor : concurrent.futures.Executor, optional
        Runs the chunks (e.g. a ``ProcessPoolExecutor``); default here.
    chunk : int
        Seeds per task (>= 1): each task builds its design once.
    progress : Progress, optional
        Advanced once per task.
    run_in : float
        Start of every record left out (s), >= 0 (:attr:`MonteCarloSettings.run_in`):
        each road is ``run_in + settings.duration`` long and the values are
        those of its last ``settings.duration`` seconds.

    Returns
    -------
    list of dict
        ``{"row", "speed_kmh", "seed", <RECORD_INDICATORS>}``, ordered by speed,
        row and seed.
    """
    queue = TaskQueue()
    parts = add_monte_carlo(queue, rows, settings, seeds=seeds, speeds=speeds, source=source,
                            chunk=chunk, run_in=run_in)
    queue.run(executor=executor, progress=progress)
    return results(parts)


def add_monte_carlo(queue: TaskQueue, rows: Iterable[str], settings: Any, *,
                    seeds: Sequence[int], speeds: Sequence[float] | None = None,
                    source: Mapping[str, Any] | None = None, chunk: int = 10,
                    run_in: float = 0.0) -> list[Pending]:
    """Queue :func:`run_monte_carlo`'s chunks on ``queue``; the same arguments.

    Parameters
    ----------
    queue : TaskQueue
        Where the chunks go (:mod:`~suspension_ocp.studies.tasks`).
    rows, settings, seeds, speeds, source, chunk, run_in
        As :func:`run_monte_carlo`.

    Returns
    -------
    list of Pending
        One per chunk, ordered by speed, row and seed; ``results(...)`` of it
        is :func:`run_monte_carlo`'s list.
    """
    rows = list(rows)
    if "passive" not in rows:
        raise SimulationError("rows must include 'passive' (the decline ratios' reference)")
    for r in rows:
        if r not in STUDY_ROWS:
            raise SimulationError(f"unknown study row {r!r}; valid rows are: "
                                  f"{', '.join(STUDY_ROWS)}")
    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise SimulationError(f"chunk must be an integer >= 1; got {chunk!r}")
    if isinstance(run_in, bool) or not isinstance(run_in, (int, float)) or \
            not 0.0 <= run_in < math.inf:
        raise SimulationError(f"run_in must be a finite number >= 0 s; got {run_in!r}")
    speeds = [settings.speed] if speeds is None else list(speeds)
    source = dict(source or {})
    seeds = [int(s) for s in seeds]
    return [queue.add(f"Monte Carlo {ROW_LABELS.get(r, r)} at {3.6 * v:g} km/h", _chunk_task,
                      r, v, seeds[i:i + chunk], settings, source, float(run_in))
            for v in speeds for r in rows for i in range(0, len(seeds), chunk)]


def summarise(records: Sequence[Mapping[str, Any]], *, confidence: float = 0.95
              ) -> dict[float, dict[str, dict[str, Interval]]]:
    """Means and intervals of every indicator and every paired decline ratio.

    Parameters
    ----------
    records : sequence of mapping
        :func:`run_monte_carlo`'s records.
    confidence : float
        Confidence level.

    Returns
    -------
    dict
        ``{speed_kmh: {row: {indicator: Interval, "decline_<indicator>_pct":
        Interval}}}``; the decline ratios (%, :func:`~suspension_ocp.metrics.decline_ratio`)
        pair each seed with the passive record of the same seed and speed, for
        every RMS and peak indicator.
    """
    out: dict[float, dict[str, dict[str, Interval]]] = {}
    speeds = sorted({r["speed_kmh"] for r in records})
    for v in speeds:
        at = [r for r in records if r["speed_kmh"] == v]
        passive = {r["seed"]: r for r in at if r["row"] == "passive"}
        out[v] = {}
        for row in dict.fromkeys(r["row"] for r in at):
            mine = [r for r in at if r["row"] == row]
            cell = {k: t_interval([r[k] for r in mine], confidence)
                    for k in RECORD_INDICATORS if all(math.isfinite(r[k]) for r in mine)}
            if row != "passive":
                for k in RECORD_INDICATORS:
                    if not (k.startswith(("rms_", "peak_")) and "actuator" not in k):
                        continue
                    ratios = [decline_ratio(r[k], passive[r["seed"]][k]) for r in mine]
                    cell[f"decline_{k}_pct"] = t_interval(ratios, confidence)
            out[v][row] = cell
    return out


def stationary_indicators(row: str, *, speed: float, road_class: str,
                          source: Mapping[str, Any] | None = None,
                          road_method: str = "filtered-noise") -> dict[str, float]:
    """Stationary RMS of a row's linearised loop on the ideal-force car (Lyapunov).

    The row's outer controller at its 1 ms period, linearised at its operating
    point (``Controller.linearize()``; the FPL's fuzzy gains frozen there), on
    the linearised quarter car with an ideal force actuator, the road velocity
    white at the ISO 8608 level of ``road_class``
    (:func:`~suspension_ocp.synthesis.covariance.controller_rms`; the passive
    car by :func:`~suspension_ocp.synthesis.covariance.closed_loop_rms`).

    Parameters
    ----------
    row : str
        A key of :data:`STUDY_ROWS`.
    speed : float
        Vehicle speed (m/s).
    road_class : str
        ISO 8608 class.
    source : mapping, optional
        The study's vehicle, actuator and design.
    road_method : str
        ``"filtered-noise"`` (default): the white road velocity of (9), the
        Lyapunov values above (the synthesis's, the H2 front's). ``"spectral"``:
        the band-limited road the study simulates by default, by the frequency
        integral of :func:`~suspension_ocp.studies.stationary.band_limited_rms`
        over the same linearised loop, every quantity as the simulator records it
        (the tire load with its ``c_t dz_r`` term, finite on this road). An FPL's
        fuzzy gains there are statistically linearised
        (:func:`~suspension_ocp.studies.fpl_statistical.fpl_statistical_linearisation`:
        Booton's equivalent gains under the loop's own Gaussian error statistics),
        and its equilibrium linearisation's values come as ``equilibrium_rms_*``.

    Returns
    -------
    dict
        ``{"rms_body_accel", "rms_suspension_deflection", "rms_dynamic_tire_load",
        "rms_actuator_force"}`` (SI); under ``"filtered-noise"`` the tire load
        without its ``c_t dz_r`` term; an FPL under ``"spectral"`` adds the same
        keys prefixed ``equilibrium_`` (the gains at zero error).
    """
    if road_method not in ("filtered-noise", "spectral"):
        raise SimulationError(f"road_method must be 'filtered-noise' or 'spectral'; got "
                              f"{road_method!r}")
    design = build_row(row, ideal_force=True, speed=speed, road_class=road_class,
                       source=source)
    if road_method == "spectral":
        if row == "passive":
            plant, lin = quarter_car(design.spec.vehicle).linearize(), None
        elif design.spec is not None and design.spec.name == "fpl":
            sl = fpl_statistical_linearisation(design, roughness=road_class, speed=speed)
            return {**{f"rms_{k}": float(v) for k, v in sl.rms.items()},
                    **{f"equilibrium_rms_{k}": float(v) for k, v in sl.equilibrium_rms.items()}}
        else:
            plant, lin = design.margin_plant, design.margin_controller.linearize()
        rms = band_limited_rms(plant, lin, roughness=road_class, speed=speed)
    elif row == "passive":
        sys = quarter_car(design.spec.vehicle).linearize()
        rms = closed_loop_rms(sys, np.zeros((1, sys.n_states)), roughness=road_class,
                              speed=speed)
    else:
        rms = controller_rms(design.margin_plant, design.margin_controller.linearize(),
                             roughness=road_class, speed=speed)
    return {f"rms_{k}": float(v) for k, v in rms.items()}


# ------------------------------------------------------------------- writers

def write_monte_carlo_csv(path: str | Path, records: Sequence[Mapping[str, Any]]) -> Path:
    """Every record (one row per design, speed and seed) as CSV.

    Parameters
    ----------
    path : str or Path
        Output file.
    records : sequence of mapping
        :func:`run_monte_carlo`'s records.

    Returns
    -------
    Path
    """
    path = Path(path)
    fields = ["row", "label", "speed_kmh", "seed", *RECORD_INDICATORS]
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields)
        writer.writeheader()
        for r in records:
            writer.writerow({"label": ROW_LABELS.get(r["row"], r["row"]), **r})
    return path


def _pm(iv: Interval | None, scale: float = 1.0, digits: int = 4) -> str:
    if iv is None:
        return "-"
    return f"{iv.mean * scale:.{digits}g} +/- {iv.half_width * scale:.2g}"


def monte_carlo_markdown(summary: Mapping[str, Mapping[str, Interval]],
                         stationary: Mapping[str, Mapping[str, float]], *,
                         mc: MonteCarloSettings, speed_kmh: float, road_class: str,
                         duration: float, road_method: str = "filtered-noise") -> list[str]:
    """Table 5's Monte Carlo section in Markdown: means, intervals, stationary column.

    Parameters
    ----------
    summary : mapping
        ``summarise(...)[speed_kmh]``.
    stationary : mapping
        ``{row: stationary_indicators(row, ...)}``.
    mc : MonteCarloSettings
        The settings the records were made with.
    speed_kmh : float
        Vehicle speed (km/h).
    road_class : str
        ISO 8608 class.
    duration : float
        Record length (s), after the run-in.
    road_method : str
        The records' road, which says how ``stationary`` was computed.

    Returns
    -------
    list of str
        Markdown lines.
    """
    pct = int(round(100 * mc.confidence))
    lines = [f"## Class {road_class} road over {mc.n_seeds} seeds (Monte Carlo)", "",
             f"Mean over seeds {mc.first_seed}..{mc.first_seed + mc.n_seeds - 1} of "
             f"{duration:g} s records at {speed_kmh:g} km/h, "
             + (f"each after a {mc.run_in:g} s run-in left out (a record starts at rest), "
                if mc.run_in > 0 else "from rest, ")
             + f"with the {pct} % Student-t "
             "interval of the mean (`mean +/- half-width`). Decline ratios are paired: each "
             "seed against PS on the same road. `stationary` is the linearised outer loop "
             "on the ideal-force car " + (
                 "under a white road velocity (discrete Lyapunov equation); its tire load "
                 "leaves out the `c_t dz_r` term." if road_method == "filtered-noise" else
                 "under the records' band-limited road, by the frequency integral of its "
                 "flat road-velocity spectrum over the band (`studies/stationary.py`), every "
                 "quantity as the records hold it (the tire load with `c_t dz_r`). The "
                 "records run on the hydraulic cylinder behind its force loop, which the "
                 "ideal-force loop does not see. An FPL's stationary value is its loop with "
                 "the fuzzy gains statistically linearised (Booton's equivalent gains under "
                 "the loop's own Gaussian error statistics, by fixed point, "
                 "`studies/fpl_statistical.py`), the equilibrium linearisation's (the gains "
                 "at zero error) in brackets."),
             "",
             "| control | accel m/s^2 | deflection mm | tire load kN | force RMS kN | "
             "stationary accel / defl mm / tire kN / force kN |",
             "|---|---|---|---|---|---|"]
    for row, cell in summary.items():
        st = stationary.get(row, {})
        scales = (("rms_body_accel", 1), ("rms_suspension_deflection", 1e3),
                  ("rms_dynamic_tire_load", 1e-3), ("rms_actuator_force", 1e-3))
        st_txt = " / ".join(f"{st[k] * s:.4g}" for k, s in scales) if st else "-"
        if st and f"equilibrium_{scales[0][0]}" in st:
            st_txt += " (" + " / ".join(f"{st['equilibrium_' + k] * s:.4g}"
                                        for k, s in scales) + ")"
        lines.append(f"| {ROW_LABELS.get(row, row)} | {_pm(cell.get('rms_body_accel'))} | "
                     f"{_pm(cell.get('rms_suspension_deflection'), 1e3)} | "
                     f"{_pm(cell.get('rms_dynamic_tire_load'), 1e-3)} | "
                     f"{_pm(cell.get('rms_actuator_force'), 1e-3)} | {st_txt} |")
    lines += ["", "| decline vs PS, % | accel | stationary | deflection | stationary | "
                  "tire load | stationary |", "|---|---|---|---|---|---|---|"]
    wide = []
    ps_st = stationary.get("passive", {})
    for row, cell in summary.items():
        if row == "passive":
            continue
        cells = []
        for k in TABLE_INDICATORS:
            iv = cell[f"decline_{k}_pct"]
            if iv.half_width > mc.target_half_width:
                wide.append(f"{ROW_LABELS.get(row, row)} {k}")
            cells.append(f"{iv.mean:.2f} +/- {iv.half_width:.2f}")
            st = stationary.get(row, {})
            cells.append(f"{decline_ratio(st[k], ps_st[k]):.2f}" if st and ps_st else "-")
        lines.append(f"| {ROW_LABELS.get(row, row)} | " + " | ".join(cells) + " |")
    lines += ["", f"Target: every decline ratio's interval within +/-{mc.target_half_width:g} "
                  "percentage points: " + ("met." if not wide else
                                           "NOT met for " + ", ".join(wide) +
                                           " (raise --seeds).")]
    lines += ["", "Peaks (max abs over the record), ISO 2631-1 comfort (W_k-weighted RMS, "
                  "VDV) and hydraulic power (supply pressure x supply flow), means with "
                  f"{pct} % intervals:", "",
              "| control | peak accel m/s^2 | peak defl mm | peak tire kN | a_w m/s^2 | "
              "VDV m/s^1.75 | peak force kN | power kW | comfort (ISO 2631-1 Annex C) |",
              "|---|---|---|---|---|---|---|---|---|"]
    for row, cell in summary.items():
        lines.append(
            f"| {ROW_LABELS.get(row, row)} | {_pm(cell.get('peak_body_accel'))} | "
            f"{_pm(cell.get('peak_suspension_deflection'), 1e3)} | "
            f"{_pm(cell.get('peak_dynamic_tire_load'), 1e-3)} | "
            f"{_pm(cell.get('rms_weighted_body_accel'))} | {_pm(cell.get('vdv_body_accel'))} | "
            f"{_pm(cell.get('peak_actuator_force'), 1e-3)} | "
            f"{_pm(cell.get('hydraulic_power'), 1e-3)} | {_comfort(cell)} |")
    return lines + ["", "Comfort: the likely reactions the standard's Annex C gives for the "
                        "mean a_w (its ranges overlap, so a value may carry two labels).", ""]


def _comfort(cell: Mapping[str, Any]) -> str:
    """ISO 2631-1 Annex C labels of a row's mean weighted acceleration."""
    aw = cell.get("rms_weighted_body_accel")
    if aw is None or not math.isfinite(aw.mean):
        return "-"
    return " / ".join(comfort_reactions(max(aw.mean, 0.0)))


# ------------------------------------------------------- rows at equal force

_AT_FORCE: dict[tuple[str, float, str, str], dict[str, float]] = {}


def _source_key(source: Mapping[str, Any]) -> str:
    return repr(sorted((k, repr(v)) for k, v in source.items()))


def _force_of(name: str, road_class: str, speed: float, source: Mapping[str, Any]
              ) -> Callable[[dict[str, float]], float]:
    """``weights -> stationary force RMS (N)`` of design ``name`` built on them."""
    def force(weights: dict[str, float]) -> float:
        d = _design_row(name, weights)(True, speed, road_class, source)
        return controller_rms(d.margin_plant, d.margin_controller.linearize(),
                              roughness=road_class, speed=speed)["actuator_force"]
    return force


def at_force_weights(row: str, *, speed: float, road_class: str,
                     source: Mapping[str, Any] | None = None) -> dict[str, float]:
    """LQR weights of an equal-force row: ``"lqr-at-fpl-force"`` or ``"fpl-at-lqr-force"``.

    ``"lqr-at-fpl-force"``: the study's LQR weights with ``r`` rescaled until
    the LQR's stationary force RMS equals the FPL's; ``"fpl-at-lqr-force"``:
    the FPL's LQG weights rescaled until the FPL's equals the LQR's
    (:func:`~suspension_ocp.studies.fairness.weights_at_force`, on the
    ideal-force loops of :func:`stationary_indicators`). Cached per process.

    Parameters
    ----------
    row : str
        ``"lqr-at-fpl-force"`` or ``"fpl-at-lqr-force"``.
    speed : float
        Vehicle speed (m/s).
    road_class : str
        ISO 8608 class.
    source : mapping, optional
        The study's vehicle, actuator and design.

    Returns
    -------
    dict
        ``{"q1", "q2", "q3", "q4", "r"}``.
    """
    from .fairness import weights_at_force

    source = dict(source or {})
    key = (row, float(speed), str(road_class), _source_key(source))
    if key not in _AT_FORCE:
        mine, other = {"lqr-at-fpl-force": ("lqr", "fpl"),
                       "fpl-at-lqr-force": ("fpl", "lqr")}[row]

        def search() -> dict[str, float]:
            base = build_row(mine, ideal_force=True, speed=speed, road_class=road_class,
                             source=source).spec.weights
            target = stationary_indicators(other, speed=speed, road_class=road_class,
                                           source=source)["rms_actuator_force"]
            return weights_at_force(base, target, _force_of(mine, road_class, speed, source))
        # a search over designs, kept across processes as the LQR weight search is
        _AT_FORCE[key] = memoized("at_force_weights",
                                  (row, float(speed), str(road_class), source), search)
    return dict(_AT_FORCE[key])


def _at_force_row(row: str, name: str) -> RowBuilder:
    def build(ideal_force: bool, speed: float, road_class: str,
              source: Mapping[str, Any]) -> Design:
        w = at_force_weights(row, speed=speed, road_class=road_class, source=source)
        return _design_row(name, w)(ideal_force, speed, road_class, source)
    return build


STUDY_ROWS["lqr-at-fpl-force"] = _at_force_row("lqr-at-fpl-force", "lqr")
STUDY_ROWS["fpl-at-lqr-force"] = _at_force_row("fpl-at-lqr-force", "fpl")
ROW_LABELS["lqr-at-fpl-force"] = "LQR at FPL's force"
ROW_LABELS["fpl-at-lqr-force"] = "FPL at LQR's force"
