"""The tuned FPL: no worse than the rule FPL, within its constraints, confirmed in time.

References: the stationary RMS of the built controllers' linearisations
(:func:`~suspension_ocp.synthesis.covariance.controller_rms`, scipy), the
margins of their loops (:func:`~suspension_ocp.synthesis.margins.loop_margins`,
a 4000-point sweep), and Monte Carlo simulations of the nonlinear designs
(fuzzy gains, saturations) on the ideal-force car. Every test here tunes
(20-40 s of IPOPT and design building): all are slow.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

from suspension_ocp.cli import main
from suspension_ocp.road import iso8608_road
from suspension_ocp.sim.simulate import simulate
from suspension_ocp.studies.designs import Design
from suspension_ocp.studies.fpl_tuning import (
    DEFAULT_MAX_SENSITIVITY,
    INDICATORS,
    TUNABLE,
    fpl_tuning,
)
from suspension_ocp.synthesis.covariance import controller_rms
from suspension_ocp.synthesis.margins import loop_margins

pytestmark = pytest.mark.slow

ROAD = dict(roughness="C", speed=10.0)


@pytest.fixture(scope="module")
def tuned():
    return fpl_tuning(ideal_force=True)


@pytest.fixture(scope="module")
def free_lqg():
    """The FPL block and the LQG's weights q1..q4 tuned."""
    return fpl_tuning(ideal_force=True, free=TUNABLE)


def _objective(rms, passive):
    return np.mean([rms[q] / passive[q] for q in INDICATORS])


def test_the_tuned_fpl_is_no_worse_and_meets_its_constraints(tuned, tmp_path):
    plant = tuned.plant
    rule = controller_rms(plant, tuned.start.margin_controller.linearize(), **ROAD)
    lin = tuned.design.margin_controller.linearize()
    new = controller_rms(plant, lin, **ROAD)
    passive = tuned.passive_rms
    assert _objective(new, passive) <= _objective(rule, passive)
    for q, bound in tuned.bounds.items():
        assert new[q] <= bound * (1 + 1e-6), q
    # the budget defaults to the rule FPL's own force: the comparison is at equal force
    assert tuned.bounds["actuator_force"] == pytest.approx(rule["actuator_force"], rel=1e-9)
    m = loop_margins(plant, lin)
    assert m.closed_loop_stable
    # |S| <= 1.307 on the tuner's 300-point grid; the dense sweep may find 1 % more
    assert m.sensitivity_peak <= DEFAULT_MAX_SENSITIVITY * 1.01
    assert m.phase_margin_deg >= 45.0 - 1.0
    assert min(m.gain_margin_upper_db, -m.gain_margin_lower_db) >= 6.0
    # the design file holds the tuned parameters and rebuilds the same controller
    path = tuned.design.save(tmp_path / "tuned.toml")
    again = Design.load(path)
    assert again.spec.impedance == tuned.design.spec.impedance
    assert again.spec.position_gains == tuned.design.spec.position_gains
    assert again.spec.weights == tuned.start.spec.weights  # held by default
    np.testing.assert_allclose(np.asarray(again.margin_controller.linearize().A),
                               np.asarray(lin.A), rtol=0, atol=1e-12)


def test_freeing_the_lqg_weights_is_no_worse_and_saves_them(tuned, free_lqg, tmp_path):
    """Both start at the rule FPL; the free weights contain the held ones' point."""
    plant, passive = tuned.plant, tuned.passive_rms
    lin = free_lqg.design.margin_controller.linearize()
    free = controller_rms(plant, lin, **ROAD)
    held = controller_rms(plant, tuned.design.margin_controller.linearize(), **ROAD)
    assert _objective(free, passive) <= _objective(held, passive) * (1 + 1e-6)
    for q, bound in free_lqg.bounds.items():
        assert free[q] <= bound * (1 + 1e-6), q
    m = loop_margins(plant, lin)
    assert m.closed_loop_stable and m.sensitivity_peak <= DEFAULT_MAX_SENSITIVITY * 1.01
    assert m.phase_margin_deg >= 45.0 - 1.0
    # the LQG's weights q1..q4 are tuned and saved; r is the start's
    again = Design.load(free_lqg.design.save(tmp_path / "tuned.toml"))
    assert again.spec.weights == free_lqg.design.spec.weights
    assert [again.spec.weights[k] for k in ("q1", "q2", "q3", "q4")] == pytest.approx(
        free_lqg.tuned_values[7:], rel=1e-12)
    assert again.spec.weights["r"] == free_lqg.start.spec.weights["r"]
    assert again.spec.weights != free_lqg.start.spec.weights
    rebuilt = again.margin_controller.linearize()
    for name in "ABCD":  # the LQG's gain enters C and D
        ref = np.asarray(getattr(lin, name))
        np.testing.assert_allclose(np.asarray(getattr(rebuilt, name)), ref, rtol=0,
                                   atol=1e-12 * max(1.0, np.max(np.abs(ref))), err_msg=name)


def _monte_carlo(design, seeds, duration=60.0, settle=5.0):
    """RMS over each record after ``settle`` s, on the ideal-force car, road step 1 ms."""
    v = design.spec.vehicle
    rows = []
    for seed in seeds:
        road = iso8608_road("C", speed=10.0, duration=duration + settle, dt=1e-3, seed=seed,
                            stationary_start=True)
        res = simulate(design.plant, design.controller, road, dt=design.dt)
        keep = res.time >= settle
        # the stationary figures' tire load: without the white road-velocity term -c_t dz_r
        load = (v.tire_stiffness * res.signal("tire_deflection")
                + v.tire_damping * res.signal("wheel_velocity"))
        series = {"body_accel": res.signal("body_accel"),
                  "suspension_deflection": res.signal("suspension_deflection"),
                  "dynamic_tire_load": load, "actuator_force": res.signal("actuator_force")}
        rows.append({q: float(np.sqrt(np.mean((s[keep] - np.mean(s[keep])) ** 2)))
                     for q, s in series.items()})
    return {q: np.array([r[q] for r in rows]) for q in rows[0]}


def test_monte_carlo_confirms_the_stationary_prediction(tuned):
    """Eight 60 s records of the rule and the tuned designs, the same seeds for both.

    The designs are simulated as they are (fuzzy gain scheduling, saturation),
    the road is (9) sampled at 1 ms; the prediction is the linearised loop's.

    * What the tuning predicts, the ratio tuned / rule of each of the three
      indicators, is inside the 95 % interval of the seed-by-seed ratios
      (common random numbers). (The force, held at the budget, comes out
      0.99 of the rule's in the simulations: the linear loop does not see
      the saturations.)
    * Each RMS itself is inside its 95 % interval widened by 4 % of the
      prediction: the simulator's road gives the passive car 3.6 % less than
      its stationary value on all three indicators (16 seeds, measured by
      ``benchmarks/fpl_tuning.py``'s method), a bias of the road model that
      every design shares, not of the tuning.
    """
    seeds = range(8)
    t = stats.t.ppf(0.975, len(seeds) - 1)
    mc = _monte_carlo(tuned.design, seeds)
    mc_rule = _monte_carlo(tuned.start, seeds)
    for q in INDICATORS:
        ratio = mc[q] / mc_rule[q]
        half = t * ratio.std(ddof=1) / np.sqrt(ratio.size)
        predicted = tuned.tuned_rms[q] / tuned.start_rms[q]
        assert abs(ratio.mean() - predicted) <= half, (q, ratio.mean(), predicted, half)
    pred = controller_rms(tuned.plant, tuned.design.margin_controller.linearize(), **ROAD)
    for q, x in mc.items():
        half = t * x.std(ddof=1) / np.sqrt(x.size)
        assert abs(x.mean() - pred[q]) <= half + 0.04 * pred[q], (q, x.mean(), pred[q], half)


def test_the_cli_writes_a_design_file_simulate_runs(tmp_path, capsys):
    out = tmp_path / "tuned"
    assert main(["tune", "--design", "fpl", "--tune-lqg-weights", "--out", str(out)]) == 0
    capsys.readouterr()
    row = json.loads((out / "tuning.json").read_text(encoding="utf-8"))
    assert row["meets_floor"]
    assert row["objective"]["tuned"] <= row["objective"]["rule"]
    design = Design.load(out / "design.toml")
    assert not design.spec.ideal_force
    assert design.spec.impedance.target_stiffness == pytest.approx(
        row["parameters"]["target_stiffness [N/m]"]["tuned"], rel=1e-12)
    assert design.spec.weights["q1"] == pytest.approx(
        row["parameters"]["q1 [1/m^2]"]["tuned"], rel=1e-12)
    assert main(["simulate", "--design", str(out / "design.toml"), "--duration", "2"]) == 0
