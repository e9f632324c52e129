"""The command line: output format, JSON keys, and one-line errors with exit status 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from suspension_ocp.cli import main

JSON_KEYS = {
    "rms_body_accel", "rms_suspension_deflection", "rms_dynamic_tire_load",
    "peak_body_accel", "peak_suspension_deflection", "peak_dynamic_tire_load",
    "max_travel", "travel_ok", "tire_lift_off_fraction", "settings",
}


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_simulate_json_has_the_documented_keys(capsys):
    code, out, _ = run(capsys, "simulate", "--controller", "passive", "--road", "iso-c",
                       "--speed", "10", "--duration", "2", "--seed", "0", "--json")
    assert code == 0
    data = json.loads(out)
    assert JSON_KEYS <= set(data)
    assert data["settings"]["seed"] == 0 and data["settings"]["speed"] == 10.0
    assert isinstance(data["travel_ok"], bool)
    assert data["rms_body_accel"] > 0


def test_simulate_is_reproducible_and_seed_dependent(capsys):
    args = ["simulate", "--road", "iso-c", "--duration", "2", "--json"]
    a = json.loads(run(capsys, *args, "--seed", "1")[1])
    b = json.loads(run(capsys, *args, "--seed", "1")[1])
    c = json.loads(run(capsys, *args, "--seed", "2")[1])
    assert a == b
    assert a["rms_body_accel"] != c["rms_body_accel"]


def test_table_output_and_plot(capsys, tmp_path):
    png = tmp_path / "bump.png"
    code, out, _ = run(capsys, "simulate", "--road", "bump", "--duration", "3",
                       "--plot", str(png))
    assert code == 0
    assert "rms_body_accel" in out and "m/s^2" in out
    assert png.stat().st_size > 10_000


def test_vehicle_file_changes_the_result(capsys, tmp_path):
    path = tmp_path / "v.toml"
    assert run(capsys, "params", "--write", str(path))[0] == 0
    text = path.read_text().replace("sprung_mass = 5580.0", "sprung_mass = 3000.0")
    path.write_text(text)
    base = json.loads(run(capsys, "simulate", "--road", "bump", "--duration", "3", "--json")[1])
    light = json.loads(run(capsys, "simulate", "--road", "bump", "--duration", "3", "--json",
                           "--vehicle", str(path))[1])
    # A lighter body on the same springs accelerates more over the bump.
    assert light["peak_body_accel"] > base["peak_body_accel"]


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["simulate", "--speed", "0"], "speed"),
        (["simulate", "--speed", "-3"], "speed"),
        (["simulate", "--road", "iso-z"], "iso-z"),
        (["simulate", "--duration", "nan"], "duration"),
    ],
)
def test_bad_input_one_line_exit_2(capsys, argv, fragment):
    code, _, err = run(capsys, *argv)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0]
    assert "Traceback" not in err


def test_bad_files_one_line_exit_2(capsys, tmp_path):
    neg = tmp_path / "neg.toml"
    assert run(capsys, "params", "--write", str(neg))[0] == 0
    neg.write_text(neg.read_text().replace("sprung_mass = 5580.0", "sprung_mass = -5.0"))
    partial = tmp_path / "partial.toml"
    partial.write_text("[vehicle]\nsprung_mass = 300.0\n")  # not filled from the truck
    bad = tmp_path / "bad.toml"
    bad.write_text("[vehicle\n")
    csv = tmp_path / "road.csv"
    csv.write_text("distance,height\n0,0\n1,abc\n")
    for argv, fragment in [
        (["simulate", "--vehicle", str(neg)], "sprung_mass must be > 0 kg"),
        (["simulate", "--vehicle", str(partial)], "missing key(s) unsprung_mass"),
        (["simulate", "--vehicle", str(bad)], "not valid TOML"),
        (["simulate", "--road-file", str(csv)], "road.csv"),
    ]:
        code, _, err = run(capsys, *argv)
        assert code == 2, argv
        assert len(err.strip().splitlines()) == 1 and fragment in err, err


def test_console_entry_point_no_traceback():
    proc = subprocess.run([sys.executable, "-m", "suspension_ocp", "simulate", "--speed", "-1"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.count("\n") == 1


ACTIVE_JSON_KEYS = JSON_KEYS | {"max_actuator_force", "min_actuator_force",
                                "actuator_saturation_fraction"}


@pytest.mark.parametrize("controller", ["lqr", "fpl"])
def test_simulate_active_json_reports_the_cylinder_force(capsys, controller):
    code, out, _ = run(capsys, "simulate", "--controller", controller, "--road", "bump",
                       "--duration", "2", "--json")
    assert code == 0
    data = json.loads(out)
    assert ACTIVE_JSON_KEYS <= set(data)
    # Total cylinder force (static share m_s g = 54.7 kN included) inside A1 p_s, -A2 p_s.
    assert 5580 * 9.80665 < data["max_actuator_force"] <= 5.67e-3 * 2.5e7
    assert -1.26e-3 * 2.5e7 <= data["min_actuator_force"] < 5580 * 9.80665
    assert 0.0 <= data["actuator_saturation_fraction"] <= 1.0


def test_margins_exit_0_when_met_and_1_naming_the_violated_margin(capsys):
    code, out, _ = run(capsys, "margins", "--controller", "lqr", "--min-gain-margin-db", "6",
                       "--min-phase-margin-deg", "45", "--min-delay-margin-ms", "5")
    assert code == 0, out
    assert "phase margin" in out and "all margins meet" in out
    code, out, _ = run(capsys, "margins", "--controller", "lqr", "--min-delay-margin-ms", "500")
    assert code == 1
    assert "FAILED" in out and "delay margin" in out and "500 ms" in out
    code, _, err = run(capsys, "margins", "--controller", "passive")
    assert code == 2 and "active controller" in err


def test_tune_writes_a_front_that_respects_its_bounds(capsys, tmp_path):
    import csv

    code, out, _ = run(capsys, "tune", "--pareto", "4", "--out", str(tmp_path),
                       "--max-deflection-rms", "0.006")
    assert code == 0, out
    rows = list(csv.DictReader(open(tmp_path / "pareto.csv")))
    assert len(rows) == 4
    assert (tmp_path / "pareto.png").stat().st_size > 10_000
    defl_key = next(k for k in rows[0] if k.startswith("rms_suspension_deflection"))
    for row in rows:
        if row[defl_key] not in ("", "nan"):
            assert float(row[defl_key]) <= 0.006 * (1 + 1e-4)
            assert float(row["phase_margin [deg]"]) >= 45.0
            assert float(row["delay_margin [ms]"]) >= 5.0


TUNE_KEYS = {"name", "gain_margin_db", "phase_margin_deg", "delay_margin_ms", "disk_margin",
             "rms_body_accel", "rms_suspension_deflection", "rms_dynamic_tire_load",
             "rms_actuator_force", "K", "period_s", "meets_floor", "hydraulic_loop"}


def _check_tuned(designs, vehicle):
    """Every returned design meets the floor where it runs, checked here independently."""
    import numpy as np
    from synthesis_reference import sampled_rms

    from suspension_ocp.models.quarter_car import quarter_car
    from suspension_ocp.studies.hydraulic_loop import hydraulic_loop_margins
    from suspension_ocp.synthesis.loop_plants import actuator_force_authority, with_actuator_lag
    from suspension_ocp.synthesis.margins import loop_margins, margin_check

    floor = dict(min_gain_margin_db=6.0, min_phase_margin_deg=45.0, min_delay_margin_ms=5.0)
    sys = with_actuator_lag(quarter_car(vehicle).linearize(), 1 / 300)
    for d in designs:
        assert TUNE_KEYS <= set(d), set(TUNE_KEYS) - set(d)
        K, T = np.array([d["K"]]), d["period_s"]
        assert T == pytest.approx(1e-3)  # the outer controllers' period (OUTER_PERIOD)
        assert margin_check(loop_margins(sys, K, period=T), **floor) == []
        hyd = hydraulic_loop_margins(K, sys.state_names, vehicle=vehicle)
        assert margin_check(hyd, **floor) == []
        assert d["phase_margin_deg"] >= 45 and d["delay_margin_ms"] >= 5
        assert d["gain_margin_db"] is None or d["gain_margin_db"] >= 6
        rms = sampled_rms(sys, K, T)
        assert rms["actuator_force"] <= actuator_force_authority(vehicle) / 3 * (1 + 1e-4)
        assert d["rms_body_accel"] == pytest.approx(rms["body_accel"], rel=1e-6)


def test_tune_json_designs_meet_the_floor_for_the_truck(capsys, vehicle):
    code, out, _ = run(capsys, "tune", "--json", "--robust")
    assert code == 0
    designs = json.loads(out)
    assert [d["name"] for d in designs] == ["min_accel", "robust"]
    assert all(d["meets_floor"] for d in designs)
    _check_tuned(designs, vehicle)


def test_tune_json_designs_meet_the_floor_for_a_passenger_car(capsys, tmp_path):
    from synthesis_reference import passenger_car

    car = passenger_car()
    path = tmp_path / "car.toml"
    path.write_text("[vehicle]\n" + "\n".join(
        f"{k} = {v!r}" for k, v in car.to_dict().items()) + "\n")
    code, out, err = run(capsys, "tune", "--json", "--vehicle", str(path), "--out",
                         str(tmp_path / "out"))
    assert code == 0, err
    designs = json.loads(out)
    _check_tuned(designs, car)
    # the gains written for later use are the ones printed
    import csv

    rows = list(csv.DictReader(open(tmp_path / "out" / "designs.csv")))
    assert [r["name"] for r in rows] == [d["name"] for d in designs]
    ks = [float(v) for k, v in rows[0].items() if k.startswith("K[")]
    assert ks == pytest.approx(designs[0]["K"], rel=1e-15)


def test_tune_hides_fragile_designs_unless_asked(capsys):
    code, out, _ = run(capsys, "tune", "--json", "--allow-fragile")
    assert code == 0
    designs = {d["name"]: d for d in json.loads(out)}
    fragile = designs["min_accel_no_floor"]
    assert not fragile["meets_floor"]  # the unconstrained H2 optimum: PM about 12 deg
    assert fragile["phase_margin_deg"] < 45
    code, out, _ = run(capsys, "tune")
    assert code == 0
    assert "min_accel_no_floor" not in out and "FRAGILE" not in out
    for word in ("GM-", "PM", "delay", "disk", "accel", "tire", "force"):
        assert word in out


def test_simulate_unilateral_tire(capsys, vehicle):
    code, out, _ = run(capsys, "simulate", "--road", "bump", "--duration", "3", "--json",
                       "--tire", "unilateral")
    assert code == 0
    data = json.loads(out)
    assert data["settings"]["tire"] == "unilateral"
    assert data["tire_lift_off_fraction"] > 0.0
    code, out, _ = run(capsys, "simulate", "--road", "bump", "--duration", "3", "--json")
    # The linear tire pulls the wheel back instead, so it reports more lift-off-time load.
    assert json.loads(out)["tire_lift_off_fraction"] != data["tire_lift_off_fraction"]


def test_bound_command_ranks_every_design_above_the_bound(capsys):
    code, out, _ = run(capsys, "bound", "--road", "bump", "--duration", "2")
    assert code == 0
    lines = {ln.split()[0]: float(ln.split()[1]) for ln in out.splitlines()[1:]}
    assert lines["PS"] == pytest.approx(1.0, abs=1e-5)
    assert all(lines["bound"] < lines[k] for k in ("PS", "LQR", "LQG", "FPL"))


def test_simulate_with_sensor_noise(capsys):
    args = ["simulate", "--controller", "lqg", "--ideal-force", "--duration", "2", "--json"]
    clean = json.loads(run(capsys, *args)[1])
    noisy = json.loads(run(capsys, *args, "--sensor-noise",
                           "body_accel=0.5,suspension_deflection=1e-3")[1])
    assert noisy["settings"]["sensor_noise"] == {"body_accel": 0.5,
                                                 "suspension_deflection": 1e-3}
    assert noisy["rms_body_accel"] != clean["rms_body_accel"]
    code, _, err = run(capsys, *args, "--sensor-noise", "body_accel:0.5")
    assert code == 2 and "name=std" in err


@pytest.mark.parametrize("command", ["tune", "margins", "export", "bound", "simulate"])
def test_garbage_road_exits_2_with_one_line_everywhere(capsys, command):
    code, out, err = run(capsys, command, "--road", "garbage")
    assert code == 2, out
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "garbage" in lines[0] and "iso-a" in lines[0]
    assert "bump" in lines[0]


def test_iso_h_means_class_h_everywhere(capsys):
    # class H (4^5 times class C's roughness) is beyond the truck: the wheel load passes
    # ten static loads (the tire deflects through its whole section, 0.3 m) and the
    # divergence guard stops the run with one line instead of printing its metrics
    code, out, err = run(capsys, "simulate", "--road", "ISO-H", "--duration", "2", "--json")
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "not physical" in lines[0] and "dynamic_tire_load" in lines[0]
    base = json.loads(run(capsys, "simulate", "--road", "iso-c", "--duration", "2",
                          "--json")[1])
    rough = json.loads(run(capsys, "simulate", "--road", "iso-f", "--duration", "2",
                           "--json")[1])
    assert rough["settings"]["road"] == "iso-f" and rough["settings"]["design_road_class"] == "F"
    # class F has 4^3 times class C's roughness: 8 times the RMS while the passive car
    # stays linear (inside its bump stops' clearance)
    assert rough["bump_stop_engaged_fraction"] == 0.0
    assert rough["rms_body_accel"] / base["rms_body_accel"] == pytest.approx(8.0, rel=1e-6)
    code, out, _ = run(capsys, "margins", "--controller", "lqr", "--road", "ISO-D")
    assert code == 0 and "designed for class D" in out
    # on class H no LQR meets the paper's bounds on the truck: the design says so
    code, _, err = run(capsys, "margins", "--controller", "lqr", "--road", "ISO-H")
    assert code == 2 and "class H" in err and len(err.strip().splitlines()) == 1
    code, out, _ = run(capsys, "margins", "--controller", "lqr", "--road", "bump")
    assert code == 0 and "class C (the study's design road; the bump has no" in out


def test_shipped_car_by_name(capsys):
    code, out, _ = run(capsys, "simulate", "--vehicle", "car", "--controller", "lqr",
                       "--ideal-force", "--road", "iso-c", "--speed", "15", "--duration",
                       "2", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["settings"]["vehicle"] == "car (shipped example)"
    assert any("sized for the vehicle" in n for n in data["settings"]["design_notes"])
    code, out, _ = run(capsys, "actuator", "--report", "--vehicle", "car")
    assert code == 0 and "sized for the vehicle" in out
    code, _, err = run(capsys, "simulate", "--vehicle", "bus")
    assert code == 2 and "truck, car" in err


def test_design_file_on_the_command_line(capsys, tmp_path):
    from suspension_ocp.studies.designs import build_design

    path = build_design("lqg", ideal_force=True, speed=12.0).save(tmp_path / "lqg.toml")
    code, out, _ = run(capsys, "margins", "--design", str(path))
    assert code == 0 and out.startswith("lqg:") and "at 12 m/s" in out
    code, out, _ = run(capsys, "simulate", "--design", str(path), "--duration", "2", "--json")
    assert code == 0
    settings = json.loads(out)["settings"]
    assert settings["controller"] == "lqg" and settings["design_speed"] == 12.0
    assert settings["speed"] == 12.0 and settings["ideal_force"] is True
    for argv, fragment in [
        (["margins", "--design", str(path), "--controller", "lqr"], "differs from the design"),
        (["margins", "--design", str(path), "--speed", "20"], "fixes the design speed"),
        (["simulate", "--design", str(path), "--vehicle", "car"], "not both"),
    ]:
        code, _, err = run(capsys, *argv)
        assert code == 2 and fragment in err and len(err.strip().splitlines()) == 1, argv


def test_every_design_command_takes_vehicle_and_design():
    from suspension_ocp.cli import build_parser

    parser = build_parser()
    for command in ("simulate", "margins", "tune", "bound", "export", "reproduce", "actuator"):
        args = parser.parse_args([command, "--vehicle", "car"])
        assert args.vehicle == "car"
        assert parser.parse_args([command, "--design", "d.toml"]).design == "d.toml"


@pytest.mark.slow
def test_tune_save_design_then_simulate_design_round_trip(capsys, tmp_path):
    """Issue 14 item 5: a returned design saved as a design file runs with simulate --design.

    References: the tuned gain (tune --json) is the gain in the file, read by the standard
    library's tomllib; the simulated RMS body acceleration on a 10 s class C record is
    within 10 % of the tuner's stationary RMS (an independent covariance computation on the
    lag model; the scatter of a 10 s record is a few per cent)."""
    import tomllib

    path = tmp_path / "tuned.toml"
    code, out, err = run(capsys, "tune", "--save-design", str(path), "--json")
    assert code == 0, err
    rows = json.loads(out)
    assert f"wrote {path}" in err
    raw = tomllib.loads(path.read_text(encoding="utf-8"))
    assert raw["design"]["controller"] == "lqr"
    K = rows[0]["K"]
    assert [raw["state_feedback"][k] for k in ("suspension_deflection", "tire_deflection",
                                                "body_velocity", "wheel_velocity")] == K[:4]
    code, out, err = run(capsys, "simulate", "--design", str(path), "--json")
    assert code == 0, err
    m = json.loads(out)
    assert m["settings"]["controller"] == "lqr" and not m["settings"]["ideal_force"]
    assert m["rms_body_accel"] == pytest.approx(rows[0]["rms_body_accel"], rel=0.10)


def test_reproduce_help_states_the_monte_carlo_defaults_it_uses():
    """The seed counts --help promises are the ones the study runs with."""
    import re

    from suspension_ocp.cli import build_parser
    from suspension_ocp.studies.monte_carlo import MonteCarloSettings

    sub = build_parser()._subparsers._group_actions[0].choices["reproduce"]
    text = " ".join(sub.format_help().split())
    mc = MonteCarloSettings()
    seeds = re.search(r"--seeds N road seeds of the Monte Carlo Table 5 \(>= 2; default (\d+)",
                      text)
    sweep = re.search(r"speed sweep with intervals \(>= 2; default (\d+)", text)
    assert seeds and int(seeds.group(1)) == mc.n_seeds
    assert sweep and int(sweep.group(1)) == mc.sweep_seeds


def test_the_cli_road_defaults_are_the_road_package_s():
    from suspension_ocp import road
    from suspension_ocp.cli import common

    assert common.DEFAULT_ROAD_METHOD == road.DEFAULT_ROAD_METHOD == "spectral"
    assert common.DEFAULT_ROAD_DT == road.DEFAULT_ROAD_DT
    assert set(common.ROAD_METHODS) == set(road.GENERATOR_METHODS)


@pytest.mark.parametrize("method", ["spectral", "filtered-noise"])
def test_an_explicit_road_method_is_honoured(method, capsys):
    """simulate's RMS equals the library run on the road made by the method asked for."""
    import numpy as np

    from suspension_ocp.control.passive import passive
    from suspension_ocp.models.quarter_car import quarter_car
    from suspension_ocp.road import iso8608_road
    from suspension_ocp.sim.simulate import simulate

    argv = ["simulate", "--controller", "passive", "--duration", "3", "--seed", "5",
            "--road-method", method, "--json"]
    assert main(argv) == 0
    got = json.loads(capsys.readouterr().out)["rms_body_accel"]
    plant = quarter_car()
    ref = {m: simulate(plant, passive(plant), iso8608_road(
        "C", speed=10.0, duration=3.0, dt=0.005, seed=5, method=m)).metrics["rms_body_accel"]
        for m in ("spectral", "filtered-noise")}
    assert got == pytest.approx(ref[method], rel=1e-9)
    other = next(m for m in ref if m != method)
    assert not np.isclose(got, ref[other], rtol=1e-3)
