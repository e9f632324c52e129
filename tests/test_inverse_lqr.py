"""Tests of synthesis/inverse_lqr.py: weights for which a gain is LQR-optimal.

References: scipy's Riccati solver on weights assembled from the plant's rows
(tests/synthesis_reference.py); never the module's own output.
"""

from __future__ import annotations

import numpy as np
import pytest
from synthesis_reference import paper_QRN, scipy_lqr

from suspension_ocp.exceptions import SuspensionOCPError, SynthesisError
from suspension_ocp.synthesis.inverse_lqr import inverse_lqr


@pytest.fixture(scope="module")
def sys(plant):
    return plant.linearize()


def test_inverse_lqr_paper_round_trip(sys):
    q, r = np.array([1e5, 1e4, 1.0, 10.0]), 1e-9
    K = scipy_lqr(sys, *paper_QRN(sys, q, r))
    res = inverse_lqr(sys, K, structure="paper")
    assert res.exact
    w = res.weights
    q_back = np.array([w["q1"], w["q2"], w["q3"], w["q4"]])
    K_back = scipy_lqr(sys, *paper_QRN(sys, q_back, w["r"]))
    # the round trip reproduces K to 1e-6 relative (the brief's requirement)
    assert np.linalg.norm(K_back - K) / np.linalg.norm(K) <= 1e-6
    # 14 linear equations in 14 unknowns (P, q1..q4; R fixed): the weights are the
    # generating ones up to the common scale
    np.testing.assert_allclose(np.append(q_back, w["r"]) / w["r"] * r, np.append(q, r),
                               rtol=1e-6)


def test_inverse_lqr_full_round_trip(sys):
    rng = np.random.default_rng(7)
    M = rng.standard_normal((4, 4))
    Tsc = np.diag([1 / 0.005, 1 / 0.014, 1 / 0.3, 1 / 0.24])  # physical state scales
    Q = Tsc @ (M @ M.T) @ Tsc * 1e3
    R = np.array([[1e-8]])
    K = scipy_lqr(sys, Q, R, np.zeros((4, 1)))
    res = inverse_lqr(sys, K, structure="full")
    assert res.exact
    K_back = scipy_lqr(sys, res.Q, res.R, res.N)
    assert np.linalg.norm(K_back - K) / np.linalg.norm(K) <= 1e-6
    joint = np.block([[res.Q, res.N], [res.N.T, res.R]])
    # a valid cost: joint weight PSD up to rounding relative to its size
    assert np.linalg.eigvalsh(joint).min() >= -1e-9 * np.abs(joint).max()


def test_inverse_lqr_without_exact_inverse_returns_closest_lqr(sys):
    # a gain from a Riccati design with a NEGATIVE tire-deflection weight: in the
    # paper structure the unique weights reproducing it have q2 < 0, so no
    # admissible (rho >= 0) weights do
    Q, R, N = paper_QRN(sys, np.array([1e5, 0.0, 1.0, 10.0]), 1e-9)
    Q = Q - 1e4 * np.outer([0, 1, 0, 0], [0, 1, 0, 0])
    K = scipy_lqr(sys, Q, R, N)
    res = inverse_lqr(sys, K, structure="paper")
    assert not res.exact
    assert res.residual > 1e-3
    assert all(v >= 0 for v in res.weights.values())
    w = res.weights
    K_lqr = scipy_lqr(sys, *paper_QRN(sys, [w["q1"], w["q2"], w["q3"], w["q4"]], w["r"]))
    np.testing.assert_allclose(res.K_lqr, K_lqr, rtol=1e-8)  # K_lqr is their LQR gain
    assert res.gain_error == pytest.approx(np.linalg.norm(K_lqr - K) / np.linalg.norm(K),
                                           rel=1e-6)
    # the closest LQR gain is close: much closer than the passive K = 0
    assert res.gain_error < 0.1


def test_inverse_lqr_rejects_destabilising_gain(sys):
    with pytest.raises(SynthesisError, match="stabilise"):
        inverse_lqr(sys, np.array([[0.0, 0.0, -1e6, 0.0]]))
    with pytest.raises(SuspensionOCPError, match="structure"):
        inverse_lqr(sys, np.zeros((1, 4)), structure="diagonal")
