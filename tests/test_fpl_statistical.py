"""The FPL's statistically linearised stationary prediction against its records.

References from outside the code under test:

* the equivalent controller (the linearisation with its command corrected by the
  position rows) against the FPL block itself rebuilt with constant gains equal to
  the equivalent ones (corrections 0) and linearised by CasADi;
* its covariance against the output variances of ``band_limited_rms``;
* the Monte Carlo of the FPL as designed, its gains scheduled by the fuzzy surface
  (slow): the pooled RMS's 95 % interval over the study's 160 seeds holds the
  statistically linearised prediction for the three indicators, where the
  equilibrium linearisation misses the deflection.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from suspension_ocp.exceptions import SimulationError
from suspension_ocp.road import DEFAULT_ROAD_DT, iso8608_road
from suspension_ocp.sim.simulate import simulate
from suspension_ocp.studies.designs import build_design
from suspension_ocp.studies.fpl_statistical import fpl_statistical_linearisation
from suspension_ocp.studies.monte_carlo import (
    MonteCarloSettings,
    build_row,
    record_indicators,
    stationary_indicators,
)
from suspension_ocp.studies.stationary import band_limited_rms
from suspension_ocp.studies.study_tables import rms_interval
from suspension_ocp.synthesis.closed_loop import discrete_closed_loop, road_input_form
from suspension_ocp.synthesis.covariance import road_velocity_psd
from suspension_ocp.synthesis.statistical_linearization import band_limited_state_covariance

ROAD = dict(roughness="C", speed=10.0)


@pytest.fixture(scope="module")
def fpl():
    d = build_row("fpl", ideal_force=True)
    return d, fpl_statistical_linearisation(d, **ROAD)


def test_the_equivalent_loop_is_the_fpl_with_constant_gains(fpl):
    d, sl = fpl
    spec = d.spec
    g = spec.position_gains
    const = dataclasses.replace(
        g, proportional_gain=sl.gains[0], integral_gain=sl.gains[1],
        derivative_gain=sl.gains[2], proportional_correction=0.0, integral_correction=0.0,
        derivative_correction=0.0)
    rebuilt = build_design("fpl", ideal_force=True, vehicle=spec.vehicle,
                           actuator=spec.actuator, weights=spec.weights,
                           impedance=spec.impedance, position_gains=const,
                           washout_frequency=spec.washout_frequency, speed=spec.speed,
                           road_class=spec.road_class, tire=spec.tire)
    ref = rebuilt.margin_controller.linearize()
    for m in ("A", "B", "C", "D"):
        np.testing.assert_allclose(np.asarray(getattr(sl.controller, m)),
                                   np.asarray(getattr(ref, m)), rtol=1e-9, atol=1e-9, err_msg=m)
    # the scheduling raises the derivative gain: the rules' dKd grows away from zero error
    assert sl.gains[2] > 1.2 * sl.equilibrium_gains[2]
    assert sl.iteration.change <= 1e-6 and sl.iteration.iterations <= 10


def test_the_covariance_integral_gives_band_limited_rms(fpl):
    d, sl = fpl
    cl = discrete_closed_loop(road_input_form(d.margin_plant, "velocity"), sl.controller)
    X = band_limited_state_covariance(cl, psd=road_velocity_psd("C", 10.0),
                                      band_hz=(0.011 * 10.0, 2.83 * 10.0))
    i = [n.split(" [")[0] for n in cl.output_names].index("suspension_deflection")
    c = np.asarray(cl.C)[i]
    assert np.sqrt(c @ X @ c) == pytest.approx(sl.rms["suspension_deflection"], rel=1e-9)
    # the equilibrium values are the linearisation's
    eq = band_limited_rms(d.margin_plant, d.margin_controller.linearize(), **ROAD)
    assert sl.equilibrium_rms == pytest.approx(eq, rel=1e-12)


def test_the_spectral_stationary_column_of_an_fpl_is_the_statistical_one(fpl):
    d, sl = fpl
    st = stationary_indicators("fpl", speed=10.0, road_class="C", road_method="spectral")
    for q in ("body_accel", "suspension_deflection", "dynamic_tire_load", "actuator_force"):
        assert st[f"rms_{q}"] == pytest.approx(sl.rms[q], rel=1e-9)
        assert st[f"equilibrium_rms_{q}"] == pytest.approx(sl.equilibrium_rms[q], rel=1e-9)


def test_bad_input_is_refused(fpl):
    with pytest.raises(SimulationError, match="FPL design"):
        fpl_statistical_linearisation(build_row("lqr", ideal_force=True), **ROAD)
    with pytest.raises(SimulationError, match="band"):
        fpl_statistical_linearisation(fpl[0], band=(0.011,), **ROAD)
    with pytest.raises(SimulationError, match="speed"):
        fpl_statistical_linearisation(fpl[0], roughness="C", speed=-1.0)


@pytest.mark.slow
@pytest.mark.parametrize("row", ["fpl", "fpl-tuned", "fpl-paper", "fpl-at-lqr-force"])
def test_the_monte_carlo_of_the_scheduled_fpl_holds_the_statistical_prediction(row):
    """The study's 160 seeds (0..159) of 10 s after its 2 s run-in, spectral road at 5 ms.

    5-25 s per design (the tuned one is tuned first). The FPL as designed: its fuzzy
    gains scheduled.
    """
    mc = MonteCarloSettings()
    d = build_row(row, ideal_force=True)
    sl = fpl_statistical_linearisation(d, **ROAD)
    recs = [record_indicators(simulate(d.plant, d.controller, iso8608_road(
        "C", speed=10.0, duration=mc.run_in + 10.0, dt=DEFAULT_ROAD_DT, seed=s,
        method="spectral"), dt=d.dt), discard=mc.run_in) for s in mc.seeds]
    for q in ("body_accel", "suspension_deflection", "dynamic_tire_load"):
        iv = rms_interval([r[f"rms_{q}"] for r in recs])
        assert iv.covers(sl.rms[q]), (row, q, iv, sl.rms[q])
    iv = rms_interval([r["rms_suspension_deflection"] for r in recs])
    assert not iv.covers(sl.equilibrium_rms["suspension_deflection"]), (
        row, iv, sl.equilibrium_rms["suspension_deflection"])


def test_the_stationary_check_predicts_the_scheduled_fpl_statistically(fpl):
    """Three seeds: the rows' predictions, not the verdict (the slow test has that)."""
    from types import SimpleNamespace

    from suspension_ocp.studies.study_tables import stationary_check

    d, sl = fpl
    settings = SimpleNamespace(road_class="C", speed=10.0, duration=2.0,
                               road_dt=DEFAULT_ROAD_DT, road_method="spectral")
    rows = stationary_check(["fpl"], settings, MonteCarloSettings(n_seeds=3, run_in=0.5))
    got = {(r["gains"], r["indicator"]): r for r in rows}
    for q in ("body_accel", "suspension_deflection", "dynamic_tire_load"):
        scheduled = got[("as designed", f"rms_{q}")]
        assert scheduled["predicted"] == pytest.approx(sl.rms[q], rel=1e-9)
        assert scheduled["equilibrium"] == pytest.approx(sl.equilibrium_rms[q], rel=1e-9)
        held = got[("held at the operating point", f"rms_{q}")]
        assert held["predicted"] == pytest.approx(sl.equilibrium_rms[q], rel=1e-9)
        assert held["equilibrium"] is None
