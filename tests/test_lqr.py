"""Tests of suspension_ocp.synthesis.lqr: the LQR with cross term of (30)-(34)."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.linalg

from suspension_ocp.exceptions import SynthesisError
from suspension_ocp.models.linear import LinearSystem
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.params import VehicleParams
from suspension_ocp.synthesis.lqr import (
    LQRResult,
    lqr,
    output_weights,
    paper_lqr,
    riccati_residual,
)

# A weight set of the magnitude the paper's problem needs (deflections in m,
# acceleration in m/s^2, force in N): it moves both modes.
PAPER_WEIGHTS = {"q1": 1e4, "q2": 1e5, "q3": 1.0, "q4": 10.0, "r": 1e-8}


@pytest.fixture(scope="module")
def plant_sys() -> LinearSystem:
    return quarter_car(VehicleParams.paper()).linearize()


def _scalar(a: float, b: float) -> LinearSystem:
    return LinearSystem(
        A=[[a]], B=[[b]], E=np.zeros((1, 0)), C=[[1.0]], D=[[0.0]], F=np.zeros((1, 0)),
        state_names=("x [m]",), input_names=("u [N]",), disturbance_names=(),
        output_names=("x [m]",),
    )


def _hand_built_output(v: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """C and D of the output (4) from the equations of motion (2), c_s included.

    Rows: z_s - z_u, z_u - z_r, ddz_s = (-k_s x1 - c_s (x3 - x4) + F_u) / m_s, dz_u.
    """
    ms, ks, cs = v.sprung_mass, v.suspension_stiffness, v.suspension_damping
    C = np.array([
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [-ks / ms, 0.0, -cs / ms, cs / ms],
        [0.0, 0.0, 0.0, 1.0],
    ])
    D = np.array([[0.0], [0.0], [1.0 / ms], [0.0]])
    return C, D


def test_paper_lqr_matches_python_control_with_cross_term(plant_sys):
    res = paper_lqr(plant_sys, **PAPER_WEIGHTS)
    assert np.any(res.N != 0.0)  # body acceleration has feedthrough: cross term present
    K, S, E = control.lqr(plant_sys.A, plant_sys.B, res.Q, res.R, res.N)
    # 1e-6 relative: the brief's tolerance; both solve the same ARE by Schur methods.
    np.testing.assert_allclose(res.K, K, rtol=1e-6, atol=1e-6 * np.abs(K).max())
    np.testing.assert_allclose(res.S, S, rtol=1e-6, atol=1e-6 * np.abs(S).max())
    np.testing.assert_allclose(
        res.closed_loop_poles, np.sort_complex(E), rtol=1e-6
    )


@pytest.mark.parametrize("a, b, q, r", [(0.5, 2.0, 3.0, 0.7), (-4.0, 0.01, 1e4, 1e-6)])
def test_scalar_closed_form(a, b, q, r):
    res = lqr(_scalar(a, b), Q=[[q]], R=[[r]])
    S = r * (a + math.sqrt(a**2 + b**2 * q / r)) / b**2
    # 1e-10: a scalar quadratic solved in double precision.
    assert res.S[0, 0] == pytest.approx(S, rel=1e-10)
    assert res.K[0, 0] == pytest.approx(b * S / r, rel=1e-10)
    assert res.closed_loop_poles[0].real == pytest.approx(-math.sqrt(a**2 + b**2 * q / r))


def test_scalar_cross_term_closed_form():
    a, b, q, r, n = 1.0, 2.0, 5.0, 0.5, 0.8
    res = lqr(_scalar(a, b), Q=[[q]], R=[[r]], N=[[n]])
    # Cross term removed by u = v - n/r x: a~ = a - b n / r, q~ = q - n^2 / r.
    at, qt = a - b * n / r, q - n**2 / r
    S = r * (at + math.sqrt(at**2 + b**2 * qt / r)) / b**2
    assert res.S[0, 0] == pytest.approx(S, rel=1e-10)  # scalar quadratic, as above
    assert res.K[0, 0] == pytest.approx((b * S + n) / r, rel=1e-10)


def test_cross_term_equals_transformed_problem(plant_sys):
    Q, R, N = output_weights(
        plant_sys,
        weights={"suspension_deflection": 1e4, "tire_deflection": 1e5, "body_accel": 1.0,
                 "wheel_velocity": 10.0},
        control_weight=1e-8,
    )
    res = lqr(plant_sys, Q=Q, R=R, N=N)
    A, B = plant_sys.A, plant_sys.B
    Ri = np.linalg.inv(R)
    At, Qt = A - B @ Ri @ N.T, Q - N @ Ri @ N.T
    St = scipy.linalg.solve_continuous_are(At, B, 0.5 * (Qt + Qt.T), R)
    # 1e-8 relative: two different Riccati problems with the same solution; the
    # transformed one loses a few digits forming Q - N R^-1 N^T (R ~ 1e-8).
    np.testing.assert_allclose(res.S, St, rtol=1e-8, atol=1e-8 * np.abs(St).max())
    K = Ri @ (B.T @ St + N.T)
    np.testing.assert_allclose(res.K, K, rtol=1e-8, atol=1e-8 * np.abs(K).max())


def test_output_weights_equal_hand_built_matrices(plant_sys):
    v = VehicleParams.paper()
    q1, q2, q3, q4, r = 2e4, 3e5, 0.5, 7.0, 2e-8
    Q, R, N = output_weights(
        plant_sys,
        weights={"suspension_deflection": q1, "tire_deflection [m]": q2,
                 "body_accel": q3, "wheel_velocity": q4},
        control_weight=r,
    )
    C, D = _hand_built_output(v)
    rho = np.diag([q1, q2, q3, q4])
    # 1e-12 relative: the same products in a different order.
    np.testing.assert_allclose(Q, C.T @ rho @ C, rtol=1e-12, atol=1e-12 * np.abs(Q).max())
    np.testing.assert_allclose(N, C.T @ rho @ D, rtol=1e-12, atol=1e-20)
    np.testing.assert_allclose(R, D.T @ rho @ D + r, rtol=1e-12)


def test_paper_lqr_is_stable_and_solves_riccati(plant_sys):
    res = paper_lqr(plant_sys, **PAPER_WEIGHTS)
    assert isinstance(res, LQRResult)
    assert res.closed_loop_poles.real.max() < 0
    # Residual relative to ||Q||: 1e-9 leaves room for the conditioning of the stiff
    # plant (entries 1e-4..1e4) while catching any wrong term of (33) (O(1)).
    assert res.riccati_residual / np.linalg.norm(res.Q) < 1e-9
    np.testing.assert_allclose(
        np.sort_complex(np.linalg.eigvals(plant_sys.A - plant_sys.B @ res.K)),
        res.closed_loop_poles, rtol=1e-9,
    )


def test_riccati_residual_is_the_compact_form_of_33(plant_sys):
    rng = np.random.default_rng(3)
    res = paper_lqr(plant_sys, **PAPER_WEIGHTS)
    A, B, Q, R, N = plant_sys.A, plant_sys.B, res.Q, res.R, res.N
    X = rng.standard_normal((4, 4))
    S = res.S + 1e-3 * np.abs(res.S).max() * (X + X.T)
    compact = A.T @ S + S @ A - (S @ B + N) @ np.linalg.inv(R) @ (B.T @ S + N.T) + Q
    # 1e-8 relative: the expanded and compact forms round differently.
    assert riccati_residual(A, B, Q, R, N, S) == pytest.approx(
        np.linalg.norm(compact), rel=1e-8
    )


def test_lqr_cost_is_x0_S_x0_and_minimal(plant_sys):
    res = paper_lqr(plant_sys, **PAPER_WEIGHTS)
    A, B, Q, R, N = plant_sys.A, plant_sys.B, res.Q, res.R, res.N

    def cost_matrix(K):
        # J(x0) = x0^T X x0 for u = -K x: closed-loop Lyapunov equation.
        Acl = A - B @ K
        W = Q - N @ K - K.T @ N.T + K.T @ R @ K
        return scipy.linalg.solve_continuous_lyapunov(Acl.T, -W)

    X = cost_matrix(res.K)
    # 1e-6 relative: Lyapunov solve of a stiff closed loop vs the ARE solution.
    np.testing.assert_allclose(X, res.S, rtol=1e-6, atol=1e-6 * np.abs(res.S).max())
    x0 = np.array([0.01, 0.001, 0.1, 0.2])
    rng = np.random.default_rng(7)
    for _ in range(5):
        K = res.K * (1 + 0.05 * rng.standard_normal(res.K.shape))
        if np.linalg.eigvals(A - B @ K).real.max() < 0:
            assert x0 @ cost_matrix(K) @ x0 > x0 @ X @ x0


def test_output_weights_errors_list_valid_names(plant_sys):
    with pytest.raises(SynthesisError, match="valid outputs are: body_accel"):
        output_weights(plant_sys, weights={"pitch": 1.0}, control_weight=1.0)
    with pytest.raises(SynthesisError, match=">= 0"):
        output_weights(plant_sys, weights={"body_accel": -1.0}, control_weight=1.0)
    with pytest.raises(SynthesisError, match="finite"):
        output_weights(plant_sys, weights={"body_accel": math.inf}, control_weight=1.0)
    with pytest.raises(SynthesisError, match="control_weight r must be > 0"):
        output_weights(plant_sys, weights={"body_accel": 1.0}, control_weight=0.0)


def test_lqr_rejects_unsolvable_problems(plant_sys):
    with pytest.raises(SynthesisError, match="not stabilisable"):
        lqr(_scalar(1.0, 0.0), Q=[[1.0]], R=[[1.0]])
    with pytest.raises(SynthesisError, match="not detectable"):
        lqr(_scalar(1.0, 1.0), Q=[[0.0]], R=[[1.0]])
    with pytest.raises(SynthesisError, match="positive definite"):
        lqr(plant_sys, Q=np.eye(4), R=[[0.0]])
    with pytest.raises(SynthesisError, match="positive semidefinite"):
        lqr(plant_sys, Q=np.eye(4), R=[[1.0]], N=np.ones((4, 1)) * 10.0)
    with pytest.raises(SynthesisError, match="shape"):
        lqr(plant_sys, Q=np.eye(3), R=[[1.0]])
