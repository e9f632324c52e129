"""Road profiles as the vehicle sees them in time: ISO 8608 random, bump, measured, flat.

The paper (section 2.2) excites the quarter car with two roads:

* a random road of ISO 8608 class C, whose one-sided spatial displacement PSD
  is (8) ``G_q(n) = G_q(n0) (n / n0)^-w`` with ``n0 = 0.1 1/m``, ``w = 2``,
  generated in time by the filtered white noise (9) (:mod:`.iso8608`, where
  the reading of (9) is explained). The study and the CLI generate it by default
  as the ISO 8608 spectrum inside the paper's band 0.011-2.83 1/m at a 5 ms step
  (:data:`DEFAULT_ROAD_METHOD`, :data:`DEFAULT_ROAD_DT`), whose figures converge
  in the road step; (9) stays available as the paper's reading;
* a cosine bump (10) of height ``h = 0.11 m`` and length ``l = 0.6 m``, met at
  ``v = 10 m/s`` (:func:`bump_road`).

This package builds both, plus roads measured as a CSV of distance and height
(:mod:`.measured`) and a level road (:func:`flat_road`), and returns them as a
:class:`RoadProfile` (:mod:`.profile`): the road height ``z_r`` (m) on a uniform
time grid starting at 0 for a vehicle driving at constant speed.
:func:`road_from_name` builds one from the CLI's names.
"""

from __future__ import annotations

import os

import numpy as np

from ..exceptions import RoadError
from .iso8608 import (
    DEFAULT_ROAD_DT,
    DEFAULT_ROAD_METHOD,
    GENERATOR_METHODS,
    ISO8608_BAND,
    ISO8608_CLASSES,
    ISO8608_N0,
    PAPER_ROAD_DT,
    PAPER_ROAD_METHOD,
    iso8608_psd,
    iso8608_road,
    road_roughness,
)
from .measured import SHIPPED_PROFILES, measured_road, shipped_profile
from .profile import RoadProfile, bump_road, flat_road

__all__ = [
    "ISO8608_CLASSES",
    "ISO8608_N0",
    "ISO8608_BAND",
    "GENERATOR_METHODS",
    "DEFAULT_ROAD_METHOD",
    "DEFAULT_ROAD_DT",
    "PAPER_ROAD_METHOD",
    "PAPER_ROAD_DT",
    "ROAD_NAMES",
    "RoadProfile",
    "road_roughness",
    "iso8608_psd",
    "iso8608_road",
    "bump_road",
    "flat_road",
    "measured_road",
    "SHIPPED_PROFILES",
    "shipped_profile",
    "road_from_name",
    "parse_road_name",
    "design_road_class",
]

ROAD_NAMES: tuple[str, ...] = tuple(f"iso-{c.lower()}" for c in ISO8608_CLASSES) + (
    "bump",
    "file",
)
"""Names accepted by :func:`road_from_name` (``"file"`` also as ``"file:<path>"``)."""


# ----------------------------------------------------------------------------- by name
def parse_road_name(name: str, *, allow_file: bool = False) -> str:
    """The canonical form of a road name: ``"iso-a"`` .. ``"iso-h"``, ``"bump"`` (or a file).

    The names are case-insensitive (``"ISO-H"`` is ``"iso-h"``, class H) and
    surrounding spaces are ignored; anything else is an error, never a default.

    Parameters
    ----------
    name : str
        The name, e.g. the CLI's ``--road``.
    allow_file : bool
        Also accept ``"file"`` and ``"file:<path>"`` (a measured road; the path
        keeps its case).

    Returns
    -------
    str
        ``"iso-<letter>"`` in lower case, ``"bump"``, ``"file"`` or ``"file:<path>"``.

    Raises
    ------
    RoadError
        For any other name; the message lists the valid ones.
    """
    valid = [f"iso-{c.lower()}" for c in ISO8608_CLASSES] + ["bump"]
    if allow_file:
        valid += ["file", "file:<path>"]
    text = f"road must be one of {', '.join(valid)} (case-insensitive); got {name!r}"
    if not isinstance(name, str):
        raise RoadError(text)
    key = name.strip()
    low = key.lower()
    if allow_file and low.startswith("file:"):
        return "file:" + key[5:]
    if low in valid[:len(ISO8608_CLASSES) + 1] or (allow_file and low == "file"):
        return low
    raise RoadError(text)


def design_road_class(name: str) -> str:
    """The ISO 8608 class a design is tuned for when it runs on the road ``name``.

    ``"iso-x"`` gives class ``X``; a road with no roughness class (``"bump"``, a
    measured file) gives ``"C"``, the paper's design road, and callers that
    report settings say so.

    Parameters
    ----------
    name : str
        A road name (:func:`parse_road_name`, files allowed).

    Returns
    -------
    str
        ``"A"`` .. ``"H"``.
    """
    key = parse_road_name(name, allow_file=True)
    return key[4:].upper() if key.startswith("iso-") else "C"


def road_from_name(
    name: str,
    *,
    speed: float,
    duration: float,
    dt: float,
    rng: np.random.Generator | None = None,
    seed: int | None = None,
    road_file: str | os.PathLike[str] | None = None,
    method: str = "filtered-noise",
) -> RoadProfile:
    """Build a road from its name (the CLI's ``--road``).

    Parameters
    ----------
    name : str
        ``"iso-a"`` .. ``"iso-h"`` (:func:`iso8608_road`), ``"bump"`` (the
        paper's 0.11 m x 0.6 m bump at 1 s, :func:`bump_road`), ``"file"`` with
        ``road_file``, or ``"file:<path>"`` (:func:`measured_road`).
    speed : float
        Vehicle speed (m/s), > 0.
    duration : float
        Road duration (s), > 0.
    dt : float
        Sample step (s), > 0.
    rng, seed : optional
        Randomness of the ISO roads (exactly one of them); ignored by
        ``"bump"`` and ``"file"``.
    road_file : str or os.PathLike, optional
        CSV of a measured road; only with ``name="file"``.
    method : {"filtered-noise", "spectral"}
        Generator of the ISO roads.

    Returns
    -------
    RoadProfile

    Raises
    ------
    RoadError
        For an unknown name (the message lists the valid ones), a missing or
        superfluous ``road_file``, or any error of the generator called.
    """
    valid = ", ".join(ROAD_NAMES) + ", file:<path>"
    if not isinstance(name, str):
        raise RoadError(f"name must be one of {valid}; got {name!r}")
    key = name.strip()
    low = key.lower()
    if low.startswith("file:"):
        if road_file is not None:
            raise RoadError(
                f"name {name!r} already holds the file; pass road_file=None or name='file'"
            )
        return measured_road(key[5:], speed=speed, dt=dt, duration=duration)
    if low == "file":
        if road_file is None:
            raise RoadError("road_file must be given with name='file'; pass the CSV path")
        return measured_road(road_file, speed=speed, dt=dt, duration=duration)
    if road_file is not None:
        raise RoadError(
            f"road_file is only used with name='file'; got name={name!r} and "
            f"road_file={str(road_file)!r}"
        )
    if low == "bump":
        return bump_road(onset=1.0, speed=speed, duration=duration, dt=dt)
    if low in ROAD_NAMES:
        return iso8608_road(low, speed=speed, duration=duration, dt=dt, rng=rng, seed=seed,
                            method=method)
    raise RoadError(f"name must be one of {valid}; got {name!r}")
