"""The LQR's Riccati solution and gain as differentiable CasADi functions of the weights.

References: ``scipy.linalg.solve_continuous_are`` (with the cross term) on the
weights of :func:`~suspension_ocp.synthesis.lqr.output_weights`, central finite
differences of scipy's solutions, and the linearisation of the FPL built with an
LQG of other weights (``Controller.linearize()``).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from fpl_reference import PERIOD, WEIGHTS, FPLSetup

from suspension_ocp.control.fpl_linear import fpl_linear_family
from suspension_ocp.control.state_feedback import lqg
from suspension_ocp.exceptions import ControllerError, SynthesisError
from suspension_ocp.synthesis.kalman import discrete_kalman, road_velocity_intensity
from suspension_ocp.synthesis.lqr import PAPER_OUTPUTS, output_weights, paper_lqr
from suspension_ocp.synthesis.riccati_gradient import care_family, paper_lqr_family

P0 = np.array([WEIGHTS[k] for k in ("q1", "q2", "q3", "q4")])
FACTORS = [np.ones(4), np.array([100.0, 0.01, 3.0, 0.02]), np.array([0.01, 100.0, 0.01, 50.0])]


@pytest.fixture(scope="module")
def setup():
    return FPLSetup()


@pytest.fixture(scope="module")
def family(setup):
    return paper_lqr_family(setup.car, **WEIGHTS)


def _scipy(car, p):
    Q, R, N = output_weights(car, weights=dict(zip(PAPER_OUTPUTS, p, strict=True)),
                             control_weight=WEIGHTS["r"])
    S = sla.solve_continuous_are(car.A, car.B, Q, R, s=N)
    return S, np.linalg.solve(R, car.B.T @ S + N.T)


@pytest.mark.parametrize("factor", FACTORS)
def test_solution_and_gain_equal_scipys(setup, family, factor):
    p = P0 * factor  # Newton from the start's solution, weights up to 100 times away
    S, K = _scipy(setup.car, p)
    P = np.array(family.solution(p))
    np.testing.assert_allclose(P, P.T, rtol=0, atol=0)
    assert np.linalg.norm(P - S) <= 1e-9 * np.linalg.norm(S)
    assert np.linalg.norm(np.array(family.gain(p)) - K) <= 1e-9 * np.linalg.norm(K)


def test_gradient_matches_central_differences_of_scipy(setup, family):
    import casadi as ca

    p = P0 * np.array([2.0, 0.5, 1.5, 0.7])
    jac = ca.Function("j", [x := ca.MX.sym("p", 4)], [ca.jacobian(family.gain(x), x)])
    got = np.array(jac(p))
    for i in range(4):
        h = 1e-4 * p[i]
        up, dn = p.copy(), p.copy()
        up[i] += h
        dn[i] -= h
        ref = (_scipy(setup.car, up)[1] - _scipy(setup.car, dn)[1]).ravel() / (2 * h)
        np.testing.assert_allclose(got[:, i], ref, rtol=1e-5,
                                   atol=1e-6 * np.max(np.abs(ref)), err_msg=f"dK/dq{i + 1}")


def test_the_fpl_family_with_free_lqr_weights_matches_the_built_fpl(setup, family):
    kf = discrete_kalman(setup.car, period=PERIOD,
                         process_noise=road_velocity_intensity("C", 10.0))
    free = fpl_linear_family(setup.qc, lqg=setup.lqg, gains=setup.gains, period=PERIOD,
                             lqg_gain=family.gain)
    theta = setup.theta0 * np.array([0.5, 2.0, 1.5, 3.0, 0.5, 2.0, 1.2])
    p = P0 * np.array([5.0, 0.2, 2.0, 0.3])
    q1, q2, q3, q4 = p
    other = lqg(setup.qc, lqr_result=paper_lqr(setup.car, q1=q1, q2=q2, q3=q3, q4=q4,
                                               r=WEIGHTS["r"]),
                kalman_result=kf, period=PERIOD, force_limit=setup.limit)
    kept = setup.lqg
    setup.lqg = other
    try:
        ref = setup.controller(theta).linearize()
    finally:
        setup.lqg = kept
    got = [np.array(m) for m in free(np.concatenate([theta, p]))]
    for name, g, r in zip("ABCD", got, (ref.A, ref.B, ref.C, ref.D), strict=True):
        r = np.asarray(r)
        np.testing.assert_allclose(g, r, rtol=0, atol=1e-9 * np.max(np.abs(r)), err_msg=name)
    # at the start's weights it is the fixed-gain family
    for g, r in zip(free(np.concatenate([setup.theta0, P0])), setup.family(setup.theta0),
                    strict=True):
        np.testing.assert_allclose(np.array(g), np.array(r), rtol=0,
                                   atol=1e-9 * np.max(np.abs(np.array(r))))


def test_bad_inputs_are_refused(setup, family):
    with pytest.raises(SynthesisError, match="Q_terms must be"):
        care_family(setup.car.A, setup.car.B, Q_terms=[np.eye(4)], R_terms=[np.eye(1)],
                    N_terms=[np.zeros((4, 1))], p0=[1.0])
    with pytest.raises(ControllerError, match="lqg_gain must be"):
        fpl_linear_family(setup.qc, lqg=setup.lqg, gains=setup.gains, period=PERIOD,
                          lqg_gain=family.solution)
