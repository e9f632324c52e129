"""Faults as simulation options, and the degradation study of a design under each.

A fault is written as a short spec (the CLI's ``--fault SPEC``, repeatable)::

    bias:SIGNAL=VALUE@START       sensor offset, VALUE in the signal's unit
    drift:SIGNAL=RATE@START       drifting sensor zero, RATE in unit per second
    stuck:SIGNAL@START            the sensor holds its last value for good
    dropout:SIGNAL@START+DURATION the last value held for DURATION seconds
    noise:SIGNAL=STD              extra white noise (std in the signal's unit), whole run
    delay:SECONDS                 loop delay of every measurement, 0-0.02 s
    supply:FRACTION@START         supply pressure falls to FRACTION * p_s (hydraulic)
    valve@START                   the servo valve's spool jams where it is (hydraulic)

``@START`` may be left out (0 s). SIGNAL is a plant output
(``suspension_deflection``, ``body_accel``...). :func:`parse_fault` reads one
spec, :func:`apply_faults` turns a list into the faulty plant
(:mod:`~suspension_ocp.models.faults`), the faulty controller
(:mod:`~suspension_ocp.control.faults`) and the sensor noise, and
:func:`run_fault_study` runs one design under each fault and tabulates what
each does to the three indicators, lift-off, saturation and whether the run
stays physical (the divergence guard, :mod:`~suspension_ocp.sim.guard`).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..control.base import Controller
from ..control.faults import MAX_LOOP_DELAY, SensorFault, with_sensor_faults
from ..exceptions import DivergenceError, SimulationError
from ..labels import strip_unit
from ..models.faults import stuck_valve, supply_loss
from ..models.plant import Plant
from ..outputs import atomic_directory
from ..road import RoadProfile
from ..sim.simulate import simulate
from ..version import __version__

__all__ = [
    "Fault",
    "FAULT_KINDS",
    "FAULT_SYNTAX",
    "DEFAULT_FAULTS",
    "FAULTS_WRITER",
    "FaultedLoop",
    "parse_fault",
    "apply_faults",
    "run_fault_study",
    "write_fault_study",
    "format_table",
]

FAULT_KINDS = ("bias", "drift", "stuck", "dropout", "noise", "delay", "supply", "valve")
"""The kinds of :class:`Fault`."""

FAULT_SYNTAX = ("bias:SIGNAL=VALUE@T, drift:SIGNAL=RATE@T, stuck:SIGNAL@T, "
                "dropout:SIGNAL@T+DURATION, noise:SIGNAL=STD, delay:SECONDS (<= 0.02), "
                "supply:FRACTION@T, valve@T; @T optional (0 s)")
"""One line of the spec syntax, for help texts and error messages."""

FAULTS_WRITER = "suspension-ocp faults"
"""Marker of a folder written by :func:`write_fault_study`."""

DEFAULT_FAULTS = (
    "bias:suspension_deflection=0.005@1",
    "drift:suspension_deflection=0.002@1",
    "stuck:body_velocity@1",
    "dropout:body_velocity@1+0.5",
    "noise:body_accel=0.5",
    "delay:0.005",
    "delay:0.02",
    "supply:0.5@1",
    "valve@1",
)
"""The study's faults: a 5 mm deflection offset, a 2 mm/s drift, a stuck and a dropped
(0.5 s) body-velocity sensor, 0.5 m/s^2 accelerometer noise, 5 and 20 ms loop delays,
half the supply pressure, a jammed spool; each from 1 s on."""

_NUMBER = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_SPEC = re.compile(
    rf"^(?P<kind>[a-z]+)(?::(?P<arg>[A-Za-z_][A-Za-z0-9_]*|{_NUMBER}))?"
    rf"(?:=(?P<value>{_NUMBER}))?(?:@(?P<start>{_NUMBER})(?:\+(?P<duration>{_NUMBER}))?)?$")


@dataclasses.dataclass(frozen=True)
class Fault:
    """One fault, as data (what :func:`parse_fault` reads).

    Parameters
    ----------
    kind : str
        One of :data:`FAULT_KINDS`.
    signal : str
        The measured output (sensor faults and noise); ``""`` otherwise.
    value : float
        bias (signal unit), drift (unit/s), noise std (unit), delay (s), supply
        fraction (-); 0 for stuck, dropout and valve.
    start : float
        Time the fault begins (s).
    duration : float
        A dropout's length (s); ``inf`` otherwise.
    spec : str
        The text it was read from.
    """

    kind: str
    signal: str = ""
    value: float = 0.0
    start: float = 0.0
    duration: float = math.inf
    spec: str = ""


def _bad(spec: str, why: str) -> SimulationError:
    return SimulationError(f"--fault {spec!r}: {why}; the syntax is {FAULT_SYNTAX}")


def parse_fault(spec: str) -> Fault:
    """Read one fault spec (module docstring), e.g. ``"stuck:body_accel@2.0"``.

    Parameters
    ----------
    spec : str
        The spec.

    Returns
    -------
    Fault

    Raises
    ------
    SimulationError
        Naming the spec, what is wrong and the syntax.
    """
    if not isinstance(spec, str):
        raise SimulationError(f"a fault spec must be a str; got {type(spec).__name__} {spec!r}")
    m = _SPEC.match(spec.strip())
    if m is None:
        raise _bad(spec, "not a fault spec")
    kind, arg, value, start, duration = m.group("kind", "arg", "value", "start", "duration")
    if kind not in FAULT_KINDS:
        raise _bad(spec, f"unknown kind {kind!r} (one of {', '.join(FAULT_KINDS)})")
    num = float(value) if value is not None else None
    t0 = float(start) if start is not None else 0.0
    dur = float(duration) if duration is not None else math.inf
    if not (math.isfinite(t0) and t0 >= 0.0):
        raise _bad(spec, f"the start must be a time >= 0 s; got {start}")
    if duration is not None and kind != "dropout":
        raise _bad(spec, "+DURATION applies to a dropout only")
    is_name = arg is not None and re.fullmatch(r"[A-Za-z_]\w*", arg) is not None
    if kind in ("bias", "drift", "stuck", "dropout", "noise"):
        if not is_name:
            raise _bad(spec, f"a {kind} fault names a signal ({kind}:SIGNAL...)")
        if kind in ("bias", "drift", "noise") and num is None:
            raise _bad(spec, f"a {kind} fault needs =VALUE")
        if kind in ("stuck", "dropout") and num is not None:
            raise _bad(spec, f"a {kind} fault holds the last value and takes no =VALUE")
        if kind == "dropout" and not (math.isfinite(dur) and dur > 0.0):
            raise _bad(spec, "a dropout needs +DURATION > 0 s (use stuck for good)")
        if kind == "noise" and (start is not None or not (num is not None and num >= 0.0
                                                          and math.isfinite(num))):
            raise _bad(spec, "noise takes a std >= 0 and lasts the whole run (no @START)")
        if num is not None and not math.isfinite(num):
            raise _bad(spec, f"the value must be finite; got {value}")
        return Fault(kind, arg, num or 0.0, t0, dur, spec)
    if value is not None:
        raise _bad(spec, f"{kind} takes no =VALUE")
    if kind == "valve":
        if arg is not None:
            raise _bad(spec, "valve takes only @START (valve@2.0)")
        return Fault(kind, "", 0.0, t0, dur, spec)
    if arg is None or is_name:
        raise _bad(spec, f"{kind} needs a number ({kind}:NUMBER)")
    x = float(arg)
    if kind == "delay":
        if start is not None:
            raise _bad(spec, "a loop delay lasts the whole run (no @START)")
        if not (0.0 <= x <= MAX_LOOP_DELAY):
            raise _bad(spec, f"the delay must be within 0 .. {MAX_LOOP_DELAY:g} s; got {arg}")
    elif not (0.0 <= x < 1.0):
        raise _bad(spec, f"the supply fraction must be within [0, 1); got {arg}")
    return Fault(kind, "", x, t0, dur, spec)


@dataclasses.dataclass(frozen=True)
class FaultedLoop:
    """A plant, a controller and sensor noise with the faults applied.

    Attributes
    ----------
    plant : Plant
        The nominal plant, or its fault variant (one more state, the clock).
    controller : Controller
        The controller reading its sensors through the sensor faults and delay.
    sensor_noise : dict
        The simulator's noise std per output, the extra noise added in quadrature.
    faults : tuple of Fault
        What was applied.
    """

    plant: Plant
    controller: Controller
    sensor_noise: dict[str, float]
    faults: tuple[Fault, ...]


def apply_faults(plant: Plant, controller: Controller, faults: Sequence[Any],
                 sensor_noise: Mapping[str, float] | None = None) -> FaultedLoop:
    """Apply ``faults`` (specs or :class:`Fault`) to a plant and its controller.

    Parameters
    ----------
    plant : Plant
        The nominal plant (the hydraulic quarter car for ``supply`` and ``valve``).
    controller : Controller
        Built for ``plant``.
    faults : sequence of str or Fault
        The faults; at most one loop delay, one supply loss and one stuck valve.
    sensor_noise : mapping, optional
        Noise the run has anyway (std per output), combined with ``noise`` faults.

    Returns
    -------
    FaultedLoop

    Raises
    ------
    SimulationError
        For a bad spec, an unknown signal, a repeated delay/supply/valve, or a
        plant fault on a plant that is not hydraulic (as ParameterError).
    """
    parsed = tuple(f if isinstance(f, Fault) else parse_fault(f) for f in faults)
    noise = dict(sensor_noise or {})
    sensors, delay = [], 0.0
    for kind in ("delay", "supply", "valve"):
        if sum(f.kind == kind for f in parsed) > 1:
            raise SimulationError(f"--fault {kind} given more than once; give one")
    for f in parsed:
        if f.kind in ("bias", "drift", "stuck", "dropout"):
            sensors.append(SensorFault(f.kind, f.signal, f.start, f.value, f.duration))
        elif f.kind == "noise":
            name = strip_unit(plant.output_names[plant.output_index(f.signal)])
            noise[name] = math.hypot(noise.get(name, 0.0), f.value)
        elif f.kind == "delay":
            delay = f.value
        elif f.kind == "supply":
            plant = supply_loss(plant, f.value, f.start)
        elif f.kind == "valve":
            plant = stuck_valve(plant, f.start)
    return FaultedLoop(plant, with_sensor_faults(controller, sensors, delay=delay), noise,
                       parsed)


_INDICATORS = ("rms_body_accel", "rms_suspension_deflection", "rms_dynamic_tire_load")


def _row(label: str, result: Any, base: Mapping[str, float] | None,
         error: DivergenceError | None) -> dict[str, Any]:
    m = result.metrics
    row: dict[str, Any] = {"fault": label}
    for key in _INDICATORS:
        row[key] = m[key]
        # the fault-free run is its own reference (1); a zero reference has no ratio
        row[f"{key}_ratio"] = (1.0 if base is None else
                               m[key] / base[key] if base[key] else float("nan"))
    row["tire_lift_off_fraction"] = m["tire_lift_off_fraction"]
    row["actuator_saturation_fraction"] = m["actuator_saturation_fraction"]
    row["physical"] = error is None
    row["guard"] = "" if error is None else str(error)
    return row


def run_fault_study(design: Any, road: RoadProfile, faults: Sequence[Any] = DEFAULT_FAULTS,
                    *, dt: float | None = None) -> list[dict[str, Any]]:
    """Run ``design`` fault-free and under each fault; one table row per run.

    Parameters
    ----------
    design : Design
        From :func:`~suspension_ocp.studies.designs.build_design`.
    road : RoadProfile
        The road every run drives.
    faults : sequence of str or Fault
        One run per fault (each alone); default :data:`DEFAULT_FAULTS`, the
        plant faults left out on the ideal-force car.
    dt : float, optional
        Plant step (s); default the design's.

    Returns
    -------
    list of dict
        ``fault`` (``"none"`` first), the three indicators and their ratios to
        the fault-free run, ``tire_lift_off_fraction``,
        ``actuator_saturation_fraction``, ``physical`` (False when the divergence
        guard stopped the run; its metrics are then of the whole record) and
        ``guard`` (the guard's line).
    """
    dt = design.dt if dt is None else dt
    parsed = [f if isinstance(f, Fault) else parse_fault(f) for f in faults]
    hydraulic = "actuator" in design.plant.params and not design.spec.ideal_force
    if faults is DEFAULT_FAULTS and not hydraulic:
        parsed = [f for f in parsed if f.kind not in ("supply", "valve")]
    rows = []
    base = None
    for fault in [None, *parsed]:
        loop = apply_faults(design.plant, design.controller, [] if fault is None else [fault])
        noise = loop.sensor_noise or None
        rng = np.random.default_rng(0) if noise else None
        try:
            result, error = simulate(loop.plant, loop.controller, road, dt=dt,
                                     sensor_noise=noise, rng=rng), None
        except DivergenceError as exc:
            if exc.result is None:
                raise
            result, error = exc.result, exc
        row = _row("none" if fault is None else fault.spec, result, base, error)
        if fault is None:
            base = {k: row[k] for k in _INDICATORS}
        rows.append(row)
    return rows


def write_fault_study(rows: Sequence[Mapping[str, Any]], out_dir: Any, *,
                      settings: Mapping[str, Any], title: str) -> Path:
    """Write the degradation table (CSV, Markdown), its figure and settings, atomically.

    Parameters
    ----------
    rows : sequence of mapping
        From :func:`run_fault_study`.
    out_dir : str or os.PathLike
        The folder, written in a temporary sibling and renamed into place
        (:func:`~suspension_ocp.outputs.atomic_directory`).
    settings : mapping
        What was run (design, road, speed...), stored as ``settings.json``.
    title : str
        Figure title.

    Returns
    -------
    Path
        The folder.
    """
    from ..plotting import save_figure

    with atomic_directory(out_dir, command=FAULTS_WRITER, name="--out") as tmp:
        keys = list(rows[0])
        with open(tmp / "faults.csv", "w", newline="", encoding="utf-8") as fh:
            writer = csv.DictWriter(fh, fieldnames=keys)
            writer.writeheader()
            writer.writerows(rows)
        (tmp / "faults.md").write_text(format_table(rows) + "\n", encoding="utf-8")
        (tmp / "settings.json").write_text(
            json.dumps({**settings, "version": __version__}, indent=1) + "\n",
            encoding="utf-8")
        save_figure(_figure(rows, title), tmp / "faults.png")
    return Path(out_dir)


def format_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """The degradation table as Markdown: ratios to the fault-free run.

    Parameters
    ----------
    rows : sequence of mapping
        From :func:`run_fault_study`.
    """
    head = ("| fault | body accel | deflection | tire load | lift-off | saturation | "
            "physical |\n|---|---|---|---|---|---|---|")
    lines = [head]
    for r in rows:
        lines.append(
            f"| `{r['fault']}` | {r['rms_body_accel_ratio']:.3f} | "
            f"{r['rms_suspension_deflection_ratio']:.3f} | "
            f"{r['rms_dynamic_tire_load_ratio']:.3f} | {r['tire_lift_off_fraction']:.3f} | "
            f"{r['actuator_saturation_fraction']:.3f} | {'yes' if r['physical'] else 'no'} |")
    return "\n".join(lines)


def _figure(rows: Sequence[Mapping[str, Any]], title: str) -> Any:
    from ..plotting import plot_metric_bars

    table = {(r["fault"] if r["physical"] else f"{r['fault']} (not physical)"): r
             for r in rows}
    fig = plot_metric_bars(table, metrics=(
        ("rms_body_accel_ratio", "RMS body accel / fault-free [-]"),
        ("rms_suspension_deflection_ratio", "RMS deflection / fault-free [-]"),
        ("rms_dynamic_tire_load_ratio", "RMS tire load / fault-free [-]")), title=title)
    fig.set_size_inches(12.0, 6.0)
    for ax in fig.axes:
        ax.tick_params(axis="x", labelrotation=90, labelsize="small")
    return fig
