"""Properties over random plausible vehicles, roads and seeds (hypothesis).

Vehicles: sprung mass 200 kg to 10 t, unsprung/sprung mass ratio 0.08-0.2, body
mode 0.8-2.5 Hz (``k_s = m_s (2 pi f_b)^2``), wheel mode 8-20 Hz
(``k_s + k_t = m_u (2 pi f_w)^2``, tires stiffer than springs), body damping ratio
0.15-0.5, some tire damping, a travel limit of 30-150 mm, and bump stops scaled
like the paper's (6 k_s, damping ratio 0.1). Roads: ISO 8608 classes A-E at
5-30 m/s with any seed, or a cosine bump of 2-30 cm (the taller ones hit the
stops).

* The passive run is finite and the same for the same seed (run twice, road
  regenerated).
* The energy balance closes: kinetic + springs + tire + bump-stop store +
  dissipated = work of the road, and what the road put in minus what is stored
  (the dissipation the mechanics implies) is never negative.
* The ideal-force LQR, LQG and FPL are stable at their operating point
  (``discrete_closed_loop`` of the linearised plant and controller); where the
  LQR weight search finds no weight, that is recorded as an event, and the known
  failing vehicle is an ``xfail`` below.
* Batches give the same numbers serially and on a thread pool.

Examples are derandomised (the same cases on every run) and few (12 per property,
3 batches). Measured with ``pytest tests/test_properties.py --durations=0`` on a
loaded two-core machine: the default properties take 11.5 s of test time (5.4 s
of it the batch test, whose LQR weight search runs once), the design-stability
property, one LQR weight search per vehicle (2-4 s each), 15-30 s for its 8
vehicles: it is marked slow.
"""

from __future__ import annotations

import dataclasses
import math
from concurrent.futures import ThreadPoolExecutor

import casadi as ca
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

import suspension_ocp as so
from suspension_ocp.models.plant import Plant
from suspension_ocp.models.quarter_car import (
    QUARTER_CAR_OUTPUTS,
    QUARTER_CAR_STATES,
    quarter_car_expressions,
)
from suspension_ocp.studies.batch import Case, run_batch
from suspension_ocp.synthesis.closed_loop import discrete_closed_loop

FAST = settings(max_examples=12, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


def make_vehicle(sprung_mass, mass_ratio, body_hz, wheel_hz, body_damping, tire_damping,
                 travel_limit):
    """A vehicle from its modes (see the module docstring), or None if k_t <= k_s."""
    ms, mu = sprung_mass, mass_ratio * sprung_mass
    ks = ms * (2 * math.pi * body_hz) ** 2
    kt = mu * (2 * math.pi * wheel_hz) ** 2 - ks
    if kt <= ks:
        return None
    m_red = ms * mu / (ms + mu)
    kb = 6.0 * ks
    return so.VehicleParams(
        sprung_mass=ms, unsprung_mass=mu, suspension_stiffness=ks,
        suspension_damping=2 * body_damping * math.sqrt(ks * ms), tire_stiffness=kt,
        tire_damping=2 * tire_damping * math.sqrt(kt * mu), travel_limit=travel_limit,
        bump_stop_stiffness=kb, bump_stop_damping=2 * 0.1 * math.sqrt(kb * m_red),
        bump_stop_engagement=5e-3)


vehicles = st.builds(
    make_vehicle,
    sprung_mass=st.floats(200.0, 10_000.0),
    mass_ratio=st.floats(0.08, 0.2),
    body_hz=st.floats(0.8, 2.5),
    wheel_hz=st.floats(8.0, 20.0),
    body_damping=st.floats(0.15, 0.5),
    tire_damping=st.floats(0.0, 0.05),
    travel_limit=st.floats(0.03, 0.15),
).filter(lambda v: v is not None)

iso_roads = st.builds(
    lambda cls, speed, seed: so.iso8608_road(cls, speed=speed, duration=2.0, dt=0.01,
                                             seed=seed),
    cls=st.sampled_from("ABCDE"), speed=st.floats(5.0, 30.0),
    seed=st.integers(0, 2**32 - 1))
bumps = st.builds(
    lambda h, speed: so.bump_road(height=h, speed=speed, onset=0.2, duration=2.0, dt=1e-3),
    h=st.floats(0.02, 0.3), speed=st.floats(5.0, 20.0))
roads = st.one_of(iso_roads, bumps)


# --------------------------------------------------------------------------- determinism
@FAST
@given(vehicle=vehicles, cls=st.sampled_from("ABCDE"), speed=st.floats(5.0, 30.0),
       seed=st.integers(0, 2**32 - 1))
def test_passive_run_is_finite_and_deterministic_per_seed(vehicle, cls, speed, seed):
    plant = so.quarter_car(vehicle)
    runs = []
    for _ in range(2):  # the road regenerated from its seed, the plant run again
        road = so.iso8608_road(cls, speed=speed, duration=2.0, dt=0.01, seed=seed)
        runs.append(so.simulate(plant, so.passive(plant), road))
    a, b = runs
    assert np.all(np.isfinite(a.states)) and np.all(np.isfinite(a.outputs))
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.outputs, b.outputs)
    assert a.metrics == b.metrics


# --------------------------------------------------------------------------- energy
def _engagement(d, de):
    """g = 3 s^2 - 2 s^3 over the engagement (the stops' law, written out here)."""
    s = d / de
    return ca.if_else(d <= 0, 0, ca.if_else(s >= 1, 1, 3 * s**2 - 2 * s**3))


def _stop_energy(d, k, de):
    """int_0^d of the stop's spring force (closed form, see tests/test_stops.py)."""
    s = d / de
    beyond = 3 * de**2 / 20 + (d**2 - de**2) / 2 - de * (d - de) / 2
    return k * np.where(d <= 0, 0.0, np.where(s >= 1, beyond, de**2 * (s**4 / 4 - s**5 / 10)))


def energy_plant(v: so.VehicleParams) -> Plant:
    """The passive quarter car with two more states: the energy dissipated by the
    dampers (c_s, c_t and the stops' c_b g) and the work of the road on the tire
    (-F_dl dz_r). RK4 integrates them with the mechanics, so the balance is off
    only by the integrator's error."""
    x, u, w = ca.SX.sym("x", 6), ca.SX.sym("u", 1), ca.SX.sym("w", 2)
    xdot, y = quarter_car_expressions(v, x[:4], u[0], w)
    rate = x[2] - x[3]
    lim, de = v.travel_limit, v.bump_stop_engagement
    stops = _engagement(-x[0] - lim, de) + _engagement(x[0] - lim, de)
    dissipated = (v.suspension_damping * rate**2 + v.tire_damping * (x[3] - w[1]) ** 2
                  + v.bump_stop_damping * stops * rate**2)
    road_work = -y[3] * w[1]  # y[3] is F_dl; the road moves the tire's base at dz_r
    return Plant(
        name="quarter_car_energy",
        dynamics=ca.Function("f", [x, u, w], [ca.vertcat(xdot, dissipated, road_work)]),
        outputs=ca.Function("h", [x, u, w], [ca.vertcat(*y)]),
        state_names=QUARTER_CAR_STATES + ("dissipated [J]", "road_work [J]"),
        input_names=("actuator_force [N]",), output_names=QUARTER_CAR_OUTPUTS,
        x_eq=np.zeros(6), u_eq=np.zeros(1), params={"vehicle": v})


def energy_balance(v: so.VehicleParams, road: so.RoadProfile, dt: float = 1e-3):
    """(residual, implied dissipation, scale, stop engaged) of a passive run, in J."""
    plant = energy_plant(v)
    # RK4 explicitly: the residual's order (dt^4) is part of the test
    try:
        res = so.simulate(plant, so.passive(plant, period=dt), road, dt=dt, integrator="rk4")
    except so.DivergenceError as err:
        # a 30 cm bump can throw a car with 30 mm of travel through its bumper's cushion:
        # not physical (the guard says so), but the balance is the integrator's and holds
        res = err.result
    X = res.states
    lim, k, de = v.travel_limit, v.bump_stop_stiffness, v.bump_stop_engagement
    stored = (0.5 * v.sprung_mass * X[:, 2] ** 2 + 0.5 * v.unsprung_mass * X[:, 3] ** 2
              + 0.5 * v.suspension_stiffness * X[:, 0] ** 2
              + 0.5 * v.tire_stiffness * X[:, 1] ** 2
              + _stop_energy(-X[:, 0] - lim, k, de) + _stop_energy(X[:, 0] - lim, k, de))
    dissipated, work = X[:, 4], X[:, 5]
    residual = stored - stored[0] + dissipated - work
    scale = np.max(stored) + dissipated[-1] + np.max(np.abs(work))
    return residual, work - (stored - stored[0]), scale, res.metrics[
        "bump_stop_engaged_fraction"] > 0


# RK4's global error is O((omega dt)^4); at 1 ms the fastest mode here (wheel hop,
# up to 20 Hz, with the stop's 6 k_s when engaged) has omega dt <= 0.15, and the
# measured residual was <= 5e-6 of the energy throughput over 2 s. 1e-4 leaves a
# factor 20; test_energy_residual_is_the_integrators_error shows it is the integrator's.
ENERGY_RTOL = 1e-4


@FAST
@given(vehicle=vehicles, road=roads)
def test_energy_balance_closes_and_dissipation_is_never_negative(vehicle, road):
    residual, implied, scale, engaged = energy_balance(vehicle, road)
    event("bump stop engaged" if engaged else "within the travel limit")
    assert np.max(np.abs(residual)) <= ENERGY_RTOL * scale
    # what the road put in beyond what is stored went into the dampers: never negative
    assert np.min(implied) >= -ENERGY_RTOL * scale


def test_energy_residual_is_the_integrators_error():
    """Halving the step divides the residual by about 2^4 = 16: RK4's order, so the
    balance is exact but for the integration error."""
    v = make_vehicle(3000.0, 0.12, 1.3, 12.0, 0.3, 0.02, 0.1)
    road = so.iso8608_road("D", speed=20.0, duration=2.0, dt=0.01, seed=7)
    coarse = np.max(np.abs(energy_balance(v, road, dt=1e-3)[0]))
    fine = np.max(np.abs(energy_balance(v, road, dt=5e-4)[0]))
    assert 10.0 < coarse / fine < 25.0


# --------------------------------------------------------------------------- executors
@settings(max_examples=3, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(vehicle=vehicles, seeds=st.lists(st.integers(0, 2**31 - 1), min_size=2, max_size=3,
                                        unique=True))
def test_batches_give_the_same_numbers_serially_and_on_threads(vehicle, seeds):
    cases = [Case("passive", vehicle=vehicle, seed=s, duration=1.0, ideal_force=True)
             for s in seeds]
    cases.append(Case("lqr", seed=seeds[0], duration=1.5, ideal_force=True, road="bump",
                      speed=8.0, sprung_mass_factor=1.2))
    serial = run_batch(cases, progress=False)
    with ThreadPoolExecutor(max_workers=2) as pool:
        threaded = run_batch(cases, executor=pool, progress=False)
    assert [r.case for r in threaded] == cases
    assert [r.metrics for r in threaded] == [r.metrics for r in serial]


# --------------------------------------------------------------------------- designs
@pytest.mark.slow
@settings(max_examples=8, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(vehicle=vehicles)
def test_ideal_force_designs_are_stable_at_their_operating_point(vehicle):
    try:
        designs = [so.build_design(n, vehicle=vehicle, ideal_force=True)
                   for n in ("lqr", "lqg", "fpl")]
    except so.InfeasibleDesignError:
        event("LQR weight search infeasible")
        assume(False)
        return
    for d in designs:
        cl = discrete_closed_loop(d.plant.linearize(), d.controller.linearize())
        radius = np.max(np.abs(np.linalg.eigvals(cl.A)))
        assert radius < 1.0, (d.name, radius)


def test_lqr_weight_search_covers_a_plausible_light_vehicle():
    """A light body on a heavy wheel with a 19 Hz wheel mode: the absolute weight grid found
    no point meeting the RMS bounds and the 5 ms delay floor (best 4.0 ms); the normalised
    search (weights relative to the passive RMS) does, and its loop keeps the floor."""
    v = make_vehicle(2293.0, 0.173, 1.84, 19.0, 0.3, 0.0, 0.1)
    d = so.build_design("lqr", vehicle=dataclasses.replace(v), ideal_force=True)
    m = so.loop_margins(d.margin_plant, d.margin_controller.linearize())
    assert m.closed_loop_stable and m.delay_margin_ms >= 5.0 and m.phase_margin_deg >= 45.0
