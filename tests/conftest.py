"""Shared fixtures: the paper's vehicle and plants, built once per session."""

from __future__ import annotations

import matplotlib
import pytest

matplotlib.use("Agg")

from suspension_ocp.models.quarter_car import quarter_car  # noqa: E402
from suspension_ocp.params import VehicleParams  # noqa: E402


@pytest.fixture(scope="session")
def vehicle() -> VehicleParams:
    return VehicleParams.paper()


@pytest.fixture(scope="session")
def plant(vehicle):
    return quarter_car(vehicle)
