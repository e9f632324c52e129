"""Physical parameters as frozen, validated dataclasses with SI units.

Every field carries its unit and source in ``dataclasses.field(metadata=...)``;
:func:`describe` prints them. Variants come from :func:`dataclasses.replace`,
which re-runs validation. Parameters load from and save to TOML, one table per
parameter set (``[vehicle]``, ``[actuator]``), rejecting unknown keys.

The paper's values are the named constructors :meth:`VehicleParams.paper`
(Table 4).
"""

from __future__ import annotations

import dataclasses
import math
import os
import stat
import tomllib
from pathlib import Path
from typing import Any, ClassVar, Self

import numpy as np
import tomli_w

from .exceptions import ParameterError
from .outputs import check_output_file

__all__ = [
    "GRAVITY",
    "MAX_TOML_BYTES",
    "DEFAULT_FORCE_AUTHORITY",
    "ParamsBase",
    "VehicleParams",
    "SIZED",
    "BUMP_STOP_STIFFNESS_RATIO",
    "BUMP_STOP_DAMPING_RATIO",
    "BUMP_STOP_ENGAGEMENT",
    "size_bump_stops",
    "quantity",
    "describe",
    "PARAMETER_TABLES",
    "load_toml",
    "write_toml",
]

GRAVITY = 9.80665
"""Standard gravity g_n (m/s^2), ISO 80000-3."""

DEFAULT_FORCE_AUTHORITY = 86.0e3
"""Incremental force authority of the paper's actuator about the static load (N).

The force command of every design is the increment about the static load the
cylinder carries (docs/paper-reading.md), so its limit is the cylinder's
headroom either way. With Table 4's areas and supply pressure the cylinder
pushes at most ``A1 p_s = 5.67e-3 * 25e6 = 141.75 kN`` and pulls at most
``A2 p_s = 1.26e-3 * 25e6 = 31.5 kN`` (section 2.3); it carries the sprung
weight ``m_s g = 5580 * 9.80665 = 54.72 kN``. The headroom is
``141.75 - 54.72 = 87.0 kN`` in push and ``31.5 + 54.72 = 86.2 kN`` in pull;
the smaller, rounded down, is 86 kN either way. Used as the clip of the outer
controllers' demand and, through ``n_sigma`` standard deviations, as the RMS
force bound of the tuning (:meth:`~suspension_ocp.synthesis.h2.RMSBounds.paper`).
"""


MAX_TOML_BYTES = 1 << 20
"""Largest parameter file :func:`load_toml` reads (bytes): a few hundred bytes are
typical, and a bound keeps a wrong path (a device, a data file) from being read."""


def quantity(
    unit: str,
    source: str,
    *,
    minimum: float | None = 0.0,
    strict: bool = True,
    maximum: float | None = None,
    default: float | None = None,
) -> Any:
    """Declare a physical dataclass field with its unit, source and valid range.

    Parameters
    ----------
    unit : str
        SI unit of the field, e.g. ``"kg"`` or ``"N/m"``.
    source : str
        Where the value comes from: the paper's table, or a documented default
        with its reason.
    minimum, maximum : float or None
        Bounds of the valid range; ``None`` means unbounded.
    strict : bool
        If True the minimum is excluded (``> minimum``), else included.
    default : float or None
        Default value of a field added after the paper's (so that constructions
        naming only the paper's fields keep working); None: required.
    """
    extra = {} if default is None else {"default": default}
    return dataclasses.field(
        **extra,
        metadata={
            "unit": unit,
            "source": source,
            "minimum": minimum,
            "maximum": maximum,
            "strict": strict,
        }
    )


def _range_text(meta: dict[str, Any]) -> str:
    lo, hi = meta["minimum"], meta["maximum"]
    parts = []
    if lo is not None:
        parts.append(f"{'>' if meta['strict'] else '>='} {lo:g}")
    if hi is not None:
        parts.append(f"<= {hi:g}")
    return " and ".join(parts) if parts else "finite"


class ParamsBase:
    """Validation, dict and TOML conversion shared by the parameter dataclasses.

    Subclasses are frozen dataclasses whose fields are declared with
    :func:`quantity`. ``toml_table`` names their TOML table.
    """

    toml_table: ClassVar[str] = ""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            meta = f.metadata
            if "unit" not in meta:
                continue
            value = getattr(self, f.name)
            # numpy scalars are numbers too (np.int64 from an array, np.float64 from a sum).
            if isinstance(value, (bool, np.bool_)) or not isinstance(
                value, (int, float, np.integer, np.floating)
            ):
                raise ParameterError(
                    f"{f.name} must be a number in {meta['unit']}; got "
                    f"{type(value).__name__} {value!r}"
                )
            value = float(value)
            object.__setattr__(self, f.name, value)
            if not math.isfinite(value):
                raise ParameterError(
                    f"{f.name} must be finite ({_range_text(meta)} {meta['unit']}); "
                    f"got {value!r}"
                )
            lo, hi = meta["minimum"], meta["maximum"]
            bad_lo = lo is not None and (value <= lo if meta["strict"] else value < lo)
            bad_hi = hi is not None and value > hi
            if bad_lo or bad_hi:
                raise ParameterError(
                    f"{f.name} must be {_range_text(meta)} {meta['unit']}; got {value!r}"
                )
        self._check()

    def _check(self) -> None:
        """Cross-field checks; subclasses override."""

    def to_dict(self) -> dict[str, float]:
        """Return the parameters as a plain ``{field: value}`` dict (SI units)."""
        return dataclasses.asdict(self)  # type: ignore[call-overload]

    @classmethod
    def field_names(cls) -> list[str]:
        """Names of the parameter fields, in declaration order."""
        return [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, base: Self | None = None) -> Self:
        """Build from a dict, filling missing keys from ``base`` (default: the paper's).

        Parameters
        ----------
        data : dict of str to float
            ``{field: value}`` in the fields' SI units (as in a TOML table).
        base : instance of the class, optional
            Where missing keys come from; default :meth:`default`.

        Returns
        -------
        instance of the class
            Validated like any construction.

        Raises
        ------
        ParameterError
            If ``data`` is not a dict, has unknown keys (the message lists the
            valid ones) or a value out of its range.
        """
        if not isinstance(data, dict):
            raise ParameterError(
                f"[{cls.toml_table}] must be a table of numbers; got {type(data).__name__}"
            )
        valid = cls.field_names()
        unknown = sorted(set(data) - set(valid))
        if unknown:
            raise ParameterError(
                f"unknown {cls.toml_table} parameter(s) {', '.join(unknown)}; "
                f"valid keys are: {', '.join(valid)}"
            )
        if base is None:
            base = cls.default()
        return dataclasses.replace(base, **data)  # type: ignore[type-var]

    @classmethod
    def default(cls) -> Self:
        """The default instance (the paper's values where the paper gives them)."""
        raise NotImplementedError

    @classmethod
    def from_toml(cls, path: str | Path) -> Self:
        """Read the ``[toml_table]`` table of a TOML file (missing keys: defaults).

        Parameters
        ----------
        path : str or Path
            A parameter file as :func:`write_toml` writes it; a missing table
            gives the defaults.

        Returns
        -------
        instance of the class

        Raises
        ------
        ParameterError
            As :func:`load_toml` and :meth:`from_dict`.
        """
        tables = load_toml(path)
        return cls.from_dict(tables.get(cls.toml_table, {}))


PARAMETER_TABLES = ("vehicle", "actuator", "impedance", "fuzzy_pid", "lqr_weights",
                    "state_feedback", "design")
"""Tables a parameter or design file of the package may hold."""


def load_toml(path: str | Path, *, tables: tuple[str, ...] = PARAMETER_TABLES) -> dict[str, Any]:
    """Read a parameter TOML file into ``{table: {key: value}}``.

    Parameters
    ----------
    path : str or Path
        The file.
    tables : tuple of str
        The tables it may hold; any other is an error. Default
        :data:`PARAMETER_TABLES`; a vehicle file passes ``("vehicle",
        "actuator")``, so controller tables in it are refused rather than
        ignored.

    Returns
    -------
    dict of str to dict
        The tables, values as written (not validated: the parameter classes
        do that in :meth:`ParamsBase.from_dict`).

    Raises
    ------
    ParameterError
        If the file is missing, is not a regular file of at most
        :data:`MAX_TOML_BYTES` (``/dev/zero`` would never end), is not UTF-8,
        is not valid TOML, or has unknown tables.
    """
    if isinstance(path, bool) or not isinstance(path, (str, os.PathLike)):
        raise ParameterError(f"path must be a str or os.PathLike naming a TOML file; got "
                             f"{type(path).__name__} {path!r}")
    path = Path(path)
    try:
        info = path.stat()
    except OSError as exc:
        raise ParameterError(f"cannot read parameter file {path}: {exc.strerror}") from None
    if not stat.S_ISREG(info.st_mode):
        kind = "a folder" if stat.S_ISDIR(info.st_mode) else "not a regular file"
        raise ParameterError(f"parameter file {path} is {kind}; pass a TOML file "
                             "(`suspension-ocp params --write FILE` writes one)")
    if info.st_size > MAX_TOML_BYTES:
        raise ParameterError(f"parameter file {path} has {info.st_size} bytes, more than a "
                             f"parameter file's {MAX_TOML_BYTES}; is it the right file?")
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParameterError(f"cannot read parameter file {path}: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise ParameterError(f"parameter file {path} is not UTF-8 text (byte {exc.start}); "
                             "TOML files are UTF-8") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path} is not valid TOML: {exc}") from None
    unknown = sorted(set(data) - set(tables))
    if unknown:
        raise ParameterError(
            f"{path}: unknown table(s) {', '.join(unknown)}; valid tables are: "
            f"{', '.join(sorted(tables))}"
        )
    return data


def write_toml(path: str | Path, *params: ParamsBase) -> Path:
    """Write parameter sets to a TOML file, one table each, with units as comments.

    Parameters
    ----------
    path : str or Path
        Output file (overwritten; missing parent folders are created).
    *params : ParamsBase
        The parameter sets, each written as its ``toml_table``.

    Returns
    -------
    Path
        The path written.

    Raises
    ------
    ParameterError
        If an entry of ``params`` is not a parameter set.
    OutputError
        If ``path`` cannot be written (:func:`~suspension_ocp.outputs.check_output_file`).
    """
    path = check_output_file("path", path)
    for i, p in enumerate(params):
        if not isinstance(p, ParamsBase):
            raise ParameterError(f"params[{i}] must be a parameter set (VehicleParams, "
                                 f"ActuatorParams, ...); got {type(p).__name__} {p!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    chunks = []
    for p in params:
        body = tomli_w.dumps({p.toml_table: p.to_dict()})
        lines = []
        for line in body.splitlines():
            key = line.split("=")[0].strip()
            unit = _unit_of(type(p), key)
            lines.append(f"{line}  # {unit}" if unit else line)
        chunks.append("\n".join(lines))
    path.write_text("\n\n".join(chunks) + "\n", encoding="utf-8")
    return path


def _unit_of(cls: type, name: str) -> str | None:
    for f in dataclasses.fields(cls):
        if f.name == name:
            return f.metadata.get("unit")
    return None


def describe(params: ParamsBase) -> str:
    """Return a table of every field: name, value, unit and source.

    Parameters
    ----------
    params : ParamsBase
        Any parameter set.

    Returns
    -------
    str
        One line per field.
    """
    rows = []
    for f in dataclasses.fields(params):  # type: ignore[arg-type]
        m = f.metadata
        rows.append(
            f"{f.name:<28} {getattr(params, f.name):>12.6g} {m.get('unit', ''):<10} "
            f"{m.get('source', '')}"
        )
    return "\n".join(rows)


_T4 = "paper, Table 4"


class _Sized:
    """Default of a field sized from the others when not given (see the field's source)."""

    def __repr__(self) -> str:
        return "SIZED"


SIZED: Any = _Sized()
"""Sentinel default: the field is sized from the vehicle (:func:`size_bump_stops`)."""

BUMP_STOP_STIFFNESS_RATIO = 6.0
"""Bump-stop stiffness over the suspension stiffness (-): a polyurethane jounce bumper."""

BUMP_STOP_DAMPING_RATIO = 0.10
"""Damping ratio of the stop mode (-): a polyurethane bumper's loss factor of 0.1-0.3."""

BUMP_STOP_ENGAGEMENT = 5e-3
"""Compression over which the stop's stiffness builds up (m)."""


def size_bump_stops(sprung_mass: Any, unsprung_mass: Any,
                    suspension_stiffness: Any) -> dict[str, float]:
    """Bump stops sized for a vehicle: ``6 k_s``, damping ratio 0.10, 5 mm engagement.

    Parameters
    ----------
    sprung_mass, unsprung_mass : float
        m_s, m_u (kg).
    suspension_stiffness : float
        k_s (N/m).

    Returns
    -------
    dict
        ``bump_stop_stiffness`` (N/m), ``bump_stop_damping`` (N s/m),
        ``bump_stop_engagement`` (m); empty if an input is not a positive number
        (the field validation then names it).
    """
    try:
        m_s, m_u, k_s = (float(v) for v in (sprung_mass, unsprung_mass, suspension_stiffness))
    except (TypeError, ValueError):
        return {}
    if not all(math.isfinite(v) and v > 0 for v in (m_s, m_u, k_s)):
        return {}
    k_b = BUMP_STOP_STIFFNESS_RATIO * k_s
    m_red = m_s * m_u / (m_s + m_u)
    return {"bump_stop_stiffness": k_b,
            "bump_stop_damping": 2.0 * BUMP_STOP_DAMPING_RATIO * math.sqrt(k_b * m_red),
            "bump_stop_engagement": BUMP_STOP_ENGAGEMENT}


@dataclasses.dataclass(frozen=True)
class VehicleParams(ParamsBase):
    """One-sixth (quarter-car style) vehicle of the paper, Table 4, in SI units.

    Table 4 prints the stiffnesses as "kN/m" with values 5.8e6 and 1.96e6; they
    are read as N/m (see docs/paper-reading.md).

    Attributes
    ----------
    sprung_mass : float
        m_s, sprung (body) mass carried by this wheel station (kg).
    unsprung_mass : float
        m_u, unsprung (wheel, axle) mass (kg).
    suspension_stiffness : float
        k_s, suspension spring stiffness (N/m).
    suspension_damping : float
        c_s, suspension viscous damping (N s/m), >= 0.
    tire_stiffness : float
        k_t, tire vertical stiffness (N/m).
    tire_damping : float
        c_t, tire vertical damping (N s/m), >= 0.
    travel_limit : float
        Allowed suspension travel either way from static equilibrium (m); the
        clearance of the bump stops.
    bump_stop_stiffness : float
        k_b, stiffness of each elastic bump stop once fully engaged (N/m); the
        stops sit at +/- ``travel_limit`` (jounce bumper and rebound stop, the
        same law, :mod:`suspension_ocp.models.stops`).
    bump_stop_damping : float
        c_b, damping of each bump stop at full engagement (N s/m), >= 0.
    bump_stop_engagement : float
        delta_e, compression over which a stop's stiffness rises from 0 to k_b
        (m): the progressive engagement of the bumper.

    Notes
    -----
    Bump-stop fields not given are sized for the vehicle by the rule the
    paper's defaults follow (:func:`size_bump_stops`): stiffness ``6 k_s``,
    damping ratio 0.10 of the stop mode (the reduced mass
    ``m_s m_u / (m_s + m_u)`` on the stop), engagement 5 mm: for Table 4's
    vehicle 3.48e7 N/m and 2.43e4 N s/m.
    """

    toml_table: ClassVar[str] = "vehicle"

    sprung_mass: float = quantity("kg", _T4 + ": m_s = 5580")
    unsprung_mass: float = quantity("kg", _T4 + ": m_u = 460")
    suspension_stiffness: float = quantity("N/m", _T4 + ": k_s = 5.8e6 (printed kN/m)")
    suspension_damping: float = quantity("N s/m", _T4 + ": c_s = 8.7e3", strict=False)
    tire_stiffness: float = quantity("N/m", _T4 + ": k_t = 1.96e6 (printed kN/m)")
    tire_damping: float = quantity("N s/m", _T4 + ": c_t = 7.0e3", strict=False)
    travel_limit: float = quantity("m", "paper, section 3.2 assumption (2): +/-110 mm")
    bump_stop_stiffness: float = quantity(
        "N/m",
        "sized from the vehicle when not given (size_bump_stops), 6 k_s (3.48e7 for Table 4): "
        "a polyurethane bumper several times stiffer than "
        "the spring it backs up, sized to stop the body-wheel approach of the paper's bump "
        "(3.56 m/s on the reduced mass 425 kg: 2.69 kJ) within the 15 mm between the travel "
        "limit and the cylinder's end cap (it stores 2.76 kJ at 15 mm)",
        default=SIZED,
    )
    bump_stop_damping: float = quantity(
        "N s/m",
        "sized from the vehicle when not given (size_bump_stops): damping ratio 0.10 of the "
        "stop mode (2.43e4 for Table 4: 425 kg on 3.48e7 N/m; "
        "restitution about 0.73), a polyurethane bumper's loss factor of 0.1-0.3",
        strict=False,
        default=SIZED,
    )
    bump_stop_engagement: float = quantity(
        "m",
        "documented default, 5 mm: the stiffness builds up over the first third of the 15 mm "
        "cushion, as a bumper's contact area grows when it is compressed",
        default=SIZED,
    )

    def __post_init__(self) -> None:
        sized = size_bump_stops(self.sprung_mass, self.unsprung_mass, self.suspension_stiffness)
        for name, value in sized.items():
            if getattr(self, name) is SIZED:
                object.__setattr__(self, name, value)
        super().__post_init__()

    @classmethod
    def paper(cls) -> VehicleParams:
        """The paper's vehicle (Table 4), travel limit (+/-110 mm) and the default bump stops."""
        return cls(
            sprung_mass=5580.0,
            unsprung_mass=460.0,
            suspension_stiffness=5.8e6,
            suspension_damping=8.7e3,
            tire_stiffness=1.96e6,
            tire_damping=7.0e3,
            travel_limit=0.110,
        )

    @classmethod
    def default(cls) -> VehicleParams:
        return cls.paper()

    @property
    def static_wheel_load(self) -> float:
        """(m_s + m_u) g, the static tire load (N)."""
        return (self.sprung_mass + self.unsprung_mass) * GRAVITY

    @property
    def sprung_weight(self) -> float:
        """m_s g, the static load the suspension carries (N)."""
        return self.sprung_mass * GRAVITY
