"""Monte Carlo Table 5: intervals that cover, shrink as 1/sqrt(N), and pair seeds.

References from outside the code under test: the known mean of seeded normal
draws and the binomial spread of the coverage; the Student-t quantiles of
scipy; the stationary variance of the passive quarter car from the continuous
Lyapunov equation (scipy), which the time-domain records must scatter around;
the orifice law ``q = k x sqrt(p_s - p_1)`` for the supply flow; and the H2
optimality of the acceleration-only LQR (no state feedback lies below it).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy import stats

from suspension_ocp.exceptions import SimulationError
from suspension_ocp.models.hydraulic.params import ActuatorParams
from suspension_ocp.models.hydraulic.smoothing import signed_sqrt, smooth_ramp
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.params import VehicleParams
from suspension_ocp.road import iso8608_road
from suspension_ocp.sim.simulate import simulate
from suspension_ocp.studies.designs import build_design
from suspension_ocp.studies.fairness import acceleration_force_front, weights_at_force
from suspension_ocp.studies.monte_carlo import (
    MonteCarloSettings,
    hydraulic_power,
    record_indicators,
    register_row,
    summarise,
    t_interval,
)
from suspension_ocp.synthesis.covariance import closed_loop_rms, sampled_closed_loop_rms
from suspension_ocp.synthesis.lqr import paper_lqr


def test_t_interval_covers_the_true_mean_95_percent_of_the_time():
    rng = np.random.default_rng(7)
    reps, n, mu = 2000, 10, 3.0
    hits = sum(t_interval(rng.normal(mu, 2.0, n)).covers(mu) for _ in range(reps))
    # binomial spread of the coverage over 2000 repetitions: sd 0.0049; 3 sd either side
    assert abs(hits / reps - 0.95) < 3 * math.sqrt(0.95 * 0.05 / reps)


def test_t_interval_half_width_is_t_quantile_times_standard_error():
    x = np.array([1.0, 2.0, 4.0, 7.0])
    iv = t_interval(x, confidence=0.9)
    assert iv.half_width == pytest.approx(stats.t.ppf(0.95, 3) * np.std(x, ddof=1) / 2.0)
    assert iv.mean == pytest.approx(3.5)


def test_half_width_shrinks_as_one_over_sqrt_n():
    rng = np.random.default_rng(11)
    mean_hw = {n: np.mean([t_interval(rng.normal(0.0, 1.0, n)).half_width
                           for _ in range(400)]) for n in (25, 100)}
    # E[hw] = t_{n-1} c4(n) sigma / sqrt(n); c4 is within 1 % of 1 at n >= 25
    law = 0.5 * stats.t.ppf(0.975, 99) / stats.t.ppf(0.975, 24)
    assert mean_hw[100] / mean_hw[25] == pytest.approx(law, rel=0.04)


def test_bad_samples_and_settings_are_refused():
    with pytest.raises(SimulationError, match="samples"):
        t_interval([])
    with pytest.raises(SimulationError, match="confidence"):
        t_interval([1.0, 2.0], confidence=1.5)
    with pytest.raises(SimulationError, match="n_seeds"):
        MonteCarloSettings(n_seeds=1)
    with pytest.raises(SimulationError, match="first_seed"):
        MonteCarloSettings(first_seed=-1)
    with pytest.raises(SimulationError, match="new row name"):
        register_row("lqr", "LQR again", lambda *a: None)


@pytest.mark.slow
def test_passive_records_scatter_around_the_lyapunov_variance():
    """The linear case: the interval of the records' mean square covers c P c^T.

    64 records of 30 s (about 20 s of simulation): the mean square of a 28 s
    record scatters by about 30 % (the body and wheel modes are narrow-band),
    so fewer records give an interval too wide to test anything.
    """
    vehicle = VehicleParams.paper()
    design = build_design("passive")
    sys = quarter_car(vehicle).linearize()
    exact = closed_loop_rms(sys, np.zeros((1, sys.n_states)), roughness="C", speed=10.0)
    ms: dict[str, list[float]] = {"body_accel": [], "suspension_deflection": []}
    for seed in range(64):
        # a 1 ms road step: the held road velocity is then white to well above the wheel hop
        road = iso8608_road("C", speed=10.0, duration=30.0, dt=1e-3, seed=100 + seed)
        res = simulate(design.plant, design.controller, road, dt=design.dt)
        ind = record_indicators(res, discard=2.0)  # the start at rest left out
        for k in ms:
            ms[k].append(ind[f"rms_{k}"] ** 2)
    for k, values in ms.items():
        iv = t_interval(values)
        assert iv.covers(exact[k] ** 2), (k, iv, exact[k] ** 2)
        assert iv.half_width < 0.10 * exact[k] ** 2  # narrow enough to mean something


def test_decline_ratios_pair_each_seed_with_its_passive_record():
    rng = np.random.default_rng(3)
    records = []
    for seed in range(6):
        base = {"rms_body_accel": rng.uniform(1, 5), "rms_suspension_deflection": 0.004,
                "rms_dynamic_tire_load": 2e4, "peak_body_accel": 10.0,
                "peak_suspension_deflection": 0.01, "peak_dynamic_tire_load": 5e4,
                "rms_weighted_body_accel": 1.0, "vdv_body_accel": 2.0,
                "rms_actuator_force": 0.0, "peak_actuator_force": 0.0, "hydraulic_power": 0.0}
        records.append({"row": "passive", "speed_kmh": 36.0, "seed": seed, **base})
        half = {k: (0.5 * v if k.startswith(("rms_body", "peak_body")) else v)
                for k, v in base.items()}
        records.append({"row": "lqr", "speed_kmh": 36.0, "seed": seed, **half})
    iv = summarise(records)[36.0]["lqr"]["decline_rms_body_accel_pct"]
    # every seed halves its own passive value: 50 % with no spread, though the
    # passive values themselves scatter widely
    assert iv.mean == pytest.approx(50.0) and iv.half_width == pytest.approx(0.0, abs=1e-9)


class _Record:
    """A stand-in result with the three recorded signals the power needs."""

    def __init__(self, x: float, p1: float, p2: float, n: int = 5):
        self._s = {"spool_position": np.full(n, x), "chamber_pressure_1": np.full(n, p1),
                   "chamber_pressure_2": np.full(n, p2)}

    def signal(self, name: str) -> np.ndarray:
        return self._s[name]


def test_hydraulic_power_is_supply_pressure_times_the_orifice_flow():
    a = ActuatorParams.paper()
    x = 10 * a.spool_underlap  # well open: the underlap blend is exact there
    p1 = 0.4 * a.supply_pressure  # drop far beyond the laminar transition
    want = a.supply_pressure * a.valve_flow_constant * x * math.sqrt(a.supply_pressure - p1)
    assert hydraulic_power(_Record(x, p1, 0.0), a) == pytest.approx(want, rel=1e-9)
    # retracting: the supply feeds chamber 2 through the other land
    p2 = 0.7 * a.supply_pressure
    want2 = a.supply_pressure * a.valve_flow_constant * x * math.sqrt(a.supply_pressure - p2)
    assert hydraulic_power(_Record(-x, 0.0, p2), a) == pytest.approx(want2, rel=1e-9)


class _Series(_Record):
    """A stand-in result with given series."""

    def __init__(self, x: np.ndarray, p1: np.ndarray, p2: np.ndarray):
        self._s = {"spool_position": x, "chamber_pressure_1": p1, "chamber_pressure_2": p2}


def test_hydraulic_power_equals_the_model_blends_inside_and_outside_their_bands():
    # The power evaluates the valve law on numpy arrays; the model's CasADi blends
    # (models/hydraulic/smoothing.py) are the definition it must reproduce, across the
    # underlap band, the laminar core of the orifice and both sides of each.
    a = ActuatorParams.paper()
    rng = np.random.default_rng(7)
    n = 4000
    w, t, ps = a.spool_underlap, a.orifice_transition_pressure, a.supply_pressure
    x = np.concatenate([rng.uniform(-3 * w, 3 * w, n), [w, -w, 0.0]])
    p1 = ps - np.concatenate([rng.uniform(-3 * t, 3 * t, n // 2),
                              rng.uniform(-0.2 * ps, ps, n - n // 2), [t, -t, 0.0]])
    p2 = ps - np.concatenate([rng.uniform(-0.2 * ps, ps, n - n // 2),
                              rng.uniform(-3 * t, 3 * t, n // 2), [-t, t, 0.0]])
    X, P1, P2 = (ca.DM(v) for v in (x, p1, p2))
    q = a.valve_flow_constant * (smooth_ramp(X, w) * signed_sqrt(ps - P1, t)
                                 + smooth_ramp(-X, w) * signed_sqrt(ps - P2, t))
    want = ps * float(np.mean(np.asarray(q).ravel()))
    assert hydraulic_power(_Series(x, p1, p2), a) == pytest.approx(want, rel=1e-13)


@pytest.fixture(scope="module")
def hydraulic_record(hplant, step):
    """3 s of class C on the hydraulic car under its force loop (spool and pressures)."""
    from suspension_ocp.control.force_loop import force_loop
    from suspension_ocp.studies.designs import FORCE_LOOP_GAIN

    dt, period = step
    road = iso8608_road("C", speed=10.0, duration=3.0, dt=0.005, seed=5, method="spectral")
    return simulate(hplant, force_loop(hplant, k_p=FORCE_LOOP_GAIN, period=period), road,
                    dt=dt)


def _shifted(res, t_new):
    """``res`` with one sample 5e-13 s before ``t_new``: kept by a run-in of ``t_new`` s
    (1e-12 s of slack), outside a window that starts at ``t_new``."""
    import dataclasses

    t = res.time.copy()
    t[int(np.argmin(np.abs(t - t_new)))] = t_new - 5e-13
    return dataclasses.replace(res, time=t, metrics=None)


@pytest.mark.parametrize("discard", [0.0, 1.0, "shifted"])
def test_record_indicators_are_numpy_on_the_kept_samples(hydraulic_record, hplant, discard):
    res = hydraulic_record
    if discard == "shifted":
        res, discard = _shifted(res, 1.0), 1.0
    act = hplant.params["actuator"]
    got = record_indicators(res, act, discard=discard)
    keep = res.time >= discard - 1e-12
    for key in ("body_accel", "suspension_deflection", "dynamic_tire_load", "actuator_force"):
        x = res.signal(key)[keep]
        assert got[f"rms_{key}"] == float(np.sqrt(np.mean(x**2))), key
        assert got[f"peak_{key}"] == float(np.max(np.abs(x))), key
    m = res.metrics if discard == 0 else res.compute_metrics((discard, res.time[-1] + 1.0))
    assert got["rms_weighted_body_accel"] == m["rms_weighted_body_accel"]
    assert got["vdv_body_accel"] == m["vdv_body_accel"]
    assert got["hydraulic_power"] == hydraulic_power(
        res, act, keep=keep if discard > 0 else None)
    if discard:
        assert keep.sum() == (res.time >= discard).sum() + (res is not hydraulic_record)


def test_the_power_of_a_car_without_cylinder_is_zero_without_force_and_nan_with_it():
    road = iso8608_road("C", speed=10.0, duration=3.0, dt=0.005, seed=5, method="spectral")
    passive_car = build_design("passive")
    res = simulate(passive_car.plant, passive_car.controller, road, dt=passive_car.dt)
    assert not res.has_signal("spool_position") and np.all(res.signal("actuator_force") == 0)
    assert record_indicators(res, discard=1.0)["hydraulic_power"] == 0.0
    ideal = build_design("lqr", ideal_force=True)
    res = simulate(ideal.plant, ideal.controller, road, dt=ideal.dt)
    assert math.isnan(record_indicators(res, discard=1.0)["hydraulic_power"])


def test_weights_at_force_finds_the_closed_form_scale():
    base = {"q1": 1.0, "q2": 0.0, "q3": 4.0, "q4": 0.0, "r": 1.0}
    got = weights_at_force(base, 30.0, lambda w: 10.0 * math.sqrt(w["q3"]))
    assert got["q3"] == pytest.approx(9.0, rel=1e-3)
    assert {k: v for k, v in got.items() if k != "q3"} == {
        k: v for k, v in base.items() if k != "q3"}
    with pytest.raises(SimulationError, match="not reached"):
        weights_at_force(base, 1e9, lambda w: 10.0 * math.sqrt(w["q3"]), span=10.0)
    with pytest.raises(SimulationError, match="weight must name"):
        weights_at_force(base, 30.0, lambda w: 1.0, weight="q2")


def test_no_state_feedback_lies_below_the_acceleration_force_front():
    front = acceleration_force_front(road_class="C", speed=10.0)
    sys = quarter_car(VehicleParams.paper()).linearize()
    for q1, q2, q3, q4, r in ((1e4, 1e3, 0.1, 0.1, 1e-10), (10 ** 3.5, 0.0, 7e-4, 7e-4, 1e-9),
                              (1e5, 0.0, 1.0, 0.0, 1e-9)):
        K = paper_lqr(sys, q1=q1, q2=q2, q3=q3, q4=q4, r=r).K
        rms = sampled_closed_loop_rms(sys, K, period=1e-3, roughness="C", speed=10.0)
        best = np.exp(np.interp(np.log(rms["actuator_force"]),
                                np.log(front["actuator_force"]), np.log(front["body_accel"])))
        # 1 %: the front is the continuous optimum held over 1 ms, and interpolated
        assert rms["body_accel"] >= 0.99 * best, (q1, q2, q3, q4, r)


def test_an_lqr_sits_on_the_h2_front_of_its_own_rms_values():
    """LQR weights on (deflection, tire deflection, accel) give a Pareto-optimal point of the
    continuous problem: no state feedback has less acceleration at its other RMS values."""
    from suspension_ocp.studies.fairness import h2_least_accel

    sys = quarter_car(VehicleParams.paper()).linearize()
    K = paper_lqr(sys, q1=10 ** 3.5, q2=0.0, q3=7e-4, q4=7e-4, r=1e-9).K
    own = closed_loop_rms(sys, K, roughness="C", speed=10.0)
    st = {f"rms_{k}": v for k, v in own.items()}
    loose = {**st, "rms_suspension_deflection": 1.05 * st["rms_suspension_deflection"]}
    best = h2_least_accel(st, road_class="C", speed=10.0)
    assert best is None or best == pytest.approx(own["body_accel"], rel=5e-3)
    # 5 % more deflection allowed: strictly less acceleration becomes possible
    assert h2_least_accel(loose, road_class="C", speed=10.0) < 0.995 * own["body_accel"]


def test_a_registered_row_joins_the_study_tables():
    from suspension_ocp.studies.monte_carlo import ROW_LABELS, STUDY_ROWS, build_row
    from suspension_ocp.studies.study_tables import table_rows

    def half_damped(ideal_force, speed, road_class, source):
        return build_design("passive")

    register_row("test-extra", "extra", half_damped)
    try:
        rows = table_rows(("passive", "lqr"))
        assert rows[-1] == "test-extra" and "fpl" not in rows and "lqr-at-fpl-force" not in rows
        assert build_row("test-extra").name == "passive"
        with pytest.raises(SimulationError, match="unknown study row"):
            build_row("no-such-row")
    finally:
        del STUDY_ROWS["test-extra"], ROW_LABELS["test-extra"]


def test_speed_sweep_figure_draws_the_intervals_it_is_given():
    import matplotlib

    matplotlib.use("Agg")
    from suspension_ocp.plotting import plot_speed_sweep

    means = {"PS": {"rms_body_accel": [2.0, 3.0]}, "LQR": {"rms_body_accel": [1.0, 1.5]}}
    errs = {"PS": {"rms_body_accel": [0.2, 0.4]}}
    fig = plot_speed_sweep([10.0, 20.0], means, intervals=errs,
                           metrics=(("rms_body_accel", "accel"),))
    ax = fig.axes[0]
    bars = [c for c in ax.containers if c.__class__.__name__ == "BarContainer"]
    assert bars[0].errorbar is not None and bars[1].errorbar is None
    segments = bars[0].errorbar.lines[2][0].get_segments()
    spans = sorted((seg[0][1], seg[1][1]) for seg in segments)
    assert np.allclose(spans, [(1.8, 2.2), (2.6, 3.4)])


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf"), True, "2"])
def test_run_in_must_be_a_finite_time(bad):
    from suspension_ocp.studies.monte_carlo import MonteCarloSettings as MCS

    with pytest.raises(SimulationError, match="run_in"):
        MCS(run_in=bad)


def test_the_run_in_is_left_out_of_every_record():
    """A record of run_in + duration, its RMS that of its last duration seconds (numpy)."""
    from suspension_ocp.control.passive import passive
    from suspension_ocp.sim.simulate import simulate
    from suspension_ocp.studies.monte_carlo import run_monte_carlo
    from suspension_ocp.studies.paper import StudySettings

    settings = StudySettings(duration=2.0)
    (rec,) = run_monte_carlo(["passive"], settings, seeds=[3], run_in=1.5)
    plant = quarter_car()
    road = iso8608_road("C", speed=10.0, duration=3.5, dt=settings.road_dt, seed=3,
                        method=settings.road_method)
    res = simulate(plant, passive(plant), road)
    keep = res.time >= 1.5 - 1e-12
    a = np.asarray(res.signal("body_accel"))[keep]
    assert res.time[-1] == pytest.approx(3.5, abs=2e-3)  # the last step ends at 3.5 s
    assert rec["rms_body_accel"] == pytest.approx(float(np.sqrt(np.mean(a * a))), rel=1e-9)
    assert rec["peak_body_accel"] == pytest.approx(float(np.max(np.abs(a))), rel=1e-12)
    with pytest.raises(SimulationError, match="run_in"):
        run_monte_carlo(["passive"], settings, seeds=[3], run_in=-1.0)


def test_a_record_road_is_the_generator_s_road_made_once_per_process():
    from suspension_ocp.road import iso8608_road
    from suspension_ocp.studies.records import record_road

    args = ("C", 10.0, 3.0, 0.005, 7, "spectral")
    a = record_road(*args)
    want = iso8608_road("C", speed=10.0, duration=3.0, dt=0.005, seed=7, method="spectral")
    np.testing.assert_array_equal(a.height, want.height)
    np.testing.assert_array_equal(a.time, want.time)
    assert record_road(*args) is a  # the second record on this seed reuses it
    other = record_road("C", 10.0, 3.0, 0.005, 8, "spectral")
    assert other is not a and not np.array_equal(other.height, a.height)
    assert not a.height.flags.writeable  # shared, so it must not be changed in place
