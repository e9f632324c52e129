"""Named designs: a plant and a controller built for any vehicle in one call.

This is the one place where "passive", "lqr", "lqg" and "fpl" are put
together, so the CLI, the paper study, notebooks and tests all run the same
designs. Every active design drives the valve-controlled cylinder through the
inner force loop (27) unless ``ideal_force=True``, in which case the same
outer controller drives an ideal force actuator on the quarter car.

Every number comes from the vehicle, its actuator, the design road, or the
user (:func:`build_design`'s keywords, or a design file): nothing is the
paper's truck's unless the vehicle is. The rules that fill what the user does
not give are :mod:`~suspension_ocp.studies.design_rules` (``docs/design-rules.md``):

- the actuator: Table 4's for the paper's truck, else the one in the vehicle
  file, else one sized for the vehicle
  (:func:`~suspension_ocp.models.hydraulic.sizing.size_actuator`); a given one
  is checked against the vehicle
  (:func:`~suspension_ocp.models.hydraulic.sizing.check_actuator`), its
  warnings issued as :class:`DesignWarning` and kept in ``Design.notes``;
- the force limit of every demand: the actuator's incremental authority;
- the LQR weights: the normalised grid search for the design road and speed;
- the FPL's impedance, position gains and washout from the body and wheel
  modes, the travel and the static wheel load;
- the force-loop gain from the coupled hydraulic mode and the outer crossover.
- Sampling (docs/simulation.md): outer controllers at :data:`OUTER_PERIOD`
  (1 ms, the paper's 1 kHz), the inner force loop at :data:`FORCE_LOOP_PERIOD`
  (0.5 ms: its force step stays within 3 % of ``1/k_p``; at 1 ms it is 11 %
  slow with 5 % overshoot), a multi-rate cascade. The plant step is chosen by
  :func:`~suspension_ocp.sim.steps.choose_step` (ROS2, convergence check);
  on the ideal-force car everything runs at 1 ms, integrated exactly.

A :class:`Design` keeps its resolved choices (:class:`DesignSpec`), writes them
to a design file (:meth:`Design.save`) and rebuilds from one
(:meth:`Design.load`); :meth:`Design.closed_loop` gives its linear closed loop
from a physical road input.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..control.base import Controller, cascade
from ..control.fuzzy_pid import FuzzyPIDGains
from ..control.impedance import ImpedanceParams
from ..control.passive import ideal_force as ideal_force_block
from ..control.passive import passive
from ..control.state_feedback import lqg, state_feedback
from ..exceptions import ControllerError, InfeasibleDesignError, ParameterError
from ..models.hydraulic.params import ActuatorParams
from ..models.hydraulic.sizing import check_actuator, size_actuator
from ..models.linear import LinearSystem, resolvent
from ..models.plant import Plant
from ..models.quarter_car import check_tire, quarter_car
from ..params import VehicleParams
from ..road import road_roughness
from ..synthesis.closed_loop import (
    ROAD_INPUTS,
    discrete_closed_loop,
    road_input_form,
    road_rate_outputs,
)
from ..synthesis.kalman import discrete_kalman, road_velocity_intensity
from ..synthesis.lqr import LQRResult, paper_lqr
from ..synthesis.lqr_tuning import highest_crossover, weight_scales
from ..validation import check_number
from . import design_rules as rules
from .design_file import (
    DesignSpec,
    LQRWeights,
    StateFeedbackGain,
    params_from_table,
    read_design_file,
    write_design_file,
)

__all__ = ["Design", "DesignSpec", "DesignWarning", "DESIGNS", "build_design",
           "design_names", "IDEAL_PERIOD", "OUTER_PERIOD", "FORCE_LOOP_PERIOD",
           "FORCE_LOOP_GAIN", "tuned_lqr"]

FORCE_LOOP_GAIN = 300.0
"""Reference force-loop gain k_p of (27) (1/s) where no design is at hand (the actuator
report's force step, the tuner's first-order lag model): the paper's truck's hydraulic
mode (296 1/s) to two figures. A design takes its own from
:func:`~suspension_ocp.studies.design_rules.force_loop_gain` (532 1/s for the truck, four
times its wheel hop), recorded in ``Design.spec.force_loop_gain``."""

OUTER_PERIOD = 1e-3
"""Period of the outer controllers (LQR, LQG, FPL) on the hydraulic plant (s): 1 kHz."""

FORCE_LOOP_PERIOD = 5e-4
"""Period of the inner force loop (s); chosen by measurement (docs/simulation.md)."""

IDEAL_PERIOD = 1e-3
"""Controller period and integration step on the ideal-force quarter car (s)."""

_ACTIVE = ("lqr", "lqg", "fpl")


class DesignWarning(UserWarning):
    """A design was built, but with an actuator or a rule outside its intended range."""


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
        Plant integration step (s) that resolves the plant's fastest mode.
    margin_plant : LinearSystem or None
        The ideal-force quarter car, linearised: the plant seen from the force
        command, where stability margins are evaluated.
    margin_controller : Controller or None
        The outer controller (force command out) built for ``margin_plant``.
    notes : tuple of str
        Design choices worth printing next to results, each with its reason.
    spec : DesignSpec or None
        Every choice, resolved: :meth:`save` writes it, :meth:`load` rebuilds
        from it.
    """

    name: str
    plant: Plant
    controller: Controller
    dt: float
    margin_plant: LinearSystem | None = None
    margin_controller: Controller | None = None
    notes: tuple[str, ...] = ()
    spec: DesignSpec | None = None

    def save(self, path: str | Path) -> Path:
        """Write the design's choices to a design file (TOML, every table complete).

        Parameters
        ----------
        path : str or Path
            Output file (overwritten).

        Returns
        -------
        Path
        """
        if self.spec is None:
            raise ControllerError(f"design {self.name!r} holds no spec; build it with "
                                  "build_design()")
        return write_design_file(path, self.spec)

    @classmethod
    def load(cls, path: str | Path) -> Design:
        """Rebuild a design from a design file (:meth:`save`, or written by hand).

        Parameters
        ----------
        path : str or Path
            The file; every table and key is checked (see
            :mod:`~suspension_ocp.studies.design_file`).

        Returns
        -------
        Design
        """
        spec = read_design_file(path)
        return build_design(spec.name, **spec.build_arguments())

    def closed_loop(self, road_input: str = "height") -> LinearSystem:
        """The linear closed loop from a physical road input to every output.

        The plant is linearised at its equilibrium (``plant.linearize()``) and
        the controller at its operating point (``controller.linearize()``);
        :func:`~suspension_ocp.synthesis.closed_loop.discrete_closed_loop` joins
        them with the simulator's timing, so the loop is discrete at the
        controller's period. The passive design has no sampled part and its
        loop is the continuous plant.

        The road input is physical
        (:func:`~suspension_ocp.synthesis.closed_loop.road_input_form`):

        * ``"height"``: a road of height ``z_r`` (m), its velocity implied and
          the road held over each period. A step gives the static response
          (body and wheel rise by the step, deflections return to zero). The
          outputs with a direct road-velocity term, the dynamic tire load when
          the tire has damping (``-c_t s z_r``, improper), are left out of this
          state-space form; :meth:`frequency_response` has them exactly.
        * ``"velocity"``: a road of velocity ``dz_r`` (m/s), its height
          integrated in the state ``road_height [m]`` (a pole at ``s = 0`` or
          ``z = 1`` that belongs to the road, not to the loop). Every output.

        ``.to_control()`` gives the python-control ``StateSpace``.

        Parameters
        ----------
        road_input : str
            ``"height"`` (default) or ``"velocity"``.

        Returns
        -------
        LinearSystem
            No control input; one disturbance (the road input); outputs the
            plant's outputs, then the command (``command.<plant input>``).
        """
        if road_input not in ROAD_INPUTS:
            raise ControllerError(
                f"road_input must be one of {', '.join(ROAD_INPUTS)}; got {road_input!r}"
            )
        lin = self.plant.linearize()
        form = road_input_form(lin, road_input)
        if self.name == "passive":
            loop = dataclasses.replace(form, B=np.zeros((form.n_states, 0)),
                                       D=np.zeros((form.C.shape[0], 0)), input_names=())
        else:
            loop = discrete_closed_loop(form, self.controller.linearize())
        if road_input == "height":
            drop = set(road_rate_outputs(lin))
            keep = [n for n in loop.output_names if n not in drop]
            loop = loop.select_outputs(keep)
        return loop

    def frequency_response(self, omega: Any, *, road_input: str = "height") -> dict[str, Any]:
        """Frequency response of every output to a physical road input, exactly.

        From the velocity form of :meth:`closed_loop` (every output proper),
        evaluated at ``s = j omega`` (the passive design) or ``z = exp(j omega
        T)`` (a sampled loop, the road velocity held over each period); the
        response to the road height is ``j omega`` times it, the improper tire
        load included.

        Parameters
        ----------
        omega : float or array_like
            Angular frequencies (rad/s), > 0 (below the Nyquist frequency for a
            sampled loop).
        road_input : str
            ``"height"`` (per m of road height) or ``"velocity"`` (per m/s).

        Returns
        -------
        dict of str to ndarray
            ``{output label: complex response}`` for every output of the
            velocity form.
        """
        if road_input not in ROAD_INPUTS:
            raise ControllerError(
                f"road_input must be one of {', '.join(ROAD_INPUTS)}; got {road_input!r}"
            )
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        if not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise ControllerError(f"omega must be finite and > 0 rad/s; got {omega!r}")
        sys = self.closed_loop("velocity")
        if sys.is_discrete:
            if np.any(w * sys.period >= np.pi):
                raise ControllerError(
                    f"omega must be below the Nyquist frequency pi / T = "
                    f"{np.pi / sys.period:.4g} rad/s of the sampled loop"
                )
            points = np.exp(1j * w * sys.period)
        else:
            points = 1j * w
        x = resolvent(sys.A, np.asarray(sys.E)[:, :1], points)[:, :, 0]
        out = (x @ np.asarray(sys.C).T).T + np.asarray(sys.F)[:, :1]
        if road_input == "height":
            out = out * (1j * w)[None, :]
        return {name: out[i] for i, name in enumerate(sys.output_names)}


# ----------------------------------------------------------------- construction


def _lqr_result(vehicle: VehicleParams, weights: Mapping[str, float]) -> LQRResult:
    sys = quarter_car(vehicle).linearize()
    w = weights
    return paper_lqr(sys, q1=w["q1"], q2=w["q2"], q3=w["q3"], q4=w["q4"], r=w["r"])


def _lqr_gain(spec: DesignSpec) -> Any:
    """The ``lqr`` design's gain: the spec's own (a saved tuned design) or its LQR's."""
    if spec.gain is not None:
        return np.array([spec.gain.as_row()])
    return _lqr_result(spec.vehicle, spec.weights)


def _lqr_outer(plant: Plant, spec: DesignSpec, limit: float, period: float) -> Controller:
    return state_feedback(plant, _lqr_gain(spec), period=period, force_limit=limit,
                          name="lqr")


def _lqg_outer(plant: Plant, spec: DesignSpec, limit: float, period: float) -> Controller:
    sys = quarter_car(spec.vehicle).linearize()
    kf = discrete_kalman(sys, period=period,
                         process_noise=road_velocity_intensity(spec.road_class, spec.speed))
    return lqg(plant, lqr_result=_lqr_result(spec.vehicle, spec.weights), kalman_result=kf,
               period=period, force_limit=limit, name="lqg")


def _fpl_outer(plant: Plant, spec: DesignSpec, limit: float, period: float) -> Controller:
    from ..control.fpl import fpl
    from ..control.fuzzy_pid import fuzzy_pid
    from ..control.impedance import impedance

    return fpl(
        plant,
        lqg=_lqg_outer(plant, spec, limit, period),
        impedance=impedance(plant, spec.impedance, period=period),
        position=fuzzy_pid(plant, spec.position_gains, period=period,
                           measured="body_displacement"),
        force_limit=limit,
        washout_frequency=spec.washout_frequency,
    )


OUTER: dict[str, Callable[..., Controller]] = {
    "lqr": _lqr_outer, "lqg": _lqg_outer, "fpl": _fpl_outer,
}
"""Outer (force-demand) controllers ``(plant, spec, force_limit, period)``."""


def _passive(spec: DesignSpec, notes: list[str]) -> Design:
    plant = quarter_car(spec.vehicle, tire=spec.tire)
    notes.insert(0, "passive suspension (1): spring k_s and damper c_s only")
    return Design("passive", plant, passive(plant, period=IDEAL_PERIOD), IDEAL_PERIOD,
                  notes=tuple(notes), spec=spec)


def _active(spec: DesignSpec, notes: list[str]) -> tuple[Design, DesignSpec]:
    name = spec.name
    outer = OUTER[name]
    limit = rules.force_limit(spec.vehicle, spec.actuator)
    qc = quarter_car(spec.vehicle)
    margin_ctrl = outer(qc, spec, limit, IDEAL_PERIOD)
    margin_plant = qc.linearize()
    notes.append(f"force demand clipped at +/-{limit:.4g} N, the actuator's incremental "
                 "authority")
    if spec.ideal_force:
        # Same output labels for every tire model: the controller carries over.
        plant = qc if spec.tire == "linear" else quarter_car(spec.vehicle, tire=spec.tire)
        ctrl = cascade(margin_ctrl, ideal_force_block(plant, period=IDEAL_PERIOD), name=name)
        notes.insert(0, f"{name} on an ideal force actuator")
        return Design(name, plant, ctrl, IDEAL_PERIOD, margin_plant, margin_ctrl,
                      notes=tuple(notes), spec=spec), spec
    from ..control.force_loop import force_loop
    from ..models.coupled import hydraulic_quarter_car
    from ..sim.steps import choose_step

    plant = hydraulic_quarter_car(spec.vehicle, spec.actuator, tire=spec.tire)
    if spec.force_loop_gain is None:
        K = _lqr_gain(spec)
        crossover = highest_crossover(margin_plant, K if spec.gain is not None else K.K)
        k_p, why = rules.force_loop_gain(plant, outer_crossover=crossover)
        spec = dataclasses.replace(spec, force_loop_gain=k_p)
        notes.append(why)
    ctrl = cascade(outer(plant, spec, limit, OUTER_PERIOD),
                   force_loop(plant, k_p=spec.force_loop_gain, period=FORCE_LOOP_PERIOD),
                   name=name)
    choice = choose_step(plant, ctrl, speed=spec.speed)
    notes.insert(0, f"{name} force demand through the inner force loop (k_p = "
                    f"{spec.force_loop_gain:.4g} 1/s) and the valve-controlled cylinder")
    notes.append(f"outer controller every {OUTER_PERIOD * 1e3:g} ms, force loop every "
                 f"{FORCE_LOOP_PERIOD * 1e3:g} ms; plant step {choice.dt * 1e3:g} ms "
                 f"({choice.integrator}, chosen by a convergence check: halving it changes "
                 f"the RMS indicators by <= {choice.tolerance:.2%})")
    return Design(name, plant, ctrl, choice.dt, margin_plant, margin_ctrl, notes=tuple(notes),
                  spec=spec), spec


DESIGNS: dict[str, str] = {
    "passive": "the passive suspension (1)",
    "lqr": "full-state LQR (30)-(34), weights from the normalised grid search",
    "lqg": "the LQR with a steady-state Kalman filter on the paper's sensors",
    "fpl": "the paper's position-force scheme: impedance, fuzzy PID and LQG (Figure 5)",
}
"""The named designs :func:`build_design` builds, with one line each."""


def design_names() -> list[str]:
    """Names accepted by :func:`build_design`."""
    return list(DESIGNS)


def _road_class(road_class: Any) -> str:
    road_roughness(road_class)  # raises RoadError naming the valid classes
    key = road_class.strip().upper()
    return key[4:] if key.startswith("ISO-") else key


def _resolve_actuator(name: str, vehicle: VehicleParams, actuator: Any,
                      notes: list[str]) -> ActuatorParams | None:
    if actuator is not None:
        actuator = params_from_table(ActuatorParams, actuator, "actuator")
        problems = check_actuator(vehicle, actuator)
        for text in problems:
            warnings.warn(text, DesignWarning, stacklevel=3)
        notes.append("actuator: given" + ("" if not problems else " (" + "; ".join(problems)
                                           + ")"))
        return actuator
    if name == "passive":
        return None
    if vehicle == VehicleParams.paper():
        notes.append("actuator: the paper's (Table 4 and the documented defaults)")
        return ActuatorParams.paper()
    sized = size_actuator(vehicle)
    notes.append("actuator: none given, sized for the vehicle (size_actuator): "
                 + "; ".join(sized.notes))
    return sized.actuator


def _not_used(name: str, ideal_force: bool, given: Mapping[str, Any]) -> None:
    uses = {
        "weights": name in _ACTIVE,
        "position_gains": name == "fpl",
        "impedance": name == "fpl",
        "washout_frequency": name == "fpl",
        "force_loop_gain": name in _ACTIVE and not ideal_force,
        "gain": name == "lqr",
    }
    for key, value in given.items():
        if value is not None and not uses[key]:
            where = " with ideal_force=True (no force loop)" if key == "force_loop_gain" \
                and name in _ACTIVE else ""
            raise ControllerError(
                f"{key} is not used by the {name!r} design{where}; leave it None"
            )


def build_design(
    name: str,
    *,
    vehicle: VehicleParams | None = None,
    actuator: ActuatorParams | None = None,
    speed: float = 10.0,
    road_class: str = "C",
    ideal_force: bool = False,
    tire: str = "linear",
    weights: Mapping[str, float] | None = None,
    position_gains: FuzzyPIDGains | None = None,
    impedance: ImpedanceParams | None = None,
    washout_frequency: float | None = None,
    force_loop_gain: float | None = None,
    gain: StateFeedbackGain | None = None,
) -> Design:
    """Build a named design for a vehicle (default: the paper's Table 4).

    Every choice not given comes from the design rules
    (:mod:`~suspension_ocp.studies.design_rules`, ``docs/design-rules.md``) in
    the vehicle's scale; the resolved choices are ``Design.spec`` and the
    reasons ``Design.notes``.

    Parameters
    ----------
    name : str
        One of :func:`design_names`.
    vehicle : VehicleParams, optional
        Default :meth:`VehicleParams.paper`.
    actuator : ActuatorParams, optional
        The hydraulic actuator; checked against the vehicle
        (:func:`~suspension_ocp.models.hydraulic.sizing.check_actuator`: errors
        raise, warnings are issued as :class:`DesignWarning`). Default: Table 4's
        for the paper's vehicle, else one sized for the vehicle
        (:func:`~suspension_ocp.models.hydraulic.sizing.size_actuator`). Its
        authority is the force limit on the ideal-force car too.
    speed : float
        Vehicle speed (m/s) the design is tuned for (LQR bounds and the LQG's
        road noise intensity), > 0.
    road_class : str
        ISO 8608 class the design is tuned for, ``"A"`` .. ``"H"`` (also
        ``"c"``, ``"iso-c"``).
    ideal_force : bool
        Drive an ideal force actuator instead of the hydraulic cylinder.
    tire : str
        ``"linear"`` (the paper's tire, which also pulls) or ``"unilateral"``
        (it leaves the road instead); the designs themselves are made on the
        linear model either way.
    weights : mapping, optional
        LQR weights ``{"q1", "q2", "q3", "q4", "r"}`` of (30)-(31) in their units
        (lqr, lqg, fpl); default the normalised grid search
        (:func:`~suspension_ocp.studies.design_rules.tuned_lqr`).
    position_gains : FuzzyPIDGains, optional
        The FPL's fuzzy PID; default
        :func:`~suspension_ocp.studies.design_rules.fpl_position_gains`.
    impedance : ImpedanceParams, optional
        The FPL's impedance (35); default
        :func:`~suspension_ocp.studies.design_rules.fpl_impedance`.
    washout_frequency : float, optional
        The FPL's washout corner (Hz); default
        :func:`~suspension_ocp.studies.design_rules.fpl_washout_frequency`.
    force_loop_gain : float, optional
        ``k_p`` of the force loop (27) (1/s), hydraulic active designs; default
        :func:`~suspension_ocp.studies.design_rules.force_loop_gain`.
    gain : StateFeedbackGain, optional
        A state-feedback gain over the car's state (3) that the ``lqr`` design
        runs instead of an LQR (e.g. a design of ``suspension-ocp tune``);
        excludes ``weights``.

    Returns
    -------
    Design

    Raises
    ------
    ControllerError
        For an unknown name, or a choice the named design does not use.
    ParameterError
        For an actuator that cannot carry the vehicle, or a value out of range.
    """
    if not isinstance(name, str) or name not in DESIGNS:
        raise ControllerError(
            f"unknown controller {name!r}; valid controllers are: {', '.join(DESIGNS)}"
        )
    vehicle = VehicleParams.paper() if vehicle is None else vehicle
    if not isinstance(vehicle, VehicleParams):
        raise ParameterError(f"vehicle must be a VehicleParams; got {type(vehicle).__name__}")
    check_tire(tire)
    if not isinstance(ideal_force, bool):
        raise ControllerError(f"ideal_force must be True or False; got {ideal_force!r}")
    speed = check_number("speed", speed, "m/s", error=ParameterError)
    road_class = _road_class(road_class)
    _not_used(name, ideal_force, {"weights": weights, "position_gains": position_gains,
                                  "impedance": impedance, "washout_frequency": washout_frequency,
                                  "force_loop_gain": force_loop_gain, "gain": gain})
    if gain is not None and weights is not None:
        raise ControllerError("give weights (an LQR) or gain (a state feedback), not both")
    if name in _ACTIVE and weights is None and gain is None:
        # the weight search scales by the passive RMS: a plant too ill-conditioned for it
        # fails here in milliseconds, before the actuator sizing integrates the bump
        weight_scales(quarter_car(vehicle).linearize(), roughness=road_class, speed=speed)
    notes: list[str] = []
    act = _resolve_actuator(name, vehicle, actuator, notes)
    spec = DesignSpec(name=name, vehicle=vehicle, actuator=act, speed=speed,
                      road_class=road_class, ideal_force=ideal_force, tire=tire)
    if name == "passive":
        return _passive(spec, notes)
    limit = rules.force_limit(vehicle, act)
    if gain is not None:
        gain = params_from_table(StateFeedbackGain, gain, "gain")
        notes.append("state-feedback gain: given (K = ["
                     + ", ".join(f"{k:.4g}" for k in gain.as_row()) + "])")
    elif weights is None:
        ceiling = rules.hydraulic_mode(vehicle, act) / rules.FORCE_LOOP_CROSSOVER_RATIO
        try:
            found, gave_up = rules.tuned_lqr(vehicle, road_class, speed, limit, ceiling)
        except InfeasibleDesignError as exc:
            raise InfeasibleDesignError(
                f"the {name} design for ISO 8608 class {road_class} at {speed:g} m/s: {exc}"
            ) from None
        for text in gave_up:
            warnings.warn(text, DesignWarning, stacklevel=2)
            notes.append(text)
        weights = found.weights
        rel = ", ".join(f"{k} = {v:.3g}" for k, v in found.relative_weights.items())
        xo = highest_crossover(quarter_car(vehicle).linearize(), found.K)
        notes.append(f"LQR weights from the normalised grid search on class {road_class} at "
                     f"{speed:g} m/s ({rel} relative to the passive RMS), last crossover "
                     f"{xo:.3g} rad/s (ceiling {ceiling:.3g}, the hydraulic mode over "
                     f"{rules.FORCE_LOOP_CROSSOVER_RATIO:g}): "
                     + ("worst RMS ratio to passive on the road and the design bump (the "
                        "class road's design lost on the bump, so the two-road search) "
                        if found.bump_rms is not None else "mean RMS ratio to passive ")
                     + f"{found.objective:.3f}")
    else:
        weights = params_from_table(LQRWeights, weights, "weights").to_dict()
        notes.append("LQR weights: given")
    spec = dataclasses.replace(spec, weights=None if weights is None else dict(weights),
                               gain=gain)
    if name == "fpl":
        spec = _fpl_choices(spec, limit, position_gains, impedance, washout_frequency, notes)
    spec = dataclasses.replace(spec, force_loop_gain=None if force_loop_gain is None else
                               check_number("force_loop_gain", force_loop_gain, "1/s",
                                            error=ControllerError))
    design, _ = _active(spec, notes)
    return design


def _fpl_choices(spec: DesignSpec, limit: float, position_gains: Any, impedance: Any,
                 washout: Any, notes: list[str]) -> DesignSpec:
    v = spec.vehicle
    if washout is None:
        washout = rules.fpl_washout_frequency(v)
        notes.append(f"FPL washout {washout:.3g} Hz ({rules.WASHOUT_RATIO:g} x the body mode)")
    washout = check_number("washout_frequency", washout, "Hz", error=ControllerError)
    if impedance is None:
        impedance, why = rules.fpl_impedance(v)
        notes.append("FPL impedance: " + why)
    else:
        impedance = params_from_table(ImpedanceParams, impedance, "impedance")
        notes.append("FPL impedance: given")
    if position_gains is None:
        position_gains, why = rules.fpl_position_gains(v, limit=limit,
                                                       washout_frequency=washout)
        notes.append("FPL position loop: " + why)
    else:
        position_gains = params_from_table(FuzzyPIDGains, position_gains, "position_gains")
        notes.append("FPL position loop: gains given")
    return dataclasses.replace(spec, impedance=impedance, position_gains=position_gains,
                               washout_frequency=washout)


def tuned_lqr(vehicle: VehicleParams | None = None, road_class: str = "C",
              speed: float = 10.0) -> LQRResult:
    """The LQR of the ``"lqr"`` design for a vehicle, road and speed (its gain and weights).

    Parameters
    ----------
    vehicle : VehicleParams, optional
        Default the paper's.
    road_class : str
        ISO 8608 class of the design road.
    speed : float
        Design speed (m/s).

    Returns
    -------
    LQRResult
    """
    d = build_design("lqr", vehicle=vehicle, road_class=road_class, speed=speed,
                     ideal_force=True)
    return _lqr_result(d.spec.vehicle, d.spec.weights)
