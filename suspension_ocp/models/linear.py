"""A small linear time-invariant model with named signals, continuous or discrete.

``LinearSystem`` is what every linearisation returns and what the synthesis
functions take. In continuous time (``period=None``)::

    dx/dt = A x + B u + E w
        y = C x + D u + F w

and in discrete time, sampled every ``period`` seconds::

    x[k+1] = A x[k] + B u[k] + E w[k]
      y[k] = C x[k] + D u[k] + F w[k]

with ``u`` the control input(s) and ``w`` the disturbance(s) (the road, or a
controller's reference). A discrete system may be *lifted* over ``ticks``
sub-samples of its period (a multi-rate controller, or the plant as such a
controller sees it): its inputs and outputs then stack the signals of each
tick, tick by tick, and their labels start with ``"tick<j>."``.
:meth:`LinearSystem.discretize` is the package's one discretisation; the
system converts to a python-control ``StateSpace`` and back.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.linalg

from ..exceptions import SuspensionOCPError
from ..labels import label_index, plain_labels
from ..validation import check_number

__all__ = ["LinearSystem", "DISCRETIZATION_METHODS", "resolvent"]

DISCRETIZATION_METHODS = ("zoh",)
"""Methods of :meth:`LinearSystem.discretize`: ``"zoh"``, inputs held over the period."""


def resolvent(A: Any, B: Any, points: Any) -> np.ndarray:
    """``(p I - A)^-1 B`` at every point ``p``, one batched solve.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, m)
        Input (or disturbance) columns.
    points : array_like, shape (k,)
        Complex points: ``j omega`` for a continuous system, ``exp(j omega T)``
        for a sampled one.

    Returns
    -------
    ndarray, shape (k, n, m)
        Complex.
    """
    A = np.asarray(A)
    B = np.asarray(B)
    p = np.asarray(points).ravel()
    M = p[:, None, None] * np.eye(A.shape[0])[None] - A[None]
    return np.linalg.solve(M, np.broadcast_to(B, (p.size,) + B.shape))


def _control_names(labels: Sequence[str]) -> list[str]:
    """Labels without units, ``.`` (python-control's subsystem separator) as ``_``."""
    return [n.replace(".", "_") for n in plain_labels(labels)]


def _as_matrix(name: str, value: Any, shape: tuple[int, int]) -> np.ndarray:
    arr = np.array(value, dtype=float)
    if arr.size == 0:
        arr = np.zeros(shape)
    arr = arr.reshape(shape) if arr.size == shape[0] * shape[1] else arr
    if arr.shape != shape:
        raise SuspensionOCPError(f"{name} must have shape {shape}; got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise SuspensionOCPError(f"{name} must be finite; it contains NaN or inf")
    arr.setflags(write=False)
    return arr


@dataclasses.dataclass(frozen=True)
class LinearSystem:
    """LTI system with control input, disturbance and named signals.

    Attributes
    ----------
    A, B, E, C, D, F : ndarray
        State, input, disturbance, output, input-feedthrough and
        disturbance-feedthrough matrices.
    state_names, input_names, disturbance_names, output_names : tuple of str
        Labels, with units in brackets, e.g. ``"z_s - z_u [m]"``.
    period : float or None
        Sampling period (s) of a discrete-time system; ``None`` (default) for
        continuous time.
    ticks : int
        Sub-samples per period of a lifted system (default 1, not lifted): its
        inputs and outputs stack ``ticks`` copies of the signals, tick by tick,
        at ``period / ticks`` apart. Only discrete systems are lifted.
    """

    A: np.ndarray
    B: np.ndarray
    E: np.ndarray
    C: np.ndarray
    D: np.ndarray
    F: np.ndarray
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    disturbance_names: tuple[str, ...]
    output_names: tuple[str, ...]
    period: float | None = None
    ticks: int = 1

    def __post_init__(self) -> None:
        nx, nu = len(self.state_names), len(self.input_names)
        nw, ny = len(self.disturbance_names), len(self.output_names)
        for name, shape in (
            ("A", (nx, nx)),
            ("B", (nx, nu)),
            ("E", (nx, nw)),
            ("C", (ny, nx)),
            ("D", (ny, nu)),
            ("F", (ny, nw)),
        ):
            object.__setattr__(self, name, _as_matrix(name, getattr(self, name), shape))
        for name in ("state_names", "input_names", "disturbance_names", "output_names"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        if self.period is not None:
            object.__setattr__(self, "period", check_number(
                "period", self.period, "s", error=SuspensionOCPError))
        k = self.ticks
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
            raise SuspensionOCPError(f"ticks must be an integer >= 1; got {k!r}")
        if k > 1 and (self.period is None or nu % k or ny % k):
            raise SuspensionOCPError(
                f"a lifted system (ticks = {k}) must be discrete with inputs and outputs "
                f"stacked per tick; got period {self.period}, {nu} inputs, {ny} outputs"
            )

    @property
    def is_discrete(self) -> bool:
        """True for a discrete-time system (``period`` set)."""
        return self.period is not None

    @property
    def n_states(self) -> int:
        """Number of states."""
        return len(self.state_names)

    def poles(self) -> np.ndarray:
        """Eigenvalues of A (1/s; z when discrete), sorted by real then imaginary part."""
        return np.sort_complex(np.linalg.eigvals(self.A))

    def is_stable(self) -> bool:
        """True if every pole is in the open left half plane (continuous) or unit disc."""
        poles = np.linalg.eigvals(self.A)
        if poles.size == 0:
            return True
        if self.is_discrete:
            return bool(np.all(np.abs(poles) < 1.0))
        return bool(np.all(poles.real < 0.0))

    def output_index(self, name: str) -> int:
        """Index of an output by its name, or by its name without the unit.

        Parameters
        ----------
        name : str
            Output label, with or without its unit.
        """
        return label_index(self.output_names, name, "output")

    def state_index(self, name: str) -> int:
        """Index of a state by its name, or by its name without the unit.

        Parameters
        ----------
        name : str
            State label, with or without its unit.
        """
        return label_index(self.state_names, name, "state")

    def input_index(self, name: str) -> int:
        """Index of a control input by its name, or by its name without the unit.

        Parameters
        ----------
        name : str
            Input label, with or without its unit.
        """
        return label_index(self.input_names, name, "input")

    def disturbance_index(self, name: str) -> int:
        """Index of a disturbance by its name, or by its name without the unit.

        Parameters
        ----------
        name : str
            Disturbance label, e.g. ``"road_velocity"``.
        """
        return label_index(self.disturbance_names, name, "disturbance")

    def discretize(self, period: float, method: str = "zoh") -> LinearSystem:
        """The system sampled every ``period`` seconds: the package's one discretisation.

        With ``method="zoh"`` both the control input and the disturbance are held
        over each period (zero-order hold), so that with ``M = [[A, B, E], [0, 0, 0]]``
        and ``e^{M T} = [[Ad, Bd, Ed], [0, I, 0], [0, 0, I]]``::

            x[k+1] = Ad x[k] + Bd u[k] + Ed w[k]

        is exact for piecewise-constant ``u`` and ``w``. ``C``, ``D``, ``F`` are
        unchanged (the outputs are sampled).

        Parameters
        ----------
        period : float
            Sampling period T (s), > 0.
        method : str
            ``"zoh"`` (:data:`DISCRETIZATION_METHODS`).

        Returns
        -------
        LinearSystem
            Discrete-time, ``period=T``.

        Raises
        ------
        SuspensionOCPError
            If the system is already discrete, or for a bad period or method.
        """
        if self.is_discrete:
            raise SuspensionOCPError(
                f"the system is already discrete (period {self.period} s); discretize a "
                "continuous-time system"
            )
        T = check_number("period", period, "s", error=SuspensionOCPError)
        if method not in DISCRETIZATION_METHODS:
            raise SuspensionOCPError(
                f"method must be one of {', '.join(DISCRETIZATION_METHODS)}; got {method!r}"
            )
        n, m, q = self.n_states, self.B.shape[1], self.E.shape[1]
        M = np.zeros((n + m + q, n + m + q))
        M[:n, :n], M[:n, n:n + m], M[:n, n + m:] = self.A, self.B, self.E
        Phi = scipy.linalg.expm(M * T)
        return dataclasses.replace(
            self, A=Phi[:n, :n], B=Phi[:n, n:n + m], E=Phi[:n, n + m:], period=T
        )

    def select_outputs(self, names: Sequence[str]) -> LinearSystem:
        """The same system with only the named outputs, in the given order.

        Parameters
        ----------
        names : sequence of str
            Output labels, with or without units.
        """
        idx = [self.output_index(n) for n in names]
        return dataclasses.replace(
            self,
            C=self.C[idx],
            D=self.D[idx],
            F=self.F[idx],
            output_names=tuple(self.output_names[i] for i in idx),
        )

    def to_control(self) -> Any:
        """python-control ``StateSpace`` with inputs ``[u, w]`` and named signals.

        Signals are named by their labels without units; python-control reserves
        ``.`` for subsystems, so a ``.`` in a label (``command.actuator_force``,
        ``controller.x0``) becomes ``_``.
        """
        try:
            import control
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError("to_control() needs python-control: pip install control, or "
                              "install suspension_ocp with its 'test' extra") from exc

        return control.ss(
            self.A,
            np.hstack([self.B, self.E]),
            self.C,
            np.hstack([self.D, self.F]),
            *(() if self.period is None else (self.period,)),
            states=_control_names(self.state_names),
            inputs=_control_names(self.input_names + self.disturbance_names),
            outputs=_control_names(self.output_names),
        )

    @classmethod
    def from_control(cls, sys: Any, *, n_inputs: int) -> LinearSystem:
        """Build from a python-control ``StateSpace`` whose first ``n_inputs`` are u.

        Parameters
        ----------
        sys : control.StateSpace
            Continuous (``dt = 0``) or discrete (``dt > 0``) state-space system.
        n_inputs : int
            How many of its first inputs are control inputs; the rest are
            disturbances.

        Returns
        -------
        LinearSystem
        """
        B, D = np.asarray(sys.B), np.asarray(sys.D)
        dt = getattr(sys, "dt", 0)
        period = None if dt in (0, None, False) or dt is True else float(dt)
        return cls(
            A=sys.A,
            B=B[:, :n_inputs],
            E=B[:, n_inputs:],
            C=sys.C,
            D=D[:, :n_inputs],
            F=D[:, n_inputs:],
            state_names=tuple(sys.state_labels),
            input_names=tuple(sys.input_labels[:n_inputs]),
            disturbance_names=tuple(sys.input_labels[n_inputs:]),
            output_names=tuple(sys.output_labels),
            period=period,
        )
