"""Tuning of the paper's LQR weights: H2 LMI versus NSGA-II, and the cost of the grid search.

Both designs minimise the RMS body acceleration of the linear quarter car on
the ISO 8608 class C road at 10 m/s, subject to the paper's RMS bounds (3 sigma
travel within 110 mm, tire load below the static wheel load, force within
86 kN). The LMI optimises over all static state feedbacks at once; NSGA-II
searches the five LQR weights q1..q4, r (paper (30)-(31), Table 5 "LQR").

Then the deterministic grid search the designs use (``search_lqr_weights``,
1584 candidates) is timed, and its Riccati solves alone, through
``lqr.paper_lqr`` (input checks, PBH tests, closed-loop poles and Riccati
residual included) against bare scipy (``solve_continuous_are`` on the same
weights) in the same run.

Run::

    .venv/bin/python benchmarks/lqr_tuning.py [--pop-size 40] [--n-gen 40] [--seed 1]

Prints figures; it is not a pass/fail test. BLAS threads are pinned to one
(before numpy loads) because the 4x4 Riccati solves inside NSGA-II run ~10x
slower with thread oversubscription on a shared machine.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import scipy.linalg as sla  # noqa: E402

from suspension_ocp.models.quarter_car import quarter_car  # noqa: E402
from suspension_ocp.params import VehicleParams  # noqa: E402
from suspension_ocp.synthesis.h2 import h2_state_feedback  # noqa: E402
from suspension_ocp.synthesis.lqr import PAPER_OUTPUTS, output_weights, paper_lqr  # noqa: E402
from suspension_ocp.synthesis.lqr_tuning import (  # noqa: E402
    nsga2_lqr_tuning,
    search_lqr_weights,
    weight_scales,
)

# The default grid of search_lqr_weights, relative to the natural scales (q3 = 1):
# log10 q1, log10 q2 in -2..3, q4 in {0, 0.01, 0.1, 1, 10}, r in {1e-4 .. 1}.
REL_GRID = [dict(q1=10.0**a, q2=10.0**b, q3=1.0, q4=q4, r=r) for a in range(-2, 4)
            for b in range(-2, 4) for q4 in (0.0, 0.01, 0.1, 1.0, 10.0)
            for r in (1e-4, 1e-3, 1e-2, 0.1, 1.0)]


def _grid(sys, roughness: str, speed: float) -> list[tuple[float, ...]]:
    """The default grid in the paper's units for this plant and road."""
    scales = weight_scales(sys, roughness=roughness, speed=speed)
    return [tuple(scales.absolute(w)[k] for k in ("q1", "q2", "q3", "q4", "r"))
            for w in REL_GRID]


def _riccati_checked(sys, grid) -> None:
    for q1, q2, q3, q4, r in grid:
        paper_lqr(sys, q1=q1, q2=q2, q3=q3, q4=q4, r=r)


def _riccati_bare(sys, grid) -> None:
    for q in grid:
        Q, R, N = output_weights(sys, weights=dict(zip(PAPER_OUTPUTS, q[:4], strict=True)),
                                 control_weight=q[4])
        S = sla.solve_continuous_are(sys.A, sys.B, Q, R, s=N)
        np.linalg.solve(R, sys.B.T @ S + N.T)


def _median_time(fn, *args, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn(*args)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pop-size", type=int, default=40)
    parser.add_argument("--n-gen", type=int, default=40)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--roughness", default="C")
    parser.add_argument("--speed", type=float, default=10.0, help="m/s")
    parser.add_argument("--repeat", type=int, default=5, help="timings of the grid search")
    args = parser.parse_args()

    sys = quarter_car(VehicleParams.paper()).linearize()
    road = dict(roughness=args.roughness, speed=args.speed)
    # warm-up: cvxpy/Clarabel import and first compilation are not the method's cost
    h2_state_feedback(sys, **road)

    t0 = time.perf_counter()
    lmi = h2_state_feedback(sys, **road)
    t_lmi = time.perf_counter() - t0

    t0 = time.perf_counter()
    ga = nsga2_lqr_tuning(sys, **road, pop_size=args.pop_size, n_gen=args.n_gen, seed=args.seed)
    t_ga = time.perf_counter() - t0

    print(lmi.summary())
    print()
    print(f"{'method':<28}{'RMS accel (m/s^2)':>20}{'wall time (s)':>16}")
    print(f"{'H2 LMI (cvxpy, Clarabel)':<28}{lmi.rms['body_accel']:>20.6f}{t_lmi:>16.4f}")
    label = f"NSGA-II {args.pop_size}x{args.n_gen} (LQR)"
    feas = "" if ga.feasible else "  (no feasible design)"
    print(f"{label:<28}{ga.objective_rms:>20.6f}{t_ga:>16.4f}{feas}")
    print(f"NSGA-II / LMI: objective ratio {ga.objective_rms / lmi.rms['body_accel']:.6f}, "
          f"time ratio {t_ga / t_lmi:.1f} ({ga.n_evaluations} LQR evaluations)")
    print("NSGA-II weights: " + ", ".join(f"{k} = {v:.4g}" for k, v in ga.weights.items()))

    t_search = _median_time(search_lqr_weights, sys, repeat=args.repeat)
    grid = _grid(sys, args.roughness, args.speed)
    t_checked = _median_time(_riccati_checked, sys, grid, repeat=args.repeat)
    t_bare = _median_time(_riccati_bare, sys, grid, repeat=args.repeat)
    print()
    print(f"grid search, {len(grid)} candidates (median of {args.repeat}):")
    print(f"  search_lqr_weights                 {t_search:8.3f} s")
    print(f"  Riccati solves via lqr.paper_lqr   {t_checked:8.3f} s")
    print(f"  same solves, bare scipy            {t_bare:8.3f} s   "
          f"(lqr()'s checks, poles and residual: x{t_checked / t_bare:.2f})")


if __name__ == "__main__":
    main()
