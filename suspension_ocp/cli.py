"""Command line interface: ``suspension-ocp <command> ...``.

A thin layer over the library: argument parsing and printing. Every command
is a library call a notebook could make too. Bad input prints one error line
and exits with status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from .exceptions import SuspensionOCPError
from .metrics import METRIC_UNITS

__all__ = ["main"]


def _design_spec(args: argparse.Namespace):
    """The design file of ``--design`` (None without one); it excludes ``--vehicle``."""
    path = getattr(args, "design", None)
    if path is None:
        return None
    if getattr(args, "vehicle", None) is not None:
        raise SuspensionOCPError(
            "pass --design or --vehicle, not both: the design file holds its vehicle"
        )
    if getattr(args, "design_spec_", None) is None:
        from .studies.design_file import read_design_file

        args.design_spec_ = read_design_file(path)
    return args.design_spec_


def _vehicle_source(args: argparse.Namespace):
    """``--vehicle`` (a shipped name or a file) as a VehicleSource; None: not given."""
    name = getattr(args, "vehicle", None)
    if name is None:
        return None
    if getattr(args, "vehicle_source_", None) is None:
        from .studies.design_file import load_vehicle

        args.vehicle_source_ = load_vehicle(name)
    return args.vehicle_source_


def _vehicle(args: argparse.Namespace):
    from .params import VehicleParams

    spec = _design_spec(args)
    if spec is not None:
        return spec.vehicle
    src = _vehicle_source(args)
    return VehicleParams.paper() if src is None else src.vehicle


def _actuator(args: argparse.Namespace):
    """The actuator given by ``--design`` or the vehicle file; None: the design's default."""
    spec = _design_spec(args)
    if spec is not None:
        return spec.actuator
    src = _vehicle_source(args)
    return None if src is None else src.actuator


def _vehicle_label(args: argparse.Namespace) -> str:
    if getattr(args, "design", None):
        return f"from design file {args.design}"
    src = _vehicle_source(args)
    return "paper (Table 4)" if src is None else src.label


def _road(value: str | None, default: str, *, allow_file: bool = False) -> str:
    """``--road`` in canonical form (iso-a .. iso-h, bump), or a one-line error."""
    from .road import parse_road_name

    return parse_road_name(default if value is None else value, allow_file=allow_file)


def _controller(args: argparse.Namespace, default: str) -> str:
    spec = _design_spec(args)
    if spec is None:
        return default if args.controller is None else args.controller
    if args.controller is not None and args.controller != spec.name:
        raise SuspensionOCPError(
            f"--controller {args.controller} differs from the design file's controller "
            f"{spec.name!r}; drop --controller or use another design file"
        )
    return spec.name


def _build(args: argparse.Namespace, name: str, *, speed: float, road_class: str,
           ideal_force: bool | None = None, tire: str | None = None):
    """The design ``name`` for the command's vehicle or design file."""
    from .studies.paper import study_design

    spec = _design_spec(args)
    if spec is not None and spec.name == name:
        for flag, given, held in (("--ideal-force", ideal_force, spec.ideal_force),
                                  ("--tire", tire, spec.tire)):
            if given is not None and given != held:
                raise SuspensionOCPError(
                    f"{flag} {given} differs from the design file's {held}; drop {flag} or "
                    "edit the design file"
                )
        from .studies.designs import build_design

        return build_design(name, **spec.build_arguments())
    return study_design(name, vehicle=None if spec is not None else _vehicle(args),
                        actuator=None if spec is not None else _actuator(args), design=spec,
                        speed=speed, road_class=road_class, ideal_force=bool(ideal_force),
                        tire=tire or "linear")


def _fixed_by_design(args: argparse.Namespace, *flags: str) -> None:
    """With --design, the design speed and road are the file's: refuse them as flags."""
    if getattr(args, "design", None) is None:
        return
    given = [f"--{f.replace('_', '-')}" for f in flags if getattr(args, f, None) is not None]
    if given:
        raise SuspensionOCPError(
            f"{', '.join(given)}: the design file fixes the design speed and road class; drop "
            "them or edit the design file"
        )


def _cmd_simulate(args: argparse.Namespace) -> int:
    import numpy as np

    from .road import design_road_class, road_from_name
    from .sim.simulate import simulate

    spec = _design_spec(args)
    name = _controller(args, "passive")
    default_road = "iso-c" if spec is None else f"iso-{spec.road_class.lower()}"
    road_name = "file" if args.road_file else _road(args.road, default_road, allow_file=True)
    speed = (10.0 if spec is None else spec.speed) if args.speed is None else args.speed
    road_class = design_road_class(road_name)
    design = _build(args, name, speed=speed, road_class=road_class,
                    ideal_force=args.ideal_force, tire=args.tire)
    road_dt = args.road_dt if road_name.startswith("iso-") else design.dt
    road = road_from_name(road_name, speed=speed, duration=args.duration,
                          dt=road_dt, seed=args.seed, road_file=args.road_file)
    noise = _parse_noise(args.sensor_noise)
    result = simulate(design.plant, design.controller, road, dt=design.dt,
                      duration=min(args.duration, float(road.time[-1])), sensor_noise=noise,
                      rng=np.random.default_rng(args.noise_seed) if noise else None)
    settings = {
        "controller": name,
        "road": road_name if not args.road_file else f"file:{args.road_file}",
        "speed": speed,
        "design_speed": design.spec.speed,
        "design_road_class": design.spec.road_class,
        "duration": float(result.metadata["duration_s"]),
        "seed": args.seed,
        "dt": design.dt,
        "road_dt": road_dt,
        "ideal_force": design.spec.ideal_force,
        "tire": design.spec.tire,
        "sensor_noise": noise,
        "noise_seed": args.noise_seed if noise else None,
        "vehicle": _vehicle_label(args),
        "design_notes": list(design.notes),
    }
    if args.plot:
        from .plotting import plot_time_series, save_figure

        save_figure(plot_time_series([result], title=f"{name} on {road_name}"), args.plot)
    if args.save:
        result.save(args.save)
    if args.json:
        print(json.dumps({**result.metrics, "settings": settings}))
    else:
        print(f"{name} on {settings['road']} at {speed:g} m/s, "
              f"{settings['duration']:g} s, seed {args.seed}; designed for class "
              f"{design.spec.road_class} at {design.spec.speed:g} m/s; vehicle "
              f"{settings['vehicle']}")
        for note in design.notes:
            print(f"  note: {note}")
        for key, value in result.metrics.items():
            unit = METRIC_UNITS.get(key, "")
            text = str(value) if isinstance(value, bool) else f"{value:.6g}"
            print(f"  {key:<30} {text:>14} {unit}")
    return 0


def _parse_noise(spec: str | None) -> dict[str, float]:
    """``"body_accel=0.05,suspension_deflection=1e-4"`` -> dict (std in output units)."""
    if not spec:
        return {}
    out = {}
    for item in spec.split(","):
        name, sep, value = item.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep:
            raise SuspensionOCPError(
                f"--sensor-noise takes name=std pairs separated by commas, e.g. "
                f"body_accel=0.05,suspension_deflection=1e-4; got {item!r}")
    return out


def _design_road(args: argparse.Namespace, spec, *, quiet: bool = False) -> str:
    """The design road class of ``--road`` (the file's with --design); prints the bump's."""
    from .road import design_road_class

    if spec is not None:
        return spec.road_class
    road = _road(args.road, "iso-c")
    if road == "bump" and not quiet:
        print("design road: ISO 8608 class C (the study's design road; the bump has no "
              "roughness class)")
    return design_road_class(road)


def _cmd_params(args: argparse.Namespace) -> int:
    from .params import VehicleParams, describe, write_toml

    params = [VehicleParams.paper()]
    try:
        from .models.hydraulic.params import ActuatorParams

        params.append(ActuatorParams.paper())
    except ImportError:  # pragma: no cover
        pass
    if args.write:
        path = write_toml(args.write, *params)
        print(f"wrote {path}")
    else:
        for p in params:
            print(f"[{p.toml_table}]")
            print(describe(p))
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .studies.paper import run_paper_study

    spec = _design_spec(args)
    run_paper_study(Path(args.out), fast=args.fast, progress=True, design=spec,
                    vehicle=None if spec is not None else _vehicle(args),
                    actuator=None if spec is not None else _actuator(args))
    return 0


def _cmd_actuator(args: argparse.Namespace) -> int:
    from .studies.actuator import force_step_response, force_velocity_envelope, report_text

    if not (args.report or args.figures):
        raise SuspensionOCPError(
            "nothing to do; pass --report to print the actuator table and/or "
            "--figures DIR to write the figures"
        )
    vehicle = _vehicle(args)
    actuator = _actuator(args)
    if actuator is None:
        from .models.hydraulic.params import ActuatorParams
        from .models.hydraulic.sizing import size_actuator
        from .params import VehicleParams

        if vehicle == VehicleParams.paper():
            actuator = ActuatorParams.paper()
        else:
            sized = size_actuator(vehicle)
            actuator = sized.actuator
            print("actuator: none given, sized for the vehicle (size_actuator):")
            for note in sized.notes:
                print(f"  {note}")
    if args.report:
        print(report_text(vehicle, actuator))
    if args.figures:
        import numpy as np

        from .models.coupled import hydraulic_quarter_car
        from .plotting import plot_force_step, plot_force_velocity_envelope, save_figure
        from .studies.design_rules import force_limit, force_loop_gain

        k_p, _ = force_loop_gain(hydraulic_quarter_car(vehicle, actuator),
                                 outer_crossover=float("nan"))
        # a third of the authority: inside the envelope, where (27) is first order
        step = force_limit(vehicle, actuator) / 3.0
        res = force_step_response(vehicle=vehicle, actuator=actuator, k_p=k_p, step=step)
        out = Path(args.figures)
        paths = [save_figure(plot_force_step(res, k_p=k_p, step=step),
                             out / "actuator_force_step.png")]
        env = force_velocity_envelope(actuator, velocities=np.linspace(-6.0, 6.0, 241),
                                      vehicle=vehicle)
        paths.append(save_figure(plot_force_velocity_envelope(env),
                                 out / "actuator_envelope.png"))
        for path in paths:
            print(f"wrote {path}")
    return 0


def _active_design(args: argparse.Namespace, speed: float | None = None):
    """The outer loop of ``--controller`` (or the design file's) on the ideal-force car."""
    from .studies.paper import study_design

    spec = _design_spec(args)
    name = _controller(args, "lqg")
    if name == "passive":
        raise SuspensionOCPError("margins need an active controller (lqr, lqg or fpl); "
                                 "the passive suspension has no loop to break")
    _fixed_by_design(args, "speed", "road")
    if spec is not None:
        return study_design(name, design=spec, ideal_force=True, road_class=spec.road_class,
                            speed=spec.speed if speed is None else speed)
    design_speed = speed if speed is not None else (10.0 if args.speed is None else args.speed)
    return study_design(name, vehicle=_vehicle(args), actuator=_actuator(args),
                        speed=design_speed, road_class=_design_road(args, None, quiet=speed
                                                                    is not None),
                        ideal_force=True)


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
    print(f"{design.name}: loop broken at the force command (ideal-force quarter car, "
          f"linearised; controller sampled at {design.margin_controller.period * 1e3:g} ms; "
          f"designed for class {design.spec.road_class} at {design.spec.speed:g} m/s; "
          f"vehicle {_vehicle_label(args)})")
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


def _cmd_tune(args: argparse.Namespace) -> int:
    import numpy as np

    from .models.quarter_car import quarter_car
    from .plotting import plot_pareto, save_figure
    from .studies.design_rules import force_limit
    from .synthesis.covariance import closed_loop_rms, controller_rms
    from .synthesis.h2 import RMSBounds, h2_state_feedback, pareto_front
    from .synthesis.inverse_lqr import inverse_lqr
    from .synthesis.lqr import paper_lqr

    spec = _design_spec(args)
    _fixed_by_design(args, "speed", "road")
    speed = spec.speed if spec is not None else (10.0 if args.speed is None else args.speed)
    road_class = _design_road(args, spec)
    lqr_design = _build(args, "lqr", speed=speed, road_class=road_class, ideal_force=True)
    vehicle, actuator = lqr_design.spec.vehicle, lqr_design.spec.actuator
    sys_lin = quarter_car(vehicle).linearize()
    bounds = RMSBounds.paper(vehicle, force_authority=force_limit(vehicle, actuator),
                             suspension_deflection=args.max_deflection_rms,
                             dynamic_tire_load=args.max_tire_load_rms,
                             actuator_force=args.max_force_rms)
    print(f"tuning for class {road_class} at {speed:g} m/s; vehicle {_vehicle_label(args)}")
    design = h2_state_feedback(sys_lin, roughness=road_class, speed=speed, bounds=bounds)
    print(design.summary())
    inv = inverse_lqr(sys_lin, design.K, structure="paper")
    print(inv.summary())
    if args.pareto:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        front = pareto_front(sys_lin, roughness=road_class, speed=speed,
                             tire_load_bounds=args.pareto, bounds=bounds, progress=True)
        csv_path = front.to_csv(out / "pareto.csv")
        zero = np.zeros((1, sys_lin.n_states))
        K_lqr = paper_lqr(sys_lin, **lqr_design.spec.weights).K
        points = {"PS": closed_loop_rms(sys_lin, zero, roughness=road_class, speed=speed),
                  "LQR": closed_loop_rms(sys_lin, K_lqr, roughness=road_class, speed=speed)}
        fpl = _build(args, "fpl", speed=speed, road_class=road_class, ideal_force=True)
        points["FPL"] = controller_rms(sys_lin, fpl.margin_controller.linearize(),
                                       roughness=road_class, speed=speed)
        markers = {k: (v["body_accel"], v["dynamic_tire_load"]) for k, v in points.items()}
        ax = plot_pareto(front, markers=markers)
        png = save_figure(ax.figure, out / "pareto.png")
        print(f"wrote {csv_path} and {png}")
    return 0


def _cmd_bound(args: argparse.Namespace) -> int:
    from .road import road_from_name
    from .studies.paper import LABELS, design_scores

    spec = _design_spec(args)
    road_name = "file" if args.road_file else _road(args.road, "iso-c", allow_file=True)
    road = road_from_name(road_name, speed=args.speed, duration=args.duration,
                          dt=args.road_dt if road_name.startswith("iso-") else 1e-3,
                          seed=args.seed, road_file=args.road_file)
    bound, scores = design_scores(road, duration=min(args.duration, float(road.time[-1])),
                                  design=spec,
                                  vehicle=None if spec is not None else _vehicle(args),
                                  actuator=None if spec is not None else _actuator(args))
    print(f"optimal bound on {road_name} at {args.speed:g} m/s, {bound.time[-1] + 1e-3:g} s "
          f"(IPOPT {bound.status}, {bound.solve_time:.1f} s); objective: mean of "
          f"mean(x^2)/RMS_passive^2 over accel, deflection, tire load; vehicle "
          f"{_vehicle_label(args)}")
    print(f"  {'bound':<8} {bound.objective:.4f}")
    for name, score in scores.items():
        print(f"  {LABELS.get(name, name):<8} {score:.4f}  ({score / bound.objective:.2f} x bound)")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from .export import build_shared_library, export_controller

    spec = _design_spec(args)
    name = _controller(args, "fpl")
    if name == "passive":
        raise SuspensionOCPError("the passive suspension has no controller to export")
    _fixed_by_design(args, "speed", "road")
    if spec is not None:
        design = _build(args, name, speed=spec.speed, road_class=spec.road_class,
                        ideal_force=args.ideal_force)
    else:
        design = _build(args, name, speed=10.0 if args.speed is None else args.speed,
                        road_class=_design_road(args, None), ideal_force=bool(args.ideal_force))
    exp = export_controller(design.controller, args.out, name=f"{name}_step")
    print(f"wrote {exp.c_file}, {exp.h_file} and {exp.manifest} "
          f"(period {design.controller.period * 1e3:g} ms; designed for class "
          f"{design.spec.road_class} at {design.spec.speed:g} m/s; vehicle "
          f"{_vehicle_label(args)})")
    if args.build:
        print(f"built {build_shared_library(exp)}")
    return 0


_ROAD_HELP = ("iso-a ... iso-h (ISO 8608 class, case-insensitive) or bump (0.11 m at 1 s); a "
              "bump run is designed for class C, and says so")
_VEHICLE_HELP = ("a shipped vehicle (truck, car) or a vehicle TOML ([vehicle], optional "
                 "[actuator]; without one an actuator is sized for the vehicle); default truck")
_DESIGN_HELP = ("a design file (Design.save(): [design], [vehicle], [actuator] and the "
                "controller tables); excludes --vehicle")


def _vehicle_options(cmd: argparse.ArgumentParser) -> None:
    cmd.add_argument("--vehicle", default=None, help=_VEHICLE_HELP)
    cmd.add_argument("--design", default=None, help=_DESIGN_HELP)


def _build_parser() -> argparse.ArgumentParser:
    from .studies.designs import design_names

    parser = argparse.ArgumentParser(
        prog="suspension-ocp",
        description="Optimal-control design toolkit for active vehicle suspensions.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    sim = sub.add_parser("simulate", help="simulate one controller on one road")
    sim.add_argument("--controller", default=None, choices=design_names(),
                     help="default passive (or the design file's)")
    sim.add_argument("--road", default=None, help=_ROAD_HELP + "; default iso-c (or the "
                     "design file's class)")
    sim.add_argument("--road-file", default=None, help="CSV of distance [m], height [m]")
    sim.add_argument("--speed", type=float, default=None,
                     help="vehicle speed [m/s]; default 10 (or the design file's)")
    sim.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    sim.add_argument("--seed", type=int, default=0, help="random road seed")
    sim.add_argument("--road-dt", type=float, default=0.01,
                     help="step of the random road [s] (the paper's 0.01 s; interpolated)")
    sim.add_argument("--ideal-force", action="store_true", default=None,
                     help="drive an ideal force actuator instead of the hydraulic cylinder")
    sim.add_argument("--sensor-noise", default=None,
                     help="white measurement noise, name=std pairs in output units, e.g. "
                          "body_accel=0.05,suspension_deflection=1e-4")
    sim.add_argument("--noise-seed", type=int, default=0, help="seed of the sensor noise")
    sim.add_argument("--tire", default=None, choices=("linear", "unilateral"),
                     help="linear (the paper's: the tire also pulls; default) or unilateral "
                          "(the wheel leaves the road)")
    _vehicle_options(sim)
    sim.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    sim.add_argument("--plot", default=None, help="write the time-series figure (PNG)")
    sim.add_argument("--save", default=None, help="write the full result (.npz)")
    sim.set_defaults(func=_cmd_simulate)

    par = sub.add_parser("params", help="print or write the default parameters")
    par.add_argument("--write", default=None, help="write them to this TOML file")
    par.set_defaults(func=_cmd_params)

    act = sub.add_parser("actuator", help="hydraulic actuator limits and figures")
    act.add_argument("--report", action="store_true", help="print the actuator's limits")
    _vehicle_options(act)
    act.add_argument("--figures", default=None,
                     help="write actuator_force_step.png and actuator_envelope.png here")
    act.set_defaults(func=_cmd_actuator)

    mar = sub.add_parser("margins", help="stability margins of a design; exit 1 if a bound "
                                          "is violated")
    mar.add_argument("--controller", default=None, choices=design_names(),
                     help="default lqg (or the design file's)")
    mar.add_argument("--speed", type=float, default=None, help="design speed [m/s]; default 10")
    mar.add_argument("--road", default=None, help="design road: " + _ROAD_HELP)
    _vehicle_options(mar)
    mar.add_argument("--min-gain-margin-db", type=float, default=6.0)
    mar.add_argument("--min-phase-margin-deg", type=float, default=45.0)
    mar.add_argument("--min-delay-margin-ms", type=float, default=5.0)
    mar.add_argument("--max-sensitivity-peak", type=float, default=None)
    mar.add_argument("--robust", action="store_true",
                     help="also check sprung mass -30 %% .. +30 %% and the Figure 8 speeds")
    mar.set_defaults(func=_cmd_margins)

    tun = sub.add_parser("tune", help="H2 state feedback by LMI (cvxpy), inverse LQR weights, "
                                      "Pareto front")
    tun.add_argument("--road", default=None, help="design road: " + _ROAD_HELP)
    tun.add_argument("--speed", type=float, default=None,
                     help="vehicle speed [m/s]; default 10")
    _vehicle_options(tun)
    tun.add_argument("--max-deflection-rms", type=float, default=None,
                     help="[m]; default travel limit / 3")
    tun.add_argument("--max-tire-load-rms", type=float, default=None,
                     help="[N]; default static wheel load / 3")
    tun.add_argument("--max-force-rms", type=float, default=None,
                     help="[N]; default the actuator's authority / 3")
    tun.add_argument("--pareto", type=int, default=0,
                     help="number of points of the comfort / grip front to write")
    tun.add_argument("--out", default="results/tuning", help="folder for pareto.csv/png")
    tun.set_defaults(func=_cmd_tune)

    bnd = sub.add_parser("bound", help="full-preview optimal bound on a road record, and "
                                       "each design's distance from it")
    bnd.add_argument("--road", default=None, help=_ROAD_HELP + "; default iso-c")
    bnd.add_argument("--road-file", default=None, help="CSV of distance [m], height [m]")
    bnd.add_argument("--speed", type=float, default=10.0, help="vehicle speed [m/s]")
    bnd.add_argument("--duration", type=float, default=10.0, help="record length [s]")
    bnd.add_argument("--seed", type=int, default=0, help="random road seed")
    bnd.add_argument("--road-dt", type=float, default=0.01, help="random road step [s]")
    _vehicle_options(bnd)
    bnd.set_defaults(func=_cmd_bound)

    exp = sub.add_parser("export", help="write a controller step as self-contained C")
    exp.add_argument("--controller", default=None, choices=design_names(),
                     help="default fpl (or the design file's)")
    exp.add_argument("--speed", type=float, default=None, help="design speed [m/s]; default 10")
    exp.add_argument("--road", default=None, help="design road: " + _ROAD_HELP)
    _vehicle_options(exp)
    exp.add_argument("--ideal-force", action="store_true", default=None,
                     help="the outer controller alone (force demand out), no force loop")
    exp.add_argument("--out", default="export", help="output folder")
    exp.add_argument("--build", action="store_true",
                     help="also compile a shared library (gcc -std=c99 -Wall -Werror -O2)")
    exp.set_defaults(func=_cmd_export)

    rep = sub.add_parser("reproduce", help="run the paper's study and write results/")
    rep.add_argument("--out", default="results", help="output folder")
    rep.add_argument("--fast", action="store_true", help="short records (for CI smoke runs)")
    _vehicle_options(rep)
    rep.set_defaults(func=_cmd_reproduce)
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
        bounds), 2 when the library rejected an input (the error is printed on
        standard error).
    """
    parser = _build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except SuspensionOCPError as exc:
        print(f"suspension-ocp {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
