"""Roads measured along their length, read from a CSV of distance and height."""

from __future__ import annotations

import functools
import math
import os
import re
import stat
from importlib import resources
from pathlib import Path

import numpy as np

from ..exceptions import RoadError
from ..validation import check_number
from .profile import GRID_SLACK, RoadProfile, time_grid

__all__ = ["measured_road", "SHIPPED_PROFILES", "shipped_profile"]

SHIPPED_PROFILES = ("sample",)
"""Road profiles shipped with the package, by name (``measured_road("sample", ...)``,
``--road-file sample``): ``sample`` is a synthetic ISO 8608 class C profile, 150 m at
0.05 m spacing (its header says how it was made), for examples and tests."""

_number = functools.partial(check_number, error=RoadError)

# ----------------------------------------------------------------------------- measured
_CSV_FIX = "the file must hold two comma-separated columns: distance [m], height [m]"

_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
"""A decimal number as a CSV writer prints it. Python's ``float`` also takes
``1_000`` (underscores), ``infinity`` and surrounding whitespace; a road height
``1_000`` read as 1000 m is a typo that must not pass."""

_NON_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)


def _number_or_none(cell: str) -> float | None:
    """The cell as a float if it is a plain decimal number (or nan/inf), else None."""
    if _NUMBER.fullmatch(cell) or _NON_FINITE.fullmatch(cell):
        return float(cell)
    return None


def _read_text(path: Path) -> str:
    """The file's text; a regular UTF-8 file only (``/dev/zero`` would never end)."""
    try:
        info = path.stat()
    except OSError as exc:
        raise RoadError(
            f"cannot read road file {path}: {exc.strerror or exc}; pass road_file/path of "
            f"an existing CSV ({_CSV_FIX})"
        ) from None
    if not stat.S_ISREG(info.st_mode):
        kind = "a folder" if stat.S_ISDIR(info.st_mode) else "not a regular file"
        raise RoadError(f"road file {path} is {kind}; pass the path of a CSV file ({_CSV_FIX})")
    try:
        return path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise RoadError(f"cannot read road file {path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise RoadError(
            f"road file {path} is not UTF-8 text (byte {exc.start}); {_CSV_FIX}"
        ) from None


def _read_profile_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    text = _read_text(path)
    rows: list[tuple[float, float]] = []
    header_seen = False
    prev_line = 0
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        cells = [c.strip() for c in line.split(",")]
        if len(cells) != 2:
            raise RoadError(
                f"{path}, line {lineno}: expected 2 columns, got {len(cells)} ({line!r}); "
                f"{_CSV_FIX}"
            )
        values = [_number_or_none(c) for c in cells]
        if None in values:
            # A header names its columns: no cell of it is a number. A first line with a
            # number and a typo is a data row with a typo, not a header.
            if not rows and not header_seen and all(v is None for v in values):
                header_seen = True
                continue
            bad = cells[values.index(None)]
            raise RoadError(
                f"{path}, line {lineno}: cell {bad!r} is not a number (plain decimal, e.g. "
                f"0.012 or 1.2e-2); {_CSV_FIX} (only the first line may be a header, "
                "and none of its cells is a number)"
            )
        d, h = values
        for label, value in (("distance", d), ("height", h)):
            if not math.isfinite(value):
                raise RoadError(
                    f"{path}, line {lineno}: {label} is {value!r}; every value must be "
                    "finite: remove or fill the gap"
                )
        if rows and d <= rows[-1][0]:
            raise RoadError(
                f"{path}, line {lineno}: distance {d:g} m is not greater than "
                f"{rows[-1][0]:g} m on line {prev_line}; distance must be strictly "
                "increasing: sort the rows and drop duplicates"
            )
        rows.append((d, h))
        prev_line = lineno
    if len(rows) < 2:
        raise RoadError(
            f"{path}: needs at least 2 data rows, found {len(rows)}; {_CSV_FIX}"
        )
    data = np.array(rows)
    return data[:, 0], data[:, 1]


def shipped_profile(name: str) -> Path:
    """The CSV file of a shipped road profile.

    Parameters
    ----------
    name : str
        One of :data:`SHIPPED_PROFILES`.

    Returns
    -------
    Path
        The file inside the installed package.
    """
    if name not in SHIPPED_PROFILES:
        raise RoadError(f"name must be one of {', '.join(SHIPPED_PROFILES)} (a shipped road "
                        f"profile); got {name!r}")
    return Path(str(resources.files("suspension_ocp").joinpath("data", "roads", f"{name}.csv")))


def measured_road(
    path: str | os.PathLike[str],
    *,
    speed: float,
    dt: float,
    duration: float | None = None,
) -> RoadProfile:
    """Road measured along its length, read from a CSV and driven at constant speed.

    Parameters
    ----------
    path : str or os.PathLike
        The name of a shipped profile (:data:`SHIPPED_PROFILES`, e.g.
        ``"sample"``; the name wins over a file of that name), or a
        CSV file (a regular UTF-8 file) with two comma-separated columns,
        distance (m) and height (m), as plain decimal numbers (``1_000`` or
        ``1,000`` are rejected); one optional header line whose cells are all
        labels; blank lines and lines starting with ``#`` are skipped; distance
        strictly increasing.
    speed : float
        Vehicle speed ``v`` (m/s), > 0. The tire is at the first row's distance
        at ``t = 0``.
    dt : float
        Sample step (s), > 0.
    duration : float, optional
        Road duration (s), > 0, at most the profile length divided by ``v``;
        default the whole profile.

    Returns
    -------
    RoadProfile
        Named ``"file:<file name>"``; the height is linearly interpolated in
        distance at ``x = x_0 + v t``.

    Raises
    ------
    RoadError
        If the file is missing or malformed (the message names the file and the
        line), or ``duration`` is longer than the profile.
    """
    speed = _number("speed", speed, "m/s")
    dt = _number("dt", dt, "s")
    if isinstance(path, bool) or not isinstance(path, (str, os.PathLike)):
        raise RoadError(f"path must be a str or os.PathLike naming a CSV file; got "
                        f"{type(path).__name__} {path!r}")
    path = shipped_profile(path) if path in SHIPPED_PROFILES else Path(path)
    dist, h = _read_profile_csv(path)
    span = (dist[-1] - dist[0]) / speed
    if duration is None:
        duration = span
    else:
        duration = _number("duration", duration, "s")
        if duration > span * (1.0 + GRID_SLACK):
            raise RoadError(
                f"duration must be <= {span:g} s, the time to drive the {dist[-1] - dist[0]:g}"
                f" m of {path} at {speed:g} m/s; got {duration:g} s: pass a shorter "
                "duration or a longer profile"
            )
    t = time_grid(duration, dt, f"measured_road({path})")
    z = np.interp(dist[0] + speed * t, dist, h)
    meta = {"generator": "measured_road", "source": str(path), "rows": int(dist.size),
            "distance_start_m": float(dist[0]), "distance_end_m": float(dist[-1]),
            "method": "linear interpolation in distance", "speed_m_s": speed, "dt_s": dt}
    return RoadProfile(time=t, height=z, speed=speed, name=f"file:{path.name}",
                       metadata=meta)


