"""Tests of the inner force loop (27)-(29) on the hydraulic quarter car.

References: the first-order error law (27) (time constant 1/k_p), the force
envelope A1 p_s - m_s g and A2 p_s + m_s g from Table 4, and the ideal-force
quarter car driven by the same outer controller.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from suspension_ocp.control.base import cascade, make_controller
from suspension_ocp.control.force_loop import FORCE_LOOP_AUX, force_loop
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


def test_interface(hplant, step):
    ctl = force_loop(hplant, k_p=200.0, period=step[1])
    assert ctl.measurement_names == hplant.output_names
    assert ctl.command_names == hplant.input_names
    assert ctl.reference_names == ("force_demand [N]",)
    assert "saturated [-]" in ctl.aux_names and "force_error [N]" in ctl.aux_names
    assert ctl.aux_names == FORCE_LOOP_AUX
    # At the operating point with F_d = 0 it holds the equilibrium spool.
    y = np.array(hplant.outputs(hplant.x_eq, hplant.u_eq, [0, 0])).ravel()
    _, u, aux = ctl(ctl.x0, y, [0.0])
    assert abs(u[0] - hplant.u_eq[0]) < 1e-3 * 2e-3
    assert aux[0] == 0.0 and abs(aux[1]) < 1e-6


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
    # constants; the sampled loop and the valve it drives may add up to 10 %.
    fit = (te > 0) & (te < 2.0 / k_p)
    rate = -np.polyfit(te[fit], np.log(err[fit]), 1)[0]
    assert rate == pytest.approx(k_p, rel=0.10)
    t63 = te[np.argmax(err <= np.exp(-1.0))]
    assert t63 == pytest.approx(1.0 / k_p, rel=0.10)
    # Settles on F_d (the body oscillates at 2.8 Hz meanwhile): 1 % after 20 / k_p.
    late = te > 20.0 / k_p
    assert np.max(np.abs(err[late])) < 0.01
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
    assert p.min() >= 0.0 and p.max() <= 2.5e7  # no cavitation, nothing above supply
    assert res.signal("check_valve_flow").max() == 0.0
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
