"""Tests of synthesis/lqr_tuning.py: the paper-style LQR grid search and NSGA-II.

References: python-control (LQR and margins), scipy's Riccati and Lyapunov
solvers, the paper's 3-sigma bounds in closed form, and the H2 LMI optimum
(no static gain beats it); never the module's own output.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg as sla
from synthesis_reference import GRAVITY_N, S0_C, SPEED, lyap_rms, paper_QRN, scipy_lqr

from suspension_ocp.exceptions import InfeasibleDesignError, SuspensionOCPError
from suspension_ocp.synthesis.h2 import RMSBounds, h2_state_feedback
from suspension_ocp.synthesis.lqr_tuning import nsga2_lqr_tuning, search_lqr_weights


@pytest.fixture(scope="module")
def sys(plant):
    return plant.linearize()


@pytest.fixture(scope="module")
def search(sys):
    return search_lqr_weights(sys, roughness="C", speed=SPEED)


# ---------------------------------------------------------------- grid search


def test_gain_is_the_lqr_of_the_reported_weights(sys, search):
    w = search.weights
    idx = [sys.output_index(n) for n in ("suspension_deflection", "tire_deflection",
                                         "body_accel", "wheel_velocity")]
    C, D = sys.C[idx], sys.D[idx]
    rho = np.diag([w["q1"], w["q2"], w["q3"], w["q4"]])
    Q, N, R = C.T @ rho @ C, C.T @ rho @ D, D.T @ rho @ D + w["r"]
    K, _, _ = control.lqr(sys.A, sys.B, 0.5 * (Q + Q.T), R, N)  # symmetric to rounding
    np.testing.assert_allclose(search.K, K, rtol=1e-6)
    assert search.evaluated == 6 * 6 * 5 * 5  # the documented default grid


def test_bounds_hold_by_an_independent_lyapunov_evaluation(sys, search):
    acl = sys.A - sys.B @ search.K
    e = sys.E[:, 1:2]
    s0 = (2 * np.pi * 0.1) ** 2 * 256e-6 * SPEED  # one-sided PSD of dz_r, ISO 8608 class C
    P = sla.solve_continuous_lyapunov(acl, -e @ e.T * s0 / 2)
    i_defl = sys.output_index("suspension_deflection")
    defl = np.sqrt(sys.C[i_defl] @ P @ sys.C[i_defl])
    force = np.sqrt((search.K @ P @ search.K.T).item())
    # the paper's 3-sigma bounds: 110 mm travel, 86 kN authority (closed form)
    assert defl <= 0.110 / 3
    assert force <= 86e3 / 3
    assert lyap_rms(sys, search.K)["dynamic_tire_load"] <= (5580 + 460) * GRAVITY_N / 3
    assert defl == pytest.approx(search.rms["suspension_deflection"], rel=1e-9)
    # All three indicators improve on passive: the paper's goal.
    for k in ("body_accel", "suspension_deflection", "dynamic_tire_load"):
        assert search.rms[k] < search.passive_rms[k]


def test_margins_meet_the_floor_by_python_control(sys, search):
    loop = control.ss(sys.A, sys.B, search.K, 0)
    gm, pm, _, _, wgc, _ = control.stability_margins(loop, returnall=True)
    pm = (np.asarray(pm) + 180.0) % 360.0 - 180.0  # each crossing's margin in (-180, 180]
    assert len(pm) >= 1 and np.all(np.abs(pm) >= 45.0)  # a lead destabilises as a lag does
    assert all(g == np.inf or abs(20 * np.log10(g)) >= 6.0 for g in np.atleast_1d(gm))
    # delay margin: the lag (in [0, 360) deg) that first reaches -180, over each crossover
    lag = np.deg2rad(np.mod(pm, 360.0))
    assert np.min(lag / np.asarray(wgc)) >= 5e-3 * (1 - 1e-6)


def test_a_tighter_force_bound_is_met(sys, search):
    # half the force the default pick uses: the search must return a gain within it
    cap = 0.5 * search.rms["actuator_force"]
    tight = search_lqr_weights(sys, roughness="C", speed=SPEED,
                               bounds=RMSBounds.paper(actuator_force=cap),
                               q4_values=(0.0, 1.0), r_values=(0.1, 1.0, 10.0, 100.0))
    assert lyap_rms(sys, tight.K)["actuator_force"] <= cap * (1 + 1e-9)


def test_impossible_margin_floor_raises(sys):
    with pytest.raises(InfeasibleDesignError, match="relax a margin"):
        search_lqr_weights(sys, min_delay_margin_ms=1e4,
                           log10_q1=(4,), log10_q2=(4,), q4_values=(0.0,), r_values=(1e-8,))


def test_bad_grid_raises_naming_it(sys):
    with pytest.raises(SuspensionOCPError, match=r"q4_values\[0\]"):
        search_lqr_weights(sys, log10_q1=(4,), log10_q2=(4,), q4_values=(-1.0,))
    with pytest.raises(SuspensionOCPError, match=r"r_values\[1\]"):
        search_lqr_weights(sys, log10_q1=(4,), log10_q2=(4,), r_values=(1e-8, 0.0))
    with pytest.raises(SuspensionOCPError, match="log10_q1"):
        search_lqr_weights(sys, log10_q1=())


# -------------------------------------------------------------------- NSGA-II


def test_nsga2_tuning_is_consistent_and_bounded_by_the_lmi(sys):
    pytest.importorskip("pymoo")
    res = nsga2_lqr_tuning(sys, roughness="C", speed=SPEED, pop_size=12, n_gen=4, seed=3)
    w = res.weights
    K = scipy_lqr(sys, *paper_QRN(sys, [w["q1"], w["q2"], w["q3"], w["q4"]], w["r"]))
    np.testing.assert_allclose(res.K, K, rtol=1e-8)
    ref = lyap_rms(sys, K)
    for name in ref:
        assert res.rms[name] == pytest.approx(ref[name], rel=1e-9)
    assert res.n_evaluations >= 12 * 4
    if res.feasible:
        # no static gain beats the LMI optimum (solver tolerance 1e-6)
        lmi = h2_state_feedback(sys, roughness="C", speed=SPEED)
        assert res.objective_rms >= lmi.rms["body_accel"] * (1 - 1e-6)
        assert all(ref[n] <= b for n, b in res.bounds.items())


def test_nsga2_with_a_margin_floor_returns_gains_meeting_it_at_their_loop(sys):
    """The benchmark's baseline: the floor enforced on every candidate, behind the lag."""
    pytest.importorskip("pymoo")
    from synthesis_reference import sampled_rms

    from suspension_ocp.synthesis.loop_plants import with_actuator_lag
    from suspension_ocp.synthesis.margin_floor import MarginFloor
    from suspension_ocp.synthesis.margins import loop_margins

    lag = with_actuator_lag(sys, 1 / 300)
    floor = MarginFloor()
    res = nsga2_lqr_tuning(lag, roughness="C", speed=SPEED, pop_size=12, n_gen=6, seed=0,
                           floor=floor, period=2e-4, lqr_system=sys)
    w = res.weights
    K = scipy_lqr(sys, *paper_QRN(sys, [w["q1"], w["q2"], w["q3"], w["q4"]], w["r"]))
    np.testing.assert_allclose(res.K, np.hstack([K, [[0.0]]]), rtol=1e-8)  # no force gain
    assert res.feasible  # 72 candidates find one here (seed 0)
    m = loop_margins(lag, res.K, period=2e-4)
    assert floor.violations(m) == []
    assert res.margins.phase_margin_deg == pytest.approx(m.phase_margin_deg, rel=1e-9)
    ref = sampled_rms(lag, res.K, 2e-4)
    assert res.objective_rms == pytest.approx(ref["body_accel"], rel=1e-6)
    assert all(ref[n] <= b * (1 + 1e-9) for n, b in res.bounds.items())


# ------------------------------------------------------- normalised weights


def _scaled_vehicle(v, lam):
    """The vehicle with every mass, stiffness and damping times ``lam``: the same modes,
    every force times ``lam`` (dynamic similarity), the same travel."""
    import dataclasses

    return dataclasses.replace(
        v, sprung_mass=lam * v.sprung_mass, unsprung_mass=lam * v.unsprung_mass,
        suspension_stiffness=lam * v.suspension_stiffness,
        suspension_damping=lam * v.suspension_damping,
        tire_stiffness=lam * v.tire_stiffness, tire_damping=lam * v.tire_damping)


def test_the_same_search_serves_a_car_sized_copy_of_the_truck(vehicle, search):
    """Dynamic similarity: scaling masses, stiffnesses and dampings by lam (a 279 kg body for
    lam = 0.05) leaves every mode and every RMS ratio as it was and multiplies every force by
    lam. A search in relative weights must then pick the same point and a gain lam times the
    truck's; in absolute weights it would not."""
    from suspension_ocp.models.quarter_car import quarter_car

    lam = 0.05
    small = _scaled_vehicle(vehicle, lam)
    sys_s = quarter_car(small).linearize()
    got = search_lqr_weights(sys_s, roughness="C", speed=SPEED,
                             bounds=RMSBounds.paper(small, force_authority=lam * 86e3))
    assert got.relative_weights == pytest.approx(search.relative_weights, rel=1e-12)
    # Riccati solutions of the two problems agree to ~1e-9; gains scale with the forces
    np.testing.assert_allclose(got.K, lam * search.K, rtol=1e-6)
    for k in ("body_accel", "suspension_deflection", "dynamic_tire_load"):
        assert got.rms[k] / got.passive_rms[k] == pytest.approx(
            search.rms[k] / search.passive_rms[k], rel=1e-6)


def test_relative_weights_give_one_gain_on_every_road(sys, search):
    """Every scale grows with sqrt(road intensity), so a relative weight is one gain whatever
    the class or speed: the search at 5 m/s on class B (no bound active) picks the gain it
    picks at 10 m/s on class C."""
    other = search_lqr_weights(sys, roughness="B", speed=5.0)
    assert other.relative_weights == search.relative_weights
    np.testing.assert_allclose(other.K, search.K, rtol=1e-6)


def test_weight_scales_are_the_passive_rms_and_the_strut_force(sys):
    from suspension_ocp.synthesis.lqr_tuning import weight_scales

    sc = weight_scales(sys, roughness="C", speed=SPEED)
    zero = np.zeros((1, sys.n_states))
    ref = lyap_rms(sys, zero)  # scipy Lyapunov, intensity S0 / 2
    P = sla.solve_continuous_lyapunov(sys.A, -(S0_C / 2) * np.outer(sys.E[:, 1], sys.E[:, 1]))
    for name, s in zip(sc.outputs, sc.output_rms):
        c = sys.C[sys.output_index(name)]
        assert s == pytest.approx(np.sqrt(c @ P @ c), rel=1e-9)
    # f_ref = m_s x passive RMS body acceleration (the passive strut's RMS force)
    assert sc.force_scale == pytest.approx(5580.0 * ref["body_accel"], rel=1e-9)


def test_ratio_ceilings_hold_and_reject_unknown_names(sys):
    got = search_lqr_weights(sys, roughness="C", speed=SPEED,
                             max_ratios={"suspension_deflection": 0.5})
    ref = lyap_rms(sys, got.K)
    assert ref["suspension_deflection"] <= 0.5 * lyap_rms(sys, np.zeros((1, 4)))[
        "suspension_deflection"] * (1 + 1e-9)
    with pytest.raises(SuspensionOCPError, match="unknown indicator 'accel'"):
        search_lqr_weights(sys, max_ratios={"accel": 0.5})


def test_highest_crossover_is_python_controls_last_crossing(sys, search):
    from suspension_ocp.synthesis.lqr_tuning import highest_crossover

    loop = control.ss(sys.A, sys.B, search.K, 0)
    *_, wgc, _ = control.stability_margins(loop, returnall=True)
    assert highest_crossover(sys, search.K) == pytest.approx(max(wgc), rel=1e-6)
    ceiling = 0.5 * max(wgc)
    capped = search_lqr_weights(sys, roughness="C", speed=SPEED,
                                max_crossover_frequency=ceiling)
    *_, wgc2, _ = control.stability_margins(control.ss(sys.A, sys.B, capped.K, 0),
                                            returnall=True)
    assert max(wgc2) <= ceiling * (1 + 1e-6)
