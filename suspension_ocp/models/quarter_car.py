"""The 2-DOF one-sixth vehicle of the paper, equations (1), (2) and (7), in CasADi.

State (3): ``x = [z_s - z_u, z_u - z_r, dz_s, dz_u]``; input: the actuator force
``F_u`` (N), pushing body and wheel apart (+F_u on the body, -F_u on the
wheel, equation (2)); disturbance ``w = [z_r, dz_r]``. All coordinates are
deviations from static equilibrium, so gravity does not appear.

Bump stops: at ``|z_s - z_u| = travel_limit`` an elastic stop engages either way
(:func:`bump_stop_force`, the progressive law of
:mod:`suspension_ocp.models.stops` with ``VehicleParams.bump_stop_*``). It is
exactly zero within the travel limit, so the paper's linear model, its
Jacobians at equilibrium and every run that stays within the limit are
unchanged; beyond it the travel is bounded by the stop's compression instead of
running away. Its force is the output ``bump_stop_force [N]``.

The state matrices are derived from the equations of motion by CasADi
Jacobians, tire damping ``c_t`` included. The matrices printed in the paper
after (4)-(6) differ: they drop ``c_t`` everywhere, drop ``c_s`` from
``A_as`` and print ``+k_t/m_u`` in ``A_ps`` (the tire spring pulls the wheel
towards the road, so the sign is negative). ``paper_printed_matrices`` returns
the printed versions so that tests can show the difference.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from ..exceptions import ParameterError
from ..params import VehicleParams
from ..validation import check_instance
from .plant import Plant
from .stops import two_sided_stop_force

__all__ = [
    "TIRE_MODELS",
    "QUARTER_CAR_STATES",
    "QUARTER_CAR_OUTPUTS",
    "quarter_car",
    "quarter_car_expressions",
    "check_tire",
    "bump_stop_force",
    "suspension_forces",
    "paper_printed_matrices",
]

QUARTER_CAR_STATES = (
    "suspension_deflection [m]",
    "tire_deflection [m]",
    "body_velocity [m/s]",
    "wheel_velocity [m/s]",
)
"""State (3): z_s - z_u, z_u - z_r, dz_s, dz_u."""

TIRE_MODELS = ("linear", "unilateral")
"""Tire models: ``"linear"`` (the paper's: the tire also pulls), ``"unilateral"``
(the tire only pushes: the contact force ``F_static - F_dl`` is clipped at zero,
so the wheel flies when it would otherwise be pulled down)."""

QUARTER_CAR_OUTPUTS = (
    "body_accel [m/s^2]",
    "suspension_deflection [m]",
    "tire_deflection [m]",
    "dynamic_tire_load [N]",
    "wheel_velocity [m/s]",
    "body_velocity [m/s]",
    "body_displacement [m]",
    "wheel_displacement [m]",
    "actuator_force [N]",
    "bump_stop_force [N]",
)
"""Outputs of every quarter-car-based plant, in this order, first. ``bump_stop_force``
is the force of the bump stops on the body (positive pushes the body up and the
wheel down, the actuator's convention; zero within the travel limit)."""


def check_tire(tire: str) -> str:
    """Validate a tire model name (:data:`TIRE_MODELS`).

    Parameters
    ----------
    tire : str
        ``"linear"`` or ``"unilateral"``.

    Returns
    -------
    str
        ``tire``, unchanged.

    Raises
    ------
    ParameterError
        If ``tire`` is not one of :data:`TIRE_MODELS`.
    """
    if not isinstance(tire, str) or tire not in TIRE_MODELS:
        raise ParameterError(f"tire must be one of {', '.join(TIRE_MODELS)}; got {tire!r}")
    return tire


def bump_stop_force(vehicle: VehicleParams, deflection, velocity):
    """Force of the bump stops at ``+/- travel_limit`` on the body (N).

    The jounce bumper (``z_s - z_u < -travel_limit``) pushes the body up and the
    wheel down (positive, the actuator's sign convention); the rebound stop
    (``z_s - z_u > travel_limit``) pulls them together (negative). Each follows
    :func:`~suspension_ocp.models.stops.stop_force` with k_b, c_b and delta_e of
    ``vehicle``; the force is exactly 0 within the travel limit.

    Parameters
    ----------
    vehicle : VehicleParams
        ``travel_limit`` (the clearance), ``bump_stop_stiffness``,
        ``bump_stop_damping`` and ``bump_stop_engagement``.
    deflection : casadi.SX or MX or float
        z_s - z_u (m), extension positive.
    velocity : casadi.SX or MX or float
        dz_s - dz_u (m/s).

    Returns
    -------
    expression
        The stop force (N).
    """
    v = vehicle
    return two_sided_stop_force(
        deflection, velocity, clearance=v.travel_limit, stiffness=v.bump_stop_stiffness,
        damping=v.bump_stop_damping, engagement=v.bump_stop_engagement,
    )


def suspension_forces(vehicle: VehicleParams, x, w, *, tire: str = "linear"):
    """Suspension and tire forces of (2) and (7) for state ``x`` and road ``w``.

    Parameters
    ----------
    vehicle : VehicleParams
        Stiffnesses and dampings k_s, c_s, k_t, c_t (Table 4) and the bump stops.
    x : casadi.SX or MX or sequence
        State (3), ``[z_s - z_u (m), z_u - z_r (m), dz_s (m/s), dz_u (m/s)]``.
    w : casadi.SX or MX or sequence
        Road ``[z_r (m), dz_r (m/s)]``.
    tire : str
        Tire model, :data:`TIRE_MODELS`.

    Returns
    -------
    f_susp : expression
        ``k_s (z_s - z_u) + c_s (dz_s - dz_u) - F_b`` (N), positive in extension,
        when it pulls the body down and the wheel up; ``F_b`` is
        :func:`bump_stop_force` (0 within the travel limit).
    f_dl : expression
        Wheel dynamic load (7): ``k_t (z_u - z_r) + c_t (dz_u - dz_r)`` (N),
        positive when the tire extends (the contact force drops). With
        ``tire="unilateral"`` it is capped at the static wheel load: the
        contact force ``(m_s + m_u) g - F_dl`` cannot go below zero.
    """
    v = vehicle
    f_susp = v.suspension_stiffness * x[0] + v.suspension_damping * (x[2] - x[3])
    f_susp = f_susp - bump_stop_force(v, x[0], x[2] - x[3])
    f_dl = v.tire_stiffness * x[1] + v.tire_damping * (x[3] - w[1])
    if check_tire(tire) == "unilateral":
        f_dl = ca.fmin(f_dl, v.static_wheel_load)
    return f_susp, f_dl


def _accelerations(vehicle: VehicleParams, x, force, w, tire: str):
    f_susp, f_dl = suspension_forces(vehicle, x, w, tire=tire)
    ddz_s = (-f_susp + force) / vehicle.sprung_mass
    ddz_u = (f_susp - force - f_dl) / vehicle.unsprung_mass
    return ddz_s, ddz_u, f_dl


def quarter_car_expressions(vehicle: VehicleParams, x, force, w, *, tire: str = "linear"):
    """Symbolic ``xdot`` and output list of the quarter car for actuator ``force``.

    Shared by :func:`quarter_car` and the hydraulic coupled plant, so both
    have the same mechanics (and tire model) and the same first outputs.

    Parameters
    ----------
    vehicle : VehicleParams
        Masses, stiffnesses and dampings (Table 4).
    x : casadi.SX or MX
        State (3), ``[z_s - z_u (m), z_u - z_r (m), dz_s (m/s), dz_u (m/s)]``.
    force : casadi.SX or MX
        Actuator force F_u (N) about the static load, +F_u on the body and
        -F_u on the wheel (2).
    w : casadi.SX or MX
        Road ``[z_r (m), dz_r (m/s)]``.
    tire : str
        Tire model, :data:`TIRE_MODELS`.

    Returns
    -------
    xdot : casadi.SX or MX
        Time derivative of ``x``.
    y : list of casadi.SX or MX
        The outputs :data:`QUARTER_CAR_OUTPUTS`, in that order.
    """
    ddz_s, ddz_u, f_dl = _accelerations(vehicle, x, force, w, tire)
    xdot = ca.vertcat(x[2] - x[3], x[3] - w[1], ddz_s, ddz_u)
    z_u = x[1] + w[0]
    z_s = x[0] + z_u
    y = [ddz_s, x[0], x[1], f_dl, x[3], x[2], z_s, z_u, force,
         bump_stop_force(vehicle, x[0], x[2] - x[3])]
    return xdot, y


def quarter_car(vehicle: VehicleParams | None = None, *, tire: str = "linear") -> Plant:
    """The active quarter car (2) with an ideal force actuator.

    Parameters
    ----------
    vehicle : VehicleParams, optional
        Defaults to the paper's Table 4.
    tire : str
        ``"linear"`` (the paper's model) or ``"unilateral"`` (:data:`TIRE_MODELS`).

    Returns
    -------
    Plant
        Input ``actuator_force [N]``; with zero input it is the passive
        suspension (1).
    """
    vehicle = check_instance("vehicle", vehicle, VehicleParams, optional=True,
                             error=ParameterError) or VehicleParams.paper()
    check_tire(tire)
    return _quarter_car(vehicle, tire)


@functools.lru_cache(maxsize=64)
def _quarter_car(vehicle: VehicleParams, tire: str) -> Plant:
    """:func:`quarter_car`, built once per vehicle and tire (a Plant is immutable)."""
    x = ca.SX.sym("x", 4)
    u = ca.SX.sym("u", 1)
    w = ca.SX.sym("w", 2)
    xdot, y = quarter_car_expressions(vehicle, x, u[0], w, tire=tire)
    # Affine inside the bump stops' clearance (and, for a unilateral tire, in contact).
    g = ca.fabs(x[0]) - vehicle.travel_limit
    if tire == "unilateral":
        _, f_dl = suspension_forces(vehicle, x, w, tire="linear")
        g = ca.fmax(g, f_dl - vehicle.static_wheel_load)
    region = ca.Function("linear_region", [x, u, w], [g], ["x", "u", "w"], ["g"])
    return Plant(
        name="quarter_car" if tire == "linear" else f"quarter_car_{tire}_tire",
        dynamics=ca.Function("dynamics", [x, u, w], [xdot], ["x", "u", "w"], ["xdot"]),
        outputs=ca.Function("outputs", [x, u, w], [ca.vertcat(*y)], ["x", "u", "w"], ["y"]),
        state_names=QUARTER_CAR_STATES,
        input_names=("actuator_force [N]",),
        output_names=QUARTER_CAR_OUTPUTS,
        x_eq=np.zeros(4),
        u_eq=np.zeros(1),
        params={"vehicle": vehicle},
        linear_region=region,
        notes=(
            "state matrices derived from equations (1)-(2) with tire damping c_t; "
            "the paper's printed A_ps/A_as omit c_t (and c_s in A_as) and print +k_t/m_u",
            f"tire model: {tire}",
            "bump stops at +/- travel_limit (VehicleParams.bump_stop_*): zero inside the "
            "travel limit, not in the paper",
        ),
    )


def paper_printed_matrices(vehicle: VehicleParams | None = None) -> dict[str, np.ndarray]:
    """The state matrices as printed after equations (5) and (6), typos included.

    Only for comparison: the project never uses them.

    Parameters
    ----------
    vehicle : VehicleParams, optional
        Defaults to the paper's Table 4.

    Returns
    -------
    dict of str to ndarray
        ``"A_ps"`` (passive), ``"A_as"``, ``"B_as"`` (active) and ``"Gamma"``
        (road velocity input), as printed, in SI units.
    """
    v = VehicleParams.paper() if vehicle is None else vehicle
    ms, mu, ks, cs, kt = (v.sprung_mass, v.unsprung_mass, v.suspension_stiffness,
                          v.suspension_damping, v.tire_stiffness)
    a_ps = np.array([
        [0, 0, 1, -1],
        [0, 0, 0, 1],
        [-ks / ms, 0, -cs / ms, cs / ms],
        [ks / mu, kt / mu, cs / mu, -cs / mu],
    ])
    a_as = np.array([
        [0, 0, 1, -1],
        [0, 0, 0, 1],
        [-ks / ms, 0, 0, 0],
        [ks / mu, -kt / mu, 0, 0],
    ])
    b_as = np.array([[0], [0], [-1 / ms], [1 / mu]])
    gamma = np.array([[0], [-1], [0], [0]])
    return {"A_ps": a_ps, "A_as": a_as, "B_as": b_as, "Gamma": gamma}
