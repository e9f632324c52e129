"""``suspension-ocp faults``: one design under each fault, its degradation table."""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from typing import Any

from ..outputs import check_output_dir
from .common import (
    add_road,
    add_vehicle,
    build,
    check_memory,
    controller_name,
    fault_spec,
    make_road,
    memory_estimate,
    road_for,
    vehicle_label,
)

__all__ = ["register", "run"]


def register(sub: Any, design_names: Sequence[str]) -> None:
    """Add the ``faults`` command.

    Parameters
    ----------
    sub : argparse subparsers
        The subcommand registry.
    design_names : sequence of str
        The designs :func:`~suspension_ocp.studies.designs.build_design` knows.
    """
    p = sub.add_parser(
        "faults", help="run a design under each fault; the degradation table",
        description="Run one design fault-free and under each fault (each alone) and print "
                    "the three indicators' ratios to the fault-free run, lift-off, "
                    "saturation and whether the run stayed physical (the divergence guard).")
    p.add_argument("--controller", default=None, choices=design_names,
                   help="design (studies.designs.build_design); default fpl (or the design "
                        "file's)")
    p.add_argument("--fault", type=fault_spec, action="append", default=None, metavar="SPEC",
                   help="a fault to try, repeatable (syntax of simulate --fault); default "
                        "the study's list (studies.faults.DEFAULT_FAULTS)")
    p.add_argument("--ideal-force", action="store_true", default=None,
                   help="drive an ideal force actuator (sensor faults and delays only)")
    add_road(p, "simulated time of each run")
    add_vehicle(p)
    p.add_argument("--json", action="store_true", help="print the rows as one JSON list")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="write faults.csv, faults.md, faults.png and settings.json there "
                        "(atomically); default: print only")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``faults``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        Exit status.
    """
    from ..exceptions import SuspensionOCPError
    from ..road import design_road_class
    from ..studies.faults import (
        DEFAULT_FAULTS,
        FAULTS_WRITER,
        format_table,
        run_fault_study,
        write_fault_study,
    )

    if args.out is not None:
        check_output_dir("--out", args.out, command=FAULTS_WRITER)
    name = controller_name(args, "fpl")
    if name == "passive":
        raise SuspensionOCPError("faults needs an active controller (the passive car reads "
                                 "no sensor and drives no valve); pick lqr, lqg or fpl")
    road_name, seed, road_dt, duration = road_for(args, sim_dt=None)
    speed = 10.0 if args.speed is None else args.speed
    design = build(args, name, speed=speed, road_class=design_road_class(road_name),
                   ideal_force=args.ideal_force)
    road_dt = design.dt if road_dt is None else road_dt
    faults = tuple(args.fault) if args.fault else DEFAULT_FAULTS
    runs = 1 + len(faults)
    if duration is not None:
        check_memory(memory_estimate(design.plant, design.controller, dt=design.dt,
                                     duration=duration, road_dt=road_dt),
                     f"a {duration:g} s run at dt = {design.dt:g} s")
    road = make_road(args, road_name, seed, road_dt, duration, speed=speed)
    rows = run_fault_study(design, road, faults)
    settings = {"controller": name, "road": road_name, "speed": speed,
                "duration": road.duration, "seed": seed, "ideal_force": design.spec.ideal_force,
                "vehicle": vehicle_label(args), "runs": runs,
                "faults": [r["fault"] for r in rows[1:]]}
    if args.out is not None:
        write_fault_study(rows, args.out, settings=settings,
                          title=f"{name} under faults on {road_name} at {speed:g} m/s")
    if args.json:
        print(json.dumps({"rows": rows, "settings": settings}))
    else:
        print(f"{name} on {road_name} at {speed:g} m/s, {road.duration:g} s; ratios to the "
              "fault-free run")
        print(format_table(rows))
        if args.out is not None:
            print(f"wrote {args.out}")
    return 0
