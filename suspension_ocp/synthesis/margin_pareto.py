"""The comfort / grip Pareto front under a margin floor.

:func:`margin_pareto_front` sweeps the RMS tire-load bound of
:func:`~suspension_ocp.synthesis.margin_h2.margin_h2_design`: each point is the
minimum-acceleration design meeting the RMS bounds and the margin floor at the
loop it will run on, warm-started from its neighbour. A point without a
design meeting both is kept with NaN values; a design below the floor is
never part of the front.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import InfeasibleDesignError, SuspensionOCPError
from ..models.linear import LinearSystem
from ..progress import Progress
from .covariance import QUANTITIES
from .h2 import ParetoFront, RMSBounds, resolve_bounds
from .margin_floor import DEFAULT_FLOOR, MarginFloor
from .margin_h2 import MarginDesign, margin_h2_design

__all__ = ["MarginParetoFront", "margin_pareto_front"]


@dataclasses.dataclass(frozen=True)
class MarginParetoFront(ParetoFront):
    """A :class:`~suspension_ocp.synthesis.h2.ParetoFront` whose points meet a margin floor.

    Attributes
    ----------
    designs : tuple of MarginDesign or None
        The design of each point (None where no design meets the bounds and
        the floor).
    floor : MarginFloor or None
        The floor every design meets.
    period : float or None
        Controller period of the designs (s).
    """

    designs: tuple[MarginDesign | None, ...] = ()
    floor: MarginFloor | None = None
    period: float | None = None

    def to_csv(self, path: str | Path) -> Path:
        """One row per point: bounds, RMS values, measured margins and the gain.

        Parameters
        ----------
        path : str or Path
            The CSV file to write (overwritten).

        Returns
        -------
        Path
        """
        path = Path(path)
        nx = self.gains.shape[1]
        keys = ("gain_margin_db", "phase_margin_deg", "delay_margin_ms", "disk_margin")
        with path.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(["tire_load_bound [N]", "deflection_bound [m]", "force_bound [N]",
                        "rms_body_accel [m/s^2]", "rms_dynamic_tire_load [N]",
                        "rms_suspension_deflection [m]", "rms_actuator_force [N]",
                        "gain_margin [dB]", "phase_margin [deg]", "delay_margin [ms]",
                        "disk_margin [-]", "status"] + [f"K{i + 1}" for i in range(nx)])
            for i, d in enumerate(self.designs):
                m = d.as_dict() if d is not None else {}
                w.writerow(
                    [repr(float(self.tire_load_bounds[i])), repr(float(self.deflection_bounds[i])),
                     repr(self.force_bound), repr(float(self.rms_body_accel[i])),
                     repr(float(self.rms_dynamic_tire_load[i])),
                     repr(float(self.rms_suspension_deflection[i])),
                     repr(float(self.rms_actuator_force[i]))]
                    + [repr(float(m.get(k, math.nan))) for k in keys] + [self.status[i]]
                    + [repr(float(k)) for k in self.gains[i]]
                )
        return path


def margin_pareto_front(
    sys: LinearSystem,
    *,
    roughness: str | float,
    speed: float,
    period: float | None,
    tire_load_bounds: Sequence[float] | np.ndarray | int,
    bounds: RMSBounds | None = None,
    floor: MarginFloor | None = DEFAULT_FLOOR,
    gain_states: Sequence[str] | None = None,
    progress: bool = True,
) -> MarginParetoFront:
    """Minimum RMS body acceleration per tire-load bound, every point meeting the floor.

    Parameters
    ----------
    sys : LinearSystem
        Continuous plant the designs are for (see
        :func:`~suspension_ocp.synthesis.margin_h2.margin_h2_design`).
    roughness, speed
        Road: ISO 8608 class or ``G_q(n0)`` (m^3), and speed (m/s).
    period : float or None
        Controller period (s).
    tire_load_bounds : array_like or int
        RMS tire-load bounds (N), each > 0; or a number of points ``n >= 2``:
        from the tire load of the minimum-acceleration design (where the bound
        stops binding) down to just above the smallest tire load any design
        meeting the floor reaches (a search minimising it).
    bounds : RMSBounds, optional
        The deflection and force bounds (its tire-load bound is swept);
        default :meth:`RMSBounds.paper`.
    floor : MarginFloor or None
        Margin floor of every point (None: none).
    gain_states : sequence of str, optional
        The states the gains may use (see
        :func:`~suspension_ocp.synthesis.margin_h2.margin_h2_design`).
    progress : bool
        Show the progress on stderr.

    Returns
    -------
    MarginParetoFront
        Points ordered from the loosest tire-load bound to the tightest.
    """
    t0 = time.perf_counter()
    base = resolve_bounds(bounds)
    road = dict(roughness=roughness, speed=speed, period=period, floor=floor,
                gain_states=gain_states)
    if isinstance(tire_load_bounds, (int, np.integer)) and not isinstance(tire_load_bounds, bool):
        n = int(tire_load_bounds)
        if n < 2:
            raise SuspensionOCPError(
                f"tire_load_bounds as a point count must be >= 2; got {tire_load_bounds}"
            )
        loose = dataclasses.replace(base, dynamic_tire_load=math.inf)
        top = margin_h2_design(sys, bounds=loose, **road)
        low = margin_h2_design(sys, bounds=loose, objective="dynamic_tire_load",
                               initial_gain=top.K, **road)
        hi, lo = top.rms["dynamic_tire_load"], low.rms["dynamic_tire_load"] * (1 + 2e-3)
        grid = np.linspace(hi, lo, n) if hi > lo else np.full(n, hi)
        start: Any = top.K
    else:
        grid = np.sort(np.atleast_1d(np.asarray(tire_load_bounds, dtype=float)).ravel())[::-1]
        if grid.size == 0 or not np.all(np.isfinite(grid)) or np.any(grid <= 0):
            raise SuspensionOCPError(
                "tire_load_bounds must be a non-empty array of finite RMS loads > 0 N (or a "
                f"number of points >= 2); got {tire_load_bounds!r}"
            )
        start = None
    out = {k: np.full(grid.size, np.nan) for k in QUANTITIES}
    gains = np.full((grid.size, sys.n_states), np.nan)
    designs: list[MarginDesign | None] = []
    status = []
    bar = Progress("pareto", grid.size, enabled=progress)
    for i, b in enumerate(grid):
        try:
            d = margin_h2_design(sys, bounds=dataclasses.replace(base, dynamic_tire_load=b),
                                 initial_gain=start, **road)
        except InfeasibleDesignError as exc:
            d = None
            status.append(f"infeasible: {exc}")
        if d is not None and not d.meets_floor:  # measured below the floor: not on the front
            status.append("below the margin floor")
            d = None
        elif d is not None:
            status.append(d.status)
            start = d.K
            for k in QUANTITIES:
                out[k][i] = d.rms[k]
            gains[i] = d.K.ravel()
        designs.append(d)
        bar.advance(f"tire load <= {b:.4g} N: " + (
            f"accel {out['body_accel'][i]:.4g} m/s^2" if d is not None else "no design"))
    return MarginParetoFront(
        tire_load_bounds=grid, deflection_bounds=np.full(grid.size, base.suspension_deflection),
        force_bound=base.actuator_force, rms_body_accel=out["body_accel"],
        rms_dynamic_tire_load=out["dynamic_tire_load"],
        rms_suspension_deflection=out["suspension_deflection"],
        rms_actuator_force=out["actuator_force"], gains=gains, status=tuple(status),
        solve_time=time.perf_counter() - t0, designs=tuple(designs), floor=floor, period=period,
    )
