"""What every command of the command line shares: argument types, the parser, the design.

* the parser and its formatter (one line and exit status 2 for every argument
  error; defaults shown in ``--help``);
* argument types (finite plain numbers with units, counts, sensor noise, roads);
* the vehicle, actuator and design a command works on: ``--vehicle NAME|FILE``
  (a shipped vehicle, ``truck`` or ``car``, or a vehicle TOML) or ``--design FILE``
  (a design file of :meth:`~suspension_ocp.studies.designs.Design.save`), and the
  one way to build a design from them (:func:`build`);
* the road of a run (:func:`road_for`, :func:`make_road`) and the memory a run
  needs before it starts (:func:`check_memory`).
"""

from __future__ import annotations

import argparse
import math
import os
import re
from collections.abc import Callable
from typing import Any

from ..exceptions import SuspensionOCPError

__all__ = [
    "ISO_ROADS", "Parser", "Formatter", "number", "real", "count", "positive_count",
    "one_line", "noise_spec", "fault_spec",
    "road_name", "figure_formats", "available_memory", "memory_estimate", "check_memory",
    "road_for", "make_road", "design_spec", "vehicle_source", "vehicle", "actuator",
    "vehicle_label", "controller_name", "design_road", "build", "fixed_by_design",
    "add_vehicle", "add_speed", "add_design_road", "add_road", "TUNE_WRITER",
    "EXPORT_WRITER", "ROAD_METHODS", "DEFAULT_ROAD_METHOD", "DEFAULT_ROAD_DT",
]

TUNE_WRITER = "suspension-ocp tune"
"""Marker of a folder written by ``tune --out DIR``."""

EXPORT_WRITER = "suspension-ocp export"
"""Marker of a folder written by ``export --out DIR``."""

ISO_ROADS = tuple(f"iso-{c}" for c in "abcdefgh")
"""The ISO 8608 road names (the design road of ``margins``, ``tune``, ``export``)."""

# The road package's DEFAULT_ROAD_METHOD, DEFAULT_ROAD_DT and GENERATOR_METHODS, written
# out so that building the parser imports no numpy (tests/test_cli.py checks they agree).
ROAD_METHODS = ("spectral", "filtered-noise")
"""Generators of the random ISO roads (``--road-method``): the converged default first."""

DEFAULT_ROAD_METHOD = "spectral"
"""The CLI's random road: the ISO 8608 spectrum in the paper's band (not the paper's (9))."""

DEFAULT_ROAD_DT = 0.005
"""The CLI's step of the random road (s), converged to 0.5 % (``docs/convergence.md``)."""

_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
_INTEGER = re.compile(r"[+-]?\d+")


# ----------------------------------------------------------------------------- parsing
class Parser(argparse.ArgumentParser):
    """argparse with the package's error format: one line, exit status 2.

    Parameters
    ----------
    *args, **kwargs
        As :class:`argparse.ArgumentParser`.
    """

    def error(self, message: str) -> None:  # type: ignore[override]
        """Print ``message`` on one line and exit with status 2.

        Parameters
        ----------
        message : str
            What argparse found wrong.
        """
        self.exit(2, f"{self.prog}: error: {one_line(message)}\n")


class Formatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows ``(default: ...)`` where there is a default to show (not for None or flags)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "%(default)" in text or action.default in (None, False, argparse.SUPPRESS):
            return text
        return text + " (default: %(default)s)"


def number(text: str) -> float:
    """A plain decimal number (``1_000``, ``0x10`` and words are rejected).

    Parameters
    ----------
    text : str
        The argument as typed.

    Returns
    -------
    float
    """
    if not _NUMBER.fullmatch(text.strip()):
        if text.strip().lower() in ("nan", "inf", "+inf", "-inf", "infinity", "-infinity"):
            raise argparse.ArgumentTypeError(f"must be finite; got {text!r}")
        raise argparse.ArgumentTypeError(f"must be a number (e.g. 10 or 1.5e-3); got {text!r}")
    value = float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite; got {text!r}")
    return value


def real(unit: str, *, minimum: float | None = None, strict: bool = True) -> Callable:
    """argparse type: a finite number, optionally bounded below (SI ``unit``).

    Parameters
    ----------
    unit : str
        SI unit named in the error message.
    minimum : float, optional
        Lower bound; None for none.
    strict : bool
        Whether the bound itself is excluded.

    Returns
    -------
    callable
        ``parse(text) -> float`` for ``type=``.
    """

    def parse(text: str) -> float:
        value = number(text)
        if minimum is not None and (value <= minimum if strict else value < minimum):
            rng = f"{'>' if strict else '>='} {minimum:g}"
            raise argparse.ArgumentTypeError(f"must be {rng} {unit}; got {text!r}".rstrip())
        return value

    parse.__name__ = "number"
    return parse


def count(text: str) -> int:
    """argparse type: an integer >= 0 (seeds, numbers of points).

    Parameters
    ----------
    text : str
        The argument as typed.

    Returns
    -------
    int
    """
    if not _INTEGER.fullmatch(text.strip()):
        raise argparse.ArgumentTypeError(f"must be an integer >= 0; got {text!r}")
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0; got {text!r}")
    return value


def positive_count(text: str) -> int:
    """argparse type: an integer >= 1 (a decimation factor, a number of jobs).

    Parameters
    ----------
    text : str
        The argument as typed.

    Returns
    -------
    int
    """
    value = count(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1; got {text!r}")
    return value


def one_line(text: Any) -> str:
    """A message on one line (its lines joined by ``"; "``).

    Parameters
    ----------
    text : object
        A message or an exception.

    Returns
    -------
    str
    """
    lines = [ln.strip() for ln in str(text).splitlines() if ln.strip()]
    return "; ".join(lines) or type(text).__name__


def noise_spec(text: str) -> dict[str, float]:
    """argparse type of ``--sensor-noise``: ``name=std,...``, each name once, std >= 0.

    Parameters
    ----------
    text : str
        The argument as typed.

    Returns
    -------
    dict
        Output name to noise standard deviation (SI unit of the output).
    """
    fix = "e.g. body_accel=0.05,suspension_deflection=1e-4"
    out: dict[str, float] = {}
    for item in text.split(","):
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise argparse.ArgumentTypeError(
                f"takes name=std pairs separated by commas, {fix}; got {item!r}")
        if name in out:
            raise argparse.ArgumentTypeError(
                f"names {name!r} twice; give each output once, {fix}")
        try:
            std = real("(output units)", minimum=0.0, strict=False)(value)
        except argparse.ArgumentTypeError as exc:
            raise argparse.ArgumentTypeError(f"std of {name!r} {exc}") from None
        out[name] = std
    return out


def fault_spec(text: str) -> Any:
    """argparse type of ``--fault``: one spec, read by
    :func:`~suspension_ocp.studies.faults.parse_fault`.

    Parameters
    ----------
    text : str
        The argument as typed, e.g. ``stuck:body_accel@2.0``.

    Returns
    -------
    Fault
    """
    from ..studies.faults import parse_fault

    try:
        return parse_fault(text)
    except SuspensionOCPError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix(f"--fault {text!r}: ")) from None


def road_name(text: str) -> str:
    """argparse type of ``--road``: an ISO class, the bump, or ``file:<path>``.

    Parameters
    ----------
    text : str
        The argument as typed.

    Returns
    -------
    str
        The road name, lower case (a file path as typed).
    """
    low = text.strip().lower()
    if low in ISO_ROADS or low == "bump":
        return low
    if low.startswith("file:") and text.strip()[5:]:
        return "file:" + text.strip()[5:]
    raise argparse.ArgumentTypeError(
        f"must be one of {', '.join(ISO_ROADS)}, bump or file:<path>; got {text!r}")



def figure_formats() -> tuple[str, ...]:
    """Suffixes matplotlib can write (``.png``, ``.pdf``, ``.svg``, ...).

    Returns
    -------
    tuple of str
    """
    from matplotlib.backend_bases import FigureCanvasBase

    return tuple(f".{k}" for k in sorted(FigureCanvasBase.get_supported_filetypes()))


def available_memory() -> float | None:
    """Memory the system can give this process now (bytes), or None if unknown.

    Returns
    -------
    float or None
    """
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - non-POSIX
        return None


def memory_estimate(plant: Any, controller: Any, *, dt: float, duration: float,
                    road_dt: float, store_every: int = 1) -> float:
    """Peak memory (bytes) :func:`~suspension_ocp.sim.simulate.simulate` needs for a run.

    Counted from what the simulator allocates, per plant step: the road on the
    plant grid (3 arrays), the noise and reference per period, the block outputs
    and states, their stacked copy, the held commands and aux, and the result's
    own copies (about ``3 (n_x + n_y) + 2 (n_u + n_aux) + 8`` floats), plus the
    generated road (3 arrays per road sample), times 1.5 for the temporaries of
    numpy and CasADi: the marginal peak RSS measured for 100 s against 400 s of
    the passive car (1 ms) was 525 B per step against 416 counted, and for 2 s
    against 8 s of the hydraulic LQR (0.1 ms) 1115 B against 770.

    Parameters
    ----------
    plant : Plant
        The plant (its numbers of states and outputs).
    controller : Controller
        The controller (its numbers of commands and aux signals).
    dt : float
        Plant step (s), > 0.
    duration : float
        Simulated time (s), > 0.
    road_dt : float
        Step of the generated road (s), > 0.
    store_every : int
        Plant steps per kept sample (``simulate(store_every=)``): the time series
        shrink by it, the road on the plant grid (4 floats a step) does not.

    Returns
    -------
    float
        Bytes (a float: a run of 1e7 s at 0.1 ms does not fit in an int64 either).
    """
    n_x, n_y = plant.n_states, len(plant.output_names)
    n_u, n_aux = len(controller.command_names), len(controller.aux_names)
    per_step = 8.0 * (4 + (3 * (n_x + n_y) + 2 * (n_u + n_aux) + 4) / store_every)
    return 1.5 * (duration / dt * per_step + duration / road_dt * 8.0 * 3)


def check_memory(need: float, what: str) -> None:
    """Refuse a run that needs more memory than is available.

    Parameters
    ----------
    need : float
        Bytes the run needs (:func:`memory_estimate`).
    what : str
        The run, for the message.
    """
    have = available_memory()
    if have is not None and need > have:
        raise SuspensionOCPError(
            f"{what} needs about {need / 2**30:.3g} GiB of memory, more than the "
            f"{have / 2**30:.3g} GiB available; shorten --duration (the estimate grows "
            "linearly with it)"
        )


def road_for(args: argparse.Namespace, *, sim_dt: float | None,
             default: str = "iso-c") -> tuple[str, int | None, float | None, float | None]:
    """Resolve ``--road``/``--road-file``/``--seed``/``--road-dt``/``--duration`` (checked).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    sim_dt : float or None
        The plant step (s), the road step of the bump and files; None: not known yet.
    default : str
        The road without ``--road`` (a design file's class, say).

    Returns
    -------
    tuple
        ``(name, seed, road_dt, duration)``: the seed only for ISO roads, the road
        step ``--road-dt`` if given, else :data:`DEFAULT_ROAD_DT` (5 ms) for ISO
        roads and ``sim_dt`` for the bump and files, the duration None for a whole
        file. ``--road-method`` with a road that is not an ISO road is an error.
    """
    if args.road_file is not None and args.road is not None:
        raise SuspensionOCPError("--road and --road-file are exclusive; pass one of them")
    name = "file" if args.road_file is not None else (args.road or default)
    iso = name.startswith("iso-")
    if args.seed is not None and not iso:
        raise SuspensionOCPError(f"--seed applies to the random ISO roads only; the {name} "
                                 "road has no randomness: drop --seed")
    if getattr(args, "road_method", None) is not None and not iso:
        raise SuspensionOCPError(f"--road-method applies to the random ISO roads only; the "
                                 f"{name} road is not generated: drop --road-method")
    seed = (0 if args.seed is None else args.seed) if iso else None
    road_dt = args.road_dt if args.road_dt is not None else (DEFAULT_ROAD_DT if iso else sim_dt)
    file_road = name == "file" or name.startswith("file:")
    duration = args.duration if args.duration is not None else (None if file_road else 10.0)
    return name, seed, road_dt, duration


def make_road(args: argparse.Namespace, name: str, seed: int | None, road_dt: float,
              duration: float | None, *, speed: float) -> Any:
    """The road of :func:`road_for`'s resolution, driven at ``speed``.

    An ISO road is made by ``--road-method`` if given, else by
    :data:`DEFAULT_ROAD_METHOD`.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``--road-file``).
    name : str
        Road name (``iso-x``, ``bump``, ``file`` or ``file:<path>``).
    seed : int or None
        Seed of an ISO road.
    road_dt : float
        Road step (s).
    duration : float or None
        Duration (s); None: the whole file.
    speed : float
        Vehicle speed (m/s).

    Returns
    -------
    RoadProfile
    """
    from ..road import measured_road, road_from_name

    if name == "file" or name.startswith("file:"):
        path = args.road_file if name == "file" else name[5:]
        return measured_road(path, speed=speed, dt=road_dt, duration=duration)
    method = getattr(args, "road_method", None)
    return road_from_name(name, speed=speed, duration=duration, dt=road_dt, seed=seed,
                          method=DEFAULT_ROAD_METHOD if method is None else method)



# ----------------------------------------------------------------------- the design
def design_spec(args: argparse.Namespace) -> Any:
    """The design file of ``--design`` (None without one); it excludes ``--vehicle``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    DesignSpec or None
    """
    path = getattr(args, "design", None)
    if path is None:
        return None
    if getattr(args, "vehicle", None) is not None:
        raise SuspensionOCPError(
            "pass --design or --vehicle, not both: the design file holds its vehicle"
        )
    if getattr(args, "design_spec_", None) is None:
        from ..studies.design_file import read_design_file

        args.design_spec_ = read_design_file(path)
    return args.design_spec_


def vehicle_source(args: argparse.Namespace) -> Any:
    """``--vehicle`` (a shipped name or a file) as a VehicleSource; None: not given.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    VehicleSource or None
    """
    name = getattr(args, "vehicle", None)
    if name is None:
        return None
    if getattr(args, "vehicle_source_", None) is None:
        from ..studies.design_file import load_vehicle

        args.vehicle_source_ = load_vehicle(name)
    return args.vehicle_source_


def vehicle(args: argparse.Namespace) -> Any:
    """The vehicle of ``--design`` or ``--vehicle``, default the paper's.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    VehicleParams
    """
    from ..params import VehicleParams

    spec = design_spec(args)
    if spec is not None:
        return spec.vehicle
    src = vehicle_source(args)
    return VehicleParams.paper() if src is None else src.vehicle


def actuator(args: argparse.Namespace) -> Any:
    """The actuator given by ``--design`` or the vehicle file; None: the design's default.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    ActuatorParams or None
    """
    spec = design_spec(args)
    if spec is not None:
        return spec.actuator
    src = vehicle_source(args)
    return None if src is None else src.actuator


def vehicle_label(args: argparse.Namespace) -> str:
    """How the command names its vehicle in what it prints.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    str
    """
    if getattr(args, "design", None):
        return f"from design file {args.design}"
    src = vehicle_source(args)
    return "paper (Table 4)" if src is None else src.label


def controller_name(args: argparse.Namespace, default: str) -> str:
    """``--controller``, or the design file's (they must agree).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    default : str
        The command's default design.

    Returns
    -------
    str
    """
    spec = design_spec(args)
    given = getattr(args, "controller", None)
    if spec is None:
        return default if given is None else given
    if given is not None and given != spec.name:
        raise SuspensionOCPError(
            f"--controller {given} differs from the design file's controller "
            f"{spec.name!r}; drop --controller or use another design file"
        )
    return spec.name


def design_road(args: argparse.Namespace, *, quiet: bool = False) -> str:
    """The design road class of ``--road`` (the file's with ``--design``).

    The bump has no roughness class: a design for it is made for the study's
    class C, and the command says so (unless ``quiet``).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    quiet : bool
        Do not print the note for the bump.

    Returns
    -------
    str
        ``"A"`` .. ``"H"``.
    """
    from ..road import design_road_class

    spec = design_spec(args)
    if spec is not None:
        return spec.road_class
    road = getattr(args, "road", None) or "iso-c"
    if road == "bump" and not quiet:
        print("design road: ISO 8608 class C (the study's design road; the bump has no "
              "roughness class)")
    return design_road_class(road)


def build(args: argparse.Namespace, name: str, *, speed: float, road_class: str,
          ideal_force: bool | None = None, tire: str | None = None) -> Any:
    """The design ``name`` for the command's vehicle or design file.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``--vehicle`` or ``--design``).
    name : str
        Design name.
    speed : float
        Design speed (m/s).
    road_class : str
        Design road class.
    ideal_force : bool, optional
        Ideal force actuator; with a design file it must agree with the file.
    tire : str, optional
        Tire model; with a design file it must agree with the file.

    Returns
    -------
    Design
    """
    from ..studies.paper import study_design

    spec = design_spec(args)
    if spec is not None and spec.name == name:
        for flag, given, held in (("--ideal-force", ideal_force, spec.ideal_force),
                                  ("--tire", tire, spec.tire)):
            if given is not None and given != held:
                raise SuspensionOCPError(
                    f"{flag} {given} differs from the design file's {held}; drop {flag} or "
                    "edit the design file"
                )
        from ..studies.designs import build_design

        return build_design(name, **spec.build_arguments())
    return study_design(name, vehicle=None if spec is not None else vehicle(args),
                        actuator=None if spec is not None else actuator(args), design=spec,
                        speed=speed, road_class=road_class, ideal_force=bool(ideal_force),
                        tire=tire or "linear")


def fixed_by_design(args: argparse.Namespace, *flags: str) -> None:
    """With ``--design``, the design speed and road are the file's: refuse them as flags.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    *flags : str
        Attribute names of the flags the file fixes (``"speed"``, ``"road"``).
    """
    if getattr(args, "design", None) is None:
        return
    given = [f"--{f.replace('_', '-')}" for f in flags if getattr(args, f, None) is not None]
    if given:
        raise SuspensionOCPError(
            f"{', '.join(given)}: the design file fixes the design speed and road class; drop "
            "them or edit the design file"
        )


# ----------------------------------------------------------------------- options
_VEHICLE_HELP = ("a shipped vehicle (truck, car) or a vehicle TOML ([vehicle], optional "
                 "[actuator]; without one an actuator is sized for the vehicle); default the "
                 "paper's truck")
_DESIGN_HELP = ("a design file (Design.save(): [design], [vehicle], [actuator] and the "
                "controller tables); excludes --vehicle")


def add_vehicle(p: argparse.ArgumentParser, design_help: str = "") -> None:
    """``--vehicle NAME|FILE`` and ``--design FILE``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        A command's parser.
    design_help : str
        More help of ``--design`` for this command (e.g. a word it also takes).
    """
    p.add_argument("--vehicle", default=None, metavar="NAME|TOML", help=_VEHICLE_HELP)
    p.add_argument("--design", default=None, metavar="TOML", help=_DESIGN_HELP + design_help)


def add_speed(p: argparse.ArgumentParser, what: str = "vehicle speed",
              default: float | None = 10.0) -> None:
    """``--speed`` in m/s.

    Parameters
    ----------
    p : argparse.ArgumentParser
        A command's parser.
    what : str
        What the speed is, for the help.
    default : float or None
        Default speed (m/s); None: the design file's, else 10 m/s.
    """
    tail = "" if default is not None else "; default 10 (or the design file's)"
    p.add_argument("--speed", type=real("m/s", minimum=0.0), default=default,
                   help=f"{what} [m/s]{tail}")


def add_design_road(p: argparse.ArgumentParser) -> None:
    """``--road`` of a command that builds a design: ISO classes or the bump.

    Parameters
    ----------
    p : argparse.ArgumentParser
        A command's parser.
    """
    p.add_argument("--road", default=None, type=_design_road_name,
                   help="design road: iso-a ... iso-h (ISO 8608 class, case-insensitive) or "
                        "bump (designed for class C, and says so); default iso-c (or the "
                        "design file's class)")


def _design_road_name(text: str) -> str:
    low = text.strip().lower()
    if low in ISO_ROADS or low == "bump":
        return low
    raise argparse.ArgumentTypeError(
        f"must be one of {', '.join(ISO_ROADS)} or bump; got {text!r}")


def add_road(p: argparse.ArgumentParser, duration_help: str) -> None:
    """The road of a run: ``--road``/``--road-file``, speed, duration, seed and road step.

    Parameters
    ----------
    p : argparse.ArgumentParser
        A command's parser.
    duration_help : str
        What the duration is, for the help.
    """
    roads = p.add_mutually_exclusive_group()
    roads.add_argument("--road", default=None, type=road_name,
                       help="iso-a ... iso-h (ISO 8608 random road), bump (the paper's "
                            "0.11 m x 0.6 m bump at 1 s) or file:<csv>; default iso-c")
    roads.add_argument("--road-file", default=None, metavar="CSV",
                       help="measured road: CSV of distance [m], height [m] (same as "
                            "--road file:<csv>), or sample (the shipped 150 m profile)")
    add_speed(p, default=None)
    p.add_argument("--duration", type=real("s", minimum=0.0), default=None,
                   help=f"{duration_help} [s]; default 10 s, or the whole road file")
    p.add_argument("--seed", type=count, default=None,
                   help="seed of the random ISO road (an error with the bump or a file); "
                        "default 0")
    p.add_argument("--road-dt", type=real("s", minimum=0.0), default=None,
                   help=f"sample step of the road [s], linearly interpolated; default "
                        f"{DEFAULT_ROAD_DT:g} s for ISO roads (the paper's (9) is sampled "
                        "at 0.01 s), the plant step for the bump and files")
    p.add_argument("--road-method", choices=ROAD_METHODS, default=None,
                   help="generator of the ISO roads: spectral (default), the ISO 8608 "
                        "spectrum in the paper's band 0.011-2.83 1/m, converged in the road "
                        "step; filtered-noise, the paper's reading (9), white road velocity "
                        "(docs/convergence.md); an error with the bump or a file")
