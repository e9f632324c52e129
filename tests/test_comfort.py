"""ISO 2631-1 comfort: the weightings against the standard's tables, the discrete filter
against the analog one and a continuous-time simulation, the indicators against closed
forms, and the comfort keys of a simulation against an independent computation.

References, all from outside the code under test:

* ISO 2631-1:1997 Table 3, the principal weightings Wk and Wd, factors x 1000 at the
  nominal one-third-octave centres 0.5-80 Hz (typed below as printed; the same
  numbers are carried by many open-source vibration tools).
* ISO 8041-1:2017 Annex B, Tables B.3 (Wd) and B.8 (Wk): the design-goal factors
  (4 significant figures) and phases at the exact centres 10^(n/10) Hz, as
  transcribed in the phonometry project (jmrplens/phonometry,
  tests/reference_data/vibration.py).
* scipy.signal.lsim: the analog sections simulated in continuous time.
* Closed forms of a sine: RMS A/sqrt(2), VDV (3 A^4 T / 8)^(1/4), crest factor sqrt(2).

No independent ISO 2631 package installs here (phonometry needs Python 3.13), so
these are the references.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import signal

import suspension_ocp as so
from suspension_ocp import comfort
from suspension_ocp.cli import main
from suspension_ocp.exceptions import ParameterError, SimulationError
from suspension_ocp.metrics import METRIC_UNITS
from suspension_ocp.road import bump_road, flat_road, iso8608_road

# ISO 2631-1:1997 Table 3, one-third-octave nominal centres (Hz) and factors x 1000.
TABLE3_F = (0.5, 0.63, 0.8, 1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0, 10.0,
            12.5, 16.0, 20.0, 25.0, 31.5, 40.0, 50.0, 63.0, 80.0)
TABLE3_WK = (418, 459, 477, 482, 484, 494, 531, 631, 804, 967, 1039, 1054, 1036, 988,
             902, 768, 636, 513, 405, 314, 246, 186, 132)
TABLE3_WD = (853, 944, 992, 1011, 1008, 968, 890, 776, 642, 512, 409, 323, 253, 212,
             161, 125, 100, 80.0, 63.2, 49.4, 38.8, 29.5, 21.1)
# Table 3 prints 212 for Wd at 10 Hz, off its neighbours' smooth -6 dB/octave and
# 4.9 % off the standard's own Annex A filter; ISO 8041-1 Table B.3 gives 0.2017 at
# 10 Hz (n = 10 below). The test reads the entry as 202.
WD_10HZ_ERRATUM = 202

# ISO 8041-1:2017 Annex B at f = 10^(n/10) Hz, n = -3 .. 19 (0.501 .. 79.4 Hz).
ANNEX_B_N = tuple(range(-3, 20))
ANNEX_B = {
    "Wk": (  # Table B.8: factor, phase (deg)
        (0.4188, 0.4588, 0.4767, 0.4825, 0.4846, 0.4935, 0.5308, 0.6335, 0.8071, 0.9648,
         1.039, 1.054, 1.037, 0.9884, 0.8989, 0.7743, 0.6373, 0.5103, 0.4031, 0.316,
         0.2451, 0.1857, 0.1339),
        (74.54, 59.44, 47.96, 40.06, 35.55, 34.48, 36.45, 37.98, 32.73, 20.35, 6.309,
         -6.841, -19.73, -33.3, -47.62, -61.84, -75.03, -87.02, -98.35, -109.9, -122.7,
         -137.6, -155.2),
    ),
    "Wd": (  # Table B.3
        (0.854, 0.9443, 0.9914, 1.011, 1.007, 0.9707, 0.8913, 0.7733, 0.6398, 0.5143,
         0.4081, 0.3226, 0.255, 0.2017, 0.1597, 0.1266, 0.1004, 0.07958, 0.06299, 0.04965,
         0.03872, 0.02946, 0.0213),
        (62.84, 44.21, 27.86, 13.09, -1.131, -15.55, -30.06, -43.71, -55.44, -64.89,
         -72.34, -78.34, -83.39, -87.9, -92.2, -96.59, -101.3, -106.8, -113.3, -121.3,
         -131.4, -144.4, -160.6),
    ),
}


def _half_unit_of_last_digit(x: float) -> float:
    """Print rounding of a value given to 4 significant figures."""
    return 0.5 * 10.0 ** (math.floor(math.log10(abs(x))) - 3)


@pytest.mark.parametrize(("name", "table"), [("Wk", TABLE3_WK), ("Wd", TABLE3_WD)])
def test_analog_weighting_is_within_one_percent_of_iso_2631_table_3(name, table):
    table = np.array(table, dtype=float) / 1000
    if name == "Wd":
        i = TABLE3_F.index(10.0)
        # the misprint, kept visible: the printed 212 is far from the filter
        assert abs(comfort.weighting_response(10.0, "Wd")) == pytest.approx(0.212, rel=0.05)
        assert abs(abs(comfort.weighting_response(10.0, "Wd")) / 0.212 - 1) > 0.04
        table[i] = WD_10HZ_ERRATUM / 1000
    got = np.abs(comfort.weighting_response(np.array(TABLE3_F), name))
    # 1 % (0.086 dB): the bound; the table's own rounding to 3 figures
    # is up to 0.4 % (132 at 80 Hz), so this leaves 0.6 % for the filter.
    np.testing.assert_allclose(got, table, rtol=0.01)


@pytest.mark.parametrize("name", ["Wk", "Wd"])
def test_analog_weighting_reproduces_iso_8041_annex_b_factors_and_phases(name):
    factors, phases = ANNEX_B[name]
    f = 10.0 ** (np.array(ANNEX_B_N) / 10)
    h = comfort.weighting_response(f, name)
    for fi, hi, factor, phase in zip(f, h, factors, phases):
        # within the 4-figure print rounding, plus 1e-9 for the arithmetic
        assert abs(abs(hi) - factor) <= _half_unit_of_last_digit(factor) + 1e-9, fi
        assert abs(math.degrees(np.angle(hi)) - phase) <= _half_unit_of_last_digit(phase) + 1e-9
    # DC is blocked (the 0.4 Hz high-pass) and the response falls as f^-3 far above
    # 100 Hz: Wk keeps the transition's 1/s and the low-pass's 1/s^2.
    assert comfort.weighting_response(0.0, name) == 0
    ratio = abs(comfort.weighting_response(4000.0, name) / comfort.weighting_response(2000.0, name))
    assert ratio == pytest.approx(1 / 8, rel=0.01)


def test_transfer_function_is_the_product_of_the_sections():
    f = np.geomspace(0.05, 500.0, 300)
    for name in ("Wk", "Wd"):
        num, den = comfort.weighting_transfer_function(name)
        h = signal.freqs(num, den, 2 * np.pi * f)[1]
        np.testing.assert_allclose(h, comfort.weighting_response(f, name), rtol=1e-9)
    assert [s[0] for s in comfort.weighting_sections("Wk")] == [
        "high-pass", "low-pass", "transition", "upward step"]
    assert len(comfort.weighting_sections("Wd")) == 3  # Wd has no upward step
    num, den = comfort.weighting_transfer_function("Wk")
    assert (len(num) - 1, len(den) - 1) == (5, 8)


# Measured max |H_d / H - 1| over 0.5-80 Hz (docs/comfort.md), and the bound tested.
DISCRETE_BOUNDS = {1e-4: 1e-5, 2e-4: 5e-5, 5e-4: 3e-4, 1e-3: 1e-3, comfort.MAX_STEP: 0.01}


@pytest.mark.parametrize("name", ["Wk", "Wd"])
@pytest.mark.parametrize("dt", sorted(DISCRETE_BOUNDS))
def test_discrete_filter_follows_the_analog_one_at_the_package_steps(name, dt):
    filt = comfort.discrete_weighting(dt, weighting=name)
    # a grid of its own (with the table's centres), not the one the design checked
    f = np.union1d(np.geomspace(0.5, 80.0, 777), TABLE3_F)
    h_d = signal.sosfreqz(filt.sos, worN=f, fs=1 / dt)[1]
    err = np.max(np.abs(h_d / comfort.weighting_response(f, name) - 1))
    assert err <= DISCRETE_BOUNDS[dt]
    assert filt.max_error == pytest.approx(err, rel=0.05)
    # a constant passes nothing: the high-pass's zeros sit exactly at z = 1
    assert abs(signal.sosfreqz(filt.sos, worN=[0.0], fs=1 / dt)[1][0]) < 1e-12
    # stable: every pole inside the unit circle
    assert np.all(np.abs(signal.sos2zpk(filt.sos)[1]) < 1)


def test_discrete_filter_in_time_follows_a_continuous_time_simulation():
    # band-limited noise (below 60 Hz) through the analog sections, simulated by
    # scipy.signal.lsim with the input linear between samples; at 0.1 ms that
    # interpolation alters the band by < 1e-4.
    dt = 1e-4
    rng = np.random.default_rng(5)
    t = np.arange(0, 4.0, dt)
    x = signal.sosfilt(signal.butter(4, 60.0, fs=1 / dt, output="sos"),
                       rng.standard_normal(t.size))
    y = x
    for _, b, a in comfort.weighting_sections("Wk"):
        y = signal.lsim((b, a), y, t, interp=True)[1]
    got = comfort.weighted_acceleration(x, dt)
    assert np.max(np.abs(got - y)) <= 1e-3 * np.sqrt(np.mean(y**2))


@pytest.mark.parametrize("f0", [1.0, 4.0, 8.0, 16.0, 31.5, 63.0, 80.0])
def test_weighted_sine_has_the_closed_form_indicators(f0):
    dt, amp, settle, keep = 1e-3, 2.0, 10.0, 20.0
    t = np.arange(0, settle + keep, dt)
    aw = comfort.weighted_acceleration(amp * np.sin(2 * np.pi * f0 * t), dt)
    # after 10 s the start-up transient (slowest decay 1.78 1/s) is below 1e-7
    steady = aw[int(round(settle / dt)):]
    gain = abs(comfort.weighting_response(f0, "Wk"))
    m = comfort.weighted_comfort_metrics(steady, dt)
    amp_w = amp * gain
    # 1e-3: the discrete filter's 4.3e-4 at 1 ms plus the sampled peak
    # (cos(pi f0 dt) = 0.9997 at 80 Hz, when the grid misses the crest)
    assert m.rms == pytest.approx(amp_w / np.sqrt(2), rel=1e-3)
    assert m.mtvv == pytest.approx(amp_w / np.sqrt(2), rel=1e-3)  # stationary: MTVV = a_w
    assert m.vdv == pytest.approx((3 * amp_w**4 * keep / 8) ** 0.25, rel=1e-3)
    assert m.crest_factor == pytest.approx(np.sqrt(2), rel=1e-3)
    assert m.basic_method_sufficient
    i = TABLE3_F.index(f0)
    # and the measured gain is the standard's Table 3 factor within 1 %
    assert m.rms / (amp / np.sqrt(2)) == pytest.approx(TABLE3_WK[i] / 1000, rel=0.01)


def test_indicator_functions_on_exact_series():
    dt, amp, f0, dur = 1e-3, 1.5, 5.0, 12.0
    t = np.arange(0, dur, dt)
    aw = amp * np.sin(2 * np.pi * f0 * t)
    # sums of sin^2 and sin^4 over whole periods of > 4 samples are exact
    assert comfort.vibration_dose_value(aw, dt) == pytest.approx(
        (3 * amp**4 * dur / 8) ** 0.25, rel=1e-12)
    rr = comfort.running_rms(aw, dt)
    assert rr.size == t.size - 1000 + 1
    np.testing.assert_allclose(rr, amp / np.sqrt(2), rtol=1e-9)
    assert comfort.crest_factor(aw) == pytest.approx(np.sqrt(2), rel=1e-12)
    assert comfort.crest_factor(np.zeros(10)) == 0.0


def test_the_window_of_a_weighted_record_is_the_whole_record_weighted_then_cut():
    """body_comfort_metrics weights only up to the last sample it evaluates: the filter
    is causal, so the values are those of scipy's sosfilt over the whole record, cut,
    to the bit; MTVV is the largest of the running RMS values of eq. (2)."""
    rng = np.random.default_rng(11)
    dt = 5e-4
    acc = signal.lfilter([1.0], [1.0, -0.99], rng.standard_normal(16_000))
    filt = comfort.discrete_weighting(dt)
    whole = signal.sosfilt(np.array(filt.sos), acc)  # sosfilt wants a writable copy
    n = int(round(comfort.RUNNING_RMS_TIME / dt))
    t = np.arange(acc.size) * dt
    for select in (None, slice(2000, None), slice(500, 9000), slice(3000, 14000, 3),
                   t >= 2.5, (t >= 1.0) & (t < 6.0), (np.arange(acc.size) % 2) == 0):
        got = comfort.body_comfort_metrics(acc, dt, select=select)
        aw = whole[slice(None) if select is None else select]
        a2 = aw * aw
        windows = np.array([a2[k:k + n].sum() for k in range(0, aw.size - n + 1, 97)])
        assert got["rms_weighted_body_accel"] == float(np.sqrt(np.mean(a2)))
        assert got["vdv_body_accel"] == float(np.sum(a2 * a2) * dt) ** 0.25
        assert got["crest_factor_body_accel"] == float(np.max(np.abs(aw))) / float(
            np.sqrt(np.mean(a2)))
        assert got["mtvv_body_accel"] == comfort.mtvv(aw, dt)
        # eq. (2) summed window by window (every 97th): none above MTVV (the cumulative
        # sums' rounding, about 1e-16 of the record's sum a sample, is far below 1e-9)
        assert got["mtvv_body_accel"] >= np.sqrt(windows.max() / n) * (1 - 1e-9)


def test_a_shock_fails_the_basic_method_with_the_closed_form_ratios():
    # 0.5 s of a 10 Hz sine (5 periods) in a 20 s record, nothing else
    dt, amp, burst, dur = 1e-3, 3.0, 0.5, 20.0
    t = np.arange(0, dur, dt)
    aw = np.where(t < burst, amp * np.sin(2 * np.pi * 10.0 * t), 0.0)
    m = comfort.weighted_comfort_metrics(aw, dt)
    rms = amp / np.sqrt(2) * np.sqrt(burst / dur)
    assert m.rms == pytest.approx(rms, rel=1e-9)
    # every 1 s window holding the burst gives the same running RMS
    assert m.mtvv == pytest.approx(amp / np.sqrt(2) * np.sqrt(burst / 1.0), rel=1e-9)
    assert m.vdv == pytest.approx((3 * amp**4 * burst / 8) ** 0.25, rel=1e-9)
    assert m.mtvv_ratio == pytest.approx(np.sqrt(dur / 1.0), rel=1e-9)  # 4.47 > 1.5
    assert m.vdv_ratio == pytest.approx((3 * amp**4 * burst / 8) ** 0.25
                                        / (rms * dur**0.25), rel=1e-9)
    assert m.vdv_ratio > comfort.VDV_RATIO_LIMIT
    assert m.crest_factor == pytest.approx(amp / rms, rel=1e-9)  # 8.94: below 9
    assert not m.basic_method_sufficient


def test_too_coarse_too_fine_and_too_short_are_refused_with_the_fix():
    for name in ("Wk", "Wd"):
        assert comfort.discrete_weighting(comfort.MAX_STEP, weighting=name).max_error <= 0.01
        assert comfort.discrete_weighting(comfort.MIN_STEP, weighting=name).max_error <= 0.01
    with pytest.raises(SimulationError, match=r"dt = 0.0035 s is too coarse.*dt <= 3 ms"):
        comfort.discrete_weighting(3.5e-3)
    with pytest.raises(SimulationError, match="too fine.*decimate"):
        comfort.discrete_weighting(1e-6)
    with pytest.raises(SimulationError, match="dt must be > 0"):
        comfort.discrete_weighting(-1e-3)
    with pytest.raises(ParameterError, match="weighting must be one of Wk, Wd"):
        comfort.discrete_weighting(1e-3, weighting="Wz")
    with pytest.raises(SimulationError, match=r"lasts 0.999 s.*at least 1 s"):
        comfort.mtvv(np.ones(999), 1e-3)
    with pytest.raises(SimulationError, match="NaN"):
        comfort.comfort_metrics([0.0, np.nan] * 1000, 1e-3)


def test_the_annex_c_scale_as_printed():
    cases = {
        0.2: ("not uncomfortable",),
        0.315: ("a little uncomfortable",),
        0.55: ("a little uncomfortable", "fairly uncomfortable"),
        0.7: ("fairly uncomfortable",),
        0.9: ("fairly uncomfortable", "uncomfortable"),
        1.3: ("uncomfortable", "very uncomfortable"),
        2.0: ("very uncomfortable",),
        2.2: ("very uncomfortable", "extremely uncomfortable"),
        3.0: ("extremely uncomfortable",),
    }
    for a_w, labels in cases.items():
        assert comfort.comfort_reactions(a_w) == labels, a_w
    with pytest.raises(ParameterError, match="a_w must be >= 0"):
        comfort.comfort_reactions(-0.1)


def _lsim_weighted(accel: np.ndarray, t: np.ndarray) -> np.ndarray:
    y = accel
    for _, b, a in comfort.weighting_sections("Wk"):
        y = signal.lsim((b, a), y, t, interp=True)[1]
    return y


def test_simulation_metrics_carry_the_comfort_keys_of_an_independent_weighting():
    plant = so.quarter_car()
    road = iso8608_road("C", speed=10.0, duration=10.0, dt=0.01, seed=3)
    res = so.simulate(plant, so.passive(plant), road)  # the ideal car at 1 ms
    for key in comfort.COMFORT_METRIC_KEYS:
        assert key in res.metrics and key in METRIC_UNITS
    assert METRIC_UNITS["vdv_body_accel"] == "m/s^1.75"
    dt = res.metadata["dt_s"]
    aw = _lsim_weighted(res.signal("body_accel"), res.time)
    # lsim reads the 1 ms samples as a polyline: it attenuates the body's few
    # 10-20 Hz components by under 0.2 %; 0.5 % covers it.
    assert res.metrics["rms_weighted_body_accel"] == pytest.approx(
        np.sqrt(np.mean(aw**2)), rel=5e-3)
    assert res.metrics["vdv_body_accel"] == pytest.approx(
        (np.sum(aw**4) * dt) ** 0.25, rel=5e-3)
    n = int(round(1.0 / dt))
    c = np.concatenate([[0.0], np.cumsum(aw**2)])
    assert res.metrics["mtvv_body_accel"] == pytest.approx(
        np.sqrt(np.max(c[n:] - c[:-n]) / n), rel=5e-3)
    assert res.metrics["crest_factor_body_accel"] == pytest.approx(
        np.max(np.abs(aw)) / np.sqrt(np.mean(aw**2)), rel=1e-2)
    # a window is weighted with the run's history, then cut
    win = (res.time >= 2.0) & (res.time < 10.0)
    sub = res.compute_metrics((2.0, 10.0))
    assert sub["rms_weighted_body_accel"] == pytest.approx(
        np.sqrt(np.mean(aw[win] ** 2)), rel=5e-3)


def test_a_run_that_cannot_carry_comfort_metrics_says_why():
    plant = so.quarter_car()
    short = so.simulate(plant, so.passive(plant), bump_road(onset=0.1, duration=0.5))
    assert all(short.metrics[k] is None for k in comfort.COMFORT_METRIC_KEYS[:4])
    assert "not evaluated" in short.metrics["comfort_note"]
    assert "at least 1 s" in short.metrics["comfort_note"]
    assert short.metrics["rms_body_accel"] > 0  # the other metrics are unaffected
    coarse = so.simulate(plant, so.passive(plant, period=5e-3),
                         bump_road(duration=3.0, dt=5e-3), dt=5e-3)
    assert coarse.metrics["rms_weighted_body_accel"] is None
    assert "too coarse" in coarse.metrics["comfort_note"]
    # the bump is a shock: the values come with the standard's warning
    bump = so.simulate(plant, so.passive(plant), bump_road(duration=3.0))
    assert bump.metrics["mtvv_body_accel"] > 1.5 * bump.metrics["rms_weighted_body_accel"]
    assert "basic method insufficient" in bump.metrics["comfort_note"]
    # no vibration at all: zeros, and nothing to warn about
    still = so.simulate(plant, so.passive(plant), flat_road(2.0, 1e-3))
    assert still.metrics["rms_weighted_body_accel"] == 0.0
    assert still.metrics["comfort_note"] is None


def test_simulate_json_reports_comfort(capsys):
    code = main(["simulate", "--road", "iso-c", "--duration", "2", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0
    for key in comfort.COMFORT_METRIC_KEYS[:4]:
        assert isinstance(data[key], float) and data[key] > 0, key
    assert data["comfort_note"] is None or "ISO 2631-1" in data["comfort_note"]
    # the text table prints them too
    assert main(["simulate", "--road", "iso-c", "--duration", "2"]) == 0
    out = capsys.readouterr().out
    assert "vdv_body_accel" in out and "m/s^1.75" in out
