"""The fast closed loop, in one run: speed against scipy + scikit-fuzzy, batches, the study.

Run (about 5-10 min on two cores)::

    .venv/bin/python benchmarks/closed_loop.py [--repeat 5] [--seeds 1000] [--threads 2]
                                               [--skip-study] [--skip-batch]

Everything uses the package's defaults (``build_design`` and ``simulate`` as a
user calls them: the designs' plant step, controller periods and integrator,
``compile="auto"``, the interpolated fuzzy surface), so the figures follow the
package when those change. It prints:

1. the first call and the warm median of a 10 s FPL run on the full nonlinear
   hydraulic plant (class C road, 10 m/s, seed 2024), one core;
2. the same loop written with scipy and scikit-fuzzy (``benchmarks/simulation.py``:
   ``solve_ivp`` per controller period, the fuzzy gains by scikit-fuzzy's
   ``ControlSystemSimulation`` every sample) over a short window, extrapolated
   per simulated second; the ratio; the largest body-acceleration difference
   at the controller samples and the largest gain difference;
3. ``--seeds`` class C seeds x 10 s of the FPL through ``simulate_batch`` on
   ``--threads`` threads (metrics only);
4. ``suspension-ocp reproduce`` (the paper's study: 2 roads x 3 designs, 4
   speeds, the unilateral tire and the optimal bounds) in fresh processes:
   once to warm the cache, then timed, serially and with ``--jobs 2``;
5. Table 5's three RMS indicators for its six cases against the reference
   of ``docs/simulation.md`` and ``tests/test_accuracy_gate.py``: the same
   design, road and controller periods with the plant integrated by RK4 at
   0.1 ms;
6. a 10 s FPL run of the shipped car (``load_vehicle("car")``, its actuator)
   on the hydraulic plant, warm.

Every speed figure is also given as a ratio against a baseline timed in the
same run (the scipy + scikit-fuzzy loop; one ``simulate`` call for the batch),
and with its CPU time: on a machine shared with other jobs the wall times
move with the load, the CPU times much less. Figures, not a pass/fail test.
BLAS threads are pinned to one before numpy loads; items 1, 2 and 6 run on one
core, item 3 on ``--threads``.
"""

from __future__ import annotations

import os

os.environ["OMP_NUM_THREADS"] = "1"
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # noqa: E402
import datetime  # noqa: E402
import platform  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from collections.abc import Sequence  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402
import scipy  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import simulation as baseline  # noqa: E402  (the scipy + scikit-fuzzy loop)

from suspension_ocp.road import iso8608_road  # noqa: E402
from suspension_ocp.sim.batch import simulate_batch  # noqa: E402
from suspension_ocp.sim.compile import find_compiler  # noqa: E402
from suspension_ocp.sim.simulate import simulate  # noqa: E402
from suspension_ocp.studies.designs import build_design  # noqa: E402
from suspension_ocp.studies.paper import StudySettings, run_paper_case  # noqa: E402

INDICATORS = ("rms_body_accel", "rms_suspension_deflection", "rms_dynamic_tire_load")
REFERENCE_DT = 1e-4  # s: RK4 plant step of the reference


def machine() -> list[str]:
    """Lines describing this machine and the software measured."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    load = os.getloadavg() if hasattr(os, "getloadavg") else ("?",) * 3
    cc = find_compiler()
    return [
        f"date {datetime.datetime.now().isoformat(timespec='minutes')}",
        f"cpu {cpu}, {os.cpu_count()} logical cores ({usable} usable), load average "
        f"{' '.join(f'{v:.2f}' for v in load)} at start",
        f"python {platform.python_version()}, casadi {ca.__version__}, numpy {np.__version__}, "
        f"scipy {scipy.__version__}, compiler {cc.version if cc else 'none'}",
        f"command {' '.join([Path(sys.executable).name, *sys.argv])}",
    ]


def _timed(fun: Any, repeat: int) -> tuple[float, list[float], Any, float]:
    """First call, wall times of ``repeat`` more, the last result, their mean CPU time."""
    t0 = time.perf_counter()
    out = fun()
    first = time.perf_counter() - t0
    walls = []
    c0 = time.process_time()
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fun()
        walls.append(time.perf_counter() - t0)
    return first, walls, out, (time.process_time() - c0) / repeat


def _children_cpu() -> float:
    import resource

    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def bench_fpl(repeat: int) -> tuple[Any, Any, Any, float]:
    """Item 1: one 10 s FPL run on the hydraulic plant, first call and warm median."""
    road = iso8608_road("C", speed=10.0, duration=10.0, dt=0.01, seed=2024)
    t0 = time.perf_counter()
    design = build_design("fpl")
    built = time.perf_counter() - t0
    first, walls, result, cpu = _timed(
        lambda: simulate(design.plant, design.controller, road, dt=design.dt), repeat)
    median = statistics.median(walls)
    md = result.metadata
    print("1. FPL, 10 s of the class C road at 10 m/s, full nonlinear hydraulic plant, one core")
    print(f"   plant step {design.dt * 1e3:g} ms, controller period "
          f"{design.controller.period * 1e3:g} ms, compiled {md['compiled']}, fuzzy engine "
          f"{_find(design.controller.settings, 'engine')}; design built in {built:.2f} s")
    print(f"   first call {first:.3f} s (builds the roll-out block; compiles it if the cache "
          "is cold)")
    print(f"   warm median of {repeat}: {median * 1e3:.1f} ms (min {min(walls) * 1e3:.1f}, "
          f"max {max(walls) * 1e3:.1f}); CPU time {cpu * 1e3:.1f} ms a run; compiled loop "
          f"alone {md['wall_time_s'] * 1e3:.1f} ms; target <= 20 ms")
    # the same run through simulate_batch, whose block loop reads and writes numpy
    # arrays in place (Function.buffer) instead of converting CasADi DMs
    _, walls_b, batch, cpu_b = _timed(lambda: simulate_batch(
        design.plant, design.controller, [road], dt=design.dt, threads=1)[0], repeat)
    same = np.array_equal(batch.outputs, result.outputs)
    print(f"   the same run through simulate_batch (one road, one thread): median "
          f"{statistics.median(walls_b) * 1e3:.1f} ms, CPU {cpu_b * 1e3:.1f} ms, roll-out "
          f"{batch.metadata['wall_time_s'] * 1e3:.1f} ms; identical outputs: {same}")
    return design, road, result, (median, cpu)


def _find(settings: Any, key: str) -> Any:
    if isinstance(settings, dict):
        if key in settings:
            return settings[key]
        for value in settings.values():
            found = _find(value, key)
            if found is not None:
                return found
    return None


def bench_baseline(design: Any, road: Any, result: Any, timing: tuple[float, float],
                   window: float) -> None:
    """Item 2: the scipy + scikit-fuzzy loop of benchmarks/simulation.py, extrapolated."""
    ctrl = design.controller
    multirate: dict[str, Any] = {}
    if ctrl.ticks > 1:  # the outer FPL with scikit-fuzzy, the force loop at its ticks
        outer, inner = ctrl.blocks
        law, stats = baseline.skfuzzy_fpl_controller(outer)
        multirate = {"inner": baseline.casadi_inner(inner), "ticks": ctrl.ticks,
                     "xi0": np.asarray(ctrl.x0, float)[outer.n_states:]}
        xc0 = np.asarray(ctrl.x0, float)[:outer.n_states]
    else:
        law, stats = baseline.skfuzzy_fpl_controller(ctrl)
        xc0 = ctrl.x0
    rhs, outputs = baseline.casadi_plant_functions(design.plant)
    median, cpu = timing
    c0 = time.process_time()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # skfuzzy 0.5 under numpy 2
        run = baseline.scipy_closed_loop(
            rhs, outputs, law, x0=design.plant.x_eq, xc0=xc0,
            u0=design.plant.u_eq, period=design.controller.period, dt=design.dt, road=road,
            duration=window, **multirate)
    cpu_base = (time.process_time() - c0) / window
    per_s_base = run.wall_time / window
    per_s_proj = median / 10.0
    n_sub = int(round(design.controller.period / design.dt))
    i_a = design.plant.output_index("body_accel")
    a_sim = np.asarray(result.outputs)[::n_sub, i_a][: run.time.size]
    diff = float(np.max(np.abs(run.outputs[:, i_a] - a_sim)))
    mode = "gains used" if stats["substituted"] else "gains evaluated, command compiled"
    print("2. the same loop with scipy (solve_ivp RK45 per period) and scikit-fuzzy "
          f"({mode}), {window:g} s simulated ({stats['samples']} samples), extrapolated")
    print(f"   {per_s_base:.1f} s per simulated second against {per_s_proj * 1e3:.2f} ms: "
          f"ratio {per_s_base / per_s_proj:.3g} wall, {cpu_base / (cpu / 10.0):.3g} CPU "
          "(target >= 10 000)")
    print(f"   largest |body accel difference| {diff:.2e} m/s^2 at the controller samples "
          f"(peak {np.max(np.abs(a_sim)):.3g} m/s^2 over the window); largest gain "
          f"difference scikit-fuzzy vs the step {stats['max_gain_diff']:.3f} universe units")


def bench_batch(design: Any, seeds: int, threads: int, timing: tuple[float, float]) -> None:
    """Item 3: many class C seeds of the FPL through simulate_batch."""
    t0 = time.perf_counter()
    roads = [iso8608_road("C", speed=10.0, duration=10.0, dt=0.01, seed=s)
             for s in range(seeds)]
    t_roads = time.perf_counter() - t0
    simulate_batch(design.plant, design.controller, roads[:1], dt=design.dt, threads=1,
                   metrics_only=True, duration=0.1)  # builds and loads the step: not timed
    t0, c0 = time.perf_counter(), time.process_time()
    metrics = simulate_batch(design.plant, design.controller, roads, dt=design.dt,
                             threads=threads, metrics_only=True)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    accel = np.array([m["rms_body_accel"] for m in metrics])
    print(f"3. {seeds} class C seeds x 10 s of the FPL, simulate_batch on {threads} threads")
    print(f"   {wall:.1f} s ({wall / seeds * 1e3:.0f} ms a run; roads generated in "
          f"{t_roads:.1f} s, not included); CPU time {cpu:.1f} s ({cpu / wall:.2f} cores "
          "busy on average); target 1000 in < 60 s")
    print(f"   against {seeds} single runs at item 1's median ({seeds * timing[0]:.1f} s wall, "
          f"{seeds * timing[1]:.1f} s CPU): ratio {seeds * timing[0] / wall:.2f} wall")
    print(f"   RMS body acceleration over the seeds: mean {accel.mean():.4g} m/s^2, "
          f"std {accel.std(ddof=1) if seeds > 1 else 0.0:.3g}")


def bench_study() -> None:
    """Item 4: `suspension-ocp reproduce` in fresh processes, warm cache."""
    exe = shutil.which("suspension-ocp", path=str(Path(sys.executable).parent)) or \
        shutil.which("suspension-ocp")
    print("4. the paper's study, `suspension-ocp reproduce --out <tmp>` in a fresh process")
    if exe is None:
        print("   skipped: the suspension-ocp script is not installed next to this python")
        return
    times = {}
    with tempfile.TemporaryDirectory() as tmp:
        cpu = {}
        for label, extra in (("warm-up", []), ("serial", []), ("--jobs 2", ["--jobs", "2"])):
            t0, c0 = time.perf_counter(), _children_cpu()
            proc = subprocess.run([exe, "reproduce", "--out", str(Path(tmp) / label), *extra],
                                  capture_output=True, text=True)
            times[label], cpu[label] = time.perf_counter() - t0, _children_cpu() - c0
            if proc.returncode != 0:
                print(f"   {label}: failed: {proc.stderr.strip()[-300:]}")
                return
    print(f"   first run {times['warm-up']:.1f} s (fills the cache if cold); warm: "
          f"{times['serial']:.1f} s serially (CPU {cpu['serial']:.1f} s), "
          f"{times['--jobs 2']:.1f} s with --jobs 2 (CPU {cpu['--jobs 2']:.1f} s); "
          "target < 20 s")


def bench_accuracy() -> None:
    """Item 5: Table 5's indicators, package defaults against RK4 at 0.1 ms, same design."""
    settings = StudySettings()
    print("5. Table 5 (10 s records, 10 m/s): RMS indicators of the package's defaults "
          "against the same design with the plant integrated by RK4 at 0.1 ms (percent; "
          "target |e| <= 0.5 %)")
    print(f"   {'case':<16}{'accel':>10}{'deflection':>12}{'tire load':>11}   "
          "default plant step / controller period")
    worst = 0.0
    for road_name in ("iso-c", "bump"):
        for name in settings.controllers:
            design, road, got = run_paper_case(name, road_name, speed=settings.speed,
                                               settings=settings)
            ref = simulate(design.plant, design.controller, road, dt=REFERENCE_DT,
                           integrator="rk4")
            err = [100 * (got.metrics[k] / ref.metrics[k] - 1) for k in INDICATORS]
            worst = max(worst, *map(abs, err))
            print(f"   {name + ' / ' + road_name:<16}" + "".join(
                f"{e:>+10.3f} " if i else f"{e:>+10.3f}" for i, e in enumerate(err))
                + f"   {design.dt * 1e3:g} ms / {design.controller.period * 1e3:g} ms")
    print(f"   largest |error| {worst:.3f} %")


def bench_car(repeat: int, timing: tuple[float, float]) -> None:
    """Item 6: the shipped car's FPL on the hydraulic plant, 10 s, warm."""
    from suspension_ocp.studies.design_file import load_vehicle

    source = load_vehicle("car")
    t0 = time.perf_counter()
    design = build_design("fpl", vehicle=source.vehicle, actuator=source.actuator)
    built = time.perf_counter() - t0
    road = iso8608_road("C", speed=10.0, duration=10.0, dt=0.01, seed=2024)
    first, walls, result, cpu = _timed(
        lambda: simulate(design.plant, design.controller, road, dt=design.dt), repeat)
    median = statistics.median(walls)
    print("6. FPL of the shipped car (load_vehicle('car'), its actuator), 10 s of the class C "
          "road at 10 m/s, hydraulic plant, one core")
    print(f"   plant step {design.dt * 1e3:g} ms ({result.metadata['integrator']}), design "
          f"built in {built:.1f} s, first call {first:.3f} s")
    print(f"   warm median of {repeat}: {median * 1e3:.1f} ms wall, CPU {cpu * 1e3:.1f} ms "
          f"(the truck's: {timing[0] * 1e3:.1f} / {timing[1] * 1e3:.1f} ms); target well "
          "under 1 s")


def main(argv: Sequence[str] | None = None) -> None:
    """Command-line entry point: print every figure of the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="warm repeats of item 1")
    parser.add_argument("--seeds", type=int, default=1000, help="road seeds of item 3")
    parser.add_argument("--threads", type=int, default=2, help="threads of item 3")
    parser.add_argument("--window", type=float, default=0.01,
                        help="simulated seconds of the scikit-fuzzy baseline (item 2)")
    parser.add_argument("--skip-batch", action="store_true", help="skip item 3")
    parser.add_argument("--skip-study", action="store_true", help="skip item 4")
    args = parser.parse_args(argv)
    for line in machine():
        print(line)
    print()
    t0 = time.perf_counter()
    design, road, result, timing = bench_fpl(args.repeat)
    bench_baseline(design, road, result, timing, args.window)
    if not args.skip_batch:
        bench_batch(design, args.seeds, args.threads, timing)
    if not args.skip_study:
        bench_study()
    bench_accuracy()
    bench_car(args.repeat, timing)
    print(f"\nbenchmark ran {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
