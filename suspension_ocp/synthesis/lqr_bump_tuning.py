"""The LQR weight search over two roads: the ISO 8608 road and the design bump (minimax).

:func:`~suspension_ocp.synthesis.lqr_tuning.search_lqr_weights` scores a gain
by the mean of its three stationary RMS ratios to passive on one random road.
A gain that softens the body there can be worse than passive on a short bump:
the shipped 400 kg car's class-C design at 15 m/s raises the bump's RMS body
acceleration by 6 % on the ideal-force car (:mod:`.bump_response`), because
the bump's energy sits at the wheel hop, near the body acceleration's
invariant point, where no force between body and wheel changes it much.

:func:`search_lqr_weights_with_bump` scores every candidate by the worst of
six ratios, the three indicators on the road (stationary, Lyapunov) and on the
bump (:func:`~suspension_ocp.synthesis.bump_response.bump_rms`, exact), so the
design improves on passive on both as far as a state feedback can; the same
grid as the one-road search, then a Nelder-Mead refinement from the best
feasible points in log-weight space (the grid's decades are too coarse for a
minimax whose optimum balances two active ratios), every bound, ceiling and
margin held.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import scipy.optimize as sopt

from ..exceptions import InfeasibleDesignError, SynthesisError
from ..models.linear import LinearSystem
from .bump_response import BUMP_QUANTITIES, bump_rms
from .covariance import channel_rms, quantity_channels, road_velocity_psd, stationary_covariance
from .h2 import RMSBounds, resolve_bounds
from .lqr import paper_lqr
from .lqr_tuning import LQRWeightSearch, meets_margin_floor, weight_scales
from .margins import loop_margins

__all__ = ["search_lqr_weights_with_bump"]

_REFINE_ITERATIONS = 200
"""Nelder-Mead iterations of the refinement (4 log-weights; it settles in 150-300)."""

_STARTS = 2
"""Best feasible grid points the refinement starts from, besides ``start`` (the minimax has
several basins)."""

_BOX = (np.array([-4.0, -4.0, -4.0, -6.0]), np.array([5.0, 5.0, 3.0, 2.0]))
"""Bounds on the refinement's coordinates log10 (q~1, q~2, q~4, r~): two decades beyond
the grid's; above r~ = 100 the gain vanishes and the loop is the passive car, a ratio of 1
that a minimax must not mistake for a design."""

_Q4_FLOOR = 1e-4
"""Smallest relative wheel-velocity weight the refinement's log coordinate reaches (-)."""


def search_lqr_weights_with_bump(
    sys: LinearSystem,
    *,
    roughness: str | float = "C",
    speed: float = 10.0,
    bump_height: float = 0.11,
    bump_length: float = 0.6,
    bounds: RMSBounds | None = None,
    min_gain_margin_db: float = 6.0,
    min_phase_margin_deg: float = 45.0,
    min_delay_margin_ms: float = 5.0,
    max_crossover_frequency: float = math.inf,
    max_ratio: float = 1.0,
    log10_q1: Sequence[float] = tuple(range(-2, 4)),
    log10_q2: Sequence[float] = tuple(range(-2, 4)),
    q4_values: Sequence[float] = (0.0, 0.01, 0.1, 1.0, 10.0),
    r_values: Sequence[float] = (1e-4, 1e-3, 1e-2, 0.1, 1.0),
    start: Mapping[str, float] | None = None,
) -> LQRWeightSearch:
    """LQR weights that minimise the worst RMS ratio to passive over a road and the bump.

    Parameters
    ----------
    sys : LinearSystem
        The linearised quarter car (``quarter_car(vehicle).linearize()``).
    roughness : str or float
        ISO 8608 class or ``G_q(n0)`` (m^3) of the road.
    speed : float
        Vehicle speed (m/s) on the road and over the bump.
    bump_height, bump_length : float
        The cosine bump (10) (m, m); the study's 0.11 m x 0.6 m.
    bounds : RMSBounds, optional
        Stationary RMS bounds on the road (default :meth:`RMSBounds.paper`).
    min_gain_margin_db, min_phase_margin_deg, min_delay_margin_ms : float
        Margin floor at the actuator input (dB, deg, ms).
    max_crossover_frequency : float
        Ceiling on the highest gain crossover (rad/s).
    max_ratio : float
        Ceiling on each of the six ratios (-), > 0, checked on the result: the
        grid point the refinement starts from is the best within the bounds
        and margins, whatever its ratios.
    log10_q1, log10_q2, q4_values, r_values : sequence of float
        The grid of relative weights, as in
        :func:`~suspension_ocp.synthesis.lqr_tuning.search_lqr_weights`.
    start : mapping, optional
        Relative weights ``{"q1", "q2", "q4", "r"}`` (``q3 = 1``) the refinement
        also starts from, e.g. the one-road search's ``relative_weights`` (on
        the shipped car at 15 m/s the minimax's basin lies next to it, not next
        to the grid's best points).

    Returns
    -------
    LQRWeightSearch
        ``objective`` the worst of the six ratios; ``bump_rms`` and
        ``bump_passive_rms`` filled.

    Raises
    ------
    InfeasibleDesignError
        If no grid point meets the bounds and the margins, or the refined
        design leaves a ratio above ``max_ratio``.
    """
    if not (isinstance(max_ratio, (int, float)) and max_ratio > 0):
        raise SynthesisError(f"max_ratio must be a number > 0; got {max_ratio!r}")
    limits = resolve_bounds(bounds).as_dict()
    scales = weight_scales(sys, roughness=roughness, speed=speed)
    ch = quantity_channels(sys, road_velocity_psd(roughness, speed))
    zero = np.zeros((1, sys.n_states))
    passive = channel_rms(ch, stationary_covariance(sys.A, ch.noise), zero)
    bump = dict(speed=speed, height=bump_height, length=bump_length)
    passive_bump = bump_rms(sys, zero, **bump)

    def evaluate(rel: Mapping[str, float]) -> tuple[float, dict, np.ndarray, dict, dict] | None:
        """(worst ratio, absolute weights, K, road RMS, bump RMS), or None if infeasible."""
        w = scales.absolute(dict(rel))
        try:
            K = paper_lqr(sys, q1=w["q1"], q2=w["q2"], q3=w["q3"], q4=w["q4"], r=w["r"]).K
        except (np.linalg.LinAlgError, ValueError, SynthesisError):
            return None
        rms = channel_rms(ch, stationary_covariance(sys.A - sys.B @ K, ch.noise), K)
        if any(rms[k] > limits[k] for k in limits):
            return None
        b = bump_rms(sys, K, **bump)
        worst = max([rms[k] / passive[k] for k in BUMP_QUANTITIES]
                    + [b[k] / passive_bump[k] for k in BUMP_QUANTITIES])
        return worst, w, K, rms, b

    def margins_ok(K: np.ndarray) -> bool:
        return meets_margin_floor(sys, K, min_gain_margin_db=min_gain_margin_db,
                                  min_phase_margin_deg=min_phase_margin_deg,
                                  min_delay_margin_ms=min_delay_margin_ms,
                                  max_crossover_frequency=max_crossover_frequency)

    ranked = []
    evaluated = 0
    for lq1 in log10_q1:
        for lq2 in log10_q2:
            for q4 in q4_values:
                for r in r_values:
                    evaluated += 1
                    rel = {"q1": 10.0**lq1, "q2": 10.0**lq2, "q3": 1.0, "q4": q4, "r": r}
                    got = evaluate(rel)
                    if got is not None:
                        ranked.append((got[0], rel, got))
    ranked.sort(key=lambda t: t[0])
    starts = []
    if start is not None:
        rel = {k: float(start[k]) for k in ("q1", "q2", "q4", "r")} | {"q3": 1.0}
        got = evaluate(rel)
        if got is not None and margins_ok(got[2]):
            starts.append((rel, got))
    for _, rel, got in ranked:
        if len(starts) >= _STARTS + (start is not None):
            break
        if margins_ok(got[2]):
            starts.append((rel, got))
    floor = (f"the margins (GM >= {min_gain_margin_db} dB, PM >= {min_phase_margin_deg} deg, "
             f"delay >= {min_delay_margin_ms:g} ms, crossover <= "
             f"{max_crossover_frequency:g} rad/s)")
    if not starts:
        raise InfeasibleDesignError(
            f"no LQR weight on the grid meets the RMS bounds and {floor}; {len(ranked)} of "
            f"{evaluated} met the bounds; relax a margin or a bound"
        )
    best_rel, best = min(starts, key=lambda item: item[1][0])

    def rel_of(p: np.ndarray) -> dict[str, float]:
        return {"q1": 10.0 ** p[0], "q2": 10.0 ** p[1], "q3": 1.0, "q4": 10.0 ** p[2],
                "r": 10.0 ** p[3]}

    def cost(p: np.ndarray) -> float:
        nonlocal best_rel, best, evaluated
        if np.any(p < _BOX[0]) or np.any(p > _BOX[1]):
            return math.inf
        evaluated += 1
        got = evaluate(rel_of(p))
        if got is None:
            return math.inf
        if got[0] < best[0]:
            # the margins (tens of ms a point) only where a point would become the design
            if not margins_ok(got[2]):
                return math.inf
            best_rel, best = rel_of(p), got
        return got[0]

    for rel, _ in starts:
        p0 = np.log10([rel["q1"], rel["q2"], max(rel["q4"], _Q4_FLOOR), rel["r"]])
        # a simplex of a third of a decade about the grid point; only a point that meets
        # every bound and margin becomes the design
        simplex = np.vstack([p0] + [p0 + np.eye(4)[i] / 3.0 for i in range(4)])
        sopt.minimize(cost, p0, method="Nelder-Mead",
                      options=dict(initial_simplex=simplex, maxiter=_REFINE_ITERATIONS,
                                   xatol=1e-3, fatol=1e-5))
    worst, w, K, rms, b = best
    if worst > max_ratio:
        raise InfeasibleDesignError(
            f"the best LQR weights within the RMS bounds and {floor} leave a ratio to passive "
            f"of {worst:.4f} on the road or the bump, above the ceiling {max_ratio:g}: no "
            "state feedback this search reaches beats passive on all six; relax the ceiling"
        )
    return LQRWeightSearch(w, dict(best_rel), scales, K, float(worst), rms, passive,
                           loop_margins(sys, K), evaluated, len(ranked), b, passive_bump)
