"""The unilateral tire: it pushes, never pulls, and changes nothing while in contact."""

from __future__ import annotations

import numpy as np
import pytest

from suspension_ocp.control.passive import passive
from suspension_ocp.exceptions import ParameterError
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.road import bump_road, iso8608_road
from suspension_ocp.sim.simulate import simulate
from suspension_ocp.studies.designs import build_design


def test_contact_force_never_negative_and_the_wheel_flies(vehicle):
    p = quarter_car(vehicle, tire="unilateral")
    res = simulate(p, passive(p), bump_road(speed=10.0, duration=3.0, dt=1e-3))
    fdl = res.signal("dynamic_tire_load")
    static = vehicle.static_wheel_load
    # Contact force = static load - F_dl >= 0, to round-off.
    assert np.all(static - fdl >= -1e-9 * static)
    airborne = fdl >= static
    assert res.metrics["tire_lift_off_fraction"] == pytest.approx(np.mean(airborne))
    assert airborne.any()
    # In the air the wheel is in free flight under the suspension force only:
    # m_u ddz_u = f_susp - F - F_static (the deviation form of m_u ddz_u = f_susp - m_u g ...).
    v = vehicle
    i = np.flatnonzero(airborne)[len(np.flatnonzero(airborne)) // 2]
    f_susp = (v.suspension_stiffness * res.signal("suspension_deflection")[i]
              + v.suspension_damping * (res.signal("body_velocity")[i]
                                        - res.signal("wheel_velocity")[i]))
    ddz_u = np.gradient(res.signal("wheel_velocity"), res.time)[i]
    # Central difference of the 1 ms samples: O(dt^2) error on a ~100 m/s^2 signal.
    assert ddz_u == pytest.approx((f_susp - static) / v.unsprung_mass, rel=2e-2)


def test_identical_to_the_linear_tire_while_in_contact(vehicle):
    road = iso8608_road("A", speed=10.0, duration=5.0, dt=0.01, seed=3)
    lin = quarter_car(vehicle)
    uni = quarter_car(vehicle, tire="unilateral")
    # The same integrator and step for both (the default would integrate the linear car
    # exactly and the unilateral one with ROS2): RK4 agrees bit for bit; ROS2 to
    # round-off (its linear solve sees the two Jacobians' different sparsity).
    for integrator, rtol in (("rk4", 0.0), ("ros2", 1e-9)):
        a = simulate(lin, passive(lin), road, dt=1e-3, integrator=integrator)
        b = simulate(uni, passive(uni), road, dt=1e-3, integrator=integrator)
        assert a.metrics["tire_lift_off_fraction"] == 0.0
        scale = np.abs(a.outputs).max(axis=0)
        assert np.all(np.abs(a.outputs - b.outputs) <= rtol * scale)


def test_linear_tire_pulls_on_the_bump_where_the_unilateral_one_lets_go(vehicle):
    road = bump_road(speed=10.0, duration=3.0, dt=1e-3)
    lin = simulate(quarter_car(vehicle), passive(quarter_car(vehicle)), road)
    assert lin.signal("dynamic_tire_load").max() > vehicle.static_wheel_load  # pulls


def test_designs_and_errors(vehicle):
    d = build_design("fpl", tire="unilateral")
    assert "unilateral" in d.plant.name
    with pytest.raises(ParameterError, match="tire must be one of linear, unilateral"):
        quarter_car(vehicle, tire="pneumatic")
    with pytest.raises(ParameterError, match="tire must be one of"):
        build_design("lqr", tire="rigid")
