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

__all__ = ["register", "run", "active_design", "LOOPS"]

LOOPS = ("outer", "hydraulic")
"""Loops ``margins --loop`` analyses: ``outer`` the outer controller on the ideal-force quarter
car, broken at the force command (the default, as before); ``hydraulic`` the design that runs,
on the hydraulic car linearised at its operating point, broken at the spool command and at the
force demand."""

OUTER_DELAY_FLOOR_MS = 5.0
"""Default delay-margin floor of the outer loop (ms): a few samples of the 1 kHz controller."""

HYDRAULIC_DELAY_FLOOR_MS = 1.0
"""Default delay-margin floor of the hydraulic loop (ms): two periods of the force loop
(docs/design-rules.md, "Margins at the loop that runs")."""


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
                         description="Stability margins of a design's loop; exit status 1 "
                                     "if one is below its bound. --loop outer (default): the "
                                     "outer controller on the ideal-force car, broken at the "
                                     "force command; --loop hydraulic: the design on the "
                                     "hydraulic car, broken at the spool command and at the "
                                     "force demand.")
    mar.add_argument("--loop", default="outer", type=str.lower, choices=LOOPS,
                     help="which loop: outer (ideal-force car, force command) or hydraulic "
                          "(spool command and force demand of the hydraulic car); default "
                          "outer")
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
                     default=None, help="required delay margin [ms]; default "
                                        f"{OUTER_DELAY_FLOOR_MS:g} (outer loop) or "
                                        f"{HYDRAULIC_DELAY_FLOOR_MS:g} (hydraulic loop)")
    mar.add_argument("--max-sensitivity-peak", type=real("", minimum=1.0, strict=False),
                     default=None, help="largest acceptable sensitivity peak Ms (>= 1); "
                                        "default not checked")
    mar.add_argument("--robust", action="store_true",
                     help="also check sprung mass -30 %% .. +30 %% and the Figure 8 speeds "
                          "(outer loop), or the actuator's bulk modulus, supply pressure and "
                          "valve gain -20 %% and +20 %% (hydraulic loop)")
    mar.set_defaults(func=run)


def active_design(args: argparse.Namespace, speed: float | None = None,
                  ideal_force: bool = True) -> Any:
    """The design of ``--controller`` (or the design file's), on the ideal-force car by default.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    speed : float, optional
        Design speed (m/s) instead of the command's (the robustness grid).
    ideal_force : bool
        Build it on the ideal-force car (the outer loop) or on the hydraulic car.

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
        return study_design(name, design=spec, ideal_force=ideal_force,
                            road_class=spec.road_class,
                            speed=spec.speed if speed is None else speed)
    design_speed = speed if speed is not None else (10.0 if args.speed is None else args.speed)
    from .common import actuator

    return study_design(name, vehicle=vehicle(args), actuator=actuator(args),
                        speed=design_speed, road_class=design_road(args, quiet=speed is not None),
                        ideal_force=ideal_force)


def _run_hydraulic(args: argparse.Namespace, bounds: dict[str, Any]) -> list[str]:
    from ..studies.hydraulic_loop import design_hydraulic_margins, robust_hydraulic_margins
    from ..synthesis.margins import margin_check

    design = active_design(args, ideal_force=False)
    print(f"{design.name}: the design that runs, on the hydraulic car linearised at its "
          f"operating point (outer block every {design.controller.period * 1e3:g} ms, force "
          f"loop every {design.controller.tick_period * 1e3:g} ms, k_p = "
          f"{design.spec.force_loop_gain:.4g} 1/s; designed for class "
          f"{design.spec.road_class} at {design.spec.speed:g} m/s; vehicle "
          f"{vehicle_label(args)})")
    violations = []
    for where, m in design_hydraulic_margins(design):
        print(f"\nbreak at the {where}:")
        print(m.summary())
        violations += [f"{where}: {v}" for v in margin_check(m, **bounds)]
    if args.robust:
        print("\nrobustness: the design's controller on the actuator varied one parameter at "
              "a time (valve gain: port_area_gradient)")
        print(f"{'actuator':<26}{'break':<15}{'GM- (dB)':>10}{'GM+ (dB)':>10}{'PM (deg)':>10}"
              f"{'DM (ms)':>10}")
        for label, rows in robust_hydraulic_margins(design)[1:]:
            for where, m in rows:
                print(f"{label:<26}{where:<15}{m.gain_margin_lower_db:>10.2f}"
                      f"{m.gain_margin_upper_db:>10.2f}{m.phase_margin_deg:>10.2f}"
                      f"{m.delay_margin_ms:>10.3f}"
                      + ("" if m.closed_loop_stable else "  UNSTABLE"))
                violations += [f"{label}, {where}: {v}" for v in margin_check(m, **bounds)]
    return violations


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

    hydraulic = args.loop == "hydraulic"
    delay = args.min_delay_margin_ms
    if delay is None:
        delay = HYDRAULIC_DELAY_FLOOR_MS if hydraulic else OUTER_DELAY_FLOOR_MS
    bounds = dict(min_gain_margin_db=args.min_gain_margin_db,
                  min_phase_margin_deg=args.min_phase_margin_deg,
                  min_delay_margin_ms=delay,
                  max_sensitivity_peak=args.max_sensitivity_peak)
    if hydraulic:
        return _report(_run_hydraulic(args, bounds))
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
    return _report(violations)


def _report(violations: list[str]) -> int:
    if violations:
        print("\nFAILED margin check:")
        for v in violations:
            print(f"  {v}")
        return 1
    print("\nall margins meet their bounds")
    return 0
