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
        from .models.hydraulic import ActuatorParams
    except ImportError:  # pragma: no cover - during development only
        return None
    return ActuatorParams.from_toml(path) if path else ActuatorParams.paper()


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .road import road_from_name
    from .sim.simulate import simulate
    from .studies.designs import build_design

    vehicle = _vehicle(args)
    actuator = _actuator(args)
    road_name = "file" if args.road_file else args.road
    design = build_design(args.controller, vehicle=vehicle, actuator=actuator,
                          speed=args.speed, road_class=_road_class(road_name))
    road = road_from_name(road_name, speed=args.speed, duration=args.duration,
                          dt=design.dt, seed=args.seed, road_file=args.road_file)
    result = simulate(design.plant, design.controller, road, dt=design.dt,
                      duration=min(args.duration, float(road.time[-1])))
    settings = {
        "controller": args.controller,
        "road": road_name if not args.road_file else f"file:{args.road_file}",
        "speed": args.speed,
        "duration": float(result.metadata["duration_s"]),
        "seed": args.seed,
        "dt": design.dt,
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


def _road_class(road_name: str) -> str:
    return road_name[4:].upper() if road_name.startswith("iso-") else "C"


def _cmd_params(args: argparse.Namespace) -> int:
    from .params import VehicleParams, describe, write_toml

    params = [VehicleParams.paper()]
    try:
        from .models.hydraulic import ActuatorParams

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


def _build_parser() -> argparse.ArgumentParser:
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

    rep = sub.add_parser("reproduce", help="run the paper's study and write results/")
    rep.add_argument("--out", default="results", help="output folder")
    rep.add_argument("--fast", action="store_true", help="short records (for CI smoke runs)")
    rep.set_defaults(func=_cmd_reproduce)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``suspension-ocp`` console script."""
    parser = _build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except SuspensionOCPError as exc:
        print(f"suspension-ocp {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
