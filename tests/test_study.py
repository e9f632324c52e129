"""The paper's study: files written, reproducible numbers, and the paper's orderings."""

from __future__ import annotations

import csv
import json

import pytest

from suspension_ocp.studies.paper import PAPER_TABLE5, run_paper_study


@pytest.mark.slow
def test_study_writes_everything_and_is_reproducible(tmp_path):
    a = run_paper_study(tmp_path / "a", fast=True, progress=False)
    run_paper_study(tmp_path / "b", fast=True, progress=False)
    for name in ("table5.csv", "table5.md", "speed_sweep.csv", "metrics.json", "README.md",
                 "optimal_bound.md"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    for fig in ("fig2_road_c", "fig3_bump", "fig8_speed_sweep", "fig9a_road_c", "fig9b_bump",
                "fig10a_road_c", "fig10b_bump", "fig11a_road_c", "fig11b_bump"):
        assert (tmp_path / "a" / f"{fig}.png").stat().st_size > 10_000, fig
    rows = list(csv.DictReader(open(tmp_path / "a" / "table5.csv")))
    assert {(r["road"], r["controller"]) for r in rows} == {
        (road, c) for road in ("iso-c", "bump") for c in ("PS", "LQR", "FPL")}
    # The paper's own values and decline ratios stand next to the model's (Table 5).
    fpl_c = next(r for r in rows if r["road"] == "iso-c" and r["controller"] == "FPL")
    assert float(fpl_c["paper_rms_body_accel"]) == PAPER_TABLE5["iso-c"]["fpl"][0]
    assert float(fpl_c["paper_decline_rms_body_accel_pct"]) == pytest.approx(42.58, abs=0.01)
    meta = json.loads((tmp_path / "a" / "metrics.json").read_text())
    assert meta["fast"] is True and meta["settings"]["seed"] == 2024
    assert "FAST MODE" in (tmp_path / "a" / "README.md").read_text()
    assert set(a["table5"]["bump"]) == {"passive", "lqr", "fpl"}
