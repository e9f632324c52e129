"""Tests of the Mamdani engine and the paper's rule bases (suspension_ocp.control.fuzzy).

Oracles: scikit-fuzzy (``trimf``, ``skfuzzy.control``), a numpy re-implementation
of max-min inference and the centroid (43) written here, closed-form centroids
of single triangles, and the paper's printed Tables 1-3.

Discretisation error of (43). With output elements ``C_i = a + i h`` on
``[a, b] = [-6, 6]`` the plain sum (43) is the trapezoid rule plus the end
terms ``(h/2) u(a)`` and ``(h/2) u(b)`` (Euler-Maclaurin), so to first order::

    G_h - G = (h/2) [(a - G) u(a) + (b - G) u(b)] / int(u)  + O(h^2)

(``G`` the continuous centroid of the aggregated set ``u``). Only the end sets
NB and PB are nonzero at the ends; if PB is clipped at ``c`` its area is
``2c - c^2`` and maximising the first-order term over the rest of the mass
(at most 12 away) gives ``|G_h - G| <= (h/2) * 3 c / (2c - c^2) <= 1.5 h``.
The remainder comes from the kinks of the clipped sets (trapezoid error per
kink ``<= h^2 / 8`` times the slope jump).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import skfuzzy as fuzz
from hypothesis import given, settings
from hypothesis import strategies as st

from suspension_ocp.control.fuzzy import (
    FUZZY_LABELS,
    FuzzySets,
    RuleBase,
    fuzzy_inference,
    load_rule_base,
    mamdani_function,
    paper_rule_bases,
    trimf,
)
from suspension_ocp.exceptions import ControllerError

# skfuzzy 0.5 calls np.maximum with three positional arguments (deprecated in numpy 2)
pytestmark = pytest.mark.filterwarnings("ignore:Passing more than 2 positional:DeprecationWarning")

L = FUZZY_LABELS
# The sets of (42) written out by hand in scikit-fuzzy's vocabulary.
ABC = {
    "NB": (-6, -6, -4), "NM": (-6, -4, -2), "NS": (-4, -2, 0), "ZE": (-2, 0, 2),
    "PS": (0, 2, 4), "PM": (2, 4, 6), "PB": (4, 6, 6),
}
N_OUT = 101
H = 12.0 / (N_OUT - 1)  # output grid spacing of the default engine (0.12)
GRID = np.linspace(-6.0, 6.0, N_OUT)


@pytest.fixture(scope="module")
def rule_bases():
    return paper_rule_bases()


@pytest.fixture(scope="module")
def engine(rule_bases):
    return mamdani_function(rule_bases, n_output_points=N_OUT)


def _eval(engine, e, ec):
    """Engine outputs as an array (n_rule_bases, n_samples)."""
    e = np.atleast_1d(np.asarray(e, float))
    ec = np.atleast_1d(np.asarray(ec, float))
    outs = engine.map(e.size).call([e[None, :], ec[None, :]])
    return np.vstack([np.array(o).ravel() for o in outs])


def _aggregate(e, ec, table, grid):
    """Reference max-min aggregation: u(C_i) for every sample, shape (S, len(grid))."""
    e = np.clip(np.atleast_1d(e), -6, 6)  # on [-6, 6] trimf equals the shoulder sets
    ec = np.clip(np.atleast_1d(ec), -6, 6)
    mu_e = {lab: fuzz.trimf(e, ABC[lab]) for lab in L}
    mu_ec = {lab: fuzz.trimf(ec, ABC[lab]) for lab in L}
    mu_out = {lab: fuzz.trimf(grid, ABC[lab]) for lab in L}
    agg = np.zeros((e.size, grid.size))
    for i, lab_ec in enumerate(L):
        for j, lab_e in enumerate(L):
            strength = np.minimum(mu_ec[lab_ec], mu_e[lab_e])[:, None]
            clipped = np.minimum(strength, mu_out[table[i][j]][None, :])
            agg = np.maximum(agg, clipped)
    return agg


def _centroid43(e, ec, table, grid):
    """(43): sum C_i u(C_i) / sum u(C_i) on ``grid``."""
    agg = _aggregate(e, ec, table, grid)
    return agg @ grid / agg.sum(axis=1)


def _continuous(e, ec, table, n_fine=12001):
    """Continuous centroid (trapezoid on a fine grid), end values and area of u."""
    fine = np.linspace(-6.0, 6.0, n_fine)
    agg = _aggregate(e, ec, table, fine)
    area = np.trapezoid(agg, fine, axis=1)
    g = np.trapezoid(agg * fine, fine, axis=1) / area
    return g, agg[:, 0], agg[:, -1], area


# --------------------------------------------------------------------------- sets


def test_trimf_matches_skfuzzy():
    x = np.linspace(-9.0, 9.0, 1801)
    for abc in [(-6, -4, -2), (-6, -6, -4), (4, 6, 6), (-1.5, 0.25, 3.0), (0, 0, 1)]:
        # identical piecewise-linear formulas: agreement to rounding
        np.testing.assert_allclose(trimf(x, abc), fuzz.trimf(x, list(abc)), atol=1e-15)


def test_trimf_symbolic_matches_numeric():
    s = ca.SX.sym("s")
    f = ca.Function("f", [s], [trimf(s, (-6, -6, -4))])
    x = np.linspace(-8, 0, 81)
    np.testing.assert_allclose(np.array(f.map(x.size)(x[None, :])).ravel(),
                               fuzz.trimf(x, [-6, -6, -4]), atol=1e-15)


def test_sets_match_skfuzzy_on_universe_and_are_shoulders_outside():
    sets = FuzzySets()
    x = np.linspace(-6.0, 6.0, 1201)
    for lab in L:
        assert sets.abc(lab) == pytest.approx(ABC[lab])
        np.testing.assert_allclose(sets.membership(x, lab), fuzz.trimf(x, list(ABC[lab])),
                                   atol=1e-15)
    outside_low = np.array([-6.0 - 1e-9, -7.0, -1e6])
    outside_high = -outside_low
    for lab in L:
        want_low = 1.0 if lab == "NB" else 0.0
        want_high = 1.0 if lab == "PB" else 0.0
        np.testing.assert_array_equal(sets.membership(outside_low, lab), want_low)
        np.testing.assert_array_equal(sets.membership(outside_high, lab), want_high)


def test_sets_are_a_partition_of_unity():
    x = np.random.default_rng(3).uniform(-20, 20, 500)
    total = sum(FuzzySets().memberships(x))
    np.testing.assert_allclose(total, 1.0, atol=1e-14)  # exact in exact arithmetic


def test_bad_trimf_and_universe_raise():
    with pytest.raises(ControllerError, match="a <= b <= c"):
        trimf(np.zeros(3), (1, 0, 2))
    with pytest.raises(ControllerError, match="lo < hi"):
        FuzzySets((6.0, -6.0))


# --------------------------------------------------------------- rule tables


def test_table1_transcription():
    kp = load_rule_base("delta_kp")
    assert kp.labels[0] == ("PB", "PB", "PM", "PM", "PS", "PS", "ZE")  # Table 1, ec = NB
    assert kp.labels[6] == ("ZE", "NS", "NS", "NM", "NM", "NB", "NB")  # ec = PB
    assert [row[3] for row in kp.labels] == ["PM", "PM", "PS", "ZE", "NS", "NM", "NM"]
    assert kp.consequent(e="PM", ec="NM") == "ZE"


def test_table2_and_3_transcription():
    # Paper rows (8 entries, the last repeats the first): first seven are the rules.
    ki = load_rule_base("delta_ki")
    assert ki.labels[0] == ("NB", "NB", "NB", "NM", "NS", "ZE", "ZE")  # "NB NB NB NM NS ZE ZE NB"
    assert ki.labels[3] == ("NM", "NS", "NS", "ZE", "PS", "PM", "PM")  # "NM NS NS ZE PS PM PM NM"
    assert ki.labels[5] == ki.labels[6] == ("ZE", "ZE", "PS", "PM", "PM", "PB", "PB")
    kd = load_rule_base("delta_kd")
    assert kd.labels[0] == ("PS", "PS", "ZE", "ZE", "PS", "PM", "PB")  # "PS PS ZE ZE PS PM PB PS"
    assert kd.labels[1] == ("NS", "NS", "NM", "NS", "ZE", "NS", "PM")  # "NS NS NM NS ZE NS PM NS"
    assert kd.labels[2] == kd.labels[3] == ("NB", "NM", "NM", "NS", "ZE", "PS", "PM")
    assert kd.labels[6] == ("PS", "ZE", "ZE", "PS", "PM", "PB", "PB")


def test_rule_csv_round_trip_and_alias(tmp_path, rule_bases):
    for rb in rule_bases:
        path = tmp_path / f"{rb.name}.csv"
        path.write_text(rb.to_csv(), encoding="utf-8")
        again = load_rule_base(path)
        assert again.consequents == rb.consequents and again.name == rb.name
    text = rule_bases[0].to_csv().replace("ZE", "ZO")
    (tmp_path / "zo.csv").write_text(text, encoding="utf-8")
    assert load_rule_base(tmp_path / "zo.csv").consequents == rule_bases[0].consequents


def _write(tmp_path, text, name="bad.csv"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_rule_csv_errors_name_line_and_cell(tmp_path, rule_bases):
    good = rule_bases[0].to_csv().splitlines()
    bad_cell = good.copy()
    bad_cell[3] = bad_cell[3].replace("PM", "PX", 1)  # line 4: ec = NS, first PM is e = NB
    with pytest.raises(ControllerError, match=r"line 4, cell ec=NS, e=NB: unknown label 'PX'"):
        load_rule_base(_write(tmp_path, "\n".join(bad_cell)))
    with pytest.raises(ControllerError, match=r"line 1: header"):
        load_rule_base(_write(tmp_path, "\n".join(["e,NB,NM,NS,ZE,PS,PM,PB", *good[1:]])))
    with pytest.raises(ControllerError, match=r"expected 7 rule rows"):
        load_rule_base(_write(tmp_path, "\n".join(good[:-1])))
    swapped = [good[0], good[2], good[1], *good[3:]]
    with pytest.raises(ControllerError, match=r"line 2: row label must be 'NB'"):
        load_rule_base(_write(tmp_path, "\n".join(swapped)))
    short = good.copy()
    short[5] = short[5].rsplit(",", 1)[0]
    with pytest.raises(ControllerError, match=r"line 6: expected 8 cells"):
        load_rule_base(_write(tmp_path, "\n".join(short)))
    with pytest.raises(ControllerError, match="neither a packaged rule base"):
        load_rule_base("delta_kx")
    with pytest.raises(ControllerError, match="must be 7 x 7"):
        RuleBase("r", ((0,) * 7,) * 6)
    with pytest.raises(ControllerError, match="index 0..6"):
        RuleBase("r", ((7,) * 7,) * 7)


# ------------------------------------------------------------------- engine


def test_engine_equals_numpy_centroid43_on_same_grid(engine, rule_bases):
    rng = np.random.default_rng(11)
    e, ec = rng.uniform(-6, 6, 300), rng.uniform(-6, 6, 300)
    got = _eval(engine, e, ec)
    for k, rb in enumerate(rule_bases):
        want = _centroid43(e, ec, rb.labels, GRID)
        # same formula and grid: only rounding of 101-term sums (|C_i| <= 6) differs
        np.testing.assert_allclose(got[k], want, rtol=0, atol=1e-12)


def test_engine_discretisation_error_against_fine_grid(engine, rule_bases):
    rng = np.random.default_rng(12)
    e, ec = rng.uniform(-6, 6, 300), rng.uniform(-6, 6, 300)
    got = _eval(engine, e, ec)
    for k, rb in enumerate(rule_bases):
        g, u_a, u_b, area = _continuous(e, ec, rb.labels)
        err = got[k] - g
        # analytic first-order bound of the module docstring (fine-grid error ~1e-7)
        assert np.max(np.abs(err)) <= 1.5 * H
        # the first-order end term explains the error up to O(h^2): remainder
        # measured <= 0.36 h^2 on these tables, bound h^2
        first_order = 0.5 * H * ((-6.0 - g) * u_a + (6.0 - g) * u_b) / area
        assert np.max(np.abs(err - first_order)) <= H**2


def test_finer_output_grid_converges_linearly(rule_bases):
    rng = np.random.default_rng(13)
    e, ec = rng.uniform(-6, 6, 100), rng.uniform(-6, 6, 100)
    g = _continuous(e, ec, rule_bases[2].labels)[0]
    f = mamdani_function([rule_bases[2]], n_output_points=1201)
    err = np.max(np.abs(_eval(f, e, ec)[0] - g))
    assert err <= 1.5 * (12.0 / 1200)  # same first-order bound with h = 0.01


def test_engine_at_set_centres_matches_closed_form(engine, rule_bases):
    centres = np.arange(-6.0, 7.0, 2.0)
    e, ec = (a.ravel() for a in np.meshgrid(centres, centres))  # ec rows, e columns
    got = _eval(engine, e, ec)
    for k, rb in enumerate(rule_bases):
        cons = np.array(rb.consequents).ravel()
        # one rule fires at strength 1: the centroid of one (shoulder) triangle
        want = np.where(cons == 0, -6 + 2 / 3, np.where(cons == 6, 6 - 2 / 3, -6.0 + 2 * cons))
        end = (cons == 0) | (cons == 6)
        # interior sets: symmetric, no end term, O(h^2) (measured 0.057 h^2)
        np.testing.assert_allclose(got[k][~end], want[~end], atol=0.1 * H**2, rtol=0)
        # end sets: first-order term (h/2)(2/3) = h/3 plus O(h^2)
        np.testing.assert_allclose(got[k][end], want[end], atol=H / 3 + 0.1 * H**2, rtol=0)


def _skfuzzy_outputs(rule_bases, e, ec):
    from skfuzzy import control as ctrl

    universe_in = np.linspace(-6.0, 6.0, 121)  # holds every breakpoint: exact fuzzification
    ant_e = ctrl.Antecedent(universe_in, "e")
    ant_ec = ctrl.Antecedent(universe_in, "ec")
    outs = [ctrl.Consequent(GRID, rb.name, defuzzify_method="centroid") for rb in rule_bases]
    for var in (ant_e, ant_ec, *outs):
        for lab in L:
            var[lab] = fuzz.trimf(var.universe, list(ABC[lab]))
    rules = [
        ctrl.Rule(ant_ec[L[i]] & ant_e[L[j]],
                  tuple(o[rb.labels[i][j]] for o, rb in zip(outs, rule_bases)))
        for i in range(7) for j in range(7)
    ]
    sim = ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))
    sim.input["e"] = e
    sim.input["ec"] = ec
    sim.compute()
    return np.vstack([np.asarray(sim.output[rb.name], float) for rb in rule_bases])


def test_engine_against_skfuzzy_control(engine, rule_bases):
    rng = np.random.default_rng(14)
    centres = np.arange(-6.0, 7.0, 2.0)
    ce, cec = (a.ravel() for a in np.meshgrid(centres, centres))
    e = np.concatenate([rng.uniform(-6, 6, 200), ce])
    ec = np.concatenate([rng.uniform(-6, 6, 200), cec])
    sk = _skfuzzy_outputs(rule_bases, e, ec)
    got = _eval(engine, e, ec)
    for k, rb in enumerate(rule_bases):
        # skfuzzy integrates the piecewise-linear aggregate on the same grid
        # (the continuous centroid up to O(h^2)); (43) adds the end terms
        diff = got[k] - sk[k]
        assert np.max(np.abs(diff)) <= 1.5 * H
        g, u_a, u_b, area = _continuous(e, ec, rb.labels)
        first_order = 0.5 * H * ((-6.0 - g) * u_a + (6.0 - g) * u_b) / area
        # remainder: both methods' O(h^2) kink terms (measured < 0.4 h^2), bound 2 h^2
        assert np.max(np.abs(diff - first_order)) <= 2 * H**2


@settings(max_examples=200, deadline=None)
@given(
    e=st.floats(allow_nan=False, allow_infinity=True),
    ec=st.floats(allow_nan=False, allow_infinity=True),
)
def test_output_inside_universe_for_any_input(engine, e, ec):
    out = _eval(engine, e, ec)[:, 0]
    assert np.all(np.isfinite(out))
    assert np.all(out >= -6.0) and np.all(out <= 6.0)
    clipped = _eval(engine, np.clip(e, -6, 6), np.clip(ec, -6, 6))[:, 0]
    np.testing.assert_array_equal(out, clipped)  # far outside = the end sets


def test_jacobian_matches_finite_differences(engine):
    e_q, ec_q = ca.SX.sym("e"), ca.SX.sym("ec")
    out = ca.vertcat(*engine(e_q, ec_q))
    jac = ca.Function("engine_jacobian", [e_q, ec_q], [ca.jacobian(out, ca.vertcat(e_q, ec_q))])
    rng = np.random.default_rng(15)
    step = 1e-6
    for _ in range(5):
        x = rng.uniform(-5.5, 5.5, 2)  # generic points: a.s. no kink within 1e-6
        jx = np.array(jac(*x))
        fd = np.column_stack([
            (_eval(engine, *(x + step * d))[:, 0] - _eval(engine, *(x - step * d))[:, 0])
            / (2 * step)
            for d in np.eye(2)
        ])
        # piecewise rational: central FD error O(step^2) + rounding ~1e-16/1e-6
        np.testing.assert_allclose(jx, fd, rtol=1e-6, atol=1e-7)
        assert np.abs(jx).max() > 0.0


def test_fuzzy_inference_scales_inputs_and_outputs(engine, rule_bases):
    rng = np.random.default_rng(16)
    e, ec = rng.uniform(-0.02, 0.02, 20), rng.uniform(-0.2, 0.2, 20)
    k_e, k_ec, q = 300.0, 30.0, (2.0, 3.0, 5.0)
    got = fuzzy_inference(e, ec, input_scales=(k_e, k_ec), output_scales=q)
    for k, rb in enumerate(rule_bases):
        want = q[k] * _centroid43(k_e * e, k_ec * ec, rb.labels, GRID)
        np.testing.assert_allclose(got[k], want, rtol=0, atol=1e-11)  # rounding only
    scalar = fuzzy_inference(0.01, 0.0, input_scales=(k_e, k_ec))
    assert scalar[0].shape == ()


def test_duplicate_names_rejected(rule_bases):
    with pytest.raises(ControllerError, match="distinct"):
        mamdani_function([rule_bases[0], rule_bases[0]])
    with pytest.raises(ControllerError, match="n_output_points"):
        mamdani_function(rule_bases, n_output_points=2)
