"""Performance indicators: pure functions of time series.

The paper judges a suspension by the RMS of the body vertical acceleration,
the suspension dynamic deflection and the wheel dynamic load (Table 5). This
module adds peaks, the +/-110 mm travel check and the fraction of time the
tire would leave the road.

Sign convention of the dynamic tire load (7): ``F_dl = k_t (z_u - z_r) +
c_t (dz_u - dz_r)`` is positive when the tire extends, i.e. when the contact
force drops below the static load; the tire leaves the road when
``F_dl > static wheel load``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .exceptions import SimulationError

__all__ = ["rms", "peak", "suspension_metrics", "decline_ratio", "METRIC_UNITS"]

METRIC_UNITS: dict[str, str] = {
    "rms_body_accel": "m/s^2",
    "rms_suspension_deflection": "m",
    "rms_dynamic_tire_load": "N",
    "peak_body_accel": "m/s^2",
    "peak_suspension_deflection": "m",
    "peak_dynamic_tire_load": "N",
    "max_travel": "m",
    "travel_ok": "-",
    "tire_lift_off_fraction": "-",
    "max_actuator_force": "N",
    "min_actuator_force": "N",
    "actuator_saturation_fraction": "-",
    "actuator_saturation_time": "s",
    "bump_stop_engaged_fraction": "-",
    "peak_bump_stop_force": "N",
    "peak_end_stop_force": "N",
    # ISO 2631-1 comfort of the body acceleration (Wk), see suspension_ocp.comfort
    "rms_weighted_body_accel": "m/s^2",
    "vdv_body_accel": "m/s^1.75",
    "mtvv_body_accel": "m/s^2",
    "crest_factor_body_accel": "-",
    "comfort_note": "text",
}
"""Unit of every metric key, for tables and JSON consumers."""


def _series(name: str, x: Any) -> np.ndarray:
    arr = np.asarray(x, dtype=float).ravel()
    if arr.size == 0:
        raise SimulationError(f"{name} is empty; a metric needs at least one sample")
    if not np.all(np.isfinite(arr)):
        raise SimulationError(f"{name} contains NaN or inf")
    return arr


def rms(x: Any) -> float:
    """Root mean square of a uniformly sampled series, ``sqrt(mean(x^2))``.

    Parameters
    ----------
    x : array_like
        Samples on a uniform time grid, in any unit (flattened); at least one,
        all finite.

    Returns
    -------
    float
        The RMS, in the unit of ``x``.

    Raises
    ------
    SimulationError
        If ``x`` is empty or holds NaN or inf.
    """
    return _rms(_series("series", x))


def _rms(arr: np.ndarray) -> float:
    return float(np.sqrt(np.mean(arr * arr)))


def _peak(arr: np.ndarray) -> float:
    return float(np.max(np.abs(arr)))


def peak(x: Any) -> float:
    """Largest absolute value of a series.

    Parameters
    ----------
    x : array_like
        Samples in any unit (flattened); at least one, all finite.

    Returns
    -------
    float
        ``max |x|``, in the unit of ``x``.

    Raises
    ------
    SimulationError
        If ``x`` is empty or holds NaN or inf.
    """
    return _peak(_series("series", x))


def suspension_metrics(
    *,
    body_accel: Any,
    suspension_deflection: Any,
    dynamic_tire_load: Any,
    travel_limit: float,
    static_wheel_load: float,
    actuator_force: Any | None = None,
    saturated: Any | None = None,
    dt: float | None = None,
    bump_stop_force: Any | None = None,
    end_stop_force: Any | None = None,
) -> dict[str, float | bool]:
    """The paper's indicators and the limit checks, from uniformly sampled series.

    Parameters
    ----------
    body_accel : array_like
        Body vertical acceleration ddz_s (m/s^2).
    suspension_deflection : array_like
        z_s - z_u (m).
    dynamic_tire_load : array_like
        F_dl of equation (7) (N), positive in tire extension.
    travel_limit : float
        Allowed travel either way (m), e.g. 0.110.
    static_wheel_load : float
        (m_s + m_u) g (N).
    actuator_force : array_like, optional
        Total actuator force (N) for ``max/min_actuator_force``.
    saturated : array_like, optional
        0/1 flags of actuator saturation per sample.
    dt : float, optional
        Sample step (s); with ``saturated`` it gives ``actuator_saturation_time``.
    bump_stop_force : array_like, optional
        Force of the bump stops (N) for ``peak_bump_stop_force``.
    end_stop_force : array_like, optional
        Contact force of a cylinder's end caps (N) for ``peak_end_stop_force``.

    Returns
    -------
    dict
        Keys of :data:`METRIC_UNITS` (the actuator and stop-force keys only when
        given). ``bump_stop_engaged_fraction`` is the fraction of samples with
        ``|deflection| > travel_limit``, where the bump stops (whose clearance is
        the travel limit) are engaged.
    """
    acc = _series("body_accel", body_accel)
    defl = _series("suspension_deflection", suspension_deflection)
    fdl = _series("dynamic_tire_load", dynamic_tire_load)
    if not (acc.size == defl.size == fdl.size):
        raise SimulationError("body_accel, suspension_deflection and dynamic_tire_load "
                              "must have the same length")
    # the series are checked above; rms and peak would check each again
    travel = np.abs(defl)  # for the peak and the bump stops' engagement
    max_travel = float(np.max(travel))
    out: dict[str, float | bool] = {
        "rms_body_accel": _rms(acc),
        "rms_suspension_deflection": _rms(defl),
        "rms_dynamic_tire_load": _rms(fdl),
        "peak_body_accel": _peak(acc),
        "peak_suspension_deflection": max_travel,
        "peak_dynamic_tire_load": _peak(fdl),
        "max_travel": max_travel,
        "travel_ok": bool(max_travel <= travel_limit),
        # >=: a unilateral tire in the air has F_dl equal to the static load exactly.
        "tire_lift_off_fraction": float(np.mean(fdl >= static_wheel_load)),
        "bump_stop_engaged_fraction": float(np.mean(travel > travel_limit)),
    }
    if actuator_force is not None:
        f = _series("actuator_force", actuator_force)
        out["max_actuator_force"] = float(np.max(f))
        out["min_actuator_force"] = float(np.min(f))
    if saturated is not None:
        flags = _series("saturated", saturated) > 0.5
        out["actuator_saturation_fraction"] = float(np.mean(flags))
        if dt is not None:
            out["actuator_saturation_time"] = float(np.sum(flags) * dt)
    if bump_stop_force is not None:
        out["peak_bump_stop_force"] = _peak(_series("bump_stop_force", bump_stop_force))
    if end_stop_force is not None:
        out["peak_end_stop_force"] = _peak(_series("end_stop_force", end_stop_force))
    return out


def decline_ratio(value: float, reference: float) -> float:
    """Reduction of ``value`` against ``reference`` in percent, as in Table 5.

    ``100 (reference - value) / reference``: positive when ``value`` is smaller.

    Parameters
    ----------
    value : float
        The indicator of the design under test (e.g. an RMS of the active
        suspension), in the unit of ``reference``.
    reference : float
        The same indicator of the reference design (the passive suspension in
        Table 5); must not be 0.

    Returns
    -------
    float
        The decline ratio (%).

    Raises
    ------
    SimulationError
        If ``reference`` is 0.
    """
    if reference == 0:
        raise SimulationError("decline ratio undefined: the reference value is 0")
    return 100.0 * (reference - value) / reference
