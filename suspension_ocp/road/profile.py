"""The road as the vehicle sees it in time: :class:`RoadProfile`, and the simple roads.

A :class:`RoadProfile` is the road height ``z_r`` (m) on a uniform time grid starting
at 0 for a vehicle driving at constant speed. :func:`bump_road` (the paper's (10))
and :func:`flat_road` build the deterministic ones.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..exceptions import RoadError
from ..validation import check_number

__all__ = ["GRID_SLACK", "BUMP_SAMPLES", "RoadProfile", "time_grid", "bump_road",
           "flat_road"]

GRID_SLACK = 1e-9
"""Relative slack when a duration is compared with a grid (float rounding of k dt)."""

BUMP_SAMPLES = 10
"""Fewest road steps across a bump (:func:`bump_road`): the raised cosine sampled
this finely keeps at least ``(1 + cos(pi/10))/2 = 97.5 %`` of its height wherever
the samples fall; a coarser grid cuts it, and one coarser than the bump can miss
it altogether (all-zero metrics on a "bump" road)."""

# ----------------------------------------------------------------------------- checks
_number = functools.partial(check_number, error=RoadError)

def _n_samples(duration: float, dt: float) -> int:
    """Samples of the grid ``0, dt, ..., <= duration`` (at least 1)."""
    return int(math.floor(duration / dt + GRID_SLACK)) + 1


def time_grid(duration: float, dt: float, who: str) -> np.ndarray:
    """The grid ``0, dt, ..., <= duration`` (s), at least two samples.

    Parameters
    ----------
    duration : float
        Last time (s), > 0.
    dt : float
        Step (s), > 0.
    who : str
        The caller, named in the error message.

    Returns
    -------
    ndarray
    """
    n = _n_samples(duration, dt)
    if n < 2:
        raise RoadError(
            f"duration must be >= dt to give at least 2 samples; got duration = "
            f"{duration:g} s with dt = {dt:g} s ({who}); lengthen the road or shorten dt"
        )
    return np.arange(n) * dt


def _json_copy(metadata: Any) -> dict[str, Any]:
    if not isinstance(metadata, Mapping):
        raise RoadError(
            f"metadata must be a dict of JSON values; got {type(metadata).__name__}"
        )
    try:
        return json.loads(json.dumps(dict(metadata), allow_nan=False))
    except (TypeError, ValueError) as exc:
        raise RoadError(
            f"metadata must be JSON-serialisable (str, finite numbers, bool, None, lists, "
            f"dicts); {exc}; convert arrays with .tolist() and tuples to lists"
        ) from None


# ----------------------------------------------------------------------------- profile
@dataclasses.dataclass(frozen=True, eq=False)
class RoadProfile:
    """A road as the vehicle sees it in time at constant speed.

    Parameters
    ----------
    time : numpy.ndarray
        Sample times (s), 1-D, uniform step, starting at 0, at least 2 samples.
    height : numpy.ndarray
        Road height ``z_r`` (m) under the tire at each time, same length as ``time``.
    speed : float
        Vehicle speed ``v`` (m/s), > 0; the road position is ``x = v t``.
    name : str
        Short label, e.g. ``"iso-c"``, ``"bump"``, ``"file:road.csv"``.
    metadata : dict
        JSON-serialisable description: class, ``G_q(n0)``, seed, method, cutoff,
        band, source file, ... Stored as a detached copy.

    Notes
    -----
    The arrays are stored as read-only copies. Between samples the road is
    piecewise linear (the simulator interpolates linearly), so
    :meth:`velocity` is the slope of each segment.
    """

    time: np.ndarray
    height: np.ndarray
    speed: float
    name: str = "road"
    metadata: dict[str, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        try:
            t = np.array(self.time, dtype=float)
            z = np.array(self.height, dtype=float)
        except (TypeError, ValueError) as exc:
            raise RoadError(f"time and height must be numeric 1-D arrays; {exc}") from None
        if t.ndim != 1 or z.ndim != 1:
            raise RoadError(
                f"time and height must be 1-D arrays; got shapes {t.shape} and {z.shape}"
            )
        if t.size != z.size:
            raise RoadError(
                f"time and height must have the same length; got {t.size} and {z.size}"
            )
        if t.size < 2:
            raise RoadError(f"time must have at least 2 samples; got {t.size}")
        for label, arr, unit in (("time", t, "s"), ("height", z, "m")):
            bad = np.flatnonzero(~np.isfinite(arr))
            if bad.size:
                raise RoadError(
                    f"{label} must be finite ({unit}); sample {bad[0]} is {arr[bad[0]]!r}"
                )
        steps = np.diff(t)
        dt = (t[-1] - t[0]) / (t.size - 1)
        if not dt > 0 or np.any(steps <= 0):
            raise RoadError("time must be strictly increasing (s); it is not")
        if np.max(np.abs(steps - dt)) > 1e-6 * dt:
            k = int(np.argmax(np.abs(steps - dt)))
            raise RoadError(
                f"time must have a uniform step; step {k} is {steps[k]:.9g} s against the "
                f"mean {dt:.9g} s; resample the profile onto a uniform grid first"
            )
        if abs(t[0]) > 1e-9 * dt:
            raise RoadError(f"time must start at 0 s; got time[0] = {t[0]!r}; subtract it")
        speed = _number("speed", self.speed, "m/s")
        if not isinstance(self.name, str) or not self.name:
            raise RoadError(f"name must be a non-empty str; got {self.name!r}")
        t.setflags(write=False)
        z.setflags(write=False)
        object.__setattr__(self, "time", t)
        object.__setattr__(self, "height", z)
        object.__setattr__(self, "speed", speed)
        object.__setattr__(self, "metadata", _json_copy(self.metadata))

    @property
    def dt(self) -> float:
        """Sample step (s)."""
        return float((self.time[-1] - self.time[0]) / (self.time.size - 1))

    @property
    def duration(self) -> float:
        """Time of the last sample (s)."""
        return float(self.time[-1])

    @property
    def distance(self) -> float:
        """Road length driven over the profile, ``v * duration`` (m)."""
        return self.speed * self.duration

    def velocity(self) -> np.ndarray:
        """Road vertical velocity ``dz_r/dt`` (m/s) of the piecewise-linear profile.

        Sample ``k`` holds the slope of the segment ``[t_k, t_{k+1}]``; the last
        sample repeats the last slope, so the result has the length of ``time``.
        For the ``"filtered-noise"`` road this is a finite difference of a
        nowhere-differentiable process: its RMS grows as ``1/sqrt(dt)``.
        """
        slope = np.diff(self.height) / np.diff(self.time)
        return np.append(slope, slope[-1])

    def resample(self, dt: float, duration: float | None = None) -> RoadProfile:
        """Return the profile on the grid ``0, dt, ..., <= duration`` by linear interpolation.

        Parameters
        ----------
        dt : float
            New step (s), > 0.
        duration : float, optional
            New duration (s), > 0; default the profile's. It must not exceed
            the profile's duration: the road is not extrapolated (holding the last
            height would hide a road that is too short).

        Raises
        ------
        RoadError
            If ``dt`` or ``duration`` is out of range or ``duration`` runs past the end.
        """
        dt = _number("dt", dt, "s")
        end = self.duration
        duration = end if duration is None else _number("duration", duration, "s")
        if duration > end * (1.0 + GRID_SLACK):
            raise RoadError(
                f"duration must be <= the profile's {end:g} s; got {duration:g} s; "
                f"generate a longer road or pass duration <= {end:g}"
            )
        t = time_grid(min(duration, end), dt, "resample")
        z = np.interp(t, self.time, self.height)
        meta = dict(self.metadata)
        meta["resampled_from_dt_s"] = self.dt
        return RoadProfile(time=t, height=z, speed=self.speed, name=self.name, metadata=meta)

    def to_dict(self) -> dict[str, Any]:
        """Return a JSON-serialisable dict (``name, speed, time, height, metadata``)."""
        return {
            "name": self.name,
            "speed": self.speed,
            "time": self.time.tolist(),
            "height": self.height.tolist(),
            "metadata": json.loads(json.dumps(self.metadata)),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RoadProfile:
        """Rebuild a profile from :meth:`to_dict` output; unknown keys raise RoadError.

        Parameters
        ----------
        data : mapping
            Keys ``speed``, ``time``, ``height`` and optionally ``name``, ``metadata``.

        Returns
        -------
        RoadProfile
        """
        valid = ("name", "speed", "time", "height", "metadata")
        if not isinstance(data, Mapping):
            raise RoadError(f"data must be a dict with keys {', '.join(valid)}; got "
                            f"{type(data).__name__}")
        unknown = sorted(set(data) - set(valid))
        missing = [k for k in ("speed", "time", "height") if k not in data]
        if unknown or missing:
            raise RoadError(
                f"road dict has unknown keys {unknown} and missing keys {missing}; "
                f"valid keys are: {', '.join(valid)}"
            )
        return cls(time=np.asarray(data["time"], float), height=np.asarray(data["height"],
                   float), speed=data["speed"], name=data.get("name", "road"),
                   metadata=data.get("metadata", {}))


# ----------------------------------------------------------------------------- bump
def bump_road(
    *,
    height: float = 0.11,
    length: float = 0.6,
    onset: float = 1.0,
    speed: float = 10.0,
    duration: float = 3.0,
    dt: float = 1e-3,
) -> RoadProfile:
    """Cosine bump (10): ``z_r = h/2 (1 - cos(2 pi v (t - onset) / l))`` over ``l/v``.

    Parameters
    ----------
    height : float
        Bump height ``h`` (m), finite; negative for a pothole. Paper: 0.11 m.
    length : float
        Bump length ``l`` along the road (m), > 0. Paper: 0.6 m.
    onset : float
        Time the tire reaches the bump (s), >= 0. (10) starts it at 0 while the
        text places it in ``1 s < t < 2 s``; the default is 1 s.
    speed : float
        Vehicle speed ``v`` (m/s), > 0. Paper: 10 m/s (the bump lasts 0.06 s).
    duration : float
        Road duration (s), >= ``onset + l/v``.
    dt : float
        Sample step (s), > 0, at most ``l / (v`` :data:`BUMP_SAMPLES` ``)`` so that
        the bump is resolved (the sampled peak is then at least 97.5 % of ``h``).

    Returns
    -------
    RoadProfile
        Named ``"bump"``; zero outside ``[onset, onset + l/v]``.

    Raises
    ------
    RoadError
        For out-of-range numbers, a ``dt`` that does not resolve the bump, or a
        ``duration`` that ends before it.
    """
    h = _number("height", height, "m", minimum=None)
    ell = _number("length", length, "m")
    onset = _number("onset", onset, "s", strict=False)
    speed = _number("speed", speed, "m/s")
    duration = _number("duration", duration, "s")
    dt = _number("dt", dt, "s")
    end = onset + ell / speed
    if dt > ell / speed / BUMP_SAMPLES * (1.0 + GRID_SLACK):
        raise RoadError(
            f"dt must be <= {ell / speed / BUMP_SAMPLES:.4g} s to resolve the bump "
            f"({BUMP_SAMPLES} samples over its {ell / speed:.4g} s = length/speed; a coarser "
            f"grid cuts its height or misses it); got dt = {dt:g} s"
        )
    if end > duration * (1.0 + GRID_SLACK):
        raise RoadError(
            f"duration must be >= onset + length/speed = {end:g} s so that the whole bump "
            f"is on the road; got duration = {duration:g} s"
        )
    t = time_grid(duration, dt, "bump_road")
    tau = t - onset
    on = (tau >= 0.0) & (tau <= ell / speed)
    z = np.where(on, 0.5 * h * (1.0 - np.cos(2.0 * math.pi * speed * tau / ell)), 0.0)
    meta = {"generator": "bump_road", "height_m": h, "length_m": ell, "onset_s": onset,
            "bump_duration_s": ell / speed, "speed_m_s": speed, "dt_s": dt,
            "shape": "raised cosine, paper (10)"}
    return RoadProfile(time=t, height=z, speed=speed, name="bump", metadata=meta)


# ----------------------------------------------------------------------------- flat
def flat_road(duration: float, dt: float, *, speed: float = 10.0) -> RoadProfile:
    """A level road, ``z_r = 0`` m throughout: runs driven by the controller alone.

    Free responses from an initial state, force steps and reference tracking
    need a road that excites nothing; this is that road, built like the others.

    Parameters
    ----------
    duration : float
        Road duration (s), ``>= dt``. The samples are ``0, dt, ..., <= duration``
        as for every generator of this module, so a ``duration`` that is not a
        multiple of ``dt`` ends at the last multiple below it.
    dt : float
        Sample step (s), > 0.
    speed : float
        Vehicle speed ``v`` (m/s), > 0. A level road excites nothing at any
        speed; the speed is recorded because every :class:`RoadProfile` and every
        simulation's metadata carries one. Default 10 m/s, the paper's speed
        (section 2.2).

    Returns
    -------
    RoadProfile
        Named ``"flat"``, zero height and zero :meth:`~RoadProfile.velocity`.

    Raises
    ------
    RoadError
        If ``duration``, ``dt`` or ``speed`` is not finite and > 0, or
        ``duration < dt``.
    """
    duration = _number("duration", duration, "s")
    dt = _number("dt", dt, "s")
    speed = _number("speed", speed, "m/s")
    t = time_grid(duration, dt, "flat_road")
    meta = {"generator": "flat_road", "height_m": 0.0, "speed_m_s": speed, "dt_s": dt}
    return RoadProfile(time=t, height=np.zeros_like(t), speed=speed, name="flat",
                       metadata=meta)


