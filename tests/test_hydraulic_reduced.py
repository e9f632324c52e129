"""Tests of the paper's reduced load-pressure form (13)-(16), (19), (23)-(24).

References: the coefficients as printed in the paper, the textbook symmetric
four-way valve (n = 1, e.g. Merritt, Hydraulic Control Systems) and an
independent scipy integration of the two-chamber model on the manifold.
"""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from suspension_ocp.models.hydraulic.chamber import (
    hydraulic_function,
    operating_point,
    valve_coefficients,
)
from suspension_ocp.models.hydraulic.params import ActuatorParams
from suspension_ocp.models.hydraulic.reduced import (
    derive_reduced_coefficients,
    manifold_chamber_pressures,
    printed_reduced_coefficients,
    reduced_load_flow,
    reduced_load_pressure_rate,
)
from suspension_ocp.params import VehicleParams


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
