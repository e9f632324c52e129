"""Roads measured along their length, read from a CSV of distance and height."""

from __future__ import annotations

import functools
import math
import os
from pathlib import Path

import numpy as np

from ..exceptions import RoadError
from ..validation import check_number
from .profile import GRID_SLACK, RoadProfile, time_grid

__all__ = ["measured_road"]

_number = functools.partial(check_number, error=RoadError)

# ----------------------------------------------------------------------------- measured
_CSV_FIX = "the file must hold two comma-separated columns: distance [m], height [m]"


def _read_profile_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise RoadError(
            f"cannot read road file {path}: {exc.strerror or exc}; pass road_file/path of "
            f"an existing CSV ({_CSV_FIX})"
        ) from None
    except UnicodeDecodeError:
        raise RoadError(f"road file {path} is not UTF-8 text; {_CSV_FIX}") from None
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
        try:
            d, h = float(cells[0]), float(cells[1])
        except ValueError:
            if not rows and not header_seen:
                header_seen = True  # one optional header line before the data
                continue
            bad = next(c for c in cells if not _is_float(c))
            raise RoadError(
                f"{path}, line {lineno}: cell {bad!r} is not a number; {_CSV_FIX} "
                "(only the first line may be a header)"
            ) from None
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


def _is_float(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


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
        CSV file with two comma-separated columns, distance (m) and height (m);
        one optional header line; blank lines and lines starting with ``#`` are
        skipped; distance strictly increasing.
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
    path = Path(path)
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


