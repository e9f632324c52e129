"""The LQR's Riccati solution as a differentiable CasADi function of its weights.

:func:`care_family` builds ``p -> (P, K)`` for the continuous-time algebraic
Riccati equation with cross term (33)::

    A^T P + P A - (P B + N) R^-1 (B^T P + N^T) + Q = 0,   K = R^-1 (B^T P + N^T)

whose weights are affine in the parameters ``p``:
``Q(p) = Q_0 + sum_i p_i Q_i`` (and so ``R``, ``N``). ``P`` is the root of the
residual in its ``n (n + 1) / 2`` symmetric unknowns, found by a
``casadi.rootfinder`` (Newton) from the stabilising solution at ``p0``
(``scipy.linalg.solve_continuous_are``). CasADi differentiates the root by the
implicit function theorem, so the gain can sit inside an NLP graph
(:mod:`~suspension_ocp.synthesis.lyapunov_gradient`).

Newton's method on this residual is Kleinman's iteration: its step from ``P_k``
solves the Lyapunov equation of ``A - B K_k``. The plant ``(A, B)`` does not
depend on the weights, so the start's gain ``K(p0)``, which stabilises ``A``,
starts a monotone convergence to the stabilising solution for every admissible
``p`` (``Q - N R^-1 N^T >= 0``, ``R > 0``, detectable), not to another root.

:func:`paper_lqr_family` is the paper's LQR (:func:`~suspension_ocp.synthesis.lqr.paper_lqr`)
with ``p = (q1, q2, q3, q4)`` free and ``r`` held: a common factor on every
weight leaves ``K`` unchanged, so ``r`` adds nothing to the four.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np
import scipy.linalg as sla

from ..exceptions import SynthesisError
from ..models.linear import LinearSystem
from ..validation import check_instance
from .lqr import PAPER_OUTPUTS, output_weights

__all__ = ["RiccatiFamily", "care_family", "paper_lqr_family", "PAPER_LQR_WEIGHTS"]

PAPER_LQR_WEIGHTS = ("q1 [1/m^2]", "q2 [1/m^2]", "q3 [s^4/m^2]", "q4 [s^2/m^2]")
"""The parameters of :func:`paper_lqr_family`: the paper's weights (30)-(31) on the
suspension deflection, tire deflection, body acceleration and wheel velocity."""

_NEWTON_TOL = 1e-13  # on the residual scaled by its terms' size at p0 (rounding ~1e-16)


@dataclasses.dataclass(frozen=True)
class RiccatiFamily:
    """The stabilising CARE solution and LQR gain as CasADi Functions of ``p``.

    Attributes
    ----------
    solution : casadi.Function
        ``p -> P`` (n, n), symmetric.
    gain : casadi.Function
        ``p -> K`` (m, n), ``u = -K x``.
    weights : casadi.Function
        ``p -> (Q, R, N)``, the affine weights.
    p0 : ndarray
        The parameters of the Newton start.
    P0 : ndarray
        scipy's stabilising solution at ``p0``.
    """

    solution: ca.Function
    gain: ca.Function
    weights: ca.Function
    p0: np.ndarray
    P0: np.ndarray


def _affine(terms: Sequence[Any], shape: tuple[int, int], n_p: int, name: str) -> list[np.ndarray]:
    mats = [np.asarray(t, dtype=float) for t in terms]
    if len(mats) != n_p + 1 or any(m.shape != shape for m in mats):
        raise SynthesisError(f"{name} must be {n_p + 1} matrices of shape {shape} (the constant "
                             f"term, then one per parameter); got {len(mats)}")
    return mats


def care_family(
    A: Any,
    B: Any,
    *,
    Q_terms: Sequence[Any],
    R_terms: Sequence[Any],
    N_terms: Sequence[Any],
    p0: Any,
) -> RiccatiFamily:
    """The CARE (33) solution for weights affine in ``p``, differentiable in ``p``.

    Parameters
    ----------
    A, B : array_like
        Continuous plant, shapes (n, n) and (n, m).
    Q_terms : sequence of array_like
        ``Q_0, Q_1, ..., Q_np``, each (n, n): ``Q(p) = Q_0 + sum_i p_i Q_i``.
    R_terms : sequence of array_like
        The same for ``R`` (m, m).
    N_terms : sequence of array_like
        The same for the cross weight ``N`` (n, m).
    p0 : array_like
        Parameters of the Newton start, where ``(A, B, Q, R, N)`` has a
        stabilising solution.

    Returns
    -------
    RiccatiFamily

    Raises
    ------
    SynthesisError
        For inconsistent shapes, or when scipy finds no stabilising solution at ``p0``.
    """
    A, B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
    n, m = B.shape
    if A.shape != (n, n):
        raise SynthesisError(f"A must be ({n}, {n}) to match B {B.shape}; got {A.shape}")
    p0 = np.asarray(p0, dtype=float).ravel()
    n_p = p0.size
    Qs = _affine(Q_terms, (n, n), n_p, "Q_terms")
    Rs = _affine(R_terms, (m, m), n_p, "R_terms")
    Ns = _affine(N_terms, (n, m), n_p, "N_terms")

    def at(p: np.ndarray, mats: list[np.ndarray]) -> np.ndarray:
        return mats[0] + sum(pi * M for pi, M in zip(p, mats[1:], strict=True))

    Q0, R0, N0 = at(p0, Qs), at(p0, Rs), at(p0, Ns)
    try:
        P0 = sla.solve_continuous_are(A, B, Q0, R0, s=N0)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SynthesisError(f"no stabilising Riccati solution at p0 = {p0}: {exc}; start "
                             "from weights the LQR accepts") from None
    P0 = 0.5 * (P0 + P0.T)
    K0 = np.linalg.solve(R0, B.T @ P0 + N0.T)
    iu = np.triu_indices(n)
    # unknowns and residual scaled to order one at p0 (the entries span decades)
    d = np.sqrt(np.maximum(np.abs(np.diag(P0)), 1e-300))
    sx = np.outer(d, d)[iu]
    terms = (np.abs(A.T @ P0) + np.abs(P0 @ A) + np.abs((P0 @ B + N0) @ K0) + np.abs(Q0))
    sr = np.maximum(terms[iu], 1e-300 + 1e-14 * terms.max())

    x, p = ca.SX.sym("x", len(iu[0])), ca.SX.sym("p", n_p)
    P = ca.SX.zeros(n, n)
    for k, (i, j) in enumerate(zip(*iu, strict=True)):
        P[i, j] = P[j, i] = x[k] * sx[k]

    def sym(mats: list[np.ndarray]) -> Any:
        return ca.DM(mats[0]) + sum((p[i] * ca.DM(M) for i, M in enumerate(mats[1:])),
                                    ca.SX.zeros(*mats[0].shape))

    Q, R, N = sym(Qs), sym(Rs), sym(Ns)
    M = ca.mtimes(P, ca.DM(B)) + N
    res = ca.mtimes(ca.DM(A).T, P) + ca.mtimes(P, ca.DM(A)) \
        - ca.mtimes([M, ca.inv(R), M.T]) + Q
    r_vec = ca.vertcat(*[res[i, j] / sr[k] for k, (i, j) in enumerate(zip(*iu, strict=True))])
    residual = ca.Function("care_residual", [x, p], [r_vec], ["x", "p"], ["residual"])
    rf = ca.rootfinder("care", "newton", residual,
                       {"abstol": _NEWTON_TOL, "abstolStep": 1e-14, "max_iter": 60,
                        "error_on_fail": True})
    pm = ca.MX.sym("p", n_p)
    xr = rf(ca.DM(P0[iu] / sx), pm)
    Pm = ca.MX.zeros(n, n)
    for k, (i, j) in enumerate(zip(*iu, strict=True)):
        Pm[i, j] = xr[k] * sx[k]
        if i != j:
            Pm[j, i] = xr[k] * sx[k]
    weights = ca.Function("care_weights", [p], [Q, R, N], ["p"], ["Q", "R", "N"])
    Qm, Rm, Nm = weights(pm)
    Km = ca.solve(Rm, ca.mtimes(ca.DM(B).T, Pm) + Nm.T)
    return RiccatiFamily(
        solution=ca.Function("care_solution", [pm], [Pm], ["p"], ["P"]),
        gain=ca.Function("care_gain", [pm], [Km], ["p"], ["K"]),
        weights=weights, p0=p0, P0=P0)


def paper_lqr_family(
    sys: LinearSystem,
    *,
    q1: float,
    q2: float,
    q3: float,
    q4: float,
    r: float,
) -> RiccatiFamily:
    """The paper's LQR (30)-(34) as a function of ``p = (q1, q2, q3, q4)``, ``r`` held.

    Parameters
    ----------
    sys : LinearSystem
        The linearised quarter car (the outputs of (4)).
    q1, q2, q3, q4 : float
        The weights of the start (units :data:`PAPER_LQR_WEIGHTS`), ``>= 0``.
    r : float
        Control weight (1/N^2), ``> 0``, held.

    Returns
    -------
    RiccatiFamily
        ``gain(p0)`` is :func:`~suspension_ocp.synthesis.lqr.paper_lqr`'s ``K``.
    """
    check_instance("sys", sys, LinearSystem, error=SynthesisError,
                   what="a LinearSystem (plant.linearize())")
    zero = dict.fromkeys(PAPER_OUTPUTS, 0.0)
    base = output_weights(sys, weights=zero, control_weight=r)
    Q_terms, R_terms, N_terms = [base[0]], [base[1]], [base[2]]
    for name in PAPER_OUTPUTS:  # (31) is linear in each weight
        Q, R, N = output_weights(sys, weights={**zero, name: 1.0}, control_weight=r)
        Q_terms.append(Q - base[0])
        R_terms.append(R - base[1])
        N_terms.append(N - base[2])
    return care_family(sys.A, sys.B, Q_terms=Q_terms, R_terms=R_terms, N_terms=N_terms,
                       p0=[q1, q2, q3, q4])
