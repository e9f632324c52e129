"""The symbolic quarter car against hand-derived closed forms."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from suspension_ocp.exceptions import SuspensionOCPError
from suspension_ocp.models.linear import LinearSystem
from suspension_ocp.models.quarter_car import paper_printed_matrices, quarter_car


def hand_matrices(v):
    """A, B, E of (2) with tire damping, derived by hand from Newton's law."""
    ms, mu = v.sprung_mass, v.unsprung_mass
    ks, cs, kt, ct = v.suspension_stiffness, v.suspension_damping, v.tire_stiffness, v.tire_damping
    A = np.array([
        [0, 0, 1, -1],
        [0, 0, 0, 1],
        [-ks / ms, 0, -cs / ms, cs / ms],
        [ks / mu, -kt / mu, cs / mu, -(cs + ct) / mu],
    ])
    B = np.array([[0], [0], [1 / ms], [-1 / mu]])
    E = np.array([[0, 0], [0, -1], [0, 0], [0, ct / mu]])
    return A, B, E


def char_poly(v):
    """det(M s^2 + C s + K) of the 2-DOF system, expanded by hand (descending powers)."""
    ms, mu = v.sprung_mass, v.unsprung_mass
    ks, cs, kt, ct = v.suspension_stiffness, v.suspension_damping, v.tire_stiffness, v.tire_damping
    ps = np.array([ms, cs, ks])
    pu = np.array([mu, cs + ct, ks + kt])
    c = np.array([cs, ks])
    return np.polysub(np.polymul(ps, pu), np.polymul(c, c))


def test_linearisation_equals_hand_derivation(plant, vehicle):
    lin = plant.linearize()
    A, B, E = hand_matrices(vehicle)
    np.testing.assert_allclose(lin.A, A, rtol=1e-14, atol=0)
    np.testing.assert_allclose(lin.B, B, rtol=1e-14, atol=0)
    np.testing.assert_allclose(lin.E, E, rtol=1e-14, atol=0)


def test_outputs_match_equation_7_and_body_accel(plant, vehicle):
    lin = plant.linearize()
    A, B, E = hand_matrices(vehicle)
    i = lin.output_index("body_accel")
    np.testing.assert_allclose(lin.C[i], A[2], rtol=1e-14)
    np.testing.assert_allclose(lin.D[i], B[2], rtol=1e-14)
    j = lin.output_index("dynamic_tire_load")
    # (7): F_dl = k_t (z_u - z_r) + c_t (dz_u - dz_r)
    np.testing.assert_allclose(lin.C[j], [0, vehicle.tire_stiffness, 0, vehicle.tire_damping])
    np.testing.assert_allclose(lin.F[j], [0, -vehicle.tire_damping])


def test_printed_paper_matrices_differ_where_notes_say(plant, vehicle):
    printed = paper_printed_matrices(vehicle)
    A = plant.linearize().A
    # A_ps: the tire stiffness term has the wrong sign and tire damping is missing.
    assert printed["A_ps"][3, 1] == pytest.approx(-A[3, 1])
    assert printed["A_ps"][3, 3] != pytest.approx(A[3, 3])
    # A_as: suspension damping dropped from rows 3 and 4.
    assert printed["A_as"][2, 2] == 0.0 and A[2, 2] != 0.0
    # Rows that agree: kinematics and the spring terms of the body.
    np.testing.assert_allclose(printed["A_ps"][:3], A[:3])
    # The printed B_as has the opposite sign convention to (2) (+F_u on the body).
    np.testing.assert_allclose(printed["B_as"], -plant.linearize().B)


def test_poles_equal_roots_of_the_characteristic_polynomial(plant, vehicle):
    got = np.sort_complex(plant.linearize().poles())
    want = np.sort_complex(np.roots(char_poly(vehicle)))
    np.testing.assert_allclose(got, want, rtol=1e-9)


def test_natural_frequencies_and_damping_ratios(plant, vehicle):
    poles = plant.linearize().poles()
    upper = poles[poles.imag > 0]
    wn = np.abs(upper)
    zeta = -upper.real / wn
    order = np.argsort(wn)
    wn, zeta = wn[order], zeta[order]
    # Closed form of the damped 2-DOF system: roots of the quartic, as wn and zeta.
    roots = np.roots(char_poly(vehicle))
    ref = roots[roots.imag > 0]
    ref_wn = np.sort(np.abs(ref))
    np.testing.assert_allclose(wn, ref_wn, rtol=1e-9)
    # The body mode is lightly damped (about 2.5 %, docs/paper-reading.md) and near 2.5 Hz.
    assert 0.02 < zeta[0] < 0.03
    assert 2.3 < wn[0] / (2 * np.pi) < 2.7


def test_undamped_frequencies_closed_form(vehicle):
    v = dataclasses.replace(vehicle, suspension_damping=0.0, tire_damping=0.0)
    poles = quarter_car(v).linearize().poles()
    ms, mu, ks, kt = v.sprung_mass, v.unsprung_mass, v.suspension_stiffness, v.tire_stiffness
    # m_s m_u w^4 - (m_s (k_s + k_t) + m_u k_s) w^2 + k_s k_t = 0
    b = ms * (ks + kt) + mu * ks
    disc = np.sqrt(b**2 - 4 * ms * mu * ks * kt)
    w2 = np.array([(b - disc), (b + disc)]) / (2 * ms * mu)
    np.testing.assert_allclose(np.abs(poles.real), 0.0, atol=1e-9)
    np.testing.assert_allclose(np.sort(np.abs(poles.imag))[::2], np.sqrt(w2), rtol=1e-12)


def test_python_control_round_trip(plant):
    lin = plant.linearize()
    sys = lin.to_control()
    back = LinearSystem.from_control(sys, n_inputs=1)
    np.testing.assert_array_equal(back.A, lin.A)
    np.testing.assert_array_equal(back.E, lin.E)
    np.testing.assert_array_equal(back.F, lin.F)
    assert back.input_names == ("actuator_force",)


def test_select_outputs_and_bad_names(plant):
    lin = plant.linearize().select_outputs(["suspension_deflection", "body_accel [m/s^2]"])
    assert lin.output_names == ("suspension_deflection [m]", "body_accel [m/s^2]")
    with pytest.raises(SuspensionOCPError, match="valid outputs"):
        plant.linearize().select_outputs(["body_jerk"])
    with pytest.raises(SuspensionOCPError, match="operating point"):
        plant.linearize(x=np.zeros(3))
