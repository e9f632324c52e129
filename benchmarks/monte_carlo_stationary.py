"""Monte Carlo records against the stationary prediction, on the study's road with its run-in.

Prints the table of ``docs/fpl-tuning.md`` (Monte Carlo check)::

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/monte_carlo_stationary.py [--seeds 100]

For the LQR and the rule and tuned FPLs (ideal-force car), the FPLs also with their fuzzy
gains held at the operating point (quantisation factors a millionth of the design's):
the mean RMS of ``--seeds`` records (seeds 1000..) of 10 s after the study's run-in on
the spectral road at its 5 ms step, in % from the linearised loop's stationary value on
the same road (:func:`~suspension_ocp.studies.stationary.band_limited_rms`), with the
95 % half-width. Not a timing benchmark.
"""

from __future__ import annotations

import argparse

from suspension_ocp.road import DEFAULT_ROAD_DT, DEFAULT_ROAD_METHOD, iso8608_road
from suspension_ocp.sim.simulate import simulate
from suspension_ocp.studies.monte_carlo import (
    MonteCarloSettings,
    build_row,
    record_indicators,
    t_interval,
)
from suspension_ocp.studies.stationary import band_limited_rms, held_fuzzy_gains

QUANTITIES = ("body_accel", "suspension_deflection", "dynamic_tire_load", "actuator_force")


def main() -> None:
    """Run the comparison and print its lines."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=100)
    args = ap.parse_args()
    run_in = MonteCarloSettings().run_in
    for row in ("lqr", "fpl", "fpl-tuned"):
        d = build_row(row, ideal_force=True)
        st = band_limited_rms(d.margin_plant, d.margin_controller.linearize(),
                              roughness="C", speed=10.0)
        cases = [("as designed", d)]
        if row != "lqr":
            cases.append(("gains held", held_fuzzy_gains(d)))
        for label, design in cases:
            recs = [record_indicators(simulate(design.plant, design.controller, iso8608_road(
                "C", speed=10.0, duration=run_in + 10.0, dt=DEFAULT_ROAD_DT, seed=1000 + s,
                method=DEFAULT_ROAD_METHOD), dt=design.dt), discard=run_in)
                for s in range(args.seeds)]
            cells = []
            for q in QUANTITIES:
                iv = t_interval([r[f"rms_{q}"] for r in recs])
                cells.append(f"{q} {100 * (iv.mean / st[q] - 1):+.2f} +/- "
                             f"{100 * iv.half_width / st[q]:.2f} %")
            print(f"{row:10s} {label:12s} " + "; ".join(cells), flush=True)


if __name__ == "__main__":
    main()
