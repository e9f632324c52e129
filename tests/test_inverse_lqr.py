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


def _valid(res) -> bool:
    """A valid LQR cost: R > 0, Q >= 0 and the joint weight >= 0, paper weights >= 0."""
    joint = np.block([[res.Q, res.N], [res.N.T, res.R]])
    tol = 1e-9 * np.abs(joint).max()
    return (res.R[0, 0] > 0 and np.linalg.eigvalsh(res.Q).min() >= -tol
            and np.linalg.eigvalsh(joint).min() >= -tol
            and all(v >= 0 for v in res.weights.values()))


def test_inverse_lqr_never_reports_invalid_weights_or_a_false_exact(sys):
    """Gains from many sources: H2 optima (truck and the issue's car), random, LQR."""
    from synthesis_reference import passenger_car

    from suspension_ocp.models.quarter_car import quarter_car
    from suspension_ocp.synthesis.h2 import RMSBounds, h2_state_feedback

    cases = []
    for v in (None, passenger_car()):
        s = sys if v is None else quarter_car(v).linearize()
        b = None if v is None else RMSBounds.paper(v)
        cases.append((s, h2_state_feedback(s, roughness="C", speed=10.0, bounds=b).K))
    rng = np.random.default_rng(5)
    base = scipy_lqr(sys, *paper_QRN(sys, np.array([1e5, 1e4, 1.0, 10.0]), 1e-9))
    cases += [(sys, base * (1 + 0.3 * rng.standard_normal(base.shape))) for _ in range(2)]
    structures = [("paper", "full", "state"), ("paper", "full"), ("paper",), ("state",)]
    for (s, K), kinds in zip(cases, structures, strict=True):
        assert np.max(np.linalg.eigvals(s.A - s.B @ K).real) < 0
        for structure in kinds:
            res = inverse_lqr(s, K, structure=structure)
            assert _valid(res), (structure, res.weights)
            # exact is decided on the weights returned: their LQR gain (scipy) is K
            K_back = scipy_lqr(s, res.Q, res.R, res.N)
            err = np.linalg.norm(K_back - K) / np.linalg.norm(K)
            if res.exact:
                assert err <= 1e-6 * (1 + 1e-3)
            else:
                assert err > 1e-6 * (1 - 1e-3)
            assert res.gain_error == pytest.approx(err, rel=1e-5, abs=1e-12)
            if not res.exact:
                assert "NOT LQR-optimal" in res.summary()


def test_inverse_lqr_state_structure_round_trip(sys):
    rng = np.random.default_rng(1)
    M = rng.standard_normal((4, 2))
    Tsc = np.diag([1 / 0.005, 1 / 0.014, 1 / 0.3, 1 / 0.24])
    Q, R = Tsc @ (M @ M.T) @ Tsc * 1e3, np.array([[1e-8]])
    K = scipy_lqr(sys, Q, R, np.zeros((4, 1)))
    res = inverse_lqr(sys, K, structure="state")
    assert res.exact and res.exists
    assert np.all(res.N == 0)
    np.testing.assert_allclose(scipy_lqr(sys, res.Q, res.R, res.N), K, rtol=1e-6,
                               atol=1e-9 * np.abs(K).max())


def test_a_gain_breaking_the_return_difference_inequality_is_not_lqr(sys):
    """Kalman: every LQR gain without cross term has |1 + L(jw)| >= 1 for all w."""
    from suspension_ocp.synthesis.h2 import h2_state_feedback

    K = h2_state_feedback(sys, roughness="C", speed=10.0).K  # fragile: Ms ~ 6
    w = np.logspace(-1, 4, 4000)

    def return_difference(gain):
        n = sys.n_states
        X = np.linalg.solve(1j * w[:, None, None] * np.eye(n)[None] - sys.A[None],
                            np.broadcast_to(sys.B, (w.size, n, 1)))[:, :, 0]
        return np.abs(1 + X @ np.ravel(gain))

    assert return_difference(K).min() < 0.5
    res = inverse_lqr(sys, K, structure="state")
    assert not res.exact and not res.exists
    assert _valid(res)
    # the nearest LQR gain is an LQR gain: it satisfies the inequality K violates
    assert return_difference(res.K_lqr).min() >= 1 - 1e-9
    assert res.gain_error == pytest.approx(np.linalg.norm(res.K_lqr - K) / np.linalg.norm(K),
                                           rel=1e-9)
    assert res.gain_error > 1e-3
