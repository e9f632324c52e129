"""The named designs on vehicles other than the paper's truck.

Must-shows of the design rules: on the truck and the shipped passenger car the LQR, LQG
and FPL reduce the RMS indicators against passive on the class C road at 15 m/s and on
the bump, within the actuator's envelope and the travel limit; and a property test over
plausible vehicles: every design builds, its closed loop is stable and it beats passive
on body acceleration on a class C road.

References: the passive suspension of the same vehicle on the same road (simulated, or
its stationary RMS by an independent Lyapunov solve), the vehicle's own travel limit and
the actuator's envelope computed here from its areas and pressures.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from suspension_ocp.params import VehicleParams
from suspension_ocp.road import bump_road, iso8608_road
from suspension_ocp.sim.simulate import simulate
from suspension_ocp.studies.design_file import load_vehicle
from suspension_ocp.studies.designs import build_design
from suspension_ocp.synthesis.closed_loop import discrete_closed_loop
from suspension_ocp.synthesis.covariance import closed_loop_rms, controller_rms

SPEED = 15.0
KEYS = ("rms_body_accel", "rms_suspension_deflection", "rms_dynamic_tire_load")
G = 9.80665


def _authority(vehicle, actuator):
    """Incremental authority either way about m_s g, from the areas and pressures."""
    a = actuator
    push = a.piston_area * a.supply_pressure - a.annulus_area * a.return_pressure
    pull = a.annulus_area * a.supply_pressure - a.piston_area * a.return_pressure
    f0 = vehicle.sprung_mass * G
    return min(push - f0, pull + f0)


def _roads(veh):
    # The car gets 100 s of class C: its designs beat passive there by 0.7 to 2 % in
    # expectation (its passive suspension is close to the best a state feedback does on
    # both roads), while a 10 s record's ratio to passive scatters by 3.4 % (standard
    # deviation of the ideal-force LQR's body acceleration over 20 seeds; 0.8 % at 100 s,
    # 5 seeds). The truck's designs are 40 to 60 % below passive: 10 s suffice.
    duration = 100.0 if veh == "car" else 10.0
    return {"iso-c": iso8608_road("C", speed=SPEED, duration=duration, dt=0.01, seed=2024),
            "bump": bump_road(speed=SPEED, onset=1.0, duration=10.0, dt=1e-3)}


@pytest.fixture(scope="module")
def ideal_runs():
    out = {}
    for veh in ("truck", "car"):
        roads = _roads(veh)
        v = load_vehicle(veh).vehicle
        for name in ("passive", "lqr", "lqg", "fpl"):
            d = build_design(name, vehicle=v, speed=SPEED, ideal_force=True)
            for road, profile in roads.items():
                out[(veh, name, road)] = (d, simulate(d.plant, d.controller, profile,
                                                      dt=d.dt).metrics)
    return out


# Every indicator on both roads: on the car's bump the passive suspension (damping ratio
# 0.27) is close to the best a state feedback does (the bump's energy sits at the wheel
# hop), so the car's weights come from the two-road search (design_rules.tuned_lqr).
EXPECTED = {(veh, road): KEYS for veh in ("truck", "car") for road in ("iso-c", "bump")}


@pytest.mark.parametrize("veh", ["truck", "car"])
@pytest.mark.parametrize("road", ["iso-c", "bump"])
@pytest.mark.parametrize("name", ["lqr", "lqg", "fpl"])
def test_designs_reduce_the_indicators_on_the_ideal_force_car(ideal_runs, veh, road, name):
    design, m = ideal_runs[(veh, name, road)]
    _, ps = ideal_runs[(veh, "passive", road)]
    for k in EXPECTED[(veh, road)]:
        assert m[k] < ps[k], (k, m[k], ps[k])
    vehicle, actuator = design.spec.vehicle, design.spec.actuator
    assert m["max_travel"] <= vehicle.travel_limit
    # the force stays inside the actuator's envelope about the static load
    limit = _authority(vehicle, actuator)
    assert max(m["max_actuator_force"], -m["min_actuator_force"]) <= limit * (1 + 1e-12)


@pytest.mark.parametrize("veh", ["truck", "car"])
@pytest.mark.parametrize("name", ["lqr", "lqg", "fpl"])
def test_designs_reduce_the_indicators_on_the_hydraulic_car(veh, name):
    """The same must-show through the force loop and the cylinder: every indicator below
    passive on both roads, the travel within the limit and the total cylinder force
    within the envelope (2 to 4 s a design, ROS2 at the step the convergence check
    chooses). The car's bump needed the force loop at 4 x the wheel hop and the two-road
    LQR weights (docs/design-rules.md, "Force loop", "LQR weights")."""
    v = load_vehicle(veh).vehicle
    d = build_design(name, vehicle=v, speed=SPEED)
    p = build_design("passive", vehicle=v)
    limit = _authority(v, d.spec.actuator)
    for road, profile in _roads(veh).items():
        m = simulate(d.plant, d.controller, profile, dt=d.dt).metrics
        ps = simulate(p.plant, p.controller, profile, dt=p.dt).metrics
        for k in EXPECTED[(veh, road)]:
            assert m[k] < ps[k], (road, k)
        assert m["max_travel"] <= v.travel_limit
        assert m["peak_end_stop_force"] == 0.0  # the piston never reaches its end caps
        f0 = v.sprung_mass * G
        assert f0 - limit <= m["min_actuator_force"] and m["max_actuator_force"] <= f0 + limit


# ------------------------------------------------------------------ property test


@st.composite
def vehicles(draw):
    """Plausible quarter cars: sprung 200 kg .. 10 t, mass ratio 0.06 .. 0.2, body mode
    0.8 .. 2.5 Hz, wheel mode 8 .. 20 Hz, body damping ratio 0.1 .. 0.4, tire damping
    up to half the suspension's, travel 60 .. 150 mm."""
    ms = math.exp(draw(st.floats(math.log(200.0), math.log(1e4))))
    mu = ms * draw(st.floats(0.06, 0.2))
    f_b, f_w = draw(st.floats(0.8, 2.5)), draw(st.floats(8.0, 20.0))
    ks = ms * (2 * math.pi * f_b) ** 2
    kt = max(mu * (2 * math.pi * f_w) ** 2 - ks, 2.0 * ks)
    cs = 2 * draw(st.floats(0.1, 0.4)) * math.sqrt(ks * ms)
    return VehicleParams(sprung_mass=ms, unsprung_mass=mu, suspension_stiffness=ks,
                         suspension_damping=cs, tire_stiffness=kt,
                         tire_damping=draw(st.floats(0.0, 0.5)) * cs,
                         travel_limit=draw(st.floats(0.06, 0.15)))


def _check_vehicle(v):
    lin = None
    for name in ("lqr", "lqg", "fpl"):
        d = build_design(name, vehicle=v, ideal_force=True)
        lin = d.plant.linearize() if lin is None else lin
        loop = discrete_closed_loop(lin, d.controller.linearize())
        assert np.max(np.abs(np.linalg.eigvals(loop.A))) < 1.0, name
        got = controller_rms(lin, d.margin_controller.linearize(), roughness="C", speed=10.0)
        ps = closed_loop_rms(lin, np.zeros((1, 4)), roughness="C", speed=10.0)
        assert got["body_accel"] < ps["body_accel"], (name, got["body_accel"] / ps["body_accel"])


@settings(max_examples=2, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(vehicles())
def test_every_design_fits_a_plausible_vehicle(v):
    """Two vehicles in the default run (a vehicle whose class design loses on the bump
    adds the two-road search, about 3 s); the slow test draws 40."""
    _check_vehicle(v)


@pytest.mark.slow
@settings(max_examples=40, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(vehicles())
def test_every_design_fits_many_plausible_vehicles(v):
    """Forty vehicles, about a minute on one core (63 s measured)."""
    _check_vehicle(v)


# ------------------------------------------------------------------ the car, in expectation

# The car's designs beat passive on class C by 0.7 to 3 % in expectation, while one 10 s
# record's ratio scatters by about 3 % (standard deviation over seeds): a single record
# cannot show it, the expectation over many can. 200 seeds x 10 s after a 2 s run-in
# (the study's Monte Carlo settings) on the study's road, the ISO 8608 spectrum in the
# paper's band at 5 ms, paired against passive on the same seeds.
CAR_SEEDS = 200
CAR_RUN_IN = 2.0  # s, left out of every indicator (the record starts at rest)
CAR_RECORD = 10.0  # s, kept


@pytest.mark.slow
def test_the_car_designs_reduce_every_indicator_on_class_c_in_expectation():
    """The must-show for the shipped car on the hydraulic plant, class C at 15 m/s: the
    95 % t-interval of the per-seed ratio to passive lies below 1 for each of the three
    indicators and each of LQR, LQG and FPL, and every record keeps the travel and the
    force inside their limits (about 40 s on two cores)."""
    from scipy import stats

    from suspension_ocp.road import DEFAULT_ROAD_DT, DEFAULT_ROAD_METHOD, road_from_name
    from suspension_ocp.sim.batch import simulate_batch
    from suspension_ocp.studies.records import record_indicators

    src = load_vehicle("car")
    v = src.vehicle
    roads = [road_from_name("iso-c", speed=SPEED, duration=CAR_RUN_IN + CAR_RECORD,
                            dt=DEFAULT_ROAD_DT, seed=seed, method=DEFAULT_ROAD_METHOD)
             for seed in range(CAR_SEEDS)]
    keys = ("rms_body_accel", "rms_suspension_deflection", "rms_dynamic_tire_load")
    f0 = v.sprung_mass * G
    values = {}
    for name in ("passive", "lqr", "lqg", "fpl"):
        d = build_design(name, vehicle=v, actuator=src.actuator, speed=SPEED)
        limit = None if name == "passive" else _authority(v, d.spec.actuator)
        rows = []
        for start in range(0, CAR_SEEDS, 25):  # 25 records in memory at a time
            for res in simulate_batch(d.plant, d.controller, roads[start:start + 25],
                                      dt=d.dt, threads=2):
                got = record_indicators(res, discard=CAR_RUN_IN)
                rows.append([got[k] for k in keys])
                m = res.metrics
                assert m["max_travel"] <= v.travel_limit
                if limit is not None:  # the active designs drive the cylinder
                    assert m["peak_end_stop_force"] == 0.0
                    assert f0 - limit <= m["min_actuator_force"]
                    assert m["max_actuator_force"] <= f0 + limit
        values[name] = np.array(rows)
    t = stats.t.ppf(0.975, CAR_SEEDS - 1)
    for name in ("lqr", "lqg", "fpl"):
        ratio = values[name] / values["passive"]
        upper = ratio.mean(axis=0) + t * ratio.std(axis=0, ddof=1) / math.sqrt(CAR_SEEDS)
        assert np.all(upper < 1.0), (name, dict(zip(keys, upper)))
