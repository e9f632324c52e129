"""Tests of suspension_ocp.road against ISO 8608 closed forms and scipy's Welch estimate.

Reference values are typed in from ISO 8608 and the paper's section 2.2, never
taken from the code: ``G_q(n0) = 16e-6 * 4^k m^3`` (class A = k 0), ``n0 = 0.1 1/m``,
``G_q(n) = G_q(n0) (n/n0)^-2``, the cosine bump (10).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import signal

from suspension_ocp.exceptions import RoadError
from suspension_ocp.road import (
    ISO8608_CLASSES,
    RoadProfile,
    bump_road,
    flat_road,
    iso8608_psd,
    iso8608_road,
    measured_road,
    road_from_name,
    road_roughness,
)

N0 = 0.1  # ISO 8608 reference spatial frequency (1/m)
ISO_GQ = {"A": 16e-6, "C": 256e-6, "E": 4096e-6}  # ISO 8608 geometric means (m^3)
SPEED = 10.0  # the paper's speed (m/s)
ROAD_LENGTH = 20_000.0  # m: 2000 s at 10 m/s, ~38 Welch segments of 1024 m
SEGMENT = 1024.0  # Welch segment length (m): bin width ~1e-3 1/m, 11 bins below 0.011 1/m
# Log-spaced band averages inside 0.011..2.83 1/m, inset by a few Welch bins at each
# edge so that the Hann main lobe (+-2 bins) does not straddle the spectral road's
# band edge.
EDGES = np.geomspace(0.015, 2.7, 9)


def iso_psd(n, gq):
    """ISO 8608 (8) with waviness 2, written out here independently of the code."""
    return gq * (np.asarray(n) / N0) ** -2.0


def welch_band_ratios(road, gq, *, alias=False):
    """Welch spatial PSD / reference in each EDGES band, with the tolerance per band.

    The Welch estimate averages K segments; a band average over m bins then has a
    relative standard error ~ 1/sqrt(K m) (Hann window and 50 % overlap raise it by
    ~1.3, so 5/sqrt(K m) is ~4 effective standard errors). 2 % is added for the
    bias that is not noise: the filtered-noise roll-off below f0 (f0^2/f^2 = 0.4 %
    at 0.015 1/m and 10 m/s) and the Hann smoothing of the convex 1/n^2 curve (<1 %).

    ``alias=True`` compares with the ISO spectrum folded at the spatial Nyquist
    frequency, sum_k G(|n + k/dx|) = G(n) (pi n dx / sin(pi n dx))^2 for a 1/n^2
    law: what point samples of a non-band-limited 1/n^2 process have.
    """
    dx = road.speed * road.dt
    nperseg = int(round(SEGMENT / dx))
    n, psd = signal.welch(road.height, fs=1.0 / dx, nperseg=nperseg)
    segments = (road.height.size - nperseg) // (nperseg // 2) + 1
    out = []
    for lo, hi in zip(EDGES[:-1], EDGES[1:], strict=True):
        m = (n >= lo) & (n < hi)
        ref = iso_psd(n[m], gq)
        if alias:
            ref = ref * (np.pi * n[m] * dx / np.sin(np.pi * n[m] * dx)) ** 2
        ratio = float(np.mean(psd[m] / ref))
        tol = 5.0 / math.sqrt(segments * m.sum()) + 0.02
        out.append((lo, hi, ratio, tol))
    return out


def assert_bands(bands, *, upto=np.inf):
    for lo, hi, ratio, tol in bands:
        if hi <= upto:
            assert abs(ratio - 1.0) < tol, f"band {lo:.3g}-{hi:.3g} 1/m: ratio {ratio:.3f}"


# ----------------------------------------------------------------------------- constants
def test_iso_classes_are_16e6_times_4_power_k():
    expected = {c: 16e-6 * 4**k for k, c in enumerate("ABCDEFGH")}
    assert set(ISO8608_CLASSES) == set(expected)
    for c, g in expected.items():
        assert ISO8608_CLASSES[c] == pytest.approx(g, rel=1e-15)
    assert road_roughness("C") == pytest.approx(256e-6, rel=1e-15)


@pytest.mark.parametrize("spelling", ["C", "c", "iso-c", "ISO-C", " iso-c "])
def test_road_roughness_spellings(spelling):
    assert road_roughness(spelling) == pytest.approx(256e-6, rel=1e-15)


def test_iso8608_psd_closed_form():
    # G_q(n0) at n0, and the -2 slope: a decade in n is a factor 100 in G.
    assert iso8608_psd(0.1, 256e-6) == pytest.approx(256e-6, rel=1e-14)
    assert iso8608_psd(1.0, 256e-6) == pytest.approx(2.56e-6, rel=1e-14)
    n = np.array([0.011, 2.83])
    np.testing.assert_allclose(iso8608_psd(n, 1e-3, waviness=1.5),
                               1e-3 * (n / 0.1) ** -1.5, rtol=1e-14)


# ----------------------------------------------------------------------------- PSD
@pytest.mark.parametrize("method", ["filtered-noise", "spectral"])
@pytest.mark.parametrize("road_class,seed", [("A", 11), ("C", 12), ("E", 13)])
def test_spatial_psd_matches_iso8608(road_class, seed, method):
    # dt = 0.01 s (the paper's step): spatial step 0.1 m, Nyquist 5 1/m.
    road = iso8608_road(road_class, speed=SPEED, duration=ROAD_LENGTH / SPEED, dt=1e-2,
                        seed=seed, method=method)
    gq = ISO_GQ[road_class]
    if method == "spectral":
        # Band-limited: no folding; (8) over the whole band.
        assert_bands(welch_band_ratios(road, gq))
    else:
        # Point samples of the 1/n^2 process: the folded ISO spectrum over the whole
        # band, and plain (8) wherever folding adds < 2 % (n dx < 0.078, n < 0.78 1/m).
        assert_bands(welch_band_ratios(road, gq, alias=True))
        assert_bands(welch_band_ratios(road, gq), upto=0.78)


def test_filtered_noise_psd_right_at_fine_step():
    # dt = 1e-3 s: spatial step 1 cm, folding adds 0.26 % at 2.83 1/m: plain (8)
    # holds over the whole band, with the same noise level as the dt = 1e-2 case.
    road = iso8608_road("C", speed=SPEED, duration=ROAD_LENGTH / SPEED, dt=1e-3, seed=21)
    assert_bands(welch_band_ratios(road, ISO_GQ["C"]))


def test_spectral_road_has_no_power_outside_band():
    road = iso8608_road("C", speed=SPEED, duration=2000.0, dt=1e-2, seed=3,
                        method="spectral")
    dx = SPEED * 1e-2
    n, psd = signal.welch(road.height, fs=1.0 / dx, nperseg=int(SEGMENT / dx))
    above = (n > 3.2) & (n < 4.8)
    # Hann side-lobe leakage from 0.4 1/m (400 bins) away is far below 1e-3 of (8).
    assert np.all(psd[above] < 1e-3 * iso_psd(n[above], 256e-6))


def test_spectral_rms_is_band_integral():
    # sigma^2 = int_{n1}^{n2} G_q(n0) (n/n0)^-2 dn = G_q(n0) n0^2 (1/n1 - 1/n2).
    n1, n2 = 0.011, 2.83
    expected = math.sqrt(256e-6 * N0**2 * (1 / n1 - 1 / n2))
    road = iso8608_road("C", speed=SPEED, duration=2000.0, dt=1e-2, seed=4,
                        method="spectral")
    # Relative SE of a sample variance over length L of a 1/n^2 band process is
    # sqrt(int G^2 dn / L) / int G dn ~ 1/sqrt(3 n1 L) = 3.9 % at L = 20 km; the RMS
    # has half of it; 4 SE = 8 %.
    assert np.sqrt(np.mean(road.height**2)) == pytest.approx(expected, rel=0.08)


def _harmonic_sum(road_class, speed, duration, dt, seed, band):
    """The spectral road by its definition: sum_k A_k cos(2 pi n_k x + phi_k).

    ``n_k = k dn`` inside the band, ``A_k = sqrt(2 G_q(n_k) dn)`` and the phases
    uniform on [0, 2 pi) from ``default_rng(seed)``, drawn in the order of ``k``;
    ``dn = 1 / (M dx)`` with ``M`` the power of two at least the record and at least
    16 harmonics per lower band edge (the generator's grid, documented in it).
    """
    dx = speed * dt
    t = np.arange(int(round(duration / dt)) + 1) * dt
    m = 1 << (max(t.size, math.ceil(16 / (band[0] * dx))) - 1).bit_length()
    dn = 1.0 / (m * dx)
    k = np.arange(1, m // 2)
    n = k * dn
    n = n[(n >= band[0]) & (n <= band[1])]
    amp = np.sqrt(2.0 * iso_psd(n, ISO_GQ[road_class]) * dn)
    phase = np.random.default_rng(seed).uniform(0.0, 2.0 * math.pi, size=n.size)
    x = speed * t
    return np.cos(2 * math.pi * np.outer(x, n) + phase) @ amp, n.size


def test_spectral_roads_of_other_grids_are_their_own_sums():
    """The harmonic grid is built once per grid: roads of another band, speed, step,
    class or length, interleaved and repeated, are each the sum of their harmonics."""
    cases = [("C", 10.0, 3.0, 0.005, 3, (0.011, 2.83)),
             ("C", 10.0, 3.0, 0.005, 3, (0.02, 2.0)),   # same grid, another band
             ("E", 10.0, 3.0, 0.005, 3, (0.011, 2.83)),  # another class
             ("C", 20.0, 1.5, 0.0025, 4, (0.011, 2.83)),  # the same dx, another record
             ("A", 25.0, 2.0, 0.002, 5, (0.011, 2.83))]
    sums = {case: _harmonic_sum(*case) for case in cases}
    for case in cases + cases[::-1]:
        road_class, speed, duration, dt, seed, band = case
        road = iso8608_road(road_class, speed=speed, duration=duration, dt=dt, seed=seed,
                            method="spectral", band=band)
        want, count = sums[case]
        assert road.metadata["n_harmonics"] == count
        # an FFT against a direct sum of a few thousand cosines: 1e-12 of the RMS
        scale = np.sqrt(np.mean(want**2))
        np.testing.assert_allclose(road.height, want, rtol=0, atol=1e-12 * scale)


# ----------------------------------------------------------------------------- OU exactness
def test_filtered_noise_stationary_variance_from_iso_integral():
    # The one-sided temporal PSD G_q(n0) n0^2 v / (f^2 + f0^2) integrates to
    # G_q(n0) n0^2 v pi / (2 f0): the variance of q(0) with stationary_start.
    f0 = 0.01
    expected = 256e-6 * N0**2 * SPEED * math.pi / (2 * f0)
    rng = np.random.default_rng(2024)
    n = 5000
    q0 = np.array([
        iso8608_road("C", speed=SPEED, duration=0.01, dt=0.01, rng=rng,
                     stationary_start=True).height[0] for _ in range(n)
    ])
    # Relative SE of a Gaussian sample variance: sqrt(2/n) = 2 %; 4 SE.
    assert np.var(q0) == pytest.approx(expected, rel=4 * math.sqrt(2 / n))


def test_filtered_noise_exact_at_a_step_where_euler_fails():
    # f0 = 5 Hz, dt = 0.05 s: 2 pi f0 dt = 1.57, Euler's 1 - 2 pi f0 dt = -0.57 would
    # give the wrong variance and correlation. The exact scheme keeps the stationary
    # variance pi G n0^2 v / (2 f0) and the lag-one correlation exp(-2 pi f0 dt).
    f0, dt, n = 5.0, 0.05, 100_000
    road = iso8608_road("C", speed=SPEED, duration=n * dt, dt=dt, seed=8,
                        cutoff_frequency=f0, stationary_start=True)
    q = road.height
    expected_var = 256e-6 * N0**2 * SPEED * math.pi / (2 * f0)
    rho = math.exp(-2 * math.pi * f0 * dt)
    # SE of the variance of an AR(1) sample: sqrt(2 (1 + rho^2) / ((1 - rho^2) n)) = 0.5 %.
    se = math.sqrt(2 * (1 + rho**2) / ((1 - rho**2) * n))
    assert np.var(q) == pytest.approx(expected_var, rel=5 * se)
    lag1 = np.corrcoef(q[:-1], q[1:])[0, 1]
    # SE of a lag-one correlation ~ sqrt((1 - rho^2) / n) = 0.3 %; 5 SE absolute.
    assert lag1 == pytest.approx(rho, abs=5 * math.sqrt((1 - rho**2) / n))


def test_filtered_noise_starts_at_zero_by_default():
    road = iso8608_road("C", speed=SPEED, duration=10.0, dt=0.01, seed=0)
    assert road.height[0] == 0.0
    assert road.time[0] == 0.0 and road.duration == pytest.approx(10.0, rel=1e-12)
    assert road.height.size == 1001


# ----------------------------------------------------------------------------- seeds, classes
@pytest.mark.parametrize("method", ["filtered-noise", "spectral"])
def test_rms_doubles_from_class_to_class(method):
    # G_q x4 per class, so RMS x2; with the same seed the noise is the same, so the
    # ratio is 2 up to rounding (1e-12 relative).
    rms = [np.sqrt(np.mean(iso8608_road(c, speed=SPEED, duration=50.0, dt=0.01, seed=5,
                                        method=method).height ** 2))
           for c in "ABCDEFGH"]
    np.testing.assert_allclose(np.array(rms[1:]) / np.array(rms[:-1]), 2.0, rtol=1e-12)


@pytest.mark.parametrize("method", ["filtered-noise", "spectral"])
def test_same_seed_same_road_different_seed_different_road(method):
    def make(**kw):
        return iso8608_road("C", speed=SPEED, duration=100.0, dt=0.01, method=method, **kw)

    a, b, c = make(seed=1), make(seed=1), make(seed=2)
    np.testing.assert_array_equal(a.height, b.height)
    np.testing.assert_array_equal(a.height, make(rng=np.random.default_rng(1)).height)
    # Independent roads: the increments are uncorrelated, |rho| < 5/sqrt(N).
    da, dc = np.diff(a.height), np.diff(c.height)
    assert abs(np.corrcoef(da, dc)[0, 1]) < 5 / math.sqrt(da.size)
    assert a.metadata["seed"] == 1
    assert make(rng=np.random.default_rng(1)).metadata["seed"] is None


def test_metadata_records_generation_and_is_json():
    road = iso8608_road("iso-e", speed=7.0, duration=5.0, dt=0.01, seed=9)
    meta = road.metadata
    assert road.name == "iso-e"
    assert meta["road_class"] == "E" and meta["method"] == "filtered-noise"
    assert meta["roughness_m3"] == pytest.approx(4096e-6, rel=1e-15)
    assert meta["cutoff_frequency_hz"] == 0.01 and meta["seed"] == 9
    back = RoadProfile.from_dict(json.loads(json.dumps(road.to_dict())))
    np.testing.assert_array_equal(back.height, road.height)
    assert back.speed == 7.0 and back.metadata == meta


# ----------------------------------------------------------------------------- bump
def test_bump_shape_closed_form():
    h, ell, onset, v, dt = 0.11, 0.6, 1.0, 10.0, 1e-3
    road = bump_road(height=h, length=ell, onset=onset, speed=v, duration=3.0, dt=dt)
    t, z = road.time, road.height
    end = onset + ell / v
    assert road.name == "bump"
    assert np.all(z[t < onset - 1e-12] == 0.0) and np.all(z[t > end + 1e-12] == 0.0)
    # Peak h at onset + l/(2v); the grid holds that instant to rounding.
    k = int(np.argmax(z))
    assert t[k] == pytest.approx(onset + ell / (2 * v), abs=dt / 2)
    assert z[k] == pytest.approx(h, rel=1e-9)
    # Continuity: |dz| <= max slope * dt = (h/2)(2 pi v / l) dt.
    assert np.max(np.abs(np.diff(z))) <= math.pi * h * v / ell * dt * (1 + 1e-9)
    # Lasts l/v: z = 0 at both ends, so the positive samples are the interior ones.
    support = t[z > 0]
    eps = 1e-9 * dt
    assert onset < support[0] <= onset + dt + eps
    assert end - dt - eps <= support[-1] < end
    # Area h l / (2 v) (s m). A raised cosine over whole grid periods: the trapezoid
    # rule is exact to rounding (1e-9 relative allows the off-grid end by 1 ulp).
    assert np.trapezoid(z, t) == pytest.approx(h * ell / (2 * v), rel=1e-9)


def test_bump_off_grid_area_and_equation_10():
    h, ell, v, dt, onset = -0.05, 0.9, 7.0, 2e-3, 0.3337
    road = bump_road(height=h, length=ell, onset=onset, speed=v, duration=1.0, dt=dt)
    tau = road.time - onset
    inside = (tau >= 0) & (tau <= ell / v)
    expected = np.where(inside, h / 2 * (1 - np.cos(2 * np.pi * v * tau / ell)), 0.0)
    np.testing.assert_allclose(road.height, expected, rtol=0, atol=1e-15)
    # Trapezoid error bound (b - a) dt^2 max|z''| / 12, max|z''| = (h/2)(2 pi v/l)^2.
    bound = (ell / v) * dt**2 * abs(h) / 2 * (2 * np.pi * v / ell) ** 2 / 12
    assert abs(np.trapezoid(road.height, road.time) - h * ell / (2 * v)) <= bound


def test_bump_at_zero_is_equation_10_as_printed():
    road = bump_road(onset=0.0, duration=0.2, dt=1e-3)
    t = road.time
    expected = np.where(t <= 0.06, 0.055 * (1 - np.cos(2 * np.pi * 10.0 * t / 0.6)), 0.0)
    np.testing.assert_allclose(road.height, expected, rtol=0, atol=1e-15)


# ----------------------------------------------------------------------------- flat
def test_flat_road_is_level_on_the_grid_up_to_duration():
    road = flat_road(2.0, 1e-3, speed=7.0)
    assert isinstance(road, RoadProfile) and road.name == "flat"
    # 0, 1 ms, ..., 2 s: 2001 samples, the last one at the duration.
    assert road.time.size == 2001
    np.testing.assert_allclose(road.time, np.arange(2001) * 1e-3, rtol=0, atol=1e-15)
    assert road.duration == pytest.approx(2.0, rel=1e-12)
    assert road.dt == pytest.approx(1e-3, rel=1e-12)
    assert road.speed == 7.0 and road.distance == pytest.approx(14.0, rel=1e-12)
    assert np.all(road.height == 0.0) and np.all(road.velocity() == 0.0)
    assert road.metadata == {"generator": "flat_road", "height_m": 0.0, "speed_m_s": 7.0,
                             "dt_s": 1e-3}
    back = RoadProfile.from_dict(json.loads(json.dumps(road.to_dict())))
    np.testing.assert_array_equal(back.time, road.time)
    assert back.name == "flat" and back.metadata == road.metadata


def test_flat_road_off_grid_duration_ends_at_the_last_step_below_it():
    # 12.5 ms at 1 ms: samples 0 .. 12 ms (13), not extended to 13 ms.
    road = flat_road(0.0125, 1e-3)
    assert road.time.size == 13 and road.duration == pytest.approx(0.012, rel=1e-12)
    assert road.speed == 10.0  # the paper's speed, documented default


# ----------------------------------------------------------------------------- measured
def _write_sine(path, *, d0=3.0, amp=0.02, wavelength=5.0, step=0.05, length=200.0,
                header=True):
    d = d0 + np.arange(int(length / step) + 1) * step
    z = amp * np.sin(2 * np.pi * d / wavelength)
    lines = (["# measured profile", "distance_m,height_m"] if header else [])
    lines += [f"{a:.10f},{b:.12e}" for a, b in zip(d, z, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return d, z


def test_measured_csv_round_trip(tmp_path):
    amp, lam, step, d0, v, dt = 0.02, 5.0, 0.05, 3.0, 10.0, 1e-3
    csv = tmp_path / "road.csv"
    _write_sine(csv, d0=d0, amp=amp, wavelength=lam, step=step)
    road = measured_road(csv, speed=v, dt=dt)
    k = 2 * np.pi / lam
    x = d0 + v * road.time
    assert road.name == "file:road.csv"
    assert road.duration == pytest.approx(200.0 / v, rel=1e-9)
    # Linear interpolation error <= max|z''| step^2 / 8 = amp k^2 step^2 / 8 (1e-5 m),
    # plus the 1e-12 m printed precision.
    np.testing.assert_allclose(road.height, amp * np.sin(k * x), rtol=0,
                               atol=amp * k**2 * step**2 / 8 + 1e-12)
    # The polyline's slope is a secant of one CSV segment: it differs from z'(x) by
    # at most max|z''| * step, times v for d/dt.
    vel = road.velocity()
    assert vel.size == road.time.size
    np.testing.assert_allclose(vel[:-1], amp * k * v * np.cos(k * x[:-1]), rtol=0,
                               atol=v * amp * k**2 * step)


def test_measured_road_duration_and_no_header(tmp_path):
    csv = tmp_path / "plain.csv"
    _write_sine(csv, header=False, length=20.0)
    road = measured_road(csv, speed=4.0, dt=0.01, duration=2.5)
    assert road.duration == pytest.approx(2.5, rel=1e-12) and road.time.size == 251


# ----------------------------------------------------------------------------- profile
def test_profile_properties_and_resample():
    t = np.arange(101) * 0.01
    road = RoadProfile(time=t, height=0.3 * t, speed=5.0, name="ramp")
    assert road.dt == pytest.approx(0.01, rel=1e-12)
    assert road.duration == pytest.approx(1.0, rel=1e-12)
    assert road.distance == pytest.approx(5.0, rel=1e-12)
    np.testing.assert_allclose(road.velocity(), 0.3, rtol=1e-9)
    fine = road.resample(0.001, 0.5)
    assert fine.time.size == 501
    np.testing.assert_allclose(fine.height, 0.3 * fine.time, rtol=0, atol=1e-15)
    with pytest.raises(ValueError):
        road.height[0] = 1.0  # stored read-only


def test_road_from_name():
    kw = dict(speed=10.0, duration=3.0, dt=0.01)
    # the bump lasts 0.06 s at 10 m/s: sampled at 1 ms (0.01 s would not resolve it)
    bump = road_from_name("bump", seed=0, **{**kw, "dt": 1e-3})
    assert bump.metadata["onset_s"] == 1.0 and bump.height.max() == pytest.approx(0.11)
    iso = road_from_name("iso-c", seed=4, **kw)
    np.testing.assert_array_equal(
        iso.height, iso8608_road("C", seed=4, **kw).height)


def test_road_from_name_file(tmp_path):
    csv = tmp_path / "r.csv"
    _write_sine(csv, length=50.0)
    a = road_from_name("file", road_file=csv, speed=10.0, duration=4.0, dt=0.01)
    b = road_from_name(f"file:{csv}", speed=10.0, duration=4.0, dt=0.01)
    np.testing.assert_array_equal(a.height, b.height)


# ----------------------------------------------------------------------------- errors
GOOD = dict(speed=10.0, duration=1.0, dt=0.01, seed=0)


def _iso(**over):
    kw = {**GOOD, **over}
    return lambda: iso8608_road("C", **kw)


def _bump(**over):
    return lambda: bump_road(**over)


BAD_CALLS = [
    (lambda: road_roughness("Z"), "road_class"),
    (lambda: road_roughness(3), "road_class"),
    (lambda: iso8608_road("iso-x", **GOOD), "road_class"),
    (_iso(speed=0.0), "speed"),
    (_iso(speed=-10.0), "speed"),
    (_iso(speed=float("nan")), "speed"),
    (_iso(speed=float("inf")), "speed"),
    (_iso(speed="10"), "speed"),
    (_iso(duration=0.0), "duration"),
    (_iso(duration=0.001), "duration"),  # shorter than one step
    (_iso(dt=-0.01), "dt"),
    (_iso(method="euler"), "method"),
    (_iso(cutoff_frequency=-1.0), "cutoff_frequency"),
    (_iso(cutoff_frequency=0.0, stationary_start=True), "stationary_start"),
    (_iso(stationary_start=1), "stationary_start"),
    (_iso(method="spectral", band=(2.0, 1.0)), "band"),
    (_iso(method="spectral", band=(0.0, 1.0)), "band"),
    (_iso(method="spectral", band="wide"), "band"),
    (_iso(method="spectral", dt=10.0, duration=100.0), "dt"),  # Nyquist < 0.011 1/m
    (_iso(seed=None), "rng"),  # neither rng nor seed
    (_iso(rng=np.random.default_rng(0)), "rng"),  # both
    (_iso(seed=None, rng=123), "default_rng"),
    (_iso(seed=None, rng=np.random.RandomState(0)), "rng"),
    (_iso(seed=-1), "seed"),
    (_iso(seed=1.5), "seed"),
    (lambda: iso8608_psd(0.0, 256e-6), "n"),
    (lambda: iso8608_psd(0.1, -1.0), "roughness"),
    (lambda: iso8608_psd(0.1, 1.0, waviness=0.0), "waviness"),
    (_bump(length=0.0), "length"),
    (_bump(onset=-1.0), "onset"),
    (_bump(speed=0.0), "speed"),
    (_bump(height=float("nan")), "height"),
    (_bump(dt=0.0), "dt"),
    (_bump(dt=0.01), "resolve the bump"),  # 6 samples over the 0.06 s bump
    (_bump(dt=0.1), "resolve the bump"),  # coarser than the bump: it would vanish
    (_bump(onset=2.99), "duration"),  # bump runs past the end
    (lambda: flat_road(0.0, 1e-3), "duration"),
    (lambda: flat_road(5e-4, 1e-3), "duration"),  # shorter than one step
    (lambda: flat_road(float("nan"), 1e-3), "duration"),
    (lambda: flat_road(1.0, -1e-3), "dt"),
    (lambda: flat_road(1.0, 1e-3, speed=0.0), "speed"),
    (lambda: road_from_name("gravel", speed=10.0, duration=1.0, dt=0.01), "name"),
    (lambda: road_from_name("file", speed=10.0, duration=1.0, dt=0.01), "road_file"),
    (lambda: road_from_name("iso-c", speed=10.0, duration=1.0, dt=0.01, seed=0,
                            road_file="x.csv"), "road_file"),
]


@pytest.mark.parametrize("call,word", BAD_CALLS)
def test_bad_input_raises_road_error(call, word):
    with pytest.raises(RoadError, match=word) as info:
        call()
    assert isinstance(info.value, ValueError)


def test_unknown_names_list_the_valid_ones():
    with pytest.raises(RoadError, match="A, B, C, D, E, F, G, H"):
        road_roughness("Z")
    with pytest.raises(RoadError, match="iso-a.*iso-h.*bump.*file"):
        road_from_name("gravel", speed=10.0, duration=1.0, dt=0.01)


T = np.arange(5) * 0.1
BAD_PROFILES = [
    (dict(time=T, height=np.zeros(4), speed=1.0), "same length"),
    (dict(time=T[:1], height=T[:1], speed=1.0), "at least 2"),
    (dict(time=T + 0.1, height=T, speed=1.0), "start at 0"),
    (dict(time=np.array([0, 0.1, 0.3, 0.4, 0.5]), height=T, speed=1.0), "uniform"),
    (dict(time=T[::-1], height=T, speed=1.0), "time"),
    (dict(time=T, height=np.array([0, np.nan, 0, 0, 0]), speed=1.0), "height"),
    (dict(time=T, height=T, speed=0.0), "speed"),
    (dict(time=T, height=T, speed=1.0, metadata={"x": np.zeros(2)}), "metadata"),
    (dict(time=T.reshape(1, 5), height=T.reshape(1, 5), speed=1.0), "1-D"),
]


@pytest.mark.parametrize("kw,word", BAD_PROFILES)
def test_bad_profile_raises(kw, word):
    with pytest.raises(RoadError, match=word):
        RoadProfile(**kw)


def test_resample_past_end_raises():
    road = RoadProfile(time=T, height=T, speed=1.0)
    with pytest.raises(RoadError, match="duration"):
        road.resample(0.01, 0.5)
    with pytest.raises(RoadError, match="dt"):
        road.resample(0.0)


BAD_CSV = [
    ("distance,height\n0,0\n1,abc\n", "line 3"),
    ("0,0\n1,0,5\n", "line 2: expected 2 columns"),
    ("0;0\n1;0\n", "line 1: expected 2 columns"),
    ("d,h\n0,0\n", "at least 2 data rows"),
    ("0,0\n1,nan\n2,0\n", "line 2: height"),
    ("0,0\n1,0\n1,0.1\n", "line 3: distance"),
    ("0,0\n2,0\n1,0.1\n", "line 3: distance"),
    ("d,h\nx,y\n0,0\n1,0\n", "line 2"),  # a second header line
    # Python's float() reads 1_000 as 1000: a typo that must not become a 1 km bump
    ("0,0\n1,1_000\n2,0\n", "line 2: cell '1_000'"),
    ("0,0\n1,0x10\n2,0\n", "line 2: cell '0x10'"),
    # a first data row with a typo is not a header: it is reported, not dropped
    ("0,0.O1\n1,0\n2,0\n", "line 1: cell '0.O1'"),
    ("# comment\nd,h\n0,0\n1,0.0l\n", "line 4: cell '0.0l'"),
]


@pytest.mark.parametrize("text,word", BAD_CSV)
def test_malformed_csv_names_file_and_line(tmp_path, text, word):
    csv = tmp_path / "bad.csv"
    csv.write_text(text)
    with pytest.raises(RoadError, match=word) as info:
        measured_road(csv, speed=1.0, dt=0.01)
    assert "bad.csv" in str(info.value)


def test_a_header_is_accepted_only_when_no_cell_is_a_number(tmp_path):
    csv = tmp_path / "ok.csv"
    csv.write_text("distance [m], height [m]\n0,0\n10,0.01\n")
    assert measured_road(csv, speed=10.0, dt=0.1).height[-1] == pytest.approx(0.01)
    csv.write_text("0,0\n10,0.01\n")  # no header at all: the first row is data
    assert measured_road(csv, speed=10.0, dt=0.1).height[-1] == pytest.approx(0.01)


def test_road_files_that_are_not_regular_utf8_files(tmp_path):
    with pytest.raises(RoadError, match="not a regular file"):
        measured_road("/dev/zero", speed=1.0, dt=0.01)  # would be read forever
    with pytest.raises(RoadError, match="folder"):
        measured_road(tmp_path, speed=1.0, dt=0.01)
    latin = tmp_path / "latin.csv"
    latin.write_bytes("distance,h\u00f6he\n0,0\n1,0\n".encode("latin-1"))
    with pytest.raises(RoadError, match="not UTF-8"):
        measured_road(latin, speed=1.0, dt=0.01)
    with pytest.raises(RoadError, match="path must be a str"):
        measured_road(3, speed=1.0, dt=0.01)


def test_measured_road_missing_file_and_too_long(tmp_path):
    with pytest.raises(RoadError, match="nothere.csv"):
        measured_road(tmp_path / "nothere.csv", speed=1.0, dt=0.01)
    csv = tmp_path / "short.csv"
    csv.write_text("0,0\n10,0.01\n")
    with pytest.raises(RoadError, match="duration"):
        measured_road(csv, speed=10.0, dt=0.01, duration=1.5)  # 10 m at 10 m/s = 1 s
    with pytest.raises(RoadError, match="speed"):
        measured_road(csv, speed=-1.0, dt=0.01)
