"""Frequency analysis (synthesis/frequency.py) against closed forms, python-control, scipy
Lyapunov equations and time simulations."""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np
import pytest
import scipy.linalg as sla

from suspension_ocp.exceptions import SuspensionOCPError
from suspension_ocp.models.linear import LinearSystem
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.params import VehicleParams
from suspension_ocp.road import ISO8608_BAND, ISO8608_N0, iso8608_road, road_roughness
from suspension_ocp.synthesis.closed_loop import discrete_closed_loop, road_input_form
from suspension_ocp.synthesis.frequency import (
    frequency_grid,
    frequency_response,
    invariant_points,
    loop_response,
    response_psd,
    road_displacement_psd,
    road_transmissibility,
    spectral_rms,
    weighted_spectral_rms,
)

TRUCK = VehicleParams.paper()
NO_TIRE_DAMPING = dataclasses.replace(TRUCK, tire_damping=0.0)


def _state_feedback_loop(lin: LinearSystem, K: np.ndarray) -> LinearSystem:
    """``u = -K x`` closed around ``lin`` in continuous time (no control input left); the
    road-height state of a velocity form gets no gain."""
    K = np.hstack([K, np.zeros((1, lin.n_states - K.shape[1]))])
    return dataclasses.replace(lin, A=lin.A - lin.B @ K, C=lin.C - lin.D @ K,
                               B=np.zeros((lin.n_states, 0)), D=np.zeros((lin.C.shape[0], 0)),
                               input_names=())


def _lqr_gain(lin: LinearSystem) -> np.ndarray:
    """Some stabilising full-state gain (weights on deflection, tire deflection, accel)."""
    Q, R = np.diag([1e6, 1e7, 1.0, 10.0]), np.array([[1e-8]])
    P = sla.solve_continuous_are(lin.A, lin.B, Q, R)
    return np.linalg.solve(R, lin.B.T @ P)


def _passive_closed_form(v: VehicleParams, s: np.ndarray) -> dict[str, np.ndarray]:
    """Quarter car (1)-(2) by hand: responses to the road height at ``s``."""
    ms, mu = v.sprung_mass, v.unsprung_mass
    ks, cs, kt, ct = (v.suspension_stiffness, v.suspension_damping, v.tire_stiffness,
                      v.tire_damping)
    delta = (ms * s**2 + cs * s + ks) * (mu * s**2 + (cs + ct) * s + ks + kt) - (cs * s + ks)**2
    zs = (cs * s + ks) * (ct * s + kt) / delta
    zu = (ms * s**2 + cs * s + ks) * (ct * s + kt) / delta
    return {"body_accel": s**2 * zs, "suspension_deflection": zs - zu,
            "dynamic_tire_load": (kt + ct * s) * (zu - 1.0)}


# --------------------------------------------------------------------- transmissibility


def test_passive_transmissibility_matches_the_closed_form_with_tire_damping():
    lin = quarter_car(TRUCK).linearize()
    w = frequency_grid(0.05, 200.0, 300)
    H = road_transmissibility(lin, w)
    ref = _passive_closed_form(TRUCK, 1j * w)
    for name, expected in ref.items():
        np.testing.assert_allclose(H[name], expected, rtol=1e-9, err_msg=name)
    assert H.input_name == "road_height [m]"


@pytest.mark.parametrize("form", ["velocity", "height"])
def test_road_input_forms_give_the_same_transmissibility(form):
    """The velocity form (j w H_v) and the height form agree with the pair (z_r, dz_r);
    the height form holds no improper tire-load row, so it is compared without it."""
    lin = quarter_car(TRUCK).linearize()
    w = frequency_grid(0.1, 100.0, 50)
    outputs = ["body_accel", "suspension_deflection"] + (
        ["dynamic_tire_load"] if form == "velocity" else [])
    pair = road_transmissibility(lin, w, outputs=outputs)
    single = road_transmissibility(road_input_form(lin, form), w, outputs=outputs)
    np.testing.assert_allclose(single.response, pair.response, rtol=1e-9)


def test_frequency_response_matches_python_control_continuous_and_discrete():
    lin = quarter_car(TRUCK).linearize()
    w = frequency_grid(0.1, 100.0, 40)
    K = _lqr_gain(lin)
    cont = _state_feedback_loop(road_input_form(lin, "velocity"), K)
    disc = discrete_closed_loop(road_input_form(lin, "velocity"), np.hstack([K, [[0.0]]]),
                                period=1e-3)
    for sys in (cont, disc):
        ours = frequency_response(sys, w, input="road_velocity")
        ss = control.ss(sys.A, sys.E, sys.C, sys.F, *(() if sys.period is None else
                                                      (sys.period,)))
        ref = control.frequency_response(ss, omega=w).complex[:, 0, :]  # python-control's
        scale = np.maximum(np.abs(ref).max(axis=1, keepdims=True), 1e-300)
        np.testing.assert_allclose(ours.response / scale, ref / scale, rtol=0, atol=1e-9)
        frd = ours.to_control()
        np.testing.assert_allclose(frd.omega, w)
        np.testing.assert_allclose(frd.complex[:, 0, :], ours.response)


# ----------------------------------------------------------------------- invariant points


@pytest.mark.parametrize("design", ["soft", "paper", "stiff", "lqr"])
def test_invariant_points_hold_for_any_suspension_without_tire_damping(design):
    """With c_t = 0: |body accel / z_r| = k_t / m_s at sqrt(k_t / m_u) and
    |deflection / z_r| = (m_s + m_u) / m_s at sqrt(k_t / (m_s + m_u)), whatever the
    suspension (derivation in the module notes)."""
    v = NO_TIRE_DAMPING
    ms, mu, kt = v.sprung_mass, v.unsprung_mass, v.tire_stiffness
    if design in ("soft", "stiff"):
        f = 0.1 if design == "soft" else 10.0
        v = dataclasses.replace(v, suspension_stiffness=f * v.suspension_stiffness,
                                suspension_damping=f * 3 * v.suspension_damping)
    lin = quarter_car(v).linearize()
    sys = _state_feedback_loop(lin, _lqr_gain(lin)) if design == "lqr" else lin
    # the closed forms, written out here rather than read from the code
    expected = {"body_accel [m/s^2]": (math.sqrt(kt / mu), kt / ms),
                "suspension_deflection [m]": (math.sqrt(kt / (ms + mu)), (ms + mu) / ms)}
    points = invariant_points(v)
    assert {p.output for p in points} == set(expected)
    for p in points:
        w0, mag = expected[p.output]
        assert p.exact
        assert p.omega == pytest.approx(w0, rel=1e-12)
        assert p.magnitude == pytest.approx(mag, rel=1e-12)
        H = road_transmissibility(sys, [w0], outputs=[p.output])
        assert abs(H.response[0, 0]) == pytest.approx(mag, rel=1e-9)


def test_invariant_points_are_not_invariant_elsewhere():
    """The property is specific: an octave away a softer suspension does change |H|."""
    base = quarter_car(NO_TIRE_DAMPING).linearize()
    soft = quarter_car(dataclasses.replace(
        NO_TIRE_DAMPING, suspension_stiffness=0.1 * NO_TIRE_DAMPING.suspension_stiffness,
        suspension_damping=0.3 * NO_TIRE_DAMPING.suspension_damping)).linearize()
    for p in invariant_points(NO_TIRE_DAMPING):
        for factor in (0.5, 2.0):
            a = road_transmissibility(base, [factor * p.omega], outputs=[p.output]).response
            b = road_transmissibility(soft, [factor * p.omega], outputs=[p.output]).response
            assert abs(abs(a[0, 0]) / abs(b[0, 0]) - 1) > 0.05, (p.output, factor)


def test_tire_damping_makes_the_points_approximate():
    assert not any(p.exact for p in invariant_points(TRUCK))


# ----------------------------------------------------------------------------- PSD, RMS


def test_road_psd_is_iso8608_seen_at_speed():
    """G_z(f) = G_q(n0) (n / n0)^-2 / v with n = f / v (ISO 8608, waviness 2)."""
    f = np.array([0.5, 2.0, 10.0])
    gq, v = road_roughness("C"), 15.0
    np.testing.assert_allclose(road_displacement_psd(f, "C", v),
                               gq * (f / v / ISO8608_N0) ** -2 / v, rtol=1e-12)


def _velocity_only(sys: LinearSystem) -> LinearSystem:
    """The road-velocity column of a linearised plant (the road height enters no state and
    none of the three outputs here): a stable system driven by the white road velocity."""
    j = sys.disturbance_index("road_velocity")
    return dataclasses.replace(sys, E=sys.E[:, [j]], F=sys.F[:, [j]],
                               disturbance_names=(sys.disturbance_names[j],))


def _lyapunov_rms(A, e, c, s0):
    P = sla.solve_continuous_lyapunov(A, -np.outer(e, e) * s0 / 2.0)
    return float(np.sqrt(c @ P @ c))


@pytest.mark.parametrize("design", ["passive", "lqr"])
def test_spectral_rms_matches_the_continuous_lyapunov_equation(design):
    """White road velocity, one-sided S0 = (2 pi n0)^2 G_q(n0) v: the RMS from the PSD
    integral (0.001 Hz .. 1 MHz, 40000 points) is the Lyapunov RMS to 0.2 % (the band's
    truncation and the trapezoidal rule; the LQR's body acceleration PSD falls as 1/f^2
    only, so a band to 1 kHz would miss 1.6 %). No tire damping: the tire load is finite."""
    v, speed = NO_TIRE_DAMPING, 10.0
    lin = _velocity_only(quarter_car(v).linearize())
    sys = _state_feedback_loop(lin, _lqr_gain(lin)) if design == "lqr" else dataclasses.replace(
        lin, B=np.zeros((lin.n_states, 0)), D=np.zeros((lin.C.shape[0], 0)), input_names=())
    s0 = (2 * math.pi * ISO8608_N0) ** 2 * road_roughness("C") * speed
    w = frequency_grid(1e-3, 1e6, 40000)
    H = road_transmissibility(sys, w)
    psd = response_psd(H, "C", speed)
    assert len(H.output_names) == 3
    for name in H.output_names:
        c = sys.C[sys.output_index(name)]
        ref = _lyapunov_rms(sys.A, sys.E[:, 0], c, s0)
        assert spectral_rms(psd[name], H.frequency_hz) == pytest.approx(ref, rel=2e-3), name


def test_spectral_rms_matches_the_discrete_lyapunov_equation():
    """A sampled LQR loop (1 ms), the road velocity held over each period: a white
    sequence of variance S0 / (2 T) whose one-sided PSD is S0 up to the Nyquist frequency,
    so the PSD integral over 0 .. 1/(2T) is the discrete Lyapunov variance."""
    v, speed, T = NO_TIRE_DAMPING, 10.0, 1e-3
    lin = quarter_car(v).linearize()
    loop = discrete_closed_loop(_velocity_only(lin), _lqr_gain(lin), period=T)
    s0 = (2 * math.pi * ISO8608_N0) ** 2 * road_roughness("C") * speed
    var_w = s0 / (2 * T)
    P = sla.solve_discrete_lyapunov(loop.A, np.outer(loop.E[:, 0], loop.E[:, 0]) * var_w)
    f = np.concatenate([np.logspace(-4, 0, 2000, endpoint=False),
                        np.linspace(1.0, 0.5 / T * (1 - 1e-9), 40000)])
    H = road_transmissibility(loop, 2 * math.pi * f,
                              outputs=["body_accel", "suspension_deflection",
                                       "dynamic_tire_load"])
    psd = response_psd(H, "C", speed)
    for name in H.output_names:
        i = loop.output_index(name)
        c, fw = loop.C[i], loop.F[i, 0]
        ref = math.sqrt(c @ P @ c + fw**2 * var_w)
        assert spectral_rms(psd[name], H.frequency_hz) == pytest.approx(ref, rel=2e-3), name


def test_spectral_rms_matches_a_time_simulation():
    """The passive car on a 240 s ISO class C road (spectral generator: the PSD (8) inside
    0.011 .. 2.83 1/m, nothing outside) against the PSD integral over the same band.
    Ten seeds (10-19) gave ratios within 0.984 .. 1.016; 4 % leaves room for any seed."""
    from suspension_ocp.control.passive import passive
    from suspension_ocp.sim.simulate import simulate
    from suspension_ocp.studies.design_file import load_vehicle

    car = load_vehicle("car").vehicle
    plant = quarter_car(car)
    speed = 10.0
    w = frequency_grid(ISO8608_BAND[0] * speed, ISO8608_BAND[1] * speed, 6000)
    H = road_transmissibility(plant.linearize(), w)
    psd = response_psd(H, "C", speed)
    road = iso8608_road("C", speed=speed, duration=240.0, dt=1e-3, seed=3, method="spectral")
    metrics = simulate(plant, passive(plant), road, dt=1e-3).compute_metrics((5.0, 240.0))
    for name in H.output_names:
        rms = spectral_rms(psd[name], H.frequency_hz)
        assert metrics["rms_" + name.split(" [")[0]] == pytest.approx(rms, rel=0.04), name
    # ISO 2631-1 a_w: the PSD weighted by |Wk|^2 against the time series through the
    # discrete Wk filter (comfort/), the same run; the road has nothing outside the band
    aw = weighted_spectral_rms(psd["body_accel [m/s^2]"], H.frequency_hz)
    assert metrics["rms_weighted_body_accel"] == pytest.approx(aw, rel=0.04)
    assert aw < 0.9 * metrics["rms_body_accel"]  # the weighting removes some of it


# ---------------------------------------------------------------------------------- loops


def test_loop_response_matches_python_control_and_its_margins():
    lin = quarter_car(TRUCK).linearize()
    K = _lqr_gain(lin)
    w = frequency_grid(0.1, 100.0, 400)
    lp = loop_response(lin, K, w)
    L_ref = control.ss(lin.A, lin.B, K, 0)(1j * w)  # L = K (sI - A)^-1 B
    np.testing.assert_allclose(lp.loop, L_ref, rtol=1e-9)
    np.testing.assert_allclose(lp.sensitivity, 1 / (1 + L_ref), rtol=1e-9)
    gm, pm, _, _, wpc, wgc = control.stability_margins(control.ss(lin.A, lin.B, K, 0))
    assert lp.margins.phase_margin_deg == pytest.approx(abs(pm), rel=1e-3)
    # at the gain crossover |L| = 1 on the grid's neighbours
    i = np.searchsorted(lp.omega, lp.margins.gain_crossover_frequency)
    assert np.abs(lp.loop[i - 1]) >= 1 >= np.abs(lp.loop[i]) or \
        np.abs(lp.loop[i - 1]) <= 1 <= np.abs(lp.loop[i])


# ---------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("call, match", [
    (lambda: frequency_grid(10.0, 1.0), "f_max"),
    (lambda: frequency_grid(1.0, 600.0, period=1e-3), "Nyquist"),
    (lambda: frequency_grid(1.0, 10.0, 1), "n must"),
    (lambda: road_transmissibility("plant", [1.0]), "LinearSystem"),
    (lambda: road_transmissibility(quarter_car().linearize(), [-1.0]), "omega"),
    (lambda: frequency_response(quarter_car().linearize(), [1.0], input="wind"), "wind"),
    (lambda: road_displacement_psd([1.0], "Z", 10.0), "Z"),
    (lambda: spectral_rms([1.0, 2.0], [1.0]), "same length"),
    (lambda: invariant_points("truck"), "VehicleParams"),
])
def test_bad_input_is_refused_with_a_typed_error(call, match):
    with pytest.raises(SuspensionOCPError, match=match):
        call()
