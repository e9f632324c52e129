"""Tuning of the paper's LQR weights q1..q4, r (30)-(31) for random-road performance.

Two searches over the weights of :func:`~suspension_ocp.synthesis.lqr.paper_lqr`,
both scoring each candidate by its stationary RMS values on an ISO 8608 road
(:mod:`~suspension_ocp.synthesis.covariance`) under :class:`RMSBounds`:

* :func:`search_lqr_weights`: a deterministic grid search with a floor on the
  stability margins, the project's stand-in for the paper's NSGA-II tuning
  (Table 5, "LQR"); the designs of :mod:`~suspension_ocp.studies.designs` use it;
* :func:`nsga2_lqr_tuning`: the paper's way, a genetic search (pymoo's
  NSGA-II) minimising the RMS body acceleration, for comparison with the H2
  LMI (:func:`~suspension_ocp.synthesis.h2.h2_state_feedback`), which bounds
  every static gain, LQR gains included.

Every gain comes from :func:`~suspension_ocp.synthesis.lqr.paper_lqr`, checks
included (a candidate it rejects is discarded). Gains are for ``u = -K x``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping, Sequence

import numpy as np
import scipy.linalg as sla

from ..exceptions import InfeasibleDesignError, SuspensionOCPError, SynthesisError
from ..models.linear import LinearSystem, resolvent
from ..validation import check_number
from .covariance import channel_rms, quantity_channels, road_velocity_psd, stationary_covariance
from .h2 import RMSBounds, design_setup, resolve_bounds
from .kalman import van_loan
from .lqr import PAPER_OUTPUTS, paper_lqr
from .margin_floor import MarginFloor
from .margins import Margins, loop_margins

__all__ = [
    "highest_crossover",
    "meets_margin_floor",
    "WeightScales",
    "weight_scales",
    "NSGA2Result",
    "nsga2_lqr_tuning",
    "LQRWeightSearch",
    "search_lqr_weights",
]


def _paper_gain(sys: LinearSystem, q: Sequence[float], r: float) -> np.ndarray:
    """LQR gain (``u = -K x``) of the paper's weights ``q = (q1, q2, q3, q4)`` and ``r``."""
    return paper_lqr(sys, q1=q[0], q2=q[1], q3=q[2], q4=q[3], r=r).K


def _grid(name: str, values: Sequence[float], *, minimum: float | None,
          strict: bool = True) -> list[float]:
    """A non-empty grid of finite numbers in range, or a typed error naming it."""
    try:
        items = [] if isinstance(values, (str, bytes)) else list(values)
    except TypeError:
        items = []
    if not items:
        raise SuspensionOCPError(f"{name} must be a non-empty sequence of numbers; got "
                                 f"{values!r}")
    return [check_number(f"{name}[{i}]", v, minimum=minimum, strict=strict,
                         error=SuspensionOCPError) for i, v in enumerate(items)]


@dataclasses.dataclass(frozen=True)
class NSGA2Result:
    """Result of :func:`nsga2_lqr_tuning`.

    Attributes
    ----------
    weights : mapping
        Best paper-structure weights ``{"q1".."q4", "r"}`` (SI, see
        :func:`~suspension_ocp.synthesis.lqr.paper_lqr`).
    K : ndarray
        Their LQR gain (``u = -K x``).
    rms : mapping
        Achieved RMS of :data:`~suspension_ocp.synthesis.covariance.QUANTITIES`
        (Lyapunov evaluation).
    objective_rms : float
        Best RMS body acceleration (m/s^2); ``inf`` if no feasible design was found.
    feasible : bool
        Whether the best individual meets every bound.
    bounds : mapping
        RMS bounds used.
    n_evaluations : int
        Number of LQR designs evaluated.
    wall_time : float
        Wall time of the search (s).
    seed : int
    margins : Margins or None
        Margins of the best gain at its loop (the period's), when a floor was imposed.
    """

    weights: Mapping[str, float]
    K: np.ndarray
    rms: Mapping[str, float]
    objective_rms: float
    feasible: bool
    bounds: Mapping[str, float]
    n_evaluations: int
    wall_time: float
    seed: int
    margins: Margins | None = None


def highest_crossover(sys: LinearSystem, K: np.ndarray) -> float:
    """The highest frequency (rad/s) at which ``|L(j omega)| = 1`` for ``L = K (sI - A)^-1 B``.

    The loop of a state feedback can cross ``|L| = 1`` several times (lightly
    damped plant modes); the bandwidth an actuator must deliver is set by the
    last crossing, beyond which ``|L| < 1``. Found on a logarithmic grid (400
    points per decade) from a hundredth of the slowest plant mode up to where
    the high-frequency asymptote ``|K B| / omega`` is below 1/10, refined by
    bisection; 0 if ``|L| < 1`` everywhere.

    Parameters
    ----------
    sys : LinearSystem
        Continuous plant with one input.
    K : ndarray
        Gain, shape (1, n_states), ``u = -K x``.

    Returns
    -------
    float
        rad/s.
    """
    A, B = np.asarray(sys.A), np.asarray(sys.B)
    K = np.asarray(K, dtype=float).reshape(1, -1)
    eig = np.abs(np.linalg.eigvals(A))
    lo = 1e-2 * max(float(eig[eig > 0].min()) if np.any(eig > 0) else 1.0, 1e-6)
    hi = 10.0 * max(float(np.abs(K @ B).item()), float(eig.max()), lo)

    def mag(w: float) -> float:
        return float(abs((K @ resolvent(A, B, [1j * w])[0]).item()))

    grid = np.geomspace(lo, hi, max(int(400 * np.log10(hi / lo)), 2))
    # the grid in one batched solve; the bisection below one point at a time
    L = K[None] @ resolvent(A, B, 1j * grid)
    above = np.abs(L[:, 0, 0]) >= 1.0
    if not above.any():
        return 0.0
    k = int(np.flatnonzero(above)[-1])
    if k == grid.size - 1:
        return float(grid[-1])
    a, b = grid[k], grid[k + 1]
    for _ in range(40):
        mid = math.sqrt(a * b)
        a, b = (mid, b) if mag(mid) >= 1.0 else (a, mid)
    return float(math.sqrt(a * b))


def meets_margin_floor(sys: LinearSystem, K: np.ndarray, *, min_gain_margin_db: float,
                       min_phase_margin_deg: float, min_delay_margin_ms: float,
                       max_crossover_frequency: float) -> bool:
    """True if ``u = -K x`` on ``sys`` meets the weight searches' margin floor.

    Both gain margins (upward and downward) at least ``min_gain_margin_db``,
    the phase and delay margins at least their floors
    (:func:`~suspension_ocp.synthesis.margins.loop_margins` at the actuator
    input) and the last gain crossover (:func:`highest_crossover`) at most
    ``max_crossover_frequency``.

    Parameters
    ----------
    sys : LinearSystem
        The linearised quarter car.
    K : ndarray
        State-feedback gain.
    min_gain_margin_db, min_phase_margin_deg, min_delay_margin_ms : float
        Floors (dB, deg, ms).
    max_crossover_frequency : float
        Ceiling (rad/s); ``math.inf`` for none.

    Returns
    -------
    bool
    """
    m = loop_margins(sys, K)
    return (m.gain_margin_upper_db >= min_gain_margin_db
            and -m.gain_margin_lower_db >= min_gain_margin_db
            and m.phase_margin_deg >= min_phase_margin_deg
            and m.delay_margin_ms >= min_delay_margin_ms
            and highest_crossover(sys, K) <= max_crossover_frequency)


@dataclasses.dataclass(frozen=True)
class WeightScales:
    """Natural scales of the paper's LQR weights for one plant and road.

    A weight ``q_i`` on an output whose passive RMS is ``s_i`` (stationary, on
    the scoring road) counts that output in units of its own passive level
    when ``q_i = 1 / s_i^2``; the control weight counts the force in units of
    ``f_ref`` when ``r = 1 / f_ref^2``, with ``f_ref = m_s s_accel``, the force
    that gives the body the passive car's RMS acceleration (the passive
    strut's own RMS force). Weights written relative to these scales
    (``q_i = q~_i / s_i^2``, ``r = r~ / f_ref^2``) mean the same thing on a
    300 kg car and a 6 t truck, and, since every scale grows with the square
    root of the road intensity, on every road class and speed: a relative
    weight gives the same gain ``K`` whatever the road.

    Attributes
    ----------
    outputs : tuple of str
        The weighted outputs, :data:`~suspension_ocp.synthesis.lqr.PAPER_OUTPUTS`.
    output_rms : tuple of float
        Passive RMS ``s_i`` of each (its unit: m, m, m/s^2, m/s).
    force_scale : float
        ``f_ref`` (N): the passive RMS body acceleration over the body
        acceleration's force feedthrough ``d(ddz_s)/dF = 1 / m_s``.
    """

    outputs: tuple[str, ...]
    output_rms: tuple[float, ...]
    force_scale: float

    def absolute(self, relative: Mapping[str, float]) -> dict[str, float]:
        """Weights ``q1..q4, r`` in the paper's units from relative ones.

        Parameters
        ----------
        relative : mapping
            ``{"q1", "q2", "q3", "q4", "r"}`` relative to the natural scales (-).

        Returns
        -------
        dict
            ``q1..q4`` in 1/(output unit)^2, ``r`` in 1/N^2.
        """
        out = {f"q{i + 1}": float(relative[f"q{i + 1}"]) / s**2
               for i, s in enumerate(self.output_rms)}
        out["r"] = float(relative["r"]) / self.force_scale**2
        return out

    def relative(self, absolute: Mapping[str, float]) -> dict[str, float]:
        """The inverse of :meth:`absolute`: relative weights from the paper's.

        Parameters
        ----------
        absolute : mapping
            ``{"q1", "q2", "q3", "q4", "r"}`` in the paper's units.

        Returns
        -------
        dict
            The same weights relative to the natural scales (-).
        """
        out = {f"q{i + 1}": float(absolute[f"q{i + 1}"]) * s**2
               for i, s in enumerate(self.output_rms)}
        out["r"] = float(absolute["r"]) * self.force_scale**2
        return out


def weight_scales(sys: LinearSystem, *, roughness: str | float, speed: float) -> WeightScales:
    """Natural scales of the LQR weights: passive RMS of each output, a force scale.

    Parameters
    ----------
    sys : LinearSystem
        The linearised quarter car (outputs of (4), a ``road_velocity``
        disturbance, one force input), open-loop stable.
    roughness : str or float
        ISO 8608 class or ``G_q(n0)`` (m^3) of the scoring road.
    speed : float
        Vehicle speed (m/s).

    Returns
    -------
    WeightScales
    """
    ch = quantity_channels(sys, road_velocity_psd(roughness, speed))
    P0 = stationary_covariance(sys.A, ch.noise)
    idx = [sys.output_index(o) for o in PAPER_OUTPUTS]
    with np.errstate(invalid="ignore"):  # a negative variance is refused just below
        s_out = np.sqrt(np.einsum("ij,jk,ik->i", sys.C[idx], P0, sys.C[idx]))
    if not np.all(np.isfinite(s_out)):
        poles = np.abs(np.linalg.eigvals(sys.A))
        raise SynthesisError(
            f"the passive stationary RMS {dict(zip(PAPER_OUTPUTS, s_out.tolist()))} is not "
            "finite, so the weights cannot be scaled: the Lyapunov equation is too "
            f"ill-conditioned for this plant (modes from {poles.min():.3g} to "
            f"{poles.max():.3g} rad/s); check the vehicle parameters (e.g. a tire stiffness "
            "orders above the suspension's)"
        )
    if not np.all(s_out > 0):
        raise SynthesisError(
            "every output of (4) must move on the road to scale its weight; passive RMS "
            f"{dict(zip(PAPER_OUTPUTS, s_out.tolist()))}"
        )
    d_accel = abs(float(ch.d["body_accel"][0]))
    if not d_accel > 0:
        raise SynthesisError(
            "the body acceleration must depend on the force input (D = 1/m_s) to scale the "
            "control weight; select the force input of the quarter car"
        )
    s_accel = s_out[PAPER_OUTPUTS.index("body_accel")]
    return WeightScales(tuple(PAPER_OUTPUTS), tuple(float(s) for s in s_out),
                        float(s_accel / d_accel))


def nsga2_lqr_tuning(
    sys: LinearSystem,
    *,
    roughness: str | float,
    speed: float,
    bounds: RMSBounds | None = None,
    pop_size: int = 40,
    n_gen: int = 40,
    seed: int = 0,
    log10_span: float = 4.0,
    floor: MarginFloor | None = None,
    period: float | None = None,
    lqr_system: LinearSystem | None = None,
) -> NSGA2Result:
    """Tune the paper's LQR weights q1..q4, r with NSGA-II (pymoo), as the paper does.

    The decision variables are ``log10`` of the weights relative to their
    natural scales (:class:`WeightScales`: ``1 / s^2`` for an output whose
    passive RMS is ``s``; for ``r``, ``1 / (m_s s_accel)^2``), each in ``[-log10_span,
    +log10_span]``. The objective is the RMS body acceleration of the LQR loop
    (Lyapunov evaluation, :func:`~suspension_ocp.synthesis.covariance.closed_loop_rms`),
    the constraints ``rms / bound - 1 <= 0`` for the finite ``bounds``.
    With a ``floor`` every candidate's margins at its loop (the gain applied
    every ``period`` seconds) are measured by
    :func:`~suspension_ocp.synthesis.margins.loop_margins` and constrained
    too (``1 - margin / floor <= 0`` for the gain margin both ways, the phase
    and the delay margin): the same floor as
    :func:`~suspension_ocp.synthesis.margin_h2.margin_h2_design`. With a
    ``period`` the RMS values are those of the sampled loop (at the sampling
    instants, as :func:`~suspension_ocp.synthesis.covariance.sampled_closed_loop_rms`).

    Requires the optional dependency ``pymoo`` (``pip install suspension_ocp[nsga]``).

    Parameters
    ----------
    sys, roughness, speed, bounds
        As in :func:`~suspension_ocp.synthesis.h2.h2_state_feedback` (default
        bounds :meth:`RMSBounds.paper`).
    pop_size, n_gen : int
        Population size and number of generations.
    seed : int
        Seed of pymoo's random generator.
    log10_span : float
        Half-width of the log10 search box around the natural weight scale.
    floor : MarginFloor, optional
        Margin floor every feasible candidate must meet.
    period : float, optional
        Controller period (s) of the loop the gains run on; None: continuous.
    lqr_system : LinearSystem, optional
        Plant the LQR is computed on, when it is not ``sys``: e.g. the
        ideal-force car for ``sys`` the car behind the force loop's lag. Its
        states must be the first of ``sys``'s; the gain is padded with zeros
        for the others (the LQR runs behind the force loop without reading the
        force).

    Returns
    -------
    NSGA2Result
    """
    try:
        from pymoo.algorithms.moo.nsga2 import NSGA2
        from pymoo.core.problem import Problem
        from pymoo.optimize import minimize
    except ImportError:
        raise SynthesisError(
            "nsga2_lqr_tuning needs the optional package pymoo; install it with "
            "`pip install suspension_ocp[nsga]` (or `pip install pymoo`)"
        ) from None
    for name, v in (("pop_size", pop_size), ("n_gen", n_gen)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise SuspensionOCPError(f"{name} must be an integer >= 1; got {v!r}")
    span = check_number("log10_span", log10_span, "(decades)", error=SuspensionOCPError)
    _, ch, rms_bounds, _ = design_setup(sys, roughness, speed, bounds)
    limits = rms_bounds.as_dict()
    # the weights are those of the LQR's own plant (the car without the lag)
    scales = weight_scales(sys if lqr_system is None else lqr_system, roughness=roughness,
                           speed=speed)
    ref = np.concatenate([1.0 / np.asarray(scales.output_rms)**2, [1.0 / scales.force_scale**2]])
    finite = list(rms_bounds.finite())
    count = [0]
    if floor is not None and not isinstance(floor, MarginFloor):
        raise SuspensionOCPError(f"floor must be a MarginFloor or None; got {type(floor).__name__}")
    if period is not None:
        period = check_number("period", period, "s", error=SuspensionOCPError)
        sampled = sys.discretize(period)
        _, Qd = van_loan(sys.A, np.outer(ch.noise, ch.noise), period)
    n_con = max(len(finite), 1) + (4 if floor is not None else 0)

    def covariance(K: np.ndarray) -> np.ndarray:
        if period is None:
            return stationary_covariance(sys.A - sys.B @ K, ch.noise)
        A_cl = sampled.A - sampled.B @ K
        if np.max(np.abs(np.linalg.eigvals(A_cl))) >= 1.0:
            raise SynthesisError("unstable sampled loop")
        Ab, Tb = sla.matrix_balance(A_cl, permute=False, separate=True)
        t = Tb[0]  # forces beside deflections: balance before solving
        return sla.solve_discrete_lyapunov(Ab, Qd / np.outer(t, t)) * np.outer(t, t)

    def margin_violations(m: Margins) -> list[float]:
        if not m.closed_loop_stable:
            return [1e6] * 4
        gm = floor.gain_margin_db
        return [1.0 - min(m.gain_margin_upper_db, 1e6) / gm,
                1.0 + max(m.gain_margin_lower_db, -1e6) / gm,
                1.0 - min(m.phase_margin_deg, 1e6) / floor.phase_margin_deg,
                (1.0 - min(m.delay_margin_ms, 1e6) / floor.delay_margin_ms
                 if floor.delay_margin_ms > 0 else -1.0)]

    design_sys = sys if lqr_system is None else lqr_system
    n_pad = sys.n_states - design_sys.n_states
    if not isinstance(design_sys, LinearSystem) or n_pad < 0 or \
            sys.state_names[:design_sys.n_states] != design_sys.state_names:
        raise SuspensionOCPError(
            "lqr_system must be a LinearSystem whose states are the first states of sys"
        )

    def evaluate(z: np.ndarray) -> tuple[float, list[float], np.ndarray, dict[str, float],
                                         Margins | None]:
        w = ref * 10.0**z
        count[0] += 1
        try:
            K = np.hstack([_paper_gain(design_sys, w[:4], w[4]), np.zeros((1, n_pad))])
            rms = channel_rms(ch, covariance(K), K)
            m = loop_margins(sys, K, period=period) if floor is not None else None
        except (np.linalg.LinAlgError, ValueError):  # SynthesisError included
            return 1e6, [1e6] * n_con, np.full((1, sys.n_states), np.nan), {}, None
        g = [rms[n] / limits[n] - 1.0 for n in finite] or [-1.0]
        if m is not None:
            g += margin_violations(m)
        return rms["body_accel"], g, K, rms, m

    class _LQRWeights(Problem):
        def __init__(self) -> None:
            super().__init__(n_var=5, n_obj=1, n_ieq_constr=n_con,
                             xl=-span * np.ones(5), xu=span * np.ones(5))

        def _evaluate(self, x, out, *args, **kwargs):  # noqa: ANN001 - pymoo's signature
            res = [evaluate(row) for row in np.atleast_2d(x)]
            out["F"] = np.array([[r[0]] for r in res])
            out["G"] = np.array([r[1] for r in res])

    t0 = time.perf_counter()
    res = minimize(_LQRWeights(), NSGA2(pop_size=pop_size), ("n_gen", n_gen), seed=int(seed),
                   verbose=False)
    wall = time.perf_counter() - t0
    if res.X is None:  # no feasible individual: report the least-violating one
        pop = res.pop
        cv = pop.get("CV").ravel()
        z_best = pop.get("X")[int(np.argmin(cv))]
    else:
        z_best = np.atleast_2d(res.X)[0]
    obj, g, K, rms, margins = evaluate(z_best)
    w = ref * 10.0**z_best
    feasible = bool(rms) and all(v <= 0 for v in g)
    return NSGA2Result(
        weights={"q1": w[0], "q2": w[1], "q3": w[2], "q4": w[3], "r": w[4]},
        K=K,
        rms=rms,
        objective_rms=float(obj) if feasible else math.inf,
        feasible=feasible,
        bounds=limits,
        n_evaluations=count[0] - 1,
        wall_time=wall,
        seed=int(seed),
        margins=margins,
    )


# ------------------------------------------------------------ paper-style LQR tuning


@dataclasses.dataclass(frozen=True)
class LQRWeightSearch:
    """Result of :func:`search_lqr_weights`: the paper-style LQR baseline.

    Attributes
    ----------
    weights : dict
        ``q1..q4`` and ``r`` of the paper's cost (30)-(31) in its units
        (1/m^2, 1/m^2, s^4/m^2, s^2/m^2, 1/N^2): what
        :func:`~suspension_ocp.synthesis.lqr.paper_lqr` takes.
    relative_weights : dict
        The same weights relative to their natural scales (:class:`WeightScales`;
        ``q3 = 1``): the grid point chosen.
    scales : WeightScales
        The natural scales of this plant and road.
    K : ndarray
        Gain for ``u = -K x``.
    objective : float
        Mean of the three RMS ratios to passive (accel, deflection, tire load);
        for :func:`~suspension_ocp.synthesis.lqr_bump_tuning.search_lqr_weights_with_bump`
        the worst of the six ratios (both roads).
    rms, passive_rms : dict
        Achieved and passive stationary RMS (Lyapunov), SI units.
    margins : Margins
        At the actuator input, continuous time
        (:func:`~suspension_ocp.synthesis.margins.loop_margins`).
    evaluated, feasible : int
        Candidates evaluated, and those meeting every bound and margin.
    bump_rms, bump_passive_rms : dict or None
        Achieved and passive RMS over the design bump
        (:func:`~suspension_ocp.synthesis.bump_response.bump_rms`), when the
        search scored it; None otherwise.
    """

    weights: dict[str, float]
    relative_weights: dict[str, float]
    scales: WeightScales
    K: np.ndarray
    objective: float
    rms: dict[str, float]
    passive_rms: dict[str, float]
    margins: Margins
    evaluated: int
    feasible: int
    bump_rms: dict[str, float] | None = None
    bump_passive_rms: dict[str, float] | None = None

    def summary(self) -> str:
        """A few lines for a CLI."""
        w = ", ".join(f"{k}={v:.3g}" for k, v in self.weights.items())
        rel = ", ".join(f"{k}={v:.3g}" for k, v in self.relative_weights.items())
        r = self.rms
        what = ("worst RMS ratio to passive, road and bump" if self.bump_rms is not None
                else "mean RMS ratio to passive")
        return (f"LQR weights {w}\n  (relative to the passive RMS and the force scale: {rel})"
                f"\n  objective ({what}) {self.objective:.4f}"
                f"\n  RMS accel {r['body_accel']:.4g} m/s^2, deflection "
                f"{r['suspension_deflection']:.4g} m, tire load {r['dynamic_tire_load']:.4g} N, "
                f"force {r['actuator_force']:.4g} N\n  {self.feasible} of {self.evaluated} "
                "candidates feasible")


def search_lqr_weights(
    sys: LinearSystem,
    *,
    roughness: str | float = "C",
    speed: float = 10.0,
    bounds: RMSBounds | None = None,
    min_gain_margin_db: float = 6.0,
    min_phase_margin_deg: float = 45.0,
    min_delay_margin_ms: float = 5.0,
    max_crossover_frequency: float = math.inf,
    max_ratios: Mapping[str, float] | None = None,
    log10_q1: Sequence[float] = tuple(range(-2, 4)),
    log10_q2: Sequence[float] = tuple(range(-2, 4)),
    q4_values: Sequence[float] = (0.0, 0.01, 0.1, 1.0, 10.0),
    r_values: Sequence[float] = (1e-4, 1e-3, 1e-2, 0.1, 1.0),
) -> LQRWeightSearch:
    """Tune the paper's LQR weights by a deterministic grid search (the NSGA-II stand-in).

    The paper tuned its LQR baseline with NSGA-II on q1..q4 (section 3.2,
    bounds incompletely printed). This search scores every grid point by the
    paper's goal, reducing all three indicators together: the mean of
    ``rms / rms_passive`` for body acceleration, suspension deflection and
    dynamic tire load (stationary, Lyapunov), subject to RMS bounds (the
    paper's 3-sigma bounds by default) and to the stability margins a CI check
    asks for (gain, phase and delay margin at the actuator input). The margin
    floor matters: without it the best scores come from "cheap control"
    gains crossing over near 1000 rad/s, which a hydraulic actuator sampled at
    1 ms cannot realise.

    The grid is in relative weights (:class:`WeightScales`, the coordinates of
    :func:`nsga2_lqr_tuning`): ``q_i = q~_i / s_i^2`` with ``s_i`` the passive
    RMS of output ``i`` of (4) on the scoring road, ``r = r~ / f_ref^2`` with
    ``f_ref = m_s s_accel``, and ``q~_3 = 1`` (the body acceleration) fixing
    the scale. Every output counts in units of its own passive level and the
    force in units of the passive strut's, so the same grid serves a 300 kg
    car and a 6 t truck, and gives the same gain on every road where no bound
    is active. The default grid (900 points, decades) holds the weights the
    earlier absolute grid picked for the paper's truck (``q~ = 0.92, 0.89, 1,
    0.26``, ``r~ = 3.1e-3``) within half a decade of a grid point.

    Parameters
    ----------
    sys : LinearSystem
        The linearised quarter car (outputs of the paper's (4) and the design
        quantities, a ``road_velocity`` disturbance).
    roughness : str or float
        ISO 8608 class or ``G_q(n0)`` (m^3) of the scoring road.
    speed : float
        Vehicle speed (m/s) of the scoring road.
    bounds : RMSBounds, optional
        RMS bounds every candidate must meet; default :meth:`RMSBounds.paper`
        (pass ``RMSBounds.paper(vehicle, force_authority=...)`` for another
        vehicle and actuator).
    min_gain_margin_db : float
        Floor on both gain margins (dB).
    min_phase_margin_deg : float
        Floor on the phase margin (deg).
    min_delay_margin_ms : float
        Floor on the delay margin (ms).
    max_crossover_frequency : float
        Ceiling on the loop's highest gain crossover (rad/s,
        :func:`highest_crossover`); default none.
        An actuator behind a force loop of bandwidth ``k_p`` keeps the outer
        margins only if the outer loop crosses over well below ``k_p``; the
        designs pass a tenth of the actuator's hydraulic mode
        (:func:`~suspension_ocp.studies.design_rules.tuned_lqr`).
    max_ratios : mapping, optional
        Ceilings on RMS ratios to passive, ``{"body_accel": ...,
        "suspension_deflection": ..., "dynamic_tire_load": ...}`` (any subset,
        each > 0); default none. 1 for all three asks every candidate to improve
        on passive in all three, the paper's goal; the designs pass
        :data:`~suspension_ocp.studies.design_rules.LQR_MAX_RATIO`.
    log10_q1, log10_q2 : sequence of float
        Grid of ``log10 q~1`` (suspension deflection) and ``log10 q~2`` (tire
        deflection), decades relative to their natural scales (-).
    q4_values : sequence of float
        Grid of the relative wheel-velocity weight ``q~4 >= 0`` (-).
    r_values : sequence of float
        Grid of the relative control weight ``r~ > 0`` (-).

    Returns
    -------
    LQRWeightSearch

    Raises
    ------
    InfeasibleDesignError
        If no grid point meets the bounds and the margins.
    """
    rms_bounds = resolve_bounds(bounds)
    limits = rms_bounds.as_dict()
    if max_crossover_frequency != math.inf:
        max_crossover_frequency = check_number(
            "max_crossover_frequency", max_crossover_frequency, "rad/s (math.inf: none)",
            error=SuspensionOCPError)
    keys = ("body_accel", "suspension_deflection", "dynamic_tire_load")
    ceilings = dict(max_ratios or {})
    for k, v in ceilings.items():
        if k not in keys:
            raise SuspensionOCPError(f"max_ratios: unknown indicator {k!r}; valid ones are: "
                                     f"{', '.join(keys)}")
        ceilings[k] = check_number(f"max_ratios[{k!r}]", v, "(-)", error=SuspensionOCPError)
    grid_q1 = _grid("log10_q1", log10_q1, minimum=None)
    grid_q2 = _grid("log10_q2", log10_q2, minimum=None)
    grid_q4 = _grid("q4_values", q4_values, minimum=0.0, strict=False)
    grid_r = _grid("r_values", r_values, minimum=0.0)
    scales = weight_scales(sys, roughness=roughness, speed=speed)
    ch = quantity_channels(sys, road_velocity_psd(roughness, speed))
    zero = np.zeros((1, sys.n_states))
    passive = channel_rms(ch, stationary_covariance(sys.A - sys.B @ zero, ch.noise), zero)
    flat = [k for k in keys if not (math.isfinite(passive[k]) and passive[k] > 0)]
    if flat:
        # Every score is a ratio to these: a zero (a Lyapunov solution that lost its
        # positive definiteness to rounding) would divide by zero.
        poles = np.abs(np.linalg.eigvals(sys.A))
        raise SynthesisError(
            f"the passive stationary RMS of {', '.join(flat)} is {passive[flat[0]]!r}, so no "
            "candidate can be scored against it: the Lyapunov equation is too ill-conditioned "
            f"for this plant (modes from {poles.min():.3g} to {poles.max():.3g} rad/s); check "
            "the vehicle parameters (e.g. a tire stiffness orders above the suspension's)"
        )
    ranked = []
    evaluated = 0
    for lq1 in grid_q1:
        for lq2 in grid_q2:
            for q4 in grid_q4:
                for r in grid_r:
                    evaluated += 1
                    rel = {"q1": 10.0**lq1, "q2": 10.0**lq2, "q3": 1.0, "q4": q4, "r": r}
                    w = scales.absolute(rel)
                    try:  # lqr raises for a Riccati failure or an unstable loop
                        K = _paper_gain(sys, (w["q1"], w["q2"], w["q3"], w["q4"]), w["r"])
                    except (np.linalg.LinAlgError, ValueError):
                        continue
                    rms = channel_rms(ch, stationary_covariance(sys.A - sys.B @ K, ch.noise), K)
                    if any(rms[k] > limits[k] for k in limits):
                        continue
                    ratios = {k: rms[k] / passive[k] for k in keys}
                    if any(ratios[k] > c for k, c in ceilings.items()):
                        continue
                    score = float(np.mean(list(ratios.values())))
                    ranked.append((score, rel, w, K, rms))
    ranked.sort(key=lambda t: t[0])
    for score, rel, w, K, rms in ranked:
        if meets_margin_floor(sys, K, min_gain_margin_db=min_gain_margin_db,
                              min_phase_margin_deg=min_phase_margin_deg,
                              min_delay_margin_ms=min_delay_margin_ms,
                              max_crossover_frequency=max_crossover_frequency):
            return LQRWeightSearch(w, rel, scales, K, score, rms, passive,
                                   loop_margins(sys, K), evaluated, len(ranked))
    raise InfeasibleDesignError(
        f"no LQR weight on the grid meets the RMS bounds and the margins (GM >= "
        f"{min_gain_margin_db} dB, PM >= {min_phase_margin_deg} deg, delay >= "
        f"{min_delay_margin_ms:g} ms, crossover <= {max_crossover_frequency:g} rad/s); "
        f"{len(ranked)} of {evaluated} met the RMS bounds (travel, tire load and force, "
        f"3 sigma for RMSBounds.paper) and the ratio ceilings {ceilings or 'none'} to "
        "passive; relax a margin or a bound, or widen the grid"
    )
