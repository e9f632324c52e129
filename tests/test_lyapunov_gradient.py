"""Stationary RMS and return difference of a parametric loop, and their CasADi gradients.

References from outside the code under test: scipy's discrete Lyapunov solver,
:func:`~suspension_ocp.synthesis.covariance.controller_rms` (scipy, the
package's closed loop of the built controller's linearisation),
:func:`~suspension_ocp.synthesis.margins.loop_margins` (4000-point sweep of
the built controller's loop), central finite differences, and the geometry of
the disk ``|1 + L| >= 1 / M_s``.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
import scipy.linalg as sla
from fpl_reference import PERIOD, ROAD, FPLSetup

from suspension_ocp.exceptions import SynthesisError
from suspension_ocp.synthesis.covariance import QUANTITIES, controller_rms
from suspension_ocp.synthesis.loop_plants import with_actuator_lag
from suspension_ocp.synthesis.lyapunov_gradient import (
    discrete_lyapunov,
    disk_margins_of_peak,
    parametric_loop,
    road_shaped_plant,
    sensitivity_peak_for,
    tune_parameters,
)
from suspension_ocp.synthesis.margins import loop_margins


@pytest.fixture(scope="module")
def setup():
    return FPLSetup()


@pytest.fixture(scope="module", params=["ideal", "lag"])
def plant(request, setup):
    return setup.car if request.param == "ideal" else with_actuator_lag(setup.car, 1 / 296.0)


@pytest.fixture(scope="module")
def loop(setup, plant):
    return parametric_loop(road_shaped_plant(plant, **ROAD), setup.family, period=PERIOD,
                           theta0=setup.theta0)


def test_discrete_lyapunov_matches_scipy():
    rng = np.random.default_rng(7)
    A = rng.normal(size=(6, 6))
    A *= 0.95 / np.max(np.abs(np.linalg.eigvals(A)))
    B = rng.normal(size=(6, 2))
    P = np.array(discrete_lyapunov(ca.DM(A), ca.DM(B @ B.T)))
    ref = sla.solve_discrete_lyapunov(A, B @ B.T)
    np.testing.assert_allclose(P, ref, rtol=1e-9, atol=1e-12 * np.max(np.abs(ref)))


def test_rms_agrees_with_the_scipy_lyapunov_of_the_built_controller(setup, plant, loop):
    """Independent path: the Controller's CasADi linearisation, discrete_closed_loop, scipy."""
    theta = setup.theta0 * np.array([0.5, 2.0, 1.5, 3.0, 0.7, 1.3, 0.8])
    for th in (setup.theta0, theta):
        ref = controller_rms(plant, setup.controller(th).linearize(), **ROAD)
        got = loop.rms(th)
        for q in QUANTITIES:
            assert got[q] == pytest.approx(ref[q], rel=1e-8), q


def test_gradient_matches_central_differences(setup, loop):
    """CasADi's derivative of the RMS and of |1 + L|^2 against central differences.

    In x = log(theta / theta0), step h = 1e-3: the truncation error is O(h^2)
    ~ 1e-6 of the gradient; the RMS from the 256-unknown Lyapunov solve carries
    a rounding error ~ 1e-10 of its value, ~ 1e-7 of the gradient after the
    division by h (measured: the error grows as h shrinks below 1e-3).
    Tolerance 1e-6 of the row's largest entry.
    """
    x = ca.MX.sym("x", 7)
    rms, rd, _, _ = loop.evaluate(ca.DM(setup.theta0) * ca.exp(x))
    k = int(np.argmin(np.array(loop.evaluate(setup.theta0)[1]).ravel()))  # the |S| peak
    outs = ca.vertcat(rms, rd[k])
    f = ca.Function("f", [x], [outs, ca.jacobian(outs, x)])
    x0 = np.array([0.1, -0.2, 0.3, 0.05, -0.1, 0.2, -0.15])
    _, J = (np.array(m) for m in f(x0))
    h = 1e-3
    fd = np.empty_like(J)
    for i in range(7):
        e = np.zeros(7)
        e[i] = h
        fd[:, i] = (np.array(f(x0 + e)[0]) - np.array(f(x0 - e)[0])).ravel() / (2 * h)
    for row in range(J.shape[0]):
        scale = np.max(np.abs(fd[row]))
        assert scale > 0
        np.testing.assert_allclose(J[row], fd[row], rtol=0, atol=1e-6 * scale)


def test_grid_sensitivity_peak_is_the_loop_margins_peak(setup, plant, loop):
    """On a 300-point grid the peak is within 2 % of the 4000-point sweep, never above it."""
    ref = loop_margins(plant, setup.controller(setup.theta0).linearize()).sensitivity_peak
    got = loop.sensitivity_peak(setup.theta0)
    assert got <= ref * (1 + 1e-6)
    assert got >= 0.98 * ref


def test_disk_margins_of_the_sensitivity_peak_by_geometry():
    """The nearest real point and unit-circle point at distance 1 / M_s from -1."""
    for ms in (1.2, 2.0, 3.0):
        gm, pm = disk_margins_of_peak(ms)
        # real axis: L = -(1 - 1 / M_s), so the gain may grow by 1 / (1 - 1 / M_s)
        assert 10 ** (gm / 20) * (1 - 1 / ms) == pytest.approx(1.0, rel=1e-12)
        phi = np.linspace(0, np.pi, 2_000_001)
        outside = np.abs(1 + np.exp(1j * (np.pi + phi))) >= 1 / ms
        assert math.degrees(phi[np.argmax(outside)]) == pytest.approx(pm, abs=1e-3)
    assert disk_margins_of_peak(2.0)[0] == pytest.approx(6.0206, abs=1e-4)


def test_guard_flags_an_unstable_loop(setup, loop):
    """A derivative gain 1000 times the rule's destabilises the loop at 1 ms."""
    assert float(loop.evaluate(setup.theta0)[3]) == 0.0
    assert loop.spectral_radius(setup.theta0) < 1.0
    theta = setup.theta0.copy()
    theta[5] *= 1000.0
    _, _, A_cl, guard = loop.evaluate(theta)
    assert np.max(np.abs(np.linalg.eigvals(np.array(A_cl)))) >= 1.0
    assert math.isnan(float(guard))
    with pytest.raises(SynthesisError, match="unstable"):
        loop.rms(theta)


@pytest.mark.slow  # about 12 s of IPOPT
def test_tuning_lowers_the_objective_within_its_constraints(setup):
    plant = with_actuator_lag(setup.car, 1 / 296.0)
    grid = np.geomspace(1.0, 3000.0, 40)
    loop = parametric_loop(road_shaped_plant(plant, **ROAD), setup.family, period=PERIOD,
                           theta0=setup.theta0, frequencies=grid)
    start = loop.rms(setup.theta0)
    bounds = {"suspension_deflection": 1.2 * start["suspension_deflection"],
              "actuator_force": start["actuator_force"]}
    res = tune_parameters(loop, theta0=setup.theta0, lower=setup.theta0 / 10,
                          upper=setup.theta0 * 10, objective="body_accel", bounds=bounds,
                          max_sensitivity=1.5)
    assert res.success, res.status
    assert res.objective_value < res.objective_value0
    # checked on the built controller, independently of the tuner's own figures
    ctrl = setup.controller(res.theta).linearize()
    ref = controller_rms(plant, ctrl, **ROAD)
    assert ref["body_accel"] < start["body_accel"]
    for q, b in bounds.items():
        assert ref[q] <= b * (1 + 1e-6), q
    grid_peak = max(1 / abs(1 + v) for v in _loop_response(plant, ctrl, grid))
    assert grid_peak <= 1.5 * (1 + 1e-6)


def _loop_response(plant, ctrl, w):
    from suspension_ocp.synthesis.closed_loop import loop_transfer

    L = loop_transfer(plant, ctrl)
    n = L.A.shape[0]
    z = np.exp(1j * w * L.period)
    return [complex((L.C @ np.linalg.solve(zk * np.eye(n) - L.A, L.B) + L.D)[0, 0]) for zk in z]


@pytest.mark.parametrize("kwargs, match", [
    (dict(theta0=np.ones(3)), "theta0, lower and upper"),
    (dict(lower=None), "lower <= theta0"),
    (dict(objective="comfort"), "objective must be one of"),
    (dict(bounds={"travel": 1.0}), "unknown quantity"),
    (dict(max_sensitivity=0.9), "max_sensitivity must be > 1"),
])
def test_bad_tuning_input_is_refused(setup, loop, kwargs, match):
    args = dict(theta0=setup.theta0, lower=setup.theta0 / 2, upper=setup.theta0 * 2)
    args.update(kwargs)
    if args["lower"] is None:
        args["lower"] = setup.theta0 * 1.5
    if args["theta0"].size != 7:
        args["lower"], args["upper"] = np.ones(3) / 2, np.ones(3) * 2
    with pytest.raises(SynthesisError, match=match):
        tune_parameters(loop, **args)


def test_the_sensitivity_bound_of_a_margin_floor_is_the_largest_disk_meeting_it():
    ms = sensitivity_peak_for(6.0, 45.0)
    gm, pm = disk_margins_of_peak(ms)
    assert pm == pytest.approx(45.0, rel=1e-12)  # the phase margin decides
    assert gm >= 6.0
    assert ms == pytest.approx(1.0 / (2.0 * math.sin(math.radians(22.5))), rel=1e-12)
    gm, pm = disk_margins_of_peak(sensitivity_peak_for(6.0, 10.0))
    assert gm == pytest.approx(6.0, rel=1e-12) and pm >= 10.0  # the gain margin decides
    assert sensitivity_peak_for(0.0, 0.0) == math.inf
    assert disk_margins_of_peak(math.inf) == (0.0, 0.0)
