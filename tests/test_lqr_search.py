"""The paper-style LQR baseline search, checked with independent tools."""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg as sla

from suspension_ocp.exceptions import InfeasibleDesignError
from suspension_ocp.synthesis.tuning import paper_rms_bounds, search_lqr_weights


@pytest.fixture(scope="module")
def search(plant):
    return search_lqr_weights(plant.linearize(), roughness="C", speed=10.0)


def test_gain_is_the_lqr_of_the_reported_weights(plant, search):
    sys = plant.linearize()
    w = search.weights
    idx = [sys.output_index(n) for n in ("suspension_deflection", "tire_deflection",
                                         "body_accel", "wheel_velocity")]
    C, D = sys.C[idx], sys.D[idx]
    rho = np.diag([w["q1"], w["q2"], w["q3"], w["q4"]])
    Q, N, R = C.T @ rho @ C, C.T @ rho @ D, D.T @ rho @ D + w["r"]
    K, _, _ = control.lqr(sys.A, sys.B, Q, R, N)
    np.testing.assert_allclose(search.K, K, rtol=1e-6)


def test_bounds_hold_by_an_independent_lyapunov_evaluation(plant, search, vehicle):
    sys = plant.linearize()
    acl = sys.A - sys.B @ search.K
    e = sys.E[:, 1:2]
    s0 = (2 * np.pi * 0.1) ** 2 * 256e-6 * 10.0  # one-sided PSD of dz_r, ISO 8608 class C
    P = sla.solve_continuous_lyapunov(acl, -e @ e.T * s0 / 2)
    i_defl = sys.output_index("suspension_deflection")
    defl = np.sqrt(sys.C[i_defl] @ P @ sys.C[i_defl])
    force = np.sqrt((search.K @ P @ search.K.T).item())
    bounds = paper_rms_bounds(vehicle)
    assert defl <= bounds["suspension_deflection"]
    assert force <= bounds["actuator_force"]
    assert defl == pytest.approx(search.rms["suspension_deflection"], rel=1e-9)
    # All three indicators improve on passive: the paper's goal.
    for k in ("body_accel", "suspension_deflection", "dynamic_tire_load"):
        assert search.rms[k] < search.passive_rms[k]


def test_margins_meet_the_floor_by_python_control(plant, search):
    sys = plant.linearize()
    loop = control.ss(sys.A, sys.B, search.K, 0)
    gm, pm, *_ = control.stability_margins(loop)
    assert pm >= 45.0
    assert gm == np.inf or 20 * np.log10(gm) >= 6.0
    # delay margin from the crossover: PM / w_c
    omega = np.logspace(-2, 4, 20000)
    mag = np.abs(control.frequency_response(loop, omega).frdata[0, 0])
    wc = omega[np.argmin(np.abs(mag - 1.0))]
    assert np.deg2rad(pm) / wc >= 5e-3 * 0.99  # 1 %: grid resolution of w_c


def test_impossible_margin_floor_raises(plant):
    with pytest.raises(InfeasibleDesignError, match="relax a margin"):
        search_lqr_weights(plant.linearize(), min_delay_margin_s=10.0,
                           log10_q1=(4,), log10_q2=(4,), q4_values=(0.0,), r_values=(1e-8,))


def test_controller_rms_of_a_sampled_lqr_matches_the_continuous_lyapunov(plant, search):
    """At 0.2 ms sampling the discrete loop approaches the continuous one."""
    from suspension_ocp.control.state_feedback import state_feedback
    from suspension_ocp.synthesis.tuning import closed_loop_rms, controller_rms

    sys = plant.linearize()
    ctrl = state_feedback(plant, search.K, period=2e-4)
    got = controller_rms(sys, ctrl.linearize(), roughness="C", speed=10.0)
    want = closed_loop_rms(sys, search.K, roughness="C", speed=10.0)
    # One-sample delay of 0.2 ms against a 18 rad/s crossover: ~0.4 % phase; 2 % allows it.
    for k in want:
        assert got[k] == pytest.approx(want[k], rel=0.02), k
