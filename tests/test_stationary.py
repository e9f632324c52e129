"""The stationary RMS on the band-limited road, against Lyapunov equations and records.

References from outside the code under test:

* as the band widens to the white road's, the frequency integral must reach the
  Lyapunov values of the white road velocity (``closed_loop_rms``, continuous;
  ``controller_rms``, the discrete loop), solved by scipy's Lyapunov solvers;
* the band-limited road's own velocity variance has the closed form
  ``(2 pi v)^2 G_q(n0) n0^2 (n_hi - n_lo)``, which the integral of a unit
  transfer gives;
* the records of the linear loops (LQR; the FPLs with their fuzzy gains held at
  the operating point) scatter around the integral: the Monte Carlo estimator with
  its run-in is unbiased (slow).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from suspension_ocp.exceptions import SimulationError
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.road import DEFAULT_ROAD_DT, iso8608_road
from suspension_ocp.sim.simulate import simulate
from suspension_ocp.studies.monte_carlo import (
    MonteCarloSettings,
    build_row,
    record_indicators,
    t_interval,
)
from suspension_ocp.studies.stationary import band_limited_rms, held_fuzzy_gains
from suspension_ocp.studies.study_tables import rms_interval
from suspension_ocp.synthesis.covariance import closed_loop_rms, controller_rms

WIDE = (1e-5, 40.0)  # 1/m: 1e-4 .. 400 Hz at 10 m/s, inside the 1 ms loop's Nyquist


def test_the_integral_reaches_the_white_road_lyapunov_value_as_the_band_widens():
    lin = quarter_car().linearize()
    white = closed_loop_rms(lin, np.zeros((1, lin.n_states)), roughness="C", speed=10.0)
    wide = band_limited_rms(lin, None, roughness="C", speed=10.0, band=WIDE,
                            n_frequencies=8000)
    for q in ("body_accel", "suspension_deflection"):
        assert wide[q] == pytest.approx(white[q], rel=2e-3), q
    # the paper's band holds most of it: nothing of the body or wheel mode lies outside
    band = band_limited_rms(lin, None, roughness="C", speed=10.0)
    assert band["body_accel"] == pytest.approx(white["body_accel"], rel=5e-3)


def test_the_discrete_loop_reaches_controller_rms_as_the_band_widens():
    d = build_row("lqr", ideal_force=True)
    ctrl = d.margin_controller.linearize()
    white = controller_rms(d.margin_plant, ctrl, roughness="C", speed=10.0)
    wide = band_limited_rms(d.margin_plant, ctrl, roughness="C", speed=10.0, band=WIDE,
                            n_frequencies=8000)
    for q in ("body_accel", "suspension_deflection", "actuator_force"):
        assert wide[q] == pytest.approx(white[q], rel=5e-3), q


def test_the_tire_load_holds_the_band_limited_road_velocity_term():
    """c_t dz_r: its variance is c_t^2 times the road velocity's closed-form variance."""
    lin = quarter_car().linearize()
    v = quarter_car().params["vehicle"]
    lo, hi = 0.011, 2.83
    road_var = (2 * math.pi * 10.0) ** 2 * 256e-6 * 0.1 ** 2 * (hi - lo)
    # a tire on a rigid body and wheel: only the road moves, so the load's damping part is
    # -c_t dz_r; check the road-velocity level itself through the integral's scaling
    out = band_limited_rms(lin, None, roughness="C", speed=10.0)
    spring_only = band_limited_rms(
        dataclasses.replace(lin, F=np.where(
            np.arange(lin.F.shape[0])[:, None] == lin.output_index("dynamic_tire_load"),
            0.0, lin.F)), None, roughness="C", speed=10.0)
    assert out["dynamic_tire_load"] > spring_only["dynamic_tire_load"]
    # the added variance is at most c_t^2 var(dz_r) plus the cross term's bound
    extra = out["dynamic_tire_load"] ** 2 - spring_only["dynamic_tire_load"] ** 2
    assert abs(extra) <= v.tire_damping ** 2 * road_var + 2 * v.tire_damping * math.sqrt(
        road_var) * spring_only["dynamic_tire_load"]


def test_more_frequencies_move_nothing():
    d = build_row("fpl", ideal_force=True)
    ctrl = d.margin_controller.linearize()
    a = band_limited_rms(d.margin_plant, ctrl, roughness="C", speed=10.0)
    b = band_limited_rms(d.margin_plant, ctrl, roughness="C", speed=10.0, n_frequencies=16000)
    for q in a:
        assert a[q] == pytest.approx(b[q], rel=1e-5), q


@pytest.mark.parametrize(("kw", "fragment"), [
    (dict(band=(2.0, 1.0)), "band"),
    (dict(band=(0.0, 1.0)), "band"),
    (dict(band="wide"), "band"),
    (dict(n_frequencies=10), "n_frequencies"),
])
def test_bad_input_names_the_argument(kw, fragment):
    lin = quarter_car().linearize()
    with pytest.raises(SimulationError, match=fragment):
        band_limited_rms(lin, None, roughness="C", speed=10.0, **kw)


def _records(design, seeds, run_in):
    return [record_indicators(simulate(design.plant, design.controller, iso8608_road(
        "C", speed=10.0, duration=run_in + 10.0, dt=DEFAULT_ROAD_DT, seed=s,
        method="spectral"), dt=design.dt), discard=run_in) for s in seeds]


@pytest.mark.slow
@pytest.mark.parametrize("row", ["passive", "lqr", "fpl", "fpl-tuned"])
def test_the_monte_carlo_with_its_run_in_contains_the_stationary_prediction(row):
    """100 records of 10 s after the study's 2 s run-in, spectral road at 5 ms.

    The pooled RMS (``rms_interval``: the root of the mean of the mean squares, which
    estimates the stationary RMS without the Jensen bias of a mean of RMS values).

    The LQR is linear as simulated; the FPLs are simulated with their fuzzy gains held
    at the operating point (``held_fuzzy_gains``: quantisation factors a millionth of the
    design's keep the fuzzy inputs at zero, the gains at K0 + q dK(0, 0)), which is the
    loop the prediction linearises; its stationary values are the design's (asserted).
    Each of the three indicators' 95 % intervals holds the prediction.
    (With the gains scheduled, the FPLs' deflection is 2.5-4.0 % above it, outside its
    interval: the fuzzy scheduling's effect, which the statistically linearised
    prediction takes in, ``tests/test_fpl_statistical.py``.)
    """
    run_in = MonteCarloSettings().run_in
    if row == "passive":
        design = build_row(row, ideal_force=True)
        lin = quarter_car(design.spec.vehicle).linearize()
        predicted = band_limited_rms(lin, None, roughness="C", speed=10.0)
        recs = _records(design, range(1000, 1100), run_in)
        for q in ("body_accel", "suspension_deflection", "dynamic_tire_load"):
            iv = rms_interval([r[f"rms_{q}"] for r in recs])
            assert iv.covers(predicted[q]), (row, q, iv, predicted[q])
        return
    if row == "lqr":
        design = ref = build_row(row, ideal_force=True)
    else:
        ref = build_row(row, ideal_force=True)
        design = held_fuzzy_gains(ref)
    predicted = band_limited_rms(ref.margin_plant, ref.margin_controller.linearize(),
                                 roughness="C", speed=10.0)
    held = band_limited_rms(design.margin_plant, design.margin_controller.linearize(),
                            roughness="C", speed=10.0)
    for q in predicted:
        assert held[q] == pytest.approx(predicted[q], rel=1e-9), q
    recs = _records(design, range(1000, 1100), run_in)
    for q in ("body_accel", "suspension_deflection", "dynamic_tire_load"):
        iv = rms_interval([r[f"rms_{q}"] for r in recs])
        assert iv.covers(predicted[q]), (row, q, iv, predicted[q])


def test_the_pooled_rms_interval_is_the_mean_square_s_mapped():
    """sqrt of the mean square, half-width by the delta method: checked with scipy."""
    from scipy import stats

    x = np.array([1.0, 2.0, 2.5, 3.0])
    iv = rms_interval(x)
    ms = x ** 2
    half = stats.t.ppf(0.975, 3) * ms.std(ddof=1) / 2.0
    assert iv.mean == pytest.approx(math.sqrt(ms.mean()))
    assert iv.half_width == pytest.approx(half / (2 * math.sqrt(ms.mean())))


@pytest.mark.slow
def test_without_the_run_in_the_passive_records_sit_below_the_stationary_value():
    """What the run-in is for: from rest, 10 s passive records are biased low."""
    design = build_row("passive", ideal_force=True)
    lin = quarter_car(design.spec.vehicle).linearize()
    predicted = band_limited_rms(lin, None, roughness="C", speed=10.0)["body_accel"]
    seeds = range(1000, 1064)
    cold = t_interval([r["rms_body_accel"] for r in _records(design, seeds, 0.0)])
    warm = t_interval([r["rms_body_accel"] for r in _records(design, seeds, 2.0)])
    assert cold.high < predicted
    assert warm.mean > cold.mean


def test_holding_the_fuzzy_gains_leaves_the_linearisation_unchanged():
    """The quantisation factors do not enter the linearised loop (docs/fpl-tuning.md)."""
    d = build_row("fpl", ideal_force=True)
    held = held_fuzzy_gains(d)
    assert held.spec.position_gains.error_quantization == pytest.approx(
        1e-6 * d.spec.position_gains.error_quantization)
    a, b = d.margin_controller.linearize(), held.margin_controller.linearize()
    np.testing.assert_allclose(np.asarray(b.A), np.asarray(a.A), rtol=1e-12, atol=0)
    np.testing.assert_allclose(np.asarray(b.D), np.asarray(a.D), rtol=1e-12, atol=0)
    with pytest.raises(SimulationError, match="FPL"):
        held_fuzzy_gains(build_row("lqr", ideal_force=True))
