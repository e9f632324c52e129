"""Tests of synthesis/margin_floor.py: the guarantees of a sensitivity disk, the delay weight.

References: the textbook closed forms for ``|S| <= gamma`` (GM >= gamma /
(gamma - 1), PM >= 2 arcsin(1 / (2 gamma))), the symmetric disk margin's
(GM = (1 + a/2) / (1 - a/2), PM = 2 atan(a/2), Seiler et al. 2020), the
geometry of the Nyquist plane sampled point by point, and the delay
perturbation ``|e^{-j w theta} - 1|`` evaluated on a grid of delays.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from suspension_ocp.exceptions import SuspensionOCPError
from suspension_ocp.synthesis.margin_floor import (
    DEFAULT_FLOOR,
    MarginFloor,
    SensitivityDisk,
    delay_weight,
    delay_weight_gain,
)


@pytest.mark.parametrize("gamma", [1.2, 1.307, 1.5, 2.0, 4.0])
def test_peak_bound_gives_the_textbook_margins(gamma):
    g = SensitivityDisk.sensitivity_peak(gamma).guarantee()
    assert g.gain_margin_upper_db == pytest.approx(20 * math.log10(gamma / (gamma - 1)),
                                                   rel=1e-12)
    assert g.gain_margin_lower_db == pytest.approx(20 * math.log10(gamma / (gamma + 1)),
                                                   rel=1e-12)
    assert g.phase_margin_deg == pytest.approx(math.degrees(2 * math.asin(1 / (2 * gamma))),
                                               rel=1e-10)


@pytest.mark.parametrize("alpha", [0.3, 0.6645, 0.8284, 1.2])
def test_symmetric_disk_gives_the_disk_margin_formulas(alpha):
    g = SensitivityDisk.disk_margin(alpha).guarantee()
    gm = 20 * math.log10((1 + alpha / 2) / (1 - alpha / 2))
    assert g.gain_margin_upper_db == pytest.approx(gm, rel=1e-12)
    assert g.gain_margin_lower_db == pytest.approx(-gm, rel=1e-12)
    assert g.phase_margin_deg == pytest.approx(math.degrees(2 * math.atan(alpha / 2)), rel=1e-10)
    assert g.disk_margin == pytest.approx(alpha, rel=1e-12)


def test_disk_guarantee_matches_the_nyquist_plane_point_by_point():
    """Every L outside the excluded disk keeps |S - c| <= r, and no L inside does."""
    disk = DEFAULT_FLOOR.sensitivity_disk()
    a2, a1 = disk.excluded_interval()
    m, rho = (a1 + a2) / 2, (a1 - a2) / 2
    rng = np.random.default_rng(0)
    L = rng.uniform(-4, 2, 20000) + 1j * rng.uniform(-3, 3, 20000)
    inside_S = np.abs(1 / (1 + L) - disk.center) <= disk.radius
    outside_L = np.abs(L - m) >= rho
    assert np.mean(inside_S == outside_L) > 0.9995  # only points on the boundary may differ
    # the floor's segment and arc are in the excluded disk: the floor is guaranteed
    g = 10 ** (6 / 20)
    for point in (-g, -1 / g, np.exp(1j * math.radians(180 - 45)),
                  np.exp(1j * math.radians(180 + 45))):
        assert abs(point - m) <= rho * (1 + 1e-9)


def test_floor_disk_is_the_least_restrictive_one_that_guarantees_the_floor():
    floor = MarginFloor(gain_margin_db=6.0, phase_margin_deg=45.0)
    g = floor.sensitivity_disk().guarantee()
    assert g.gain_margin_upper_db >= 6.0 and g.gain_margin_lower_db <= -6.0 + 1e-6
    assert g.phase_margin_deg >= 45.0 - 1e-6
    # tight: the lower gain margin and the phase margin are met with equality
    assert g.gain_margin_lower_db == pytest.approx(-6.0, abs=1e-5)
    assert g.phase_margin_deg == pytest.approx(45.0, abs=1e-5)
    # a uniformly smaller exclusion disk (same centre) loses one of them
    d = floor.sensitivity_disk()
    a2, a1 = d.excluded_interval()
    m, rho = (a1 + a2) / 2, 0.99 * (a1 - a2) / 2
    s_hi, s_lo = 1 / (1 + m + rho), 1 / (1 + m - rho)
    small = SensitivityDisk(center=(s_hi + s_lo) / 2, radius=(s_hi - s_lo) / 2).guarantee()
    assert small.gain_margin_lower_db > -6.0 or small.phase_margin_deg < 45.0


@pytest.mark.parametrize("period", [None, 2e-4, 1e-3])
@pytest.mark.parametrize("delay", [2e-3, 5e-3])
def test_delay_weight_covers_every_delay_up_to_its_own(period, delay):
    w_max = math.pi / period * (1 - 1e-6) if period else 1e5
    w = np.logspace(-1, math.log10(w_max), 4000)
    theta = np.linspace(0.0, delay, 401)
    envelope = np.abs(np.exp(-1j * np.outer(w, theta)) - 1).max(axis=1)
    gain = delay_weight_gain(delay, w, period)
    assert np.all(gain >= envelope * (1 - 1e-12))
    # the weight is tight where it matters: |W| / (w tau) -> 1 at low frequency
    assert gain[0] / (w[0] * delay) == pytest.approx(1.0, rel=1e-6)
    # the state-space weight has that frequency response
    W = delay_weight(delay, period)
    z = 1j * w if period is None else np.exp(1j * w * period)
    resp = np.array([(W.C @ np.linalg.solve(zz * np.eye(1) - W.A, W.B))[0, 0] + W.D[0, 0]
                     for zz in z])
    np.testing.assert_allclose(np.abs(resp), gain, rtol=1e-9)


def test_floor_rejects_bad_values():
    with pytest.raises(SuspensionOCPError, match="gain_margin_db"):
        MarginFloor(gain_margin_db=0.0)
    with pytest.raises(SuspensionOCPError, match="phase_margin_deg"):
        MarginFloor(phase_margin_deg=95.0)
    with pytest.raises(SuspensionOCPError, match="delay_margin_ms"):
        MarginFloor(delay_margin_ms=-1.0)
    with pytest.raises(SuspensionOCPError, match="gamma"):
        SensitivityDisk.sensitivity_peak(0.9)
    with pytest.raises(SuspensionOCPError, match="radius"):
        SensitivityDisk(center=0.8, radius=0.5)
