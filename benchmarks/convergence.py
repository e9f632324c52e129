"""Convergence of the study's RMS indicators in road step, plant step and record length.

Prints the Markdown tables of ``docs/convergence.md``::

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/convergence.py [--seeds 8]
    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/convergence.py --history  # both roads, 10-1 ms

Not a timing benchmark: it measures how far the Table 5 figures move when the
road is sampled finer (same realisations, decimated from the finest step), the
plant step is halved, or the record is made longer. By default: every Table 5
row at the study's road (:data:`~suspension_ocp.road.DEFAULT_ROAD_METHOD` at
:data:`~suspension_ocp.road.DEFAULT_ROAD_DT`) with the Monte Carlo's run-in
left out, against half the road step and half the plant step.
"""

from __future__ import annotations

import argparse
import time

from suspension_ocp.road import DEFAULT_ROAD_DT, DEFAULT_ROAD_METHOD
from suspension_ocp.studies.convergence import (
    ROAD_METHODS,
    convergence_markdown,
    duration_convergence,
    halving_markdown,
    step_convergence,
)
from suspension_ocp.studies.monte_carlo import MonteCarloSettings
from suspension_ocp.studies.study_tables import TABLE_ROWS


def main() -> None:
    """Run the convergence study and print its tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=8, help="road seeds per case")
    parser.add_argument("--history", action="store_true",
                        help="also both roads at 10, 5, 2, 1 ms and the record lengths "
                             "(passive, LQR, FPL; the tables before the default changed)")
    args = parser.parse_args()
    seeds = list(range(1000, 1000 + args.seeds))
    run_in = MonteCarloSettings().run_in
    started = time.perf_counter()
    steps = step_convergence(TABLE_ROWS, method=DEFAULT_ROAD_METHOD, seeds=seeds,
                             road_steps=(DEFAULT_ROAD_DT, DEFAULT_ROAD_DT / 2), run_in=run_in)
    print(f"## {DEFAULT_ROAD_METHOD} road at {1e3 * DEFAULT_ROAD_DT:g} ms, run-in {run_in:g} s "
          f"left out\n")
    print("\n".join(halving_markdown(steps, road_dt=DEFAULT_ROAD_DT)))
    if args.history:
        rows = ("passive", "lqr", "fpl")
        old = [r for m in ROAD_METHODS for r in step_convergence(rows, method=m, seeds=seeds)]
        durations = duration_convergence(rows, seeds=seeds)
        print("\n" + "\n".join(convergence_markdown(old, durations)))
    print(f"\n{args.seeds} seeds; {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
