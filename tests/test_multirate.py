"""Multi-rate loops: an outer block once per frame, the inner block at every tick.

References: a closed loop written here in numpy (the plant advanced by scipy's
``expm`` of the quarter car's matrices), the lifted closed loop of
``discrete_closed_loop`` against the simulated response of the same linear plant,
and a single-rate loop that a pass-through inner block makes identical.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import scipy.linalg

from suspension_ocp.control.base import cascade, make_controller
from suspension_ocp.control.passive import ideal_force
from suspension_ocp.control.state_feedback import state_feedback
from suspension_ocp.exceptions import ControllerError
from suspension_ocp.labels import tick_label
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.params import VehicleParams
from suspension_ocp.road import bump_road, flat_road
from suspension_ocp.sim.simulate import simulate
from suspension_ocp.studies.designs import build_design, tuned_lqr
from suspension_ocp.synthesis.closed_loop import discrete_closed_loop, lifted_plant
from suspension_ocp.synthesis.covariance import controller_rms
from suspension_ocp.synthesis.margins import loop_margins

T_OUTER, T_INNER, DT = 2e-3, 5e-4, 2.5e-4  # 4 ticks per frame, 2 plant steps per tick
LEAK, GAIN, LAG, WHEEL = 0.9, 3e4, 0.6, 500.0


def _blocks(plant):
    """Outer: F_d = -GAIN v_s - 1e5 xo, xo+ = LEAK xo + T v_s (a leaky integral of the
    body velocity). Inner: u = xi - WHEEL v_u, xi+ = LAG xi + (1 - LAG) F_d (a lag of the
    demand, plus a term read at every tick)."""
    y = ca.SX.sym("y", len(plant.output_names))
    vs, vu = y[plant.output_index("body_velocity")], y[plant.output_index("wheel_velocity")]
    xo, xi, r = ca.SX.sym("xo"), ca.SX.sym("xi"), ca.SX.sym("r")
    outer = make_controller("outer", y=y, xc=xo, xc_next=LEAK * xo + T_OUTER * vs,
                            u=-GAIN * vs - 1e5 * xo, period=T_OUTER,
                            measurement_names=plant.output_names,
                            command_names=("force_demand [N]",), state_names=("xo [m]",),
                            y_op=plant.y_eq)
    inner = make_controller("inner", y=y, xc=xi, r=r, xc_next=LAG * xi + (1 - LAG) * r,
                            u=xi - WHEEL * vu, period=T_INNER,
                            measurement_names=plant.output_names,
                            command_names=plant.input_names, reference_names=("force_demand [N]",),
                            state_names=("xi [N]",), y_op=plant.y_eq)
    return outer, inner


def _assert_close(got, want, scale, rel=1e-9):
    """|got - want| <= rel (|want| + scale), entry by entry (scale: each signal's range)."""
    got, want = np.asarray(got, float), np.asarray(want, float)
    assert np.all(np.abs(got - want) <= rel * (np.abs(want) + scale)), (got, want)


def _exact_step(lin, h):
    """x_next = Phi x + Gam [u, z_r, dz_r] for a held u and a linear road over h."""
    n = lin.n_states
    M = np.zeros((n + 3, n + 3))
    M[:n, :n], M[:n, n:n + 1], M[:n, n + 1:] = lin.A, lin.B, lin.E
    M[n + 1, n + 2] = 1.0  # z_r' = dz_r
    P = scipy.linalg.expm(M * h)
    return P[:n, :n], P[:n, n:]


def test_simulate_runs_the_outer_block_once_per_frame_and_the_inner_at_every_tick():
    qc = quarter_car()
    outer, inner = _blocks(qc)
    ctrl = cascade(outer, inner, name="two_rate")
    assert ctrl.ticks == 4 and ctrl.tick_period == T_INNER and ctrl.blocks == (outer, inner)
    road = bump_road(speed=10.0, onset=0.02, duration=0.1, dt=DT)
    res = simulate(qc, ctrl, road, dt=DT)
    assert res.metadata["controller_ticks"] == 4
    lin = qc.linearize()
    Phi, Gam = _exact_step(lin, DT)
    iv, iu = qc.output_index("body_velocity"), qc.output_index("wheel_velocity")
    x, u_prev, xo, xi = np.zeros(4), 0.0, 0.0, 0.0
    z = road.height
    k = 0  # plant step
    for _ in range(res.time.size // 8):
        for j in range(4):
            w = np.array([z[k], (z[k + 1] - z[k]) / DT])
            y = lin.C @ x + lin.D[:, 0] * u_prev + lin.F @ w  # under the previous command
            if j == 0:
                demand = -GAIN * y[iv] - 1e5 * xo
                xo = LEAK * xo + T_OUTER * y[iv]
            u = xi - WHEEL * y[iu]
            xi = LAG * xi + (1 - LAG) * demand
            for _ in range(2):
                _assert_close(res.states[k], x, np.abs(res.states).max(axis=0))
                assert res.commands[k, 0] == pytest.approx(u, rel=1e-9, abs=1e-9)
                assert res.signal("outer.force_demand")[k] == pytest.approx(demand, rel=1e-9,
                                                                           abs=1e-9)
                w = np.array([z[k], (z[k + 1] - z[k]) / DT])
                x = Phi @ x + Gam @ np.concatenate([[u], w])
                k += 1
            u_prev = u
    assert np.max(np.abs(res.states[:, 0])) > 1e-3  # the bump moved the car


def test_lifted_closed_loop_reproduces_the_simulated_linear_loop():
    qc = quarter_car()
    outer, inner = _blocks(qc)
    ctrl = cascade(outer, inner, name="two_rate")
    lin_ctrl = ctrl.linearize()
    assert lin_ctrl.ticks == 4 and lin_ctrl.period == T_OUTER
    assert lin_ctrl.input_names[:len(qc.output_names)] == tuple(
        tick_label(0, n) for n in qc.output_names)
    assert lin_ctrl.output_names == tuple(tick_label(j, qc.input_names[0]) for j in range(4))
    # Causal: the command of tick j reads no later measurement.
    ny = len(qc.output_names)
    for j in range(4):
        assert np.all(lin_ctrl.D[j, (j + 1) * ny:] == 0.0)
    closed = discrete_closed_loop(qc.linearize(), lin_ctrl)
    x0 = np.array([0.01, -0.002, 0.05, -0.3])
    res = simulate(qc, ctrl, flat_road(0.2, DT), dt=DT, x0=x0)
    s = np.concatenate([x0, [0.0], ctrl.x0])  # [x, u_prev, xo, xi]
    per_tick = len(qc.output_names) + 1
    scale = np.abs(res.outputs).max(axis=0)
    for f in range(res.time.size // 8):
        z = closed.C @ s
        for j in range(4):
            k = (4 * f + j) * 2
            _assert_close(z[j * per_tick:(j + 1) * per_tick - 1], res.outputs[k], scale)
            assert z[(j + 1) * per_tick - 1] == pytest.approx(res.commands[k, 0], rel=1e-9,
                                                             abs=1e-9)
        s = closed.A @ s
    # The lifted plant alone: the measurement of tick j sees the commands of the earlier
    # ticks only (through the state, and the accelerometer's feedthrough of u_{j-1}).
    lp = lifted_plant(qc.linearize(), T_OUTER, 4)
    assert lp.ticks == 4 and lp.D.shape == (4 * ny, 4)
    lin = qc.linearize()
    i_acc = qc.output_index("body_accel")
    # Command of the previous tick: through its hold over T_i (Bd, by expm) and directly.
    M = np.zeros((5, 5))
    M[:4, :4], M[:4, 4:] = lin.A, lin.B
    Bd = scipy.linalg.expm(M * T_INNER)[:4, 4]
    for j in range(4):
        assert np.all(lp.D[j * ny:(j + 1) * ny, j:] == 0.0)
        if j:
            assert lp.D[j * ny + i_acc, j - 1] == pytest.approx(
                lin.D[i_acc, 0] + lin.C[i_acc] @ Bd, rel=1e-10)


def test_a_pass_through_inner_block_gives_the_single_rate_loop(plant):
    # LQR at 1 ms through the ideal actuator at 0.5 ms: the command is held over both ticks,
    # so loop, stationary RMS and poles are those of the single-rate loop at 1 ms.
    K = tuned_lqr(VehicleParams.paper()).K
    single = cascade(state_feedback(plant, K, period=1e-3, name="lqr"),
                     ideal_force(plant, period=1e-3), name="single")
    multi = cascade(state_feedback(plant, K, period=1e-3, name="lqr"),
                    ideal_force(plant, period=5e-4), name="multi")
    assert multi.ticks == 2 and single.ticks == 1
    sys = plant.linearize()
    a = controller_rms(sys, single.linearize(), roughness="C", speed=10.0)
    b = controller_rms(sys, multi.linearize(), roughness="C", speed=10.0)
    for key in a:
        assert b[key] == pytest.approx(a[key], rel=1e-9), key
    pa = np.sort_complex(np.linalg.eigvals(discrete_closed_loop(sys, single.linearize()).A))
    pb = np.linalg.eigvals(discrete_closed_loop(sys, multi.linearize()).A)
    pb = np.sort_complex(pb[np.abs(pb) > 1e-12])  # the lifted loop carries u_prev as well
    np.testing.assert_allclose(pb, pa[np.abs(pa) > 1e-12], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("name", ["lqr", "fpl"])
def test_shipped_hydraulic_designs_as_lifted_loops(name):
    d = build_design(name)
    assert d.controller.ticks == 2 and d.controller.period == 1e-3
    closed = discrete_closed_loop(d.plant.linearize(), d.controller.linearize())
    assert np.max(np.abs(np.linalg.eigvals(closed.A))) < 1.0
    # The force loop makes the cylinder nearly an ideal actuator in the linear regime: the
    # stationary RMS of the lifted hydraulic loop is the ideal-force design's (measured
    # +1.6 / +1.9 % body acceleration, 0.13 % deflection and tire load).
    hyd = controller_rms(d.plant.linearize(), d.controller.linearize(), roughness="C",
                         speed=10.0)
    ideal = controller_rms(d.margin_plant, d.margin_controller.linearize(), roughness="C",
                           speed=10.0)
    assert hyd["body_accel"] == pytest.approx(ideal["body_accel"], rel=0.03)
    for key in ("suspension_deflection", "dynamic_tire_load"):
        assert hyd[key] == pytest.approx(ideal[key], rel=0.005), key
    with pytest.raises(ControllerError, match="lifted"):
        loop_margins(d.plant.linearize(), d.controller.linearize())
