"""H2 LMI versus NSGA-II tuning of the paper's LQR weights: best RMS body acceleration and time.

Both designs minimise the RMS body acceleration of the linear quarter car on
the ISO 8608 class C road at 10 m/s, subject to the paper's RMS bounds (3 sigma
travel within 110 mm, tire load below the static wheel load, force within
86 kN). The LMI optimises over all static state feedbacks at once; NSGA-II
searches the five LQR weights q1..q4, r (paper (30)-(31), Table 5 "LQR").

Run::

    .venv/bin/python benchmarks/tuning.py [--pop-size 40] [--n-gen 40] [--seed 1]

Prints figures; it is not a pass/fail test. BLAS threads are pinned to one
(before numpy loads) because the 4x4 Riccati solves inside NSGA-II run ~10x
slower with thread oversubscription on a shared machine.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402

from suspension_ocp.models.quarter_car import quarter_car  # noqa: E402
from suspension_ocp.params import VehicleParams  # noqa: E402
from suspension_ocp.synthesis.tuning import h2_state_feedback, nsga2_lqr_tuning  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pop-size", type=int, default=40)
    parser.add_argument("--n-gen", type=int, default=40)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--roughness", default="C")
    parser.add_argument("--speed", type=float, default=10.0, help="m/s")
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


if __name__ == "__main__":
    main()
