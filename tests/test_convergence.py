"""The road forms of the convergence study: white velocity against the band-limited spectrum.

References are closed forms of the road models: the paper's (9) has a white
road velocity, so the velocity of its linearly interpolated samples has the
variance ``sigma^2 / dt`` (``sigma^2 = 2 pi^2 n0^2 G_q(n0) v``), growing without
bound as the step shrinks; the ISO 8608 spectrum (8) inside the band
``[n_lo, n_hi]`` has the finite velocity variance
``(2 pi v)^2 G_q(n0) n0^2 (n_hi - n_lo)`` at every fine enough step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from suspension_ocp.exceptions import SimulationError
from suspension_ocp.road import iso8608_road, road_roughness
from suspension_ocp.studies.convergence import decimated_road

N0 = 0.1  # 1/m, ISO 8608 reference spatial frequency
SPEED = 10.0  # m/s


def _velocity_variance(road) -> float:
    return float(np.var(np.diff(road.height) / np.diff(road.time)))


def test_paper_road_velocity_variance_grows_as_one_over_the_step():
    fine = iso8608_road("C", speed=SPEED, duration=60.0, dt=1e-3, seed=5)
    sigma2 = 2 * math.pi**2 * N0**2 * road_roughness("C") * SPEED
    for k in (1, 10):
        road = decimated_road(fine, k)
        dt = 1e-3 * k
        # sample variance of 60 000 / k increments: relative sd sqrt(2 k / 60000) <= 2 %
        assert _velocity_variance(road) == pytest.approx(sigma2 / dt, rel=0.06), k


def test_spectral_road_velocity_variance_is_finite_and_step_independent():
    lo, hi = 0.011, 2.83  # 1/m, the paper's band
    exact = (2 * math.pi * SPEED) ** 2 * road_roughness("C") * N0**2 * (hi - lo)
    fine_var, ratios = [], []
    for seed in range(6):
        fine = iso8608_road("C", speed=SPEED, duration=30.0, dt=1e-3, seed=seed,
                            method="spectral", band=(lo, hi))
        fine_var.append(_velocity_variance(fine))
        ratios.append(_velocity_variance(decimated_road(fine, 5)) / fine_var[-1])
    # one 30 s window of the harmonic sum scatters by about 4 % (the harmonics are not
    # orthogonal over it); the mean of six is within 3 % of the spectrum's integral
    assert np.mean(fine_var) == pytest.approx(exact, rel=0.03)
    # from 1 ms to 5 ms linear interpolation attenuates the top of the band (28 Hz) by
    # sinc^2(f dt): about 2 % of the band-averaged variance, and never a growth
    assert all(0.96 < q <= 1.0 for q in ratios), ratios


def test_decimation_keeps_the_realisation_and_refuses_bad_factors():
    fine = iso8608_road("C", speed=SPEED, duration=1.0, dt=1e-3, seed=2)
    coarse = decimated_road(fine, 4)
    assert np.array_equal(coarse.height, fine.height[::4])
    assert coarse.metadata["decimated_by"] == 4
    for bad in (0, 1.5, True):
        with pytest.raises(SimulationError, match="factor"):
            decimated_road(fine, bad)
