"""Stationary RMS of a suspension loop on an ISO 8608 random road (Lyapunov equations).

The design quantities (:data:`QUANTITIES`) are the RMS body acceleration,
suspension deflection, dynamic tire load and actuator force of the linearised
plant (a :class:`~suspension_ocp.models.linear.LinearSystem`) in closed loop:
:func:`closed_loop_rms` for a static gain ``u = -K x``, :func:`controller_rms`
for a discrete dynamic controller. Every tuning function of
:mod:`~suspension_ocp.synthesis.h2`, :mod:`~suspension_ocp.synthesis.inverse_lqr`
and :mod:`~suspension_ocp.synthesis.lqr_tuning` reports achieved RMS values
from these independent evaluations.

Road as white noise
-------------------
For an ISO 8608 road of waviness 2 (paper (8)) the road *velocity* ``dz_r`` is
white, with the flat one-sided PSD ``S0 = (2 pi n0)^2 G_q(n0) v`` (m^2/s^2 per
Hz) at speed ``v``; the derivation is in
:func:`~suspension_ocp.synthesis.kalman.road_velocity_intensity`, the one home
of that level (:func:`road_velocity_psd` returns its one-sided form). A white
noise of one-sided PSD ``S0`` has the autocorrelation ``(S0 / 2) delta(tau)``,
so for the stable closed loop ``dx = A_cl x + e dz_r`` the stationary
covariance ``P = E[x x^T]`` solves::

    A_cl P + P A_cl^T + e (S0 / 2) e^T = 0

and an output ``z = c x`` has variance ``c P c^T``. Only the road velocity
enters the dynamics (column ``E[:, road_velocity]``, paper (3):
``Gamma = [0, -1, 0, 0]^T``); the road height only shifts absolute positions.

Outputs with feedthrough from the force (body acceleration ``c x + d u``) become
``(c - d K) x`` under ``u = -K x``. The dynamic tire load (7) also has the
feedthrough ``-c_t dz_r`` of the road velocity itself: under the white-noise
road it has infinite variance and it does not depend on the controller, so the
RMS dynamic tire load reported here is that of ``k_t (z_u - z_r) + c_t dz_u``
(``C`` row only, road feedthrough ``F`` dropped). This is the usual quantity in
H2 suspension design, where the tire load is often ``k_t (z_u - z_r)`` alone.

Sign convention
---------------
Every gain here is for ``u = -K x`` (the paper's (32), ``F_b = -K X``, and the
LQR convention).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import scipy.linalg as sla

from ..exceptions import SuspensionOCPError, SynthesisError
from ..models.linear import LinearSystem
from ..validation import check_number
from .closed_loop import discrete_closed_loop
from .kalman import road_velocity_intensity, van_loan

__all__ = [
    "QUANTITIES",
    "QUANTITY_UNITS",
    "road_velocity_psd",
    "closed_loop_rms",
    "sampled_closed_loop_rms",
    "controller_rms",
    "QuantityChannels",
    "quantity_channels",
    "stationary_covariance",
    "channel_rms",
    "check_gain",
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

_positive = functools.partial(check_number, error=SuspensionOCPError)


def road_velocity_psd(roughness: str | float, speed: float) -> float:
    """One-sided PSD ``S0 = (2 pi n0)^2 G_q(n0) v`` of the road velocity (m^2/s^2 per Hz).

    :func:`~suspension_ocp.synthesis.kalman.road_velocity_intensity` with
    ``one_sided=True`` (ISO 8608, ``n0 = 0.1 1/m``); the white-noise intensity
    (two-sided) is ``S0 / 2``.

    Parameters
    ----------
    roughness : str or float
        ISO 8608 class ``"A"``..``"H"`` or ``G_q(n0)`` (m^3).
    speed : float
        Vehicle speed (m/s), ``> 0``.

    Returns
    -------
    float
        ``S0`` (m^2/s^2 per Hz).
    """
    return road_velocity_intensity(roughness, speed, one_sided=True)


@dataclasses.dataclass(frozen=True)
class QuantityChannels:
    """Rows ``z = c x + d u`` of the four quantities and the road-noise column.

    Attributes
    ----------
    c, d : mapping of str to ndarray
        State row and input row of each quantity of :data:`QUANTITIES`.
    noise : ndarray
        ``e sqrt(S0 / 2)``: the road-velocity column scaled to unit white noise,
        so that ``A P + P A^T + noise noise^T = 0``.
    """

    c: Mapping[str, np.ndarray]
    d: Mapping[str, np.ndarray]
    noise: np.ndarray  # e * sqrt(S0 / 2): A P + P A^T + noise noise^T = 0


def quantity_channels(sys: LinearSystem, s0: float) -> QuantityChannels:
    """The rows of the four design quantities of ``sys`` and its road-noise column.

    Parameters
    ----------
    sys : LinearSystem
        Plant with one force input, the quantities as outputs and a
        ``road_velocity`` disturbance.
    s0 : float
        One-sided road-velocity PSD (m^2/s^2 per Hz), :func:`road_velocity_psd`.

    Returns
    -------
    QuantityChannels
    """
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
    return QuantityChannels(c=c, d=d, noise=sys.E[:, k_w] * math.sqrt(s0 / 2.0))


def stationary_covariance(A_cl: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """Stationary state covariance ``P`` of ``dx = A_cl x + noise w`` (w unit white).

    Parameters
    ----------
    A_cl : ndarray
        Stable closed-loop state matrix (1/s).
    noise : ndarray
        Noise column, e.g. :attr:`QuantityChannels.noise`.

    Returns
    -------
    ndarray
        ``P`` with ``A_cl P + P A_cl^T + noise noise^T = 0``.
    """
    if np.max(np.linalg.eigvals(A_cl).real) >= 0:
        raise SynthesisError(
            "the closed loop A - B K is not stable, so the RMS values are infinite; "
            "use a stabilising gain"
        )
    P = sla.solve_continuous_lyapunov(A_cl, -np.outer(noise, noise))
    return 0.5 * (P + P.T)


def channel_rms(ch: QuantityChannels, P: np.ndarray, K: np.ndarray) -> dict[str, float]:
    """RMS of each quantity for ``u = -K x`` and the state covariance ``P``.

    Parameters
    ----------
    ch : QuantityChannels
        From :func:`quantity_channels`.
    P : ndarray
        Stationary state covariance.
    K : ndarray
        Gain, shape (1, n_states), ``u = -K x``.

    Returns
    -------
    dict
        ``{quantity: rms}`` in SI units.
    """
    out = {}
    for name in QUANTITIES:
        row = ch.c[name] - ch.d[name] @ K
        out[name] = float(math.sqrt(max(row @ P @ row, 0.0)))
    return out


def check_gain(K: Any, sys: LinearSystem) -> np.ndarray:
    """``K`` as a finite (1, n_states) array for ``u = -K x``, or raise.

    Parameters
    ----------
    K : array_like
        State-feedback gain.
    sys : LinearSystem
        The plant it is for.

    Returns
    -------
    ndarray
    """
    K = np.array(K, dtype=float)
    K = K.reshape(1, -1) if K.ndim == 1 else K
    if K.shape != (1, sys.n_states) or not np.all(np.isfinite(K)):
        raise SuspensionOCPError(
            f"K must be a finite gain of shape (1, {sys.n_states}) for u = -K x; "
            f"got shape {K.shape}"
        )
    return K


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
    ch = quantity_channels(sys, road_velocity_psd(roughness, speed))
    K = check_gain(K, sys)
    return channel_rms(ch, stationary_covariance(sys.A - sys.B @ K, ch.noise), K)


def sampled_closed_loop_rms(
    sys: LinearSystem,
    K: Any,
    *,
    period: float | None,
    roughness: str | float,
    speed: float,
) -> dict[str, float]:
    """RMS of the four design quantities for ``u = -K x`` applied every ``period`` seconds.

    The loop the simulator runs: the command ``u_k = -K x_k`` is held over
    each period (the plant sampled by :meth:`LinearSystem.discretize`), the
    road velocity is continuous white noise (its covariance over one period
    by Van Loan's method), and the quantities are taken at the sampling
    instants, ``z_k = (c - d K) x_k``. The stationary covariance solves the
    discrete Lyapunov equation ``P = A_cl P A_cl^T + Q_d``
    (``scipy.linalg.solve_discrete_lyapunov``); the conventions are those of
    :func:`closed_loop_rms`, which ``period=None`` calls.

    Parameters
    ----------
    sys : LinearSystem
        Continuous plant with the design quantities as outputs.
    K : array_like
        Gain, shape (1, n_states), ``u = -K x``.
    period : float or None
        Controller period (s); None: continuous loop.
    roughness : str or float
        ISO 8608 class or ``G_q(n0)`` (m^3).
    speed : float
        Vehicle speed (m/s).

    Returns
    -------
    dict
        ``{quantity: rms}`` for :data:`QUANTITIES`, SI units.
    """
    if period is None:
        return closed_loop_rms(sys, K, roughness=roughness, speed=speed)
    T = _positive("period", period, "s")
    ch = quantity_channels(sys, road_velocity_psd(roughness, speed))
    K = check_gain(K, sys)
    d = sys.discretize(T)
    A_cl = d.A - d.B @ K
    if np.max(np.abs(np.linalg.eigvals(A_cl))) >= 1.0:
        raise SynthesisError(
            f"u = -K x sampled at {T:g} s does not stabilise the plant (a pole of A_d - B_d K "
            "is on or outside the unit circle), so the RMS values are infinite"
        )
    _, Qd = van_loan(sys.A, np.outer(ch.noise, ch.noise), T)
    # balance the stiff closed loop before solving (forces beside deflections)
    Ab, Tb = sla.matrix_balance(A_cl, permute=False, separate=True)
    t = Tb[0]
    P = sla.solve_discrete_lyapunov(Ab, Qd / np.outer(t, t)) * np.outer(t, t)
    P = 0.5 * (P + P.T)
    return channel_rms(ch, P, K)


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

    ch = quantity_channels(sys, road_velocity_psd(roughness, speed))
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
    # The command u_k (tick 0 of a lifted loop) as a row of the closed-loop state: it
    # follows the plant outputs in the closed loop's outputs.
    u_row = np.asarray(closed.C)[len(sys.output_names)]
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
