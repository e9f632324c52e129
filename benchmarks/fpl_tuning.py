"""The tuned FPL against the rule FPL, in one run: tuning, impedance rule, Monte Carlo.

Run (about 3-5 min on one core)::

    .venv/bin/python benchmarks/fpl_tuning.py [--seeds 16] [--duration 60]

It prints, for the paper's truck on the class C road at 10 m/s:

1. ``fpl_tuning()`` for the hydraulic design (the car behind the force loop's
   lag, what ``suspension-ocp tune --design fpl`` runs) and for the
   ideal-force design: parameters, stationary RMS, margins, solver time;
2. the impedance alone tuned (the position gains and the washout kept at the
   rule's values) against the impedance of the paper's rule (37)-(38): its
   natural frequency, damping ratio, DC gain and the objective;
3. ``--seeds`` Monte Carlo records of ``--duration`` s (after 5 s) of the
   ideal-force rule and tuned designs, simulated as they are (fuzzy gains,
   saturation), the road (9) at a 1 ms step: each RMS mean with its 95 %
   interval next to the stationary value of the linearised loop. The tire
   load is taken as the stationary figures take it, ``k_t (z_u - z_r) + c_t
   dz_u`` (without the white road-velocity term ``-c_t dz_r``).

Figures, not a pass/fail test.
"""

from __future__ import annotations

import os

os.environ["OMP_NUM_THREADS"] = "1"
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy import stats  # noqa: E402

from suspension_ocp.road import iso8608_road  # noqa: E402
from suspension_ocp.sim.simulate import simulate  # noqa: E402
from suspension_ocp.studies.fpl_tuning import fpl_tuning  # noqa: E402
from suspension_ocp.synthesis.covariance import QUANTITIES, controller_rms  # noqa: E402

ROAD = dict(roughness="C", speed=10.0)


def _impedance_line(label, imp):
    wn = math.sqrt(imp.k_d / imp.m_d)
    return (f"  {label:<22} m_d {imp.m_d:10.4g} kg  c_d {imp.c_d:10.4g} N s/m  k_d "
            f"{imp.k_d:10.4g} N/m  omega_n {wn:7.3g} rad/s ({wn / 2 / math.pi:.3g} Hz)  zeta "
            f"{imp.damping_ratio:5.3g}  1/k_d {1e3 / imp.k_d * 1e3:7.3g} mm/kN")


def _monte_carlo(design, seeds, duration, settle=5.0):
    v = design.spec.vehicle
    out = {q: [] for q in QUANTITIES}
    for seed in seeds:
        road = iso8608_road("C", speed=10.0, duration=duration + settle, dt=1e-3, seed=seed,
                            stationary_start=True)
        res = simulate(design.plant, design.controller, road, dt=design.dt)
        keep = res.time >= settle
        series = {"body_accel": res.signal("body_accel"),
                  "suspension_deflection": res.signal("suspension_deflection"),
                  "dynamic_tire_load": v.tire_stiffness * res.signal("tire_deflection")
                  + v.tire_damping * res.signal("wheel_velocity"),
                  "actuator_force": res.signal("actuator_force")}
        for q, s in series.items():
            x = s[keep]
            out[q].append(float(np.sqrt(np.mean((x - x.mean()) ** 2))))
    return {q: np.array(x) for q, x in out.items()}


def main() -> None:
    """Run the benchmark (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=16)
    ap.add_argument("--duration", type=float, default=60.0)
    args = ap.parse_args()
    results = {}
    for label, ideal in (("hydraulic (lag plant)", False), ("ideal force", True)):
        t0 = time.perf_counter()
        r = fpl_tuning(ideal_force=ideal)
        print(f"== 1. fpl_tuning, {label}: {time.perf_counter() - t0:.1f} s in all")
        print(r.summary())
        results[ideal] = r
    print("== 2. the impedance (35): the rule (37)-(38), tuned alone, tuned with the rest")
    t0 = time.perf_counter()
    alone = fpl_tuning(free=("target_mass", "target_damping", "target_stiffness"))
    print(f"  (impedance alone: {time.perf_counter() - t0:.1f} s)")
    full = results[False]
    print(_impedance_line("rule (37)-(38)", full.start.spec.impedance))
    print(_impedance_line("tuned alone", alone.design.spec.impedance))
    print(_impedance_line("tuned with the rest", full.design.spec.impedance))
    print(f"  objective (mean RMS ratio to passive): rule {full.start_objective:.4f}, "
          f"impedance alone {alone.tuned_objective:.4f}, all {full.tuned_objective:.4f}")
    for label, r in (("rule", full.start_rms), ("impedance alone", alone.tuned_rms),
                     ("all", full.tuned_rms)):
        print(f"  {label:<16}" + "  ".join(f"{q} {r[q]:.4g}" for q in QUANTITIES))
    print(f"== 3. Monte Carlo, ideal-force designs, {args.seeds} x {args.duration:g} s, "
          "95 % intervals")
    r = results[True]
    seeds = range(args.seeds)
    t = stats.t.ppf(0.975, args.seeds - 1)
    for label, design in (("rule FPL", r.start), ("tuned FPL", r.design)):
        pred = controller_rms(r.plant, design.margin_controller.linearize(), **ROAD)
        t0 = time.perf_counter()
        mc = _monte_carlo(design, seeds, args.duration)
        print(f"  {label} ({time.perf_counter() - t0:.1f} s)")
        for q in QUANTITIES:
            x = mc[q]
            half = t * x.std(ddof=1) / math.sqrt(x.size)
            print(f"    {q:<24} stationary {pred[q]:10.4g}  MC {x.mean():10.4g} +/- "
                  f"{half:8.3g} ({(x.mean() / pred[q] - 1) * 100:+5.1f} %, interval "
                  f"{half / x.mean() * 100:4.1f} %)")


if __name__ == "__main__":
    main()
