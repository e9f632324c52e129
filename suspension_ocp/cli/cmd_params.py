"""``suspension-ocp params`` and ``suspension-ocp actuator``: parameters and the cylinder."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..exceptions import SuspensionOCPError
from ..outputs import check_output_file
from .common import actuator, add_vehicle, vehicle

__all__ = ["register", "run_params", "run_actuator"]


def register(sub: Any) -> None:
    """Add the ``params`` and ``actuator`` commands.

    Parameters
    ----------
    sub : argparse subparsers
        The subcommand registry.
    """
    par = sub.add_parser("params", help="print or write the default parameters",
                         description="Print the default parameters with units and sources, "
                                     "or write them as TOML.")
    par.add_argument("--write", default=None, metavar="FILE.toml",
                     help="write them to this TOML file (must end in .toml)")
    par.set_defaults(func=run_params)

    act = sub.add_parser("actuator", help="hydraulic actuator limits and figures",
                         description="The hydraulic actuator's limits and figures.")
    act.add_argument("--report", action="store_true", help="print the actuator's limits")
    add_vehicle(act)
    act.add_argument("--figures", default=None, metavar="DIR",
                     help="write actuator_force_step.png and actuator_envelope.png here")
    act.set_defaults(func=run_actuator)


def run_params(args: argparse.Namespace) -> int:
    """Run ``params``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        Exit status.
    """
    from ..models.hydraulic.params import ActuatorParams
    from ..params import VehicleParams, describe, write_toml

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


def run_actuator(args: argparse.Namespace) -> int:
    """Run ``actuator``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        Exit status.
    """
    from ..studies.actuator import force_step_response, force_velocity_envelope, report_text

    if not (args.report or args.figures):
        raise SuspensionOCPError(
            "nothing to do; pass --report to print the actuator table and/or "
            "--figures DIR to write the figures"
        )
    names = ("actuator_force_step.png", "actuator_envelope.png")
    files = [check_output_file("--figures", Path(args.figures) / n) for n in names] \
        if args.figures else []
    veh, act = vehicle(args), actuator(args)
    if act is None:
        from ..models.hydraulic.params import ActuatorParams
        from ..models.hydraulic.sizing import size_actuator
        from ..params import VehicleParams

        if veh == VehicleParams.paper():
            act = ActuatorParams.paper()
        else:
            sized = size_actuator(veh)
            act = sized.actuator
            print("actuator: none given, sized for the vehicle (size_actuator):")
            for note in sized.notes:
                print(f"  {note}")
    if args.report:
        print(report_text(veh, act))
    if files:
        import numpy as np

        from ..models.coupled import hydraulic_quarter_car
        from ..plotting import plot_force_step, plot_force_velocity_envelope, save_figure
        from ..studies.design_rules import force_limit, force_loop_gain

        k_p, _ = force_loop_gain(hydraulic_quarter_car(veh, act), outer_crossover=float("nan"))
        # a third of the authority: inside the envelope, where (27) is first order
        step = force_limit(veh, act) / 3.0
        res = force_step_response(vehicle=veh, actuator=act, k_p=k_p, step=step)
        paths = [save_figure(plot_force_step(res, k_p=k_p, step=step), files[0])]
        env = force_velocity_envelope(act, velocities=np.linspace(-6.0, 6.0, 241),
                                      vehicle=veh)
        paths.append(save_figure(plot_force_velocity_envelope(env), files[1]))
        for path in paths:
            print(f"wrote {path}")
    return 0
