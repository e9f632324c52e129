"""ISO 2631-1:1997 frequency weightings Wk and Wd, analog and discrete.

Each weighting is the product of four analog sections (Annex A, Table A.2):

* band limiting: a second-order Butterworth high-pass at ``f1`` and low-pass
  at ``f2`` (Q = 1/sqrt(2)), ``Hh = s^2 / (s^2 + w1 s / Q1 + w1^2)`` and
  ``Hl = w2^2 / (s^2 + w2 s / Q2 + w2^2)``;
* the acceleration-velocity transition
  ``Ht = (1 + s / w3) / (1 + s / (Q4 w4) + s^2 / w4^2)``;
* the upward step
  ``Hs = (1 + s / (Q5 w5) + s^2 / w5^2) / (1 + s / (Q6 w6) + s^2 / w6^2) (w5 / w6)^2``,

with ``w_i = 2 pi f_i``; an infinite frequency removes its term (``Wd`` has no
upward step). :func:`weighting_transfer_function` gives the exact analog
filter, :func:`weighting_response` its frequency response, and
:func:`discrete_weighting` a discrete filter for a series sampled at ``dt``
that is checked against the analog one before it is returned.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy import signal

from ..exceptions import ParameterError, SimulationError
from ..validation import check_number

__all__ = [
    "WeightingParameters",
    "WK",
    "WD",
    "WEIGHTINGS",
    "weighting_parameters",
    "weighting_sections",
    "weighting_transfer_function",
    "weighting_response",
    "DiscreteWeighting",
    "discrete_weighting",
    "weighted_acceleration",
    "EVALUATION_BAND",
    "DISCRETE_TOLERANCE",
    "MAX_STEP",
    "MIN_STEP",
]

EVALUATION_BAND = (0.5, 80.0)
"""The band the standard tabulates and in which the weighting applies (Hz): Table 3."""

DISCRETE_TOLERANCE = 0.01
"""Largest ``|H_discrete / H_analog - 1|`` accepted over :data:`EVALUATION_BAND` (-).

1 % of the complex response, so at most 0.086 dB in magnitude and 0.57 deg in
phase: the same 1 % the tests demand of the analog filter against Table 3.
"""

MAX_STEP = 3.0e-3
"""Largest sample step (s) :func:`discrete_weighting` accepts.

Measured: at 3 ms the discrete Wk misses the analog one by 0.65 % over
0.5-80 Hz (Wd 0.50 %); at 3.5 ms Wk misses by 1.2 %. The band runs to 80 Hz
and is limited at 100 Hz, close to the 167 Hz Nyquist frequency of 3 ms.
"""

MIN_STEP = 1.0e-5
"""Smallest sample step (s) :func:`discrete_weighting` accepts.

Below it the 0.4 Hz high-pass has poles within 3e-5 of z = 1 and its
second-order sections lose the digits that hold them apart: at 10 us Wd is
0.11 % off, at 3 us 5 %. A finer record is to be decimated first.
"""

# Frequency grids (Hz): the fit of the discrete filter reaches a little past
# the band on both sides, so the filter stays right just outside it too.
_FIT_BAND = (0.1, 100.0)
_FIT_POINTS = 400
_CHECK_POINTS = 1000


@dataclasses.dataclass(frozen=True)
class WeightingParameters:
    """Parameters of one ISO 2631-1 frequency weighting (Annex A, Table A.2).

    ``inf`` removes a term: ``f3 = inf`` drops the zero of the transition,
    ``f5 = f6 = inf`` the upward step. The band-limiting sections have the
    Butterworth quality factor ``Q1 = Q2 = 1/sqrt(2)``.

    Attributes
    ----------
    name : str
        The standard's symbol, e.g. ``"Wk"``.
    f1 : float
        Corner of the band-limiting high-pass (Hz).
    f2 : float
        Corner of the band-limiting low-pass (Hz).
    f3 : float
        Zero of the acceleration-velocity transition (Hz), or inf.
    f4 : float
        Pole pair of the acceleration-velocity transition (Hz).
    q4 : float
        Quality factor of the transition's pole pair (-).
    f5 : float
        Zero pair of the upward step (Hz), or inf.
    q5 : float
        Quality factor of the upward step's zero pair (-).
    f6 : float
        Pole pair of the upward step (Hz), or inf.
    q6 : float
        Quality factor of the upward step's pole pair (-).
    axis : str
        What the weighting is for, in the standard's words.
    """

    name: str
    f1: float
    f2: float
    f3: float
    f4: float
    q4: float
    f5: float
    q5: float
    f6: float
    q6: float
    axis: str = ""

    def __post_init__(self) -> None:
        fix = "see ISO 2631-1 Table A.2"
        for field in ("f1", "f2", "f4", "q4", "q5", "q6"):
            check_number(f"{self.name}.{field}", getattr(self, field), minimum=0.0,
                         fix=fix, error=ParameterError)
        for field in ("f3", "f5", "f6"):
            value = getattr(self, field)
            if not (isinstance(value, (int, float)) and value > 0 and not math.isnan(value)):
                raise ParameterError(f"{self.name}.{field} must be > 0 Hz or inf; got "
                                     f"{value!r}; {fix}")
        if math.isinf(self.f5) != math.isinf(self.f6):
            raise ParameterError(f"{self.name}: f5 and f6 must both be finite (an upward "
                                 f"step) or both inf (none); got f5 = {self.f5}, "
                                 f"f6 = {self.f6}")
        if not self.f1 < self.f2:
            raise ParameterError(f"{self.name}: the band needs f1 < f2; got f1 = {self.f1} "
                                 f"Hz, f2 = {self.f2} Hz")


WK = WeightingParameters(
    "Wk", f1=0.4, f2=100.0, f3=12.5, f4=12.5, q4=0.63, f5=2.37, q5=0.91, f6=3.35, q6=0.91,
    axis="vertical (z), seated, standing and recumbent (except the head): comfort and health",
)
"""Wk of ISO 2631-1:1997 Table A.2 (the values ISO 8041-1 Table 3 repeats)."""

WD = WeightingParameters(
    "Wd", f1=0.4, f2=100.0, f3=2.0, f4=2.0, q4=0.63, f5=math.inf, q5=1.0, f6=math.inf,
    q6=1.0, axis="horizontal (x, y), seated, standing and recumbent",
)
"""Wd of ISO 2631-1:1997 Table A.2 (no upward step)."""

WEIGHTINGS: Mapping[str, WeightingParameters] = {"Wk": WK, "Wd": WD}
"""The weightings provided, by the standard's symbol."""

_Q_BUTTERWORTH = 1.0 / math.sqrt(2.0)


def weighting_parameters(weighting: str | WeightingParameters) -> WeightingParameters:
    """The parameters of a weighting given by symbol or as parameters.

    Parameters
    ----------
    weighting : str or WeightingParameters
        ``"Wk"`` or ``"Wd"`` (see :data:`WEIGHTINGS`), or parameters.

    Returns
    -------
    WeightingParameters

    Raises
    ------
    ParameterError
        If the symbol is unknown.
    """
    if isinstance(weighting, WeightingParameters):
        return weighting
    try:
        return WEIGHTINGS[weighting]
    except (KeyError, TypeError):
        raise ParameterError(
            f"weighting must be one of {', '.join(WEIGHTINGS)} (ISO 2631-1: Wk vertical, "
            f"Wd horizontal); got {weighting!r}"
        ) from None


def weighting_sections(
    weighting: str | WeightingParameters = "Wk",
) -> tuple[tuple[str, np.ndarray, np.ndarray], ...]:
    """The analog sections of a weighting: ``(name, num, den)`` in powers of s.

    Coefficients are in descending powers of ``s`` (rad/s), as
    :func:`scipy.signal.freqs` takes them: band-limiting ``"high-pass"`` and
    ``"low-pass"``, the acceleration-velocity ``"transition"`` and, if the
    weighting has one, the ``"upward step"``.

    Parameters
    ----------
    weighting : str or WeightingParameters
        ``"Wk"`` (default) or ``"Wd"``, or parameters.

    Returns
    -------
    tuple of (str, ndarray, ndarray)
    """
    p = weighting_parameters(weighting)
    w1, w2, w4 = (2 * math.pi * f for f in (p.f1, p.f2, p.f4))
    sections = [
        ("high-pass", np.array([1.0, 0.0, 0.0]),
         np.array([1.0, w1 / _Q_BUTTERWORTH, w1**2])),
        ("low-pass", np.array([w2**2]), np.array([1.0, w2 / _Q_BUTTERWORTH, w2**2])),
    ]
    # (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2), numerator and denominator times w4^2
    num_t = (np.array([w4**2]) if math.isinf(p.f3)
             else np.array([w4**2 / (2 * math.pi * p.f3), w4**2]))
    sections.append(("transition", num_t, np.array([1.0, w4 / p.q4, w4**2])))
    if not math.isinf(p.f5):
        w5, w6 = 2 * math.pi * p.f5, 2 * math.pi * p.f6
        # the factor (w5/w6)^2 cancels against the w6^2/w5^2 of the monic form
        sections.append(("upward step", np.array([1.0, w5 / p.q5, w5**2]),
                         np.array([1.0, w6 / p.q6, w6**2])))
    return tuple(sections)


def weighting_transfer_function(
    weighting: str | WeightingParameters = "Wk",
) -> tuple[np.ndarray, np.ndarray]:
    """The exact analog weighting ``H(s) = num(s) / den(s)`` (Annex A).

    Parameters
    ----------
    weighting : str or WeightingParameters
        ``"Wk"`` (default) or ``"Wd"``, or parameters.

    Returns
    -------
    num, den : ndarray
        Coefficients in descending powers of ``s`` (rad/s); for Wk the
        numerator has degree 5 and the denominator degree 8. For numerical
        work prefer :func:`weighting_sections` (the product has a wide range of
        coefficient magnitudes).
    """
    num, den = np.array([1.0]), np.array([1.0])
    for _, b, a in weighting_sections(weighting):
        num, den = np.polymul(num, b), np.polymul(den, a)
    return num, den


def weighting_response(frequency: Any, weighting: str | WeightingParameters = "Wk"
                       ) -> np.ndarray:
    """Complex frequency response ``H(j 2 pi f)`` of the analog weighting.

    ``abs()`` of it is the weighting factor ISO 2631-1 Table 3 tabulates (times
    1000 there).

    Parameters
    ----------
    frequency : array_like
        Frequencies (Hz), >= 0.
    weighting : str or WeightingParameters
        ``"Wk"`` (default) or ``"Wd"``, or parameters.

    Returns
    -------
    ndarray of complex
        The response, shaped like ``frequency``.

    Raises
    ------
    ParameterError
        If a frequency is negative or not finite.
    """
    f = np.asarray(frequency, dtype=float)
    if not np.all(np.isfinite(f)) or np.any(f < 0):
        raise ParameterError(f"frequency must be finite and >= 0 Hz; got {frequency!r}")
    w = 2 * math.pi * f.ravel()
    h = np.ones(w.shape, dtype=complex)
    for _, b, a in weighting_sections(weighting):
        h *= signal.freqs(b, a, w)[1]
    return h.reshape(f.shape)


@dataclasses.dataclass(frozen=True)
class DiscreteWeighting:
    """A weighting as a discrete filter for series sampled at ``dt``.

    Built by :func:`discrete_weighting`, which checked it against the analog
    weighting before returning it.

    Attributes
    ----------
    weighting : WeightingParameters
        The weighting it realises.
    dt : float
        Sample step (s).
    sos : ndarray, shape (n, 6)
        Second-order sections for :func:`scipy.signal.sosfilt`.
    max_error : float
        ``max |H_discrete / H_analog - 1|`` over :data:`EVALUATION_BAND` (-).
    """

    weighting: WeightingParameters
    dt: float
    sos: np.ndarray
    max_error: float

    def filter(self, x: Any) -> np.ndarray:
        """The weighted series of ``x``, the filter starting at rest.

        A record that does not start from rest (a measured one cut from a
        longer run) carries a start-up transient of a few seconds (the 0.4 Hz
        high-pass decays as exp(-1.8 t)); a simulation from the equilibrium
        has none.

        Parameters
        ----------
        x : array_like
            Acceleration samples on a uniform grid of step :attr:`dt` (m/s^2).

        Returns
        -------
        ndarray
            The frequency-weighted acceleration ``a_w(t)`` (m/s^2).
        """
        arr = np.asarray(x, dtype=float)
        if arr.ndim != 1 or not np.all(np.isfinite(arr)):
            raise SimulationError(f"x must be a finite 1-D series; got shape {arr.shape}"
                                  f"{'' if np.all(np.isfinite(arr)) else ' with NaN or inf'}")
        return signal.sosfilt(np.array(self.sos), arr)  # sosfilt wants a writable copy

    def response(self, frequency: Any) -> np.ndarray:
        """Complex frequency response of the discrete filter.

        Parameters
        ----------
        frequency : array_like
            Frequencies (Hz), below the Nyquist frequency ``1 / (2 dt)``.

        Returns
        -------
        ndarray of complex
        """
        f = np.asarray(frequency, dtype=float)
        return signal.sosfreqz(self.sos, worN=f.ravel(), fs=1.0 / self.dt)[1].reshape(f.shape)


def _section_zpk(b: np.ndarray, a: np.ndarray, dt: float, f_fit: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, float]:
    """Zeros, poles and gain in z of one analog section (``b/a`` in s).

    Poles by the matched z-transform, ``z = exp(p dt)``: exact for every step.
    Zeros at ``s = 0`` map to ``z = 1`` exactly (a high-pass stays blind to a
    constant). The other numerator coefficients minimise the relative complex
    error of the response on ``f_fit``, a linear least-squares problem once the
    poles are fixed. Unlike the bilinear transform (which warps the frequency
    axis: 1.4 % off at 80 Hz with a 1 ms step, prewarped) this keeps the
    response right close to the Nyquist frequency.
    """
    poles = np.exp(np.roots(a) * dt)
    den = np.real(np.poly(poles))
    n_dc = len(b) - len(np.trim_zeros(b, "b"))
    zinv = np.exp(-2j * math.pi * f_fit * dt)
    target = signal.freqs(b, a, 2 * math.pi * f_fit)[1] * np.polyval(den[::-1], zinv)
    # Numerator in powers of (1 - z^-1), about j w dt at low frequency: unlike
    # powers of z^-1 these columns stay distinct at fine steps.
    d = 1 - zinv
    cols = np.stack([d**n_dc * d**k for k in range(len(den) - n_dc)], axis=1) / target[:, None]
    scale = np.linalg.norm(cols, axis=0)
    coef = np.linalg.lstsq(np.vstack([cols.real, cols.imag]) / scale,
                           np.concatenate([np.ones(f_fit.size), np.zeros(f_fit.size)]),
                           rcond=None)[0] / scale
    # rest = sum c_k (1 - w)^k, w = z^-1, in ascending powers of w; read in
    # descending powers of z, the same coefficients give its zeros in z.
    rest = np.zeros(coef.size)
    for k, c in enumerate(coef):
        rest[: k + 1] += c * np.poly(np.ones(k))
    lead = rest[np.flatnonzero(rest)[0]]
    return np.concatenate([np.ones(n_dc), np.roots(rest)]), poles, float(lead)


@functools.lru_cache(maxsize=32)
def _design(p: WeightingParameters, dt: float) -> DiscreteWeighting:
    sections = weighting_sections(p)
    f_fit = np.geomspace(_FIT_BAND[0], min(_FIT_BAND[1], 0.4 / dt), _FIT_POINTS)
    # The low-pass and the transition are fitted as one fourth-order section: both
    # roll off towards the Nyquist frequency, and their five numerator
    # coefficients together absorb what one biquad each cannot.
    groups = [sections[0][1:], (np.polymul(sections[1][1], sections[2][1]),
                                np.polymul(sections[1][2], sections[2][2]))]
    groups += [s[1:] for s in sections[3:]]
    zeros, poles, gain = [], [], 1.0
    for b, a in groups:
        z, q, k = _section_zpk(b, a, dt, f_fit)
        zeros.append(z)
        poles.append(q)
        gain *= k
    sos = signal.zpk2sos(np.concatenate(zeros), np.concatenate(poles), gain)
    f_check = np.geomspace(*EVALUATION_BAND, _CHECK_POINTS)
    h_d = signal.sosfreqz(sos, worN=f_check, fs=1.0 / dt)[1]
    error = float(np.max(np.abs(h_d / weighting_response(f_check, p) - 1.0)))
    sos.setflags(write=False)
    return DiscreteWeighting(weighting=p, dt=dt, sos=sos, max_error=error)


def discrete_weighting(dt: float, *, weighting: str | WeightingParameters = "Wk"
                       ) -> DiscreteWeighting:
    """The weighting as a discrete filter for a series sampled at ``dt``.

    Each section's poles map exactly (``z = exp(p dt)``); the numerators are
    fitted to the analog response from 0.1 to 100 Hz, the low-pass and the
    transition together. The result is checked over 0.5-80 Hz and refused if
    it misses the analog weighting by more than :data:`DISCRETE_TOLERANCE`.
    Measured ``max |H_d / H - 1|`` for Wk: 4.3e-6 at 0.1 ms, 1.1e-4 at
    0.5 ms, 4.3e-4 at 1 ms, 0.65 % at 3 ms (docs/comfort.md has the table).

    Parameters
    ----------
    dt : float
        Sample step (s), from :data:`MIN_STEP` (10 us) to :data:`MAX_STEP`
        (3 ms: the band runs to 80 Hz and is limited at 100 Hz).
    weighting : str or WeightingParameters
        ``"Wk"`` (default, vertical) or ``"Wd"`` (horizontal), or parameters.

    Returns
    -------
    DiscreteWeighting

    Raises
    ------
    SimulationError
        If ``dt`` is not a positive number, or outside the steps above.
    """
    dt = check_number("dt", dt, "s", error=SimulationError)
    p = weighting_parameters(weighting)
    steps = f"{MIN_STEP * 1e6:g} us <= dt <= {MAX_STEP * 1e3:g} ms"
    if dt > MAX_STEP:
        raise SimulationError(
            f"dt = {dt:g} s is too coarse for the ISO 2631-1 {p.name} weighting: its band "
            f"runs to {EVALUATION_BAND[1]:g} Hz and the Nyquist frequency is {0.5 / dt:g} Hz; "
            f"sample at {steps} (simulate(..., dt=...)) to judge comfort"
        )
    if dt < MIN_STEP:
        raise SimulationError(
            f"dt = {dt:g} s is too fine for the ISO 2631-1 {p.name} weighting's "
            f"{p.f1:g} Hz high-pass in second-order sections; decimate the record to "
            f"{steps} first"
        )
    design = _design(p, dt)
    if not design.max_error <= DISCRETE_TOLERANCE:
        raise SimulationError(
            f"at dt = {dt:g} s the discrete {p.name} filter misses the analog one by "
            f"{100 * design.max_error:.2g} % over {EVALUATION_BAND[0]:g}-"
            f"{EVALUATION_BAND[1]:g} Hz (tolerance {100 * DISCRETE_TOLERANCE:g} %); "
            "choose another step"
        )
    return design


def weighted_acceleration(accel: Any, dt: float, *,
                          weighting: str | WeightingParameters = "Wk") -> np.ndarray:
    """The frequency-weighted acceleration ``a_w(t)`` of a series sampled at ``dt``.

    Parameters
    ----------
    accel : array_like
        Acceleration (m/s^2) on a uniform grid, starting from rest (see
        :meth:`DiscreteWeighting.filter`).
    dt : float
        Sample step (s), :data:`MIN_STEP` to :data:`MAX_STEP` (10 us to 3 ms).
    weighting : str or WeightingParameters
        ``"Wk"`` (default) or ``"Wd"``.

    Returns
    -------
    ndarray
        ``a_w`` (m/s^2) on the same grid.
    """
    return discrete_weighting(dt, weighting=weighting).filter(accel)
