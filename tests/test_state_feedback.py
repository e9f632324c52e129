"""Tests of suspension_ocp.control.state_feedback: LQR state feedback and LQG controllers."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from suspension_ocp.control.base import cascade
from suspension_ocp.control.passive import ideal_force
from suspension_ocp.control.state_feedback import lqg, state_feedback
from suspension_ocp.exceptions import ControllerError
from suspension_ocp.models.quarter_car import QUARTER_CAR_OUTPUTS, quarter_car
from suspension_ocp.synthesis.kalman import (
    PAPER_SENSORS,
    discrete_kalman,
    kalman,
    road_velocity_intensity,
)
from suspension_ocp.synthesis.lqr import paper_lqr

T = 1e-3  # controller period (s), the simulator's default step
STATE_LABELS = ("suspension_deflection [m]", "tire_deflection [m]",
                "body_velocity [m/s]", "wheel_velocity [m/s]")


@pytest.fixture(scope="module")
def design():
    plant = quarter_car()
    sys = plant.linearize()
    res = paper_lqr(sys, q1=1e4, q2=1e5, q3=1.0, q4=10.0, r=1e-8)
    kf = discrete_kalman(sys, period=T, process_noise=road_velocity_intensity("C", 10.0))
    return plant, sys, res, kf


def _zoh(A, B, period):
    """Exact ZOH by the block exponential expm([[A, B], [0, 0]] T)."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = scipy.linalg.expm(M * period)
    return E[:n, :n], E[:n, n:]


def _state_index():
    return [QUARTER_CAR_OUTPUTS.index(s) for s in STATE_LABELS]


def test_step_reproduces_minus_K_x(design):
    plant, _, res, _ = design
    ctrl = state_feedback(plant, res.K, period=T)
    rng = np.random.default_rng(11)
    for _ in range(5):
        y = rng.standard_normal(len(QUARTER_CAR_OUTPUTS)) * 0.01
        xc_next, u, aux = ctrl(ctrl.x0, y)
        expected = -res.K @ y[_state_index()]
        # 1e-12 relative: one dot product of four terms.
        np.testing.assert_allclose(u, expected, rtol=1e-12)
        np.testing.assert_allclose(aux[0], expected, rtol=1e-12)
        assert aux[1] == 0.0  # no force limit: never saturated
    assert ctrl.command_names == ("force_demand [N]",)
    assert xc_next.size == 0


def test_force_limit_saturates_and_aux_keeps_demand(design):
    plant, _, res, _ = design
    ctrl = state_feedback(plant, res, period=T, force_limit=5e3)
    y = np.zeros(len(QUARTER_CAR_OUTPUTS))
    for sign in (1.0, -1.0):
        y[_state_index()[0]] = sign * 0.05  # 50 mm deflection: demand ~1.5e5 N >> 5 kN
        _, u, aux = ctrl(ctrl.x0, y)
        demand = -res.K[0, 0] * sign * 0.05
        assert abs(demand) > 5e3
        assert u[0] == pytest.approx(np.sign(demand) * 5e3, rel=1e-15)
        assert aux[0] == pytest.approx(demand, rel=1e-12)
        assert aux[1] == 1.0  # saturation flag


def test_state_feedback_closed_loop_is_stable_and_matches_own_loop(design):
    plant, sys, res, _ = design
    Ad, Bd = _zoh(sys.A, sys.B, T)
    phi = Ad - Bd @ res.K
    assert np.abs(np.linalg.eigvals(phi)).max() < 1.0
    ctrl = state_feedback(plant, res, period=T)
    x = np.array([0.01, 0.002, 0.05, -0.1])
    x_ref = x.copy()
    for _ in range(200):
        y = sys.C @ x  # state outputs have no feedthrough of u
        _, u, _ = ctrl(ctrl.x0, y)
        x = Ad @ x + Bd @ u
        x_ref = phi @ x_ref
    # 1e-9 relative to the initial state: 200 steps of a contracting linear map.
    np.testing.assert_allclose(x, x_ref, atol=1e-9 * 0.1)


def test_lqg_step_is_current_estimate_filter(design):
    plant, _, res, kf = design
    ctrl = lqg(plant, lqr_result=res, kalman_result=kf, period=T)
    rng = np.random.default_rng(5)
    xf_prev = rng.standard_normal(4) * 1e-3
    y = rng.standard_normal(len(QUARTER_CAR_OUTPUTS)) * 1e-2
    force = 2e3
    y[QUARTER_CAR_OUTPUTS.index("actuator_force [N]")] = force
    sens = [QUARTER_CAR_OUTPUTS.index(s) for s in
            ("suspension_deflection [m]", "body_accel [m/s^2]", "body_velocity [m/s]",
             "wheel_velocity [m/s]")]
    xc_next, u, aux = ctrl(xf_prev, y)
    # The measured actuator force is the filter's known input over the last period.
    xp = kf.Ad @ xf_prev + kf.Bd[:, 0] * force
    innovation = y[sens] - kf.C @ xp - kf.D[:, 0] * force
    xf = xp + kf.L @ innovation
    u_exp = -res.K @ xf
    # 1e-10 relative: a handful of matrix products.
    np.testing.assert_allclose(u, u_exp, rtol=1e-10)
    np.testing.assert_allclose(aux[2:], xf, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(xc_next, xf, rtol=1e-10, atol=1e-15)


def test_lqg_closed_loop_is_stable_with_separated_poles(design):
    _, sys, res, kf = design
    Ad, Bd = _zoh(sys.A, sys.B, T)
    C, L, K = kf.C, kf.L, res.K
    n = 4
    # Plant x, prediction xp; D u_{k-1} cancels in the innovation, so
    # xf = xp + L C (x - xp), u = -K xf, x+ = Ad x + Bd u, xp+ = Ad xf + Bd u.
    Xf = np.hstack([L @ C, np.eye(n) - L @ C])  # xf = Xf [x; xp]
    U = -K @ Xf
    big = np.vstack([np.hstack([Ad, np.zeros((n, n))]) + Bd @ U, Ad @ Xf + Bd @ U])
    eig = np.linalg.eigvals(big)
    assert np.abs(eig).max() < 1.0
    expected = np.r_[np.linalg.eigvals(Ad - Bd @ K), np.linalg.eigvals(Ad @ (np.eye(n) - L @ C))]
    # Separation principle; 1e-6 on eigenvalues of a 8x8 non-normal matrix.
    np.testing.assert_allclose(np.sort_complex(eig), np.sort_complex(expected),
                               rtol=1e-6, atol=1e-9)


def test_lqg_estimate_converges_on_noiseless_linear_trajectory(design):
    plant, sys, res, kf = design
    ctrl = lqg(plant, lqr_result=res, kalman_result=kf, period=T, sensors=PAPER_SENSORS)
    x = np.array([0.02, 0.003, 0.1, -0.2])
    xc = ctrl.x0.copy()
    u_prev = np.zeros(1)
    err0 = np.linalg.norm(x)
    for _ in range(400):
        # The simulator's timing: y_k = h(x_k, u_{k-1}); body_accel carries u_{k-1}.
        y = sys.C @ x + sys.D @ u_prev
        xc, u, aux = ctrl(xc, y)
        x_hat, x_k = aux[2:], x.copy()
        sol = scipy.integrate.solve_ivp(
            lambda t, z, u=u: sys.A @ z + sys.B @ u, (0.0, T), x, rtol=1e-11, atol=1e-14
        )
        x = sol.y[:, -1]
        u_prev = u
    # Estimator poles have |z| <= 0.95 per ms: after 0.4 s the error from the initial
    # mismatch is ~1e-9 of it; 1e-6 allows for the integrator tolerance.
    assert np.linalg.norm(x_hat - x_k) < 1e-6 * err0


def test_lqg_rejects_inconsistent_designs(design):
    plant, sys, res, kf = design
    with pytest.raises(ControllerError, match="period must equal"):
        lqg(plant, lqr_result=res, kalman_result=kf, period=2e-3)
    with pytest.raises(ControllerError, match="differ from the Kalman design sensors"):
        lqg(plant, lqr_result=res, kalman_result=kf, period=T, sensors=["body_accel"])
    cont = kalman(sys, process_noise=1e-3, sensor_bandwidth=500.0)
    with pytest.raises(ControllerError, match="DiscreteKalmanResult"):
        lqg(plant, lqr_result=res, kalman_result=cont, period=T)


def test_state_feedback_rejects_bad_input(design):
    plant, _, res, _ = design
    with pytest.raises(ControllerError, match="shape"):
        state_feedback(plant, np.ones((1, 3)), period=T)
    with pytest.raises(ControllerError, match="valid outputs are"):
        state_feedback(plant, np.ones((1, 4)), period=T,
                       state_outputs=("a", "b", "c", "d"))
    with pytest.raises(ControllerError, match="LQR's state order"):
        state_feedback(plant, res, period=T,
                       state_outputs=("tire_deflection", "suspension_deflection",
                                      "body_velocity", "wheel_velocity"))
    with pytest.raises(ControllerError, match="force_limit"):
        state_feedback(plant, res, period=T, force_limit=-1.0)


def test_lqg_in_the_simulator_matches_the_exact_discrete_loop(design):
    from suspension_ocp.road import flat_road
    from suspension_ocp.sim.simulate import simulate

    plant, sys, res, kf = design
    ctrl = lqg(plant, lqr_result=res, kalman_result=kf, period=T)
    flat = flat_road(0.5, T)
    x0 = np.array([0.02, 0.003, 0.1, -0.2])
    out = simulate(plant, cascade(ctrl, ideal_force(plant, period=T)), flat, dt=T, x0=x0)
    # Reference: exact ZOH plant, the same controller, the simulator's timing.
    Ad, Bd = _zoh(sys.A, sys.B, T)
    x, xc, u_prev = x0.copy(), ctrl.x0.copy(), np.zeros(1)
    forces, states = [], []
    for _ in range(len(out.time)):  # dt = period: one sample per controller step
        xc, u, _ = ctrl(xc, sys.C @ x + sys.D @ u_prev)
        forces.append(u[0])
        states.append(x)
        x, u_prev = Ad @ x + Bd @ u, u
    # RK4 at 1 ms on the 21 Hz wheel mode: local error ~(0.13)^5/120 per step; 1e-4 of
    # the peak covers 500 steps of it. A one-sample timing slip moves it by up to 23 % of the peak.
    forces = np.array(forces)
    np.testing.assert_allclose(out.signal("actuator_force"), forces,
                               atol=1e-4 * np.abs(forces).max())
    np.testing.assert_allclose(out.states, np.array(states), atol=1e-4 * np.abs(x0).max())
