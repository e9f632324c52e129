"""Wrong types at the public entry points raise the package's ValueError subclass, naming
the argument (not an AttributeError or TypeError from deep inside); flags are bools;
numbers are numbers; numpy scalars are accepted where Python ones are."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import suspension_ocp as so
from suspension_ocp.exceptions import SuspensionOCPError
from suspension_ocp.export import export_controller
from suspension_ocp.params import load_toml, write_toml
from suspension_ocp.road import road_from_name
from suspension_ocp.sim.steps import choose_step
from suspension_ocp.validation import check_bool, check_instance, check_int, check_number


@pytest.fixture(scope="module")
def parts():
    qc = so.quarter_car()
    return {"qc": qc, "ctrl": so.passive(qc), "road": so.flat_road(0.5, 1e-3),
            "lin": qc.linearize(), "design": so.build_design("lqr", ideal_force=True)}


class DuckRoad:
    """Looks like a road (time, height, speed, duration) but starts at 5 s, runs backwards."""

    time = np.array([5.0, 4.0, 3.0])
    height = np.zeros(3)
    speed = 10.0
    duration = 3.0
    dt = 1.0
    name = "duck"
    metadata: dict = {}


WRONG = ["x", 3, {}, [1, 2], True, object()]

# (entry point, argument, call with the wrong value w, parts p)
CALLS = [
    ("simulate", "plant", lambda w, p: so.simulate(w, p["ctrl"], p["road"])),
    ("simulate", "controller", lambda w, p: so.simulate(p["qc"], w, p["road"])),
    ("simulate", "road", lambda w, p: so.simulate(p["qc"], p["ctrl"], w)),
    ("simulate", "sensor_noise", lambda w, p: so.simulate(
        p["qc"], p["ctrl"], p["road"], sensor_noise=w, rng=np.random.default_rng(0))),
    ("simulate", "rng", lambda w, p: so.simulate(
        p["qc"], p["ctrl"], p["road"], sensor_noise={"body_accel": 0.1}, rng=w)),
    ("simulate", "x0", lambda w, p: so.simulate(p["qc"], p["ctrl"], p["road"], x0=w)),
    ("simulate", "reference", lambda w, p: so.simulate(p["qc"], p["ctrl"], p["road"],
                                                       reference=w)),
    ("simulate", "dt", lambda w, p: so.simulate(p["qc"], p["ctrl"], p["road"], dt=w)),
    ("quarter_car", "vehicle", lambda w, p: so.quarter_car(w)),
    ("quarter_car", "tire", lambda w, p: so.quarter_car(tire=w)),
    ("hydraulic_quarter_car", "vehicle", lambda w, p: so.hydraulic_quarter_car(w)),
    ("hydraulic_quarter_car", "actuator", lambda w, p: so.hydraulic_quarter_car(actuator=w)),
    ("build_design", "name", lambda w, p: so.build_design(w)),
    ("build_design", "vehicle", lambda w, p: so.build_design("passive", vehicle=w)),
    ("build_design", "actuator", lambda w, p: so.build_design("lqr", actuator=w)),
    ("build_design", "speed", lambda w, p: so.build_design("lqr", speed=w, ideal_force=True)),
    ("build_design", "road_class", lambda w, p: so.build_design("lqr", road_class=w,
                                                                ideal_force=True)),
    ("build_design", "tire", lambda w, p: so.build_design("passive", tire=w)),
    ("iso8608_road", "road_class", lambda w, p: so.iso8608_road(w, speed=10, duration=1,
                                                                dt=0.01, seed=0)),
    ("iso8608_road", "speed", lambda w, p: so.iso8608_road("C", speed=w, duration=1,
                                                           dt=0.01, seed=0)),
    ("bump_road", "height", lambda w, p: so.bump_road(height=w)),
    ("flat_road", "duration", lambda w, p: so.flat_road(w, 1e-3)),
    ("measured_road", "path", lambda w, p: so.measured_road(w, speed=1.0, dt=0.1)),
    ("road_from_name", "name", lambda w, p: road_from_name(w, speed=1, duration=1, dt=0.01,
                                                           seed=0)),
    ("RoadProfile", "time", lambda w, p: so.RoadProfile(time=w, height=[0, 0], speed=1.0)),
    ("VehicleParams", "sprung_mass", lambda w, p: dataclasses.replace(
        so.VehicleParams.paper(), sprung_mass=w)),
    ("ActuatorParams", "bulk_modulus", lambda w, p: dataclasses.replace(
        so.ActuatorParams.paper(), bulk_modulus=w)),
    ("load_toml", "path", lambda w, p: load_toml(w)),
    ("write_toml", "params", lambda w, p: write_toml("/nonexistent-dir/never.toml", w)),
    ("loop_margins", "plant", lambda w, p: so.loop_margins(
        w, p["design"].margin_controller.linearize())),
    ("loop_margins", "controller", lambda w, p: so.loop_margins(p["design"].margin_plant, w)),
    ("lqr", "sys", lambda w, p: so.lqr(w, Q=np.eye(4), R=np.eye(1))),
    ("paper_lqr", "sys", lambda w, p: so.paper_lqr(w, q1=1, q2=1, q3=1, q4=1, r=1e-10)),
    ("discrete_kalman", "sys", lambda w, p: so.discrete_kalman(w, period=1e-3,
                                                               process_noise=1.0)),
    ("inverse_lqr", "sys", lambda w, p: so.inverse_lqr(w, np.zeros((1, 4)))),
    ("closed_loop_rms", "sys", lambda w, p: so.closed_loop_rms(w, np.zeros((1, 4)),
                                                               roughness="C", speed=10)),
    ("discrete_closed_loop", "plant", lambda w, p: so.discrete_closed_loop(
        w, p["design"].margin_controller.linearize())),
    ("passive", "plant", lambda w, p: so.passive(w)),
    ("ideal_force", "plant", lambda w, p: so.ideal_force(w)),
    ("state_feedback", "plant", lambda w, p: so.state_feedback(w, np.zeros((1, 4)),
                                                               period=1e-3)),
    ("force_loop", "plant", lambda w, p: so.force_loop(w, k_p=300.0, period=2e-4)),
    ("impedance", "plant", lambda w, p: so.impedance(w, so.ImpedanceParams.default(),
                                                     period=1e-3)),
    ("fuzzy_pid", "plant", lambda w, p: so.fuzzy_pid(w, so.FuzzyPIDGains.default(),
                                                     period=1e-3)),
    ("cascade", "outer", lambda w, p: so.cascade(w, so.ideal_force(p["qc"]))),
    ("cascade", "inner", lambda w, p: so.cascade(p["design"].margin_controller, w)),
    ("choose_step", "plant", lambda w, p: choose_step(w, p["ctrl"])),
    ("export_controller", "controller", lambda w, p: export_controller(w, "/nonexistent/x")),
    ("export_controller", "directory", lambda w, p: export_controller(p["ctrl"], w)),
]


def _valid(arg: str, wrong: object) -> bool:
    """Combinations of WRONG that are right for that argument."""
    number = isinstance(wrong, int) and not isinstance(wrong, bool)
    return ((number and arg in ("speed", "dt", "height", "duration", "sprung_mass",
                                "bulk_modulus"))
            or (isinstance(wrong, str) and arg in ("path", "directory"))  # a str is a path
            or (wrong == {} and arg == "sensor_noise"))  # an empty mapping is no noise


BAD_TYPES = [(where, arg, call, wrong) for where, arg, call in CALLS for wrong in WRONG
             if not _valid(arg, wrong)]


@pytest.mark.parametrize(("where", "arg", "call", "wrong"), BAD_TYPES,
                         ids=[f"{w}({a}={type(x).__name__})" for w, a, _, x in BAD_TYPES])
def test_wrong_types_raise_the_package_error_naming_the_argument(parts, where, arg, call,
                                                                 wrong):
    with pytest.raises(SuspensionOCPError) as info:
        call(wrong, parts)
    assert isinstance(info.value, ValueError)
    message = str(info.value)
    # the message names the argument (the name of the design, road class... for names)
    assert arg in message or (arg == "name" and "controller" in message) or (
        arg == "time" and "time" in message), message


def test_duck_typed_roads_are_rejected_and_profiles_validate_their_time(parts):
    with pytest.raises(so.SimulationError, match="road must be a suspension_ocp.road"):
        so.simulate(parts["qc"], parts["ctrl"], DuckRoad())
    for t, word in (([5.0, 6.0, 7.0], "start at 0"), ([0.0, 2.0, 1.0], "increasing"),
                    ([0.0, 1.0, np.nan], "finite"), ([0.0, 1.0, 3.0], "uniform")):
        with pytest.raises(so.RoadError, match=word):
            so.RoadProfile(time=t, height=[0.0, 0.0, 0.0], speed=1.0)


def test_flags_are_bools_and_numbers_are_numbers():
    with pytest.raises(so.ControllerError, match="ideal_force must be True or False"):
        so.build_design("lqr", ideal_force="no")  # "no" is truthy: it would have been True
    with pytest.raises(so.ParameterError, match="speed must be a number"):
        so.build_design("lqr", speed="10")
    qc = so.quarter_car()
    with pytest.raises(so.SimulationError, match="compile must be True .* False .* or .auto."):
        so.simulate(qc, so.passive(qc), so.flat_road(0.1, 1e-3), compile="no")
    with pytest.raises(so.RoadError, match="stationary_start"):
        so.iso8608_road("C", speed=10, duration=1, dt=0.01, seed=0, stationary_start="yes")


def test_numpy_scalars_are_accepted_where_python_numbers_are():
    v = dataclasses.replace(so.VehicleParams.paper(), sprung_mass=np.int64(5580),
                            tire_stiffness=np.float32(1.96e6))
    assert v.sprung_mass == 5580.0 and type(v.sprung_mass) is float
    d = so.build_design("passive", vehicle=v, speed=np.int64(10))
    road = so.bump_road(speed=np.float64(10.0), duration=np.int64(2), dt=np.float64(1e-3))
    res = so.simulate(d.plant, d.controller, road, dt=np.float64(1e-3))
    assert res.metrics["peak_body_accel"] > 0
    assert so.iso8608_road("C", speed=10, duration=1, dt=0.01, seed=np.int64(3)).metadata[
        "seed"] == 3


def test_validation_helpers():
    assert check_number("x", np.int64(3)) == 3.0
    assert check_number("x", 5.0, maximum=5.0) == 5.0
    for bad, word in ((True, "number"), ("3", "number"), (float("nan"), "finite"),
                      (-1.0, "> 0"), (6.0, "<= 5")):
        with pytest.raises(SuspensionOCPError, match=word):
            check_number("x", bad, maximum=5.0)
    assert check_int("n", np.int32(4)) == 4 and type(check_int("n", np.int32(4))) is int
    for bad in (2.0, True, "2", -1):
        with pytest.raises(SuspensionOCPError, match="n must be an integer"):
            check_int("n", bad)
    assert check_bool("f", np.bool_(True)) is True
    for bad in ("no", 0, 1, None):
        with pytest.raises(SuspensionOCPError, match="f must be True or False"):
            check_bool("f", bad)
    assert check_instance("p", None, int, optional=True) is None
    with pytest.raises(SuspensionOCPError, match="p must be int or None; got str 'a'"):
        check_instance("p", "a", int, optional=True)
