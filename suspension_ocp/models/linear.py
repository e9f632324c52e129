"""A small linear time-invariant model with named signals.

``LinearSystem`` is what every linearisation returns and what the synthesis
functions take::

    dx/dt = A x + B u + E w
        y = C x + D u + F w

with ``u`` the control input(s) and ``w`` the disturbance(s) (the road).
It converts to a python-control ``StateSpace`` and back.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..exceptions import SuspensionOCPError

__all__ = ["LinearSystem"]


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
    """Continuous-time LTI system with control input, disturbance and named signals.

    Attributes
    ----------
    A, B, E, C, D, F : ndarray
        State, input, disturbance, output, input-feedthrough and
        disturbance-feedthrough matrices.
    state_names, input_names, disturbance_names, output_names : tuple of str
        Labels, with units in brackets, e.g. ``"z_s - z_u [m]"``.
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

    @property
    def n_states(self) -> int:
        """Number of states."""
        return len(self.state_names)

    def poles(self) -> np.ndarray:
        """Eigenvalues of A (1/s), sorted by imaginary then real part."""
        return np.sort_complex(np.linalg.eigvals(self.A))

    def output_index(self, name: str) -> int:
        """Index of an output by its name, or by its name without the unit."""
        return _index(self.output_names, name, "output")

    def state_index(self, name: str) -> int:
        """Index of a state by its name, or by its name without the unit."""
        return _index(self.state_names, name, "state")

    def select_outputs(self, names: Sequence[str]) -> LinearSystem:
        """The same system with only the named outputs, in the given order."""
        idx = [self.output_index(n) for n in names]
        return dataclasses.replace(
            self,
            C=self.C[idx],
            D=self.D[idx],
            F=self.F[idx],
            output_names=tuple(self.output_names[i] for i in idx),
        )

    def to_control(self) -> Any:
        """python-control ``StateSpace`` with inputs ``[u, w]`` and named signals."""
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
            states=list(_plain(self.state_names)),
            inputs=list(_plain(self.input_names + self.disturbance_names)),
            outputs=list(_plain(self.output_names)),
        )

    @classmethod
    def from_control(cls, sys: Any, *, n_inputs: int) -> LinearSystem:
        """Build from a python-control ``StateSpace`` whose first ``n_inputs`` are u."""
        B, D = np.asarray(sys.B), np.asarray(sys.D)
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
        )


def _strip_unit(label: str) -> str:
    return label.split(" [")[0].strip()


def _plain(labels: Sequence[str]) -> tuple[str, ...]:
    return tuple(_strip_unit(s) for s in labels)


def _index(labels: Sequence[str], name: str, kind: str) -> int:
    for i, label in enumerate(labels):
        if name == label or name == _strip_unit(label):
            return i
    raise SuspensionOCPError(
        f"unknown {kind} {name!r}; valid {kind}s are: {', '.join(_plain(labels))}"
    )
