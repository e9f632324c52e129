"""``suspension-ocp tune``: state feedback that meets RMS bounds and a margin floor."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from ..outputs import atomic_directory, check_output_dir, check_output_file
from .common import (
    TUNE_WRITER,
    add_design_road,
    add_speed,
    add_vehicle,
    build,
    count,
    design_road,
    design_spec,
    fixed_by_design,
    real,
)

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Add the ``tune`` command.

    Parameters
    ----------
    sub : argparse subparsers
        The subcommand registry.
    """
    tun = sub.add_parser("tune", help="minimum-acceleration state feedback meeting RMS bounds "
                                      "and a margin floor at the loop it runs on; Pareto "
                                      "front, robust design, inverse LQR weights",
                         description="State feedback designs that meet RMS bounds and a "
                                     "margin floor at the loop they run on; every returned "
                                     "design with its RMS values and margins.")
    add_design_road(tun)
    add_speed(tun, default=None)
    add_vehicle(tun, design_help="; or the word fpl: tune the FPL design's impedance, "
                                 "position gains and washout for --vehicle by IPOPT on "
                                 "Lyapunov gradients of its stationary RMS (--out DIR writes "
                                 "DIR/design.toml for simulate --design)")
    tun.add_argument("--loop", default="hydraulic", choices=("hydraulic", "ideal"),
                     help="hydraulic: the car behind the force loop's lag (1/k_p) at the outer "
                          "controller period; ideal: the ideal-force car at 1 ms")
    tun.add_argument("--period", type=real("s", minimum=0.0), default=None,
                     help="controller period [s] (default: the loop's)")
    tun.add_argument("--method", default=None, choices=("refined", "lmi"),
                     help="refined (default): local search with certified margins; lmi: one "
                          "common-Lyapunov SDP (conservative)")
    tun.add_argument("--max-deflection-rms", type=real("m", minimum=0.0), default=None,
                     help="RMS suspension deflection bound [m]; default the travel limit / 3")
    tun.add_argument("--max-tire-load-rms", type=real("N", minimum=0.0), default=None,
                     help="RMS dynamic tire load bound [N]; default static wheel load / 3")
    tun.add_argument("--max-force-rms", "--force-rms", type=real("N", minimum=0.0),
                     default=None,
                     help="RMS actuator force bound [N]; default the actuator's incremental "
                          "authority / 3 (--design fpl: the rule FPL's own force RMS)")
    tun.add_argument("--min-gain-margin-db", type=real("dB", minimum=0.0, strict=False),
                     default=6.0, help="margin floor: gain margin both ways [dB]")
    tun.add_argument("--min-phase-margin-deg", type=real("deg", minimum=0.0, strict=False),
                     default=45.0, help="margin floor: phase margin [deg]")
    tun.add_argument("--min-delay-margin-ms", type=real("ms", minimum=0.0, strict=False),
                     default=5.0, help="margin floor: delay margin [ms]")
    tun.add_argument("--allow-fragile", action="store_true",
                     help="also return designs below the margin floor (flagged), and the "
                          "minimum-acceleration design without a floor")
    tun.add_argument("--tune-lqg-weights", action="store_true",
                     help="with --design fpl: also tune the LQG's LQR weights q1..q4")
    tun.add_argument("--robust", action="store_true",
                     help="also a design for every vehicle of m_s -30 %% .. +30 %%, "
                          "k_t +/-20 %%")
    tun.add_argument("--pareto", type=count, default=0,
                     help="number of points of the comfort / grip front under the floor")
    tun.add_argument("--json", action="store_true",
                     help="print the returned designs as a JSON list, one object per design "
                          "(null: an unbounded margin)")
    tun.add_argument("--out", default=None, metavar="DIR",
                     help="folder for designs.json/csv (and pareto.csv/png with --pareto; "
                          "replaced as a whole); default results/tuning with --pareto")
    tun.add_argument("--save-design", default=None, metavar="FILE.toml",
                     help="write the first returned design as a design file (the lqr design "
                          "with this gain), for simulate/margins --design FILE")
    tun.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``tune``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        Exit status: 0 with designs returned, 1 when none meets the margin floor.
    """
    from .cmd_tune_fpl import FPL_DESIGN, run_fpl

    if args.design == FPL_DESIGN:
        return run_fpl(args)
    if args.tune_lqg_weights:
        from ..exceptions import SuspensionOCPError

        raise SuspensionOCPError("--tune-lqg-weights is an option of --design fpl (the FPL's "
                                 "LQG); the state-feedback tuner has no LQG (drop it)")
    import math

    import numpy as np

    from ..models.quarter_car import quarter_car
    from ..studies.designs import FORCE_LOOP_GAIN, IDEAL_PERIOD, OUTER_PERIOD
    from ..studies.hydraulic_loop import design_loops, worst_margins
    from ..synthesis.h2 import RMSBounds
    from ..synthesis.inverse_lqr import inverse_lqr
    from ..synthesis.loop_plants import VehiclePolytope, actuator_force_authority, with_actuator_lag
    from ..synthesis.margin_floor import MarginFloor
    from ..synthesis.margin_h2 import margin_h2_design

    save = (check_output_file("--save-design", args.save_design, suffixes=(".toml",))
            if args.save_design else None)
    out = None
    if args.out is not None or args.pareto:
        out = check_output_dir("--out", args.out or "results/tuning", command=TUNE_WRITER)
    spec = design_spec(args)
    fixed_by_design(args, "speed", "road")
    speed = spec.speed if spec is not None else (10.0 if args.speed is None else args.speed)
    road_class = design_road(args)
    # the vehicle and the actuator the designs will run on (sized for the vehicle if none
    # is given), as the LQR design resolves them
    ref = build(args, "lqr", speed=speed, road_class=road_class, ideal_force=True)
    vehicle, actuator = ref.spec.vehicle, ref.spec.actuator
    road = dict(roughness=road_class, speed=speed)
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
    method = args.method or "refined"
    designs = [("min_accel", margin_h2_design(sys_lin, floor=floor, method=method,
                                              **common))]
    if args.robust:
        poly = VehiclePolytope(vehicle)
        designs.append(("robust", margin_h2_design(sys_lin, floor=floor, method=method,
                                                   vertices=poly.plants(linearize),
                                                   initial_gain=designs[0][1].K, **common)))
    if args.allow_fragile:
        designs.append(("min_accel_no_floor", margin_h2_design(sys_lin, floor=None, **common)))
    front = None
    if args.pareto:
        from ..synthesis.margin_pareto import margin_pareto_front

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
              f"{road_class} road at {speed:g} m/s; margins at the actuator (loop_margins)"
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
                from ..plotting import plot_pareto, save_figure
                from ..synthesis.covariance import sampled_closed_loop_rms
                from ..synthesis.lqr import paper_lqr

                front.to_csv(tmp / "pareto.csv")
                K_lqr = paper_lqr(quarter_car(vehicle).linearize(), **ref.spec.weights).K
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
    if save is not None:
        _save_design(save, returned[0], n_car=len(car_states), vehicle=vehicle,
                     actuator=actuator, speed=speed, road_class=road_class, loop=args.loop,
                     log=log)
    return 0


def _save_design(path: Any, returned: tuple, *, n_car: int, vehicle: Any, actuator: Any,
                 speed: float, road_class: str, loop: str, log: Any) -> None:
    """Write a returned design as the ``lqr`` design running its gain (a design file)."""
    import numpy as np

    from ..exceptions import SuspensionOCPError
    from ..studies.design_file import StateFeedbackGain
    from ..studies.designs import FORCE_LOOP_GAIN, build_design

    name, d = returned[0], returned[1]
    K = np.asarray(d.K, dtype=float)
    if np.any(K[:, n_car:] != 0.0):
        raise SuspensionOCPError(
            f"--save-design: design {name!r} feeds back the force loop's lag state "
            f"(K = {K.ravel().tolist()}), which the lqr design does not measure; a design "
            "file holds a gain over the car's four states only"
        )
    gain = StateFeedbackGain(*(float(k) for k in K[0, :n_car]))
    hydraulic = loop == "hydraulic"
    # the tuner's lag was 1/FORCE_LOOP_GAIN: the saved design runs that force loop
    design = build_design("lqr", vehicle=vehicle, actuator=actuator, speed=speed,
                          road_class=road_class, ideal_force=not hydraulic, gain=gain,
                          force_loop_gain=FORCE_LOOP_GAIN if hydraulic else None)
    design.save(path)
    print(f"wrote {path} (design {name!r} as the lqr design with its gain"
          + (f", force loop k_p = {FORCE_LOOP_GAIN:g} 1/s as tuned" if hydraulic else
             ", ideal force") + f"); simulate --design {path}", file=log)
