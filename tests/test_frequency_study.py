"""Frequency analysis of named designs (studies/frequency.py) and ``suspension-ocp frequency``:
the closed loops' RMS from the PSD against time simulations, the written files against closed
forms."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from suspension_ocp.cli import main
from suspension_ocp.outputs import MARKER
from suspension_ocp.params import VehicleParams
from suspension_ocp.road import ISO8608_BAND, iso8608_road
from suspension_ocp.sim.simulate import simulate
from suspension_ocp.studies.design_file import load_vehicle
from suspension_ocp.studies.designs import build_design
from suspension_ocp.studies.frequency import FREQUENCY_FILES, design_frequency
from suspension_ocp.synthesis.frequency import frequency_grid

CAR = load_vehicle("car").vehicle
SPEED = 10.0


def _passive_body_accel(v: VehicleParams, s: np.ndarray) -> np.ndarray:
    """|body accel / z_r| of the passive quarter car (1)-(2), written out by hand."""
    ms, mu = v.sprung_mass, v.unsprung_mass
    ks, cs, kt, ct = (v.suspension_stiffness, v.suspension_damping, v.tire_stiffness,
                      v.tire_damping)
    delta = (ms * s**2 + cs * s + ks) * (mu * s**2 + (cs + ct) * s + ks + kt) - (cs * s + ks)**2
    return s**2 * (cs * s + ks) * (ct * s + kt) / delta


def _read_csv(path):
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def _rms_against_simulation(design, tolerance: float, seed: int = 0) -> None:
    """RMS over the ISO band from the design's closed-loop PSD against a 120 s run on a
    spectral road (the PSD (8) inside 0.011 .. 2.83 1/m, nothing outside)."""
    w = frequency_grid(ISO8608_BAND[0] * SPEED, ISO8608_BAND[1] * SPEED, 3000)
    fr = design_frequency(design, w, road_class="C", speed=SPEED)
    road = iso8608_road("C", speed=SPEED, duration=120.0, dt=1e-3, seed=seed, method="spectral")
    metrics = simulate(design.plant, design.controller, road,
                       dt=design.dt).compute_metrics((5.0, 120.0))
    for label, rms in fr.rms.items():
        name = "rms_" + label.split(" [")[0]
        assert metrics[name] == pytest.approx(rms, rel=tolerance), (design.name, name)


def test_lqr_on_the_ideal_force_car_rms_from_its_psd_matches_a_simulation():
    """The sampled (1 ms) LQR loop: seeds 0-2 gave ratios 0.991 .. 1.017; 5 % tolerance."""
    design = build_design("lqr", vehicle=CAR, speed=SPEED, road_class="C", ideal_force=True)
    _rms_against_simulation(design, 0.05)


@pytest.mark.slow
@pytest.mark.parametrize("name, tolerance", [("lqr", 0.05), ("fpl", 0.08)])
def test_hydraulic_designs_rms_from_their_psd_matches_a_simulation(name, tolerance):
    """The truck's multi-rate loops through the cylinder, linearised at the operating point.
    Seeds 0-2 gave 0.981 .. 1.011 (LQR) and 0.964 .. 1.036 (FPL, whose fuzzy PID is
    linearised): tolerances 5 % and 8 %."""
    design = build_design(name, vehicle=VehicleParams.paper(), speed=SPEED, road_class="C")
    _rms_against_simulation(design, tolerance)


def test_frequency_command_writes_figures_and_csvs_that_match_the_closed_forms(tmp_path,
                                                                             capsys):
    out = tmp_path / "freq"
    argv = ["frequency", "--controller", "passive,lqr", "--vehicle", "car", "--ideal-force",
            "--points", "200", "--out", str(out)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert f"wrote 10 files to {out}" in text
    names = {p.name for p in out.iterdir()}
    assert set(FREQUENCY_FILES) | {"transmissibility.png", "psd.png", "loop_bode.png",
                                   "loop_nyquist.png", MARKER} == names
    assert json.loads((out / MARKER).read_text())["written_by"] == "suspension-ocp frequency"
    # passive body acceleration against the hand-written transfer function
    header, rows = _read_csv(out / "transmissibility.csv")
    data = np.array(rows, dtype=float)
    f = data[:, 0]
    assert f[0] == pytest.approx(0.1) and f[-1] == pytest.approx(100.0) and len(f) == 200
    col = header.index("passive.body_accel_magnitude [(m/s^2)/m]")
    np.testing.assert_allclose(data[:, col], np.abs(_passive_body_accel(CAR, 2j * math.pi * f)),
                               rtol=1e-9)
    # the invariant points' closed forms (the car has no tire damping: exact)
    header, rows = _read_csv(out / "invariant_points.csv")
    by_output = {r[0]: dict(zip(header, r)) for r in rows}
    ms, mu, kt = CAR.sprung_mass, CAR.unsprung_mass, CAR.tire_stiffness
    body = by_output["body_accel"]
    assert float(body["omega [rad/s]"]) == pytest.approx(math.sqrt(kt / mu), rel=1e-12)
    assert float(body["magnitude"]) == pytest.approx(kt / ms, rel=1e-12)
    assert body["exact"] == str(CAR.tire_damping == 0.0)
    header, rows = _read_csv(out / "margins.csv")
    assert [r[0] for r in rows] == ["lqr"]
    assert float(rows[0][header.index("phase_margin_deg")]) > 0


@pytest.mark.slow
def test_frequency_command_of_the_issue_writes_its_files(tmp_path, capsys):
    out = tmp_path / "f"
    assert main(["frequency", "--controller", "passive,lqr,fpl", "--out", str(out)]) == 0
    for name in ("transmissibility.png", "transmissibility.csv", "loop_bode.png",
                 "loop_nyquist.png", "loop.csv"):
        assert (out / name).stat().st_size > 0
    header, _ = _read_csv(out / "loop.csv")
    assert "lqr.L_magnitude [dB]" in header and "fpl.L_magnitude [dB]" in header
