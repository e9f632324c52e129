"""Inverse LQR: the LQR weights for which a given state-feedback gain is optimal.

:func:`inverse_lqr` poses the convex inverse-optimal-control problem (an LMI in
the Riccati matrix and the weights, solved with cvxpy) that finds weights in
the paper's form (30)-(31) (``Q = C^T rho C`` on the output (4)) or free
weights, for which a gain ``K`` (``u = -K x``), e.g. an H2 design of
:func:`~suspension_ocp.synthesis.h2.h2_state_feedback`, is LQR-optimal; and,
when no such weights exist, says so and gives the nearest LQR-optimal gain
found and its distance.

Honesty rules: the weights returned always form a valid cost (``Q >= 0``,
``R > 0``, the joint weight ``[[Q, N], [N^T, R]] >= 0``; the paper's ``q_i``
and ``r`` are ``>= 0``): solver round-off that leaves a weight slightly
negative is projected back before anything is reported, and ``exact`` is
decided on the gain of the weights actually returned. When the convex problem
ends with a gain residual above the tolerance, no valid weights of the
structure make ``K`` optimal (an exact inverse is a feasible point with zero
residual), and the nearest gain is then improved by a local least-squares
search over the weights.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.optimize as sopt

from ..exceptions import SuspensionOCPError, SynthesisError
from ..labels import plain_labels
from ..models.linear import LinearSystem
from ..validation import check_instance
from .covariance import check_gain, stationary_covariance
from .lqr import PAPER_OUTPUTS, lqr

__all__ = ["InverseLQRResult", "inverse_lqr", "STRUCTURES"]

STRUCTURES = ("paper", "full", "state")
"""Weight structures of :func:`inverse_lqr`."""


@dataclasses.dataclass(frozen=True)
class InverseLQRResult:
    """Result of :func:`inverse_lqr`.

    Attributes
    ----------
    structure : str
        One of :data:`STRUCTURES`.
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
        The LQR gain of the returned weights (:func:`~suspension_ocp.synthesis.lqr.lqr`):
        ``K`` itself for an exact inverse, otherwise the nearest LQR-optimal
        gain found; NaN if the weights admit none.
    residual : float
        Relative residual of the gain condition
        ``||R K - B^T P - N^T|| / ||R K||`` (zero for an exact inverse).
    gain_error : float
        ``||K_lqr - K|| / ||K||``.
    exact : bool
        True if ``gain_error <= tol`` for the (valid) weights returned: ``K``
        is LQR-optimal for them.
    exists : bool
        False when the convex problem proves that no valid weights of the
        structure make ``K`` optimal (its smallest gain residual is above the
        tolerance).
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
    exists: bool
    status: str

    def summary(self) -> str:
        """Human-readable weights and residuals, saying whether ``K`` is LQR-optimal."""
        if self.exact:
            head = (f"inverse LQR ({self.structure}): K is LQR-optimal for these weights "
                    f"(||K_lqr - K||/||K|| = {self.gain_error:.3g})")
        else:
            why = ("no positive semidefinite weights of this structure reproduce K"
                   if not self.exists else "the weights found do not reproduce K")
            head = (f"inverse LQR ({self.structure}): K is NOT LQR-optimal: {why} (gain "
                    f"residual {self.residual:.3g}); nearest LQR gain found at relative "
                    f"distance ||K_lqr - K||/||K|| = {self.gain_error:.3g}: K_lqr = ["
                    + ", ".join(f"{k:.6g}" for k in np.ravel(self.K_lqr)) + "]")
        lines = [head]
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
    structure : {"paper", "full", "state"}
        ``"paper"``: ``Q = C^T rho C``, ``N = C^T rho D``, ``R = D^T rho D + r``
        with ``rho = diag(q1..q4) >= 0`` on ``outputs`` and ``r >= 0`` (paper
        (31)). ``"full"``: any ``Q``, ``N`` with the joint weight PSD.
        ``"state"``: any ``Q >= 0``, no cross term (``N = 0``): the classical
        LQR, whose gains satisfy Kalman's return-difference inequality
        ``|1 + L(jw)| >= 1``.
    outputs : sequence of str
        The weighted outputs of the paper structure.
    tol : float
        Relative gain error below which the inverse counts as exact.
    solver : str
        cvxpy SDP solver.

    Returns
    -------
    InverseLQRResult
        Valid weights, residual, and (``K_lqr``) the LQR-optimal gain of the
        weights: the nearest LQR gain found when no exact inverse exists.
    """
    check_instance("sys", sys, LinearSystem, error=SynthesisError,
                   what="a LinearSystem (plant.linearize())")
    import cvxpy as cp

    if structure not in STRUCTURES:
        raise SuspensionOCPError(
            f"structure must be one of {', '.join(STRUCTURES)}; got {structure!r}"
        )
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
    elif structure == "state":
        Qs = cp.Variable((nx, nx), symmetric=True)
        Ns = np.zeros((nx, 1))
        cons.append(Qs >> 0)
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
        r_v = _paper_r(rho_v, Ds)  # solver round-off can leave r~ < 0: a valid cost has r >= 0
        rho_v = rho_v / (float((Ds.T @ np.diag(rho_v) @ Ds)[0, 0]) + r_v)  # R~ = 1 again
        Q_s, N_s, R_s = _paper_weights(Cs, Ds, rho_v, _paper_r(rho_v, Ds))
    else:
        Qv = np.asarray(Qs.value)
        Nv = np.zeros((nx, 1)) if structure == "state" else np.asarray(Ns.value)
        if structure == "state":
            Q_s, N_s = _polish_state(Acl, Bs, Ks, Qv), Nv
        else:
            Q_s, N_s = _polish_full(Acl, Bs, Ks, Qv, Nv)
        Q_s, N_s, R_s = _valid_joint(Q_s, N_s, structure)
    P_s = sla.solve_continuous_lyapunov(Acl.T, -(Q_s - N_s @ Ks - Ks.T @ N_s.T + Ks.T @ R_s @ Ks))
    G_v = R_s @ Ks - Bs.T @ P_s - N_s.T
    residual = float(np.linalg.norm(G_v) / np.linalg.norm(R_s @ Ks)) if np.any(Ks) else float(
        np.linalg.norm(G_v))
    # the convex optimum is the smallest residual any valid weights reach: above the
    # tolerance it proves that no valid weights of the structure reproduce K
    exists = bool(prob.value <= max(tol, 1e-7) * np.linalg.norm(Ks))

    def unscale(Qx, Nx, Rx):
        # back to SI (x = T x~, u = s_u u~), normalised so that R = 1
        r_si = float(Rx[0, 0]) / s_u**2
        return ((Ti @ Qx @ Ti) / r_si, (Ti @ Nx / s_u) / r_si, np.ones((1, 1)), r_si)

    denom = np.linalg.norm(K) if np.any(K) else 1.0
    Q, N, R, _ = unscale(Q_s, N_s, R_s)
    K_lqr = _lqr_gain(sys, Q, R, N, K)
    gain_error = float(np.linalg.norm(K_lqr - K) / denom)
    paper_rho = rho_v if structure == "paper" else None
    if not gain_error <= tol:
        # not exact: look for a nearer LQR gain over the valid weights of the structure
        found = _nearest(sys, K, structure, Q, N, Cs=Cs if structure == "paper" else None,
                         Ds=Ds if structure == "paper" else None, t=t, s_u=s_u,
                         rho=paper_rho)
        if found is not None and found[0] < gain_error:
            gain_error, Q, N, K_lqr, paper_rho = found
    Q = 0.5 * (Q + Q.T)
    P = _cost_matrix(sys, K, Q, R, N)
    weights: dict[str, float] = {}
    if structure == "paper":
        D = sys.D[[sys.output_index(o) for o in outputs]]
        # express the returned Q, N, R = 1 as q_i (1/unit^2) and r: R = D^T rho D + r
        q_si = paper_rho / s_y**2
        scale = 1.0 / (float((D.T @ np.diag(q_si) @ D)[0, 0]) + _paper_r(paper_rho, Ds)
                       / s_u**2)
        q_si = q_si * scale
        for i, w in enumerate(q_si):
            weights[f"q{i + 1}"] = float(w)
        weights["r"] = float(max(1.0 - float((D.T @ np.diag(q_si) @ D)[0, 0]), 0.0))
    return InverseLQRResult(
        structure=structure,
        Q=Q,
        R=R,
        N=N,
        weights=weights,
        P=P,
        K=K,
        K_lqr=K_lqr,
        residual=residual,
        gain_error=gain_error,
        exact=bool(gain_error <= tol),
        exists=bool(exists),
        status=str(prob.status),
    )


def _paper_r(rho: np.ndarray, Ds: np.ndarray) -> float:
    """The extra control weight r~ of scaled paper weights normalised to R~ = 1, >= 0."""
    return max(1.0 - float((Ds.T @ np.diag(rho) @ Ds)[0, 0]), 0.0)


def _paper_weights(Cs, Ds, rho, r):
    """Scaled ``Q, N, R`` of the paper structure, with ``rho, r >= 0`` (clipped)."""
    rho = np.maximum(rho, 0.0)
    r = max(float(r), 0.0)
    Q = Cs.T @ np.diag(rho) @ Cs
    N = Cs.T @ np.diag(rho) @ Ds
    R = Ds.T @ np.diag(rho) @ Ds + r * np.eye(1)
    return 0.5 * (Q + Q.T), N, R


def _valid_joint(Q, N, structure):
    """Project ``[[Q, N], [N^T, 1]]`` (or ``Q`` alone) onto the PSD cone; return ``Q, N, R``."""
    n = Q.shape[0]
    if structure == "state":
        w, V = np.linalg.eigh(0.5 * (Q + Q.T))
        return (V * np.maximum(w, 0.0)) @ V.T, np.zeros((n, 1)), np.ones((1, 1))
    J = np.block([[0.5 * (Q + Q.T), N], [N.T, np.ones((1, 1))]])
    w, V = np.linalg.eigh(J)
    J = (V * np.maximum(w, 0.0)) @ V.T
    return J[:n, :n], J[:n, n:], J[n:, n:]


def _lqr_gain(sys, Q, R, N, K):
    try:
        return np.array(lqr(sys, Q=0.5 * (Q + Q.T), R=R, N=N).K)
    except SynthesisError:
        return np.full_like(K, np.nan)


def _cost_matrix(sys, K, Q, R, N):
    """``P`` with ``A_cl^T P + P A_cl + Q - N K - K^T N^T + K^T R K = 0``."""
    Acl = sys.A - sys.B @ K
    M = Q - N @ K - K.T @ N.T + K.T @ R @ K
    # balance first (A = T Ab T^-1): forces beside deflections make the SI system stiff
    Ab, (t, _) = sla.matrix_balance(Acl, permute=False, separate=True)
    Pb = sla.solve_continuous_lyapunov(Ab.T, -(M * np.outer(t, t)))
    P = Pb / np.outer(t, t)
    return 0.5 * (P + P.T)


def _nearest(sys, K, structure, Q0, N0, *, Cs, Ds, t, s_u, rho):
    """Local least-squares search for the valid weights whose LQR gain is nearest ``K``.

    The weights are parametrised so that every point is a valid cost (squares
    of the paper's weights; a Cholesky factor of ``Q`` or of the joint weight,
    ``R = 1``), and ``||K_lqr(weights) - K|| / ||K||`` is minimised from the
    convex problem's weights. Returns ``(error, Q, N, K_lqr, rho)`` or None.
    """
    n = sys.n_states
    denom = np.linalg.norm(K) if np.any(K) else 1.0
    Ti = np.diag(1.0 / t)
    if structure == "paper":
        theta0 = np.sqrt(np.append(rho, _paper_r(rho, Ds)))

        def weights(theta):
            Rx = float((Ds.T @ np.diag(theta[:-1] ** 2) @ Ds)[0, 0]) + theta[-1] ** 2
            rho_n = theta[:-1] ** 2 / max(Rx, 1e-300)  # normalised: R~ = 1
            Qx, Nx, _ = _paper_weights(Cs, Ds, rho_n, _paper_r(rho_n, Ds))
            return (Ti @ Qx @ Ti) * s_u**2, (Ti @ Nx / s_u) * s_u**2, rho_n
        starts = [theta0]
    else:
        # Cholesky factor of the scaled weight (order-one entries), R~ = 1
        m = n if structure == "state" else n + 1
        tri = np.tril_indices(m)
        Ts = np.diag(t)
        Qs0, Ns0 = Ts @ Q0 @ Ts / s_u**2, Ts @ N0 / s_u
        Ks = K * t / s_u
        guesses = [Qs0, Ks.T @ Ks]  # the convex solution; the weight that penalises u = -K x
        starts = []
        for Qg in guesses:
            M = Qg if structure == "state" else np.block([[Qg, Ns0], [Ns0.T, np.ones((1, 1))]])
            w, V = np.linalg.eigh(0.5 * (M + M.T))
            M = (V * np.maximum(w, 0.0)) @ V.T + 1e-6 * max(np.abs(M).max(), 1e-300) * np.eye(m)
            starts.append(np.linalg.cholesky(M)[tri])

        def weights(theta):
            L = np.zeros((m, m))
            L[tri] = theta
            J = L @ L.T
            if structure == "state":
                return Ti @ J @ Ti * s_u**2, np.zeros((n, 1)), None
            return (Ti @ J[:n, :n] @ Ti * s_u**2 / J[n, n], Ti @ J[:n, n:] * s_u / J[n, n],
                    None)

    def residual(theta):
        # the bare Riccati solve (lqr()'s checks cost 10 times more); the weights kept are
        # checked by lqr() below
        Qx, Nx, _ = weights(theta)
        try:
            P = sla.solve_continuous_are(sys.A, sys.B, 0.5 * (Qx + Qx.T), np.ones((1, 1)),
                                         s=Nx)
            Kx = sys.B.T @ P + Nx.T
        except (ValueError, np.linalg.LinAlgError):
            return np.full(n, 1e3)
        if not np.all(np.isfinite(Kx)):
            return np.full(n, 1e3)
        return ((Kx - K) / denom).ravel()

    # one local search, from the better start (each step costs an LQR solve per weight)
    starts = [min(starts, key=lambda th: float(np.linalg.norm(residual(th))))]
    best = None
    for start in starts:
        try:
            with warnings.catch_warnings():  # trial weights far off scale overflow harmlessly
                warnings.simplefilter("ignore", RuntimeWarning)
                sol = sopt.least_squares(residual, start, method="trf",
                                         max_nfev=12 * start.size)
        except (ValueError, np.linalg.LinAlgError):
            continue
        Qx, Nx, new_rho = weights(sol.x)
        Kx = _lqr_gain(sys, Qx, np.ones((1, 1)), Nx, K)
        if np.all(np.isfinite(Kx)):
            err = float(np.linalg.norm(Kx - K) / denom)
            if best is None or err < best[0]:
                best = (err, Qx, Nx, Kx, new_rho)
    return best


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


def _polish_full(Acl, Bs, Ks, Q0, N0, free_cross: bool = True) -> tuple[np.ndarray,
                                                                         np.ndarray]:
    """Minimum-norm correction of (Q, N) onto the linear equations, if it stays PSD."""
    n = Acl.shape[0]
    Q0 = 0.5 * (Q0 + Q0.T)
    P0 = sla.solve_continuous_lyapunov(Acl.T, -(Q0 - N0 @ Ks - Ks.T @ N0.T + Ks.T @ Ks))
    z, zn = np.zeros((n, n)), np.zeros((n, 1))
    b = _equations(Acl, Bs, Ks, P0, Q0, N0)
    base = _equations(Acl, Bs, Ks, z, z, zn)
    cols = [_equations(Acl, Bs, Ks, E, z, zn) - base for E in _sym_basis(n)]
    cols += [_equations(Acl, Bs, Ks, z, E, zn) - base for E in _sym_basis(n)]
    for i in range(n if free_cross else 0):
        e = np.zeros((n, 1))
        e[i] = 1.0
        cols.append(_equations(Acl, Bs, Ks, z, z, e) - base)
    M = np.column_stack(cols)
    delta = -np.linalg.lstsq(M, b, rcond=None)[0]
    nb = len(_sym_basis(n))
    dQ = sum(c * E for c, E in zip(delta[nb:2 * nb], _sym_basis(n), strict=True))
    Q1 = Q0 + dQ
    N1 = N0 + delta[2 * nb:].reshape(n, 1) if free_cross else N0
    joint = np.block([[Q1, N1], [N1.T, np.ones((1, 1))]])
    ok = np.min(np.linalg.eigvalsh(0.5 * (joint + joint.T))) >= -1e-12 * max(
        1.0, np.abs(joint).max())
    before = np.linalg.norm(_residual_of(Acl, Bs, Ks, Q0, N0))
    after = np.linalg.norm(_residual_of(Acl, Bs, Ks, Q1, N1)) if ok else np.inf
    return (Q1, N1) if after < before else (Q0, N0)


def _polish_state(Acl, Bs, Ks, Q0) -> np.ndarray:
    """Minimum-norm correction of ``Q`` (``N = 0``) onto the linear equations, if it stays PSD."""
    n = Acl.shape[0]
    z = np.zeros((n, 1))
    Q1, _ = _polish_full(Acl, Bs, Ks, Q0, z, free_cross=False)
    ok = np.linalg.eigvalsh(0.5 * (Q1 + Q1.T)).min() >= -1e-12 * max(1.0, np.abs(Q1).max())
    before = np.linalg.norm(_residual_of(Acl, Bs, Ks, Q0, z))
    after = np.linalg.norm(_residual_of(Acl, Bs, Ks, Q1, z)) if ok else np.inf
    return Q1 if after < before else Q0


def _residual_of(Acl, Bs, Ks, Q, N) -> np.ndarray:
    P = sla.solve_continuous_lyapunov(Acl.T, -(Q - N @ Ks - Ks.T @ N.T + Ks.T @ Ks))
    return Ks - Bs.T @ P - N.T


