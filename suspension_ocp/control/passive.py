"""The passive suspension (PS), and the ideal force actuator as a controller block."""

from __future__ import annotations

import casadi as ca

from ..exceptions import ControllerError
from ..labels import FORCE_DEMAND, unit_of
from ..models.plant import Plant
from .base import Controller, check_plant, make_controller

__all__ = ["passive", "ideal_force"]


def passive(plant: Plant, *, period: float = 1e-3) -> Controller:
    """Passive controller: ``u = plant.u_eq`` always (zero force for the quarter car).

    On the ideal-force quarter car this is the passive suspension of equation (1).

    Parameters
    ----------
    plant : Plant
        The plant it will run on (fixes the measurement labels).
    period : float
        Sampling period (s); irrelevant to the response, kept for the interface.
    """
    check_plant(plant)
    y = ca.SX.sym("y", len(plant.output_names))
    return make_controller(
        "passive",
        y=y,
        u=ca.DM(plant.u_eq),
        period=period,
        measurement_names=plant.output_names,
        command_names=plant.input_names,
        y_op=plant.y_eq,
    )


def ideal_force(plant: Plant, *, period: float = 1e-3, name: str = "ideal_force") -> Controller:
    """An ideal force actuator as a block: the force demand is the applied force.

    The outer controllers command ``"force_demand [N]"``; on the ideal-force
    quarter car this block hands it to the plant's ``"actuator_force [N]"``
    input unchanged, so ``cascade(outer, ideal_force(plant))`` runs on the
    ideal car exactly as ``cascade(outer, force_loop(...))`` runs on the
    hydraulic plant.

    Parameters
    ----------
    plant : Plant
        A plant with one force input in N, e.g.
        :func:`~suspension_ocp.models.quarter_car.quarter_car`.
    period : float
        Sampling period (s).
    name : str
        Block name.

    Returns
    -------
    Controller
        Reference ``"force_demand [N]"``, command the plant's force input, no state.
    """
    check_plant(plant)
    if plant.n_inputs != 1 or unit_of(plant.input_names[0]) != "N":
        raise ControllerError(
            f"ideal_force needs a plant with one force input in N; plant {plant.name!r} takes "
            f"{list(plant.input_names)}"
        )
    y = ca.SX.sym("y", len(plant.output_names))
    r = ca.SX.sym("r", 1)
    return make_controller(
        name,
        y=y,
        r=r,
        u=r + plant.u_eq[0],
        period=period,
        measurement_names=plant.output_names,
        command_names=plant.input_names,
        reference_names=(FORCE_DEMAND,),
        y_op=plant.y_eq,
    )
