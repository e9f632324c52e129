"""Tests of synthesis/covariance.py: road-velocity PSD and stationary RMS.

References: the ISO 8608 definition, quadrature of the PSD integral (scipy),
and scipy's continuous Lyapunov solver; never the module's own output.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate as sint
from synthesis_reference import GQ_C, S0_C, SPEED, lyap_rms, paper_QRN, rows, scipy_lqr

from suspension_ocp.exceptions import SuspensionOCPError, SynthesisError
from suspension_ocp.synthesis import covariance
from suspension_ocp.synthesis.kalman import road_velocity_intensity


@pytest.fixture(scope="module")
def sys(plant):
    return plant.linearize()


def test_road_psd_is_the_iso8608_velocity_psd():
    # from the spatial PSD G_q(n) = G_q(n0) (n/n0)^-2: temporal G(f) = G_q(f/v)/v,
    # velocity PSD (2 pi f)^2 G(f), flat in f
    for f in (0.5, 3.0, 40.0):
        n = f / SPEED
        g_f = GQ_C * (n / 0.1) ** -2 / SPEED
        ref = (2 * math.pi * f) ** 2 * g_f
        assert covariance.road_velocity_psd("C", SPEED) == pytest.approx(ref, rel=1e-12)
    # class k has G_q(n0) = 16e-6 * 4^k (A..H)
    for k, c in enumerate("ABCDEFGH"):
        assert covariance.road_velocity_psd(c.lower(), 1.0) == pytest.approx(
            (2 * math.pi * 0.1) ** 2 * 16e-6 * 4**k, rel=1e-12)
    # one home for the level: the Kalman filter's intensity is its two-sided half
    assert road_velocity_intensity("C", SPEED) == pytest.approx(S0_C / 2, rel=1e-12)
    with pytest.raises(SuspensionOCPError, match="ISO 8608 class"):
        covariance.road_velocity_psd("Z", SPEED)
    with pytest.raises(SuspensionOCPError, match="speed"):
        covariance.road_velocity_psd("C", -1.0)


def test_closed_loop_rms_matches_psd_integral(sys):
    # variance = int_0^inf |H(j 2 pi f)|^2 S0 df with the ONE-sided PSD: checks the
    # S0/2 convention of the Lyapunov equation independently
    K = scipy_lqr(sys, np.diag([1e10, 1e9, 1e6, 1e4]), np.eye(1), np.zeros((4, 1)))
    for gain in (np.zeros((1, 4)), K):
        rms = covariance.closed_loop_rms(sys, gain, roughness="C", speed=SPEED)
        Acl = sys.A - sys.B @ gain
        for name, (c, d) in rows(sys).items():
            row = c - d @ gain

            def h2(f, row=row, Acl=Acl):
                x = np.linalg.solve(2j * math.pi * f * np.eye(4) - Acl, sys.E[:, 1])
                return abs(row @ x) ** 2 * S0_C

            # breakpoints at the two resonances (2.5 Hz and 21 Hz) help quad
            var = sum(sint.quad(h2, a, b, limit=400, epsrel=1e-10)[0]
                      for a, b in ((0, 1), (1, 4), (4, 15), (15, 40), (40, 1e3)))
            var += sint.quad(h2, 1e3, np.inf, limit=200)[0]
            if var == 0:
                assert rms[name] == 0
            else:
                # quad relative accuracy ~1e-9 here; 1e-6 leaves margin
                assert rms[name] == pytest.approx(math.sqrt(var), rel=1e-6), name


def test_closed_loop_rms_rejects_bad_input(sys):
    with pytest.raises(SuspensionOCPError, match="shape"):
        covariance.closed_loop_rms(sys, np.zeros((1, 3)), roughness="C", speed=SPEED)
    with pytest.raises(SynthesisError, match="not stable"):
        # positive feedback on the deflection: a negative suspension spring
        covariance.closed_loop_rms(sys, [[-1e8, 0.0, 0.0, 0.0]], roughness="C", speed=SPEED)
    with pytest.raises(SuspensionOCPError, match="LinearSystem"):
        covariance.closed_loop_rms("plant", np.zeros((1, 4)), roughness="C", speed=SPEED)


def test_controller_rms_of_a_sampled_lqr_matches_the_continuous_lyapunov(plant, sys):
    """At 0.2 ms sampling the discrete loop approaches the continuous one."""
    from suspension_ocp.control.state_feedback import state_feedback

    # a paper-style LQR (the weights the grid search picks; any stabilising gain would do)
    K = scipy_lqr(sys, *paper_QRN(sys, [1e6, 1e5, 1.0, 100.0], 1e-10))
    ctrl = state_feedback(plant, K, period=2e-4)
    got = covariance.controller_rms(sys, ctrl.linearize(), roughness="C", speed=SPEED)
    want = lyap_rms(sys, K)
    # One-sample delay of 0.2 ms against a 18 rad/s crossover: ~0.4 % phase; 2 % allows it.
    for k in want:
        assert got[k] == pytest.approx(want[k], rel=0.02), k
