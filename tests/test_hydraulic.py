"""Tests of the valve-controlled asymmetric cylinder (paper section 2.3, (11)-(25)).

Reference values come from Table 4 typed in here, closed forms (orifice law,
bulk-modulus law, check-valve balance, textbook symmetric valve), an independent
scipy simulation of the passive quarter car and the paper's printed coefficients.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy import signal
from scipy.integrate import solve_ivp

from suspension_ocp.exceptions import ParameterError
from suspension_ocp.models.hydraulic import (
    ActuatorParams,
    bump_deflection_velocity,
    check_valve_margin,
    derive_reduced_coefficients,
    hydraulic_function,
    manifold_chamber_pressures,
    operating_point,
    printed_reduced_coefficients,
    reduced_load_flow,
    reduced_load_pressure_rate,
    signed_sqrt,
    size_port_area_gradient,
    smooth_clip,
    smooth_ramp,
    valve_coefficients,
)
from suspension_ocp.params import VehicleParams, write_toml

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


# --------------------------------------------------------------------------- params


def test_table4_values(act):
    # Table 4 of the paper, typed in.
    assert act.discharge_coefficient == 0.7
    assert act.oil_density == 860.0
    assert act.bulk_modulus == 7.0e8
    assert act.piston_area == 5.67e-3
    assert act.annulus_area == 1.26e-3
    assert act.supply_pressure == 2.5e7
    assert act.return_pressure == 0.0
    # Every field documents its unit and source.
    for f in dataclasses.fields(act):
        assert f.metadata["unit"] and len(f.metadata["source"]) > 10, f.name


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


def test_validation_errors(act):
    with pytest.raises(ParameterError, match="annulus_area must be <= piston_area"):
        dataclasses.replace(act, annulus_area=6e-3)
    with pytest.raises(ParameterError, match="bulk_modulus must be > 0"):
        dataclasses.replace(act, bulk_modulus=-1.0)
    with pytest.raises(ParameterError, match="static_load_share"):
        dataclasses.replace(act, static_load_share=1.5)
    with pytest.raises(ParameterError, match="chamber_volume_2 must be >"):
        dataclasses.replace(act, chamber_volume_2=1e-4)  # < A2 * stroke/2 = 1.575e-4
    with pytest.raises(ParameterError, match="return_pressure must be < supply_pressure"):
        dataclasses.replace(act, return_pressure=3e7)
    with pytest.raises(ParameterError, match="unknown actuator parameter"):
        ActuatorParams.from_dict({"spool_diameter": 0.01})


def test_toml_round_trip(act, tmp_path):
    path = write_toml(tmp_path / "act.toml", act)
    assert ActuatorParams.from_toml(path) == act
    partial = tmp_path / "partial.toml"
    partial.write_text("[actuator]\nvalve_time_constant = 0.004\n", encoding="utf-8")
    assert ActuatorParams.from_toml(partial) == dataclasses.replace(act, valve_time_constant=0.004)
    shipped = Path(__file__).parents[1] / "suspension_ocp" / "data" / "actuator_default.toml"
    assert ActuatorParams.from_toml(shipped) == ActuatorParams.default()


def test_operating_point_errors(act, veh):
    heavy = dataclasses.replace(veh, sprung_mass=20000.0)  # 196 kN > A1 p_s = 141.75 kN
    with pytest.raises(ParameterError, match="inside the cylinder envelope"):
        operating_point(heavy, act)
    short = dataclasses.replace(act, stroke=0.2)  # stroke/2 = 0.1 m < 0.11 m travel
    with pytest.raises(ParameterError, match="stroke must be >="):
        operating_point(veh, short)


# --------------------------------------------------------------------------- sizing


def test_valve_sized_for_the_bump(act, veh):
    # Independent reference: the passive quarter car built here by hand and run with
    # scipy.signal.lsim (input: the analytic road velocity of (10) at 10 m/s).
    ms, mu, ks, cs, kt, ct = 5580.0, 460.0, 5.8e6, 8.7e3, 1.96e6, 7.0e3
    a_mat = np.array([
        [0, 0, 1, -1],
        [0, 0, 0, 1],
        [-ks / ms, 0, -cs / ms, cs / ms],
        [ks / mu, -kt / mu, cs / mu, -(cs + ct) / mu],
    ])
    b_mat = np.array([[0.0], [-1.0], [0.0], [ct / mu]])
    c_mat = np.array([[0.0, 0.0, 1.0, -1.0]])
    t = np.arange(0.0, 1.06, 5e-6)
    om = 2 * np.pi * 10.0 / 0.6
    dzr = np.where(t <= 0.06, 0.055 * om * np.sin(om * t), 0.0)
    _, y, _ = signal.lsim((a_mat, b_mat, c_mat, np.zeros((1, 1))), dzr, t)
    v_ref = float(np.max(np.abs(y)))
    # lsim interpolates the input linearly over 5 us steps: error far below 1e-4.
    assert bump_deflection_velocity(veh) == pytest.approx(v_ref, rel=1e-4)
    # Closed form of (11) at full spool and p_s/2: w = A1 v / (C_d x_max sqrt(2 dp / rho)).
    w_ref = 5.67e-3 * v_ref / (0.7 * 2e-3 * math.sqrt(2 * 1.25e7 / 860))
    assert size_port_area_gradient(act, velocity=v_ref, pressure_drop=1.25e7) == pytest.approx(
        w_ref, rel=1e-12
    )
    # The default is that value rounded to three digits (0.0845 m): within 0.1 %.
    assert act.port_area_gradient == pytest.approx(w_ref, rel=1e-3)
    op = operating_point(veh, act)
    assert op.max_velocity == pytest.approx(v_ref, rel=1e-3)


# --------------------------------------------------------------------------- smoothing


@pytest.mark.parametrize("width", [1e-5, 1.0, 3e6])
def test_smooth_ramp_is_c2_and_exact_outside(width):
    x = ca.SX.sym("x")
    r = smooth_ramp(x, width)
    f = ca.Function("f", [x], [r, ca.jacobian(r, x), ca.hessian(r, x)[0]])
    for s in (1.0 + 1e-9, 1.5, 7.0):
        v, d, h = (float(q) for q in f(s * width))
        assert v == s * width and d == 1.0 and h == 0.0  # exact branch
        v, d, h = (float(q) for q in f(-s * width))
        assert v == 0.0 and d == 0.0 and h == 0.0
    # Value, slope and curvature continuous at the band edges (from inside, 1e-9 in).
    for edge, (v_out, d_out) in ((1.0, (width, 1.0)), (-1.0, (0.0, 0.0))):
        v, d, h = (float(q) for q in f(edge * width * (1 - 1e-9)))
        assert v == pytest.approx(v_out, abs=1e-8 * width)
        assert d == pytest.approx(d_out, abs=1e-8)
        assert h * width == pytest.approx(0.0, abs=1e-8)
    grid = np.linspace(-2, 2, 401) * width
    vals = np.array([float(f(g)[0]) for g in grid])
    assert np.all(vals >= 0) and np.all(np.diff(vals) >= 0)  # nonnegative, monotone


def test_signed_sqrt_exact_odd_monotone():
    t = 1e6
    x = ca.SX.sym("x")
    s = signed_sqrt(x, t)
    f = ca.Function("f", [x], [s, ca.jacobian(s, x)])
    for dp in (1e6, 2.5e6, 1.2e7, 2.5e7):
        # Outside the laminar core the root is the exact orifice root.
        assert float(f(dp)[0]) == pytest.approx(math.sqrt(dp), rel=1e-15)
        assert float(f(-dp)[0]) == pytest.approx(-math.sqrt(dp), rel=1e-15)
    grid = np.linspace(-3e6, 3e6, 2001)
    vals = np.array([float(f(g)[0]) for g in grid])
    slopes = np.array([float(f(g)[1]) for g in grid])
    assert np.allclose(vals, -vals[::-1], rtol=0, atol=1e-9)  # odd
    assert np.all(slopes > 0) and np.all(np.isfinite(slopes))  # strictly increasing
    assert float(f(0.0)[1]) == pytest.approx(45 / 32 / math.sqrt(t), rel=1e-12)


def test_smooth_clip_never_beyond_limit():
    u = ca.SX.sym("u")
    f = ca.Function("f", [u], [smooth_clip(u, 2e-3, 4e-5)])
    grid = np.linspace(-1e-2, 1e-2, 4001)
    vals = np.array([float(f(g)) for g in grid])
    assert vals.max() <= 2e-3 and vals.min() >= -2e-3
    inside = np.abs(grid) <= 2e-3 - 4e-5
    assert np.array_equal(vals[inside], grid[inside])  # exact in the working range


# --------------------------------------------------------------------------- flows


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


# --------------------------------------------------------------------------- reduced form


def test_reduced_coefficients_follow_from_two_chamber_model():
    rng = np.random.default_rng(20240611)
    base = ActuatorParams.paper()
    for _ in range(5):
        a1 = rng.uniform(3e-3, 8e-3)
        a2 = a1 * rng.uniform(0.1, 0.9)
        act = dataclasses.replace(
            base,
            piston_area=a1,
            annulus_area=a2,
            chamber_volume_1=rng.uniform(1.1, 2.0) * a1 * 0.125,
            chamber_volume_2=rng.uniform(1.1, 2.0) * a2 * 0.125,
            internal_leakage=rng.uniform(0, 1e-12),
            external_leakage=rng.uniform(0, 1e-13),
        )
        printed = printed_reduced_coefficients(act)
        for direction, key in (("extend", "supply_coefficient_extend"),
                               ("retract", "supply_coefficient_retract")):
            d = derive_reduced_coefficients(act, direction=direction)
            # Same algebra along two routes: agreement to rounding, 1e-12 relative.
            assert d["effective_area"] == pytest.approx(act.piston_area, rel=1e-12)
            assert d["total_volume"] == pytest.approx(printed["total_volume"], rel=1e-12)
            assert d["leakage_coefficient"] == pytest.approx(
                printed["leakage_coefficient"], rel=1e-12, abs=1e-30)
            assert d["supply_coefficient"] == pytest.approx(printed[key], rel=1e-12, abs=1e-30)


def test_symmetric_limit_is_textbook_four_way_valve():
    # n = 1 (double-rod cylinder) and no leakage: V_t = V_a + V_b, C_t = C_1 = C_2 = 0 and
    # q_L = C_d w x_v sqrt((p_s - p_L)/rho) (e.g. Merritt, Hydraulic Control Systems).
    act = dataclasses.replace(
        ActuatorParams.paper(), annulus_area=5.67e-3, chamber_volume_2=8.5875e-4,
        internal_leakage=0.0, external_leakage=0.0,
    )
    c = printed_reduced_coefficients(act)
    assert c["total_volume"] == pytest.approx(2 * 8.5875e-4, rel=1e-12)
    assert c["leakage_coefficient"] == c["supply_coefficient_extend"] == 0.0
    assert c["supply_coefficient_retract"] == 0.0
    p1, p2 = manifold_chamber_pressures(act, 6e6)
    assert (p1, p2) == pytest.approx(((2.5e7 + 6e6) / 2, (2.5e7 - 6e6) / 2), rel=1e-12)
    x, pl = ca.SX.sym("x"), ca.SX.sym("pl")
    q = ca.Function("q", [x, pl], [reduced_load_flow(act, x, pl)])
    for x_v, p_l in ((1e-3, 6e6), (2e-3, -4e6), (-1e-3, 6e6)):
        sign = 1.0 if x_v > 0 else -1.0
        ref = 0.7 * 0.0845 * x_v * math.sqrt((2.5e7 - sign * p_l) / 860)
        assert float(q(x_v, p_l)) == pytest.approx(ref, rel=1e-12)
    op = operating_point(VehicleParams.paper(), act)
    kq = valve_coefficients(act, op)["flow_gain [m^2/s]"]
    assert kq == pytest.approx(0.7 * 0.0845 * math.sqrt((2.5e7 - op.load_pressure) / 860),
                               rel=1e-12)
    # Reduced stiffness 4 beta A^2 / V_t equals the two-chamber one for n = 1, V_a = V_b.
    coeff = valve_coefficients(act, op)
    assert coeff["reduced_hydraulic_stiffness [N/m]"] == pytest.approx(
        coeff["hydraulic_stiffness [N/m]"], rel=1e-12)


def test_reduced_and_two_chamber_models_agree_on_the_manifold():
    # Regime: spool of one sign well outside the underlap, drops above the (here
    # 10 kPa) transition, no leakage, piston at mid-stroke moving at 1 m/s.
    act = dataclasses.replace(ActuatorParams.paper(), internal_leakage=0.0,
                              orifice_transition_pressure=1e4)
    f = hydraulic_function(act)
    x, pl = ca.SX.sym("x"), ca.SX.sym("pl")
    red = ca.Function("red", [x, pl], [reduced_load_pressure_rate(act, x, 1.0, pl)])
    n, kv, q = act.area_ratio, act.valve_flow_constant, act.piston_area * 1.0

    def x_v(t):
        return 2e-3 * (0.6 + 0.2 * np.sin(2 * np.pi * 5.0 * t))

    def two(t, p):
        o = f(0.0, 1.0, x_v(t), p[0], p[1], x_v(t))
        return [float(o[1]), float(o[2])]

    # Steady state of (19) with q_L = A1 v: p_L = p_s - (1+n^3) (A1 v / (K x_v))^2.
    pl0 = 2.5e7 - (1 + n**3) * (q / (kv * x_v(0.0))) ** 2
    t = np.linspace(0, 0.4, 801)
    s2 = solve_ivp(two, (0, 0.4), list(manifold_chamber_pressures(act, pl0)), t_eval=t,
                   rtol=1e-9, atol=1.0, method="LSODA")
    s1 = solve_ivp(lambda tt, p: [float(red(x_v(tt), p[0]))], (0, 0.4), [pl0], t_eval=t,
                   rtol=1e-9, atol=1.0, method="LSODA")
    pl_two = s2.y[0] - n * s2.y[1]
    # Measured: 0.03 % of p_s at 5 Hz (0.18 % at 100 Hz); 0.2 % bounds it.
    assert np.max(np.abs(pl_two - s1.y[0])) < 2e-3 * 2.5e7
    # Both swing over ~4.6 MPa, so the agreement is not trivial.
    assert np.ptp(pl_two) > 4e6
    # At a constant spool the two-chamber steady state is the closed form, 1e-9 relative.
    fixed = solve_ivp(lambda tt, p: two(0.0, p), (0, 0.3), [1.2e7, 1.2e7], rtol=1e-11,
                      atol=1e-3, method="LSODA")
    assert fixed.y[0, -1] - n * fixed.y[1, -1] == pytest.approx(pl0, rel=1e-9)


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
