"""Command line interface: ``suspension-ocp <command> ...``.

A thin layer over the library: argument parsing and printing. Every command
is a library call a notebook could make too. What the command line promises:

* **One line, exit 2, for every bad input.** Argument errors (a malformed or
  non-finite number, a value out of range, a name that is not a choice,
  conflicting options) are reported by argparse on one line; every error of the
  package (:class:`~suspension_ocp.exceptions.SuspensionOCPError`) and of the
  operating system (``OSError``) is caught at the command's boundary and printed
  on one line. Anything else is a bug and raises with its traceback.
* **Outputs checked before any work** (:mod:`suspension_ocp.outputs`): a parent
  that is a file, a folder that is not writable, a figure format matplotlib does
  not know, ``--save`` without ``.npz``, a result folder that another program
  wrote. Missing parent folders are created by every writer.
* **Nothing ignored or replaced silently.** An option that does not apply
  (``--seed`` with the bump, ``--noise-seed`` without noise, ``--out`` of
  ``tune`` without ``--pareto``) or two that conflict (``--road`` with
  ``--road-file``) is an error; an option given is honoured (``--road-dt`` with
  the bump or a file).
* **Result folders are atomic** (``reproduce``, ``tune --out``, ``export --out``):
  written into a hidden sibling and renamed into place when complete; an existing
  folder written by the same command is replaced as a whole, anything else is
  refused (:func:`~suspension_ocp.outputs.atomic_directory`).
* **Runs that cannot fit are refused before they start**, with the estimate
  (``--duration 1e7``).

Warnings of the libraries underneath are printed after a successful command,
one line each, and dropped when the command fails (its error line says why).

Exit status: 0 success, 1 a check failed (``margins`` below its bounds), 2 bad
input, 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .exceptions import SuspensionOCPError
from .metrics import METRIC_UNITS
from .outputs import atomic_directory, check_output_dir, check_output_file

__all__ = ["main"]

ISO_ROADS = tuple(f"iso-{c}" for c in "abcdefgh")
"""The ISO 8608 road names (the design road of ``margins``, ``tune``, ``export``)."""

_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
_INTEGER = re.compile(r"[+-]?\d+")


# ----------------------------------------------------------------------------- parsing
class _Parser(argparse.ArgumentParser):
    """argparse with the package's error format: one line, exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {_one_line(message)}\n")


class _Formatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows ``(default: ...)`` where there is a default to show (not for None or flags)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "%(default)" in text or action.default in (None, False, argparse.SUPPRESS):
            return text
        return text + " (default: %(default)s)"


def _number(text: str) -> float:
    """A plain decimal number (``1_000``, ``0x10`` and words are rejected)."""
    if not _NUMBER.fullmatch(text.strip()):
        if text.strip().lower() in ("nan", "inf", "+inf", "-inf", "infinity", "-infinity"):
            raise argparse.ArgumentTypeError(f"must be finite; got {text!r}")
        raise argparse.ArgumentTypeError(f"must be a number (e.g. 10 or 1.5e-3); got {text!r}")
    value = float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite; got {text!r}")
    return value


def _real(unit: str, *, minimum: float | None = None, strict: bool = True) -> Callable:
    """argparse type: a finite number, optionally bounded below (SI ``unit``)."""

    def parse(text: str) -> float:
        value = _number(text)
        if minimum is not None and (value <= minimum if strict else value < minimum):
            rng = f"{'>' if strict else '>='} {minimum:g}"
            raise argparse.ArgumentTypeError(f"must be {rng} {unit}; got {text!r}".rstrip())
        return value

    parse.__name__ = "number"
    return parse


def _count(text: str) -> int:
    """argparse type: an integer >= 0 (seeds, numbers of points)."""
    if not _INTEGER.fullmatch(text.strip()):
        raise argparse.ArgumentTypeError(f"must be an integer >= 0; got {text!r}")
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0; got {text!r}")
    return value


def _one_line(text: Any) -> str:
    lines = [ln.strip() for ln in str(text).splitlines() if ln.strip()]
    return "; ".join(lines) or type(text).__name__


def _noise_spec(text: str) -> dict[str, float]:
    """argparse type of ``--sensor-noise``: ``name=std,...``, each name once, std >= 0."""
    fix = "e.g. body_accel=0.05,suspension_deflection=1e-4"
    out: dict[str, float] = {}
    for item in text.split(","):
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise argparse.ArgumentTypeError(
                f"takes name=std pairs separated by commas, {fix}; got {item!r}")
        if name in out:
            raise argparse.ArgumentTypeError(
                f"names {name!r} twice; give each output once, {fix}")
        try:
            std = _real("(output units)", minimum=0.0, strict=False)(value)
        except argparse.ArgumentTypeError as exc:
            raise argparse.ArgumentTypeError(f"std of {name!r} {exc}") from None
        out[name] = std
    return out


def _road_name(text: str) -> str:
    """argparse type of ``--road``: an ISO class, the bump, or ``file:<path>``."""
    low = text.strip().lower()
    if low in ISO_ROADS or low == "bump":
        return low
    if low.startswith("file:") and text.strip()[5:]:
        return "file:" + text.strip()[5:]
    raise argparse.ArgumentTypeError(
        f"must be one of {', '.join(ISO_ROADS)}, bump or file:<path>; got {text!r}")


# ----------------------------------------------------------------------------- helpers
def _vehicle(args: argparse.Namespace):
    from .params import VehicleParams

    return VehicleParams.from_toml(args.vehicle) if args.vehicle else VehicleParams.paper()


def _actuator(args: argparse.Namespace):
    from .models.hydraulic.params import ActuatorParams

    path = getattr(args, "vehicle", None)
    return ActuatorParams.from_toml(path) if path else ActuatorParams.paper()


def _figure_formats() -> tuple[str, ...]:
    """Suffixes matplotlib can write (``.png``, ``.pdf``, ``.svg``, ...)."""
    from matplotlib.backend_bases import FigureCanvasBase

    return tuple(f".{k}" for k in sorted(FigureCanvasBase.get_supported_filetypes()))


def _design_class(road: str) -> str:
    """ISO class letter of a design road name (``iso-c`` -> ``C``)."""
    return road[4:].upper()


def _available_memory() -> float | None:
    """Memory the system can give this process now (bytes), or None if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - non-POSIX
        return None


def _memory_estimate(plant: Any, controller: Any, *, dt: float, duration: float,
                    road_dt: float) -> float:
    """Peak memory (bytes) :func:`~suspension_ocp.sim.simulate.simulate` needs for a run.

    Counted from what the simulator allocates, per plant step: the road on the
    plant grid (3 arrays), the noise and reference per period, the block outputs
    and states, their stacked copy, the held commands and aux, and the result's
    own copies (about ``3 (n_x + n_y) + 2 (n_u + n_aux) + 8`` floats), plus the
    generated road (3 arrays per road sample), times 1.5 for the temporaries of
    numpy and CasADi: the marginal peak RSS measured for 100 s against 400 s of
    the passive car (1 ms) was 525 B per step against 416 counted, and for 2 s
    against 8 s of the hydraulic LQR (0.1 ms) 1115 B against 770.

    Parameters
    ----------
    plant : Plant
        The plant (its numbers of states and outputs).
    controller : Controller
        The controller (its numbers of commands and aux signals).
    dt : float
        Plant step (s), > 0.
    duration : float
        Simulated time (s), > 0.
    road_dt : float
        Step of the generated road (s), > 0.

    Returns
    -------
    float
        Bytes (a float: a run of 1e7 s at 0.1 ms does not fit in an int64 either).
    """
    n_x, n_y = plant.n_states, len(plant.output_names)
    n_u, n_aux = len(controller.command_names), len(controller.aux_names)
    per_step = 8.0 * (3 * (n_x + n_y) + 2 * (n_u + n_aux) + 8)
    return 1.5 * (duration / dt * per_step + duration / road_dt * 8.0 * 3)


def _check_memory(need: float, what: str) -> None:
    have = _available_memory()
    if have is not None and need > have:
        raise SuspensionOCPError(
            f"{what} needs about {need / 2**30:.3g} GiB of memory, more than the "
            f"{have / 2**30:.3g} GiB available; shorten --duration (the estimate grows "
            "linearly with it)"
        )


def _road_for(args: argparse.Namespace, *, sim_dt: float | None):
    """Resolve ``--road``/``--road-file``/``--seed``/``--road-dt``/``--duration`` (checked).

    Returns ``(name, seed, road_dt, duration)``: the seed only for ISO roads, the
    road step ``--road-dt`` if given, else the paper's 0.01 s for ISO roads and
    ``sim_dt`` (None: not known yet) for the bump and files, the duration None
    for a whole file.
    """
    if args.road_file is not None and args.road is not None:
        raise SuspensionOCPError("--road and --road-file are exclusive; pass one of them")
    name = "file" if args.road_file is not None else (args.road or "iso-c")
    iso = name.startswith("iso-")
    if args.seed is not None and not iso:
        raise SuspensionOCPError(f"--seed applies to the random ISO roads only; the {name} "
                                 "road has no randomness: drop --seed")
    seed = (0 if args.seed is None else args.seed) if iso else None
    road_dt = args.road_dt if args.road_dt is not None else (0.01 if iso else sim_dt)
    file_road = name == "file" or name.startswith("file:")
    duration = args.duration if args.duration is not None else (None if file_road else 10.0)
    return name, seed, road_dt, duration


def _make_road(args: argparse.Namespace, name: str, seed: int | None, road_dt: float,
               duration: float | None):
    from .road import measured_road, road_from_name

    if name == "file" or name.startswith("file:"):
        path = args.road_file if name == "file" else name[5:]
        return measured_road(path, speed=args.speed, dt=road_dt, duration=duration)
    return road_from_name(name, speed=args.speed, duration=duration, dt=road_dt, seed=seed)


# ----------------------------------------------------------------------------- commands
def _cmd_simulate(args: argparse.Namespace) -> int:
    import numpy as np

    from .sim.simulate import simulate
    from .studies.designs import build_design

    plot = check_output_file("--plot", args.plot, suffixes=_figure_formats()) \
        if args.plot else None
    save = check_output_file("--save", args.save, suffixes=(".npz",)) if args.save else None
    noise = args.sensor_noise or {}
    if args.noise_seed is not None and not noise:
        raise SuspensionOCPError("--noise-seed seeds the sensor noise; pass --sensor-noise "
                                 "too, or drop --noise-seed")
    vehicle = _vehicle(args)
    actuator = _actuator(args)
    road_name, seed, road_dt, duration = _road_for(args, sim_dt=None)
    # The design's road class (the LQG's noise intensity) is the ISO road's, or the
    # study's class C for the bump and measured roads.
    design = build_design(args.controller, vehicle=vehicle, actuator=actuator,
                          speed=args.speed,
                          road_class=road_name[4:].upper() if road_name.startswith("iso-")
                          else "C",
                          ideal_force=args.ideal_force, tire=args.tire)
    # The design's step was chosen for integrator="auto"; another integrator without
    # --dt gets its own step from the simulator's convergence check.
    dt = args.dt if args.dt is not None else (design.dt if args.integrator == "auto" else None)
    step = dt if dt is not None else design.dt  # for the memory estimate
    road_dt = step if road_dt is None else road_dt
    for name in noise:
        design.plant.output_index(name)  # an unknown output fails here, before the run
    if duration is not None:
        _check_memory(_memory_estimate(design.plant, design.controller, dt=step,
                                      duration=duration, road_dt=road_dt),
                      f"a {duration:g} s run at dt = {step:g} s")
    road = _make_road(args, road_name, seed, road_dt, duration)
    if duration is None:
        _check_memory(_memory_estimate(design.plant, design.controller, dt=step,
                                      duration=road.duration, road_dt=road_dt),
                      f"a {road.duration:g} s run at dt = {step:g} s")
    noise_seed = (0 if args.noise_seed is None else args.noise_seed) if noise else None
    result = simulate(design.plant, design.controller, road, dt=dt, integrator=args.integrator,
                      duration=road.duration, sensor_noise=noise or None,
                      rng=np.random.default_rng(noise_seed) if noise else None)
    label = road_name if road_name != "file" else f"file:{args.road_file}"
    settings = {
        "controller": args.controller,
        "road": label,
        "speed": args.speed,
        "duration": float(result.metadata["duration_s"]),
        "seed": seed,
        "dt": result.metadata["dt_s"],
        "integrator": result.metadata["integrator"],
        "road_dt": road_dt,
        "ideal_force": args.ideal_force,
        "tire": args.tire,
        "sensor_noise": noise,
        "noise_seed": noise_seed,
        "vehicle": args.vehicle or "paper (Table 4)",
    }
    if plot:
        from .plotting import plot_time_series, save_figure

        save_figure(plot_time_series([result], title=f"{args.controller} on {label}"), plot)
    if save:
        result.save(save)
    if args.json:
        print(json.dumps({**result.metrics, "settings": settings}))
    else:
        seed_text = f", seed {seed}" if seed is not None else ""
        print(f"{args.controller} on {label} at {args.speed:g} m/s, "
              f"{settings['duration']:g} s{seed_text}")
        for key, value in result.metrics.items():
            unit = METRIC_UNITS.get(key, "")
            text = f"{value:.6g}" if isinstance(value, float) else str(value)
            print(f"  {key:<30} {text:>14} {unit}")
    return 0


def _cmd_params(args: argparse.Namespace) -> int:
    from .models.hydraulic.params import ActuatorParams
    from .params import VehicleParams, describe, write_toml

    params = [VehicleParams.paper(), ActuatorParams.paper()]
    if args.write:
        path = write_toml(check_output_file("--write", args.write, suffixes=(".toml",)),
                          *params)
        print(f"wrote {path}")
    else:
        for p in params:
            print(f"[{p.toml_table}]")
            print(describe(p))
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .studies.paper import STUDY_WRITER, run_paper_study

    out = check_output_dir("--out", args.out, command=STUDY_WRITER)
    run_paper_study(out, fast=args.fast, progress=True, jobs=args.jobs)
    return 0


def _cmd_actuator(args: argparse.Namespace) -> int:
    from .studies.actuator import force_step_response, force_velocity_envelope, report_text

    if not (args.report or args.figures):
        raise SuspensionOCPError(
            "nothing to do; pass --report to print the actuator table and/or "
            "--figures DIR to write the figures"
        )
    names = ("actuator_force_step.png", "actuator_envelope.png")
    if args.figures:
        files = [check_output_file("--figures", Path(args.figures) / n) for n in names]
    vehicle = _vehicle(args)
    actuator = _actuator(args)
    if args.report:
        print(report_text(vehicle, actuator))
    if args.figures:
        import numpy as np

        from .plotting import plot_force_step, plot_force_velocity_envelope, save_figure

        k_p, step = 300.0, 30e3
        res = force_step_response(vehicle=vehicle, actuator=actuator, k_p=k_p, step=step)
        paths = [save_figure(plot_force_step(res, k_p=k_p, step=step), files[0])]
        env = force_velocity_envelope(actuator, velocities=np.linspace(-6.0, 6.0, 241),
                                      vehicle=vehicle)
        paths.append(save_figure(plot_force_velocity_envelope(env), files[1]))
        for path in paths:
            print(f"wrote {path}")
    return 0


def _active_design(args: argparse.Namespace, speed: float | None = None):
    from .studies.designs import build_design

    if args.controller == "passive":
        raise SuspensionOCPError("margins need an active controller (lqr, lqg or fpl); "
                                 "the passive suspension has no loop to break")
    return build_design(args.controller, vehicle=_vehicle(args),
                        speed=args.speed if speed is None else speed,
                        road_class=_design_class(args.road), ideal_force=True)


def _cmd_margins(args: argparse.Namespace) -> int:
    from .models.quarter_car import quarter_car
    from .synthesis.margins import loop_margins, margin_check, robust_margins

    bounds = dict(min_gain_margin_db=args.min_gain_margin_db,
                  min_phase_margin_deg=args.min_phase_margin_deg,
                  min_delay_margin_ms=args.min_delay_margin_ms,
                  max_sensitivity_peak=args.max_sensitivity_peak)
    design = _active_design(args)
    margins = loop_margins(design.margin_plant, design.margin_controller.linearize(),
                           loop="force command of the ideal-force quarter car")
    print(f"{args.controller}: loop broken at the force command (ideal-force quarter car, "
          f"linearised; controller sampled at {design.margin_controller.period * 1e3:g} ms)")
    print(margins.summary())
    violations = [f"nominal: {v}" for v in margin_check(margins, **bounds)]
    if args.robust:
        nominal = _vehicle(args)
        controllers: dict[float, object] = {}

        def build(vehicle, speed):
            if speed not in controllers:
                controllers[speed] = _active_design(args, speed).margin_controller.linearize()
            return quarter_car(vehicle).linearize(), controllers[speed]

        table = robust_margins(build, vehicle=nominal)
        print("\nrobustness: the design for each speed on sprung masses from -30 % to +30 %")
        print(table.summary())
        for row in table.rows:
            violations += [f"m_s x{row.sprung_mass_factor:g}, {row.speed:g} m/s: {v}"
                           for v in margin_check(row.margins, **bounds)]
    if violations:
        print("\nFAILED margin check:")
        for v in violations:
            print(f"  {v}")
        return 1
    print("\nall margins meet their bounds")
    return 0


TUNE_WRITER = "suspension-ocp tune"
"""Marker of a folder written by ``tune --pareto N --out DIR``."""

EXPORT_WRITER = "suspension-ocp export"
"""Marker of a folder written by ``export --out DIR``."""


def _cmd_tune(args: argparse.Namespace) -> int:
    import math

    import numpy as np

    from .models.quarter_car import quarter_car
    from .studies.designs import FORCE_LOOP_GAIN, IDEAL_PERIOD, OUTER_PERIOD
    from .studies.hydraulic_loop import design_loops, worst_margins
    from .synthesis.h2 import RMSBounds
    from .synthesis.inverse_lqr import inverse_lqr
    from .synthesis.loop_plants import VehiclePolytope, actuator_force_authority, with_actuator_lag
    from .synthesis.margin_floor import MarginFloor
    from .synthesis.margin_h2 import margin_h2_design

    out = None
    if args.out is not None or args.pareto:
        out = check_output_dir("--out", args.out or "results/tuning", command=TUNE_WRITER)
    vehicle, actuator = _vehicle(args), _actuator(args)
    road_class = _design_class(args.road)
    road = dict(roughness=road_class, speed=args.speed)
    floor = MarginFloor(gain_margin_db=args.min_gain_margin_db,
                        phase_margin_deg=args.min_phase_margin_deg,
                        delay_margin_ms=args.min_delay_margin_ms)
    authority = actuator_force_authority(vehicle, actuator)
    bounds = RMSBounds.paper(vehicle, force_authority=authority,
                             suspension_deflection=args.max_deflection_rms,
                             dynamic_tire_load=args.max_tire_load_rms,
                             actuator_force=args.max_force_rms)
    if args.loop == "hydraulic":
        period = args.period or OUTER_PERIOD  # the outer controllers' period

        def linearize(v):
            return with_actuator_lag(quarter_car(v).linearize(), 1.0 / FORCE_LOOP_GAIN)
        where = (f"the hydraulic loop: force demand through the force loop's lag 1/k_p = "
                 f"{1e3 / FORCE_LOOP_GAIN:.2f} ms, sampled at {period * 1e3:g} ms")
    else:
        period = args.period or IDEAL_PERIOD

        def linearize(v):
            return quarter_car(v).linearize()
        where = f"the ideal-force car, sampled at {period * 1e3:g} ms"
    sys_lin = linearize(vehicle)
    # the car's own states only: a gain on the lagged force would rely on the lag model at
    # high frequency, where the real force loop (demand fed forward) differs
    car_states = quarter_car(vehicle).linearize().state_names
    common = dict(period=period, bounds=bounds, gain_states=car_states, **road)
    log = sys.stderr if args.json else sys.stdout
    print(f"tuning for {where}; RMS force bound {bounds.actuator_force:.4g} N (the actuator's "
          f"incremental authority {authority:.4g} N / 3); margin floor GM {floor.gain_margin_db:g}"
          f" dB, PM {floor.phase_margin_deg:g} deg, delay {floor.delay_margin_ms:g} ms", file=log)
    designs = [("min_accel", margin_h2_design(sys_lin, floor=floor, method=args.method,
                                              **common))]
    if args.robust:
        poly = VehiclePolytope(vehicle)
        designs.append(("robust", margin_h2_design(sys_lin, floor=floor, method=args.method,
                                                   vertices=poly.plants(linearize),
                                                   initial_gain=designs[0][1].K, **common)))
    if args.allow_fragile:
        designs.append(("min_accel_no_floor", margin_h2_design(sys_lin, floor=None, **common)))
    front = None
    if args.pareto:
        from .synthesis.margin_pareto import margin_pareto_front

        front = margin_pareto_front(sys_lin, floor=floor, tire_load_bounds=args.pareto,
                                    progress=not args.json, **common)
        designs += [(f"pareto_{i + 1}", d) for i, d in enumerate(front.designs) if d is not None]
    returned, dropped = [], []
    for name, d in designs:
        loops = design_loops(d, vehicle=vehicle, actuator=actuator,
                             hydraulic=args.loop == "hydraulic")
        problems = [f"{where}: {v}" for where, m in loops for v in floor.violations(m)]
        ok = not problems
        (returned if ok or args.allow_fragile else dropped).append((name, d, ok, problems,
                                                                    loops))
    for name, _, _, problems, _ in dropped:
        print(f"not returned: {name} is below the margin floor (" + "; ".join(problems)
              + "); --allow-fragile shows it", file=sys.stderr)
    rows = []
    def json_safe(value):  # unbounded margins as null
        if isinstance(value, dict):
            return {k: json_safe(v) for k, v in value.items()}
        if isinstance(value, float) and not math.isfinite(value):
            return None
        return value

    for name, d, ok, _, loops in returned:
        row = {"name": name, **d.as_dict(), "meets_floor": ok, "loop": args.loop,
               "plants": 1 + len(d.vertices)}
        if args.loop == "hydraulic":
            row["hydraulic_loop"] = worst_margins(
                [m for where, m in loops if where.startswith("hydraulic")])
        rows.append(json_safe(row))
    if args.json:
        print(json.dumps(rows))
    else:
        print(f"{'design':<20}{'accel':>9}{'defl.':>9}{'tire':>9}{'force':>10}{'GM-':>8}"
              f"{'GM+':>8}{'PM':>7}{'delay':>8}{'disk':>7}")
        print(f"{'':<20}{'m/s^2':>9}{'mm':>9}{'N':>9}{'N':>10}{'dB':>8}{'dB':>8}{'deg':>7}"
              f"{'ms':>8}{'-':>7}")

        def f(row, key, fmt, scale=1.0):
            v = row[key]
            if v is None:  # an unbounded margin
                return "-inf" if key == "gain_margin_lower_db" else "inf"
            return format(v * scale, fmt)

        columns = (("rms_body_accel", ".4g", 1.0, 9), ("rms_suspension_deflection", ".3g", 1e3, 9),
                   ("rms_dynamic_tire_load", ".4g", 1.0, 9), ("rms_actuator_force", ".4g", 1.0, 10),
                   ("gain_margin_lower_db", "+.2f", 1.0, 8),
                   ("gain_margin_upper_db", "+.2f", 1.0, 8), ("phase_margin_deg", ".1f", 1.0, 7),
                   ("delay_margin_ms", ".2f", 1.0, 8), ("disk_margin", ".3f", 1.0, 7))
        for row in rows:
            print(f"{row['name']:<20}" + "".join(
                f"{f(row, key, fmt, scale):>{width}}" for key, fmt, scale, width in columns)
                  + ("" if row["meets_floor"] else "  FRAGILE: below the floor"))
        if args.loop == "hydraulic":
            print("the same designs on the linearised hydraulic car (valve, chambers and the force"
                  " loop (27)), broken at the force demand:")
            for row in rows:
                print(f"{row['name']:<20}" + " " * 46 + "".join(
                    f"{f(row['hydraulic_loop'], key, fmt, scale):>{width}}"
                    for key, fmt, scale, width in columns[4:]))
        print("RMS values at the sampling instants of the stationary class "
              f"{road_class} road at {args.speed:g} m/s; margins at the actuator (loop_margins)"
              + ("; robust: RMS of the nominal vehicle, margins the worst over it and the 4 "
                 "vertices of the payload / tire-stiffness polytope" if args.robust else ""))
        main_design = designs[0][1]
        print(main_design.summary())
        # the paper's weights (30)-(31) are for the ideal-force car's four states
        n_car = len(car_states)
        if np.all(main_design.K[:, n_car:] == 0):
            inv = inverse_lqr(quarter_car(vehicle).linearize(), main_design.K[:, :n_car],
                              structure="paper")
            print("paper LQR weights for this gain on the ideal-force car:")
            print(inv.summary())
    if out is not None:
        state_names = list(sys_lin.state_names)
        with atomic_directory(out, command=TUNE_WRITER, name="--out") as tmp:
            (tmp / "designs.json").write_text(json.dumps(rows, indent=1) + "\n",
                                              encoding="utf-8")
            with (tmp / "designs.csv").open("w", encoding="utf-8") as fh:
                fh.write(",".join(["name", "loop", "period [s]", "meets_floor"]
                                  + [f"K[{n}]" for n in state_names]) + "\n")
                for row in rows:
                    fh.write(",".join([row["name"], row["loop"], repr(row["period_s"]),
                                       str(row["meets_floor"])]
                                      + [repr(k) for k in row["K"]]) + "\n")
            names = ["designs.json", "designs.csv"]
            if front is not None:
                from .plotting import plot_pareto, save_figure
                from .studies.designs import tuned_lqr
                from .synthesis.covariance import sampled_closed_loop_rms

                front.to_csv(tmp / "pareto.csv")
                K_lqr = tuned_lqr(vehicle).K
                if args.loop == "hydraulic":  # the LQR behind the force loop: no gain on its lag
                    K_lqr = np.hstack([K_lqr, np.zeros((1, 1))])
                zero = np.zeros((1, sys_lin.n_states))
                points = {name: sampled_closed_loop_rms(sys_lin, K, period=period, **road)
                          for name, K in (("PS", zero), ("LQR", K_lqr))}
                markers = {k: (v["body_accel"], v["dynamic_tire_load"])
                           for k, v in points.items()}
                save_figure(plot_pareto(front, markers=markers).figure, tmp / "pareto.png")
                names += ["pareto.csv", "pareto.png"]
        print("wrote " + ", ".join(str(out / n) for n in names), file=log)
    if not returned:
        print("no design meets the margin floor; relax a bound or the floor", file=sys.stderr)
        return 1
    return 0


def _cmd_bound(args: argparse.Namespace) -> int:
    from .studies.paper import LABELS, design_scores

    road_name, seed, road_dt, duration = _road_for(args, sim_dt=1e-3)
    if duration is not None:
        # the road, and the NLP: 16 kB per 1 ms step, the marginal peak RSS of
        # `bound --duration 5` (238 MB) against `--duration 20` (476 MB)
        _check_memory(duration / road_dt * 24.0 + duration / 1e-3 * 16e3,
                      f"a {duration:g} s optimal bound")
    road = _make_road(args, road_name, seed, road_dt, duration)
    bound, scores = design_scores(road, duration=road.duration)
    print(f"optimal bound on {road_name} at {args.speed:g} m/s, {bound.time[-1] + 1e-3:g} s "
          f"(IPOPT {bound.status}, {bound.solve_time:.1f} s); objective: mean of "
          "mean(x^2)/RMS_passive^2 over accel, deflection, tire load")
    print(f"  {'bound':<8} {bound.objective:.4f}")
    for name, score in scores.items():
        print(f"  {LABELS.get(name, name):<8} {score:.4f}  ({score / bound.objective:.2f} x bound)")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from .export import build_shared_library, export_controller
    from .studies.designs import build_design

    if args.controller == "passive":
        raise SuspensionOCPError("the passive suspension has no controller to export")
    out = check_output_dir("--out", args.out, command=EXPORT_WRITER)
    design = build_design(args.controller, vehicle=_vehicle(args), actuator=_actuator(args),
                          speed=args.speed, road_class=_design_class(args.road),
                          ideal_force=args.ideal_force)
    ctrl = design.controller
    with atomic_directory(out, command=EXPORT_WRITER, name="--out") as tmp:
        exp = export_controller(ctrl, tmp, name=f"{args.controller}_step")
        lib = build_shared_library(exp) if args.build else None
    files = [out / p.name for p in (exp.c_file, exp.h_file, exp.manifest)]
    rates = (f"period {ctrl.period * 1e3:g} ms" if not ctrl.is_multirate else
             f"{exp.functions[0]} every {ctrl.period * 1e3:g} ms, {exp.functions[1]} every "
             f"{ctrl.tick_period * 1e3:g} ms")
    print(f"wrote {files[0]}, {files[1]} and {files[2]} ({rates})")
    if lib is not None:
        print(f"built {out / lib.name}")
    return 0


# ----------------------------------------------------------------------------- parser
def _add_vehicle(p: argparse.ArgumentParser, what: str = "[vehicle] (and [actuator])") -> None:
    p.add_argument("--vehicle", default=None, metavar="TOML",
                   help=f"parameter file with {what} tables, missing keys from the paper's "
                        "values (`params --write` writes one); default the paper's Table 4")


def _add_speed(p: argparse.ArgumentParser, what: str = "vehicle speed") -> None:
    p.add_argument("--speed", type=_real("m/s", minimum=0.0), default=10.0,
                   help=f"{what} [m/s]")


def _add_design_road(p: argparse.ArgumentParser) -> None:
    p.add_argument("--road", default="iso-c", choices=ISO_ROADS, type=str.lower,
                   help="ISO 8608 class of the design road")


def _add_road(p: argparse.ArgumentParser, duration_help: str) -> None:
    roads = p.add_mutually_exclusive_group()
    roads.add_argument("--road", default=None, type=_road_name,
                       help="iso-a ... iso-h (ISO 8608 random road), bump (the paper's "
                            "0.11 m x 0.6 m bump at 1 s) or file:<csv>; default iso-c")
    roads.add_argument("--road-file", default=None, metavar="CSV",
                       help="measured road: CSV of distance [m], height [m] (same as "
                            "--road file:<csv>)")
    _add_speed(p)
    p.add_argument("--duration", type=_real("s", minimum=0.0), default=None,
                   help=f"{duration_help} [s]; default 10 s, or the whole road file")
    p.add_argument("--seed", type=_count, default=None,
                   help="seed of the random ISO road (an error with the bump or a file); "
                        "default 0")
    p.add_argument("--road-dt", type=_real("s", minimum=0.0), default=None,
                   help="sample step of the road [s], linearly interpolated; default the "
                        "paper's 0.01 s for ISO roads, the plant step for the bump and files")


def _add_simulate(sub: Any, design_names: Sequence[str]) -> None:
    sim = sub.add_parser("simulate", help="simulate one controller on one road",
                         description="Simulate one design on one road and print its metrics.")
    sim.add_argument("--controller", default="passive", choices=design_names,
                     help="design (studies.designs.build_design)")
    _add_road(sim, "simulated time")
    sim.add_argument("--dt", type=_real("s", minimum=0.0), default=None,
                     help="plant step; default the design's, chosen by a convergence check "
                          "(below 1e-5 s it warns)")
    from .sim.integrators import INTEGRATORS

    sim.add_argument("--integrator", default="auto", choices=INTEGRATORS,
                     help="plant integrator: auto (exact for a linear plant, ros2 otherwise), "
                          "rk4, ros2 (L-stable Rosenbrock), exact")
    sim.add_argument("--ideal-force", action="store_true",
                     help="drive an ideal force actuator instead of the hydraulic cylinder")
    sim.add_argument("--sensor-noise", type=_noise_spec, default=None, metavar="NAME=STD,...",
                     help="white measurement noise, name=std pairs in output units, e.g. "
                          "body_accel=0.05,suspension_deflection=1e-4")
    sim.add_argument("--noise-seed", type=_count, default=None,
                     help="seed of the sensor noise (needs --sensor-noise); default 0")
    sim.add_argument("--tire", default="linear", choices=("linear", "unilateral"),
                     help="linear (the paper's: the tire also pulls) or unilateral "
                          "(the wheel leaves the road)")
    _add_vehicle(sim)
    sim.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    sim.add_argument("--plot", default=None, metavar="FILE",
                     help="write the time-series figure; the suffix picks the format "
                          "(.png, .pdf, .svg, ...)")
    sim.add_argument("--save", default=None, metavar="FILE.npz",
                     help="write the full result (SimulationResult.save); must end in .npz")
    sim.set_defaults(func=_cmd_simulate)


def _add_params(sub: Any) -> None:
    par = sub.add_parser("params", help="print or write the default parameters",
                         description="Print the default parameters with units and sources, "
                                     "or write them as TOML.")
    par.add_argument("--write", default=None, metavar="FILE.toml",
                     help="write them to this TOML file (must end in .toml)")
    par.set_defaults(func=_cmd_params)


def _add_actuator(sub: Any) -> None:
    act = sub.add_parser("actuator", help="hydraulic actuator limits and figures",
                         description="The hydraulic actuator's limits and figures.")
    act.add_argument("--report", action="store_true", help="print the actuator's limits")
    _add_vehicle(act, "[vehicle] and [actuator]")
    act.add_argument("--figures", default=None, metavar="DIR",
                     help="write actuator_force_step.png and actuator_envelope.png here")
    act.set_defaults(func=_cmd_actuator)


def _add_margins(sub: Any, design_names: Sequence[str]) -> None:
    mar = sub.add_parser("margins", help="stability margins of a design; exit 1 if a bound "
                                          "is violated",
                         description="Stability margins at the force command; exit status 1 "
                                     "if one is below its bound.")
    mar.add_argument("--controller", default="lqg", choices=design_names,
                     help="active design (passive has no loop)")
    _add_speed(mar, "design speed")
    _add_design_road(mar)
    _add_vehicle(mar, "[vehicle]")
    mar.add_argument("--min-gain-margin-db", type=_real("dB", minimum=0.0, strict=False),
                     default=6.0, help="required gain margin both ways [dB]")
    mar.add_argument("--min-phase-margin-deg", type=_real("deg", minimum=0.0, strict=False),
                     default=45.0, help="required phase margin [deg]")
    mar.add_argument("--min-delay-margin-ms", type=_real("ms", minimum=0.0, strict=False),
                     default=5.0, help="required delay margin [ms]")
    mar.add_argument("--max-sensitivity-peak", type=_real("", minimum=1.0, strict=False),
                     default=None, help="largest acceptable sensitivity peak Ms (>= 1); "
                                        "default not checked")
    mar.add_argument("--robust", action="store_true",
                     help="also check sprung mass -30 %% .. +30 %% and the Figure 8 speeds")
    mar.set_defaults(func=_cmd_margins)


def _add_tune(sub: Any) -> None:
    tun = sub.add_parser("tune", help="minimum-acceleration state feedback meeting RMS bounds "
                                      "and a margin floor at the loop it runs on; Pareto "
                                      "front, robust design, inverse LQR weights",
                         description="State feedback designs that meet RMS bounds and a "
                                     "margin floor at the loop they run on; every returned "
                                     "design with its RMS values and margins.")
    _add_design_road(tun)
    _add_speed(tun)
    _add_vehicle(tun, "[vehicle] and [actuator]")
    tun.add_argument("--loop", default="hydraulic", choices=("hydraulic", "ideal"),
                     help="hydraulic: the car behind the force loop's lag (1/k_p) at the outer "
                          "controller period; ideal: the ideal-force car at 1 ms")
    tun.add_argument("--period", type=_real("s", minimum=0.0), default=None,
                     help="controller period [s] (default: the loop's)")
    tun.add_argument("--method", default="refined", choices=("refined", "lmi"),
                     help="refined: local search with certified margins; lmi: one "
                          "common-Lyapunov SDP (conservative)")
    tun.add_argument("--max-deflection-rms", type=_real("m", minimum=0.0), default=None,
                     help="RMS suspension deflection bound [m]; default the travel limit / 3")
    tun.add_argument("--max-tire-load-rms", type=_real("N", minimum=0.0), default=None,
                     help="RMS dynamic tire load bound [N]; default static wheel load / 3")
    tun.add_argument("--max-force-rms", type=_real("N", minimum=0.0), default=None,
                     help="RMS actuator force bound [N]; default the actuator's incremental "
                          "authority / 3")
    tun.add_argument("--min-gain-margin-db", type=_real("dB", minimum=0.0, strict=False),
                     default=6.0, help="margin floor: gain margin both ways [dB]")
    tun.add_argument("--min-phase-margin-deg", type=_real("deg", minimum=0.0, strict=False),
                     default=45.0, help="margin floor: phase margin [deg]")
    tun.add_argument("--min-delay-margin-ms", type=_real("ms", minimum=0.0, strict=False),
                     default=5.0, help="margin floor: delay margin [ms]")
    tun.add_argument("--allow-fragile", action="store_true",
                     help="also return designs below the margin floor (flagged), and the "
                          "minimum-acceleration design without a floor")
    tun.add_argument("--robust", action="store_true",
                     help="also a design for every vehicle of m_s -30 %% .. +30 %%, "
                          "k_t +/-20 %%")
    tun.add_argument("--pareto", type=_count, default=0,
                     help="number of points of the comfort / grip front under the floor")
    tun.add_argument("--json", action="store_true",
                     help="print the returned designs as a JSON list, one object per design "
                          "(null: an unbounded margin)")
    tun.add_argument("--out", default=None, metavar="DIR",
                     help="folder for designs.json/csv (and pareto.csv/png with --pareto; "
                          "replaced as a whole); default results/tuning with --pareto")
    tun.set_defaults(func=_cmd_tune)


def _add_bound(sub: Any) -> None:
    bnd = sub.add_parser("bound", help="full-preview optimal bound on a road record, and "
                                       "each design's distance from it",
                         description="The full-preview optimal bound on one road record and "
                                     "each design's score against it.")
    _add_road(bnd, "record length")
    bnd.set_defaults(func=_cmd_bound)


def _add_export(sub: Any, design_names: Sequence[str]) -> None:
    exp = sub.add_parser("export", help="write a controller step as self-contained C",
                         description="Write a design's controller step as self-contained C.")
    exp.add_argument("--controller", default="fpl", choices=design_names,
                     help="active design to export")
    _add_speed(exp, "design speed")
    _add_design_road(exp)
    _add_vehicle(exp)
    exp.add_argument("--ideal-force", action="store_true",
                     help="the outer controller alone (force demand out), no force loop")
    exp.add_argument("--out", default="export", metavar="DIR",
                     help="output folder (replaced as a whole if written by export before)")
    exp.add_argument("--build", action="store_true",
                     help="also compile a shared library (gcc -std=c99 -Wall -Werror -O2)")
    exp.set_defaults(func=_cmd_export)


def _add_reproduce(sub: Any) -> None:
    rep = sub.add_parser("reproduce", help="run the paper's study and write results/",
                         description="Run the paper's study and write its tables and figures.")
    rep.add_argument("--out", default="results", metavar="DIR",
                     help="output folder (replaced as a whole if written by reproduce before)")
    rep.add_argument("--fast", action="store_true", help="short records (for CI smoke runs)")
    rep.add_argument("--jobs", type=_count, default=1,
                     help="worker processes for the runs (1: this process); the files do not "
                          "depend on it")
    rep.set_defaults(func=_cmd_reproduce)


def _build_parser() -> argparse.ArgumentParser:
    from .studies.designs import design_names

    parser = _Parser(
        prog="suspension-ocp",
        description="Optimal-control design toolkit for active vehicle suspensions.",
        formatter_class=_Formatter,
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                parser_class=_Parser)
    names = design_names()
    # One function per command, so that flags added to one command merge cleanly.
    _add_simulate(sub, names)
    _add_params(sub)
    _add_actuator(sub)
    _add_margins(sub, names)
    _add_tune(sub)
    _add_bound(sub)
    _add_export(sub, names)
    _add_reproduce(sub)
    for action in sub.choices.values():
        action.formatter_class = _Formatter
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``suspension-ocp`` console script.

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status: 0 on success, 1 when a check failed (``margins`` below its
        bounds), 2 when an input was rejected (one line on standard error),
        130 when interrupted.
    """
    parser = _build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or an argument error, already printed (2)
        return int(exc.code or 0) if not isinstance(exc.code, str) else 2
    prefix = f"suspension-ocp {args.command}"
    # Library warnings (scipy's, numpy's) are held back: a failed command prints its
    # one error line only; a successful one prints each warning on one line.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        try:
            code = int(args.func(args) or 0)
        except (SuspensionOCPError, OSError) as exc:
            print(f"{prefix}: error: {_one_line(exc)}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print(f"{prefix}: interrupted", file=sys.stderr)
            return 130
    for w in caught:
        print(f"{prefix}: warning: {_one_line(w.message)}", file=sys.stderr)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
