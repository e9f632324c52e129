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
