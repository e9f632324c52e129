"""Tests of the quarter car coupled with the hydraulic cylinder (sections 2.1 + 2.3).

References: Table 4 numbers, the ideal-force quarter car (passive suspension),
the cylinder force A1 p_1 - A2 p_2, the first-order valve and the check-valve
balance in closed form, a hand-built 2-DOF mass-spring model with the
closed-form oil stiffness, and the RK4 stability polynomial.
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest

from suspension_ocp.control.force_loop import force_loop
from suspension_ocp.control.passive import passive
from suspension_ocp.exceptions import SimulationError
from suspension_ocp.models.coupled import (
    actuator_report,
    hydraulic_quarter_car,
    stiffness_survey,
)
from suspension_ocp.models.hydraulic.chamber import check_valve_margin
from suspension_ocp.models.hydraulic.params import ActuatorParams
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.road import bump_road, iso8608_road
from suspension_ocp.sim.simulate import simulate

G = 9.80665


SI_UNITS = {"m", "m/s", "m/s^2", "N", "Pa", "m^3/s"}
"""The units the coupled plant's signals can have (SI, no prefixes)."""

UNIT_OF_QUANTITY = (
    ("pressure", "Pa"), ("force", "N"), ("tire_load", "N"), ("accel", "m/s^2"),
    ("velocity", "m/s"), ("flow", "m^3/s"), ("deflection", "m"), ("displacement", "m"),
    ("position", "m"), ("command", "m"),
)
"""What each kind of signal is measured in, by the word its name ends on."""


def test_labels_carry_si_units(hplant):
    labels = hplant.state_names + hplant.input_names + hplant.output_names
    for label in labels:
        match = re.fullmatch(r"([a-z0-9_]+) \[([^\]]+)\]", label)
        assert match, f"{label!r} is not 'name [unit]'"
        name, unit = match.groups()
        assert unit in SI_UNITS, label
        kinds = [u for word, u in UNIT_OF_QUANTITY if word in name]
        assert kinds and unit == kinds[0], label
    assert len(set(hplant.output_names)) == len(hplant.output_names)
    assert len(set(hplant.state_names)) == len(hplant.state_names)


def _random_states(hplant, rng, n):
    # Around the operating point: deflections of cm, velocities of m/s, spool within
    # its travel, pressures within +/-4 MPa (all inside [p_o, p_s]).
    for _ in range(n):
        yield hplant.x_eq + np.concatenate([rng.normal(0, [0.01, 0.005, 0.3, 0.5]),
                                            rng.uniform(-1, 1, 3) * [1.5e-3, 4e6, 4e6]])


def test_outputs_are_the_physics_of_the_states(hplant):
    # Table 4: A1 = 5.67e-3 m^2, A2 = 1.26e-3 m^2, m_s = 5580 kg; B_p and tau_v are the
    # documented defaults (1500 N s/m, 2 ms).
    a1, a2, ms, b_p, tau_v = 5.67e-3, 1.26e-3, 5580.0, 1500.0, 2e-3
    rng = np.random.default_rng(35)
    for x in _random_states(hplant, rng, 20):
        state = dict(zip(hplant.state_names, x))
        command = rng.uniform(-1.5e-3, 1.5e-3)
        w = rng.normal(0, [0.01, 0.5])
        y = hplant.evaluate_outputs(x, [command], w)
        rate = dict(zip(hplant.state_names, np.array(hplant.dynamics(x, [command], w)).ravel()))
        p1, p2 = state["chamber_pressure_1 [Pa]"], state["chamber_pressure_2 [Pa]"]
        v_p = state["body_velocity [m/s]"] - state["wheel_velocity [m/s]"]
        assert y["chamber_pressure_1"] == p1 and y["chamber_pressure_2"] == p2
        assert y["spool_position"] == state["spool_position [m]"]
        assert y["piston_velocity"] == pytest.approx(v_p, rel=1e-12, abs=1e-15)
        assert y["suspension_deflection"] == state["suspension_deflection [m]"]
        total = a1 * p1 - a2 * p2
        # Same products in another order: rounding of the ~60 kN terms, 1e-12 relative.
        assert y["total_actuator_force"] == pytest.approx(total, rel=1e-12)
        assert y["load_pressure"] == pytest.approx(p1 - a2 / a1 * p2, rel=1e-12)
        assert y["actuator_force"] == pytest.approx(total - b_p * v_p - ms * G,
                                                    rel=1e-12, abs=1e-12 * ms * G)
        # Inside [p_o, p_s] the check valves are shut.
        assert y["check_valve_flow"] == 0.0
        # The spool state follows the first-order valve (command inside the travel).
        assert rate["spool_position [m]"] == pytest.approx(
            (command - state["spool_position [m]"]) / tau_v, rel=1e-12)


def test_check_valve_flow_closed_form(hplant):
    # Relief on chamber 1 at p_s + 1 MPa and make-up on chamber 2 at p_o - 1 MPa, both
    # beyond the 2 delta = 0.2 MPa opening band: g A_i (|p - bound| - delta), with the
    # documented g = 3e-6 m/(s Pa) and delta = 0.1 MPa.
    g, delta = 3e-6, 1e5
    x = hplant.x_eq.copy()
    i1, i2 = hplant.state_index("chamber_pressure_1"), hplant.state_index("chamber_pressure_2")
    for p1, p2, ref in (
        (2.5e7 + 1e6, 1.2e7, g * 5.67e-3 * (1e6 - delta)),
        (1.2e7, -1e6, g * 1.26e-3 * (1e6 - delta)),
        (2.5e7 + 1e6, -1e6, g * (5.67e-3 + 1.26e-3) * (1e6 - delta)),
    ):
        x[i1], x[i2] = p1, p2
        y = hplant.evaluate_outputs(x, hplant.u_eq)
        assert y["check_valve_flow"] == pytest.approx(ref, rel=1e-12)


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
    # Same equations of motion and the same first outputs, at the same positions, as the
    # ideal-force plant with u = the cylinder's increment.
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
        y_h = np.array(hplant.outputs(x, hplant.u_eq, w)).ravel()
        y_q = np.array(qc.outputs(x[:4], [force], w)).ravel()
        for i, label in enumerate(qc.output_names):
            assert hplant.output_index(label) == i
            assert y_h[i] == pytest.approx(y_q[i], rel=1e-12, abs=1e-9), label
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


def test_stiffness_survey_finds_the_check_valve_mode(hplant):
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
    # Why explicit RK4 needs 0.1 ms here: its stability polynomial over the survey's
    # eigenvalues is within the unit disc at 1e-4 s and outside it at 2e-4 s.
    lam = stiffness_survey(hplant)["stress"]
    for dt, stable in ((1e-4, True), (2e-4, False)):
        z = lam * dt
        assert np.all(np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24) <= 1.0) == stable
    with pytest.raises(SimulationError, match="not a hydraulic quarter car"):
        stiffness_survey(quarter_car())


def test_actuator_report(hplant):
    rep = actuator_report()
    # Table 4: A1 p_s = 141.75 kN, A2 p_s = 31.5 kN; m_s g = 54.72 kN.
    assert rep["max_push_force [N]"] == pytest.approx(141750.0, rel=1e-12)
    assert rep["max_pull_force [N]"] == pytest.approx(31500.0, rel=1e-12)
    assert rep["push_authority [N]"] == pytest.approx(141750.0 - 5580 * G, rel=1e-12)
    assert rep["pull_authority [N]"] == pytest.approx(31500.0 + 5580 * G, rel=1e-12)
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
    # passive suspension; the valve was sized for exactly this bump's flow, so the loop
    # must sample fast enough to keep the spool inside its travel there: at the designs'
    # 0.5 ms it saturates 2 % of the bump (peak force error 43 kN, accel RMS -2.4 %,
    # docs/simulation.md), at 0.25 ms it does not.
    fast = 2.5e-4
    loop = simulate(hplant, force_loop(hplant, k_p=300.0, period=fast), road, dt=fast)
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
