"""The passive suspension (PS): the actuator input held at its equilibrium value."""

from __future__ import annotations

import casadi as ca

from ..models.plant import Plant
from .base import Controller, make_controller

__all__ = ["passive"]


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
    y = ca.SX.sym("y", len(plant.output_names))
    return make_controller(
        "passive",
        xc=ca.SX.sym("xc", 0),
        y=y,
        r=ca.SX.sym("r", 0),
        xc_next=ca.SX(0, 1),
        u=ca.DM(plant.u_eq),
        period=period,
        measurement_names=plant.output_names,
        command_names=plant.input_names,
    )
