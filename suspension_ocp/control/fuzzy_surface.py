"""The Mamdani engine as what it is: a static surface, tabulated once and interpolated.

A two-input Mamdani system (:func:`~suspension_ocp.control.fuzzy.mamdani_function`)
maps ``(e_q, ec_q)`` to the gain increments through a fixed rule base: its
outputs are a fixed function of two variables. :func:`mamdani_surface`
evaluates the engine once on a uniform ``n x n`` grid of the universe and
returns a CasADi Function with the engine's signature that interpolates the
table bilinearly (CasADi's ``"linear"`` interpolant, called from SX graphs and
generated as C with the table inlined):

* at the grid nodes it equals the engine (to rounding);
* between them the difference comes from the engine's kinks (``min``/``max``
  of the memberships) and curvature on the grid's scale, and falls linearly
  with the spacing. At the default 241 points it is largest at cell centres on
  the diagonals ``mu_e = mu_ec``: 0.028 / 0.028 / 0.147 universe units on
  ``dKp, dKi, dKd`` (1.2 % of ``K_d0`` at most), within the bound of twice the
  engine's second differences, 0.057 / 0.057 / 0.29 (``docs/performance.md``
  derives it; ``tests/test_fuzzy_surface.py`` checks it);
* inputs are clipped to the universe first, as the engine clips them, so far
  outside the universe both return the end sets' values.

A call costs a dozen SX operations and a table look-up instead of the
engine's 2 239 operations; the tables are computed once per process and
shared by every controller built from the same rule bases.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from pathlib import Path

import casadi as ca
import numpy as np

from ..exceptions import ControllerError
from .fuzzy import (
    DEFAULT_OUTPUT_POINTS,
    FUZZY_UNIVERSE,
    FuzzySets,
    RuleBase,
    as_rule_base,
    mamdani_function,
)

__all__ = ["DEFAULT_SURFACE_POINTS", "mamdani_surface", "surface_table"]

DEFAULT_SURFACE_POINTS = 241
"""Grid points per input of :func:`mamdani_surface`: spacing 0.05 universe units.

Chosen as the knee of cost against accuracy: 241 points cost 0.4-0.8 s to
tabulate and 0.5 s more to compile (the table is 4 MB of C), and keep the
largest interpolation error (0.147 units, on ``dKd``) below the engine's own
centroid discretisation (up to 1.5 output spacings, 0.18 units, against
scikit-fuzzy). The error falls linearly with the spacing: 481 points halve
it (0.072) at four times the cost.
"""


def _check_points(grid_points: object) -> int:
    if isinstance(grid_points, bool) or not isinstance(grid_points, (int, np.integer)) \
            or grid_points < 2:
        raise ControllerError(
            f"grid_points must be an integer >= 2 (points per input, e.g. "
            f"{DEFAULT_SURFACE_POINTS}); got {grid_points!r}"
        )
    return int(grid_points)


@functools.lru_cache(maxsize=8)
def _table(rbs: tuple[RuleBase, ...], universe: tuple[float, float], n_output_points: int,
           grid_points: int) -> tuple[np.ndarray, np.ndarray]:
    engine = mamdani_function(rbs, universe=universe, n_output_points=n_output_points)
    grid = np.linspace(universe[0], universe[1], grid_points)
    e_q, ec_q = np.meshgrid(grid, grid, indexing="ij")
    outs = engine.map(e_q.size)(e_q.reshape(1, -1), ec_q.reshape(1, -1))
    values = np.stack([np.asarray(o, float).reshape(grid_points, grid_points) for o in outs],
                      axis=-1)
    grid.setflags(write=False)
    values.setflags(write=False)
    return grid, values


def surface_table(
    rule_bases: Sequence[RuleBase | str | Path],
    *,
    universe: tuple[float, float] = FUZZY_UNIVERSE,
    n_output_points: int = DEFAULT_OUTPUT_POINTS,
    grid_points: int = DEFAULT_SURFACE_POINTS,
) -> tuple[np.ndarray, np.ndarray]:
    """The engine's outputs on the uniform grid that :func:`mamdani_surface` interpolates.

    Parameters
    ----------
    rule_bases : sequence of RuleBase, str or Path
        Rule bases (or packaged names / CSV paths), as for
        :func:`~suspension_ocp.control.fuzzy.mamdani_function`.
    universe : tuple of float
        Universe of discourse ``(lo, hi)`` of inputs and outputs.
    n_output_points : int
        Output elements of the engine's centroid (43).
    grid_points : int
        Grid points per input (>= 2).

    Returns
    -------
    grid : ndarray, shape (grid_points,)
        Node positions (universe units), the same for ``e_q`` and ``ec_q``.
    values : ndarray, shape (grid_points, grid_points, n_rule_bases)
        ``values[i, j, k]``: output ``k`` of the engine at ``(e_q, ec_q) =
        (grid[i], grid[j])``. Read-only (shared by every caller).
    """
    rbs = tuple(as_rule_base(rb) for rb in rule_bases)
    n = _check_points(grid_points)
    # mamdani_function checks the rule bases and n_output_points on a miss
    return _table(rbs, FuzzySets(universe).universe, n_output_points, n)


def mamdani_surface(
    rule_bases: Sequence[RuleBase | str | Path],
    *,
    universe: tuple[float, float] = FUZZY_UNIVERSE,
    n_output_points: int = DEFAULT_OUTPUT_POINTS,
    grid_points: int = DEFAULT_SURFACE_POINTS,
    name: str = "mamdani_surface",
) -> ca.Function:
    """The Mamdani engine tabulated on a grid and interpolated bilinearly, as a CasADi Function.

    Same signature as :func:`~suspension_ocp.control.fuzzy.mamdani_function`:
    ``f(e_q, ec_q) -> (out_1, ..., out_m)``, outputs named after the rule
    bases. Exact (to rounding) at the grid nodes; continuous and piecewise
    bilinear between them; inputs clipped to the universe. Callable from SX
    and MX graphs, differentiable (piecewise constant slopes) and
    code-generated with the table inlined.

    Parameters
    ----------
    rule_bases : sequence of RuleBase, str or Path
        Rule bases (or packaged names / CSV paths); names must be distinct.
    universe : tuple of float
        Universe of discourse of inputs and outputs, default ``(-6, 6)``.
    n_output_points : int
        Output elements of the engine's centroid (43).
    grid_points : int
        Grid points per input, default :data:`DEFAULT_SURFACE_POINTS`.
    name : str
        Name of the CasADi Function.

    Returns
    -------
    casadi.Function
    """
    rbs = tuple(as_rule_base(rb) for rb in rule_bases)
    grid, values = surface_table(rbs, universe=universe, n_output_points=n_output_points,
                                 grid_points=grid_points)
    return _surface(rbs, FuzzySets(universe).universe, n_output_points, len(grid), str(name))


@functools.lru_cache(maxsize=8)
def _surface(rbs: tuple[RuleBase, ...], universe: tuple[float, float], n_output_points: int,
             grid_points: int, name: str) -> ca.Function:
    """:func:`mamdani_surface`, built once per table and name (a Function is immutable)."""
    grid, values = _table(rbs, universe, n_output_points, grid_points)
    lo, hi = float(grid[0]), float(grid[-1])
    # CasADi's layout is column-major over the grid with the outputs fastest:
    # index k + m (i + n j) for output k at node (grid[i], grid[j]).
    flat = np.ascontiguousarray(values.transpose(1, 0, 2)).ravel()
    table = ca.interpolant(f"{name}_table", "linear", [grid, grid], flat,
                           {"lookup_mode": ["exact", "exact"]})
    e_q = ca.SX.sym("e_q")
    ec_q = ca.SX.sym("ec_q")
    point = ca.vertcat(ca.fmin(ca.fmax(e_q, lo), hi), ca.fmin(ca.fmax(ec_q, lo), hi))
    out = table(point)
    names = [rb.name for rb in rbs]
    return ca.Function(name, [e_q, ec_q], [out[k] for k in range(len(rbs))], ["e_q", "ec_q"],
                       names)
