"""Tests of the two-chamber valve-cylinder model (paper (11)-(12), (17)-(18)).

References: Table 4 typed in here, closed forms (orifice law, bulk-modulus law,
check-valve balance, oil-spring stiffness, force envelope) and scipy
integrations of the model against them.
"""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from suspension_ocp.exceptions import ParameterError
from suspension_ocp.models.coupled import hydraulic_quarter_car
from suspension_ocp.models.hydraulic.chamber import (
    check_valve_margin,
    hydraulic_function,
    operating_point,
    valve_coefficients,
)
from suspension_ocp.models.hydraulic.params import ActuatorParams
from suspension_ocp.params import VehicleParams

G = 9.80665


@pytest.fixture(scope="module")
def act() -> ActuatorParams:
    return ActuatorParams.paper()


@pytest.fixture(scope="module")
def veh() -> VehicleParams:
    return VehicleParams.paper()


def _eval(fun: ca.Function, *args: float) -> dict[str, float]:
    out = fun(*args)
    return {n: float(v) for n, v in zip(fun.name_out(), out)}


def test_envelope_closed_form(act, veh):
    op = operating_point(veh, act)
    push, pull = 5.67e-3 * 2.5e7, 1.26e-3 * 2.5e7  # A1 p_s, A2 p_s
    weight = 5580 * G
    # Exact arithmetic on the same numbers: 1e-12 relative covers rounding.
    assert op.max_push_force == pytest.approx(push, rel=1e-12)
    assert op.max_pull_force == pytest.approx(pull, rel=1e-12)
    assert op.static_force == pytest.approx(weight, rel=1e-12)
    assert op.push_authority == pytest.approx(push - weight, rel=1e-12)
    assert op.pull_authority == pytest.approx(pull + weight, rel=1e-12)
    # docs/paper-reading.md: about +/-86 kN either way, static load pressure ~9.6 MPa.
    assert 85e3 < op.pull_authority < op.push_authority < 88e3
    assert op.load_pressure == pytest.approx(weight / 5.67e-3, rel=1e-9)


def test_operating_point_errors(act, veh):
    heavy = dataclasses.replace(veh, sprung_mass=20000.0)  # 196 kN > A1 p_s = 141.75 kN
    with pytest.raises(ParameterError, match="inside the cylinder envelope"):
        operating_point(heavy, act)
    short = dataclasses.replace(act, stroke=0.2)  # stroke/2 = 0.1 m < 0.11 m travel
    with pytest.raises(ParameterError, match="stroke must be >="):
        operating_point(veh, short)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_steady_flows_follow_orifice_equation(act, sign):
    f = hydraulic_function(act)
    x_v = sign * 0.6 * act.spool_travel
    p1, p2 = 1.0e7, 6.0e6  # every land drop >= 6 MPa, far outside the 1 MPa core
    k = 0.7 * 0.0845 * x_v * math.sqrt(2 / 860)  # C_d w x_v sqrt(2/rho)
    if sign > 0:  # (11)-(12): supply -> 1, 2 -> return
        q1_ref, q2_ref = k * math.sqrt(2.5e7 - p1), k * math.sqrt(p2)
    else:  # retraction: 1 -> return, supply -> 2 (both flows negative)
        q1_ref, q2_ref = k * math.sqrt(p1), k * math.sqrt(2.5e7 - p2)
    leak = 2e-13 * (p1 - p2)
    # The piston velocities that make each chamber steady, (17) and (18) with dp = 0.
    v1 = (q1_ref - leak) / 5.67e-3
    v2 = (q2_ref - leak) / 1.26e-3
    out1 = _eval(f, 0.0, v1, x_v, p1, p2, x_v)
    out2 = _eval(f, 0.0, v2, x_v, p1, p2, x_v)
    # Away from the smoothing the model is the orifice law to rounding: 1e-9 relative.
    assert out1["valve_flow_1"] == pytest.approx(q1_ref, rel=1e-9)
    assert out1["valve_flow_2"] == pytest.approx(q2_ref, rel=1e-9)
    # Steady chambers: dp/dt vanishes to rounding of beta/V * q (~1e8 Pa/s scale).
    scale = 7e8 / 8.5875e-4 * abs(q1_ref)
    assert abs(out1["pressure_rate_1"]) < 1e-9 * scale
    assert abs(out2["pressure_rate_2"]) < 1e-9 * scale
    assert out1["relief_flow_1"] == out1["makeup_flow_1"] == 0.0


def test_trapped_oil_follows_bulk_modulus_law(act):
    # Critically lapped valve at null, no leakage: both chambers are sealed.
    sealed = dataclasses.replace(act, spool_underlap=0.0, internal_leakage=0.0)
    f = hydraulic_function(sealed)
    amp, om = 1.0e-3, 2 * np.pi * 3.0
    p0 = 1.25e7

    def rhs(t, p):
        xp, vp = amp * np.sin(om * t), amp * om * np.cos(om * t)
        o = f(xp, vp, 0.0, p[0], p[1], 0.0)
        return [float(o[1]), float(o[2])]

    t = np.linspace(0, 0.5, 501)
    sol = solve_ivp(rhs, (0, 0.5), [p0, p0], t_eval=t, rtol=1e-11, atol=1e-3, method="DOP853")
    xp = amp * np.sin(om * t)
    v1, v2 = 8.5875e-4 + 5.67e-3 * xp, 3.075e-4 - 1.26e-3 * xp
    p1_ref = p0 + 7e8 * np.log(8.5875e-4 / v1)  # d p = -beta dV / V, integrated
    p2_ref = p0 + 7e8 * np.log(3.075e-4 / v2)
    # Integrator tolerance 1e-11: 1e-7 relative is a wide bound.
    assert np.max(np.abs(sol.y[0] - p1_ref)) < 1e-7 * p0
    assert np.max(np.abs(sol.y[1] - p2_ref)) < 1e-7 * p0
    # The linear law p0 - beta dV/V0 holds to second order in dV/V0 (here <= 0.66 %):
    # beta (dV/V0)^2 / 2 = 15 kPa for chamber 1.
    lin1 = p0 - 7e8 * (v1 - 8.5875e-4) / 8.5875e-4
    assert np.max(np.abs(sol.y[0] - lin1)) < 0.5 * 7e8 * (5.67e-3 * amp / 8.5875e-4) ** 2 * 1.01
    # Hydraulic stiffness: dF/dx_p of the trapped oil matches valve_coefficients.
    op = operating_point(VehicleParams.paper(), act)
    k_h = valve_coefficients(sealed, op)["hydraulic_stiffness [N/m]"]
    k_ref = 7e8 * (5.67e-3**2 / 8.5875e-4 + 1.26e-3**2 / 3.075e-4)
    assert k_h == pytest.approx(k_ref, rel=1e-12)
    i = 5  # t = 5 ms, xp = 94 um: stiffness from the simulated force change
    f_press = 5.67e-3 * sol.y[0, i] - 1.26e-3 * sol.y[1, i] - (5.67e-3 - 1.26e-3) * p0
    # Secant vs tangent over a 0.1 % volume change: within 0.2 %.
    assert -f_press / xp[i] == pytest.approx(k_ref, rel=2e-3)


def _rk4_hydraulics(act: ActuatorParams, command: float, v_p: float, x0, dt: float, n: int):
    f = hydraulic_function(act)
    z = ca.SX.sym("z", 3)

    def rhs(s):
        o = f(0.0, v_p, s[0], s[1], s[2], command)
        return ca.vertcat(o[0], o[1], o[2])

    k1 = rhs(z)
    k2 = rhs(z + dt / 2 * k1)
    k3 = rhs(z + dt / 2 * k2)
    k4 = rhs(z + dt * k3)
    step = ca.Function("step", [z], [z + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    traj = step.mapaccum("traj", n)
    return np.array(traj(x0)).T


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_max_force_against_stalled_piston(act, veh, direction):
    op = operating_point(veh, act)
    x0 = [op.spool_position, op.chamber_pressure_1, op.chamber_pressure_2]
    # Fixed-step RK4 at the recommended 1e-4 s (the simulator's integrator), 60 ms.
    traj = _rk4_hydraulics(act, direction * act.spool_travel, 0.0, x0, 1e-4, 600)
    assert np.all(np.isfinite(traj))
    force = 5.67e-3 * traj[:, 1] - 1.26e-3 * traj[:, 2]
    push, pull = 5.67e-3 * 2.5e7, -1.26e-3 * 2.5e7
    if direction > 0:
        # Approaches A1 p_s: the leakage balance leaves ~1 kPa below supply, so 0.1 %.
        assert force[-1] == pytest.approx(push, rel=1e-3)
        assert force.max() <= push  # never exceeded
    else:
        assert force[-1] == pytest.approx(pull, rel=1e-3)
        assert force.min() >= pull
    # No chamber leaves [p_o, p_s] through the valve alone.
    assert traj[:, 1:].min() >= 0.0 and traj[:, 1:].max() <= 2.5e7


@pytest.mark.parametrize("velocity", [-3.558, -1.0, 2.0])
def test_check_valves_hold_pressure_margin(act, velocity):
    # Closed, critically lapped valve and no leakage: all flow goes through the check
    # valves. Chamber 1 shrinks for v < 0 (relief), chamber 2 grows (make-up).
    sealed = dataclasses.replace(act, spool_underlap=0.0, internal_leakage=0.0)
    f = hydraulic_function(sealed)

    def rhs(t, p):
        o = f(0.0, velocity, 0.0, p[0], p[1], 0.0)
        return [float(o[1]), float(o[2])]

    sol = solve_ivp(rhs, (0, 0.05), [1.25e7, 1.25e7], rtol=1e-10, atol=1e-2, method="LSODA")
    g, band = 3.0e-6, 1.0e5
    over = 2.5e7 + band + abs(velocity) / g  # g A (p - p_s - delta) = A |v|
    under = 0.0 - band - abs(velocity) / g
    p_hi, p_lo = (sol.y[0, -1], sol.y[1, -1]) if velocity < 0 else (sol.y[1, -1], sol.y[0, -1])
    # Settled (the relaxation rate is >= 1e4 1/s over 50 ms): 1e-6 relative.
    assert p_hi == pytest.approx(over, rel=1e-6)
    assert p_lo == pytest.approx(under, abs=1e-6 * 2.5e7)
    m = check_valve_margin(sealed, velocity)
    assert sol.y.max() <= 2.5e7 + m and sol.y.min() >= -m


def test_valve_coefficients_closed_forms(act, veh):
    op = operating_point(veh, act)
    c = valve_coefficients(act, op)
    n = 1.26 / 5.67
    pl = op.load_pressure
    kq = 0.7 * 0.0845 * math.sqrt(2 * (2.5e7 - pl) / (860 * (1 + n**3)))
    assert c["flow_gain [m^2/s]"] == pytest.approx(kq, rel=1e-12)
    m_red = 5580 * 460 / (5580 + 460)
    k_h = 7e8 * (5.67e-3**2 / 8.5875e-4 + 1.26e-3**2 / 3.075e-4)
    assert c["hydraulic_natural_frequency [Hz]"] == pytest.approx(
        math.sqrt(k_h / m_red) / (2 * math.pi), rel=1e-12)
    # Near null the ideal valve's K_c vanishes: the leakage C_t dominates K_ce.
    assert c["flow_pressure_coefficient [m^3/(s Pa)]"] < 0.1 * c[
        "total_flow_pressure_coefficient [m^3/(s Pa)]"]


def test_operating_point_is_an_equilibrium(act, veh):
    op = operating_point(veh, act)
    f = hydraulic_function(act, static_force=op.static_force)
    out = _eval(f, 0.0, 0.0, op.spool_position, op.chamber_pressure_1, op.chamber_pressure_2,
                op.spool_position)
    # Pressure rates scale: beta/V * full-valve flow ~ 1.6e10 Pa/s; residual <= 1e-9 of it.
    assert abs(out["pressure_rate_1"]) < 1e-9 * 1.6e10
    assert abs(out["pressure_rate_2"]) < 1e-9 * 1.6e10
    assert abs(out["force"]) < 1e-9 * op.static_force
    assert out["pressure_force"] == pytest.approx(5580 * G, rel=1e-9)
    # The null bridge keeps both chambers near p_s/2 (the load sits near the envelope's
    # midpoint); the spool balancing leakage and bridge is far inside the underlap.
    assert 0.45 * 2.5e7 < op.chamber_pressure_1 < op.chamber_pressure_2 < 0.55 * 2.5e7
    assert abs(op.spool_position) < act.spool_underlap


def test_light_car_finds_its_equilibrium(act, veh):
    # The MathWorks quarter car (sprung 300 kg, unsprung 60 kg, k_s 16 kN/m, c_s 1000 N s/m,
    # k_t 190 kN/m, no tire damping) on the default actuator: F_0 = 2.94 kN is 2 % of the
    # push envelope, so the chambers sit far from the paper's p_s/2 (p_1 ~ 5 MPa, p_2 ~ 20 MPa)
    # and the Newton Jacobian's spool column is ~1e4 times its pressure columns.
    car = dataclasses.replace(
        veh, sprung_mass=300.0, unsprung_mass=60.0, suspension_stiffness=16e3,
        suspension_damping=1000.0, tire_stiffness=190e3, tire_damping=0.0,
    )
    plant = hydraulic_quarter_car(car, act)
    x, u = plant.x_eq, plant.u_eq
    p1 = x[plant.state_index("chamber_pressure_1")]
    p2 = x[plant.state_index("chamber_pressure_2")]
    assert 0.0 < p1 < 2.5e7 and 0.0 < p2 < 2.5e7
    # The cylinder carries the body: A1 p_1 - A2 p_2 = m_s g (Table 4 areas).
    assert 5.67e-3 * p1 - 1.26e-3 * p2 == pytest.approx(300.0 * G, rel=1e-9)
    xdot = np.array(plant.dynamics(x, u, [0.0, 0.0])).ravel()
    rate = dict(zip(plant.state_names, xdot))
    # At rest on a flat road the deflection rates vanish exactly, and the spool sits at
    # its command. The accelerations are the force balance over the masses: to 1e-9 of
    # m_s g, as the force itself, i.e. 1e-9 g on the body and 1e-9 g m_s/m_u on the wheel.
    assert rate["suspension_deflection [m]"] == 0.0 and rate["tire_deflection [m]"] == 0.0
    assert rate["spool_position [m]"] == 0.0
    assert abs(rate["body_velocity [m/s]"]) <= 1e-9 * G
    assert abs(rate["wheel_velocity [m/s]"]) <= 1e-9 * G * 300.0 / 60.0
    # Pressure rates: a drift below 1e-9 p_s per second moves the pressures by less than
    # 1e-7 p_s (2.5 Pa) over a 100 s run, invisible at the 1e-6 of any reported figure.
    for name in ("chamber_pressure_1 [Pa]", "chamber_pressure_2 [Pa]"):
        assert abs(rate[name]) <= 1e-9 * 2.5e7, name
