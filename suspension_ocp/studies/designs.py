"""Named designs: a plant and a controller built from parameters in one call.

This is the one place where "passive", "lqr", "lqg" and "fpl" are put
together, so the CLI, the paper study, notebooks and tests all run the same
designs.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from ..control.base import Controller
from ..control.passive import passive
from ..exceptions import ControllerError
from ..models.plant import Plant
from ..models.quarter_car import quarter_car
from ..params import VehicleParams

__all__ = ["Design", "DESIGNS", "build_design", "design_names"]


@dataclasses.dataclass(frozen=True)
class Design:
    """A plant, its controller, and the simulation step the pair needs.

    Attributes
    ----------
    name : str
    plant : Plant
    controller : Controller
    dt : float
        Plant integration step (s) that resolves the plant's fastest mode.
    notes : tuple of str
        Design choices worth printing next to results.
    """

    name: str
    plant: Plant
    controller: Controller
    dt: float
    notes: tuple[str, ...] = ()


def _passive(vehicle: VehicleParams, actuator: Any, speed: float, road_class: str) -> Design:
    plant = quarter_car(vehicle)
    return Design("passive", plant, passive(plant), 1e-3,
                  ("passive suspension (1): spring k_s and damper c_s only",))


DESIGNS: dict[str, Callable[..., Design]] = {"passive": _passive}
"""Registry of design builders ``(vehicle, actuator, speed, road_class) -> Design``."""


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
) -> Design:
    """Build a named design for a vehicle (default: the paper's Table 4).

    Parameters
    ----------
    name : str
        One of :func:`design_names`.
    vehicle : VehicleParams, optional
    actuator : ActuatorParams, optional
        Hydraulic actuator parameters for the active designs.
    speed : float
        Vehicle speed (m/s) the design is tuned for (road noise intensity).
    road_class : str
        ISO 8608 class the design is tuned for.
    """
    if name not in DESIGNS:
        raise ControllerError(
            f"unknown controller {name!r}; valid controllers are: {', '.join(DESIGNS)}"
        )
    vehicle = VehicleParams.paper() if vehicle is None else vehicle
    return DESIGNS[name](vehicle, actuator, speed, road_class)
