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
