"""Independent references shared by the synthesis tests (scipy only).

Nothing here calls the code under test: RMS values come from scipy's Lyapunov
solver with the two-sided road intensity ``S0 / 2``, LQR gains from scipy's
Riccati solver, and the paper's weights (31) are assembled from the plant's
``C`` and ``D`` rows directly.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla

SPEED = 10.0  # m/s, the paper's
GQ_C = 256e-6  # m^3, ISO 8608 class C geometric mean
S0_C = (2 * math.pi * 0.1) ** 2 * GQ_C * SPEED  # one-sided road-velocity PSD, m^2/s^2/Hz
GRAVITY_N = 9.80665  # m/s^2, standard gravity (ISO 80000-3)
OUTPUT_4 = (  # the output Y of (4), weighted by q1..q4 in (30)-(31)
    "suspension_deflection", "tire_deflection", "body_accel", "wheel_velocity")


def rows(sys):
    """Rows (c, d) of accel, deflection, tire load (C only) and force."""
    ia = sys.output_index("body_accel")
    idf = sys.output_index("suspension_deflection")
    it = sys.output_index("dynamic_tire_load")
    return {
        "body_accel": (sys.C[ia], sys.D[ia]),
        "suspension_deflection": (sys.C[idf], sys.D[idf]),
        "dynamic_tire_load": (sys.C[it], sys.D[it]),
        "actuator_force": (np.zeros(sys.n_states), np.ones(1)),
    }


def lyap_rms(sys, K, s0=S0_C):
    """Stationary RMS for u = -K x: scipy Lyapunov with intensity S0/2 on the road velocity."""
    Acl = sys.A - sys.B @ K
    assert np.all(np.linalg.eigvals(Acl).real < 0)
    e = sys.E[:, [1]]
    P = sla.solve_continuous_lyapunov(Acl, -(s0 / 2) * e @ e.T)
    return {k: float(np.sqrt((c - d @ K) @ P @ (c - d @ K))) for k, (c, d) in rows(sys).items()}


def scipy_lqr(sys, Q, R, N):
    """LQR gain for u = -K x from scipy's Riccati solver."""
    P = sla.solve_continuous_are(sys.A, sys.B, Q, R, s=N)
    return np.linalg.solve(R, sys.B.T @ P + N.T)


def paper_QRN(sys, q, r):
    """Weights (31): Q = C^T rho C, R = D^T rho D + r, N = C^T rho D on the output (4)."""
    idx = [sys.output_index(n) for n in OUTPUT_4]
    C, D, rho = sys.C[idx], sys.D[idx], np.diag(q)
    return C.T @ rho @ C, D.T @ rho @ D + r, C.T @ rho @ D


def passenger_car():
    """The issue's passenger car: m_s 400 kg, m_u 40 kg, k_s 20 kN/m, c_s 1500 N s/m, k_t 200 kN/m.

    The five figures the issue gives; the tire damping and the travel limit stay
    Table 4's, as a vehicle TOML with only those five keys gives them.
    """
    import dataclasses

    from suspension_ocp.params import VehicleParams

    return dataclasses.replace(VehicleParams.paper(), sprung_mass=400.0, unsprung_mass=40.0,
                               suspension_stiffness=20e3, suspension_damping=1500.0,
                               tire_stiffness=200e3)


def sampled_rms(sys, K, period, s0=S0_C):
    """RMS at the sampling instants of u_k = -K x_k held over each period (scipy only).

    ZOH: ``expm([[A, B], [0, 0]] T)``; road noise over one period by Van Loan's
    block exponential ``expm([[-A, G W G^T], [0, A^T]] T)`` with the two-sided
    intensity ``S0 / 2``; stationary covariance by ``solve_discrete_lyapunov``.
    """
    n = sys.n_states
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n:] = sys.A, sys.B
    E = sla.expm(M * period)
    Ad, Bd = E[:n, :n], E[:n, n:]
    g = sys.E[:, [sys.disturbance_index("road_velocity")]]
    V = np.zeros((2 * n, 2 * n))
    V[:n, :n], V[:n, n:], V[n:, n:] = -sys.A, (s0 / 2) * g @ g.T, sys.A.T
    F = sla.expm(V * period)
    Qd = F[n:, n:].T @ F[:n, n:]
    Acl = Ad - Bd @ K
    assert np.max(np.abs(np.linalg.eigvals(Acl))) < 1
    # balance the stiff loop (forces beside deflections) before solving: A = T Ab T^-1
    Ab, (t, _) = sla.matrix_balance(Acl, permute=False, separate=True)
    P = sla.solve_discrete_lyapunov(Ab, 0.5 * (Qd + Qd.T) / np.outer(t, t)) * np.outer(t, t)
    return {k: float(np.sqrt(max((c - d @ K) @ P @ (c - d @ K), 0.0)))
            for k, (c, d) in rows(sys).items()}


def loop_response(sys, K, w, period):
    """``L(e^{j w T}) = K (zI - A_d)^-1 B_d`` (or ``K (jw - A)^-1 B``) on a grid, numpy only."""
    n = sys.n_states
    if period is None:
        A, B, s = sys.A, sys.B, 1j * np.asarray(w)
    else:
        M = np.zeros((n + 1, n + 1))
        M[:n, :n], M[:n, n:] = sys.A, sys.B
        E = sla.expm(M * period)
        A, B, s = E[:n, :n], E[:n, n:], np.exp(1j * np.asarray(w) * period)
    X = np.linalg.solve(s[:, None, None] * np.eye(n)[None] - A[None],
                        np.broadcast_to(B, (len(s), n, 1)))[:, :, 0]
    return X @ np.ravel(K)
