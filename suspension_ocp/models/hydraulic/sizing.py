"""Valve sizing from the paper's study: the flow the bump asks of the cylinder.

The paper does not give the servo valve's size. The default
``port_area_gradient`` of :class:`~suspension_ocp.models.hydraulic.params.ActuatorParams`
is sized so that the valve passes ``A1`` times the passive suspension's peak
deflection velocity on the study's 0.11 m x 0.6 m cosine bump (10) at 36 km/h
(:func:`bump_deflection_velocity`, 3.558 m/s) at full spool and a supply-land
drop of ``p_s/2``, the drop at the static point where ``p_1 ~ p_2 ~ p_s/2``
(:func:`size_port_area_gradient`, 0.0845 m). A force loop commanding ``F_d = 0``
can then keep the cylinder transparent over the whole bump.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from ...exceptions import ParameterError
from ...params import VehicleParams
from ..quarter_car import quarter_car
from .params import ActuatorParams

__all__ = ["bump_deflection_velocity", "size_port_area_gradient"]


def bump_deflection_velocity(
    vehicle: VehicleParams | None = None,
    *,
    speed: float = 10.0,
    bump_height: float = 0.11,
    bump_length: float = 0.6,
) -> float:
    """Peak suspension deflection velocity |dz_s - dz_u| (m/s) of the passive car on (10).

    Integrates the passive quarter car of
    :func:`~suspension_ocp.models.quarter_car.quarter_car` (zero actuator force,
    linear tire, tire damping included; being linear, its ``linearize()`` is
    exact) over the
    cosine bump ``h/2 (1 - cos(2 pi v t / l))`` with scipy (RK45, rtol 1e-10)
    for 1 s after it starts; the default is the paper's 0.11 m x 0.6 m at 10 m/s.

    Parameters
    ----------
    vehicle : VehicleParams, optional
        Defaults to the paper's Table 4.
    speed : float
        Vehicle speed v (m/s), > 0.
    bump_height : float
        Bump height h (m), >= 0.
    bump_length : float
        Bump length l (m), > 0.

    Raises
    ------
    ParameterError
        If a bump or speed value is out of range.
    """
    v = VehicleParams.paper() if vehicle is None else vehicle
    if not (speed > 0 and bump_length > 0 and bump_height >= 0):
        raise ParameterError(
            "speed and bump_length must be > 0 and bump_height >= 0; got "
            f"{speed!r}, {bump_length!r}, {bump_height!r}"
        )
    plant = quarter_car(v)
    # The passive car (linear tire) is linear, so its linearisation about rest is the
    # model itself: xdot = A x + E w, with no CasADi call per right-hand side.
    lin = plant.linearize()
    a_mat, e_mat = lin.A, lin.E
    dur = bump_length / speed
    om = 2 * math.pi * speed / bump_length

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        on = t <= dur
        z_r = 0.5 * bump_height * (1.0 - math.cos(om * t)) if on else 0.0
        dz_r = 0.5 * bump_height * om * math.sin(om * t) if on else 0.0
        return a_mat @ x + e_mat @ np.array([z_r, dz_r])

    sol = solve_ivp(rhs, (0.0, dur + 1.0), np.zeros(plant.n_states), method="RK45",
                    rtol=1e-10, atol=1e-12, max_step=dur / 200, dense_output=False)
    i_s = plant.state_index("body_velocity")
    i_u = plant.state_index("wheel_velocity")
    return float(np.max(np.abs(sol.y[i_s] - sol.y[i_u])))


def size_port_area_gradient(
    actuator: ActuatorParams, *, velocity: float, pressure_drop: float
) -> float:
    """Port area gradient w (m) that passes ``A1 * velocity`` at full spool and ``pressure_drop``.

    ``w = A1 v / (C_d x_v,max sqrt(2 dp / rho))``, from (11) with x_v = x_v,max.

    Parameters
    ----------
    actuator : ActuatorParams
        Supplies A1, C_d, x_v,max and rho (its own ``port_area_gradient`` is ignored).
    velocity : float
        Piston velocity the valve must follow (m/s), > 0.
    pressure_drop : float
        Drop across the metering land at that flow (Pa), > 0.

    Raises
    ------
    ParameterError
        If ``velocity`` or ``pressure_drop`` is not positive.
    """
    if not (velocity > 0 and pressure_drop > 0):
        raise ParameterError(
            f"velocity and pressure_drop must be > 0; got {velocity!r} m/s, {pressure_drop!r} Pa"
        )
    a = actuator
    return a.piston_area * velocity / (
        a.discharge_coefficient * a.spool_travel * math.sqrt(2.0 * pressure_drop / a.oil_density)
    )
