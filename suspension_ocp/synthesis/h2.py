"""H2 state feedback by LMI and the comfort / grip Pareto front, under RMS bounds.

Everything here works on the linearised plant (a :class:`LinearSystem`) driven
by an ISO 8608 random road, with the white-noise road and the RMS conventions
of :mod:`~suspension_ocp.synthesis.covariance`:

* :class:`RMSBounds`: upper bounds on the RMS suspension deflection, dynamic
  tire load and actuator force; :meth:`RMSBounds.paper` gives the paper's
  (3 sigma within the travel, the static wheel load and the force authority);
* :func:`h2_state_feedback`: the mixed H2 state-feedback LMI: minimise the RMS
  body acceleration subject to the bounds;
* :func:`pareto_front`: the same LMI built once with ``cvxpy.Parameter`` bounds
  and re-solved over a grid of tire-load (and deflection) bounds.

Achieved RMS values are re-evaluated independently by a Lyapunov equation
(:func:`~suspension_ocp.synthesis.covariance.closed_loop_rms`).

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
import time
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import InfeasibleDesignError, SuspensionOCPError, SynthesisError
from ..models.linear import LinearSystem
from ..params import DEFAULT_FORCE_AUTHORITY, VehicleParams
from ..progress import Progress
from ..road import road_roughness
from ..validation import check_number
from .covariance import (
    QUANTITIES,
    QUANTITY_UNITS,
    QuantityChannels,
    channel_rms,
    quantity_channels,
    road_velocity_psd,
    stationary_covariance,
)
from .lqr import lqr

__all__ = [
    "resolve_bounds",
    "design_setup",
    "RMSBounds",
    "H2Design",
    "h2_state_feedback",
    "ParetoFront",
    "pareto_front",
]

_BOUNDED = ("suspension_deflection", "dynamic_tire_load", "actuator_force")
_ACTIVE_RTOL = 1e-3  # a bound counts as active when met within 0.1 %
_SDP_EPS = 1e-7  # strictness margin of the LMIs, in scaled (order-one) units

_positive = functools.partial(check_number, error=SuspensionOCPError)


# ------------------------------------------------------------------------- bounds


@dataclasses.dataclass(frozen=True, kw_only=True)
class RMSBounds:
    """Upper bounds on the stationary RMS values of a design, in SI units.

    Each field is a number ``> 0`` or ``math.inf`` (no bound). The quantities
    are those of :data:`~suspension_ocp.synthesis.covariance.QUANTITIES`, with
    its conventions (the tire load without its white road-velocity
    feedthrough). Variants come from :func:`dataclasses.replace`, which
    re-runs the checks; :meth:`paper` gives the paper's bounds.

    Parameters
    ----------
    suspension_deflection : float
        Bound on the RMS suspension deflection ``z_s - z_u`` (m).
    dynamic_tire_load : float
        Bound on the RMS dynamic tire load (N).
    actuator_force : float
        Bound on the RMS actuator force increment about the static load (N).

    Raises
    ------
    SuspensionOCPError
        If a field is not a number, is NaN or is ``<= 0``; the message names it.
    """

    suspension_deflection: float
    """Bound on the RMS suspension deflection ``z_s - z_u`` (m); ``inf``: none."""
    dynamic_tire_load: float
    """Bound on the RMS dynamic tire load (N); ``inf``: none."""
    actuator_force: float
    """Bound on the RMS actuator force (N); ``inf``: none."""

    def __post_init__(self) -> None:
        for name in _BOUNDED:
            object.__setattr__(self, name, _bound_value(name, getattr(self, name)))

    @classmethod
    def paper(
        cls,
        vehicle: VehicleParams | None = None,
        *,
        force_authority: float = DEFAULT_FORCE_AUTHORITY,
        n_sigma: float = 3.0,
        suspension_deflection: float | None = None,
        dynamic_tire_load: float | None = None,
        actuator_force: float | None = None,
    ) -> RMSBounds:
        """The paper's constraints (section 3.2 and 4) as ``n_sigma`` RMS bounds.

        * travel: ``n_sigma`` standard deviations within the travel limit
          (``vehicle.travel_limit``, +/-110 mm);
        * wheel grounding: ``n_sigma`` standard deviations of the dynamic tire
          load below the static wheel load ``(m_s + m_u) g``;
        * force: ``n_sigma`` standard deviations within ``force_authority``.

        Parameters
        ----------
        vehicle : VehicleParams, optional
            Source of the travel limit and the static wheel load (default:
            :meth:`VehicleParams.paper`).
        force_authority : float
            Incremental actuator force either way (N); default
            :data:`~suspension_ocp.params.DEFAULT_FORCE_AUTHORITY` (86 kN).
        n_sigma : float
            Number of standard deviations the limits must cover (``> 0``).
        suspension_deflection, dynamic_tire_load, actuator_force : float or None
            A bound to use instead of the paper's (m, N, N); ``math.inf``
            removes it; ``None`` keeps the paper's.

        Returns
        -------
        RMSBounds
        """
        v = VehicleParams.paper() if vehicle is None else vehicle
        if not isinstance(v, VehicleParams):
            raise SuspensionOCPError(
                f"vehicle must be a VehicleParams (or None: the paper's); got {type(v).__name__}"
            )
        n = _positive("n_sigma", n_sigma, "(standard deviations)")
        fa = _positive("force_authority", force_authority, "N")
        given = {"suspension_deflection": suspension_deflection,
                 "dynamic_tire_load": dynamic_tire_load, "actuator_force": actuator_force}
        paper = {"suspension_deflection": v.travel_limit / n,
                 "dynamic_tire_load": v.static_wheel_load / n, "actuator_force": fa / n}
        return cls(**{k: paper[k] if given[k] is None else given[k] for k in _BOUNDED})

    def as_dict(self) -> dict[str, float]:
        """``{quantity: bound}``, keyed like the ``rms`` mappings of the results."""
        return {name: getattr(self, name) for name in _BOUNDED}

    def finite(self) -> tuple[str, ...]:
        """Names of the quantities that are bounded (finite bound), in field order."""
        return tuple(n for n in _BOUNDED if math.isfinite(getattr(self, n)))


def _bound_value(name: str, value: Any, *, label: str | None = None) -> float:
    """A bound > 0 in its unit, ``math.inf`` allowed (no bound); else a typed error."""
    unit, label = QUANTITY_UNITS[name], label or name
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise SuspensionOCPError(
            f"{label} must be a number > 0 {unit} (math.inf: no bound); got {value!r}; "
            "RMSBounds.paper() fills in the paper's bounds"
        )
    value = float(value)
    if not value > 0:  # NaN fails too
        raise SuspensionOCPError(
            f"{label} must be > 0 {unit} (math.inf: no bound); got {value!r}"
        )
    return value


def resolve_bounds(bounds: RMSBounds | None) -> RMSBounds:
    """``bounds`` itself, checked, or the paper's :meth:`RMSBounds.paper` for ``None``.

    Parameters
    ----------
    bounds : RMSBounds or None
        RMS bounds, or None for the paper's 3-sigma bounds on Table 4's vehicle.

    Returns
    -------
    RMSBounds
    """
    if bounds is None:
        return RMSBounds.paper()
    if not isinstance(bounds, RMSBounds):
        raise SuspensionOCPError(
            f"bounds must be an RMSBounds (or None: RMSBounds.paper()); got "
            f"{type(bounds).__name__}"
        )
    return bounds


def _roughness(roughness: str | float) -> float:
    """G_q(n0) (m^3) of an ISO 8608 class letter, or a value given in m^3."""
    if isinstance(roughness, str):
        return road_roughness(roughness)
    return _positive("roughness", roughness, "m^3 (G_q(n0))")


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


def _scale(sys: LinearSystem, ch: QuantityChannels) -> _Scaled:
    """Scale states by their passive RMS and the force by the plant's own force level.

    The raw problem mixes deflections of 1e-3 m with forces of 1e4 N; in these
    units the SDP is badly conditioned (Clarabel stalls or reports inaccurate
    solutions). With every state, the input and every output of order one, the
    LMI variables are of order one too.
    """
    A, B = sys.A, sys.B
    if np.max(np.linalg.eigvals(A).real) < 0:
        P0 = stationary_covariance(A, ch.noise)
    else:  # open-loop unstable plant: scale by an LQR closed loop instead
        K0 = lqr(sys, Q=np.eye(sys.n_states), R=np.eye(1)).K
        P0 = stationary_covariance(A - B @ K0, ch.noise)
    t = np.sqrt(np.maximum(np.diag(P0), 1e-30))
    t = np.where(t > 1e-12 * t.max(), t, t.max())
    T = np.diag(t)
    # force with the same effect as the plant's own dynamics: pinv(B) A x
    f_eq = (np.linalg.pinv(B) @ A)[0]
    s_u = math.sqrt(max(float(f_eq @ P0 @ f_eq), 0.0))
    s_u = s_u if s_u > 0 else 1.0
    Ti = np.diag(1.0 / t)
    passive = channel_rms(ch, P0, np.zeros((1, sys.n_states)))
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


def design_setup(
    sys: LinearSystem, roughness: str | float, speed: float, bounds: RMSBounds | None
) -> tuple[float, QuantityChannels, RMSBounds, Any]:
    """Road PSD, output channels, RMS bounds and the scaled plant of a design.

    Parameters
    ----------
    sys : LinearSystem
        Linearised plant with one force input.
    roughness : str or float
        ISO 8608 class or ``G_q(n0)`` (m^3).
    speed : float
        Vehicle speed (m/s).
    bounds : RMSBounds or None
        RMS bounds (None: the paper's).

    Returns
    -------
    s0 : float
        One-sided road-velocity PSD (m^2/s^2 per Hz).
    channels : QuantityChannels
    bounds : RMSBounds
    scaled
        The plant in order-one units; ``scaled.s_u`` is its force scale (N).
    """
    s0 = road_velocity_psd(roughness, speed)
    ch = quantity_channels(sys, s0)
    return s0, ch, resolve_bounds(bounds), _scale(sys, ch)


# ---------------------------------------------------------------------------- LMI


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
        Achieved RMS of :data:`~suspension_ocp.synthesis.covariance.QUANTITIES`
        from an independent Lyapunov evaluation of the closed loop (SI units).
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
    bounds: RMSBounds | None = None,
    solver: str = "CLARABEL",
) -> H2Design:
    """Minimum-RMS body acceleration state feedback under RMS bounds (H2 LMI).

    Solves, over all static state feedbacks ``u = -K x``::

        minimise   RMS body acceleration
        subject to RMS suspension deflection <= bounds.suspension_deflection
                   RMS dynamic tire load     <= bounds.dynamic_tire_load
                   RMS actuator force        <= bounds.actuator_force

    on the white-noise road of :mod:`~suspension_ocp.synthesis.covariance`, as the standard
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
    bounds : RMSBounds, optional
        RMS bounds (``math.inf`` fields are not constrained); default
        :meth:`RMSBounds.paper` for the paper's vehicle. For another vehicle
        pass ``RMSBounds.paper(vehicle)``.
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
        the :class:`RMSBounds` field.
    """
    s0, ch, rms_bounds, scaled = design_setup(sys, roughness, speed, bounds)
    limits = rms_bounds.as_dict()
    finite = rms_bounds.finite()
    t0 = time.perf_counter()
    prob = _H2Problem.build(scaled, "body_accel", finite)
    status, K, obj = prob.solve(limits, solver)
    elapsed = time.perf_counter() - t0
    if K is None:
        _raise_infeasible(scaled, limits, finite, status, solver)
    P = stationary_covariance(sys.A - sys.B @ K, ch.noise)
    rms = channel_rms(ch, P, K)
    if status != "optimal" and any(rms[n] > 1.01 * limits[n] for n in finite):
        # an inaccurate solve whose gain misses a bound by more than 1 %: treat
        # the problem as infeasible and find the binding bound
        _raise_infeasible(scaled, limits, finite, "infeasible_inaccurate", solver)
    active = tuple(n for n in finite if rms[n] >= (1.0 - _ACTIVE_RTOL) * limits[n])
    K.setflags(write=False)
    return H2Design(
        K=K,
        objective_rms=obj,
        rms=rms,
        passive_rms=dict(scaled.passive),
        bounds=limits,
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
        arg = f"bounds.{name}"
        smallest[name] = best
        given = ", ".join(f"bounds.{o} = {bounds[o]:.4g}" for o in others) or "no other bound"
        parts.append(
            f"{arg} = {bounds[name]:.4g} {QUANTITY_UNITS[name]} cannot be met with {given}: "
            f"the smallest achievable RMS {name} is {best:.6g} {QUANTITY_UNITS[name]}; "
            f"raise {arg} to at least that"
        )
    if not parts:
        msg = (
            "the RMS bounds " + ", ".join(f"bounds.{n} = {bounds[n]:.4g}" for n in finite)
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
        """Write one row per point (SI units in the header); returns the path.

        Parameters
        ----------
        path : str or Path
            The CSV file to write (overwritten).
        """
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
    deflection_bounds: float | Sequence[float] | None = None,
    bounds: RMSBounds | None = None,
    solver: str = "CLARABEL",
    progress: bool = True,
) -> ParetoFront:
    """Comfort / grip Pareto front: minimum RMS body acceleration per tire-load bound.

    The LMI of :func:`h2_state_feedback` is built once with the bounds as
    ``cvxpy.Parameter`` values (DPP-compliant, so cvxpy reuses the compiled
    problem) and re-solved for every point of ``tire_load_bounds`` x
    ``deflection_bounds``. Infeasible points are kept with NaN values.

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
    deflection_bounds : float, sequence of float or None
        RMS deflection bound(s) (m, each ``> 0`` or ``math.inf``); a sequence
        makes a grid with the tire-load bounds. ``None``: the one of ``bounds``.
    bounds : RMSBounds, optional
        Source of the force bound (and of the deflection bound when
        ``deflection_bounds`` is None); its tire-load bound is not used, the
        front sweeps it. Default :meth:`RMSBounds.paper`.
    solver : str
        As in :func:`h2_state_feedback`.
    progress : bool
        Show the progress on stderr (:class:`~suspension_ocp.progress.Progress`:
        a bar on a terminal, one line per point otherwise).

    Returns
    -------
    ParetoFront
    """
    t0 = time.perf_counter()
    s0 = road_velocity_psd(roughness, speed)
    ch = quantity_channels(sys, s0)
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
    rms_bounds = resolve_bounds(bounds)
    if deflection_bounds is None:
        defl = [rms_bounds.suspension_deflection]
    else:
        given = np.atleast_1d(np.asarray(deflection_bounds, dtype=object)).ravel()
        if given.size == 0:
            raise SuspensionOCPError("deflection_bounds must not be an empty sequence")
        defl = [_bound_value("suspension_deflection", d, label=f"deflection_bounds[{i}]")
                for i, d in enumerate(given)]
    force = rms_bounds.actuator_force
    scaled = _scale(sys, ch)
    problems: dict[tuple[str, ...], _H2Problem] = {}

    def problem(d: float) -> _H2Problem:
        """The parametrised LMI for deflection bound ``d`` (unconstrained when inf)."""
        constrained = ("dynamic_tire_load",) + tuple(
            n for n, b in (("suspension_deflection", d), ("actuator_force", force))
            if math.isfinite(b)
        )
        if constrained not in problems:
            problems[constrained] = _H2Problem.build(scaled, "body_accel", constrained)
        return problems[constrained]

    if n_auto:
        grid = []
        for d in defl:
            lo, hi = _tire_load_range(sys, scaled, ch, problem(d), d, force, solver)
            grid += [(t, d) for t in np.linspace(lo, hi, n_auto)]
    else:
        grid = [(t, d) for d in defl for t in tl]
    n = len(grid)
    out = {name: np.full(n, np.nan) for name in QUANTITIES}
    gains = np.full((n, sys.n_states), np.nan)
    status = []
    bar = Progress("pareto", n, enabled=progress)
    for i, (t, d) in enumerate(grid):
        st, K, _ = problem(d).solve(
            {"dynamic_tire_load": t, "suspension_deflection": d, "actuator_force": force}, solver
        )
        status.append(str(st))
        if K is not None:
            rms = channel_rms(ch, stationary_covariance(sys.A - sys.B @ K, ch.noise), K)
            for name in QUANTITIES:
                out[name][i] = rms[name]
            gains[i] = K.ravel()
        bar.advance(f"tire load <= {t:.4g} N, deflection <= {d:.4g} m: "
                    + (f"accel {out['body_accel'][i]:.4g} m/s^2" if K is not None else str(st)))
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
    sys: LinearSystem, scaled: _Scaled, ch: QuantityChannels, prob: _H2Problem, defl: float,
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
    hi = channel_rms(ch, stationary_covariance(sys.A - sys.B @ K, ch.noise), K)["dynamic_tire_load"]
    lo *= 1.0 + 1e-3  # just inside the feasible side of the minimum
    return lo, max(hi, lo * 1.01)


