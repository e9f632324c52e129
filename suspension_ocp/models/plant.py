"""The plant object every model builds and the simulator runs.

A :class:`Plant` holds named CasADi Functions, built once::

    dynamics(x, u, w) -> xdot
    outputs(x, u, w)  -> y

with ``x`` the state, ``u`` the actuator input(s), ``w = [z_r, dz_r]`` the road
height and velocity, and labels for every signal (units in brackets). The
Jacobians for linearisation are CasADi Functions too (``jacobians``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np

from ..exceptions import SuspensionOCPError
from ..labels import ROAD_HEIGHT, ROAD_VELOCITY, label_index, strip_unit
from .linear import LinearSystem

__all__ = ["Plant", "ROAD_SIGNALS"]

ROAD_SIGNALS = (ROAD_HEIGHT, ROAD_VELOCITY)
"""Disturbance labels shared by every plant: z_r and dz_r."""


def _vector(name: str, value: Any) -> np.ndarray:
    """``value`` as a flat float array, or SuspensionOCPError naming ``name``."""
    try:
        return np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        raise SuspensionOCPError(f"{name} must be an array of numbers; got "
                                 f"{type(value).__name__} {value!r}"[:300]) from None


@dataclasses.dataclass(frozen=True)
class Plant:
    """Immutable plant: CasADi dynamics and outputs with signal labels.

    Attributes
    ----------
    name : str
        Short name (``"quarter_car"``, ``"hydraulic_quarter_car"``).
    dynamics : casadi.Function
        ``(x, u, w) -> xdot``.
    outputs : casadi.Function
        ``(x, u, w) -> y``; these are also the controllers' measurements.
    state_names, input_names, output_names : tuple of str
        Signal labels with units.
    x_eq, u_eq : ndarray
        Equilibrium state and input on a flat road (the linearisation default).
    params : mapping
        The parameter objects the plant was built from (for result metadata).
    notes : tuple of str
        Modelling choices a user should know, e.g. departures from the paper.
    disturbance_names : tuple of str
        Labels of ``w``, default :data:`ROAD_SIGNALS` (``z_r`` in m, ``dz_r`` in m/s).
    state_scale : ndarray, optional
        Typical magnitude of each state, in its unit (e.g. the supply pressure for
        a chamber pressure, the spool travel for the spool): implicit integrators
        solve their linear systems in ``x / state_scale`` so that states of
        different units are of order one. Default: ones.
    linear_region : casadi.Function, optional
        ``(x, u, w) -> g`` with ``g <= 0`` where the dynamics are affine and equal
        to their linearisation at the equilibrium (a piecewise-affine plant: the
        quarter car inside its bump stops, with the tire on the road). Exact
        integration uses it; None (default) for a plant that is affine everywhere
        or nowhere.
    stiff_states : tuple of int, optional
        Indices of the states that carry the plant's stiff modes (the hydraulic
        plant's spool and chamber pressures: check valves opening, orifices near
        zero drop, leakage), where the other states' modes are slow at the
        controller's tick. The ``"ros2w"`` integrator evaluates the Jacobian of
        this block only (:mod:`~suspension_ocp.sim.integrators`). None (default):
        no block declared, every integrator treats all states alike.
    jacobians : casadi.Function
        ``(x, u, w) -> (A, B, E, C, D, F)``, the Jacobians of ``dynamics`` in
        ``x``, ``u``, ``w`` and of ``outputs`` in ``x``, ``u``, ``w``; built from
        the two Functions when the plant is made (not an argument).
    """

    name: str
    dynamics: ca.Function
    outputs: ca.Function
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    x_eq: np.ndarray
    u_eq: np.ndarray
    params: Mapping[str, Any]
    notes: tuple[str, ...] = ()
    disturbance_names: tuple[str, ...] = ROAD_SIGNALS
    state_scale: np.ndarray | None = None
    linear_region: ca.Function | None = None
    stiff_states: tuple[int, ...] | None = None
    jacobians: ca.Function = dataclasses.field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        x = ca.SX.sym("x", self.n_states)
        u = ca.SX.sym("u", self.n_inputs)
        w = ca.SX.sym("w", len(self.disturbance_names))
        f = self.dynamics(x, u, w)
        y = self.outputs(x, u, w)
        jac = ca.Function(
            "jacobians",
            [x, u, w],
            [ca.jacobian(f, x), ca.jacobian(f, u), ca.jacobian(f, w),
             ca.jacobian(y, x), ca.jacobian(y, u), ca.jacobian(y, w)],
            ["x", "u", "w"],
            ["A", "B", "E", "C", "D", "F"],
        )
        object.__setattr__(self, "jacobians", jac)
        object.__setattr__(self, "x_eq", np.asarray(self.x_eq, float).ravel())
        object.__setattr__(self, "u_eq", np.asarray(self.u_eq, float).ravel())
        scale = (np.ones(self.n_states) if self.state_scale is None
                 else np.asarray(self.state_scale, float).ravel())
        if scale.size != self.n_states or not np.all(np.isfinite(scale)) or np.any(scale <= 0):
            raise SuspensionOCPError(
                f"plant {self.name!r}: state_scale must hold {self.n_states} finite values "
                f"> 0 (a typical magnitude per state, in its unit); got {scale}"
            )
        object.__setattr__(self, "state_scale", scale)
        if self.stiff_states is not None:
            block = tuple(self.stiff_states)
            if (not block or len(set(block)) != len(block)
                    or any(not isinstance(i, (int, np.integer)) or isinstance(i, bool)
                           or not 0 <= i < self.n_states for i in block)):
                raise SuspensionOCPError(
                    f"plant {self.name!r}: stiff_states must be distinct state indices in "
                    f"0..{self.n_states - 1} (at least one), or None; got {self.stiff_states!r}"
                )
            object.__setattr__(self, "stiff_states", tuple(sorted(int(i) for i in block)))

    @property
    def n_states(self) -> int:
        """Number of states."""
        return len(self.state_names)

    @property
    def n_inputs(self) -> int:
        """Number of actuator inputs."""
        return len(self.input_names)

    @property
    def y_eq(self) -> np.ndarray:
        """Outputs at the equilibrium ``(x_eq, u_eq)`` on a flat road (output units)."""
        w0 = np.zeros(len(self.disturbance_names))
        return np.array(self.outputs(self.x_eq, self.u_eq, w0), dtype=float).ravel()

    def output_index(self, name: str) -> int:
        """Index of an output by label, with or without its unit.

        Parameters
        ----------
        name : str
            Output label, e.g. ``"body_accel [m/s^2]"`` or ``"body_accel"``.

        Returns
        -------
        int
            Position in :attr:`output_names`.

        Raises
        ------
        SuspensionOCPError
            If no output has that label; the message lists the valid ones.
        """
        return label_index(self.output_names, name, "output")

    def state_index(self, name: str) -> int:
        """Index of a state by label, with or without its unit.

        Parameters
        ----------
        name : str
            State label, e.g. ``"suspension_deflection [m]"`` or its bare name.

        Returns
        -------
        int
            Position in :attr:`state_names`.

        Raises
        ------
        SuspensionOCPError
            If no state has that label; the message lists the valid ones.
        """
        return label_index(self.state_names, name, "state")

    def linearize(
        self,
        x: np.ndarray | None = None,
        u: np.ndarray | None = None,
        w: np.ndarray | None = None,
    ) -> LinearSystem:
        """Linearise by CasADi Jacobians at ``(x, u, w)`` (default: equilibrium, flat road).

        Parameters
        ----------
        x : ndarray, optional
            Operating state, in the units of :attr:`state_names`; default
            :attr:`x_eq`.
        u : ndarray, optional
            Operating input, in the units of :attr:`input_names`; default
            :attr:`u_eq`.
        w : ndarray, optional
            Operating disturbance (road height m, road velocity m/s); default 0
            (a flat road).

        Returns
        -------
        LinearSystem
            Deviation model about the operating point.
        """
        x = self.x_eq if x is None else _vector("x", x)
        u = self.u_eq if u is None else _vector("u", u)
        w = np.zeros(len(self.disturbance_names)) if w is None else _vector("w", w)
        if x.size != self.n_states or u.size != self.n_inputs:
            raise SuspensionOCPError(
                f"operating point must have {self.n_states} states and {self.n_inputs} "
                f"inputs; got {x.size} and {u.size}"
            )
        mats = [np.array(m, dtype=float) for m in self.jacobians(x, u, w)]
        return LinearSystem(
            *mats,
            state_names=self.state_names,
            input_names=self.input_names,
            disturbance_names=self.disturbance_names,
            output_names=self.output_names,
        )

    def evaluate_outputs(
        self, x: np.ndarray, u: np.ndarray, w: np.ndarray | None = None
    ) -> dict[str, float]:
        """Outputs at one point as ``{label_without_unit: value}``.

        Parameters
        ----------
        x : ndarray
            State, in the units of :attr:`state_names`.
        u : ndarray
            Input, in the units of :attr:`input_names`.
        w : ndarray, optional
            Disturbance (road height m, road velocity m/s); default 0.

        Returns
        -------
        dict of str to float
            Every output, keyed by its label without the unit, in SI units.
        """
        w = np.zeros(len(self.disturbance_names)) if w is None else w
        y = np.array(self.outputs(x, u, w)).ravel()
        return {strip_unit(n): float(v) for n, v in zip(self.output_names, y)}
