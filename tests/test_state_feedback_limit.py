"""Tests of synthesis/state_feedback_limit.py: the best worst RMS ratio of any static gain.

References come from outside the module: scipy's Lyapunov solver on the plant's
``C`` and ``D`` rows (the RMS values, ISO 8608's class C level in closed form),
scipy's Riccati solver (the dual LQR of the returned weights, the H2 optimum of
one output), the vehicle parameters (the tire-load row ``k_t``, ``c_t``) and
gains no LMI chose (a grid of the paper's LQR weights, random perturbations).
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
import scipy.linalg as sla
from synthesis_reference import GQ_C, lyap_rms, rows, scipy_lqr

from suspension_ocp.exceptions import SuspensionOCPError, SynthesisError
from suspension_ocp.models.linear import LinearSystem
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.studies.design_file import load_vehicle
from suspension_ocp.synthesis.lqr import paper_lqr
from suspension_ocp.synthesis.lqr_tuning import weight_scales
from suspension_ocp.synthesis.state_feedback_limit import (
    LIMIT_INDICATORS,
    state_feedback_limit,
)

SPEED = 15.0  # m/s
S0 = (2 * math.pi * 0.1) ** 2 * GQ_C * SPEED  # ISO 8608 class C road velocity, one-sided


@pytest.fixture(scope="module", params=["car", "truck"])
def case(request):
    """(vehicle, plant, limit) for the shipped car (no tire damping) and truck (c_t 7 kN s/m)."""
    vehicle = load_vehicle(request.param).vehicle
    sys = quarter_car(vehicle).linearize()
    return vehicle, sys, state_feedback_limit(sys, roughness="C", speed=SPEED)


def _worst(sys, K, passive):
    """Largest RMS ratio to passive of the three indicators (scipy Lyapunov)."""
    rms = lyap_rms(sys, K, S0)
    return max(rms[k] / passive[k] for k in LIMIT_INDICATORS)


def test_the_gain_gives_the_ratios_in_an_independent_lyapunov_evaluation(case):
    vehicle, sys, lim = case
    zero = np.zeros((1, sys.n_states))
    rms, passive = lyap_rms(sys, lim.K, S0), lyap_rms(sys, zero, S0)
    for k in LIMIT_INDICATORS:
        assert lim.rms[k] == pytest.approx(rms[k], rel=1e-7)
        assert lim.passive_rms[k] == pytest.approx(passive[k], rel=1e-7)
        assert lim.ratios[k] == pytest.approx(rms[k] / passive[k], rel=1e-7)
    assert lim.force_rms == pytest.approx(rms["actuator_force"], rel=1e-7)
    assert lim.worst_ratio == pytest.approx(max(lim.ratios.values()), rel=1e-12)
    # the LMI optimum and its gain agree (the certificate is the gain's own value)
    assert lim.lmi_ratio == pytest.approx(lim.worst_ratio, rel=1e-4)
    # the tire load is k_t (z_u - z_r) + c_t dz_u from the vehicle's own figures (its white
    # road-velocity feedthrough -c_t dz_r dropped, the convention of the RMS functions)
    c_tire = np.zeros(sys.n_states)
    c_tire[sys.state_index("tire_deflection")] = vehicle.tire_stiffness
    c_tire[sys.state_index("wheel_velocity")] = vehicle.tire_damping
    P0 = sla.solve_continuous_lyapunov(sys.A, -(S0 / 2) * np.outer(sys.E[:, 1], sys.E[:, 1]))
    assert lim.passive_rms["dynamic_tire_load"] == pytest.approx(
        math.sqrt(c_tire @ P0 @ c_tire), rel=1e-7)


def test_the_dual_weights_give_the_limit_gain_by_riccati(case):
    """KKT: the gain is the LQR of sum_i w_i z_i^2 / p_i, cross term of the accel included."""
    _, sys, lim = case
    passive = lyap_rms(sys, np.zeros((1, sys.n_states)), S0)
    assert sum(lim.weights.values()) == pytest.approx(1.0, abs=1e-12)
    assert all(w >= 0 for w in lim.weights.values())
    n = sys.n_states
    Q, R, N = np.zeros((n, n)), np.zeros((1, 1)), np.zeros((n, 1))
    for k, w in lim.weights.items():
        c, d = rows(sys)[k]
        c, d = c[:, None], d[None, :]
        Q, R, N = (Q + w * c @ c.T / passive[k] ** 2, R + w * d.T @ d / passive[k] ** 2,
                   N + w * c @ d / passive[k] ** 2)
    K = scipy_lqr(sys, Q, R, N)
    assert np.linalg.norm(K - lim.K) <= 1e-4 * np.linalg.norm(lim.K)
    # a binding indicator (weight above 1e-3) sits at the limit, complementary slackness
    for k, w in lim.weights.items():
        if w > 1e-3:
            assert lim.ratios[k] == pytest.approx(lim.worst_ratio, rel=1e-5)


def test_no_lqr_of_the_paper_grid_and_no_nearby_gain_does_better(case):
    _, sys, lim = case
    passive = lyap_rms(sys, np.zeros((1, sys.n_states)), S0)
    scales = weight_scales(sys, roughness="C", speed=SPEED)
    checked = 0
    for q1, q2, q3, q4, r in itertools.product((0.1, 1, 10), (0.1, 1, 10), (1,),
                                               (0.01, 1), (1e-3, 1e-2, 0.1, 1)):
        w = scales.absolute({"q1": q1, "q2": q2, "q3": q3, "q4": q4, "r": r})
        K = paper_lqr(sys, **w).K
        assert _worst(sys, K, passive) >= lim.worst_ratio * (1 - 1e-7)
        checked += 1
    assert checked == 72
    rng = np.random.default_rng(20261215)
    better = 0
    for size in np.repeat([1e-3, 1e-2, 0.1], [67, 67, 66]):
        K = lim.K * (1 + size * rng.standard_normal(lim.K.shape))
        if np.all(np.linalg.eigvals(sys.A - sys.B @ K).real < 0):
            better += _worst(sys, K, passive) < lim.worst_ratio * (1 - 1e-7)
    assert better == 0


def _nonminimum_phase_plant():
    """Two states, a body_accel output with a right-half-plane zero at (sqrt(41) - 3)/2 1/s.

    On the quarter car one indicator alone has no attained limit (see the
    refusal tests); with a zero off the imaginary axis the H2 optimum of one
    output exists and scipy's Riccati solver gives it.
    """
    return LinearSystem(
        A=[[-1.0, 1.0], [0.0, -2.0]], B=[[0.0], [1.0]], E=[[0.0, 1.0], [0.0, 0.5]],
        C=[[-1.0, 0.0], [1.0, 0.0], [0.0, 1.0]], D=[[0.1], [0.0], [0.0]],
        F=np.zeros((3, 2)),
        state_names=("x1 [m]", "x2 [m/s]"), input_names=("force [N]",),
        disturbance_names=("road_height [m]", "road_velocity [m/s]"),
        output_names=("body_accel [m/s^2]", "suspension_deflection [m]",
                      "dynamic_tire_load [N]"),
    )


def test_one_indicator_gives_its_h2_optimum_by_riccati():
    sys = _nonminimum_phase_plant()
    c, d = sys.C[[0]], sys.D[[0]]
    zeros = np.linalg.eigvals(sys.A - sys.B @ c / d)
    assert zeros.real.max() == pytest.approx((math.sqrt(41) - 3) / 2)
    lim = state_feedback_limit(sys, roughness="C", speed=SPEED, indicators=("body_accel",))
    X = sla.solve_continuous_are(sys.A, sys.B, c.T @ c, d.T @ d, s=c.T @ d)
    K = np.linalg.solve(d.T @ d, sys.B.T @ X + d.T @ c)
    e = sys.E[:, 1]
    P0 = sla.solve_continuous_lyapunov(sys.A, -np.outer(e, e))
    # the optimal H2 cost is e^T X e (unit-intensity noise), the passive one c P0 c^T
    ratio = math.sqrt((e @ X @ e) / (c @ P0 @ c.T).item())
    assert 0 < ratio < 1
    assert lim.worst_ratio == pytest.approx(ratio, rel=1e-4)
    assert np.linalg.norm(lim.K - K) <= 1e-3 * np.linalg.norm(K)
    assert lim.weights == {"body_accel": pytest.approx(1.0)}


def test_the_ratios_and_gain_do_not_depend_on_the_road_level(case):
    """The white road's intensity scales every variance alike (S0 is linear in G_q and v)."""
    _, sys, lim = case
    other = state_feedback_limit(sys, roughness="A", speed=5.0)
    assert other.worst_ratio == pytest.approx(lim.worst_ratio, rel=1e-5)
    assert np.linalg.norm(other.K - lim.K) <= 1e-4 * np.linalg.norm(lim.K)
    # RMS scales with sqrt(G_q v): class A is 16 times below class C in G_q(n0)
    scale = math.sqrt((GQ_C / 16) * 5.0 / (GQ_C * SPEED))
    for k in LIMIT_INDICATORS:
        assert other.passive_rms[k] == pytest.approx(lim.passive_rms[k] * scale, rel=1e-7)


def test_a_first_order_solver_finds_the_same_limit(case):
    """SCS (ADMM) against Clarabel (interior point): the limit is the problem's, not a solver's."""
    _, sys, lim = case
    scs = state_feedback_limit(sys, roughness="C", speed=SPEED, solver="scs")
    assert scs.solver == "SCS"
    assert scs.worst_ratio == pytest.approx(lim.worst_ratio, rel=1e-5)


def test_the_summary_names_every_indicator_and_the_limit(case):
    _, _, lim = case
    text = lim.summary()
    assert f"{lim.worst_ratio:.4f}" in text
    for k in LIMIT_INDICATORS:
        assert k in text


@pytest.fixture(scope="module")
def car_sys():
    return quarter_car(load_vehicle("car").vehicle).linearize()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"indicators": ("body_accel", "ride_comfort")},
         "unknown indicator 'ride_comfort'.*body_accel, suspension_deflection, "
         "dynamic_tire_load"),
        ({"indicators": "body_accel"}, r"got the string 'body_accel'.*\('body_accel',\)"),
        ({"indicators": ()}, "at least one"),
        ({"indicators": ("body_accel", "body_accel")}, "repeat"),
        ({"indicators": 3}, "sequence of names"),
        ({"solver": "MOSEK_NOT_HERE"}, "solver must be None"),
        ({"speed": -1.0}, "speed"),
        ({"roughness": "Z"}, "ISO 8608|class|roughness"),
        ({"roughness": -1e-6}, "roughness"),
    ],
)
def test_bad_inputs_raise_a_typed_error_naming_the_argument(car_sys, kwargs, match):
    with pytest.raises(SuspensionOCPError, match=match):
        state_feedback_limit(car_sys, **kwargs)


@pytest.mark.parametrize(
    ("indicators", "match"),
    [
        (("suspension_deflection",), "none of them sees the force.*include body_accel"),
        (("suspension_deflection", "dynamic_tire_load"), "include body_accel"),
        # the car: zeros at 0 and at the wheel-hop invariant point sqrt(k_t / m_u)
        (("body_accel",), "undamped.*add suspension_deflection, dynamic_tire_load"),
    ],
)
def test_indicator_sets_without_an_attained_limit_are_refused(car_sys, indicators, match):
    with pytest.raises(SynthesisError, match=match):
        state_feedback_limit(car_sys, indicators=indicators)


def test_the_refusal_of_accel_alone_names_the_invariant_point(car_sys):
    v = load_vehicle("car").vehicle
    omega = math.sqrt(v.tire_stiffness / v.unsprung_mass)
    with pytest.raises(SynthesisError, match=f"{omega:.4g} rad/s"):
        state_feedback_limit(car_sys, indicators=("body_accel",))


def test_an_unstable_passive_plant_and_a_wrong_sys_are_refused(car_sys):
    bad = _nonminimum_phase_plant()
    unstable = dataclasses.replace(bad, A=[[1.0, 1.0], [0.0, -2.0]])
    with pytest.raises(SynthesisError, match="passive plant.*not stable"):
        state_feedback_limit(unstable)
    with pytest.raises(SuspensionOCPError, match="LinearSystem"):
        state_feedback_limit(car_sys.A)
