"""The FPL of Figure 5 linearised at its operating point, as a function of its free parameters.

:func:`fpl_linear_family` returns the CasADi Function ``theta -> (A, B, C, D)``
of the FPL block (:func:`~suspension_ocp.control.fpl.fpl`) linearised at its
operating point, the same matrices as ``fpl(...).linearize()``, with the
parameters of :data:`FPL_TUNABLE` symbolic, so that the stationary RMS of the
loop can be differentiated with respect to them
(:mod:`~suspension_ocp.synthesis.lyapunov_gradient`).

At the operating point (zero error, zero error rate) the fuzzy PID is a PID
with the gains ``K = K0 (1 + f dK(0, 0))``, ``f = q / K0`` the correction
fraction (held as ``K0`` changes) and ``dK(0, 0)`` the rule surface at the
origin: the quantisation factors and the rule bases do not enter the linear
loop, so they are not parameters here. The LQG block is fixed unless its gain
is given as a function of more parameters (``lqg_gain``, e.g. the Riccati
solution of the LQR weights,
:func:`~suspension_ocp.synthesis.riccati_gradient.paper_lqr_family`): the
LQG's command is linear in its gain, ``u = -K xh`` with the current estimate
``xh = G_x xl + G_y y`` (the Kalman filter, its noise held), so the block's
output rows become ``-K(p) G_x`` and ``-K(p) G_y``. The integral leak follows the
washout corner, as the design rules set it
(:func:`~suspension_ocp.studies.design_rules.fpl_position_gains`).

The impedance filter (35) is discretised with a zero-order hold, the matrix
exponential computed symbolically (Taylor series of order 12 after scaling by
``2^-10``, then squaring: exact to rounding for ``|A T| < 100``).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..exceptions import ControllerError
from ..models.plant import Plant
from .base import Controller, check_controller, check_period, check_plant
from .fuzzy_pid import FuzzyPIDGains, fuzzy_pid_step

__all__ = ["FPL_TUNABLE", "fpl_linear_family", "fpl_parameter_vector"]

FPL_TUNABLE = (
    "target_mass [kg]",
    "target_damping [N s/m]",
    "target_stiffness [N/m]",
    "proportional_gain [N/m]",
    "integral_gain [N/(m s)]",
    "derivative_gain [N s/m]",
    "washout_frequency [Hz]",
)
"""The FPL's parameters in the linearised loop, SI units: the impedance (35) ``m_d, c_d,
k_d``, the position gains ``K_p0, K_i0, K_d0`` of (41), the washout corner (with the
integral leak)."""

_TAYLOR_ORDER = 12
_SQUARINGS = 10


def _expm(M: ca.SX) -> ca.SX:
    """``exp(M)`` by scaling, a Taylor series and squaring (symbolic)."""
    X = M / 2.0**_SQUARINGS
    n = M.shape[0]
    term = ca.SX.eye(n)
    E = ca.SX.eye(n)
    for k in range(1, _TAYLOR_ORDER + 1):
        term = ca.mtimes(term, X) / k
        E = E + term
    for _ in range(_SQUARINGS):
        E = ca.mtimes(E, E)
    return E


def fpl_parameter_vector(impedance: object, gains: FuzzyPIDGains,
                         washout_frequency: float) -> np.ndarray:
    """The values of :data:`FPL_TUNABLE` of a design (SI units).

    Parameters
    ----------
    impedance : ImpedanceParams
        The impedance (35).
    gains : FuzzyPIDGains
        The position gains.
    washout_frequency : float
        Washout corner (Hz).

    Returns
    -------
    ndarray
        Shape (7,).
    """
    return np.array([impedance.target_mass, impedance.target_damping,
                     impedance.target_stiffness, gains.proportional_gain, gains.integral_gain,
                     gains.derivative_gain, float(washout_frequency)])


def fpl_linear_family(
    plant: Plant,
    *,
    lqg: Controller,
    gains: FuzzyPIDGains,
    period: float,
    measured: str = "body_displacement",
    impedance_input: str = "dynamic_tire_load",
    lqg_gain: ca.Function | None = None,
) -> ca.Function:
    """The FPL linearised at its operating point, ``theta -> (A, B, C, D)``.

    The controller state is the FPL's, ``[impedance (z_sd, dz_sd), position
    (integral, previous error, error rate), lqg, washout]``; it reads every
    output of ``plant`` (deviations from the equilibrium) and commands the
    force demand: ``xc' = A xc + B y``, ``u = C xc + D y``.

    Parameters
    ----------
    plant : Plant
        The plant the blocks are built for (e.g. the quarter car).
    lqg : Controller
        The FPL's LQG block (no reference), built for ``plant`` at ``period``.
    gains : FuzzyPIDGains
        The position gains: their correction fractions ``q / K0``, derivative
        filter and rule surface at the origin are kept; ``K0`` comes from
        ``theta``.
    period : float
        Controller period (s).
    measured : str
        The output the position loop controls (through the washout).
    impedance_input : str
        The output the impedance reads as ``F_dl``.
    lqg_gain : casadi.Function, optional
        ``p -> K`` (1, n), the LQG's state-feedback gain as a function of
        ``n_p`` more parameters (e.g.
        :attr:`~suspension_ocp.synthesis.riccati_gradient.RiccatiFamily.gain`);
        default: the gain ``lqg`` was built with, fixed.

    Returns
    -------
    casadi.Function
        ``fpl_linear(theta) -> (A, B, C, D)``, ``theta`` as :data:`FPL_TUNABLE`
        (7), followed by the ``n_p`` parameters of ``lqg_gain`` if given.
    """
    check_plant(plant)
    check_controller("lqg", lqg)
    T = check_period(period)
    if not isinstance(gains, FuzzyPIDGains):
        raise ControllerError(f"gains must be a FuzzyPIDGains; got {type(gains).__name__}")
    if lqg.measurement_names != plant.output_names or lqg.reference_names:
        raise ControllerError("lqg must be built for this plant and take no reference")
    if not np.isclose(lqg.period, T, rtol=1e-12, atol=0.0):
        raise ControllerError(f"lqg runs at {lqg.period} s, not at period = {T} s")
    try:
        i_pos, i_load = plant.output_index(measured), plant.output_index(impedance_input)
    except ValueError as exc:
        raise ControllerError(f"measured / impedance_input: {exc}") from None
    lin = lqg.linearize()
    Al, Bl, Cl, Dl = (np.asarray(m) for m in (lin.A, lin.B, lin.C, lin.D))
    # the rule surface at the origin: K(0, 0) = K0 + q dK(0, 0)
    k_origin = np.array(fuzzy_pid_step(gains, period=T)(np.zeros(3), 0.0)[2]).ravel()
    base = np.array([gains.proportional_gain, gains.integral_gain, gains.derivative_gain])
    factor = np.ones(3)
    for j in range(3):
        if base[j] > 0:  # K_lin = K0 (1 + f dK0), f = q / K0 held fixed
            factor[j] = k_origin[j] / base[j]
    ny, nl = len(plant.output_names), Al.shape[0]
    th = ca.SX.sym("theta", len(FPL_TUNABLE))
    m_d, c_d, k_d, kp0, ki0, kd0, f_w = (th[i] for i in range(len(FPL_TUNABLE)))
    M = ca.SX.zeros(3, 3)
    M[0, 1] = T
    M[1, 0] = -k_d / m_d * T
    M[1, 1] = -c_d / m_d * T
    M[1, 2] = T / m_d
    E = _expm(M)
    a = ca.exp(-2.0 * math.pi * f_w * T)  # washout low-pass and integral leak
    tf = gains.derivative_filter_time
    kp, ki, kd = kp0 * factor[0], ki0 * factor[1], kd0 * factor[2]
    xi, xp = ca.SX.sym("xi", 2), ca.SX.sym("xp", 3)
    xl, xw = ca.SX.sym("xl", nl), ca.SX.sym("xw", 1)
    y = ca.SX.sym("y", ny)
    xi_next = ca.mtimes(E[:2, :2], xi) + E[:2, 2] * y[i_load]
    e = xi[0] - (y[i_pos] - xw[0])
    d = (tf * xp[2] + e - xp[1]) / (tf + T)
    integral = a * xp[0] + T * e
    f_pid = kp * e + ki * integral + kd * d
    xl_next = ca.mtimes(ca.DM(Al), xl) + ca.mtimes(ca.DM(Bl), y)
    if lqg_gain is None:
        f_lqg = ca.mtimes(ca.DM(Cl), xl) + ca.mtimes(ca.DM(Dl), y)
    else:
        Gx, Gy = _estimate_map(lqg, nl, ny)
        K = ca.SX.sym("K", 1, nl)
        f_lqg = -ca.mtimes(K, ca.mtimes(ca.DM(Gx), xl) + ca.mtimes(ca.DM(Gy), y))
    xw_next = a * xw + (1 - a) * y[i_pos]
    xc = ca.vertcat(xi, xp, xl, xw)
    xn = ca.vertcat(xi_next, integral, e, d, xl_next, xw_next)
    u = f_lqg + f_pid
    blocks = [ca.jacobian(xn, xc), ca.jacobian(xn, y), ca.jacobian(u, xc), ca.jacobian(u, y)]
    if lqg_gain is None:
        return ca.Function("fpl_linear", [th], blocks, ["theta"], ["A", "B", "C", "D"])
    if (not isinstance(lqg_gain, ca.Function) or lqg_gain.n_in() != 1
            or lqg_gain.size_out(0) != (1, nl)):
        raise ControllerError(f"lqg_gain must be a casadi Function p -> K of shape (1, {nl}); "
                              f"got {lqg_gain!r}")
    inner = ca.Function("fpl_linear_k", [th, K], blocks)
    n_p = lqg_gain.size1_in(0) * lqg_gain.size2_in(0)
    full = ca.MX.sym("theta", len(FPL_TUNABLE) + n_p)
    out = inner(full[:len(FPL_TUNABLE)], ca.reshape(lqg_gain(full[len(FPL_TUNABLE):]), 1, nl))
    return ca.Function("fpl_linear", [full], list(out), ["theta"], ["A", "B", "C", "D"])


def _estimate_map(lqg: Controller, n: int, ny: int) -> tuple[np.ndarray, np.ndarray]:
    """``G_x, G_y`` of the LQG's current estimate ``xh = G_x xl + G_y y`` (its aux ``x_hat.*``)."""
    rows = [i for i, a in enumerate(lqg.aux_names) if a.startswith("x_hat.")]
    if len(rows) != n:
        raise ControllerError("lqg must log its current estimate (aux x_hat.*), as "
                              "control.state_feedback.lqg does; got aux "
                              f"{list(lqg.aux_names)}")
    xs, ys = ca.SX.sym("xl", n), ca.SX.sym("y", ny)
    aux = lqg.step(xs, ys, ca.SX(0, 1))[2]
    xh = ca.vertcat(*[aux[i] for i in rows])
    jac = ca.Function("estimate_map", [xs, ys], [ca.jacobian(xh, xs), ca.jacobian(xh, ys)])
    Gx, Gy = (np.array(m, dtype=float) for m in jac(np.zeros(n), np.zeros(ny)))
    return Gx, Gy
