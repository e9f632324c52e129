"""The one controller interface every controller implements.

A controller is a discrete-time block sampled every ``period`` seconds, given
as one CasADi Function with its state explicit::

    step(xc, y, r) -> (xc_next, u, aux)

``xc`` is the controller state, ``y`` the plant's measurement vector (the
plant's outputs, in ``plant.output_names`` order), ``r`` the reference
(external, usually zero) and ``u`` the command held over the next period.
``aux`` are named internal signals (desired force, saturation flags, fuzzy
gains...) logged by the simulator. Blocks chain with :func:`cascade`: the
outer block's command is the inner block's reference, so an outer controller
drives an ideal force actuator or a hydraulic force loop alike.

Conventions the rest of the package relies on (:mod:`suspension_ocp.labels`):

* an aux signal labelled :data:`~suspension_ocp.labels.SATURATED` (``"saturated [-]"``,
  any cascade prefix) is 1 while the block's command is limited; the simulator's
  saturation metrics are the maximum over all such flags;
* the outer controllers command :data:`~suspension_ocp.labels.FORCE_DEMAND`
  (``"force_demand [N]"``), the desired actuator force; an inner block (the
  hydraulic force loop, or the ideal actuator) takes it as its reference and
  commands the plant's input;
* every label carries its SI unit in brackets.

Every controller knows the measurement it sees at the plant's equilibrium
(``y_op``), so :meth:`Controller.linearize` linearises it at its operating
point: the steady controller state for the equilibrium measurements.

Multi-rate cascades
-------------------
``cascade(outer, inner)`` accepts ``outer.period = k * inner.period`` for an
integer ``k >= 1``. With ``k = 1`` the result is the single-rate block above.
With ``k > 1`` it is a multi-rate controller (``ticks = k``, ``blocks =
(outer, inner)``): over one *frame* of ``period = outer.period`` the
simulator measures the plant at every inner tick ``j = 0 .. k-1`` (times
``t_0 + j T_i``, ``T_i = tick_period = period / k``), runs ``outer`` once on
the tick-0 measurement and ``inner`` at every tick on that tick's
measurement with ``outer``'s command (held over the frame) as its reference.
Its :attr:`~Controller.step` is the *lifted* frame step::

    step(xc, Y, r) -> (xc_next, U, AUX)

with ``Y`` (n_y, k) the measurements at the frame's ticks (column ``j`` is
tick ``j``), ``U`` (n_u, k) the commands of the ticks, ``AUX`` (n_aux, k) the
aux signals of each tick (``outer``'s command and aux held over the frame).
It is causal: column ``j`` of ``U`` depends on columns ``0 .. j`` of ``Y``
only. :meth:`Controller.linearize` returns that lifted system with inputs and
outputs stacked tick by tick (``vec(Y)``: tick 0's measurements, then tick
1's, ...), labels :func:`~suspension_ocp.labels.tick_label`
(``"tick<j>.<label>"``), ``period`` the frame and ``ticks = k``;
:func:`~suspension_ocp.synthesis.closed_loop.discrete_closed_loop` closes it
around the plant lifted over the same frame.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np

from ..exceptions import ControllerError
from ..labels import plain_labels, tick_label
from ..models.linear import LinearSystem
from ..models.plant import Plant
from ..validation import check_instance, check_number

__all__ = [
    "Controller",
    "ControllerOperatingPoint",
    "cascade",
    "make_controller",
    "check_period",
    "check_plant",
    "check_controller",
]


@dataclasses.dataclass(frozen=True)
class ControllerOperatingPoint:
    """A steady state of a controller for constant measurements and reference.

    Attributes
    ----------
    state : ndarray
        ``xc`` with ``step(xc, y_op, r_op)`` returning ``xc`` again.
    command : ndarray
        The command ``u`` held there; for a multi-rate controller the commands of
        the frame's ticks, stacked tick by tick.
    measurement : ndarray
        ``y_op``, the measurements it was computed for.
    reference : ndarray
        ``r_op``.
    """

    state: np.ndarray
    command: np.ndarray
    measurement: np.ndarray
    reference: np.ndarray


@dataclasses.dataclass(frozen=True)
class Controller:
    """A discrete controller: a CasADi step Function and its labels.

    Attributes
    ----------
    name : str
        Short name, e.g. ``"passive"``, ``"lqr"``, ``"fpl"``.
    step : casadi.Function
        ``(xc, y, r) -> (xc_next, u, aux)``; for a multi-rate controller the
        lifted frame step ``(xc, Y, r) -> (xc_next, U, AUX)`` with one column
        per tick (module docstring).
    x0 : ndarray
        Initial controller state.
    period : float
        Sampling period (s); for a multi-rate controller the frame, the period
        of its slowest block.
    measurement_names : tuple of str
        Plant output labels the controller was built for (its ``y``).
    command_names : tuple of str
        Labels of ``u``.
    reference_names : tuple of str
        Labels of ``r``.
    state_names : tuple of str
        Labels of ``xc``.
    aux_names : tuple of str
        Labels of ``aux``.
    settings : mapping
        The design settings (gains, weights, rule files) for result metadata.
    y_op : ndarray
        The measurement vector at the plant's equilibrium (the plant's outputs
        at ``x_eq, u_eq`` on a flat road): the default operating point of
        :meth:`linearize`. Zero if not given.
    ticks : int
        Ticks of the fastest block per ``period``: 1 for a single-rate
        controller, ``k`` for a multi-rate cascade.
    blocks : tuple of Controller
        ``(outer, inner)`` of a multi-rate cascade, which the simulator runs
        at their own rates; empty for a single-rate controller.
    """

    name: str
    step: ca.Function
    x0: np.ndarray
    period: float
    measurement_names: tuple[str, ...]
    command_names: tuple[str, ...]
    reference_names: tuple[str, ...] = ()
    state_names: tuple[str, ...] = ()
    aux_names: tuple[str, ...] = ()
    settings: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    y_op: np.ndarray | None = None
    ticks: int = 1
    blocks: tuple[Controller, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "x0", np.asarray(self.x0, float).ravel())
        n_y = len(self.measurement_names)
        y_op = np.zeros(n_y) if self.y_op is None else np.asarray(self.y_op, float).ravel()
        if y_op.size != n_y or not np.all(np.isfinite(y_op)):
            raise ControllerError(
                f"controller {self.name!r}: y_op must hold {n_y} finite measurements (the "
                f"plant's equilibrium outputs); got {y_op.size} values"
            )
        object.__setattr__(self, "y_op", y_op)
        check_period(self.period)
        self._check_ticks()
        shapes = {
            "xc": len(self.state_names),
            "y": len(self.measurement_names),
            "r": len(self.reference_names),
        }
        for i, (label, n) in enumerate(shapes.items()):
            got = self.step.size1_in(i)
            if got != n:
                raise ControllerError(
                    f"controller {self.name!r}: step input {label} has {got} rows but "
                    f"{n} labels were given"
                )
        outs = (len(self.state_names), len(self.command_names), len(self.aux_names))
        for i, n in enumerate(outs):
            if self.step.size1_out(i) != n:
                raise ControllerError(
                    f"controller {self.name!r}: step output {i} has "
                    f"{self.step.size1_out(i)} rows but {n} labels were given"
                )
        if self.x0.size != len(self.state_names):
            raise ControllerError(
                f"controller {self.name!r}: x0 has {self.x0.size} entries, "
                f"expected {len(self.state_names)}"
            )

    def _check_ticks(self) -> None:
        k = self.ticks
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
            raise ControllerError(
                f"controller {self.name!r}: ticks must be an integer >= 1; got {k!r}"
            )
        if (k > 1) != bool(self.blocks) or (k > 1 and len(self.blocks) != 2):
            raise ControllerError(
                f"controller {self.name!r}: a multi-rate controller (ticks > 1) carries its "
                "two blocks (outer, inner) and a single-rate one none; build it with "
                "cascade(outer, inner)"
            )
        if self.step.size2_in(1) != k:
            raise ControllerError(
                f"controller {self.name!r}: step input y has {self.step.size2_in(1)} "
                f"columns but ticks = {k}"
            )
        for i in (1, 2):
            if self.step.size2_out(i) != k:
                raise ControllerError(
                    f"controller {self.name!r}: step output {i} has "
                    f"{self.step.size2_out(i)} columns but ticks = {k}"
                )

    @property
    def n_states(self) -> int:
        """Number of controller states."""
        return len(self.state_names)

    @property
    def tick_period(self) -> float:
        """Period of the fastest block (s): ``period / ticks``."""
        return self.period / self.ticks

    @property
    def is_multirate(self) -> bool:
        """True for a multi-rate cascade (``ticks > 1``)."""
        return self.ticks > 1

    def __call__(self, xc: Any, y: Any, r: Any | None = None) -> tuple[np.ndarray, ...]:
        """Evaluate one step numerically: returns ``(xc_next, u, aux)`` as arrays.

        For a multi-rate controller this is the lifted frame step: ``y`` is
        (n_y, ticks), one column per tick, and ``u``, ``aux`` come back as
        (n, ticks) arrays.

        Parameters
        ----------
        xc : array_like
            Controller state.
        y : array_like
            Measurements (the plant's outputs), (n_y,) or, multi-rate, (n_y, ticks).
        r : array_like, optional
            Reference; default zero.
        """
        r = np.zeros(len(self.reference_names)) if r is None else r
        if self.ticks > 1 and np.shape(y) != (len(self.measurement_names), self.ticks):
            raise ControllerError(
                f"controller {self.name!r} is multi-rate: y must hold the measurements of "
                f"its {self.ticks} ticks, shape ({len(self.measurement_names)}, "
                f"{self.ticks}); got shape {np.shape(y)}"
            )
        out = self.step(xc, y, r)
        if self.ticks == 1:
            return tuple(np.array(v, dtype=float).ravel() for v in out)
        xn, u, aux = (np.array(v, dtype=float) for v in out)
        return xn.ravel(), u.reshape(-1, self.ticks), aux.reshape(-1, self.ticks)

    def _point(self, y_op: Any, r_op: Any) -> tuple[np.ndarray, np.ndarray]:
        y = self.y_op if y_op is None else np.asarray(y_op, float).ravel()
        r = np.zeros(len(self.reference_names)) if r_op is None else np.asarray(r_op,
                                                                                  float).ravel()
        for label, vec, n in (("y_op", y, len(self.measurement_names)),
                              ("r_op", r, len(self.reference_names))):
            if vec.size != n or not np.all(np.isfinite(vec)):
                raise ControllerError(
                    f"controller {self.name!r}: {label} must hold {n} finite values; got "
                    f"{vec.size}"
                )
        return y, r

    def operating_point(self, y_op: Any = None, r_op: Any = None) -> ControllerOperatingPoint:
        """The steady controller state for constant measurements ``y_op`` and reference ``r_op``.

        Solves ``xc = step(xc, y_op, r_op)`` by Newton's method from ``x0``
        (least-squares steps, so integrators whose steady state is not unique
        keep the value of ``x0``). Every builder of the package starts its
        controller at that steady state already; the solve then returns ``x0``.

        Parameters
        ----------
        y_op : array_like, optional
            Measurements, in ``measurement_names`` order; default :attr:`y_op`,
            the plant's equilibrium outputs.
        r_op : array_like, optional
            Reference; default zero.

        Returns
        -------
        ControllerOperatingPoint

        Raises
        ------
        ControllerError
            If no steady state is found (e.g. an integrator fed a nonzero error).
        """
        y, r = self._point(y_op, r_op)
        n = self.n_states
        xc = ca.SX.sym("xc", n)
        xn, u, _ = self.step(xc, np.tile(y.reshape(-1, 1), (1, self.ticks)), r)
        res = ca.Function("steady_state_residual", [xc],
                          [xn - xc, ca.jacobian(xn - xc, xc), ca.vec(u)])
        x = self.x0.copy()
        scale = 1.0 + np.abs(x)
        for _ in range(50):
            g, J, _ = (np.array(v, dtype=float) for v in res(x))
            g = g.ravel()
            if np.all(np.abs(g) <= 1e-10 * scale):
                break
            step = np.linalg.lstsq(J.reshape(n, n), -g, rcond=None)[0]
            x = x + step
            scale = 1.0 + np.abs(x)
        g, _, u0 = (np.array(v, dtype=float) for v in res(x))
        if n and not np.all(np.abs(g.ravel()) <= 1e-8 * (1.0 + np.abs(x))):
            worst = int(np.argmax(np.abs(g.ravel()) / (1.0 + np.abs(x))))
            raise ControllerError(
                f"controller {self.name!r} has no steady state for these measurements: state "
                f"{self.state_names[worst]!r} keeps changing (by {g.ravel()[worst]:.3g} per "
                "period); an integrator is fed a nonzero error. Pass the measurements of an "
                "equilibrium (the default, y_op)"
            )
        return ControllerOperatingPoint(state=x, command=u0.ravel(), measurement=y,
                                        reference=r)

    def linearize(self, y_op: Any = None, r_op: Any = None) -> LinearSystem:
        """The controller linearised at its operating point, as a discrete LinearSystem.

        With ``xc*`` the steady state of :meth:`operating_point` and deviations
        ``dx = xc - xc*``, ``dy = y - y_op``, ``dr = r - r_op``, ``du = u - u*``::

            dx[k+1] = A dx[k] + B dy[k] + E dr[k]
              du[k] = C dx[k] + D dy[k] + F dr[k]

        from CasADi Jacobians of :attr:`step`. Saturations and switches take the
        branch active at the operating point. For a multi-rate controller this
        is the lifted frame system (module docstring): ``dy`` stacks the
        measurements of the ``ticks`` ticks, ``du`` their commands, tick by
        tick, labels :func:`~suspension_ocp.labels.tick_label`; ``D`` is block
        lower triangular.

        Parameters
        ----------
        y_op : array_like, optional
            Measurements of the operating point; default :attr:`y_op`, the
            plant's equilibrium outputs.
        r_op : array_like, optional
            Reference of the operating point; default zero.

        Returns
        -------
        LinearSystem
            ``period`` = the controller's; inputs ``measurement_names``,
            disturbances ``reference_names``, outputs ``command_names``, states
            ``state_names`` (multi-rate: inputs and outputs per tick, ``ticks``
            set).
        """
        op = self.operating_point(y_op, r_op)
        k = self.ticks
        n, ny, nr = self.n_states, len(self.measurement_names), len(self.reference_names)
        xc = ca.SX.sym("xc", n)
        y = ca.SX.sym("y", ny, k)
        r = ca.SX.sym("r", nr)
        xn, u, _ = self.step(xc, y, r)
        u = ca.vec(u)
        jac = ca.Function("controller_jacobians", [xc, y, r],
                          [ca.jacobian(xn, v) for v in (xc, y, r)]
                          + [ca.jacobian(u, v) for v in (xc, y, r)])
        y_ticks = np.tile(op.measurement.reshape(-1, 1), (1, k))
        mats = [np.array(m, dtype=float) for m in jac(op.state, y_ticks, op.reference)]
        nu = len(self.command_names)
        shapes = [(n, n), (n, ny * k), (n, nr), (nu * k, n), (nu * k, ny * k), (nu * k, nr)]
        A, B, E, C, D, F = (m.reshape(sh) for m, sh in zip(mats, shapes, strict=True))

        def per_tick(names: tuple[str, ...]) -> tuple[str, ...]:
            if k == 1:
                return names
            return tuple(tick_label(j, name) for j in range(k) for name in names)

        return LinearSystem(
            A=A, B=B, E=E, C=C, D=D, F=F,
            state_names=self.state_names,
            input_names=per_tick(self.measurement_names),
            disturbance_names=self.reference_names,
            output_names=per_tick(self.command_names),
            period=self.period,
            ticks=k,
        )


    def to_control(self, y_op: Any = None, r_op: Any = None) -> Any:
        """The controller linearised at its operating point, as a python-control system.

        :meth:`linearize` then :meth:`LinearSystem.to_control
        <suspension_ocp.models.linear.LinearSystem.to_control>`: a discrete
        ``StateSpace`` (``dt`` = the period) with inputs the measurements, then
        the references, and outputs the commands, named by their labels
        without units.

        Parameters
        ----------
        y_op : array_like, optional
            Measurements of the operating point; default :attr:`y_op`.
        r_op : array_like, optional
            Reference of the operating point; default zero.

        Returns
        -------
        control.StateSpace
        """
        return self.linearize(y_op, r_op).to_control()


def check_period(period: float) -> float:
    """Validate a sampling period in seconds.

    Parameters
    ----------
    period : float
        Sampling period (s), finite and > 0.

    Returns
    -------
    float
    """
    return check_number("period", period, "s", error=ControllerError)


def check_plant(plant: Any) -> Plant:
    """Return ``plant`` if it is a :class:`~suspension_ocp.models.plant.Plant`, else raise.

    Parameters
    ----------
    plant : Any
        What a controller builder was given as its plant.

    Returns
    -------
    Plant

    Raises
    ------
    ControllerError
        Naming the argument and what came.
    """
    return check_instance("plant", plant, Plant, error=ControllerError,
                          what="a Plant (quarter_car() or hydraulic_quarter_car())")


def check_controller(name: str, controller: Any) -> Controller:
    """Return ``controller`` if it is a :class:`Controller`, else raise ControllerError.

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    controller : Any
        The value to check.

    Returns
    -------
    Controller
    """
    return check_instance(name, controller, Controller, error=ControllerError,
                          what="a Controller (from passive(), state_feedback(), lqg(), ...)")


def make_controller(
    name: str,
    *,
    y: ca.SX,
    u: Any,
    period: float,
    measurement_names: Sequence[str],
    command_names: Sequence[str],
    xc: ca.SX | None = None,
    xc_next: Any = None,
    r: ca.SX | None = None,
    aux: Sequence[Any] = (),
    x0: Any = None,
    reference_names: Sequence[str] = (),
    state_names: Sequence[str] = (),
    aux_names: Sequence[str] = (),
    settings: Mapping[str, Any] | None = None,
    y_op: Any = None,
) -> Controller:
    """Wrap symbolic step expressions into a :class:`Controller`.

    A stateless block (a gain, a saturation) gives only ``y``, ``u`` and the
    labels; a block with state adds ``xc`` and ``xc_next``; a block with a
    reference adds ``r``.

    Parameters
    ----------
    name : str
        Short name of the block, e.g. ``"lqr"``.
    y : casadi.SX
        Symbolic measurement vector (one entry per ``measurement_names``).
    u : casadi expression
        The command, an expression of ``xc``, ``y`` and ``r``.
    period : float
        Sampling period (s).
    measurement_names : sequence of str
        Labels of ``y``: the outputs of the plant the block is built for.
    command_names : sequence of str
        Labels of ``u``.
    xc : casadi.SX, optional
        Symbolic controller state; default none (a stateless block).
    xc_next : casadi expression, optional
        The next state; required with a nonempty ``xc``.
    r : casadi.SX, optional
        Symbolic reference; default none.
    aux : sequence of casadi expressions
        Logged internal signals, one per ``aux_names`` entry.
    x0 : array_like, optional
        Initial state; default zero.
    reference_names, state_names, aux_names : sequence of str
        Labels of ``r``, ``xc`` and ``aux``.
    settings : mapping, optional
        Design settings recorded with results.
    y_op : array_like, optional
        Measurements at the plant's equilibrium (the operating point of
        :meth:`Controller.linearize`); default zero.

    Returns
    -------
    Controller
    """
    xc = ca.SX.sym("xc", 0) if xc is None else xc
    r = ca.SX.sym("r", 0) if r is None else r
    if xc.numel() and xc_next is None:
        raise ControllerError(f"controller {name!r}: a block with a state needs xc_next")
    aux_expr = ca.vertcat(*aux) if len(aux) else ca.SX(0, 1)
    step = ca.Function(
        f"{name}_step",
        [xc, y, r],
        [ca.vertcat(xc_next) if xc.numel() else ca.SX(0, 1), ca.vertcat(u), aux_expr],
        ["xc", "y", "r"],
        ["xc_next", "u", "aux"],
    )
    return Controller(
        name=name,
        step=step,
        x0=np.zeros(xc.numel()) if x0 is None else x0,
        period=period,
        measurement_names=tuple(measurement_names),
        command_names=tuple(command_names),
        reference_names=tuple(reference_names),
        state_names=tuple(state_names),
        aux_names=tuple(aux_names),
        settings=dict(settings or {}),
        y_op=y_op,
    )


def cascade(outer: Controller, inner: Controller, *, name: str | None = None) -> Controller:
    """Chain two blocks: ``outer``'s command becomes ``inner``'s reference.

    Both blocks read the same plant measurements. With equal periods the
    result is a single-rate block at that period. With ``outer.period = k *
    inner.period`` (integer ``k >= 2``) it is a multi-rate controller: the
    frame is ``outer.period``, ``outer`` runs once per frame on the
    measurement of its first tick, ``inner`` at each of the ``k`` ticks
    (module docstring, "Multi-rate cascades"). The result's state is
    ``[outer state, inner state]``, its aux signals are ``outer``'s command
    (as ``"<outer>.<command>"``), then both blocks' aux.

    Parameters
    ----------
    outer : Controller
        The block whose command feeds ``inner``; its commands must carry the
        labels of ``inner``'s references (e.g. ``"force_demand [N]"``). Its
        period is an integer multiple of ``inner``'s.
    inner : Controller
        The block that commands the plant.
    name : str, optional
        Name of the cascade; default ``"<outer>_<inner>"``.

    Returns
    -------
    Controller
        Single-rate if the periods are equal, else multi-rate (``ticks = k``,
        ``blocks = (outer, inner)``).

    Raises
    ------
    ControllerError
        If the blocks were built for different plants, their labels do not
        chain, the period ratio is not an integer >= 1, or a block is itself
        multi-rate.
    """
    check_controller("outer", outer)
    check_controller("inner", inner)
    if outer.is_multirate or inner.is_multirate:
        raise ControllerError(
            f"cannot cascade {outer.name!r} and {inner.name!r}: a block is already a "
            "multi-rate cascade; cascade the single-rate blocks (two rates at most)"
        )
    if outer.measurement_names != inner.measurement_names:
        raise ControllerError(
            f"cannot cascade {outer.name!r} and {inner.name!r}: they were built for "
            "different plants (measurement labels differ)"
        )
    if plain_labels(outer.command_names) != plain_labels(inner.reference_names):
        raise ControllerError(
            f"cannot cascade {outer.name!r} -> {inner.name!r}: {outer.name!r} commands "
            f"{list(outer.command_names)} but {inner.name!r} takes the reference(s) "
            f"{list(inner.reference_names)}; the labels must match"
        )
    if not np.allclose(outer.y_op, inner.y_op, rtol=1e-12, atol=0.0):
        raise ControllerError(
            f"cannot cascade {outer.name!r} and {inner.name!r}: their operating points "
            "(y_op) differ, so they were built for different plants"
        )
    ratio = outer.period / inner.period
    k = int(round(ratio))
    if k < 1 or abs(ratio - k) > 1e-9 * ratio:
        raise ControllerError(
            f"cannot cascade {outer.name!r} (period {outer.period} s) and {inner.name!r} "
            f"(period {inner.period} s): the outer period must be an integer multiple "
            "k >= 1 of the inner one (periods equal, or e.g. 1 ms outside 0.5 ms)"
        )
    label = name or f"{outer.name}_{inner.name}"
    names = dict(
        measurement_names=outer.measurement_names,
        command_names=inner.command_names,
        reference_names=outer.reference_names,
        state_names=tuple(f"{outer.name}.{s}" for s in outer.state_names)
        + tuple(f"{inner.name}.{s}" for s in inner.state_names),
        aux_names=tuple(f"{outer.name}.{c}" for c in outer.command_names)
        + tuple(f"{outer.name}.{a}" for a in outer.aux_names)
        + tuple(f"{inner.name}.{a}" for a in inner.aux_names),
        settings={"outer": dict(outer.settings), "inner": dict(inner.settings)},
        y_op=outer.y_op,
    )
    xo = ca.SX.sym("xo", outer.n_states)
    xi = ca.SX.sym("xi", inner.n_states)
    r = ca.SX.sym("r", len(outer.reference_names))
    if k == 1:
        y = ca.SX.sym("y", len(outer.measurement_names))
        xo_next, uo, aux_o = outer.step(xo, y, r)
        xi_next, ui, aux_i = inner.step(xi, y, uo)
        return make_controller(
            label, xc=ca.vertcat(xo, xi), y=y, r=r, xc_next=ca.vertcat(xo_next, xi_next),
            u=ui, aux=[uo, aux_o, aux_i], x0=np.concatenate([outer.x0, inner.x0]),
            period=outer.period, **names,
        )
    Y = ca.SX.sym("Y", len(outer.measurement_names), k)
    xo_next, uo, aux_o = outer.step(xo, Y[:, 0], r)
    x_inner, commands, aux = xi, [], []
    for j in range(k):
        x_inner, u_j, aux_i = inner.step(x_inner, Y[:, j], uo)
        commands.append(u_j)
        aux.append(ca.vertcat(uo, aux_o, aux_i))
    step = ca.Function(
        f"{label}_step", [ca.vertcat(xo, xi), Y, r],
        [ca.vertcat(xo_next, x_inner), ca.horzcat(*commands), ca.horzcat(*aux)],
        ["xc", "y", "r"], ["xc_next", "u", "aux"],
    )
    return Controller(
        name=label, step=step, x0=np.concatenate([outer.x0, inner.x0]), period=outer.period,
        ticks=k, blocks=(outer, inner), **names,
    )
