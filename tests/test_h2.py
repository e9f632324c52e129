"""Tests of synthesis/h2.py: RMS bounds, the H2 state-feedback LMI, the Pareto front.

References come from scipy (Riccati and Lyapunov solvers), an independent LQR
weight search, the paper's constraints in closed form (Table 4, section 3.2);
never from the module's own output.
"""

from __future__ import annotations

import csv
import dataclasses
import math

import numpy as np
import pytest
from synthesis_reference import SPEED, lyap_rms, paper_QRN, scipy_lqr

from suspension_ocp.exceptions import InfeasibleDesignError, SuspensionOCPError
from suspension_ocp.params import GRAVITY, VehicleParams
from suspension_ocp.synthesis import h2
from suspension_ocp.synthesis.h2 import RMSBounds

# The paper's constraints: travel +/-110 mm (section 3.2), Table 4 masses, 86 kN authority.
TRAVEL, M_S, M_U, AUTHORITY = 0.110, 5580.0, 460.0, 86e3


@pytest.fixture(scope="module")
def sys(plant):
    return plant.linearize()


@pytest.fixture(scope="module")
def h2_default(sys):
    return h2.h2_state_feedback(sys, roughness="C", speed=SPEED)


def _paper_bounds(**changes):
    return dataclasses.replace(RMSBounds.paper(), **changes)


# ------------------------------------------------------------------------ bounds


def test_paper_bounds_follow_the_constraints():
    b = RMSBounds.paper(VehicleParams.paper())
    assert b.suspension_deflection == pytest.approx(TRAVEL / 3, rel=1e-12)
    assert b.dynamic_tire_load == pytest.approx((M_S + M_U) * GRAVITY / 3, rel=1e-12)
    assert b.actuator_force == pytest.approx(AUTHORITY / 3, rel=1e-12)
    assert RMSBounds.paper() == b  # default vehicle: the paper's
    # another vehicle, sigma count and authority scale as the closed form says
    v = dataclasses.replace(VehicleParams.paper(), sprung_mass=4000.0, travel_limit=0.08)
    b2 = RMSBounds.paper(v, force_authority=50e3, n_sigma=2)
    assert b2.as_dict() == pytest.approx({
        "suspension_deflection": 0.08 / 2,
        "dynamic_tire_load": (4000.0 + M_U) * GRAVITY / 2,
        "actuator_force": 50e3 / 2,
    }, rel=1e-12)
    # overrides: None keeps the paper's bound, inf removes one, a number replaces it
    b3 = RMSBounds.paper(suspension_deflection=2e-3, dynamic_tire_load=math.inf)
    assert (b3.suspension_deflection, b3.dynamic_tire_load) == (2e-3, math.inf)
    assert b3.actuator_force == pytest.approx(AUTHORITY / 3, rel=1e-12)
    assert b3.finite() == ("suspension_deflection", "actuator_force")


@pytest.mark.parametrize("field", ["suspension_deflection", "dynamic_tire_load",
                                   "actuator_force"])
@pytest.mark.parametrize("value", [-1.0, 0.0, math.nan, "1e-3", True, None])
def test_rms_bounds_reject_bad_values_naming_the_field(field, value):
    with pytest.raises(SuspensionOCPError, match=field):
        _paper_bounds(**{field: value})


def test_rms_bounds_reject_bad_constructor_input(sys):
    with pytest.raises(TypeError):  # every field is required: no silent default
        RMSBounds(suspension_deflection=1e-2, dynamic_tire_load=1e4)  # type: ignore[call-arg]
    with pytest.raises(SuspensionOCPError, match="n_sigma"):
        RMSBounds.paper(n_sigma=0)
    with pytest.raises(SuspensionOCPError, match="force_authority"):
        RMSBounds.paper(force_authority=-86e3)
    with pytest.raises(SuspensionOCPError, match="vehicle"):
        RMSBounds.paper("paper")  # type: ignore[arg-type]
    with pytest.raises(SuspensionOCPError, match="actuator_force"):
        RMSBounds.paper(actuator_force=-1.0)
    with pytest.raises(SuspensionOCPError, match="RMSBounds"):
        h2.h2_state_feedback(sys, roughness="C", speed=SPEED,
                             bounds={"suspension_deflection": 1e-2})  # type: ignore[arg-type]


# ----------------------------------------------------------------------- H2 LMI


def test_h2_rms_is_independent_lyapunov_and_meets_bounds(sys, h2_default):
    d = h2_default
    ref = lyap_rms(sys, d.K)
    bounds = RMSBounds.paper().as_dict()
    assert d.bounds == bounds
    for name in ref:
        assert d.rms[name] == pytest.approx(ref[name], rel=1e-9)  # same equation, rounding
    for name, b in bounds.items():
        # the SDP is solved to ~1e-8; 1e-6 relative is a safe feasibility tolerance
        assert ref[name] <= b * (1 + 1e-6), name
    # the LMI optimum bounds the achieved RMS from above (X >= P), tightly at the optimum
    assert d.objective_rms >= ref["body_accel"] * (1 - 1e-6)
    assert d.objective_rms == pytest.approx(ref["body_accel"], rel=1e-3)
    # the force bound is what limits comfort at the paper's bounds
    assert "actuator_force" in d.active
    assert ref["actuator_force"] == pytest.approx(bounds["actuator_force"], rel=1e-3)
    assert ref["body_accel"] < 0.5 * lyap_rms(sys, np.zeros((1, 4)))["body_accel"]


def test_h2_is_not_worse_than_an_lqr_weight_search(sys, h2_default):
    # the LMI is the optimum over all static state feedbacks; every LQR gain of the
    # paper's form is one of them, so no feasible LQR may beat it
    rng = np.random.default_rng(20240611)
    bounds = RMSBounds.paper().as_dict()
    p0 = lyap_rms(sys, np.zeros((1, 4)))
    scale = np.array([1 / 0.0045**2, 1 / 0.014**2, 1 / p0["body_accel"] ** 2, 1 / 0.24**2])
    best = math.inf
    n_feasible = 0
    for _ in range(60):
        q = scale * 10.0 ** rng.uniform(-3, 3, 4)
        r = 10.0 ** rng.uniform(-3, 3) / bounds["actuator_force"] ** 2
        K = scipy_lqr(sys, *paper_QRN(sys, q, r))
        rms = lyap_rms(sys, K)
        if all(rms[n] <= b for n, b in bounds.items()):
            n_feasible += 1
            best = min(best, rms["body_accel"])
    assert n_feasible >= 5  # the search is meaningful
    # solver tolerance ~1e-8 relative; 1e-6 margin
    assert h2_default.rms["body_accel"] <= best * (1 + 1e-6)


def test_h2_tight_deflection_bound_is_active(sys):
    d = h2.h2_state_feedback(sys, roughness="C", speed=SPEED,
                             bounds=_paper_bounds(suspension_deflection=2e-3))
    ref = lyap_rms(sys, d.K)
    assert ref["suspension_deflection"] <= 2e-3 * (1 + 1e-6)
    assert "suspension_deflection" in d.active
    assert d.bounds["suspension_deflection"] == 2e-3


def test_h2_infinite_bounds_remove_constraints(sys, h2_default):
    # dropping the (inactive) tire-load bound must not change the optimum
    d = h2.h2_state_feedback(sys, roughness="C", speed=SPEED,
                             bounds=_paper_bounds(dynamic_tire_load=math.inf))
    assert d.bounds["dynamic_tire_load"] == math.inf
    assert d.rms["body_accel"] == pytest.approx(h2_default.rms["body_accel"], rel=1e-5)


def test_infeasible_bound_reports_smallest_achievable_value(sys):
    with pytest.raises(InfeasibleDesignError, match="bounds.dynamic_tire_load") as info:
        h2.h2_state_feedback(sys, roughness="C", speed=SPEED,
                             bounds=_paper_bounds(dynamic_tire_load=1000.0))
    best = info.value.smallest_achievable["dynamic_tire_load"]
    assert best > 1000.0
    assert f"{best:.6g}" in str(info.value)
    # the reported value is achievable: with 1 % slack the design exists and meets it
    d = h2.h2_state_feedback(sys, roughness="C", speed=SPEED,
                             bounds=_paper_bounds(dynamic_tire_load=1.01 * best))
    assert lyap_rms(sys, d.K)["dynamic_tire_load"] <= 1.01 * best * (1 + 1e-6)
    # and it is the smallest: 1 % below is infeasible
    with pytest.raises(InfeasibleDesignError):
        h2.h2_state_feedback(sys, roughness="C", speed=SPEED,
                             bounds=_paper_bounds(dynamic_tire_load=0.99 * best))


def test_h2_rejects_bad_input(sys):
    with pytest.raises(SuspensionOCPError, match="speed"):
        h2.h2_state_feedback(sys, roughness="C", speed=0.0)
    with pytest.raises(SuspensionOCPError, match="LinearSystem"):
        h2.h2_state_feedback("plant", roughness="C", speed=SPEED)


# ------------------------------------------------------------------------ Pareto


def test_pareto_front_points_meet_their_bounds(sys, tmp_path, capsys):
    loads = np.array([4200.0, 4500.0, 4800.0, 1.2e4])
    front = h2.pareto_front(sys, roughness="C", speed=SPEED, tire_load_bounds=loads,
                            deflection_bounds=[2e-3, 5e-3])
    assert len(front) == 8
    assert len(capsys.readouterr().err.strip().splitlines()) == 8  # one progress line each
    force_b = RMSBounds.paper().actuator_force
    assert front.force_bound == force_b
    ok = front.feasible
    assert ok.sum() >= 4
    for i in np.flatnonzero(ok):
        ref = lyap_rms(sys, front.gains[i][None, :])
        assert ref["dynamic_tire_load"] <= front.tire_load_bounds[i] * (1 + 1e-6)
        assert ref["suspension_deflection"] <= front.deflection_bounds[i] * (1 + 1e-6)
        assert ref["actuator_force"] <= force_b * (1 + 1e-6)
        assert front.rms_body_accel[i] == pytest.approx(ref["body_accel"], rel=1e-9)
    # a looser bound never makes comfort worse (per deflection bound)
    for dfl in (2e-3, 5e-3):
        sel = ok & (front.deflection_bounds == dfl)
        acc = front.rms_body_accel[sel][np.argsort(front.tire_load_bounds[sel])]
        assert np.all(np.diff(acc) <= 1e-6 * acc[:-1])
    # a re-solved parametrised point equals a fresh design with the same bounds
    i = int(np.flatnonzero(ok)[0])
    fresh = h2.h2_state_feedback(sys, roughness="C", speed=SPEED, bounds=_paper_bounds(
        dynamic_tire_load=front.tire_load_bounds[i],
        suspension_deflection=front.deflection_bounds[i]))
    assert front.rms_body_accel[i] == pytest.approx(fresh.rms["body_accel"], rel=1e-5)

    path = front.to_csv(tmp_path / "front.csv")
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 8
    got = np.array([float(r["rms_body_accel [m/s^2]"]) for r in rows])
    np.testing.assert_array_equal(np.isnan(got), ~ok)
    np.testing.assert_allclose(got[ok], front.rms_body_accel[ok], rtol=1e-15)


def test_pareto_unbounded_deflection_next_to_a_bounded_one(sys):
    # an infinite deflection bound in the grid drops that constraint for its points
    # only: the bounded points still meet theirs, the unbounded ones are no worse
    front = h2.pareto_front(sys, roughness="C", speed=SPEED, tire_load_bounds=[4.6e3, 1.2e4],
                            deflection_bounds=[5e-3, math.inf], progress=False)
    assert front.feasible.all()
    for i in range(2):
        ref = lyap_rms(sys, front.gains[i][None, :])
        assert ref["suspension_deflection"] <= 5e-3 * (1 + 1e-6)
        assert front.rms_body_accel[i + 2] <= front.rms_body_accel[i] * (1 + 1e-6)
    # unbounded, the comfort optimum uses more than 5 mm: the constraint was really dropped
    assert lyap_rms(sys, front.gains[3][None, :])["suspension_deflection"] > 5e-3
    with pytest.raises(SuspensionOCPError, match=r"deflection_bounds\[1\]"):
        h2.pareto_front(sys, roughness="C", speed=SPEED, tire_load_bounds=[4.6e3],
                        deflection_bounds=[3e-3, -1.0], progress=False)


def test_pareto_auto_range_spans_the_trade_off(sys):
    front = h2.pareto_front(sys, roughness="C", speed=SPEED, tire_load_bounds=4,
                            deflection_bounds=5e-3, progress=False)
    assert front.feasible.all()
    acc = front.rms_body_accel
    assert np.all(np.diff(acc) <= 1e-6 * acc[:-1])
    assert acc[0] > acc[-1] * 1.05  # the first point trades comfort for grip
    # the first point sits just above the minimum achievable tire load
    with pytest.raises(InfeasibleDesignError):
        h2.h2_state_feedback(sys, roughness="C", speed=SPEED, bounds=_paper_bounds(
            suspension_deflection=5e-3, dynamic_tire_load=0.99 * front.tire_load_bounds[0]))


def test_plot_pareto_draws_the_feasible_points(sys):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    front = h2.pareto_front(sys, roughness="C", speed=SPEED,
                            tire_load_bounds=[4.3e3, 4.6e3, 1e3], deflection_bounds=5e-3,
                            progress=False)
    from suspension_ocp.plotting import plot_pareto

    ax = plot_pareto(front, markers={"passive": (4.66, 27.2e3)})
    pts = ax.collections[0].get_offsets()
    ok = front.feasible
    assert len(pts) == ok.sum() == 2
    np.testing.assert_allclose(pts[:, 0], front.rms_body_accel[ok])
    plt.close(ax.figure)


def _fake_front(accel, load, defl):
    from types import SimpleNamespace

    accel, load, defl = (np.asarray(a, dtype=float) for a in (accel, load, defl))
    return SimpleNamespace(feasible=np.isfinite(accel), rms_body_accel=accel,
                           rms_dynamic_tire_load=load, rms_suspension_deflection=defl,
                           deflection_bounds=np.full(accel.size, 0.0367))


def test_plot_pareto_scales_to_a_car_with_an_outlier_and_a_constant_deflection():
    import matplotlib.pyplot as plt

    from suspension_ocp.plotting import plot_pareto

    # the car figure: one point at 71 m/s^2, deflection 36.66 mm everywhere
    accel = [0.2, 0.25, 0.3, 0.4, 0.5, 71.0]
    load = [1400, 1350, 1300, 1250, 1200, 1150]
    front = _fake_front(accel, load, np.full(6, 0.036663))
    ax = plot_pareto(front, markers={"PS": (0.88, 1197.0)})
    x0, x1 = ax.get_xlim()
    assert x1 < 2.0  # the bulk and the marker set the scale, not the outlier
    assert len(ax.figure.axes) == 1  # no colour bar for a constant deflection
    legend = " ".join(t.get_text() for t in ax.get_legend().get_texts())
    assert "off scale" in legend and "36.66" in legend
    outliers = ax.collections[-1].get_offsets()
    assert len(outliers) == 1 and outliers[0][0] == pytest.approx(x1)  # drawn on the edge
    plt.close(ax.figure)


def test_plot_pareto_colour_bar_has_no_offset():
    import matplotlib.pyplot as plt

    from suspension_ocp.plotting import plot_pareto

    front = _fake_front([0.8, 0.9, 1.1], [4700, 4400, 4200], [0.036661, 0.036664, 0.036668])
    ax = plot_pareto(front)
    fig = ax.figure
    fig.canvas.draw()
    bar_ax = fig.axes[1]
    assert bar_ax.yaxis.get_offset_text().get_text() == ""
    ticks = [float(t.get_text().replace("\u2212", "-")) for t in bar_ax.get_yticklabels()
             if t.get_text()]
    assert all(36.6 < t < 36.7 for t in ticks)  # the deflections themselves, in mm
    plt.close(fig)
