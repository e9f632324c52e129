"""The controller interface: make_controller, cascade, operating points and linearize().

References: finite differences of the numerical step (central, step sizes scaled to each
signal), closed forms of small hand-built blocks, and the composition law of a cascade
evaluated by calling the blocks one after the other in the test.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from suspension_ocp.control.base import cascade, make_controller
from suspension_ocp.control.passive import ideal_force, passive
from suspension_ocp.exceptions import ControllerError
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.studies.designs import build_design


@pytest.fixture(scope="module")
def qc():
    return quarter_car()


def _gain_block(plant, k, *, period=1e-3, name="gain"):
    """u = -k * body_velocity, stateless, commanding a force demand."""
    y = ca.SX.sym("y", len(plant.output_names))
    return make_controller(name, y=y, u=-k * y[plant.output_index("body_velocity")],
                           period=period, measurement_names=plant.output_names,
                           command_names=("force_demand [N]",), y_op=plant.y_eq)


def _integrator_block(plant, *, leak, period=1e-3):
    """x+ = a x + T e, u = x with e = -deflection: a (leaky) integrator of the deflection."""
    y = ca.SX.sym("y", len(plant.output_names))
    x = ca.SX.sym("x", 1)
    e = -y[plant.output_index("suspension_deflection")]
    return make_controller("integrator", y=y, xc=x, xc_next=leak * x + period * e, u=x,
                           period=period, measurement_names=plant.output_names,
                           command_names=("force_demand [N]",), state_names=("I [m s]",),
                           y_op=plant.y_eq)


def test_make_controller_stateless_defaults(qc):
    block = _gain_block(qc, 3e4)
    assert block.n_states == 0 and block.reference_names == () and block.x0.size == 0
    y = np.zeros(len(qc.output_names))
    y[qc.output_index("body_velocity")] = 0.1
    xn, u, aux = block(np.zeros(0), y)
    assert xn.size == 0 and aux.size == 0
    assert u[0] == pytest.approx(-3e3, rel=1e-15)


def test_make_controller_needs_the_next_state_of_a_stateful_block(qc):
    y = ca.SX.sym("y", len(qc.output_names))
    with pytest.raises(ControllerError, match="xc_next"):
        make_controller("bad", y=y, xc=ca.SX.sym("x", 2), u=y[0], period=1e-3,
                        measurement_names=qc.output_names, command_names=("f [N]",))


def test_cascade_is_the_composition_of_its_blocks(qc):
    outer = _integrator_block(qc, leak=0.9)
    inner = ideal_force(qc, period=1e-3)
    both = cascade(outer, inner, name="chain")
    rng = np.random.default_rng(3)
    y, xo = rng.standard_normal(len(qc.output_names)), rng.standard_normal(1)
    xo_next, uo, _ = outer(xo, y)
    _, ui, _ = inner(np.zeros(0), y, uo)
    xn, u, aux = both(xo, y)
    np.testing.assert_array_equal(xn, xo_next)
    np.testing.assert_array_equal(u, ui)
    assert both.state_names == ("integrator.I [m s]",)
    assert both.aux_names[0] == "integrator.force_demand [N]" and aux[0] == uo[0]
    assert both.command_names == qc.input_names


def test_cascade_checks_labels_and_periods(qc):
    with pytest.raises(ControllerError, match="labels must match"):
        # passive commands the plant input, not a force demand
        cascade(passive(qc), ideal_force(qc))
    # Periods: the outer one an integer multiple k >= 1 of the inner one.
    for outer_period in (1.5e-3, 0.5e-3):
        with pytest.raises(ControllerError, match="integer multiple"):
            cascade(_gain_block(qc, 1.0, period=outer_period), ideal_force(qc, period=1e-3))
    two_rate = cascade(_gain_block(qc, 1.0, period=2e-3), ideal_force(qc, period=1e-3))
    assert two_rate.ticks == 2 and two_rate.period == 2e-3 and two_rate.tick_period == 1e-3
    with pytest.raises(ControllerError, match="already a multi-rate"):
        cascade(two_rate, ideal_force(qc, period=1e-3))


def test_operating_point_of_a_leaky_integrator_is_its_closed_form(qc):
    # x = a x + T e  =>  x* = T e / (1 - a); command u* = x*
    a, T = 0.9, 1e-3
    block = _integrator_block(qc, leak=a, period=T)
    y_op = qc.y_eq.copy()
    y_op[qc.output_index("suspension_deflection")] = 0.02
    op = block.operating_point(y_op)
    assert op.state[0] == pytest.approx(T * -0.02 / (1 - a), rel=1e-12)
    assert op.command[0] == pytest.approx(op.state[0], rel=1e-12)


def test_a_pure_integrator_fed_an_error_has_no_steady_state(qc):
    block = _integrator_block(qc, leak=1.0)
    y_op = qc.y_eq.copy()
    y_op[qc.output_index("suspension_deflection")] = 0.01
    with pytest.raises(ControllerError, match="no steady state"):
        block.operating_point(y_op)
    # at the equilibrium (zero error) any integral is steady: x0 is kept
    assert block.operating_point().state[0] == 0.0


def test_linearize_of_a_leaky_integrator_is_exact(qc):
    a, T = 0.9, 1e-3
    lin = _integrator_block(qc, leak=a, period=T).linearize()
    assert lin.period == T
    assert lin.A[0, 0] == pytest.approx(a, rel=1e-15)
    j = qc.output_index("suspension_deflection")
    expect_B = np.zeros(len(qc.output_names))
    expect_B[j] = -T
    np.testing.assert_allclose(lin.B[0], expect_B, rtol=1e-15, atol=0)
    np.testing.assert_allclose(lin.C, [[1.0]])
    assert lin.input_names == qc.output_names and lin.output_names == ("force_demand [N]",)


def _finite_difference(ctrl, xc, y, r):
    """Central differences of (xc_next, u) in xc and y, steps scaled to each entry.

    For a multi-rate controller ``y`` is the measurement at every tick, stacked tick
    by tick (the lifted system's input), and ``u`` the commands of the ticks.
    """
    k = ctrl.ticks
    y = np.tile(y, k)

    def f(x, yy):
        xn, u, _ = ctrl(x, yy.reshape(k, -1).T if k > 1 else yy, r)
        return np.concatenate([xn, np.ravel(u, order="F")])

    cols_x, cols_y = [], []
    for vec, cols, other in ((xc, cols_x, "x"), (y, cols_y, "y")):
        for i in range(vec.size):
            h = 1e-6 * max(1.0, abs(vec[i]))
            e = np.zeros(vec.size)
            e[i] = h
            if other == "x":
                cols.append((f(xc + e, y) - f(xc - e, y)) / (2 * h))
            else:
                cols.append((f(xc, y + e) - f(xc, y - e)) / (2 * h))
    n = xc.size
    Jx = np.column_stack(cols_x) if cols_x else np.zeros((n + 1, 0))
    Jy = np.column_stack(cols_y)
    return Jx[:n], Jy[:n], Jx[n:], Jy[n:]


@pytest.mark.parametrize("name", ["lqr", "lqg", "fpl"])
@pytest.mark.parametrize("ideal", [True, False])
def test_linearize_matches_finite_differences_at_the_equilibrium(name, ideal):
    d = build_design(name, ideal_force=ideal)
    ctrl = d.controller
    lin = ctrl.linearize()
    op = ctrl.operating_point()
    # the default operating point is the plant's equilibrium output
    np.testing.assert_array_equal(op.measurement, d.plant.y_eq)
    A, B, C, D = _finite_difference(ctrl, op.state, op.measurement, op.reference)
    # Absolute slack per row, scaled to that row's largest sensitivity ([A B] for a
    # state, [C D] for a command): an entry that cancels analytically (the lifted
    # force loop's spool model after two ticks) leaves round-off far below it.
    rows = (np.abs(np.hstack([A, B])).max(axis=1, initial=0.0),
            np.abs(np.hstack([C, D])).max(axis=1, initial=0.0))
    for got, fd, label, row in ((lin.A, A, "A", rows[0]), (lin.B, B, "B", rows[0]),
                                (lin.C, C, "C", rows[1]), (lin.D, D, "D", rows[1])):
        scale = np.maximum(row, 1e-300)[:, None]
        np.testing.assert_array_less(np.abs(got - fd), 1e-5 * np.abs(fd) + 1e-6 * scale
                                     + 1e-300, err_msg=label)
