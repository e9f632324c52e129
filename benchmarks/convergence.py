"""Convergence of the study's RMS indicators in road step, plant step and record length.

Prints the Markdown tables of ``docs/convergence.md``::

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/convergence.py [--seeds 8]

Not a timing benchmark: it measures how far the Table 5 figures move when the
road is sampled finer (same realisations, decimated from 1 ms), the plant step
is halved, or the record is made longer.
"""

from __future__ import annotations

import argparse
import time

from suspension_ocp.studies.convergence import (
    ROAD_METHODS,
    convergence_markdown,
    duration_convergence,
    step_convergence,
)


def main() -> None:
    """Run the convergence study and print its tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=8, help="road seeds per case")
    args = parser.parse_args()
    rows = ("passive", "lqr", "fpl")
    seeds = list(range(1000, 1000 + args.seeds))
    started = time.perf_counter()
    steps = [r for m in ROAD_METHODS for r in step_convergence(rows, method=m, seeds=seeds)]
    durations = duration_convergence(rows, seeds=seeds)
    print("\n".join(convergence_markdown(steps, durations)))
    print(f"\n{args.seeds} seeds; {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
