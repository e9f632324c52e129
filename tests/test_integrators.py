"""Tests of the plant integrators (RK4, ROS2, exact) of sim/integrators.py.

References: closed-form solutions of nonlinear and stiff ODEs, the published
stability function of ROS2 (Verwer, Spee, Blom and Hundsdorfer 1999), the
variation-of-constants solution of the quarter car built here from Table 4 and
scipy's ``expm``, central finite differences, and RK4 at a fine step on the
hydraulic plant.
"""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest
import scipy.linalg

from suspension_ocp.control.base import make_controller
from suspension_ocp.control.passive import passive
from suspension_ocp.exceptions import DivergenceError, SimulationError, SuspensionOCPError
from suspension_ocp.models.plant import Plant
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.road import bump_road, flat_road
from suspension_ocp.sim.integrators import (
    ROS2_GAMMA,
    exact_step,
    has_exact_steps,
    is_linear,
    plant_step,
    resolve_integrator,
)
from suspension_ocp.sim.simulate import rollout_function, simulate


def _plant(name, xdot, x, n_states, *, outputs=None):
    """A small test plant ``x' = xdot(x, u, w)`` with its state as the output."""
    u, w = ca.SX.sym("u", 1), ca.SX.sym("w", 2)
    f = xdot(x, u, w)
    y = x if outputs is None else outputs(x, u, w)
    labels = tuple(f"x{i} [-]" for i in range(n_states))
    return Plant(
        name=name,
        dynamics=ca.Function("dynamics", [x, u, w], [f], ["x", "u", "w"], ["xdot"]),
        outputs=ca.Function("outputs", [x, u, w], [y], ["x", "u", "w"], ["y"]),
        state_names=labels, input_names=("u [-]",),
        output_names=labels if outputs is None else tuple(
            f"y{i} [-]" for i in range(y.numel())),
        x_eq=np.zeros(n_states), u_eq=np.zeros(1), params={},
    )


def _nonlinear_plant():
    """x1' = -x1^2, x2' = x1 x2, x3' = -2 (x3 - sin z_r) + cos(z_r) dz_r.

    With the road z_r = t (z_r = 0, dz_r = 1 at t = 0) and x(0) = (1, 1, 0):
    x1 = 1/(1 + t), x2 = 1 + t, x3 = sin t. The third state reads the road height,
    so the non-autonomous term goes through the integrators' road handling.
    """
    x = ca.SX.sym("x", 3)
    return _plant("nonlinear", lambda x, u, w: ca.vertcat(
        -x[0] ** 2, x[0] * x[1], -2.0 * (x[2] - ca.sin(w[0])) + ca.cos(w[0]) * w[1]), x, 3)


def _integrate(step, x0, n, h):
    x = np.array(x0, float)
    for k in range(n):
        x = np.array(step(x, [0.0], [k * h, 1.0])).ravel()
    return x


@pytest.mark.parametrize(("integrator", "order"), [("rk4", 4), ("ros2", 2)])
def test_convergence_order_on_a_nonlinear_ode(integrator, order):
    plant = _nonlinear_plant()
    t_end = 1.0
    exact = np.array([1.0 / (1.0 + t_end), 1.0 + t_end, math.sin(t_end)])
    errors = []
    for n in (20, 40, 80, 160):
        x = _integrate(plant_step(plant, t_end / n, integrator), [1.0, 1.0, 0.0], n, t_end / n)
        errors.append(np.max(np.abs(x - exact)))
    slopes = np.diff(np.log2(errors)) * -1.0
    # The measured slope of log(error) against log(step) is the method's order.
    assert np.all(np.abs(slopes - order) < 0.25), slopes


def test_ros2w_keeps_order_two_with_a_partial_block():
    # A W-method keeps its order for any matrix: the Jacobian of x1 alone still gives 2
    plant = dataclasses.replace(_nonlinear_plant(), stiff_states=(0,))
    t_end = 1.0
    exact = np.array([1.0 / (1.0 + t_end), 1.0 + t_end, math.sin(t_end)])
    errors = []
    for n in (20, 40, 80, 160):
        x = _integrate(plant_step(plant, t_end / n, "ros2w"), [1.0, 1.0, 0.0], n, t_end / n)
        errors.append(np.max(np.abs(x - exact)))
    slopes = np.diff(np.log2(errors)) * -1.0
    assert np.all(np.abs(slopes - 2) < 0.25), slopes


def test_ros2w_on_every_state_is_ros2():
    plant = dataclasses.replace(_nonlinear_plant(), stiff_states=(0, 1, 2))
    x, u, z = [0.7, 1.3, -0.2], [0.0], [0.4, 1.0]
    for h in (1e-3, 0.1):
        full = np.array(plant_step(plant, h, "ros2")(x, u, z)).ravel()
        block = np.array(plant_step(plant, h, "ros2w")(x, u, z)).ravel()
        np.testing.assert_allclose(block, full, rtol=1e-14, atol=1e-15)


def test_ros2w_is_l_stable_in_its_block_and_heun_outside_it():
    # x0' = lam x0 in the block, x1' = -x1 + x0 outside: a step multiplies x0 by R(h lam) of
    # ROS2 and, with x0 = 0, x1 by Heun's 1 + z + z^2/2 (z = -h): the W-method's matrix is
    # the identity outside the block
    lam, h = -1e6, 1e-2
    x = ca.SX.sym("x", 2)
    plant = _plant("split", lambda x, u, w: ca.vertcat(lam * x[0], -x[1] + x[0]), x, 2)
    plant = dataclasses.replace(plant, stiff_states=(0,))
    step = plant_step(plant, h, "ros2w")
    got = np.array(step([1.0, 0.0], [0.0], [0.0, 0.0])).ravel()
    assert got[0] == pytest.approx(_ros2_stability_function(h * lam), rel=1e-9)
    slow = np.array(step([0.0, 1.0], [0.0], [0.0, 0.0])).ravel()
    assert slow[0] == 0.0
    assert slow[1] == pytest.approx(1.0 - h + h**2 / 2, rel=1e-14)
    # the full-Jacobian ROS2 damps the slow state by its own R(-h) instead
    full = np.array(plant_step(plant, h, "ros2")([0.0, 1.0], [0.0], [0.0, 0.0])).ravel()
    assert full[1] == pytest.approx(_ros2_stability_function(-h), rel=1e-12)
    # outside its block it is explicit: the same stiff mode there diverges
    bad = dataclasses.replace(plant, stiff_states=(1,))
    assert abs(np.array(plant_step(bad, h, "ros2w")([1.0, 0.0], [0.0], [0.0, 0.0]))[0, 0]) > 1e6


@pytest.mark.parametrize("block", [(), (0, 0), (5,), (-1,), (0.5,), (True,)])
def test_a_bad_stiff_block_is_refused(block):
    with pytest.raises(SuspensionOCPError, match="stiff_states must be distinct state indices"):
        dataclasses.replace(_nonlinear_plant(), stiff_states=block)


def test_ros2_integrates_a_road_height_term_exactly():
    # x' = z_r(t) with z_r linear over the step: x(h) = x0 + z0 h + dz h^2 / 2. ROS2 carries
    # the road as the state z_r' = dz_r, so this quadrature is exact at any step.
    x = ca.SX.sym("x", 1)
    plant = _plant("quadrature", lambda x, u, w: w[0], x, 1)
    for h in (1e-3, 0.5, 7.0):
        got = float(plant_step(plant, h, "ros2")([0.3], [0.0], [2.0, -1.5]))
        assert got == pytest.approx(0.3 + 2.0 * h - 1.5 * h**2 / 2, rel=1e-13, abs=1e-13)


def _ros2_stability_function(z):
    """R(z) of ROS2 from its coefficients (b = 3/2, 1/2; a21 = 1; c21 = -2)."""
    a = 1.0 / (1.0 - ROS2_GAMMA * z)
    k1 = a
    k2 = a * ((1.0 + z * k1) - 2.0 * k1)
    return 1.0 + z * (1.5 * k1 + 0.5 * k2)


def test_ros2_is_l_stable_on_the_stiff_test_equation():
    lam, h = -1e6, 1e-2  # h lambda = -1e4
    x = ca.SX.sym("x", 1)
    plant = _plant("stiff", lambda x, u, w: lam * x, x, 1)
    step = plant_step(plant, h, "ros2")
    xs = [1.0]
    for _ in range(4):
        xs.append(float(step([xs[-1]], [0.0], [0.0, 0.0])))
    ratios = np.array(xs[1:]) / np.array(xs[:-1])
    r_ref = _ros2_stability_function(h * lam)
    # R(-1e4) = 5.86e-5: each step damps by that factor, without a sign change.
    np.testing.assert_allclose(ratios, r_ref, rtol=1e-9)
    assert 0.0 < r_ref < 1e-4
    # L-stability: R(z) -> 0 as z -> -inf; A-stability on the imaginary axis.
    assert abs(_ros2_stability_function(-1e12)) < 1e-11
    assert all(abs(_ros2_stability_function(1j * y)) <= 1.0 for y in (0.1, 1.0, 10.0, 1e4))
    # RK4 at the same step amplifies by |1 + z + z^2/2 + z^3/6 + z^4/24| ~ 4e14.
    rk4 = plant_step(plant, h, "rk4")
    assert abs(float(rk4([1.0], [0.0], [0.0, 0.0]))) > 1e14


def test_ros2_tracks_a_stiff_forced_solution_without_oscillation():
    # Prothero-Robinson: x' = lambda (x - sin t) + cos t, solution sin t; started 1 away.
    lam, h = -1e6, 1e-2
    x = ca.SX.sym("x", 1)
    plant = _plant("prothero_robinson", lambda x, u, w: lam * (x - ca.sin(w[0]))
                   + ca.cos(w[0]) * w[1], x, 1)
    step = plant_step(plant, h, "ros2")
    xk, errs = 1.0, []
    for k in range(50):
        xk = float(step([xk], [0.0], [k * h, 1.0]))
        errs.append(xk - math.sin((k + 1) * h))
    errs = np.array(errs)
    # The initial layer is gone after one step (R(-1e4) = 6e-5 of it is left), what stays
    # is the method's O(h^2) = 1e-4 error, and it never alternates in sign.
    assert abs(errs[0]) < 1e-3
    assert np.all(np.abs(errs[1:]) < h**2)
    assert np.all(np.sign(errs[2:]) == np.sign(errs[2]))


def _quarter_car_matrices():
    """A, B, E of the quarter car (2) from Table 4, x = [z_s - z_u, z_u - z_r, dz_s, dz_u]."""
    ms, mu, ks, cs, kt, ct = 5580.0, 460.0, 5.8e6, 8.7e3, 1.96e6, 7.0e3
    A = np.array([[0, 0, 1, -1], [0, 0, 0, 1],
                  [-ks / ms, 0, -cs / ms, cs / ms],
                  [ks / mu, -kt / mu, cs / mu, -(cs + ct) / mu]])
    B = np.array([[0], [0], [1 / ms], [-1 / mu]])
    E = np.array([[0, 0], [0, -1], [0, 0], [0, ct / mu]])  # columns z_r, dz_r
    return A, B, E


def _variation_of_constants(A, B, E, x0, u, z0, dz, h):
    """x(h) for a held u and z_r = z0 + s dz, from expm of [[A, I, 0], [0, 0, I], [0, 0, 0]].

    Its first block row is [e^{Ah}, int e^{A(h-s)} ds, int e^{A(h-s)} s ds].
    """
    n = A.shape[0]
    M = np.zeros((3 * n, 3 * n))
    M[:n, :n], M[:n, n:2 * n], M[n:2 * n, 2 * n:] = A, np.eye(n), np.eye(n)
    P = scipy.linalg.expm(M * h)
    phi0, phi1, phi2 = P[:n, :n], P[:n, n:2 * n], P[:n, 2 * n:]
    v0 = B @ u + E @ np.array([z0, dz])
    v1 = E @ np.array([dz, 0.0])
    return phi0 @ x0 + phi1 @ v0 + phi2 @ v1


def test_exact_step_is_the_variation_of_constants_solution():
    A, B, E = _quarter_car_matrices()
    rng = np.random.default_rng(12)
    qc = quarter_car()
    # The same car in absolute coordinates [z_s, z_u, dz_s, dz_u], which reads z_r itself:
    # x_rel = P x_abs - [0, z_r, 0, 0], positions' rates are the velocities.
    P = np.array([[1, -1, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    A_abs = np.vstack([[0, 0, 1, 0], [0, 0, 0, 1], A[2:] @ P])
    B_abs = np.vstack([[0], [0], B[2:]])
    E_abs = np.vstack([[0, 0], [0, 0], np.column_stack([-A[2:, 1], E[2:, 1]])])
    x = ca.SX.sym("x", 4)
    absolute = _plant("absolute_car", lambda x, u, w: ca.mtimes(ca.DM(A_abs), x)
                      + ca.mtimes(ca.DM(B_abs), u) + ca.mtimes(ca.DM(E_abs), w), x, 4)
    for plant, (Am, Bm, Em) in ((qc, (A, B, E)), (absolute, (A_abs, B_abs, E_abs))):
        for h in (1e-3, 0.05):
            step = exact_step(plant, h)
            for _ in range(3):
                x0, u = rng.standard_normal(4) * [0.01, 0.005, 0.1, 0.3], rng.standard_normal(1)
                u = u * 1e4
                z0, dz = rng.standard_normal(2) * [0.05, 0.5]
                want = _variation_of_constants(Am, Bm, Em, x0, u, z0, dz, h)
                got = np.array(step(x0, u, [z0, dz])).ravel()
                np.testing.assert_allclose(got, want, rtol=1e-12,
                                           atol=1e-12 * np.abs(want).max())


def test_exact_integration_in_the_simulator_matches_the_closed_form_run():
    # simulate() on the quarter car with integrator "auto" is exact: a hand-written loop of
    # the variation-of-constants step over the bump, command zero, reproduces it.
    A, B, E = _quarter_car_matrices()
    qc = quarter_car()
    road = bump_road(speed=10.0, onset=0.1, duration=0.5, dt=1e-3)
    res = simulate(qc, passive(qc), road)
    assert res.metadata["integrator"] == "exact" and res.metadata["integrator_requested"] == "auto"
    x = np.zeros(4)
    for k in range(res.time.size):
        np.testing.assert_allclose(res.states[k], x, rtol=1e-10, atol=1e-13)
        z0, z1 = road.height[k], road.height[k + 1]
        x = _variation_of_constants(A, B, E, x, np.zeros(1), z0, (z1 - z0) / 1e-3, 1e-3)


def _affine_copy(plant):
    """The plant's linearisation at its equilibrium as a Plant: affine everywhere."""
    lin = plant.linearize()
    x, u, w = ca.SX.sym("x", plant.n_states), ca.SX.sym("u", 1), ca.SX.sym("w", 2)
    f = ca.mtimes(ca.DM(lin.A), x) + ca.mtimes(ca.DM(lin.B), u) + ca.mtimes(ca.DM(lin.E), w)
    y = ca.mtimes(ca.DM(lin.C), x) + ca.mtimes(ca.DM(lin.D), u) + ca.mtimes(ca.DM(lin.F), w)
    return dataclasses.replace(
        plant, dynamics=ca.Function("dynamics", [x, u, w], [f]),
        outputs=ca.Function("outputs", [x, u, w], [y]), linear_region=None)


def test_auto_resolves_by_linearity_and_bad_requests_raise(hplant):
    qc = quarter_car()
    # the bump stops make the quarter car piecewise affine: exact inside their clearance
    assert not is_linear(qc) and has_exact_steps(qc)
    assert is_linear(_affine_copy(qc)) and has_exact_steps(_affine_copy(qc))
    assert not is_linear(hplant) and not has_exact_steps(hplant)
    assert resolve_integrator(qc, "auto") == "exact"
    # the hydraulic plant declares its stiff block: the W-method on it
    assert hplant.stiff_states == (2, 3, 4, 5, 6)
    assert resolve_integrator(hplant, "auto") == "ros2w"
    assert resolve_integrator(hplant, "ros2") == "ros2"
    assert resolve_integrator(qc, "rk4") == "rk4"
    with pytest.raises(SimulationError, match="stiff_states"):
        resolve_integrator(qc, "ros2w")
    with pytest.raises(SimulationError, match="integrator must be one of"):
        resolve_integrator(qc, "euler")
    with pytest.raises(SimulationError, match="affine"):
        resolve_integrator(hplant, "exact")
    with pytest.raises(SimulationError, match="integrator must be one of"):
        simulate(qc, passive(qc), flat_road(0.1, 1e-3), integrator="implicit")


def _open_spool(plant, fraction):
    y = ca.SX.sym("y", len(plant.output_names))
    return make_controller("open_spool", y=y, u=ca.DM([fraction * 2e-3]), period=1e-3,
                           measurement_names=plant.output_names,
                           command_names=plant.input_names, y_op=plant.y_eq)


def test_ros2_stays_finite_and_accurate_where_rk4_diverges(hplant):
    # The spool opened fully and held: chamber 1 sits near p_s behind a wide-open port, a
    # persistent mode near -2e4 1/s (stiffness_survey), so RK4 needs |lambda dt| < 2.79.
    ctrl = _open_spool(hplant, 1.0)
    road = flat_road(0.12, 1e-3)
    ref = simulate(hplant, ctrl, road, dt=1e-4, integrator="rk4")
    lam = np.linalg.eigvals(np.array(hplant.jacobians(ref.states[-1], [2e-3], [0, 0])[0]))
    assert np.min(lam.real) < -1.5e4
    with pytest.raises(SimulationError, match="integration failed"):
        simulate(hplant, ctrl, road, dt=1e-3, integrator="rk4")
    # ROS2 stays finite, but its first 1 ms step overshoots the rod chamber's pressure
    # past the relief band (the fine reference stays inside it): the divergence guard
    # says so; the record it carries is still within 3 % of the reference
    with pytest.raises(DivergenceError, match="chamber_pressure") as err:
        simulate(hplant, ctrl, road, dt=1e-3, integrator="ros2")
    coarse = err.value.result
    assert err.value.time == pytest.approx(1e-3)
    assert np.all(np.isfinite(coarse.states))
    # Measured: the final deflection 1.2 % off at 1 ms; every mechanical state within 1.7 %
    # of its swing over the run at 0.5 ms, the check valves' peak flow within 1.2 %.
    defl = ref.signal("suspension_deflection")
    assert coarse.signal("suspension_deflection")[-1] == pytest.approx(defl[-1], rel=0.03)
    half = simulate(hplant, ctrl, road, dt=5e-4, integrator="ros2")
    swing = np.abs(ref.states[:, :4]).max(axis=0)
    assert np.all(np.abs(half.states[:, :4] - ref.states[::5, :4]).max(axis=0) < 0.03 * swing)
    assert half.signal("check_valve_flow").max() == pytest.approx(
        ref.signal("check_valve_flow").max(), rel=0.03)
    # the stiff-block W-method, the default on this plant: the same accuracy at 0.5 ms
    block = simulate(hplant, ctrl, road, dt=5e-4, integrator="ros2w")
    assert block.metadata["integrator"] == "ros2w"
    assert np.all(np.abs(block.states[:, :4] - ref.states[::5, :4]).max(axis=0) < 0.03 * swing)
    assert block.signal("check_valve_flow").max() == pytest.approx(
        ref.signal("check_valve_flow").max(), rel=0.03)


def test_gradient_through_a_stiff_rollout_matches_finite_differences(hplant):
    # 70 ms over a 20 mm bump at 0.5 ms ROS2 steps (RK4 would need 0.1 ms where a check
    # valve opens), the spool held: d(sum of squared body accelerations)/d(bump height).
    n = 140
    ctrl = passive(hplant, period=5e-4)
    roll = rollout_function(hplant, ctrl, 5e-4, 1, n, integrator="ros2")
    road = bump_road(speed=10.0, onset=0.0, height=1.0, duration=n * 5e-4, dt=5e-4)
    z = road.height[:n + 1]
    Z0 = np.vstack([z[:-1], np.diff(z) / 5e-4])
    a = ca.MX.sym("a")
    out = roll(hplant.x_eq, np.zeros(0), hplant.u_eq, a * Z0, np.zeros((0, n)),
               np.zeros((len(hplant.output_names), n)))
    i_acc = hplant.output_index("body_accel")
    cost = ca.sumsqr(out[3][i_acc, :])
    fun = ca.Function("cost", [a], [cost, ca.gradient(cost, a)])
    h0 = 0.02
    _, grad = (float(v) for v in fun(h0))
    d = 1e-6
    fd = (float(fun(h0 + d)[0]) - float(fun(h0 - d)[0])) / (2 * d)
    assert grad == pytest.approx(fd, rel=1e-5)
    assert abs(grad) > 0


def test_piecewise_exact_steps_follow_the_stiff_step_in_the_bump_stop():
    """Thrown into the bump stop, the exact-where-affine integrator (ROS2 in the stop)
    converges at second order to an RK4 reference at 1e-5 s."""
    qc = quarter_car()
    x0 = [-0.109, 0.0, -4.0, 0.0]  # 1 mm inside the stop's clearance, closing at 4 m/s
    road = flat_road(0.3, 1e-3)
    ref = simulate(qc, passive(qc), road, dt=1e-5, integrator="rk4", x0=x0)
    d_ref = ref.signal("suspension_deflection")
    errors = []
    for dt in (2e-4, 1e-4):
        res = simulate(qc, passive(qc), road, dt=dt, x0=x0)
        assert res.metadata["integrator"] == "exact"
        assert res.metrics["bump_stop_engaged_fraction"] > 0.005
        k = int(round(dt / 1e-5))
        errors.append(np.max(np.abs(res.signal("suspension_deflection") - d_ref[::k])))
    scale = np.max(np.abs(d_ref))
    assert errors[1] < 1e-3 * scale
    # second order in the stop (the exact steps outside add nothing): halving the step
    # divides the error by about 4
    assert 3.0 < errors[0] / errors[1] < 5.0


@pytest.mark.parametrize("h", [2.5e-4, 1e-3])
def test_ros2_step_on_the_hydraulic_plant_equals_the_formula_with_a_dense_numpy_solve(
        hplant, h):
    # The step factors I - gamma h A by a sparse LU without pivot search; the
    # reference is the ROS2 formula of Verwer et al. (1999) written here with the
    # plant's Jacobian as numbers and numpy's pivoted dense solve, in SI units.
    rng = np.random.default_rng(3)
    x_sym, u_sym, w_sym = (ca.SX.sym(n, k) for n, k in (
        ("x", hplant.n_states), ("u", hplant.n_inputs), ("w", 2)))
    f_sym = hplant.dynamics(x_sym, u_sym, w_sym)
    parts = ca.Function("parts", [x_sym, u_sym, w_sym],
                        [ca.jacobian(f_sym, x_sym), ca.jacobian(f_sym, w_sym[0])])
    step = plant_step(hplant, h, "ros2")
    scale = np.asarray(hplant.state_scale, float)
    g = ROS2_GAMMA
    for _ in range(5):
        x = np.asarray(hplant.x_eq, float) + 0.05 * scale * rng.standard_normal(scale.size)
        u = np.asarray(hplant.u_eq, float) + 0.1 * rng.standard_normal(hplant.n_inputs)
        z0, dz = 0.01 * rng.standard_normal(), 0.3 * rng.standard_normal()

        def f(xx, s, u=u, z0=z0, dz=dz):
            return np.array(hplant.dynamics(xx, u, [z0 + s * dz, dz])).ravel()

        A, fz = (np.array(m) for m in parts(x, u, [z0, dz]))
        M = np.eye(scale.size) - g * h * A
        road = g * h * fz.ravel() * dz
        k1 = np.linalg.solve(M, f(x, 0.0) + road)
        k2 = np.linalg.solve(M, f(x + h * k1, h) - 2.0 * k1 - road)
        want = x + h * (1.5 * k1 + 0.5 * k2)
        got = np.array(step(x, u, [z0, dz])).ravel()
        # in each state's own scale: the solve's rounding, far below the step's change
        assert np.max(np.abs(want - x) / scale) > 1e-6
        np.testing.assert_allclose(got / scale, want / scale, rtol=0.0, atol=1e-10)
