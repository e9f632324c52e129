"""The paper's study: files written, reproducible, and the orderings the project claims.

``results/README.md`` claims, on the class C road and on the bump, that the LQR and
the FPL each reduce all three indicators of Table 5 against the passive suspension
(PS) and keep the travel within the paper's +/-110 mm (section 3.2, assumption (2)).
This test runs the study (fast mode: 2 s records) and checks those claims on the
files it writes, and that the files agree with each other.
"""

from __future__ import annotations

import csv
import json

import pytest

from suspension_ocp.studies.paper import run_paper_study

INDICATORS = ("rms_body_accel", "rms_suspension_deflection", "rms_dynamic_tire_load")
ROADS = ("iso-c", "bump")
CONTROLLERS = {"PS": "passive", "LQR": "lqr", "FPL": "fpl"}
TRAVEL_LIMIT = 0.110  # m, the paper's section 3.2, assumption (2)
# The paper's Table 5, as printed: RMS body acceleration (m/s^2) on the class C road.
PAPER_PS_ACCEL_C, PAPER_FPL_ACCEL_C = 0.5273, 0.3028


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    returned = run_paper_study(out / "a", fast=True, progress=False)
    # the second run on two worker processes: the files must not depend on it
    run_paper_study(out / "b", fast=True, progress=False, jobs=2)
    rows = list(csv.DictReader(open(out / "a" / "table5.csv", encoding="utf-8")))
    meta = json.loads((out / "a" / "metrics.json").read_text(encoding="utf-8"))
    return out, returned, rows, meta


@pytest.mark.slow
def test_study_files_are_complete_and_reproducible(study):
    out, returned, rows, meta = study
    for name in ("table5.csv", "table5.md", "speed_sweep.csv", "metrics.json", "README.md",
                 "optimal_bound.md"):
        assert (out / "a" / name).read_bytes() == (out / "b" / name).read_bytes(), name
    for fig in ("fig2_road_c", "fig3_bump", "fig8_speed_sweep", "fig9a_road_c", "fig9b_bump",
                "fig10a_road_c", "fig10b_bump", "fig11a_road_c", "fig11b_bump"):
        assert (out / "a" / f"{fig}.png").stat().st_size > 10_000, fig
    assert {(r["road"], r["controller"]) for r in rows} == {
        (road, c) for road in ROADS for c in CONTROLLERS}
    assert meta["fast"] is True and meta["settings"]["seed"] == 2024
    assert "FAST MODE" in (out / "a" / "README.md").read_text(encoding="utf-8")
    assert set(returned["table5"]["bump"]) == set(CONTROLLERS.values())


@pytest.mark.slow
def test_monte_carlo_files_hold_every_record_and_do_not_depend_on_jobs(study):
    out, returned, _, _ = study
    for name in ("monte_carlo.csv", "speed_sweep_ci.csv", "bump_sensitivity.csv",
                 "fairness.md"):
        assert (out / "a" / name).read_bytes() == (out / "b" / name).read_bytes(), name
    assert (out / "a" / "fairness_front.png").stat().st_size > 10_000
    mc = returned["monte_carlo"]
    records = list(csv.DictReader(open(out / "a" / "monte_carlo.csv", encoding="utf-8")))
    # fast mode: 3 seeds per Table 5 row, 2 per sweep row and speed
    table_rows = {r["row"] for r in records if float(r["speed_kmh"]) == 36.0}
    n_sweep = 3 * 4 * 2
    assert len(records) == 3 * len(mc.summary) + n_sweep
    assert {"passive", "lqr", "fpl", "lqr-paper", "fpl-paper"} <= table_rows
    # each record's RMS accel is that record's: the passive ones differ across seeds
    ps = [float(r["rms_body_accel"]) for r in records
          if r["row"] == "passive" and float(r["speed_kmh"]) == 36.0]
    assert len(set(ps)) == len(ps)
    text = (out / "a" / "table5.md").read_text(encoding="utf-8")
    assert "over 3 seeds (Monte Carlo)" in text and "stationary" in text


@pytest.mark.slow
def test_table5_csv_holds_the_metrics_json_numbers(study):
    _, returned, rows, meta = study
    for r in rows:
        metrics = meta["table5"][r["road"]][CONTROLLERS[r["controller"]]]
        ps = meta["table5"][r["road"]]["passive"]
        for k in INDICATORS:
            # Python writes floats in the shortest form that reads back exactly
            assert float(r[k]) == metrics[k], (r["road"], r["controller"], k)
            # the decline ratio of Table 5, 100 (PS - x) / PS, from the JSON numbers
            assert float(r[f"decline_{k}_pct"]) == pytest.approx(
                100 * (ps[k] - metrics[k]) / ps[k], rel=1e-12, abs=1e-12)
        assert float(r["max_travel"]) == metrics["max_travel"]
    # and the JSON holds what the study returned
    assert meta["table5"] == json.loads(json.dumps(returned["table5"], default=str))
    # the paper's own numbers stand next to the model's, and their decline too
    fpl_c = next(r for r in rows if r["road"] == "iso-c" and r["controller"] == "FPL")
    assert float(fpl_c["paper_rms_body_accel"]) == PAPER_FPL_ACCEL_C
    assert float(fpl_c["paper_decline_rms_body_accel_pct"]) == pytest.approx(
        100 * (PAPER_PS_ACCEL_C - PAPER_FPL_ACCEL_C) / PAPER_PS_ACCEL_C, rel=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("road", ROADS)
@pytest.mark.parametrize("controller", ["LQR", "FPL"])
def test_active_designs_beat_passive_in_all_three_indicators(study, road, controller):
    _, _, rows, _ = study
    row = {r["controller"]: r for r in rows if r["road"] == road}
    for k in INDICATORS:
        assert float(row[controller][k]) < float(row["PS"][k]), k
        assert float(row[controller][f"decline_{k}_pct"]) > 0, k


@pytest.mark.slow
@pytest.mark.parametrize("road", ROADS)
def test_travel_stays_within_the_paper_limit(study, road):
    _, _, rows, meta = study
    for r in (r for r in rows if r["road"] == road and r["controller"] != "PS"):
        assert 0 < float(r["max_travel"]) <= TRAVEL_LIMIT, r["controller"]
        assert r["travel_ok"] == "True"
    assert meta["settings"]["duration"] == 2.0  # fast mode, as the README says


def test_jobs_must_be_a_positive_integer_and_the_cli_says_so_in_one_line(tmp_path, capsys):
    from suspension_ocp.cli import main
    from suspension_ocp.exceptions import SimulationError

    for bad in (0, -1, 1.5, True, "2"):
        with pytest.raises(SimulationError, match="jobs must be an integer >= 1"):
            run_paper_study(tmp_path / "never", jobs=bad)
    assert not (tmp_path / "never").exists()  # refused before any work or file
    assert main(["reproduce", "--out", str(tmp_path / "cli"), "--jobs", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "jobs must be an integer >= 1" in err
