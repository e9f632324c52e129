"""Tests of the margin-constrained synthesis: margin_h2.py, margin_lmi.py, margin_pareto.py.

Every design family is checked at the loop it will run on, independently of
the synthesis: margins by ``loop_margins`` and by a dense numpy sweep of
``L(e^{j w T})``, RMS values by scipy (ZOH and Van Loan by ``expm``,
``solve_discrete_lyapunov``, tests/synthesis_reference.py), robust claims on
random vehicles of the polytope, and the refined search against the convex
H2 optimum of ``h2_state_feedback`` where no floor makes the problem convex.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from synthesis_reference import SPEED, loop_response, passenger_car, sampled_rms

from suspension_ocp.exceptions import SuspensionOCPError
from suspension_ocp.models.quarter_car import QUARTER_CAR_STATES, quarter_car
from suspension_ocp.studies.hydraulic_loop import design_loops, hydraulic_loop_margins
from suspension_ocp.synthesis.h2 import RMSBounds, h2_state_feedback
from suspension_ocp.synthesis.loop_plants import (
    VehiclePolytope,
    actuator_force_authority,
    with_actuator_lag,
)
from suspension_ocp.synthesis.margin_floor import MarginFloor
from suspension_ocp.synthesis.margin_h2 import margin_h2_design
from suspension_ocp.synthesis.margin_pareto import margin_pareto_front
from suspension_ocp.synthesis.margins import loop_margins

LAG = 1 / 300  # s: 1/k_p of the force loop (27), studies.designs.FORCE_LOOP_GAIN
HYDRAULIC_PERIOD = 1e-3  # s: the outer controllers' period (designs.OUTER_PERIOD)
IDEAL_PERIOD = 1e-3  # s: the ideal-force car's period (the margins command's loop)
ROAD = dict(roughness="C", speed=SPEED)
FLOOR = MarginFloor()


def hydraulic_loop(v):
    return with_actuator_lag(quarter_car(v).linearize(), LAG)


def bounds_of(v):
    return RMSBounds.paper(v, force_authority=actuator_force_authority(v))


@pytest.fixture(scope="module")
def families(vehicle):
    """(plant, design, floor, vertex plants) of every design family."""
    car = passenger_car()
    out = {}
    for name, v in (("truck hydraulic", vehicle), ("car hydraulic", car)):
        sys = hydraulic_loop(v)
        out[name] = (sys, margin_h2_design(sys, period=HYDRAULIC_PERIOD, bounds=bounds_of(v),
                                           gain_states=QUARTER_CAR_STATES, **ROAD), FLOOR, ())
    sys = quarter_car(vehicle).linearize()
    out["truck ideal 1 ms"] = (sys, margin_h2_design(sys, period=IDEAL_PERIOD, **ROAD), FLOOR,
                               ())
    # the common-Lyapunov LMI: feasible for the gain and phase floor (its block-diagonal
    # delay certificate leaves no room for the paper's bounds)
    no_delay = MarginFloor(delay_margin_ms=0.0)
    out["truck ideal 1 ms, lmi"] = (sys, margin_h2_design(sys, period=IDEAL_PERIOD,
                                                          floor=no_delay, method="lmi",
                                                          **ROAD), no_delay, ())
    poly = VehiclePolytope(vehicle)
    hsys = hydraulic_loop(vehicle)
    verts = poly.plants(hydraulic_loop)
    out["truck robust"] = (hsys, margin_h2_design(
        hsys, period=HYDRAULIC_PERIOD, bounds=bounds_of(vehicle), vertices=verts,
        gain_states=QUARTER_CAR_STATES, initial_gain=out["truck hydraulic"][1].K, **ROAD),
        FLOOR, verts)
    return out


HYDRAULIC = ("truck hydraulic", "car hydraulic", "truck robust")


@pytest.mark.parametrize("name", HYDRAULIC)
def test_hydraulic_designs_meet_the_floor_on_the_linearised_hydraulic_car(families, name,
                                                                          vehicle):
    """The loop they run on: valve, chambers and force loop (27), broken at the force demand."""
    sys, d, floor, verts = families[name]
    assert np.all(d.K[:, 4:] == 0)  # no gain on the lagged force
    nominal = passenger_car() if name.startswith("car") else vehicle
    loops = design_loops(d, vehicle=nominal)
    assert sum(where.startswith("hydraulic") for where, _ in loops) == 1 + len(verts)
    for where, m in loops:
        assert m.closed_loop_stable, where
        assert floor.violations(m) == [], (name, where, floor.violations(m))


def test_a_gain_on_the_lagged_force_is_fragile_on_the_hydraulic_car(vehicle):
    """Why hydraulic designs leave the lag state alone: the lag model flatters that gain.

    The force loop feeds the demand forward (27), so the measured force follows
    the demand within a period instead of with the 3.3 ms lag; a gain on it
    then closes a fast loop of gain ~1 through the force loop.
    """
    sys = hydraulic_loop(vehicle)
    d = margin_h2_design(sys, period=HYDRAULIC_PERIOD, bounds=bounds_of(vehicle), **ROAD)
    assert d.meets_floor and abs(d.K[0, 4]) > 0.5
    h = hydraulic_loop_margins(d.K, sys.state_names, vehicle=vehicle)
    assert FLOOR.violations(h)  # meets the floor on the lag model only
    assert h.sensitivity_peak > 2.0


FAMILIES = ("truck hydraulic", "car hydraulic", "truck ideal 1 ms", "truck ideal 1 ms, lmi",
            "truck robust")


@pytest.mark.parametrize("name", FAMILIES)
def test_every_design_meets_the_floor_at_its_loop_by_loop_margins(families, name):
    sys, d, floor, verts = families[name]
    assert d.period in (HYDRAULIC_PERIOD, IDEAL_PERIOD)
    for plant in (sys, *verts):
        m = loop_margins(plant, d.K, period=d.period)  # the independent check
        assert m.closed_loop_stable
        assert floor.violations(m) == [], (name, floor.violations(m))
    assert d.meets_floor


@pytest.mark.parametrize("name", FAMILIES)
def test_measured_margins_are_at_least_the_guaranteed_ones(families, name):
    sys, d, floor, verts = families[name]
    for plant, cert in zip((sys, *verts), (d.certificate, *d.vertex_certificates), strict=True):
        g = cert.guarantee
        m = loop_margins(plant, d.K, period=d.period)
        assert g.holds_for(m) == [], (name, g.holds_for(m))
        # the guarantee itself reaches the floor: margins built in, not found afterwards
        assert g.gain_margin_upper_db >= floor.gain_margin_db * (1 - 1e-6)
        assert g.gain_margin_lower_db <= -floor.gain_margin_db * (1 - 1e-4)
        assert g.phase_margin_deg >= floor.phase_margin_deg * (1 - 1e-4)
        assert g.delay_margin_ms >= floor.delay_margin_ms * (1 - 1e-9)


@pytest.mark.parametrize("name", FAMILIES)
def test_certified_peaks_bound_a_dense_frequency_sweep(families, name):
    sys, d, _, _ = families[name]
    w = np.linspace(1e-3, math.pi / d.period * (1 - 1e-9), 200_000)
    L = loop_response(sys, d.K, w, d.period)
    S = 1.0 / (1.0 + L)
    cert = d.certificate
    # a certificate is an upper bound, and the bounded-real LMI at a fixed gain is exact
    assert np.abs(S).max() <= cert.sensitivity_peak * (1 + 1e-6)
    assert np.abs(S).max() >= cert.sensitivity_peak * (1 - 1e-3)
    disk = np.abs(S - cert.disk.center).max()
    assert disk <= cert.disk.radius * (1 + 1e-6)
    assert disk <= d.disk.radius * (1 + 1e-6)  # inside the floor's disk


@pytest.mark.parametrize("name", FAMILIES)
def test_rms_bounds_hold_by_an_independent_sampled_lyapunov(families, name, vehicle):
    sys, d, _, verts = families[name]
    for plant, rms in zip((sys, *verts), (d.rms, *d.vertex_rms), strict=True):
        ref = sampled_rms(plant, d.K, d.period)
        for k, b in d.bounds.items():
            assert ref[k] <= b * (1 + 1e-4), (name, k, ref[k], b)
            assert rms[k] == pytest.approx(ref[k], rel=1e-6)


def test_hydraulic_designs_use_the_vehicles_own_force_bound(families):
    _, car, _, _ = families["car hydraulic"]
    # the car's cylinder headroom is 35.4 kN, not the truck's 86 kN: bound 11.8 kN
    assert car.bounds["actuator_force"] == pytest.approx(35.4e3 / 3, rel=2e-3)
    assert car.rms["actuator_force"] <= car.bounds["actuator_force"] * (1 + 1e-4)


def test_robust_design_meets_its_h2_bound_on_random_vehicles(families, vehicle):
    sys, d, _, verts = families["truck robust"]
    assert d.h2_bound < math.inf
    for plant in (sys, *verts):
        assert sampled_rms(plant, d.K, d.period)["body_accel"] <= d.h2_bound
    rng = np.random.default_rng(2024)
    for v in VehiclePolytope(vehicle).sample(rng, 100):
        ref = sampled_rms(hydraulic_loop(v), d.K, d.period)  # asserts stability too
        assert ref["body_accel"] <= d.h2_bound


def test_refined_search_reaches_the_convex_optimum_without_a_floor(plant):
    """Without margins the problem is convex (the H2 LMI): the local search must find it."""
    sys = plant.linearize()
    exact = h2_state_feedback(sys, **ROAD)
    d = margin_h2_design(sys, period=None, floor=None, **ROAD)
    assert d.rms["body_accel"] == pytest.approx(exact.rms["body_accel"], rel=2e-3)
    assert d.rms["body_accel"] >= exact.objective_rms * (1 - 1e-6)  # no gain beats the LMI


def test_common_lyapunov_lmi_is_conservative(families, vehicle):
    sys = quarter_car(vehicle).linearize()
    _, lmi, floor, _ = families["truck ideal 1 ms, lmi"]
    refined = margin_h2_design(sys, period=IDEAL_PERIOD, floor=floor, **ROAD)
    assert refined.rms["body_accel"] < lmi.rms["body_accel"]
    assert lmi.method == "lmi" and lmi.iterations == 0


def test_pareto_front_meets_the_floor_at_every_point(vehicle):
    sys = hydraulic_loop(vehicle)
    front = margin_pareto_front(sys, period=HYDRAULIC_PERIOD, tire_load_bounds=[4.5e3, 4.3e3],
                                bounds=bounds_of(vehicle), progress=False, **ROAD)
    assert front.feasible.all()
    accel = front.rms_body_accel
    assert accel[1] >= accel[0]  # a tighter grip bound costs comfort
    for i, d in enumerate(front.designs):
        assert FLOOR.violations(loop_margins(sys, d.K, period=HYDRAULIC_PERIOD)) == []
        assert sampled_rms(sys, d.K, HYDRAULIC_PERIOD)["dynamic_tire_load"] <= \
            front.tire_load_bounds[i] * (1 + 1e-4)


def test_margin_design_rejects_bad_input(plant):
    sys = plant.linearize()
    kw = dict(period=IDEAL_PERIOD, **ROAD)
    with pytest.raises(SuspensionOCPError, match="method"):
        margin_h2_design(sys, method="nsga", **kw)
    with pytest.raises(SuspensionOCPError, match="objective"):
        margin_h2_design(sys, objective="comfort", **kw)
    with pytest.raises(SuspensionOCPError, match="continuous"):
        margin_h2_design(sys.discretize(1e-3), **kw)
    with pytest.raises(SuspensionOCPError, match="vertices"):
        margin_h2_design(sys, vertices=[hydraulic_loop(dataclasses.replace(
            quarter_car().params["vehicle"]))], **kw)
    with pytest.raises(SuspensionOCPError, match="floor"):
        margin_h2_design(sys, floor="6 dB", **kw)
    with pytest.raises(SuspensionOCPError, match="initial_gain"):
        margin_h2_design(sys, initial_gain=np.zeros((1, 3)), **kw)


def test_sensitivity_peak_bound_and_its_textbook_margins(plant):
    """|S| <= gamma imposed: GM >= 20 log10(gamma/(gamma-1)) dB, PM >= 2 asin(1/(2 gamma))."""
    sys = plant.linearize()
    gamma = 1.3
    d = margin_h2_design(sys, period=IDEAL_PERIOD, max_sensitivity_peak=gamma, **ROAD)
    m = loop_margins(sys, d.K, period=IDEAL_PERIOD)
    assert m.sensitivity_peak <= gamma
    assert m.gain_margin_upper_db >= 20 * math.log10(gamma / (gamma - 1))
    assert m.phase_margin_deg >= math.degrees(2 * math.asin(1 / (2 * gamma)))
    assert d.certificate.sensitivity_peak <= gamma


def test_pole_region_holds(plant):
    sys = plant.linearize()
    free = margin_h2_design(sys, period=IDEAL_PERIOD, **ROAD)
    slowest = np.min(-np.log(np.abs(free.margins.closed_loop_poles))) / IDEAL_PERIOD
    rate = 1.5 * slowest  # a region the design without it is outside of
    d = margin_h2_design(sys, period=IDEAL_PERIOD, min_decay_rate=rate, **ROAD)
    z = np.linalg.eigvals(sys.discretize(IDEAL_PERIOD).A - sys.discretize(IDEAL_PERIOD).B @ d.K)
    assert np.abs(z).max() <= math.exp(-rate * IDEAL_PERIOD) * (1 + 1e-9)
    assert d.meets_floor and d.rms["body_accel"] >= free.rms["body_accel"] * (1 - 1e-6)


def test_loop_margins_of_a_discrete_plant_match_the_sampled_one(plant):
    """An already-sampled plant (the path of the hydraulic check) gives the same margins."""
    sys = plant.linearize()
    K = margin_h2_design(sys, period=IDEAL_PERIOD, **ROAD).K
    a = loop_margins(sys, K, period=IDEAL_PERIOD)
    b = loop_margins(sys.discretize(IDEAL_PERIOD), K)
    for f in ("gain_margin_upper_db", "phase_margin_deg", "delay_margin_ms", "disk_margin",
              "sensitivity_peak"):
        assert getattr(b, f) == pytest.approx(getattr(a, f), rel=1e-9)
    w = np.linspace(1e-3, math.pi / IDEAL_PERIOD * (1 - 1e-9), 100_000)
    S = 1 / (1 + loop_response(sys, K, w, IDEAL_PERIOD))
    assert b.sensitivity_peak == pytest.approx(np.abs(S).max(), rel=1e-4)
