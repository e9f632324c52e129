"""Tests of synthesis/margins.py and suspension_ocp.testing.assert_margins.

References: the LQR return-difference guarantees (Kalman 1964), python-control
(`stability_margins`, `disk_margins`, frequency responses, Pade delays) and
closed-loop eigenvalues built by hand.
"""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import control
import numpy as np
import pytest
import scipy.linalg as sla

from suspension_ocp.control.base import make_controller
from suspension_ocp.exceptions import ControllerError
from suspension_ocp.models.linear import LinearSystem
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.params import VehicleParams
from suspension_ocp.synthesis import margins as mg
from suspension_ocp.testing import assert_margins


@pytest.fixture(scope="module")
def sys():
    return quarter_car(VehicleParams.paper()).linearize()


def _lqr_state(sys, q):
    """LQR with Q = diag(q) >= 0, R = 1, N = 0 (scipy)."""
    P = sla.solve_continuous_are(sys.A, sys.B, np.diag(q), np.eye(1))
    return sys.B.T @ P


def _lagged(K, tau):
    """Controller u = -K x through a second-order actuator lag 1/(tau s + 1)^2."""
    a = 1.0 / tau
    Ac = np.array([[-a, a], [0.0, -a]])
    Bc = np.vstack([np.zeros((1, 4)), -K * a])
    return Ac, Bc, np.array([[1.0, 0.0]]), np.zeros((1, 4))


def _control_loop(sys, ctrl):
    """L = -C(s) G(s) with python-control; the plant's states are its outputs 1, 2, 5, 4."""
    G = control.ss(sys.A, sys.B, np.eye(4), 0)
    return -(control.ss(*ctrl) * G)


STRONG = [1e14, 1e13, 1e12, 1e10]  # crosses |L| = 1 twice (0.64 and 349 rad/s)
WEAK = [1e10, 1e9, 1e6, 1e4]  # |L| < 1 everywhere


@pytest.mark.parametrize("q", [STRONG, WEAK, [1e12, 1e12, 1e10, 1e8]])
def test_lqr_classic_guarantees(sys, q):
    # Q >= 0, N = 0: |1 + L(jw)| >= 1 (Kalman), hence PM >= 60 deg, GM in [-6 dB, inf)
    K = _lqr_state(sys, q)
    m = mg.loop_margins(sys, K)
    assert m.closed_loop_stable
    assert m.phase_margin_deg >= 60.0 - 1e-9
    assert m.gain_margin_upper_db == math.inf
    assert m.gain_margin_lower_db <= 20 * math.log10(0.5) + 1e-9
    # independent check of the return difference with python-control's response
    w = np.logspace(-2, 5, 5000)
    L = control.ss(sys.A, sys.B, K, 0)(1j * w).ravel()
    assert np.min(np.abs(1 + L)) >= 1 - 1e-9
    assert m.sensitivity_peak <= 1 + 1e-9  # sup |S| = 1 (at w -> inf)


@pytest.mark.parametrize("tau", [2e-3, 5e-3])
def test_margins_agree_with_python_control(sys, tau):
    K = _lqr_state(sys, STRONG)
    ctrl = _lagged(K, tau)
    m = mg.loop_margins(sys, ctrl, measurements=list(sys.state_names))
    gm, pm, sm, wpc, wgc, wms = control.stability_margins(_control_loop(sys, ctrl),
                                                          returnall=True)
    # python-control's 'poly' method works on a transfer function whose coefficients
    # span ~30 decades; it agrees with the state-space sweep to ~1e-9; 1e-6 is safe
    rtol = 1e-6
    above, below = gm[gm > 1], gm[gm < 1]
    if above.size:
        assert m.gain_margin_upper_db == pytest.approx(20 * np.log10(above.min()), rel=rtol)
    else:
        assert m.gain_margin_upper_db == math.inf
    if below.size:
        assert m.gain_margin_lower_db == pytest.approx(20 * np.log10(below.max()), rel=rtol)
    i = np.argmin(np.abs(pm))
    expected_pm = abs(pm[i]) if m.closed_loop_stable else pm[i]
    assert m.phase_margin_deg == pytest.approx(expected_pm, rel=rtol)
    assert m.gain_crossover_frequency == pytest.approx(wgc[i], rel=rtol)
    assert m.sensitivity_peak == pytest.approx(1 / sm.min(), rel=rtol)
    # closed-loop stability agrees with python-control's feedback poles
    cl = control.feedback(_control_loop(sys, ctrl), 1)
    assert m.closed_loop_stable == bool(np.all(cl.poles().real < 0))
    assert m.closed_loop_stable == (tau == 2e-3)


def test_disk_margin_agrees_with_python_control(sys):
    K = _lqr_state(sys, STRONG)
    ctrl = _lagged(K, 2e-3)
    m = mg.loop_margins(sys, ctrl, measurements=list(sys.state_names))
    # dense grid, finer near the peak; control.disk_margins takes the grid minimum
    w = np.unique(np.concatenate([np.logspace(-2, 5, 20000),
                                  np.linspace(0.8, 1.25, 20001) * m.disk_frequency]))
    dm, dgm, dpm = control.disk_margins(_control_loop(sys, ctrl), w, skew=0.0)
    # the refined peak can only be higher than the grid's, hence alpha lower; the
    # grid spacing near the peak (2e-5 relative) bounds the gap to ~1e-9
    assert m.disk_margin <= dm * (1 + 1e-12)
    assert m.disk_margin == pytest.approx(dm, rel=1e-6)
    assert m.disk_gain_margin_db == pytest.approx(dgm, rel=1e-5)
    assert m.disk_phase_margin_deg == pytest.approx(dpm, rel=1e-5)
    # disk margins never exceed the classical ones
    assert m.disk_gain_margin_db <= m.gain_margin_upper_db
    assert m.disk_phase_margin_deg <= m.phase_margin_deg + 1e-9


@pytest.mark.parametrize("case", ["lqr", "lagged"])
def test_delay_margin_brackets_the_pade_instability(sys, case):
    K = _lqr_state(sys, STRONG)
    if case == "lqr":
        m = mg.loop_margins(sys, K)
        L = control.ss(sys.A, sys.B, K, 0)
    else:
        ctrl = _lagged(K, 2e-3)
        m = mg.loop_margins(sys, ctrl, measurements=list(sys.state_names))
        L = _control_loop(sys, ctrl)
    tau = 1e-3 * m.delay_margin_ms
    assert 0 < tau < 0.1

    def stable_with_delay(d):
        # order-10 Pade: phase error far below 1e-3 rad for w d < 3 rad
        delay = control.ss(control.tf(*control.pade(d, 10)))
        cl = control.feedback(L * delay, 1)
        return bool(np.all(cl.poles().real < 0))

    assert stable_with_delay(0.97 * tau)
    assert not stable_with_delay(1.03 * tau)


def test_discrete_static_gain_agrees_with_python_control(sys):
    K = _lqr_state(sys, STRONG)
    T = 2e-3
    m = mg.loop_margins(sys, K, period=T)
    Ld = control.c2d(control.ss(sys.A, sys.B, K, 0), T, "zoh")
    _, pm, _, _, wgc, _ = control.stability_margins(Ld, returnall=True, method="poly")
    i = np.argmin(np.abs(pm))
    assert m.phase_margin_deg == pytest.approx(abs(pm[i]), rel=1e-6)
    assert m.gain_crossover_frequency == pytest.approx(wgc[i], rel=1e-6)
    # at the Nyquist frequency (z = -1) L is real; python-control's poly method
    # does not list that crossing, so compare with its response there
    l_nyq = complex(Ld(-1.0))
    assert l_nyq.real < 0
    assert m.gain_margin_upper_db == pytest.approx(20 * math.log10(-1 / l_nyq.real), rel=1e-9)
    # sampling costs phase: the margins shrink compared with the continuous loop
    mc = mg.loop_margins(sys, K)
    assert m.phase_margin_deg < mc.phase_margin_deg
    assert m.delay_margin_ms < mc.delay_margin_ms


def test_casadi_controller_matches_static_gain(sys):
    K = _lqr_state(sys, STRONG)
    plant = quarter_car(VehicleParams.paper())
    y = ca.SX.sym("y", len(plant.output_names))
    states = ca.vertcat(*[y[plant.output_index(n)] for n in plant.state_names])
    ctrl = make_controller("lqr", xc=ca.SX(0, 1), y=y, r=ca.SX(0, 1), xc_next=ca.SX(0, 1),
                           u=-ca.mtimes(ca.DM(K), states), period=1e-3,
                           measurement_names=plant.output_names,
                           command_names=("actuator_force [N]",))
    a = mg.loop_margins(sys, ctrl.linearize())
    b = mg.loop_margins(sys, K, period=1e-3)
    assert a.period == 1e-3
    for f in ("gain_margin_upper_db", "phase_margin_deg", "delay_margin_ms", "disk_margin",
              "sensitivity_peak"):
        assert getattr(a, f) == pytest.approx(getattr(b, f), rel=1e-9), f


def test_discrete_feedthrough_uses_previous_command(sys):
    # a controller reading the body acceleration (which has feedthrough D u): the
    # simulator measures y_k = C x_k + D u_{k-1}; build that closed loop by hand
    T, k_a = 1e-3, 2000.0
    ia = sys.output_index("body_accel")
    ctrl = ([[0.0]], np.zeros((1, 1)), [[0.0]], [[-k_a]])
    m = mg.loop_margins(sys, ctrl, period=T, measurements=["body_accel"])
    sysd = control.c2d(control.ss(sys.A, sys.B, np.eye(4), 0), T, "zoh")
    Ad, Bd = np.asarray(sysd.A), np.asarray(sysd.B)
    Ca, Da = sys.C[ia][None, :], sys.D[ia][None, :]
    # state [x_k; u_{k-1}]: u_k = -k_a (C x_k + D u_{k-1})
    Acl = np.block([[Ad - Bd @ (k_a * Ca), -Bd @ (k_a * Da)], [-k_a * Ca, -k_a * Da]])
    # the controller's (empty-dynamics) state adds one pole at z = 0
    expected = np.sort_complex(np.append(np.linalg.eigvals(Acl), 0.0))
    np.testing.assert_allclose(np.sort_complex(m.closed_loop_poles), expected, atol=1e-9)


def test_margin_check_names_each_violation(sys):
    m = mg.loop_margins(sys, _lqr_state(sys, STRONG))
    req = dict(min_gain_margin_db=6.0, min_phase_margin_deg=45.0, min_delay_margin_ms=1.0,
               max_sensitivity_peak=2.0)
    assert mg.margin_check(m, **req) == []
    bad = dataclasses.replace(m, gain_margin_upper_db=3.0, gain_margin_lower_db=-2.5,
                              phase_margin_deg=30.0, delay_margin_ms=0.2, sensitivity_peak=2.6)
    msgs = mg.margin_check(bad, **req)
    assert len(msgs) == 5
    expect = [("upper gain margin", "3 dB", "6 dB"), ("lower gain margin", "-2.5 dB", "-6 dB"),
              ("phase margin", "30 deg", "45 deg"), ("delay margin", "0.2 ms", "1 ms"),
              ("sensitivity peak", "2.6", "2")]
    for msg, (name, value, bound) in zip(msgs, expect, strict=True):
        assert name in msg and value in msg and bound in msg, msg
    unstable = dataclasses.replace(m, closed_loop_stable=False)
    assert "unstable" in mg.margin_check(unstable, **req)[0]


def test_assert_margins(sys):
    good = mg.loop_margins(sys, _lqr_state(sys, STRONG))
    assert_margins(good, min_delay_margin_ms=1.0)
    assert_margins((sys, _lqr_state(sys, STRONG)), min_delay_margin_ms=1.0)
    lagged = mg.loop_margins(sys, _lagged(_lqr_state(sys, STRONG), 2e-3),
                             measurements=list(sys.state_names))
    with pytest.raises(AssertionError) as info:
        assert_margins(lagged)
    text = str(info.value)
    assert "phase margin 28.4 deg" in text and "45 deg" in text
    assert "delay margin" in text and "5 ms" in text


def test_robust_margins_over_payload_and_speed(sys):
    K = _lqr_state(sys, STRONG)

    def build(vehicle, speed):
        return quarter_car(vehicle).linearize(), K

    factors, speeds = (0.7, 1.0, 1.3), (5 / 3.6, 10.0)
    table = mg.robust_margins(build, sprung_mass_factors=factors, speeds=speeds)
    assert len(table.rows) == 6
    nominal = [r for r in table.rows if r.sprung_mass_factor == 1.0]
    direct = mg.loop_margins(sys, K)
    assert nominal[0].margins.phase_margin_deg == pytest.approx(direct.phase_margin_deg,
                                                                rel=1e-12)
    assert nominal[0].sprung_mass == 5580.0
    # the linear quarter car does not depend on speed: rows of equal mass agree
    for f in factors:
        pm = [r.margins.phase_margin_deg for r in table.rows if r.sprung_mass_factor == f]
        assert pm[0] == pytest.approx(pm[1], rel=1e-12)
    worst = table.worst()
    assert worst["phase_margin_deg"] == min(r.margins.phase_margin_deg for r in table.rows)
    with pytest.raises(AssertionError, match="sprung mass"):
        assert_margins(table, min_delay_margin_ms=100.0)


def test_bad_controllers_are_rejected(sys):
    with pytest.raises(ControllerError, match="shape"):
        mg.loop_margins(sys, np.ones((1, 3)))
    with pytest.raises(ControllerError, match="period"):
        mg.loop_margins(sys, np.ones((1, 4)), period=-1.0)
    with pytest.raises(ControllerError, match="measurements"):
        mg.loop_margins(sys, ([[0.0]], [[1.0, 1.0]], [[1.0]], [[0.0, 0.0]]))
    ok = LinearSystem(A=np.zeros((0, 0)), B=np.zeros((0, 1)), E=np.zeros((0, 0)),
                      C=np.zeros((1, 0)), D=[[-1e4]], F=np.zeros((1, 0)), state_names=(),
                      input_names=("body_velocity",), disturbance_names=(),
                      output_names=("force",))
    # a skyhook damper as a LinearSystem: u = -c dz_s is a passive-like loop
    m = mg.loop_margins(sys, ok)
    assert m.closed_loop_stable
