"""Linear-quadratic regulator with a cross term, equations (30)-(34) of the paper.

The paper weights an output vector rather than the state. With
``y = C x + D u`` (the output (4): ``Y = [z_s - z_u, z_u - z_r, ddz_s, dz_u]``)
and ``rho = diag(q_1, q_2, q_3, q_4)``, the cost (30)-(31)::

    J = lim 1/T E int (y^T rho y + r u^2) dt
      = lim 1/T E int [x; u]^T [[Q, M], [M^T, R]] [x; u] dt

has ``Q = C^T rho C``, ``M = C^T rho D`` and ``R = D^T rho D + r``. The body
acceleration depends on the actuator force (``D != 0``), which is why a cross
term ``M`` appears. The optimal law (32) is ``F_b = -K x`` with
``K = R^-1 (B^T P + M^T)``, ``P`` the stabilising solution of the algebraic
Riccati equation (33)::

    P A + A^T P - (P B + M) R^-1 (B^T P + M^T) + Q = 0

which is what MATLAB's ``[K, S, E] = lqr(A, B, Q, R, M)`` (34) returns. In code
the cross term is called ``N`` (python-control and MATLAB's name); it is the
paper's ``M``.

Equation (30) writes ``q_3 dz_s^2`` (body velocity) while (31) with the output
(4) weights the body *acceleration*; the text calls ``q_3`` the "sprung mass
acceleration weighting coefficient". This module follows (31) and the text:
:func:`paper_lqr` puts ``q_3`` on ``body_accel``. Any other reading is one call
of :func:`output_weights` with other output names.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping
from typing import Any

import numpy as np
import scipy.linalg

from ..exceptions import SynthesisError
from ..labels import plain_labels
from ..models.linear import LinearSystem
from ..validation import check_instance, check_number

__all__ = [
    "LQRResult",
    "PAPER_OUTPUTS",
    "output_weights",
    "lqr",
    "paper_lqr",
    "riccati_residual",
]

PAPER_OUTPUTS = (
    "suspension_deflection",
    "tire_deflection",
    "body_accel",
    "wheel_velocity",
)
"""The output Y of equation (4), weighted by q_1..q_4 in (30)-(31)."""

# Relative tolerance of the rank tests (PBH) and of the definiteness checks:
# a few hundred ulps of the matrix norm, loose enough for the stiff quarter car
# (entries from 1e-4 to 1e4) and tight enough to catch an exactly missing input.
_RANK_RTOL = 1e-9


@dataclasses.dataclass(frozen=True)
class LQRResult:
    """Result of a continuous-time LQR design (32)-(34).

    Attributes
    ----------
    K : ndarray, shape (n_inputs, n_states)
        State-feedback gain of (32): ``u = -K x`` (N per state unit).
    S : ndarray, shape (n_states, n_states)
        Stabilising solution ``P`` of the Riccati equation (33).
    closed_loop_poles : ndarray
        Eigenvalues of ``A - B K`` (1/s), sorted.
    riccati_residual : float
        Frobenius norm of the left-hand side of (33) evaluated at ``S``,
        computed term by term as printed in the paper.
    Q, R, N : ndarray
        State weight, input weight and cross weight (the paper's ``M``).
    state_names, input_names : tuple of str
        Labels of the states and inputs the gain refers to.
    """

    K: np.ndarray
    S: np.ndarray
    closed_loop_poles: np.ndarray
    riccati_residual: float
    Q: np.ndarray
    R: np.ndarray
    N: np.ndarray
    state_names: tuple[str, ...] = ()
    input_names: tuple[str, ...] = ()

    def to_control(self) -> Any:
        """The state feedback ``u = -K x`` as a static python-control system.

        A ``StateSpace`` with no states, inputs the plant states and outputs
        the plant inputs (named by their labels without units, ``x0..`` and
        ``u0..`` when the result carries no labels), ``D = -K``: connect it to
        the plant with ``control.feedback(plant, gain, sign=+1)`` or
        ``control.interconnect``.

        Returns
        -------
        control.StateSpace
        """
        try:
            import control
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError("to_control() needs python-control: pip install control, or "
                              "install suspension_ocp with its 'test' extra") from exc
        m, n = self.K.shape
        states = plain_labels(self.state_names) or tuple(f"x{i}" for i in range(n))
        inputs = plain_labels(self.input_names) or tuple(f"u{i}" for i in range(m))
        return control.ss(np.zeros((0, 0)), np.zeros((0, n)), np.zeros((m, 0)),
                          -np.asarray(self.K), inputs=list(states), outputs=list(inputs))


def output_weights(
    sys: LinearSystem,
    *,
    weights: Mapping[str, float],
    control_weight: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cost matrices (31) from weights on named outputs.

    Parameters
    ----------
    sys : LinearSystem
        Plant with ``y = C x + D u + F w``; the disturbance feedthrough ``F``
        does not enter the regulator cost.
    weights : mapping of str to float
        ``{output name: weight}``, e.g. ``{"suspension_deflection": q_1,
        "body_accel": q_3}``; names with or without the unit. Each weight is
        ``>= 0`` and in 1/(output unit)^2. Outputs not named get weight 0.
    control_weight : float
        ``r > 0`` of (30), in 1/(input unit)^2 (1/N^2 for a force).

    Returns
    -------
    Q : ndarray, shape (n_states, n_states)
        ``C^T rho C``.
    R : ndarray, shape (n_inputs, n_inputs)
        ``D^T rho D + r I``.
    N : ndarray, shape (n_states, n_inputs)
        ``C^T rho D``, the paper's cross term ``M``.

    Raises
    ------
    SynthesisError
        For an unknown output name, a negative or non-finite weight, or
        ``control_weight <= 0``.
    """
    check_instance("sys", sys, LinearSystem, error=SynthesisError,
                   what="a LinearSystem (plant.linearize())")
    if not isinstance(weights, Mapping) or not weights:
        raise SynthesisError(
            "weights must be a non-empty mapping {output name: weight >= 0}; got "
            f"{weights!r}; valid outputs are: {', '.join(plain_labels(sys.output_names))}"
        )
    r = _finite("control_weight", control_weight)
    if r <= 0:
        raise SynthesisError(
            f"control_weight r must be > 0 (1/input unit^2) so that R is positive "
            f"definite; got {control_weight!r}"
        )
    idx, rho = [], []
    for name, value in weights.items():
        try:
            i = sys.output_index(name)
        except ValueError:
            raise SynthesisError(
                f"weights: unknown output {name!r}; valid outputs are: "
                f"{', '.join(plain_labels(sys.output_names))}"
            ) from None
        q = _finite(f"weight of {name!r}", value)
        if q < 0:
            raise SynthesisError(f"weight of {name!r} must be >= 0; got {value!r}")
        if i in idx:
            raise SynthesisError(f"weights: output {name!r} is named twice")
        idx.append(i)
        rho.append(q)
    C = sys.C[idx]
    D = sys.D[idx]
    P = np.diag(rho)
    Q = C.T @ P @ C
    N = C.T @ P @ D
    R = D.T @ P @ D + r * np.eye(sys.B.shape[1])
    # Symmetrise: C^T P C is symmetric in exact arithmetic only.
    return 0.5 * (Q + Q.T), 0.5 * (R + R.T), N


def lqr(
    sys: LinearSystem,
    *,
    Q: Any,
    R: Any,
    N: Any | None = None,
) -> LQRResult:
    """Continuous-time LQR with cross term (33)-(34).

    Minimises ``int x^T Q x + 2 x^T N u + u^T R u dt`` subject to
    ``dx = A x + B u``; returns ``K = R^-1 (B^T S + N^T)``.

    Parameters
    ----------
    sys : LinearSystem
        Plant; only ``A`` and ``B`` are used.
    Q : array_like, shape (n_states, n_states)
        Symmetric state weight.
    R : array_like, shape (n_inputs, n_inputs)
        Symmetric positive definite input weight.
    N : array_like, shape (n_states, n_inputs), optional
        Cross weight (the paper's ``M``); zero if omitted.

    Returns
    -------
    LQRResult

    Raises
    ------
    SynthesisError
        If shapes are wrong, ``R`` is not positive definite, the joint weight
        ``[[Q, N], [N^T, R]]`` is not positive semidefinite, ``(A, B)`` is not
        stabilisable, the weighted state is not detectable, or the Riccati
        solver fails. Each message says what to change.
    """
    check_instance("sys", sys, LinearSystem, error=SynthesisError,
                   what="a LinearSystem (plant.linearize())")
    A, B = np.asarray(sys.A, float), np.asarray(sys.B, float)
    n, m = B.shape
    Q = _square("Q", Q, n)
    R = _square("R", R, m)
    N = np.zeros((n, m)) if N is None else _matrix("N", N, (n, m))
    _check_symmetric("Q", Q)
    _check_symmetric("R", R)
    r_eig = np.linalg.eigvalsh(R)
    if r_eig.min() <= 0:
        raise SynthesisError(
            f"R must be positive definite; its smallest eigenvalue is {r_eig.min():.3g}; "
            "increase the control weight r"
        )
    R_inv = np.linalg.inv(R)
    # Problem without cross term: u = v - R^-1 N^T x.
    A_t = A - B @ R_inv @ N.T
    Q_t = Q - N @ R_inv @ N.T
    Q_t = 0.5 * (Q_t + Q_t.T)
    q_eig = np.linalg.eigvalsh(Q_t)
    scale = max(np.abs(np.linalg.eigvalsh(Q)).max(), 1e-300)
    if q_eig.min() < -1e-8 * scale:
        raise SynthesisError(
            "the joint weight [[Q, N], [N^T, R]] must be positive semidefinite; "
            f"Q - N R^-1 N^T has eigenvalue {q_eig.min():.3g}; use weights from "
            "output_weights() or reduce N"
        )
    bad = _unstabilisable_modes(A, B)
    if bad.size:
        raise SynthesisError(
            "(A, B) is not stabilisable: mode(s) "
            f"{', '.join(f'{p:.4g}' for p in bad)} 1/s cannot be moved by the input; "
            "add an actuator acting on them or change the model"
        )
    bad = _undetectable_modes(A_t, Q_t)
    if bad.size:
        raise SynthesisError(
            "the weighted state is not detectable: mode(s) "
            f"{', '.join(f'{p:.4g}' for p in bad)} 1/s of A - B R^-1 N^T are not seen "
            "by the cost; put a positive weight on an output that shows them "
            "(e.g. suspension_deflection or tire_deflection)"
        )
    try:
        S = scipy.linalg.solve_continuous_are(A, B, Q, R, s=N)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SynthesisError(
            f"the Riccati equation (33) has no stabilising solution ({exc}); "
            "check the weights (positive r, detectable cost) and the model"
        ) from None
    S = 0.5 * (S + S.T)
    K = R_inv @ (B.T @ S + N.T)
    poles = np.sort_complex(np.linalg.eigvals(A - B @ K))
    if poles.real.max() >= 0:
        raise SynthesisError(
            f"the LQR closed loop is not stable (pole {poles.real.max():.3g} 1/s); the "
            "Riccati solution is not the stabilising one; rescale the weights"
        )
    return LQRResult(
        K=_frozen(K),
        S=_frozen(S),
        closed_loop_poles=_frozen(poles),
        riccati_residual=riccati_residual(A, B, Q, R, N, S),
        Q=_frozen(Q),
        R=_frozen(R),
        N=_frozen(N),
        state_names=tuple(sys.state_names),
        input_names=tuple(sys.input_names),
    )


def paper_lqr(
    sys: LinearSystem,
    *,
    q1: float,
    q2: float,
    q3: float,
    q4: float,
    r: float,
) -> LQRResult:
    """The paper's LQR (30)-(34): weights on the output Y of (4).

    Parameters
    ----------
    sys : LinearSystem
        The linearised quarter car (it must have the outputs of (4)).
    q1 : float
        Weight on the suspension deflection ``z_s - z_u`` (1/m^2).
    q2 : float
        Weight on the tire deflection ``z_u - z_r`` (1/m^2), the paper's
        "wheel dynamic load" weight.
    q3 : float
        Weight on the body acceleration ``ddz_s`` (s^4/m^2), see the module
        notes on (30) versus (31).
    q4 : float
        Weight on the wheel velocity ``dz_u`` (s^2/m^2).
    r : float
        Control weight (1/N^2), ``> 0``.

    Returns
    -------
    LQRResult
    """
    check_instance("sys", sys, LinearSystem, error=SynthesisError,
                   what="a LinearSystem (plant.linearize())")
    Q, R, N = output_weights(
        sys,
        weights=dict(zip(PAPER_OUTPUTS, (q1, q2, q3, q4), strict=True)),
        control_weight=r,
    )
    return lqr(sys, Q=Q, R=R, N=N)


def riccati_residual(
    A: np.ndarray,
    B: np.ndarray,
    Q: np.ndarray,
    R: np.ndarray,
    N: np.ndarray,
    S: np.ndarray,
) -> float:
    """Frobenius norm of the left-hand side of (33) at ``P = S``.

    Evaluated term by term as printed:
    ``P A + A^T P - M R^-1 B^T P - M R^-1 M^T - P B R^-1 B^T P - P B R^-1 M^T + Q``.

    Parameters
    ----------
    A, B : ndarray
        State and input matrices.
    Q, R, N : ndarray
        Weights; ``N`` is the paper's ``M``.
    S : ndarray
        Candidate solution ``P``.

    Returns
    -------
    float
        Frobenius norm of the residual (units of ``Q``).
    """
    Ri = np.linalg.inv(R)
    lhs = (
        S @ A
        + A.T @ S
        - N @ Ri @ B.T @ S
        - N @ Ri @ N.T
        - S @ B @ Ri @ B.T @ S
        - S @ B @ Ri @ N.T
        + Q
    )
    return float(np.linalg.norm(lhs, "fro"))


_finite = functools.partial(check_number, minimum=None, error=SynthesisError)

def _matrix(name: str, value: Any, shape: tuple[int, int]) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise SynthesisError(f"{name} must be a numeric matrix of shape {shape}") from None
    if arr.size == shape[0] * shape[1]:
        arr = arr.reshape(shape)
    if arr.shape != shape:
        raise SynthesisError(f"{name} must have shape {shape}; got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise SynthesisError(f"{name} must be finite; it contains NaN or inf")
    return arr


def _square(name: str, value: Any, n: int) -> np.ndarray:
    return _matrix(name, value, (n, n))


def _check_symmetric(name: str, M: np.ndarray) -> None:
    if not np.allclose(M, M.T, rtol=1e-10, atol=1e-12 * max(np.abs(M).max(), 1e-300)):
        raise SynthesisError(f"{name} must be symmetric; use ({name} + {name}.T) / 2")


def _rank_deficient(M: np.ndarray, n: int) -> bool:
    sv = np.linalg.svd(M, compute_uv=False)
    return bool(sv.size < n or sv[n - 1] <= _RANK_RTOL * max(sv[0], 1e-300))


def _unstabilisable_modes(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Eigenvalues with Re >= 0 failing the PBH test rank [A - lam I, B] = n."""
    n = A.shape[0]
    # Scale B so the test compares like with like (B of a force input is ~1e-4).
    Bs = B * (np.linalg.norm(A) / max(np.linalg.norm(B), 1e-300))
    bad = [
        lam
        for lam in np.linalg.eigvals(A)
        if lam.real >= -1e-9 * max(1.0, abs(lam))
        and _rank_deficient(np.hstack([A - lam * np.eye(n), Bs]), n)
    ]
    return np.array(bad)


def _undetectable_modes(A: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Eigenvalues with Re >= 0 failing the PBH test rank [A - lam I; Q] = n."""
    n = A.shape[0]
    Qs = Q * (np.linalg.norm(A) / max(np.linalg.norm(Q), 1e-300))
    bad = [
        lam
        for lam in np.linalg.eigvals(A)
        if lam.real >= -1e-9 * max(1.0, abs(lam))
        and _rank_deficient(np.vstack([A - lam * np.eye(n), Qs]), n)
    ]
    return np.array(bad)


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr)
    arr.setflags(write=False)
    return arr
