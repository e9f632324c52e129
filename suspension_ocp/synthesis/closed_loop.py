"""Closed loops and loop transfers of a linear plant and a linear controller.

The one place where a plant and a controller, both :class:`LinearSystem`, are
connected. The timing is the simulator's: a discrete controller sampled every
``T`` seconds reads ``y_k = C x_k + D u_{k-1} + F w_k`` (the measurement taken
under the command still applied, so there is no algebraic loop through the
body accelerometer), computes ``u_k`` and holds it over ``[t_k, t_k + T)``.
The plant is sampled with :meth:`LinearSystem.discretize` (zero-order hold).

* :func:`sampled_plant`: the plant as a discrete controller sees it, with the
  previous command as an extra state when a measured output has feedthrough
  from the input;
* :func:`discrete_closed_loop`: plant and controller in feedback, from the
  plant's disturbances (and the controller's references) to every plant output
  and the command;
* :func:`loop_transfer`: the loop broken at the plant input, ``L = -K G`` in
  the negative-feedback convention (the closed loop is stable when ``1 + L``
  has no unstable zeros), for stability margins;
* :func:`lifted_plant`: the plant over one frame of a multi-rate controller,
  sampled at each of its ``k`` ticks (:func:`discrete_closed_loop` closes a
  lifted controller, ``Controller.linearize()`` of a multi-rate cascade,
  around it).

Multi-rate loops. A lifted controller (``ticks = k > 1``) reads the plant
outputs at the ticks ``t_0 + j T/k`` of each frame of period ``T`` and
commands the input held over each tick; the measurement at tick ``j`` is
taken under the command of tick ``j - 1`` (the previous frame's last command
at ``j = 0``), as in the simulator. Inputs and outputs of lifted systems are
stacked tick by tick, labels ``"tick<j>.<label>"``. The loop is closed per
frame: the closed loop is an ordinary discrete system of period ``T`` whose
outputs are the plant outputs and the command at every tick. Stability
margins of such lifted MIMO loops are not computed here (:func:`loop_transfer`
refuses them).
* :func:`road_input_form`: the plant with one physical road input (the road
  height, its velocity implied, or the road velocity, its height integrated)
  instead of the pair ``(z_r, dz_r)`` the simulator feeds, so that a step or a
  Bode plot from it is the physical one.

A controller is a :class:`LinearSystem` from plant outputs (its
``input_names`` name them) to the plant input (its one output), continuous
(``period=None``) or discrete (e.g. ``Controller.linearize()``), or a static
state-feedback gain ``K`` (``u = -K x``) given as an array.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..exceptions import ControllerError, SuspensionOCPError
from ..labels import ROAD_HEIGHT, ROAD_VELOCITY, plain_labels, strip_tick, strip_unit, tick_label
from ..models.linear import LinearSystem
from ..validation import check_int, check_number

__all__ = ["LinearController", "as_linear_controller", "sampled_plant", "held_over",
           "discrete_closed_loop", "loop_transfer", "lifted_plant", "ROAD_INPUTS",
           "road_input_form", "road_rate_outputs"]

ROAD_INPUTS = ("height", "velocity")
"""Physical road inputs of :func:`road_input_form`."""


@dataclasses.dataclass(frozen=True)
class LinearController:
    """A linear controller resolved against a plant: ``u = Cc xc + Dc y_meas``.

    Attributes
    ----------
    A, B, C, D : ndarray
        Controller matrices (``xc' = A xc + B y_meas``, ``u = C xc + D y_meas``).
    E, F : ndarray
        Columns of the controller's references (``xc' += E r``, ``u += F r``).
    measured : tuple of int
        Indices of the plant outputs the controller reads, in ``B``/``D`` column
        order; empty for state feedback.
    state_feedback : bool
        True if the controller reads the plant state itself (a gain ``K``).
    period : float or None
        Sampling period (s); None for a continuous controller.
    state_names, reference_names : tuple of str
        Labels of the controller state and references.
    ticks : int
        Ticks per period of a lifted (multi-rate) controller: ``B``, ``D`` then
        have ``ticks`` column blocks (one per tick, the ``measured`` outputs in
        each) and ``C``, ``D``, ``F`` one row per tick.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    E: np.ndarray
    F: np.ndarray
    measured: tuple[int, ...]
    state_feedback: bool
    period: float | None
    state_names: tuple[str, ...] = ()
    reference_names: tuple[str, ...] = ()
    ticks: int = 1


def _tick_names(names: Sequence[str], ticks: int, what: str) -> list[str]:
    """The labels of tick 0 of a lifted system, checked to repeat at every tick."""
    per = len(names) // ticks
    base = [strip_tick(n, 0, what) for n in names[:per]]
    for j in range(1, ticks):
        if [strip_tick(n, j, what) for n in names[j * per:(j + 1) * per]] != base:
            raise ControllerError(
                f"the lifted controller's {what} must repeat the same signals at every "
                f"tick (labels 'tick<j>.<signal>'); tick {j} differs from tick 0"
            )
    return base


def _finite(name: str, M: np.ndarray) -> np.ndarray:
    if not np.all(np.isfinite(M)):
        raise ControllerError(f"controller {name} must be finite; it contains NaN or inf")
    return M


def as_linear_controller(
    plant: LinearSystem,
    controller: Any,
    *,
    period: float | None = None,
    measurements: Sequence[str] | None = None,
) -> LinearController:
    """Resolve a linear controller against a plant (which outputs it reads, its rate).

    Parameters
    ----------
    plant : LinearSystem
        Plant with one control input: continuous (sampled at the controller's
        period) or already discrete, e.g. a linearised inner loop, whose own
        period and output timing are then used as they are.
    controller : LinearSystem, array_like or tuple
        * a :class:`LinearSystem` from plant outputs (``input_names``) to the
          plant input (one output), continuous or discrete, e.g. from
          ``Controller.linearize()``; its disturbances are references;
        * a static state-feedback gain ``K`` of shape (1, n_states), ``u = -K x``;
        * a tuple ``(A, B, C, D)`` reading the plant outputs named in
          ``measurements`` (all outputs if omitted).
    period : float, optional
        Sampling period (s) of a static gain or a tuple controller; a discrete
        LinearSystem brings its own (passing another is an error).
    measurements : sequence of str, optional
        Plant outputs read by a tuple controller.

    Returns
    -------
    LinearController
    """
    if not isinstance(plant, LinearSystem):
        raise SuspensionOCPError(
            f"plant must be a LinearSystem (plant.linearize()); got {type(plant).__name__}"
        )
    if len(plant.input_names) != 1:
        raise ControllerError(
            f"the loop is single-input; the plant has {len(plant.input_names)} inputs "
            f"({', '.join(plant.input_names)})"
        )
    if period is not None:
        period = check_number("period", period, "s", error=ControllerError)
    if plant.is_discrete:  # already sampled (e.g. a linearised inner loop): its own period
        if period is not None and abs(period - plant.period) > 1e-12 * period:
            raise ControllerError(
                f"period = {period} s differs from the discrete plant's period {plant.period} s"
            )
        period = plant.period
        if isinstance(controller, LinearSystem) and not controller.is_discrete:
            raise ControllerError("a discrete plant needs a discrete (or static) controller")
    if isinstance(controller, LinearSystem):
        if controller.is_discrete:
            if period is not None and abs(period - controller.period) > 1e-12 * period:
                raise ControllerError(
                    f"period = {period} s differs from the controller's period "
                    f"{controller.period} s; omit period"
                )
            period = controller.period
        k = controller.ticks
        if len(controller.output_names) != k:
            raise ControllerError(
                "the controller must have one output (the plant input)"
                + (f" per tick ({k} ticks)" if k > 1 else "") + "; got "
                f"{len(controller.output_names)}: {list(controller.output_names)}"
            )
        inputs = (controller.input_names if k == 1 else
                  _tick_names(controller.input_names, k, "input"))
        idx = tuple(plant.output_index(strip_unit(n)) for n in inputs)
        c = controller
        return LinearController(
            A=_finite("A", c.A), B=_finite("B", c.B), C=_finite("C", c.C), D=_finite("D", c.D),
            E=_finite("E", c.E), F=_finite("F", c.F), measured=idx, state_feedback=False,
            period=period, state_names=c.state_names, reference_names=c.disturbance_names,
            ticks=k,
        )
    if isinstance(controller, tuple) and len(controller) == 4:
        Ac, Bc, Cc, Dc = (np.atleast_2d(np.asarray(m, dtype=float)) for m in controller)
        n_y = Bc.shape[1] if Bc.size else Dc.shape[1]
        if measurements is not None:
            idx = tuple(plant.output_index(n) for n in measurements)
        elif n_y == len(plant.output_names):
            idx = tuple(range(n_y))
        else:
            raise ControllerError(
                f"the controller reads {n_y} signals but the plant has "
                f"{len(plant.output_names)} outputs; pass measurements=[...] naming them"
            )
        if len(idx) != n_y:
            raise ControllerError(
                f"measurements names {len(idx)} outputs but the controller reads {n_y}"
            )
        nc = Ac.shape[0] if Ac.size else 0
        return LinearController(
            A=_finite("A", Ac.reshape(nc, nc)), B=_finite("B", Bc.reshape(nc, n_y)),
            C=_finite("C", Cc.reshape(1, nc)), D=_finite("D", Dc.reshape(1, n_y)),
            E=np.zeros((nc, 0)), F=np.zeros((1, 0)), measured=idx, state_feedback=False,
            period=period,
        )
    if hasattr(controller, "step") and hasattr(controller, "measurement_names"):
        raise ControllerError(
            f"controller {getattr(controller, 'name', '?')!r} is a Controller; pass its "
            "linear form, controller.linearize() (linearised at its operating point)"
        )
    try:
        K = np.asarray(controller, dtype=float)
    except (TypeError, ValueError):
        raise ControllerError(
            "controller must be a LinearSystem, a state-feedback gain K (u = -K x) or an "
            f"(A, B, C, D) tuple; got {type(controller).__name__}"
        ) from None
    K = K.reshape(1, -1) if K.ndim == 1 else K
    if K.shape != (1, plant.n_states):
        raise ControllerError(
            f"controller must be a state-feedback gain of shape (1, {plant.n_states}) "
            f"(u = -K x), a LinearSystem or an (A, B, C, D) tuple; got an array of shape "
            f"{K.shape}"
        )
    return LinearController(
        A=np.zeros((0, 0)), B=np.zeros((0, plant.n_states)), C=np.zeros((1, 0)),
        D=-_finite("K", K), E=np.zeros((0, 0)), F=np.zeros((1, 0)), measured=(),
        state_feedback=True, period=period,
    )


def _measured_rows(plant: LinearSystem, ctrl: LinearController) -> tuple[np.ndarray, ...]:
    if ctrl.state_feedback:
        n = plant.n_states
        return np.eye(n), np.zeros((n, 1)), np.zeros((n, plant.E.shape[1]))
    idx = list(ctrl.measured)
    return plant.C[idx], plant.D[idx], plant.F[idx]


def sampled_plant(
    plant: LinearSystem, period: float, *, delayed_feedthrough: bool
) -> LinearSystem:
    """The plant sampled with a zero-order hold, as a discrete controller sees it.

    With ``delayed_feedthrough=True`` the state is augmented with the previous
    command ``u_{k-1}`` and the outputs become ``y_k = C x_k + D u_{k-1} + F w_k``
    (no feedthrough from ``u_k``): the simulator's measurement timing.

    Parameters
    ----------
    plant : LinearSystem
        Continuous-time plant.
    period : float
        Sampling period (s).
    delayed_feedthrough : bool
        Measure under the previous command (augment the state with ``u_{k-1}``).

    Returns
    -------
    LinearSystem
        Discrete-time; state names gain ``"u_prev.<input>"`` when augmented.
    """
    d = plant.discretize(period)
    if not delayed_feedthrough:
        return d
    n, m = d.A.shape[0], d.B.shape[1]
    return dataclasses.replace(
        d,
        A=np.block([[d.A, np.zeros((n, m))], [np.zeros((m, n + m))]]),
        B=np.vstack([d.B, np.eye(m)]),
        E=np.vstack([d.E, np.zeros((m, d.E.shape[1]))]),
        C=np.hstack([d.C, d.D]),
        D=np.zeros_like(d.D),
        state_names=d.state_names + tuple(f"u_prev.{u}" for u in d.input_names),
    )


def held_over(sys: LinearSystem, ratio: int) -> LinearSystem:
    """A discrete system seen from a slower rate: inputs held over ``ratio`` periods.

    ``x[k + ratio] = A^ratio x[k] + (sum_i A^i B) u[k] + (sum_i A^i E) w[k]`` with
    ``u`` and ``w`` held over the frame, outputs sampled at the frame's start
    (``C``, ``D``, ``F`` unchanged): the loop an outer controller at
    ``ratio * period`` sees through an inner loop closed at ``period``.

    Parameters
    ----------
    sys : LinearSystem
        Discrete-time system.
    ratio : int
        Periods per frame, >= 1.

    Returns
    -------
    LinearSystem
        Discrete at ``ratio * sys.period``.
    """
    if not isinstance(sys, LinearSystem) or not sys.is_discrete:
        raise SuspensionOCPError("held_over needs a discrete LinearSystem")
    ratio = check_int("ratio", ratio, minimum=1, error=SuspensionOCPError)
    A, B, E = np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.E)
    Ar, Br, Er = np.eye(A.shape[0]), np.zeros_like(B), np.zeros_like(E)
    for _ in range(ratio):
        Br, Er = A @ Br + B, A @ Er + E
        Ar = A @ Ar
    return dataclasses.replace(sys, A=Ar, B=Br, E=Er, period=sys.period * ratio)


def _tick_maps(d: LinearSystem, ticks: int) -> list[tuple[np.ndarray, ...]]:
    """The state at each tick of a frame as a linear map of the frame's start.

    For the plant ``d`` sampled at the tick period, ``x_j = Phi_j x_0 + Gam_j U
    + Psi_j w`` for ``j = 0 .. ticks`` with ``U`` the commands of the frame's
    ticks stacked (each held over its tick) and ``w`` held over the frame.
    """
    n, m, q = d.A.shape[0], d.B.shape[1], d.E.shape[1]
    Phi, Gam, Psi = np.eye(n), np.zeros((n, ticks * m)), np.zeros((n, q))
    maps = [(Phi, Gam, Psi)]
    for j in range(ticks):
        Phi, Gam, Psi = d.A @ Phi, d.A @ Gam, d.A @ Psi + d.E
        Gam[:, j * m:(j + 1) * m] += d.B
        maps.append((Phi, Gam, Psi))
    return maps


def lifted_plant(plant: LinearSystem, period: float, ticks: int) -> LinearSystem:
    """The plant over one frame of a multi-rate controller, with the simulator's timing.

    The frame ``[t_0, t_0 + period)`` has ``ticks`` ticks ``t_j = t_0 + j T_i``,
    ``T_i = period / ticks``; the command ``u_j`` is held over tick ``j``
    (zero-order hold, :meth:`LinearSystem.discretize` at ``T_i``) and the
    disturbance over the frame. The state is ``[x, u_prev]`` (``u_prev`` the
    previous frame's last command) and the outputs are the measurements at
    every tick, taken under the command still applied,
    ``y_j = C x_j + D u_{j-1} + F w`` (``u_{-1} = u_prev``)::

        [x, u_prev]_{next} = A_L [x, u_prev] + B_L U + E_L w
                         Y = C_L [x, u_prev] + D_L U + F_L w

    with ``U = [u_0; ...; u_{k-1}]`` and ``Y = [y_0; ...; y_{k-1}]`` stacked tick
    by tick; ``D_L`` is strictly block lower triangular (a measurement never
    sees its own tick's command).

    Parameters
    ----------
    plant : LinearSystem
        Continuous-time plant.
    period : float
        Frame period (s), the period of the slow block.
    ticks : int
        Ticks per frame, >= 1.

    Returns
    -------
    LinearSystem
        Discrete, ``period`` the frame, ``ticks`` set; inputs and outputs
        labelled ``"tick<j>.<label>"`` (unprefixed for ``ticks = 1``).
    """
    if plant.is_discrete:
        raise SuspensionOCPError("plant must be continuous-time; it is sampled here")
    T = check_number("period", period, "s", error=ControllerError)
    if isinstance(ticks, bool) or not isinstance(ticks, (int, np.integer)) or ticks < 1:
        raise ControllerError(f"ticks must be an integer >= 1; got {ticks!r}")
    d = plant.discretize(T / ticks)
    n, m = d.A.shape[0], d.B.shape[1]
    maps = _tick_maps(d, ticks)
    Phi_k, Gam_k, Psi_k = maps[-1]
    last = np.zeros((m, ticks * m))
    last[:, (ticks - 1) * m:] = np.eye(m)
    C_rows, D_rows, F_rows = [], [], []
    for j in range(ticks):
        Phi, Gam, Psi = maps[j]
        prev = np.zeros((m, ticks * m))
        if j:
            prev[:, (j - 1) * m:j * m] = np.eye(m)
        C_rows.append(np.hstack([plant.C @ Phi, plant.D if j == 0 else np.zeros_like(plant.D)]))
        D_rows.append(plant.C @ Gam + plant.D @ prev)
        F_rows.append(plant.C @ Psi + plant.F)

    def per_tick(names: tuple[str, ...]) -> tuple[str, ...]:
        return names if ticks == 1 else tuple(tick_label(j, x) for j in range(ticks)
                                              for x in names)

    return LinearSystem(
        A=np.block([[Phi_k, np.zeros((n, m))], [np.zeros((m, n + m))]]),
        B=np.vstack([Gam_k, last]),
        E=np.vstack([Psi_k, np.zeros((m, Psi_k.shape[1]))]),
        C=np.vstack(C_rows), D=np.vstack(D_rows), F=np.vstack(F_rows),
        state_names=plant.state_names + tuple(f"u_prev.{u}" for u in plant.input_names),
        input_names=per_tick(plant.input_names),
        disturbance_names=plant.disturbance_names,
        output_names=per_tick(plant.output_names),
        period=T, ticks=ticks,
    )


def _lifted_closed_loop(plant: LinearSystem, ctrl: LinearController) -> LinearSystem:
    """:func:`discrete_closed_loop` for a lifted (multi-rate) controller.

    The frame's commands solve ``U = Cc xc + Dc (S Y) + Fc r`` with ``Y`` from
    :func:`lifted_plant`; ``I - Dc S D_L`` is unit lower triangular for a
    causal controller, so the loop is well posed.
    """
    k, T = ctrl.ticks, ctrl.period
    lp = lifted_plant(plant, T, k)
    d = plant.discretize(T / k)
    maps = _tick_maps(d, k)
    n, m = plant.n_states, len(plant.input_names)
    n_out, n_p, n_c = len(plant.output_names), lp.A.shape[0], ctrl.A.shape[0]
    ny = len(ctrl.measured)
    for j in range(k):
        if np.any(ctrl.D[j * m:(j + 1) * m, (j + 1) * ny:] != 0.0):
            raise ControllerError(
                f"the lifted controller is not causal: its command at tick {j} reads "
                "measurements of later ticks"
            )
    sel = [j * n_out + i for j in range(k) for i in ctrl.measured]
    Cy, Dy, Fy = lp.C[sel], lp.D[sel], lp.F[sel]
    M = np.eye(k * m) - ctrl.D @ Dy
    Ux = np.linalg.solve(M, np.hstack([ctrl.D @ Cy, ctrl.C]))
    Uw = np.linalg.solve(M, ctrl.D @ Fy)
    Ur = np.linalg.solve(M, ctrl.F)
    feed = np.vstack([lp.B, ctrl.B @ Dy])
    Acl = np.block([[lp.A, np.zeros((n_p, n_c))], [ctrl.B @ Cy, ctrl.A]]) + feed @ Ux
    Ecl = np.vstack([lp.E, ctrl.B @ Fy]) + feed @ Uw
    Bcl = np.vstack([np.zeros((n_p, ctrl.E.shape[1])), ctrl.E]) + feed @ Ur
    rows_x, rows_r, rows_w, names = [], [], [], []
    cmd = plain_labels(plant.input_names)
    for j in range(k):
        Phi, Gam, Psi = maps[j]
        pick = np.zeros((m, k * m))
        pick[:, j * m:(j + 1) * m] = np.eye(m)
        state = np.hstack([plant.C @ Phi, np.zeros((n_out, n_p - n + n_c))])
        via_u = plant.C @ Gam + plant.D @ pick
        rows_x += [state + via_u @ Ux, pick @ Ux]
        rows_w += [plant.C @ Psi + plant.F + via_u @ Uw, pick @ Uw]
        rows_r += [via_u @ Ur, pick @ Ur]
        names += [tick_label(j, o) for o in plant.output_names]
        names += [tick_label(j, f"command.{u}") for u in cmd]
    state_names = lp.state_names + tuple(f"controller.{x}" for x in (
        ctrl.state_names or [f"x{i}" for i in range(n_c)]))
    ref_names = ctrl.reference_names or tuple(f"r{i} [-]" for i in range(ctrl.E.shape[1]))
    return LinearSystem(
        A=Acl, B=Bcl, E=Ecl, C=np.vstack(rows_x), D=np.vstack(rows_r), F=np.vstack(rows_w),
        state_names=state_names, input_names=tuple(ref_names),
        disturbance_names=plant.disturbance_names, output_names=tuple(names),
        period=T, ticks=k,
    )


def _needs_delay(Cm: np.ndarray, Dm: np.ndarray, ctrl: LinearController) -> bool:
    """True if the controller reads a measurement with feedthrough from the input."""
    if ctrl.state_feedback:
        return False
    return bool(np.any(ctrl.B @ Dm != 0.0) or np.any(ctrl.D @ Dm != 0.0))


def discrete_closed_loop(
    plant: LinearSystem,
    controller: Any,
    *,
    period: float | None = None,
    measurements: Sequence[str] | None = None,
) -> LinearSystem:
    """Plant and discrete controller in feedback, with the simulator's timing.

    States ``[x, u_prev (if a measured output has input feedthrough), xc]``.
    With ``y_k = C_m x_k + D_m u_{k-1} + F_m w_k`` and
    ``u_k = Cc xc_k + Dc y_k + Fc r_k``::

        x_{k+1}  = Ad x_k + Bd u_k + Ed w_k
        xc_{k+1} = Ac xc_k + Bc y_k + Ec r_k

    The outputs are every plant output under the current command,
    ``z_k = C x_k + D u_k + F w_k`` (what the simulator logs), then the command.

    A lifted controller (``Controller.linearize()`` of a multi-rate cascade,
    ``ticks = k``) is closed around :func:`lifted_plant` over its frame: the
    states are ``[x, u_prev, xc]`` at the frame's start, and the outputs are,
    tick by tick, every plant output and the command at that tick, labelled
    ``"tick<j>.<output>"`` and ``"tick<j>.command.<input>"`` (the plant state
    at tick ``j`` propagated with the commands of the earlier ticks).

    Parameters
    ----------
    plant : LinearSystem
        Continuous-time plant with one control input.
    controller : LinearSystem, array_like or tuple
        See :func:`as_linear_controller`; continuous controllers need ``period``
        only if static (a gain); dynamic ones must be discrete.
    period : float, optional
        Sampling period (s) of a static gain; default the controller's.
    measurements : sequence of str, optional
        Plant outputs read by a tuple controller.

    Returns
    -------
    LinearSystem
        Discrete-time, ``period = T``; inputs: the controller's references;
        disturbances: the plant's (held over each period); outputs: the plant's
        outputs and the command (per tick for a lifted controller, ``ticks``
        set).
    """
    if isinstance(plant, LinearSystem) and plant.is_discrete:
        raise SuspensionOCPError(
            "plant must be continuous-time; discrete_closed_loop samples it at the controller's "
            "period"
        )
    ctrl = as_linear_controller(plant, controller, period=period, measurements=measurements)
    if ctrl.period is None:
        raise ControllerError(
            "discrete_closed_loop needs a sampled controller: pass a discrete LinearSystem "
            "(Controller.linearize()) or period= for a static gain"
        )
    if ctrl.ticks > 1:
        return _lifted_closed_loop(plant, ctrl)
    T = ctrl.period
    Cm, Dm, Fm = _measured_rows(plant, ctrl)
    delay = _needs_delay(Cm, Dm, ctrl)
    sp = sampled_plant(plant, T, delayed_feedthrough=delay)
    n_p, n_c = sp.A.shape[0], ctrl.A.shape[0]
    nx = plant.n_states
    if ctrl.state_feedback:
        Cm_s = np.hstack([np.eye(nx), np.zeros((nx, n_p - nx))])
        Dm_s = np.zeros((nx, 1))
    elif delay:
        Cm_s = np.hstack([Cm, Dm])
        Dm_s = np.zeros_like(Dm)
    else:
        Cm_s, Dm_s = Cm, Dm
    if np.any(Dm_s != 0.0) and np.any(ctrl.D != 0.0):
        # u_k = Cc xc + Dc (Cm x + Dm u_k): solve the algebraic loop once
        gain = 1.0 - float((ctrl.D @ Dm_s)[0, 0])
        if abs(gain) < 1e-12:
            raise ControllerError("the loop is not well posed: 1 - Dc Dm = 0")
    else:
        gain = 1.0
    Fm_s = Fm
    # u_k as a row of [x_s, xc] plus disturbance and reference columns
    Ux = np.hstack([ctrl.D @ Cm_s, ctrl.C]) / gain
    Uw = (ctrl.D @ Fm_s) / gain
    Ur = ctrl.F / gain
    Ad = np.block([[sp.A, np.zeros((n_p, n_c))],
                   [ctrl.B @ Cm_s, ctrl.A]]) + np.vstack([sp.B, ctrl.B @ Dm_s]) @ Ux
    Ed = np.vstack([sp.E, ctrl.B @ Fm_s]) + np.vstack([sp.B, ctrl.B @ Dm_s]) @ Uw
    Bd = np.vstack([np.zeros((n_p, ctrl.E.shape[1])), ctrl.E]) + np.vstack(
        [sp.B, ctrl.B @ Dm_s]) @ Ur
    C_plant = np.hstack([plant.C, np.zeros((plant.C.shape[0], n_p - nx + n_c))])
    Cz = np.vstack([C_plant + plant.D @ Ux, Ux])
    Fz = np.vstack([plant.F + plant.D @ Uw, Uw])
    Dz = np.vstack([plant.D @ Ur, Ur])
    state_names = sp.state_names + tuple(f"controller.{s}" for s in (
        ctrl.state_names or [f"x{i}" for i in range(n_c)]))
    ref_names = ctrl.reference_names or tuple(f"r{i} [-]" for i in range(ctrl.E.shape[1]))
    return LinearSystem(
        A=Ad, B=Bd, E=Ed, C=Cz, D=Dz, F=Fz,
        state_names=state_names,
        input_names=tuple(ref_names),
        disturbance_names=plant.disturbance_names,
        output_names=plant.output_names + tuple(f"command.{u}" for u in plain_labels(
            plant.input_names)),
        period=T,
    )


def loop_transfer(
    plant: LinearSystem,
    controller: Any,
    *,
    period: float | None = None,
    measurements: Sequence[str] | None = None,
) -> LinearSystem:
    """The loop broken at the plant input: ``L = -C(s) G_yu(s)``, a SISO LinearSystem.

    Negative-feedback convention: the closed loop is ``1 / (1 + L)`` from an
    input disturbance, stable when ``1 + L`` has no zeros outside the stability
    region. For static state feedback ``L = K (sI - A)^-1 B``. A discrete
    controller sees the ZOH-sampled plant with the simulator's timing (see
    :func:`discrete_closed_loop`).

    Parameters
    ----------
    plant : LinearSystem
        Plant with one control input, continuous or already discrete (see
        :func:`as_linear_controller`).
    controller : LinearSystem, array_like or tuple
        See :func:`as_linear_controller`.
    period : float, optional
        Sampling period (s) of a static gain or tuple controller.
    measurements : sequence of str, optional
        Plant outputs read by a tuple controller.

    Returns
    -------
    LinearSystem
        One input (``"loop_input [-]"``), one output (``"loop_output [-]"``),
        ``period`` of the controller (None: continuous).
    """
    ctrl = as_linear_controller(plant, controller, period=period, measurements=measurements)
    if ctrl.ticks > 1:
        raise ControllerError(
            f"loop_transfer needs a single-rate controller; this one is lifted over "
            f"{ctrl.ticks} ticks (a multi-rate cascade), whose loop broken at the plant input "
            "is a MIMO lifted system: margins of those are not implemented. Break the loop "
            "at the outer block (Design.margin_controller) or use discrete_closed_loop for "
            "stability"
        )
    T = ctrl.period
    Cm, Dm, _ = _measured_rows(plant, ctrl)
    A, B = plant.A, plant.B
    if plant.is_discrete:  # the plant's own sampling and output timing
        if ctrl.state_feedback:
            Cm, Dm = np.eye(A.shape[0]), np.zeros((A.shape[0], 1))
    elif T is not None:
        delay = _needs_delay(Cm, Dm, ctrl)
        sp = sampled_plant(plant, T, delayed_feedthrough=delay)
        A, B = sp.A, sp.B
        if delay:
            Cm, Dm = np.hstack([Cm, Dm]), np.zeros_like(Dm)
        elif ctrl.state_feedback:
            Cm = np.eye(A.shape[0])
            Dm = np.zeros((A.shape[0], 1))
    n, nc = A.shape[0], ctrl.A.shape[0]
    AL = np.block([[A, np.zeros((n, nc))], [ctrl.B @ Cm, ctrl.A]])
    BL = np.vstack([B, ctrl.B @ Dm])
    CL = -np.hstack([ctrl.D @ Cm, ctrl.C])
    DL = -(ctrl.D @ Dm)
    names = tuple(f"plant.{s}" for s in plain_labels(plant.state_names))
    names += tuple(f"plant.x{i}" for i in range(len(names), n))
    names += tuple(f"controller.x{i}" for i in range(nc))
    return LinearSystem(
        A=AL, B=BL, E=np.zeros((n + nc, 0)), C=CL, D=DL.reshape(1, 1), F=np.zeros((1, 0)),
        state_names=names, input_names=("loop_input [-]",), disturbance_names=(),
        output_names=("loop_output [-]",), period=T,
    )


def _road_columns(plant: LinearSystem) -> tuple[int, int]:
    if not isinstance(plant, LinearSystem) or plant.is_discrete:
        raise SuspensionOCPError(
            "plant must be a continuous-time LinearSystem (plant.linearize()); got "
            f"{type(plant).__name__}"
        )
    try:
        return (plant.disturbance_index(strip_unit(ROAD_HEIGHT)),
                plant.disturbance_index(strip_unit(ROAD_VELOCITY)))
    except ValueError:
        raise SuspensionOCPError(
            f"plant must have the disturbances {ROAD_HEIGHT!r} and {ROAD_VELOCITY!r}; it has "
            f"{list(plant.disturbance_names)}"
        ) from None


def road_rate_outputs(plant: LinearSystem) -> tuple[str, ...]:
    """Outputs with a direct road-velocity term: improper from the road height.

    The dynamic tire load (7) ``k_t (z_u - z_r) + c_t (dz_u - dz_r)`` holds
    ``-c_t dz_r``: from the road height it is ``-c_t s z_r``, which no
    state-space model holds (it is empty for ``c_t = 0``).

    Parameters
    ----------
    plant : LinearSystem
        Continuous plant with disturbances ``road_height`` and ``road_velocity``.

    Returns
    -------
    tuple of str
        Their labels, in output order.
    """
    _, i_v = _road_columns(plant)
    return tuple(n for n, f in zip(plant.output_names, plant.F[:, i_v]) if f != 0.0)


def road_input_form(plant: LinearSystem, road_input: str = "height") -> LinearSystem:
    """The plant with one physical road input instead of the pair ``(z_r, dz_r)``.

    The plant's models take the road height and velocity as two disturbances
    (``dx = A x + B u + E_h z_r + E_v dz_r``, ``y = C x + D u + F_h z_r + F_v dz_r``)
    that the simulator feeds consistently; alone, either column is not a road
    (a height with no velocity moves only the absolute displacements). Here:

    * ``road_input="height"``: the response to a road of height ``z_r``, its
      velocity ``s z_r`` implied. With ``x~ = x - E_v z_r`` (the state the road
      velocity would have kicked), ``dx~ = A x~ + B u + (A E_v + E_h) z_r`` and
      ``y = C x~ + D u + (C E_v + F_h) z_r + F_v dz_r``. The last term is
      improper (:func:`road_rate_outputs`, the tire damping's ``-c_t s z_r``)
      and is dropped: the rows of those outputs are exact for a road held
      between samples (a staircase, as :meth:`LinearSystem.discretize` holds
      it), where ``dz_r = 0`` except at the steps; a caller wanting a smooth
      road's response of those outputs multiplies the velocity form's by ``s``.
      The state names are kept (the state is ``x~``, equal to ``x`` on a level
      road).
    * ``road_input="velocity"``: the response to a road of velocity ``dz_r``,
      its height ``z_r`` integrated in one more state ``road_height [m]``
      (``dz_r`` in, a pole at ``s = 0`` that belongs to the road, not the
      loop). Every output is proper.

    Parameters
    ----------
    plant : LinearSystem
        Continuous plant with disturbances ``road_height`` and ``road_velocity``
        (``plant.linearize()``).
    road_input : str
        ``"height"`` or ``"velocity"`` (:data:`ROAD_INPUTS`).

    Returns
    -------
    LinearSystem
        Continuous, the same inputs and outputs, one disturbance (``road_height
        [m]`` or ``road_velocity [m/s]``).
    """
    i_h, i_v = _road_columns(plant)
    if road_input not in ROAD_INPUTS:
        raise SuspensionOCPError(
            f"road_input must be one of {', '.join(ROAD_INPUTS)}; got {road_input!r}"
        )
    e_h, e_v = plant.E[:, [i_h]], plant.E[:, [i_v]]
    f_h, f_v = plant.F[:, [i_h]], plant.F[:, [i_v]]
    if road_input == "height":
        return dataclasses.replace(
            plant, E=plant.A @ e_v + e_h, F=plant.C @ e_v + f_h,
            disturbance_names=(ROAD_HEIGHT,),
        )
    n, m = plant.n_states, plant.B.shape[1]
    A = np.block([[plant.A, e_h], [np.zeros((1, n + 1))]])
    return dataclasses.replace(
        plant,
        A=A,
        B=np.vstack([plant.B, np.zeros((1, m))]),
        E=np.vstack([e_v, [[1.0]]]),
        C=np.hstack([plant.C, f_h]),
        F=f_v,
        state_names=plant.state_names + (ROAD_HEIGHT,),
        disturbance_names=(ROAD_VELOCITY,),
    )
