"""One Monte Carlo record's indicators: Table 5's RMS values, peaks, comfort, power.

:func:`record_indicators` reads them off a simulation, after an optional
run-in (the start of the record left out: a record starts at rest, and the
lightly damped body takes a few of its periods to reach its stationary
variance).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..exceptions import SimulationError

__all__ = ["TABLE_INDICATORS", "RECORD_INDICATORS", "hydraulic_power", "record_indicators"]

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
    a = actuator
    x = np.asarray(result.signal("spool_position"), dtype=float)
    p1 = np.asarray(result.signal("chamber_pressure_1"), dtype=float)
    p2 = np.asarray(result.signal("chamber_pressure_2"), dtype=float)
    ps, dpt = a.supply_pressure, a.orifice_transition_pressure
    w = a.spool_underlap
    q = a.valve_flow_constant * (_ramp(x, w) * _signed_sqrt(ps - p1, dpt)
                                 + _ramp(-x, w) * _signed_sqrt(ps - p2, dpt))
    return float(ps * np.mean(q if keep is None else q[keep]))


# The model's C2 blends (models/hydraulic/smoothing.py) on numpy arrays, the same
# expressions: evaluated through CasADi DMs they cost 28 ms a 10 s record, a third of
# the Monte Carlo's time; tests/test_monte_carlo.py checks them against the model's.
def _ramp(x: np.ndarray, width: float) -> np.ndarray:
    if width <= 0.0:
        return np.fmax(x, 0.0)
    s = x / width
    s2 = s * s  # products, not powers: numpy's pow per sample costs ten products
    inner = 0.5 * x + width * (3.0 / 16.0 + 3.0 / 8.0 * s2 - 1.0 / 16.0 * (s2 * s2))
    return np.where(x >= width, x, np.where(x <= -width, 0.0 * x, inner))


def _signed_sqrt(dp: np.ndarray, transition: float) -> np.ndarray:
    root_t = math.sqrt(transition)
    s = dp / transition
    s2 = s * s
    inner = root_t * (45.0 * s - 18.0 * (s2 * s) + 5.0 * (s2 * s2 * s)) / 32.0
    outer = np.sign(dp) * np.sqrt(np.fmax(np.fabs(dp), transition))
    return np.where(np.fabs(dp) >= transition, outer, inner)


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
    if not (isinstance(discard, (int, float)) and not isinstance(discard, bool)
            and 0.0 <= discard < result.time[-1]):
        raise SimulationError(f"discard must be >= 0 s and shorter than the record "
                              f"({result.time[-1]:g} s); got {discard!r}")
    keep = result.time >= discard - 1e-12
    m = result.metrics if discard == 0 else result.compute_metrics(
        window=(float(discard), float(result.time[-1]) + 1.0))

    def series(name: str) -> np.ndarray:
        return np.asarray(result.signal(name), dtype=float)[keep]

    out: dict[str, float] = {}
    for key in ("body_accel", "suspension_deflection", "dynamic_tire_load",
                "actuator_force"):
        x = series(key)
        out[f"rms_{key}"] = float(np.sqrt(np.mean(x * x)))
        out[f"peak_{key}"] = float(np.max(np.abs(x)))
    aw, vdv = m.get("rms_weighted_body_accel"), m.get("vdv_body_accel")
    out["rms_weighted_body_accel"] = math.nan if aw is None else float(aw)
    out["vdv_body_accel"] = math.nan if vdv is None else float(vdv)
    if result.has_signal("spool_position") and actuator is not None:
        keep_all = keep if discard > 0 else slice(None)
        out["hydraulic_power"] = hydraulic_power(result, actuator, keep=keep_all)
    else:
        out["hydraulic_power"] = 0.0 if np.all(series("actuator_force") == 0) else math.nan
    return {k: out[k] for k in RECORD_INDICATORS}
