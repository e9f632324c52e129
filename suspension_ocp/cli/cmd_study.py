"""``suspension-ocp bound`` and ``suspension-ocp reproduce``: the optimum and the paper's study."""

from __future__ import annotations

import argparse
from typing import Any

from ..outputs import check_output_dir
from .common import (
    DEFAULT_ROAD_DT,
    DEFAULT_ROAD_METHOD,
    ROAD_METHODS,
    actuator,
    add_road,
    add_vehicle,
    check_memory,
    count,
    design_spec,
    make_road,
    real,
    road_for,
    vehicle,
    vehicle_label,
)

__all__ = ["register", "run_bound", "run_reproduce"]


def register(sub: Any) -> None:
    """Add the ``bound`` and ``reproduce`` commands.

    Parameters
    ----------
    sub : argparse subparsers
        The subcommand registry.
    """
    bnd = sub.add_parser("bound", help="full-preview optimal bound on a road record, and "
                                       "each design's distance from it",
                         description="The full-preview optimal bound on one road record and "
                                     "each design's score against it.")
    add_road(bnd, "record length")
    add_vehicle(bnd)
    bnd.set_defaults(func=run_bound)

    rep = sub.add_parser("reproduce", help="run the paper's study and write results/",
                         description="Run the paper's study and write its tables and figures.")
    rep.add_argument("--out", default="results", metavar="DIR",
                     help="output folder (replaced as a whole if written by reproduce before)")
    rep.add_argument("--fast", action="store_true", help="short records (for CI smoke runs)")
    rep.add_argument("--jobs", type=count, default=1,
                     help="worker processes for the runs (1: this process); the files do not "
                          "depend on it")
    rep.add_argument("--seeds", type=_records, default=None, metavar="N",
                     help="road seeds of the Monte Carlo Table 5 (>= 2; default 160, or 3 "
                          "with --fast)")
    rep.add_argument("--sweep-seeds", type=_records, default=None, metavar="N",
                     help="road seeds per speed of the speed sweep with intervals (>= 2; "
                          "default 16, or 2 with --fast)")
    rep.add_argument("--road-method", choices=ROAD_METHODS, default=DEFAULT_ROAD_METHOD,
                     help="random road: spectral (default), the ISO 8608 spectrum in the "
                          "paper's band 0.011-2.83 1/m, which converges in the road step; or "
                          "filtered-noise, the paper's reading (9), whose white road velocity "
                          "leaves the tire load unconverged (docs/convergence.md)")
    rep.add_argument("--road-dt", type=_road_step, default=None, metavar="S",
                     help=f"step of the random road (s); default {DEFAULT_ROAD_DT:g} s, where "
                          "halving it and the plant step moves no Table 5 figure by more than "
                          "0.5 %%; the paper samples (9) at 0.01 s")
    rep.add_argument("--run-in", type=real("s", minimum=0.0, strict=False),
                     default=None, metavar="S",
                     help="start of every Monte Carlo record left out, so the record means "
                          "estimate the stationary values (s); default "
                          "2 s (MonteCarloSettings.run_in), 0 for records from rest")
    add_vehicle(rep)
    rep.set_defaults(func=run_reproduce)


def _road_step(text: str) -> float:
    """argparse type: a road step in seconds, > 0 and at most 0.05 s."""
    value = real("s", minimum=0.0)(text)
    if value > 0.05:
        raise argparse.ArgumentTypeError(f"must be at most 0.05 s (the road must resolve the "
                                         f"wheel hop); got {text!r}")
    return value


def _records(text: str) -> int:
    """argparse type: a number of records, an integer >= 2 (an interval needs two)."""
    value = count(text)
    if value < 2:
        raise argparse.ArgumentTypeError(f"must be an integer >= 2 (records; an interval "
                                         f"needs two); got {text!r}")
    return value


def _source(args: argparse.Namespace) -> dict[str, Any]:
    spec = design_spec(args)
    return dict(design=spec, vehicle=None if spec is not None else vehicle(args),
                actuator=None if spec is not None else actuator(args))


def run_bound(args: argparse.Namespace) -> int:
    """Run ``bound``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        Exit status.
    """
    from ..studies.paper import LABELS, design_scores

    speed = 10.0 if args.speed is None else args.speed
    road_name, seed, road_dt, duration = road_for(args, sim_dt=1e-3)
    if duration is not None:
        # the road, and the NLP: 16 kB per 1 ms step, the marginal peak RSS of
        # `bound --duration 5` (238 MB) against `--duration 20` (476 MB)
        check_memory(duration / road_dt * 24.0 + duration / 1e-3 * 16e3,
                     f"a {duration:g} s optimal bound")
    road = make_road(args, road_name, seed, road_dt, duration, speed=speed)
    bound, scores = design_scores(road, duration=road.duration, **_source(args))
    print(f"optimal bound on {road_name} at {speed:g} m/s, {bound.time[-1] + 1e-3:g} s "
          f"(IPOPT {bound.status}, {bound.solve_time:.1f} s); objective: mean of "
          f"mean(x^2)/RMS_passive^2 over accel, deflection, tire load; vehicle "
          f"{vehicle_label(args)}")
    print(f"  {'bound':<8} {bound.objective:.4f}")
    for name, score in scores.items():
        print(f"  {LABELS.get(name, name):<8} {score:.4f}  ({score / bound.objective:.2f} x bound)")
    return 0


def run_reproduce(args: argparse.Namespace) -> int:
    """Run ``reproduce``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        Exit status.
    """
    from ..studies.monte_carlo import MonteCarloSettings
    from ..studies.paper import STUDY_WRITER, StudySettings, run_paper_study

    out = check_output_dir("--out", args.out, command=STUDY_WRITER)
    base = MonteCarloSettings(n_seeds=3, sweep_seeds=2) if args.fast else MonteCarloSettings()
    mc = MonteCarloSettings(
        n_seeds=base.n_seeds if args.seeds is None else args.seeds,
        sweep_seeds=base.sweep_seeds if args.sweep_seeds is None else args.sweep_seeds,
        run_in=base.run_in if args.run_in is None else args.run_in)
    settings = StudySettings(road_method=args.road_method,
                             road_dt=DEFAULT_ROAD_DT if args.road_dt is None else args.road_dt)
    run_paper_study(out, settings=settings, fast=args.fast, progress=True, jobs=args.jobs,
                    monte_carlo=mc, **_source(args))
    return 0
