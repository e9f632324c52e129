"""The best any static state feedback can do on a random road: a convex certificate.

"How far is my design from the limit?" :func:`state_feedback_limit` answers it
for the stationary random road of :mod:`~suspension_ocp.synthesis.covariance`
(ISO 8608, waviness 2, white road velocity) by solving, over every static
state feedback ``u = -K x`` of the plant's force input::

    minimise   t
    subject to var_i(K) <= t * var_i(passive)    for each indicator i

(body acceleration, suspension deflection, dynamic tire load by default): the
smallest worst ratio of variance to passive. ``sqrt(t)`` is the smallest worst
RMS ratio: no static gain, LQR or otherwise, gets every indicator below
``sqrt(t)`` times its passive RMS, and the returned gain reaches it.

LMI
---
With ``Q`` a bound on the closed-loop state covariance and ``Y = K_lmi Q``
(``u = K_lmi x``, so ``K = -K_lmi``), the problem is the state-feedback H2
LMI, convex in ``(Q, Y, z, t)``::

    A Q + B Y + (A Q + B Y)^T + e e^T  <  0                 (P <= Q)
    [[z_i, c_i Q + d_i Y], [(c_i Q + d_i Y)^T, Q]]  >=  0   (var_i / p_i <= z_i)
    z_i <= t

with ``e`` the road-noise column and each output row ``(c_i, d_i)`` divided by
its passive RMS ``sqrt(p_i)``. The states are scaled by their passive
standard deviations and the force by ``m_s`` times the passive RMS body
acceleration (the passive strut's RMS force) first: in SI units deflections of
1e-3 m sit beside forces of 1e4 N and the SDP solver fails.

The multipliers ``w_i`` of the constraints ``z_i <= t`` sum to 1 (the
derivative of the Lagrangian in ``t``); by duality the limit gain is the LQR
gain of the cost ``sum_i w_i z_i^2 / p_i`` (cross term from the body
acceleration's force feedthrough included): they are the LQR weights, on the
passive-normalised variances, that lead to the limit. A weight of 0 marks an
indicator that is not binding.

Conventions
-----------
Those of :mod:`~suspension_ocp.synthesis.covariance`: gains are for ``u = -K x``;
the dynamic tire load is ``k_t (z_u - z_r) + c_t dz_u``, without the white
road-velocity feedthrough ``-c_t dz_r`` a tire damping ``c_t`` adds (it has
infinite variance under the white road and no gain changes it; see
:func:`~suspension_ocp.synthesis.covariance.channel_rms`). The road intensity
scales every variance alike, so ``K``, the ratios and the weights do not depend
on the road class or the speed; only the RMS values do.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..exceptions import SuspensionOCPError, SynthesisError
from ..models.linear import LinearSystem
from ..road import road_roughness
from ..validation import check_number
from .covariance import (
    QUANTITY_UNITS,
    channel_rms,
    quantity_channels,
    road_velocity_psd,
    stationary_covariance,
)

__all__ = ["LIMIT_INDICATORS", "StateFeedbackLimit", "state_feedback_limit"]

LIMIT_INDICATORS = ("body_accel", "suspension_deflection", "dynamic_tire_load")
"""Indicators :func:`state_feedback_limit` can hold against passive (the default: all three)."""

_SDP_EPS = 1e-8  # strictness margin of the Lyapunov LMI, in scaled (order-one) units
# The LMI value and the independent Lyapunov evaluation of its gain must agree to this
# (relative, on the worst variance ratio) for the result to be trusted.
_AGREEMENT_RTOL = 1e-3
_DEFAULT_SOLVER = "CLARABEL"
# Clarabel's default gaps (1e-8) leave the gain 1e-3 off the optimum along the flat
# directions of the minimax (the truck's non-binding tire load): at 1e-10 the gain is the
# dual weights' LQR gain to 6e-5 (tests), 1e-11 ends "inaccurate".
_SOLVER_OPTIONS = {
    "CLARABEL": {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10,
                 "tol_ktratio": 1e-10},
}


@dataclasses.dataclass(frozen=True)
class StateFeedbackLimit:
    """Result of :func:`state_feedback_limit`.

    Attributes
    ----------
    worst_ratio : float
        The limit: the largest RMS ratio to passive (-) of the limit gain over
        the indicators, from an independent Lyapunov evaluation. No static
        state feedback has all indicators below it.
    ratios : mapping of str to float
        RMS ratio to passive (-) of each indicator under ``K``.
    K : ndarray
        The limit gain, shape (1, n_states), for ``u = -K x`` (N per state unit).
    weights : mapping of str to float
        Dual multipliers (-), summing to 1: the weights ``w_i`` of the LQR cost
        ``sum_i w_i z_i^2 / p_i`` (``p_i`` the passive variance) whose gain is
        ``K``. 0: the indicator does not bind.
    rms, passive_rms : mapping of str to float
        RMS of each indicator under ``K`` and under ``K = 0`` (SI units:
        m/s^2, m, N).
    force_rms : float
        RMS actuator force of ``K`` (N).
    lmi_ratio : float
        ``sqrt(t)`` of the LMI optimum (-); equals ``worst_ratio`` to the solver's
        accuracy (checked to 0.1 % on the variance).
    roughness_gq, speed : float
        ``G_q(n0)`` (m^3) and speed (m/s) of the road of the RMS values.
    status, solver : str
        cvxpy status and solver name.
    solve_time : float
        Wall time of the SDP solve (s).
    """

    worst_ratio: float
    ratios: Mapping[str, float]
    K: np.ndarray
    weights: Mapping[str, float]
    rms: Mapping[str, float]
    passive_rms: Mapping[str, float]
    force_rms: float
    lmi_ratio: float
    roughness_gq: float
    speed: float
    status: str
    solver: str
    solve_time: float

    def summary(self) -> str:
        """Human-readable table: each indicator's passive and limit RMS, ratio and weight."""
        lines = [
            f"state-feedback limit (u = -K x) on G_q(n0) = {self.roughness_gq:.3g} m^3, "
            f"v = {self.speed:g} m/s: worst RMS ratio to passive {self.worst_ratio:.4f}",
            f"{'indicator':<24}{'passive':>12}{'limit':>12}{'ratio':>9}{'weight':>9}  unit",
        ]
        for name, ratio in self.ratios.items():
            lines.append(
                f"{name:<24}{self.passive_rms[name]:>12.4g}{self.rms[name]:>12.4g}"
                f"{ratio:>9.4f}{self.weights[name]:>9.3f}  {QUANTITY_UNITS[name]}"
            )
        lines.append(f"RMS actuator force {self.force_rms:.4g} N; solver {self.solver} "
                     f"({self.status}, {self.solve_time * 1e3:.0f} ms)")
        lines.append("K = [" + ", ".join(f"{k:.6g}" for k in self.K.ravel()) + "]")
        return "\n".join(lines)


def _indicators(indicators: Any) -> tuple[str, ...]:
    valid = ", ".join(LIMIT_INDICATORS)
    if isinstance(indicators, (str, bytes)):
        raise SuspensionOCPError(
            f"indicators must be a sequence of names from {valid}; got the string "
            f"{indicators!r}: write ({indicators!r},)"
        )
    try:
        names = tuple(indicators)
    except TypeError:
        raise SuspensionOCPError(
            f"indicators must be a sequence of names from {valid}; got "
            f"{type(indicators).__name__}"
        ) from None
    if not names:
        raise SuspensionOCPError(f"indicators must name at least one of {valid}; got none")
    for name in names:
        if name not in LIMIT_INDICATORS:
            raise SuspensionOCPError(
                f"indicators: unknown indicator {name!r}; expected names from {valid}"
            )
    if len(set(names)) != len(names):
        raise SuspensionOCPError(f"indicators must not repeat a name; got {names!r}")
    return names


def _other(solver: str) -> str:
    """The solver to try when ``solver`` fails."""
    return "SCS" if solver != "SCS" else _DEFAULT_SOLVER


def _solver(solver: Any) -> str:
    import cvxpy as cp

    if solver is None:
        return _DEFAULT_SOLVER
    installed = cp.installed_solvers()
    if not isinstance(solver, str) or solver.upper() not in installed:
        raise SuspensionOCPError(
            f"solver must be None ({_DEFAULT_SOLVER}) or an installed cvxpy SDP solver "
            f"(CLARABEL, SCS); got {solver!r}; installed: {', '.join(installed)}"
        )
    return solver.upper()


def _check_attained(sys: LinearSystem, ch: Any, names: tuple[str, ...]) -> None:
    """Refuse indicator sets whose limit no gain attains (the infimum needs unbounded gains).

    The dual LQR weighs the force by ``R = sum_i w_i d_i^2 / p_i``: with no
    indicator seeing the force (``d_i = 0``: deflection, tire load) the force is
    free and the infimum is approached only by ever larger gains. One indicator
    with a feedthrough is made zero by the cancelling gain ``K = c / d``; the
    limit is attained only if the zeros of ``(A, B, c, d)`` (the eigenvalues of
    ``A - B c / d``) are off the imaginary axis. On the quarter car the body
    acceleration alone has zeros at 0 (the body velocity) and, without tire
    damping, at the wheel-hop invariant point ``sqrt(k_t / m_u)``.
    """
    other = ", ".join(k for k in LIMIT_INDICATORS if k not in names) or "another indicator"
    if all(not np.any(ch.d[k]) for k in names):
        raise SynthesisError(
            f"indicators {names!r}: none of them sees the force (no feedthrough), so nothing "
            "weighs it and the limit is approached only by gains without bound (for the "
            "deflection, a rigid suspension); include body_accel"
        )
    if len(names) == 1:
        name = names[0]
        zeros = np.linalg.eigvals(sys.A - np.outer(sys.B[:, 0], ch.c[name]) / ch.d[name][0])
        scale = max(float(np.abs(np.linalg.eigvals(sys.A)).max()), 1.0)
        axis = zeros[np.abs(zeros.real) <= 1e-9 * scale]
        if axis.size:
            where = " and ".join(sorted({f"{abs(z.imag):.4g}" for z in axis}, key=float))
            raise SynthesisError(
                f"indicators {names!r}: the force cancels {name} exactly (K = c / d) but "
                f"leaves modes at {where} rad/s undamped (zeros of the channel on the "
                "imaginary axis), so its limit 0 is approached only by gains whose closed loop "
                f"tends to marginal stability; add {other}"
            )


def state_feedback_limit(
    sys: LinearSystem,
    *,
    roughness: str | float = "C",
    speed: float = 10.0,
    indicators: Sequence[str] = LIMIT_INDICATORS,
    solver: str | None = None,
) -> StateFeedbackLimit:
    """The smallest worst RMS ratio to passive any static state feedback reaches (LMI).

    Minimises, over every gain ``u = -K x``, the largest of the stationary RMS
    ratios ``rms_i(K) / rms_i(0)`` of ``indicators`` on an ISO 8608 random road
    (see the module docstring for the LMI and the conventions). The result is a
    certificate for a designer: a static gain (an LQR, an H2 design...) whose
    worst ratio is ``r`` is ``r / worst_ratio`` from the best possible on this
    road, and no gain beats ``worst_ratio`` on every indicator at once. The gain
    and the ratios do not depend on ``roughness`` and ``speed`` (the road
    intensity scales every variance alike); the RMS values do.

    Parameters
    ----------
    sys : LinearSystem
        Linearised quarter car with one force input (``quarter_car(v).linearize()``),
        open-loop stable, with outputs ``body_accel``, ``suspension_deflection``,
        ``dynamic_tire_load`` and a ``road_velocity`` disturbance.
    roughness : str or float
        ISO 8608 class ``"A"``..``"H"`` or ``G_q(n0)`` (m^3) of the road of the
        RMS values.
    speed : float
        Vehicle speed (m/s), ``> 0``.
    indicators : sequence of str
        Indicators held against passive, from :data:`LIMIT_INDICATORS`; one
        name gives the H2-optimal gain of that output alone.
    solver : str or None
        cvxpy SDP solver (``"CLARABEL"`` or ``"SCS"``); None: Clarabel.

    Returns
    -------
    StateFeedbackLimit

    Raises
    ------
    SuspensionOCPError
        For an unknown or repeated indicator (the message lists the valid
        ones), a bad road, speed or solver.
    SynthesisError
        If the passive plant is unstable or an indicator does not move on the
        road (no ratio to passive), if the solver fails or reports the problem
        infeasible, or if its gain does not reproduce the LMI value in an
        independent Lyapunov evaluation.
    """
    import cvxpy as cp

    names = _indicators(indicators)
    solver_name = _solver(solver)
    speed = check_number("speed", speed, "m/s", error=SuspensionOCPError)
    gq = (road_roughness(roughness) if isinstance(roughness, str)
          else check_number("roughness", roughness, "m^3 (G_q(n0))", error=SuspensionOCPError))
    ch = quantity_channels(sys, road_velocity_psd(gq, speed))
    n = sys.n_states
    zero = np.zeros((1, n))
    if not np.all(np.linalg.eigvals(sys.A).real < 0):
        raise SynthesisError(
            "the passive plant (K = 0) is not stable, so no RMS ratio to passive exists; "
            "state_feedback_limit needs an open-loop stable suspension"
        )
    P0 = stationary_covariance(sys.A, ch.noise)
    passive = channel_rms(ch, P0, zero)
    flat = [k for k in (*names, "body_accel") if not (math.isfinite(passive[k])
                                                     and passive[k] > 0)]
    if flat:
        raise SynthesisError(
            f"the passive stationary RMS of {flat[0]} is {passive[flat[0]]!r}, so no ratio to "
            "passive exists; check the vehicle parameters and the road"
        )
    d_accel = float(np.abs(ch.d["body_accel"]).max())
    if d_accel == 0.0:
        raise SynthesisError(
            "the force does not act on body_accel (zero feedthrough), so the force cannot be "
            "scaled by the passive strut's; sys must be the quarter car seen from its force"
        )
    _check_attained(sys, ch, names)

    # Order-one units: x = T x~, u = s_u u~, each output over its passive RMS.
    t_x = np.sqrt(np.diag(P0))
    t_x = np.where(t_x > 1e-12 * t_x.max(), t_x, t_x.max())
    s_u = passive["body_accel"] / d_accel  # m_s times the passive RMS acceleration (N)
    A_s = sys.A * t_x[None, :] / t_x[:, None]
    B_s = sys.B * s_u / t_x[:, None]
    e_s = ch.noise / t_x

    Q = cp.Variable((n, n), symmetric=True, name="Q")
    Y = cp.Variable((1, n), name="Y")
    t = cp.Variable(name="t")
    AQBY = A_s @ Q + B_s @ Y
    lyap = AQBY + AQBY.T + np.outer(e_s, e_s)
    cons = [Q >> _SDP_EPS * np.eye(n), 0.5 * (lyap + lyap.T) << -_SDP_EPS * np.eye(n)]
    caps = {}
    for name in names:
        c_s = ch.c[name] * t_x / passive[name]
        d_s = ch.d[name] * s_u / passive[name]
        z = cp.Variable(name=f"z_{name}")
        row = c_s[None, :] @ Q + d_s[None, :] @ Y
        M = cp.bmat([[cp.reshape(z, (1, 1), order="F"), row], [row.T, Q]])
        cons.append(0.5 * (M + M.T) >> 0)
        caps[name] = z <= t
        cons.append(caps[name])
    problem = cp.Problem(cp.Minimize(t), cons)
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            # an inaccurate status is judged below by the independent evaluation
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            problem.solve(solver=solver_name, **_SOLVER_OPTIONS.get(solver_name, {}))
    except cp.error.SolverError as exc:
        raise SynthesisError(
            f"the state-feedback limit LMI failed in solver {solver_name} ({exc}); "
            f"try solver={_other(solver_name)!r} or check the plant's scaling"
        ) from None
    elapsed = time.perf_counter() - t0
    status = problem.status
    if status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or Q.value is None:
        raise SynthesisError(
            f"the state-feedback limit LMI returned status {status!r} with solver "
            f"{solver_name}; the plant may not be stabilisable from its force input; try "
            f"solver={_other(solver_name)!r}"
        )
    K_s = np.linalg.solve(Q.value.T, Y.value.T).T  # Y Q^-1 (Q symmetric): u~ = K_s x~
    K = -s_u * K_s / t_x[None, :]
    if not np.all(np.linalg.eigvals(sys.A - sys.B @ K).real < 0):
        raise SynthesisError(
            f"the state-feedback limit LMI (solver {solver_name}, status {status!r}) gave a "
            "gain that does not stabilise the plant; the solve cannot be trusted; try "
            f"solver={_other(solver_name)!r}"
        )
    rms_all = channel_rms(ch, stationary_covariance(sys.A - sys.B @ K, ch.noise), K)
    ratios = {k: rms_all[k] / passive[k] for k in names}
    worst = max(ratios.values())
    t_lmi = max(float(t.value), 0.0)
    if abs(worst**2 - t_lmi) > _AGREEMENT_RTOL * max(t_lmi, worst**2):
        raise SynthesisError(
            f"the state-feedback limit LMI (solver {solver_name}, status {status!r}) gives a "
            f"worst variance ratio {t_lmi:.6g}, its gain {worst**2:.6g} in an independent "
            "Lyapunov evaluation; the solve cannot be trusted; try "
            f"solver={_other(solver_name)!r}"
        )
    duals = np.array([max(float(caps[k].dual_value), 0.0) for k in names])
    if not duals.sum() > 0:
        raise SynthesisError(
            f"the state-feedback limit LMI (solver {solver_name}) returned no multipliers; "
            "the weights cannot be given"
        )
    duals = duals / duals.sum()
    K.setflags(write=False)
    return StateFeedbackLimit(
        worst_ratio=float(worst),
        ratios=ratios,
        K=K,
        weights=dict(zip(names, duals.tolist())),
        rms={k: rms_all[k] for k in names},
        passive_rms={k: passive[k] for k in names},
        force_rms=rms_all["actuator_force"],
        lmi_ratio=math.sqrt(t_lmi),
        roughness_gq=float(gq),
        speed=speed,
        status=str(status),
        solver=solver_name,
        solve_time=elapsed,
    )
