"""Every named design: closed-loop stability with the hydraulic actuator linearised,
the FPL composition, and the paper's must-shows on both roads."""

from __future__ import annotations

import numpy as np
import pytest

from suspension_ocp.exceptions import ControllerError
from suspension_ocp.labels import plain_labels
from suspension_ocp.road import bump_road, flat_road, iso8608_road
from suspension_ocp.sim.simulate import simulate
from suspension_ocp.studies.designs import build_design, design_names
from suspension_ocp.synthesis.closed_loop import discrete_closed_loop

ACTIVE = ("lqr", "lqg", "fpl")
# Incremental force authority of Table 4's cylinder about the static load (N), the clip
# of every force demand: the smaller of A1 p_s - m_s g and A2 p_s + m_s g.
FORCE_AUTHORITY = min(5.67e-3 * 2.5e7 - 5580 * 9.80665, 1.26e-3 * 2.5e7 + 5580 * 9.80665)


@pytest.fixture(scope="module")
def designs():
    return {name: build_design(name) for name in ("passive", *ACTIVE)}


def closed_loop_matrix(design):
    """Discrete closed loop of the design, linearised at its operating point."""
    return discrete_closed_loop(design.plant.linearize(), design.controller.linearize()).A


@pytest.mark.parametrize("name", ACTIVE)
def test_closed_loop_with_hydraulic_actuator_is_stable(designs, name):
    eig = np.linalg.eigvals(closed_loop_matrix(designs[name]))
    assert np.max(np.abs(eig)) < 1.0


@pytest.mark.parametrize("name", ACTIVE)
def test_linear_stability_agrees_with_a_perturbed_simulation(designs, name):
    """A small initial deflection dies out in the nonlinear closed loop too."""
    d = designs[name]
    flat = flat_road(3.0, 1e-3)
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
        m = loop_margins(d.margin_plant, d.margin_controller.linearize())
        assert m.closed_loop_stable, name


def _fpl_blocks(spec, period):
    """The FPL's three blocks built on their own from the design's recorded choices
    (``Design.spec``): the LQR of its weights with a Kalman filter for its road, its
    impedance, its fuzzy PID; the washout corner is returned for the test to apply."""
    from suspension_ocp.control.fuzzy_pid import fuzzy_pid
    from suspension_ocp.control.impedance import impedance
    from suspension_ocp.control.state_feedback import lqg
    from suspension_ocp.models.quarter_car import quarter_car
    from suspension_ocp.synthesis.kalman import discrete_kalman, road_velocity_intensity
    from suspension_ocp.synthesis.lqr import paper_lqr

    plant = quarter_car(spec.vehicle)
    kf = discrete_kalman(plant.linearize(), period=period,
                         process_noise=road_velocity_intensity(spec.road_class, spec.speed))
    return plant, spec.washout_frequency, {
        "impedance": impedance(plant, spec.impedance, period=period),
        "position": fuzzy_pid(plant, spec.position_gains, period=period),
        "lqg": lqg(plant, lqr_result=paper_lqr(plant.linearize(), **spec.weights),
                   kalman_result=kf, period=period, force_limit=FORCE_AUTHORITY),
    }


def test_fpl_demand_is_the_clipped_sum_of_its_blocks_evaluated_alone():
    design = build_design("fpl", ideal_force=True)
    fpl = design.margin_controller  # the FPL block itself
    period = fpl.period
    plant, washout_hz, blocks = _fpl_blocks(design.spec, period)
    assert fpl.measurement_names == plant.output_names
    # where each block's state sits in the FPL's state, by the names' prefixes
    names = list(fpl.state_names)
    part = {b: [i for i, n in enumerate(names) if n.startswith(f"{b}.")] for b in blocks}
    i_w = names.index("washout.lowpass_position [m]")
    for b, idx in part.items():
        assert [names[i].removeprefix(f"{b}.") for i in idx] == list(blocks[b].state_names)
    assert sorted([*part["impedance"], *part["position"], *part["lqg"], i_w]) == list(
        range(fpl.n_states))
    # exact ZOH of the washout s / (s + w): its low-pass state x+ = a x + (1 - a) z_s
    a = np.exp(-2 * np.pi * washout_hz * period)
    iz = plant.output_index("body_displacement")
    aux_of = dict(zip(plain_labels(fpl.aux_names), range(len(fpl.aux_names))))
    rng = np.random.default_rng(3)
    # measurements of road-like size; the ones the LQG reads grow from sample to
    # sample until the sum passes the force authority, while F_dl and z_s stay
    # small enough to keep the position loop linear (but for the last sample)
    # (the last output, the bump-stop force, is read by no block)
    scale = np.array([1.0, 1e-3, 1e-3, 1e3, 0.1, 0.1, 1e-3, 1e-2, 1e4, 1e3])
    grows = np.array([1, 1, 1, 0, 1, 1, 0, 1, 1, 0])
    clipped = pid_limited = 0
    for k in range(12):
        y = rng.standard_normal(len(plant.output_names)) * scale * (1 + 4 * k * grows)
        if k == 11:
            y[iz] = 0.5  # half a metre of error: the position loop saturates
        xc = rng.standard_normal(fpl.n_states) * 1e-3
        xi, xp, xl = (xc[part[b]] for b in ("impedance", "position", "lqg"))
        xi_next, z_sd, _ = blocks["impedance"](xi, y)
        y_hp = y.copy()
        y_hp[iz] = y[iz] - xc[i_w]  # high-pass = input minus its low-pass
        xp_next, f_pid, aux_pid = blocks["position"](xp, y_hp, z_sd)
        xl_next, f_lqg, _ = blocks["lqg"](xl, y)
        total = f_pid[0] + f_lqg[0]
        clipped += abs(total) > FORCE_AUTHORITY
        xc_next, u, aux = fpl(xc, y)
        # the same operations in another order: rounding ~1e-16 of forces ~1e5 N
        assert u[0] == pytest.approx(np.clip(total, -FORCE_AUTHORITY, FORCE_AUTHORITY),
                                     rel=1e-12, abs=1e-9)
        assert aux[aux_of["F_pid"]] == pytest.approx(f_pid[0], rel=1e-12, abs=1e-9)
        assert aux[aux_of["F_lqg"]] == pytest.approx(f_lqg[0], rel=1e-12, abs=1e-9)
        assert aux[aux_of["z_sd"]] == pytest.approx(z_sd[0], rel=1e-12, abs=1e-18)
        # (39): the position error is z_sd minus the washed-out body displacement
        assert aux[aux_of["position_error"]] == pytest.approx(z_sd[0] - y_hp[iz], rel=1e-12,
                                                              abs=1e-18)
        # saturated: the sum is clipped or the position loop is at its own limit
        pid_saturated = aux_pid[list(plain_labels(blocks["position"].aux_names)).index(
            "saturated")]
        assert aux[aux_of["saturated"]] == max(float(abs(total) > FORCE_AUTHORITY),
                                               pid_saturated)
        pid_limited += pid_saturated == 1.0
        want_next = np.empty(fpl.n_states)
        for b, nxt in (("impedance", xi_next), ("position", xp_next), ("lqg", xl_next)):
            want_next[part[b]] = nxt
        want_next[i_w] = a * xc[i_w] + (1 - a) * y[iz]
        np.testing.assert_allclose(xc_next, want_next, rtol=1e-12, atol=1e-15)
    assert 0 < clipped < 11  # both sides of the clip were exercised
    assert pid_limited == 1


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
    fpl = controller_rms(lin, d.margin_controller.linearize(), roughness="C", speed=10.0)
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
    from suspension_ocp.synthesis.kalman import discrete_kalman, road_velocity_intensity
    from suspension_ocp.synthesis.lqr import paper_lqr
    from suspension_ocp.synthesis.margins import loop_margins

    sys = plant.linearize()
    K = paper_lqr(sys, **build_design("lqr", ideal_force=True).spec.weights).K
    lqr_m = loop_margins(sys, build_design("lqr", ideal_force=True).margin_controller.linearize())
    ours = loop_margins(sys, build_design("lqg", ideal_force=True).margin_controller.linearize())
    # Recovery: the same margins to 1 % (the filter only adds estimation error).
    assert ours.gain_margin_upper_db == pytest.approx(lqr_m.gain_margin_upper_db, rel=0.01)
    assert ours.delay_margin_ms == pytest.approx(lqr_m.delay_margin_ms, rel=0.01)
    noise = {"suspension_deflection": 1e-2, "body_accel": 5.0, "body_velocity": 0.1,
             "wheel_velocity": 0.1}  # 100x the default sensor noise
    kf = discrete_kalman(sys, period=1e-3, process_noise=road_velocity_intensity("C", 10.0),
                         sensor_noise=noise)
    textbook = loop_margins(sys, _textbook_lqg(sys, K, kf), period=1e-3,
                            measurements=list(kf.sensors))
    assert textbook.closed_loop_stable
    assert textbook.gain_margin_upper_db < lqr_m.gain_margin_upper_db - 6.0
    assert textbook.disk_margin < lqr_m.disk_margin


def test_an_ill_conditioned_vehicle_fails_before_the_actuator_is_sized(monkeypatch):
    """A tire 1e12 N/m makes the passive Lyapunov solve of the weight search meaningless;
    the design must say so before sizing the actuator (whose bump integration of such a
    stiff car took a minute), so the sizing is replaced by a trap here."""
    import dataclasses

    from suspension_ocp.exceptions import SynthesisError
    from suspension_ocp.params import VehicleParams
    from suspension_ocp.studies import designs

    def trap(*args, **kwargs):
        raise AssertionError("the actuator was sized before the conditioning check")

    monkeypatch.setattr(designs, "size_actuator", trap)
    stiff = dataclasses.replace(VehicleParams.paper(), tire_stiffness=1e12)
    with pytest.raises(SynthesisError, match="ill-conditioned"):
        designs.build_design("lqr", vehicle=stiff, ideal_force=True)
