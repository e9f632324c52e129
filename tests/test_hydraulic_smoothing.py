"""Tests of the C2 smoothing primitives (ramp, saturation, orifice root).

References: the exact functions ``max(x, 0)``, ``sqrt`` and the clip outside
the bands, continuity of value, slope and curvature at the band edges, and the
quintic's slope at zero in closed form.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from suspension_ocp.models.hydraulic.smoothing import signed_sqrt, smooth_clip, smooth_ramp


@pytest.mark.parametrize("width", [1e-5, 1.0, 3e6])
def test_smooth_ramp_is_c2_and_exact_outside(width):
    x = ca.SX.sym("x")
    r = smooth_ramp(x, width)
    f = ca.Function("f", [x], [r, ca.jacobian(r, x), ca.hessian(r, x)[0]])
    for s in (1.0 + 1e-9, 1.5, 7.0):
        v, d, h = (float(q) for q in f(s * width))
        assert v == s * width and d == 1.0 and h == 0.0  # exact branch
        v, d, h = (float(q) for q in f(-s * width))
        assert v == 0.0 and d == 0.0 and h == 0.0
    # Value, slope and curvature continuous at the band edges (from inside, 1e-9 in).
    for edge, (v_out, d_out) in ((1.0, (width, 1.0)), (-1.0, (0.0, 0.0))):
        v, d, h = (float(q) for q in f(edge * width * (1 - 1e-9)))
        assert v == pytest.approx(v_out, abs=1e-8 * width)
        assert d == pytest.approx(d_out, abs=1e-8)
        assert h * width == pytest.approx(0.0, abs=1e-8)
    grid = np.linspace(-2, 2, 401) * width
    vals = np.array([float(f(g)[0]) for g in grid])
    assert np.all(vals >= 0) and np.all(np.diff(vals) >= 0)  # nonnegative, monotone


def test_signed_sqrt_exact_odd_monotone():
    t = 1e6
    x = ca.SX.sym("x")
    s = signed_sqrt(x, t)
    f = ca.Function("f", [x], [s, ca.jacobian(s, x)])
    for dp in (1e6, 2.5e6, 1.2e7, 2.5e7):
        # Outside the laminar core the root is the exact orifice root.
        assert float(f(dp)[0]) == pytest.approx(math.sqrt(dp), rel=1e-15)
        assert float(f(-dp)[0]) == pytest.approx(-math.sqrt(dp), rel=1e-15)
    grid = np.linspace(-3e6, 3e6, 2001)
    vals = np.array([float(f(g)[0]) for g in grid])
    slopes = np.array([float(f(g)[1]) for g in grid])
    assert np.allclose(vals, -vals[::-1], rtol=0, atol=1e-9)  # odd
    assert np.all(slopes > 0) and np.all(np.isfinite(slopes))  # strictly increasing
    assert float(f(0.0)[1]) == pytest.approx(45 / 32 / math.sqrt(t), rel=1e-12)


def test_smooth_clip_never_beyond_limit():
    u = ca.SX.sym("u")
    f = ca.Function("f", [u], [smooth_clip(u, 2e-3, 4e-5)])
    grid = np.linspace(-1e-2, 1e-2, 4001)
    vals = np.array([float(f(g)) for g in grid])
    assert vals.max() <= 2e-3 and vals.min() >= -2e-3
    inside = np.abs(grid) <= 2e-3 - 4e-5
    assert np.array_equal(vals[inside], grid[inside])  # exact in the working range
