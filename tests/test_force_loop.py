"""Tests of the inner force loop (27)-(29) on the hydraulic quarter car.

References: the first-order error law (27) (time constant 1/k_p), the force
envelope A1 p_s - m_s g and A2 p_s + m_s g from Table 4, and the ideal-force
quarter car driven by the same outer controller.
"""

from __future__ import annotations

import re

import casadi as ca
import numpy as np
import pytest

from suspension_ocp.control.base import cascade, make_controller
from suspension_ocp.control.force_loop import force_loop
from suspension_ocp.control.passive import ideal_force, passive
from suspension_ocp.exceptions import ControllerError
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.road import flat_road, iso8608_road
from suspension_ocp.sim.simulate import simulate

G = 9.80665
PUSH = 5.67e-3 * 2.5e7 - 5580 * G  # incremental push authority (N), Table 4
PULL = 1.26e-3 * 2.5e7 + 5580 * G  # incremental pull authority (N)


def _step_run(plant, dt, period, level, *, k_p, t_on=0.05, t_off=None, duration=0.3,
              feedforward=False):
    ctl = force_loop(plant, k_p=k_p, period=period, feedforward=feedforward)
    n = int(round(duration / period))
    ref = np.zeros((n, 1))
    k_on = int(round(t_on / period))
    k_off = n if t_off is None else int(round(t_off / period))
    ref[k_on:k_off] = level
    return simulate(plant, ctl, flat_road(duration, dt), dt=dt, duration=duration,
                    reference=ref)


def test_labels_carry_si_units(hplant, step):
    ctl = force_loop(hplant, k_p=200.0, period=step[1])
    for label in ctl.reference_names + ctl.state_names + ctl.aux_names + ctl.command_names:
        match = re.fullmatch(r"[a-z0-9_]+ \[([^\]]+)\]", label)
        assert match and match.group(1) in {"N", "m", "m/s", "-"}, label


def test_holds_the_operating_point(hplant, step):
    ctl = force_loop(hplant, k_p=200.0, period=step[1])
    # At the operating point with F_d = 0 it holds the equilibrium spool.
    y = np.array(hplant.outputs(hplant.x_eq, hplant.u_eq, [0, 0])).ravel()
    _, u, aux = ctl(ctl.x0, y, [0.0])
    aux = dict(zip(ctl.aux_names, aux))
    assert abs(u[0] - hplant.u_eq[0]) < 1e-3 * 2e-3
    assert aux["saturated [-]"] == 0.0 and abs(aux["force_error [N]"]) < 1e-6


def test_one_sample_is_the_loop_physics(hplant, step):
    # One sample at random plant states, loop states and demands, against closed forms:
    # the cylinder force A1 p_1 - A2 p_2 - B_p v_p - m_s g (Table 4, B_p = 1500 N s/m), the
    # force envelope of the pressure band [m, p_s - m] (m = 0.2 % of p_s), and the
    # first-order valve exp(-T/tau_v) (tau_v = 2 ms) its lag compensation inverts.
    period = step[1]
    a1, a2, b_p, weight, x_max = 5.67e-3, 1.26e-3, 1500.0, 5580 * G, 2e-3
    p_lo, p_hi = 0.002 * 2.5e7, 0.998 * 2.5e7
    lag = np.exp(-period / 2e-3)
    ctl = force_loop(hplant, k_p=200.0, period=period)
    rng = np.random.default_rng(27)
    unsaturated = 0
    for trial in range(40):
        x = hplant.x_eq + np.concatenate([rng.normal(0, [0.01, 0.005, 0.1, 0.2]),
                                          rng.uniform(-1, 1, 3) * [5e-4, 2e6, 2e6]])
        y = np.array(hplant.outputs(x, hplant.u_eq, [0.0, 0.0])).ravel()
        meas = dict(zip(hplant.output_names, y))
        p1, p2 = meas["chamber_pressure_1 [Pa]"], meas["chamber_pressure_2 [Pa]"]
        v_p = meas["piston_velocity [m/s]"]
        # Every fourth demand lies beyond the push or pull envelope.
        beyond = trial % 4 == 0
        f_d = rng.choice([-1, 1]) * 2e5 if beyond else rng.uniform(-3e4, 3e4)
        # Loop states near a steady run, so that most commands stay inside the travel
        # (the lag compensation multiplies spool errors by 1/(1 - lag) ~ 10).
        xc = np.array([f_d + b_p * v_p + weight + rng.normal(0, 500.0), rng.normal(0, 2e-5),
                       v_p + rng.normal(0, 0.01)])
        xc_next, u, aux = ctl(xc, y, [f_d])
        aux = dict(zip(ctl.aux_names, aux))
        force = a1 * p1 - a2 * p2 - b_p * v_p - weight
        assert aux["force [N]"] == pytest.approx(force, rel=1e-9, abs=1e-9 * weight)
        assert aux["force_error [N]"] == pytest.approx(f_d - force, rel=1e-9, abs=1e-9 * weight)
        if beyond:
            edge = a1 * p_hi - a2 * p_lo if f_d > 0 else a1 * p_lo - a2 * p_hi
            limited = edge - b_p * v_p - weight
            assert aux["force_demand_limited [N]"] == pytest.approx(limited, rel=1e-12)
            assert aux["saturated [-]"] == 1.0
        else:
            assert aux["force_demand_limited [N]"] == pytest.approx(f_d, abs=1e-9 * weight)
        # The loop's state: the pressure-force demand F_d + B_p v_p + m_s g as clipped,
        # the spool model advanced by the first-order valve, the velocity sample.
        assert xc_next[0] == pytest.approx(aux["force_demand_limited [N]"] + b_p * v_p + weight,
                                           rel=1e-12)
        assert xc_next[1] == pytest.approx(lag * xc[1] + (1 - lag) * u[0], rel=1e-12, abs=1e-18)
        assert xc_next[2] == v_p
        assert abs(u[0]) <= x_max
        if aux["saturated [-]"] == 0.0:
            unsaturated += 1
            # Unclipped, the command brings the modelled valve to the required spool in
            # exactly one period.
            assert lag * xc[1] + (1 - lag) * u[0] == pytest.approx(
                aux["spool_command_required [m]"], rel=1e-9, abs=1e-15)
    assert unsaturated >= 20  # the unclipped branch was exercised


@pytest.mark.parametrize("k_p", [100.0, 300.0])
@pytest.mark.parametrize("level", [30e3, -30e3])
def test_step_inside_envelope_has_time_constant_1_over_kp(hplant, step, k_p, level):
    dt, period = step
    res = _step_run(hplant, dt, period, level, k_p=k_p)
    t = res.time
    force = res.signal("actuator_force")
    on = t >= 0.05
    te, err = t[on] - 0.05, (level - force[on]) / level
    # (27) with a constant F_d: e(t) = e(0) exp(-k_p t). Fit log|e| over two time
    # constants; the sampled loop (k_p T up to 0.15) and the valve it drives add up to
    # 12 %: measured 1.094 k_p (k_p = 300) and 1.057 k_p (100) with RK4 at 10 us, 1.103 and
    # 1.064 at the chosen 0.5 ms ROS2w step.
    fit = (te > 0) & (te < 2.0 / k_p)
    rate = -np.polyfit(te[fit], np.log(err[fit]), 1)[0]
    assert rate == pytest.approx(k_p, rel=0.12)
    t63 = te[np.argmax(err <= np.exp(-1.0))]
    assert t63 == pytest.approx(1.0 / k_p, rel=0.10)
    # Settles on F_d (the body oscillates at 2.8 Hz meanwhile): 2 % after 20 / k_p. The
    # loop rejects the body motion the step excites less tightly at the designs' 0.5 ms
    # than at 0.2 ms: measured 1.4 % (k_p = 300) and 0.3 % (k_p = 100), 0.3 % and 0.04 %
    # at 0.2 ms (docs/simulation.md).
    late = te > 20.0 / k_p
    assert np.max(np.abs(err[late])) < 0.02
    assert np.all(res.signal("saturated") == 0.0)


@pytest.mark.parametrize("level", [150e3, -120e3])
def test_step_outside_envelope_saturates_cleanly(hplant, step, level):
    dt, period = step
    res = _step_run(hplant, dt, period, level, k_p=300.0, t_off=0.3, duration=0.5)
    t = res.time
    assert np.all(np.isfinite(res.states))
    force = res.signal("actuator_force")
    sat = res.signal("saturated")
    during = (t > 0.05 + period) & (t < 0.3)
    assert np.all(sat[during] == 1.0)
    # After the demand returns to zero the loop recovers and unflags.
    assert np.all(sat[t > 0.4] == 0.0)
    p = np.concatenate([res.signal("chamber_pressure_1"), res.signal("chamber_pressure_2")])
    # The pressure guard holds the chambers near [0, p_s]: at the designs' 0.5 ms it lets
    # them cross by up to 0.3 % of p_s (measured -0.06 MPa, +0.08 MPa; none at 0.2 ms),
    # where the make-up and relief valves take a flow under 1 % of the valve's rated
    # 0.02 m^3/s (A1 x 3.56 m/s, ActuatorParams).
    assert p.min() >= -0.005 * 2.5e7 and p.max() <= 1.005 * 2.5e7
    assert res.signal("check_valve_flow").max() < 0.01 * 5.67e-3 * 3.558
    if level > 0:
        # Reaches the push envelope A1 p_s - m_s g (less the 0.2 % pressure margin and
        # what the valve loses while the body moves): within 3 %, never beyond.
        assert force.max() == pytest.approx(PUSH, rel=0.03)
        assert force.max() < PUSH
    else:
        assert force.min() == pytest.approx(-PULL, rel=0.03)
        assert force.min() > -PULL
    assert np.max(np.abs(res.signal("spool_position"))) <= 2e-3


def test_feedforward_tracks_a_moving_demand(hplant, step):
    dt, period = step
    duration = 0.4
    n = int(round(duration / period))
    tk = np.arange(n) * period
    ref = (20e3 * np.sin(2 * np.pi * 5.0 * tk)).reshape(n, 1)
    errs = {}
    for ff in (False, True):
        ctl = force_loop(hplant, k_p=100.0, period=period, feedforward=ff)
        res = simulate(hplant, ctl, flat_road(duration, dt), dt=dt, duration=duration,
                       reference=ref)
        late = res.time > 0.1
        errs[ff] = np.sqrt(np.mean(res.signal("force_error")[late] ** 2))
    # Without dF_d the first-order loop lags a 5 Hz demand by atan(2 pi 5 / k_p) = 17 deg,
    # an error of about 2 sin(8.7 deg) ~ 30 % of the amplitude; the feedforward of (27)
    # removes nearly all of it (measured: 4.3 kN RMS without, 37 N with).
    assert errs[False] == pytest.approx(0.3 * 20e3 / np.sqrt(2), rel=0.2)
    assert errs[True] < 0.05 * errs[False]


def _skyhook(plant, period, c_sky):
    y = ca.SX.sym("y", len(plant.output_names))
    dz_s = y[plant.output_index("body_velocity")]
    return make_controller(
        "skyhook", y=y, u=-c_sky * dz_s, period=period, measurement_names=plant.output_names,
        command_names=("force_demand [N]",), y_op=plant.y_eq,
    )


def test_outer_controller_sees_an_ideal_force_actuator(hplant, step):
    # The same outer law on the ideal quarter car and, through the force loop, on the
    # hydraulic one: the force loop must deliver the F_d the outer block asks for.
    dt, period = step
    road = iso8608_road("C", speed=10.0, duration=1.5, dt=dt, rng=np.random.default_rng(11))
    qc = quarter_car()
    ideal = simulate(qc, cascade(_skyhook(qc, period, 3e4), ideal_force(qc, period=period),
                                 name="skyhook_ideal"), road, dt=dt)
    # (cascade's default name "outer+inner" is not a valid CasADi name: pass one.)
    loop = cascade(_skyhook(hplant, period, 3e4), force_loop(hplant, k_p=300.0, period=period),
                   name="skyhook_force_loop")
    hyd = simulate(hplant, loop, road, dt=dt)

    def rms(x):
        return float(np.sqrt(np.mean(x**2)))

    a_ideal, a_hyd = rms(ideal.signal("body_accel")), rms(hyd.signal("body_accel"))
    # The skyhook changes the body response markedly against passive (17 % here) ...
    a_passive = rms(simulate(qc, passive(qc, period=period), road, dt=dt).signal("body_accel"))
    assert a_ideal < 0.9 * a_passive
    # ... and the hydraulic loop reproduces the ideal-force result: measured 0.2 %;
    # 5 % allows for the force lag of ~1/k_p.
    assert a_hyd == pytest.approx(a_ideal, rel=0.05)
    f_ideal = rms(ideal.signal("actuator_force"))
    assert rms(hyd.signal("actuator_force")) == pytest.approx(f_ideal, rel=0.05)
    assert np.mean(hyd.signal("force_loop.saturated")) == 0.0


def test_errors(hplant, step):
    period = step[1]
    with pytest.raises(ControllerError, match="k_p must be"):
        force_loop(hplant, k_p=0.0, period=period)
    with pytest.raises(ControllerError, match="k_p \\* period must be <= 1"):
        force_loop(hplant, k_p=1e4, period=period)
    with pytest.raises(ControllerError, match="needs a hydraulic plant"):
        force_loop(quarter_car(), k_p=100.0, period=period)
    with pytest.raises(ControllerError, match="pressure_margin"):
        force_loop(hplant, k_p=100.0, period=period, pressure_margin=0.5)
    with pytest.raises(ControllerError, match="period"):
        force_loop(hplant, k_p=100.0, period=-1.0)


def test_spool_inversion_inverts_the_valve_flow_law():
    # Round trip x -> Q -> x through the plant's forward law K (r(x) g+ - r(-x) g-),
    # r the underlap ramp: inside the underlap (Newton on the quartic), on the
    # linear branches (closed form) and at gain ratios up to 45 (an orifice root
    # at its floor against a wide-open land), plus scipy's root of the same law.
    from scipy.optimize import brentq

    from suspension_ocp.control.force_loop import spool_inversion
    from suspension_ocp.models.hydraulic.params import ActuatorParams
    from suspension_ocp.models.hydraulic.smoothing import smooth_ramp

    a = ActuatorParams.paper()
    k_v, lap = a.valve_flow_constant, a.spool_underlap
    xs, gp, gn = ca.SX.sym("x"), ca.SX.sym("gp"), ca.SX.sym("gn")
    flow = ca.Function("flow", [xs, gp, gn],
                       [k_v * (smooth_ramp(xs, lap) * gp - smooth_ramp(-xs, lap) * gn)])
    q = ca.SX.sym("q")
    inv = ca.Function("inv", [q, gp, gn], [spool_inversion(a)(q, gp, gn)])
    gains = [100.0, 700.0, 3000.0, 4500.0]
    spools = lap * np.concatenate([np.linspace(-3.0, 3.0, 61), [-1.0 + 1e-9, 1.0 - 1e-9]])
    for g_pos in gains:
        for g_neg in gains:
            for x in spools:
                target = float(flow(x, g_pos, g_neg))
                back = float(inv(target, g_pos, g_neg))
                assert back == pytest.approx(x, rel=1e-9, abs=1e-9 * lap)
            for frac in (-0.7, -0.2, 0.1, 0.6):
                target = frac * k_v * lap * (g_pos if frac > 0 else g_neg)
                root = brentq(lambda x, t=target, p=g_pos, n=g_neg: float(flow(x, p, n)) - t,
                              -lap, lap, xtol=1e-18)
                assert float(inv(target, g_pos, g_neg)) == pytest.approx(root, abs=1e-9 * lap)
