"""The FPL's stationary prediction with its fuzzy gains statistically linearised.

Linearised at its operating point (``Controller.linearize()``) the fuzzy PID
is a PID with the gains ``K(0, 0) = K0 + q dK(0, 0)``: the scheduling of (41)
away from zero error, which the records see (the error is outside the
universe much of the time), is lost, and on the study's road the scheduled
FPL's deflection sits 2.5 % above that prediction, outside its Monte Carlo
interval. :func:`fpl_statistical_linearisation` replaces the position loop's
nonlinearity

    u_pid = Kp(e, ec) e + Ki(e, ec) I + Kd(e, ec) ec,   K = K0 + q dK(k_e e, k_ec ec)

(``ec`` the filtered error rate ``d``, ``I`` the integral) by Booton's
equivalent gains under the stationary Gaussian distribution of ``x = (e, I,
ec)`` in the loop itself
(:mod:`~suspension_ocp.synthesis.statistical_linearization`)::

    [N_p, N_i, N_d] = E[u_pid x^T] E[x x^T]^-1     ( = E[grad u_pid] )

This is the multiple-input form of ``E[u e] / E[e^2]``: the three inputs are
correlated, and each gain's slope ``dK/de`` enters (``E[K + e dK/de]``), which the
mean gains ``E[K]`` would leave out (on the rule FPL they close only half of the
gap). The expectation runs over the engine's tabulated surface, interpolated
bilinearly and clipped to the universe as the controller does
(:func:`~suspension_ocp.control.fuzzy_surface.surface_table`), by Gauss-Hermite
quadrature. The gains enter only the command, ``u = u_lin + (N - K(0, 0))
[e, I, ec]``, and ``(I_k, e_k, ec_k)`` are the position block's next state, so the
equivalent loop is the linearisation with ``C`` and ``D`` corrected by the
position rows of ``A`` and ``B``. Fixed point: start from ``K(0, 0)``; the
covariance of ``x`` from the loop's frequency integral on the band-limited
road (the study's); the gains by quadrature; repeat until no gain moves by
more than ``tolerance`` (relative).

Left out: the force saturation and the integral's clamping (``F_max`` is
5.5 times the FPL's force RMS) and the non-Gaussian shape of ``x`` the
scheduling itself causes.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from ..control.fuzzy import PAPER_RULE_BASES, as_rule_base
from ..control.fuzzy_surface import surface_table
from ..exceptions import SimulationError
from ..models.linear import LinearSystem
from ..road import ISO8608_BAND
from ..synthesis.closed_loop import discrete_closed_loop, road_input_form
from ..synthesis.covariance import road_velocity_psd
from ..synthesis.statistical_linearization import (
    DEFAULT_HERMITE_POINTS,
    EquivalentGainFixedPoint,
    band_limited_state_covariance,
    equivalent_gain,
    equivalent_gain_fixed_point,
    gauss_hermite_expectation,
)
from .designs import Design
from .stationary import BAND_FREQUENCIES, band_limited_rms

__all__ = ["FPLStatisticalLinearisation", "fpl_statistical_linearisation",
           "FPL_EQUIVALENT_TOLERANCE"]

FPL_EQUIVALENT_TOLERANCE = 1e-6
"""Relative change of every equivalent gain at which the fixed point stops; the rule and
tuned FPLs reach it in 4-5 iterations (the change falls about fifty-fold each)."""

# the position block's states in the FPL's linearisation, in the order (e, I, ec)
_POSITION_STATES = ("position.previous_error [m]", "position.integral_error [m s]",
                    "position.error_rate [m/s]")


def _surface(design: Design) -> tuple[np.ndarray, np.ndarray]:
    """The table the design's position block interpolates (checked against its settings)."""
    pos = dict(design.margin_controller.settings.get("position", {}))
    paper = [as_rule_base(rb) for rb in PAPER_RULE_BASES]
    used = pos.get("rule_bases")
    if pos.get("engine") != "interpolant" or used is None or \
            [[list(r) for r in rb.labels] for rb in paper] != list(used.values()):
        raise SimulationError(
            "the statistical linearisation reads the paper's rule bases (Tables 1-3) on the "
            f"interpolated surface; this FPL's position block uses engine "
            f"{pos.get('engine')!r} and rule bases {list((used or {}).keys())}")
    return surface_table(paper, n_output_points=int(pos["n_output_points"]),
                         grid_points=int(pos["surface_points"]))


@dataclasses.dataclass(frozen=True)
class FPLStatisticalLinearisation:
    """An FPL's equivalent position gains and the stationary RMS with them.

    Attributes
    ----------
    equilibrium_gains : ndarray
        ``(Kp, Ki, Kd)`` at zero error, ``K0 + q dK(0, 0)`` (N/m, N/(m s), N s/m).
    gains : ndarray
        Booton's equivalent gains ``(N_p, N_i, N_d)`` at the fixed point (same units).
    mean_gains : ndarray
        ``E[K(e, ec)]`` under the same distribution (for comparison; not used).
    covariance : ndarray
        ``(3, 3)`` stationary covariance of ``(e [m], I [m s], ec [m/s])`` at the fixed point.
    controller : LinearSystem
        The equivalent linear controller (the linearisation with the gains ``gains``).
    rms : dict
        Stationary RMS (SI) of :data:`~suspension_ocp.synthesis.covariance.QUANTITIES`
        with the equivalent gains, on the band-limited road.
    equilibrium_rms : dict
        The same with the gains at zero error (``band_limited_rms`` of the linearisation).
    iteration : EquivalentGainFixedPoint
        Iterations and the last relative change.
    """

    equilibrium_gains: np.ndarray
    gains: np.ndarray
    mean_gains: np.ndarray
    covariance: np.ndarray
    controller: LinearSystem
    rms: dict[str, float]
    equilibrium_rms: dict[str, float]
    iteration: EquivalentGainFixedPoint


def fpl_statistical_linearisation(
    design: Design,
    *,
    roughness: str | float,
    speed: float,
    band: tuple[float, float] = ISO8608_BAND,
    n_points: int = DEFAULT_HERMITE_POINTS,
    tolerance: float = FPL_EQUIVALENT_TOLERANCE,
    max_iterations: int = 50,
    n_frequencies: int = BAND_FREQUENCIES,
) -> FPLStatisticalLinearisation:
    """Booton's equivalent fuzzy-PID gains of an FPL on the band-limited road, by fixed point.

    See the module docstring for the method.

    Parameters
    ----------
    design : Design
        An FPL design (``build_design("fpl", ...)``, a study row's) with the
        paper's rule bases; its ``margin_plant`` and ``margin_controller`` (the
        ideal-force outer loop) are used.
    roughness : str or float
        ISO 8608 class or ``G_q(n0)`` (m^3).
    speed : float
        Vehicle speed (m/s).
    band : tuple of float
        Spatial band ``(n_lo, n_hi)`` (1/m) of the road.
    n_points : int
        Gauss-Hermite points per dimension (``n_points ** 3`` nodes).
    tolerance : float
        Relative change of every gain at which the iteration stops.
    max_iterations : int
        Updates allowed; more raise :class:`~suspension_ocp.exceptions.SynthesisError`.
    n_frequencies : int
        Frequencies of the covariance integral.

    Returns
    -------
    FPLStatisticalLinearisation
    """
    spec = getattr(design, "spec", None)
    if spec is None or spec.name != "fpl" or spec.position_gains is None or \
            design.margin_controller is None:
        raise SimulationError(f"design must be an FPL design with its position gains; got "
                              f"{getattr(spec, 'name', type(design).__name__)!r}")
    if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0):
        raise SimulationError(f"speed must be a finite speed > 0 m/s; got {speed!r}")
    lin = design.margin_controller.linearize()
    names = list(lin.state_names)
    try:
        rows = [names.index(s) for s in _POSITION_STATES]
    except ValueError:
        raise SimulationError(f"the FPL's linearisation has no position states "
                              f"{_POSITION_STATES}; its states are {names}") from None
    A, B = np.asarray(lin.A, float), np.asarray(lin.B, float)
    C, D = np.asarray(lin.C, float), np.asarray(lin.D, float)
    g = spec.position_gains
    grid, values = _surface(design)
    table = [RegularGridInterpolator((grid, grid), values[:, :, k], method="linear")
             for k in range(3)]
    k0 = np.array([g.proportional_gain, g.integral_gain, g.derivative_gain])
    q = np.array([g.proportional_correction, g.integral_correction, g.derivative_correction])

    def gains_at(e: np.ndarray, ec: np.ndarray) -> np.ndarray:
        pts = np.column_stack([np.clip(g.error_quantization * e, grid[0], grid[-1]),
                               np.clip(g.error_rate_quantization * ec, grid[0], grid[-1])])
        return k0 + q * np.column_stack([t(pts) for t in table])

    def pid(X: np.ndarray) -> np.ndarray:  # rows (e, I, ec) -> u_pid
        return np.sum(gains_at(X[:, 0], X[:, 2]) * X, axis=1)

    k_eq = gains_at(np.zeros(1), np.zeros(1))[0]

    def controller(K: np.ndarray) -> LinearSystem:
        dk = (K - k_eq)[None, :]
        return dataclasses.replace(lin, C=C + dk @ A[rows, :], D=D + dk @ B[rows, :])

    road = road_input_form(design.margin_plant, "velocity")
    psd = road_velocity_psd(roughness, speed)
    try:
        lo, hi = (float(b) for b in band)
    except (TypeError, ValueError):
        raise SimulationError(f"band must be (n_lo, n_hi) in 1/m; got {band!r}") from None
    closed_rows: list[int] = []

    def covariance(K: np.ndarray) -> np.ndarray:
        cl = discrete_closed_loop(road, controller(K))
        # the road height (the velocity integrated) is a marginal mode the band leaves out
        if np.max(np.abs(np.linalg.eigvals(np.asarray(cl.A)))) > 1.0 + 1e-9:
            raise SimulationError(f"the FPL's loop with the position gains {K} is unstable: "
                                  "no stationary covariance")
        if not closed_rows:
            cn = list(cl.state_names)
            closed_rows.extend(cn.index(f"controller.{names[i]}") for i in rows)
        X = band_limited_state_covariance(cl, psd=psd, band_hz=(lo * speed, hi * speed),
                                          n_frequencies=n_frequencies)
        return X[np.ix_(closed_rows, closed_rows)]

    fixed = equivalent_gain_fixed_point(
        lambda K: equivalent_gain(pid, covariance(K), n_points=n_points), k_eq,
        tolerance=tolerance, max_iterations=max_iterations)
    S = covariance(fixed.gains)
    mean_gains = gauss_hermite_expectation(lambda X: gains_at(X[:, 0], X[:, 2]), S,
                                           n_points=n_points)
    ctrl = controller(fixed.gains)
    kw = dict(roughness=roughness, speed=speed, band=band, n_frequencies=n_frequencies)
    return FPLStatisticalLinearisation(
        equilibrium_gains=k_eq, gains=fixed.gains, mean_gains=np.asarray(mean_gains),
        covariance=S, controller=ctrl, rms=band_limited_rms(design.margin_plant, ctrl, **kw),
        equilibrium_rms=band_limited_rms(design.margin_plant, lin, **kw), iteration=fixed)
