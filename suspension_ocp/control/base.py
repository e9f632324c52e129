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
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np

from ..exceptions import ControllerError
from ..validation import check_number

__all__ = ["Controller", "cascade", "make_controller", "check_period"]


@dataclasses.dataclass(frozen=True)
class Controller:
    """A discrete controller: a CasADi step Function and its labels.

    Attributes
    ----------
    name : str
        Short name, e.g. ``"passive"``, ``"lqr"``, ``"fpl"``.
    step : casadi.Function
        ``(xc, y, r) -> (xc_next, u, aux)``.
    x0 : ndarray
        Initial controller state.
    period : float
        Sampling period (s).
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

    def __post_init__(self) -> None:
        object.__setattr__(self, "x0", np.asarray(self.x0, float).ravel())
        check_period(self.period)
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

    @property
    def n_states(self) -> int:
        """Number of controller states."""
        return len(self.state_names)

    def __call__(self, xc: Any, y: Any, r: Any | None = None) -> tuple[np.ndarray, ...]:
        """Evaluate one step numerically: returns ``(xc_next, u, aux)`` as arrays."""
        r = np.zeros(len(self.reference_names)) if r is None else r
        return tuple(np.array(v, dtype=float).ravel() for v in self.step(xc, y, r))


def check_period(period: float) -> float:
    """Validate a sampling period in seconds."""
    return check_number("period", period, "s", error=ControllerError)


def make_controller(
    name: str,
    *,
    xc: ca.SX,
    y: ca.SX,
    r: ca.SX,
    xc_next: Any,
    u: Any,
    aux: Sequence[Any] = (),
    x0: Any = None,
    period: float,
    measurement_names: Sequence[str],
    command_names: Sequence[str],
    reference_names: Sequence[str] = (),
    state_names: Sequence[str] = (),
    aux_names: Sequence[str] = (),
    settings: Mapping[str, Any] | None = None,
) -> Controller:
    """Wrap symbolic step expressions into a :class:`Controller`.

    ``xc``, ``y`` and ``r`` are the symbolic inputs (SX column vectors, possibly
    empty); ``xc_next``, ``u`` and ``aux`` are expressions of them.
    """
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
    )


def cascade(outer: Controller, inner: Controller, *, name: str | None = None) -> Controller:
    """Chain two blocks: ``outer``'s command becomes ``inner``'s reference.

    Both blocks read the same plant measurements and run at the same period.
    The result's state is ``[outer state, inner state]``, its aux signals are
    ``outer``'s command (as ``"<outer>.<command>"``), then both blocks' aux.
    """
    if outer.measurement_names != inner.measurement_names:
        raise ControllerError(
            f"cannot cascade {outer.name!r} and {inner.name!r}: they were built for "
            "different plants (measurement labels differ)"
        )
    if len(outer.command_names) != len(inner.reference_names):
        raise ControllerError(
            f"cannot cascade {outer.name!r} -> {inner.name!r}: {outer.name!r} commands "
            f"{len(outer.command_names)} signal(s), {inner.name!r} takes "
            f"{len(inner.reference_names)} reference(s)"
        )
    if not np.isclose(outer.period, inner.period, rtol=1e-12, atol=0.0):
        raise ControllerError(
            f"cannot cascade {outer.name!r} (period {outer.period} s) and {inner.name!r} "
            f"(period {inner.period} s): periods must be equal"
        )
    xo = ca.SX.sym("xo", outer.n_states)
    xi = ca.SX.sym("xi", inner.n_states)
    y = ca.SX.sym("y", len(outer.measurement_names))
    r = ca.SX.sym("r", len(outer.reference_names))
    xo_next, uo, aux_o = outer.step(xo, y, r)
    xi_next, ui, aux_i = inner.step(xi, y, uo)
    label = name or f"{outer.name}_{inner.name}"
    return make_controller(
        label,
        xc=ca.vertcat(xo, xi),
        y=y,
        r=r,
        xc_next=ca.vertcat(xo_next, xi_next),
        u=ui,
        aux=[uo, aux_o, aux_i],
        x0=np.concatenate([outer.x0, inner.x0]),
        period=outer.period,
        measurement_names=outer.measurement_names,
        command_names=inner.command_names,
        reference_names=outer.reference_names,
        state_names=tuple(f"{outer.name}.{s}" for s in outer.state_names)
        + tuple(f"{inner.name}.{s}" for s in inner.state_names),
        aux_names=tuple(f"{outer.name}.{c}" for c in outer.command_names)
        + tuple(f"{outer.name}.{a}" for a in outer.aux_names)
        + tuple(f"{inner.name}.{a}" for a in inner.aux_names),
        settings={"outer": dict(outer.settings), "inner": dict(inner.settings)},
    )
