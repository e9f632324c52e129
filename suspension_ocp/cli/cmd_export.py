"""``suspension-ocp export``: a design's controller step as self-contained C."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from ..exceptions import SuspensionOCPError
from ..outputs import atomic_directory, check_output_dir
from .common import (
    EXPORT_WRITER,
    add_design_road,
    add_speed,
    add_vehicle,
    build,
    controller_name,
    design_road,
    design_spec,
    fixed_by_design,
    vehicle_label,
)

__all__ = ["register", "run"]


def register(sub: Any, design_names: Sequence[str]) -> None:
    """Add the ``export`` command.

    Parameters
    ----------
    sub : argparse subparsers
        The subcommand registry.
    design_names : sequence of str
        The designs :func:`~suspension_ocp.studies.designs.build_design` knows.
    """
    exp = sub.add_parser("export", help="write a controller step as self-contained C",
                         description="Write a design's controller step as self-contained C.")
    exp.add_argument("--controller", default=None, choices=design_names,
                     help="active design to export; default fpl (or the design file's)")
    add_speed(exp, "design speed", default=None)
    add_design_road(exp)
    add_vehicle(exp)
    exp.add_argument("--ideal-force", action="store_true", default=None,
                     help="the outer controller alone (force demand out), no force loop")
    exp.add_argument("--out", default="export", metavar="DIR",
                     help="output folder (replaced as a whole if written by export before)")
    exp.add_argument("--build", action="store_true",
                     help="also compile a shared library (gcc -std=c99 -Wall -Werror -O2)")
    exp.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``export``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        Exit status.
    """
    from ..export import build_shared_library, export_controller

    spec = design_spec(args)
    name = controller_name(args, "fpl")
    if name == "passive":
        raise SuspensionOCPError("the passive suspension has no controller to export")
    fixed_by_design(args, "speed", "road")
    out = check_output_dir("--out", args.out, command=EXPORT_WRITER)
    if spec is not None:
        design = build(args, name, speed=spec.speed, road_class=spec.road_class,
                       ideal_force=args.ideal_force)
    else:
        design = build(args, name, speed=10.0 if args.speed is None else args.speed,
                       road_class=design_road(args), ideal_force=bool(args.ideal_force))
    ctrl = design.controller
    with atomic_directory(out, command=EXPORT_WRITER, name="--out") as tmp:
        exp = export_controller(ctrl, tmp, name=f"{name}_step")
        lib = build_shared_library(exp) if args.build else None
    files = [out / p.name for p in (exp.c_file, exp.h_file, exp.manifest)]
    rates = (f"period {ctrl.period * 1e3:g} ms" if not ctrl.is_multirate else
             f"{exp.functions[0]} every {ctrl.period * 1e3:g} ms, {exp.functions[1]} every "
             f"{ctrl.tick_period * 1e3:g} ms")
    print(f"wrote {files[0]}, {files[1]} and {files[2]} ({rates}; designed for class "
          f"{design.spec.road_class} at {design.spec.speed:g} m/s; vehicle "
          f"{vehicle_label(args)})")
    if lib is not None:
        print(f"built {out / lib.name}")
    return 0
