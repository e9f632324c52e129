"""Tests of the quarter car coupled with the hydraulic cylinder (sections 2.1 + 2.3).

References: Table 4 numbers, the ideal-force quarter car (passive suspension),
a hand-built 2-DOF mass-spring model with the closed-form oil stiffness, and the
RK4 stability polynomial.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from suspension_ocp.control.force_loop import force_loop
from suspension_ocp.control.passive import passive
from suspension_ocp.exceptions import SimulationError
from suspension_ocp.models.coupled import (
    HYDRAULIC_OUTPUTS,
    HYDRAULIC_STATES,
    actuator_report,
    hydraulic_quarter_car,
    recommended_step,
    stiffness_survey,
)
from suspension_ocp.models.hydraulic.chamber import check_valve_margin
from suspension_ocp.models.hydraulic.params import ActuatorParams
from suspension_ocp.models.quarter_car import QUARTER_CAR_OUTPUTS, QUARTER_CAR_STATES, quarter_car
from suspension_ocp.road import bump_road, iso8608_road
from suspension_ocp.sim.simulate import simulate

G = 9.80665


def test_labels(hplant):
    assert hplant.state_names == QUARTER_CAR_STATES + (
        "spool_position [m]", "chamber_pressure_1 [Pa]", "chamber_pressure_2 [Pa]")
    assert hplant.state_names == HYDRAULIC_STATES
    assert hplant.input_names == ("spool_command [m]",)
    assert hplant.output_names[: len(QUARTER_CAR_OUTPUTS)] == QUARTER_CAR_OUTPUTS
    for name in ("total_actuator_force [N]", "load_pressure [Pa]", "chamber_pressure_1 [Pa]",
                 "chamber_pressure_2 [Pa]", "spool_position [m]", "piston_velocity [m/s]"):
        assert name in hplant.output_names
    assert hplant.output_names == HYDRAULIC_OUTPUTS
    assert any("F_0" in n for n in hplant.notes)


def test_equilibrium_carries_the_static_load(hplant):
    xdot = np.array(hplant.dynamics(hplant.x_eq, hplant.u_eq, [0.0, 0.0])).ravel()
    # Mechanical rates exactly zero; pressure rates below 1e-9 of beta/V * full flow.
    assert np.all(xdot[:5] == 0.0)
    assert np.all(np.abs(xdot[5:]) < 1e-9 * 1.6e10)
    y = hplant.evaluate_outputs(hplant.x_eq, hplant.u_eq)
    assert y["total_actuator_force"] == pytest.approx(5580 * G, rel=1e-9)
    assert abs(y["actuator_force"]) < 1e-9 * 5580 * G
    assert y["load_pressure"] == pytest.approx(5580 * G / 5.67e-3, rel=1e-9)
    assert y["body_accel"] == 0.0


def test_mechanics_are_the_quarter_car(hplant):
    # Same equations of motion as the ideal-force plant with u = the cylinder's increment.
    qc = quarter_car()
    rng = np.random.default_rng(3)
    i_f = hplant.output_index("actuator_force")
    for _ in range(5):
        x = hplant.x_eq + np.concatenate([rng.normal(0, [0.01, 0.005, 0.3, 0.5]),
                                          rng.normal(0, [2e-4, 2e6, 2e6])])
        w = rng.normal(0, [0.01, 0.5])
        force = float(hplant.outputs(x, hplant.u_eq, w)[i_f])
        got = np.array(hplant.dynamics(x, hplant.u_eq, w)).ravel()[:4]
        ref = np.array(qc.dynamics(x[:4], [force], w)).ravel()
        # Same arithmetic in another graph: rounding only.
        assert np.allclose(got, ref, rtol=1e-12, atol=1e-9)
    # Extension (x_p > 0) with the valve closed grows chamber 1: its pressure falls.
    x = hplant.x_eq.copy()
    x[2] = 0.1  # body moving up, wheel still: dx_p = +0.1 m/s
    xdot = np.array(hplant.dynamics(x, hplant.u_eq, [0, 0])).ravel()
    assert xdot[5] < 0 < xdot[6]


def _locked_strut_eigenvalues() -> np.ndarray:
    # Near null the valve passes almost nothing, so the cylinder is an oil spring
    # k_h = beta (A1^2/V_a + A2^2/V_b) with damping B_p in parallel with k_s, c_s.
    ms, mu, kt, ct = 5580.0, 460.0, 1.96e6, 7.0e3
    k = 5.8e6 + 7e8 * (5.67e-3**2 / 8.5875e-4 + 1.26e-3**2 / 3.075e-4)
    c = 8.7e3 + 1500.0
    m_mat = np.diag([ms, mu])
    k_mat = np.array([[k, -k], [-k, k + kt]])
    c_mat = np.array([[c, -c], [-c, c + ct]])
    a_ref = np.block([[np.zeros((2, 2)), np.eye(2)],
                      [-np.linalg.solve(m_mat, k_mat), -np.linalg.solve(m_mat, c_mat)]])
    return np.linalg.eigvals(a_ref)


def test_linearisation_matches_locked_strut(hplant):
    eig = np.linalg.eigvals(hplant.linearize().A)
    ref = _locked_strut_eigenvalues()
    for lam_ref in ref[ref.imag > 0]:
        lam = eig[np.argmin(np.abs(eig - lam_ref))]
        # The null flows add a little pressure damping: frequencies within 0.5 %,
        # decay rates within 15 %.
        assert abs(lam) == pytest.approx(abs(lam_ref), rel=5e-3)
        assert lam.real == pytest.approx(lam_ref.real, rel=0.15)
    # The valve's own pole is -1/tau_v.
    assert np.min(np.abs(eig + 1 / 2e-3)) < 1e-9 * 500
    assert np.all(eig.real < 0)  # stable at the operating point


def test_recommended_step(hplant, step):
    dt, period = step
    assert dt == 1e-4 and period == pytest.approx(2e-4, rel=1e-12)
    assert abs(period / dt - round(period / dt)) < 1e-9
    # Closed-form stiffest check-valve mode at mid-stroke, relief open, valve closed:
    # dp1/dt = -beta g A1 / V_a (p1 - ...), lambda = -7e8 * 3e-6 * 5.67e-3 / 8.5875e-4.
    act = hplant.params["actuator"]
    m = check_valve_margin(act, 3.558)
    x = hplant.x_eq.copy()
    x[4], x[5] = 0.0, 2.5e7 + m
    jac = np.array(hplant.jacobians(x, [0.0], [0.0, 0.0])[0])
    lam_cv = -7e8 * 3e-6 * 5.67e-3 / 8.5875e-4
    # The critically lapped limit adds the underlap's null-flow slope (< 1 % here).
    assert jac[5, 5] == pytest.approx(lam_cv, rel=1e-2)
    # RK4 stability polynomial at the recommended step over the survey's eigenvalues.
    lam = stiffness_survey(hplant)["stress"]
    z = lam * dt
    assert np.all(np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24) <= 1.0)
    z2 = lam * 2 * dt  # and the next step up the ladder would not be stable
    assert np.any(np.abs(1 + z2 + z2**2 / 2 + z2**3 / 6 + z2**4 / 24) > 1.0)
    with pytest.raises(SimulationError, match="not a hydraulic quarter car"):
        recommended_step(quarter_car())


def test_actuator_report(hplant, step):
    rep = actuator_report()
    # Table 4: A1 p_s = 141.75 kN, A2 p_s = 31.5 kN; m_s g = 54.72 kN.
    assert rep["max_push_force [N]"] == pytest.approx(141750.0, rel=1e-12)
    assert rep["max_pull_force [N]"] == pytest.approx(31500.0, rel=1e-12)
    assert rep["push_authority [N]"] == pytest.approx(141750.0 - 5580 * G, rel=1e-12)
    assert rep["pull_authority [N]"] == pytest.approx(31500.0 + 5580 * G, rel=1e-12)
    assert (rep["recommended_dt [s]"], rep["recommended_period [s]"]) == step
    # The coupled hydraulic mode is the locked strut's wheel mode (within 0.5 %, see
    # test_linearisation_matches_locked_strut); the oil spring alone on the reduced mass
    # of body and wheel is below it (k_s and k_t add stiffness).
    f_ref = np.max(np.abs(_locked_strut_eigenvalues())) / (2 * math.pi)
    assert rep["coupled_hydraulic_mode [Hz]"] == pytest.approx(f_ref, rel=5e-3)
    k_h = rep["hydraulic_stiffness [N/m]"]
    f_oil = math.sqrt(k_h / (5580 * 460 / 6040)) / (2 * math.pi)
    assert rep["hydraulic_natural_frequency [Hz]"] == pytest.approx(f_oil, rel=1e-12)
    assert f_oil < rep["coupled_hydraulic_mode [Hz]"]


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x**2)))


@pytest.mark.parametrize("road_name", ["bump", "class C"])
def test_coupled_plant_on_the_study_roads(hplant, step, road_name):
    dt, period = step
    if road_name == "bump":
        road = bump_road(onset=0.2, duration=1.2, dt=dt)
    else:
        road = iso8608_road("C", speed=10.0, duration=1.5, dt=dt,
                            rng=np.random.default_rng(8608))
    act = hplant.params["actuator"]
    margin = check_valve_margin(act, 3.558)
    qc = quarter_car()
    ref = simulate(qc, passive(qc, period=period), road, dt=dt)

    # Constant command: the valve stays at its null, the cylinder is a locked oil
    # strut (much stiffer than k_s), and the check valves carry what the valve cannot.
    held = simulate(hplant, passive(hplant, period=period), road, dt=dt)
    p = np.concatenate([held.signal("chamber_pressure_1"), held.signal("chamber_pressure_2")])
    assert np.all(np.isfinite(held.states))
    assert p.min() >= -margin and p.max() <= 2.5e7 + margin
    # Measured peak-deflection ratio: 0.48 on the bump (relief opens), 0.23 on class C.
    assert np.max(np.abs(held.signal("suspension_deflection"))) < 0.6 * np.max(
        np.abs(ref.signal("suspension_deflection")))
    if road_name == "bump":
        assert held.signal("check_valve_flow").max() > 0  # relief and make-up engaged

    # Force loop with F_d = 0: the cylinder turns transparent and the car is the
    # passive suspension; the valve was sized for exactly this bump's flow.
    loop = simulate(hplant, force_loop(hplant, k_p=300.0, period=period), road, dt=dt)
    assert np.all(np.isfinite(loop.states))
    # Measured: body-accel RMS within 0.3 % (C) and 0.5 % (bump) of the passive car;
    # 2 % leaves room for the force error of a few kN during the bump.
    assert _rms(loop.signal("body_accel")) == pytest.approx(_rms(ref.signal("body_accel")),
                                                           rel=0.02)
    assert _rms(loop.signal("suspension_deflection")) == pytest.approx(
        _rms(ref.signal("suspension_deflection")), rel=0.02)
    assert np.max(np.abs(loop.signal("actuator_force"))) < 0.1 * 5580 * G
    p = np.concatenate([loop.signal("chamber_pressure_1"), loop.signal("chamber_pressure_2")])
    assert p.min() > 0.0 and p.max() < 2.5e7
    assert np.mean(loop.signal("saturated")) < 0.01


def test_custom_parameters_flow_through():
    act = dataclasses.replace(ActuatorParams.paper(), static_load_share=0.5)
    plant = hydraulic_quarter_car(actuator=act)
    y = plant.evaluate_outputs(plant.x_eq, plant.u_eq)
    assert y["total_actuator_force"] == pytest.approx(0.5 * 5580 * G, rel=1e-9)
    assert plant.params["actuator"] is act
