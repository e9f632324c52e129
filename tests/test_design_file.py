"""Design files and vehicle files: written completely, read completely, nothing ignored.

References: the TOML written is parsed by the standard library's ``tomllib`` (an
independent reader); a loaded design is compared with the saved one by evaluating both
controllers' steps on the same random inputs.
"""

from __future__ import annotations

import dataclasses
import tomllib
import warnings

import numpy as np
import pytest

from suspension_ocp.exceptions import ControllerError, ParameterError
from suspension_ocp.models.hydraulic.params import ActuatorParams
from suspension_ocp.params import VehicleParams
from suspension_ocp.studies.design_file import (
    DESIGN_KEYS,
    VEHICLE_NAMES,
    load_vehicle,
    read_design_file,
)
from suspension_ocp.studies.designs import Design, DesignWarning, build_design


def _same_steps(a, b, rng, n=20):
    """Both controllers give the same next state, command and aux on the same inputs."""
    assert a.state_names == b.state_names and a.measurement_names == b.measurement_names
    scale = np.maximum(np.abs(a.y_op), 1e-2)[:, None]
    for _ in range(n):
        xc = a.x0 + 1e-3 * rng.standard_normal(a.n_states)
        # a multi-rate controller reads the measurements of each of its ticks
        y = a.y_op[:, None] + scale * 0.1 * rng.standard_normal(
            (len(a.measurement_names), a.ticks))
        y = y[:, 0] if a.ticks == 1 else y
        r = rng.standard_normal(len(a.reference_names))
        for va, vb in zip(a(xc, y, r), b(xc, y, r)):
            np.testing.assert_array_equal(va, vb)


@pytest.mark.parametrize(("name", "ideal"), [("passive", True), ("lqr", True), ("lqg", True),
                                             ("fpl", True), ("fpl", False)])
def test_save_load_round_trip_gives_the_same_commands(tmp_path, name, ideal):
    car = load_vehicle("car").vehicle
    with warnings.catch_warnings():
        warnings.simplefilter("error", DesignWarning)  # a sized actuator fits its car
        d = build_design(name, vehicle=car, speed=15.0, ideal_force=ideal)
    path = d.save(tmp_path / f"{name}.toml")
    raw = tomllib.loads(path.read_text(encoding="utf-8"))
    assert raw["design"]["controller"] == name and raw["vehicle"] == car.to_dict()
    loaded = Design.load(path)
    assert loaded.spec == d.spec
    assert loaded.dt == d.dt
    _same_steps(d.controller, loaded.controller, np.random.default_rng(7))


def test_design_file_tables_hold_what_the_design_used(tmp_path):
    d = build_design("fpl", ideal_force=False)
    raw = tomllib.loads(d.save(tmp_path / "f.toml").read_text(encoding="utf-8"))
    assert set(raw) == {"design", "vehicle", "actuator", "lqr_weights", "impedance",
                        "fuzzy_pid"}
    assert set(raw["design"]) == set(DESIGN_KEYS)  # force-loop gain and washout included
    assert raw["design"]["force_loop_gain"] == d.spec.force_loop_gain
    assert raw["actuator"] == ActuatorParams.paper().to_dict()
    lqr = tomllib.loads(build_design("lqr", ideal_force=True).save(tmp_path / "l.toml")
                        .read_text(encoding="utf-8"))
    assert set(lqr) == {"design", "vehicle", "actuator", "lqr_weights"}
    assert "force_loop_gain" not in lqr["design"]  # no force loop on the ideal car


def _file(tmp_path, text):
    path = tmp_path / "d.toml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture()
def saved_fpl(tmp_path):
    return build_design("fpl", ideal_force=True).save(tmp_path / "base.toml").read_text(
        encoding="utf-8")


def test_unknown_keys_and_tables_are_refused_with_the_valid_list(tmp_path, saved_fpl):
    bad = saved_fpl.replace("target_mass =", "target_masss =")
    with pytest.raises(ParameterError, match=r"\[impedance\] has unknown key\(s\) target_masss"
                                             r" and missing key\(s\) target_mass") as err:
        read_design_file(_file(tmp_path, bad))
    assert "target_damping" in str(err.value)  # the valid list
    with pytest.raises(ParameterError, match="unknown table.*valid tables are"):
        read_design_file(_file(tmp_path, saved_fpl + "\n[wheels]\nx = 1\n"))
    with pytest.raises(ParameterError, match=r"\[design\] has unknown key\(s\) speeds"):
        read_design_file(_file(tmp_path, saved_fpl.replace("speed =", "speeds =")))


def test_invalid_values_in_controller_tables_are_errors_not_ignored(tmp_path, saved_fpl):
    # [impedance] and [fuzzy_pid] are read and checked (they used to be accepted and ignored)
    neg = saved_fpl.replace("target_stiffness = ", "target_stiffness = -")
    with pytest.raises(ParameterError, match="target_stiffness must be > 0 N/m"):
        read_design_file(_file(tmp_path, neg))
    big = saved_fpl.replace("proportional_correction = ", "proportional_correction = 1e9 + ")
    with pytest.raises(ParameterError):
        read_design_file(_file(tmp_path, big))
    with pytest.raises(ParameterError, match="speed must be a number > 0"):
        read_design_file(_file(tmp_path, saved_fpl.replace("speed = 10.0", "speed = -1.0")))
    with pytest.raises(ParameterError, match="ideal_force must be true or false"):
        read_design_file(_file(tmp_path, saved_fpl.replace("ideal_force = true",
                                                           "ideal_force = 1")))


def test_a_table_the_controller_does_not_use_is_refused(tmp_path, saved_fpl):
    as_lqr = saved_fpl.replace('controller = "fpl"', 'controller = "lqr"')
    with pytest.raises(ParameterError, match=r"washout_frequency is not used by the 'lqr'"):
        read_design_file(_file(tmp_path, as_lqr))
    no_washout = "\n".join(ln for ln in as_lqr.splitlines()
                           if not ln.startswith("washout_frequency"))
    with pytest.raises(ParameterError, match=r"table \[impedance\] is not used by the 'lqr'"):
        read_design_file(_file(tmp_path, no_washout))


def test_user_choices_reach_the_controller():
    base = build_design("fpl", ideal_force=True)
    weights = {k: 2.0 * v for k, v in base.spec.weights.items()}  # same K: a scaled cost
    gains = dataclasses.replace(base.spec.position_gains, derivative_gain=2 * 2.5e4,
                                derivative_correction=0.0)
    d = build_design("fpl", ideal_force=True, weights=weights, position_gains=gains,
                     washout_frequency=0.5)
    assert d.spec.weights == weights and d.spec.position_gains == gains
    settings = d.margin_controller.settings
    np.testing.assert_allclose(settings["lqg"]["K"], base.margin_controller.settings["lqg"]["K"],
                               rtol=1e-6)
    assert settings["position"]["gains"]["derivative_gain"] == 5e4
    assert settings["washout_frequency_hz"] == 0.5
    assert "LQR weights: given" in d.notes
    with pytest.raises(ControllerError, match="weights is not used by the 'passive'"):
        build_design("passive", weights=weights)
    with pytest.raises(ControllerError, match="force_loop_gain is not used .* ideal_force"):
        build_design("lqr", ideal_force=True, force_loop_gain=300.0)
    with pytest.raises(ParameterError, match=r"\[lqr_weights\] has missing key\(s\) r"):
        build_design("lqr", ideal_force=True, weights={"q1": 1.0, "q2": 1.0, "q3": 1.0,
                                                       "q4": 1.0})


def test_shipped_vehicles_by_name():
    assert VEHICLE_NAMES == ("truck", "car")
    truck = load_vehicle("truck")
    assert truck.vehicle == VehicleParams.paper() and truck.actuator == ActuatorParams.paper()
    car = load_vehicle("car")
    assert car.actuator is None and car.vehicle.sprung_mass == 400.0
    d = build_design("lqr", vehicle=car.vehicle, ideal_force=True)
    assert any(n.startswith("actuator: none given, sized for the vehicle") for n in d.notes)
    with pytest.raises(ParameterError, match="vehicle must be one of truck, car"):
        load_vehicle("bus")


def test_vehicle_files_refuse_controller_tables_and_check_a_given_actuator(tmp_path):
    from suspension_ocp.params import write_toml

    path = write_toml(tmp_path / "v.toml", load_vehicle("car").vehicle)
    with path.open("a", encoding="utf-8") as fh:
        fh.write("\n[impedance]\ntarget_mass = 1.0\n")
    with pytest.raises(ParameterError, match="controller tables belong in a design file"):
        load_vehicle(path)
    # the paper's cylinder on the car: built, with warnings issued and kept in the notes
    both = write_toml(tmp_path / "w.toml", load_vehicle("car").vehicle, ActuatorParams.paper())
    src = load_vehicle(both)
    with pytest.warns(DesignWarning) as record:
        d = build_design("lqr", vehicle=src.vehicle, actuator=src.actuator, ideal_force=True)
    assert any("35.1 x the static load" in str(w.message) for w in record)
    assert any("20 % of the actuator's envelope" in str(w.message) for w in record)
    assert any("35.1 x the static load" in n for n in d.notes)


def test_a_state_feedback_gain_round_trips_and_is_what_the_controller_runs(tmp_path):
    from suspension_ocp.studies.design_file import StateFeedbackGain

    gain = StateFeedbackGain(suspension_deflection=-1.8e6, tire_deflection=2.8e5,
                             body_velocity=3.5e5, wheel_velocity=1.5e4)
    d = build_design("lqr", gain=gain, ideal_force=True)
    assert d.spec.weights is None and d.spec.gain == gain
    path = d.save(tmp_path / "gain.toml")
    raw = tomllib.loads(path.read_text(encoding="utf-8"))
    assert raw["state_feedback"] == dataclasses.asdict(gain) and "lqr_weights" not in raw
    loaded = Design.load(path)
    assert loaded.spec == d.spec
    _same_steps(d.controller, loaded.controller, np.random.default_rng(3))
    # u = -K x: a suspension deflection of 1 mm from equilibrium commands -K[0] * 1e-3 N
    outer = loaded.margin_controller
    y = outer.y_op.copy()
    y[outer.measurement_names.index("suspension_deflection [m]")] += 1e-3
    _, u, _ = outer(outer.x0, y, np.zeros(len(outer.reference_names)))
    assert float(np.ravel(u)[0]) == pytest.approx(1.8e6 * 1e-3, rel=1e-12)
    with pytest.raises(ControllerError, match="not both"):
        build_design("lqr", gain=gain, weights=dict(q1=1, q2=1, q3=1, q4=1, r=1))
    with pytest.raises(ControllerError, match="not used by the 'lqg'"):
        build_design("lqg", gain=gain)
    text = path.read_text(encoding="utf-8") + "\n[lqr_weights]\nq1 = 1.0\nq2 = 1.0\nq3 = 1.0\n" \
        "q4 = 1.0\nr = 1.0\n"
    (tmp_path / "both.toml").write_text(text, encoding="utf-8")
    with pytest.raises(ParameterError, match="not both"):
        read_design_file(tmp_path / "both.toml")
