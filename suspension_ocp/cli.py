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
    road_dt = args.road_dt if road_name.startswith("iso-") else design.dt
    road = road_from_name(road_name, speed=args.speed, duration=args.duration,
                          dt=road_dt, seed=args.seed, road_file=args.road_file)
    noise = _parse_noise(args.sensor_noise)
    result = simulate(design.plant, design.controller, road, dt=design.dt,
                      duration=min(args.duration, float(road.time[-1])), sensor_noise=noise,
                      rng=np.random.default_rng(args.noise_seed) if noise else None)
    settings = {
        "controller": args.controller,
        "road": road_name if not args.road_file else f"file:{args.road_file}",
        "speed": args.speed,
        "duration": float(result.metadata["duration_s"]),
        "seed": args.seed,
        "dt": design.dt,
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
    import math

    import numpy as np

    from .models.coupled import hydraulic_quarter_car, recommended_step
    from .models.quarter_car import quarter_car
    from .studies.designs import FORCE_LOOP_GAIN, IDEAL_PERIOD
    from .studies.hydraulic_loop import design_loops, worst_margins
    from .synthesis.h2 import RMSBounds
    from .synthesis.inverse_lqr import inverse_lqr
    from .synthesis.loop_plants import VehiclePolytope, actuator_force_authority, with_actuator_lag
    from .synthesis.margin_floor import MarginFloor
    from .synthesis.margin_h2 import margin_h2_design

    vehicle, actuator = _vehicle(args), _actuator(args)
    road_class = _road_class(args.road)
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
        period = args.period or recommended_step(hydraulic_quarter_car(vehicle, actuator))[1]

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
    out = Path(args.out) if args.out else (Path("results/tuning") if args.pareto else None)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "designs.json").write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
        state_names = list(sys_lin.state_names)
        with (out / "designs.csv").open("w", encoding="utf-8") as fh:
            fh.write(",".join(["name", "loop", "period [s]", "meets_floor"]
                              + [f"K[{n}]" for n in state_names]) + "\n")
            for row in rows:
                fh.write(",".join([row["name"], row["loop"], repr(row["period_s"]),
                                   str(row["meets_floor"])]
                                  + [repr(k) for k in row["K"]]) + "\n")
        written = [out / "designs.json", out / "designs.csv"]
        if front is not None:
            from .plotting import plot_pareto, save_figure
            from .studies.designs import tuned_lqr
            from .synthesis.covariance import sampled_closed_loop_rms

            written.append(front.to_csv(out / "pareto.csv"))
            K_lqr = tuned_lqr(vehicle).K
            if args.loop == "hydraulic":  # the LQR behind the force loop: no gain on its lag
                K_lqr = np.hstack([K_lqr, np.zeros((1, 1))])
            zero = np.zeros((1, sys_lin.n_states))
            points = {name: sampled_closed_loop_rms(sys_lin, K, period=period, **road)
                      for name, K in (("PS", zero), ("LQR", K_lqr))}
            markers = {k: (v["body_accel"], v["dynamic_tire_load"]) for k, v in points.items()}
            ax = plot_pareto(front, markers=markers)
            written.append(save_figure(ax.figure, out / "pareto.png"))
        print("wrote " + ", ".join(str(p) for p in written), file=log)
    if not returned:
        print("no design meets the margin floor; relax a bound or the floor", file=sys.stderr)
        return 1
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
    exp = export_controller(design.controller, args.out, name=f"{args.controller}_step")
    print(f"wrote {exp.c_file}, {exp.h_file} and {exp.manifest} "
          f"(period {design.controller.period * 1e3:g} ms)")
    if args.build:
        print(f"built {build_shared_library(exp)}")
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
    sim.add_argument("--road-dt", type=float, default=0.01,
                     help="step of the random road [s] (the paper's 0.01 s; interpolated)")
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

    tun = sub.add_parser("tune", help="minimum-acceleration state feedback meeting RMS bounds "
                                      "and a margin floor at the loop it runs on; Pareto "
                                      "front, robust design, inverse LQR weights")
    tun.add_argument("--road", default="iso-c", help="ISO 8608 class (iso-a ... iso-h)")
    tun.add_argument("--speed", type=float, default=10.0, help="vehicle speed [m/s]")
    tun.add_argument("--vehicle", default=None,
                     help="parameter TOML ([vehicle] and [actuator] tables)")
    tun.add_argument("--loop", default="hydraulic", choices=("hydraulic", "ideal"),
                     help="hydraulic: the car behind the force loop's lag (1/k_p) at the "
                          "hydraulic controller period (default); ideal: the ideal-force car "
                          "at 1 ms")
    tun.add_argument("--period", type=float, default=None,
                     help="controller period [s] (default: the loop's)")
    tun.add_argument("--method", default="refined", choices=("refined", "lmi"),
                     help="refined: local search with certified margins (default); lmi: one "
                          "common-Lyapunov SDP (conservative)")
    tun.add_argument("--max-deflection-rms", type=float, default=None,
                     help="[m]; default the travel limit / 3")
    tun.add_argument("--max-tire-load-rms", type=float, default=None,
                     help="[N]; default static wheel load / 3")
    tun.add_argument("--max-force-rms", type=float, default=None,
                     help="[N]; default the actuator's incremental authority / 3")
    tun.add_argument("--min-gain-margin-db", type=float, default=6.0)
    tun.add_argument("--min-phase-margin-deg", type=float, default=45.0)
    tun.add_argument("--min-delay-margin-ms", type=float, default=5.0)
    tun.add_argument("--allow-fragile", action="store_true",
                     help="also return designs below the margin floor (flagged), and the "
                          "minimum-acceleration design without a floor")
    tun.add_argument("--robust", action="store_true",
                     help="also a design for every vehicle of m_s -30 %% .. +30 %%, "
                          "k_t +/-20 %%")
    tun.add_argument("--pareto", type=int, default=0,
                     help="number of points of the comfort / grip front under the floor")
    tun.add_argument("--json", action="store_true",
                     help="print the returned designs as a JSON list, one object per design "
                          "(null: an unbounded margin)")
    tun.add_argument("--out", default=None,
                     help="folder for designs.json/csv (and pareto.csv/png; default "
                          "results/tuning with --pareto)")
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
