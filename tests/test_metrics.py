"""Metrics against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from suspension_ocp.exceptions import SimulationError
from suspension_ocp.metrics import decline_ratio, peak, rms, suspension_metrics


def test_rms_of_sine_is_amplitude_over_root_two():
    t = np.arange(0, 1.0, 1e-4)
    assert rms(3.0 * np.sin(2 * np.pi * 5 * t)) == pytest.approx(3.0 / np.sqrt(2), rel=1e-9)
    assert peak([-4.0, 1.0, 3.5]) == 4.0


def test_travel_and_lift_off():
    n = 1000
    defl = np.linspace(-0.05, 0.12, n)
    load = np.where(np.arange(n) < 100, 7e4, 0.0)
    m = suspension_metrics(body_accel=np.ones(n), suspension_deflection=defl,
                           dynamic_tire_load=load, travel_limit=0.11, static_wheel_load=6e4)
    assert m["max_travel"] == pytest.approx(0.12)
    assert m["travel_ok"] is False
    assert m["tire_lift_off_fraction"] == pytest.approx(0.1)
    assert m["rms_body_accel"] == 1.0


def test_decline_ratio_matches_table_5_definition():
    # Table 5: PS 0.5273, FPL 0.3028 -> 42.58 %
    assert decline_ratio(0.3028, 0.5273) == pytest.approx(42.58, abs=0.01)
    with pytest.raises(SimulationError):
        decline_ratio(1.0, 0.0)


def test_nan_and_mismatched_lengths_rejected():
    with pytest.raises(SimulationError, match="NaN"):
        rms([1.0, np.nan])
    with pytest.raises(SimulationError, match="same length"):
        suspension_metrics(body_accel=[1, 2], suspension_deflection=[1], dynamic_tire_load=[1],
                           travel_limit=0.1, static_wheel_load=1.0)


def test_saturation_fraction_and_time():
    n = 1000
    flags = np.zeros(n)
    flags[100:350] = 1.0
    m = suspension_metrics(body_accel=np.ones(n), suspension_deflection=np.zeros(n),
                           dynamic_tire_load=np.zeros(n), travel_limit=0.11,
                           static_wheel_load=6e4, saturated=flags, dt=1e-3)
    assert m["actuator_saturation_fraction"] == pytest.approx(0.25)
    assert m["actuator_saturation_time"] == pytest.approx(0.25)  # 250 samples of 1 ms
