"""``suspension-ocp margins``: stability margins of a design; exit 1 below a bound."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from ..exceptions import SuspensionOCPError
from .common import (
    add_design_road,
    add_speed,
    add_vehicle,
    controller_name,
    design_road,
    design_spec,
    fixed_by_design,
    real,
    vehicle,
    vehicle_label,
)

__all__ = ["register", "run", "active_design"]


def register(sub: Any, design_names: Sequence[str]) -> None:
    """Add the ``margins`` command.

    Parameters
    ----------
    sub : argparse subparsers
        The subcommand registry.
    design_names : sequence of str
        The designs :func:`~suspension_ocp.studies.designs.build_design` knows.
    """
    mar = sub.add_parser("margins", help="stability margins of a design; exit 1 if a bound "
                                          "is violated",
                         description="Stability margins at the force command; exit status 1 "
                                     "if one is below its bound.")
    mar.add_argument("--controller", default=None, choices=design_names,
                     help="active design (passive has no loop); default lqg (or the design "
                          "file's)")
    add_speed(mar, "design speed", default=None)
    add_design_road(mar)
    add_vehicle(mar)
    mar.add_argument("--min-gain-margin-db", type=real("dB", minimum=0.0, strict=False),
                     default=6.0, help="required gain margin both ways [dB]")
    mar.add_argument("--min-phase-margin-deg", type=real("deg", minimum=0.0, strict=False),
                     default=45.0, help="required phase margin [deg]")
    mar.add_argument("--min-delay-margin-ms", type=real("ms", minimum=0.0, strict=False),
                     default=5.0, help="required delay margin [ms]")
    mar.add_argument("--max-sensitivity-peak", type=real("", minimum=1.0, strict=False),
                     default=None, help="largest acceptable sensitivity peak Ms (>= 1); "
                                        "default not checked")
    mar.add_argument("--robust", action="store_true",
                     help="also check sprung mass -30 %% .. +30 %% and the Figure 8 speeds")
    mar.set_defaults(func=run)


def active_design(args: argparse.Namespace, speed: float | None = None) -> Any:
    """The outer loop of ``--controller`` (or the design file's) on the ideal-force car.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    speed : float, optional
        Design speed (m/s) instead of the command's (the robustness grid).

    Returns
    -------
    Design
    """
    from ..studies.paper import study_design

    spec = design_spec(args)
    name = controller_name(args, "lqg")
    if name == "passive":
        raise SuspensionOCPError("margins need an active controller (lqr, lqg or fpl); "
                                 "the passive suspension has no loop to break")
    fixed_by_design(args, "speed", "road")
    if spec is not None:
        return study_design(name, design=spec, ideal_force=True, road_class=spec.road_class,
                            speed=spec.speed if speed is None else speed)
    design_speed = speed if speed is not None else (10.0 if args.speed is None else args.speed)
    from .common import actuator

    return study_design(name, vehicle=vehicle(args), actuator=actuator(args),
                        speed=design_speed, road_class=design_road(args, quiet=speed is not None),
                        ideal_force=True)


def run(args: argparse.Namespace) -> int:
    """Run ``margins``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        Exit status: 0 all bounds met, 1 one is violated.
    """
    from ..models.quarter_car import quarter_car
    from ..synthesis.margins import loop_margins, margin_check, robust_margins

    bounds = dict(min_gain_margin_db=args.min_gain_margin_db,
                  min_phase_margin_deg=args.min_phase_margin_deg,
                  min_delay_margin_ms=args.min_delay_margin_ms,
                  max_sensitivity_peak=args.max_sensitivity_peak)
    design = active_design(args)
    margins = loop_margins(design.margin_plant, design.margin_controller.linearize(),
                           loop="force command of the ideal-force quarter car")
    print(f"{design.name}: loop broken at the force command (ideal-force quarter car, "
          f"linearised; controller sampled at {design.margin_controller.period * 1e3:g} ms; "
          f"designed for class {design.spec.road_class} at {design.spec.speed:g} m/s; "
          f"vehicle {vehicle_label(args)})")
    print(margins.summary())
    violations = [f"nominal: {v}" for v in margin_check(margins, **bounds)]
    if args.robust:
        nominal = vehicle(args)
        controllers: dict[float, object] = {}

        def build(veh, speed):
            if speed not in controllers:
                controllers[speed] = active_design(args, speed).margin_controller.linearize()
            return quarter_car(veh).linearize(), controllers[speed]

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
