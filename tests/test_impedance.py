"""Tests of suspension_ocp.control.impedance: the impedance model (35)-(38)."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.linalg

from suspension_ocp.control.impedance import (
    ImpedanceParams,
    impedance,
    impedance_filter,
    impedance_magnitude,
    impedance_transfer,
    passive_body_mode_hz,
    select_impedance,
)
from suspension_ocp.exceptions import ParameterError
from suspension_ocp.models.quarter_car import QUARTER_CAR_OUTPUTS, quarter_car
from suspension_ocp.params import VehicleParams


def _params(m: float, zeta: float, omega_n: float) -> ImpedanceParams:
    k = m * omega_n**2
    return ImpedanceParams(target_mass=m, target_damping=2 * zeta * math.sqrt(k * m),
                           target_stiffness=k)


def _analytic_step(t: np.ndarray, f0: float, p: ImpedanceParams) -> np.ndarray:
    """Step response of m z'' + c z' + k z = f0 from rest (closed forms)."""
    wn, z = math.sqrt(p.k_d / p.m_d), p.c_d / (2 * math.sqrt(p.k_d * p.m_d))
    if z < 1:
        wd = wn * math.sqrt(1 - z**2)
        shape = np.exp(-z * wn * t) * (np.cos(wd * t) + z / math.sqrt(1 - z**2) * np.sin(wd * t))
    elif z == 1:
        shape = (1 + wn * t) * np.exp(-wn * t)
    else:
        s1 = -z * wn + wn * math.sqrt(z**2 - 1)
        s2 = -z * wn - wn * math.sqrt(z**2 - 1)
        shape = (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s2 - s1)
    return f0 / p.k_d * (1 - shape)


def _linear_maps(filt) -> tuple[np.ndarray, np.ndarray]:
    """Ad, Bd read from the CasADi filter by unit inputs (it is linear)."""
    Ad = np.column_stack([np.array(filt(e, 0.0)[0]).ravel() for e in np.eye(2)])
    Bd = np.array(filt(np.zeros(2), 1.0)[0]).ravel()
    return Ad, Bd


@pytest.mark.parametrize("zeta", [0.3, 1.0, 2.5])
def test_filter_step_matches_analytic_response(zeta):
    p = _params(m=2.0e4, zeta=zeta, omega_n=6.0)
    T, f0, n = 1e-3, 1.5e4, 3000
    filt = impedance_filter(p, period=T)
    x = np.zeros(2)
    z = np.empty(n)
    for k in range(n):
        x_next, z_k = filt(x, f0)
        z[k] = float(z_k)
        x = np.array(x_next).ravel()
    ref = _analytic_step(np.arange(n) * T, f0, p)
    # ZOH is exact for a held (step) input: agreement to rounding, 1e-9 of the final value.
    np.testing.assert_allclose(z, ref, rtol=0, atol=1e-9 * f0 / p.k_d)


def test_magnitude_of_38_matches_numpy_polynomial():
    p = _params(m=1.0e4, zeta=0.8, omega_n=3.0)
    omega = np.logspace(-2, 3, 200)
    s = 1j * omega
    H = (p.m_d * s**2 + p.c_d * s + p.k_d) / s**2  # (37)
    # 1e-12 relative: two evaluations of the same rational function.
    np.testing.assert_allclose(impedance_magnitude(omega, p), np.abs(H), rtol=1e-12)
    assert impedance_magnitude(0.0, p) == np.inf  # (38) at omega = 0, as the paper notes


def test_transfer_is_inverse_of_s2_H():
    p = _params(m=1.0e4, zeta=0.6, omega_n=2.0)
    num, den = impedance_transfer(p)
    sys = control.tf(num, den)
    omega = np.logspace(-1, 2, 50)
    G = np.array([sys(1j * w) for w in omega])
    # Z/F = 1 / (s^2 H(s)), (36)-(37): |G| omega^2 |H| = 1; 1e-12 relative.
    np.testing.assert_allclose(np.abs(G) * omega**2 * impedance_magnitude(omega, p), 1.0,
                               rtol=1e-12)
    assert control.dcgain(sys) == pytest.approx(1 / p.k_d, rel=1e-12)


def test_filter_dc_gain_is_inverse_stiffness():
    p = _params(m=5.0e4, zeta=1.0, omega_n=3.2)
    for T in (1e-3, 1e-2):
        Ad, Bd = _linear_maps(impedance_filter(p, period=T))
        # Steady state of x+ = Ad x + Bd F with z = x[0]; 1e-9 relative covers the
        # conditioning of I - Ad (eigenvalues within 3e-2 of 1).
        x_ss = np.linalg.solve(np.eye(2) - Ad, Bd)
        assert x_ss[0] == pytest.approx(1 / p.k_d, rel=1e-9)
        assert x_ss[1] == pytest.approx(0.0, abs=1e-12 / p.k_d)
        # and Ad is the exact exponential of the continuous model
        A = np.array([[0, 1], [-p.k_d / p.m_d, -p.c_d / p.m_d]])
        np.testing.assert_allclose(Ad, scipy.linalg.expm(A * T), rtol=1e-12, atol=1e-14)


def test_select_impedance_follows_the_rules():
    f_b, load, z_max = 2.52, 5.9e4, 0.055
    p, text = select_impedance(body_mode_hz=f_b, peak_dynamic_load=load, max_correction=z_max)
    assert p.natural_frequency == pytest.approx(0.2 * 2 * math.pi * f_b, rel=1e-12)
    assert p.damping_ratio == pytest.approx(1.0, rel=1e-12)
    assert load / p.k_d == pytest.approx(z_max, rel=1e-12)  # static correction at the limit
    assert "k_d" in text and "m_d" in text and "c_d" in text
    # zeta >= 1/sqrt(2): |Z/F (j omega)| never exceeds the DC gain 1/k_d.
    omega = np.logspace(-2, 3, 400)
    num, den = impedance_transfer(p)
    mag = np.abs(num[0] / np.polyval(den, 1j * omega))
    assert mag.max() <= 1 / p.k_d * (1 + 1e-12)
    # zeta = 1: the peak-load step never overshoots max_correction.
    t = np.linspace(0, 10 / p.natural_frequency, 2000)
    assert _analytic_step(t, load, p).max() <= z_max * (1 + 1e-12)
    # at the body mode the filter passes ~ratio^2 of its DC gain
    wb = 2 * math.pi * f_b
    gain_b = abs(1 / np.polyval(den, 1j * wb)) * p.k_d
    assert gain_b < 0.2**2 * 1.05  # 5 %: the damping term lowers it slightly further


def test_select_impedance_rejects_out_of_rule_choices():
    base = {"body_mode_hz": 2.5, "peak_dynamic_load": 1e4, "max_correction": 0.05}
    with pytest.raises(ParameterError, match=r"frequency_ratio .* \(0, 0.5\]"):
        select_impedance(**base, frequency_ratio=0.8)
    with pytest.raises(ParameterError, match="max_correction"):
        select_impedance(body_mode_hz=2.5, peak_dynamic_load=1e4, max_correction=-0.1)
    with pytest.raises(ParameterError, match="band_hz"):
        select_impedance(**base, band_hz=(5.0, 1.0))


@pytest.mark.parametrize("band", [(1.0, 12.0), (2.5, 21.0), (0.3, 3.0)])
def test_select_impedance_maximises_h_over_the_band(band):
    """(37)-(38): no (m_d, c_d) with the same k_d and no pole slower than omega_min has a
    larger smallest |H(j omega)| over the band. Reference: |m (j w)^2 + c j w + k| / w^2
    evaluated here on a dense grid of natural frequencies and damping ratios."""
    f_b, load, z_max, ratio = 1.1, 4.3e3, 0.05, 0.2
    p, _ = select_impedance(body_mode_hz=f_b, peak_dynamic_load=load, max_correction=z_max,
                            frequency_ratio=ratio, band_hz=band)
    w = 2 * math.pi * np.geomspace(band[0], band[1], 200)
    k, w_min = load / z_max, ratio * 2 * math.pi * f_b

    def h_min(m, c):
        return np.min(np.abs(m * (1j * w) ** 2 + c * 1j * w + k) / w**2)

    best = h_min(p.m_d, p.c_d)
    wn, zeta = np.meshgrid(w_min * np.geomspace(1.0, 10.0, 120), np.geomspace(0.05, 5.0, 120))
    slowest = np.where(zeta > 1, wn * (zeta - np.sqrt(np.maximum(zeta**2 - 1, 0))), wn)
    feasible = slowest >= w_min * (1 - 1e-12)
    m, c = k / wn**2, 2 * zeta * np.sqrt(k * (k / wn**2))
    others = [h_min(mi, ci) for mi, ci, ok in zip(m.ravel(), c.ravel(), feasible.ravel()) if ok]
    assert len(others) > 1000
    assert best >= max(others) * (1 - 1e-12)
    # and the maximiser is the closed form: both poles at omega_min
    assert p.natural_frequency == pytest.approx(w_min, rel=1e-12)
    assert p.damping_ratio == pytest.approx(1.0, rel=1e-12)


def test_params_validation():
    with pytest.raises(ParameterError, match="target_mass must be > 0 kg"):
        ImpedanceParams(target_mass=-1.0, target_damping=1.0, target_stiffness=1.0)
    with pytest.raises(ParameterError, match="unknown impedance parameter"):
        ImpedanceParams.from_dict({"mass": 1.0})
    d = ImpedanceParams.default()
    assert d.damping_ratio == pytest.approx(1.0, rel=1e-12)


def test_controller_feeds_dynamic_tire_load_through_the_filter():
    plant = quarter_car()
    p = _params(m=3.0e4, zeta=0.9, omega_n=4.0)
    T = 1e-3
    ctrl = impedance(plant, p, period=T)
    filt = impedance_filter(p, period=T)
    assert ctrl.command_names == ("z_sd [m]",)
    rng = np.random.default_rng(9)
    i_dl = QUARTER_CAR_OUTPUTS.index("dynamic_tire_load [N]")
    xc = ctrl.x0
    xf = np.zeros(2)
    for _ in range(50):
        y = rng.standard_normal(len(QUARTER_CAR_OUTPUTS))
        y[i_dl] *= 1e4
        xc, u, aux = ctrl(xc, y)
        xf_next, z = filt(xf, y[i_dl])
        # 1e-12 relative: the controller wraps the same filter.
        assert u[0] == pytest.approx(float(z), rel=1e-12, abs=1e-18)
        assert aux[0] == y[i_dl]
        xf = np.array(xf_next).ravel()
    np.testing.assert_allclose(xc, xf, rtol=1e-12, atol=1e-18)


def test_passive_body_mode_near_undamped_natural_frequency():
    v = VehicleParams.paper()
    M = np.diag([v.sprung_mass, v.unsprung_mass])
    ks, kt = v.suspension_stiffness, v.tire_stiffness
    K = np.array([[ks, -ks], [-ks, ks + kt]])
    w2 = scipy.linalg.eigh(K, M, eigvals_only=True)
    f_undamped = math.sqrt(w2.min()) / (2 * math.pi)
    # The damped pole modulus differs from the undamped frequency by the light
    # damping (zeta ~ 2.5 %) and the modal coupling of c_t: 1 % covers it.
    assert passive_body_mode_hz(v) == pytest.approx(f_undamped, rel=0.01)
