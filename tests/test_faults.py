"""Faults: sensor blocks, plant variants, the spec syntax and the degradation study.

References: the closed-loop static equilibrium of the linear plant and controller
(numpy's linear solve), the passive hydraulic car (a spool held at its equilibrium is a
stuck valve), the check-valve bound of the reduced supply, and sequences built by hand
for the hold, drift and delay semantics.
"""

from __future__ import annotations

import csv
import json
import math

import casadi as ca
import numpy as np
import pytest

import suspension_ocp as so
from suspension_ocp.cli import main
from suspension_ocp.control.base import make_controller
from suspension_ocp.control.faults import SensorFault, with_sensor_faults
from suspension_ocp.exceptions import ControllerError, ParameterError, SimulationError
from suspension_ocp.models.faults import FAULT_CLOCK, stuck_valve, supply_loss
from suspension_ocp.models.hydraulic.chamber import check_valve_margin
from suspension_ocp.studies.faults import (
    Fault,
    apply_faults,
    parse_fault,
    run_fault_study,
    write_fault_study,
)


# --------------------------------------------------------------------------- the syntax
@pytest.mark.parametrize(("spec", "want"), [
    ("bias:suspension_deflection=0.005@1", Fault("bias", "suspension_deflection", 0.005, 1.0)),
    ("drift:body_accel=-2e-3@0.5", Fault("drift", "body_accel", -2e-3, 0.5)),
    ("stuck:body_accel@2.0", Fault("stuck", "body_accel", 0.0, 2.0)),
    ("stuck:body_accel", Fault("stuck", "body_accel", 0.0, 0.0)),
    ("dropout:body_velocity@1+0.25", Fault("dropout", "body_velocity", 0.0, 1.0, 0.25)),
    ("noise:body_accel=0.5", Fault("noise", "body_accel", 0.5)),
    ("delay:0.01", Fault("delay", "", 0.01)),
    ("supply:0.5@3.0", Fault("supply", "", 0.5, 3.0)),
    ("valve@1.5", Fault("valve", "", 0.0, 1.5)),
])
def test_specs_are_read_as_written(spec, want):
    got = parse_fault(spec)
    assert (got.kind, got.signal, got.value, got.start, got.duration) == (
        want.kind, want.signal, want.value, want.start, want.duration)
    assert got.spec == spec


@pytest.mark.parametrize(("spec", "fragment"), [
    ("wobble:body_accel", "unknown kind"),
    ("bias:body_accel", "needs =VALUE"),
    ("bias:body_accel=1@-1", "time >= 0 s"),
    ("stuck:body_accel=1@1", "takes no =VALUE"),
    ("dropout:body_accel@1", "+DURATION"),
    ("stuck:body_accel@1+2", "dropout only"),
    ("delay:0.05", "0 .. 0.02"),
    ("delay:0.01@2", "whole run"),
    ("supply:1.5@1", "[0, 1)"),
    ("supply:body_accel", "needs a number"),
    ("valve:x@1", "only @START"),
    ("noise:body_accel=0.1@2", "whole run"),
    ("", "not a fault spec"),
])
def test_bad_specs_name_what_is_wrong_and_the_syntax(spec, fragment):
    with pytest.raises(SimulationError) as err:
        parse_fault(spec)
    assert fragment in str(err.value) and "the syntax is" in str(err.value)


def test_faults_are_checked_where_they_meet_the_loop():
    design = so.build_design("lqr", ideal_force=True)
    with pytest.raises(ControllerError, match="unknown output 'bodyaccel'"):
        apply_faults(design.plant, design.controller, ["bias:bodyaccel=1@0"])
    with pytest.raises(ParameterError, match="hydraulic"):
        apply_faults(design.plant, design.controller, ["valve@1"])
    with pytest.raises(SimulationError, match="more than once"):
        apply_faults(design.plant, design.controller, ["delay:0.001", "delay:0.002"])
    with pytest.raises(ControllerError, match="whole number"):
        apply_faults(design.plant, design.controller, ["delay:0.0015"])
    # extra noise adds in quadrature to the run's own
    loop = apply_faults(design.plant, design.controller, ["noise:body_accel=0.4"],
                        {"body_accel": 0.3})
    assert loop.sensor_noise == {"body_accel": pytest.approx(0.5, rel=1e-15)}


# --------------------------------------------------------------------------- sensor blocks
def _echo(period=1e-3, n_y=2):
    """A stateless block whose command is its first measurement (and aux the second)."""
    y = ca.SX.sym("y", n_y)
    return make_controller("echo", y=y, u=y[0], aux=[y[1]], period=period,
                           measurement_names=("a [m]", "b [N]"), command_names=("u [m]",),
                           aux_names=("b_seen [N]",), y_op=[10.0, 20.0])


def _drive(ctrl, ys):
    """Step ``ctrl`` through the measurement rows ``ys``; the commands and aux rows."""
    xc, us, auxs = ctrl.x0, [], []
    for y in ys:
        xc, u, aux = ctrl(xc, y, np.zeros(0))
        us.append(float(np.ravel(u)[0]))
        auxs.append(np.ravel(aux))
    return np.array(us), np.array(auxs)


def test_dropout_holds_the_last_value_then_lets_the_live_signal_through():
    ys = np.column_stack([np.arange(10.0), 100 + np.arange(10.0)])
    # from 3 ms for 4 ms: samples 3..6 read sample 2's value
    ctrl = with_sensor_faults(_echo(), [SensorFault("dropout", "a", 3e-3, duration=4e-3)])
    u, aux = _drive(ctrl, ys)
    np.testing.assert_array_equal(u, [0, 1, 2, 2, 2, 2, 2, 7, 8, 9])
    assert ctrl.aux_names[-1] == "measured.a [m]"
    np.testing.assert_array_equal(aux[:, -1], u)
    # stuck: held for good; an untouched signal passes unchanged
    stuck = with_sensor_faults(_echo(), [SensorFault("stuck", "a", 3e-3)])
    u, aux = _drive(stuck, ys)
    np.testing.assert_array_equal(u, [0, 1, 2, 2, 2, 2, 2, 2, 2, 2])
    np.testing.assert_array_equal(aux[:, 0], ys[:, 1])


def test_bias_and_drift_add_their_closed_forms():
    ys = np.zeros((8, 2))
    ctrl = with_sensor_faults(_echo(), [SensorFault("bias", "a", 2e-3, 0.5),
                                        SensorFault("drift", "a", 4e-3, 100.0)])
    u, _ = _drive(ctrl, ys)
    t = np.arange(8) * 1e-3
    want = 0.5 * (t >= 2e-3 - 1e-12) + 100.0 * np.maximum(t - 4e-3, 0.0)
    np.testing.assert_allclose(u, want, rtol=0, atol=1e-12)


def test_a_delay_of_n_periods_shifts_what_the_controller_reads_by_n_samples():
    ys = np.column_stack([np.arange(10.0) + 1, np.zeros(10)])
    ctrl = with_sensor_faults(_echo(), delay=3e-3)
    u, _ = _drive(ctrl, ys)
    # the first three samples read the equilibrium measurement y_op
    np.testing.assert_array_equal(u, [10, 10, 10, 1, 2, 3, 4, 5, 6, 7])


def test_a_deflection_sensor_bias_moves_the_static_equilibrium_by_the_closed_form():
    """LQR on the ideal-force car, flat road, 1 mm bias on the deflection sensor.

    Static closed loop of the linear plant (x' = A x + B u, y = C x + D u) and the
    linear controller (u = Dc (y + b e)): 0 = A x + B u and u = Dc (C x + D u + b e),
    one linear solve.
    """
    design = so.build_design("lqr", ideal_force=True)
    plant, ctrl = design.plant, design.controller
    b = 1e-3
    lin, lc = plant.linearize(), ctrl.linearize()
    assert lc.A.size == 0  # a static gain: u = Dc y
    e = np.zeros(len(plant.output_names))
    e[plant.output_index("suspension_deflection")] = 1.0
    n, m = lin.A.shape[0], lin.B.shape[1]
    Dc = np.asarray(lc.D)
    M = np.block([[lin.A, lin.B], [Dc @ lin.C, Dc @ lin.D - np.eye(m)]])
    rhs = np.concatenate([np.zeros(n), -Dc @ e * b])
    x_ss = np.linalg.solve(M, rhs)[:n]
    faulty = with_sensor_faults(ctrl, [SensorFault("bias", "suspension_deflection", 0.0, b)])
    res = so.simulate(plant, faulty, so.flat_road(15.0, design.dt), dt=design.dt)
    assert abs(x_ss[0]) > 1e-8  # the bias does move the body
    np.testing.assert_allclose(res.states[-1], x_ss, rtol=1e-6, atol=1e-12)


# --------------------------------------------------------------------------- plant faults
@pytest.fixture(scope="module")
def hydraulic_lqr():
    return so.build_design("lqr")


def test_a_valve_stuck_from_the_start_is_the_passive_hydraulic_car(hydraulic_lqr):
    """Jammed at its equilibrium opening the spool is what the passive controller holds
    (the cylinder locked: chambers closed but for leakage and the check valves)."""
    d = hydraulic_lqr
    road = so.bump_road(duration=1.5, dt=d.dt)
    ref = so.simulate(d.plant, so.passive(d.plant), road, dt=d.dt)
    res = so.simulate(stuck_valve(d.plant, 0.0), d.controller, road, dt=d.dt)
    assert res.state_names[-1] == FAULT_CLOCK
    np.testing.assert_allclose(res.states[:, -1], res.time, rtol=1e-12, atol=1e-12)
    # equal to rounding, state by state in its own scale
    scale = np.abs(ref.states).max(axis=0)
    assert np.all(np.abs(res.states[:, :-1] - ref.states) <= 1e-9 * scale)


def test_supply_loss_leaves_the_run_unchanged_before_and_bounds_the_pressures_after(
        hydraulic_lqr):
    d = hydraulic_lqr
    road = so.bump_road(duration=1.5, dt=d.dt)
    nominal = so.simulate(d.plant, d.controller, road, dt=d.dt)
    t0, f = 0.5, 0.5
    res = so.simulate(supply_loss(d.plant, f, t0), d.controller, road, dt=d.dt)
    before = res.time < t0 - 1e-9
    # the same dynamics before the loss, to rounding (another expression graph)
    scale = np.abs(nominal.states).max(axis=0)
    assert np.all(np.abs(res.states[before, :-1] - nominal.states[before]) <= 1e-9 * scale)
    act = d.plant.params["actuator"]
    v_peak = np.abs(res.signal("piston_velocity")).max()
    bound = f * act.supply_pressure + check_valve_margin(act, v_peak)
    # the chambers discharge to the lower supply within a few ms of the loss
    later = res.time > t0 + 0.05
    for name in ("chamber_pressure_1", "chamber_pressure_2"):
        assert res.signal(name)[later].max() <= bound
    assert nominal.signal("chamber_pressure_2")[later].max() > bound  # it did bind


def test_plant_faults_need_the_hydraulic_plant():
    with pytest.raises(ParameterError, match="hydraulic"):
        stuck_valve(so.quarter_car())
    with pytest.raises(ParameterError, match="< 1"):
        supply_loss(so.hydraulic_quarter_car(), 1.0)


# --------------------------------------------------------------------------- the study
def test_the_degradation_study_tabulates_each_fault_against_the_fault_free_run(tmp_path):
    design = so.build_design("lqr", ideal_force=True)
    road = so.iso8608_road("C", speed=10.0, duration=2.0, dt=0.01, seed=0)
    faults = ("stuck:body_velocity@0.5", "noise:body_accel=0.5", "delay:0.02")
    rows = run_fault_study(design, road, faults)
    assert [r["fault"] for r in rows] == ["none", *faults]
    assert all(rows[0][f"{k}_ratio"] == 1.0 for k in ("rms_body_accel",
                                                    "rms_suspension_deflection",
                                                    "rms_dynamic_tire_load"))
    by = {r["fault"]: r for r in rows}
    # the LQR reads no accelerometer: its noise changes nothing
    assert by["noise:body_accel=0.5"]["rms_body_accel"] == rows[0]["rms_body_accel"]
    # a stuck velocity sensor and a 20 ms delay degrade the ride
    assert by["stuck:body_velocity@0.5"]["rms_body_accel_ratio"] > 1.1
    assert by["delay:0.02"]["rms_body_accel_ratio"] > 1.1
    out = write_fault_study(rows, tmp_path / "faults", settings={"controller": "lqr"},
                            title="lqr")
    with open(out / "faults.csv", newline="") as fh:
        back = list(csv.DictReader(fh))
    assert [r["fault"] for r in back] == [r["fault"] for r in rows]
    assert float(back[1]["rms_body_accel"]) == pytest.approx(rows[1]["rms_body_accel"],
                                                             rel=1e-12)
    assert (out / "faults.png").stat().st_size > 1000
    assert json.loads((out / "settings.json").read_text())["controller"] == "lqr"


def test_cli_fault_option_and_faults_command(capsys, tmp_path):
    base = ["simulate", "--controller", "lqr", "--ideal-force", "--duration", "2", "--json"]
    assert main(base) == 0
    clean = json.loads(capsys.readouterr().out)
    assert main([*base, "--fault", "stuck:body_velocity@0.5", "--fault", "delay:0.005"]) == 0
    faulty = json.loads(capsys.readouterr().out)
    assert faulty["settings"]["faults"] == ["stuck:body_velocity@0.5", "delay:0.005"]
    assert faulty["rms_body_accel"] != clean["rms_body_accel"]
    out = tmp_path / "f"
    code = main(["faults", "--controller", "lqr", "--ideal-force", "--duration", "1",
                 "--fault", "stuck:body_velocity@0.5", "--out", str(out)])
    text = capsys.readouterr().out
    assert code == 0 and "| `stuck:body_velocity@0.5` |" in text
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == [
        "faults.csv", "faults.md", "faults.png", "settings.json"]
    assert math.isfinite(float(next(csv.DictReader(open(out / "faults.csv")))["rms_body_accel"]))
