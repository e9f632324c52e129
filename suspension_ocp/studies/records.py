"""One Monte Carlo record's indicators: Table 5's RMS values, peaks, comfort, power.

:func:`record_indicators` reads them off a simulation, after an optional
run-in (the start of the record left out: a record starts at rest, and the
lightly damped body takes a few of its periods to reach its stationary
variance).
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from ..exceptions import SimulationError
from ..road import iso8608_road

__all__ = ["TABLE_INDICATORS", "RECORD_INDICATORS", "hydraulic_power", "record_indicators",
           "record_road"]

TABLE_INDICATORS = ("rms_body_accel", "rms_suspension_deflection", "rms_dynamic_tire_load")
"""The three indicators of Table 5."""

RECORD_INDICATORS: dict[str, str] = {
    "rms_body_accel": "m/s^2",
    "rms_suspension_deflection": "m",
    "rms_dynamic_tire_load": "N",
    "peak_body_accel": "m/s^2",
    "peak_suspension_deflection": "m",
    "peak_dynamic_tire_load": "N",
    "rms_weighted_body_accel": "m/s^2",
    "vdv_body_accel": "m/s^1.75",
    "rms_actuator_force": "N",
    "peak_actuator_force": "N",
    "hydraulic_power": "W",
}
"""What each record gives (unit): Table 5's RMS values, the peaks (max abs), the
ISO 2631-1 frequency-weighted RMS (W_k) and vibration dose value of the body
acceleration, the actuator force (the increment on the masses) and the mean
hydraulic power drawn from the supply (:func:`hydraulic_power`)."""


def hydraulic_power(result: Any, actuator: Any, *, keep: Any = None) -> float:
    """Mean hydraulic power drawn from the supply, ``p_s`` times the supply flow (W).

    The supply flow is the valve's flow from the pressure port: into chamber 1
    through the land the spool opens when extending, into chamber 2 when
    retracting, with the orifice law and the underlap of (11)-(12)
    (:mod:`~suspension_ocp.models.hydraulic.chamber`), evaluated on the
    recorded spool position and chamber pressures. A pressure-compensated pump
    delivers exactly that flow at ``p_s``; relief flows are not counted.

    Parameters
    ----------
    result : SimulationResult
        A run on the hydraulic quarter car (it records the spool and pressures).
    actuator : ActuatorParams
        The run's actuator.
    keep : array_like of bool or slice, optional
        The samples averaged (default all).

    Returns
    -------
    float
    """
    rows = slice(None) if keep is None else keep
    # the flow is evaluated sample by sample, so on the kept samples alone
    x, p1, p2 = (np.asarray(result.signal(name), dtype=float)[rows] for name in _POWER_SIGNALS)
    return _supply_power(np.ascontiguousarray(x), p1, p2, actuator)


_POWER_SIGNALS = ("spool_position", "chamber_pressure_1", "chamber_pressure_2")


def _supply_power(x: np.ndarray, p1: np.ndarray, p2: np.ndarray, a: Any) -> float:
    """:func:`hydraulic_power` of the spool position and chamber pressures given."""
    ps, dpt = a.supply_pressure, a.orifice_transition_pressure
    extend, retract = _ramps(x, a.spool_underlap)
    extend *= _signed_sqrt(ps - p1, dpt)
    retract *= _signed_sqrt(ps - p2, dpt)
    extend += retract
    extend *= a.valve_flow_constant  # q = K (ramp(x) f(p_s - p_1) + ramp(-x) f(p_s - p_2))
    return float(ps * np.mean(extend))


# The model's C2 blends (models/hydraulic/smoothing.py) on numpy arrays, the same
# expressions: evaluated through CasADi DMs they cost 28 ms a 10 s record, a third of
# the Monte Carlo's time; tests/test_monte_carlo.py checks them against the model's.
# In place where an operand is not needed again: the same operations in the same
# order (a product or sum with its operands swapped is the same number), fewer
# temporaries.
def _ramps(x: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray]:
    """The underlap blends ``ramp(x)`` and ``ramp(-x)`` of both lands, to the bit.

    They share their polynomial: ``s = -x / w`` is ``-(x / w)`` exactly, so ``s^2``
    and the even part are the same, and ``0.5 (-x) = -(0.5 x)``.
    """
    if width <= 0.0:
        return np.fmax(x, 0.0), np.fmax(-x, 0.0)
    s2 = x / width
    s2 *= s2  # products, not powers: numpy's pow per sample costs ten products
    quartic = s2 * s2
    quartic *= 1.0 / 16.0
    even = np.multiply(s2, 3.0 / 8.0, out=s2)
    even += 3.0 / 16.0
    even -= quartic
    even *= width  # w (3/16 + 3/8 s^2 - 1/16 s^4)
    half = 0.5 * x
    opened, shut = x >= width, x <= -width
    extend = half + even  # inside the underlap
    np.copyto(extend, x, where=opened)
    np.multiply(x, 0.0, out=extend, where=shut)  # +-0, the sign the product gives
    retract = np.subtract(even, half, out=even)
    np.negative(x, out=retract, where=shut)
    np.multiply(x, -0.0, out=retract, where=opened)  # 0 (-x)
    return extend, retract


def _signed_sqrt(dp: np.ndarray, transition: float) -> np.ndarray:
    """``sign(dp) sqrt(|dp|)``, the odd polynomial blend where ``|dp| < transition``."""
    magnitude = np.fabs(dp)
    core = np.flatnonzero(magnitude < transition)  # the laminar core, a few samples
    inner = None
    if core.size:
        s = dp[core] / transition
        s2 = s * s
        inner = math.sqrt(transition) * (45.0 * s - 18.0 * (s2 * s)
                                         + 5.0 * (s2 * s2 * s)) / 32.0
    out = np.fmax(magnitude, transition, out=magnitude)
    np.sqrt(out, out=out)
    out *= np.sign(dp)
    if inner is not None:
        out[core] = inner
    return out


def record_indicators(result: Any, actuator: Any = None, *, discard: float = 0.0
                      ) -> dict[str, float]:
    """The :data:`RECORD_INDICATORS` of one run.

    Parameters
    ----------
    result : SimulationResult
        The run.
    actuator : ActuatorParams, optional
        The hydraulic actuator of the run, for :func:`hydraulic_power`; None
        for the passive car (power 0) and the ideal-force car (power ``nan``).
    discard : float
        Leading time left out of every value (s), >= 0 (the run-in); 0, the
        paper's whole record, by default. The ISO 2631 values weight the whole
        run and evaluate the kept window
        (:meth:`~suspension_ocp.sim.result.SimulationResult.compute_metrics`).

    Returns
    -------
    dict
    """
    t = result.time
    if not (isinstance(discard, (int, float)) and not isinstance(discard, bool)
            and 0.0 <= discard < t[-1]):
        raise SimulationError(f"discard must be >= 0 s and shorter than the record "
                              f"({t[-1]:g} s); got {discard!r}")
    keep = t >= discard - 1e-12
    out: dict[str, float] = {}
    if discard == 0:
        m = result.metrics
        computed: tuple[str, ...] = ("actuator_force", "body_accel", "suspension_deflection",
                                     "dynamic_tire_load")
    else:
        window = (float(discard), float(t[-1]) + 1.0)
        m = result.compute_metrics(window=window)
        computed = ("actuator_force",)
        if np.array_equal(keep, (t >= window[0]) & (t < window[1])):
            # the metrics' window holds the kept samples: their RMS and peak values are
            # the same expressions on the same samples (tests/test_monte_carlo.py)
            for key in ("body_accel", "suspension_deflection", "dynamic_tire_load"):
                out[f"rms_{key}"], out[f"peak_{key}"] = m[f"rms_{key}"], m[f"peak_{key}"]
        else:  # a sample within 1e-12 s before the run-in's end: kept here, not there
            computed += ("body_accel", "suspension_deflection", "dynamic_tire_load")
    hydraulic = result.has_signal("spool_position") and actuator is not None
    power = _POWER_SIGNALS if hydraulic else ()
    # the series copied together, one pass over the record (SimulationResult.signals)
    if discard > 0 or keep.all():
        cols = result.signals(computed + power, keep)
    else:  # samples before 0 s: left out of the indicators, not of the power
        cols = result.signals(computed, keep) | result.signals(power)
    for key in computed:
        x = cols[key]
        out[f"rms_{key}"] = float(np.sqrt(np.mean(x * x)))
        out[f"peak_{key}"] = float(np.max(np.abs(x)))
    aw, vdv = m.get("rms_weighted_body_accel"), m.get("vdv_body_accel")
    out["rms_weighted_body_accel"] = math.nan if aw is None else float(aw)
    out["vdv_body_accel"] = math.nan if vdv is None else float(vdv)
    if hydraulic:
        out["hydraulic_power"] = _supply_power(*(cols[n] for n in _POWER_SIGNALS), actuator)
    else:
        out["hydraulic_power"] = 0.0 if np.all(cols["actuator_force"] == 0) else math.nan
    return {k: out[k] for k in RECORD_INDICATORS}


@functools.lru_cache(maxsize=512)
def record_road(road_class: str, speed: float, duration: float, dt: float, seed: int,
                method: str) -> Any:
    """The random road of one Monte Carlo record, generated once per process.

    Every row of a table runs on the same seeds, so a worker meets each road
    several times; the profile is immutable (read-only arrays) and the studies
    do not change its metadata.

    Parameters
    ----------
    road_class : str
        ISO 8608 class.
    speed : float
        Vehicle speed (m/s).
    duration : float
        Record length (s), the run-in included.
    dt : float
        Road step (s).
    seed : int
        Road seed.
    method : str
        ``"spectral"`` or ``"filtered-noise"``.

    Returns
    -------
    RoadProfile
        :func:`~suspension_ocp.road.iso8608_road` of these arguments.
    """
    return iso8608_road(road_class, speed=speed, duration=duration, dt=dt, seed=seed,
                        method=method)
