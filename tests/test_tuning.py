"""Tests of synthesis/tuning.py: H2 LMI, Pareto front, inverse LQR, NSGA-II.

References come from scipy (Riccati and Lyapunov solvers, quadrature of the
road PSD), independent LQR searches and the ISO 8608 definition; never from
the module's own output.
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
import scipy.integrate as sint
import scipy.linalg as sla

from suspension_ocp.exceptions import InfeasibleDesignError, SuspensionOCPError, SynthesisError
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.params import GRAVITY, VehicleParams
from suspension_ocp.synthesis import tuning

SPEED = 10.0  # m/s, the paper's
GQ_C = 256e-6  # m^3, ISO 8608 class C geometric mean
S0_C = (2 * math.pi * 0.1) ** 2 * GQ_C * SPEED  # one-sided road-velocity PSD


@pytest.fixture(scope="module")
def sys():
    return quarter_car(VehicleParams.paper()).linearize()


def _rows(sys):
    """Rows (c, d) of accel, deflection, tire load (C only), force; independent of tuning.py."""
    ia = sys.output_index("body_accel")
    idf = sys.output_index("suspension_deflection")
    it = sys.output_index("dynamic_tire_load")
    return {
        "body_accel": (sys.C[ia], sys.D[ia]),
        "suspension_deflection": (sys.C[idf], sys.D[idf]),
        "dynamic_tire_load": (sys.C[it], sys.D[it]),
        "actuator_force": (np.zeros(4), np.ones(1)),
    }


def _lyap_rms(sys, K, s0=S0_C):
    """Reference: scipy Lyapunov with two-sided intensity S0/2 on the road velocity."""
    Acl = sys.A - sys.B @ K
    assert np.all(np.linalg.eigvals(Acl).real < 0)
    e = sys.E[:, [1]]
    P = sla.solve_continuous_lyapunov(Acl, -(s0 / 2) * e @ e.T)
    return {k: float(np.sqrt((c - d @ K) @ P @ (c - d @ K))) for k, (c, d) in _rows(sys).items()}


def _scipy_lqr(sys, Q, R, N):
    P = sla.solve_continuous_are(sys.A, sys.B, Q, R, s=N)
    return np.linalg.solve(R, sys.B.T @ P + N.T)


def _paper_QRN(sys, q, r):
    names = ("suspension_deflection", "tire_deflection", "body_accel", "wheel_velocity")
    idx = [sys.output_index(n) for n in names]
    C, D, rho = sys.C[idx], sys.D[idx], np.diag(q)
    return C.T @ rho @ C, D.T @ rho @ D + r, C.T @ rho @ D


# ------------------------------------------------------------------------- road


def test_road_psd_is_the_iso8608_velocity_psd():
    # from the spatial PSD G_q(n) = G_q(n0) (n/n0)^-2: temporal G(f) = G_q(f/v)/v,
    # velocity PSD (2 pi f)^2 G(f), flat in f
    for f in (0.5, 3.0, 40.0):
        n = f / SPEED
        g_f = GQ_C * (n / 0.1) ** -2 / SPEED
        ref = (2 * math.pi * f) ** 2 * g_f
        assert tuning.road_velocity_psd("C", SPEED) == pytest.approx(ref, rel=1e-12)
    # class k has G_q(n0) = 16e-6 * 4^k (A..H)
    for k, c in enumerate("ABCDEFGH"):
        assert tuning.road_velocity_psd(c.lower(), 1.0) == pytest.approx(
            (2 * math.pi * 0.1) ** 2 * 16e-6 * 4**k, rel=1e-12)
    with pytest.raises(SuspensionOCPError, match="ISO 8608 class"):
        tuning.road_velocity_psd("Z", SPEED)
    with pytest.raises(SuspensionOCPError, match="speed"):
        tuning.road_velocity_psd("C", -1.0)


def test_closed_loop_rms_matches_psd_integral(sys):
    # variance = int_0^inf |H(j 2 pi f)|^2 S0 df with the ONE-sided PSD: checks the
    # S0/2 convention of the Lyapunov equation independently
    K = _scipy_lqr(sys, np.diag([1e10, 1e9, 1e6, 1e4]), np.eye(1), np.zeros((4, 1)))
    for gain in (np.zeros((1, 4)), K):
        rms = tuning.closed_loop_rms(sys, gain, roughness="C", speed=SPEED)
        Acl = sys.A - sys.B @ gain
        for name, (c, d) in _rows(sys).items():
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


# ----------------------------------------------------------------------- H2 LMI


@pytest.fixture(scope="module")
def h2_default(sys):
    return tuning.h2_state_feedback(sys, roughness="C", speed=SPEED)


def test_paper_bounds_follow_the_constraints():
    v = VehicleParams.paper()
    b = tuning.paper_rms_bounds(v)
    assert b["suspension_deflection"] == pytest.approx(0.110 / 3, rel=1e-12)
    assert b["dynamic_tire_load"] == pytest.approx((5580 + 460) * GRAVITY / 3, rel=1e-12)
    assert b["actuator_force"] == pytest.approx(86e3 / 3, rel=1e-12)


def test_h2_rms_is_independent_lyapunov_and_meets_bounds(sys, h2_default):
    d = h2_default
    ref = _lyap_rms(sys, d.K)
    bounds = tuning.paper_rms_bounds()
    for name in ref:
        assert d.rms[name] == pytest.approx(ref[name], rel=1e-9)  # same equation, rounding
    for name, b in bounds.items():
        # the SDP is solved to ~1e-8; 1e-6 relative is a safe feasibility tolerance
        assert ref[name] <= b * (1 + 1e-6), name
    # the LMI optimum bounds the achieved RMS from above (X >= P), tightly at the optimum
    assert d.objective_rms >= ref["body_accel"] * (1 - 1e-6)
    assert d.objective_rms == pytest.approx(ref["body_accel"], rel=1e-3)
    # the force bound is what limits comfort at the paper's bounds
    assert "actuator_force" in d.active
    assert ref["actuator_force"] == pytest.approx(bounds["actuator_force"], rel=1e-3)
    assert ref["body_accel"] < 0.5 * _lyap_rms(sys, np.zeros((1, 4)))["body_accel"]


def test_h2_is_not_worse_than_an_lqr_weight_search(sys, h2_default):
    # the LMI is the optimum over all static state feedbacks; every LQR gain of the
    # paper's form is one of them, so no feasible LQR may beat it
    rng = np.random.default_rng(20240611)
    bounds = tuning.paper_rms_bounds()
    p0 = _lyap_rms(sys, np.zeros((1, 4)))
    scale = np.array([1 / 0.0045**2, 1 / 0.014**2, 1 / p0["body_accel"] ** 2, 1 / 0.24**2])
    best = math.inf
    n_feasible = 0
    for _ in range(60):
        q = scale * 10.0 ** rng.uniform(-3, 3, 4)
        r = 10.0 ** rng.uniform(-3, 3) / bounds["actuator_force"] ** 2
        K = _scipy_lqr(sys, *_paper_QRN(sys, q, r))
        rms = _lyap_rms(sys, K)
        if all(rms[n] <= b for n, b in bounds.items()):
            n_feasible += 1
            best = min(best, rms["body_accel"])
    assert n_feasible >= 5  # the search is meaningful
    # solver tolerance ~1e-8 relative; 1e-6 margin
    assert h2_default.rms["body_accel"] <= best * (1 + 1e-6)


def test_h2_tight_deflection_bound_is_active(sys):
    d = tuning.h2_state_feedback(sys, roughness="C", speed=SPEED, max_deflection_rms=2e-3)
    ref = _lyap_rms(sys, d.K)
    assert ref["suspension_deflection"] <= 2e-3 * (1 + 1e-6)
    assert "suspension_deflection" in d.active
    assert d.bounds["suspension_deflection"] == 2e-3


def test_h2_infinite_bounds_remove_constraints(sys, h2_default):
    # dropping the (inactive) tire-load bound must not change the optimum
    d = tuning.h2_state_feedback(sys, roughness="C", speed=SPEED, max_tire_load_rms=math.inf)
    assert d.bounds["dynamic_tire_load"] == math.inf
    assert d.rms["body_accel"] == pytest.approx(h2_default.rms["body_accel"], rel=1e-5)


def test_infeasible_bound_reports_smallest_achievable_value(sys):
    with pytest.raises(InfeasibleDesignError, match="max_tire_load_rms") as info:
        tuning.h2_state_feedback(sys, roughness="C", speed=SPEED, max_tire_load_rms=1000.0)
    best = info.value.smallest_achievable["max_tire_load_rms"]
    assert best > 1000.0
    assert f"{best:.6g}" in str(info.value)
    # the reported value is achievable: with 1 % slack the design exists and meets it
    d = tuning.h2_state_feedback(sys, roughness="C", speed=SPEED, max_tire_load_rms=1.01 * best)
    assert _lyap_rms(sys, d.K)["dynamic_tire_load"] <= 1.01 * best * (1 + 1e-6)
    # and it is the smallest: 1 % below is infeasible
    with pytest.raises(InfeasibleDesignError):
        tuning.h2_state_feedback(sys, roughness="C", speed=SPEED, max_tire_load_rms=0.99 * best)


def test_h2_rejects_bad_input(sys):
    with pytest.raises(SuspensionOCPError, match="max_deflection_rms"):
        tuning.h2_state_feedback(sys, roughness="C", speed=SPEED, max_deflection_rms=-1.0)
    with pytest.raises(SuspensionOCPError, match="speed"):
        tuning.h2_state_feedback(sys, roughness="C", speed=0.0)
    with pytest.raises(SuspensionOCPError, match="LinearSystem"):
        tuning.h2_state_feedback("plant", roughness="C", speed=SPEED)


# ------------------------------------------------------------------------ Pareto


def test_pareto_front_points_meet_their_bounds(sys, tmp_path, capsys):
    loads = np.array([4200.0, 4500.0, 4800.0, 1.2e4])
    front = tuning.pareto_front(sys, roughness="C", speed=SPEED, tire_load_bounds=loads,
                                max_deflection_rms=[2e-3, 5e-3])
    assert len(front) == 8
    assert len(capsys.readouterr().err.strip().splitlines()) == 8  # one progress line each
    force_b = tuning.paper_rms_bounds()["actuator_force"]
    ok = front.feasible
    assert ok.sum() >= 4
    for i in np.flatnonzero(ok):
        ref = _lyap_rms(sys, front.gains[i][None, :])
        assert ref["dynamic_tire_load"] <= front.tire_load_bounds[i] * (1 + 1e-6)
        assert ref["suspension_deflection"] <= front.deflection_bounds[i] * (1 + 1e-6)
        assert ref["actuator_force"] <= force_b * (1 + 1e-6)
        assert front.rms_body_accel[i] == pytest.approx(ref["body_accel"], rel=1e-9)
    # a looser bound never makes comfort worse (per deflection bound)
    for dfl in (2e-3, 5e-3):
        sel = ok & (front.deflection_bounds == dfl)
        acc = front.rms_body_accel[sel][np.argsort(front.tire_load_bounds[sel])]
        assert np.all(np.diff(acc) <= 1e-6 * acc[:-1])
    # a re-solved parametrised point equals a fresh design with the same bounds
    i = int(np.flatnonzero(ok)[0])
    fresh = tuning.h2_state_feedback(sys, roughness="C", speed=SPEED,
                                     max_tire_load_rms=front.tire_load_bounds[i],
                                     max_deflection_rms=front.deflection_bounds[i])
    assert front.rms_body_accel[i] == pytest.approx(fresh.rms["body_accel"], rel=1e-5)

    path = front.to_csv(tmp_path / "front.csv")
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 8
    got = np.array([float(r["rms_body_accel [m/s^2]"]) for r in rows])
    np.testing.assert_array_equal(np.isnan(got), ~ok)
    np.testing.assert_allclose(got[ok], front.rms_body_accel[ok], rtol=1e-15)


def test_pareto_auto_range_spans_the_trade_off(sys):
    front = tuning.pareto_front(sys, roughness="C", speed=SPEED, tire_load_bounds=4,
                                max_deflection_rms=5e-3, progress=False)
    assert front.feasible.all()
    acc = front.rms_body_accel
    assert np.all(np.diff(acc) <= 1e-6 * acc[:-1])
    assert acc[0] > acc[-1] * 1.05  # the first point trades comfort for grip
    # the first point sits just above the minimum achievable tire load
    with pytest.raises(InfeasibleDesignError):
        tuning.h2_state_feedback(sys, roughness="C", speed=SPEED, max_deflection_rms=5e-3,
                                 max_tire_load_rms=0.99 * front.tire_load_bounds[0])


def test_plot_pareto_draws_the_feasible_points(sys):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    front = tuning.pareto_front(sys, roughness="C", speed=SPEED,
                                tire_load_bounds=[4.3e3, 4.6e3, 1e3], max_deflection_rms=5e-3,
                                progress=False)
    from suspension_ocp.plotting import plot_pareto

    ax = plot_pareto(front, markers={"passive": (4.66, 27.2e3)})
    pts = ax.collections[0].get_offsets()
    ok = front.feasible
    assert len(pts) == ok.sum() == 2
    np.testing.assert_allclose(pts[:, 0], front.rms_body_accel[ok])
    plt.close(ax.figure)


# ------------------------------------------------------------------ inverse LQR


def test_inverse_lqr_paper_round_trip(sys):
    q, r = np.array([1e5, 1e4, 1.0, 10.0]), 1e-9
    K = _scipy_lqr(sys, *_paper_QRN(sys, q, r))
    res = tuning.inverse_lqr(sys, K, structure="paper")
    assert res.exact
    w = res.weights
    q_back = np.array([w["q1"], w["q2"], w["q3"], w["q4"]])
    K_back = _scipy_lqr(sys, *_paper_QRN(sys, q_back, w["r"]))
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
    K = _scipy_lqr(sys, Q, R, np.zeros((4, 1)))
    res = tuning.inverse_lqr(sys, K, structure="full")
    assert res.exact
    K_back = _scipy_lqr(sys, res.Q, res.R, res.N)
    assert np.linalg.norm(K_back - K) / np.linalg.norm(K) <= 1e-6
    joint = np.block([[res.Q, res.N], [res.N.T, res.R]])
    # a valid cost: joint weight PSD up to rounding relative to its size
    assert np.linalg.eigvalsh(joint).min() >= -1e-9 * np.abs(joint).max()


def test_inverse_lqr_without_exact_inverse_returns_closest_lqr(sys):
    # a gain from a Riccati design with a NEGATIVE tire-deflection weight: in the
    # paper structure the unique weights reproducing it have q2 < 0, so no
    # admissible (rho >= 0) weights do
    Q, R, N = _paper_QRN(sys, np.array([1e5, 0.0, 1.0, 10.0]), 1e-9)
    Q = Q - 1e4 * np.outer([0, 1, 0, 0], [0, 1, 0, 0])
    K = _scipy_lqr(sys, Q, R, N)
    res = tuning.inverse_lqr(sys, K, structure="paper")
    assert not res.exact
    assert res.residual > 1e-3
    assert all(v >= 0 for v in res.weights.values())
    w = res.weights
    K_lqr = _scipy_lqr(sys, *_paper_QRN(sys, [w["q1"], w["q2"], w["q3"], w["q4"]], w["r"]))
    np.testing.assert_allclose(res.K_lqr, K_lqr, rtol=1e-8)  # K_lqr is their LQR gain
    assert res.gain_error == pytest.approx(np.linalg.norm(K_lqr - K) / np.linalg.norm(K),
                                           rel=1e-6)
    # the closest LQR gain is close: much closer than the passive K = 0
    assert res.gain_error < 0.1


def test_inverse_lqr_rejects_destabilising_gain(sys):
    with pytest.raises(SynthesisError, match="stabilise"):
        tuning.inverse_lqr(sys, np.array([[0.0, 0.0, -1e6, 0.0]]))
    with pytest.raises(SuspensionOCPError, match="structure"):
        tuning.inverse_lqr(sys, np.zeros((1, 4)), structure="diagonal")


# ------------------------------------------------------------------------ NSGA-II


def test_nsga2_tuning_is_consistent_and_bounded_by_the_lmi(sys, h2_default):
    pytest.importorskip("pymoo")
    res = tuning.nsga2_lqr_tuning(sys, roughness="C", speed=SPEED, pop_size=12, n_gen=4,
                                  seed=3)
    w = res.weights
    K = _scipy_lqr(sys, *_paper_QRN(sys, [w["q1"], w["q2"], w["q3"], w["q4"]], w["r"]))
    np.testing.assert_allclose(res.K, K, rtol=1e-8)
    ref = _lyap_rms(sys, K)
    for name in ref:
        assert res.rms[name] == pytest.approx(ref[name], rel=1e-9)
    assert res.n_evaluations >= 12 * 4
    if res.feasible:
        # no static gain beats the LMI optimum (solver tolerance 1e-6)
        assert res.objective_rms >= h2_default.rms["body_accel"] * (1 - 1e-6)
        assert all(ref[n] <= b for n, b in res.bounds.items())
