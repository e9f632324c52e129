"""The tabulated fuzzy surface against the full Mamdani engine it interpolates.

Oracle: the engine itself (``mamdani_function``, checked against scikit-fuzzy in
``test_fuzzy.py``), evaluated here independently of the table.

Error bound, derived from the engine's second differences. On one cell of side
``h`` the bilinear interpolant ``I`` of ``f`` is exact for ``1, x, y, xy``. The
engine's surface is piecewise smooth with kinks along lines (``min``/``max`` of
the memberships; the diagonals ``mu_e = mu_ec`` run through the grid's nodes and
cell centres). For a quadratic the largest error on a cell is at an edge
midpoint or the centre; for a single straight kink ``s max(0, a x + b y - c)``
the error peaks on the kink and is at most twice the largest error at the four
edge midpoints and the centre (the ratio tends to 2 as the kink approaches a
corner: a 1-D kink at ``t`` gives ``s t (h - t) / h`` against ``s t / 2`` at the
midpoint). The errors at those five points are second differences of the
engine alone: ``f(mid) - (f(a) + f(b)) / 2`` on an edge, ``f(centre) - mean of
the corners`` in the cell. Hence the bound used below::

    |f - I f| <= 2 max over all cells of |those second differences|

per output, computed from the engine on the half-step grid. Measured at the
default 241 points: 0.057 / 0.057 / 0.29 universe units (dKp, dKi, dKd); the
largest difference is attained at cell centres on the diagonals (0.028 /
0.028 / 0.147), random points reach 0.021 / 0.021 / 0.078.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from suspension_ocp.control.fuzzy import mamdani_function, paper_rule_bases
from suspension_ocp.control.fuzzy_pid import FuzzyPIDGains, fuzzy_pid
from suspension_ocp.control.fuzzy_surface import (
    DEFAULT_SURFACE_POINTS,
    mamdani_surface,
    surface_table,
)
from suspension_ocp.exceptions import ControllerError

N = DEFAULT_SURFACE_POINTS


@pytest.fixture(scope="module")
def rule_bases():
    return paper_rule_bases()


@pytest.fixture(scope="module")
def engine(rule_bases):
    return mamdani_function(rule_bases)


@pytest.fixture(scope="module")
def surface(rule_bases):
    return mamdani_surface(rule_bases)


def _eval(fun, e, ec):
    e, ec = np.ravel(e), np.ravel(ec)
    outs = fun.map(e.size)(e[None, :], ec[None, :])
    return np.vstack([np.asarray(o).ravel() for o in outs])


@pytest.fixture(scope="module")
def bound(engine):
    """2 x the largest second difference of the engine on the half-step grid (docstring)."""
    g = np.linspace(-6.0, 6.0, N)
    mid = 0.5 * (g[:-1] + g[1:])
    nodes = _eval(engine, *np.meshgrid(g, g, indexing="ij")).reshape(3, N, N)
    e_mid = _eval(engine, *np.meshgrid(mid, g, indexing="ij")).reshape(3, N - 1, N)
    ec_mid = _eval(engine, *np.meshgrid(g, mid, indexing="ij")).reshape(3, N, N - 1)
    centre = _eval(engine, *np.meshgrid(mid, mid, indexing="ij")).reshape(3, N - 1, N - 1)
    d_e = e_mid - 0.5 * (nodes[:, :-1, :] + nodes[:, 1:, :])
    d_ec = ec_mid - 0.5 * (nodes[:, :, :-1] + nodes[:, :, 1:])
    d_c = centre - 0.25 * (nodes[:, :-1, :-1] + nodes[:, 1:, :-1] + nodes[:, :-1, 1:]
                           + nodes[:, 1:, 1:])
    worst = np.max([np.abs(d).reshape(3, -1).max(axis=1) for d in (d_e, d_ec, d_c)], axis=0)
    return 2.0 * worst, mid, centre, d_c


def test_interpolant_equals_the_engine_at_the_grid_nodes(engine, surface):
    g = np.linspace(-6.0, 6.0, N)
    rng = np.random.default_rng(31)
    i, j = rng.integers(0, N, 4000), rng.integers(0, N, 4000)
    i[:4], j[:4] = [0, 0, N - 1, N - 1], [0, N - 1, 0, N - 1]  # the corners
    # a node is a cell corner with weight 1: only rounding of the weights remains
    np.testing.assert_allclose(_eval(surface, g[i], g[j]), _eval(engine, g[i], g[j]),
                               rtol=0, atol=1e-12)


def test_difference_over_the_universe_is_within_the_second_difference_bound(
        engine, surface, bound):
    b, mid, centre, d_c = bound
    # the bound is the small number the docstring states, not a vacuous one
    assert np.all(b < 0.3) and np.all(b > 0.01)
    rng = np.random.default_rng(32)
    e, ec = rng.uniform(-6.0, 6.0, (2, 20000))
    diff = np.abs(_eval(surface, e, ec) - _eval(engine, e, ec)).max(axis=1)
    assert np.all(diff <= b), (diff, b)
    # at a cell centre the interpolant is the mean of the four corners, so its
    # difference from the engine IS the engine's second difference there
    e, ec = np.meshgrid(mid, mid, indexing="ij")
    at_centres = _eval(surface, e, ec).reshape(3, N - 1, N - 1) - centre
    np.testing.assert_allclose(at_centres, -d_c, rtol=0, atol=1e-12)


def test_outside_the_universe_both_hold_the_edge_values(engine, surface, bound):
    rng = np.random.default_rng(33)
    e, ec = rng.uniform(-60.0, 60.0, (2, 4000))
    far = _eval(surface, e, ec)
    np.testing.assert_array_equal(far, _eval(surface, np.clip(e, -6, 6), np.clip(ec, -6, 6)))
    assert np.all(np.abs(far - _eval(engine, e, ec)).max(axis=1) <= bound[0])
    assert np.all(np.isfinite(_eval(surface, [np.inf, -np.inf], [0.0, np.inf])))


def test_table_layout_and_options(rule_bases, engine):
    g, values = surface_table(rule_bases, grid_points=7)  # nodes at the set centres
    np.testing.assert_array_equal(g, np.arange(-6.0, 7.0, 2.0))
    assert values.shape == (7, 7, 3) and not values.flags.writeable
    e, ec = np.meshgrid(g, g, indexing="ij")
    np.testing.assert_allclose(values.reshape(-1, 3).T, _eval(engine, e, ec), atol=1e-14)
    coarse = mamdani_surface(rule_bases, grid_points=7)
    assert coarse.name_out() == ["delta_kp", "delta_ki", "delta_kd"]
    # between nodes: the bilinear mean of the four corners, exactly
    want = values[2:4, 4:6].mean(axis=(0, 1))
    np.testing.assert_allclose(_eval(coarse, [-1.0], [3.0]).ravel(), want, atol=1e-14)
    for bad in (1, 2.5, True, "241"):
        with pytest.raises(ControllerError, match="grid_points"):
            mamdani_surface(rule_bases, grid_points=bad)


def test_fuzzy_pid_engine_option_is_checked_and_recorded(plant):
    c = fuzzy_pid(plant, period=1e-3)
    assert c.settings["engine"] == "interpolant"
    assert c.settings["surface_points"] == N
    ref = fuzzy_pid(plant, period=1e-3, engine="mamdani")
    assert ref.settings["engine"] == "mamdani" and "surface_points" not in ref.settings
    with pytest.raises(ControllerError, match="engine must be one of"):
        fuzzy_pid(plant, period=1e-3, engine="skfuzzy")
    # the interpolant step is a small fraction of the engine's operations
    assert c.step.n_instructions() < ref.step.n_instructions() / 20


def test_closed_loop_fpl_indicators_move_less_than_the_gain_error_allows(plant):
    """FPL on the ideal-force car, class C road and bump: interpolant vs full engine.

    Tolerance 0.1 %: the gains differ by at most 0.29 universe units x q = 2.4 %
    of K0 (q = K0 / 12), locally and with both signs. The architecture notes'
    sweep (K_d0 x 4 moves RMS acceleration by about 15 %) gives a sensitivity
    d ln RMS / d ln K of about 0.11, so even a persistent 2.4 % error would move
    an indicator by 0.26 %; measured 2e-5 %.
    """
    from suspension_ocp.control.base import cascade
    from suspension_ocp.control.fpl import fpl
    from suspension_ocp.control.impedance import ImpedanceParams, impedance
    from suspension_ocp.control.passive import ideal_force
    from suspension_ocp.control.state_feedback import lqg
    from suspension_ocp.road import bump_road, iso8608_road
    from suspension_ocp.sim.simulate import simulate
    from suspension_ocp.synthesis.kalman import discrete_kalman, road_velocity_intensity
    from suspension_ocp.synthesis.lqr import paper_lqr

    period = 1e-3
    sys_lin = plant.linearize()
    k = paper_lqr(sys_lin, q1=1e6, q2=1e5, q3=1.0, q4=100.0, r=1e-10)
    kf = discrete_kalman(sys_lin, period=period,
                         process_noise=road_velocity_intensity("C", 10.0))
    g0 = dict(proportional_gain=5e4, integral_gain=1e5, derivative_gain=2.5e4)
    gains = dataclasses.replace(FuzzyPIDGains.default(), **g0,
                                **{k.replace("gain", "correction"): v / 12
                                   for k, v in g0.items()}, integral_leak_frequency=0.3)

    def design(engine):
        outer = fpl(plant, lqg=lqg(plant, lqr_result=k, kalman_result=kf, period=period,
                                   force_limit=86e3),
                    impedance=impedance(plant, ImpedanceParams.default(), period=period),
                    position=fuzzy_pid(plant, gains, period=period, engine=engine),
                    force_limit=86e3, washout_frequency=0.3)
        return cascade(outer, ideal_force(plant, period=period))

    ctrl = {e: design(e) for e in ("mamdani", "interpolant")}
    roads = (iso8608_road("C", speed=10.0, duration=4.0, dt=0.01, seed=2024),
             bump_road(speed=10.0, onset=1.0, duration=3.0, dt=period))
    i_kd = [n.endswith("Kd [N s/m]") for n in ctrl["mamdani"].aux_names].index(True)
    for road in roads:
        ref, got = (simulate(plant, ctrl[e], road, dt=period, compile=False)
                    for e in ("mamdani", "interpolant"))
        for key in ("rms_body_accel", "rms_suspension_deflection", "rms_dynamic_tire_load"):
            assert got.metrics[key] == pytest.approx(ref.metrics[key], rel=1e-3), (road.name,
                                                                                   key)
        # the loops do run on different gain surfaces, within the bound of the table
        d_kd = np.abs(got.aux[:, i_kd] - ref.aux[:, i_kd]) / gains.derivative_correction
        assert 0 < d_kd.max() <= 0.3, road.name
