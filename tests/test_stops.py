"""Bump stops and cylinder end caps: the contact law against its closed form, the
plants beyond the travel limit, and the energy an elastic stop stores and returns."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import suspension_ocp as so
from suspension_ocp.models.coupled import hydraulic_quarter_car
from suspension_ocp.models.hydraulic.chamber import check_valve_margin, hydraulic_function
from suspension_ocp.models.hydraulic.params import ActuatorParams
from suspension_ocp.models.quarter_car import bump_stop_force, quarter_car
from suspension_ocp.models.stops import (
    stop_energy,
    stop_engagement,
    stop_force,
    stop_spring_force,
    two_sided_stop_force,
)
from suspension_ocp.params import VehicleParams


def closed_form_force(delta, rate, k, c, de):
    """The law of the module docstring, written out: ``k e(delta) + c g(delta) rate``.

    Stiffness ``k g`` with ``g = 3 s^2 - 2 s^3`` over the engagement, so
    ``e = int g = de (s^3 - s^4/2)``, then ``k (delta - de/2)``.
    """
    if delta <= 0:
        return 0.0
    s = delta / de
    if s < 1:
        return k * de * (s**3 - s**4 / 2) + c * (3 * s**2 - 2 * s**3) * rate
    return k * (delta - de / 2) + c * rate


def closed_form_energy(delta, k, de):
    """``int_0^delta e``: de^2 (s^4/4 - s^5/10), then 3 de^2/20 + int_de^delta (u - de/2) du."""
    if delta <= 0:
        return 0.0
    s = delta / de
    if s < 1:
        return k * de**2 * (s**4 / 4 - s**5 / 10)
    return k * (3 * de**2 / 20 + (delta**2 - de**2) / 2 - de * (delta - de) / 2)


K, C, DE = 3.5e7, 2.5e4, 5e-3


@pytest.mark.parametrize("delta", [-0.01, 0.0, 1e-4, 2.5e-3, 4.999e-3, 5e-3, 5.001e-3, 0.02])
@pytest.mark.parametrize("rate", [-2.0, 0.0, 3.0])
def test_stop_force_is_the_closed_form(delta, rate):
    got = float(stop_force(delta, rate, K, C, DE))
    # Same polynomial, evaluated in another order: rounding only.
    assert got == pytest.approx(closed_form_force(delta, rate, K, C, DE), rel=1e-12, abs=1e-9)


def test_stop_energy_is_the_closed_form_and_the_integral_of_the_force():
    for d in (1e-3, 4e-3, 5e-3, 1.2e-2):
        assert float(stop_energy(d, K, DE)) == pytest.approx(closed_form_energy(d, K, DE),
                                                             rel=1e-12)
        # and the work of the spring force, by composite Simpson on 2001 points
        u = np.linspace(0.0, d, 2001)
        f = np.array([float(stop_spring_force(x, K, DE)) for x in u])
        simpson = (u[1] - u[0]) / 3 * (f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum())
        assert float(stop_energy(d, K, DE)) == pytest.approx(simpson, rel=1e-9)


def test_stop_is_zero_in_the_clearance_and_c1_at_contact_and_full_engagement():
    # zero (exactly) out of contact, at any velocity
    for x in np.linspace(-0.11, 0.11, 23):
        for v in (-5.0, 0.0, 5.0):
            assert float(two_sided_stop_force(x, v, clearance=0.11, stiffness=K, damping=C,
                                              engagement=DE)) == 0.0
    # value and slope continuous at contact (delta = 0) and at full engagement (delta = de):
    # one-sided difference quotients over h agree to O(h) with the analytic stiffness k g
    h = 1e-9
    for d0, stiffness in ((0.0, 0.0), (DE, K)):
        left = (float(stop_spring_force(d0, K, DE)) - float(stop_spring_force(d0 - h, K, DE))) / h
        right = (float(stop_spring_force(d0 + h, K, DE)) - float(stop_spring_force(d0, K, DE))) / h
        assert left == pytest.approx(stiffness, abs=1e-5 * K)
        assert right == pytest.approx(stiffness, abs=1e-5 * K)
        assert float(stop_engagement(d0, DE)) == pytest.approx(stiffness / K)


def test_two_sided_stop_pushes_back_towards_the_middle():
    kw = dict(clearance=0.11, stiffness=K, damping=0.0, engagement=DE)
    assert float(two_sided_stop_force(-0.12, 0.0, **kw)) == pytest.approx(
        closed_form_force(0.01, 0.0, K, 0.0, DE))
    assert float(two_sided_stop_force(0.12, 0.0, **kw)) == pytest.approx(
        -closed_form_force(0.01, 0.0, K, 0.0, DE))
    # compressing further (velocity negative in compression) is resisted by the damping
    damped = dict(kw, damping=C)
    assert float(two_sided_stop_force(-0.12, -1.0, **damped)) == pytest.approx(
        closed_form_force(0.01, 1.0, K, C, DE))


def test_quarter_car_bump_stop_output_and_force_on_the_masses(vehicle):
    plant = quarter_car(vehicle)
    x = np.array([-0.118, 0.0, -0.5, 0.2])  # 8 mm into the jounce bumper, closing at 0.7 m/s
    y = plant.evaluate_outputs(x, [0.0])
    want = closed_form_force(0.008, 0.7, vehicle.bump_stop_stiffness,
                             vehicle.bump_stop_damping, vehicle.bump_stop_engagement)
    assert y["bump_stop_force"] == pytest.approx(want, rel=1e-12)
    assert float(bump_stop_force(vehicle, x[0], x[2] - x[3])) == pytest.approx(want, rel=1e-12)
    # Newton on the body: m_s ddz_s = -k_s x - c_s v + F_b (the stop pushes the body up)
    ks, cs = vehicle.suspension_stiffness, vehicle.suspension_damping
    ddz_s = (-ks * x[0] - cs * (x[2] - x[3]) + want) / vehicle.sprung_mass
    assert y["body_accel"] == pytest.approx(ddz_s, rel=1e-12)
    # inside the travel limit the paper's model is untouched, Jacobians included
    lin = plant.linearize()
    far = plant.linearize(x=np.array([0.1, 0.0, 0.3, -0.3]))
    np.testing.assert_array_equal(lin.A, far.A)


def test_default_bump_stop_absorbs_the_paper_bump_approach_within_the_end_cushion(vehicle):
    # The documented sizing: relative kinetic energy at 3.558 m/s (the passive peak
    # deflection velocity on the 0.11 m bump at 36 km/h) on the reduced mass is
    # absorbed within the 15 mm between the travel limit and the end cap.
    act = ActuatorParams.paper()
    m_red = vehicle.sprung_mass * vehicle.unsprung_mass / (
        vehicle.sprung_mass + vehicle.unsprung_mass)
    cushion = 0.5 * act.stroke - vehicle.travel_limit
    assert cushion == pytest.approx(0.015)
    kinetic = 0.5 * m_red * 3.558**2
    stored = closed_form_energy(cushion, vehicle.bump_stop_stiffness,
                                vehicle.bump_stop_engagement)
    assert stored > kinetic
    assert vehicle.bump_stop_stiffness == pytest.approx(6 * vehicle.suspension_stiffness,
                                                        rel=0.01)


def test_numpy_scalars_build_a_vehicle():
    v = VehicleParams(sprung_mass=np.int64(5580), unsprung_mass=np.float64(460.0),
                      suspension_stiffness=5.8e6, suspension_damping=8.7e3,
                      tire_stiffness=np.int32(1_960_000), tire_damping=7.0e3, travel_limit=0.11)
    assert v == VehicleParams.paper()
    assert type(v.sprung_mass) is float


# --------------------------------------------------------------------------- energy
def _conservative(vehicle):
    """The vehicle without any damper, on a soft spring so that the stop's share of the
    energy is large: every loss is integration error."""
    return dataclasses.replace(vehicle, suspension_stiffness=1e5, suspension_damping=0.0,
                               tire_damping=0.0, bump_stop_damping=0.0)


def _record(*args, **kwargs):
    """The run's record, also when the divergence guard stops it: these cars are thrown
    hard into the bumper (past its 15 mm cushion), and the stop law holds on the record."""
    try:
        return so.simulate(*args, **kwargs)
    except so.DivergenceError as err:
        return err.result


def _energy(v, res):
    x0, x1 = res.signal("suspension_deflection"), res.signal("tire_deflection")
    vs, vu = res.signal("body_velocity"), res.signal("wheel_velocity")
    stop = np.array([closed_form_energy(-x - v.travel_limit, v.bump_stop_stiffness,
                                        v.bump_stop_engagement)
                     + closed_form_energy(x - v.travel_limit, v.bump_stop_stiffness,
                                          v.bump_stop_engagement) for x in x0])
    return (0.5 * v.sprung_mass * vs**2 + 0.5 * v.unsprung_mass * vu**2
            + 0.5 * v.suspension_stiffness * x0**2 + 0.5 * v.tire_stiffness * x1**2), stop


def test_an_elastic_stop_stores_the_energy_and_returns_it(vehicle):
    """No damper anywhere, a flat road, the body thrown down into the jounce bumper.

    The energy of springs, tire, masses and the stop's closed-form store is
    conserved; while the stop is compressed it holds a large part of it. RK4 at
    0.1 ms loses energy at the rate ~(omega dt)^6 / 72 per step of the fastest mode
    (omega = sqrt((k_s + k_t + k_b)/m_u) = 284 rad/s: ~1e-11 per step), so 1e-6 of
    the energy over the 5000 steps is a bound with margin (measured: 2.4e-8).
    """
    v = _conservative(vehicle)
    plant = quarter_car(v)
    road = so.flat_road(0.5, 1e-3)
    # RK4 (4th order) for an energy bound this tight; the default integrator is exact
    # inside the stops' clearance and second order in them
    res = _record(plant, so.passive(plant), road, dt=1e-4, integrator="rk4",
                  x0=[-0.10, 0.0, -2.0, 0.0])
    mech, stop = _energy(v, res)
    total = mech + stop
    assert np.max(np.abs(total - total[0])) <= 1e-6 * total[0]
    assert res.metrics["bump_stop_engaged_fraction"] > 0.0
    assert np.max(stop) > 0.05 * total[0]
    # it gave the energy back: the stop holds nothing once the body has rebounded
    assert stop[-1] == 0.0 or stop[-1] < 1e-3 * np.max(stop)


def test_stop_damping_dissipates_what_the_closed_form_says(vehicle):
    """Only the stop damps: the energy lost is int c_b g(delta) ddelta^2 dt >= 0."""
    v = dataclasses.replace(_conservative(vehicle), bump_stop_damping=vehicle.bump_stop_damping)
    plant = quarter_car(v)
    res = _record(plant, so.passive(plant), so.flat_road(0.3, 1e-3), dt=1e-4,
                  integrator="rk4", x0=[-0.10, 0.0, -2.0, 0.0])
    mech, stop = _energy(v, res)
    total = mech + stop
    x0 = res.signal("suspension_deflection")
    rate = res.signal("body_velocity") - res.signal("wheel_velocity")
    g = np.array([float(stop_engagement(-x - v.travel_limit, v.bump_stop_engagement))
                  for x in x0])
    power = v.bump_stop_damping * g * rate**2
    dissipated = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * 1e-4)])
    lost = total[0] - total
    assert dissipated[-1] > 0.01 * total[0]
    # the trapezoid on the 0.1 ms samples: error ~dt^2/12 of the power's curvature
    # over the short contact, measured 2e-7 relative; RK4's own loss is ~1e-8 (above)
    assert lost[-1] == pytest.approx(dissipated[-1], rel=1e-5)


# --------------------------------------------------------------------------- 1 m bump
def test_one_metre_bump_through_the_api_is_bounded_by_the_stops_and_then_stopped(vehicle):
    """Before the stops, travel ran away past the stroke; now the jounce bumper bounds it.

    The run is still not physical (the tire deflects 0.8 m and the travel passes the
    bumper's 15 mm cushion), so the divergence guard stops it; its error carries the
    record, on which the stop law is checked.
    """
    design = so.build_design("passive")
    road = so.bump_road(height=1.0, speed=10.0, duration=3.0, dt=design.dt)
    with pytest.raises(so.DivergenceError) as err:
        so.simulate(design.plant, design.controller, road, dt=design.dt)
    res = err.value.result
    m = res.metrics
    x = res.signal("suspension_deflection")
    rate = res.signal("body_velocity") - res.signal("wheel_velocity")
    assert not m["travel_ok"] and m["bump_stop_engaged_fraction"] > 0.0
    # At the deepest sample the logged stop force is the closed form at that state ...
    k = int(np.argmax(np.abs(x)))
    assert x[k] < -vehicle.travel_limit  # the jounce bumper, not the rebound stop
    delta = -x[k] - vehicle.travel_limit
    f_k = closed_form_force(delta, -rate[k], vehicle.bump_stop_stiffness,
                            vehicle.bump_stop_damping, vehicle.bump_stop_engagement)
    assert res.signal("bump_stop_force")[k] == pytest.approx(f_k, rel=1e-9)
    # ... and the compression is what that force needs: the bumper carries what the
    # tire pushes in, of the order of k_t times the 1 m bump, so the travel stays a
    # few centimetres past the limit (it ran away past the stroke before the stops)
    assert 0.5 < m["peak_bump_stop_force"] / (vehicle.tire_stiffness * 1.0) < 2.0
    spring_only = m["peak_bump_stop_force"] / vehicle.bump_stop_stiffness
    assert delta < spring_only + vehicle.bump_stop_engagement
    assert m["max_travel"] < 0.2


def test_one_metre_bump_on_the_hydraulic_plant_with_a_step_that_resolves_it():
    """The stroke ends stay physical: volumes positive, pressures within the check-valve
    band, travel at most half the stroke plus the end caps' compression.

    At the designs' 0.1 ms RK4 step the compressed chamber's relief mode (-beta g A1 / V,
    up to ~-8e4 1/s near the dead volume) is beyond RK4's stability bound and the run
    diverges numerically; 20 us resolves it (10 us gives the same peaks to 4 digits).
    """
    dt = 2e-5
    design = so.build_design("lqr")
    act = design.plant.params["actuator"]
    road = so.bump_road(height=1.0, speed=10.0, onset=0.02, duration=0.3, dt=dt)
    # the run is bounded but not physical (the guard stops it): its record is checked
    with pytest.raises(so.DivergenceError) as err:
        so.simulate(design.plant, design.controller, road, dt=dt)
    res = err.value.result
    m = res.metrics
    half = 0.5 * act.stroke
    assert m["bump_stop_engaged_fraction"] > 0.0 and m["peak_end_stop_force"] > 0.0
    delta = m["max_travel"] - half
    assert 0.0 < delta
    assert closed_form_force(delta, 0.0, act.end_stop_stiffness, 0.0,
                             act.end_stop_engagement) <= m["peak_end_stop_force"]
    v_peak = np.max(np.abs(res.signal("piston_velocity")))
    margin = check_valve_margin(act, v_peak)
    for name in ("chamber_pressure_1", "chamber_pressure_2"):
        p = res.signal(name)
        assert act.return_pressure - margin <= p.min() and p.max() <= act.supply_pressure + margin
    hyd = hydraulic_function(act, static_force=0.0)
    v1, v2 = act.chamber_end_volumes()
    xp = res.signal("suspension_deflection")
    out = hyd(xp, res.signal("piston_velocity"), res.signal("spool_position"),
              res.signal("chamber_pressure_1"), res.signal("chamber_pressure_2"), 0.0)
    named = dict(zip(hyd.name_out(), out))
    assert np.min(np.array(named["volume_1"])) >= v1 and np.min(np.array(named["volume_2"])) >= v2


def test_beyond_the_stroke_end_the_piston_displaces_no_oil():
    act = ActuatorParams.paper()
    hyd = hydraulic_function(act)
    half = 0.5 * act.stroke
    p = 0.5 * act.supply_pressure
    # the floors blend over 0.1 V_end: 2.6 mm of stroke for chamber 1, 11.9 mm for chamber 2
    past = 0.02
    rate = {}
    for xp in (0.0, -half - past, half + past):
        for vp in (0.0, 1.0):
            out = dict(zip(hyd.name_out(), hyd(xp, vp, 0.0, p, p, 0.0)))
            rate[xp, vp] = (float(out["pressure_rate_1"]), float(out["pressure_rate_2"]),
                            float(out["volume_1"]), float(out["volume_2"]))
    # mid-stroke: continuity (17), closed form -beta A1 v / V_a for the motion alone
    d1 = rate[0.0, 1.0][0] - rate[0.0, 0.0][0]
    assert d1 == pytest.approx(-act.bulk_modulus * act.piston_area / act.chamber_volume_1,
                               rel=1e-12)
    d2 = rate[0.0, 1.0][1] - rate[0.0, 0.0][1]
    assert d2 == pytest.approx(act.bulk_modulus * act.annulus_area / act.chamber_volume_2,
                               rel=1e-12)
    v1_end, v2_end = act.chamber_end_volumes()
    # past the retracted end chamber 1 is at its dead volume and motion changes nothing
    assert rate[-half - past, 1.0][0] == rate[-half - past, 0.0][0]
    assert rate[-half - past, 0.0][2] == pytest.approx(v1_end)
    # past the extended end chamber 2 likewise
    assert rate[half + past, 1.0][1] == rate[half + past, 0.0][1]
    assert rate[half + past, 0.0][3] == pytest.approx(v2_end)


def test_end_caps_push_the_piston_back_into_the_stroke():
    act = ActuatorParams.paper()
    plant = hydraulic_quarter_car()
    half = 0.5 * act.stroke
    x = plant.x_eq.copy()
    x[0] = -half - 0.002  # 2 mm into the retracted end cap, at rest
    y = plant.evaluate_outputs(x, plant.u_eq)
    want = closed_form_force(0.002, 0.0, act.end_stop_stiffness, act.end_stop_damping,
                             act.end_stop_engagement)
    assert y["end_stop_force"] == pytest.approx(want, rel=1e-12)
    at_mid = plant.evaluate_outputs(plant.x_eq, plant.u_eq)
    assert at_mid["end_stop_force"] == 0.0 and at_mid["bump_stop_force"] == 0.0
