"""ISO 8608 random roads: the classes, the displacement PSD (8) and two generators.

"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
from scipy import signal

from ..exceptions import RoadError
from ..validation import check_number
from .profile import RoadProfile, time_grid

__all__ = [
    "ISO8608_CLASSES",
    "ISO8608_N0",
    "ISO8608_BAND",
    "GENERATOR_METHODS",
    "DEFAULT_ROAD_METHOD",
    "DEFAULT_ROAD_DT",
    "PAPER_ROAD_METHOD",
    "PAPER_ROAD_DT",
    "road_roughness",
    "iso8608_psd",
    "iso8608_road",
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


GENERATOR_METHODS = ("filtered-noise", "spectral")
"""Generators of :func:`iso8608_road`."""
_METHODS = GENERATOR_METHODS

DEFAULT_ROAD_METHOD = "spectral"
"""Random road of the study and the CLI: the ISO 8608 spectrum (8) inside the band
:data:`ISO8608_BAND` the paper names, a departure from the paper's printed generator (9).
Its road velocity has a finite variance, so every figure, the dynamic tire load with its
``c_t dz_r`` term included, converges in the road step (``docs/convergence.md``); under
(9) the road velocity is white and the tire load grows as ``1 / sqrt(dt)``."""

DEFAULT_ROAD_DT = 0.005
"""Road step (s) of :data:`DEFAULT_ROAD_METHOD`: halving it (and the plant step) moves no
Table 5 figure by more than 0.5 % (``docs/convergence.md``)."""

PAPER_ROAD_METHOD = "filtered-noise"
"""The paper's reading of its road: the filtered white noise (9), kept as an option
(``--road-method filtered-noise``)."""

PAPER_ROAD_DT = 0.01
"""The paper's road step (s), its 10 ms sampling of (9)."""
# Harmonic spacing of the spectral method: at least this many harmonics per
# lower band edge, so that even a short record carries the low band (8).
_HARMONICS_PER_LOW_EDGE = 16
_MAX_FFT_LENGTH = 2**23
# Relative slack when a duration is compared with a grid (float rounding of k*dt).

_number = functools.partial(check_number, error=RoadError)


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


@functools.lru_cache(maxsize=16)
def _harmonic_grid(n_fft: int, dx: float, lo: float, hi: float, roughness: float
                   ) -> tuple[slice, np.ndarray, dict[str, Any]]:
    """The harmonics of the band on an ``n_fft`` grid of step ``dx`` (m), built once.

    Returns the rfft bins they occupy (consecutive: the grid is increasing), their
    amplitudes scaled for :func:`numpy.fft.irfft` (read-only) and the metadata of the
    band used. The key is every number the grid depends on, so another grid cannot
    reuse it; the seeds of a study share it.
    """
    dn = 1.0 / (n_fft * dx)
    k = np.arange(n_fft // 2 + 1)
    n_k = k * dn
    inside = (n_k >= lo) & (n_k <= hi) & (k > 0) & (k < n_fft // 2)
    bins = np.flatnonzero(inside)
    amp = np.sqrt(2.0 * iso8608_psd(n_k[inside], roughness) * dn)
    # irfft(X)[j] = (2/M) sum_k Re(X_k e^{2 pi i k j / M}) for interior k.
    scale = 0.5 * n_fft * amp
    scale.setflags(write=False)
    used = n_k[inside]
    info = {
        "band_used_1_m": [float(used[0]), float(used[-1])] if used.size else [],
        "n_harmonics": int(used.size),
        "harmonic_spacing_1_m": dn,
    }
    where = slice(int(bins[0]), int(bins[-1]) + 1) if bins.size else slice(0, 0)
    return where, scale, info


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
    where, scale, info = _harmonic_grid(n_fft, dx, lo, hi, roughness)
    phase = rng.uniform(0.0, 2.0 * math.pi, size=scale.size)
    spectrum = np.zeros(n_fft // 2 + 1, dtype=complex)
    spectrum[where] = scale * np.exp(1j * phase)
    q = np.fft.irfft(spectrum, n=n_fft)[: t.size]
    return q, dict(info, band_used_1_m=list(info["band_used_1_m"]))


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
    t = time_grid(duration, dt, "iso8608_road")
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


