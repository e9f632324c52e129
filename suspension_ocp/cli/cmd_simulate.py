"""``suspension-ocp simulate``: one design on one road, its metrics."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any

from ..exceptions import SuspensionOCPError
from ..metrics import METRIC_UNITS
from ..outputs import check_output_file
from .common import (
    add_road,
    add_vehicle,
    build,
    check_memory,
    controller_name,
    count,
    design_spec,
    fault_spec,
    figure_formats,
    make_road,
    memory_estimate,
    noise_spec,
    positive_count,
    real,
    road_for,
    vehicle_label,
)

__all__ = ["register", "run"]


def register(sub: Any, design_names: Sequence[str]) -> None:
    """Add the ``simulate`` command.

    Parameters
    ----------
    sub : argparse subparsers
        The subcommand registry.
    design_names : sequence of str
        The designs :func:`~suspension_ocp.studies.designs.build_design` knows.
    """
    from ..sim.integrators import INTEGRATORS

    sim = sub.add_parser("simulate", help="simulate one controller on one road",
                         description="Simulate one design on one road and print its metrics.")
    sim.add_argument("--controller", default=None, choices=design_names,
                     help="design (studies.designs.build_design); default passive (or the "
                          "design file's)")
    add_road(sim, "simulated time")
    sim.add_argument("--dt", type=real("s", minimum=0.0), default=None,
                     help="plant step; default the design's, chosen by a convergence check "
                          "(below 1e-5 s it warns)")
    sim.add_argument("--store-every", type=positive_count, default=1, metavar="K",
                     help="keep every K-th plant step of the time series (--save, --plot) "
                          "and compute the metrics from those samples; default 1 (all)")
    sim.add_argument("--integrator", default="auto", choices=INTEGRATORS,
                     help="plant integrator: auto (exact where the plant is linear, ros2w "
                          "on the hydraulic plant, ros2 otherwise), rk4, ros2 (L-stable "
                          "Rosenbrock), ros2w (ROS2 with the Jacobian of the stiff hydraulic "
                          "states only), exact")
    sim.add_argument("--ideal-force", action="store_true", default=None,
                     help="drive an ideal force actuator instead of the hydraulic cylinder")
    sim.add_argument("--sensor-noise", type=noise_spec, default=None, metavar="NAME=STD,...",
                     help="white measurement noise, name=std pairs in output units, e.g. "
                          "body_accel=0.05,suspension_deflection=1e-4")
    sim.add_argument("--noise-seed", type=count, default=None,
                     help="seed of the sensor noise (needs --sensor-noise); default 0")
    sim.add_argument("--fault", type=fault_spec, action="append", default=None,
                     metavar="SPEC",
                     help="a fault, repeatable: bias:SIGNAL=VALUE@T, drift:SIGNAL=RATE@T, "
                          "stuck:SIGNAL@T, dropout:SIGNAL@T+DURATION, noise:SIGNAL=STD, "
                          "delay:SECONDS (<= 0.02), supply:FRACTION@T (of p_s), valve@T "
                          "(spool jams); @T optional, 0 s; e.g. --fault stuck:body_accel@2.0 "
                          "--fault delay:0.01 --fault supply:0.5@3.0")
    sim.add_argument("--tire", default=None, choices=("linear", "unilateral"),
                     help="linear (the paper's: the tire also pulls; default) or unilateral "
                          "(the wheel leaves the road)")
    add_vehicle(sim)
    sim.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    sim.add_argument("--plot", default=None, metavar="FILE",
                     help="write the time-series figure; the suffix picks the format "
                          "(.png, .pdf, .svg, ...)")
    sim.add_argument("--save", default=None, metavar="FILE.npz",
                     help="write the full result (SimulationResult.save); must end in .npz")
    sim.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``simulate``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        Exit status.
    """
    import numpy as np

    from ..road import design_road_class
    from ..sim.simulate import simulate

    plot = check_output_file("--plot", args.plot, suffixes=figure_formats()) \
        if args.plot else None
    save = check_output_file("--save", args.save, suffixes=(".npz",)) if args.save else None
    noise = args.sensor_noise or {}
    if args.noise_seed is not None and not noise:
        raise SuspensionOCPError("--noise-seed seeds the sensor noise; pass --sensor-noise "
                                 "too, or drop --noise-seed")
    spec = design_spec(args)
    name = controller_name(args, "passive")
    default_road = "iso-c" if spec is None else f"iso-{spec.road_class.lower()}"
    road_name, seed, road_dt, duration = road_for(args, sim_dt=None, default=default_road)
    speed = (10.0 if spec is None else spec.speed) if args.speed is None else args.speed
    # The design's road class (the LQG's noise intensity) is the ISO road's, or the
    # study's class C for the bump and measured roads.
    design = build(args, name, speed=speed, road_class=design_road_class(road_name),
                   ideal_force=args.ideal_force, tire=args.tire)
    # The design's step was chosen for integrator="auto"; another integrator without
    # --dt gets its own step from the simulator's convergence check.
    dt = args.dt if args.dt is not None else (design.dt if args.integrator == "auto" else None)
    step = dt if dt is not None else design.dt  # for the memory estimate
    road_dt = step if road_dt is None else road_dt
    for output in noise:
        design.plant.output_index(output)  # an unknown output fails here, before the run
    if duration is not None:
        check_memory(memory_estimate(design.plant, design.controller, dt=step,
                                     duration=duration, road_dt=road_dt,
                                     store_every=args.store_every),
                     f"a {duration:g} s run at dt = {step:g} s")
    road = make_road(args, road_name, seed, road_dt, duration, speed=speed)
    if duration is None:
        check_memory(memory_estimate(design.plant, design.controller, dt=step,
                                     duration=road.duration, road_dt=road_dt,
                                     store_every=args.store_every),
                     f"a {road.duration:g} s run at dt = {step:g} s")
    plant, controller = design.plant, design.controller
    if args.fault:
        from ..studies.faults import apply_faults

        loop = apply_faults(plant, controller, args.fault, noise)
        plant, controller, noise = loop.plant, loop.controller, loop.sensor_noise
    noise_seed = (0 if args.noise_seed is None else args.noise_seed) if noise else None
    result = simulate(plant, controller, road, dt=dt, integrator=args.integrator,
                      duration=road.duration, sensor_noise=noise or None,
                      rng=np.random.default_rng(noise_seed) if noise else None,
                      store_every=args.store_every)
    label = road_name if road_name != "file" else f"file:{args.road_file}"
    settings = {
        "controller": name,
        "road": label,
        "speed": speed,
        "design_speed": design.spec.speed,
        "design_road_class": design.spec.road_class,
        "duration": float(result.metadata["duration_s"]),
        "seed": seed,
        "dt": result.metadata["dt_s"],
        "integrator": result.metadata["integrator"],
        "store_every": args.store_every,
        "road_dt": road_dt,
        "ideal_force": design.spec.ideal_force,
        "tire": design.spec.tire,
        "sensor_noise": noise,
        "faults": [f.spec for f in args.fault or ()],
        "noise_seed": noise_seed,
        "vehicle": vehicle_label(args),
        "design_notes": list(design.notes),
    }
    if plot:
        from ..plotting import plot_time_series, save_figure

        # the default title names the controller and the road (class, bump, file name)
        written = save_figure(plot_time_series([result]), plot)
        # --json keeps standard output for the metrics object: say it on standard error
        print(f"wrote the figure {written.resolve()}", file=sys.stderr if args.json else
              sys.stdout)
    if save:
        result.save(save)
    if args.json:
        print(json.dumps({**result.metrics, "settings": settings}))
    else:
        seed_text = f", seed {seed}" if seed is not None else ""
        print(f"{name} on {label} at {speed:g} m/s, {settings['duration']:g} s{seed_text}; "
              f"designed for class {design.spec.road_class} at {design.spec.speed:g} m/s; "
              f"vehicle {settings['vehicle']}")
        for note in design.notes:
            print(f"  note: {note}")
        for key, value in result.metrics.items():
            unit = METRIC_UNITS.get(key, "")
            text = f"{value:.6g}" if isinstance(value, float) else str(value)
            print(f"  {key:<30} {text:>14} {unit}")
    return 0
