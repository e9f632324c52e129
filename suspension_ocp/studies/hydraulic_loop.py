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

import functools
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
from ..synthesis.closed_loop import discrete_closed_loop, held_over
from ..synthesis.loop_plants import VehiclePolytope
from ..synthesis.margin_h2 import MarginDesign
from ..synthesis.margins import Margins, loop_margins
from .designs import FORCE_LOOP_GAIN, FORCE_LOOP_PERIOD, OUTER_PERIOD

__all__ = ["force_demand_loop", "hydraulic_loop_margins", "design_loops", "worst_margins"]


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
    closed = discrete_closed_loop(plant.linearize(), inner.linearize())
    return held_over(closed, int(round(OUTER_PERIOD / FORCE_LOOP_PERIOD)))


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
