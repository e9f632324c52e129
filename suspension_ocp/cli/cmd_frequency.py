"""``suspension-ocp frequency``: transmissibility, response PSDs and loops of designs."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from ..exceptions import SuspensionOCPError
from ..outputs import atomic_directory, check_output_dir
from .common import (
    add_design_road,
    add_speed,
    add_vehicle,
    build,
    count,
    design_road,
    design_spec,
    fixed_by_design,
    real,
    vehicle_label,
)

__all__ = ["register", "run", "controller_list"]


def controller_list(design_names: Sequence[str]) -> Any:
    """The argparse type of ``--controller a,b,c``: known names, none twice.

    Parameters
    ----------
    design_names : sequence of str
        The designs :func:`~suspension_ocp.studies.designs.build_design` knows.

    Returns
    -------
    callable
        ``str -> list of str``, raising ``ArgumentTypeError`` on a bad list.
    """
    known = tuple(design_names)

    def parse(text: str) -> list[str]:
        names = [n.strip().lower() for n in text.split(",")]
        bad = [n for n in names if n not in known]
        if bad or not names:
            raise argparse.ArgumentTypeError(
                f"must be a comma-separated list of {', '.join(known)}; got {text!r}")
        if len(set(names)) != len(names):
            raise argparse.ArgumentTypeError(f"names a design twice; got {text!r}")
        return names

    return parse


def register(sub: Any, design_names: Sequence[str]) -> None:
    """Add the ``frequency`` command.

    Parameters
    ----------
    sub : argparse subparsers
        The subcommand registry.
    design_names : sequence of str
        The designs :func:`~suspension_ocp.studies.designs.build_design` knows.
    """
    fr = sub.add_parser(
        "frequency", help="transmissibility, response PSDs and loop Bode/Nyquist plots of "
                          "designs (PNG and CSV)",
        description="Frequency analysis of designs: transmissibility from the road height to "
                    "body acceleration, suspension deflection and dynamic tire load (with the "
                    "quarter car's invariant points), the response PSDs and RMS on an ISO 8608 "
                    "road, and each active design's loop at the force command with its "
                    "margins. Writes PNG figures and CSV files into --out (replaced as a "
                    "whole).")
    fr.add_argument("--controller", type=controller_list(design_names),
                    default="passive,lqr,fpl", metavar="NAME[,NAME...]",
                    help=f"designs to compare, comma-separated ({', '.join(design_names)})")
    add_speed(fr, "design speed and speed on the PSD's road", default=None)
    add_design_road(fr)
    add_vehicle(fr)
    fr.add_argument("--ideal-force", action="store_true",
                    help="active designs on an ideal force actuator instead of the cylinder")
    fr.add_argument("--f-min", type=real("Hz", minimum=0.0), default=0.1,
                    help="lowest frequency of the grid [Hz]")
    fr.add_argument("--f-max", type=real("Hz", minimum=0.0), default=100.0,
                    help="highest frequency of the grid [Hz] (below the Nyquist frequency "
                         "500 Hz of the 1 ms controllers)")
    fr.add_argument("--points", type=count, default=800,
                    help="number of log-spaced frequencies (>= 2)")
    fr.add_argument("--out", required=True, metavar="DIR",
                    help="folder for the PNG and CSV files (created; replaced as a whole if "
                         "this command wrote it)")
    fr.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``frequency``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        Exit status 0.
    """
    from ..studies.frequency import FREQUENCY_WRITER, frequency_study
    from ..synthesis.frequency import frequency_grid

    if args.road == "bump":
        raise SuspensionOCPError("--road bump: the frequency analysis needs a random road "
                                 "(its PSD); pass --road iso-a ... iso-h")
    if args.points < 2:
        raise SuspensionOCPError(f"--points must be >= 2; got {args.points}")
    if args.f_max >= 500.0:
        raise SuspensionOCPError(f"--f-max must be below 500 Hz, the Nyquist frequency of the "
                                 f"1 ms controllers; got {args.f_max:g} Hz")
    if args.f_max <= args.f_min:
        raise SuspensionOCPError(f"--f-max must be > --f-min = {args.f_min:g} Hz; got "
                                 f"{args.f_max:g} Hz")
    spec = design_spec(args)
    fixed_by_design(args, "speed", "road")
    if spec is not None:
        speed, road_class = spec.speed, spec.road_class
        if spec.name not in args.controller:
            raise SuspensionOCPError(
                f"the design file holds a {spec.name!r} design, not in --controller "
                f"{','.join(args.controller)}; add {spec.name} to --controller")
    else:
        speed = 10.0 if args.speed is None else args.speed
        road_class = design_road(args)
    # 1 ms controllers: the grid must stay below their Nyquist frequency
    omega = frequency_grid(args.f_min, args.f_max, args.points, period=1e-3)
    out = check_output_dir("--out", args.out, command=FREQUENCY_WRITER)
    # with a design file, every design runs on the file's actuator model (--ideal-force
    # that contradicts it is refused by build())
    ideal = args.ideal_force if spec is None else (args.ideal_force or spec.ideal_force)
    designs = [build(args, name, speed=speed, road_class=road_class, ideal_force=ideal)
               for name in args.controller]
    study = frequency_study(designs, road_class=road_class, speed=speed, omega=omega)
    with atomic_directory(out, command=FREQUENCY_WRITER, name="--out") as tmp:
        written = study.write(tmp)
    print(f"frequency analysis of {', '.join(args.controller)} (vehicle {vehicle_label(args)};"
          f" designed for and PSD on {study.road_label}; {args.f_min:g} .. {args.f_max:g} Hz)")
    for name, d in study.designs.items():
        rms = ", ".join(f"{k.split(' [')[0]} {v:.4g}" for k, v in d.rms.items())
        loop = "" if d.loop is None else (
            f"; loop PM {d.loop.margins.phase_margin_deg:.1f} deg, "
            f"GM +{d.loop.margins.gain_margin_upper_db:.1f} dB")
        print(f"  {name}: RMS over the band {rms} (SI units); ISO 2631-1 weighted body "
              f"acceleration {d.weighted_rms_body_accel:.4g} m/s^2{loop}")
    for p in study.invariant_points:
        note = "exact" if p.exact else "approximate: the vehicle has tire damping"
        print(f"  invariant point: {p.output} at {p.frequency_hz:.4g} Hz, |H| = "
              f"{p.magnitude:.4g} per m ({note})")
    print(f"wrote {len(written)} files to {out}: " + ", ".join(p.name for p in written))
    return 0
