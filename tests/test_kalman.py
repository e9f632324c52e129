"""Tests of suspension_ocp.synthesis.kalman: Kalman filters and the ISO 8608 road intensity."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.signal

from suspension_ocp.exceptions import RoadError, SynthesisError
from suspension_ocp.models.linear import LinearSystem
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.synthesis.kalman import (
    PAPER_SENSORS,
    discrete_kalman,
    kalman,
    road_velocity_intensity,
    van_loan,
)

G_C = 256e-6  # ISO 8608 class C geometric mean G_q(n0) (m^3)
N0 = 0.1  # 1/m


@pytest.fixture(scope="module")
def plant_sys() -> LinearSystem:
    return quarter_car().linearize()


def _first_order(a: float, g: float) -> LinearSystem:
    """dx = -a x + g dz_r, y = x: a scalar plant driven by the road velocity."""
    return LinearSystem(
        A=[[-a]], B=[[0.0]], E=[[0.0, g]], C=[[1.0]], D=[[0.0]], F=[[0.0, 0.0]],
        state_names=("x [m]",), input_names=("u [N]",),
        disturbance_names=("road_height [m]", "road_velocity [m/s]"),
        output_names=("position [m]",),
    )


def test_continuous_gain_matches_python_control_lqe(plant_sys):
    W = road_velocity_intensity("C", 10.0)
    res = kalman(plant_sys, process_noise=W, sensor_bandwidth=500.0)
    L, P, E = control.lqe(plant_sys.A, res.G, res.C, W, res.sensor_intensity)
    # 1e-6 relative: same CARE, different call path (python-control adds its own checks).
    np.testing.assert_allclose(res.L, L, rtol=1e-6, atol=1e-6 * np.abs(L).max())
    np.testing.assert_allclose(res.P, P, rtol=1e-6, atol=1e-6 * np.abs(P).max())
    np.testing.assert_allclose(res.estimator_poles, np.sort_complex(E), rtol=1e-6)
    assert res.estimator_poles.real.max() < 0


def test_sensor_intensity_from_bandwidth(plant_sys):
    sigma = {"suspension_deflection": 2e-4, "body_accel": 0.1,
             "body_velocity": 2e-3, "wheel_velocity": 3e-3}
    res = kalman(plant_sys, process_noise=1e-3, sensor_noise=sigma, sensor_bandwidth=250.0)
    # White noise of variance sigma^2 spread over 250 Hz one-sided: V = sigma^2 / (2 * 250).
    expected = np.array([sigma[s] for s in PAPER_SENSORS]) ** 2 / 500.0
    np.testing.assert_allclose(np.diag(res.sensor_intensity), expected, rtol=1e-14)


def test_discrete_gain_matches_python_control_dlqe(plant_sys):
    T = 1e-3
    W = road_velocity_intensity("C", 10.0)
    res = discrete_kalman(plant_sys, period=T, process_noise=W)
    dsys = control.c2d(control.ss(plant_sys.A, plant_sys.B, res.C, res.D), T, method="zoh")
    # 1e-10: both are the ZOH matrix exponential.
    np.testing.assert_allclose(res.Ad, dsys.A, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(res.Bd, dsys.B, rtol=1e-10, atol=1e-16)
    L, P, E = control.dlqe(dsys.A, np.eye(4), res.C, res.Qd, res.Rd)
    # python-control returns the predictor gain A P C^T (C P C^T + R)^-1.
    # 1e-6 relative: the same DARE through two call paths.
    np.testing.assert_allclose(res.L_predictor, L, rtol=1e-6, atol=1e-6 * np.abs(L).max())
    np.testing.assert_allclose(res.P, P, rtol=1e-6, atol=1e-6 * np.abs(P).max())
    assert np.abs(res.estimator_poles).max() < 1.0
    np.testing.assert_allclose(np.sort(np.abs(res.estimator_poles)), np.sort(np.abs(E)),
                               rtol=1e-6)


def test_van_loan_matches_quadrature(plant_sys):
    G = plant_sys.E[:, [1]]
    W, T = 5e-4, 2e-3
    Ad, Qd = van_loan(plant_sys.A, W * G @ G.T, T)

    def integrand(s):
        eA = scipy.linalg.expm(plant_sys.A * s)
        return eA @ (W * G @ G.T) @ eA.T

    Qq, _ = scipy.integrate.quad_vec(integrand, 0.0, T, epsabs=0.0, epsrel=1e-12)
    # 1e-9 relative: adaptive quadrature converged to 1e-12 of a smooth integrand.
    np.testing.assert_allclose(Qd, Qq, rtol=1e-9, atol=1e-9 * np.abs(Qq).max())
    np.testing.assert_allclose(Ad, scipy.linalg.expm(plant_sys.A * T), rtol=1e-12, atol=1e-14)


def test_scalar_continuous_closed_form():
    a, g, W, sigma, band = 3.0, 2.0, 0.5, 0.1, 100.0
    res = kalman(_first_order(a, g), sensors=["position"], process_noise=W,
                 sensor_noise={"position": sigma}, sensor_bandwidth=band)
    V = sigma**2 / (2 * band)
    # -2 a P - P^2 / V + g^2 W = 0, positive root.
    P = V * (-a + math.sqrt(a**2 + g**2 * W / V))
    assert res.P[0, 0] == pytest.approx(P, rel=1e-10)  # scalar quadratic in double precision
    assert res.L[0, 0] == pytest.approx(P / V, rel=1e-10)
    assert res.estimator_poles[0].real == pytest.approx(-math.sqrt(a**2 + g**2 * W / V))


def test_scalar_discrete_closed_form():
    a, g, W, sigma, T = 3.0, 2.0, 0.5, 0.1, 0.01
    res = discrete_kalman(_first_order(a, g), period=T, sensors=["position"],
                          process_noise=W, sensor_noise={"position": sigma})
    ad = math.exp(-a * T)
    qd = g**2 * W * (1 - math.exp(-2 * a * T)) / (2 * a)
    R = sigma**2
    # P = ad^2 P R / (P + R) + qd  <=>  P^2 + (R (1 - ad^2) - qd) P - qd R = 0.
    b = R * (1 - ad**2) - qd
    P = 0.5 * (-b + math.sqrt(b**2 + 4 * qd * R))
    # 1e-10 relative: closed forms in double precision.
    assert res.Qd[0, 0] == pytest.approx(qd, rel=1e-10)
    assert res.P[0, 0] == pytest.approx(P, rel=1e-10)
    assert res.L[0, 0] == pytest.approx(P / (P + R), rel=1e-10)
    assert res.P_filtered[0, 0] == pytest.approx(P * R / (P + R), rel=1e-10)


def test_road_intensity_lyapunov_variance_equals_iso_integral():
    v, n_c = 10.0, 0.011  # speed (m/s); cut-off spatial frequency (1/m) of the filter
    W = road_velocity_intensity(G_C, v)
    a = 2 * math.pi * n_c * v
    # First-order filtered road dq = -a q + dz_r, with dz_r of intensity W.
    X = scipy.linalg.solve_continuous_lyapunov(np.array([[-a]]), np.array([[-W]]))
    # Its spatial PSD is the ISO one with the filter's roll-off below n_c:
    # G_q(n0) n0^2 / (n^2 + n_c^2); integral over n in [0, inf) = pi G_q n0^2 / (2 n_c).
    iso = math.pi * G_C * N0**2 / (2 * n_c)
    assert X[0, 0] == pytest.approx(iso, rel=1e-10)  # exact identity, rounding only

    # A band 0.5..5 1/m (first-order edges at both ends): Lyapunov of the 2-state
    # filter vs the ISO spectrum integrated with the filter weights by quadrature.
    n_a, n_b = 0.5, 5.0
    wa, wb = 2 * math.pi * n_a * v, 2 * math.pi * n_b * v
    A = np.array([[-wa, 0.0], [wb, -wb]])  # q_a high-passed by (s + wa), then low-passed
    Xb = scipy.linalg.solve_continuous_lyapunov(A, -np.diag([W, 0.0]))

    def weighted_iso(n):
        om = 2 * math.pi * v * n
        return G_C * (n / N0) ** -2 * om**2 / (om**2 + wa**2) * wb**2 / (om**2 + wb**2)

    band, _ = scipy.integrate.quad(weighted_iso, 0.0, np.inf, epsrel=1e-12, limit=200)
    # 1e-8: quadrature of a smooth rational integrand on [0, inf).
    assert Xb[1, 1] == pytest.approx(band, rel=1e-8)


def test_road_intensity_reproduces_iso_psd_by_welch():
    rng = np.random.default_rng(2024)
    v, dt, n = 10.0, 1e-3, 2**19
    W = road_velocity_intensity("C", v)
    # Sampled white noise of intensity W has variance W / dt.
    dz = rng.standard_normal(n) * math.sqrt(W / dt)
    z = np.cumsum(dz) * dt
    f, pzz = scipy.signal.welch(z, fs=1 / dt, nperseg=8192, detrend="linear")
    band = (f > 2.0) & (f < 40.0)
    iso = G_C * (f[band] / v / N0) ** -2 / v  # temporal one-sided PSD of ISO 8608
    ratio = pzz[band] / iso
    # Band mean of ~127 averaged segments x 310 bins: its seed-to-seed spread is
    # 0.7 % (measured over 20 seeds); 4 % is ~5 sigma. The rectangle-rule integrator
    # is within 0.5 % of 1/(2 pi f)^2 below 40 Hz. A factor-2 convention error fails.
    assert np.mean(ratio) == pytest.approx(1.0, abs=0.04)


def test_road_intensity_conventions():
    one = road_velocity_intensity(G_C, 10.0, one_sided=True)
    # One-sided PSD of dz_r: (2 pi n0)^2 G_q(n0) v; two-sided W is half.
    assert one == pytest.approx((2 * math.pi * N0) ** 2 * G_C * 10.0, rel=1e-14)
    assert road_velocity_intensity("c", 10.0) == pytest.approx(0.5 * one, rel=1e-14)
    with pytest.raises(RoadError, match="ISO 8608 class A, B"):
        road_velocity_intensity("Z", 10.0)
    with pytest.raises(SynthesisError, match="speed"):
        road_velocity_intensity(G_C, 0.0)


def test_kalman_errors(plant_sys):
    with pytest.raises(SynthesisError, match="valid outputs are"):
        kalman(plant_sys, sensors=["gps"], process_noise=1e-3, sensor_bandwidth=100.0)
    with pytest.raises(SynthesisError, match="depend on the road directly"):
        discrete_kalman(plant_sys, period=1e-3, sensors=["dynamic_tire_load"],
                        process_noise=1e-3, sensor_noise={"dynamic_tire_load": 10.0})
    with pytest.raises(SynthesisError, match="no default"):
        kalman(plant_sys, sensors=["actuator_force", "body_accel"], process_noise=1e-3,
               sensor_bandwidth=100.0)
    with pytest.raises(SynthesisError, match="sensor_bandwidth"):
        kalman(plant_sys, process_noise=1e-3, sensor_bandwidth=0.0)
    with pytest.raises(SynthesisError, match="not among the sensors"):
        kalman(plant_sys, sensors=["body_accel"], process_noise=1e-3,
               sensor_noise={"wheel_velocity": 1e-3}, sensor_bandwidth=100.0)
    unstable = LinearSystem(
        A=[[1.0, 0.0], [0.0, -1.0]], B=[[1.0], [1.0]], E=[[0.0, 1.0], [0.0, 1.0]],
        C=[[0.0, 1.0]], D=[[0.0]], F=[[0.0, 0.0]],
        state_names=("a", "b"), input_names=("u",),
        disturbance_names=("road_height [m]", "road_velocity [m/s]"), output_names=("yb",),
    )
    with pytest.raises(SynthesisError, match="not observable"):
        kalman(unstable, sensors=["yb"], process_noise=1.0, sensor_noise={"yb": 1.0},
               sensor_bandwidth=10.0)
