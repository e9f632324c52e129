"""Closed-loop linear forms of the designs, from a physical road input.

References: the passive quarter car built here by hand (its transfer functions in closed
form, its step response by ``scipy.signal.lsim`` with the road's height and velocity),
the nonlinear simulator on a smoothed road step, and python-control's own feedback
interconnection; never the module's output.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from scipy import signal

from suspension_ocp.road.profile import RoadProfile
from suspension_ocp.sim.simulate import simulate
from suspension_ocp.studies.design_file import load_vehicle
from suspension_ocp.studies.designs import build_design

CAR = load_vehicle("car").vehicle


def _hand_built(v):
    """State [z_s, z_u, dz_s, dz_u] (absolute), inputs [z_r, dz_r]."""
    ms, mu, ks, cs, kt, ct = (v.sprung_mass, v.unsprung_mass, v.suspension_stiffness,
                              v.suspension_damping, v.tire_stiffness, v.tire_damping)
    A = np.array([[0, 0, 1, 0], [0, 0, 0, 1],
                  [-ks / ms, ks / ms, -cs / ms, cs / ms],
                  [ks / mu, -(ks + kt) / mu, cs / mu, -(cs + ct) / mu]])
    B = np.array([[0, 0], [0, 0], [0, 0], [kt / mu, ct / mu]])
    return A, B


def _smooth_step(t, rise=0.1):
    s = np.clip(t / rise, 0.0, 1.0)
    return 0.5 * (1 - np.cos(np.pi * s)), np.where(t < rise, 0.5 * np.pi / rise
                                                   * np.sin(np.pi * s), 0.0)


def test_passive_height_step_is_the_static_response_of_the_hand_built_car():
    d = build_design("passive", vehicle=CAR)
    cl = d.closed_loop()  # road height in, every proper output
    assert not cl.is_discrete and cl.disturbance_names == ("road_height [m]",)
    t = np.linspace(0.0, 4.0, 8001)
    zr, dzr = _smooth_step(t)
    A, B = _hand_built(CAR)
    C = np.eye(4)[:2]
    _, y_ref, _ = signal.lsim((A, B, C, np.zeros((2, 2))), np.column_stack([zr, dzr]), t)
    sys = cl.to_control()
    resp = control.forced_response(sys, T=t, U=zr)
    out = {name: resp.outputs[i] for i, name in enumerate(sys.output_labels)}
    np.testing.assert_allclose(out["body_displacement"], y_ref[:, 0], atol=1e-9)
    np.testing.assert_allclose(out["wheel_displacement"], y_ref[:, 1], atol=1e-9)
    # static response: body and wheel rise by the step, nothing else moves
    dc = {name: g for name, g in zip(sys.output_labels, np.ravel(control.dcgain(sys)))}
    assert dc["body_displacement"] == pytest.approx(1.0, abs=1e-12)
    assert dc["wheel_displacement"] == pytest.approx(1.0, abs=1e-12)
    for name in ("suspension_deflection", "tire_deflection", "dynamic_tire_load",
                 "body_accel"):
        assert dc[name] == pytest.approx(0.0, abs=1e-9)


def test_bode_from_road_height_is_one_at_low_frequency_for_every_design():
    for name in ("passive", "lqr", "lqg", "fpl"):
        d = build_design(name, vehicle=CAR, speed=15.0, ideal_force=True)
        sys = d.closed_loop().to_control()
        i = list(sys.output_labels).index("body_displacement")
        mag = np.abs(control.frequency_response(sys[i, 0], [1e-3]).frdata[0, 0, 0])
        assert mag == pytest.approx(1.0, abs=1e-4), name
        i_d = list(sys.output_labels).index("suspension_deflection")
        assert abs(np.ravel(control.dcgain(sys[i_d, 0]))[0]) < 1e-9, name


def test_improper_tire_load_is_exact_in_the_frequency_response():
    """The truck's tire damping puts -c_t s z_r in the tire load: not in the height
    state-space form, exact in frequency_response (closed form of the hand-built car)."""
    truck = load_vehicle("truck").vehicle
    d = build_design("passive", vehicle=truck)
    assert "dynamic_tire_load [N]" not in d.closed_loop("height").output_names
    assert "dynamic_tire_load [N]" in d.closed_loop("velocity").output_names
    w = np.array([2.0, 15.8, 60.0, 133.0, 400.0])  # rad/s: around both modes
    got = d.frequency_response(w, road_input="height")["dynamic_tire_load [N]"]
    A, B = _hand_built(truck)
    kt, ct = truck.tire_stiffness, truck.tire_damping
    for k, wk in enumerate(w):
        s = 1j * wk
        x = np.linalg.solve(s * np.eye(4) - A, B @ np.array([1.0, s]))
        ref = kt * (x[1] - 1.0) + ct * (s * x[1] - s)
        assert got[k] == pytest.approx(ref, rel=1e-9)
    # the velocity form from road velocity is the same response over s
    vel = d.frequency_response(w, road_input="velocity")["dynamic_tire_load [N]"]
    np.testing.assert_allclose(vel * 1j * w, got, rtol=1e-12)


def test_active_height_step_matches_the_nonlinear_simulator():
    d = build_design("lqg", vehicle=CAR, speed=15.0, ideal_force=True)
    cl = d.closed_loop()
    assert cl.is_discrete and cl.period == d.controller.period
    t = np.arange(0.0, 3.0, cl.period)
    zr = 0.01 * _smooth_step(t, rise=0.2)[0]  # 1 cm: the force stays far inside its limit
    sys = cl.to_control()
    lin = control.forced_response(sys, T=t, U=zr)
    road = RoadProfile(time=t, height=zr, speed=15.0, name="smoothed 1 cm step")
    res = simulate(d.plant, d.controller, road, dt=d.dt)
    n = min(t.size, res.time.size)
    np.testing.assert_allclose(res.time[:n], t[:n], atol=1e-9)
    for name in ("body_displacement", "suspension_deflection", "body_accel"):
        y = lin.outputs[list(sys.output_labels).index(name)][:n]
        ref = res.signal(name)[:n]
        # the loop holds the road over each 1 ms period, the simulator interpolates it
        # linearly: the two differ by about half a period of the road's rate; the body
        # acceleration also carries the force directly (D), so the difference reaches it
        # unfiltered (1.04 % with the car's two-road LQR weights)
        tol = 0.015 if name == "body_accel" else 0.01
        assert np.max(np.abs(y - ref)) <= tol * np.max(np.abs(ref)), name
    assert np.max(np.abs(res.signal("actuator_force"))) < 0.5 * 6164.0
    assert lin.outputs[list(sys.output_labels).index("body_displacement")][-1] == \
        pytest.approx(0.01, rel=1e-3)


def test_velocity_input_integrates_the_road_height():
    d = build_design("passive", vehicle=CAR)
    cl = d.closed_loop("velocity")
    assert cl.disturbance_names == ("road_velocity [m/s]",)
    assert "road_height [m]" in cl.state_names
    sys = cl.to_control()
    t = np.linspace(0.0, 20.0, 20001)
    resp = control.forced_response(sys, T=t, U=np.ones_like(t))  # a ramp road, 1 m/s
    z_s = resp.outputs[list(sys.output_labels).index("body_displacement")]
    # in steady state the body follows the ramp with a constant lag: slope 1 m/s (the
    # body mode, 1.8 1/s of decay, has died out to 1e-13 after 17 s)
    assert np.polyfit(t[-3000:], z_s[-3000:], 1)[0] == pytest.approx(1.0, rel=1e-9)


def test_controller_and_lqr_result_to_control():
    from suspension_ocp.models.quarter_car import quarter_car
    from suspension_ocp.synthesis.lqr import paper_lqr

    d = build_design("lqr", vehicle=CAR, speed=15.0, ideal_force=True)
    lin = d.margin_controller.linearize()
    ss = d.margin_controller.to_control()
    np.testing.assert_array_equal(ss.D, lin.D)
    assert ss.dt == d.margin_controller.period
    plant = quarter_car(CAR).linearize()
    res = paper_lqr(plant, **d.spec.weights)
    gain = res.to_control()
    assert list(gain.input_labels) == ["suspension_deflection", "tire_deflection",
                                       "body_velocity", "wheel_velocity"]
    # u = -K x closed around the plant's states by python-control's interconnection
    states = control.ss(plant.A, plant.B, np.eye(4), 0)
    loop = control.feedback(states, gain, sign=+1)
    np.testing.assert_allclose(np.sort_complex(loop.poles()), res.closed_loop_poles,
                               rtol=1e-8)
