"""Stationary RMS of a sampled loop as a CasADi function of a controller's free parameters.

A controller family is a CasADi Function ``theta -> (A_c, B_c, C_c, D_c)``:
the discrete linear controller (period ``T``) reading every plant output,
``xc' = A_c xc + B_c y``, ``u = C_c xc + D_c y``, for parameters ``theta``
(e.g. the FPL's impedance and position gains,
:func:`~suspension_ocp.control.fpl_linear.fpl_linear_family`). Around a
continuous plant (a :class:`~suspension_ocp.models.linear.LinearSystem`) this
module builds, symbolically in ``theta``:

* the loop on the road (9) as a shaping filter (:func:`road_shaped_plant`,
  the model of :func:`~suspension_ocp.synthesis.covariance.controller_rms`):
  ``dz_r = -2 pi f0 z_r + sigma w`` with ``w`` unit white noise, one more
  plant state;
* the closed loop with the simulator's timing (that of
  :func:`~suspension_ocp.synthesis.closed_loop.discrete_closed_loop`: the
  measurement is taken under the previous command when an output has input
  feedthrough);
* its stationary covariance from the discrete Lyapunov equation
  ``P = A_cl P A_cl^T + Q_d`` (``Q_d`` the road noise over one period, Van
  Loan), solved as the linear system ``(I - A_cl (x) A_cl) vec P = vec Q_d``,
  so that CasADi differentiates it exactly; the RMS of the four design
  quantities (:data:`~suspension_ocp.synthesis.covariance.QUANTITIES`, the
  conventions of ``controller_rms``);
* the return difference ``1 + L(e^{j w T})`` at the plant input (``L`` as
  :func:`~suspension_ocp.synthesis.closed_loop.loop_transfer` defines it) on a
  frequency grid, in real arithmetic: ``|S| = 1 / |1 + L| <= M_s`` is the
  smooth constraint ``|1 + L|^2 M_s^2 >= 1``. A sensitivity peak ``M_s``
  guarantees the disk margins ``GM >= 20 log10(M_s / (M_s - 1))`` dB and
  ``PM >= 2 asin(1 / (2 M_s))`` (``M_s = 2``: 6.02 dB and 29.0 deg).

:func:`tune_parameters` minimises one RMS quantity under RMS bounds and the
sensitivity bound with IPOPT (``casadi.nlpsol``), over ``x = log(theta /
theta_0)`` (positive parameters of very different scales).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np
import scipy.linalg as sla

from ..exceptions import SuspensionOCPError, SynthesisError
from ..models.linear import LinearSystem
from ..validation import check_number
from .closed_loop import sampled_plant
from .covariance import QUANTITIES, quantity_channels, road_velocity_psd
from .kalman import van_loan

__all__ = [
    "ShapedPlant",
    "road_shaped_plant",
    "ParametricLoop",
    "parametric_loop",
    "discrete_lyapunov",
    "disk_margins_of_peak",
    "sensitivity_peak_for",
    "ParameterTuning",
    "tune_parameters",
]


@dataclasses.dataclass(frozen=True)
class ShapedPlant:
    """A plant with the road (9) as its last state, and the rows of the design quantities.

    Attributes
    ----------
    plant : LinearSystem
        Continuous; states the plant's and ``road_height [m]``; one disturbance,
        the unit white noise ``road_noise [-]`` driving the road filter.
    rows : mapping of str to (ndarray, float)
        ``(c, d)`` of each quantity of
        :data:`~suspension_ocp.synthesis.covariance.QUANTITIES`:
        ``z = c x + d u`` on the shaped plant's state.
    noise : ndarray
        The noise column (``plant.E[:, 0]``), unit-intensity white noise.
    cutoff_frequency : float
        ``f0`` of the road filter (Hz).
    """

    plant: LinearSystem
    rows: Mapping[str, tuple[np.ndarray, float]]
    noise: np.ndarray
    cutoff_frequency: float


def road_shaped_plant(
    sys: LinearSystem,
    *,
    roughness: str | float,
    speed: float,
    cutoff_frequency: float = 0.01,
) -> ShapedPlant:
    """The plant on the road (9), ``dz_r = -2 pi f0 z_r + sigma w``, as one state more.

    The model of :func:`~suspension_ocp.synthesis.covariance.controller_rms`:
    the sensors see the road through ``z_r`` and its filtered velocity
    ``-2 pi f0 z_r`` (the white part of ``dz_r`` is dropped, as is the tire
    load's white feedthrough ``-c_t w``).

    Parameters
    ----------
    sys : LinearSystem
        Continuous plant with one force input, the outputs ``body_accel``,
        ``suspension_deflection``, ``dynamic_tire_load`` and the disturbances
        ``road_height`` and ``road_velocity`` (``quarter_car(v).linearize()``,
        or :func:`~suspension_ocp.synthesis.loop_plants.with_actuator_lag` of it).
    roughness : str or float
        ISO 8608 class or ``G_q(n0)`` (m^3).
    speed : float
        Vehicle speed (m/s).
    cutoff_frequency : float
        ``f0`` (Hz), the paper's 0.01 Hz.

    Returns
    -------
    ShapedPlant
    """
    if not isinstance(sys, LinearSystem) or sys.is_discrete:
        raise SuspensionOCPError(
            f"sys must be a continuous LinearSystem (plant.linearize()); got {sys!r:.60}"
        )
    ch = quantity_channels(sys, road_velocity_psd(roughness, speed))
    f0 = check_number("cutoff_frequency", cutoff_frequency, "Hz", error=SuspensionOCPError)
    n = sys.n_states
    i_v, i_h = sys.disturbance_index("road_velocity"), sys.disturbance_index("road_height")
    e_v, f_h, f_v = sys.E[:, i_v], sys.F[:, i_h], sys.F[:, i_v]
    alpha = 2 * math.pi * f0
    A = np.zeros((n + 1, n + 1))
    A[:n, :n], A[:n, n], A[n, n] = sys.A, -alpha * e_v, -alpha
    # sigma w enters dz_r, so the plant as the road velocity does and the road state
    g = np.concatenate([e_v, [1.0]]) * (ch.noise @ e_v) / (e_v @ e_v)
    plant = LinearSystem(
        A=A, B=np.vstack([sys.B, [[0.0]]]), E=g[:, None],
        C=np.hstack([sys.C, (f_h - alpha * f_v)[:, None]]), D=sys.D,
        F=np.zeros((sys.C.shape[0], 1)),
        state_names=sys.state_names + ("road_height [m]",), input_names=sys.input_names,
        disturbance_names=("road_noise [-]",), output_names=sys.output_names,
    )
    rows = {}
    for name in QUANTITIES:
        # the road-velocity feedthrough, except the tire load's white part (by convention)
        fv = 0.0 if name in ("dynamic_tire_load", "actuator_force") else float(
            f_v[sys.output_index(name)])
        rows[name] = (np.concatenate([ch.c[name], [-alpha * fv]]), float(ch.d[name][0]))
    return ShapedPlant(plant=plant, rows=rows, noise=g, cutoff_frequency=f0)


def discrete_lyapunov(A: Any, Q: Any) -> Any:
    """``P`` with ``P = A P A^T + Q``, as one linear solve CasADi can differentiate.

    ``(I - A (x) A) vec P = vec Q`` (column-major ``vec``); for the small loops
    here (n <= 30) the dense solve is cheap and exact.

    Parameters
    ----------
    A : casadi.MX, casadi.SX or array_like
        Stable discrete state matrix (n, n).
    Q : casadi.MX, casadi.SX or array_like
        Symmetric (n, n).

    Returns
    -------
    casadi expression
        ``P`` (n, n).
    """
    n = A.shape[0]
    vecP = ca.solve(ca.DM.eye(n * n) - ca.kron(A, A), ca.vec(Q))
    return ca.reshape(vecP, n, n)


def disk_margins_of_peak(max_sensitivity: float) -> tuple[float, float]:
    """Gain and phase margins guaranteed by ``|S| <= M_s``: ``(GM dB, PM deg)``.

    ``GM >= 20 log10(M_s / (M_s - 1))``, ``PM >= 2 asin(1 / (2 M_s))``: the
    Nyquist curve stays outside the disk of radius ``1 / M_s`` about ``-1``.
    ``M_s = inf`` (no bound) guarantees nothing: ``(0, 0)``.

    Parameters
    ----------
    max_sensitivity : float
        ``M_s`` (-), ``> 1`` or ``inf``.

    Returns
    -------
    tuple of float
    """
    if isinstance(max_sensitivity, (int, float)) and max_sensitivity == math.inf:
        return 0.0, 0.0
    ms = check_number("max_sensitivity", max_sensitivity, "-", error=SynthesisError)
    if ms <= 1.0:
        raise SynthesisError(f"max_sensitivity must be > 1 (|S| <= M_s); got {ms!r}")
    return 20.0 * math.log10(ms / (ms - 1.0)), math.degrees(2.0 * math.asin(0.5 / ms))


def sensitivity_peak_for(gain_margin_db: float, phase_margin_deg: float) -> float:
    """The largest ``M_s`` whose disk guarantees both margins (inf if neither asks for any).

    The inverse of :func:`disk_margins_of_peak`: ``min(1 / (1 - 10^(-GM / 20)),
    1 / (2 sin(PM / 2)))``. The floor GM 6 dB, PM 45 deg gives 1.307 (the
    phase margin decides).

    Parameters
    ----------
    gain_margin_db : float
        Gain margin to guarantee (dB), ``>= 0``.
    phase_margin_deg : float
        Phase margin to guarantee (deg), in ``[0, 180)``.

    Returns
    -------
    float
    """
    gm = check_number("gain_margin_db", gain_margin_db, "dB", error=SynthesisError,
                      strict=False)
    pm = check_number("phase_margin_deg", phase_margin_deg, "deg", error=SynthesisError,
                      strict=False)
    if pm >= 180.0:
        raise SynthesisError(f"phase_margin_deg must be < 180 deg; got {pm!r}")
    by_gain = math.inf if gm == 0 else 1.0 / (1.0 - 10.0 ** (-gm / 20.0))
    by_phase = math.inf if pm == 0 else 0.5 / math.sin(math.radians(pm) / 2.0)
    return min(by_gain, by_phase)


@dataclasses.dataclass(frozen=True)
class ParametricLoop:
    """The sampled loop of a shaped plant and a controller family, as CasADi Functions.

    Attributes
    ----------
    evaluate : casadi.Function
        ``theta -> (rms[4], return_difference_sq[n_w], A_cl, unstable_nan)``:
        the RMS of :data:`~suspension_ocp.synthesis.covariance.QUANTITIES` (SI
        units), ``|1 + L(e^{j w T})|^2`` on :attr:`frequencies`, the
        closed-loop state matrix, and 0 for a stable loop (NaN otherwise, of
        zero derivative).
    frequencies : ndarray
        Grid of the return difference (rad/s).
    period : float
        Controller period (s).
    n_parameters : int
    guard : casadi.Callback
        The stability check inside :attr:`evaluate` (held so that it lives as
        long as the Function).
    """

    evaluate: ca.Function
    frequencies: np.ndarray
    period: float
    n_parameters: int
    guard: Any = dataclasses.field(default=None, repr=False)  # keeps the Callback alive

    def rms(self, theta: Any) -> dict[str, float]:
        """RMS of the four quantities at parameters ``theta``.

        Parameters
        ----------
        theta : array_like
            Parameters of the family.

        Returns
        -------
        dict
        """
        rms, _, A_cl, _ = self.evaluate(np.asarray(theta, dtype=float))
        self._check_stable(np.array(A_cl))
        return {q: float(v) for q, v in zip(QUANTITIES, np.array(rms).ravel(), strict=True)}

    def sensitivity_peak(self, theta: Any) -> float:
        """Largest ``|S| = 1 / |1 + L|`` on the grid at ``theta``.

        Parameters
        ----------
        theta : array_like
            Parameters of the family.

        Returns
        -------
        float
        """
        _, rd, _, _ = self.evaluate(np.asarray(theta, dtype=float))
        return float(1.0 / math.sqrt(float(np.min(np.array(rd)))))

    def spectral_radius(self, theta: Any) -> float:
        """Largest pole modulus of the closed loop at ``theta`` (< 1: stable).

        Parameters
        ----------
        theta : array_like
            Parameters of the family.

        Returns
        -------
        float
        """
        _, _, A_cl, _ = self.evaluate(np.asarray(theta, dtype=float))
        return float(np.max(np.abs(np.linalg.eigvals(np.array(A_cl)))))

    @staticmethod
    def _check_stable(A_cl: np.ndarray) -> None:
        if np.max(np.abs(np.linalg.eigvals(A_cl))) >= 1.0:
            raise SynthesisError("the closed loop is unstable at these parameters, so its "
                                 "RMS values are infinite")


class _UnstableIsNaN(ca.Callback):
    """0 for a stable discrete ``A`` (all poles inside the unit circle), NaN otherwise.

    Added to the objective: IPOPT treats a NaN at a trial point as an
    evaluation error and shortens the step, so the iterates stay stable. (The
    Lyapunov equation has a solution for an unstable loop too, whose "RMS"
    would mislead the search.) Its derivative is zero.
    """

    def __init__(self, n: int) -> None:
        ca.Callback.__init__(self)
        self._n = n
        self.construct("stability_guard", {"enable_fd": False})

    def get_n_in(self) -> int:
        return 1

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self._n, self._n)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(1, 1)

    def eval(self, arg: list[Any]) -> list[Any]:
        A = np.array(arg[0])
        stable = np.all(np.isfinite(A)) and np.max(np.abs(np.linalg.eigvals(A))) < 1.0
        return [0.0 if stable else math.nan]

    def has_jacobian(self) -> bool:
        return True

    def get_jacobian(self, name: str, inames: list[str], onames: list[str],
                     opts: dict[str, Any]) -> ca.Function:
        a = ca.MX.sym("a", self._n, self._n)
        out = ca.MX.sym("out", 1, 1)
        return ca.Function(name, [a, out], [ca.MX(1, self._n * self._n)], inames, onames, opts)


def _controller_blocks(family: ca.Function, theta: Any) -> list[Any]:
    out = family(theta)
    return list(out) if isinstance(out, (list, tuple)) else [out]


def parametric_loop(
    shaped: ShapedPlant,
    family: ca.Function,
    *,
    period: float,
    theta0: Any,
    frequencies: Any = None,
) -> ParametricLoop:
    """Build the loop's RMS and return difference as CasADi Functions of ``theta``.

    Parameters
    ----------
    shaped : ShapedPlant
        From :func:`road_shaped_plant`.
    family : casadi.Function
        ``theta -> (A_c, B_c, C_c, D_c)``, a discrete controller at ``period``
        reading every output of ``shaped.plant`` in order, one command.
    period : float
        Controller period (s).
    theta0 : array_like
        A stabilising parameter vector: the state scaling (a diagonal
        similarity balancing forces against displacements) and the structure
        (whether the measurement needs the previous command) are taken there.
    frequencies : array_like, optional
        Grid of the return difference (rad/s), below the Nyquist frequency;
        default 300 log-spaced points from 0.1 rad/s to 0.99 pi / T.

    Returns
    -------
    ParametricLoop
    """
    T = check_number("period", period, "s", error=SynthesisError)
    plant = shaped.plant
    theta0 = np.asarray(theta0, dtype=float).ravel()
    n_th = family.size1_in(0)
    if theta0.size != n_th or not np.all(np.isfinite(theta0)):
        raise SynthesisError(f"theta0 must be {n_th} finite parameters; got {theta0!r}")
    w = (np.geomspace(0.1, 0.99 * math.pi / T, 300) if frequencies is None
         else np.asarray(frequencies, dtype=float).ravel())
    if w.size == 0 or np.any(w <= 0) or np.any(w * T >= math.pi):
        raise SynthesisError(f"frequencies must be > 0 and below pi / T = {math.pi / T:.4g} "
                             "rad/s")
    ny = plant.C.shape[0]
    Ac0, Bc0, Cc0, Dc0 = (np.array(m) for m in _controller_blocks(family, theta0))
    if Bc0.shape[1] != ny or Dc0.shape != (1, ny):
        raise SynthesisError(f"the controller family must read the plant's {ny} outputs and "
                             f"give one command; its D_c has shape {Dc0.shape}")
    Cm, Dm = plant.C, plant.D
    delay = bool(np.any(Bc0 @ Dm != 0.0) or np.any(Dc0 @ Dm != 0.0))
    sp = sampled_plant(plant, T, delayed_feedthrough=delay)
    Cm_s, Dm_s = (np.hstack([Cm, Dm]), np.zeros_like(Dm)) if delay else (Cm, Dm)
    n_p, n_c, na = sp.A.shape[0], Ac0.shape[0], plant.n_states

    theta = ca.MX.sym("theta", n_th)
    Ac, Bc, Cc, Dc = _controller_blocks(family, theta)
    gain = 1.0 - ca.mtimes(Dc, Dm_s)  # the algebraic loop u = Dc (Cm x + Dm u) + ...
    Ux = ca.horzcat(ca.mtimes(Dc, Cm_s), Cc) / gain
    feed = ca.vertcat(ca.DM(sp.B), ca.mtimes(Bc, Dm_s))
    A_cl = ca.vertcat(ca.horzcat(ca.DM(sp.A), ca.DM.zeros(n_p, n_c)),
                      ca.horzcat(ca.mtimes(Bc, Cm_s), Ac)) + ca.mtimes(feed, Ux)
    nz = n_p + n_c
    # balance at theta0 (forces of 1e4 N beside displacements of 1e-3 m): P = t Pb t^T
    A0 = np.array(ca.Function("a", [theta], [A_cl])(theta0))
    if np.max(np.abs(np.linalg.eigvals(A0))) >= 1.0:
        raise SynthesisError("theta0 does not stabilise the loop; start from a stabilising "
                             "controller")
    _, Tb = sla.matrix_balance(A0, permute=False, separate=True)
    t = Tb[0]
    A_b = A_cl * ca.DM(np.outer(1.0 / t, t))
    _, Qd = van_loan(plant.A, np.outer(shaped.noise, shaped.noise), T)
    Qz = np.zeros((nz, nz))
    Qz[:na, :na] = Qd
    Pb = discrete_lyapunov(A_b, ca.DM(Qz / np.outer(t, t)))
    rms = []
    for name in QUANTITIES:
        c, d = shaped.rows[name]
        row = ca.DM(np.concatenate([c, np.zeros(nz - na)])).T + d * Ux
        row_b = row * ca.DM(t).T
        rms.append(ca.sqrt(ca.fmax(ca.mtimes([row_b, Pb, row_b.T]), 0.0)))
    # the loop broken at the plant input, L = -C(z) G(z), in real arithmetic
    # (in the balanced coordinates of the Lyapunov solve: the same states)
    AL = ca.vertcat(ca.horzcat(ca.DM(sp.A), ca.DM.zeros(n_p, n_c)),
                    ca.horzcat(ca.mtimes(Bc, Cm_s), Ac)) * ca.DM(np.outer(1.0 / t, t))
    BL = ca.vertcat(ca.DM(sp.B), ca.mtimes(Bc, Dm_s)) * ca.DM(1.0 / t)
    CL = -ca.horzcat(ca.mtimes(Dc, Cm_s), Cc) * ca.DM(t).T
    DL = -ca.mtimes(Dc, Dm_s)
    eye = ca.DM.eye(nz)
    rd = []
    for wk in w:
        cr, si = math.cos(wk * T), math.sin(wk * T)
        M = ca.vertcat(ca.horzcat(cr * eye - AL, -si * eye), ca.horzcat(si * eye, cr * eye - AL))
        x = ca.solve(M, ca.vertcat(BL, ca.DM.zeros(nz, 1)))
        re = 1.0 + ca.mtimes(CL, x[:nz]) + DL
        im = ca.mtimes(CL, x[nz:])
        rd.append(re**2 + im**2)
    guard = _UnstableIsNaN(nz)
    evaluate = ca.Function("parametric_loop", [theta],
                           [ca.vertcat(*rms), ca.vertcat(*rd), A_cl, guard(A_cl)],
                           ["theta"], ["rms", "return_difference_sq", "A_cl", "unstable_nan"])
    return ParametricLoop(evaluate=evaluate, frequencies=w, period=T, n_parameters=n_th,
                          guard=guard)


@dataclasses.dataclass(frozen=True)
class ParameterTuning:
    """Result of :func:`tune_parameters`.

    Attributes
    ----------
    theta : ndarray
        The tuned parameters.
    theta0 : ndarray
        The start.
    rms, rms0 : dict
        RMS of the four quantities at ``theta`` and ``theta0`` (SI units).
    sensitivity_peak, sensitivity_peak0 : float
        Largest ``|S|`` on the grid at ``theta`` and ``theta0``.
    spectral_radius : float
        Largest closed-loop pole modulus at ``theta``.
    objective : dict
        Weights ``{quantity: w_q}`` of the minimised ``sum_q w_q rms[q]``.
    objective_value, objective_value0 : float
        ``J`` at ``theta`` and ``theta0``.
    bounds : dict
        RMS bounds (SI units) of the constrained quantities.
    max_sensitivity : float
        ``M_s``.
    status : str
        IPOPT's return status.
    iterations : int
    seconds : float
        Wall time of the solve.
    success : bool
        IPOPT converged, the loop is stable and every constraint holds (within
        a relative 1e-6).
    """

    theta: np.ndarray
    theta0: np.ndarray
    rms: dict[str, float]
    rms0: dict[str, float]
    sensitivity_peak: float
    sensitivity_peak0: float
    spectral_radius: float
    objective: dict[str, float]
    objective_value: float
    objective_value0: float
    bounds: dict[str, float]
    max_sensitivity: float
    status: str
    iterations: int
    seconds: float
    success: bool


def tune_parameters(
    loop: ParametricLoop,
    *,
    theta0: Any,
    lower: Any,
    upper: Any,
    objective: str | Mapping[str, float] = "body_accel",
    bounds: Mapping[str, float] | None = None,
    max_sensitivity: float = 2.0,
    max_iterations: int = 200,
) -> ParameterTuning:
    """Minimise one stationary RMS under RMS bounds and ``|S| <= M_s``, by IPOPT.

    Decision variables ``x = log(theta / theta0)`` in ``[log(lower / theta0),
    log(upper / theta0)]``; objective ``J = sum_q w_q rms[q]`` scaled by its
    start value;
    constraints ``rms[q] / bound[q] <= 1`` and ``|1 + L|^2 M_s^2 >= 1`` on the
    grid. Gradients are CasADi's (exact, through the Lyapunov solve); the
    Hessian is approximated (L-BFGS). The loop's stability is not a constraint
    of the NLP (the Lyapunov solution exists for an unstable loop too): the
    result is checked, and reported by ``success``.

    Parameters
    ----------
    loop : ParametricLoop
        From :func:`parametric_loop`.
    theta0 : array_like
        Start, > 0 (stabilising).
    lower, upper : array_like
        Bounds on ``theta``, ``0 < lower <= theta0 <= upper``.
    objective : str or mapping
        A quantity of :data:`~suspension_ocp.synthesis.covariance.QUANTITIES`
        (its RMS), or weights ``{quantity: w_q}`` (1 / SI unit) of a weighted
        sum, e.g. ``1 / (3 rms_passive[q])``: the mean RMS ratio to passive.
    bounds : mapping, optional
        ``{quantity: largest RMS}`` in SI units.
    max_sensitivity : float
        ``M_s`` (-), ``> 1``; ``inf``: no sensitivity constraint.
    max_iterations : int
        IPOPT's iteration limit.

    Returns
    -------
    ParameterTuning
    """
    theta0 = np.asarray(theta0, dtype=float).ravel()
    lo, hi = (np.asarray(v, dtype=float).ravel() for v in (lower, upper))
    n = loop.n_parameters
    if not (theta0.size == lo.size == hi.size == n):
        raise SynthesisError(f"theta0, lower and upper must each hold {n} parameters")
    if not (np.all(lo > 0) and np.all(lo <= theta0) and np.all(theta0 <= hi)):
        raise SynthesisError("need 0 < lower <= theta0 <= upper for every parameter; got "
                             f"lower {lo}, theta0 {theta0}, upper {hi}")
    weights = {objective: 1.0} if isinstance(objective, str) else dict(objective)
    if not weights or any(q not in QUANTITIES for q in weights):
        raise SynthesisError(f"objective must be one of {', '.join(QUANTITIES)} or weights "
                             f"over them; got {objective!r}")
    for q, wq in weights.items():
        check_number(f"objective[{q!r}]", wq, "1/SI", error=SynthesisError)
    bounds = dict(bounds or {})
    for q, b in bounds.items():
        if q not in QUANTITIES:
            raise SynthesisError(f"bounds: unknown quantity {q!r}; valid: {', '.join(QUANTITIES)}")
        check_number(f"bounds[{q!r}]", b, "SI", error=SynthesisError)
    disk_margins_of_peak(max_sensitivity)
    rms0 = loop.rms(theta0)
    x = ca.MX.sym("x", n)
    rms, rd, _, nan_if_unstable = loop.evaluate(ca.DM(theta0) * ca.exp(x))
    k = {q: i for i, q in enumerate(QUANTITIES)}
    j0 = sum(wq * rms0[q] for q, wq in weights.items())
    f = sum(wq * rms[k[q]] for q, wq in weights.items()) / j0 + nan_if_unstable
    g = [rms[k[q]] / b for q, b in bounds.items()]
    if max_sensitivity != math.inf:
        g.append(rd * max_sensitivity**2)
    n_b = len(bounds)
    solver = ca.nlpsol("tune_parameters", "ipopt", {"x": x, "f": f, "g": ca.vertcat(*g)}, {
        "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
        "ipopt.hessian_approximation": "limited-memory", "ipopt.max_iter": int(max_iterations),
        "ipopt.tol": 1e-8, "ipopt.constr_viol_tol": 1e-8,
    })
    n_g = n_b + (loop.frequencies.size if max_sensitivity != math.inf else 0)
    start = time.perf_counter()
    sol = solver(x0=np.zeros(n), lbx=np.log(lo / theta0), ubx=np.log(hi / theta0),
                 lbg=np.concatenate([np.full(n_b, -np.inf), np.ones(n_g - n_b)]),
                 ubg=np.concatenate([np.ones(n_b), np.full(n_g - n_b, np.inf)]))
    seconds = time.perf_counter() - start
    stats = solver.stats()
    theta = theta0 * np.exp(np.array(sol["x"]).ravel())
    rho = loop.spectral_radius(theta)
    stable = rho < 1.0
    rms_t = loop.rms(theta) if stable else {q: math.inf for q in QUANTITIES}
    peak = loop.sensitivity_peak(theta)
    met = stable and all(rms_t[q] <= b * (1 + 1e-6) for q, b in bounds.items()) \
        and peak <= max_sensitivity * (1 + 1e-6)
    return ParameterTuning(
        theta=theta, theta0=theta0, rms=rms_t, rms0=rms0, sensitivity_peak=peak,
        sensitivity_peak0=loop.sensitivity_peak(theta0), spectral_radius=rho,
        objective=weights, objective_value=sum(wq * rms_t[q] for q, wq in weights.items()),
        objective_value0=j0, bounds=bounds, max_sensitivity=float(max_sensitivity),
        status=str(stats["return_status"]), iterations=int(stats["iter_count"]),
        seconds=seconds,
        success=bool(stats["success"]) and met,
    )
