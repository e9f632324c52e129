"""Booton's equivalent gains, Gauss-Hermite expectations and the fixed point.

References from outside the code under test:

* closed forms of Booton's gain for Gaussian inputs (Gelb & Vander Velde 1968,
  table of random-input describing functions): ``u = e^3`` gives ``3 sigma^2``;
  the unit saturation gives ``erf(1 / (sqrt(2) sigma))``;
* two-dimensional expectations and equivalent gains under a correlated Gaussian
  by ``scipy.integrate.dblquad`` of the density;
* Stein's lemma: for a smooth ``f`` the gain is ``E[grad f]``, computed by dblquad;
* the band-limited variance of a first-order lag ``dx = -a x + w`` under a flat PSD
  ``S0`` between ``f_lo`` and ``f_hi``: ``S0 / (2 pi a) [atan(2 pi f / a)]``;
* a scalar fixed point with a known value, ``x = cos x`` (0.7390851332151607).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, special, stats

from suspension_ocp.exceptions import SynthesisError
from suspension_ocp.models.linear import LinearSystem
from suspension_ocp.synthesis.statistical_linearization import (
    band_limited_state_covariance,
    equivalent_gain,
    equivalent_gain_fixed_point,
    gauss_hermite_expectation,
)

S2 = np.array([[0.8, 0.3], [0.3, 0.5]])  # a correlated 2-D covariance


@pytest.mark.parametrize("sigma", [0.3, 1.0, 2.5])
def test_the_cubic_s_gain_is_three_sigma_squared(sigma):
    # the rule is exact for e^4 from 3 points on
    n = equivalent_gain(lambda X: X[:, 0] ** 3, [[sigma ** 2]], n_points=5)
    assert n[0] == pytest.approx(3 * sigma ** 2, rel=1e-12)


@pytest.mark.parametrize("sigma", [0.4, 1.0, 3.0])
def test_the_unit_saturation_s_gain_is_erf(sigma):
    # kinked at |e| = 1: the rule converges slowly and not monotonically (measured at
    # 200 points: -0.007 %, +0.28 %, +0.39 % at sigma = 0.4, 1, 3; 0.2-0.8 % at 40)
    n = equivalent_gain(lambda X: np.clip(X[:, 0], -1.0, 1.0), [[sigma ** 2]], n_points=200)
    assert n[0] == pytest.approx(special.erf(1.0 / (math.sqrt(2.0) * sigma)), rel=5e-3)


_P2 = np.linalg.inv(S2)
_NORM = 1.0 / (2 * math.pi * math.sqrt(np.linalg.det(S2)))


def _pdf(x, y):
    # the bivariate normal density written out (scipy.stats' per-point call is slow)
    return _NORM * math.exp(-0.5 * (_P2[0, 0] * x * x + 2 * _P2[0, 1] * x * y
                                    + _P2[1, 1] * y * y))


def test_the_written_out_density_is_scipy_s():
    ref = stats.multivariate_normal(mean=[0.0, 0.0], cov=S2)
    for x, y in ((0.0, 0.0), (0.7, -1.2), (-2.0, 0.4)):
        assert _pdf(x, y) == pytest.approx(ref.pdf([x, y]), rel=1e-12)


def _dblquad(g):
    val, _ = integrate.dblquad(lambda y, x: g(x, y) * _pdf(x, y), -8, 8, -8, 8,
                               epsabs=1e-11, epsrel=1e-10)
    return val


def test_a_two_dimensional_expectation_matches_scipy():
    def f(x, y):
        return np.cos(x) * np.exp(0.3 * y) + x ** 2 * y ** 2
    ref = _dblquad(f)
    got = gauss_hermite_expectation(lambda X: f(X[:, 0], X[:, 1]), S2, n_points=30)
    assert float(got) == pytest.approx(ref, rel=1e-8)


def test_the_two_input_gain_is_booton_s_and_stein_s():
    """A product nonlinearity u = K(x) y with a smooth gain K = 1 + tanh(x)^2."""
    def u(x, y):
        return (1.0 + np.tanh(x) ** 2) * y

    got = equivalent_gain(lambda X: u(X[:, 0], X[:, 1]), S2, n_points=40)
    cross = np.array([_dblquad(lambda x, y: u(x, y) * x), _dblquad(lambda x, y: u(x, y) * y)])
    np.testing.assert_allclose(got, np.linalg.solve(S2, cross), rtol=1e-7)
    # Stein: E[du/dx], E[du/dy]
    du_dx = _dblquad(lambda x, y: 2 * np.tanh(x) / np.cosh(x) ** 2 * y)
    du_dy = _dblquad(lambda x, y: 1.0 + np.tanh(x) ** 2)
    np.testing.assert_allclose(got, [du_dx, du_dy], rtol=1e-6, atol=1e-9)


def test_a_linear_map_is_its_own_gain_and_outputs_stack():
    M = np.array([[2.0, -1.0], [0.5, 3.0]])
    np.testing.assert_allclose(equivalent_gain(lambda X: X @ M.T, S2, n_points=3), M,
                               rtol=1e-12)


def test_the_band_limited_covariance_of_a_first_order_lag():
    a, s0, lo, hi = 3.0, 0.7, 0.05, 20.0
    sys = LinearSystem(A=np.array([[-a]]), B=np.zeros((1, 1)), E=np.array([[1.0]]),
                       C=np.eye(1), D=np.zeros((1, 1)), F=np.zeros((1, 1)),
                       state_names=("x [-]",), input_names=("u [-]",),
                       disturbance_names=("w [-]",), output_names=("x [-]",))
    X = band_limited_state_covariance(sys, psd=s0, band_hz=(lo, hi), n_frequencies=20000)
    ref = s0 / (2 * math.pi * a) * (math.atan(2 * math.pi * hi / a)
                                    - math.atan(2 * math.pi * lo / a))
    assert X[0, 0] == pytest.approx(ref, rel=1e-6)
    disc = sys.discretize(1e-3)
    Xd = band_limited_state_covariance(disc, psd=s0, band_hz=(lo, hi), n_frequencies=20000)
    # ZOH: the disturbance held over 1 ms at most 20 Hz changes little
    assert Xd[0, 0] == pytest.approx(ref, rel=2e-3)


def test_the_fixed_point_of_cos():
    fp = equivalent_gain_fixed_point(lambda x: np.cos(x), [1.0], tolerance=1e-12,
                                     max_iterations=200)
    assert fp.gains[0] == pytest.approx(0.7390851332151607, abs=1e-11)
    assert fp.iterations == len(fp.history) and fp.change <= 1e-12


def test_no_convergence_is_an_error():
    with pytest.raises(SynthesisError, match="did not converge in 5 iterations"):
        equivalent_gain_fixed_point(lambda x: -x, [1.0], max_iterations=5)
    with pytest.raises(SynthesisError, match="unstable"):
        equivalent_gain_fixed_point(lambda x: np.array([np.nan]), [1.0])


@pytest.mark.parametrize("call, fragment", [
    (lambda: equivalent_gain(lambda X: X[:, 0], [[1.0, 0.0]]), "square"),
    (lambda: equivalent_gain(lambda X: X[:, 0], [[1.0, 0.0], [0.0, 0.0]]), "positive definite"),
    (lambda: equivalent_gain(lambda X: X[:, 0], [[1.0]], n_points=0), "n_points"),
    (lambda: equivalent_gain(lambda X: X[:, 0], [[1.0, 0.5], [0.2, 1.0]]), "symmetric"),
    (lambda: gauss_hermite_expectation(lambda X: X[:2, 0], [[1.0]]), "one value"),
    (lambda: equivalent_gain_fixed_point(lambda x: x, [0.0]), "nonzero"),
    (lambda: equivalent_gain_fixed_point(lambda x: x, [1.0], tolerance=-1), "tolerance"),
    (lambda: equivalent_gain_fixed_point(lambda x: x, [1.0], max_iterations=0),
     "max_iterations"),
])
def test_bad_input_names_the_argument(call, fragment):
    with pytest.raises(SynthesisError, match=fragment):
        call()
