"""Convex tuning of state feedback for random-road performance.

Everything here works on the linearised plant (a :class:`LinearSystem`) driven
by an ISO 8608 random road. It contains

* :func:`h2_state_feedback`: the mixed H2 state-feedback LMI: minimise the RMS
  body acceleration subject to RMS bounds on suspension deflection, dynamic
  tire load and actuator force;
* :func:`pareto_front`: the same LMI built once with ``cvxpy.Parameter`` bounds
  and re-solved over a grid of tire-load (and deflection) bounds;
* :func:`inverse_lqr`: the convex inverse-optimal-control problem that finds
  LQR weights (in the paper's form (30)-(31), or free) for which a given gain is
  LQR-optimal;
* :func:`nsga2_lqr_tuning`: the paper's way (Table 5, "LQR" tuned by NSGA-II),
  a genetic search over the LQR weights q1..q4, r, for comparison;
* :func:`closed_loop_rms`: the independent Lyapunov evaluation all of them use
  to report achieved RMS values.

Road as white noise
-------------------
ISO 8608 with waviness 2 (paper (8)) gives the one-sided spatial displacement
PSD ``G_q(n) = G_q(n0) (n / n0)^-2`` (m^3), ``n0 = 0.1 1/m``. At speed ``v`` the
temporal one-sided PSD is ``G_q(f) = G_q(n0) n0^2 v / f^2`` (m^2/Hz) with
``f = n v``, so the road *velocity* ``dz_r`` has the flat one-sided PSD::

    S0 = (2 pi f)^2 G_q(f) = (2 pi n0)^2 G_q(n0) v      (m^2/s^2 per Hz)

i.e. ``dz_r`` is white noise. A white noise with one-sided PSD ``S0`` has the
two-sided PSD ``S0 / 2`` on ``-inf < f < inf`` and the autocorrelation
``(S0 / 2) delta(tau)``, so for the stable closed loop ``dx = A_cl x + e dz_r``
the stationary covariance ``P = E[x x^T]`` solves::

    A_cl P + P A_cl^T + e (S0 / 2) e^T = 0

and an output ``z = c x`` has variance ``c P c^T``. Only the road velocity
enters the dynamics (column ``E[:, 1]``, paper (3): ``Gamma = [0, -1, 0, 0]^T``);
the road height only shifts absolute positions.

Outputs with feedthrough from the force (body acceleration ``c x + d u``) become
``(c - d K) x`` under ``u = -K x``. The dynamic tire load (7) also has the
feedthrough ``-c_t dz_r`` of the road velocity itself: under the white-noise
road it has infinite variance and it does not depend on the controller, so the
RMS dynamic tire load reported here is that of ``k_t (z_u - z_r) + c_t dz_u``
(``C`` row only, road feedthrough ``F`` dropped). This is the usual quantity in
H2 suspension design, where the tire load is often ``k_t (z_u - z_r)`` alone.

Sign convention
---------------
Every gain returned here is for ``u = -K x`` (the paper's (32), ``F_b = -K X``,
and the LQR convention). Inside the LMI the gain is ``u = K_lmi x`` with
``K_lmi = W X^-1``; the result stores ``K = -K_lmi``.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import math
import sys as _pysys
import time
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as sla

from ..exceptions import InfeasibleDesignError, SuspensionOCPError, SynthesisError
from ..labels import plain_labels
from ..models.linear import LinearSystem
from ..params import VehicleParams
from ..road import road_roughness
from ..validation import check_number
from .kalman import road_velocity_intensity

__all__ = [
    "QUANTITIES",
    "QUANTITY_UNITS",
    "PAPER_LQR_OUTPUTS",
    "DEFAULT_FORCE_AUTHORITY",
    "paper_rms_bounds",
    "closed_loop_rms",
    "H2Design",
    "h2_state_feedback",
    "ParetoFront",
    "pareto_front",
    "InverseLQRResult",
    "inverse_lqr",
    "NSGA2Result",
    "nsga2_lqr_tuning",
    "LQRWeightSearch",
    "search_lqr_weights",
    "controller_rms",
]

QUANTITIES = ("body_accel", "suspension_deflection", "dynamic_tire_load", "actuator_force")
"""The four RMS quantities of the design: objective first, then the bounded ones."""

QUANTITY_UNITS = {
    "body_accel": "m/s^2",
    "suspension_deflection": "m",
    "dynamic_tire_load": "N",
    "actuator_force": "N",
}
"""SI unit of each quantity in :data:`QUANTITIES`."""

_BOUND_ARGS = {
    "suspension_deflection": "max_deflection_rms",
    "dynamic_tire_load": "max_tire_load_rms",
    "actuator_force": "max_force_rms",
}
_BOUNDED = tuple(_BOUND_ARGS)

PAPER_LQR_OUTPUTS = (
    "suspension_deflection",
    "tire_deflection",
    "body_accel",
    "wheel_velocity",
)
"""Outputs weighted by q1..q4 in the paper's LQR cost (30)-(31), output (4)."""



DEFAULT_FORCE_AUTHORITY = 86.0e3
"""Incremental force authority of the paper's actuator about the static load (N).

The cylinder (section 2.3) pushes at most ``A1 p_s = 141.75 kN`` and pulls at
most ``A2 p_s = 31.5 kN``; it carries the sprung weight ``m_s g = 54.72 kN``
(docs/paper-reading.md: the command is the increment about it). The headroom is
``141.75 - 54.72 = 87.0 kN`` in push and ``31.5 + 54.72 = 86.2 kN`` in pull;
the smaller, rounded down, is 86 kN either way.
"""

_ACTIVE_RTOL = 1e-3  # a bound counts as active when met within 0.1 %
_SDP_EPS = 1e-7  # strictness margin of the LMIs, in scaled (order-one) units


# --------------------------------------------------------------------------- road


def road_velocity_psd(roughness: str | float, speed: float) -> float:
    """One-sided PSD ``S0 = (2 pi n0)^2 G_q(n0) v`` of the road velocity (m^2/s^2 per Hz).

    :func:`~suspension_ocp.synthesis.kalman.road_velocity_intensity` with
    ``one_sided=True``; the white-noise intensity (two-sided) is ``S0 / 2``.
    """
    return road_velocity_intensity(roughness, speed, one_sided=True)


def _roughness(roughness: str | float) -> float:
    """G_q(n0) (m^3) of an ISO 8608 class letter, or a value given in m^3."""
    if isinstance(roughness, str):
        return road_roughness(roughness)
    return _positive("roughness", roughness, "m^3 (G_q(n0))")


_positive = functools.partial(check_number, error=SuspensionOCPError)

# -------------------------------------------------------------------- plant data


@dataclasses.dataclass(frozen=True)
class _Channels:
    """Rows ``z = c x + d u`` of the four quantities and the road-noise column."""

    c: Mapping[str, np.ndarray]
    d: Mapping[str, np.ndarray]
    noise: np.ndarray  # e * sqrt(S0 / 2): A P + P A^T + noise noise^T = 0


def _channels(sys: LinearSystem, s0: float) -> _Channels:
    if not isinstance(sys, LinearSystem):
        raise SuspensionOCPError(
            f"sys must be a LinearSystem (plant.linearize()); got {type(sys).__name__}"
        )
    if len(sys.input_names) != 1:
        raise SynthesisError(
            f"the tuning functions need one actuator input; sys has {len(sys.input_names)} "
            f"({', '.join(sys.input_names)}): select the force input first"
        )
    k_w = sys.disturbance_index("road_velocity")
    c, d = {}, {}
    for name in QUANTITIES[:3]:
        i = sys.output_index(name)
        c[name], d[name] = sys.C[i].copy(), sys.D[i].copy()
    c["actuator_force"] = np.zeros(sys.n_states)
    d["actuator_force"] = np.ones(1)
    return _Channels(c=c, d=d, noise=sys.E[:, k_w] * math.sqrt(s0 / 2.0))


def _covariance(A_cl: np.ndarray, noise: np.ndarray) -> np.ndarray:
    if np.max(np.linalg.eigvals(A_cl).real) >= 0:
        raise SynthesisError(
            "the closed loop A - B K is not stable, so the RMS values are infinite; "
            "use a stabilising gain"
        )
    P = sla.solve_continuous_lyapunov(A_cl, -np.outer(noise, noise))
    return 0.5 * (P + P.T)


def _rms_from(ch: _Channels, P: np.ndarray, K: np.ndarray) -> dict[str, float]:
    out = {}
    for name in QUANTITIES:
        row = ch.c[name] - ch.d[name] @ K
        out[name] = float(math.sqrt(max(row @ P @ row, 0.0)))
    return out


def closed_loop_rms(
    sys: LinearSystem,
    K: Any,
    *,
    roughness: str | float,
    speed: float,
) -> dict[str, float]:
    """RMS of the four design quantities for ``u = -K x`` on a random road.

    Independent Lyapunov evaluation (``scipy.linalg.solve_continuous_lyapunov``)
    of ``A_cl P + P A_cl^T + e (S0/2) e^T = 0``, ``A_cl = A - B K``; see the
    module docstring for the convention.

    Parameters
    ----------
    sys : LinearSystem
        Linearised plant with outputs ``body_accel``, ``suspension_deflection``,
        ``dynamic_tire_load`` and a ``road_velocity`` disturbance.
    K : array_like
        State-feedback gain, shape (1, n_states), ``u = -K x`` (N per state unit).
    roughness : str or float
        ISO 8608 class or ``G_q(n0)`` (m^3).
    speed : float
        Vehicle speed (m/s).

    Returns
    -------
    dict
        ``{quantity: rms}`` for :data:`QUANTITIES`, SI units (:data:`QUANTITY_UNITS`).
    """
    ch = _channels(sys, road_velocity_psd(roughness, speed))
    K = _gain(K, sys)
    return _rms_from(ch, _covariance(sys.A - sys.B @ K, ch.noise), K)


def _gain(K: Any, sys: LinearSystem) -> np.ndarray:
    K = np.array(K, dtype=float)
    K = K.reshape(1, -1) if K.ndim == 1 else K
    if K.shape != (1, sys.n_states) or not np.all(np.isfinite(K)):
        raise SuspensionOCPError(
            f"K must be a finite gain of shape (1, {sys.n_states}) for u = -K x; "
            f"got shape {K.shape}"
        )
    return K


def paper_rms_bounds(
    vehicle: VehicleParams | None = None,
    *,
    force_authority: float = DEFAULT_FORCE_AUTHORITY,
    n_sigma: float = 3.0,
) -> dict[str, float]:
    """RMS bounds from the paper's constraints (section 3.2 and 4).

    * travel: ``n_sigma`` standard deviations within the travel limit (+/-110 mm);
    * wheel grounding: ``n_sigma`` standard deviations of the dynamic tire load
      below the static wheel load ``(m_s + m_u) g``;
    * force: ``n_sigma`` standard deviations within ``force_authority``
      (:data:`DEFAULT_FORCE_AUTHORITY`).

    Returns
    -------
    dict
        ``{"suspension_deflection": m, "dynamic_tire_load": N, "actuator_force": N}``.
    """
    v = VehicleParams.paper() if vehicle is None else vehicle
    n = _positive("n_sigma", n_sigma, "(standard deviations)")
    fa = _positive("force_authority", force_authority, "N")
    return {
        "suspension_deflection": v.travel_limit / n,
        "dynamic_tire_load": v.static_wheel_load / n,
        "actuator_force": fa / n,
    }


def _resolve_bounds(
    given: Mapping[str, float | None],
    vehicle: VehicleParams | None,
    force_authority: float,
    n_sigma: float,
) -> dict[str, float]:
    defaults = paper_rms_bounds(vehicle, force_authority=force_authority, n_sigma=n_sigma)
    out = {}
    for name, value in given.items():
        arg = _BOUND_ARGS[name]
        if value is None:
            out[name] = defaults[name]
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
            raise SuspensionOCPError(
                f"{arg} must be a number > 0 {QUANTITY_UNITS[name]} (math.inf: no bound, "
                f"None: the paper's bound); got {value!r}"
            )
        value = float(value)
        if not value > 0 or math.isnan(value):
            raise SuspensionOCPError(
                f"{arg} must be > 0 {QUANTITY_UNITS[name]} (math.inf: no bound); got {value!r}"
            )
        out[name] = value
    return out


# ------------------------------------------------------------------------ scaling


@dataclasses.dataclass(frozen=True)
class _Scaled:
    """The plant in scaled coordinates ``x = T x~``, ``u = s_u u~``, ``z = s_z z~``."""

    T: np.ndarray  # diagonal state scales
    s_u: float
    s_z: Mapping[str, float]
    A: np.ndarray
    B: np.ndarray
    noise: np.ndarray
    c: Mapping[str, np.ndarray]
    d: Mapping[str, np.ndarray]
    passive: Mapping[str, float]

    def unscale_gain(self, K_lmi_scaled: np.ndarray) -> np.ndarray:
        """``u~ = K~ x~``  ->  ``u = -K x``; returns K."""
        return -self.s_u * K_lmi_scaled / np.diag(self.T)[None, :]


def _scale(sys: LinearSystem, ch: _Channels) -> _Scaled:
    """Scale states by their passive RMS and the force by the plant's own force level.

    The raw problem mixes deflections of 1e-3 m with forces of 1e4 N; in these
    units the SDP is badly conditioned (Clarabel stalls or reports inaccurate
    solutions). With every state, the input and every output of order one, the
    LMI variables are of order one too.
    """
    A, B = sys.A, sys.B
    if np.max(np.linalg.eigvals(A).real) < 0:
        P0 = _covariance(A, ch.noise)
    else:  # open-loop unstable plant: scale by an LQR closed loop instead
        K0 = _lqr_scipy(A, B, np.eye(sys.n_states), np.eye(1), np.zeros((sys.n_states, 1)))
        P0 = _covariance(A - B @ K0, ch.noise)
    t = np.sqrt(np.maximum(np.diag(P0), 1e-30))
    t = np.where(t > 1e-12 * t.max(), t, t.max())
    T = np.diag(t)
    # force with the same effect as the plant's own dynamics: pinv(B) A x
    f_eq = (np.linalg.pinv(B) @ A)[0]
    s_u = math.sqrt(max(float(f_eq @ P0 @ f_eq), 0.0))
    s_u = s_u if s_u > 0 else 1.0
    Ti = np.diag(1.0 / t)
    passive = _rms_from(ch, P0, np.zeros((1, sys.n_states)))
    s_z = {}
    for name in QUANTITIES:
        s_z[name] = passive[name] if passive[name] > 0 else s_u * float(np.abs(ch.d[name]).max())
    return _Scaled(
        T=T,
        s_u=s_u,
        s_z=s_z,
        A=Ti @ A @ T,
        B=Ti @ B * s_u,
        noise=Ti @ ch.noise,
        c={n: ch.c[n] @ T / s_z[n] for n in QUANTITIES},
        d={n: ch.d[n] * s_u / s_z[n] for n in QUANTITIES},
        passive=passive,
    )


# ---------------------------------------------------------------------------- LMI


def _progress_bar(done: int, total: int, text: str, *, width: int = 24) -> None:
    """A bar redrawn in place on a terminal; one line per step when stderr is a file."""
    filled = round(width * done / total)
    bar = f"pareto [{'#' * filled}{'.' * (width - filled)}] {done}/{total} {text}"
    if _pysys.stderr.isatty():
        end = "\n" if done == total else ""
        print(f"\r{bar:<110.110}", end=end, file=_pysys.stderr, flush=True)
    else:
        print(bar, file=_pysys.stderr, flush=True)


def _setup(sys, roughness, speed, vehicle, force_authority, n_sigma, *, max_deflection_rms,
           max_tire_load_rms, max_force_rms):
    """Road PSD, output channels, resolved RMS bounds and the scaled plant of a design."""
    s0 = road_velocity_psd(roughness, speed)
    ch = _channels(sys, s0)
    bounds = _resolve_bounds(
        {
            "suspension_deflection": max_deflection_rms,
            "dynamic_tire_load": max_tire_load_rms,
            "actuator_force": max_force_rms,
        },
        vehicle,
        force_authority,
        n_sigma,
    )
    return s0, ch, bounds, _scale(sys, ch)


@dataclasses.dataclass
class _H2Problem:
    """The state-feedback H2 LMI, built once, with bounds as cvxpy Parameters.

    In scaled coordinates, with ``X > 0`` and ``W = K_lmi X``::

        A X + X A^T + B W + W^T B^T + e e^T  <  0          (covariance P < X)
        [[Z_i, c_i X + d_i W], [(c_i X + d_i W)^T, X]] >= 0  (var_i < Z_i, Schur)
        minimise Z_objective  subject to  Z_j <= bound_j^2  (j constrained)
    """

    scaled: _Scaled
    objective: str
    constrained: tuple[str, ...]
    problem: Any
    X: Any
    W: Any
    Z: Mapping[str, Any]
    bound_params: Mapping[str, Any]

    @classmethod
    def build(cls, scaled: _Scaled, objective: str, constrained: Sequence[str]) -> _H2Problem:
        import cvxpy as cp

        n = scaled.A.shape[0]
        eye = np.eye(n)
        X = cp.Variable((n, n), symmetric=True, name="X")
        W = cp.Variable((1, n), name="W")
        AXBW = scaled.A @ X + scaled.B @ W
        lyap = AXBW + AXBW.T + np.outer(scaled.noise, scaled.noise)
        cons = [X >> _SDP_EPS * eye, 0.5 * (lyap + lyap.T) << -_SDP_EPS * eye]
        Z = {}
        for name in (objective, *constrained):
            z = cp.Variable(name=f"Z_{name}")
            row = scaled.c[name][None, :] @ X + scaled.d[name][None, :] @ W
            M = cp.bmat([[cp.reshape(z, (1, 1), order="F"), row], [row.T, X]])
            cons.append(0.5 * (M + M.T) >> 0)
            Z[name] = z
        params = {name: cp.Parameter(nonneg=True, name=f"bound_{name}") for name in constrained}
        cons += [Z[name] <= params[name] for name in constrained]
        problem = cp.Problem(cp.Minimize(Z[objective]), cons)
        if not problem.is_dcp(dpp=True):  # pragma: no cover - guards the formulation
            raise SynthesisError("internal error: the H2 LMI is not DPP-compliant")
        return cls(scaled, objective, tuple(constrained), problem, X, W, Z, params)

    def solve(self, bounds: Mapping[str, float], solver: str) -> tuple[str, np.ndarray | None,
                                                                       float]:
        """Solve for RMS ``bounds`` (SI); returns (status, K for u = -Kx, objective RMS)."""
        import cvxpy as cp

        for name in self.constrained:
            self.bound_params[name].value = (bounds[name] / self.scaled.s_z[name]) ** 2
        try:
            with warnings.catch_warnings():
                # an inaccurate status is handled by the caller (independent check)
                warnings.filterwarnings("ignore", message="Solution may be inaccurate")
                self.problem.solve(solver=solver)
        except cp.error.SolverError:
            # Clarabel gives up (rather than certifying infeasibility) on some
            # nearly infeasible instances
            return "solver_error", None, math.nan
        status = self.problem.status
        if status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            return status, None, math.nan
        K_s = np.linalg.solve(self.X.value.T, self.W.value.T).T  # W X^-1 (X symmetric)
        z = max(float(self.Z[self.objective].value), 0.0)
        return status, self.scaled.unscale_gain(K_s), math.sqrt(z) * self.scaled.s_z[
            self.objective]


@dataclasses.dataclass(frozen=True)
class H2Design:
    """Result of :func:`h2_state_feedback`.

    Attributes
    ----------
    K : ndarray
        Gain, shape (1, n_states), for ``u = -K x`` (N per state unit).
    objective_rms : float
        The LMI optimum: an upper bound on the RMS body acceleration (m/s^2).
    rms : mapping
        Achieved RMS of :data:`QUANTITIES` from an independent Lyapunov
        evaluation of the closed loop (SI units).
    passive_rms : mapping
        The same for ``K = 0`` (the passive suspension), for comparison.
    bounds : mapping
        RMS bounds used (``inf``: unbounded), keyed like ``rms``.
    active : tuple of str
        Bounded quantities whose achieved RMS is within 0.1 % of the bound.
    roughness_gq, speed, road_psd : float
        ``G_q(n0)`` (m^3), speed (m/s) and the road-velocity PSD ``S0``.
    closed_loop_poles : ndarray
        Eigenvalues of ``A - B K`` (1/s).
    status, solver : str
        cvxpy status and solver name.
    solve_time : float
        Wall time of the solve (s).
    system : LinearSystem
        The plant the gain was designed for (for :func:`loop_margins`).
    """

    K: np.ndarray
    objective_rms: float
    rms: Mapping[str, float]
    passive_rms: Mapping[str, float]
    bounds: Mapping[str, float]
    active: tuple[str, ...]
    roughness_gq: float
    speed: float
    road_psd: float
    closed_loop_poles: np.ndarray
    status: str
    solver: str
    solve_time: float
    system: LinearSystem = dataclasses.field(repr=False)

    def summary(self) -> str:
        """Human-readable table (what ``suspension-ocp tune`` prints)."""
        lines = [
            f"H2 state feedback (u = -K x), G_q(n0) = {self.roughness_gq:.3g} m^3, "
            f"v = {self.speed:g} m/s, solver {self.solver} ({self.status}, "
            f"{self.solve_time * 1e3:.0f} ms)",
            f"{'quantity':<24}{'passive':>12}{'H2':>12}{'bound':>12}  unit",
        ]
        for name in QUANTITIES:
            b = f"{self.bounds[name]:.4g}" if name in self.bounds else "minimised"
            flag = "  active" if name in self.active else ""
            lines.append(
                f"{name:<24}{self.passive_rms[name]:>12.4g}{self.rms[name]:>12.4g}"
                f"{b:>12}  {QUANTITY_UNITS[name]}{flag}"
            )
        lines.append("K = [" + ", ".join(f"{k:.6g}" for k in self.K.ravel()) + "]")
        return "\n".join(lines)


def h2_state_feedback(
    sys: LinearSystem,
    *,
    roughness: str | float,
    speed: float,
    max_deflection_rms: float | None = None,
    max_tire_load_rms: float | None = None,
    max_force_rms: float | None = None,
    vehicle: VehicleParams | None = None,
    force_authority: float = DEFAULT_FORCE_AUTHORITY,
    n_sigma: float = 3.0,
    solver: str = "CLARABEL",
) -> H2Design:
    """Minimum-RMS body acceleration state feedback under RMS bounds (H2 LMI).

    Solves, over all static state feedbacks ``u = -K x``::

        minimise   RMS body acceleration
        subject to RMS suspension deflection <= max_deflection_rms
                   RMS dynamic tire load     <= max_tire_load_rms
                   RMS actuator force        <= max_force_rms

    on the white-noise road of the module docstring, as the standard
    state-feedback LMI in ``(X, W)``, ``K_lmi = W X^-1`` (``X`` bounds the
    closed-loop covariance, each output variance is bounded through a Schur
    complement). States, force and outputs are scaled to order one first. The
    achieved RMS values are re-evaluated independently by a Lyapunov equation.

    Parameters
    ----------
    sys : LinearSystem
        Linearised plant, e.g. ``quarter_car(VehicleParams.paper()).linearize()``.
    roughness : str or float
        ISO 8608 class ``"A"``..``"H"`` or ``G_q(n0)`` (m^3).
    speed : float
        Vehicle speed (m/s).
    max_deflection_rms, max_tire_load_rms, max_force_rms : float or None
        RMS bounds (m, N, N). ``None`` takes the paper's constraint
        (:func:`paper_rms_bounds`: ``n_sigma`` sigma within 110 mm travel, below
        the static wheel load ``(m_s + m_u) g``, within ``force_authority``);
        ``math.inf`` removes the bound.
    vehicle : VehicleParams, optional
        Source of the travel limit and the static wheel load (default: paper).
    force_authority : float
        Incremental actuator force either way (N); default 86 kN, see
        :data:`DEFAULT_FORCE_AUTHORITY`.
    n_sigma : float
        Number of standard deviations the limits must cover (default 3).
    solver : str
        cvxpy SDP solver (``"CLARABEL"`` or ``"SCS"``).

    Returns
    -------
    H2Design

    Raises
    ------
    InfeasibleDesignError
        If the bounds cannot be met. The message gives, for each bound that
        alone prevents a design, the smallest RMS value achievable under the
        other bounds (from an auxiliary LMI minimising that quantity); the
        values are also in the error's ``smallest_achievable`` dict keyed by
        the argument name.
    """
    s0, ch, bounds, scaled = _setup(
        sys, roughness, speed, vehicle, force_authority, n_sigma,
        max_deflection_rms=max_deflection_rms, max_tire_load_rms=max_tire_load_rms,
        max_force_rms=max_force_rms,
    )
    finite = tuple(n for n in _BOUNDED if math.isfinite(bounds[n]))
    t0 = time.perf_counter()
    prob = _H2Problem.build(scaled, "body_accel", finite)
    status, K, obj = prob.solve(bounds, solver)
    elapsed = time.perf_counter() - t0
    if K is None:
        _raise_infeasible(scaled, bounds, finite, status, solver)
    P = _covariance(sys.A - sys.B @ K, ch.noise)
    rms = _rms_from(ch, P, K)
    if status != "optimal" and any(rms[n] > 1.01 * bounds[n] for n in finite):
        # an inaccurate solve whose gain misses a bound by more than 1 %: treat
        # the problem as infeasible and find the binding bound
        _raise_infeasible(scaled, bounds, finite, "infeasible_inaccurate", solver)
    active = tuple(n for n in finite if rms[n] >= (1.0 - _ACTIVE_RTOL) * bounds[n])
    K.setflags(write=False)
    return H2Design(
        K=K,
        objective_rms=obj,
        rms=rms,
        passive_rms=dict(scaled.passive),
        bounds=bounds,
        active=active,
        roughness_gq=_roughness(roughness),
        speed=float(speed),
        road_psd=s0,
        closed_loop_poles=np.sort_complex(np.linalg.eigvals(sys.A - sys.B @ K)),
        status=status,
        solver=solver,
        solve_time=elapsed,
        system=sys,
    )


def _raise_infeasible(
    scaled: _Scaled,
    bounds: Mapping[str, float],
    finite: tuple[str, ...],
    status: str,
    solver: str,
) -> None:
    if "infeasible" not in str(status) and status != "solver_error":
        raise SynthesisError(
            f"the H2 LMI returned status {status!r} with solver {solver}; "
            "try solver='SCS' or looser bounds"
        )
    smallest: dict[str, float] = {}
    parts = []
    for name in finite:
        others = tuple(n for n in finite if n != name)
        aux = _H2Problem.build(scaled, name, others)
        st, _, best = aux.solve(bounds, solver)
        if math.isnan(best) or best <= bounds[name]:
            continue  # the others conflict too, or this bound is not the binding one
        arg = _BOUND_ARGS[name]
        smallest[arg] = best
        given = ", ".join(f"{_BOUND_ARGS[o]} = {bounds[o]:.4g}" for o in others) or "no other bound"
        parts.append(
            f"{arg} = {bounds[name]:.4g} {QUANTITY_UNITS[name]} cannot be met with {given}: "
            f"the smallest achievable RMS {name} is {best:.6g} {QUANTITY_UNITS[name]}; "
            f"raise {arg} to at least that"
        )
    if not parts:
        msg = (
            "the RMS bounds " + ", ".join(f"{_BOUND_ARGS[n]} = {bounds[n]:.4g}" for n in finite)
            + " conflict with each other: relaxing any single one does not help; "
            "relax several (math.inf removes a bound)"
        )
    else:
        msg = "infeasible H2 design: " + "; ".join(parts)
    err = InfeasibleDesignError(msg)
    err.smallest_achievable = smallest  # type: ignore[attr-defined]
    raise err


# ------------------------------------------------------------------------- Pareto


@dataclasses.dataclass(frozen=True)
class ParetoFront:
    """Result of :func:`pareto_front`: one H2 design per grid point.

    Attributes
    ----------
    tire_load_bounds, deflection_bounds : ndarray
        The RMS bounds of each point (N, m).
    force_bound : float
        RMS force bound shared by every point (N).
    rms_body_accel, rms_dynamic_tire_load, rms_suspension_deflection, rms_actuator_force : ndarray
        Achieved RMS values (Lyapunov evaluation); NaN where infeasible.
    gains : ndarray
        Shape (n_points, n_states), ``u = -K x``; NaN where infeasible.
    status : tuple of str
        cvxpy status per point.
    solve_time : float
        Total wall time (s), problem construction included.
    """

    tire_load_bounds: np.ndarray
    deflection_bounds: np.ndarray
    force_bound: float
    rms_body_accel: np.ndarray
    rms_dynamic_tire_load: np.ndarray
    rms_suspension_deflection: np.ndarray
    rms_actuator_force: np.ndarray
    gains: np.ndarray
    status: tuple[str, ...]
    solve_time: float

    @property
    def feasible(self) -> np.ndarray:
        """Boolean mask of the points with a design."""
        return np.isfinite(self.rms_body_accel)

    def __len__(self) -> int:
        return len(self.status)

    def to_csv(self, path: str | Path) -> Path:
        """Write one row per point (SI units in the header); returns the path."""
        path = Path(path)
        nx = self.gains.shape[1]
        header = [
            "tire_load_bound [N]",
            "deflection_bound [m]",
            "force_bound [N]",
            "rms_body_accel [m/s^2]",
            "rms_dynamic_tire_load [N]",
            "rms_suspension_deflection [m]",
            "rms_actuator_force [N]",
            "status",
        ] + [f"K{i + 1}" for i in range(nx)]
        with path.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            for i in range(len(self)):
                w.writerow(
                    [
                        repr(float(self.tire_load_bounds[i])),
                        repr(float(self.deflection_bounds[i])),
                        repr(self.force_bound),
                        repr(float(self.rms_body_accel[i])),
                        repr(float(self.rms_dynamic_tire_load[i])),
                        repr(float(self.rms_suspension_deflection[i])),
                        repr(float(self.rms_actuator_force[i])),
                        self.status[i],
                    ]
                    + [repr(float(k)) for k in self.gains[i]]
                )
        return path


def pareto_front(
    sys: LinearSystem,
    *,
    roughness: str | float,
    speed: float,
    tire_load_bounds: Sequence[float] | np.ndarray | int,
    max_deflection_rms: float | Sequence[float] | None = None,
    max_force_rms: float | None = None,
    vehicle: VehicleParams | None = None,
    force_authority: float = DEFAULT_FORCE_AUTHORITY,
    n_sigma: float = 3.0,
    solver: str = "CLARABEL",
    progress: bool = True,
) -> ParetoFront:
    """Comfort / grip Pareto front: minimum RMS body acceleration per tire-load bound.

    The LMI of :func:`h2_state_feedback` is built once with the bounds as
    ``cvxpy.Parameter`` values (DPP-compliant, so cvxpy reuses the compiled
    problem) and re-solved for every point of ``tire_load_bounds`` x
    ``max_deflection_rms``. Infeasible points are kept with NaN values.

    Parameters
    ----------
    sys : LinearSystem
        Linearised plant.
    roughness, speed
        Road, as in :func:`h2_state_feedback`.
    tire_load_bounds : array_like or int
        RMS dynamic tire load bounds (N), each > 0; or a number of points
        ``n >= 2``: per deflection bound, ``n`` bounds from just above the
        smallest achievable RMS tire load (an auxiliary LMI) to the tire load
        of the unconstrained comfort optimum, where the bound stops binding.
    max_deflection_rms : float, sequence of float or None
        RMS deflection bound(s) (m); a sequence makes a grid with the tire-load
        bounds. ``None``: the paper's (:func:`paper_rms_bounds`).
    max_force_rms : float or None
        RMS force bound (N), ``None``: the paper's; ``math.inf``: none.
    vehicle, force_authority, n_sigma, solver
        As in :func:`h2_state_feedback`.
    progress : bool
        Print one line per point to stderr.

    Returns
    -------
    ParetoFront
    """
    t0 = time.perf_counter()
    s0 = road_velocity_psd(roughness, speed)
    ch = _channels(sys, s0)
    n_auto = 0
    if isinstance(tire_load_bounds, (int, np.integer)) and not isinstance(tire_load_bounds, bool):
        n_auto = int(tire_load_bounds)
        if n_auto < 2:
            raise SuspensionOCPError(
                f"tire_load_bounds as a point count must be >= 2; got {tire_load_bounds}"
            )
        tl = np.zeros(0)
    else:
        tl = np.atleast_1d(np.asarray(tire_load_bounds, dtype=float)).ravel()
        if tl.size == 0 or not np.all(np.isfinite(tl)) or np.any(tl <= 0):
            raise SuspensionOCPError(
                "tire_load_bounds must be a non-empty array of finite RMS loads > 0 N "
                f"(or a number of points >= 2); got {tire_load_bounds!r}"
            )
    if max_deflection_rms is None or np.isscalar(max_deflection_rms):
        defl_list: list[float | None] = [max_deflection_rms]  # type: ignore[list-item]
    else:
        defl_list = list(max_deflection_rms)  # type: ignore[arg-type]
        if not defl_list:
            raise SuspensionOCPError("max_deflection_rms must not be an empty sequence")
    defl = [
        _resolve_bounds({"suspension_deflection": d}, vehicle, force_authority, n_sigma)[
            "suspension_deflection"
        ]
        for d in defl_list
    ]
    force = _resolve_bounds({"actuator_force": max_force_rms}, vehicle, force_authority, n_sigma)[
        "actuator_force"
    ]
    constrained = ("dynamic_tire_load",) + tuple(
        n for n, b in (("suspension_deflection", max(defl)), ("actuator_force", force))
        if math.isfinite(b)
    )
    scaled = _scale(sys, ch)
    prob = _H2Problem.build(scaled, "body_accel", constrained)
    if n_auto:
        grid = []
        for d in defl:
            lo, hi = _tire_load_range(sys, scaled, ch, prob, d, force, solver)
            grid += [(t, d) for t in np.linspace(lo, hi, n_auto)]
    else:
        grid = [(t, d) for d in defl for t in tl]
    n = len(grid)
    out = {name: np.full(n, np.nan) for name in QUANTITIES}
    gains = np.full((n, sys.n_states), np.nan)
    status = []
    for i, (t, d) in enumerate(grid):
        st, K, _ = prob.solve(
            {"dynamic_tire_load": t, "suspension_deflection": d, "actuator_force": force}, solver
        )
        status.append(str(st))
        if K is not None:
            rms = _rms_from(ch, _covariance(sys.A - sys.B @ K, ch.noise), K)
            for name in QUANTITIES:
                out[name][i] = rms[name]
            gains[i] = K.ravel()
        if progress:
            _progress_bar(i + 1, n, f"tire load <= {t:.4g} N, deflection <= {d:.4g} m: "
                          + (f"accel {out['body_accel'][i]:.4g} m/s^2" if K is not None
                             else str(st)))
    return ParetoFront(
        tire_load_bounds=np.array([g[0] for g in grid]),
        deflection_bounds=np.array([g[1] for g in grid]),
        force_bound=force,
        rms_body_accel=out["body_accel"],
        rms_dynamic_tire_load=out["dynamic_tire_load"],
        rms_suspension_deflection=out["suspension_deflection"],
        rms_actuator_force=out["actuator_force"],
        gains=gains,
        status=tuple(status),
        solve_time=time.perf_counter() - t0,
    )


def _tire_load_range(
    sys: LinearSystem, scaled: _Scaled, ch: _Channels, prob: _H2Problem, defl: float,
    force: float, solver: str,
) -> tuple[float, float]:
    """Tire-load bounds spanning the front: from its minimum to where it stops binding."""
    others = tuple(n for n in prob.constrained if n != "dynamic_tire_load")
    bounds = {"suspension_deflection": defl, "actuator_force": force,
              "dynamic_tire_load": 1e3 * scaled.passive["dynamic_tire_load"]}
    _, _, lo = _H2Problem.build(scaled, "dynamic_tire_load", others).solve(bounds, solver)
    _, K, _ = prob.solve(bounds, solver)
    if K is None or math.isnan(lo):
        p = scaled.passive["dynamic_tire_load"]
        return 0.1 * p, p  # no design at this deflection: every point will say so
    hi = _rms_from(ch, _covariance(sys.A - sys.B @ K, ch.noise), K)["dynamic_tire_load"]
    lo *= 1.0 + 1e-3  # just inside the feasible side of the minimum
    return lo, max(hi, lo * 1.01)


# --------------------------------------------------------------------- LQR helpers


def _lqr_scipy(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray,
               N: np.ndarray) -> np.ndarray:
    P = sla.solve_continuous_are(A, B, Q, R, s=N)
    return np.linalg.solve(R, B.T @ P + N.T)


def _paper_weights(
    sys: LinearSystem,
    *,
    q: Sequence[float],
    r: float,
    outputs: Sequence[str] = PAPER_LQR_OUTPUTS,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The paper's LQR weights (31): ``Q = C^T rho C``, ``N = C^T rho D``, ``R = D^T rho D + r``.

    Parameters
    ----------
    sys : LinearSystem
    q : sequence of float
        ``rho = diag(q1..q4)`` >= 0 on ``outputs`` (default
        :data:`PAPER_LQR_OUTPUTS`: deflection, tire deflection, body
        acceleration, wheel velocity: output (4)).
    r : float
        Control weight r (1/N^2), ``R`` must come out > 0.

    Returns
    -------
    Q, R, N : ndarray
        For ``J = integral x^T Q x + 2 x^T N u + u^T R u`` (the paper's ``M`` is ``N``).
    """
    q = np.asarray(q, dtype=float).ravel()
    if q.size != len(outputs) or np.any(q < 0) or not np.all(np.isfinite(q)):
        raise SuspensionOCPError(
            f"q must hold {len(outputs)} finite weights >= 0 (one per output "
            f"{', '.join(outputs)}); got {q.tolist()}"
        )
    idx = [sys.output_index(o) for o in outputs]
    C, D = sys.C[idx], sys.D[idx]
    rho = np.diag(q)
    R = D.T @ rho @ D + r
    if not np.all(np.linalg.eigvalsh(R) > 0):
        raise SuspensionOCPError(f"R = D^T rho D + r must be > 0; got {R.ravel().tolist()}")
    return C.T @ rho @ C, R, C.T @ rho @ D


# --------------------------------------------------------------------- inverse LQR


@dataclasses.dataclass(frozen=True)
class InverseLQRResult:
    """Result of :func:`inverse_lqr`.

    Attributes
    ----------
    structure : str
        ``"paper"`` or ``"full"``.
    Q, R, N : ndarray
        Weights, normalised to ``R = 1`` (1/N^2); weights are defined up to a
        common positive factor.
    weights : mapping
        Paper structure: ``{"q1": .., "q2": .., "q3": .., "q4": .., "r": ..}``
        (weights of :data:`PAPER_LQR_OUTPUTS` and of the force); empty for
        ``"full"``. The cross term is ``N``.
    P : ndarray
        Riccati (cost) matrix of ``K`` under the weights.
    K : ndarray
        The gain asked for (``u = -K x``).
    K_lqr : ndarray
        The LQR gain of the returned weights (Riccati solved by scipy).
    residual : float
        Relative residual of the gain condition
        ``||R K - B^T P - N^T|| / ||R K||`` (zero for an exact inverse).
    gain_error : float
        ``||K_lqr - K|| / ||K||``.
    exact : bool
        True if ``gain_error <= tol``: ``K`` is LQR-optimal for the weights.
    status : str
        cvxpy status.
    """

    structure: str
    Q: np.ndarray
    R: np.ndarray
    N: np.ndarray
    weights: Mapping[str, float]
    P: np.ndarray
    K: np.ndarray
    K_lqr: np.ndarray
    residual: float
    gain_error: float
    exact: bool
    status: str

    def summary(self) -> str:
        """Human-readable weights and residuals."""
        lines = [f"inverse LQR ({self.structure}): exact = {self.exact}, "
                 f"gain residual {self.residual:.3g}, ||K_lqr - K||/||K|| = "
                 f"{self.gain_error:.3g}"]
        for k, v in self.weights.items():
            lines.append(f"  {k} = {v:.6g}")
        lines.append("  N = [" + ", ".join(f"{v:.6g}" for v in self.N.ravel()) + "]")
        return "\n".join(lines)


def inverse_lqr(
    sys: LinearSystem,
    K: Any,
    *,
    structure: str = "paper",
    outputs: Sequence[str] = PAPER_LQR_OUTPUTS,
    tol: float = 1e-6,
    solver: str = "CLARABEL",
) -> InverseLQRResult:
    """Find LQR weights for which a given gain ``K`` (``u = -K x``) is optimal.

    ``K`` is LQR-optimal for ``(Q, R, N)`` iff, with ``P`` its cost matrix,
    ``K = R^-1 (B^T P + N^T)`` and ``A^T P + P A - (P B + N) R^-1 (B^T P + N^T)
    + Q = 0`` (paper (32)-(33)). With ``K`` fixed and the scale fixed by
    ``R = 1`` (weights are defined up to a positive factor), both are linear in
    ``(P, Q, N)``: the Riccati equation is the closed-loop Lyapunov equation::

        (A - B K)^T P + P (A - B K) + Q - N K - K^T N^T + K^T R K = 0
        R K - B^T P - N^T = G            (G = 0 for an exact inverse)

    and the weights must form a valid cost, ``[[Q, N], [N^T, R]] >= 0``. The
    convex problem minimises ``||G||`` subject to these (an LMI in P, Q, N).

    Why ``||G||`` is the surrogate of ``||K_lqr(weights) - K||``: with ``P``
    the exact cost of ``K``, ``K+ = R^-1 (B^T P + N^T) = K - G`` is one
    policy-iteration (Kleinman) step from ``K``, which converges quadratically
    to ``K_lqr``; so ``||G|| = ||K+ - K||`` vanishes exactly when ``K`` is
    optimal and is close to ``||K_lqr - K||`` near it (it is also, up to the
    closed-loop covariance, the gradient of the LQR cost at ``K``). The true
    ``||K_lqr - K||`` is not convex in the weights. The result reports both.

    When the residual is small the solution is polished by a least-squares
    projection onto the linear equations, so an exact inverse is exact to
    rounding, not just to the solver tolerance.

    Parameters
    ----------
    sys : LinearSystem
        Linearised plant.
    K : array_like
        Stabilising gain, shape (1, n_states), ``u = -K x``.
    structure : {"paper", "full"}
        ``"paper"``: ``Q = C^T rho C``, ``N = C^T rho D``, ``R = D^T rho D + r``
        with ``rho = diag(q1..q4) >= 0`` on ``outputs`` and ``r >= 0`` (paper
        (31)). ``"full"``: any ``Q``, ``N`` with the joint weight PSD.
    outputs : sequence of str
        The weighted outputs of the paper structure.
    tol : float
        Relative gain error below which the inverse counts as exact.
    solver : str
        cvxpy SDP solver.

    Returns
    -------
    InverseLQRResult
        Weights, residual, and (``K_lqr``) the LQR-optimal gain of the weights:
        the closest LQR gain found when no exact inverse exists.
    """
    import cvxpy as cp

    if structure not in ("paper", "full"):
        raise SuspensionOCPError(f"structure must be 'paper' or 'full'; got {structure!r}")
    if len(sys.input_names) != 1:
        raise SynthesisError(f"inverse_lqr needs one input; sys has {len(sys.input_names)}")
    K = _gain(K, sys)
    A, B = sys.A, sys.B
    if np.max(np.linalg.eigvals(A - B @ K).real) >= 0:
        raise SynthesisError(
            "K does not stabilise the plant (A - B K has eigenvalues with real part >= 0); "
            "every LQR gain is stabilising, so no weights exist"
        )
    nx = sys.n_states
    # scaling: x = T x~, u = s_u u~ and each output by its RMS in the closed loop of K
    # driven by the road velocity (or through B if the plant has no road input)
    names = plain_labels(sys.disturbance_names)
    g = sys.E[:, names.index("road_velocity")] if "road_velocity" in names else B[:, 0]
    Wc = _covariance(A - B @ K, g)
    t = np.sqrt(np.maximum(np.diag(Wc), 1e-300))
    t = np.where(t > 1e-9 * t.max(), t, t.max())
    s_u = math.sqrt(max(float((K @ Wc @ K.T)[0, 0]), 0.0))
    if not s_u > 0:  # K = 0: the force with the plant's own effect, pinv(B) A x
        f_eq = (np.linalg.pinv(B) @ A)[0]
        s_u = math.sqrt(max(float(f_eq @ Wc @ f_eq), 0.0)) or 1.0
    Ti = np.diag(1.0 / t)
    As, Bs, Ks = Ti @ A * t, Ti @ B * s_u, K * t / s_u
    Acl = As - Bs @ Ks

    Ps = cp.Variable((nx, nx), symmetric=True)
    cons = []
    if structure == "paper":
        idx = [sys.output_index(o) for o in outputs]
        C, D = sys.C[idx], sys.D[idx]
        s_y = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", C - D @ K, Wc, C - D @ K), 0.0))
        s_y = np.where(s_y > 1e-12 * max(s_y.max(), 1e-300), s_y, 1.0)  # silent outputs
        Cs, Ds = (C * t) / s_y[:, None], (D * s_u) / s_y[:, None]
        rho = cp.Variable(len(outputs), nonneg=True)
        Qs = Cs.T @ cp.diag(rho) @ Cs
        Ns = Cs.T @ cp.diag(rho) @ Ds
        r_s = 1.0 - Ds.T @ cp.diag(rho) @ Ds  # R~ = 1
        cons.append(r_s >= 0)
    else:
        Qs = cp.Variable((nx, nx), symmetric=True)
        Ns = cp.Variable((nx, 1))
        joint = cp.bmat([[Qs, Ns], [Ns.T, np.ones((1, 1))]])
        cons.append(0.5 * (joint + joint.T) >> 0)
    lyap = Acl.T @ Ps + Ps @ Acl + Qs - Ns @ Ks - Ks.T @ Ns.T + Ks.T @ Ks
    cons.append(0.5 * (lyap + lyap.T) == 0)
    G = Ks - Bs.T @ Ps - Ns.T
    prob = cp.Problem(cp.Minimize(cp.norm(G, "fro")), cons)
    try:
        prob.solve(solver=solver)
    except cp.error.SolverError as exc:
        raise SynthesisError(f"solver {solver} failed on the inverse LQR problem ({exc})") from None
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise SynthesisError(f"inverse LQR problem returned status {prob.status!r}")

    # values in scaled units, then a least-squares polish on the linear equations
    if structure == "paper":
        rho_v = np.maximum(np.asarray(rho.value, float), 0.0)
        rho_v = _polish_paper(Acl, Bs, Ks, Cs, Ds, rho_v)
        Q_s = Cs.T @ np.diag(rho_v) @ Cs
        N_s = Cs.T @ np.diag(rho_v) @ Ds
        r_sv = float(1.0 - (Ds.T @ np.diag(rho_v) @ Ds)[0, 0])
    else:
        Q_s, N_s = _polish_full(Acl, Bs, Ks, np.asarray(Qs.value), np.asarray(Ns.value))
    P_s = sla.solve_continuous_lyapunov(Acl.T, -(Q_s - N_s @ Ks - Ks.T @ N_s.T + Ks.T @ Ks))
    G_v = Ks - Bs.T @ P_s - N_s.T
    residual = float(np.linalg.norm(G_v) / np.linalg.norm(Ks)) if np.any(Ks) else float(
        np.linalg.norm(G_v))

    # back to SI, normalised so that R = 1
    R_si = 1.0 / s_u**2
    Q = (Ti @ Q_s @ Ti) / R_si
    N = (Ti @ N_s / s_u) / R_si
    P = (Ti @ P_s @ Ti) / R_si
    R = np.ones((1, 1))
    Q = 0.5 * (Q + Q.T)
    weights: dict[str, float] = {}
    if structure == "paper":
        for i, w in enumerate(rho_v / s_y**2 / R_si):
            weights[f"q{i + 1}"] = float(w)
        weights["r"] = float(r_sv / s_u**2 / R_si)
    try:
        K_lqr = _lqr_scipy(A, B, Q, R, N)
    except (np.linalg.LinAlgError, ValueError):
        K_lqr = np.full_like(K, np.nan)
    denom = np.linalg.norm(K) if np.any(K) else 1.0
    gain_error = float(np.linalg.norm(K_lqr - K) / denom)
    return InverseLQRResult(
        structure=structure,
        Q=Q,
        R=R,
        N=N,
        weights=weights,
        P=0.5 * (P + P.T),
        K=K,
        K_lqr=K_lqr,
        residual=residual,
        gain_error=gain_error,
        exact=bool(gain_error <= tol),
        status=str(prob.status),
    )


def _sym_basis(n: int) -> list[np.ndarray]:
    out = []
    for i in range(n):
        for j in range(i, n):
            E = np.zeros((n, n))
            E[i, j] = E[j, i] = 1.0
            out.append(E)
    return out


def _equations(Acl, Bs, Ks, P, Q, N) -> np.ndarray:
    """Stacked residuals of the (linear) Lyapunov and gain conditions, R~ = 1."""
    L = Acl.T @ P + P @ Acl + Q - N @ Ks - Ks.T @ N.T + Ks.T @ Ks
    iu = np.triu_indices(Acl.shape[0])
    return np.concatenate([L[iu], (Ks - Bs.T @ P - N.T).ravel()])


def _polish_paper(Acl, Bs, Ks, Cs, Ds, rho0: np.ndarray) -> np.ndarray:
    """Least-squares solve for (P, rho on its support): exact where an exact inverse exists."""
    n = Acl.shape[0]
    support = np.flatnonzero(rho0 > 1e-9 * max(rho0.max(), 1e-300))
    if support.size == 0:
        return rho0
    basis_p = _sym_basis(n)

    def weights(rho):
        return Cs.T @ np.diag(rho) @ Cs, Cs.T @ np.diag(rho) @ Ds

    z = np.zeros((n, n))
    b = _equations(Acl, Bs, Ks, z, *weights(np.zeros_like(rho0)))
    cols = [_equations(Acl, Bs, Ks, E, z, np.zeros((n, 1))) - _equations(
        Acl, Bs, Ks, z, z, np.zeros((n, 1))) for E in basis_p]
    for i in support:
        e = np.zeros_like(rho0)
        e[i] = 1.0
        cols.append(_equations(Acl, Bs, Ks, z, *weights(e)) - b)
    M = np.column_stack(cols)
    sol = np.linalg.lstsq(M, -b, rcond=None)[0]
    rho = np.zeros_like(rho0)
    rho[support] = sol[len(basis_p):]
    r = 1.0 - float((Ds.T @ np.diag(rho) @ Ds)[0, 0])
    before = np.linalg.norm(_residual_of(Acl, Bs, Ks, *weights(rho0)))
    after = np.linalg.norm(_residual_of(Acl, Bs, Ks, *weights(rho))) if np.all(rho >= 0) and \
        r >= 0 else np.inf
    return rho if after < before else rho0


def _polish_full(Acl, Bs, Ks, Q0, N0) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-norm correction of (Q, N) onto the linear equations, if it stays PSD."""
    n = Acl.shape[0]
    Q0 = 0.5 * (Q0 + Q0.T)
    P0 = sla.solve_continuous_lyapunov(Acl.T, -(Q0 - N0 @ Ks - Ks.T @ N0.T + Ks.T @ Ks))
    z, zn = np.zeros((n, n)), np.zeros((n, 1))
    b = _equations(Acl, Bs, Ks, P0, Q0, N0)
    base = _equations(Acl, Bs, Ks, z, z, zn)
    cols = [_equations(Acl, Bs, Ks, E, z, zn) - base for E in _sym_basis(n)]
    cols += [_equations(Acl, Bs, Ks, z, E, zn) - base for E in _sym_basis(n)]
    for i in range(n):
        e = np.zeros((n, 1))
        e[i] = 1.0
        cols.append(_equations(Acl, Bs, Ks, z, z, e) - base)
    M = np.column_stack(cols)
    delta = -np.linalg.lstsq(M, b, rcond=None)[0]
    nb = len(_sym_basis(n))
    dQ = sum(c * E for c, E in zip(delta[nb:2 * nb], _sym_basis(n), strict=True))
    Q1, N1 = Q0 + dQ, N0 + delta[2 * nb:].reshape(n, 1)
    joint = np.block([[Q1, N1], [N1.T, np.ones((1, 1))]])
    ok = np.min(np.linalg.eigvalsh(0.5 * (joint + joint.T))) >= -1e-12 * max(
        1.0, np.abs(joint).max())
    before = np.linalg.norm(_residual_of(Acl, Bs, Ks, Q0, N0))
    after = np.linalg.norm(_residual_of(Acl, Bs, Ks, Q1, N1)) if ok else np.inf
    return (Q1, N1) if after < before else (Q0, N0)


def _residual_of(Acl, Bs, Ks, Q, N) -> np.ndarray:
    P = sla.solve_continuous_lyapunov(Acl.T, -(Q - N @ Ks - Ks.T @ N.T + Ks.T @ Ks))
    return Ks - Bs.T @ P - N.T


# ------------------------------------------------------------------------ NSGA-II


@dataclasses.dataclass(frozen=True)
class NSGA2Result:
    """Result of :func:`nsga2_lqr_tuning`.

    Attributes
    ----------
    weights : mapping
        Best paper-structure weights ``{"q1".."q4", "r"}`` (SI, see
        :func:`_paper_weights`).
    K : ndarray
        Their LQR gain (``u = -K x``).
    rms : mapping
        Achieved RMS of :data:`QUANTITIES` (Lyapunov evaluation).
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


def nsga2_lqr_tuning(
    sys: LinearSystem,
    *,
    roughness: str | float,
    speed: float,
    max_deflection_rms: float | None = None,
    max_tire_load_rms: float | None = None,
    max_force_rms: float | None = None,
    vehicle: VehicleParams | None = None,
    force_authority: float = DEFAULT_FORCE_AUTHORITY,
    n_sigma: float = 3.0,
    pop_size: int = 40,
    n_gen: int = 40,
    seed: int = 0,
    log10_span: float = 4.0,
) -> NSGA2Result:
    """Tune the paper's LQR weights q1..q4, r with NSGA-II (pymoo), as the paper does.

    The decision variables are ``log10`` of the weights relative to a natural
    scale (``1 / s^2`` for an output whose passive RMS is ``s``; for ``r``, the
    inverse square of the RMS force bound), each in ``[-log10_span,
    +log10_span]``. The objective is the RMS body acceleration of the LQR loop
    (Lyapunov evaluation, :func:`closed_loop_rms`), the constraints
    ``rms / bound - 1 <= 0`` for the same bounds as :func:`h2_state_feedback`.

    Requires the optional dependency ``pymoo`` (``pip install suspension_ocp[nsga]``).

    Parameters
    ----------
    sys, roughness, speed, max_deflection_rms, max_tire_load_rms, max_force_rms, vehicle,
    force_authority, n_sigma
        As in :func:`h2_state_feedback`.
    pop_size, n_gen : int
        Population size and number of generations.
    seed : int
        Seed of pymoo's random generator.
    log10_span : float
        Half-width of the log10 search box around the natural weight scale.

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
    span = _positive("log10_span", log10_span, "(decades)")
    s0, ch, bounds, scaled = _setup(
        sys, roughness, speed, vehicle, force_authority, n_sigma,
        max_deflection_rms=max_deflection_rms, max_tire_load_rms=max_tire_load_rms,
        max_force_rms=max_force_rms,
    )
    P0 = _covariance(sys.A, ch.noise)
    idx = [sys.output_index(o) for o in PAPER_LQR_OUTPUTS]
    s_out = np.sqrt(np.einsum("ij,jk,ik->i", sys.C[idx], P0, sys.C[idx]))
    f_ref = bounds["actuator_force"] if math.isfinite(bounds["actuator_force"]) else scaled.s_u
    ref = np.concatenate([1.0 / s_out**2, [1.0 / f_ref**2]])
    finite = [n for n in _BOUNDED if math.isfinite(bounds[n])]
    count = [0]

    def evaluate(z: np.ndarray) -> tuple[float, list[float], np.ndarray, dict[str, float]]:
        w = ref * 10.0**z
        count[0] += 1
        try:
            Q, R, N = _paper_weights(sys, q=w[:4], r=w[4])
            K = _lqr_scipy(sys.A, sys.B, Q, R, N)
            rms = _rms_from(ch, _covariance(sys.A - sys.B @ K, ch.noise), K)
        except (np.linalg.LinAlgError, ValueError, SynthesisError):
            return 1e6, [1e6] * max(len(finite), 1), np.full((1, sys.n_states), np.nan), {}
        g = [rms[n] / bounds[n] - 1.0 for n in finite] or [-1.0]
        return rms["body_accel"], g, K, rms

    class _LQRWeights(Problem):
        def __init__(self) -> None:
            super().__init__(n_var=5, n_obj=1, n_ieq_constr=max(len(finite), 1),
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
    obj, g, K, rms = evaluate(z_best)
    w = ref * 10.0**z_best
    feasible = bool(rms) and all(v <= 0 for v in g)
    return NSGA2Result(
        weights={"q1": w[0], "q2": w[1], "q3": w[2], "q4": w[3], "r": w[4]},
        K=K,
        rms=rms,
        objective_rms=float(obj) if feasible else math.inf,
        feasible=feasible,
        bounds=bounds,
        n_evaluations=count[0] - 1,
        wall_time=wall,
        seed=int(seed),
    )


# ------------------------------------------------------------ paper-style LQR tuning


@dataclasses.dataclass(frozen=True)
class LQRWeightSearch:
    """Result of :func:`search_lqr_weights`: the paper-style LQR baseline.

    Attributes
    ----------
    weights : dict
        ``q1..q4`` and ``r`` of the paper's cost (30)-(31) (``q3`` fixed to 1).
    K : ndarray
        Gain for ``u = -K x``.
    objective : float
        Mean of the three RMS ratios to passive (accel, deflection, tire load).
    rms, passive_rms : dict
        Achieved and passive stationary RMS (Lyapunov), SI units.
    margins : Margins
        At the actuator input, continuous time.
    evaluated, feasible : int
        Candidates evaluated, and those meeting every bound and margin.
    """

    weights: dict[str, float]
    K: np.ndarray
    objective: float
    rms: dict[str, float]
    passive_rms: dict[str, float]
    margins: Any
    evaluated: int
    feasible: int

    def summary(self) -> str:
        """A few lines for a CLI."""
        w = ", ".join(f"{k}={v:.3g}" for k, v in self.weights.items())
        r = self.rms
        return (f"LQR weights {w}\n  objective (mean RMS ratio to passive) {self.objective:.4f}"
                f"\n  RMS accel {r['body_accel']:.4g} m/s^2, deflection "
                f"{r['suspension_deflection']:.4g} m, tire load {r['dynamic_tire_load']:.4g} N, "
                f"force {r['actuator_force']:.4g} N\n  {self.feasible} of {self.evaluated} "
                "candidates feasible")


def search_lqr_weights(
    sys: LinearSystem,
    *,
    roughness: str | float = "C",
    speed: float = 10.0,
    vehicle: VehicleParams | None = None,
    force_authority: float = DEFAULT_FORCE_AUTHORITY,
    min_gain_margin_db: float = 6.0,
    min_phase_margin_deg: float = 45.0,
    min_delay_margin_s: float = 5e-3,
    log10_q1: Sequence[float] = tuple(range(0, 9)),
    log10_q2: Sequence[float] = tuple(range(0, 11)),
    q4_values: Sequence[float] = (0.0, 1.0, 1e2, 1e4),
    r_values: Sequence[float] = (1e-10, 1e-8, 1e-7, 1e-6),
) -> LQRWeightSearch:
    """Tune the paper's LQR weights by a deterministic grid search (the NSGA-II stand-in).

    The paper tuned its LQR baseline with NSGA-II on q1..q4 (section 3.2,
    bounds incompletely printed). This search scores every grid point by the
    paper's goal, reducing all three indicators together: the mean of
    ``rms / rms_passive`` for body acceleration, suspension deflection and
    dynamic tire load (stationary, Lyapunov), subject to the paper's 3-sigma
    bounds (:func:`paper_rms_bounds`) and to the stability margins a CI check
    asks for (gain, phase and delay margin at the actuator input). The margin
    floor matters: without it the best scores come from "cheap control"
    gains crossing over near 1000 rad/s, which a hydraulic actuator sampled at
    1 ms cannot realise.

    Returns
    -------
    LQRWeightSearch
    """
    from .margins import loop_margins

    bounds = paper_rms_bounds(vehicle, force_authority=force_authority)
    zero = np.zeros((1, sys.n_states))
    passive = closed_loop_rms(sys, zero, roughness=roughness, speed=speed)
    keys = ("body_accel", "suspension_deflection", "dynamic_tire_load")
    ranked = []
    evaluated = 0
    for lq1 in log10_q1:
        for lq2 in log10_q2:
            for q4 in q4_values:
                for r in r_values:
                    evaluated += 1
                    q = (10.0**lq1, 10.0**lq2, 1.0, float(q4))
                    Q, R, N = _paper_weights(sys, q=q, r=r)
                    try:
                        K = _lqr_scipy(sys.A, sys.B, Q, R, N)
                    except (np.linalg.LinAlgError, ValueError):
                        continue
                    if np.max(np.linalg.eigvals(sys.A - sys.B @ K).real) >= 0:
                        continue
                    rms = closed_loop_rms(sys, K, roughness=roughness, speed=speed)
                    if any(rms[k] > bounds[k] for k in bounds):
                        continue
                    score = float(np.mean([rms[k] / passive[k] for k in keys]))
                    ranked.append((score, q, r, K, rms))
    ranked.sort(key=lambda t: t[0])
    for score, q, r, K, rms in ranked:
        m = loop_margins(sys, K)
        if (m.gain_margin_upper_db >= min_gain_margin_db
                and -m.gain_margin_lower_db >= min_gain_margin_db
                and m.phase_margin_deg >= min_phase_margin_deg
                and m.delay_margin_ms >= 1e3 * min_delay_margin_s):
            weights = {"q1": q[0], "q2": q[1], "q3": q[2], "q4": q[3], "r": r}
            return LQRWeightSearch(weights, K, score, rms, passive, m, evaluated, len(ranked))
    raise InfeasibleDesignError(
        f"no LQR weight on the grid meets the RMS bounds and the margins (GM >= "
        f"{min_gain_margin_db} dB, PM >= {min_phase_margin_deg} deg, delay >= "
        f"{min_delay_margin_s * 1e3:g} ms); {len(ranked)} of {evaluated} met the bounds; "
        "relax a margin or widen the grid"
    )


def controller_rms(
    sys: LinearSystem,
    controller: Any,
    *,
    roughness: str | float,
    speed: float,
    cutoff_frequency: float = 0.01,
) -> dict[str, float]:
    """Stationary RMS of the four design quantities under a discrete dynamic controller.

    The counterpart of :func:`closed_loop_rms` for any discrete linear
    controller (the LQG, FPL... of the package through ``Controller.linearize()``).
    The road is the paper's first-order filtered noise (9),
    ``dz_r = -2 pi f0 z_r + sigma w``, carried as an extra state so that
    measurements holding the road height (the absolute body displacement of
    the FPL's position loop) stay stationary. The plant is discretised at the
    controller period (ZOH for the force, Van Loan for the noise), the loop
    closed with the simulator's timing (``y_k = C x_k + D u_{k-1}``) and the
    discrete Lyapunov equation solved.

    Conventions, shared with :func:`closed_loop_rms`: the tire load is taken
    without its white road-velocity feedthrough ``-c_t w``; likewise the
    sensors do not see the white part of the road velocity (only
    ``-2 pi f0 z_r``). Both are approximations for the dynamic-tire-load
    sensor of the impedance block.

    Parameters
    ----------
    sys : LinearSystem
        Linearised plant seen from the force command (the ideal-force car).
    controller : LinearSystem
        Discrete controller from ``sys``'s outputs to its force input, e.g.
        ``Controller.linearize()`` (linearised at its operating point).
    roughness : str or float
        ISO 8608 class or ``G_q(n0)`` (m^3).
    speed : float
        Vehicle speed (m/s).
    cutoff_frequency : float
        Lower cut-off ``f0`` of the road filter (Hz), the paper's 0.01 Hz.

    Returns
    -------
    dict
        ``{quantity: rms}`` for :data:`QUANTITIES`, SI units.
    """
    from .closed_loop import discrete_closed_loop
    from .kalman import van_loan

    ch = _channels(sys, road_velocity_psd(roughness, speed))
    f0 = _positive("cutoff_frequency", cutoff_frequency, "Hz")
    if not (isinstance(controller, LinearSystem) and controller.is_discrete):
        raise SynthesisError(
            "controller must be a discrete LinearSystem, e.g. Controller.linearize() (the "
            f"controller at its operating point); got {type(controller).__name__}; for a "
            "static gain use closed_loop_rms"
        )
    period = controller.period
    n = sys.n_states
    i_v, i_h = sys.disturbance_index("road_velocity"), sys.disturbance_index("road_height")
    e_v, f_h, f_v = sys.E[:, i_v], sys.F[:, i_h], sys.F[:, i_v]
    alpha = 2 * math.pi * f0
    # Augmented plant, state [x, z_r]: dz_r = -alpha z_r + sigma w. The sensors see the
    # road through z_r (f_h z_r + f_v (-alpha z_r)); the white part of dz_r is dropped.
    na = n + 1
    A = np.zeros((na, na))
    A[:n, :n], A[:n, n], A[n, n] = sys.A, -alpha * e_v, -alpha
    g = np.concatenate([e_v, [1.0]]) * (ch.noise @ e_v) / (e_v @ e_v)
    aug = LinearSystem(
        A=A, B=np.vstack([sys.B, [[0.0]]]), E=g[:, None],
        C=np.hstack([sys.C, (f_h - alpha * f_v)[:, None]]), D=sys.D,
        F=np.zeros((sys.C.shape[0], 1)),
        state_names=sys.state_names + ("road_height [m]",), input_names=sys.input_names,
        disturbance_names=("road_noise [-]",), output_names=sys.output_names,
    )
    closed = discrete_closed_loop(aug, controller)
    Phi = np.asarray(closed.A)
    if np.max(np.abs(np.linalg.eigvals(Phi))) >= 1.0:
        raise SynthesisError("the closed loop with this controller is unstable")
    _, Qd = van_loan(A, np.outer(g, g), period)
    Qz = np.zeros_like(Phi)
    Qz[:na, :na] = Qd
    # Forces (~1e4 N) sit beside displacements (~1e-3 m): balance by a diagonal
    # similarity T before solving, then map back (P = T Pb T^T).
    Phib, T = sla.matrix_balance(Phi, permute=False, separate=True)
    t = T[0]
    Pb = sla.solve_discrete_lyapunov(Phib, Qz / np.outer(t, t))
    P = Pb * np.outer(t, t)
    u_row = np.asarray(closed.C)[-1]  # the command u_k as a row of the closed-loop state
    nz = Phi.shape[0]
    out = {}
    for name in QUANTITIES:
        base = np.concatenate([ch.c[name], [-alpha * _road_velocity_row(sys, name)]])
        row = np.concatenate([base, np.zeros(nz - na)]) + ch.d[name][0] * u_row
        out[name] = float(math.sqrt(max(row @ P @ row, 0.0)))
    return out


def _road_velocity_row(sys: LinearSystem, name: str) -> float:
    """Road-velocity feedthrough of a quantity, except the tire load's (by convention)."""
    if name in ("dynamic_tire_load", "actuator_force"):
        return 0.0
    return float(sys.F[sys.output_index(name), sys.disturbance_index("road_velocity")])
