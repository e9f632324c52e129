"""The FPL design tuned by gradients of its stationary RMS (issue: a tuned FPL).

:func:`fpl_tuning` starts from the FPL the design rules build
(:func:`~suspension_ocp.studies.designs.build_design`, ``"fpl"``) and tunes
the parameters the linearised loop sees (:data:`TUNABLE`:
the impedance ``m_d, c_d, k_d`` of (35), the position gains ``K_p0, K_i0,
K_d0`` of (41), the washout corner, :data:`~suspension_ocp.control.fpl_linear.FPL_TUNABLE`;
on request, ``free=TUNABLE``, also the LQG's LQR weights ``q1 .. q4`` of (30)-(31),
:data:`~suspension_ocp.synthesis.riccati_gradient.PAPER_LQR_WEIGHTS`, through the
Riccati solution differentiated by the implicit function theorem,
:mod:`~suspension_ocp.synthesis.riccati_gradient`) by IPOPT on CasADi gradients of the
stationary RMS (:mod:`~suspension_ocp.synthesis.lyapunov_gradient`):

* the plant: the car behind the force loop's lag ``1 / k_p`` (the design's own
  ``k_p``, :func:`~suspension_ocp.synthesis.loop_plants.with_actuator_lag`)
  for a hydraulic design, the ideal-force car otherwise; sampled at the outer
  controller period; the road (9) at the design road and speed;
* the objective: the design rules' LQR objective, the mean of the RMS body
  acceleration, suspension deflection and dynamic tire load, each over its
  passive value;
* the constraints: the paper's 3-sigma RMS bounds on deflection and tire load
  (:meth:`~suspension_ocp.synthesis.h2.RMSBounds.paper`; raised to the rule FPL's
  own RMS on a vehicle where that already exceeds them, as the LQR search relaxes
  its bounds), a force-RMS budget
  (default the hand-tuned FPL's own, so that the two compare at equal force),
  and ``|S| <= M_s`` at the force demand (default
  :data:`DEFAULT_MAX_SENSITIVITY`, 1.307: GM >= 6 dB and PM >= 45 deg);
* the box: each parameter within ``parameter_range`` of its start; ``k_d`` not
  below the rule's (37)-(38) value (the static correction for the largest load
  stays within half the travel); the washout below half the body mode (above
  it, it would remove the body motion the position loop controls).

The LQG's weights are held by default: freed, they lower the stationary objective by
a further 0.1 %, but the Monte Carlo of the ideal-force design so tuned gives a body
acceleration 2 % above the predicted ratio to the rule FPL, outside its interval
(docs/fpl-tuning.md), so the default design stays the one the time domain confirms.
Always kept: the LQR's control weight ``r`` (a common factor on ``q1 .. q4`` and
``r`` leaves the gain unchanged, so ``r`` adds nothing to the four), the
Kalman filter (its noise intensities are physical: the road class's velocity
intensity and the sensors' noise, not design weights), and the fuzzy
quantisation factors, which do not enter the linearised loop
(:mod:`~suspension_ocp.control.fpl_linear`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from ..control.fpl_linear import FPL_TUNABLE, fpl_linear_family, fpl_parameter_vector
from ..control.impedance import ImpedanceParams, passive_body_mode_hz
from ..control.state_feedback import lqg
from ..exceptions import InfeasibleDesignError, ParameterError
from ..models.hydraulic.params import ActuatorParams
from ..models.linear import LinearSystem
from ..models.quarter_car import quarter_car
from ..params import VehicleParams
from ..sim.memo import memoized
from ..synthesis.covariance import QUANTITIES, controller_rms, sampled_closed_loop_rms
from ..synthesis.h2 import RMSBounds
from ..synthesis.kalman import discrete_kalman, road_velocity_intensity
from ..synthesis.loop_plants import with_actuator_lag
from ..synthesis.lqr import paper_lqr
from ..synthesis.lyapunov_gradient import (
    ParameterTuning,
    disk_margins_of_peak,
    parametric_loop,
    road_shaped_plant,
    sensitivity_peak_for,
    tune_parameters,
)
from ..synthesis.margins import Margins, loop_margins
from ..synthesis.riccati_gradient import PAPER_LQR_WEIGHTS, paper_lqr_family
from ..validation import check_number
from . import design_rules as rules
from .designs import IDEAL_PERIOD, OUTER_PERIOD, Design, build_design

__all__ = ["FPLTuning", "fpl_tuning", "tune_fpl", "INDICATORS", "DEFAULT_MAX_SENSITIVITY",
           "TUNABLE"]

TUNABLE = FPL_TUNABLE + PAPER_LQR_WEIGHTS
"""The tuned parameters, SI units: the FPL block's (impedance, position gains, washout) and
the LQG's LQR weights ``q1 .. q4``."""

INDICATORS = ("body_accel", "suspension_deflection", "dynamic_tire_load")
"""The three RMS indicators whose mean ratio to passive is the tuning objective."""

DEFAULT_MAX_SENSITIVITY = sensitivity_peak_for(6.0, 45.0)
"""``M_s = 1.307``: the disk ``|S| <= M_s`` guarantees the margin floor GM 6 dB, PM 45 deg
(:class:`~suspension_ocp.synthesis.margin_floor.MarginFloor`'s default); the phase margin
decides."""


@dataclasses.dataclass(frozen=True)
class FPLTuning:
    """A tuned FPL design, its start, and the figures of the tuning.

    Attributes
    ----------
    design : Design
        The tuned FPL (same vehicle, actuator, road, speed, LQR control
        weight ``r`` and force-loop gain as ``start``; its ``q1 .. q4`` tuned).
    start : Design
        The FPL of the design rules (the impedance by (37)-(38)).
    parameter_names : tuple of str
        :data:`TUNABLE` (SI units).
    start_values, tuned_values : ndarray
        The parameters before and after.
    plant : LinearSystem
        The continuous plant of the tuning (the car behind the force loop's
        lag, or the ideal-force car).
    passive_rms, start_rms, tuned_rms : dict
        Stationary RMS of :data:`~suspension_ocp.synthesis.covariance.QUANTITIES`
        (SI units) on ``plant`` at the sampling instants; ``start_rms`` and
        ``tuned_rms`` independently from
        :func:`~suspension_ocp.synthesis.covariance.controller_rms` of the
        built controllers' linearisations.
    start_objective, tuned_objective : float
        Mean RMS ratio to passive over :data:`INDICATORS`.
    bounds : dict
        RMS bounds (SI units) of the tuning.
    max_sensitivity : float
        ``M_s`` of the constraint.
    start_margins, tuned_margins : Margins
        :func:`~suspension_ocp.synthesis.margins.loop_margins` of the two
        controllers on ``plant``, broken at the force demand.
    tuning : ParameterTuning
        The solver's result (status, iterations, time).
    """

    design: Design
    start: Design
    parameter_names: tuple[str, ...]
    start_values: np.ndarray
    tuned_values: np.ndarray
    plant: LinearSystem
    passive_rms: dict[str, float]
    start_rms: dict[str, float]
    tuned_rms: dict[str, float]
    start_objective: float
    tuned_objective: float
    bounds: dict[str, float]
    max_sensitivity: float
    start_margins: Margins
    tuned_margins: Margins
    tuning: ParameterTuning

    def summary(self) -> str:
        """The tuning as text: parameters, RMS values, margins, solver."""
        gm, pm = disk_margins_of_peak(self.max_sensitivity)
        lines = [f"{'parameter':<26}{'rule':>12}{'tuned':>12}{'ratio':>8}"]
        for name, a, b in zip(self.parameter_names, self.start_values, self.tuned_values,
                              strict=True):
            lines.append(f"{name:<26}{a:>12.4g}{b:>12.4g}{b / a:>8.3g}")
        units = {"body_accel": ("m/s^2", 1.0), "suspension_deflection": ("mm", 1e3),
                 "dynamic_tire_load": ("N", 1.0), "actuator_force": ("N", 1.0)}
        lines.append(f"{'stationary RMS':<26}{'passive':>12}{'rule FPL':>12}{'tuned':>12}"
                     f"{'bound':>12}")
        for q in QUANTITIES:
            unit, s = units[q]
            bound = self.bounds.get(q, math.inf) * s
            lines.append(f"{q + ' [' + unit + ']':<26}{self.passive_rms[q] * s:>12.4g}"
                         f"{self.start_rms[q] * s:>12.4g}{self.tuned_rms[q] * s:>12.4g}"
                         f"{bound:>12.4g}")
        lines.append(f"objective (mean RMS ratio to passive): rule FPL "
                     f"{self.start_objective:.4f}, tuned {self.tuned_objective:.4f}")
        for label, m in (("rule FPL", self.start_margins), ("tuned", self.tuned_margins)):
            lines.append(f"margins, {label}: |S|max {m.sensitivity_peak:.3f}, GM "
                         f"{m.gain_margin_lower_db:+.1f}/{m.gain_margin_upper_db:+.1f} dB, PM "
                         f"{m.phase_margin_deg:.1f} deg, delay {m.delay_margin_ms:.2f} ms")
        t = self.tuning
        lines.append(f"constraint |S| <= {self.max_sensitivity:g} (GM >= {gm:.2f} dB, PM >= "
                     f"{pm:.1f} deg); IPOPT: {t.status}, {t.iterations} iterations, "
                     f"{t.seconds:.1f} s")
        return "\n".join(lines)


def _mean_ratio(rms: dict[str, float], passive: dict[str, float]) -> float:
    return float(np.mean([rms[q] / passive[q] for q in INDICATORS]))


def fpl_tuning(
    vehicle: VehicleParams | None = None,
    *,
    actuator: ActuatorParams | None = None,
    road_class: str = "C",
    speed: float = 10.0,
    ideal_force: bool = False,
    force_rms: float | None = None,
    max_deflection_rms: float | None = None,
    max_tire_load_rms: float | None = None,
    max_sensitivity: float = DEFAULT_MAX_SENSITIVITY,
    parameter_range: float = 100.0,
    free: Sequence[str] | None = None,
    max_iterations: int = 500,
) -> FPLTuning:
    """Tune the FPL's impedance, position gains, washout and LQR weights by IPOPT.

    See the module docstring for the plant, objective and constraints.

    Parameters
    ----------
    vehicle : VehicleParams, optional
        Default the paper's Table 4.
    actuator : ActuatorParams, optional
        As :func:`~suspension_ocp.studies.designs.build_design`.
    road_class : str
        ISO 8608 class of the design road.
    speed : float
        Design speed (m/s).
    ideal_force : bool
        Tune for (and build) the ideal-force design instead of the hydraulic one.
    force_rms : float, optional
        Budget of the RMS force demand (N); default the rule FPL's own.
    max_deflection_rms : float, optional
        RMS suspension deflection bound (m); default the travel limit / 3, or
        the rule FPL's RMS if larger.
    max_tire_load_rms : float, optional
        RMS dynamic tire load bound (N); default the static wheel load / 3, or
        the rule FPL's RMS if larger.
    max_sensitivity : float
        ``M_s``, the bound on ``|S|`` at the force demand (-), ``> 1``; default
        :data:`DEFAULT_MAX_SENSITIVITY` (GM >= 6 dB, PM >= 45 deg).
    parameter_range : float
        Each parameter stays within ``[start / range, start * range]`` (-), ``> 1``.
    free : sequence of str, optional
        The parameters tuned, names of :data:`TUNABLE` with or without their
        units (e.g. the impedance alone: ``("target_mass", "target_damping",
        "target_stiffness")``; all eleven, the LQG's weights too: :data:`TUNABLE`);
        the others keep the start's values. Default the FPL block's,
        :data:`~suspension_ocp.control.fpl_linear.FPL_TUNABLE`: freed, the LQG's
        weights lower the stationary objective by 0.1 % more, but the Monte Carlo
        of that design does not confirm the predicted gain (docs/fpl-tuning.md).
    max_iterations : int
        IPOPT's iteration limit (the eleven parameters take about 170-260
        iterations on the paper's truck; the seven of the FPL block 30-70).

    Returns
    -------
    FPLTuning

    Raises
    ------
    InfeasibleDesignError
        If IPOPT does not converge to a stable point meeting every constraint.
    """
    speed = check_number("speed", speed, "m/s", error=ParameterError)
    span = check_number("parameter_range", parameter_range, "-", error=ParameterError)
    if span <= 1.0:
        raise ParameterError(f"parameter_range must be > 1; got {parameter_range!r}")
    disk_margins_of_peak(max_sensitivity)
    start = build_design("fpl", vehicle=vehicle, actuator=actuator, speed=speed,
                         road_class=road_class, ideal_force=ideal_force)
    spec = start.spec
    v = spec.vehicle
    period = IDEAL_PERIOD if ideal_force else OUTER_PERIOD
    qc = quarter_car(v)
    car = qc.linearize()
    plant = car if ideal_force else with_actuator_lag(car, 1.0 / spec.force_loop_gain)
    limit = rules.force_limit(v, spec.actuator)
    kf = discrete_kalman(car, period=period,
                         process_noise=road_velocity_intensity(spec.road_class, speed))
    block = lqg(qc, lqr_result=paper_lqr(car, **spec.weights), kalman_result=kf, period=period,
                force_limit=limit, name="lqg")
    names = [n.split(" [")[0] for n in TUNABLE]
    wanted = [str(n).split(" [")[0] for n in (FPL_TUNABLE if free is None else free)]
    unknown = [n for n in wanted if n not in names]
    if unknown or not wanted:
        raise ParameterError(f"free must name some of {', '.join(names)}; got {list(free)}")
    n_fpl = len(FPL_TUNABLE)
    tune_lqg = any(n in wanted for n in names[n_fpl:])
    theta0 = np.concatenate([
        fpl_parameter_vector(spec.impedance, spec.position_gains, spec.washout_frequency),
        [spec.weights[k] for k in ("q1", "q2", "q3", "q4")]])
    if tune_lqg and np.any(theta0 <= 0.0):  # x = log(theta / theta0) needs every start > 0
        raise ParameterError(
            f"the start's LQR weights {spec.weights} hold a zero; the tuning scales each "
            "parameter logarithmically: give every q1 .. q4 > 0 (e.g. 1e-12 times the others)")
    # held LQG weights: the fixed-gain family, no Riccati solve in the graph
    n_nlp = theta0.size if tune_lqg else n_fpl
    family = fpl_linear_family(
        qc, lqg=block, gains=spec.position_gains, period=period,
        lqg_gain=paper_lqr_family(car, **spec.weights).gain if tune_lqg else None)
    road = dict(roughness=spec.road_class, speed=speed)
    loop = parametric_loop(road_shaped_plant(plant, **road), family, period=period,
                           theta0=theta0[:n_nlp])
    passive = sampled_closed_loop_rms(plant, np.zeros((1, plant.n_states)), period=period,
                                      **road)
    start_rms = controller_rms(plant, start.margin_controller.linearize(), **road)
    paper = RMSBounds.paper(v, force_authority=limit, suspension_deflection=max_deflection_rms,
                            dynamic_tire_load=max_tire_load_rms)
    budget = start_rms["actuator_force"] if force_rms is None else check_number(
        "force_rms", force_rms, "N", error=ParameterError)
    bounds = {"suspension_deflection": paper.suspension_deflection,
              "dynamic_tire_load": paper.dynamic_tire_load, "actuator_force": budget}
    for q, given in (("suspension_deflection", max_deflection_rms),
                     ("dynamic_tire_load", max_tire_load_rms)):
        if given is None:  # a vehicle the rule FPL already takes past the paper's bound
            bounds[q] = max(bounds[q], start_rms[q])
    lower, upper = theta0 / span, theta0 * span
    lower[2] = theta0[2]  # k_d of (37)-(38): the least stiffness keeping z_sd in range
    upper[6] = min(upper[6], 0.5 * passive_body_mode_hz(v))
    upper[6] = max(upper[6], theta0[6])
    held = np.array([n not in wanted for n in names])
    lower[held] = upper[held] = theta0[held]
    result = tune_parameters(
        loop, theta0=theta0[:n_nlp], lower=lower[:n_nlp], upper=upper[:n_nlp],
        objective={q: 1.0 / (len(INDICATORS) * passive[q]) for q in INDICATORS},
        bounds=bounds, max_sensitivity=max_sensitivity, max_iterations=max_iterations)
    if not result.success:
        raise InfeasibleDesignError(
            f"the FPL tuning did not reach a stable design meeting its constraints (IPOPT: "
            f"{result.status} after {result.iterations} iterations; |S| "
            f"{result.sensitivity_peak:.3g} <= {max_sensitivity:g}, RMS {result.rms}, bounds "
            f"{bounds}); relax a bound, "
            "raise --force-rms or max_sensitivity"
        )
    th = np.concatenate([result.theta, theta0[n_nlp:]])
    weights = dict(spec.weights, **dict(zip(("q1", "q2", "q3", "q4"), map(float, th[7:]),
                                            strict=True)))
    imp = ImpedanceParams(target_mass=th[0], target_damping=th[1], target_stiffness=th[2])
    g0 = spec.position_gains

    def scaled(k0: float, q: float, new: float) -> float:
        return q * new / k0 if k0 > 0 else q

    gains = dataclasses.replace(
        g0, proportional_gain=th[3], integral_gain=th[4], derivative_gain=th[5],
        proportional_correction=scaled(g0.proportional_gain, g0.proportional_correction, th[3]),
        integral_correction=scaled(g0.integral_gain, g0.integral_correction, th[4]),
        derivative_correction=scaled(g0.derivative_gain, g0.derivative_correction, th[5]),
        integral_leak_frequency=th[6])
    tuned = build_design("fpl", vehicle=v, actuator=spec.actuator, speed=speed,
                         road_class=spec.road_class, ideal_force=ideal_force,
                         weights=weights, impedance=imp, position_gains=gains,
                         washout_frequency=th[6],
                         force_loop_gain=None if ideal_force else spec.force_loop_gain)
    tuned = dataclasses.replace(tuned, notes=tuned.notes + (
        f"FPL impedance, position gains, washout{' and LQR weights q1..q4' if tune_lqg else ''}"
        f" tuned by IPOPT on Lyapunov gradients "
        f"(mean RMS ratio to passive {_mean_ratio(start_rms, passive):.4f} -> "
        f"{_mean_ratio(result.rms, passive):.4f}, force RMS budget {budget:.4g} N, |S| <= "
        f"{max_sensitivity:g})",))
    tuned_lin = tuned.margin_controller.linearize()
    tuned_rms = controller_rms(plant, tuned_lin, **road)
    return FPLTuning(
        design=tuned, start=start, parameter_names=TUNABLE, start_values=theta0,
        tuned_values=th, plant=plant, passive_rms=passive, start_rms=start_rms,
        tuned_rms=tuned_rms, start_objective=_mean_ratio(start_rms, passive),
        tuned_objective=_mean_ratio(tuned_rms, passive), bounds=bounds,
        max_sensitivity=float(max_sensitivity),
        start_margins=loop_margins(plant, start.margin_controller.linearize()),
        tuned_margins=loop_margins(plant, tuned_lin), tuning=result,
    )


def tune_fpl(
    vehicle: VehicleParams | None = None,
    *,
    actuator: ActuatorParams | None = None,
    road_class: str = "C",
    speed: float = 10.0,
    ideal_force: bool = False,
    force_rms: float | None = None,
    max_sensitivity: float = DEFAULT_MAX_SENSITIVITY,
) -> Design:
    """The tuned FPL design for a vehicle: :func:`fpl_tuning`'s ``design``.

    The hook of a "tuned FPL" row next to the rule FPL (Table 5).

    Parameters
    ----------
    vehicle : VehicleParams, optional
        Default the paper's Table 4.
    actuator : ActuatorParams, optional
        As :func:`~suspension_ocp.studies.designs.build_design`.
    road_class : str
        ISO 8608 class of the design road.
    speed : float
        Design speed (m/s).
    ideal_force : bool
        The ideal-force design instead of the hydraulic one.
    force_rms : float, optional
        RMS force budget (N); default the rule FPL's.
    max_sensitivity : float
        Bound on ``|S|`` at the force demand (-), default
        :data:`DEFAULT_MAX_SENSITIVITY`.

    Returns
    -------
    Design
    """
    # IPOPT on the linearised loop, about 10 s: kept across processes (sim/memo.py)
    return memoized("tune_fpl", (vehicle, actuator, road_class, float(speed), bool(ideal_force),
                                 force_rms, float(max_sensitivity)),
                    lambda: fpl_tuning(vehicle, actuator=actuator, road_class=road_class,
                                       speed=speed, ideal_force=ideal_force,
                                       force_rms=force_rms,
                                       max_sensitivity=max_sensitivity).design)
