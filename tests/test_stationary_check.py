"""The stationary check's wiring (studies/stationary_check.py).

Its predictions are each row's stationary values on the band-limited road, read
from :func:`stationary_indicators` (the study computes those once for Table 5):
here they are set against the linearised loops' values computed directly
(:func:`band_limited_rms`, :func:`fpl_statistical_linearisation`), and the
records' intervals against the records simulated one by one.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from suspension_ocp.road import iso8608_road
from suspension_ocp.sim.simulate import simulate
from suspension_ocp.studies.fpl_statistical import fpl_statistical_linearisation
from suspension_ocp.studies.monte_carlo import MonteCarloSettings, build_row
from suspension_ocp.studies.paper import StudySettings
from suspension_ocp.studies.records import record_indicators
from suspension_ocp.studies.stationary import band_limited_rms, held_fuzzy_gains
from suspension_ocp.studies.stationary_check import rms_interval, stationary_check

QUANTITIES = ("body_accel", "suspension_deflection", "dynamic_tire_load")


@pytest.fixture(scope="module")
def setup():
    settings = dataclasses.replace(StudySettings(), duration=2.0)
    mc = MonteCarloSettings(n_seeds=3, run_in=0.5)
    return settings, mc, stationary_check(["lqr", "fpl"], settings, mc)


def _rows(check, row, gains):
    return {c["indicator"].removeprefix("rms_"): c for c in check
            if c["row"] == row and c["gains"] == gains}


def test_a_linear_row_is_predicted_by_its_linearised_loop(setup):
    settings, _, check = setup
    d = build_row("lqr", ideal_force=True, speed=settings.speed, road_class=settings.road_class)
    want = band_limited_rms(d.margin_plant, d.margin_controller.linearize(),
                            roughness=settings.road_class, speed=settings.speed)
    got = _rows(check, "lqr", "as designed")
    assert set(got) == set(QUANTITIES)
    for q in QUANTITIES:
        assert got[q]["predicted"] == pytest.approx(want[q], rel=1e-12)
        assert got[q]["equilibrium"] is None
    assert not _rows(check, "lqr", "held at the operating point")  # only an FPL is held


def test_an_fpl_is_predicted_statistically_and_held_by_its_equilibrium(setup):
    settings, _, check = setup
    d = build_row("fpl", ideal_force=True, speed=settings.speed, road_class=settings.road_class)
    sl = fpl_statistical_linearisation(d, roughness=settings.road_class, speed=settings.speed)
    eq = band_limited_rms(d.margin_plant, d.margin_controller.linearize(),
                          roughness=settings.road_class, speed=settings.speed)
    scheduled = _rows(check, "fpl", "as designed")
    held = _rows(check, "fpl", "held at the operating point")
    for q in QUANTITIES:
        assert scheduled[q]["predicted"] == pytest.approx(sl.rms[q], rel=1e-12)
        assert scheduled[q]["equilibrium"] == pytest.approx(eq[q], rel=1e-12)
        assert held[q]["predicted"] == pytest.approx(eq[q], rel=1e-12)
        assert held[q]["equilibrium"] is None


def test_the_intervals_pool_the_records_of_the_held_design(setup):
    settings, mc, check = setup
    d = held_fuzzy_gains(build_row("fpl", ideal_force=True, speed=settings.speed,
                                   road_class=settings.road_class))
    recs = [record_indicators(simulate(d.plant, d.controller, iso8608_road(
        settings.road_class, speed=settings.speed, duration=mc.run_in + settings.duration,
        dt=settings.road_dt, seed=s, method=settings.road_method), dt=d.dt),
        discard=mc.run_in) for s in mc.seeds]
    held = _rows(check, "fpl", "held at the operating point")
    for q in QUANTITIES:
        want = rms_interval([r[f"rms_{q}"] for r in recs], mc.confidence)
        assert held[q]["interval"].n == mc.n_seeds
        assert math.isclose(held[q]["interval"].mean, want.mean, rel_tol=1e-12)
        assert math.isclose(held[q]["interval"].half_width, want.half_width, rel_tol=1e-12)
