"""Interpreted (CasADi VM) against compiled (generated C, cached) roll-outs, in one run.

    python benchmarks/compile.py [--repeat N]

Prints, for each design on the hydraulic plant (10 s of the class C road at 10 m/s),
the first compiled call less a warm one (the compile time when the cache of
``suspension_ocp.sim.compile`` is cold; about 0 when warm), the median wall time of
both roll-outs, their ratio and the largest difference between the two trajectories.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from suspension_ocp.road import iso8608_road  # noqa: E402
from suspension_ocp.sim.simulate import simulate  # noqa: E402
from suspension_ocp.studies.designs import build_design  # noqa: E402


def _median_time(design, road, repeat: int, compile: bool) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        simulate(design.plant, design.controller, road, dt=design.dt, compile=compile)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    road = iso8608_road("C", speed=10.0, duration=10.0, dt=0.01, seed=2024)
    print(f"{'design':<10}{'compile (s)':>12}{'VM (s)':>10}{'C (s)':>10}{'VM / C':>9}"
          f"{'max rel diff':>14}")
    for name in ("lqr", "fpl"):
        d = build_design(name)
        vm = simulate(d.plant, d.controller, road, dt=d.dt)
        t0 = time.perf_counter()
        c = simulate(d.plant, d.controller, road, dt=d.dt, compile=True)
        first = time.perf_counter() - t0
        t_vm = _median_time(d, road, args.repeat, compile=False)
        t_c = _median_time(d, road, args.repeat, compile=True)
        scale = np.max(np.abs(vm.outputs), axis=0) + 1e-30
        diff = float(np.max(np.abs(c.outputs - vm.outputs) / scale))
        print(f"{name:<10}{first - t_c:>12.2f}{t_vm:>10.3f}{t_c:>10.3f}{t_vm / t_c:>9.1f}"
              f"{diff:>14.2e}")


if __name__ == "__main__":
    main()
