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


def _vehicle(args: argparse.Namespace):
    from .params import VehicleParams

    return VehicleParams.from_toml(args.vehicle) if args.vehicle else VehicleParams.paper()


def _actuator(args: argparse.Namespace):
    path = getattr(args, "vehicle", None)
    try:
        from .models.hydraulic.params import ActuatorParams
    except ImportError:  # pragma: no cover - during development only
        return None
    return ActuatorParams.from_toml(path) if path else ActuatorParams.paper()


def _cmd_simulate(args: argparse.Namespace) -> int:
    import numpy as np

    from .road import road_from_name
    from .sim.simulate import simulate
    from .studies.designs import build_design

    vehicle = _vehicle(args)
    actuator = _actuator(args)
    road_name = "file" if args.road_file else args.road
    design = build_design(args.controller, vehicle=vehicle, actuator=actuator,
                          speed=args.speed, road_class=_road_class(road_name),
                          ideal_force=args.ideal_force, tire=args.tire)
    # The design's step was chosen for integrator="auto"; another integrator without
    # --dt gets its own step from the simulator's convergence check.
    dt = args.dt if args.dt is not None else (design.dt if args.integrator == "auto" else None)
    road_dt = args.road_dt if road_name.startswith("iso-") else (dt or design.dt)
    road = road_from_name(road_name, speed=args.speed, duration=args.duration,
                          dt=road_dt, seed=args.seed, road_file=args.road_file)
    noise = _parse_noise(args.sensor_noise)
    result = simulate(design.plant, design.controller, road, dt=dt, integrator=args.integrator,
                      duration=min(args.duration, float(road.time[-1])), sensor_noise=noise,
                      rng=np.random.default_rng(args.noise_seed) if noise else None)
    settings = {
        "controller": args.controller,
        "road": road_name if not args.road_file else f"file:{args.road_file}",
        "speed": args.speed,
        "duration": float(result.metadata["duration_s"]),
        "seed": args.seed,
        "dt": result.metadata["dt_s"],
        "integrator": result.metadata["integrator"],
        "road_dt": road_dt,
        "ideal_force": args.ideal_force,
        "tire": args.tire,
        "sensor_noise": noise,
        "noise_seed": args.noise_seed if noise else None,
        "vehicle": args.vehicle or "paper (Table 4)",
    }
    if args.plot:
        from .plotting import plot_time_series, save_figure

        save_figure(plot_time_series([result], title=f"{args.controller} on {road_name}"),
                    args.plot)
    if args.save:
        result.save(args.save)
    if args.json:
        print(json.dumps({**result.metrics, "settings": settings}))
    else:
        print(f"{args.controller} on {settings['road']} at {args.speed:g} m/s, "
              f"{settings['duration']:g} s, seed {args.seed}")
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


def _road_class(road_name: str) -> str:
    return road_name[4:].upper() if road_name.startswith("iso-") else "C"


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

    run_paper_study(Path(args.out), fast=args.fast, progress=True)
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
    if args.report:
        print(report_text(vehicle, actuator))
    if args.figures:
        import numpy as np

        from .plotting import plot_force_step, plot_force_velocity_envelope, save_figure

        k_p, step = 300.0, 30e3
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
    from .studies.designs import build_design

    if args.controller == "passive":
        raise SuspensionOCPError("margins need an active controller (lqr, lqg or fpl); "
                                 "the passive suspension has no loop to break")
    return build_design(args.controller, vehicle=_vehicle(args),
                        speed=args.speed if speed is None else speed,
                        road_class=_road_class(args.road), ideal_force=True)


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


def _cmd_tune(args: argparse.Namespace) -> int:
    import numpy as np

    from .models.quarter_car import quarter_car
    from .plotting import plot_pareto, save_figure
    from .studies.designs import build_design, tuned_lqr
    from .synthesis.covariance import closed_loop_rms, controller_rms
    from .synthesis.h2 import RMSBounds, h2_state_feedback, pareto_front
    from .synthesis.inverse_lqr import inverse_lqr

    vehicle = _vehicle(args)
    sys_lin = quarter_car(vehicle).linearize()
    road_class = _road_class(args.road)
    bounds = RMSBounds.paper(vehicle, suspension_deflection=args.max_deflection_rms,
                             dynamic_tire_load=args.max_tire_load_rms,
                             actuator_force=args.max_force_rms)
    design = h2_state_feedback(sys_lin, roughness=road_class, speed=args.speed, bounds=bounds)
    print(design.summary())
    inv = inverse_lqr(sys_lin, design.K, structure="paper")
    print(inv.summary())
    if args.pareto:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        front = pareto_front(sys_lin, roughness=road_class, speed=args.speed,
                             tire_load_bounds=args.pareto, bounds=bounds, progress=True)
        csv_path = front.to_csv(out / "pareto.csv")
        zero = np.zeros((1, sys_lin.n_states))
        points = {"PS": closed_loop_rms(sys_lin, zero, roughness=road_class, speed=args.speed),
                  "LQR": closed_loop_rms(sys_lin, tuned_lqr(vehicle).K, roughness=road_class,
                                         speed=args.speed)}
        fpl = build_design("fpl", vehicle=vehicle, speed=args.speed, road_class=road_class,
                           ideal_force=True)
        points["FPL"] = controller_rms(sys_lin, fpl.margin_controller.linearize(),
                                       roughness=road_class,
                                       speed=args.speed)
        markers = {k: (v["body_accel"], v["dynamic_tire_load"]) for k, v in points.items()}
        ax = plot_pareto(front, markers=markers)
        png = save_figure(ax.figure, out / "pareto.png")
        print(f"wrote {csv_path} and {png}")
    return 0


def _cmd_bound(args: argparse.Namespace) -> int:
    from .road import road_from_name
    from .studies.paper import LABELS, design_scores

    road_name = "file" if args.road_file else args.road
    road = road_from_name(road_name, speed=args.speed, duration=args.duration,
                          dt=args.road_dt if road_name.startswith("iso-") else 1e-3,
                          seed=args.seed, road_file=args.road_file)
    bound, scores = design_scores(road, duration=min(args.duration, float(road.time[-1])))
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
    design = build_design(args.controller, vehicle=_vehicle(args), actuator=_actuator(args),
                          speed=args.speed, road_class=_road_class(args.road),
                          ideal_force=args.ideal_force)
    ctrl = design.controller
    exp = export_controller(ctrl, args.out, name=f"{args.controller}_step")
    rates = (f"period {ctrl.period * 1e3:g} ms" if not ctrl.is_multirate else
             f"{exp.functions[0]} every {ctrl.period * 1e3:g} ms, {exp.functions[1]} every "
             f"{ctrl.tick_period * 1e3:g} ms")
    print(f"wrote {exp.c_file}, {exp.h_file} and {exp.manifest} ({rates})")
    if args.build:
        print(f"built {build_shared_library(exp)}")
    return 0


def _build_parser() -> argparse.ArgumentParser:
    from .sim.integrators import INTEGRATORS
    from .studies.designs import design_names

    parser = argparse.ArgumentParser(
        prog="suspension-ocp",
        description="Optimal-control design toolkit for active vehicle suspensions.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    sim = sub.add_parser("simulate", help="simulate one controller on one road")
    sim.add_argument("--controller", default="passive", choices=design_names())
    sim.add_argument("--road", default="iso-c",
                     help="iso-a ... iso-h (ISO 8608 class) or bump (0.11 m at 1 s)")
    sim.add_argument("--road-file", default=None, help="CSV of distance [m], height [m]")
    sim.add_argument("--speed", type=float, default=10.0, help="vehicle speed [m/s]")
    sim.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    sim.add_argument("--seed", type=int, default=0, help="random road seed")
    sim.add_argument("--road-dt", type=float, default=0.01,
                     help="step of the random road [s] (the paper's 0.01 s; interpolated)")
    sim.add_argument("--dt", type=float, default=None,
                     help="plant step [s]; default the design's, chosen by a convergence "
                          "check (below 1e-5 s it warns)")
    sim.add_argument("--integrator", default="auto", choices=INTEGRATORS,
                     help="plant integrator: auto (exact for a linear plant, ros2 "
                          "otherwise), rk4, ros2 (L-stable Rosenbrock), exact")
    sim.add_argument("--ideal-force", action="store_true",
                     help="drive an ideal force actuator instead of the hydraulic cylinder")
    sim.add_argument("--sensor-noise", default=None,
                     help="white measurement noise, name=std pairs in output units, e.g. "
                          "body_accel=0.05,suspension_deflection=1e-4")
    sim.add_argument("--noise-seed", type=int, default=0, help="seed of the sensor noise")
    sim.add_argument("--tire", default="linear", choices=("linear", "unilateral"),
                     help="linear (the paper's: the tire also pulls) or unilateral "
                          "(the wheel leaves the road)")
    sim.add_argument("--vehicle", default=None, help="parameter TOML (see `params --write`)")
    sim.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    sim.add_argument("--plot", default=None, help="write the time-series figure (PNG)")
    sim.add_argument("--save", default=None, help="write the full result (.npz)")
    sim.set_defaults(func=_cmd_simulate)

    par = sub.add_parser("params", help="print or write the default parameters")
    par.add_argument("--write", default=None, help="write them to this TOML file")
    par.set_defaults(func=_cmd_params)

    act = sub.add_parser("actuator", help="hydraulic actuator limits and figures")
    act.add_argument("--report", action="store_true", help="print the actuator's limits")
    act.add_argument("--vehicle", default=None,
                     help="parameter TOML with [vehicle] and [actuator] tables")
    act.add_argument("--figures", default=None,
                     help="write actuator_force_step.png and actuator_envelope.png here")
    act.set_defaults(func=_cmd_actuator)

    mar = sub.add_parser("margins", help="stability margins of a design; exit 1 if a bound "
                                          "is violated")
    mar.add_argument("--controller", default="lqg", choices=design_names())
    mar.add_argument("--speed", type=float, default=10.0, help="design speed [m/s]")
    mar.add_argument("--road", default="iso-c", help="design road class (iso-a ... iso-h)")
    mar.add_argument("--vehicle", default=None, help="parameter TOML")
    mar.add_argument("--min-gain-margin-db", type=float, default=6.0)
    mar.add_argument("--min-phase-margin-deg", type=float, default=45.0)
    mar.add_argument("--min-delay-margin-ms", type=float, default=5.0)
    mar.add_argument("--max-sensitivity-peak", type=float, default=None)
    mar.add_argument("--robust", action="store_true",
                     help="also check sprung mass -30 %% .. +30 %% and the Figure 8 speeds")
    mar.set_defaults(func=_cmd_margins)

    tun = sub.add_parser("tune", help="H2 state feedback by LMI (cvxpy), inverse LQR weights, "
                                      "Pareto front")
    tun.add_argument("--road", default="iso-c", help="ISO 8608 class (iso-a ... iso-h)")
    tun.add_argument("--speed", type=float, default=10.0, help="vehicle speed [m/s]")
    tun.add_argument("--vehicle", default=None, help="parameter TOML")
    tun.add_argument("--max-deflection-rms", type=float, default=None,
                     help="[m]; default 110 mm / 3")
    tun.add_argument("--max-tire-load-rms", type=float, default=None,
                     help="[N]; default static wheel load / 3")
    tun.add_argument("--max-force-rms", type=float, default=None, help="[N]; default 86 kN / 3")
    tun.add_argument("--pareto", type=int, default=0,
                     help="number of points of the comfort / grip front to write")
    tun.add_argument("--out", default="results/tuning", help="folder for pareto.csv/png")
    tun.set_defaults(func=_cmd_tune)

    bnd = sub.add_parser("bound", help="full-preview optimal bound on a road record, and "
                                       "each design's distance from it")
    bnd.add_argument("--road", default="iso-c", help="iso-a ... iso-h or bump")
    bnd.add_argument("--road-file", default=None, help="CSV of distance [m], height [m]")
    bnd.add_argument("--speed", type=float, default=10.0, help="vehicle speed [m/s]")
    bnd.add_argument("--duration", type=float, default=10.0, help="record length [s]")
    bnd.add_argument("--seed", type=int, default=0, help="random road seed")
    bnd.add_argument("--road-dt", type=float, default=0.01, help="random road step [s]")
    bnd.set_defaults(func=_cmd_bound)

    exp = sub.add_parser("export", help="write a controller step as self-contained C")
    exp.add_argument("--controller", default="fpl", choices=design_names())
    exp.add_argument("--speed", type=float, default=10.0, help="design speed [m/s]")
    exp.add_argument("--road", default="iso-c", help="design road class (iso-a ... iso-h)")
    exp.add_argument("--vehicle", default=None, help="parameter TOML")
    exp.add_argument("--ideal-force", action="store_true",
                     help="the outer controller alone (force demand out), no force loop")
    exp.add_argument("--out", default="export", help="output folder")
    exp.add_argument("--build", action="store_true",
                     help="also compile a shared library (gcc -std=c99 -Wall -Werror -O2)")
    exp.set_defaults(func=_cmd_export)

    rep = sub.add_parser("reproduce", help="run the paper's study and write results/")
    rep.add_argument("--out", default="results", help="output folder")
    rep.add_argument("--fast", action="store_true", help="short records (for CI smoke runs)")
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
