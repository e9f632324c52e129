"""LMIs of the margin-constrained synthesis: certificates and the common-Lyapunov design.

Every LMI here is written for a state feedback ``u = -K x`` on a plant that
is either continuous (``period=None``) or sampled with a zero-order hold at
the controller period ``T`` (the simulator's timing). Discrete LMIs are
written in the delta form (Middleton and Goodwin, *Digital Control and
Estimation: A Unified Approach*, Prentice Hall 1990): with ``A_d = I + T F``,
``B_d = T B_delta``, ``Q_d = T Q_delta`` the Schur-complement forms of the
discrete Lyapunov and bounded-real lemmas become the continuous ones plus one
Schur block of order ``T``, so they keep order-one entries at fast sampling
(at ``T = 0.2 ms``, ``A_d`` differs from ``I`` by 6 % at most) and reduce to
the continuous LMIs as ``T -> 0``. With ``P~ = T P`` (``P`` the per-sample
cost matrix) and ``X = P~^-1``, ``W = K_lmi X`` (``K_lmi = -K``):

* output variance (primal, cost form): ``E[z_k^2] <= s trace(Q_delta P~)`` if
  ``[[F X + X F^T, (F X)^T, (c X + d W)^T], [F X, -X/T, 0], [c X + d W, 0,
  -s]] < 0`` (``A_cl^T P A_cl - P + c^T c / s < 0`` times ``X`` on both sides);
  ``trace(Q_delta X^-1) <= 1`` by a Schur complement;
* bounded-real lemma (primal, ``||C (zI - A_cl)^-1 B + D||_inf < gamma``):
  ``[[F X + X F^T, B_delta, (C X)^T, (F X)^T], [B_delta^T, -gamma, D^T,
  B_delta^T], [C X, D, -gamma, 0], [F X, B_delta, 0, -X/T]] < 0``;
* pole radius ``|z| < r``: ``[[F X + X F^T + (1 - r^2)/T X, (F X)^T], [F X,
  -X/T]] < 0`` (continuous: decay rate ``alpha``, ``+ 2 alpha X``).

With ``K`` fixed each LMI is exact (Kalman-Yakubovich-Popov):
:func:`certify_margins` computes certified peak bounds of the input
sensitivity of a given gain, and :func:`h2_bound_certificate` a common bound
on the RMS body acceleration over several plants. :func:`lmi_margin_gain`
synthesises ``K`` with one Lyapunov matrix shared by every constraint (a
scale ``lambda`` between the H2 and the H-infinity parts is searched on a
grid); that sharing is what makes the problem convex, and conservative.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import scipy.linalg as sla

from ..exceptions import SuspensionOCPError, SynthesisError
from ..models.linear import LinearSystem
from .covariance import QUANTITIES, quantity_channels
from .kalman import van_loan
from .margin_floor import MarginGuarantee, SensitivityDisk, delay_weight

__all__ = [
    "ScaledLoop",
    "MarginCertificate",
    "certify_margins",
    "h2_bound_certificate",
    "lmi_margin_gain",
]

_EPS = 1e-9  # strictness of the LMIs, in scaled (order-one) units
_LAMBDAS = (0.25, 0.5, 1.0, 2.0, 4.0)  # scales of the H-infinity certificates searched


@dataclasses.dataclass(frozen=True)
class ScaledLoop:
    """A plant, sampled or not, in order-one units, as the synthesis sees it.

    States are scaled by ``t`` (``x = t * x~``), the force by ``s_u``, each
    design quantity by ``s_z``; gains ``K~ = K t / s_u`` are then of order one.
    The scales come from a reference plant (:meth:`build`), so that the
    vertices of a polytope share them.

    Attributes
    ----------
    system : LinearSystem
        The continuous plant.
    period : float or None
        Sampling period (s); None: continuous.
    t : ndarray
        State scales (state units).
    s_u : float
        Force scale (N).
    s_z : mapping
        Scale of each of :data:`~suspension_ocp.synthesis.covariance.QUANTITIES` (SI).
    A, B, Q : ndarray
        Scaled transition (or state) matrix, input column and noise
        covariance per sample (or intensity): ``x+ = A x + B u + w``,
        ``E[w w^T] = Q`` (continuous: ``dx = A x + B u + g dw``, ``Q = g g^T``).
    F, B_delta, Q_delta : ndarray
        Delta forms ``(A - I)/T``, ``B/T``, ``Q/T`` (continuous: ``A``, ``B``, ``Q``).
    c, d : mapping
        Scaled output rows ``z = c x + d u`` of each quantity.
    """

    system: LinearSystem
    period: float | None
    t: np.ndarray
    s_u: float
    s_z: Mapping[str, float]
    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    F: np.ndarray
    B_delta: np.ndarray
    Q_delta: np.ndarray
    c: Mapping[str, np.ndarray]
    d: Mapping[str, np.ndarray]

    @classmethod
    def build(cls, sys: LinearSystem, period: float | None, road_psd: float,
              reference: ScaledLoop | None = None) -> ScaledLoop:
        """Scale ``sys`` (by itself, or by ``reference``'s scales) and sample it.

        The scales of a plant of its own: each state by its passive RMS on the
        road; a state the road does not move (the lagged force of
        :func:`~suspension_ocp.synthesis.loop_plants.with_actuator_lag`) by its
        static response to the force scale; the force by the passive RMS
        dynamic tire load (the force level the road itself puts through the
        wheel); each quantity by its passive RMS (the force by ``s_u``).

        Parameters
        ----------
        sys : LinearSystem
            Continuous plant with the design quantities as outputs and a
            ``road_velocity`` disturbance (open-loop stable).
        period : float or None
            Sampling period (s), or None.
        road_psd : float
            One-sided road-velocity PSD (m^2/s^2 per Hz).
        reference : ScaledLoop, optional
            Take the scales from this one (the nominal plant of a polytope).

        Returns
        -------
        ScaledLoop
        """
        ch = quantity_channels(sys, road_psd)
        n = sys.n_states
        g = ch.noise
        if reference is None:
            if np.max(np.linalg.eigvals(sys.A).real) >= 0:
                raise SynthesisError(
                    "the passive plant must be stable (the synthesis starts from it); "
                    "sys.A has eigenvalues with real part >= 0"
                )
            P0 = sla.solve_continuous_lyapunov(sys.A, -np.outer(g, g))
            i_tl = sys.output_index("dynamic_tire_load")
            s_u = math.sqrt(max(float(sys.C[i_tl] @ P0 @ sys.C[i_tl]), 0.0)) or 1.0
            t = np.sqrt(np.maximum(np.diag(P0), 0.0))
            static = np.abs(np.linalg.solve(sys.A, sys.B[:, 0])) * s_u
            t = np.where(t > 1e-9 * t.max(), t, np.where(static > 0, static, t.max()))
            s_z = {}
            for name in QUANTITIES:
                var = float(ch.c[name] @ P0 @ ch.c[name])
                s_z[name] = math.sqrt(var) if var > 0 else s_u
        else:
            t, s_u, s_z = reference.t, reference.s_u, reference.s_z
        Ti, Tm = np.diag(1.0 / t), np.diag(t)
        Qc = Ti @ np.outer(g, g) @ Ti
        if period is None:
            A, B, Q = Ti @ sys.A @ Tm, Ti @ sys.B * s_u, Qc
            F, Bd, Qdl = A, B, Q
        else:
            d = sys.discretize(period)
            _, Qd = van_loan(sys.A, np.outer(g, g), period)
            A, B, Q = Ti @ d.A @ Tm, Ti @ d.B * s_u, Ti @ Qd @ Ti
            F, Bd, Qdl = (A - np.eye(n)) / period, B / period, Q / period
        return cls(
            system=sys, period=period, t=t, s_u=float(s_u), s_z=dict(s_z),
            A=A, B=B, Q=0.5 * (Q + Q.T), F=F, B_delta=Bd, Q_delta=0.5 * (Qdl + Qdl.T),
            c={k: ch.c[k] @ Tm / s_z[k] for k in QUANTITIES},
            d={k: ch.d[k] * s_u / s_z[k] for k in QUANTITIES},
        )

    def to_si(self, K_scaled: np.ndarray) -> np.ndarray:
        """Scaled gain ``K~`` (``u~ = -K~ x~``) to the SI gain ``K`` (``u = -K x``).

        Parameters
        ----------
        K_scaled : ndarray
            Shape (1, n) or (n,).
        """
        return (np.asarray(K_scaled, dtype=float).reshape(1, -1) * self.s_u / self.t[None, :])

    def from_si(self, K: np.ndarray) -> np.ndarray:
        """SI gain ``K`` to the scaled ``K~``.

        Parameters
        ----------
        K : ndarray
            Shape (1, n) or (n,), ``u = -K x``.
        """
        return np.asarray(K, dtype=float).reshape(1, -1) * self.t[None, :] / self.s_u

    def stable(self, K_scaled: np.ndarray) -> bool:
        """Whether ``u~ = -K~ x~`` stabilises the (sampled) plant.

        Parameters
        ----------
        K_scaled : ndarray
            Scaled gain.
        """
        ev = np.linalg.eigvals(self.A - self.B @ np.reshape(K_scaled, (1, -1)))
        return bool(np.all(np.abs(ev) < 1.0) if self.period else np.all(ev.real < 0.0))


# ------------------------------------------------------------------ LMI blocks


def _sym(M: Any) -> Any:
    return 0.5 * (M + M.T)


def _h2_block(loop: ScaledLoop, FX: Any, X: Any, out: Any, s: Any) -> Any:
    """``A_cl^T P A_cl - P + z^T z / s < 0`` in ``X`` (delta form); ``out = c X + d W``."""
    import cvxpy as cp

    n = X.shape[0]
    s2 = cp.reshape(s, (1, 1), order="F")
    if loop.period is None:
        return cp.bmat([[FX + FX.T, out.T], [out, -s2]])
    h = math.sqrt(loop.period)
    return cp.bmat([[FX + FX.T, h * FX.T, out.T], [h * FX, -X, np.zeros((n, 1))],
                    [out, np.zeros((1, n)), -s2]])


def _noise_block(Q_delta: np.ndarray, X: Any) -> tuple[Any, list[Any]]:
    """``trace(Q_delta X^-1) <= 1`` as ``[[Z, R^T], [R, X]] >= 0``, ``trace Z <= 1``."""
    import cvxpy as cp

    w, V = np.linalg.eigh(Q_delta)
    keep = w > 1e-12 * max(w.max(), 1e-300)
    R = V[:, keep] * np.sqrt(w[keep])
    Z = cp.Variable((R.shape[1], R.shape[1]), symmetric=True)
    return Z, [_sym(cp.bmat([[Z, R.T], [R, X]])) >> 0, cp.trace(Z) <= 1]


def _brl_block(period: float | None, FX: Any, X: Any, Bd: np.ndarray, CX: Any, D: float,
               gamma: Any) -> Any:
    """Bounded-real lemma (primal, delta form) for ``(A_cl, B, C, D)`` with peak ``gamma``."""
    import cvxpy as cp

    n, p = X.shape[0], 1
    g = cp.reshape(gamma, (1, 1), order="F") if isinstance(gamma, cp.Expression) else \
        gamma * np.ones((1, 1))
    Dm = D * np.ones((1, 1))
    z = np.zeros
    if period is None:
        return cp.bmat([[FX + FX.T, Bd, CX.T], [Bd.T, -g, Dm.T], [CX, Dm, -g]])
    h = math.sqrt(period)  # the Schur block scaled by sqrt(T): order-one entries
    return cp.bmat([
        [FX + FX.T, Bd, CX.T, h * FX.T],
        [Bd.T, -g, Dm.T, h * Bd.T],
        [CX, Dm, -g, z((p, n))],
        [h * FX, h * Bd, z((n, p)), -X],
    ])


def _region_block(period: float | None, FX: Any, X: Any, decay_rate: float) -> Any:
    """Poles in ``|z| < exp(-alpha T)`` (continuous: ``Re s < -alpha``)."""
    import cvxpy as cp

    if period is None:
        return FX + FX.T + 2.0 * decay_rate * X
    r2 = math.exp(-2.0 * decay_rate * period)
    h = math.sqrt(period)
    return cp.bmat([[FX + FX.T + (1.0 - r2) / period * X, h * FX.T], [h * FX, -X]])


def _weight_delta(weight: LinearSystem, period: float | None) -> tuple[np.ndarray, ...]:
    """Delta form ``(F_w, B_w, C_w, D_w)`` of a (discrete) weight."""
    if period is None:
        return weight.A, weight.B, weight.C, float(weight.D[0, 0])
    return ((weight.A - np.eye(weight.n_states)) / period, weight.B / period, weight.C,
            float(weight.D[0, 0]))


def _delay_blocks(loop: ScaledLoop, FX: Any, X: Any, W: Any, Xw: Any, weight: LinearSystem,
                  gamma: Any) -> Any:
    """BRL of ``W_delay * (controller output)`` with ``blockdiag(X, Xw)`` as certificate."""
    import cvxpy as cp

    Fw, Bw, Cw, Dw = _weight_delta(weight, loop.period)
    n, nw = X.shape[0], Fw.shape[0]
    FXa = cp.bmat([[FX, np.zeros((n, nw))], [Bw @ W, Fw @ Xw]])
    Xa = cp.bmat([[X, np.zeros((n, nw))], [np.zeros((nw, n)), Xw]])
    CXa = cp.hstack([Dw * W, Cw @ Xw])
    Ba = np.vstack([loop.B_delta, np.zeros((nw, 1))])
    return _brl_block(loop.period, FXa, Xa, Ba, CXa, 0.0, gamma)


# -------------------------------------------------------------- certificates


@dataclasses.dataclass(frozen=True)
class MarginCertificate:
    """Certified (KYP-LMI) peak bounds of a gain's input sensitivity, and the margins they give.

    Attributes
    ----------
    sensitivity_peak : float
        Certified ``||S||_inf`` (an upper bound of ``Ms``).
    disk : SensitivityDisk or None
        The disk whose centre was certified, with the certified radius
        ``||S - c||_inf``; None if not asked.
    delay : float
        Delay covered by the weight of
        :func:`~suspension_ocp.synthesis.margin_floor.delay_weight` (s); 0: none.
    delay_gain : float
        Certified ``||W_delay T||_inf``; the delay is guaranteed when it is < 1
        (NaN if no delay was asked).
    guarantee : MarginGuarantee
        The margins the certified bounds imply (the better of the peak and
        the disk bound for each margin).
    """

    sensitivity_peak: float
    disk: SensitivityDisk | None
    delay: float
    delay_gain: float
    guarantee: MarginGuarantee


def _solve(problem: Any, solver: str) -> bool:
    import cvxpy as cp

    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            problem.solve(solver=solver)
    except cp.error.SolverError:
        return False
    return problem.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)


def _continuous_equivalent(F: np.ndarray, B: np.ndarray, C: np.ndarray, D: float,
                           period: float | None) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                          float]:
    """A balanced continuous system with the same peak as the loop ``(F, B, C, D)``.

    A discrete loop (delta form, ``A = I + T F``, ``B_d = T B``) is mapped by
    the inverse bilinear transform ``z = (2/T + s) / (2/T - s)``, which takes
    the unit circle onto the imaginary axis: with ``M = I + A`` and
    ``a = 2/T``, ``G_d(z) = C_c (sI - A_c)^-1 B_c + D_c`` for ``A_c = a M^-1
    (A - I)``, ``B_c = M^-1 B_d``, ``C_c = C (aI - A_c)``, ``D_c = D - C M^-1
    B_d``, so both have the same H-infinity norm. The continuous system is then
    balanced (equal, diagonal Gramians), so the storage function of the
    bounded-real LMI is of order one. Solved directly in delta form, the LMI
    of a loop with a lightly damped mode and the delay weight left Clarabel
    10 % above the true peak.
    """
    n = F.shape[0]
    if period is not None:
        A, Bd = np.eye(n) + period * F, period * B
        M = np.eye(n) + A
        a = 2.0 / period
        F = a * np.linalg.solve(M, A - np.eye(n))
        B = np.linalg.solve(M, Bd)
        D = D - float((C @ B)[0, 0])
        C = C @ (a * np.eye(n) - F)
    Wc = sla.solve_continuous_lyapunov(F, -B @ B.T)
    Wo = sla.solve_continuous_lyapunov(F.T, -C.T @ C)
    reg = 1e-12
    Lc = np.linalg.cholesky(0.5 * (Wc + Wc.T) + reg * np.trace(Wc) / n * np.eye(n))
    Lo = np.linalg.cholesky(0.5 * (Wo + Wo.T) + reg * np.trace(Wo) / n * np.eye(n))
    U, sv, Vt = np.linalg.svd(Lo.T @ Lc)
    Tb = Lc @ Vt.T / np.sqrt(sv)[None, :]
    Tbi = (U / np.sqrt(sv)[None, :]).T @ Lo.T
    return Tbi @ F @ Tb, Tbi @ B, C @ Tb, D


def _peak(loop: ScaledLoop, Ks: np.ndarray, D: float, solver: str,
          weight: LinearSystem | None = None) -> float:
    """Certified H-infinity norm of ``S - (1 - D)`` (or of ``W T``) for a fixed gain."""
    n = loop.A.shape[0]
    Acl, Bin, Ccl = loop.F - loop.B_delta @ Ks, loop.B_delta, -Ks  # controller output -K~ x~
    if weight is not None:  # W_delay in series with the controller output
        Fw, Bw, Cw, Dw = _weight_delta(weight, loop.period)
        nw = Fw.shape[0]
        Acl = np.block([[Acl, np.zeros((n, nw))], [Bw @ Ccl, Fw]])
        Bin = np.vstack([Bin, np.zeros((nw, 1))])
        Ccl = np.hstack([Dw * Ccl, Cw])
        n += nw
    Acl, Bin, Ccl, D = _continuous_equivalent(Acl, Bin, Ccl, D, loop.period)
    prob, par, gamma = _peak_problem(n)
    par["F"].value, par["B"].value, par["C"].value = Acl, Bin, Ccl
    par["D"].value = np.array([[D]])
    if not _solve(prob, solver):
        return math.inf
    # a certificate at the solver's tolerance: report the bound a little above it
    return float(gamma.value) * (1.0 + 1e-6) + 1e-9


@functools.lru_cache(maxsize=8)
def _peak_problem(n: int) -> tuple[Any, dict[str, Any], Any]:
    """The bounded-real SDP of a continuous ``(F, B, C, D)`` with ``n`` states, built once.

    The matrices are cvxpy Parameters (the problem is DPP), so each peak costs
    one Clarabel solve, not a new compilation.
    """
    import cvxpy as cp

    par = {"F": cp.Parameter((n, n)), "B": cp.Parameter((n, 1)), "C": cp.Parameter((1, n)),
           "D": cp.Parameter((1, 1))}
    gamma = cp.Variable(nonneg=True)
    X = cp.Variable((n, n), symmetric=True)  # a full certificate: the exact analysis
    g = cp.reshape(gamma, (1, 1), order="F")
    FX, CX = par["F"] @ X, par["C"] @ X
    M = cp.bmat([[FX + FX.T, par["B"], CX.T], [par["B"].T, -g, par["D"].T],
                 [CX, par["D"], -g]])
    cons = [X >> _EPS * np.eye(n), _sym(M) << -_EPS * np.eye(n + 2)]
    return cp.Problem(cp.Minimize(gamma), cons), par, gamma


def certify_margins(
    sys: LinearSystem,
    K: Any,
    *,
    period: float | None,
    road_psd: float,
    disk: SensitivityDisk | None = None,
    delay: float = 0.0,
    solver: str = "CLARABEL",
) -> MarginCertificate:
    """Certify the input-sensitivity peaks of ``u = -K x`` by the bounded-real lemma.

    With the gain fixed the bounded-real LMI (module docstring) is necessary
    and sufficient, so its smallest feasible ``gamma`` is the H-infinity norm
    itself, computed without a frequency grid. Certified: ``||S||_inf``,
    ``||S - disk.center||_inf`` (if ``disk``) and ``||W_delay T||_inf`` (if
    ``delay > 0``), with the weight of
    :func:`~suspension_ocp.synthesis.margin_floor.delay_weight`.

    Parameters
    ----------
    sys : LinearSystem
        Continuous plant (sampled here at ``period``).
    K : array_like
        Gain, shape (1, n_states), ``u = -K x``.
    period : float or None
        Controller period (s), None for a continuous loop.
    road_psd : float
        Road-velocity PSD used for the scaling (m^2/s^2 per Hz).
    disk : SensitivityDisk, optional
        Disk whose centre to certify the radius of.
    delay : float
        Delay to certify (s), 0 for none.
    solver : str
        cvxpy SDP solver.

    Returns
    -------
    MarginCertificate
    """
    loop = ScaledLoop.build(sys, period, road_psd)
    Ks = loop.from_si(K)
    if not loop.stable(Ks):
        raise SynthesisError("K does not stabilise the plant: no margin to certify")
    ms = _peak(loop, Ks, 1.0, solver)
    guarantees = [SensitivityDisk.sensitivity_peak(max(ms, 1.0 + 1e-12)).guarantee()]
    cert_disk = None
    if disk is not None:
        r = _peak(loop, Ks, 1.0 - disk.center, solver)
        if r > abs(disk.center):
            cert_disk = SensitivityDisk(center=disk.center, radius=r)
            guarantees.append(cert_disk.guarantee())
    gain = math.nan
    if delay > 0:
        gain = _peak(loop, Ks, 0.0, solver, weight=delay_weight(delay, period))
    g = MarginGuarantee(
        gain_margin_upper_db=max(x.gain_margin_upper_db for x in guarantees),
        gain_margin_lower_db=min(x.gain_margin_lower_db for x in guarantees),
        phase_margin_deg=max(x.phase_margin_deg for x in guarantees),
        disk_margin=max(x.disk_margin for x in guarantees),
        delay_margin_ms=1e3 * delay if gain < 1.0 else 0.0,
    )
    return MarginCertificate(sensitivity_peak=ms, disk=cert_disk, delay=float(delay),
                             delay_gain=gain, guarantee=g)


def h2_bound_certificate(
    loops: Sequence[ScaledLoop], K: Any, *, solver: str = "CLARABEL"
) -> float:
    """A bound on the RMS body acceleration of ``u = -K x`` valid on every plant given.

    One cost matrix ``P`` for all plants (quadratic guaranteed cost): the
    smallest ``s`` with ``A_i,cl^T P A_i,cl - P + z_i^T z_i / s < 0`` and
    ``trace(Q_i P) <= 1`` for every plant ``i`` bounds each plant's variance
    by ``s``. In continuous time these LMIs are affine in the plant matrices,
    so the bound holds on their convex hull too (for
    :class:`~suspension_ocp.synthesis.loop_plants.VehiclePolytope`, every
    vehicle of the box); the sampled plants are not affine in the vehicle
    parameters, so inside the box the bound is checked, not proven.

    Parameters
    ----------
    loops : sequence of ScaledLoop
        The plants, with common scales.
    K : array_like
        Gain (SI), ``u = -K x``.
    solver : str
        cvxpy SDP solver.

    Returns
    -------
    float
        The bound (m/s^2); ``inf`` if no common ``P`` is found.
    """
    import cvxpy as cp

    if not loops:
        raise SuspensionOCPError("loops must hold at least one ScaledLoop")
    Ks = loops[0].from_si(K)
    n = loops[0].A.shape[0]
    X = cp.Variable((n, n), symmetric=True)
    s = cp.Variable(nonneg=True)
    W = -Ks @ X
    cons = [X >> _EPS * np.eye(n)]
    for lp in loops:
        FX = lp.F @ X + lp.B_delta @ W
        out = lp.c["body_accel"][None, :] @ X + lp.d["body_accel"][None, :] @ W
        M = _h2_block(lp, FX, X, out, s)
        cons.append(_sym(M) << -_EPS * np.eye(M.shape[0]))
        cons += _noise_block(lp.Q_delta, X)[1]
    prob = cp.Problem(cp.Minimize(s), cons)
    if not _solve(prob, solver):
        return math.inf
    return math.sqrt(float(s.value) * (1.0 + 1e-6)) * loops[0].s_z["body_accel"]


# ------------------------------------------------------------------ synthesis


def lmi_margin_gain(
    loops: Sequence[ScaledLoop],
    *,
    bounds: Mapping[str, float],
    disk: SensitivityDisk | None,
    sensitivity_peak: float | None,
    delay: float,
    decay_rate: float | None,
    free: np.ndarray | None = None,
    solver: str = "CLARABEL",
) -> tuple[np.ndarray | None, float, float, str]:
    """Common-Lyapunov synthesis: one ``X`` certifies every constraint on every plant.

    Minimises the certified RMS body acceleration ``s`` subject to, on each
    plant of ``loops``: the output-variance LMI of every bounded quantity
    (``s_k <= bound_k^2``) and of the objective, the bounded-real LMIs of the
    sensitivity disk, of the peak ``|S| <= sensitivity_peak`` and of the delay
    weight (certificate ``blockdiag(lambda X, X_w)``), and the pole region.
    Every ``s_k`` and H-infinity certificate is a multiple of the one ``X``,
    which makes the problem convex (``K = -W X^-1``) and conservative: the
    tightest certificates of the objective and of each constraint differ in
    shape, and only one is allowed. The scale ``lambda`` of the H-infinity
    certificates is searched over a grid (0.25 to 4) and the best design kept.

    Parameters
    ----------
    loops : sequence of ScaledLoop
        The plants (nominal first), with common scales.
    bounds : mapping
        RMS bounds (SI) on quantities of
        :data:`~suspension_ocp.synthesis.covariance.QUANTITIES` (``inf``: none).
    disk : SensitivityDisk or None
        Bound on ``|S - c|``.
    sensitivity_peak : float or None
        Bound on ``|S|``.
    delay : float
        Delay the loop must tolerate (s), 0 for none.
    decay_rate : float or None
        Smallest decay rate of the closed-loop poles (1/s).
    free : ndarray, optional
        Indices of the states the gain may use (default all); for the others
        ``X`` is block-diagonal and ``W`` zero, so their gains are exactly 0.
    solver : str
        cvxpy SDP solver.

    Returns
    -------
    K : ndarray or None
        SI gain (``u = -K x``); None if no ``lambda`` gave a feasible problem.
    objective : float
        Certified RMS body acceleration (m/s^2) of the best ``lambda``.
    solve_time : float
        Wall time (s).
    status : str
        cvxpy status of the best ``lambda`` (or of the last one tried).
    """
    import cvxpy as cp

    t0 = time.perf_counter()
    nominal = loops[0]
    n = nominal.A.shape[0]
    X = cp.Variable((n, n), symmetric=True)
    W = cp.Variable((1, n))
    lam = cp.Parameter(pos=True)
    s = {k: cp.Variable(nonneg=True) for k in QUANTITIES}
    cons = [X >> _EPS * np.eye(n)]
    if free is not None and len(free) < n:
        fixed = np.setdiff1d(np.arange(n), free)
        cons += [W[0, j] == 0 for j in fixed]
        cons += [X[i, j] == 0 for i in free for j in fixed]
    weight = delay_weight(delay, nominal.period) if delay > 0 else None
    for lp in loops:
        FX = lp.F @ X + lp.B_delta @ W
        for k in QUANTITIES:
            if k != "body_accel" and not math.isfinite(bounds.get(k, math.inf)):
                continue
            out = lp.c[k][None, :] @ X + lp.d[k][None, :] @ W
            M = _h2_block(lp, FX, X, out, s[k])
            cons.append(_sym(M) << -_EPS * np.eye(M.shape[0]))
        cons += _noise_block(lp.Q_delta, X)[1]
        FXl, Xl, Wl = lam * FX, lam * X, lam * W
        for D, gam in ((None if disk is None else 1.0 - disk.center,
                        None if disk is None else disk.radius),
                       (1.0, sensitivity_peak)):
            if gam is not None:
                M = _brl_block(lp.period, FXl, Xl, lp.B_delta, Wl, D, gam)
                cons.append(_sym(M) << -_EPS * np.eye(M.shape[0]))
        if weight is not None:
            Xw = cp.Variable((1, 1), symmetric=True)
            cons.append(Xw >> _EPS)
            M = _delay_blocks(lp, FXl, Xl, Wl, Xw, weight, 1.0)
            cons.append(_sym(M) << -_EPS * np.eye(M.shape[0]))
        if decay_rate is not None:
            M = _region_block(lp.period, FX, X, decay_rate)
            cons.append(_sym(M) << -_EPS * np.eye(M.shape[0]))
    for k, b in bounds.items():
        if math.isfinite(b):
            cons.append(s[k] <= (b / nominal.s_z[k]) ** 2)
    prob = cp.Problem(cp.Minimize(s["body_accel"]), cons)
    best: tuple[np.ndarray | None, float, str] = (None, math.inf, "infeasible")
    for value in _LAMBDAS:
        lam.value = value
        if not _solve(prob, solver):
            best = best if best[0] is not None else (None, math.inf, str(prob.status))
            continue
        obj = math.sqrt(max(float(s["body_accel"].value), 0.0)) * nominal.s_z["body_accel"]
        if obj < best[1]:
            Ks = -np.linalg.solve(X.value, W.value.T).T
            best = (nominal.to_si(Ks), obj, str(prob.status))
    return best[0], best[1], time.perf_counter() - t0, best[2]
