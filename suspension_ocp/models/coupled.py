"""The quarter car driven by the valve-controlled asymmetric cylinder (sections 2.1 + 2.3).

:func:`hydraulic_quarter_car` couples the mechanics of
:func:`~suspension_ocp.models.quarter_car.quarter_car_expressions` with the
two-chamber model of :mod:`suspension_ocp.models.hydraulic.chamber`: the piston
displacement is the suspension deflection, ``x_p = z_s - z_u``, and the force on
the masses is the cylinder's increment about its static share,
``F = A1 p_1 - A2 p_2 - B_p v_p - F_0``.

States: the quarter car's four, then ``spool_position [m]``,
``chamber_pressure_1 [Pa]``, ``chamber_pressure_2 [Pa]``. Input: the spool
position command (m). ``x_eq``/``u_eq`` are the static equilibrium of
:func:`~suspension_ocp.models.hydraulic.operating_point`.

Stiffness
---------
Measured with :func:`stiffness_survey` on the defaults (``python -c "from
suspension_ocp.models.coupled import actuator_report; print(actuator_report())"``):
the linearisation at the operating point has its fastest mode at -500 1/s (the
servo valve, 1/tau_v), a hydraulic mode at 47 Hz with 7 % damping (the oil
spring k_h = 2.98e7 N/m against the wheel, in parallel with k_s and k_t), the
wheel and body modes and the slow chamber-pressure "level" mode. The stiff modes
appear away from it: with a check valve open, or a wide-open port within the
orifice transition pressure of zero drop, a chamber pressure relaxes at
``beta_e (g A_i + dq/dp) / V_i``. Over the study's stroke (+/-55 mm, half the
travel limit) the fastest is -2.5e4 1/s (chamber 1 compressed to 55 mm, its
make-up valve open and its port wide open to return); at the full +/-110 mm it
is -5.8e4 1/s. Explicit RK4 is stable for real ``lambda dt`` down to -2.79, so
it needs 0.1 ms steps here; the L-stable ROS2 of
:mod:`suspension_ocp.sim.integrators` does not, and the simulator chooses its
step by accuracy (:func:`suspension_ocp.sim.steps.choose_step`, which names the
survey's stiffest mode when no step passes). ``state_scale`` gives the implicit
solve its order-one units.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import casadi as ca
import numpy as np

from ..exceptions import ParameterError, SimulationError
from ..params import VehicleParams
from ..validation import check_instance
from .hydraulic.chamber import (
    check_valve_margin,
    hydraulic_expressions,
    operating_point,
    valve_coefficients,
)
from .hydraulic.params import ActuatorParams
from .plant import Plant
from .quarter_car import (
    QUARTER_CAR_OUTPUTS,
    QUARTER_CAR_STATES,
    check_tire,
    quarter_car_expressions,
)

__all__ = [
    "HYDRAULIC_STATES",
    "HYDRAULIC_OUTPUTS",
    "SPOOL_COMMAND",
    "hydraulic_quarter_car",
    "hydraulic_quarter_car_expressions",
    "stiffness_survey",
    "actuator_report",
]

HYDRAULIC_STATES = QUARTER_CAR_STATES + (
    "spool_position [m]",
    "chamber_pressure_1 [Pa]",
    "chamber_pressure_2 [Pa]",
)
"""States of the coupled plant: quarter car (3), then x_v, p_1, p_2."""

SPOOL_COMMAND = "spool_command [m]"
"""The coupled plant's input: spool position command x_v,cmd (m)."""

HYDRAULIC_OUTPUTS = QUARTER_CAR_OUTPUTS + (
    "total_actuator_force [N]",
    "load_pressure [Pa]",
    "chamber_pressure_1 [Pa]",
    "chamber_pressure_2 [Pa]",
    "spool_position [m]",
    "piston_velocity [m/s]",
    "check_valve_flow [m^3/s]",
    "end_stop_force [N]",
)
"""Outputs: QUARTER_CAR_OUTPUTS first (``actuator_force`` is the increment F on the
masses, ``bump_stop_force`` the vehicle's bump stops), then A1 p_1 - A2 p_2, p_L, p_1,
p_2, x_v, v_p, the total relief plus make-up flow (nonzero only when a chamber
leaves [p_o, p_s]) and the end caps' contact force F_e (nonzero only beyond the
stroke, and part of ``actuator_force``)."""


def hydraulic_quarter_car_expressions(
    vehicle: VehicleParams, actuator: ActuatorParams, x: Any, u: Any, w: Any, *,
    static_force: float, tire: str = "linear",
) -> tuple[Any, Any]:
    """The state derivative and outputs of :func:`hydraulic_quarter_car` as expressions.

    Shared by the plant and its fault variants (:mod:`~suspension_ocp.models.faults`),
    which evaluate it with other actuator parameters about the same static load.

    Parameters
    ----------
    vehicle : VehicleParams
        The quarter car.
    actuator : ActuatorParams
        The cylinder and valve.
    x, u, w : casadi.SX
        State (:data:`HYDRAULIC_STATES`), spool command and road ``[z_r, dz_r]``.
    static_force : float
        F_0 (N), the force the cylinder carries statically.
    tire : str
        ``"linear"`` or ``"unilateral"``.

    Returns
    -------
    tuple
        ``(xdot, y)``, y in :data:`HYDRAULIC_OUTPUTS` order.
    """
    x_p = x[0]
    v_p = x[2] - x[3]
    hyd = hydraulic_expressions(
        actuator, x_p, v_p, x[4], x[5], x[6], u[0], static_force=static_force
    )
    xdot_qc, y_qc = quarter_car_expressions(vehicle, x[:4], hyd.force, w, tire=tire)
    xdot = ca.vertcat(xdot_qc, hyd.spool_rate, hyd.pressure_rate_1, hyd.pressure_rate_2)
    check_flow = hyd.relief_flow_1 + hyd.relief_flow_2 + hyd.makeup_flow_1 + hyd.makeup_flow_2
    y = ca.vertcat(
        *y_qc,
        hyd.pressure_force,
        hyd.load_pressure,
        x[5],
        x[6],
        x[4],
        v_p,
        check_flow,
        hyd.end_stop_force,
    )
    return xdot, y


def hydraulic_quarter_car(
    vehicle: VehicleParams | None = None,
    actuator: ActuatorParams | None = None,
    *,
    tire: str = "linear",
) -> Plant:
    """The quarter car (2) with the valve-controlled asymmetric cylinder (11)-(18).

    Parameters
    ----------
    vehicle : VehicleParams, optional
        Defaults to the paper's Table 4.
    actuator : ActuatorParams, optional
        Defaults to :meth:`ActuatorParams.paper`.
    tire : str
        ``"linear"`` (the paper's) or ``"unilateral"``
        (:data:`~suspension_ocp.models.quarter_car.TIRE_MODELS`).

    Returns
    -------
    Plant
        States :data:`HYDRAULIC_STATES`, input :data:`SPOOL_COMMAND`, outputs
        :data:`HYDRAULIC_OUTPUTS`; ``params`` holds ``vehicle``, ``actuator`` and
        ``operating_point``.
    """
    vehicle = check_instance("vehicle", vehicle, VehicleParams, optional=True,
                             error=ParameterError) or VehicleParams.paper()
    actuator = check_instance("actuator", actuator, ActuatorParams, optional=True,
                              error=ParameterError) or ActuatorParams.paper()
    check_tire(tire)
    op = operating_point(vehicle, actuator)
    x = ca.SX.sym("x", len(HYDRAULIC_STATES))
    u = ca.SX.sym("u", 1)
    w = ca.SX.sym("w", 2)
    xdot, y = hydraulic_quarter_car_expressions(vehicle, actuator, x, u, w,
                                                static_force=op.static_force, tire=tire)
    x_eq = np.zeros(len(HYDRAULIC_STATES))
    x_eq[4:] = (op.spool_position, op.chamber_pressure_1, op.chamber_pressure_2)
    # Order-one units for implicit integrators: the travel limit, the static tire
    # deflection, 1 m/s, the spool travel and the supply pressure.
    scale = np.array([vehicle.travel_limit, vehicle.static_wheel_load / vehicle.tire_stiffness,
                      1.0, 1.0, actuator.spool_travel, actuator.supply_pressure,
                      actuator.supply_pressure])
    return Plant(
        name="hydraulic_quarter_car" if tire == "linear" else f"hydraulic_quarter_car_{tire}_tire",
        dynamics=ca.Function("dynamics", [x, u, w], [xdot], ["x", "u", "w"], ["xdot"]),
        outputs=ca.Function("outputs", [x, u, w], [y], ["x", "u", "w"], ["y"]),
        state_names=HYDRAULIC_STATES,
        input_names=(SPOOL_COMMAND,),
        output_names=HYDRAULIC_OUTPUTS,
        x_eq=x_eq,
        u_eq=np.array([op.spool_position]),
        params={"vehicle": vehicle, "actuator": actuator, "operating_point": op,
                "tire": tire},
        state_scale=scale,
        # the velocities, the spool and the pressures: the check valves', orifices' and
        # oil column's modes live in this block; the displacements enter through springs,
        # the tire, the bump stops and the chamber volumes, slow at the tick
        stiff_states=tuple(HYDRAULIC_STATES.index(n) for n in HYDRAULIC_STATES
                           if n.startswith(("body_velocity", "wheel_velocity")))
        + tuple(range(len(QUARTER_CAR_STATES), len(HYDRAULIC_STATES))),
        notes=(
            f"tire model: {tire}",
            "the cylinder carries F_0 = share*m_s*g statically; actuator_force is the "
            "increment A1 p1 - A2 p2 - B_p v_p - F_0 (docs/paper-reading.md, hydraulic actuator)",
            "continuity (17)-(18) read with chamber 2 shrinking on extension "
            "(V_b - A2 x_p, -dp_2) and leakage C_a (p1 - p2) + C_b p_i, the reading "
            "that makes the printed (19) and (23)-(24) follow",
            "servo valve first order (tau_v), smooth spool saturation, underlap null "
            "flow, laminar orifice core, relief/make-up check valves: none in the paper",
            "m_t is part of Table 4's m_u (not added); parameters the paper omits are "
            "documented defaults of ActuatorParams",
            "bump stops at +/- travel_limit (VehicleParams.bump_stop_*) and elastic end caps "
            "at +/- stroke/2 (ActuatorParams.end_stop_*): zero inside, none in the paper",
        ),
    )


def _actuator_of(plant: Plant) -> ActuatorParams:
    check_instance("plant", plant, Plant, error=SimulationError,
                   what="a Plant from hydraulic_quarter_car()")
    act = plant.params.get("actuator") if plant.params else None
    if not isinstance(act, ActuatorParams) or plant.n_states != len(HYDRAULIC_STATES):
        raise SimulationError(
            f"plant {plant.name!r} is not a hydraulic quarter car (no ActuatorParams in "
            "plant.params or wrong state count); build it with hydraulic_quarter_car()"
        )
    return act


def stiffness_survey(plant: Plant, *, stroke_fraction: float = 0.5) -> dict[str, Any]:
    """Eigenvalues of the coupled plant at the operating point and at stress states.

    The stress states combine piston positions ``{-1, 0, 1} * stroke_fraction *
    travel_limit``, spool ``{-x_v,max, 0, x_v,max}`` and chamber pressures at
    ``p_o - m``, ``p_o``, ``p_s/2``, ``p_s``, ``p_s + m`` (``m`` the check-valve margin
    at the valve's max velocity, so the check valves are open), at rest.

    Parameters
    ----------
    plant : Plant
        A plant from :func:`hydraulic_quarter_car`.
    stroke_fraction : float
        Fraction of the travel limit at which the piston is placed either way
        (-); default 0.5.

    Returns
    -------
    dict
        ``operating_point`` (eigenvalues, 1/s), ``fastest_operating [1/s]``,
        ``stress`` (all stress eigenvalues), ``fastest_stress [1/s]`` and
        ``fastest_stress_state`` (the state vector where it occurs).
    """
    act = _actuator_of(plant)
    vehicle = plant.params["vehicle"]
    op = plant.params["operating_point"]
    lin = plant.linearize()
    eig_op = np.linalg.eigvals(lin.A)
    m = check_valve_margin(act, op.max_velocity)
    pressures = (act.return_pressure - m, act.return_pressure, 0.5 * act.supply_pressure,
                 act.supply_pressure, act.supply_pressure + m)
    xps = [s * stroke_fraction * vehicle.travel_limit for s in (-1.0, 0.0, 1.0)]
    spools = (-act.spool_travel, 0.0, act.spool_travel)
    eig_all = []
    worst = (0.0, None)
    for xp, xv, p1, p2 in itertools.product(xps, spools, pressures, pressures):
        xs = np.array([xp, 0.0, 0.0, 0.0, xv, p1, p2])
        a_mat = np.array(plant.jacobians(xs, [xv], [0.0, 0.0])[0], dtype=float)
        ev = np.linalg.eigvals(a_mat)
        eig_all.append(ev)
        big = float(np.max(np.abs(ev)))
        if big > worst[0]:
            worst = (big, xs)
    return {
        "operating_point": eig_op,
        "fastest_operating [1/s]": float(np.max(np.abs(eig_op))),
        "stress": np.concatenate(eig_all),
        "fastest_stress [1/s]": worst[0],
        "fastest_stress_state": worst[1],
    }


def actuator_report(
    vehicle: VehicleParams | None = None, actuator: ActuatorParams | None = None
) -> dict[str, float]:
    """Figures of the actuator for a CLI table, SI units in the keys.

    Parameters
    ----------
    vehicle : VehicleParams, optional
        Defaults to the paper's Table 4.
    actuator : ActuatorParams, optional
        Defaults to :meth:`ActuatorParams.paper`.

    Returns
    -------
    dict
        Total and incremental push/pull, static force and load pressure, max
        velocity at the rated drop, hydraulic stiffness and natural frequency at
        mid-stroke, fastest modes (the plant step is chosen by the simulator,
        :func:`suspension_ocp.sim.steps.choose_step`).
    """
    vehicle = VehicleParams.paper() if vehicle is None else vehicle
    actuator = ActuatorParams.paper() if actuator is None else actuator
    plant = hydraulic_quarter_car(vehicle, actuator)
    op = plant.params["operating_point"]
    coeff = valve_coefficients(actuator, op)
    survey = stiffness_survey(plant)
    lin_eig = survey["operating_point"]
    hyd_mode = lin_eig[np.argmax(np.abs(lin_eig.imag))]
    return {
        "static_force [N]": op.static_force,
        "static_load_pressure [Pa]": op.load_pressure,
        "static_chamber_pressure_1 [Pa]": op.chamber_pressure_1,
        "static_chamber_pressure_2 [Pa]": op.chamber_pressure_2,
        "max_push_force [N]": op.max_push_force,
        "max_pull_force [N]": op.max_pull_force,
        "push_authority [N]": op.push_authority,
        "pull_authority [N]": op.pull_authority,
        "max_velocity [m/s]": op.max_velocity,
        "rated_pressure_drop [Pa]": actuator.valve_rated_pressure_drop,
        "flow_gain [m^2/s]": coeff["flow_gain [m^2/s]"],
        "hydraulic_stiffness [N/m]": coeff["hydraulic_stiffness [N/m]"],
        "hydraulic_natural_frequency [Hz]": coeff["hydraulic_natural_frequency [Hz]"],
        "coupled_hydraulic_mode [Hz]": float(abs(hyd_mode)) / (2 * math.pi),
        "fastest_mode_operating [1/s]": survey["fastest_operating [1/s]"],
        "fastest_mode_stress [1/s]": survey["fastest_stress [1/s]"],
    }
