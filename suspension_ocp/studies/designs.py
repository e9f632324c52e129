"""Named designs: a plant and a controller built from parameters in one call.

This is the one place where "passive", "lqr", "lqg" and "fpl" are put
together, so the CLI, the paper study, notebooks and tests all run the same
designs. Every active design drives the valve-controlled cylinder through the
inner force loop (27) unless ``ideal_force=True``, in which case the same
outer controller drives an ideal force actuator on the quarter car.

Design choices (each one is printed in ``Design.notes``):

- Force loop gain ``k_p = 300 1/s`` (time constant 3.3 ms): about 16 times the
  LQR's crossover (18 rad/s) and above the wheel-hop mode (133 rad/s), so the
  outer designs, made for an ideal force, keep their margins behind it.
- Sampling (docs/simulation.md): outer controllers at :data:`OUTER_PERIOD`
  (1 ms, the paper's 1 kHz), the inner force loop at :data:`FORCE_LOOP_PERIOD`
  (0.5 ms: its force step stays within 3 % of ``1/k_p``; at 1 ms it is 11 %
  slow with 5 % overshoot), a multi-rate cascade. The plant step is chosen by
  :func:`~suspension_ocp.sim.steps.choose_step` (ROS2, convergence check);
  0.5 ms for the paper's vehicle. On the ideal-force car everything runs at
  1 ms, integrated exactly.
- LQR weights: :func:`~suspension_ocp.synthesis.lqr_tuning.search_lqr_weights` (the
  paper's NSGA-II stand-in) for class C at 10 m/s, used at every speed, as the
  paper uses one LQR for its speed sweep.
- The demand of every outer controller is clipped at the cylinder's
  incremental authority (86 kN either way about the static load).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from typing import Any

from ..control.base import Controller, cascade
from ..control.passive import ideal_force as ideal_force_block
from ..control.passive import passive
from ..control.state_feedback import lqg, state_feedback
from ..exceptions import ControllerError, ParameterError
from ..models.hydraulic.params import ActuatorParams
from ..models.linear import LinearSystem
from ..models.plant import Plant
from ..models.quarter_car import check_tire, quarter_car
from ..params import DEFAULT_FORCE_AUTHORITY, VehicleParams
from ..road import road_roughness
from ..synthesis.h2 import RMSBounds
from ..synthesis.kalman import discrete_kalman, road_velocity_intensity
from ..synthesis.lqr import LQRResult, paper_lqr
from ..synthesis.lqr_tuning import search_lqr_weights
from ..validation import check_bool, check_instance, check_number

__all__ = ["Design", "DESIGNS", "build_design", "design_names", "FORCE_LOOP_GAIN",
           "OUTER_PERIOD", "FORCE_LOOP_PERIOD", "IDEAL_PERIOD", "tuned_lqr"]

FORCE_LOOP_GAIN = 300.0
"""k_p of the inner force loop (27) (1/s); see the module docstring."""

IDEAL_PERIOD = 1e-3
"""Controller period and integration step on the ideal-force quarter car (s)."""

OUTER_PERIOD = 1e-3
"""Period of the outer controllers (LQR, LQG, FPL) on the hydraulic plant (s): 1 kHz."""

FORCE_LOOP_PERIOD = 5e-4
"""Period of the inner force loop (s); chosen by measurement (docs/simulation.md)."""


@dataclasses.dataclass(frozen=True)
class Design:
    """A plant, its controller, and the simulation step the pair needs.

    Attributes
    ----------
    name : str
    plant : Plant
        What :func:`~suspension_ocp.sim.simulate.simulate` runs.
    controller : Controller
        Built for ``plant``.
    dt : float
        Plant integration step (s): on the hydraulic plant the one
        :func:`~suspension_ocp.sim.steps.choose_step` finds (``integrator="auto"``,
        ROS2); on the quarter car the controller period (exact integration).
    margin_plant : LinearSystem or None
        The ideal-force quarter car, linearised: the plant seen from the force
        command, where stability margins are evaluated.
    margin_controller : Controller or None
        The outer controller (force command out) built for ``margin_plant``.
    notes : tuple of str
        Design choices worth printing next to results.
    """

    name: str
    plant: Plant
    controller: Controller
    dt: float
    margin_plant: LinearSystem | None = None
    margin_controller: Controller | None = None
    notes: tuple[str, ...] = ()


def tuned_lqr(vehicle: VehicleParams, road_class: str = "C", speed: float = 10.0) -> LQRResult:
    """The paper-style LQR baseline: weights from the grid search, as an :class:`LQRResult`.

    Parameters
    ----------
    vehicle : VehicleParams
        The vehicle (results are cached per vehicle, class and speed).
    road_class : str
        ISO 8608 class of the design road.
    speed : float
        Design speed (m/s).

    Returns
    -------
    LQRResult
    """
    check_instance("vehicle", vehicle, VehicleParams, error=ParameterError)
    road_class = _road_letter(road_class)
    speed = check_number("speed", speed, "m/s", error=ParameterError)
    return _tuned_lqr(vehicle, road_class, speed)


def _road_letter(road_class: Any) -> str:
    """The ISO class letter of ``road_class`` (``"c"``, ``"iso-c"`` -> ``"C"``), checked."""
    road_roughness(road_class)
    return road_class.strip().upper().removeprefix("ISO-")


@functools.lru_cache(maxsize=16)
def _tuned_lqr(vehicle: VehicleParams, road_class: str, speed: float) -> LQRResult:
    sys = quarter_car(vehicle).linearize()
    found = search_lqr_weights(sys, roughness=road_class, speed=speed,
                               bounds=RMSBounds.paper(vehicle))
    w = found.weights
    return paper_lqr(sys, q1=w["q1"], q2=w["q2"], q3=w["q3"], q4=w["q4"], r=w["r"])


def _lqr_outer(plant: Plant, vehicle: VehicleParams, speed: float, road_class: str,
               period: float) -> Controller:
    return state_feedback(plant, tuned_lqr(vehicle), period=period,
                          force_limit=DEFAULT_FORCE_AUTHORITY, name="lqr")


def _lqg_outer(plant: Plant, vehicle: VehicleParams, speed: float, road_class: str,
               period: float) -> Controller:
    sys = quarter_car(vehicle).linearize()
    kf = discrete_kalman(sys, period=period,
                         process_noise=road_velocity_intensity(road_class, speed))
    return lqg(plant, lqr_result=tuned_lqr(vehicle), kalman_result=kf, period=period,
               force_limit=DEFAULT_FORCE_AUTHORITY, name="lqg")


FPL_POSITION_GAINS = dict(proportional_gain=5e4, integral_gain=1e5, derivative_gain=2.5e4)
"""K_p0 (N/m), K_i0 (N/(m s)), K_d0 (N s/m) of the FPL's fuzzy-PID position loop.

Chosen by a sweep on the ideal-force car (class C road and bump, 10 m/s, and
the stationary linearised loop; see docs/architecture.md): on the body
displacement the derivative term acts as a skyhook damper, trading body
acceleration and tire load against suspension deflection; K_d0 = 2.5e4 N s/m
keeps the deflection at least ~25 % below passive on both roads. Corrections
q = K0 / 12 (each gain varies by +/-50 % over the fuzzy universe).
"""

FPL_WASHOUT_HZ = 0.3
"""Washout of the body displacement and leak of the position integral (Hz).

The position loop reads the body displacement through a first-order
high-pass: an inertial displacement comes from integrating an accelerometer
and is only known above such a corner. Without it the loop holds the body
against the road's long waves (f0 = 0.01 Hz, about 6 cm RMS at 10 m/s): the
stationary linearised loop then shows 30 mm RMS deflection and 170 kN RMS
force, which a 10 s record starting on a level road hides. The integral leaks
at the same corner, since a high-passed signal has no DC for it to remove.
"""


def _fpl_outer(plant: Plant, vehicle: VehicleParams, speed: float, road_class: str,
               period: float) -> Controller:
    from ..control.fpl import fpl
    from ..control.fuzzy_pid import FuzzyPIDGains, fuzzy_pid
    from ..control.impedance import ImpedanceParams, impedance

    g = FPL_POSITION_GAINS
    gains = dataclasses.replace(
        FuzzyPIDGains.default(), **g,
        proportional_correction=g["proportional_gain"] / 12,
        integral_correction=g["integral_gain"] / 12,
        derivative_correction=g["derivative_gain"] / 12,
        integral_leak_frequency=FPL_WASHOUT_HZ,
    )
    return fpl(
        plant,
        lqg=_lqg_outer(plant, vehicle, speed, road_class, period),
        impedance=impedance(plant, ImpedanceParams.default(), period=period),
        position=fuzzy_pid(plant, gains, period=period, measured="body_displacement"),
        force_limit=DEFAULT_FORCE_AUTHORITY,
        washout_frequency=FPL_WASHOUT_HZ,
    )


OUTER: dict[str, Callable[..., Controller]] = {
    "lqr": _lqr_outer, "lqg": _lqg_outer, "fpl": _fpl_outer,
}
"""Outer (force-demand) controllers ``(plant, vehicle, speed, road_class, period)``."""


def _passive(vehicle, actuator, speed, road_class, ideal_force, tire) -> Design:
    plant = quarter_car(vehicle, tire=tire)
    return Design("passive", plant, passive(plant, period=IDEAL_PERIOD), IDEAL_PERIOD,
                  notes=("passive suspension (1): spring k_s and damper c_s only",))


def _active(name: str):
    def build(vehicle, actuator, speed, road_class, ideal_force, tire) -> Design:
        outer = OUTER[name]
        qc = quarter_car(vehicle)
        margin_ctrl = outer(qc, vehicle, speed, road_class, IDEAL_PERIOD)
        margin_plant = qc.linearize()
        if ideal_force:
            # Same output labels for every tire model: the controller carries over.
            plant = qc if tire == "linear" else quarter_car(vehicle, tire=tire)
            ctrl = cascade(margin_ctrl, ideal_force_block(plant, period=IDEAL_PERIOD), name=name)
            return Design(name, plant, ctrl, IDEAL_PERIOD, margin_plant, margin_ctrl,
                          notes=(f"{name} on an ideal force actuator",))
        from ..control.force_loop import force_loop
        from ..models.coupled import hydraulic_quarter_car
        from ..sim.steps import choose_step

        plant = hydraulic_quarter_car(vehicle, actuator, tire=tire)
        ctrl = cascade(outer(plant, vehicle, speed, road_class, OUTER_PERIOD),
                       force_loop(plant, k_p=FORCE_LOOP_GAIN, period=FORCE_LOOP_PERIOD),
                       name=name)
        choice = choose_step(plant, ctrl, speed=speed)
        return Design(name, plant, ctrl, choice.dt, margin_plant, margin_ctrl, notes=(
            f"{name} force demand through the inner force loop (k_p = "
            f"{FORCE_LOOP_GAIN:g} 1/s) and the valve-controlled cylinder",
            f"outer controller every {OUTER_PERIOD * 1e3:g} ms, force loop every "
            f"{FORCE_LOOP_PERIOD * 1e3:g} ms; plant step {choice.dt * 1e3:g} ms "
            f"({choice.integrator}, chosen by a convergence check: halving it changes "
            f"the RMS indicators by <= {choice.tolerance:.2%})",
        ))
    return build


DESIGNS: dict[str, Callable[..., Design]] = {
    "passive": _passive,
    "lqr": _active("lqr"),
    "lqg": _active("lqg"),
    "fpl": _active("fpl"),
}
"""Registry of design builders ``(vehicle, actuator, speed, road_class, ideal_force, tire)``."""


def design_names() -> list[str]:
    """Names accepted by :func:`build_design`."""
    return list(DESIGNS)


def build_design(
    name: str,
    *,
    vehicle: VehicleParams | None = None,
    actuator: Any = None,
    speed: float = 10.0,
    road_class: str = "C",
    ideal_force: bool = False,
    tire: str = "linear",
) -> Design:
    """Build a named design for a vehicle (default: the paper's Table 4).

    Parameters
    ----------
    name : str
        One of :func:`design_names`.
    vehicle : VehicleParams, optional
    actuator : ActuatorParams, optional
        Hydraulic actuator parameters of the active designs (default the
        documented defaults of :class:`~suspension_ocp.models.hydraulic.ActuatorParams`).
    speed : float
        Vehicle speed (m/s) the design is tuned for (road noise intensity of the LQG).
    road_class : str
        ISO 8608 class the design is tuned for.
    ideal_force : bool
        Drive an ideal force actuator instead of the hydraulic cylinder.
    tire : str
        ``"linear"`` (the paper's tire, which also pulls) or ``"unilateral"``
        (it leaves the road instead); the designs themselves are made on the
        linear model either way.

    Returns
    -------
    Design

    Raises
    ------
    ControllerError
        For an unknown ``name`` or an ``ideal_force`` that is not a bool.
    ParameterError
        For a ``vehicle``, ``actuator``, ``speed`` or ``tire`` of the wrong type or
        out of range.
    RoadError
        For an unknown ``road_class``.
    """
    if not isinstance(name, str) or name not in DESIGNS:
        raise ControllerError(
            f"unknown controller {name!r}; valid controllers are: {', '.join(DESIGNS)}"
        )
    vehicle = check_instance("vehicle", vehicle, VehicleParams, optional=True,
                             error=ParameterError) or VehicleParams.paper()
    check_instance("actuator", actuator, ActuatorParams, optional=True, error=ParameterError)
    speed = check_number("speed", speed, "m/s", error=ParameterError)
    road_class = _road_letter(road_class)
    ideal_force = check_bool("ideal_force", ideal_force, error=ControllerError)
    check_tire(tire)
    return DESIGNS[name](vehicle, actuator, speed, road_class, ideal_force, tire)
