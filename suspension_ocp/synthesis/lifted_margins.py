"""Stability margins of a sampled loop, multi-rate included, broken at the plant input.

A multi-rate controller (``Controller.linearize()`` of a cascade, ``ticks = k``)
commands the plant input at every tick of its frame; its loop broken at the
plant input is the ``k x k`` lifted loop ``L(z)`` of the frame period ``T``
(:func:`~suspension_ocp.synthesis.closed_loop.lifted_plant`), time-varying
over the frame and so not a scalar transfer function. The perturbation that
matters physically at a valve is *uniform*: one factor ``delta`` applied to
the command at every tick (a valve gain off by a factor, a phase lag of the
same size at every tick). With the loop's state ``x``, ``v`` the plant input
(one per tick) and ``y_L = L v`` its returned command (negative-feedback
convention), the loop closed through ``v = -delta y_L`` is::

    A_cl(delta) = A_L - delta B_L (I + delta D_L)^-1 C_L

(``D_L`` strictly lower triangular: a command never sees its own tick's
measurement, so the inverse always exists). The margins are found on the
closed-loop spectral radius ``rho(delta)`` directly, with no frequency sweep:

* gain margins: the smallest real ``delta > 1`` and the largest ``delta < 1``
  with ``rho(delta) = 1`` (a valve-gain factor; exact);
* phase margin: the smallest ``|theta|`` with ``rho(exp(-j theta)) = 1`` (a
  uniform rotation of the command; exact for a single-rate loop, where it is
  the classical phase margin);
* delay margin: over every ``theta`` in ``(0, 2 pi)`` with
  ``rho(exp(-j theta)) = 1``, at the frequency ``w = angle(z) / T`` of the
  eigenvalue ``z`` on the unit circle, the smallest ``theta / w`` (lag at
  ``w > 0``) or ``(2 pi - theta) / |w|`` (``w < 0``), the classical ``PM / w_c``;
* disk margin (uniform, skew 0): the smallest ``|2 (1 + l) / (1 - l)|`` over
  the eigenvalues ``l`` of ``L(exp(j w T))`` on a frequency grid;
* sensitivity peak: ``max_w sigma_max((I + L)^-1)``.

For ``k = 1`` every one of these is the classical SISO margin of
:func:`~suspension_ocp.synthesis.margins.loop_margins` (the tests check it
against that function, python-control and closed forms).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.optimize as sopt

from ..exceptions import ControllerError, SuspensionOCPError
from ..models.linear import LinearSystem, resolvent
from ..validation import check_int
from .closed_loop import as_linear_controller, discrete_closed_loop, held_over, lifted_plant
from .margins import Margins

__all__ = ["lifted_loop", "lifted_loop_margins", "inner_closed_plant"]

_N_GAIN = 241  # log-spaced gain factors each way, 1e-4 .. 1e4
_N_PHASE = 721  # phase rotations over (0, 2 pi): 0.5 deg apart
_N_FREQ = 1500  # frequencies of the disk margin and Ms sweep


def lifted_loop(plant: LinearSystem, controller: Any) -> LinearSystem:
    """The loop broken at the plant input at every tick of a (multi-rate) sampled controller.

    Parameters
    ----------
    plant : LinearSystem
        Continuous-time plant with one control input (e.g. the hydraulic car
        linearised at its equilibrium, input the spool command).
    controller : LinearSystem
        Discrete controller from plant outputs to the plant input, single-rate
        or lifted over ``ticks`` (``Controller.linearize()``).

    Returns
    -------
    LinearSystem
        Discrete at the controller's frame period, ``k`` inputs (the plant
        input at each tick) and ``k`` outputs (the controller's command at each
        tick), ``L = -C G`` in the negative-feedback convention.
    """
    if not isinstance(plant, LinearSystem) or plant.is_discrete:
        raise SuspensionOCPError(
            "plant must be a continuous-time LinearSystem (plant.linearize()); got "
            + (type(plant).__name__ if not isinstance(plant, LinearSystem) else
               "a discrete one")
        )
    if not isinstance(controller, LinearSystem) or not controller.is_discrete:
        raise ControllerError(
            "controller must be a discrete LinearSystem (Controller.linearize()); got "
            + type(controller).__name__
        )
    ctrl = as_linear_controller(plant, controller)
    k, T = ctrl.ticks, ctrl.period
    lp = lifted_plant(plant, T, k)
    n_out = len(plant.output_names)
    sel = [j * n_out + i for j in range(k) for i in ctrl.measured]
    Cp, Dp = lp.C[sel], lp.D[sel]
    n_p, n_c = lp.A.shape[0], ctrl.A.shape[0]
    A = np.block([[lp.A, np.zeros((n_p, n_c))], [ctrl.B @ Cp, ctrl.A]])
    B = np.vstack([lp.B, ctrl.B @ Dp])
    C = -np.hstack([ctrl.D @ Cp, ctrl.C])
    D = -(ctrl.D @ Dp)
    names = tuple(f"plant.{s}" for s in lp.state_names)
    names += tuple(f"controller.x{i}" for i in range(n_c))
    ins = tuple(f"tick{j}.loop_input [-]" for j in range(k)) if k > 1 else ("loop_input [-]",)
    outs = tuple(f"tick{j}.loop_output [-]" for j in range(k)) if k > 1 else \
        ("loop_output [-]",)
    return LinearSystem(A=A, B=B, E=np.zeros((n_p + n_c, 0)), C=C, D=D,
                        F=np.zeros((k, 0)), state_names=names, input_names=ins,
                        disturbance_names=(), output_names=outs, period=T, ticks=k)


def inner_closed_plant(plant: LinearSystem, inner: LinearSystem, ratio: int) -> LinearSystem:
    """The plant closed by a fast inner loop, as an outer block ``ratio`` times slower sees it.

    The inner controller (single-rate, e.g. the force loop (27) linearised)
    closes the plant at its own period; the outer block's command (the inner
    reference, e.g. ``force_demand [N]``) is held over the frame of ``ratio``
    inner periods (:func:`~suspension_ocp.synthesis.closed_loop.held_over`),
    and the outputs are measured at the frame's start under the command still
    applied, the inner loop's last one (the simulator's timing: an output with
    feedthrough from the plant input, the body acceleration, sees the previous
    command, not the one the new reference will cause).

    Parameters
    ----------
    plant : LinearSystem
        Continuous-time plant with one control input.
    inner : LinearSystem
        Discrete single-rate inner controller from plant outputs to the plant
        input, its reference a disturbance (``Controller.linearize()``).
    ratio : int
        Inner periods per outer period, >= 1.

    Returns
    -------
    LinearSystem
        Discrete at ``ratio * inner.period``; input the inner reference,
        outputs the plant's and ``command.<plant input>``; states those of
        :func:`~suspension_ocp.synthesis.closed_loop.discrete_closed_loop` and
        ``u_prev.<plant input>``.
    """
    ratio = check_int("ratio", ratio, minimum=1, error=SuspensionOCPError)
    closed = discrete_closed_loop(plant, inner)
    if len(closed.input_names) != 1:
        raise ControllerError(
            f"the inner controller must take one reference; it takes {len(closed.input_names)}"
        )
    n, m = closed.n_states, len(plant.output_names)
    A, B = np.asarray(closed.A), np.asarray(closed.B)
    Cz, Dz = np.asarray(closed.C), np.asarray(closed.D)
    Cu, Du = Cz[m:m + 1], Dz[m:m + 1]  # the command row
    Dp = np.asarray(plant.D)
    # y_k = C x_k + D u_{k-1}: remove the current command's feedthrough, add the previous one's
    C = np.vstack([np.hstack([Cz[:m] - Dp @ Cu, Dp]), np.hstack([Cu, np.zeros((1, 1))])])
    D = np.vstack([Dz[:m] - Dp @ Du, Du])
    aug = LinearSystem(
        A=np.block([[A, np.zeros((n, 1))], [Cu, np.zeros((1, 1))]]),
        B=np.vstack([B, Du]),
        E=np.vstack([closed.E, closed.F[m:m + 1]]),
        C=C, D=D, F=np.vstack([closed.F[:m] - Dp @ closed.F[m:m + 1], closed.F[m:m + 1]]),
        state_names=closed.state_names + tuple(f"u_prev.{u}" for u in plant.input_names),
        input_names=closed.input_names, disturbance_names=closed.disturbance_names,
        output_names=closed.output_names, period=closed.period,
    )
    return held_over(aug, ratio)


class _Uniform:
    """Closed-loop spectra of a lifted loop under a uniform factor ``delta``."""

    def __init__(self, loop: LinearSystem) -> None:
        self.A, self.B = np.asarray(loop.A), np.asarray(loop.B)
        self.C, self.D = np.asarray(loop.C), np.asarray(loop.D)
        self.T = float(loop.period)
        self.eye = np.eye(self.D.shape[0])

    def eig(self, delta: complex) -> np.ndarray:
        M = np.linalg.solve(self.eye + delta * self.D, self.C)
        return np.linalg.eigvals(self.A - delta * (self.B @ M))

    def rho(self, delta: complex) -> float:
        return float(np.max(np.abs(self.eig(delta)))) if self.A.size else 0.0

    def crossing_frequency(self, delta: complex) -> float:
        """Frequency (rad/s, signed) of the eigenvalue nearest the unit circle."""
        z = self.eig(delta)
        zc = z[int(np.argmin(np.abs(np.abs(z) - 1.0)))]
        return math.atan2(zc.imag, zc.real) / self.T

    def response(self, w: np.ndarray) -> np.ndarray:
        z = np.exp(1j * w * self.T)
        X = resolvent(self.A, self.B, z)
        return self.C[None] @ X + self.D[None]


def _crossings(f: Callable[[float], float], grid: np.ndarray) -> list[float]:
    """Every root of ``f`` bracketed by a sign change on ``grid``, refined."""
    vals = np.array([f(x) for x in grid])
    out = []
    for i in np.flatnonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) < 0):
        out.append(sopt.brentq(f, grid[i], grid[i + 1], xtol=1e-12, rtol=1e-10))
    return out


def _count_changes(count: Callable[[float], int], grid: np.ndarray) -> list[float]:
    """Every point where ``count`` changes between grid points, bisected to 1e-12."""
    vals = [count(x) for x in grid]
    out = []
    for i in range(len(grid) - 1):
        if vals[i] != vals[i + 1]:
            lo, hi, c_lo = float(grid[i]), float(grid[i + 1]), vals[i]
            while hi - lo > 1e-12 * max(1.0, abs(hi)):
                mid = 0.5 * (lo + hi)
                if count(mid) == c_lo:
                    lo = mid
                else:
                    hi = mid
            out.append(0.5 * (lo + hi))
    return out


def lifted_loop_margins(
    plant: LinearSystem,
    controller: Any,
    *,
    loop: str | None = None,
) -> Margins:
    """Margins of a sampled (multi-rate) loop under a uniform perturbation at the plant input.

    See the module docstring for the definitions; for a single-rate
    controller they are the classical margins of
    :func:`~suspension_ocp.synthesis.margins.loop_margins`.

    Parameters
    ----------
    plant : LinearSystem
        Continuous-time plant with one control input, e.g. the hydraulic car
        linearised at its equilibrium (input ``spool_command [m]``).
    controller : LinearSystem
        Its discrete controller, single-rate or lifted
        (``Controller.linearize()`` of a cascade, at its operating point).
    loop : str, optional
        Where the loop is broken and on which plant, for the summary; default
        the plant's input label.

    Returns
    -------
    Margins
        ``period`` the frame period; frequencies in rad/s, at most the
        frame's Nyquist frequency. An unstable nominal loop has no margin:
        gain, phase and delay margins are then 0 (``closed_loop_stable`` False).
    """
    L = lifted_loop(plant, controller)
    u = _Uniform(L)
    where = loop or f"input {plant.input_names[0]}"
    poles = u.eig(1.0)
    stable = bool(np.all(np.abs(poles) < 1.0))

    def rho_gain(lg: float) -> float:
        return u.rho(10.0 ** lg) - 1.0

    gm_up, w_up, gm_lo, w_lo = math.inf, math.nan, -math.inf, math.nan
    if stable:
        up = _crossings(rho_gain, np.linspace(0.0, 4.0, _N_GAIN))
        if up:
            gm_up, w_up = 20.0 * up[0], abs(u.crossing_frequency(10.0 ** up[0]))
        down = _crossings(rho_gain, np.linspace(0.0, -4.0, _N_GAIN))
        if down:
            gm_lo, w_lo = 20.0 * down[0], abs(u.crossing_frequency(10.0 ** down[0]))
        elif u.rho(0.0) > 1.0 + 1e-12:  # unstable open loop, already stable at 1e-4
            g = sopt.brentq(lambda x: u.rho(x) - 1.0, 0.0, 1e-4, xtol=1e-300, rtol=1e-10)
            gm_lo, w_lo = 20.0 * math.log10(g), abs(u.crossing_frequency(g))

    def outside(theta: float) -> int:
        return int(np.sum(np.abs(u.eig(np.exp(-1j * theta))) >= 1.0))

    pm, w_pm, delay = math.inf, math.nan, math.inf
    if stable:
        # every eigenvalue crossing, not only the first: the delay margin may come from a
        # later crossing at a higher frequency
        for theta in _count_changes(outside, np.linspace(1e-9, 2 * math.pi - 1e-9, _N_PHASE)):
            w = u.crossing_frequency(np.exp(-1j * theta))
            lead = 2 * math.pi - theta
            size = theta if theta <= math.pi else lead
            if size < pm:
                pm, w_pm = size, abs(w)
            if abs(w) > 0:
                delay = min(delay, (theta if w > 0 else lead) / abs(w))
        pm = math.degrees(pm) if math.isfinite(pm) else math.inf
    else:
        delay = 0.0

    w_grid = np.logspace(math.log10(math.pi / u.T) - 5, math.log10(math.pi / u.T), _N_FREQ)
    w_grid = w_grid[w_grid < math.pi / u.T * (1 - 1e-9)]
    Lw = u.response(w_grid)
    eye = np.eye(Lw.shape[1])
    s_max = np.linalg.norm(np.linalg.inv(eye[None] + Lw), ord=2, axis=(1, 2))
    i_ms = int(np.argmax(s_max))
    lam = np.linalg.eigvals(Lw)
    with np.errstate(divide="ignore"):
        disk = np.abs(2.0 * (1.0 + lam) / (1.0 - lam))
    i_w, i_l = np.unravel_index(int(np.argmin(disk)), disk.shape)
    alpha = float(disk[i_w, i_l])
    dgm = 20 * math.log10((1 + alpha / 2) / (1 - alpha / 2)) if alpha < 2 else math.inf
    return Margins(
        gain_margin_upper_db=gm_up if stable else 0.0,
        gain_margin_lower_db=gm_lo if stable else 0.0,
        phase_margin_deg=pm if stable else 0.0,
        delay_margin_ms=1e3 * delay,
        disk_margin=alpha,
        disk_gain_margin_db=dgm,
        disk_phase_margin_deg=math.degrees(2 * math.atan(alpha / 2)),
        sensitivity_peak=float(s_max[i_ms]),
        upper_gain_frequency=w_up,
        lower_gain_frequency=w_lo,
        gain_crossover_frequency=w_pm,
        sensitivity_peak_frequency=float(w_grid[i_ms]),
        disk_frequency=float(w_grid[i_w]),
        closed_loop_stable=stable,
        closed_loop_poles=np.sort_complex(poles),
        period=u.T,
        loop=where,
    )
