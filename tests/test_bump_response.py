"""The bump's RMS in closed form, and the two-road LQR search built on it.

References: scipy's RK45 integration of the same linear loop over the cosine bump
(10), for :func:`bump_rms`; for the search, the stationary RMS by an independent
Lyapunov solve (scipy) and the bump's RMS by that integration, both against the
passive car (zero gain).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.integrate import solve_ivp

from suspension_ocp.exceptions import SynthesisError
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.studies.design_file import load_vehicle
from suspension_ocp.synthesis.bump_response import bump_rms
from suspension_ocp.synthesis.lqr import paper_lqr
from suspension_ocp.synthesis.lqr_bump_tuning import search_lqr_weights_with_bump

CAR = load_vehicle("car").vehicle
KEYS = ("body_accel", "suspension_deflection", "dynamic_tire_load")


def _integrated_rms(sys, K, *, speed, height=0.11, length=0.6, window=9.0):
    """RMS of the quantities over [0, window] by RK45 on the loop, the bump starting at 0."""
    a_cl = sys.A - sys.B @ K
    e = sys.E[:, sys.disturbance_index("road_velocity")]
    om, t_b = 2 * math.pi * speed / length, length / speed

    def rhs(t, x):
        dz_r = 0.5 * height * om * math.sin(om * t) if t <= t_b else 0.0
        return a_cl @ x + e * dz_r

    t = np.linspace(0.0, window, 90001)
    # two pieces, so the solver steps over the bump's end exactly
    a = solve_ivp(rhs, (0.0, t_b), np.zeros(4), rtol=1e-11, atol=1e-14, dense_output=True)
    b = solve_ivp(rhs, (t_b, window), a.sol(t_b), rtol=1e-11, atol=1e-14,
                  dense_output=True)
    x = np.where(t <= t_b, a.sol(np.minimum(t, t_b)), b.sol(np.maximum(t, t_b)))
    out = {}
    for k in KEYS:
        i = sys.output_index(k)
        y = (sys.C[i] - sys.D[i] @ K) @ x
        out[k] = math.sqrt(np.trapezoid(y**2, t) / window)
    return out


@pytest.mark.parametrize("speed", [10.0, 15.0])
def test_bump_rms_matches_an_integration(speed):
    sys = quarter_car(CAR).linearize()
    K = paper_lqr(sys, q1=1e4, q2=1e5, q3=1.0, q4=0.1, r=1e-7).K
    for gain in (np.zeros((1, 4)), K):
        got = bump_rms(sys, gain, speed=speed)
        ref = _integrated_rms(sys, gain, speed=speed)
        for k in KEYS:
            assert got[k] == pytest.approx(ref[k], rel=1e-5), k


def test_bump_rms_rejects_an_unstable_loop():
    sys = quarter_car(CAR).linearize()
    with pytest.raises(SynthesisError, match="not asymptotically stable"):
        bump_rms(sys, np.array([[0.0, 0.0, -1e5, 0.0]]), speed=15.0)


def test_two_road_search_beats_passive_on_both_roads_for_the_car():
    """The shipped car at 15 m/s: all six ratios below 1 by independent references (2.4 s
    measured on an idle core)."""
    sys = quarter_car(CAR).linearize()
    # started, as the designs do, from the one-road search's weights (a grid point)
    found = search_lqr_weights_with_bump(sys, roughness="C", speed=15.0,
                                         max_crossover_frequency=77.0,
                                         start={"q1": 1.0, "q2": 1.0, "q4": 0.1, "r": 0.01})
    K = found.K
    # stationary RMS on class C by scipy's Lyapunov solver: the road velocity is white
    # with two-sided intensity 2 pi^2 n0^2 G_q(n0) v (ISO 8608 class C: G_q(n0) = 256e-6
    # m^3 at n0 = 0.1 1/m)
    e = sys.E[:, sys.disturbance_index("road_velocity")]
    w = 2.0 * math.pi**2 * 0.1**2 * 256e-6 * 15.0

    def stationary(gain):
        a_cl = sys.A - sys.B @ gain
        p = sla.solve_continuous_lyapunov(a_cl, -w * np.outer(e, e))
        return {k: math.sqrt((sys.C[i] - sys.D[i] @ gain) @ p @ (sys.C[i] - sys.D[i] @ gain))
                for k in KEYS for i in [sys.output_index(k)]}

    zero = np.zeros((1, 4))
    road, road_p = stationary(K), stationary(zero)
    bump, bump_p = _integrated_rms(sys, K, speed=15.0), _integrated_rms(sys, zero, speed=15.0)
    worst = max([road[k] / road_p[k] for k in KEYS] + [bump[k] / bump_p[k] for k in KEYS])
    assert worst < 1.0
    assert found.objective == pytest.approx(worst, rel=1e-3)
    assert found.margins.phase_margin_deg >= 45.0 and found.margins.delay_margin_ms >= 5.0
