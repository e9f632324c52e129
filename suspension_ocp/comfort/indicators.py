"""ISO 2631-1:1997 comfort indicators of a weighted acceleration, and the comfort scale.

From the frequency-weighted acceleration ``a_w(t)`` (:mod:`.weighting`) the
standard's indicators follow (section 6): the weighted RMS ``a_w`` (eq. 1),
the running RMS over ``tau = 1 s`` (eq. 2) and its maximum, the MTVV
(eq. 4), the fourth-power vibration dose value VDV (eq. 5, m/s^1.75) and the
crest factor (6.2.1). :class:`ComfortMetrics` holds them with the ratios of
6.3.3 that say when the basic (RMS) method is not enough, and
:func:`comfort_reactions` reads ``a_w`` on the scale of Annex C.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from ..exceptions import ParameterError, SimulationError
from ..validation import check_number
from .weighting import WK, WeightingParameters, discrete_weighting, weighted_acceleration

__all__ = [
    "running_rms",
    "mtvv",
    "vibration_dose_value",
    "crest_factor",
    "ComfortMetrics",
    "weighted_comfort_metrics",
    "comfort_metrics",
    "body_comfort_metrics",
    "COMFORT_SCALE",
    "comfort_reactions",
    "RUNNING_RMS_TIME",
    "MTVV_RATIO_LIMIT",
    "VDV_RATIO_LIMIT",
    "CREST_FACTOR_LIMIT",
    "COMFORT_METRIC_KEYS",
]

RUNNING_RMS_TIME = 1.0
"""Integration time ``tau`` of the running RMS (s): ISO 2631-1 eq. (2) recommends 1 s."""

MTVV_RATIO_LIMIT = 1.5
"""ISO 2631-1 6.3.3: above ``MTVV / a_w = 1.5`` the basic method underestimates."""

VDV_RATIO_LIMIT = 1.75
"""ISO 2631-1 6.3.3: above ``VDV / (a_w T^(1/4)) = 1.75`` the basic method underestimates."""

CREST_FACTOR_LIMIT = 9.0
"""ISO 2631-1 6.2.1: the basic method is normally sufficient for crest factors up to 9."""

COMFORT_METRIC_KEYS = (
    "rms_weighted_body_accel",
    "vdv_body_accel",
    "mtvv_body_accel",
    "crest_factor_body_accel",
    "comfort_note",
)
"""The keys :func:`body_comfort_metrics` adds to a simulation's metrics."""


def _series(name: str, x: Any) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 1 or arr.size == 0:
        raise SimulationError(f"{name} must be a non-empty 1-D series; got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise SimulationError(f"{name} contains NaN or inf")
    return arr


def _duration_check(aw: np.ndarray, dt: float, tau: float) -> int:
    """Samples in one integration window; raise if the record is shorter."""
    n = int(round(tau / dt))
    if n < 1 or aw.size < n:
        raise SimulationError(
            f"the record lasts {aw.size * dt:g} s ({aw.size} samples of {dt:g} s); the running "
            f"RMS integrates over tau = {tau:g} s, so MTVV needs at least {tau:g} s of record: "
            "simulate (or window) at least that long"
        )
    return n


def running_rms(aw: Any, dt: float, *, tau: float = RUNNING_RMS_TIME) -> np.ndarray:
    """Running RMS of a weighted series, linear integration over ``tau`` (eq. 2).

    ``a_w(t0) = sqrt(1/tau integral_{t0-tau}^{t0} a_w(t)^2 dt)``, for every
    ``t0`` whose window lies inside the record: the window holds
    ``round(tau / dt)`` samples.

    Parameters
    ----------
    aw : array_like
        Frequency-weighted acceleration (m/s^2), uniform step ``dt``.
    dt : float
        Sample step (s).
    tau : float
        Integration time (s); the standard recommends 1 s.

    Returns
    -------
    ndarray
        The running RMS (m/s^2) at the window ends, ``len(aw) - n + 1`` values.

    Raises
    ------
    SimulationError
        If the record is shorter than ``tau``.
    """
    aw = _series("aw", aw)
    dt = check_number("dt", dt, "s", error=SimulationError)
    tau = check_number("tau", tau, "s", error=SimulationError)
    return _running_rms(aw * aw, _duration_check(aw, dt, tau))


def _running_rms(aw2: np.ndarray, n: int) -> np.ndarray:
    """The running RMS of a checked series from its squares ``aw2``, ``n`` samples a window."""
    csum = np.concatenate([[0.0], np.cumsum(aw2)])
    # a difference of cumulative sums can come out a few ulp below 0
    return np.sqrt(np.maximum(csum[n:] - csum[:-n], 0.0) / n)


def _max_running_rms(aw2: np.ndarray, n: int) -> float:
    """``max(_running_rms(aw2, n))``, to the bit, without the series of window values.

    ``sqrt(max(d, 0) / n)`` does not decrease with ``d``, so its largest value is
    at the largest window sum ``d``; the first window's sum is ``csum[n - 1]``.
    """
    csum = np.cumsum(aw2)
    top = float(csum[n - 1])
    if csum.size > n:
        top = max(top, float(np.max(csum[n:] - csum[:-n])))
    return float(np.sqrt(max(top, 0.0) / n))


def mtvv(aw: Any, dt: float, *, tau: float = RUNNING_RMS_TIME) -> float:
    """Maximum transient vibration value: the largest running RMS (eq. 4).

    Parameters
    ----------
    aw : array_like
        Frequency-weighted acceleration (m/s^2), uniform step ``dt``.
    dt : float
        Sample step (s).
    tau : float
        Integration time of the running RMS (s), 1 s by default.

    Returns
    -------
    float
        MTVV (m/s^2).
    """
    return float(np.max(running_rms(aw, dt, tau=tau)))


def vibration_dose_value(aw: Any, dt: float) -> float:
    """Fourth-power vibration dose value ``(integral a_w^4 dt)^(1/4)`` (eq. 5).

    Parameters
    ----------
    aw : array_like
        Frequency-weighted acceleration (m/s^2), uniform step ``dt``.
    dt : float
        Sample step (s).

    Returns
    -------
    float
        VDV (m/s^1.75), the sum of ``a_w^4 dt`` over the samples.
    """
    aw = _series("aw", aw)
    dt = check_number("dt", dt, "s", error=SimulationError)
    return _vdv(aw * aw, dt)


def _vdv(aw2: np.ndarray, dt: float) -> float:
    # (a^2)^2, not a**4: numpy's power takes pow() per sample for an exponent of 4,
    # twenty times the cost of a product (the two differ by an ulp a sample)
    return float(np.sum(aw2 * aw2) * dt) ** 0.25


def crest_factor(aw: Any) -> float:
    """Crest factor: largest ``|a_w|`` over the weighted RMS (6.2.1).

    Parameters
    ----------
    aw : array_like
        Frequency-weighted acceleration (m/s^2).

    Returns
    -------
    float
        The crest factor (-): sqrt(2) for a steady sine; 0 for a series without
        vibration (all zero), which has no peak to judge.
    """
    aw = _series("aw", aw)
    rms = float(np.sqrt(np.mean(aw**2)))
    return float(np.max(np.abs(aw))) / rms if rms > 0 else 0.0


@dataclasses.dataclass(frozen=True)
class ComfortMetrics:
    """ISO 2631-1 indicators of one weighted record.

    Attributes
    ----------
    rms : float
        Weighted RMS acceleration ``a_w`` (m/s^2), eq. (1).
    mtvv : float
        Maximum transient vibration value (m/s^2), eq. (4), ``tau`` = 1 s.
    vdv : float
        Vibration dose value (m/s^1.75), eq. (5).
    crest_factor : float
        Peak ``|a_w|`` over ``a_w`` (-); 0 for a record without vibration.
    duration : float
        Length of the record T (s).
    """

    rms: float
    mtvv: float
    vdv: float
    crest_factor: float
    duration: float

    @property
    def mtvv_ratio(self) -> float:
        """``MTVV / a_w`` (-), compared with 1.5 in 6.3.3; 0 for a record without vibration."""
        return self.mtvv / self.rms if self.rms > 0 else 0.0

    @property
    def vdv_ratio(self) -> float:
        """``VDV / (a_w T^(1/4))`` (-), compared with 1.75 in 6.3.3; 0 without vibration."""
        return self.vdv / (self.rms * self.duration**0.25) if self.rms > 0 else 0.0

    @property
    def basic_method_sufficient(self) -> bool:
        """False when a ratio of 6.3.3 or the crest factor of 6.2.1 exceeds its limit.

        The basic method (``a_w``) then underestimates shocks and transients; the
        standard asks for MTVV or VDV as well.
        """
        return (self.mtvv_ratio <= MTVV_RATIO_LIMIT and self.vdv_ratio <= VDV_RATIO_LIMIT
                and self.crest_factor <= CREST_FACTOR_LIMIT)

    def reactions(self) -> tuple[str, ...]:
        """The indicative reactions of Annex C for ``a_w`` (see :func:`comfort_reactions`)."""
        return comfort_reactions(self.rms)


def weighted_comfort_metrics(aw: Any, dt: float) -> ComfortMetrics:
    """The ISO 2631-1 indicators of an already weighted series.

    Parameters
    ----------
    aw : array_like
        Frequency-weighted acceleration (m/s^2), uniform step ``dt``, at least
        :data:`RUNNING_RMS_TIME` long.
    dt : float
        Sample step (s).

    Returns
    -------
    ComfortMetrics

    Raises
    ------
    SimulationError
        If the record is shorter than 1 s, empty or not finite.
    """
    aw = _series("aw", aw)
    dt = check_number("dt", dt, "s", error=SimulationError)
    # the series checked once and squared once for the four indicators (each public
    # function above checks its own input again)
    aw2 = aw * aw
    rms = float(np.sqrt(np.mean(aw2)))
    return ComfortMetrics(
        rms=rms,
        mtvv=_max_running_rms(aw2, _duration_check(aw, dt, RUNNING_RMS_TIME)),
        vdv=_vdv(aw2, dt),
        crest_factor=float(np.max(np.abs(aw))) / rms if rms > 0 else 0.0,
        duration=aw.size * dt,
    )


def comfort_metrics(accel: Any, dt: float, *,
                    weighting: str | WeightingParameters = "Wk") -> ComfortMetrics:
    """The ISO 2631-1 indicators of an acceleration record.

    Parameters
    ----------
    accel : array_like
        Acceleration (m/s^2) sampled at ``dt`` from rest, at least 1 s long.
    dt : float
        Sample step (s), 10 us to 3 ms (:data:`~suspension_ocp.comfort.MAX_STEP`).
    weighting : str or WeightingParameters
        ``"Wk"`` (default, vertical) or ``"Wd"`` (horizontal).

    Returns
    -------
    ComfortMetrics

    Raises
    ------
    SimulationError
        If the step is too coarse for the weighting or the record shorter than 1 s.
    """
    return weighted_comfort_metrics(weighted_acceleration(accel, dt, weighting=weighting), dt)


def body_comfort_metrics(body_accel: Any, dt: float, *, select: Any = None
                         ) -> dict[str, float | str | None]:
    """The comfort keys of a simulation's metrics (Wk on the body acceleration).

    The weighting runs over the whole series (from rest, as a simulation
    starts); ``select`` then picks the samples evaluated, so a window's
    metrics carry no start-up transient of the filter.

    A run that cannot carry the indicators says so instead of giving numbers:
    when the step is outside 10 us .. 3 ms (``MIN_STEP``, ``MAX_STEP``) or the
    (selected) record is shorter than the running RMS's 1 s, the four values
    are ``None`` and
    ``comfort_note`` gives the reason. When they are computed, the note is
    ``None``, or says which limit of 6.2.1 / 6.3.3 is exceeded (then the basic
    RMS method underestimates and MTVV and VDV are the indicators to read).

    Parameters
    ----------
    body_accel : array_like
        Body vertical acceleration ddz_s (m/s^2) on the simulation grid.
    dt : float
        Its step (s).
    select : slice or array_like of bool, optional
        Samples to evaluate (default: all).

    Returns
    -------
    dict
        ``rms_weighted_body_accel`` (m/s^2), ``vdv_body_accel`` (m/s^1.75),
        ``mtvv_body_accel`` (m/s^2), ``crest_factor_body_accel`` (-),
        ``comfort_note`` (str or None).
    """
    acc = _series("body_accel", body_accel)
    dt = check_number("dt", dt, "s", error=SimulationError)
    picked = acc[slice(None) if select is None else select]
    try:
        filt = discrete_weighting(dt, weighting=WK)
        _duration_check(picked, dt, RUNNING_RMS_TIME)
    except SimulationError as exc:
        return dict.fromkeys(COMFORT_METRIC_KEYS[:4], None) | {
            "comfort_note": f"ISO 2631-1 comfort not evaluated: {exc}"}
    # The filter is causal: weighting the record up to its last selected sample gives
    # the samples the whole record's weighting would, to the bit.
    head, select = _weighted_span(acc.size, select)
    aw = filt.filter(acc[:head])[select]
    m = weighted_comfort_metrics(aw, dt)
    exceeded = [
        f"{label} = {value:.3g} > {limit:g}"
        for label, value, limit in (
            ("MTVV/a_w", m.mtvv_ratio, MTVV_RATIO_LIMIT),
            ("VDV/(a_w T^1/4)", m.vdv_ratio, VDV_RATIO_LIMIT),
            ("crest factor", m.crest_factor, CREST_FACTOR_LIMIT),
        )
        if value > limit
    ]
    note = None
    if exceeded:
        note = ("ISO 2631-1 basic method insufficient (" + ", ".join(exceeded)
                + "): judge by MTVV and VDV")
    return {
        "rms_weighted_body_accel": m.rms,
        "vdv_body_accel": m.vdv,
        "mtvv_body_accel": m.mtvv,
        "crest_factor_body_accel": m.crest_factor,
        "comfort_note": note,
    }


def _weighted_span(size: int, select: Any) -> tuple[int, Any]:
    """``(head, select)``: the samples ``[:head]`` to weight and what to pick of them."""
    if select is None:
        return size, slice(None)
    if isinstance(select, slice):
        start, stop, step = select.indices(size)
        return (stop, slice(start, stop, step)) if step > 0 and stop > start else (size, select)
    mask = np.asarray(select)
    if mask.dtype == bool and mask.shape == (size,):
        head = int(np.flatnonzero(mask)[-1]) + 1  # the duration check saw a sample
        return head, mask[:head]
    return size, select


COMFORT_SCALE: tuple[tuple[float, float, str], ...] = (
    (0.0, 0.315, "not uncomfortable"),
    (0.315, 0.63, "a little uncomfortable"),
    (0.5, 1.0, "fairly uncomfortable"),
    (0.8, 1.6, "uncomfortable"),
    (1.25, 2.5, "very uncomfortable"),
    (2.0, math.inf, "extremely uncomfortable"),
)
"""ISO 2631-1 Annex C.2.3: ``(low, high, reaction)`` in m/s^2, overlapping as printed.

"Less than 0.315" is ``a < 0.315``, "greater than 2" is ``a > 2``; the ranges
in between include both ends.
"""


def comfort_reactions(a_w: float) -> tuple[str, ...]:
    """The likely reactions of Annex C to a weighted acceleration.

    The ranges overlap as the standard prints them (the reaction depends on
    many factors), so one value may have two labels: ``0.55 m/s^2`` is "a
    little uncomfortable" and "fairly uncomfortable".

    Parameters
    ----------
    a_w : float
        Frequency-weighted RMS acceleration (m/s^2), or the vibration total
        value of several axes, >= 0.

    Returns
    -------
    tuple of str
        The labels of :data:`COMFORT_SCALE` whose range holds ``a_w``, mildest first.
    """
    a = check_number("a_w", a_w, "m/s^2", strict=False, error=ParameterError)
    first_low, first_high, first_label = COMFORT_SCALE[0]
    last_low, _, last_label = COMFORT_SCALE[-1]
    labels = [first_label] if a < first_high else []
    labels += [label for low, high, label in COMFORT_SCALE[1:-1] if low <= a <= high]
    if a > last_low:
        labels.append(last_label)
    return tuple(labels)
