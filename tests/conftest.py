"""Shared fixtures: the paper's vehicle and plants, built once per session."""

from __future__ import annotations

import os

# Small dense problems: multithreaded BLAS only adds overhead (6x on two cores).
# Must be set before numpy loads its BLAS; `make test` sets it too.
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import matplotlib  # noqa: E402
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


@pytest.fixture(scope="session")
def hplant():
    """The paper's vehicle with the valve-controlled cylinder (default actuator)."""
    from suspension_ocp.models.coupled import hydraulic_quarter_car

    return hydraulic_quarter_car()


@pytest.fixture(scope="session")
def step(hplant):
    """(dt, period): the designs' force-loop period and the plant step chosen for it."""
    from suspension_ocp.control.force_loop import force_loop
    from suspension_ocp.sim.steps import choose_step
    from suspension_ocp.studies.designs import FORCE_LOOP_GAIN, FORCE_LOOP_PERIOD

    loop = force_loop(hplant, k_p=FORCE_LOOP_GAIN, period=FORCE_LOOP_PERIOD)
    return choose_step(hplant, loop).dt, FORCE_LOOP_PERIOD
