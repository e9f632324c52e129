"""The simulator against independent references: scipy, frequency-domain integrals."""

from __future__ import annotations

import types

import numpy as np
import pytest
from scipy import integrate, signal

from suspension_ocp.control.base import cascade, make_controller
from suspension_ocp.control.passive import ideal_force, passive
from suspension_ocp.control.state_feedback import state_feedback
from suspension_ocp.exceptions import ControllerError, SimulationError
from suspension_ocp.road import bump_road, flat_road, iso8608_road, road_roughness
from suspension_ocp.sim.result import SimulationResult
from suspension_ocp.sim.simulate import simulate


def transfer_functions(v):
    """Road displacement z_r -> body accel and deflection, derived by hand (Laplace).

    With P_s = m_s s^2 + c_s s + k_s, P_u = m_u s^2 + (c_s + c_t) s + k_s + k_t,
    C_s = c_s s + k_s, C_t = c_t s + k_t and Delta = P_s P_u - C_s^2:
    Z_s = C_s C_t / Delta Z_r and Z_s - Z_u = -m_s s^2 C_t / Delta Z_r.
    """
    ms, mu = v.sprung_mass, v.unsprung_mass
    ks, cs, kt, ct = v.suspension_stiffness, v.suspension_damping, v.tire_stiffness, v.tire_damping
    ps, pu = np.array([ms, cs, ks]), np.array([mu, cs + ct, ks + kt])
    c_s, c_t = np.array([cs, ks]), np.array([ct, kt])
    delta = np.polysub(np.polymul(ps, pu), np.polymul(c_s, c_s))
    accel = (np.polymul([1, 0, 0], np.polymul(c_s, c_t)), delta)
    defl = (-ms * np.polymul([1, 0, 0], c_t), delta)
    return {"body_accel": accel, "suspension_deflection": defl}


def stationary_rms(tf, roughness, speed, f0, n0=0.1):
    """sqrt(int_0^inf |H(j 2 pi f)|^2 G_zr(f) df) for the first-order filtered road.

    One-sided road PSD G_zr(f) = G_q(n0) n0^2 v / (f^2 + f0^2): the ISO 8608 spectrum
    G_q(n0) (n/n0)^-2 at n = f / v, with the paper's lower cut-off f0.
    """
    num, den = tf

    def integrand(f):
        h = np.polyval(num, 2j * np.pi * f) / np.polyval(den, 2j * np.pi * f)
        return np.abs(h) ** 2 * roughness * n0**2 * speed / (f**2 + f0**2)

    edges = [0.0, 0.5, 1, 2, 3, 5, 10, 15, 20, 25, 40, 100, 1000, np.inf]
    total = sum(integrate.quad(integrand, a, b, limit=200)[0] for a, b in zip(edges, edges[1:]))
    return np.sqrt(total)


def test_passive_rms_matches_frequency_domain_on_long_class_c_road(plant, vehicle):
    speed, duration = 10.0, 1200.0
    road = iso8608_road("C", speed=speed, duration=duration, dt=1e-3, seed=7)
    res = simulate(plant, passive(plant), road)
    skip = res.time >= 20.0  # drop the start-up transient (body mode decays in ~3 s)
    # Record-length tolerance: the body mode's equivalent noise bandwidth is
    # B = pi zeta f_n ~ 0.19 Hz, so the variance estimate over T = 1180 s has a
    # relative standard error 1/sqrt(B T) ~ 6.7 %, i.e. ~3.4 % on the RMS; 10 % is 3 sigma.
    tfs = transfer_functions(vehicle)
    for name in ("body_accel", "suspension_deflection"):
        got = np.sqrt(np.mean(res.signal(name)[skip] ** 2))
        want = stationary_rms(tfs[name], road_roughness("C"), speed, f0=0.01)
        assert got == pytest.approx(want, rel=0.10), name


def test_bump_response_matches_scipy_lsim(plant):
    road = bump_road(speed=10.0, duration=3.0, dt=1e-3)
    res = simulate(plant, passive(plant), road)
    lin = plant.linearize()
    sys = signal.StateSpace(lin.A, lin.E, lin.C, lin.F)
    t = res.time
    # lsim with first-order hold of [z_r, dz_r] sampled at 0.1 ms is an independent
    # integration; differences come from the two discretisations of the road slope.
    tf = np.arange(0, 3.0, 1e-4)
    zf = np.interp(tf, road.time, road.height)
    _, y, _ = signal.lsim(sys, np.column_stack([zf, np.gradient(zf, tf)]), tf)
    for name in ("suspension_deflection", "tire_deflection"):
        i = lin.output_index(name)
        ref = np.interp(t, tf, y[:, i])
        err = np.max(np.abs(res.signal(name) - ref))
        assert err < 2e-2 * np.max(np.abs(ref)), name


def test_energy_dissipation_free_response(plant, vehicle):
    """With a flat road the total mechanical energy decreases monotonically (damped)."""
    res = simulate(plant, passive(plant), flat_road(2.0, 1e-3), x0=[0.01, 0.0, 0.0, 0.0])
    v = vehicle
    energy = (0.5 * v.suspension_stiffness * res.signal("suspension_deflection") ** 2
              + 0.5 * v.tire_stiffness * res.signal("tire_deflection") ** 2
              + 0.5 * v.sprung_mass * res.signal("body_velocity") ** 2
              + 0.5 * v.unsprung_mass * res.signal("wheel_velocity") ** 2)
    # RK4 at 1 ms is not exactly dissipative, allow 1e-9 relative round-off growth.
    assert np.all(np.diff(energy) <= 1e-9 * energy[0])
    assert energy[-1] < 0.5 * energy[0]


def test_controller_period_sampling_and_hold(plant):
    """A constant force command gives the static deflection F (1/k_s + ...) closed form."""
    import casadi as ca

    y = ca.SX.sym("y", len(plant.output_names))
    force = 1.0e4
    ctrl = make_controller("const", xc=ca.SX.sym("x", 0), y=y, r=ca.SX.sym("r", 0),
                           xc_next=ca.SX(0, 1), u=ca.DM([force]), period=5e-3,
                           measurement_names=plant.output_names,
                           command_names=("actuator_force [N]",))
    res = simulate(plant, ctrl, flat_road(20.0, 1e-3))
    # Static equilibrium: the actuator pushes the masses apart by F/k_s; the tire is not
    # loaded by an internal force. After 20 s the body mode (decay rate zeta w_n = 0.39 1/s)
    # has decayed to exp(-7.8) ~ 4e-4 of its start: tolerance 1e-3 of the static deflection.
    static = force / 5.8e6
    assert res.signal("suspension_deflection")[-1] == pytest.approx(static, rel=1e-3)
    assert res.signal("tire_deflection")[-1] == pytest.approx(0.0, abs=1e-3 * static)
    assert np.all(res.commands == force)


def test_bad_requests(plant):
    road = bump_road(speed=10.0, duration=2.0, dt=1e-3)
    ctrl = passive(plant, period=1e-3)
    with pytest.raises(SimulationError, match="integer multiple"):
        simulate(plant, passive(plant, period=1.5e-3), road, dt=1e-3)
    with pytest.raises(SimulationError, match="longer than the road"):
        simulate(plant, ctrl, road, duration=5.0)
    with pytest.raises(SimulationError, match="dt must be"):
        simulate(plant, ctrl, road, dt=-1.0)
    with pytest.raises(SimulationError, match="x0 must have 4"):
        simulate(plant, ctrl, road, x0=[0.0])
    import casadi as ca

    y = ca.SX.sym("y", 3)
    other = make_controller("other", xc=ca.SX.sym("x", 0), y=y, r=ca.SX.sym("r", 0),
                            xc_next=ca.SX(0, 1), u=ca.DM([0.0]), period=1e-3,
                            measurement_names=("a", "b", "c"), command_names=("f",))
    with pytest.raises(ControllerError, match="another plant"):
        simulate(plant, other, road)


def test_blow_up_is_reported_with_time(plant):
    road = bump_road(speed=10.0, duration=10.0, dt=1e-3)
    # RK4 at 50 ms is unstable for the 21 Hz wheel mode: |lambda dt| ~ 6.6, far past RK4's
    # stability limit (~2.8), amplification ~ |lambda dt|^4 / 24 ~ 80 per step, so the
    # state overflows to inf within the 200 steps of 10 s.
    with pytest.raises(SimulationError, match="integration failed at t ="):
        simulate(plant, passive(plant, period=0.05), road, dt=0.05, integrator="rk4")


def test_result_save_load_and_pandas(plant, tmp_path):
    road = bump_road(speed=10.0, duration=2.0, dt=1e-3)
    res = simulate(plant, passive(plant), road)
    path = res.save(tmp_path / "run")
    back = SimulationResult.load(path)
    np.testing.assert_array_equal(back.outputs, res.outputs)
    assert back.metrics == res.metrics
    assert back.metadata["road"]["name"] == "bump"
    assert back.metadata["params"]["vehicle"]["sprung_mass"] == 5580.0
    df = res.to_pandas()
    assert df.shape[0] == res.time.size
    np.testing.assert_array_equal(df["body_accel [m/s^2]"].to_numpy(), res.signal("body_accel"))
    assert back.compute_metrics() == res.metrics  # from the metadata read back
    with pytest.raises(SimulationError, match="available"):
        res.signal("nope")


@pytest.fixture(scope="module")
def clipped_run(plant):
    """Skyhook (c_sky = 1e5 N s/m) clipped at 20 kN on the bump: saturates on it."""
    K = np.array([[0.0, 0.0, 1.0e5, 0.0]])
    ctrl = state_feedback(plant, K, period=1e-3, force_limit=2.0e4, name="skyhook")
    ctrl = cascade(ctrl, ideal_force(plant, period=1e-3), name="skyhook")
    return simulate(plant, ctrl, bump_road(speed=10.0, duration=3.0, dt=1e-3))


def test_compute_metrics_over_a_window_is_numpy_on_the_sliced_signals(clipped_run, vehicle):
    res = clipped_run
    t0, t1 = 0.9, 1.5
    win = (res.time >= t0) & (res.time < t1)  # half-open, as documented
    got = res.compute_metrics((t0, t1))
    acc = res.signal("body_accel")[win]
    defl = res.signal("suspension_deflection")[win]
    fdl = res.signal("dynamic_tire_load")[win]
    force = res.signal("actuator_force")[win]
    # The paper's +/-110 mm travel (section 3.2) and (m_s + m_u) g_n, g_n = 9.80665 m/s^2.
    travel, static_load = 0.110, (vehicle.sprung_mass + vehicle.unsprung_mass) * 9.80665
    # The clip is hit exactly (u = +/-20 kN), so a saturated sample is one at the limit.
    at_limit = np.isclose(np.abs(force), 2.0e4, rtol=1e-12, atol=0.0)
    want = {
        "rms_body_accel": np.sqrt(np.mean(acc**2)),
        "rms_suspension_deflection": np.sqrt(np.mean(defl**2)),
        "rms_dynamic_tire_load": np.sqrt(np.mean(fdl**2)),
        "peak_body_accel": np.max(np.abs(acc)),
        "peak_suspension_deflection": np.max(np.abs(defl)),
        "peak_dynamic_tire_load": np.max(np.abs(fdl)),
        "max_travel": np.max(np.abs(defl)),
        "travel_ok": bool(np.max(np.abs(defl)) <= travel),
        "tire_lift_off_fraction": np.mean(fdl >= static_load),
        "max_actuator_force": np.max(force),
        "min_actuator_force": np.min(force),
        "actuator_saturation_fraction": np.mean(at_limit),
        "actuator_saturation_time": np.sum(at_limit) * 1e-3,
        # the bump stops engage beyond the travel limit (their clearance)
        "bump_stop_engaged_fraction": np.mean(np.abs(defl) > travel),
        "peak_bump_stop_force": np.max(np.abs(res.signal("bump_stop_force")[win])),
    }
    # 0.6 s is shorter than the 1 s running RMS: no ISO 2631-1 values, a note why
    comfort_keys = {"rms_weighted_body_accel", "vdv_body_accel", "mtvv_body_accel",
                    "crest_factor_body_accel"}
    assert set(got) == set(want) | comfort_keys | {"comfort_note"}
    assert all(got[k] is None for k in comfort_keys) and "1 s" in got["comfort_note"]
    for key, value in want.items():
        # Same sums in another order: 1e-12 relative.
        assert got[key] == pytest.approx(value, rel=1e-12, abs=1e-15), key
    # The window is a real cut: 600 samples, saturated on the bump, and the
    # whole run's RMS differs (the window holds the bump but not the long tail).
    assert win.sum() == 600 and 0.0 < got["actuator_saturation_fraction"] < 1.0
    assert got["rms_body_accel"] != pytest.approx(res.metrics["rms_body_accel"], rel=1e-3)


def test_compute_metrics_of_the_whole_run_is_the_result_metrics(clipped_run, plant):
    res = clipped_run
    assert res.compute_metrics() == res.metrics
    everything = (res.time[0], res.time[-1] + 1e-3)
    assert res.compute_metrics(everything) == res.metrics
    # A controller without saturation flags never saturates: zero, not missing.
    free = simulate(plant, passive(plant), bump_road(speed=10.0, duration=2.0, dt=1e-3))
    assert free.compute_metrics() == free.metrics
    assert free.metrics["actuator_saturation_fraction"] == 0.0
    assert free.compute_metrics((1.0, 1.2))["actuator_saturation_time"] == 0.0


@pytest.mark.parametrize("window,word", [
    ((5.0, 6.0), "holds no sample"),
    ((1.5, 0.9), "t_start < t_end"),
    ((1.0, float("nan")), "finite"),
    ((1.0,), "pair of times"),
    (1.0, "pair of times"),
    (("a", "b"), "pair of times"),
])
def test_compute_metrics_rejects_a_bad_window(clipped_run, window, word):
    with pytest.raises(SimulationError, match=word):
        clipped_run.compute_metrics(window)


def test_compute_metrics_names_missing_metadata(clipped_run):
    import dataclasses

    meta = {k: v for k, v in clipped_run.metadata.items() if k != "static_wheel_load_N"}
    bare = dataclasses.replace(clipped_run, metadata=meta)
    with pytest.raises(SimulationError, match="lacks static_wheel_load_N"):
        bare.compute_metrics()


@pytest.mark.parametrize("road", [
    types.SimpleNamespace(time=np.array([0.0, 1.0]), height=np.zeros(2)),
    {"time": [0.0, 1.0], "height": [0.0, 0.0]},
    np.zeros((2, 2)),
])
def test_simulate_rejects_a_road_that_is_not_a_road_profile(plant, road):
    with pytest.raises(SimulationError, match="road must be a suspension_ocp.road.RoadProfile"
                       ) as info:
        simulate(plant, passive(plant), road)
    msg = str(info.value)
    assert type(road).__name__ in msg and "flat_road" in msg


def test_flat_road_from_equilibrium_stays_at_equilibrium(plant):
    """No road input, no initial offset: the passive car does not move (exactly zero)."""
    res = simulate(plant, passive(plant), flat_road(1.0, 1e-3))
    assert res.metadata["road"]["name"] == "flat"
    assert res.metadata["road"]["generator"] == "flat_road"
    # Every RK4 stage evaluates f(x_eq, u_eq, 0) = 0: the state cannot leave x_eq.
    np.testing.assert_array_equal(res.states, np.tile(plant.x_eq, (res.time.size, 1)))
    assert np.all(res.road_height == 0.0)


def test_rollout_function_is_one_differentiable_graph(plant):
    """Gradient of a cost through 300 closed-loop steps matches central differences."""
    import casadi as ca

    from suspension_ocp.sim.simulate import rollout_function

    ctrl = passive(plant, period=1e-3)
    n = 300
    fun = rollout_function(plant, ctrl, 1e-3, 1, n)
    t = np.arange(n) * 1e-3
    z = 0.01 * np.sin(2 * np.pi * 2.0 * t)
    Z = np.vstack([z, 0.01 * 2 * np.pi * 2.0 * np.cos(2 * np.pi * 2.0 * t)])
    x0 = ca.MX.sym("x0", 4)
    _, _, _, Y, _, _ = fun(x0, ca.DM(0, 1), ca.DM([0.0]), Z, ca.DM(0, n),
                           ca.DM.zeros(len(plant.output_names), n))
    cost = ca.sumsqr(Y[plant.output_index("suspension_deflection"), :])
    grad = ca.Function("g", [x0], [cost, ca.gradient(cost, x0)])
    base = np.array([1e-3, -2e-4, 0.01, -0.02])
    _, g = grad(base)
    h = 1e-7
    fd = [(float(grad(base + h * e)[0]) - float(grad(base - h * e)[0])) / (2 * h)
          for e in np.eye(4)]
    # The cost is quadratic in x0, so central differences are exact up to round-off.
    np.testing.assert_allclose(np.array(g).ravel(), fd, rtol=1e-5, atol=1e-12)


def test_compiled_rollout_matches_the_interpreted_one(plant):
    """compile=True runs the same graph as C: the virtual machine's trajectories."""
    from suspension_ocp.studies.designs import build_design

    d = build_design("lqr", ideal_force=True)
    road = bump_road(speed=10.0, duration=2.0, dt=1e-3)
    vm = simulate(d.plant, d.controller, road, dt=d.dt, compile=False)
    c = simulate(d.plant, d.controller, road, dt=d.dt, compile=True)
    auto = simulate(d.plant, d.controller, road, dt=d.dt)  # the default: "auto"
    assert vm.metadata["compiled"] is False
    assert c.metadata["compiled"] is True and auto.metadata["compiled"] is True
    # The generated C performs the virtual machine's operations in its order, with
    # -O2 (no fast-math contraction): equal to rounding, 1e-12 of the signal's peak.
    scale = np.max(np.abs(vm.outputs), axis=0) + 1e-30
    assert np.max(np.abs(c.outputs - vm.outputs) / scale) < 1e-12
    np.testing.assert_array_equal(auto.outputs, c.outputs)


def test_compile_without_a_c_compiler_is_a_clear_error(tmp_path):
    """With no gcc on PATH, compile=True raises SimulationError saying what is missing."""
    import subprocess
    import sys

    code = ("from suspension_ocp.studies.designs import build_design\n"
            "from suspension_ocp.road import bump_road\n"
            "from suspension_ocp.sim.simulate import simulate\n"
            "from suspension_ocp.exceptions import SimulationError\n"
            "d = build_design('passive')\n"
            "try:\n"
            "    simulate(d.plant, d.controller, bump_road(duration=2.0), compile=True)\n"
            "except SimulationError as e:\n"
            "    print('ERR', e)\n")
    proc = subprocess.run([sys.executable, "-c", code], env={"PATH": str(tmp_path)},
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert "ERR compile=True needs a C compiler" in proc.stdout, proc.stdout + proc.stderr
    assert "gcc" in proc.stdout
