"""The divergence guard: runs that are not physical raise, with the signal, time and cause.

References: the bounds come from the parameters' own documented values (travel limit,
bump-stop engagement, stroke, supply pressure, check-valve conductance, masses), written
out here; the record is read back from the error's ``.result`` and checked sample by
sample against those numbers, independently of the guard's code.
"""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest

import suspension_ocp as so
from suspension_ocp.cli import main
from suspension_ocp.exceptions import DivergenceError, SimulationError
from suspension_ocp.labels import strip_unit
from suspension_ocp.sim.guard import (
    GuardLimits,
    check_record,
    first_violation,
    guard_limits,
)

G = 9.80665


def _paper_bounds():
    return {"travel": 0.110 + 3 * 0.005,  # travel limit + the 15 mm cushion
            "tire_load": 10 * (5580.0 + 460.0) * G,
            "body_accel": 20 * G}


def test_limits_come_from_the_vehicle_and_the_actuator():
    ref = _paper_bounds()
    qc = guard_limits(so.quarter_car())
    assert qc.travel == pytest.approx(ref["travel"], rel=1e-12)
    assert qc.tire_load == pytest.approx(ref["tire_load"], rel=1e-12)
    assert qc.body_accel == pytest.approx(ref["body_accel"], rel=1e-12)
    assert qc.pressure is None
    hyd = guard_limits(so.hydraulic_quarter_car())
    # half the 0.25 m stroke + 2 x 1 mm of end cap is 0.127 m: the cushion (0.125) binds
    assert hyd.travel == pytest.approx(0.125, rel=1e-12)
    # check valves: 2 x 0.1 MPa band + 5 m/s / 3e-6 m/(s Pa) = 1.8667 MPa beyond [0, p_s]
    margin = 2 * 0.1e6 + 5.0 / 3.0e-6
    assert hyd.pressure == pytest.approx((-margin, 25e6 + margin), rel=1e-12)
    # a short stroke binds instead of the cushion
    short = dataclasses.replace(so.ActuatorParams.paper(), stroke=0.23)
    v = dataclasses.replace(so.VehicleParams.paper(), travel_limit=0.11)
    assert 0.5 * 0.23 + 2e-3 < 0.125
    lim = guard_limits(so.hydraulic_quarter_car(v, short))
    assert lim.travel == pytest.approx(0.5 * 0.23 + 2e-3, rel=1e-12)


# --------------------------------------------------------------------------- synthetic records
T = np.arange(10) * 1e-3
NAMES = ("suspension_deflection [m]", "body_accel [m/s^2]", "dynamic_tire_load [N]",
         "chamber_pressure_1 [Pa]")
LIMITS = GuardLimits(travel=0.1, body_accel=100.0, tire_load=1e5, pressure=(-1e6, 2e7))


def _record(change=None):
    """(10, 4) outputs inside LIMITS, with ``change[(name, sample)] = value``."""
    y = np.tile([0.01, 1.0, 1e3, 1e7], (10, 1))
    for (name, k), value in (change or {}).items():
        y[k, NAMES.index(name)] = value
    return y


def _first(y, aux=None, aux_names=()):
    return first_violation(T, states=y[:, :1], state_names=NAMES[:1], outputs=y,
                           output_names=NAMES, limits=LIMITS, aux=aux, aux_names=aux_names)


def test_a_physical_record_passes():
    assert _first(_record()) is None
    # the bounds are inclusive: a signal exactly at its bound is still inside
    assert _first(_record({("suspension_deflection [m]", 3): -0.1})) is None


@pytest.mark.parametrize(("name", "value"), [
    ("suspension_deflection [m]", -0.1001), ("body_accel [m/s^2]", 101.0),
    ("dynamic_tire_load [N]", -1.1e5), ("chamber_pressure_1 [Pa]", -1.5e6),
    ("chamber_pressure_1 [Pa]", 2.1e7),
])
def test_each_bound_names_its_signal_and_the_sample_time(name, value):
    v = _first(_record({(name, 6): value}))
    assert v.signal == name and v.time == T[6] and v.value == value


def test_the_earliest_violation_is_reported_and_non_finite_first_at_a_tie():
    y = _record({("body_accel [m/s^2]", 7): 500.0, ("dynamic_tire_load [N]", 4): 2e5})
    assert _first(y).signal == "dynamic_tire_load [N]" and _first(y).time == T[4]
    aux = np.zeros((10, 1))
    aux[4, 0] = np.nan
    v = _first(y, aux, ("lqg.x_hat.body_velocity [m/s]",))
    assert v.time == T[4] and v.bound == "finite" and np.isnan(v.value)


def test_a_controller_estimate_gets_the_bound_of_the_output_it_estimates():
    aux = np.zeros((10, 2))
    aux[5, 0] = 0.2  # an estimated deflection twice the travel bound
    aux[2, 1] = 0.2  # a signal without a bound: not checked
    v = _first(_record(), aux, ("lqg.x_hat.suspension_deflection [m]", "lqg.force [m]"))
    assert v.signal == "lqg.x_hat.suspension_deflection [m]" and v.time == T[5]
    assert "estimate" in v.cause


def _brute_force(t, y, names, limits):
    """(signal, time) of the first non-finite or out-of-bounds sample, sample by sample."""
    bound = {"suspension_deflection": (-limits.travel, limits.travel),
             "body_accel": (-limits.body_accel, limits.body_accel),
             "dynamic_tire_load": (-limits.tire_load, limits.tire_load),
             "chamber_pressure_1": limits.pressure}
    for k in range(y.shape[0]):
        for j, name in enumerate(names):  # non-finite first at a tie
            if not np.isfinite(y[k, j]):
                return name, t[k]
        for j, name in enumerate(names):
            low, high = bound[strip_unit(name)]
            if y[k, j] < low or y[k, j] > high:
                return name, t[k]
    return None


@pytest.mark.parametrize("change", [
    {},
    {("body_accel [m/s^2]", 20_000): 101.0},  # in the third slab of 8192 rows
    {("body_accel [m/s^2]", 20_000): 101.0, ("chamber_pressure_1 [Pa]", 30): np.nan},
    {("dynamic_tire_load [N]", 9000): -2e5, ("body_accel [m/s^2]", 100): np.nan},
    {("suspension_deflection [m]", 16_384): np.inf, ("body_accel [m/s^2]", 16_383): 1e3},
    {("chamber_pressure_1 [Pa]", 24_999): 1e308, ("chamber_pressure_1 [Pa]", 24_998): 1e308},
])
def test_a_long_record_is_judged_as_sample_by_sample(change):
    """25 000 samples: the guard reads the record in slabs; a NaN in one column must not
    hide a bound exceeded in another, nor a finite overflow of a sum pass for a NaN."""
    t = np.arange(25_000) * 1e-3
    y = np.tile([0.01, 1.0, 1e3, 1e7], (t.size, 1))
    for (name, k), value in change.items():
        y[k, NAMES.index(name)] = value
    with np.errstate(over="ignore", invalid="ignore"):
        v = first_violation(t, states=np.zeros((t.size, 0)), state_names=(), outputs=y,
                            output_names=NAMES, limits=LIMITS)
    want = _brute_force(t, y, NAMES, LIMITS)
    assert (None if v is None else (v.signal, v.time)) == want


def test_labels_in_another_order_are_checked_by_their_own_bounds():
    """The bounded columns are found once per set of labels: another order, another set."""
    y = _record({("body_accel [m/s^2]", 6): 101.0})
    order = [3, 1, 0, 2]
    names = tuple(NAMES[i] for i in order)
    for _ in range(2):
        assert _first(y).signal == "body_accel [m/s^2]"
        v = first_violation(T, states=y[:, :0], state_names=(), outputs=y[:, order],
                            output_names=names, limits=LIMITS)
        assert v.signal == "body_accel [m/s^2]" and v.time == T[6]
    # the same labels as aux signals are not outputs: only estimates get their bound
    assert first_violation(T, states=y[:, :0], state_names=(), outputs=_record(),
                           output_names=NAMES, limits=LIMITS, aux=y, aux_names=NAMES) is None


def test_check_record_raises_one_line_and_checks_shapes():
    with pytest.raises(DivergenceError) as err:
        check_record(T, states=np.zeros((10, 0)), state_names=(),
                     outputs=_record({("body_accel [m/s^2]", 2): np.inf}),
                     output_names=NAMES, limits=LIMITS)
    e = err.value
    assert isinstance(e, SimulationError) and isinstance(e, ValueError)
    assert e.signal == "body_accel [m/s^2]" and e.time == T[2]
    assert "\n" not in str(e) and "t = 0.002 s" in str(e) and "likely cause" in str(e)
    # the attributes survive a process pool (pickling), the record stays behind
    back = pickle.loads(pickle.dumps(DivergenceError(str(e), signal=e.signal, time=e.time,
                                                     cause=e.cause, result=object())))
    assert (str(back), back.signal, back.time, back.cause) == (str(e), e.signal, e.time,
                                                               e.cause)
    with pytest.raises(SimulationError, match=r"outputs must have shape"):
        check_record(T, states=np.zeros((10, 0)), state_names=(), outputs=np.zeros((9, 4)),
                     output_names=NAMES, limits=LIMITS)


def _outside(res, name, low, high):
    """The first sample index where ``name`` is outside [low, high], or None."""
    x = res.signal(name)
    bad = np.flatnonzero((x < low) | (x > high))
    return None if bad.size == 0 else int(bad[0])


def _physical_until(res, err, bounds):
    """Independently of the guard: every bounded signal inside its bound before the
    error's time, and the named signal outside it at that time."""
    k = int(round(err.time / (res.time[1] - res.time[0])))
    assert res.time[k] == pytest.approx(err.time, abs=1e-12)
    firsts = {name: _outside(res, name, -b, b) for name, b in bounds.items()}
    hit = {n: i for n, i in firsts.items() if i is not None}
    assert min(hit.values()) == k
    assert strip_unit(err.signal) in [n for n, i in hit.items() if i == k]


# --------------------------------------------------------------------------- must-show cases
def test_one_metre_bump_through_the_api_stops_with_the_signal_and_time():
    design = so.build_design("passive")
    road = so.bump_road(height=1.0, speed=10.0, duration=3.0, dt=design.dt)
    with pytest.raises(DivergenceError) as err:
        so.simulate(design.plant, design.controller, road, dt=design.dt)
    e = err.value
    assert 1.0 < e.time < 1.06  # on the bump (onset 1 s, 0.6 m at 10 m/s)
    ref = _paper_bounds()
    _physical_until(e.result, e, {"suspension_deflection": ref["travel"],
                                  "dynamic_tire_load": ref["tire_load"],
                                  "body_accel": ref["body_accel"]})


def test_a_tire_stiffness_of_3_8e9_stops_the_passive_run():
    v = dataclasses.replace(so.VehicleParams.paper(), tire_stiffness=3.8e9)
    design = so.build_design("passive", vehicle=v)
    road = so.iso8608_road("C", speed=10.0, duration=2.0, dt=design.dt, seed=0)
    with pytest.raises(DivergenceError) as err:
        so.simulate(design.plant, design.controller, road, dt=design.dt)
    e = err.value
    assert e.signal.startswith("dynamic_tire_load") and "tire_stiffness" in str(e)
    _physical_until(e.result, e, {"dynamic_tire_load": 10 * v.static_wheel_load})


def test_sensor_noise_of_1e308_stops_the_lqg_run_at_its_first_sample():
    design = so.build_design("lqg", ideal_force=True)
    road = so.iso8608_road("C", speed=10.0, duration=0.5, dt=design.dt, seed=0)
    with pytest.raises(DivergenceError) as err, np.errstate(over="ignore"):
        so.simulate(design.plant, design.controller, road, dt=design.dt,
                    sensor_noise={"body_accel": 1e308}, rng=np.random.default_rng(0))
    e = err.value
    # the estimator reads inf at once: its state is non-finite from t = 0
    assert e.time == 0.0 and e.signal.startswith("lqg.") and "noise" in e.cause
    assert not np.all(np.isfinite(e.result.aux[0]))


@pytest.mark.slow
def test_hydraulic_lqr_designed_for_class_c_stops_on_class_h_at_30_m_s():
    design = so.build_design("lqr", speed=30.0, road_class="C")
    road = so.iso8608_road("H", speed=30.0, duration=1.0, dt=0.01, seed=0)
    with pytest.raises(DivergenceError) as err:
        so.simulate(design.plant, design.controller, road.resample(design.dt), dt=design.dt)
    e = err.value
    ref = _paper_bounds()
    _physical_until(e.result, e, {"suspension_deflection": ref["travel"],
                                  "dynamic_tire_load": ref["tire_load"],
                                  "body_accel": ref["body_accel"]})


def test_the_cli_turns_a_run_that_is_not_physical_into_one_line_and_exit_2(capsys, tmp_path):
    stiff = tmp_path / "stiff.toml"
    table = {k: v for k, v in so.VehicleParams.paper().to_dict().items()
             if not k.startswith("bump_stop")}
    table["tire_stiffness"] = 3.8e9
    stiff.write_text("[vehicle]\n" + "".join(f"{k} = {v!r}\n" for k, v in table.items()))
    # the paper's road (9): its white road velocity into a 3.8e9 N/m tire
    for argv in (["simulate", "--vehicle", str(stiff), "--duration", "1", "--road-method",
                  "filtered-noise"],
                 ["simulate", "--controller", "lqg", "--ideal-force", "--duration", "0.5",
                  "--sensor-noise", "body_accel=1e308"]):
        with np.errstate(over="ignore"):
            code = main(argv)
        cap = capsys.readouterr()
        lines = cap.err.strip().splitlines()
        assert code == 2 and cap.out == "", cap.err
        assert len(lines) == 1 and "not physical" in lines[0] and "likely cause" in lines[0]


def test_a_batch_names_the_road_that_is_not_physical():
    from suspension_ocp.sim.batch import simulate_batch

    design = so.build_design("passive")
    roads = [so.bump_road(height=h, speed=10.0, duration=2.0, dt=design.dt)
             for h in (0.11, 1.0)]
    with pytest.raises(DivergenceError,
                       match=r"^roads\[1\] \(bump\): the run is not physical") as err:
        simulate_batch(design.plant, design.controller, roads, dt=design.dt)
    # the same finding as simulate on that road alone
    with pytest.raises(DivergenceError) as alone:
        so.simulate(design.plant, design.controller, roads[1], dt=design.dt)
    assert (err.value.signal, err.value.time) == (alone.value.signal, alone.value.time)


@pytest.mark.parametrize(("kwargs", "fragment"), [
    ({"travel": -0.1}, "travel must be > 0 m"),
    ({"body_accel": float("nan")}, "body_accel must be finite"),
    ({"tire_load": "big"}, "tire_load"),
    ({"pressure": (2e7, 1e6)}, "low < high"),
    ({"pressure": 5.0}, "(low, high)"),
])
def test_bad_limits_are_refused(kwargs, fragment):
    with pytest.raises(SimulationError) as err:
        GuardLimits(**kwargs)
    assert fragment in str(err.value)
