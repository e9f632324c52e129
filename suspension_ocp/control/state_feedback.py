"""State feedback (32) and the LQG controller of section 3.1(2) as discrete controller steps.

Both controllers command the desired actuator force ``F_b = -K x`` of (32),
labelled ``"force_demand [N]"``: on the ideal-force quarter car it is the
actuator force itself, on the hydraulic plant it is the reference of the inner
force loop (27)-(29) (chain them with :func:`~suspension_ocp.control.base.cascade`).
The force is the increment about the static equilibrium (see docs/paper-reading.md,
hydraulic actuator): ``x`` and ``y`` are deviations from the plant's equilibrium
``(x_eq, u_eq)`` on a flat road.

Timing. The simulator samples at ``t_k`` and hands the controller
``y_k = h(x_k, u_{k-1}, w_k)``: outputs with a feedthrough of the input (the
body acceleration) still carry the *previous* command, which is applied until
the new command ``u_k`` takes over at ``t_k`` and is held to ``t_{k+1}``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from ..exceptions import ControllerError
from ..labels import FORCE_DEMAND, SATURATED, strip_unit
from ..models.plant import Plant
from ..synthesis.kalman import DiscreteKalmanResult
from ..synthesis.lqr import LQRResult
from .base import Controller, check_period, check_plant, make_controller

__all__ = ["STATE_OUTPUTS", "state_feedback", "lqg"]

STATE_OUTPUTS = (
    "suspension_deflection",
    "tire_deflection",
    "body_velocity",
    "wheel_velocity",
)
"""Plant outputs that equal the state (3) of the quarter car, in state order."""



def state_feedback(
    plant: Plant,
    K: Any,
    *,
    period: float,
    state_outputs: Sequence[str] = STATE_OUTPUTS,
    force_limit: float | None = None,
    name: str = "lqr",
) -> Controller:
    """Full-state feedback ``u = -K x`` (32) reading the state from measured outputs.

    Parameters
    ----------
    plant : Plant
        The plant the controller runs on; ``y`` is its whole output vector.
    K : array_like, shape (1, n) or LQRResult
        Gain (N per state unit). An :class:`LQRResult` is checked against
        ``state_outputs`` by name.
    period : float
        Sampling period (s).
    state_outputs : sequence of str
        Plant outputs that give the state, in the column order of ``K``
        (default: the quarter-car state (3)).
    force_limit : float, optional
        Saturate the demand at ``+/- force_limit`` (N, ``> 0``); None: no limit.
    name : str
        Controller name.

    Returns
    -------
    Controller
        No state; command ``"force_demand [N]"``; aux
        ``"force_demand_unsaturated [N]"``.
    """
    check_plant(plant)
    period = check_period(period)
    gain = _gain(K, state_outputs)
    idx = [_output_index(plant, s, "state_outputs") for s in state_outputs]
    if gain.shape != (1, len(idx)):
        raise ControllerError(
            f"K must have shape (1, {len(idx)}) for {len(idx)} state outputs; "
            f"got {gain.shape}"
        )
    limit = _force_limit(force_limit)
    y_eq = plant.y_eq
    y = ca.SX.sym("y", len(plant.output_names))
    x = ca.vertcat(*[y[i] - y_eq[i] for i in idx])
    demand = -ca.mtimes(ca.DM(gain), x)
    return make_controller(
        name,
        y=y,
        u=_saturate(demand, limit),
        aux=[demand, _saturated(demand, limit)],
        period=period,
        measurement_names=plant.output_names,
        command_names=(FORCE_DEMAND,),
        aux_names=("force_demand_unsaturated [N]", SATURATED),
        y_op=y_eq,
        settings={
            "K": gain.tolist(),
            "state_outputs": [plant.output_names[i] for i in idx],
            "force_limit": limit,
        },
    )


def lqg(
    plant: Plant,
    *,
    lqr_result: LQRResult,
    kalman_result: DiscreteKalmanResult,
    period: float,
    sensors: Sequence[str] | None = None,
    force_limit: float | None = None,
    name: str = "lqg",
) -> Controller:
    """LQG: a discrete steady-state Kalman filter at the controller rate and ``u = -K xh``.

    The filter's known input is the MEASURED actuator force ``F_k`` (the
    plant output ``actuator_force``), not the controller's own command, so the
    estimate stays right when other blocks add force (the fuzzy-PID of the FPL
    scheme) or when a hydraulic force loop lags the demand. With the
    simulator's timing ``y_k = h(x_k, u_{k-1}, w_k)`` the ideal-force quarter
    car reports exactly the force applied over the last period, so there the
    filter model is exact. At each sample ``k``, with ``xf = xh_k-1|k-1`` the
    controller state::

        xp       = Ad xf + Bd F_k               (prediction over the last period)
        e        = y_k - C xp - D F_k           (innovation; D F_k: the body-
                                                  acceleration feedthrough)
        xh_k|k   = xp + L e                     (current estimate)
        u_k      = sat(-K xh_k|k)

    Parameters
    ----------
    plant : Plant
        The plant the controller runs on.
    lqr_result : LQRResult
        Gain ``K`` for the same states as ``kalman_result``.
    kalman_result : DiscreteKalmanResult
        From :func:`~suspension_ocp.synthesis.kalman.discrete_kalman` at ``period``.
    period : float
        Sampling period (s); must equal ``kalman_result.period``.
    sensors : sequence of str, optional
        Plant outputs fed to the filter; default (and required value)
        ``kalman_result.sensors``.
    force_limit : float, optional
        Saturation of the demand (N); None: no limit.
    name : str
        Controller name.

    Returns
    -------
    Controller
        State ``xh_k-1|k-1`` (n); command ``"force_demand [N]"``; aux the
        unsaturated demand and the current estimate ``xh_k|k``.
    """
    check_plant(plant)
    period = check_period(period)
    if not isinstance(kalman_result, DiscreteKalmanResult):
        raise ControllerError(
            "kalman_result must be a DiscreteKalmanResult from discrete_kalman(); got "
            f"{type(kalman_result).__name__}"
        )
    if not isinstance(lqr_result, LQRResult):
        raise ControllerError(
            f"lqr_result must be an LQRResult from lqr(); got {type(lqr_result).__name__}"
        )
    if not np.isclose(period, kalman_result.period, rtol=1e-12, atol=0.0):
        raise ControllerError(
            f"period must equal the Kalman design period {kalman_result.period} s; got "
            f"{period} s; redesign with discrete_kalman(period={period})"
        )
    kx = tuple(strip_unit(s) for s in kalman_result.state_names)
    lx = tuple(strip_unit(s) for s in lqr_result.state_names)
    if lx and kx != lx:
        raise ControllerError(
            f"lqr_result states {list(lx)} differ from kalman_result states {list(kx)}; "
            "design both on the same LinearSystem"
        )
    design = tuple(strip_unit(s) for s in kalman_result.sensors)
    if sensors is not None and tuple(strip_unit(s) for s in sensors) != design:
        raise ControllerError(
            f"sensors {list(sensors)} differ from the Kalman design sensors {list(design)}; "
            "pass the same sensors to discrete_kalman()"
        )
    idx = [_output_index(plant, s, "sensors") for s in kalman_result.sensors]
    K = np.asarray(lqr_result.K, float)
    n, m = kalman_result.Ad.shape[0], kalman_result.Bd.shape[1]
    if K.shape != (m, n) or m != 1:
        raise ControllerError(
            f"lqr_result.K must have shape (1, {n}); got {K.shape}"
        )
    limit = _force_limit(force_limit)
    y_eq = plant.y_eq
    Ad, Bd = ca.DM(kalman_result.Ad), ca.DM(kalman_result.Bd)
    C, D, L = ca.DM(kalman_result.C), ca.DM(kalman_result.D), ca.DM(kalman_result.L)

    i_force = _output_index(plant, "actuator_force", "plant outputs")
    xc = ca.SX.sym("xc", n)
    y = ca.SX.sym("y", len(plant.output_names))
    force = y[i_force] - y_eq[i_force]
    xp = ca.mtimes(Ad, xc) + ca.mtimes(Bd, force)
    ys = ca.vertcat(*[y[i] - y_eq[i] for i in idx])
    innovation = ys - ca.mtimes(C, xp) - ca.mtimes(D, force)
    xf = xp + ca.mtimes(L, innovation)
    demand = -ca.mtimes(ca.DM(K), xf)
    u = _saturate(demand, limit)
    states = tuple(kalman_result.state_names)
    return make_controller(
        name,
        xc=xc,
        y=y,
        xc_next=xf,
        u=u,
        aux=[demand, _saturated(demand, limit), xf],
        x0=np.zeros(n),
        period=period,
        measurement_names=plant.output_names,
        command_names=(FORCE_DEMAND,),
        state_names=tuple(f"x_hat.{s}" for s in states),
        aux_names=("force_demand_unsaturated [N]", SATURATED)
        + tuple(f"x_hat.{s}" for s in states),
        y_op=y_eq,
        settings={
            "K": K.tolist(),
            "L": np.asarray(kalman_result.L).tolist(),
            "sensors": [plant.output_names[i] for i in idx],
            "sensor_noise": list(kalman_result.sensor_noise),
            "process_noise": kalman_result.process_noise,
            "force_limit": limit,
            "filter_form": "current estimate, measured actuator force as known input",
        },
    )


def _gain(K: Any, state_outputs: Sequence[str]) -> np.ndarray:
    if isinstance(K, LQRResult):
        names = tuple(strip_unit(s) for s in K.state_names)
        wanted = tuple(strip_unit(s) for s in state_outputs)
        if names and names != wanted:
            raise ControllerError(
                f"the LQR gain is for states {list(names)} but state_outputs are "
                f"{list(wanted)}; pass state_outputs in the LQR's state order"
            )
        K = K.K
    try:
        gain = np.atleast_2d(np.array(K, dtype=float))
    except (TypeError, ValueError):
        raise ControllerError(f"K must be a numeric (1, n) array; got {K!r}") from None
    if not np.all(np.isfinite(gain)):
        raise ControllerError("K must be finite; it contains NaN or inf")
    return gain


def _output_index(plant: Plant, name: str, arg: str) -> int:
    try:
        return plant.output_index(name)
    except ValueError:
        valid = ", ".join(strip_unit(s) for s in plant.output_names)
        raise ControllerError(
            f"{arg}: plant {plant.name!r} has no output {name!r}; valid outputs are: {valid}"
        ) from None


def _force_limit(force_limit: float | None) -> float | None:
    if force_limit is None:
        return None
    if isinstance(force_limit, bool) or not isinstance(force_limit, (int, float)):
        raise ControllerError(f"force_limit must be a number of N > 0 or None; got {force_limit!r}")
    if not (np.isfinite(force_limit) and force_limit > 0):
        raise ControllerError(
            f"force_limit must be finite and > 0 N (or None for no limit); got {force_limit!r}"
        )
    return float(force_limit)


def _saturate(u: ca.SX, limit: float | None) -> ca.SX:
    return u if limit is None else ca.fmin(ca.fmax(u, -limit), limit)


def _saturated(u: ca.SX, limit: float | None) -> ca.SX:
    """1.0 while the demand exceeds the force limit, else 0.0."""
    return ca.SX(0.0) if limit is None else ca.if_else(ca.fabs(u) > limit, 1.0, 0.0)

