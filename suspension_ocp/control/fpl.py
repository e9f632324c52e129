"""The integrated fuzzy PID-LQG (FPL) position-force scheme of Figure 5.

Per sample, from the plant's measurements ``y``::

    z_sd  = impedance(F_dl)                 (35): desired sprung-mass correction (m)
    e     = z_sd - hp(y[position])          (39): position error (m), hp: washout
    F_pid = fuzzy_pid(e)                    (39)-(43): position-loop force (N)
    F_lqg = lqg(y)                          (30)-(34): optimal force (N)
    F_d   = clip(F_lqg + F_pid, +/- limit)  desired force of the inner loop (27)

``F_d`` is this block's command; :func:`~suspension_ocp.control.base.cascade`
puts the inner force loop (or nothing, on an ideal force actuator) behind it.
The LQG filter takes the measured actuator force as its known input, so it
stays consistent with the fuzzy-PID share of the force.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..exceptions import ControllerError
from ..labels import FORCE_DEMAND, SATURATED, plain_labels, strip_unit
from ..models.plant import Plant
from .base import Controller, check_controller, check_plant, make_controller

__all__ = ["fpl", "FPL_AUX"]

FPL_AUX = ("z_sd [m]", "position_error [m]", "F_pid [N]", "F_lqg [N]", "Kp [N/m]",
           "Ki [N/(m s)]", "Kd [N s/m]", SATURATED)
"""Aux signals of the FPL block."""


def fpl(
    plant: Plant,
    *,
    lqg: Controller,
    impedance: Controller,
    position: Controller,
    force_limit: float,
    measured: str = "body_displacement",
    washout_frequency: float | None = None,
    name: str = "fpl",
) -> Controller:
    """Combine the LQG, impedance and fuzzy-PID blocks into the FPL force demand.

    Parameters
    ----------
    plant : Plant
        Plant the blocks were built for.
    lqg : Controller
        Force-feedback optimal controller (no reference), command ``F_lqg`` (N).
    impedance : Controller
        Impedance filter (no reference) whose command is ``z_sd`` (m).
    position : Controller
        Fuzzy-PID position controller whose reference is the setpoint ``z_sd``
        (m) and whose command is ``F_pid`` (N); its aux must start with
        ``Kp, Ki, Kd`` and contain ``saturated``.
    force_limit : float
        Clip of the total demand (N): the actuator's incremental authority.
    measured : str
        The plant output the position block controls (a displacement in m),
        default ``"body_displacement"``; it must be the one output the position
        block reads (checked on the block's CasADi graph), because the washout
        filters it on the way in.
    washout_frequency : float, optional
        Corner (Hz) of a first-order high-pass applied to the position signal
        before the position loop. An inertial body displacement comes from
        integrating an accelerometer and is only known above such a corner;
        without it the loop holds the body against the road's long waves
        (f0 = 0.01 Hz) and turns them into suspension travel. None: no filter.
    name : str
        Controller name.

    Returns
    -------
    Controller
        Command ``"force_demand [N]"``; state ``[impedance, position, lqg]``;
        aux :data:`FPL_AUX`.
    """
    check_plant(plant)
    for label, block in (("lqg", lqg), ("impedance", impedance), ("position", position)):
        check_controller(label, block)
    blocks = {"lqg": lqg, "impedance": impedance, "position": position}
    for label, block in blocks.items():
        if block.measurement_names != plant.output_names:
            raise ControllerError(f"{label} block {block.name!r} was built for another plant")
        if not np.isclose(block.period, lqg.period, rtol=1e-12, atol=0.0):
            raise ControllerError(
                f"all FPL blocks must share one period; {label} runs at {block.period} s, "
                f"lqg at {lqg.period} s"
            )
    if lqg.reference_names or impedance.reference_names:
        raise ControllerError("the lqg and impedance blocks must take no reference")
    if len(position.reference_names) != 1:
        raise ControllerError("the position block must take one reference, the setpoint z_sd")
    if not (np.isfinite(force_limit) and force_limit > 0):
        raise ControllerError(f"force_limit must be a finite force > 0 N; got {force_limit!r}")
    aux_pos = list(plain_labels(position.aux_names))
    try:
        i_gains = [aux_pos.index(k) for k in ("Kp", "Ki", "Kd")]
        i_sat = aux_pos.index(strip_unit(SATURATED))
    except ValueError:
        raise ControllerError(
            "the position block's aux must hold Kp, Ki, Kd and saturated (fuzzy_pid)"
        ) from None
    try:
        i_pos = plant.output_index(measured)
    except ValueError as exc:
        raise ControllerError(f"measured: {exc}") from None
    read = _outputs_read(position)
    if read != [i_pos]:
        names = [plant.output_names[i] for i in read]
        raise ControllerError(
            f"measured={measured!r}, but the position block {position.name!r} reads "
            f"{names}; pass measured= the output the position block controls"
        )
    if washout_frequency is not None and not (np.isfinite(washout_frequency)
                                              and washout_frequency > 0):
        raise ControllerError(
            f"washout_frequency must be a finite frequency > 0 Hz or None; got "
            f"{washout_frequency!r}"
        )
    y = ca.SX.sym("y", len(plant.output_names))
    xi = ca.SX.sym("xi", impedance.n_states)
    xp = ca.SX.sym("xp", position.n_states)
    xl = ca.SX.sym("xl", lqg.n_states)
    xw = ca.SX.sym("xw", 0 if washout_frequency is None else 1)
    y_pos = y
    xw_next = ca.SX(0, 1)
    if washout_frequency is not None:
        # Exact ZOH discretisation of s / (s + w): output u - lowpass(u).
        a = float(np.exp(-2 * np.pi * washout_frequency * lqg.period))
        y_pos = ca.vertcat(y[:i_pos], y[i_pos] - xw[0], y[i_pos + 1:])
        xw_next = a * xw + (1 - a) * y[i_pos]
    xi_next, z_sd, _ = impedance.step(xi, y, ca.SX(0, 1))
    xp_next, f_pid, aux_p = position.step(xp, y_pos, z_sd)
    xl_next, f_lqg, _ = lqg.step(xl, y, ca.SX(0, 1))
    total = f_lqg + f_pid
    demand = ca.fmin(ca.fmax(total, -force_limit), force_limit)
    saturated = ca.fmax(ca.if_else(ca.fabs(total) > force_limit, 1.0, 0.0), aux_p[i_sat])
    error = z_sd - y_pos[i_pos]
    return make_controller(
        name,
        xc=ca.vertcat(xi, xp, xl, xw),
        y=y,
        xc_next=ca.vertcat(xi_next, xp_next, xl_next, xw_next),
        u=demand,
        aux=[z_sd, error, f_pid, f_lqg, *[aux_p[i] for i in i_gains], saturated],
        x0=np.concatenate([impedance.x0, position.x0, lqg.x0, np.zeros(xw.numel())]),
        period=lqg.period,
        measurement_names=plant.output_names,
        command_names=(FORCE_DEMAND,),
        state_names=tuple(f"impedance.{s}" for s in impedance.state_names)
        + tuple(f"position.{s}" for s in position.state_names)
        + tuple(f"lqg.{s}" for s in lqg.state_names)
        + (("washout.lowpass_position [m]",) if washout_frequency is not None else ()),
        aux_names=FPL_AUX,
        settings={"lqg": dict(lqg.settings), "impedance": dict(impedance.settings),
                  "position": dict(position.settings), "force_limit": float(force_limit),
                  "washout_frequency_hz": washout_frequency,
                  "measured": plant.output_names[i_pos]},
        y_op=plant.y_eq,
    )


def _outputs_read(block: Controller) -> list[int]:
    """Indices of the measurements a block's step depends on (structural sparsity)."""
    xc = ca.SX.sym("xc", block.n_states)
    y = ca.SX.sym("y", len(block.measurement_names))
    r = ca.SX.sym("r", len(block.reference_names))
    xn, u, _ = block.step(xc, y, r)
    sp = ca.jacobian(ca.vertcat(xn, u), y).sparsity()
    return sorted(set(sp.get_col()))
