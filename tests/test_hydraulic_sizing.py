"""Tests of the valve sizing from the study's bump.

References: the passive quarter car built here by hand and run with
``scipy.signal.lsim``, and the orifice law (11) at full spool in closed form.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy import signal

from suspension_ocp.exceptions import ParameterError
from suspension_ocp.models.hydraulic.chamber import operating_point
from suspension_ocp.models.hydraulic.params import ActuatorParams
from suspension_ocp.models.hydraulic.sizing import (
    bump_deflection_velocity,
    size_port_area_gradient,
)
from suspension_ocp.params import VehicleParams


@pytest.fixture(scope="module")
def act() -> ActuatorParams:
    return ActuatorParams.paper()


@pytest.fixture(scope="module")
def veh() -> VehicleParams:
    return VehicleParams.paper()


def test_valve_sized_for_the_bump(act, veh):
    # Independent reference: the passive quarter car built here by hand and run with
    # scipy.signal.lsim (input: the analytic road velocity of (10) at 10 m/s).
    ms, mu, ks, cs, kt, ct = 5580.0, 460.0, 5.8e6, 8.7e3, 1.96e6, 7.0e3
    a_mat = np.array([
        [0, 0, 1, -1],
        [0, 0, 0, 1],
        [-ks / ms, 0, -cs / ms, cs / ms],
        [ks / mu, -kt / mu, cs / mu, -(cs + ct) / mu],
    ])
    b_mat = np.array([[0.0], [-1.0], [0.0], [ct / mu]])
    c_mat = np.array([[0.0, 0.0, 1.0, -1.0]])
    t = np.arange(0.0, 1.06, 5e-6)
    om = 2 * np.pi * 10.0 / 0.6
    dzr = np.where(t <= 0.06, 0.055 * om * np.sin(om * t), 0.0)
    _, y, _ = signal.lsim((a_mat, b_mat, c_mat, np.zeros((1, 1))), dzr, t)
    v_ref = float(np.max(np.abs(y)))
    # lsim interpolates the input linearly over 5 us steps: error far below 1e-4.
    assert bump_deflection_velocity(veh) == pytest.approx(v_ref, rel=1e-4)
    # Closed form of (11) at full spool and p_s/2: w = A1 v / (C_d x_max sqrt(2 dp / rho)).
    w_ref = 5.67e-3 * v_ref / (0.7 * 2e-3 * math.sqrt(2 * 1.25e7 / 860))
    assert size_port_area_gradient(act, velocity=v_ref, pressure_drop=1.25e7) == pytest.approx(
        w_ref, rel=1e-12
    )
    # The default is that value rounded to three digits (0.0845 m): within 0.1 %.
    assert act.port_area_gradient == pytest.approx(w_ref, rel=1e-3)
    op = operating_point(veh, act)
    assert op.max_velocity == pytest.approx(v_ref, rel=1e-3)


def _lsim_peak_deflection_velocity(ms, mu, ks, cs, kt, ct, *, speed, height, length):
    # The passive quarter car (1) built by hand: state [z_s - z_u, z_u - z_r, dz_s, dz_u],
    # input the road velocity of the cosine bump (10), run 1 s past its end.
    a_mat = np.array([
        [0, 0, 1, -1],
        [0, 0, 0, 1],
        [-ks / ms, 0, -cs / ms, cs / ms],
        [ks / mu, -kt / mu, cs / mu, -(cs + ct) / mu],
    ])
    b_mat = np.array([[0.0], [-1.0], [0.0], [ct / mu]])
    c_mat = np.array([[0.0, 0.0, 1.0, -1.0]])
    dur = length / speed
    t = np.arange(0.0, dur + 1.0, 5e-6)
    om = 2 * np.pi * speed / length
    dzr = np.where(t <= dur, 0.5 * height * om * np.sin(om * t), 0.0)
    _, y, _ = signal.lsim((a_mat, b_mat, c_mat, np.zeros((1, 1))), dzr, t)
    return float(np.max(np.abs(y)))


def test_bump_velocity_of_another_car(veh):
    # The MathWorks quarter car (no tire damping) on a 0.05 m x 1 m bump at 5 m/s:
    # bump_deflection_velocity integrates the project's quarter-car model, which must
    # give the hand-built reference for any vehicle, not only Table 4's.
    car = dict(ms=300.0, mu=60.0, ks=16e3, cs=1000.0, kt=190e3, ct=0.0)
    v = dataclasses.replace(
        veh, sprung_mass=car["ms"], unsprung_mass=car["mu"], suspension_stiffness=car["ks"],
        suspension_damping=car["cs"], tire_stiffness=car["kt"], tire_damping=car["ct"],
    )
    ref = _lsim_peak_deflection_velocity(**car, speed=5.0, height=0.05, length=1.0)
    got = bump_deflection_velocity(v, speed=5.0, bump_height=0.05, bump_length=1.0)
    # lsim's linear input interpolation over 5 us against a 0.2 s bump: far below 1e-4.
    assert got == pytest.approx(ref, rel=1e-4)
    # A flat "bump" leaves the car at rest.
    assert bump_deflection_velocity(v, bump_height=0.0) == 0.0


def test_sizing_rejects_bad_input(act):
    with pytest.raises(ParameterError, match="speed and bump_length must be > 0"):
        bump_deflection_velocity(speed=0.0)
    with pytest.raises(ParameterError, match="bump_height >= 0"):
        bump_deflection_velocity(bump_height=-0.1)
    with pytest.raises(ParameterError, match="velocity and pressure_drop must be > 0"):
        size_port_area_gradient(act, velocity=1.0, pressure_drop=0.0)


# ------------------------------------------------------------ size_actuator

CAR = dict(sprung_mass=400.0, unsprung_mass=40.0, suspension_stiffness=20e3,
           suspension_damping=1500.0, tire_stiffness=200e3, tire_damping=0.0,
           travel_limit=0.1)
G = 9.80665  # m/s^2, standard gravity (ISO 80000-3)


def test_sizing_reproduces_table4_where_its_rules_apply(veh):
    """Table 4's cylinder follows the two rules (static load at the envelope's middle, the
    authority a stated multiple of it): sized for the paper's truck with Table 4's
    authority ratio (A1 + A2)/(A1 - A2) and pressure, the areas come within 0.7 % of
    Table 4's (its middle is 55.1 kN against the 54.7 kN weight) and n = A2/A1 exactly."""
    from suspension_ocp.models.hydraulic.sizing import size_actuator

    sized = size_actuator(veh)
    a = sized.actuator
    assert sized.authority_ratio == pytest.approx((5.67e-3 + 1.26e-3) / (5.67e-3 - 1.26e-3))
    assert a.area_ratio == pytest.approx(1.26e-3 / 5.67e-3, rel=1e-12)
    for got, table4 in ((a.piston_area, 5.67e-3), (a.annulus_area, 1.26e-3)):
        assert got == pytest.approx(table4, rel=0.008)
        assert got < table4  # the truck is 0.7 % lighter than the middle of Table 4's
    assert (a.supply_pressure, a.return_pressure) == (2.5e7, 0.0)
    # the stroke and the valve of Table 4's defaults follow too
    assert a.stroke == pytest.approx(0.25, rel=1e-12)  # 2 x (110 mm + 15 mm)
    assert a.port_area_gradient == pytest.approx(0.0845 * a.piston_area / 5.67e-3, rel=2e-3)


def test_sized_car_actuator_has_its_load_at_the_middle_and_the_stated_authority(veh):
    from suspension_ocp.models.hydraulic.sizing import check_actuator, size_actuator

    car = dataclasses.replace(veh, **CAR)
    sized = size_actuator(car, authority_ratio=2.0, supply_pressure=2.0e7)
    a = sized.actuator
    f0 = 400.0 * G
    push, pull = a.piston_area * 2.0e7, a.annulus_area * 2.0e7  # p_o = 0
    assert 0.5 * (push - pull) == pytest.approx(f0, rel=1e-12)  # middle of [-pull, push]
    assert 0.5 * (push + pull) == pytest.approx(2.0 * f0, rel=1e-12)  # the authority
    # the valve passes A1 times the passive car's peak deflection velocity on the
    # study's bump at full spool and half the supply pressure, by the orifice law (11)
    v = _lsim_peak_deflection_velocity(400.0, 40.0, 20e3, 1500.0, 200e3, 0.0, speed=10.0,
                                       height=0.11, length=0.6)
    q = 0.7 * a.port_area_gradient * a.spool_travel * math.sqrt(2 * 1.0e7 / 860.0)
    assert q == pytest.approx(a.piston_area * v, rel=1e-4)
    assert a.stroke == pytest.approx(2 * (0.1 + 0.015), rel=1e-12)
    # at the middle of the envelope the null bridge (p1 + p2 = p_s) and the force balance
    # A1 p1 - A2 p2 = F0 = (A1 - A2) p_s / 2 meet at p1 = p2 = p_s / 2: every land sees the
    # p_s/2 drop the valve was sized at (leakage moves it by ~1e-9 relative)
    op = operating_point(car, a)
    assert op.chamber_pressure_1 == pytest.approx(1.0e7, rel=1e-6)
    assert op.chamber_pressure_2 == pytest.approx(1.0e7, rel=1e-6)
    assert check_actuator(car, a) == ()
    assert any("A1 =" in n for n in sized.notes) and any("stroke" in n for n in sized.notes)


def test_check_actuator_flags_the_truck_cylinder_on_a_car_and_refuses_a_weak_one(veh):
    from suspension_ocp.models.hydraulic.sizing import check_actuator

    car = dataclasses.replace(veh, **CAR)
    problems = check_actuator(car, ActuatorParams.paper())
    # 141.75 kN push about a 3.92 kN load: 35 times the static load, load at 20 % of range
    assert any("push authority" in p and "35.1 x" in p for p in problems)
    assert any("20 % of the actuator's envelope" in p for p in problems)
    assert all("size_actuator(vehicle)" in p for p in problems)
    with pytest.raises(ParameterError, match="cannot carry the vehicle"):
        check_actuator(dataclasses.replace(veh, sprung_mass=2e4), ActuatorParams.paper())
    with pytest.raises(ParameterError, match="stroke 0.25 m is shorter than the travel"):
        check_actuator(dataclasses.replace(veh, travel_limit=0.2), ActuatorParams.paper())
    assert check_actuator(veh, ActuatorParams.paper()) == ()  # Table 4 fits its truck


def test_size_actuator_rejects_an_authority_that_leaves_no_rod(veh):
    from suspension_ocp.models.hydraulic.sizing import size_actuator

    with pytest.raises(ParameterError, match="authority_ratio must be > 1"):
        size_actuator(veh, authority_ratio=1.0)
    with pytest.raises(ParameterError, match="return_pressure must be < supply_pressure"):
        size_actuator(veh, supply_pressure=1e6, return_pressure=2e6)


def test_the_oil_spring_is_held_below_its_ratio_to_the_suspension():
    """Rule 5: a sized cylinder's oil spring beta (A1^2/V1 + A2^2/V2) at mid-stroke is at
    most OIL_SPRING_RATIO k_s (computed here from the areas and volumes); where the
    area-scaled dead volume already meets it (the paper's truck, 5.5 k_s), it is kept."""
    from suspension_ocp.models.hydraulic.sizing import END_CUSHION, OIL_SPRING_RATIO, size_actuator
    from suspension_ocp.studies.design_file import load_vehicle

    def oil_spring(a):
        return a.bulk_modulus * (a.piston_area ** 2 / a.chamber_volume_1
                                 + a.annulus_area ** 2 / a.chamber_volume_2)

    car = load_vehicle("car").vehicle
    a = size_actuator(car).actuator
    assert oil_spring(a) == pytest.approx(OIL_SPRING_RATIO * car.suspension_stiffness,
                                          rel=1e-9)
    half = car.travel_limit + END_CUSHION
    # the same dead volume in both chambers (one hose or accumulator volume each)
    assert a.chamber_volume_1 - a.piston_area * half == pytest.approx(
        a.chamber_volume_2 - a.annulus_area * half, rel=1e-12)
    truck = VehicleParams.paper()
    t = size_actuator(truck).actuator
    assert oil_spring(t) < OIL_SPRING_RATIO * truck.suspension_stiffness
    assert t.chamber_volume_1 - t.piston_area * (truck.travel_limit + END_CUSHION) == \
        pytest.approx(1.5e-4 / 5.67e-3 * t.piston_area, rel=1e-9)
