"""``suspension-ocp tune --design fpl``: the FPL tuned by gradients of its stationary RMS."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from ..exceptions import InfeasibleDesignError, SuspensionOCPError
from ..outputs import atomic_directory, check_output_dir
from .common import TUNE_WRITER, design_road, vehicle_source

__all__ = ["FPL_DESIGN", "run_fpl"]

FPL_DESIGN = "fpl"
"""The word ``tune --design`` takes, instead of a design file, to tune the FPL."""

# options of the state-feedback tuner that mean nothing to the FPL's
_STATE_FEEDBACK_ONLY = (("period", None), ("method", None), ("robust", False), ("pareto", 0))


def _json_safe(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _margins(m: Any) -> dict[str, Any]:
    return {"sensitivity_peak": m.sensitivity_peak,
            "gain_margin_lower_db": m.gain_margin_lower_db,
            "gain_margin_upper_db": m.gain_margin_upper_db,
            "phase_margin_deg": m.phase_margin_deg, "delay_margin_ms": m.delay_margin_ms,
            "disk_margin": m.disk_margin}


def run_fpl(args: argparse.Namespace) -> int:
    """Run ``tune --design fpl``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``tune`` command line.

    Returns
    -------
    int
        0 with the tuned design, 1 when it is below the margin floor (without
        ``--allow-fragile``) or the tuning finds no design within its constraints.
    """
    for name, default in _STATE_FEEDBACK_ONLY:
        if getattr(args, name) not in (default,):
            flag = "--" + name.replace("_", "-")
            raise SuspensionOCPError(
                f"{flag} is an option of the state-feedback tuner; --design fpl tunes the "
                f"FPL design (drop {flag})")
    from ..control.fpl_linear import FPL_TUNABLE
    from ..studies.fpl_tuning import TUNABLE, fpl_tuning
    from ..synthesis.lyapunov_gradient import sensitivity_peak_for
    from ..synthesis.margin_floor import MarginFloor

    args.design = None  # the word, not a design file: the vehicle is --vehicle's
    out = None if args.out is None else check_output_dir("--out", args.out,
                                                         command=TUNE_WRITER)
    floor = MarginFloor(gain_margin_db=args.min_gain_margin_db,
                        phase_margin_deg=args.min_phase_margin_deg,
                        delay_margin_ms=args.min_delay_margin_ms)
    ms = sensitivity_peak_for(floor.gain_margin_db, floor.phase_margin_deg)
    source = vehicle_source(args)
    speed = 10.0 if args.speed is None else args.speed
    log = sys.stderr if args.json else sys.stdout
    what = ", LQR weights q1..q4" if args.tune_lqg_weights else ""
    print(f"tuning the FPL (impedance, position gains, washout{what}) on the "
          f"{'ideal-force car' if args.loop == 'ideal' else 'car behind the force loop lag'}"
          f"; |S| <= {ms:.4g} for GM {floor.gain_margin_db:g} dB, PM "
          f"{floor.phase_margin_deg:g} deg", file=log)
    try:
        result = fpl_tuning(None if source is None else source.vehicle,
                            actuator=None if source is None else source.actuator,
                            road_class=design_road(args), speed=speed,
                            ideal_force=args.loop == "ideal", force_rms=args.max_force_rms,
                            max_deflection_rms=args.max_deflection_rms,
                            max_tire_load_rms=args.max_tire_load_rms, max_sensitivity=ms,
                            free=TUNABLE if args.tune_lqg_weights else FPL_TUNABLE)
    except InfeasibleDesignError as exc:
        print(f"no tuned FPL: {exc}", file=sys.stderr)
        return 1
    problems = floor.violations(result.tuned_margins)
    row = {
        "name": "tuned_fpl", "loop": args.loop, "meets_floor": not problems,
        "parameters": {n: {"rule": float(a), "tuned": float(b)} for n, a, b in zip(
            result.parameter_names, result.start_values, result.tuned_values, strict=True)},
        "passive_rms": result.passive_rms, "rule_rms": result.start_rms,
        "tuned_rms": result.tuned_rms, "bounds": result.bounds,
        "objective": {"rule": result.start_objective, "tuned": result.tuned_objective},
        "max_sensitivity": ms, "rule_margins": _margins(result.start_margins),
        "tuned_margins": _margins(result.tuned_margins),
        "solver": {"status": result.tuning.status, "iterations": result.tuning.iterations,
                   "seconds": result.tuning.seconds},
    }
    row = _json_safe(row)
    if args.json:
        print(json.dumps(row))
    else:
        print(result.summary())
    if problems:
        print("tuned FPL below the margin floor: " + "; ".join(problems)
              + ("" if args.allow_fragile else " (not written; --allow-fragile keeps it)"),
              file=sys.stderr)
        if not args.allow_fragile:
            return 1
    if out is not None:
        with atomic_directory(out, command=TUNE_WRITER, name="--out") as tmp:
            result.design.save(tmp / "design.toml")
            (tmp / "tuning.json").write_text(json.dumps(row, indent=1) + "\n",
                                             encoding="utf-8")
        print(f"wrote {out / 'design.toml'} (simulate --design {out / 'design.toml'}), "
              f"{out / 'tuning.json'}", file=log)
    return 0
