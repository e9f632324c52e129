"""The loop a state feedback runs on in the hydraulic car, linearised: the final margin check.

A state feedback designed on
:func:`~suspension_ocp.synthesis.loop_plants.with_actuator_lag` (the car
behind a first-order lag ``1 / k_p``) runs, in the simulator, on the
valve-controlled cylinder closed by the inner force loop (27). That loop
feeds the demand forward and inverts the valve and chamber equations, so from
the force demand to the measured force it is closer to a pure one-period
delay than to the lag, and its chambers resonate near 47 Hz; a gain that
reads the lagged force relies on the lag at high frequency. This module
closes the hydraulic plant with its force loop, linearises both at the
operating point (:meth:`~suspension_ocp.control.base.Controller.linearize`,
CasADi Jacobians), and measures the margins of the outer loop broken at the
force demand with :func:`~suspension_ocp.synthesis.margins.loop_margins`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..control.force_loop import force_loop
from ..exceptions import ControllerError
from ..labels import strip_unit
from ..models.coupled import hydraulic_quarter_car
from ..models.hydraulic.params import ActuatorParams
from ..models.linear import LinearSystem
from ..params import VehicleParams
from ..synthesis.lifted_margins import inner_closed_plant, lifted_loop_margins
from ..synthesis.loop_plants import VehiclePolytope
from ..synthesis.margin_h2 import MarginDesign
from ..synthesis.margins import Margins, loop_margins
from .designs import FORCE_LOOP_GAIN, FORCE_LOOP_PERIOD, OUTER_PERIOD, Design

__all__ = ["force_demand_loop", "hydraulic_loop_margins", "design_loops", "worst_margins",
           "design_hydraulic_margins", "HYDRAULIC_BREAKS", "ACTUATOR_VARIATIONS",
           "robust_hydraulic_margins"]

HYDRAULIC_BREAKS = ("spool command", "force demand")
"""Where :func:`design_hydraulic_margins` breaks the hydraulic loop, in its order."""

ACTUATOR_VARIATIONS = ("bulk_modulus", "supply_pressure", "port_area_gradient")
"""Actuator parameters :func:`robust_hydraulic_margins` varies: the oil's bulk modulus
``beta_e`` (air content, temperature), the supply pressure ``p_s`` (pump and accumulator)
and the valve's port-area gradient ``w`` (the valve flow gain, wear and tolerance)."""


@functools.lru_cache(maxsize=16)
def force_demand_loop(
    vehicle: VehicleParams | None = None,
    actuator: ActuatorParams | None = None,
    k_p: float = FORCE_LOOP_GAIN,
) -> LinearSystem:
    """The hydraulic car closed by its force loop, linearised: force demand in, outputs out.

    Parameters
    ----------
    vehicle : VehicleParams, optional
        Default Table 4's.
    actuator : ActuatorParams, optional
        Default :meth:`ActuatorParams.paper`.
    k_p : float
        Force-loop gain (27) (1/s).

    Returns
    -------
    LinearSystem
        Discrete at the outer controllers' period (:data:`OUTER_PERIOD`): the
        force loop closed at its own period (:data:`FORCE_LOOP_PERIOD`) and the
        demand held over the outer period, as the outer block sees it; input
        ``force_demand [N]``, the plant's outputs (the force loop's command last).
    """
    vehicle = VehicleParams.paper() if vehicle is None else vehicle
    actuator = ActuatorParams.paper() if actuator is None else actuator
    plant = hydraulic_quarter_car(vehicle, actuator)
    inner = force_loop(plant, k_p=k_p, period=FORCE_LOOP_PERIOD)
    return inner_closed_plant(plant.linearize(), inner.linearize(),
                              int(round(OUTER_PERIOD / FORCE_LOOP_PERIOD)))


def hydraulic_loop_margins(
    K: Any,
    state_names: Sequence[str],
    *,
    vehicle: VehicleParams | None = None,
    actuator: ActuatorParams | None = None,
    k_p: float = FORCE_LOOP_GAIN,
) -> Margins:
    """Margins of ``F_d = -K x`` on the linearised hydraulic loop, broken at the force demand.

    Parameters
    ----------
    K : array_like
        Gain, shape (1, n), ``u = -K x``, for the states named in ``state_names``.
    state_names : sequence of str
        The states ``K`` multiplies (e.g. the ``state_names`` of the design's
        plant); each must be an output of the hydraulic plant (the four car
        states and ``actuator_force`` are).
    vehicle, actuator : optional
        The hydraulic car (default Table 4's).
    k_p : float
        Force-loop gain (1/s).

    Returns
    -------
    Margins
    """
    K = np.atleast_2d(np.asarray(K, dtype=float))
    names = [strip_unit(n) for n in state_names]
    if K.shape != (1, len(names)):
        raise ControllerError(
            f"K must have shape (1, {len(names)}) for the states {names}; got {K.shape}"
        )
    loop = force_demand_loop(vehicle, actuator, k_p)
    gain = (np.zeros((0, 0)), np.zeros((0, len(names))), np.zeros((1, 0)), -K)
    return loop_margins(loop, gain, measurements=names,
                        loop="force demand of the linearised hydraulic car (force loop (27))")


def design_loops(
    design: MarginDesign,
    *,
    vehicle: VehicleParams,
    actuator: ActuatorParams | None = None,
    hydraulic: bool = True,
) -> list[tuple[str, Margins]]:
    """``(where, Margins)`` of a design on every loop it must hold on.

    The design model (nominal and each vertex) and, with ``hydraulic``, the
    linearised hydraulic car at the nominal vehicle and (for a robust
    design) at each vertex of the default
    :class:`~suspension_ocp.synthesis.loop_plants.VehiclePolytope`.

    Parameters
    ----------
    design : MarginDesign
        From :func:`~suspension_ocp.synthesis.margin_h2.margin_h2_design`.
    vehicle : VehicleParams
        The nominal vehicle of the design.
    actuator : ActuatorParams, optional
        Its cylinder (default :meth:`ActuatorParams.paper`).
    hydraulic : bool
        Also check the linearised hydraulic loop (the design runs on it).

    Returns
    -------
    list of (str, Margins)
    """
    out = [("design model", design.margins)]
    out += [(f"design model, vertex {i + 1}", m) for i, m in enumerate(design.vertex_margins)]
    if hydraulic:
        vehicles = [vehicle] + (list(VehiclePolytope(vehicle).vertices())
                                if design.vertices else [])
        for i, v in enumerate(vehicles):
            m = hydraulic_loop_margins(design.K, design.system.state_names, vehicle=v,
                                       actuator=actuator)
            out.append(("hydraulic loop" + (f", vertex {i}" if i else ""), m))
    return out


def worst_margins(margins: Sequence[Margins]) -> dict[str, float]:
    """The worst of each reported margin over several loops (the JSON keys of ``tune``).

    Parameters
    ----------
    margins : sequence of Margins
        One per loop.

    Returns
    -------
    dict
        ``gain_margin_db`` (the smaller way), ``gain_margin_upper_db``,
        ``gain_margin_lower_db``, ``phase_margin_deg``, ``delay_margin_ms``,
        ``disk_margin``, ``sensitivity_peak``.
    """
    if not margins:
        raise ControllerError("margins must hold at least one Margins")
    return {
        "gain_margin_db": min(min(m.gain_margin_upper_db, -m.gain_margin_lower_db)
                              for m in margins),
        "gain_margin_upper_db": min(m.gain_margin_upper_db for m in margins),
        "gain_margin_lower_db": max(m.gain_margin_lower_db for m in margins),
        "phase_margin_deg": min(m.phase_margin_deg for m in margins),
        "delay_margin_ms": min(m.delay_margin_ms for m in margins),
        "disk_margin": min(m.disk_margin for m in margins),
        "sensitivity_peak": max(m.sensitivity_peak for m in margins),
    }


def _hydraulic_blocks(design: Design) -> tuple[Any, Any]:
    if not isinstance(design, Design):
        raise ControllerError(f"design must be a Design (build_design); got "
                              f"{type(design).__name__}")
    if design.name == "passive" or design.spec is None or design.spec.ideal_force:
        raise ControllerError(
            f"design {design.name!r} has no hydraulic loop to break: build an active design "
            "on the hydraulic plant (build_design(name) with ideal_force=False)"
        )
    blocks = design.controller.blocks
    if len(blocks) != 2:  # pragma: no cover - every hydraulic design is outer + force loop
        raise ControllerError(f"design {design.name!r} is not an outer block and a force loop")
    return blocks


def _breaks(plant: Any, design: Design) -> list[tuple[str, Margins]]:
    outer, inner = _hydraulic_blocks(design)
    lin = plant.linearize()
    what = f"linearised hydraulic {design.name} car"
    spool = lifted_loop_margins(
        lin, design.controller.linearize(),
        loop=f"spool command of the {what} (valve input; outer and force loop sampled, "
             f"uniform perturbation over the {design.controller.ticks} ticks)")
    ratio = int(round(outer.period / inner.period))
    demand = loop_margins(
        inner_closed_plant(lin, inner.linearize(), ratio), outer.linearize(),
        loop=f"force demand of the {what} (outer block, the force loop (27) closed)")
    return [(HYDRAULIC_BREAKS[0], spool), (HYDRAULIC_BREAKS[1], demand)]


def design_hydraulic_margins(design: Design) -> list[tuple[str, Margins]]:
    """Margins of a hydraulic design at the loop that runs, broken at the spool and the demand.

    The hydraulic plant is linearised at its equilibrium (``Plant.linearize()``,
    CasADi Jacobians) and the controller at its operating point
    (``Controller.linearize()``), with the simulator's sampling: the outer
    block every ``OUTER_PERIOD`` and the force loop every ``FORCE_LOOP_PERIOD``,
    commands held (zero-order hold), each measurement taken under the command
    still applied.

    * ``"spool command"``: the valve input, every tick of the multi-rate
      cascade perturbed alike
      (:func:`~suspension_ocp.synthesis.lifted_margins.lifted_loop_margins`);
      its gain margin is the valve-gain factor the loop tolerates.
    * ``"force demand"``: the outer block's command, the plant closed by the
      force loop and held over the outer period
      (:func:`~suspension_ocp.synthesis.lifted_margins.inner_closed_plant`,
      :func:`~suspension_ocp.synthesis.margins.loop_margins`).

    Parameters
    ----------
    design : Design
        An active design on the hydraulic plant (``build_design(name)``).

    Returns
    -------
    list of (str, Margins)
        One per break, names :data:`HYDRAULIC_BREAKS`.
    """
    _hydraulic_blocks(design)
    return _breaks(design.plant, design)


def robust_hydraulic_margins(
    design: Design,
    *,
    factors: Sequence[float] = (0.8, 1.2),
) -> list[tuple[str, list[tuple[str, Margins]]]]:
    """The design's controller on actuators varied one parameter at a time.

    The controller is the design's, unchanged (it keeps its model of the
    nominal actuator); the plant is the hydraulic car with one of
    :data:`ACTUATOR_VARIATIONS` multiplied by each factor, linearised at its
    own equilibrium.

    Parameters
    ----------
    design : Design
        An active design on the hydraulic plant.
    factors : sequence of float
        Multipliers (> 0) of each parameter; default -20 % and +20 %.

    Returns
    -------
    list of (str, list of (str, Margins))
        ``("<parameter> x<factor>", design_hydraulic_margins-like list)`` per
        variation, the nominal first (``"nominal"``).
    """
    _hydraulic_blocks(design)
    factors = list(factors)
    for f in factors:
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not (
                math.isfinite(f) and f > 0):
            raise ControllerError(f"factors must be finite numbers > 0; got {f!r}")
    spec = design.spec
    out = [("nominal", _breaks(design.plant, design))]
    for name in ACTUATOR_VARIATIONS:
        for f in factors:
            act = dataclasses.replace(spec.actuator,
                                      **{name: f * getattr(spec.actuator, name)})
            plant = hydraulic_quarter_car(spec.vehicle, act, tire=spec.tire)
            out.append((f"{name} x{f:g}", _breaks(plant, design)))
    return out
