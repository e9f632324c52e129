"""Road profiles as the vehicle sees them in time: ISO 8608 random, bump, measured, flat.

The paper (section 2.2) excites the quarter car with two roads:

* a random road of ISO 8608 class C, whose one-sided spatial displacement PSD
  is (8) ``G_q(n) = G_q(n0) (n / n0)^-w`` with ``n0 = 0.1 1/m``, ``w = 2``,
  generated in time by the filtered white noise (9);
* a cosine bump (10) of height ``h = 0.11 m`` and length ``l = 0.6 m``, met at
  ``v = 10 m/s``.

This module builds both, plus roads measured as a CSV of distance and height
and a level road (:func:`flat_road`), and returns them as a :class:`RoadProfile`:
the road height ``z_r`` (m) on a uniform time grid starting at 0 for a vehicle
driving at constant speed.

Reading of (9)
--------------
(9) prints ``dq/dt = -2 pi f0 q + 2 pi n0 sqrt(G_q(n0)) v w(t)``; dimensionally the
square root must hold ``G_q(n0) v``. This module writes it as the
Ornstein-Uhlenbeck process ``dq = -2 pi f0 q dt + sigma dW`` (``W`` a standard
Wiener process) and chooses ``sigma`` so that for ``f >> f0`` the ONE-SIDED
temporal PSD of ``q`` equals ``G_q(n0) n0^2 v / f^2``, i.e. the spatial PSD (8)
with ``w = 2`` after ``n = f / v``. The one-sided PSD of the process is
``2 sigma^2 / ((2 pi f)^2 + (2 pi f0)^2)``, hence
``sigma = pi n0 sqrt(2 G_q(n0) v) = 2 pi n0 sqrt(G_q(n0) v / 2)``. The usual
printed form ``2 pi n0 sqrt(G_q(n0) v)`` with unit white noise gives twice the
ISO 8608 level (it holds for a two-sided PSD convention); the tests check the
level with a Welch estimate.

The process is discretised exactly (not by Euler): ``q_{k+1} = a q_k + s xi_k``
with ``a = exp(-2 pi f0 dt)``, ``s^2 = sigma^2 (1 - a^2) / (4 pi f0)`` and
``xi_k`` standard normal, so the samples have exactly the covariance of the
continuous process at any step. Their spectrum is the continuous one folded at
the Nyquist frequency: because the ``1/f^2`` spectrum is not band-limited, a
point-sampled road at a coarse step carries aliased power near the Nyquist
frequency (at 10 m/s and ``dt = 0.01 s`` the level at 2.83 1/m is 31 % above
(8)). The ``"spectral"`` method has no such folding: it is band-limited.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from scipy import signal

from .exceptions import RoadError
from .validation import check_number

__all__ = [
    "ISO8608_CLASSES",
    "ISO8608_N0",
    "ISO8608_BAND",
    "ROAD_NAMES",
    "RoadProfile",
    "road_roughness",
    "iso8608_psd",
    "iso8608_road",
    "bump_road",
    "flat_road",
    "measured_road",
    "road_from_name",
]

ISO8608_N0 = 0.1
"""Reference spatial frequency ``n0`` of ISO 8608 (1/m)."""

ISO8608_BAND = (0.011, 2.83)
"""Spatial-frequency band of the paper's random road (1/m), section 2.2."""

ISO8608_CLASSES: dict[str, float] = {
    letter: 16e-6 * 4.0**k for k, letter in enumerate("ABCDEFGH")
}
"""ISO 8608 road classes ``"A".."H"`` -> geometric-mean roughness ``G_q(n0)`` (m^3).

Class A is 16e-6 m^3 and each class is four times the previous one (class C is
256e-6 m^3), so the RMS height doubles from one class to the next.
"""

ROAD_NAMES: tuple[str, ...] = tuple(f"iso-{c.lower()}" for c in ISO8608_CLASSES) + (
    "bump",
    "file",
)
"""Names accepted by :func:`road_from_name` (``"file"`` also as ``"file:<path>"``)."""

_METHODS = ("filtered-noise", "spectral")
# Harmonic spacing of the spectral method: at least this many harmonics per
# lower band edge, so that even a short record carries the low band (8).
_HARMONICS_PER_LOW_EDGE = 16
_MAX_FFT_LENGTH = 2**23
# Relative slack when a duration is compared with a grid (float rounding of k*dt).
_GRID_SLACK = 1e-9


# ----------------------------------------------------------------------------- checks
_number = functools.partial(check_number, error=RoadError)

def _n_samples(duration: float, dt: float) -> int:
    """Samples of the grid ``0, dt, ..., <= duration`` (at least 1)."""
    return int(math.floor(duration / dt + _GRID_SLACK)) + 1


def _time_grid(duration: float, dt: float, who: str) -> np.ndarray:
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
        if duration > end * (1.0 + _GRID_SLACK):
            raise RoadError(
                f"duration must be <= the profile's {end:g} s; got {duration:g} s; "
                f"generate a longer road or pass duration <= {end:g}"
            )
        t = _time_grid(min(duration, end), dt, "resample")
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


# ----------------------------------------------------------------------------- ISO 8608
def road_roughness(road_class: str) -> float:
    """Geometric-mean roughness ``G_q(n0)`` (m^3) of an ISO 8608 class.

    Parameters
    ----------
    road_class : str
        ``"A"`` .. ``"H"``, case-insensitive, optionally prefixed ``"iso-"``
        (``"C"``, ``"c"`` and ``"iso-c"`` are the same class).

    Returns
    -------
    float
        ``G_q(n0)`` at ``n0 = 0.1 1/m`` (m^3), e.g. 256e-6 for class C.

    Raises
    ------
    RoadError
        If the class is unknown; the message lists the valid ones.
    """
    valid = ", ".join(ISO8608_CLASSES)
    if not isinstance(road_class, str):
        raise RoadError(f"road_class must be one of {valid} (or 'iso-c'); got {road_class!r}")
    key = road_class.strip().upper()
    if key.startswith("ISO-"):
        key = key[4:]
    if key not in ISO8608_CLASSES:
        raise RoadError(
            f"road_class must be an ISO 8608 class {valid} (also 'c' or 'iso-c'); "
            f"got {road_class!r}"
        )
    return ISO8608_CLASSES[key]


def iso8608_psd(n: Any, roughness: float, *, waviness: float = 2.0) -> Any:
    """One-sided spatial displacement PSD (8) ``G_q(n) = G_q(n0) (n/n0)^-w`` (m^3).

    Parameters
    ----------
    n : float or array_like
        Spatial frequency (1/m), > 0.
    roughness : float
        ``G_q(n0)`` (m^3), > 0, e.g. :func:`road_roughness` ``("C")``.
    waviness : float
        Exponent ``w`` (-), > 0; ISO 8608 and the paper use 2.

    Returns
    -------
    float or numpy.ndarray
        ``G_q(n)`` (m^3), a float for scalar ``n``.
    """
    roughness = _number("roughness", roughness, "m^3")
    waviness = _number("waviness", waviness, "-")
    arr = np.asarray(n, dtype=float)
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise RoadError(f"n must be finite and > 0 1/m; got {n!r}")
    out = roughness * (arr / ISO8608_N0) ** (-waviness)
    return float(out) if out.ndim == 0 else out


def _resolve_rng(rng: Any, seed: Any) -> tuple[np.random.Generator, int | None]:
    fix = "pass rng=numpy.random.default_rng(seed) or seed=<int>"
    if (rng is None) == (seed is None):
        raise RoadError(
            f"pass exactly one of rng or seed; got rng={rng!r}, seed={seed!r}; {fix}"
        )
    if seed is not None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise RoadError(f"seed must be an int >= 0; got {seed!r}; {fix}")
        return np.random.default_rng(int(seed)), int(seed)
    if not isinstance(rng, np.random.Generator):
        raise RoadError(
            f"rng must be a numpy.random.Generator; got {type(rng).__name__} {rng!r}; "
            "pass rng=numpy.random.default_rng(seed)"
        )
    return rng, None


def _filtered_noise(roughness: float, speed: float, t: np.ndarray, dt: float,
                    f0: float, stationary_start: bool,
                    rng: np.random.Generator) -> np.ndarray:
    """Exact discretisation of the Ornstein-Uhlenbeck reading of (9)."""
    alpha = 2.0 * math.pi * f0
    sigma2 = 2.0 * math.pi**2 * ISO8608_N0**2 * roughness * speed
    a = math.exp(-alpha * dt)
    # Exact one-step variance sigma^2 (1 - a^2) / (2 alpha); the Wiener limit at f0 = 0.
    var_step = sigma2 * dt if alpha == 0.0 else sigma2 * -math.expm1(-2 * alpha * dt) / (
        2 * alpha)
    q0 = 0.0
    if stationary_start:
        q0 = math.sqrt(sigma2 / (2 * alpha)) * float(rng.standard_normal())
    xi = rng.standard_normal(t.size - 1)
    q = signal.lfilter([math.sqrt(var_step)], [1.0, -a], xi, zi=[a * q0])[0]
    return np.concatenate(([q0], q))


def _spectral(roughness: float, speed: float, t: np.ndarray, dt: float,
              band: tuple[float, float], rng: np.random.Generator) -> tuple[np.ndarray,
                                                                             dict[str, Any]]:
    """Band-limited random-phase harmonic superposition, evaluated by inverse FFT."""
    dx = speed * dt
    lo, hi = band
    nyquist = 0.5 / dx
    if lo >= nyquist:
        raise RoadError(
            f"dt must be < {0.5 / (lo * speed):.4g} s at {speed:g} m/s so that the "
            f"spatial Nyquist frequency exceeds the band's lower edge {lo:g} 1/m; got "
            f"dt = {dt:g} s"
        )
    # Record length or a grid fine enough for the low band edge, whichever is longer
    # (the latter capped), rounded up to a power of two.
    wanted = min(math.ceil(_HARMONICS_PER_LOW_EDGE / (lo * dx)), _MAX_FFT_LENGTH)
    n_fft = 1 << (max(t.size, wanted) - 1).bit_length()
    dn = 1.0 / (n_fft * dx)
    k = np.arange(n_fft // 2 + 1)
    n_k = k * dn
    inside = (n_k >= lo) & (n_k <= hi) & (k > 0) & (k < n_fft // 2)
    amp = np.sqrt(2.0 * iso8608_psd(n_k[inside], roughness) * dn)
    phase = rng.uniform(0.0, 2.0 * math.pi, size=int(inside.sum()))
    spectrum = np.zeros(k.size, dtype=complex)
    # irfft(X)[j] = (2/M) sum_k Re(X_k e^{2 pi i k j / M}) for interior k.
    spectrum[inside] = 0.5 * n_fft * amp * np.exp(1j * phase)
    q = np.fft.irfft(spectrum, n=n_fft)[: t.size]
    used = n_k[inside]
    info = {
        "band_used_1_m": [float(used[0]), float(used[-1])] if used.size else [],
        "n_harmonics": int(used.size),
        "harmonic_spacing_1_m": dn,
    }
    return q, info


def iso8608_road(
    road_class: str,
    *,
    speed: float,
    duration: float,
    dt: float,
    rng: np.random.Generator | None = None,
    seed: int | None = None,
    method: str = "filtered-noise",
    cutoff_frequency: float = 0.01,
    band: tuple[float, float] = ISO8608_BAND,
    stationary_start: bool = False,
) -> RoadProfile:
    """Random road of an ISO 8608 class in time, at constant speed (paper (8)-(9)).

    Parameters
    ----------
    road_class : str
        ISO 8608 class ``"A"`` .. ``"H"`` (or ``"c"``, ``"iso-c"``); see
        :func:`road_roughness`.
    speed : float
        Vehicle speed ``v`` (m/s), > 0.
    duration : float
        Road duration (s), > 0; the grid is ``0, dt, ..., <= duration``.
    dt : float
        Sample step (s), > 0.
    rng : numpy.random.Generator, optional
        Source of randomness. Pass exactly one of ``rng`` and ``seed``.
    seed : int, optional
        Seed of ``numpy.random.default_rng``; recorded in ``metadata["seed"]``.
    method : {"filtered-noise", "spectral"}
        ``"filtered-noise"``: the paper's (9), the Ornstein-Uhlenbeck process
        ``dq = -2 pi f0 q dt + sigma dW`` with ``sigma = pi n0 sqrt(2 G_q(n0) v)``,
        discretised exactly (see the module notes); its one-sided spatial PSD is
        ``G_q(n0) n0^2 / (n^2 + (f0/v)^2)``, i.e. (8) with ``w = 2`` for ``n >> f0/v``.
        ``"spectral"``: sum of harmonics with random phases and amplitudes
        ``sqrt(2 G_q(n) dn)`` for ``n`` in ``band``, evaluated by inverse FFT: the
        one-sided PSD is (8) inside the band and zero outside.
    cutoff_frequency : float
        Lower cut-off ``f0`` (Hz), >= 0, of ``"filtered-noise"``; the paper's 0.01 Hz.
    band : tuple of float
        ``(n_low, n_high)`` (1/m) of ``"spectral"``, ``0 < n_low < n_high``; the
        paper's 0.011 .. 2.83 1/m. Harmonics above the spatial Nyquist frequency
        ``1 / (2 v dt)`` are dropped (``metadata["band_used_1_m"]``).
    stationary_start : bool
        ``"filtered-noise"`` only: draw ``q(0)`` from the stationary distribution
        instead of starting at 0 (the paper's Figure 2 starts at 0).

    Returns
    -------
    RoadProfile
        Named ``"iso-<class>"``; ``metadata`` records the class, ``G_q(n0)``, the
        method and its settings, and the seed (None when ``rng`` was passed).

    Raises
    ------
    RoadError
        For an unknown class or method, out-of-range numbers, or when not exactly
        one of ``rng`` and ``seed`` is given.

    Notes
    -----
    With the same seed, ``"filtered-noise"`` roads of different durations share
    their common beginning; ``"spectral"`` roads do not (the harmonic grid
    depends on the length).
    """
    roughness = road_roughness(road_class)
    letter = road_class.strip().upper().removeprefix("ISO-")
    speed = _number("speed", speed, "m/s")
    duration = _number("duration", duration, "s")
    dt = _number("dt", dt, "s")
    if method not in _METHODS:
        raise RoadError(f"method must be one of {', '.join(_METHODS)}; got {method!r}")
    if not isinstance(stationary_start, bool):
        raise RoadError(f"stationary_start must be True or False; got {stationary_start!r}")
    generator, used_seed = _resolve_rng(rng, seed)
    t = _time_grid(duration, dt, "iso8608_road")
    meta: dict[str, Any] = {
        "generator": "iso8608_road",
        "road_class": letter,
        "roughness_m3": roughness,
        "reference_spatial_frequency_1_m": ISO8608_N0,
        "waviness": 2.0,
        "method": method,
        "seed": used_seed,
        "rng": "seed" if used_seed is not None else "caller Generator",
        "speed_m_s": speed,
        "dt_s": dt,
    }
    if method == "filtered-noise":
        f0 = _number("cutoff_frequency", cutoff_frequency, "Hz", strict=False)
        if stationary_start and f0 == 0.0:
            raise RoadError(
                "stationary_start needs cutoff_frequency > 0 Hz (a Wiener process has no "
                "stationary distribution); got cutoff_frequency = 0"
            )
        q = _filtered_noise(roughness, speed, t, dt, f0, stationary_start, generator)
        meta.update(cutoff_frequency_hz=f0, stationary_start=stationary_start,
                    discretisation="exact Ornstein-Uhlenbeck")
    else:
        try:
            lo, hi = (float(b) for b in band)
        except (TypeError, ValueError):
            raise RoadError(f"band must be (n_low, n_high) in 1/m; got {band!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
            raise RoadError(f"band must satisfy 0 < n_low < n_high (1/m); got {band!r}")
        q, info = _spectral(roughness, speed, t, dt, (lo, hi), generator)
        meta.update(band_1_m=[lo, hi], **info)
    return RoadProfile(time=t, height=q, speed=speed, name=f"iso-{letter.lower()}",
                       metadata=meta)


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
        Sample step (s), > 0.

    Returns
    -------
    RoadProfile
        Named ``"bump"``; zero outside ``[onset, onset + l/v]``.
    """
    h = _number("height", height, "m", minimum=None)
    ell = _number("length", length, "m")
    onset = _number("onset", onset, "s", strict=False)
    speed = _number("speed", speed, "m/s")
    duration = _number("duration", duration, "s")
    dt = _number("dt", dt, "s")
    end = onset + ell / speed
    if end > duration * (1.0 + _GRID_SLACK):
        raise RoadError(
            f"duration must be >= onset + length/speed = {end:g} s so that the whole bump "
            f"is on the road; got duration = {duration:g} s"
        )
    t = _time_grid(duration, dt, "bump_road")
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
    t = _time_grid(duration, dt, "flat_road")
    meta = {"generator": "flat_road", "height_m": 0.0, "speed_m_s": speed, "dt_s": dt}
    return RoadProfile(time=t, height=np.zeros_like(t), speed=speed, name="flat",
                       metadata=meta)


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
        if duration > span * (1.0 + _GRID_SLACK):
            raise RoadError(
                f"duration must be <= {span:g} s, the time to drive the {dist[-1] - dist[0]:g}"
                f" m of {path} at {speed:g} m/s; got {duration:g} s: pass a shorter "
                "duration or a longer profile"
            )
    t = _time_grid(duration, dt, f"measured_road({path})")
    z = np.interp(dist[0] + speed * t, dist, h)
    meta = {"generator": "measured_road", "source": str(path), "rows": int(dist.size),
            "distance_start_m": float(dist[0]), "distance_end_m": float(dist[-1]),
            "method": "linear interpolation in distance", "speed_m_s": speed, "dt_s": dt}
    return RoadProfile(time=t, height=z, speed=speed, name=f"file:{path.name}",
                       metadata=meta)


# ----------------------------------------------------------------------------- by name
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
