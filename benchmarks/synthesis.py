"""Margin-constrained synthesis against NSGA-II on the same objective, bounds and margin floor.

Both minimise the RMS body acceleration (stationary, at the sampling instants)
of a state feedback on the loop the tuner designs for by default: the car
behind the force loop's lag (1/k_p = 3.3 ms) sampled at the hydraulic
controller period (0.2 ms), ISO 8608 class C at 10 m/s, under the paper's
3-sigma RMS bounds with the force bound from the vehicle's actuator, and the
margin floor of the CI gate (GM 6 dB both ways, PM 45 deg, delay 5 ms, as
``loop_margins`` measures them at the actuator). Neither gain reads the
lagged force.

* ``margin_h2_design`` (refined): the local search over the gain with the
  floor's sensitivity disk and delay weight on a grid, then the independent
  checks (sampled Lyapunov RMS, ``loop_margins``, bounded-real certificates)
  included in its time; its search alone is shown too.
* ``margin_h2_design`` (lmi): the one common-Lyapunov SDP, for its conservatism.
* NSGA-II (pymoo) over the paper's LQR weights q1..q4, r of the ideal-force
  car, each candidate's gain run behind the lag, with every bound and margin of
  the floor as constraints (``loop_margins`` on each candidate).

Every design is then checked on the linearised hydraulic car (valve, chambers
and the force loop (27)), broken at the force demand.

Run::

    .venv/bin/python benchmarks/synthesis.py [--vehicle truck|car] [--pop-size 40]
                                             [--n-gen 40] [--seed 1] [--repeat 7]

Prints figures; it is not a pass/fail test. BLAS threads are pinned to one.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import datetime  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

from suspension_ocp.exceptions import InfeasibleDesignError  # noqa: E402
from suspension_ocp.models.quarter_car import quarter_car  # noqa: E402
from suspension_ocp.params import VehicleParams  # noqa: E402
from suspension_ocp.studies.hydraulic_loop import hydraulic_loop_margins  # noqa: E402
from suspension_ocp.synthesis.covariance import sampled_closed_loop_rms  # noqa: E402
from suspension_ocp.synthesis.h2 import RMSBounds  # noqa: E402
from suspension_ocp.synthesis.loop_plants import (  # noqa: E402
    actuator_force_authority,
    with_actuator_lag,
)
from suspension_ocp.synthesis.lqr_tuning import nsga2_lqr_tuning  # noqa: E402
from suspension_ocp.synthesis.margin_floor import MarginFloor  # noqa: E402
from suspension_ocp.synthesis.margin_h2 import margin_h2_design  # noqa: E402
from suspension_ocp.synthesis.margins import loop_margins  # noqa: E402

PERIOD = 1e-3  # s, the outer controllers' period on the hydraulic plant (designs.OUTER_PERIOD)
K_P = 300.0  # 1/s, studies.designs.FORCE_LOOP_GAIN


def _vehicle(name: str) -> VehicleParams:
    if name == "truck":
        return VehicleParams.paper()
    # the issue's passenger car; tire damping and travel Table 4's
    return dataclasses.replace(VehicleParams.paper(), sprung_mass=400.0, unsprung_mass=40.0,
                               suspension_stiffness=20e3, suspension_damping=1500.0,
                               tire_stiffness=200e3)


def _cpu() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _row(label: str, sys, K, floor: MarginFloor, seconds: float, vehicle) -> str:
    rms = sampled_closed_loop_rms(sys, K, period=PERIOD, roughness="C", speed=10.0)
    m = loop_margins(sys, K, period=PERIOD)
    h = hydraulic_loop_margins(K, sys.state_names, vehicle=vehicle)
    ok = "yes" if floor.met_by(m) else "NO"
    ok_h = "yes" if floor.met_by(h) else "NO"
    return (f"{label:<34}{rms['body_accel']:>9.4f}{seconds:>10.3f}   "
            f"{m.gain_margin_upper_db:+6.2f} {m.phase_margin_deg:5.1f} {m.delay_margin_ms:6.2f} "
            f"{ok:>4}   {h.gain_margin_upper_db:+6.2f} {h.phase_margin_deg:5.1f} "
            f"{h.delay_margin_ms:6.2f} {ok_h:>4}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vehicle", default="truck", choices=("truck", "car"))
    parser.add_argument("--pop-size", type=int, default=40)
    parser.add_argument("--n-gen", type=int, default=40)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--repeat", type=int, default=7, help="timings of the refined design")
    args = parser.parse_args()
    warnings.simplefilter("ignore")

    vehicle = _vehicle(args.vehicle)
    car = quarter_car(vehicle).linearize()
    sys = with_actuator_lag(car, 1.0 / K_P)
    bounds = RMSBounds.paper(vehicle, force_authority=actuator_force_authority(vehicle))
    floor = MarginFloor()
    kw = dict(roughness="C", speed=10.0, period=PERIOD, bounds=bounds, floor=floor,
              gain_states=car.state_names)
    margin_h2_design(sys, **kw)  # warm-up: cvxpy/Clarabel import and first compilation

    times, solve = [], []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        refined = margin_h2_design(sys, **kw)
        times.append(time.perf_counter() - t0)
        solve.append(refined.solve_time)
    t_ref, t_search = statistics.median(times), statistics.median(solve)
    t0 = time.perf_counter()
    try:
        lmi = margin_h2_design(sys, method="lmi", **kw)
    except InfeasibleDesignError as exc:
        lmi = None
        lmi_msg = str(exc)
    t_lmi = time.perf_counter() - t0
    t0 = time.perf_counter()
    ga = nsga2_lqr_tuning(sys, roughness="C", speed=10.0, bounds=bounds, floor=floor,
                          period=PERIOD, lqr_system=car, pop_size=args.pop_size,
                          n_gen=args.n_gen, seed=args.seed)
    t_ga = time.perf_counter() - t0

    load = " ".join(f"{x:.1f}" for x in os.getloadavg())
    print(f"{datetime.date.today()}, {_cpu()}, {os.cpu_count()} cores (load average {load}), "
          f"Python {platform.python_version()}; vehicle {args.vehicle}, hydraulic loop (lag "
          f"{1e3 / K_P:.2f} ms, period {PERIOD * 1e3:g} ms), class C at 10 m/s")
    print(f"floor GM {floor.gain_margin_db:g} dB, PM {floor.phase_margin_deg:g} deg, delay "
          f"{floor.delay_margin_ms:g} ms; bounds " + ", ".join(
              f"{k} {v:.4g}" for k, v in bounds.as_dict().items()))
    print()
    print(f"{'method':<34}{'accel':>9}{'time':>10}   {'--- design model ---':>27}   "
          f"{'--- hydraulic loop ---':>27}")
    print(f"{'':<34}{'m/s^2':>9}{'s':>10}   {'GM+':>6} {'PM':>5} {'delay':>6} {'ok':>4}   "
          f"{'GM+':>6} {'PM':>5} {'delay':>6} {'ok':>4}")
    print(_row(f"margin_h2_design refined (median {args.repeat})", sys, refined.K, floor,
               t_ref, vehicle))
    print(f"{'  of which the search':<34}{'':>9}{t_search:>10.3f}")
    if lmi is not None:
        print(_row("margin_h2_design lmi", sys, lmi.K, floor, t_lmi, vehicle))
    else:
        print(f"{'margin_h2_design lmi':<34}{'none':>9}{t_lmi:>10.3f}   ({lmi_msg[:60]}...)")
    five = margin_h2_design(sys, **{**kw, "gain_states": None})
    print(_row("refined, gain on the lagged force too", sys, five.K, floor, five.solve_time,
               vehicle))
    feas = "" if ga.feasible else "  (no feasible design)"
    print(_row(f"NSGA-II {args.pop_size}x{args.n_gen} (LQR, seed {args.seed})", sys, ga.K,
               floor, t_ga, vehicle) + feas)
    print()
    print(f"NSGA-II / refined: objective ratio {ga.objective_rms / refined.objective_rms:.4f}, "
          f"time ratio {t_ga / t_ref:.0f} (whole call) and {t_ga / t_search:.0f} (search); "
          f"{ga.n_evaluations} NSGA-II evaluations")
    if lmi is not None:
        print(f"common-Lyapunov LMI / refined: objective ratio "
              f"{lmi.objective_rms / refined.objective_rms:.3f}")
    print()
    print("conservatism of the common-Lyapunov LMI (RMS body acceleration, m/s^2):")
    print(f"{'loop':<28}{'floor':<34}{'lmi':>9}{'refined':>9}{'ratio':>7}")
    loops = (("hydraulic (lag), car states", sys, kw),
             ("ideal-force car, 1 ms", car, {**kw, "period": 1e-3, "gain_states": None}))
    for loop_label, plant, base in loops:
        for label, fl in (("none (convex)", None),
                          ("GM 6 dB, PM 45 deg", MarginFloor(delay_margin_ms=0.0)),
                          ("GM 6 dB, PM 45 deg, delay 5 ms", floor)):
            ref = margin_h2_design(plant, **{**base, "floor": fl})
            try:
                a = margin_h2_design(plant, method="lmi", **{**base, "floor": fl}).objective_rms
                text = f"{a:>9.4f}{ref.objective_rms:>9.4f}{a / ref.objective_rms:>7.2f}"
            except InfeasibleDesignError:
                text = f"{'infeas.':>9}{ref.objective_rms:>9.4f}{'-':>7}"
            print(f"{loop_label:<28}{label:<34}{text}")

if __name__ == "__main__":
    main()
