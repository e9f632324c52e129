"""Tests of synthesis/loop_plants.py: the lagged car, the vehicle polytope, the force authority.

References: the frequency response of the car times the lag's closed form
``1 / (tau s + 1)``; bilinear interpolation of the box corners (the claim
that the box is the convex hull of its vertex plants); the cylinder's
envelope from Table 4's areas and pressures.
"""

from __future__ import annotations

import numpy as np
import pytest
from synthesis_reference import GRAVITY_N, passenger_car

from suspension_ocp.exceptions import SuspensionOCPError
from suspension_ocp.models.hydraulic.params import ActuatorParams
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.synthesis.loop_plants import (
    FORCE_DEMAND_INPUT,
    VehiclePolytope,
    actuator_force_authority,
    with_actuator_lag,
)


def _response(sys, w, row):
    n = sys.n_states
    X = np.linalg.solve(1j * w[:, None, None] * np.eye(n)[None] - sys.A[None],
                        np.broadcast_to(sys.B, (w.size, n, 1)))[:, :, 0]
    return X @ sys.C[row] + sys.D[row, 0]


def test_lag_multiplies_every_output_by_the_first_order_lag(plant):
    car = plant.linearize()
    tau = 1 / 300
    lag = with_actuator_lag(car, tau)
    assert lag.input_names == (FORCE_DEMAND_INPUT,)
    assert lag.state_names[-1] == car.input_names[0]
    assert lag.output_names == car.output_names
    assert np.all(lag.D == 0)  # no output reads the demand directly
    w = np.logspace(-1, 4, 200)
    for name in ("body_accel", "suspension_deflection", "dynamic_tire_load", "actuator_force"):
        i = car.output_index(name)
        np.testing.assert_allclose(_response(lag, w, i), _response(car, w, i) / (1j * w * tau + 1),
                                   rtol=1e-9, atol=1e-12 * np.abs(_response(car, w, i)).max())
    # the road enters as before; the lag state is not driven by it
    np.testing.assert_array_equal(lag.E[:-1], car.E)
    assert np.all(lag.E[-1] == 0)


def test_lag_rejects_bad_input(plant):
    car = plant.linearize()
    with pytest.raises(SuspensionOCPError, match="time_constant"):
        with_actuator_lag(car, -1.0)
    with pytest.raises(SuspensionOCPError, match="continuous"):
        with_actuator_lag(car.discretize(1e-3), 0.01)
    with pytest.raises(SuspensionOCPError, match="LinearSystem"):
        with_actuator_lag("car", 0.01)


def test_polytope_vertices_and_samples_stay_in_the_box(vehicle):
    poly = VehiclePolytope(vehicle)
    verts = poly.vertices()
    assert len(verts) == 4
    ms = sorted({v.sprung_mass for v in verts})
    kt = sorted({v.tire_stiffness for v in verts})
    np.testing.assert_allclose(ms, [0.7 * vehicle.sprung_mass, 1.3 * vehicle.sprung_mass])
    np.testing.assert_allclose(kt, [0.8 * vehicle.tire_stiffness, 1.2 * vehicle.tire_stiffness])
    rng = np.random.default_rng(3)
    for v in poly.sample(rng, 50):
        assert ms[0] <= v.sprung_mass <= ms[1] and kt[0] <= v.tire_stiffness <= kt[1]
        assert v.unsprung_mass == vehicle.unsprung_mass
    with pytest.raises(SuspensionOCPError, match="0 < low <= high"):
        VehiclePolytope(vehicle, sprung_mass_range=(1.3, 0.7))
    with pytest.raises(SuspensionOCPError, match="Generator"):
        poly.sample(0, 3)


def test_every_box_member_is_a_convex_combination_of_the_vertex_plants(vehicle):
    """The LMIs' convex-hull argument: A, B, C are affine in (1/m_s, k_t)."""
    poly = VehiclePolytope(vehicle)
    (f_lo, f_hi), (g_lo, g_hi) = poly.sprung_mass_range, poly.tire_stiffness_range
    verts = [quarter_car(poly.member(f, g)).linearize() for f in (f_lo, f_hi)
             for g in (g_lo, g_hi)]
    rng = np.random.default_rng(11)
    for f, g in rng.uniform([f_lo, g_lo], [f_hi, g_hi], size=(5, 2)):
        # bilinear weights of (1/m_s, k_t) in the box of its corners
        a = (1 / f - 1 / f_lo) / (1 / f_hi - 1 / f_lo)
        b = (g - g_lo) / (g_hi - g_lo)
        lam = [(1 - a) * (1 - b), (1 - a) * b, a * (1 - b), a * b]
        assert min(lam) >= 0 and abs(sum(lam) - 1) < 1e-12
        member = quarter_car(poly.member(f, g)).linearize()
        for M in ("A", "B", "C", "D"):
            mix = sum(lw * getattr(v, M) for lw, v in zip(lam, verts, strict=True))
            np.testing.assert_allclose(getattr(member, M), mix, rtol=1e-10,
                                       atol=1e-9 * np.abs(mix).max())


def test_force_authority_is_the_cylinders_headroom(vehicle):
    a = ActuatorParams.paper()
    for v in (vehicle, passenger_car()):
        f0 = a.static_load_share * v.sprung_mass * GRAVITY_N
        push = a.piston_area * a.supply_pressure - a.annulus_area * a.return_pressure - f0
        pull = a.annulus_area * a.supply_pressure - a.piston_area * a.return_pressure + f0
        assert actuator_force_authority(v, a) == pytest.approx(min(push, pull), rel=1e-12)
    # Table 4's truck: the 86 kN of params.DEFAULT_FORCE_AUTHORITY (86.2 kN in pull)
    assert actuator_force_authority(vehicle) == pytest.approx(86.2e3, rel=2e-3)
    # the light car on the same cylinder: only the pull headroom, about 35 kN
    assert actuator_force_authority(passenger_car()) == pytest.approx(35.4e3, rel=2e-3)
