"""Design rules: every number of a named design from the vehicle, its actuator and the road.

:func:`~suspension_ocp.studies.designs.build_design` takes each choice the user
does not give from one of these functions, so no design holds a number of the
paper's truck that does not follow from the vehicle. Each rule states its
reason in its docstring and in ``docs/design-rules.md``; each constant below
is the paper truck's design written relative to that truck's own scales, so
the truck's designs stay what they were and another vehicle gets the same
design in its own scale.

* :func:`force_limit`: the clip of every force demand, the actuator's
  incremental authority (the smaller of push and pull about the static load);
* :func:`tuned_lqr`: the LQR weights of the normalised grid search
  (:func:`~suspension_ocp.synthesis.lqr_tuning.search_lqr_weights`) under the
  3-sigma bounds of this vehicle and actuator;
* :func:`fpl_washout_frequency`, :func:`fpl_impedance`,
  :func:`fpl_position_gains`: the FPL's blocks from the body and wheel modes,
  the travel limit and the static wheel load;
* :func:`force_loop_gain`: ``k_p`` of the inner force loop (27) from the
  coupled hydraulic mode and the outer loop's crossover.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import scipy.linalg

from ..control.fuzzy_pid import FuzzyPIDGains
from ..control.impedance import ImpedanceParams, passive_body_mode_hz, select_impedance
from ..exceptions import ControllerError, InfeasibleDesignError
from ..models.hydraulic.params import ActuatorParams
from ..models.linear import LinearSystem
from ..models.plant import Plant
from ..models.quarter_car import quarter_car
from ..params import GRAVITY, VehicleParams
from ..sim.memo import memoized
from ..synthesis.bump_response import BUMP_QUANTITIES, bump_rms
from ..synthesis.covariance import closed_loop_rms
from ..synthesis.h2 import RMSBounds
from ..synthesis.lqr_bump_tuning import search_lqr_weights_with_bump
from ..synthesis.lqr_tuning import LQRWeightSearch, search_lqr_weights

__all__ = [
    "IMPEDANCE_FREQUENCY_RATIO",
    "WASHOUT_RATIO",
    "SKYHOOK_DAMPING_RATIO",
    "POSITION_STIFFNESS_RATIO",
    "POSITION_INTEGRAL_RATIO",
    "ERROR_EDGE_FRACTION",
    "FUZZY_CORRECTION_FRACTION",
    "DERIVATIVE_FILTER_RATIO",
    "FORCE_LOOP_CROSSOVER_RATIO",
    "FORCE_LOOP_WHEEL_RATIO",
    "LQR_MAX_RATIO",
    "RELAXED_BOUND_FACTOR",
    "lqr_bounds",
    "force_limit",
    "wheel_mode_hz",
    "hydraulic_mode",
    "tuned_lqr",
    "fpl_washout_frequency",
    "fpl_impedance",
    "fpl_position_gains",
    "force_loop_gain",
]

IMPEDANCE_FREQUENCY_RATIO = 0.2
"""Slowest pole of the impedance filter (35) over the passive body mode (-).

The correction must act within a few body periods; with it, maximising
``|H(j omega)|`` (37)-(38) gives the truck's ``m_d``, ``c_d``, ``k_d`` of before
(:func:`~suspension_ocp.control.impedance.select_impedance`)."""

WASHOUT_RATIO = 0.12
"""Washout corner of the FPL's position signal over the passive body mode (-).

The truck's 0.3 Hz at its 2.52 Hz body mode: the same phase lead (6.8 deg) at
every vehicle's body mode, and below the impedance filter's slowest pole
(:data:`IMPEDANCE_FREQUENCY_RATIO`), so the position loop sees the correction."""

SKYHOOK_DAMPING_RATIO = 0.14
"""Damping ratio the position loop's derivative term adds to the body mode (-):
``K_d0 = 2 zeta m_s omega_b`` (the truck's 2.5e4 N s/m to 1 %)."""

POSITION_STIFFNESS_RATIO = 0.036
"""``K_p0 / (m_s omega_b^2)`` (-): the position loop stiffens the body mode by 3.6 %
(the truck's 5e4 N/m to 1 %)."""

POSITION_INTEGRAL_RATIO = 0.0045
"""``K_i0 / (m_s omega_b^3)`` (-): the truck's 1e5 N/(m s) to 1 %."""

ERROR_EDGE_FRACTION = 1.0 / 11.0
"""Position error at the edge of the fuzzy universe, as a fraction of the travel
limit (-): the truck's 10 mm of its 110 mm; the error rate at the edge is that
error at the body mode, ``e_edge omega_b``."""

FUZZY_CORRECTION_FRACTION = 1.0 / 12.0
"""Fuzzy corrections ``q = K0 / 12``: each gain varies by +/-50 % over the universe."""

DERIVATIVE_FILTER_RATIO = 1.5
"""``1 / T_f`` of the derivative filter over the passive wheel mode (rad/s per rad/s):
the truck's 5 ms at its 133 rad/s wheel mode, above wheel hop."""

LQR_MAX_RATIO = 0.99
"""Ceiling on each RMS ratio to passive (accel, deflection, tire load) of the LQR search (-):
the paper's goal, all three reduced, with 1 % to spare so that the LQG and FPL built on
the LQR keep the reduction. A vehicle whose passive suspension no gain on the grid beats
in all three (a heavily damped one) gets the body acceleration alone below it, the other
two within their bounds, and a note saying so (:func:`tuned_lqr`)."""

RELAXED_BOUND_FACTOR = 1.05
"""Stage 3 of :func:`tuned_lqr`: how far above passive a travel or tire-load RMS may rise
where the passive car already breaks the paper's 3-sigma bound (-). On such a vehicle
(a stiff tire, say) even the H2 optimum gains under 2 % of body acceleration with the
tire load held at passive; 5 % more tire load, where the tire already leaves the road
some of the time, buys a body acceleration below passive."""

FORCE_LOOP_CROSSOVER_RATIO = 1.5
"""Least ratio of the force loop's bandwidth ``k_p`` to the outer loop's last gain
crossover (-). The force loop is a first-order lag ``k_p / (s + k_p)`` to the outer
loop: at ``omega_c = k_p / 1.5`` it lags ``atan(1 / 1.5) = 33.7 deg``; a state
feedback's loop falls as ``K B / s`` beyond its last crossover, with a 90 deg phase
margin there, so 56 deg remain above the 45 deg floor. (The paper truck's earlier LQR
crossed last at 231 rad/s behind a 300 1/s force loop: 1.3.)"""

FORCE_LOOP_WHEEL_RATIO = 4.0
"""Least ratio of the force loop's bandwidth ``k_p`` to the wheel-hop mode (-). The
designs' tire-load and bump gains are made at the wheel hop; a force loop ``k_p / (s +
k_p)`` lags ``atan(1/4) = 14 deg`` there and keeps 97 % of the force. The shipped 400 kg
car's sized cylinder has its hydraulic mode at 18.4 Hz, 1.56 x its wheel hop: at ``k_p =
omega_h`` the loop lagged 33 deg at the wheel hop and its dynamic tire load rose 3 % above
the ideal-force design's, above passive (docs/design-rules.md, "Force-loop gain")."""


def force_limit(vehicle: VehicleParams, actuator: ActuatorParams) -> float:
    """Clip of every outer controller's force demand: the actuator's incremental authority.

    The smaller of the push and pull authority about the static load,
    ``min(A1 p_s - A2 p_o - F_0, A2 p_s - A1 p_o + F_0)`` (N) with
    ``F_0 = share m_s g``: a symmetric clip the cylinder can deliver either way.
    86.2 kN for Table 4 (the paper's 86 kN, rounded down).

    Parameters
    ----------
    vehicle : VehicleParams
        Supplies m_s.
    actuator : ActuatorParams
        Supplies the areas, pressures and load share.

    Returns
    -------
    float
        The limit (N), > 0.
    """
    f0 = actuator.static_load_share * vehicle.sprung_mass * GRAVITY
    limit = min(actuator.max_push_force - f0, actuator.max_pull_force + f0)
    if not limit > 0:
        raise ControllerError(
            f"the actuator has no authority about the static load {f0:.4g} N (push "
            f"{actuator.max_push_force:.4g} N, pull {actuator.max_pull_force:.4g} N); size "
            "one with size_actuator(vehicle)"
        )
    return float(limit)


def wheel_mode_hz(vehicle: VehicleParams) -> float:
    """Undamped wheel-hop frequency of the passive quarter car (Hz).

    The larger root of ``det(K - omega^2 M) = 0`` with ``M = diag(m_s, m_u)`` and
    ``K = [[k_s, -k_s], [-k_s, k_s + k_t]]`` (21.2 Hz, 133 rad/s for Table 4).

    Parameters
    ----------
    vehicle : VehicleParams
        Masses and stiffnesses.

    Returns
    -------
    float
        Hz.
    """
    v = vehicle
    ks, kt = v.suspension_stiffness, v.tire_stiffness
    w2 = scipy.linalg.eigh(np.array([[ks, -ks], [-ks, ks + kt]]),
                           np.diag([v.sprung_mass, v.unsprung_mass]), eigvals_only=True)
    return float(math.sqrt(max(w2)) / (2.0 * math.pi))


def hydraulic_mode(vehicle: VehicleParams, actuator: ActuatorParams) -> float:
    """The coupled hydraulic mode (rad/s): the oil spring against the masses.

    The modulus of the fastest oscillatory pole pair of the hydraulic quarter
    car linearised at its operating point (295 rad/s, 47 Hz, for Table 4).

    Parameters
    ----------
    vehicle : VehicleParams
        The vehicle.
    actuator : ActuatorParams
        Its actuator.

    Returns
    -------
    float
        rad/s.
    """
    from ..models.coupled import hydraulic_quarter_car

    return _oscillatory_mode(hydraulic_quarter_car(vehicle, actuator))


def _oscillatory_mode(plant: Plant) -> float:
    poles = plant.linearize().poles()
    osc = poles[np.abs(poles.imag) > 0]
    if not osc.size:
        raise ControllerError(
            f"plant {plant.name!r} has no oscillatory mode to set the force loop by; pass "
            "force_loop_gain= explicitly"
        )
    return float(np.max(np.abs(osc)))


def lqr_bounds(vehicle: VehicleParams, road_class: str, speed: float,
               limit: float) -> tuple[RMSBounds, RMSBounds, tuple[str, ...]]:
    """RMS bounds of the LQR search: the paper's 3 sigma, and a relaxed form where passive is worse.

    The paper's bounds (:meth:`~suspension_ocp.synthesis.h2.RMSBounds.paper`):
    3 sigma of the deflection within the travel limit, of the dynamic tire load
    below the static wheel load, of the force within ``limit``. A vehicle whose
    passive suspension already exceeds a travel or tire-load bound on the design
    road may have no gain that meets it together with the other rules; the
    relaxed bounds put the passive RMS there instead (the tire then leaves the
    road, or the travel reaches its stops, some of the time, whatever the
    controller). :func:`tuned_lqr` uses them only if the paper's leave no design.

    Parameters
    ----------
    vehicle : VehicleParams
        The vehicle.
    road_class : str
        ISO 8608 class.
    speed : float
        Design speed (m/s).
    limit : float
        Force authority (N).

    Returns
    -------
    paper : RMSBounds
    relaxed : RMSBounds
        ``paper`` with each bound the passive car exceeds raised to its RMS.
    reasons : tuple of str
        One line per bound the relaxed form raises.
    """
    sys = quarter_car(vehicle).linearize()
    passive = closed_loop_rms(sys, np.zeros((1, sys.n_states)), roughness=road_class,
                              speed=speed)
    paper = RMSBounds.paper(vehicle, force_authority=limit)
    given, reasons = {}, []
    for key, what in (("suspension_deflection", "3 sigma within the travel limit"),
                      ("dynamic_tire_load", "3 sigma below the static wheel load")):
        bound = getattr(paper, key)
        if passive[key] > bound:
            given[key] = passive[key]
            reasons.append(
                f"the passive car's RMS {key} on class {road_class} at {speed:g} m/s, "
                f"{passive[key]:.4g}, exceeds the paper's bound ({what}, {bound:.4g}) and no "
                "gain on the grid meets it with the other rules: the LQR search holds it at "
                "or below passive instead"
            )
    return paper, dataclasses.replace(paper, **given), tuple(reasons)


@functools.lru_cache(maxsize=32)
def tuned_lqr(vehicle: VehicleParams, road_class: str, speed: float, limit: float,
              max_crossover: float = math.inf) -> tuple[LQRWeightSearch, tuple[str, ...]]:
    """The LQR weights of the normalised grid search for a vehicle, road and actuator.

    :func:`~suspension_ocp.synthesis.lqr_tuning.search_lqr_weights` on the
    ideal-force quarter car of ``vehicle``, scored on the ISO 8608 road of
    ``road_class`` at ``speed``, with the margin floor GM 6 dB, PM 45 deg, delay
    5 ms and a ceiling on the last gain crossover (the designs pass the force
    loop's ``k_p``, the hydraulic mode, over :data:`FORCE_LOOP_CROSSOVER_RATIO`).
    Its grid is relative to the passive RMS of each output, so it serves any
    vehicle. The goal, in stages, the first that leaves a design:

    1. every indicator at most :data:`LQR_MAX_RATIO` of passive, within the
       paper's 3-sigma bounds for this vehicle and the actuator's authority
       ``limit`` (:func:`lqr_bounds`);
    2. the same with the bounds the passive car already exceeds relaxed to its
       RMS;
    3. the body acceleration alone below passive, within the paper's bounds
       where the passive car meets them and within :data:`RELAXED_BOUND_FACTOR`
       times its RMS where it does not (a heavily damped vehicle, whose passive
       suspension no gain on the grid beats in all three).

    Then the design bump (the study's 0.11 m x 0.6 m cosine at ``speed``,
    :func:`~suspension_ocp.synthesis.bump_response.bump_rms`, exact on the
    linear car): where the design leaves a bump ratio above
    :data:`LQR_MAX_RATIO`, the search is redone minimising the worst of the
    six ratios, road and bump
    (:func:`~suspension_ocp.synthesis.lqr_bump_tuning.search_lqr_weights_with_bump`,
    the same bounds, margins and ceiling), and its design is taken where it
    keeps all six below 1; else the one-road design stays, with a note naming
    its bump ratios. A random road's stationary score does not see a short
    bump: the shipped car's class-C design at 15 m/s is 6 % worse than passive
    on the bump's body acceleration, the two-road design 0.7 % better on all
    six (docs/design-rules.md, "LQR weights").

    Parameters
    ----------
    vehicle : VehicleParams
        The vehicle (hashable: results are cached).
    road_class : str
        ISO 8608 class ``"A"`` .. ``"H"``.
    speed : float
        Design speed (m/s).
    limit : float
        Force authority (N), :func:`force_limit`.
    max_crossover : float
        Ceiling on the outer crossover (rad/s).

    Returns
    -------
    search : LQRWeightSearch
    notes : tuple of str
        What stage 2 or 3 gave up, or that the bump stayed worse than passive,
        for ``Design.notes`` (empty at stage 1 and where the two-road search
        succeeded: ``search.bump_rms`` is then set).
    """
    # the grid search, 3-4 s a design: kept across processes (sim/memo.py)
    return memoized("tuned_lqr", (vehicle, road_class, float(speed), float(limit),
                                  float(max_crossover)),
                    lambda: _tuned_lqr(vehicle, road_class, speed, limit, max_crossover))


def _tuned_lqr(vehicle: VehicleParams, road_class: str, speed: float, limit: float,
               max_crossover: float) -> tuple[LQRWeightSearch, tuple[str, ...]]:
    """:func:`tuned_lqr` computed."""
    sys = quarter_car(vehicle).linearize()
    paper, relaxed, reasons = lqr_bounds(vehicle, road_class, speed, limit)
    common = dict(roughness=road_class, speed=speed, max_crossover_frequency=max_crossover)
    all_three = dict.fromkeys(("body_accel", "suspension_deflection", "dynamic_tire_load"),
                              LQR_MAX_RATIO)
    try:
        found = search_lqr_weights(sys, bounds=paper, max_ratios=all_three, **common)
        return _with_bump(sys, found, paper, speed, common, ())
    except InfeasibleDesignError:
        pass
    if reasons:
        try:
            found = search_lqr_weights(sys, bounds=relaxed, max_ratios=all_three, **common)
            return _with_bump(sys, found, relaxed, speed, common, reasons)
        except InfeasibleDesignError:
            pass
    # stage 3: a bound the passive car already breaks may rise a little above passive
    loose = dataclasses.replace(relaxed, **{
        k: RELAXED_BOUND_FACTOR * getattr(relaxed, k)
        for k in ("suspension_deflection", "dynamic_tire_load")
        if getattr(relaxed, k) > getattr(paper, k)})
    found = search_lqr_weights(sys, bounds=loose, max_ratios={"body_accel": LQR_MAX_RATIO},
                               **common)
    worse = [k for k in ("suspension_deflection", "dynamic_tire_load")
             if found.rms[k] > LQR_MAX_RATIO * found.passive_rms[k]]
    goal = ("no LQR weight on the grid reduces all three indicators against passive for this "
            "vehicle (its passive suspension is close to the best a state feedback does on "
            "all three); the search reduced the body acceleration, keeping "
            + " and ".join(f"{k} at {found.rms[k] / found.passive_rms[k]:.3f} x passive"
                           for k in worse) + " within their bounds (the paper's, or "
            f"{RELAXED_BOUND_FACTOR:g} x passive where passive breaks them)") if worse else ""
    return _with_bump(sys, found, loose, speed, common, reasons + ((goal,) if goal else ()))


def _with_bump(sys: LinearSystem, found: LQRWeightSearch, bounds: RMSBounds, speed: float,
               common: dict, notes: tuple[str, ...]) -> tuple[LQRWeightSearch, tuple[str, ...]]:
    """The one-road design, or the two-road one where the former loses on the bump."""
    zero = np.zeros((1, sys.n_states))
    passive = bump_rms(sys, zero, speed=speed)
    got = bump_rms(sys, found.K, speed=speed)
    ratios = {k: got[k] / passive[k] for k in BUMP_QUANTITIES}
    if max(ratios.values()) <= LQR_MAX_RATIO:
        return found, notes
    text = ", ".join(f"{k} {v:.3f}" for k, v in ratios.items())
    try:
        both = search_lqr_weights_with_bump(sys, bounds=bounds, max_ratio=1.0,
                                            start=found.relative_weights, **common)
    except InfeasibleDesignError as exc:
        return found, notes + (
            f"the class design's RMS ratios to passive on the design bump ({text}) exceed "
            f"{LQR_MAX_RATIO:g}, and the two-road search found no better: {exc}",)
    # a design, not a compromise: Design.notes says why (LQRWeightSearch.bump_rms is set)
    return both, notes



def fpl_washout_frequency(vehicle: VehicleParams) -> float:
    """Washout corner (Hz) of the FPL's body-displacement signal and position integral.

    ``WASHOUT_RATIO`` (0.12) times the passive body mode (0.30 Hz for the
    truck): an inertial displacement is known only above such a corner (it is
    integrated from an accelerometer), and without it the loop holds the body
    against the road's long waves. Tied to the body mode, it keeps the same
    phase lead there on every vehicle.

    Parameters
    ----------
    vehicle : VehicleParams
        The vehicle.

    Returns
    -------
    float
        Hz.
    """
    return WASHOUT_RATIO * passive_body_mode_hz(vehicle)


def fpl_impedance(vehicle: VehicleParams) -> tuple[ImpedanceParams, str]:
    """Impedance (35) by the paper's rule (37)-(38), in the vehicle's scale.

    :func:`~suspension_ocp.control.impedance.select_impedance` with the
    vehicle's figures: the largest dynamic load the static wheel load
    ``(m_s + m_u) g`` (the tire stays on the road), the largest correction half
    the travel limit, the slowest pole :data:`IMPEDANCE_FREQUENCY_RATIO` times
    the passive body mode, and the band of interest from the body mode to the
    wheel mode (:func:`wheel_mode_hz`), where the dynamic load has its energy.

    Parameters
    ----------
    vehicle : VehicleParams
        The vehicle.

    Returns
    -------
    params : ImpedanceParams
    reasoning : str
    """
    f_b = passive_body_mode_hz(vehicle)
    return select_impedance(
        body_mode_hz=f_b,
        peak_dynamic_load=vehicle.static_wheel_load,
        max_correction=0.5 * vehicle.travel_limit,
        frequency_ratio=IMPEDANCE_FREQUENCY_RATIO,
        band_hz=(f_b, wheel_mode_hz(vehicle)),
    )


def fpl_position_gains(vehicle: VehicleParams, *, limit: float,
                       washout_frequency: float) -> tuple[FuzzyPIDGains, str]:
    """Fuzzy-PID gains (39)-(41) of the FPL's position loop, from the vehicle.

    With ``omega_b`` the passive body mode (rad/s) and ``m_s`` the sprung mass:

    * ``K_d0 = 2 SKYHOOK_DAMPING_RATIO m_s omega_b``: on the washed-out body
      displacement the derivative term is a skyhook damper adding that damping
      ratio to the body mode; it trades body acceleration and tire load against
      deflection;
    * ``K_p0 = POSITION_STIFFNESS_RATIO m_s omega_b^2``,
      ``K_i0 = POSITION_INTEGRAL_RATIO m_s omega_b^3`` (the integral leaks at
      the washout corner);
    * corrections ``q = K0 / 12`` (+/-50 % over the fuzzy universe);
    * quantisation: ``k_e = 6 / e_edge`` with ``e_edge`` =
      :data:`ERROR_EDGE_FRACTION` of the travel limit, ``k_ec = 6 / (e_edge
      omega_b)``: the errors the loop sees at the body mode span the universe;
    * derivative filter ``T_f = 1 / (1.5 omega_w)`` with ``omega_w`` the wheel
      mode: it passes the body motion and filters above wheel hop;
    * force limit: the actuator's authority.

    Parameters
    ----------
    vehicle : VehicleParams
        The vehicle.
    limit : float
        The force limit (N), :func:`force_limit`.
    washout_frequency : float
        Leak corner of the integral (Hz), :func:`fpl_washout_frequency`.

    Returns
    -------
    gains : FuzzyPIDGains
    reasoning : str
    """
    w_b = 2.0 * math.pi * passive_body_mode_hz(vehicle)
    w_w = 2.0 * math.pi * wheel_mode_hz(vehicle)
    m_s = vehicle.sprung_mass
    kp0 = POSITION_STIFFNESS_RATIO * m_s * w_b**2
    ki0 = POSITION_INTEGRAL_RATIO * m_s * w_b**3
    kd0 = 2.0 * SKYHOOK_DAMPING_RATIO * m_s * w_b
    e_edge = ERROR_EDGE_FRACTION * vehicle.travel_limit
    q = FUZZY_CORRECTION_FRACTION
    gains = FuzzyPIDGains(
        proportional_gain=kp0,
        integral_gain=ki0,
        derivative_gain=kd0,
        proportional_correction=q * kp0,
        integral_correction=q * ki0,
        derivative_correction=q * kd0,
        error_quantization=6.0 / e_edge,
        error_rate_quantization=6.0 / (e_edge * w_b),
        force_limit=limit,
        derivative_filter_time=1.0 / (DERIVATIVE_FILTER_RATIO * w_w),
        integral_leak_frequency=washout_frequency,
    )
    reasoning = (
        f"body mode {w_b:.4g} rad/s, wheel mode {w_w:.4g} rad/s: K_p0 = {kp0:.4g} N/m, "
        f"K_i0 = {ki0:.4g} N/(m s), K_d0 = {kd0:.4g} N s/m (skyhook zeta "
        f"{SKYHOOK_DAMPING_RATIO:g}); universe edge at {1e3 * e_edge:.3g} mm and "
        f"{e_edge * w_b:.3g} m/s; T_f = {1e3 * gains.derivative_filter_time:.3g} ms; "
        f"force limit {limit:.4g} N"
    )
    return gains, reasoning


def force_loop_gain(plant: Plant, *, outer_crossover: float) -> tuple[float, str]:
    """``k_p`` (1/s) of the inner force loop (27): the hydraulic mode, or faster than the wheel.

    The force loop inverts the valve and chamber equations, so its error decays
    as ``exp(-k_p t)``, a lag ``k_p / (s + k_p)`` to the outer loop. Two
    rules, the larger wins:

    * the coupled hydraulic mode ``omega_h`` (:func:`hydraulic_mode`), the
      bandwidth of the oil spring against the load;
    * :data:`FORCE_LOOP_WHEEL_RATIO` (4) times the wheel-hop mode
      (:func:`wheel_mode_hz`), so that the force arrives at the wheel hop, where
      the designs make their tire-load and bump gains, lagging 14 deg at most.

    The truck's hydraulic mode is 295 1/s and its wheel hop 133 rad/s, so
    ``k_p = 532`` 1/s (the spool-command gain margin rises from 7.3 to 18 dB,
    its delay margin falls from 3.4 to 2.2 ms against the 1 ms floor); the
    shipped car's are 116 1/s and 74 rad/s, ``k_p = 297`` 1/s. It must also be
    fast against the outer loop: at least :data:`FORCE_LOOP_CROSSOVER_RATIO`
    times its last gain crossover, which :func:`tuned_lqr` keeps by its
    ceiling; the reasoning says when that is not met.

    Parameters
    ----------
    plant : Plant
        The hydraulic quarter car
        (:func:`~suspension_ocp.models.coupled.hydraulic_quarter_car`).
    outer_crossover : float
        The outer loop's last gain crossover (rad/s) on the ideal-force car
        (:func:`~suspension_ocp.synthesis.lqr_tuning.highest_crossover` of its
        LQR); NaN if unknown.

    Returns
    -------
    k_p : float
        1/s.
    reasoning : str
    """
    omega_h = _oscillatory_mode(plant)
    omega_w = 2.0 * math.pi * wheel_mode_hz(plant.params["vehicle"])
    k_p = max(omega_h, FORCE_LOOP_WHEEL_RATIO * omega_w)
    text = (f"force loop k_p = {k_p:.4g} 1/s, the larger of the coupled hydraulic mode "
            f"({omega_h:.4g} 1/s, {omega_h / (2 * math.pi):.3g} Hz) and "
            f"{FORCE_LOOP_WHEEL_RATIO:g} x the wheel hop ({omega_w:.4g} rad/s)")
    if math.isfinite(outer_crossover) and outer_crossover > 0:
        ratio = k_p / outer_crossover
        text += (f", {ratio:.3g} x the outer loop's last crossover "
                 f"({outer_crossover:.3g} rad/s)")
        if ratio < FORCE_LOOP_CROSSOVER_RATIO:
            text += (f"; BELOW the {FORCE_LOOP_CROSSOVER_RATIO:g} x rule: the outer margins "
                     "will shrink behind the force loop")
    return k_p, text
