"""A fair comparison: designs at equal force, and the acceleration-force front.

A controller that uses more force can always ride softer; comparing two
designs at different force budgets says more about the budgets than about the
designs. This module gives the two tools of ``docs/fairness.md``:

- :func:`acceleration_force_front`: the stationary front of RMS body
  acceleration against RMS actuator force over *all* state feedbacks of the
  ideal-force quarter car. With the full state measured and a white road
  velocity, the state feedback minimising ``E[a^2] + E[u^2] / lambda`` is the
  LQR weighting the acceleration alone with control weight ``1 / lambda``
  (the H2 problem's solution; paper (31) with ``q1 = q2 = q4 = 0``), so
  sweeping its control weight traces the front. It is evaluated on the loop
  the simulator runs (the force held over 1 ms,
  :func:`~suspension_ocp.synthesis.covariance.sampled_closed_loop_rms`); no
  design (an LQG or the FPL included, on the same car) lies below it by more
  than the sampling's effect, as the study's figure shows.
- :func:`weights_at_force`: LQR weights with one weight rescaled until a
  design's stationary force RMS equals a budget: the LQR retuned to the FPL's
  force, or the FPL (whose LQG carries those weights) retuned to the LQR's.
  The study scales the acceleration weight ``q3``, the comfort knob: scaling
  the control weight ``r`` alone cannot raise the study's LQR to the FPL's
  force (with ``r`` a ten-thousandth of its value the LQR's stationary force
  RMS is 15.0 kN, the FPL's 15.6 kN: the deflection and tire weights bound the
  cheap-control limit).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np
from scipy import optimize

from ..exceptions import InfeasibleDesignError, SimulationError
from ..models.quarter_car import quarter_car
from ..params import VehicleParams
from ..synthesis.covariance import sampled_closed_loop_rms
from ..synthesis.h2 import RMSBounds, h2_state_feedback
from ..synthesis.lqr import paper_lqr

__all__ = ["acceleration_force_front", "weights_at_force", "h2_least_accel"]


def acceleration_force_front(vehicle: VehicleParams | None = None, *, road_class: str = "C",
                             speed: float = 10.0, period: float = 1e-3,
                             control_weights: Sequence[float] | None = None
                             ) -> dict[str, np.ndarray]:
    """The stationary RMS acceleration-force front of the ideal-force quarter car.

    Parameters
    ----------
    vehicle : VehicleParams, optional
        Default the paper's.
    road_class : str
        ISO 8608 class.
    speed : float
        Vehicle speed (m/s).
    period : float
        Period the force is held over (s).
    control_weights : sequence of float, optional
        Control weights ``r`` (1/N^2 per s^4/m^2 of acceleration weight), > 0;
        default 41 points from 1e-12 to 1e-6.

    Returns
    -------
    dict of str to ndarray
        ``"r"``, and ``"body_accel"``, ``"suspension_deflection"``,
        ``"dynamic_tire_load"``, ``"actuator_force"`` (RMS, SI) along the front,
        ordered by rising force.
    """
    vehicle = VehicleParams.paper() if vehicle is None else vehicle
    sys = quarter_car(vehicle).linearize()
    grid = np.logspace(-12, -6, 41) if control_weights is None else \
        np.asarray(control_weights, dtype=float)
    if grid.ndim != 1 or grid.size < 1 or not np.all(np.isfinite(grid) & (grid > 0)):
        raise SimulationError("control_weights must be a non-empty sequence of finite "
                              f"numbers > 0; got {control_weights!r}")
    cols: dict[str, list[float]] = {k: [] for k in ("r", "body_accel", "suspension_deflection",
                                                  "dynamic_tire_load", "actuator_force")}
    for r in grid:
        K = paper_lqr(sys, q1=0.0, q2=0.0, q3=1.0, q4=0.0, r=float(r)).K
        rms = sampled_closed_loop_rms(sys, K, period=period, roughness=road_class, speed=speed)
        cols["r"].append(float(r))
        for k in cols:
            if k != "r":
                cols[k].append(rms[k])
    order = np.argsort(cols["actuator_force"])
    return {k: np.asarray(v)[order] for k, v in cols.items()}


def weights_at_force(weights: Mapping[str, float], target: float,
                     force_rms: Callable[[dict[str, float]], float], *,
                     weight: str = "q3", span: float = 1e4,
                     rtol: float = 1e-3) -> dict[str, float]:
    """``weights`` with one weight scaled so that ``force_rms(weights) = target``.

    The force RMS rises with the acceleration weight ``q3`` and falls as ``r``
    rises; the scale is found by Brent's method on ``log10`` of it
    (``scipy.optimize.brentq``), which needs only a sign change of the gap.

    Parameters
    ----------
    weights : mapping
        LQR weights ``{"q1", "q2", "q3", "q4", "r"}``.
    target : float
        Force RMS budget (N), > 0.
    force_rms : callable
        ``weights -> stationary force RMS (N)`` of the design built on them.
    weight : str
        The weight scaled: ``"q1"``, ``"q2"``, ``"q3"``, ``"q4"`` or ``"r"``; it
        must be > 0 in ``weights``.
    span : float
        The weight is searched within ``[w / span, w * span]``.
    rtol : float
        Relative tolerance on the force RMS.

    Returns
    -------
    dict
        The rescaled weights.

    Raises
    ------
    SimulationError
        If ``target`` is not reached within the span.
    """
    if not (isinstance(target, (int, float)) and math.isfinite(target) and target > 0):
        raise SimulationError(f"target must be a force RMS > 0 N; got {target!r}")
    base = {k: float(weights[k]) for k in ("q1", "q2", "q3", "q4", "r")}
    if weight not in base or not base[weight] > 0:
        raise SimulationError(f"weight must name a weight > 0 of {sorted(base)}; got "
                              f"{weight!r} ({base.get(weight)!r})")

    def scaled(log_s: float) -> dict[str, float]:
        return {**base, weight: base[weight] * 10.0 ** log_s}

    def gap(log_s: float) -> float:
        return math.log(force_rms(scaled(log_s)) / target)

    lo, hi = -math.log10(span), math.log10(span)
    g_lo, g_hi = gap(lo), gap(hi)
    if g_lo * g_hi > 0:
        raise SimulationError(
            f"a force RMS of {target:.4g} N is not reached with {weight} within x{span:g} "
            f"of {base[weight]:.3g} (force {force_rms(scaled(lo)):.4g} N at the low end, "
            f"{force_rms(scaled(hi)):.4g} N at the high end); widen span or scale another "
            "weight")
    root = optimize.brentq(gap, lo, hi, rtol=1e-6, xtol=rtol / math.log(10) / 10)
    return scaled(root)


def h2_least_accel(stationary: Mapping[str, float], *, vehicle: VehicleParams | None = None,
                   road_class: str = "C", speed: float = 10.0) -> float | None:
    """Least RMS body acceleration of any state feedback at a design's other RMS values.

    The H2 LMI (:func:`~suspension_ocp.synthesis.h2.h2_state_feedback`) on
    the continuous ideal-force quarter car with the design's stationary RMS
    deflection, tire load and force as bounds: how far the design is from the
    (acceleration, deflection, tire load, force) Pareto front.

    Parameters
    ----------
    stationary : mapping
        ``{"rms_suspension_deflection", "rms_dynamic_tire_load",
        "rms_actuator_force"}`` of the design (SI).
    vehicle : VehicleParams, optional
        Default the paper's.
    road_class : str
        ISO 8608 class.
    speed : float
        Vehicle speed (m/s).

    Returns
    -------
    float or None
        The least RMS acceleration (m/s^2); None when no continuous state
        feedback meets the three bounds at once (the design sits on the front's
        edge, or past the continuous front by its sampling).
    """
    vehicle = VehicleParams.paper() if vehicle is None else vehicle
    sys = quarter_car(vehicle).linearize()
    bounds = RMSBounds(suspension_deflection=stationary["rms_suspension_deflection"],
                       dynamic_tire_load=stationary["rms_dynamic_tire_load"],
                       actuator_force=stationary["rms_actuator_force"])
    try:
        return float(h2_state_feedback(sys, roughness=road_class, speed=speed,
                                       bounds=bounds).rms["body_accel"])
    except InfeasibleDesignError:
        return None
