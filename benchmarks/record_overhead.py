"""What a Monte Carlo record costs around its compiled loop: road, result, guard, indicators.

Run (about 10 s)::

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/record_overhead.py [--records 40]
                                                                     [--rows fpl,lqr,...]

One record of the study's Monte Carlo Table 5 (``studies/monte_carlo.py``) is an
ISO 8608 road (class C, 10 m/s, 12 s, 5 ms step, the spectral generator), a
``simulate`` of the row's design on it, and ``record_indicators(result, actuator,
discard=2.0)``; the designs are the study's rows (``build_row``), so the plant
step, integrator and controller periods are the package's defaults. For each row
it prints the median over ``--records`` seeds (the first two left out: the first
call of a design builds or loads its compiled loop) of

- ``road``: ``iso8608_road``;
- ``simulate`` and, within it, ``loop``: the compiled loop alone
  (``metadata["wall_time_s"]``, the engine calls);
- ``indicators``: ``record_indicators``;
- ``record``: the three together, and ``overhead``: the record less its loop,
  i.e. everything Python does around the loop (the road, the road on the plant
  grid, the result's arrays and metadata, the divergence guard, the metrics of
  the window after the run-in, the indicators);
- the CPU time of a record (``time.process_time``), which moves less than the
  wall time on a machine shared with other jobs.

With ``--parts`` it also times, inside the same records, the stages of
``simulate`` around the loop and the metrics (by wrapping the functions
``simulate`` calls: ``check_memory``, ``_sample_road``, ``_run_noise``,
``_metadata``, ``_result``, ``check_result`` (the guard) and
``SimulationResult.compute_metrics``), and prints their medians; the wrappers
cost about a microsecond each.

Figures, not a pass/fail test; ``benchmarks/README.md`` records them. The same
script runs on an older checkout (it uses only ``build_row``, ``simulate``,
``record_indicators`` and ``iso8608_road``), which gives the before / after
figures of a change measured in one session.
"""

from __future__ import annotations

import os

os.environ["OMP_NUM_THREADS"] = "1"
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from collections.abc import Sequence  # noqa: E402

import numpy as np  # noqa: E402

# the benchmarks' shared description of the machine (this folder is on sys.path when run)
from closed_loop import machine  # noqa: E402

from suspension_ocp.road import iso8608_road  # noqa: E402
from suspension_ocp.sim.simulate import simulate  # noqa: E402
from suspension_ocp.studies.monte_carlo import build_row  # noqa: E402
from suspension_ocp.studies.records import record_indicators  # noqa: E402

ROWS = {"fpl": ("fpl", False), "lqr": ("lqr", False), "passive": ("passive", False),
        "fpl-ideal": ("fpl", True)}
"""Rows measured: name -> (study row, ideal-force car)."""
RUN_IN = 2.0  # s: the study's run-in (MonteCarloSettings.run_in)
WARM_UP = 2  # records left out of the medians


PARTS = ("check_memory", "_sample_road", "_run_noise", "_metadata", "_result",
         "check_result")
"""Functions of ``suspension_ocp.sim.simulate`` timed with ``--parts``."""


def _timed_parts(stages: dict[str, list[float]]) -> list[tuple[object, str, object]]:
    """Wrap :data:`PARTS` and ``compute_metrics`` to add their times (ms) to ``stages``.

    Returns what to restore: ``(owner, name, original)``.
    """
    from suspension_ocp.sim import simulate as sim_module
    from suspension_ocp.sim.result import SimulationResult

    def wrap(fun: object, key: str) -> object:
        def timed(*args: object, **kwargs: object) -> object:
            t0 = time.perf_counter()
            try:
                return fun(*args, **kwargs)  # type: ignore[operator]
            finally:
                stages.setdefault(key, []).append(1e3 * (time.perf_counter() - t0))
        return timed

    restore = []
    for name in PARTS:
        restore.append((sim_module, name, getattr(sim_module, name)))
        setattr(sim_module, name, wrap(getattr(sim_module, name), name))
    original = SimulationResult.compute_metrics
    restore.append((SimulationResult, "compute_metrics", original))
    SimulationResult.compute_metrics = wrap(original, "compute_metrics")  # type: ignore
    return restore


def bench_row(name: str, records: int, parts: bool = False) -> dict[str, float]:
    """Median times (ms) of the parts of ``records`` Monte Carlo records of row ``name``."""
    row, ideal = ROWS[name]
    design = build_row(row, ideal_force=ideal, speed=10.0, road_class="C")
    actuator = design.spec.actuator if design.spec is not None and not ideal else None
    times: dict[str, list[float]] = {k: [] for k in (
        "road", "simulate", "loop", "indicators", "record", "overhead", "cpu")}
    stages: dict[str, list[float]] = {}
    restore = _timed_parts(stages) if parts else []
    for seed in range(records + WARM_UP):
        c0 = time.process_time()
        t0 = time.perf_counter()
        road = iso8608_road("C", speed=10.0, duration=12.0, dt=0.005, seed=seed,
                            method="spectral")
        t1 = time.perf_counter()
        result = simulate(design.plant, design.controller, road, dt=design.dt)
        t2 = time.perf_counter()
        record_indicators(result, actuator, discard=RUN_IN)
        t3 = time.perf_counter()
        cpu = time.process_time() - c0
        if seed < WARM_UP:
            stages.clear()
            continue
        loop = result.metadata["wall_time_s"]
        for key, value in (("road", t1 - t0), ("simulate", t2 - t1), ("loop", loop),
                           ("indicators", t3 - t2), ("record", t3 - t0),
                           ("overhead", t3 - t0 - loop), ("cpu", cpu)):
            times[key].append(1e3 * value)
    for owner, attr, original in restore:
        setattr(owner, attr, original)
    out = {k: statistics.median(v) for k, v in times.items()}
    # a stage called n times a record: the median of its time per record
    return out | {k: statistics.median(np.add.reduceat(v, range(0, len(v), len(v) // records)))
                  for k, v in stages.items()}


def main(argv: Sequence[str] | None = None) -> None:
    """Print the per-record figures of each row."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--records", type=int, default=40,
                        help="seeds per row, after the warm-up records (default 40)")
    parser.add_argument("--rows", default=",".join(ROWS),
                        help=f"comma-separated rows among {', '.join(ROWS)}")
    parser.add_argument("--parts", action="store_true",
                        help="also time the stages of simulate and the metrics")
    args = parser.parse_args(argv)
    rows = [r.strip() for r in args.rows.split(",") if r.strip()]
    unknown = [r for r in rows if r not in ROWS]
    if unknown or args.records < 1:
        parser.error(f"--rows must name rows among {', '.join(ROWS)} and --records be >= 1; "
                     f"got rows {unknown or rows}, records {args.records}")
    for line in machine():
        print(line)
    print(f"one record: class C, 10 m/s, 12 s road at 5 ms (spectral), simulate, "
          f"record_indicators(discard={RUN_IN:g}); median of {args.records} records (ms)")
    print(f"{'row':10s} {'road':>6s} {'simulate':>9s} {'loop':>7s} {'indicators':>11s} "
          f"{'record':>7s} {'overhead':>9s} {'cpu':>7s}")
    staged = {}
    for name in rows:
        m = bench_row(name, args.records, args.parts)
        print(f"{name:10s} {m['road']:6.2f} {m['simulate']:9.2f} {m['loop']:7.2f} "
              f"{m['indicators']:11.2f} {m['record']:7.2f} {m['overhead']:9.2f} "
              f"{m['cpu']:7.2f}")
        staged[name] = m
    if args.parts:
        keys = (*PARTS, "compute_metrics")
        print("stages, median ms a record (check_result: the divergence guard; "
              "compute_metrics: every call, whole run or window)")
        print(f"{'row':10s} " + " ".join(f"{k.strip('_'):>15s}" for k in keys))
        for name, m in staged.items():
            print(f"{name:10s} " + " ".join(
                f"{m[k]:15.3f}" if k in m else f"{'-':>15s}" for k in keys))


if __name__ == "__main__":
    main()
