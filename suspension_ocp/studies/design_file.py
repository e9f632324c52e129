"""Design files and vehicle files: what a design is made of, in TOML, read completely.

A **design file** holds every choice of a named design, so that
:meth:`Design.load <suspension_ocp.studies.designs.Design.load>` rebuilds it
exactly (:meth:`Design.save <suspension_ocp.studies.designs.Design.save>`
writes one)::

    [design]                 # controller, speed (m/s), road_class, ideal_force, tire,
                             # force_loop_gain (1/s), washout_frequency (Hz)
    [vehicle]                # VehicleParams, every field
    [actuator]               # ActuatorParams, every field
    [lqr_weights]            # q1..q4, r of (30)-(31) in their units (lqr, lqg, fpl)
    [state_feedback]         # a gain K over the car's state (lqr), instead of the weights
    [impedance]              # ImpedanceParams (fpl)
    [fuzzy_pid]              # FuzzyPIDGains (fpl)

Every table and key is checked: an unknown one, a missing one, a value out of
range, or a table the named controller does not use is an error naming it and
listing the valid ones. Nothing in a file is ignored.

A **vehicle file** holds ``[vehicle]`` and, optionally, ``[actuator]``; the
shipped examples are found by name (:data:`VEHICLE_NAMES`: ``"truck"``, the
paper's Table 4 with its actuator; ``"car"``, a passenger car without one, so
its actuator is sized for it). Controller tables in a vehicle file are refused:
they belong in a design file.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar

import tomli_w

from ..control.fuzzy_pid import FuzzyPIDGains
from ..control.impedance import ImpedanceParams
from ..exceptions import ParameterError
from ..models.hydraulic.params import ActuatorParams
from ..models.quarter_car import TIRE_MODELS
from ..params import (
    PARAMETER_TABLES,
    SIZED,
    ParamsBase,
    VehicleParams,
    load_toml,
    quantity,
    write_toml,
)

__all__ = [
    "VEHICLE_NAMES",
    "DESIGN_KEYS",
    "LQRWeights",
    "StateFeedbackGain",
    "DesignSpec",
    "VehicleSource",
    "load_vehicle",
    "read_design_file",
    "write_design_file",
    "params_from_table",
]

VEHICLE_NAMES = ("truck", "car")
"""Example vehicles shipped in ``suspension_ocp/data/vehicles/`` (``<name>.toml``)."""

DESIGN_KEYS: dict[str, str] = {
    "controller": "design name: passive, lqr, lqg or fpl",
    "speed": "design speed (m/s)",
    "road_class": "ISO 8608 class of the design road, A .. H",
    "ideal_force": "true: an ideal force actuator; false: the hydraulic cylinder",
    "tire": "linear or unilateral",
    "force_loop_gain": "k_p of the inner force loop (1/s); hydraulic active designs",
    "washout_frequency": "washout of the FPL's position signal (Hz); fpl",
}
"""Keys of the ``[design]`` table and what each holds."""

_REQUIRED_DESIGN_KEYS = ("controller", "speed", "road_class", "ideal_force", "tire")


@dataclasses.dataclass(frozen=True)
class LQRWeights(ParamsBase):
    """Weights q1..q4, r of the paper's LQR cost (30)-(31), in its units.

    Attributes
    ----------
    q1 : float
        Suspension deflection weight (1/m^2), >= 0.
    q2 : float
        Tire deflection weight (1/m^2), >= 0.
    q3 : float
        Body acceleration weight (s^4/m^2), >= 0.
    q4 : float
        Wheel velocity weight (s^2/m^2), >= 0.
    r : float
        Control weight (1/N^2), > 0.
    """

    toml_table: ClassVar[str] = "lqr_weights"

    q1: float = quantity("1/m^2", "(30): suspension deflection weight", strict=False)
    """Suspension deflection weight (1/m^2)."""
    q2: float = quantity("1/m^2", "(30): tire deflection weight", strict=False)
    """Tire deflection weight (1/m^2)."""
    q3: float = quantity("s^4/m^2", "(31): body acceleration weight", strict=False)
    """Body acceleration weight (s^4/m^2)."""
    q4: float = quantity("s^2/m^2", "(30): wheel velocity weight", strict=False)
    """Wheel velocity weight (s^2/m^2)."""
    r: float = quantity("1/N^2", "(30): control weight")
    """Control weight (1/N^2)."""


@dataclasses.dataclass(frozen=True)
class StateFeedbackGain(ParamsBase):
    """A state-feedback gain ``u = -K x`` over the quarter car's state (3), in its units.

    The ``lqr`` design runs it instead of the LQR of ``[lqr_weights]`` (e.g. a
    design ``suspension-ocp tune`` returned, ``tune --save-design``). Signs
    are free.

    Attributes
    ----------
    suspension_deflection : float
        Gain on ``x_s - x_u`` (N/m).
    tire_deflection : float
        Gain on ``x_u - z_r`` (N/m).
    body_velocity : float
        Gain on the body velocity (N s/m).
    wheel_velocity : float
        Gain on the wheel velocity (N s/m).
    """

    toml_table: ClassVar[str] = "state_feedback"

    suspension_deflection: float = quantity("N/m", "K[0] of u = -K x", minimum=None)
    """Gain on the suspension deflection (N/m)."""
    tire_deflection: float = quantity("N/m", "K[1] of u = -K x", minimum=None)
    """Gain on the tire deflection (N/m)."""
    body_velocity: float = quantity("N s/m", "K[2] of u = -K x", minimum=None)
    """Gain on the body velocity (N s/m)."""
    wheel_velocity: float = quantity("N s/m", "K[3] of u = -K x", minimum=None)
    """Gain on the wheel velocity (N s/m)."""

    def as_row(self) -> list[float]:
        """``K`` as a list in the state order (3)."""
        return [self.suspension_deflection, self.tire_deflection, self.body_velocity,
                self.wheel_velocity]


def params_from_table(kind: type[ParamsBase], data: Any, where: str) -> Any:
    """A parameter set from a complete table: every required field given, none unknown.

    Parameters
    ----------
    kind : type
        A :class:`~suspension_ocp.params.ParamsBase` dataclass.
    data : mapping
        The table (or an instance of ``kind``, returned as is).
    where : str
        Where the table comes from, for messages (a file, an argument).

    Returns
    -------
    instance of ``kind``

    Raises
    ------
    ParameterError
        For a table that is not a mapping, unknown or missing keys (the
        message lists the valid ones) or a value out of range.
    """
    if isinstance(data, kind):
        return data
    if not isinstance(data, Mapping):
        raise ParameterError(
            f"{where}: [{kind.toml_table}] must be a table of numbers or a {kind.__name__}; "
            f"got {type(data).__name__}"
        )
    valid = kind.field_names()
    unknown = sorted(set(data) - set(valid))
    sized = {f.name for f in dataclasses.fields(kind) if f.default is SIZED}
    missing = [k for k in valid if k not in data and k not in sized]
    if unknown or missing:
        parts = []
        if unknown:
            parts.append(f"unknown key(s) {', '.join(unknown)}")
        if missing:
            parts.append(f"missing key(s) {', '.join(missing)}")
        raise ParameterError(
            f"{where}: [{kind.toml_table}] has {' and '.join(parts)}; a complete table has "
            f"every one of: {', '.join(valid)}"
            + (f" (optional, sized from the vehicle when left out: {', '.join(sorted(sized))})"
               if sized else "")
        )
    try:
        return kind(**dict(data))
    except ParameterError as exc:
        raise ParameterError(f"{where}: [{kind.toml_table}] {exc}") from None


@dataclasses.dataclass(frozen=True)
class DesignSpec:
    """Every choice of a named design, resolved: what a design file holds.

    :func:`~suspension_ocp.studies.designs.build_design` fills the choices a
    user does not give from the design rules and records them here, so that
    building again from a spec (a saved design) gives the same controller.

    Attributes
    ----------
    name : str
        ``"passive"``, ``"lqr"``, ``"lqg"`` or ``"fpl"``.
    vehicle : VehicleParams
    actuator : ActuatorParams or None
        The actuator (None only for a passive design built without one).
    speed : float
        Design speed (m/s).
    road_class : str
        ISO 8608 class of the design road, ``"A"`` .. ``"H"``.
    ideal_force : bool
        An ideal force actuator instead of the cylinder.
    tire : str
        ``"linear"`` or ``"unilateral"``.
    weights : mapping or None
        ``q1..q4, r`` of the LQR (lqr, lqg, fpl).
    impedance : ImpedanceParams or None
        The FPL's impedance (35).
    position_gains : FuzzyPIDGains or None
        The FPL's fuzzy PID (39)-(41).
    washout_frequency : float or None
        The FPL's washout corner (Hz).
    force_loop_gain : float or None
        ``k_p`` of the force loop (27) (1/s), hydraulic active designs.
    gain : StateFeedbackGain or None
        A gain the ``lqr`` design runs instead of its LQR (then ``weights`` is None).
    """

    name: str
    vehicle: VehicleParams
    actuator: ActuatorParams | None
    speed: float
    road_class: str
    ideal_force: bool
    tire: str
    weights: Mapping[str, float] | None = None
    impedance: ImpedanceParams | None = None
    position_gains: FuzzyPIDGains | None = None
    washout_frequency: float | None = None
    force_loop_gain: float | None = None
    gain: StateFeedbackGain | None = None

    def build_arguments(self) -> dict[str, Any]:
        """Keyword arguments of ``build_design(name, **...)`` that rebuild this design."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out.pop("name")
        return out


def _design_uses(name: str, ideal_force: bool) -> set[str]:
    """Tables and optional [design] keys a design uses."""
    used = {"design", "vehicle", "actuator"}
    if name in ("lqr", "lqg", "fpl"):
        used.add("lqr_weights")
        if name == "lqr":
            used.add("state_feedback")
        if not ideal_force:
            used.add("force_loop_gain")
    if name == "fpl":
        used |= {"impedance", "fuzzy_pid", "washout_frequency"}
    return used


def write_design_file(path: str | Path, spec: DesignSpec) -> Path:
    """Write a design file holding ``spec`` completely (units as comments).

    Parameters
    ----------
    path : str or Path
        Output file (overwritten).
    spec : DesignSpec
        The resolved design.

    Returns
    -------
    Path
    """
    path = Path(path)
    design: dict[str, Any] = {
        "controller": spec.name, "speed": float(spec.speed), "road_class": spec.road_class,
        "ideal_force": bool(spec.ideal_force), "tire": spec.tire,
    }
    if spec.force_loop_gain is not None:
        design["force_loop_gain"] = float(spec.force_loop_gain)
    if spec.washout_frequency is not None:
        design["washout_frequency"] = float(spec.washout_frequency)
    lines = ["# suspension_ocp design file: Design.save() writes it, Design.load() and "
             "--design read it"]
    for line in tomli_w.dumps({"design": design}).splitlines():
        key = line.split("=")[0].strip()
        lines.append(f"{line}  # {DESIGN_KEYS[key]}" if key in DESIGN_KEYS else line)
    tables: list[ParamsBase] = [spec.vehicle]
    for item in (spec.actuator, None if spec.weights is None else LQRWeights(**spec.weights),
                 spec.gain, spec.impedance, spec.position_gains):
        if item is not None:
            tables.append(item)
    body = write_toml(path, *tables).read_text(encoding="utf-8")
    path.write_text("\n".join(lines) + "\n\n" + body, encoding="utf-8")
    return path


def read_design_file(path: str | Path) -> DesignSpec:
    """Read a design file completely into a :class:`DesignSpec`.

    Parameters
    ----------
    path : str or Path
        A file as :func:`write_design_file` writes it.

    Returns
    -------
    DesignSpec
        Values checked for type and range; the design rules and the
        consistency with the vehicle are checked when it is built.

    Raises
    ------
    ParameterError
        For a missing or malformed file, an unknown or missing table or key, a
        value of the wrong type or range, or a table the controller does not use.
    """
    where = str(path)
    data = load_toml(path)
    if "design" not in data or "vehicle" not in data:
        raise ParameterError(
            f"{where}: a design file needs the tables [design] and [vehicle] (and [actuator] "
            "for active designs); Design.save() writes a complete one"
        )
    design = data["design"]
    if not isinstance(design, Mapping):
        raise ParameterError(f"{where}: [design] must be a table")
    unknown = sorted(set(design) - set(DESIGN_KEYS))
    missing = [k for k in _REQUIRED_DESIGN_KEYS if k not in design]
    if unknown or missing:
        what = (f"unknown key(s) {', '.join(unknown)}" if unknown else "") + (
            " and " if unknown and missing else "") + (
            f"missing key(s) {', '.join(missing)}" if missing else "")
        raise ParameterError(
            f"{where}: [design] has {what}; valid keys are: "
            + "; ".join(f"{k} ({v})" for k, v in DESIGN_KEYS.items())
        )
    name = design["controller"]
    ideal = design["ideal_force"]
    if not isinstance(name, str):
        raise ParameterError(f"{where}: [design] controller must be a string; got {name!r}")
    if not isinstance(ideal, bool):
        raise ParameterError(f"{where}: [design] ideal_force must be true or false; got "
                             f"{ideal!r}")
    for key in ("road_class", "tire"):
        if not isinstance(design[key], str):
            raise ParameterError(f"{where}: [design] {key} must be a string; got "
                                 f"{design[key]!r}")
    if design["tire"] not in TIRE_MODELS:
        raise ParameterError(f"{where}: [design] tire must be one of {', '.join(TIRE_MODELS)}; "
                             f"got {design['tire']!r}")
    numbers = {}
    for key in ("speed", "force_loop_gain", "washout_frequency"):
        if key in design:
            value = design[key]
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                    math.isfinite(value) and value > 0):
                raise ParameterError(f"{where}: [design] {key} must be a number > 0 "
                                     f"({DESIGN_KEYS[key]}); got {value!r}")
            numbers[key] = float(value)
    used = _design_uses(name, ideal)
    for key in ("force_loop_gain", "washout_frequency"):
        if key in numbers and key not in used:
            raise ParameterError(
                f"{where}: [design] {key} is not used by the {name!r} design"
                f"{' with ideal_force = true' if ideal and key == 'force_loop_gain' else ''}; "
                "remove it"
            )
    tables_used = sorted(used & set(PARAMETER_TABLES))
    for table in data:
        if table not in used:
            raise ParameterError(
                f"{where}: table [{table}] is not used by the {name!r} design (it uses: "
                f"{', '.join(tables_used)}); remove it"
            )
    weights = None
    if "lqr_weights" in data and "state_feedback" in data:
        raise ParameterError(
            f"{where}: the {name!r} design takes [lqr_weights] or [state_feedback] (a gain), "
            "not both; remove one"
        )
    if "lqr_weights" in data:
        weights = params_from_table(LQRWeights, data["lqr_weights"], where).to_dict()
    return DesignSpec(
        name=name,
        vehicle=params_from_table(VehicleParams, data["vehicle"], where),
        actuator=(params_from_table(ActuatorParams, data["actuator"], where)
                  if "actuator" in data else None),
        speed=numbers["speed"],
        road_class=design["road_class"],
        ideal_force=ideal,
        tire=design["tire"],
        weights=weights,
        impedance=(params_from_table(ImpedanceParams, data["impedance"], where)
                   if "impedance" in data else None),
        position_gains=(params_from_table(FuzzyPIDGains, data["fuzzy_pid"], where)
                        if "fuzzy_pid" in data else None),
        washout_frequency=numbers.get("washout_frequency"),
        force_loop_gain=numbers.get("force_loop_gain"),
        gain=(params_from_table(StateFeedbackGain, data["state_feedback"], where)
              if "state_feedback" in data else None),
    )


@dataclasses.dataclass(frozen=True)
class VehicleSource:
    """A vehicle read from a name or a file, with its actuator if the file has one.

    Attributes
    ----------
    vehicle : VehicleParams
    actuator : ActuatorParams or None
        None when the file has no ``[actuator]`` table (the designs then size
        one for the vehicle).
    label : str
        Where it came from, for reports (``"truck (shipped)"``, a path).
    """

    vehicle: VehicleParams
    actuator: ActuatorParams | None
    label: str


def load_vehicle(source: str | Path) -> VehicleSource:
    """A shipped vehicle by name, or a vehicle file.

    Parameters
    ----------
    source : str or Path
        One of :data:`VEHICLE_NAMES` (``"truck"``, ``"car"``), or the path of a
        TOML file with a complete ``[vehicle]`` table and optionally a complete
        ``[actuator]`` table.

    Returns
    -------
    VehicleSource

    Raises
    ------
    ParameterError
        For an unknown name that is no file, a controller table in the file
        (they belong in a design file), or an incomplete or invalid table.
    """
    key = str(source)
    if key in VEHICLE_NAMES:
        ref = resources.files("suspension_ocp").joinpath("data", "vehicles", f"{key}.toml")
        with resources.as_file(ref) as path:
            tables = load_toml(path, tables=("vehicle", "actuator"))
        label = f"{key} (shipped example)"
    else:
        path = Path(key)
        if not path.suffix and not path.exists():
            raise ParameterError(
                f"vehicle must be one of {', '.join(VEHICLE_NAMES)} or a TOML file; got {key!r}"
            )
        try:
            tables = load_toml(path, tables=("vehicle", "actuator"))
        except ParameterError as exc:
            if "unknown table" in str(exc):
                raise ParameterError(
                    f"{exc}; controller tables belong in a design file (--design, "
                    "Design.load)"
                ) from None
            raise
        label = key
    if "vehicle" not in tables:
        raise ParameterError(f"{label}: a vehicle file needs a [vehicle] table")
    vehicle = params_from_table(VehicleParams, tables["vehicle"], label)
    actuator = (params_from_table(ActuatorParams, tables["actuator"], label)
                if "actuator" in tables else None)
    return VehicleSource(vehicle, actuator, label)
