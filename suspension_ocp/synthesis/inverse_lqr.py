"""Inverse LQR: the LQR weights for which a given state-feedback gain is optimal.

:func:`inverse_lqr` poses the convex inverse-optimal-control problem (an LMI in
the Riccati matrix and the weights, solved with cvxpy) that finds weights in
the paper's form (30)-(31) (``Q = C^T rho C`` on the output (4)) or free
weights, for which a gain ``K`` (``u = -K x``), e.g. an H2 design of
:func:`~suspension_ocp.synthesis.h2.h2_state_feedback`, is LQR-optimal; and,
when no such weights exist, the closest LQR gain of the weights found.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import scipy.linalg as sla

from ..exceptions import SuspensionOCPError, SynthesisError
from ..labels import plain_labels
from ..models.linear import LinearSystem
from ..validation import check_instance
from .covariance import check_gain, stationary_covariance
from .lqr import PAPER_OUTPUTS, lqr

__all__ = ["InverseLQRResult", "inverse_lqr"]



@dataclasses.dataclass(frozen=True)
class InverseLQRResult:
    """Result of :func:`inverse_lqr`.

    Attributes
    ----------
    structure : str
        ``"paper"`` or ``"full"``.
    Q, R, N : ndarray
        Weights, normalised to ``R = 1`` (1/N^2); weights are defined up to a
        common positive factor.
    weights : mapping
        Paper structure: ``{"q1": .., "q2": .., "q3": .., "q4": .., "r": ..}``
        (weights of :data:`~suspension_ocp.synthesis.lqr.PAPER_OUTPUTS` and of
        the force); empty for ``"full"``. The cross term is ``N``.
    P : ndarray
        Riccati (cost) matrix of ``K`` under the weights.
    K : ndarray
        The gain asked for (``u = -K x``).
    K_lqr : ndarray
        The LQR gain of the returned weights (:func:`~suspension_ocp.synthesis.lqr.lqr`);
        NaN if they admit none.
    residual : float
        Relative residual of the gain condition
        ``||R K - B^T P - N^T|| / ||R K||`` (zero for an exact inverse).
    gain_error : float
        ``||K_lqr - K|| / ||K||``.
    exact : bool
        True if ``gain_error <= tol``: ``K`` is LQR-optimal for the weights.
    status : str
        cvxpy status.
    """

    structure: str
    Q: np.ndarray
    R: np.ndarray
    N: np.ndarray
    weights: Mapping[str, float]
    P: np.ndarray
    K: np.ndarray
    K_lqr: np.ndarray
    residual: float
    gain_error: float
    exact: bool
    status: str

    def summary(self) -> str:
        """Human-readable weights and residuals."""
        lines = [f"inverse LQR ({self.structure}): exact = {self.exact}, "
                 f"gain residual {self.residual:.3g}, ||K_lqr - K||/||K|| = "
                 f"{self.gain_error:.3g}"]
        for k, v in self.weights.items():
            lines.append(f"  {k} = {v:.6g}")
        lines.append("  N = [" + ", ".join(f"{v:.6g}" for v in self.N.ravel()) + "]")
        return "\n".join(lines)


def inverse_lqr(
    sys: LinearSystem,
    K: Any,
    *,
    structure: str = "paper",
    outputs: Sequence[str] = PAPER_OUTPUTS,
    tol: float = 1e-6,
    solver: str = "CLARABEL",
) -> InverseLQRResult:
    """Find LQR weights for which a given gain ``K`` (``u = -K x``) is optimal.

    ``K`` is LQR-optimal for ``(Q, R, N)`` iff, with ``P`` its cost matrix,
    ``K = R^-1 (B^T P + N^T)`` and ``A^T P + P A - (P B + N) R^-1 (B^T P + N^T)
    + Q = 0`` (paper (32)-(33)). With ``K`` fixed and the scale fixed by
    ``R = 1`` (weights are defined up to a positive factor), both are linear in
    ``(P, Q, N)``: the Riccati equation is the closed-loop Lyapunov equation::

        (A - B K)^T P + P (A - B K) + Q - N K - K^T N^T + K^T R K = 0
        R K - B^T P - N^T = G            (G = 0 for an exact inverse)

    and the weights must form a valid cost, ``[[Q, N], [N^T, R]] >= 0``. The
    convex problem minimises ``||G||`` subject to these (an LMI in P, Q, N).

    Why ``||G||`` is the surrogate of ``||K_lqr(weights) - K||``: with ``P``
    the exact cost of ``K``, ``K+ = R^-1 (B^T P + N^T) = K - G`` is one
    policy-iteration (Kleinman) step from ``K``, which converges quadratically
    to ``K_lqr``; so ``||G|| = ||K+ - K||`` vanishes exactly when ``K`` is
    optimal and is close to ``||K_lqr - K||`` near it (it is also, up to the
    closed-loop covariance, the gradient of the LQR cost at ``K``). The true
    ``||K_lqr - K||`` is not convex in the weights. The result reports both.

    When the residual is small the solution is polished by a least-squares
    projection onto the linear equations, so an exact inverse is exact to
    rounding, not just to the solver tolerance.

    Parameters
    ----------
    sys : LinearSystem
        Linearised plant.
    K : array_like
        Stabilising gain, shape (1, n_states), ``u = -K x``.
    structure : {"paper", "full"}
        ``"paper"``: ``Q = C^T rho C``, ``N = C^T rho D``, ``R = D^T rho D + r``
        with ``rho = diag(q1..q4) >= 0`` on ``outputs`` and ``r >= 0`` (paper
        (31)). ``"full"``: any ``Q``, ``N`` with the joint weight PSD.
    outputs : sequence of str
        The weighted outputs of the paper structure.
    tol : float
        Relative gain error below which the inverse counts as exact.
    solver : str
        cvxpy SDP solver.

    Returns
    -------
    InverseLQRResult
        Weights, residual, and (``K_lqr``) the LQR-optimal gain of the weights:
        the closest LQR gain found when no exact inverse exists.
    """
    check_instance("sys", sys, LinearSystem, error=SynthesisError,
                   what="a LinearSystem (plant.linearize())")
    import cvxpy as cp

    if structure not in ("paper", "full"):
        raise SuspensionOCPError(f"structure must be 'paper' or 'full'; got {structure!r}")
    if len(sys.input_names) != 1:
        raise SynthesisError(f"inverse_lqr needs one input; sys has {len(sys.input_names)}")
    K = check_gain(K, sys)
    A, B = sys.A, sys.B
    if np.max(np.linalg.eigvals(A - B @ K).real) >= 0:
        raise SynthesisError(
            "K does not stabilise the plant (A - B K has eigenvalues with real part >= 0); "
            "every LQR gain is stabilising, so no weights exist"
        )
    nx = sys.n_states
    # scaling: x = T x~, u = s_u u~ and each output by its RMS in the closed loop of K
    # driven by the road velocity (or through B if the plant has no road input)
    names = plain_labels(sys.disturbance_names)
    g = sys.E[:, names.index("road_velocity")] if "road_velocity" in names else B[:, 0]
    Wc = stationary_covariance(A - B @ K, g)
    t = np.sqrt(np.maximum(np.diag(Wc), 1e-300))
    t = np.where(t > 1e-9 * t.max(), t, t.max())
    s_u = math.sqrt(max(float((K @ Wc @ K.T)[0, 0]), 0.0))
    if not s_u > 0:  # K = 0: the force with the plant's own effect, pinv(B) A x
        f_eq = (np.linalg.pinv(B) @ A)[0]
        s_u = math.sqrt(max(float(f_eq @ Wc @ f_eq), 0.0)) or 1.0
    Ti = np.diag(1.0 / t)
    As, Bs, Ks = Ti @ A * t, Ti @ B * s_u, K * t / s_u
    Acl = As - Bs @ Ks

    Ps = cp.Variable((nx, nx), symmetric=True)
    cons = []
    if structure == "paper":
        idx = [sys.output_index(o) for o in outputs]
        C, D = sys.C[idx], sys.D[idx]
        s_y = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", C - D @ K, Wc, C - D @ K), 0.0))
        s_y = np.where(s_y > 1e-12 * max(s_y.max(), 1e-300), s_y, 1.0)  # silent outputs
        Cs, Ds = (C * t) / s_y[:, None], (D * s_u) / s_y[:, None]
        rho = cp.Variable(len(outputs), nonneg=True)
        Qs = Cs.T @ cp.diag(rho) @ Cs
        Ns = Cs.T @ cp.diag(rho) @ Ds
        r_s = 1.0 - Ds.T @ cp.diag(rho) @ Ds  # R~ = 1
        cons.append(r_s >= 0)
    else:
        Qs = cp.Variable((nx, nx), symmetric=True)
        Ns = cp.Variable((nx, 1))
        joint = cp.bmat([[Qs, Ns], [Ns.T, np.ones((1, 1))]])
        cons.append(0.5 * (joint + joint.T) >> 0)
    lyap = Acl.T @ Ps + Ps @ Acl + Qs - Ns @ Ks - Ks.T @ Ns.T + Ks.T @ Ks
    cons.append(0.5 * (lyap + lyap.T) == 0)
    G = Ks - Bs.T @ Ps - Ns.T
    prob = cp.Problem(cp.Minimize(cp.norm(G, "fro")), cons)
    try:
        prob.solve(solver=solver)
    except cp.error.SolverError as exc:
        raise SynthesisError(f"solver {solver} failed on the inverse LQR problem ({exc})") from None
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise SynthesisError(f"inverse LQR problem returned status {prob.status!r}")

    # values in scaled units, then a least-squares polish on the linear equations
    if structure == "paper":
        rho_v = np.maximum(np.asarray(rho.value, float), 0.0)
        rho_v = _polish_paper(Acl, Bs, Ks, Cs, Ds, rho_v)
        Q_s = Cs.T @ np.diag(rho_v) @ Cs
        N_s = Cs.T @ np.diag(rho_v) @ Ds
        r_sv = float(1.0 - (Ds.T @ np.diag(rho_v) @ Ds)[0, 0])
    else:
        Q_s, N_s = _polish_full(Acl, Bs, Ks, np.asarray(Qs.value), np.asarray(Ns.value))
    P_s = sla.solve_continuous_lyapunov(Acl.T, -(Q_s - N_s @ Ks - Ks.T @ N_s.T + Ks.T @ Ks))
    G_v = Ks - Bs.T @ P_s - N_s.T
    residual = float(np.linalg.norm(G_v) / np.linalg.norm(Ks)) if np.any(Ks) else float(
        np.linalg.norm(G_v))

    # back to SI, normalised so that R = 1
    R_si = 1.0 / s_u**2
    Q = (Ti @ Q_s @ Ti) / R_si
    N = (Ti @ N_s / s_u) / R_si
    P = (Ti @ P_s @ Ti) / R_si
    R = np.ones((1, 1))
    Q = 0.5 * (Q + Q.T)
    weights: dict[str, float] = {}
    if structure == "paper":
        for i, w in enumerate(rho_v / s_y**2 / R_si):
            weights[f"q{i + 1}"] = float(w)
        weights["r"] = float(r_sv / s_u**2 / R_si)
    try:
        K_lqr = np.array(lqr(sys, Q=Q, R=R, N=N).K)
    except SynthesisError:
        K_lqr = np.full_like(K, np.nan)
    denom = np.linalg.norm(K) if np.any(K) else 1.0
    gain_error = float(np.linalg.norm(K_lqr - K) / denom)
    return InverseLQRResult(
        structure=structure,
        Q=Q,
        R=R,
        N=N,
        weights=weights,
        P=0.5 * (P + P.T),
        K=K,
        K_lqr=K_lqr,
        residual=residual,
        gain_error=gain_error,
        exact=bool(gain_error <= tol),
        status=str(prob.status),
    )


def _sym_basis(n: int) -> list[np.ndarray]:
    out = []
    for i in range(n):
        for j in range(i, n):
            E = np.zeros((n, n))
            E[i, j] = E[j, i] = 1.0
            out.append(E)
    return out


def _equations(Acl, Bs, Ks, P, Q, N) -> np.ndarray:
    """Stacked residuals of the (linear) Lyapunov and gain conditions, R~ = 1."""
    L = Acl.T @ P + P @ Acl + Q - N @ Ks - Ks.T @ N.T + Ks.T @ Ks
    iu = np.triu_indices(Acl.shape[0])
    return np.concatenate([L[iu], (Ks - Bs.T @ P - N.T).ravel()])


def _polish_paper(Acl, Bs, Ks, Cs, Ds, rho0: np.ndarray) -> np.ndarray:
    """Least-squares solve for (P, rho on its support): exact where an exact inverse exists."""
    n = Acl.shape[0]
    support = np.flatnonzero(rho0 > 1e-9 * max(rho0.max(), 1e-300))
    if support.size == 0:
        return rho0
    basis_p = _sym_basis(n)

    def weights(rho):
        return Cs.T @ np.diag(rho) @ Cs, Cs.T @ np.diag(rho) @ Ds

    z = np.zeros((n, n))
    b = _equations(Acl, Bs, Ks, z, *weights(np.zeros_like(rho0)))
    cols = [_equations(Acl, Bs, Ks, E, z, np.zeros((n, 1))) - _equations(
        Acl, Bs, Ks, z, z, np.zeros((n, 1))) for E in basis_p]
    for i in support:
        e = np.zeros_like(rho0)
        e[i] = 1.0
        cols.append(_equations(Acl, Bs, Ks, z, *weights(e)) - b)
    M = np.column_stack(cols)
    sol = np.linalg.lstsq(M, -b, rcond=None)[0]
    rho = np.zeros_like(rho0)
    rho[support] = sol[len(basis_p):]
    r = 1.0 - float((Ds.T @ np.diag(rho) @ Ds)[0, 0])
    before = np.linalg.norm(_residual_of(Acl, Bs, Ks, *weights(rho0)))
    after = np.linalg.norm(_residual_of(Acl, Bs, Ks, *weights(rho))) if np.all(rho >= 0) and \
        r >= 0 else np.inf
    return rho if after < before else rho0


def _polish_full(Acl, Bs, Ks, Q0, N0) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-norm correction of (Q, N) onto the linear equations, if it stays PSD."""
    n = Acl.shape[0]
    Q0 = 0.5 * (Q0 + Q0.T)
    P0 = sla.solve_continuous_lyapunov(Acl.T, -(Q0 - N0 @ Ks - Ks.T @ N0.T + Ks.T @ Ks))
    z, zn = np.zeros((n, n)), np.zeros((n, 1))
    b = _equations(Acl, Bs, Ks, P0, Q0, N0)
    base = _equations(Acl, Bs, Ks, z, z, zn)
    cols = [_equations(Acl, Bs, Ks, E, z, zn) - base for E in _sym_basis(n)]
    cols += [_equations(Acl, Bs, Ks, z, E, zn) - base for E in _sym_basis(n)]
    for i in range(n):
        e = np.zeros((n, 1))
        e[i] = 1.0
        cols.append(_equations(Acl, Bs, Ks, z, z, e) - base)
    M = np.column_stack(cols)
    delta = -np.linalg.lstsq(M, b, rcond=None)[0]
    nb = len(_sym_basis(n))
    dQ = sum(c * E for c, E in zip(delta[nb:2 * nb], _sym_basis(n), strict=True))
    Q1, N1 = Q0 + dQ, N0 + delta[2 * nb:].reshape(n, 1)
    joint = np.block([[Q1, N1], [N1.T, np.ones((1, 1))]])
    ok = np.min(np.linalg.eigvalsh(0.5 * (joint + joint.T))) >= -1e-12 * max(
        1.0, np.abs(joint).max())
    before = np.linalg.norm(_residual_of(Acl, Bs, Ks, Q0, N0))
    after = np.linalg.norm(_residual_of(Acl, Bs, Ks, Q1, N1)) if ok else np.inf
    return (Q1, N1) if after < before else (Q0, N0)


def _residual_of(Acl, Bs, Ks, Q, N) -> np.ndarray:
    P = sla.solve_continuous_lyapunov(Acl.T, -(Q - N @ Ks - Ks.T @ N.T + Ks.T @ Ks))
    return Ks - Bs.T @ P - N.T


