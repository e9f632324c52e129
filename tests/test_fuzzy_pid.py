"""Tests of the fuzzy PID (39)-(41) (suspension_ocp.control.fuzzy_pid).

Oracles: a numpy implementation of the discrete PID law written here from the
module's stated equations (also for what the state and aux signals mean), the
SI units of the labels (each gain times its signal is a force), closed-form
centroids of the rule consequents of Tables 1-3 at set centres, the invariants
of saturation and conditional integration, and a 1-DOF mass integrated exactly
(zero-order hold) in the test.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest
import scipy.linalg
from _si_units import dimension, times

from suspension_ocp.control.fuzzy_pid import (
    FuzzyPIDGains,
    fuzzy_pid,
    fuzzy_pid_step,
)
from suspension_ocp.exceptions import ControllerError, ParameterError
from suspension_ocp.models.plant import Plant
from suspension_ocp.models.quarter_car import quarter_car

H = 0.12  # output grid spacing of the default 101-point centroid (43)
# at set centres one rule fires: interior consequent centroid = set centre up
# to O(h^2) (0.057 h^2 measured in test_fuzzy), bound 0.1 h^2 universe units
CENTRE_TOL = 0.1 * H**2


def _numpy_pid(gains: FuzzyPIDGains, period: float, errors: np.ndarray):
    """The discrete law with fixed gains K0, independent of CasADi."""
    kp, ki, kd = gains.proportional_gain, gains.integral_gain, gains.derivative_gain
    tf, f_max = gains.derivative_filter_time, gains.force_limit
    integral = e_prev = d = 0.0
    forces, states = [], []
    for e in errors:
        d = (tf * d + e - e_prev) / (tf + period)
        cand = integral + period * e
        v = kp * e + ki * cand + kd * d
        if not (abs(v) > f_max and e * v > 0):
            integral = cand
        v = kp * e + ki * integral + kd * d
        forces.append(min(max(v, -f_max), f_max))
        e_prev = e
        states.append((integral, e_prev, d))
    return np.array(forces), np.array(states)


def _run(step: ca.Function, errors: np.ndarray):
    x = np.zeros(3)
    forces, states, gains = [], [], []
    for e in errors:
        x, f, k = step(x, e)
        x = np.array(x).ravel()
        forces.append(float(f))
        states.append(x)
        gains.append(np.array(k).ravel())
    return np.array(forces), np.array(states), np.array(gains)


def _no_fuzzy(gains: FuzzyPIDGains) -> FuzzyPIDGains:
    return dataclasses.replace(
        gains, proportional_correction=0.0, integral_correction=0.0, derivative_correction=0.0
    )


@pytest.mark.parametrize("filter_time", [0.0, 5e-3])
def test_q_zero_is_plain_discrete_pid(filter_time):
    gains = dataclasses.replace(_no_fuzzy(FuzzyPIDGains.default()),
                                derivative_filter_time=filter_time)
    period = 1e-3
    rng = np.random.default_rng(21)
    t = np.arange(600) * period
    # a smooth part plus noise, large enough (up to ~25 mm) to saturate at times
    errors = 0.02 * np.sin(2 * np.pi * 3 * t) + 0.005 * rng.standard_normal(t.size)
    f_ref, x_ref = _numpy_pid(gains, period, errors)
    f, x, k = _run(fuzzy_pid_step(gains, period=period), errors)
    assert np.any(np.abs(f_ref) == gains.force_limit)  # the sequence exercises saturation
    # same arithmetic in a different order: relative rounding ~1e-15 of forces ~1e5 N
    np.testing.assert_allclose(f, f_ref, rtol=1e-10, atol=1e-6)
    np.testing.assert_allclose(x, x_ref, rtol=1e-10, atol=1e-12)
    np.testing.assert_array_equal(k, np.tile([gains.proportional_gain, gains.integral_gain,
                                              gains.derivative_gain], (t.size, 1)))


def test_gains_follow_equation_41_at_set_centres():
    g = FuzzyPIDGains.default()
    step = fuzzy_pid_step(g, period=1e-3)
    # e_prev = e and d_prev = 0 give d = 0, so ec_q = 0 (ZE); e_q = k_e e
    for e_q, want in [
        # (e = ZE, ec = ZE): Table 1 ZE, Table 2 ZE, Table 3 NS (centroid -2)
        (0.0, (0.0, 0.0, -2.0)),
        # (e = PM, ec = ZE): Table 1 NM (-4), Table 2 PM (+4), Table 3 PS (+2)
        (4.0, (-4.0, 4.0, 2.0)),
    ]:
        e = e_q / g.error_quantization
        _, _, k = step([0.0, e, 0.0], e)
        k = np.array(k).ravel()
        k0 = np.array([g.proportional_gain, g.integral_gain, g.derivative_gain])
        q = np.array([g.proportional_correction, g.integral_correction,
                      g.derivative_correction])
        np.testing.assert_allclose(k, k0 + q * np.array(want), rtol=0, atol=q.max() * CENTRE_TOL)


def test_anti_windup_bounds_integral():
    g = FuzzyPIDGains.default()
    period = 1e-3
    step = fuzzy_pid_step(g, period=period)
    ki_min = g.integral_gain - 6 * g.integral_correction
    # 10 mm held for 2 s: Kp e ~ 2e4 N < F_max, the integral alone would reach 0.02 m s
    # (Ki I ~ 2e5 N, far beyond the limit)
    errors = np.full(2000, 0.01)
    f, x, _ = _run(step, errors)
    integral = x[:, 0]
    assert errors.sum() * period == pytest.approx(0.02)
    # integration only happens while Kp e + Ki I <= F_max, so Ki I <= F_max
    assert integral.max() <= g.force_limit / ki_min
    # clamping stops integrating one step before the limit: the force ends
    # within one integral increment Ki_max T e of F_max
    ki_max = g.integral_gain + 6 * g.integral_correction
    assert g.force_limit - ki_max * period * 0.01 <= f[-1] <= g.force_limit
    # a huge error saturates from the first sample: the integral never moves
    _, x_big, _ = _run(step, np.full(200, 1.0))
    np.testing.assert_array_equal(x_big[:, 0], 0.0)
    # and it recovers: integral shrinks as soon as the error reverses
    f_back, x_back, _ = _run(step, np.concatenate([errors, np.full(50, -0.001)]))
    assert x_back[-1, 0] < x_back[len(errors) - 1, 0]
    assert f_back[-1] < g.force_limit


def test_saturation_respects_force_limit_and_flag():
    plant = quarter_car()
    g = FuzzyPIDGains.default()
    c = fuzzy_pid(plant, g, period=1e-3)
    rng = np.random.default_rng(22)
    xc = c.x0
    iz = plant.output_index("body_displacement")
    forces, flags = [], []
    for r in rng.uniform(-0.2, 0.2, 300):  # errors up to 20x the quantisation range
        y = np.zeros(len(plant.output_names))
        y[iz] = rng.uniform(-0.01, 0.01)
        xc, u, aux = c(xc, y, [r])
        forces.append(u[0])
        flags.append(aux[3])
    forces, flags = np.array(forces), np.array(flags)
    assert np.all(np.abs(forces) <= g.force_limit)
    assert set(np.unique(flags)) == {0.0, 1.0}
    np.testing.assert_array_equal(flags == 1.0, np.abs(forces) == g.force_limit)


def test_controller_state_and_aux_mean_what_their_labels_say():
    # The labels promise: state = (integral of e [m s], previous e [m], filtered
    # de/dt [m/s]); aux = (Kp, Ki, Kd in use, saturation flag). With q = 0 the
    # numpy law written above gives all of them independently.
    plant = quarter_car()
    gains = _no_fuzzy(FuzzyPIDGains.default())
    period = 2e-3
    c = fuzzy_pid(plant, gains, period=period)
    iz = plant.output_index("body_displacement")
    rng = np.random.default_rng(23)
    setpoint = 0.003
    z = 0.02 * np.sin(2 * np.pi * 2 * np.arange(300) * period) + 2e-3 * rng.standard_normal(300)
    f_ref, x_ref = _numpy_pid(gains, period, setpoint - z)
    assert np.any(np.abs(f_ref) == gains.force_limit)  # both branches of the clip
    assert np.any(np.abs(f_ref) < gains.force_limit)
    xc = c.x0
    for k, zk in enumerate(z):
        y = rng.standard_normal(len(plant.output_names))  # other outputs: ignored
        y[iz] = zk
        xc, u, aux = c(xc, y, [setpoint])
        # same arithmetic in another order: rounding ~1e-15 relative
        np.testing.assert_allclose(np.ravel(xc), x_ref[k], rtol=1e-10, atol=1e-12)
        assert float(u[0]) == pytest.approx(f_ref[k], rel=1e-10, abs=1e-6)
        aux = np.ravel(aux)
        np.testing.assert_array_equal(
            aux[:3], [gains.proportional_gain, gains.integral_gain, gains.derivative_gain])
        assert aux[3] == float(abs(f_ref[k]) == gains.force_limit)
    # the units in the labels balance (40): each gain times its signal is a force
    units = [label.split("[")[1].rstrip("]") for label in c.state_names]
    for gain, signal in zip(c.aux_names[:3], (units[1], units[0], units[2])):
        g_unit = dimension(gain.split("[")[1].rstrip("]"))
        assert times(g_unit, dimension(signal)) == dimension("N"), (gain, signal)


def test_controller_interface_names_periods_and_sign():
    plant = quarter_car()
    c = fuzzy_pid(plant, FuzzyPIDGains.default(), period=2e-3)
    assert c.measurement_names == plant.output_names
    # on the ideal-force car the command is the plant's force input
    assert c.command_names == plant.input_names == ("actuator_force [N]",)
    assert c.reference_names == ("body_displacement_setpoint [m]",)
    assert c.period == 2e-3
    np.testing.assert_array_equal(c.x0, np.zeros(3))
    assert [c.step.size1_in(i) for i in range(3)] == [3, len(plant.output_names), 1]
    assert [c.step.size1_out(i) for i in range(3)] == [3, 1, 4]
    # sign: body below the setpoint (e > 0) -> upward (positive) force
    y = np.zeros(len(plant.output_names))
    y[plant.output_index("body_displacement")] = -1e-4
    _, u, _ = c(c.x0, y, [0.0])
    assert u[0] > 0


def test_controller_rejects_bad_measured_and_gains():
    plant = quarter_car()
    with pytest.raises(ControllerError, match="displacement output in m"):
        fuzzy_pid(plant, period=1e-3, measured="body_accel")
    with pytest.raises(ValueError, match="unknown output"):
        fuzzy_pid(plant, period=1e-3, measured="height")
    with pytest.raises(ControllerError, match="period"):
        fuzzy_pid_step(FuzzyPIDGains.default(), period=0.0)
    with pytest.raises(ParameterError, match="proportional_correction must be <="):
        dataclasses.replace(FuzzyPIDGains.default(), proportional_correction=1e6)
    with pytest.raises(ParameterError, match="force_limit must be > 0"):
        dataclasses.replace(FuzzyPIDGains.default(), force_limit=-1.0)


def _mass_plant(mass: float) -> Plant:
    """1-DOF body: m ddz = F - F_load, with F_load = w[0] (N) as the disturbance."""
    x = ca.SX.sym("x", 2)
    u = ca.SX.sym("u", 1)
    w = ca.SX.sym("w", 2)
    xdot = ca.vertcat(x[1], (u[0] - w[0]) / mass)
    y = ca.vertcat(x[0], x[1])
    return Plant(
        name="mass",
        dynamics=ca.Function("dynamics", [x, u, w], [xdot]),
        outputs=ca.Function("outputs", [x, u, w], [y]),
        state_names=("body_displacement [m]", "body_velocity [m/s]"),
        input_names=("actuator_force [N]",),
        output_names=("body_displacement [m]", "body_velocity [m/s]"),
        x_eq=np.zeros(2),
        u_eq=np.zeros(1),
        params={},
    )


def test_closed_loop_on_a_mass_reaches_setpoint_with_load():
    mass, load, setpoint, period = 5580.0, 2.0e4, 0.005, 2e-3
    plant = _mass_plant(mass)
    c = fuzzy_pid(plant, FuzzyPIDGains.default(), period=period)
    # exact zero-order-hold discretisation of m ddz = F - F_load
    a = np.array([[0.0, 1.0], [0.0, 0.0]])
    b = np.array([[0.0, 0.0], [1.0 / mass, -1.0 / mass]])
    m = scipy.linalg.expm(np.block([[a, b], [np.zeros((2, 4))]]) * period)
    ad, bd = m[:2, :2], m[:2, 2:]
    x = np.zeros(2)
    xc = c.x0
    z, forces = [], []
    for _ in range(int(6.0 / period)):
        xc, u, _ = c(xc, x, [setpoint])  # y = [z, dz]
        x = ad @ x + bd @ np.array([u[0], load])
        z.append(x[0])
        forces.append(u[0])
    z, forces = np.array(z), np.array(forces)
    # a PD alone would settle at e = F_load / Kp = 1e-2 m; with integral action
    # the error vanishes: the slowest roots of m s^3 + Kd s^2 + Kp s + Ki (gains
    # at e = ec = 0, Kd = Kd0 - 2 q_d) are -5.5 +/- 6.1j 1/s, a decay of e^-27
    # over the last 5 s; bound 1e-7 m (2e-5 of the setpoint)
    assert abs(z[-1] - setpoint) < 1e-7
    # at rest the actuator carries the load, through the integral alone
    assert forces[-1] == pytest.approx(load, rel=1e-6)
    assert xc[0] * FuzzyPIDGains.default().integral_gain == pytest.approx(load, rel=1e-3)
