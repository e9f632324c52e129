"""Plant faults of the hydraulic quarter car: a supply-pressure loss and a stuck valve.

Each variant is the nominal plant until the fault's time ``start`` and the
faulty plant after it, as one time-invariant plant with one more state, the
clock ``fault_clock [s]`` (``d/dt = 1``, 0 at the start of the run). Its
outputs, input and the first states are the nominal plant's, so every
controller built for the nominal plant drives it unchanged.

- :func:`supply_loss`: the supply pressure falls to ``fraction * p_s`` at
  ``start`` (a pump or accumulator failure). The valve's supply lands and the
  relief check valves see the lower pressure; the cylinder carries the same
  static load F_0 (the load does not change when the pump fails).
- :func:`stuck_valve`: the spool freezes where it is at ``start`` (a jammed
  spool): ``dx_v/dt = 0`` from then on. Stuck at the null the chambers are
  closed and the cylinder is a locked hydraulic spring.

The switch is a step in the dynamics; the integrators take it within one plant
step, so a fault starts within one step of ``start``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import casadi as ca
import numpy as np

from ..exceptions import ParameterError
from ..labels import label_index
from ..validation import check_instance, check_number
from .coupled import HYDRAULIC_STATES, hydraulic_quarter_car_expressions
from .plant import Plant

__all__ = ["FAULT_CLOCK", "supply_loss", "stuck_valve"]

FAULT_CLOCK = "fault_clock [s]"
"""Label of the clock state a plant fault adds (s since the start of the run)."""

# The switch fires at the first plant step starting at or after `start` (to the
# rounding of t = k dt).
_SLACK = 1e-9


def _check_hydraulic(plant: Any) -> Plant:
    check_instance("plant", plant, Plant, error=ParameterError,
                   what="a Plant from hydraulic_quarter_car()")
    if plant.state_names != HYDRAULIC_STATES or "actuator" not in plant.params:
        raise ParameterError(
            f"plant faults apply to the hydraulic quarter car; plant {plant.name!r} has "
            f"states {list(plant.state_names)} (build it with hydraulic_quarter_car(), or "
            "drop --ideal-force)")
    return plant


def _switched(plant: Plant, start: float, after: Any, name: str, note: str,
              settings: dict[str, Any]) -> Plant:
    """``plant`` until ``start``, then ``after(x, u, w) -> (xdot, y)``, with a clock state."""
    n = plant.n_states
    xa = ca.SX.sym("x", n + 1)
    u = ca.SX.sym("u", plant.n_inputs)
    w = ca.SX.sym("w", len(plant.disturbance_names))
    x, clock = xa[:n], xa[n]
    on = clock >= start - _SLACK
    f0, y0 = plant.dynamics(x, u, w), plant.outputs(x, u, w)
    f1, y1 = after(x, u, w, f0, y0)
    xdot = ca.vertcat(ca.if_else(on, f1, f0), 1.0)
    y = ca.if_else(on, y1, y0)
    return Plant(
        name=f"{plant.name}_{name}",
        dynamics=ca.Function("dynamics", [xa, u, w], [xdot], ["x", "u", "w"], ["xdot"]),
        outputs=ca.Function("outputs", [xa, u, w], [y], ["x", "u", "w"], ["y"]),
        state_names=plant.state_names + (FAULT_CLOCK,),
        input_names=plant.input_names,
        output_names=plant.output_names,
        x_eq=np.append(plant.x_eq, 0.0),
        u_eq=plant.u_eq,
        params={**dict(plant.params), "fault": settings},
        notes=plant.notes + (note,),
        disturbance_names=plant.disturbance_names,
        state_scale=np.append(plant.state_scale, 1.0),
        stiff_states=plant.stiff_states,
    )


def supply_loss(plant: Plant, fraction: float, start: float = 0.0) -> Plant:
    """The hydraulic plant whose supply pressure falls to ``fraction * p_s`` at ``start``.

    Parameters
    ----------
    plant : Plant
        From :func:`~suspension_ocp.models.coupled.hydraulic_quarter_car`.
    fraction : float
        Remaining supply pressure, a fraction of p_s in [0, 1) (-).
    start : float
        Time of the loss (s), >= 0.

    Returns
    -------
    Plant
        Its states end with :data:`FAULT_CLOCK`; ``params["fault"]`` records the fault.
    """
    plant = _check_hydraulic(plant)
    fraction = check_number("fraction", fraction, "(of p_s)", minimum=0.0, strict=False,
                            maximum=1.0, error=ParameterError)
    if fraction >= 1.0:
        raise ParameterError(f"fraction must be < 1 (a loss); got {fraction!r}")
    start = check_number("start", start, "s", minimum=0.0, strict=False, error=ParameterError)
    act = plant.params["actuator"]
    lost = dataclasses.replace(act, supply_pressure=max(fraction * act.supply_pressure,
                                                        act.return_pressure))
    static_force = plant.params["operating_point"].static_force
    tire = plant.params.get("tire", "linear")

    def after(x, u, w, f0, y0):
        return hydraulic_quarter_car_expressions(plant.params["vehicle"], lost, x, u, w,
                                                 static_force=static_force, tire=tire)

    return _switched(plant, start, after, "supply_loss",
                     f"supply pressure falls to {fraction:g} p_s = "
                     f"{lost.supply_pressure:.4g} Pa at t = {start:g} s",
                     {"kind": "supply", "fraction": fraction, "start_s": start})


def stuck_valve(plant: Plant, start: float = 0.0) -> Plant:
    """The hydraulic plant whose spool freezes where it is at ``start``.

    Parameters
    ----------
    plant : Plant
        From :func:`~suspension_ocp.models.coupled.hydraulic_quarter_car`.
    start : float
        Time the spool jams (s), >= 0.

    Returns
    -------
    Plant
        Its states end with :data:`FAULT_CLOCK`; ``params["fault"]`` records the fault.
    """
    plant = _check_hydraulic(plant)
    start = check_number("start", start, "s", minimum=0.0, strict=False, error=ParameterError)
    i = label_index(plant.state_names, "spool_position", "state")

    def after(x, u, w, f0, y0):
        f1 = ca.vertcat(f0[:i], 0.0, f0[i + 1:])
        return f1, y0

    return _switched(plant, start, after, "stuck_valve",
                     f"the spool is stuck where it is at t = {start:g} s",
                     {"kind": "valve", "start_s": start})
