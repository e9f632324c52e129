"""The discrete ISO 2631-1 weightings against the analog ones, and what they cost, in one run.

    python benchmarks/comfort_filter.py [--repeat N]

Prints, for Wk and Wd at the package's steps, ``max |H_d / H - 1|`` over 0.5-80 Hz and
the magnitude error in dB, for the package's filter (matched poles, fitted numerators)
and for scipy's bilinear transform prewarped at each section's corner (the textbook
route). Then the median time to weight and evaluate a 10 s record at 0.1 ms (the
hydraulic plant's step) next to the time of the paper's indicators on the same record.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy import signal  # noqa: E402

from suspension_ocp import comfort  # noqa: E402
from suspension_ocp.metrics import suspension_metrics  # noqa: E402

STEPS = (1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 3e-3)


def _bilinear_sos(name: str, dt: float) -> np.ndarray:
    sos = []
    for _, b, a in comfort.weighting_sections(name):
        fc = abs(np.roots(a)[0]) / (2 * math.pi)  # the section's pole frequency
        k = 2 * math.pi * fc / math.tan(math.pi * fc * dt)
        sos.append(signal.tf2sos(*signal.bilinear(b, a, fs=k / 2)))
    return np.vstack(sos)


def _errors(sos: np.ndarray, name: str, dt: float) -> tuple[float, float]:
    f = np.geomspace(*comfort.EVALUATION_BAND, 2000)
    ratio = signal.sosfreqz(sos, worN=f, fs=1 / dt)[1] / comfort.weighting_response(f, name)
    return float(np.max(np.abs(ratio - 1))), float(np.max(np.abs(20 * np.log10(np.abs(ratio)))))


def _median(fun, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fun()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    print("weighting  dt (ms)  package: max|Hd/H-1|  max dB   bilinear: max|Hd/H-1|  max dB")
    for name in ("Wk", "Wd"):
        for dt in STEPS:
            ours = _errors(comfort.discrete_weighting(dt, weighting=name).sos, name, dt)
            theirs = _errors(_bilinear_sos(name, dt), name, dt)
            print(f"{name:9}  {dt * 1e3:7.1f}  {ours[0]:20.2e}  {ours[1]:6.4f}   "
                  f"{theirs[0]:21.2e}  {theirs[1]:6.4f}")
    dt, n = 1e-4, 100_000
    rng = np.random.default_rng(0)
    accel = signal.sosfilt(signal.butter(4, 50.0, fs=1 / dt, output="sos"),
                           rng.standard_normal(n))
    zeros = np.zeros(n)
    comfort.discrete_weighting(dt)  # the design is cached: time the use, not the design
    t_comfort = _median(lambda: comfort.body_comfort_metrics(accel, dt), args.repeat)
    t_paper = _median(lambda: suspension_metrics(
        body_accel=accel, suspension_deflection=zeros, dynamic_tire_load=zeros,
        travel_limit=0.11, static_wheel_load=6e4), args.repeat)
    print(f"\n10 s at 0.1 ms ({n} samples): comfort keys {t_comfort * 1e3:.1f} ms, "
          f"paper indicators {t_paper * 1e3:.1f} ms (ratio {t_comfort / t_paper:.1f})")


if __name__ == "__main__":
    main()
