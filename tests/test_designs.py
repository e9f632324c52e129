"""Every named design: closed-loop stability with the hydraulic actuator linearised,
the FPL composition, and the paper's must-shows on both roads."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import scipy.linalg as sla

from suspension_ocp.exceptions import ControllerError
from suspension_ocp.road import bump_road, iso8608_road
from suspension_ocp.sim.simulate import simulate
from suspension_ocp.studies.designs import build_design, design_names

ACTIVE = ("lqr", "lqg", "fpl")


@pytest.fixture(scope="module")
def designs():
    return {name: build_design(name) for name in ("passive", *ACTIVE)}


def _zoh(A, B, T):
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = sla.expm(M * T)
    return E[:n, :n], E[:n, n:]


def closed_loop_matrix(design):
    """Discrete closed loop (plant ZOH at the controller period, simulator timing).

    State ``[x, xc, u_prev]``: ``y_k = C x_k + D u_{k-1}``, ``u_k = Cc xc + Dc y_k``,
    ``xc+ = Ac xc + Bc y_k``, ``x+ = Ad x + Bd u_k``. Deviations about the plant's
    equilibrium and the controller's initial state (its own equilibrium).
    """
    plant, ctrl = design.plant, design.controller
    lin = plant.linearize()
    Ad, Bd = _zoh(lin.A, lin.B, ctrl.period)
    y_eq = np.array(plant.outputs(plant.x_eq, plant.u_eq, np.zeros(2))).ravel()
    xc = ca.SX.sym("xc", ctrl.n_states)
    y = ca.SX.sym("y", len(plant.output_names))
    r = ca.SX.sym("r", len(ctrl.reference_names))
    xn, u, _ = ctrl.step(xc, y, r)
    jac = ca.Function("j", [xc, y, r], [ca.jacobian(xn, xc), ca.jacobian(xn, y),
                                          ca.jacobian(u, xc), ca.jacobian(u, y)])
    Ac, Bc, Cc, Dc = (np.array(m, float) for m in jac(ctrl.x0, y_eq, np.zeros(r.numel())))
    n, nc, m = lin.n_states, ctrl.n_states, plant.n_inputs
    Ac, Bc = Ac.reshape(nc, -1), Bc.reshape(nc, -1)
    Cc, Dc = Cc.reshape(m, -1), Dc.reshape(m, -1)
    C, D = lin.C, lin.D
    # u_k = Dc C x + Cc xc + Dc D u_prev
    Ux = np.hstack([Dc @ C, Cc, Dc @ D])
    top = np.hstack([Ad, np.zeros((n, nc)), np.zeros((n, m))]) + Bd @ Ux
    mid = np.hstack([Bc @ C, Ac, Bc @ D])
    return np.vstack([top, mid, Ux])


@pytest.mark.parametrize("name", ACTIVE)
def test_closed_loop_with_hydraulic_actuator_is_stable(designs, name):
    eig = np.linalg.eigvals(closed_loop_matrix(designs[name]))
    assert np.max(np.abs(eig)) < 1.0


@pytest.mark.parametrize("name", ACTIVE)
def test_linear_stability_agrees_with_a_perturbed_simulation(designs, name):
    """A small initial deflection dies out in the nonlinear closed loop too."""
    d = designs[name]
    t = np.arange(0.0, 3.0, 1e-3)
    flat = type("Flat", (), {"time": t, "height": np.zeros_like(t), "name": "flat",
                             "speed": 10.0, "metadata": {}})()
    x0 = d.plant.x_eq.copy()
    x0[0] += 2e-3
    res = simulate(d.plant, d.controller, flat, dt=d.dt, x0=x0)
    defl = res.signal("suspension_deflection")
    # After 3 s the slowest closed-loop mode (body, ~4 1/s decay) has shrunk by e^-12.
    assert np.max(np.abs(defl[-200:])) < 1e-2 * 2e-3


def test_margin_loops_are_stable(designs):
    from suspension_ocp.synthesis.margins import loop_margins

    for name in ACTIVE:
        d = designs[name]
        m = loop_margins(d.margin_plant, d.margin_controller)
        assert m.closed_loop_stable, name


def test_fpl_demand_is_the_clipped_sum_of_its_blocks(designs):
    d = build_design("fpl", ideal_force=True)
    fpl = d.controller
    rng = np.random.default_rng(3)
    for _ in range(5):
        y = rng.standard_normal(len(d.plant.output_names)) * np.array(
            [1.0, 1e-3, 1e-3, 1e4, 0.1, 0.1, 1e-2, 1e-2, 1e4])
        xc = rng.standard_normal(fpl.n_states) * 1e-3
        _, u, aux = fpl(xc, y)
        names = [a.split(" [")[0] for a in fpl.aux_names]
        f_pid, f_lqg = aux[names.index("F_pid")], aux[names.index("F_lqg")]
        assert u[0] == pytest.approx(np.clip(f_pid + f_lqg, -86e3, 86e3), rel=1e-12)
        # (39): the position error is z_sd minus the washout-filtered body displacement
        # (measured value minus the washout's low-pass state).
        i_w = fpl.state_names.index("washout.lowpass_position [m]")
        z_hp = y[d.plant.output_index("body_displacement")] - xc[i_w]
        assert aux[names.index("position_error")] == pytest.approx(
            aux[names.index("z_sd")] - z_hp, rel=1e-12)


def test_unknown_design_lists_the_valid_ones():
    with pytest.raises(ControllerError, match="valid controllers are: passive"):
        build_design("mpc")
    assert set(design_names()) >= {"passive", "lqr", "lqg", "fpl"}


@pytest.fixture(scope="module")
def table5(designs):
    roads = {
        "iso-c": iso8608_road("C", speed=10.0, duration=10.0, dt=0.01, seed=2024),
        "bump": bump_road(speed=10.0, onset=1.0, duration=10.0, dt=1e-3),
    }
    return {(n, r): simulate(designs[n].plant, designs[n].controller, road,
                             dt=designs[n].dt).metrics
            for n in ("passive", "lqr", "fpl") for r, road in roads.items()}


@pytest.mark.parametrize("road", ["iso-c", "bump"])
def test_fpl_reduces_all_three_indicators_against_passive(table5, road):
    ps, fpl = table5[("passive", road)], table5[("fpl", road)]
    for k in ("rms_body_accel", "rms_suspension_deflection", "rms_dynamic_tire_load"):
        assert fpl[k] < ps[k], k
    assert fpl["travel_ok"]


@pytest.mark.parametrize("road", ["iso-c", "bump"])
@pytest.mark.parametrize("name", ["lqr", "fpl"])
def test_force_stays_inside_the_cylinder_envelope(table5, road, name, vehicle):
    # A1 p_s and -A2 p_s from Table 4 (total cylinder force, static share included).
    m = table5[(name, road)]
    assert m["max_actuator_force"] <= 5.67e-3 * 2.5e7
    assert m["min_actuator_force"] >= -1.26e-3 * 2.5e7


def test_fpl_stationary_loop_keeps_deflection_below_passive(plant):
    """Over the stationary road (long waves included) the linearised FPL loop still
    reduces the deflection: the position loop must not hold the body against the road."""
    from suspension_ocp.synthesis.covariance import closed_loop_rms, controller_rms

    d = build_design("fpl", ideal_force=True)
    lin = plant.linearize()
    fpl = controller_rms(lin, d.margin_controller, roughness="C", speed=10.0)
    ps = closed_loop_rms(lin, np.zeros((1, 4)), roughness="C", speed=10.0)
    for k in ("body_accel", "suspension_deflection", "dynamic_tire_load"):
        assert fpl[k] < ps[k], k
    # 3 sigma of the force within the incremental authority (86 kN).
    assert 3 * fpl["actuator_force"] < 86e3


def _textbook_lqg(sys, K, kf):
    """LQG whose filter is fed its own command (not the measured force), as (A, B, C, D)."""
    Ad, Bd, C, D, L = kf.Ad, kf.Bd, kf.C, kf.D, kf.L
    eye = np.eye(Ad.shape[0])
    u_z = -K @ np.hstack([eye - L @ C, -L @ D])
    u_y = -K @ L
    Ac = np.vstack([np.hstack([Ad @ (eye - L @ C), -Ad @ L @ D]) + Bd @ u_z, u_z])
    Bc = np.vstack([Ad @ L + Bd @ u_y, u_y])
    return Ac, Bc, u_z, u_y


def test_lqg_margins_are_computed_and_depend_on_the_filter_input(plant, vehicle):
    """With the measured actuator force as the filter's input (the plant input after the
    loop break: the Doyle-Stein recovery condition) the LQG keeps the LQR's margins; the
    textbook LQG, fed its own command, loses margin, more so with noisier sensors."""
    from suspension_ocp.studies.designs import tuned_lqr
    from suspension_ocp.synthesis.kalman import discrete_kalman, road_velocity_intensity
    from suspension_ocp.synthesis.margins import loop_margins

    sys = plant.linearize()
    K = tuned_lqr(vehicle).K
    lqr_m = loop_margins(sys, build_design("lqr", ideal_force=True).margin_controller)
    ours = loop_margins(sys, build_design("lqg", ideal_force=True).margin_controller)
    # Recovery: the same margins to 1 % (the filter only adds estimation error).
    assert ours.gain_margin_upper_db == pytest.approx(lqr_m.gain_margin_upper_db, rel=0.01)
    assert ours.delay_margin_s == pytest.approx(lqr_m.delay_margin_s, rel=0.01)
    noise = {"suspension_deflection": 1e-2, "body_accel": 5.0, "body_velocity": 0.1,
             "wheel_velocity": 0.1}  # 100x the default sensor noise
    kf = discrete_kalman(sys, period=1e-3, process_noise=road_velocity_intensity("C", 10.0),
                         sensor_noise=noise)
    textbook = loop_margins(sys, _textbook_lqg(sys, K, kf), period=1e-3,
                            measurements=list(kf.sensors))
    assert textbook.closed_loop_stable
    assert textbook.gain_margin_upper_db < lqr_m.gain_margin_upper_db - 6.0
    assert textbook.disk_margin < lqr_m.disk_margin
