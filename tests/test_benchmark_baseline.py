"""The scipy baseline of ``benchmarks/simulation.py`` computes the closed loop ``simulate`` does.

Oracles: the exact solution of the linear quarter car (matrix exponential of
the system augmented with the piecewise-linear road, scipy.linalg.expm), RK4
truncation-error bounds from the plant's eigenvalues, and, for the numpy
fuzzy-PID of the scikit-fuzzy baseline, the compiled FPL step itself (the
numpy law must reproduce it exactly when it is given the same gains).
No wall-clock assertions: the benchmark prints figures, it does not pass/fail.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import os
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from suspension_ocp.control.base import cascade
from suspension_ocp.control.passive import ideal_force, passive
from suspension_ocp.control.state_feedback import state_feedback
from suspension_ocp.road import bump_road
from suspension_ocp.sim.simulate import simulate

DT = 1e-3  # plant step = controller period on the ideal-force quarter car (s)
DURATION = 2.0  # s
RTOL = 1e-8  # solve_ivp rtol used by the baseline (its default)
_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _load_benchmark():
    path = Path(__file__).resolve().parents[1] / "benchmarks" / "simulation.py"
    spec = importlib.util.spec_from_file_location("benchmark_simulation", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses resolve annotations through sys.modules
    # the script pins thread variables for itself; keep the test session's environment
    saved = {k: os.environ.get(k) for k in _THREAD_VARS}
    try:
        spec.loader.exec_module(module)
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return module


bench = _load_benchmark()


@pytest.fixture(scope="module")
def bump():
    # the paper's bump (10): 0.11 m, 0.6 m long at 10 m/s (0.06 s), met at 0.5 s
    return bump_road(onset=0.5, duration=DURATION, dt=DT)


def _rk4_bound(plant) -> float:
    """A-priori relative bound on RK4's global error over the run.

    On a mode ``lambda`` one RK4 step multiplies by ``R(lambda h)`` instead of
    ``exp(lambda h)``; the road is linear over each step, so the forced
    response has the same local error order. Summing the local error over all
    ``N`` steps without any credit for damping bounds the global relative
    error by ``N max |R(lambda h) - exp(lambda h)| / |exp(lambda h)|``.
    With the wheel-hop mode |lambda| h = 0.133 this is about 7e-4.
    """
    z = np.linalg.eigvals(plant.linearize().A) * DT
    r = 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24
    n_steps = round(DURATION / DT)
    return float(n_steps * np.max(np.abs(r - np.exp(z)) / np.abs(np.exp(z))))


def _exact_passive(plant, road) -> np.ndarray:
    """Exact states of the passive quarter car at t_k: expm of [x; z_r; dz_r] per step."""
    lin = plant.linearize()
    n = lin.A.shape[0]
    M = np.zeros((n + 2, n + 2))
    M[:n, :n] = lin.A
    M[:n, n:] = lin.E  # w = [z_r, dz_r]
    M[n, n + 1] = 1.0  # dz_r/dt = slope, constant over a step
    phi = scipy.linalg.expm(M * DT)
    n_steps = round(DURATION / DT)
    z, slope = bench.road_segments(road, DT, n_steps)
    x = np.zeros(n)
    out = np.empty((n_steps, n))
    for k in range(n_steps):
        out[k] = x
        x = (phi @ np.concatenate([x, [z[k], slope[k]]]))[:n]
    return out


def _baseline(plant, controller, road, law):
    rhs, outputs = bench.linear_plant_functions(plant)
    return bench.scipy_closed_loop(
        rhs, outputs, law, x0=plant.x_eq, xc0=controller.x0, u0=plant.u_eq,
        period=controller.period, dt=DT, road=road, duration=DURATION, rtol=RTOL,
    )


def test_passive_baseline_matches_exact_solution(plant, bump):
    ctrl = passive(plant, period=DT)
    run = _baseline(plant, ctrl, bump, bench.numpy_controller(ctrl, plant))
    exact = _exact_passive(plant, bump)
    i_a = plant.output_index("body_accel")
    a_exact = exact @ plant.linearize().C[i_a]
    # solve_ivp keeps each call's local error below rtol (relative to the state);
    # over N = 2000 calls the global error is at most N rtol = 2e-5 of the peak
    bound = round(DURATION / DT) * RTOL
    assert np.max(np.abs(run.outputs[:, i_a] - a_exact)) <= bound * np.max(np.abs(a_exact))
    scale = np.max(np.abs(exact), axis=0)
    assert np.all(np.max(np.abs(run.states - exact), axis=0) <= bound * scale)


def test_passive_baseline_agrees_with_simulate_on_bump(plant, bump):
    ctrl = passive(plant, period=DT)
    run = _baseline(plant, ctrl, bump, bench.numpy_controller(ctrl, plant))
    res = simulate(plant, ctrl, bump, dt=DT)
    i_a = plant.output_index("body_accel")
    a_sim = res.outputs[:, i_a]
    assert run.time.size == a_sim.size == round(DURATION / DT)
    np.testing.assert_allclose(run.time, res.time, rtol=0, atol=1e-12)
    # RK4 at 1 ms (a-priori bound ~7e-4, see _rk4_bound) plus solve_ivp (N rtol = 2e-5)
    bound = _rk4_bound(plant) + round(DURATION / DT) * RTOL
    assert 1e-4 < bound < 1e-3  # the bound is the small number the docstring derives
    assert np.max(np.abs(run.outputs[:, i_a] - a_sim)) <= bound * np.max(np.abs(a_sim))
    # the bump does excite the car: the peak is far above the bound's absolute size
    assert np.max(np.abs(a_sim)) > 10.0


def test_numpy_state_feedback_with_saturation_agrees_with_simulate(plant, bump):
    # skyhook on the body velocity, c_sky = 1e5 N s/m, clipped at 20 kN: the body
    # velocity on the bump (~1 m/s) asks for ~100 kN, so the clip is active
    K = np.array([[0.0, 0.0, 1.0e5, 0.0]])
    ctrl = state_feedback(plant, K, period=DT, force_limit=2.0e4, name="skyhook")
    law = bench.numpy_controller(ctrl, plant)
    assert law is not None  # recognised as a static state feedback, not the CasADi fallback
    run = _baseline(plant, ctrl, bump, law)
    res = simulate(plant, cascade(ctrl, ideal_force(plant, period=DT)), bump, dt=DT)
    force = res.signal("actuator_force")
    assert np.sum(np.isclose(np.abs(force), 2.0e4, rtol=1e-12)) > 10
    # same bound as the passive loop: within a period u is constant, the plant is
    # the open-loop one; the closed loop is stable, so errors do not grow
    bound = _rk4_bound(plant) + round(DURATION / DT) * RTOL
    i_a = plant.output_index("body_accel")
    a_sim = res.outputs[:, i_a]
    assert np.max(np.abs(run.outputs[:, i_a] - a_sim)) <= bound * np.max(np.abs(a_sim))
    assert np.max(np.abs(run.commands[:, 0] - force)) <= bound * 2.0e4


def _fpl_block(plant):
    """An FPL block as the registry builds it, with fixed LQR weights (no weight search).

    Washout and integral leak at 0.3 Hz and a low PID force clip, so that every
    branch of the numpy PID (leak, conditional integration, saturation) runs.
    """
    from suspension_ocp.control.fpl import fpl
    from suspension_ocp.control.fuzzy_pid import FuzzyPIDGains, fuzzy_pid
    from suspension_ocp.control.impedance import ImpedanceParams, impedance
    from suspension_ocp.control.state_feedback import lqg
    from suspension_ocp.synthesis.kalman import discrete_kalman, road_velocity_intensity
    from suspension_ocp.synthesis.lqr import paper_lqr

    sys_lin = plant.linearize()
    k = paper_lqr(sys_lin, q1=1e6, q2=1e5, q3=1.0, q4=100.0, r=1e-10)
    kf = discrete_kalman(sys_lin, period=DT, process_noise=road_velocity_intensity("C", 10.0))
    kp0, ki0, kd0 = 5e4, 1e5, 2.5e4
    gains = dataclasses.replace(
        FuzzyPIDGains.default(), proportional_gain=kp0, integral_gain=ki0,
        derivative_gain=kd0, proportional_correction=kp0 / 12, integral_correction=ki0 / 12,
        derivative_correction=kd0 / 12, integral_leak_frequency=0.3,
        force_limit=1.5e3)  # low PID clip: the bump drives it into anti-windup
    return fpl(
        plant,
        lqg=lqg(plant, lqr_result=k, kalman_result=kf, period=DT, force_limit=86e3),
        impedance=impedance(plant, ImpedanceParams.default(), period=DT),
        position=fuzzy_pid(plant, gains, period=DT),
        force_limit=86e3,
        washout_frequency=0.3,
    )


def test_numpy_fuzzy_pid_reproduces_compiled_fpl_step(plant, bump):
    ctrl = _fpl_block(plant)
    step = ctrl.step
    # Feed the numpy PID the compiled gains: it must then give the compiled command
    # and state. The engine receives only (e_q, ec_q), so the test evaluates the
    # compiled rules through a closure on the current sample.
    current: dict[str, np.ndarray] = {}
    i_k = [bench._find(ctrl.aux_names, n) for n in ("Kp [N/m]", "Ki [N/(m s)]", "Kd [N s/m]")]
    g = ctrl.settings["position"]["gains"]
    k0 = np.array([g["proportional_gain"], g["integral_gain"], g["derivative_gain"]])
    q = np.array([g["proportional_correction"], g["integral_correction"],
                  g["derivative_correction"]])

    def engine(e_q, ec_q):
        aux = np.asarray(step(current["xc"], current["y"], np.zeros(0))[2], float).ravel()
        return (aux[i_k] - k0) / q

    law, stats = bench.skfuzzy_fpl_controller(ctrl, gain_engine=engine)
    assert stats["substituted"]  # the bare FPL block: its command is F_d
    compiled = bench.casadi_controller(ctrl)

    def checked(xc, y):
        current["xc"], current["y"] = xc, y
        xc_n, u = law(xc, y)
        xc_c, u_c = compiled(xc, y)
        # same arithmetic in another order: equal to 1e-9 of the force (rounding only)
        np.testing.assert_allclose(u, u_c, rtol=0, atol=1e-9 * max(1.0, abs(u_c[0])))
        np.testing.assert_allclose(xc_n, xc_c, rtol=1e-9, atol=1e-15)
        return xc_n, u

    duration = 0.7
    rhs, outputs = bench.linear_plant_functions(plant)
    run = bench.scipy_closed_loop(rhs, outputs, checked, x0=plant.x_eq, xc0=ctrl.x0,
                                  u0=plant.u_eq, period=ctrl.period, dt=DT,
                                  road=bump, duration=duration, rtol=RTOL)
    assert stats["samples"] == run.time.size == 700
    assert stats["max_gain_diff"] <= 1e-9  # the engine returned the compiled gains
    # the bump (0.5 s to 0.56 s) drives the loop: it commands force
    assert np.max(np.abs(run.commands[500:, 0])) > 1e3
    # and the loop is the one simulate runs: the LQG reads the measured force of
    # the previous command, so a timing slip would show here. Bound: RK4 on the
    # open-loop plant between samples (u held) plus solve_ivp, as above (the 2 s
    # bound is larger than the 0.7 s one, so it holds here too)
    res = simulate(plant, cascade(ctrl, ideal_force(plant, period=DT)), bump, dt=DT,
                   duration=duration)
    i_a = plant.output_index("body_accel")
    a_sim = res.outputs[:, i_a]
    bound = _rk4_bound(plant) + round(DURATION / DT) * RTOL
    assert np.max(np.abs(run.outputs[:, i_a] - a_sim)) <= bound * np.max(np.abs(a_sim))
