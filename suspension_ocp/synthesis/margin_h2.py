"""Minimum-RMS state feedback with the stability margins built in.

:func:`margin_h2_design` minimises the RMS body acceleration of ``u = -K x``
on an ISO 8608 road, sampled at the controller period, subject to

* RMS bounds on deflection, tire load and force (:class:`~suspension_ocp.synthesis.h2.RMSBounds`),
* a margin floor at the actuator (:class:`~suspension_ocp.synthesis.margin_floor.MarginFloor`),
  imposed as two frequency-domain bounds that guarantee it: the input
  sensitivity in the floor's disk, ``|S - c| <= r`` (gain and phase margins),
  and ``|W_delay T| < 1`` (delay margin); optionally ``|S| <= gamma``;
* a pole region (a smallest decay rate of the closed-loop poles);

on one plant or on every vertex of a polytope of vehicles (then the worst
vertex's acceleration is minimised). Two methods:

* ``method="lmi"``: one convex SDP (:func:`~suspension_ocp.synthesis.margin_lmi.lmi_margin_gain`)
  in which one Lyapunov matrix certifies every constraint. Every bound holds
  by construction, but sharing one certificate between the H2 cost and the
  H-infinity constraints is conservative: for Table 4's truck at 1 ms the
  design it returns has 1.4-1.8 times the acceleration of the refined one
  (``docs/synthesis.md``).
* ``method="refined"`` (default): a local search over the gain itself (scipy's
  SLSQP) with the exact RMS values (Lyapunov equations, analytic gradients)
  and the frequency-domain bounds imposed on a grid, from the passive
  suspension (``K = 0``, which meets every margin bound) or a given gain;
  the grid is refined until a dense check holds. Not convex, so not
  guaranteed globally optimal.

Either way every returned design is then checked independently: its RMS
values by :func:`~suspension_ocp.synthesis.covariance.sampled_closed_loop_rms`,
its margins by :func:`~suspension_ocp.synthesis.margins.loop_margins`, and its
sensitivity peaks certified by the bounded-real LMI at the gain found
(:func:`~suspension_ocp.synthesis.margin_lmi.certify_margins`), which gives
the margins it is guaranteed to have (``MarginDesign.certificate.guarantee``).
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.optimize as sopt

from ..exceptions import InfeasibleDesignError, SuspensionOCPError
from ..models.linear import LinearSystem, resolvent
from ..road import road_roughness
from ..validation import check_number
from .covariance import QUANTITIES, QUANTITY_UNITS, road_velocity_psd, sampled_closed_loop_rms
from .h2 import RMSBounds, resolve_bounds
from .margin_floor import DEFAULT_FLOOR, MarginFloor, SensitivityDisk, delay_weight_gain
from .margin_lmi import (
    MarginCertificate,
    ScaledLoop,
    certify_margins,
    h2_bound_certificate,
    lmi_margin_gain,
)
from .margins import Margins, loop_margins

__all__ = ["MarginDesign", "margin_h2_design", "METHODS"]

METHODS = ("refined", "lmi")
"""Methods of :func:`margin_h2_design`."""

_SAFETY = 2e-3  # relative margin kept from each frequency-domain bound on the grid
_N_GRID = 250
_ROUNDS = 4  # grid refinements after the first local search


# ------------------------------------------------------------------- refinement


@dataclasses.dataclass
class _Plant:
    """One plant of the local search: scaled matrices and its frequency grid."""

    loop: ScaledLoop
    w: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    v: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 0)))
    wd: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))

    def set_grid(self, w: np.ndarray, delay: float) -> None:
        lp = self.loop
        w = np.unique(w)
        s = 1j * w if lp.period is None else np.exp(1j * w * lp.period)
        self.v = resolvent(lp.A, lp.B, s)[:, :, 0]
        self.w = w
        self.wd = delay_weight_gain(delay, w, lp.period) if delay > 0 else np.zeros(w.size)

    def initial_grid(self) -> np.ndarray:
        lp = self.loop
        poles = np.linalg.eigvals(lp.A)
        if lp.period is not None:
            poles = np.log(poles.astype(complex)) / lp.period
        mag = np.abs(poles[np.abs(poles) > 1e-9])
        lo = 1e-2 * (mag.min() if mag.size else 1.0)
        hi = math.pi / lp.period if lp.period else 1e3 * (mag.max() if mag.size else 1.0)
        w = np.logspace(math.log10(lo), math.log10(hi), _N_GRID)
        w[-1] = hi * (1 - 1e-9) if lp.period else hi
        res = np.abs(poles.imag[np.abs(poles.imag) > 0])
        extra = np.concatenate([res * f for f in (0.95, 0.98, 0.99, 1.0, 1.01, 1.02, 1.05)])
        return np.concatenate([[0.0], w, extra[(extra > lo) & (extra < hi)]])


def _lyap(loop: ScaledLoop, A: np.ndarray, Q: np.ndarray) -> np.ndarray:
    if loop.period is None:
        P = sla.solve_continuous_lyapunov(A, -Q)
    else:
        P = sla.solve_discrete_lyapunov(A, Q)
    return 0.5 * (P + P.T)


def _variances(loop: ScaledLoop, Ks: np.ndarray, names: Sequence[str]) -> dict[str, tuple[
        float, np.ndarray]]:
    """Scaled variances of ``names`` under ``u~ = -K~ x~`` and their gradients in ``K~``."""
    A_cl = loop.A - loop.B @ Ks
    P = _lyap(loop, A_cl, loop.Q)
    out = {}
    for k in names:
        r = loop.c[k][None, :] - loop.d[k][None, :] @ Ks
        var = float((r @ P @ r.T)[0, 0])
        Y = _lyap(loop, A_cl.T, r.T @ r)
        core = Y @ P if loop.period is None else Y @ A_cl @ P
        grad = -2.0 * loop.d[k][0] * (r @ P) - 2.0 * (loop.B.T @ core)
        out[k] = (var, grad.ravel())
    return out


@dataclasses.dataclass
class _Search:
    """The local search: objective, constraints and their gradients in ``x = [K~, (t)]``."""

    plants: list[_Plant]
    objective: str
    bounds: Mapping[str, float]  # scaled variances
    disk: SensitivityDisk | None
    peak: float | None
    delay: float
    radius: float | None  # largest pole modulus (discrete) / abscissa bound (continuous)
    free: np.ndarray  # indices of the gain entries searched; the others stay 0

    @property
    def robust(self) -> bool:
        return len(self.plants) > 1

    def _K(self, x: np.ndarray) -> np.ndarray:
        K = np.zeros((1, self.plants[0].loop.A.shape[0]))
        K[0, self.free] = x[: self.free.size]
        return K

    def _columns(self, g: np.ndarray) -> np.ndarray:
        """Gradient columns in ``K~`` (and ``t``) restricted to the free entries."""
        n = self.plants[0].loop.A.shape[0]
        cols = np.concatenate([self.free, np.arange(n, g.shape[-1])])
        return g[..., cols]

    def stable(self, x: np.ndarray) -> bool:
        return all(p.loop.stable(self._K(x)) for p in self.plants)

    def fun(self, x: np.ndarray) -> float:
        if self.robust:
            return float(x[-1])
        if not self.stable(x):
            return 1e6
        return _variances(self.plants[0].loop, self._K(x), [self.objective])[self.objective][0]

    def jac(self, x: np.ndarray) -> np.ndarray:
        g = np.zeros(self.plants[0].loop.A.shape[0] + int(self.robust))
        if self.robust:
            g[-1] = 1.0
        elif self.stable(x):
            g[:] = _variances(self.plants[0].loop, self._K(x), [self.objective])[
                self.objective][1]
        return self._columns(g)

    def _pieces(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        Ks = self._K(x)
        n = Ks.shape[1]
        vals, grads = [], []
        stable = self.stable(x)
        rb = int(self.robust)
        names = list(self.bounds) + ([self.objective] if rb else [])
        for p in self.plants:
            if stable:
                var = _variances(p.loop, Ks, names)
                for k, b in self.bounds.items():
                    vals.append(1.0 - var[k][0] / b)
                    grads.append(np.concatenate([-var[k][1] / b, [0.0] * rb]))
                if self.robust:
                    vals.append(x[-1] - var[self.objective][0])
                    grads.append(np.concatenate([-var[self.objective][1], [1.0]]))
            else:  # outside the stable set: every RMS constraint reads as violated
                for _ in range(len(self.bounds) + rb):
                    vals.append(-1.0)
                    grads.append(np.zeros(n + rb))
            L = p.v @ Ks.ravel()
            phi = 1.0 + L
            pad = np.zeros((L.size, rb))
            if self.disk is not None:
                c, r = self.disk.center, self.disk.radius * (1.0 - _SAFETY)
                h = 1.0 - c * phi
                vals.append(r * r * np.abs(phi) ** 2 - np.abs(h) ** 2)
                gr = 2 * r * r * np.real(np.conj(phi)[:, None] * p.v) + 2 * c * np.real(
                    np.conj(h)[:, None] * p.v)
                grads.append(np.hstack([gr, pad]))
            if self.peak is not None:
                gam = self.peak * (1.0 - _SAFETY)
                vals.append(gam * gam * np.abs(phi) ** 2 - 1.0)
                grads.append(np.hstack([2 * gam * gam * np.real(np.conj(phi)[:, None] * p.v),
                                        pad]))
            if self.delay > 0:
                wd = p.wd * (1.0 + _SAFETY)
                vals.append(np.abs(phi) ** 2 - wd**2 * np.abs(L) ** 2)
                gr = 2 * np.real(np.conj(phi)[:, None] * p.v) - 2 * (wd**2)[:, None] * np.real(
                    np.conj(L)[:, None] * p.v)
                grads.append(np.hstack([gr, pad]))
            if self.radius is not None:
                v_r, g_r = _pole_constraints(p.loop, Ks, self.radius)
                vals.append(v_r)
                grads.append(np.hstack([g_r, np.zeros((v_r.size, rb))]))
        v = np.concatenate([np.atleast_1d(a) for a in vals]) if vals else np.zeros(0)
        g = np.vstack([np.atleast_2d(a) for a in grads]) if grads else np.zeros((0, n + rb))
        return v, self._columns(g)

    def cons(self, x: np.ndarray) -> np.ndarray:
        return self._pieces(x)[0]

    def cons_jac(self, x: np.ndarray) -> np.ndarray:
        return self._pieces(x)[1]


def _pole_constraints(loop: ScaledLoop, Ks: np.ndarray, radius: float) -> tuple[np.ndarray,
                                                                              np.ndarray]:
    """``radius - |z_i|`` (discrete) or ``-radius - Re s_i`` (continuous), with gradients."""
    A_cl = loop.A - loop.B @ Ks
    lam, V = np.linalg.eig(A_cl)
    U = np.linalg.inv(V).conj().T  # left eigenvectors, u_i^H V = e_i
    # d lambda_i / d K = -(u_i^H B) v_i^T / (u_i^H v_i), with u_i^H v_i = 1 here
    dlam = -(U.conj().T @ loop.B)[:, 0][:, None] * V.T
    if loop.period is None:
        return -radius - lam.real, -np.real(dlam)
    mod = np.abs(lam)
    return radius - mod, -np.real(np.conj(lam)[:, None] * dlam) / np.maximum(mod, 1e-300)[
        :, None]


def _dense_violations(search: _Search, x: np.ndarray) -> list[np.ndarray]:
    """Frequencies where a bound fails on a dense grid, per plant (empty: none)."""
    Ks = search._K(x)
    out = []
    for p in search.plants:
        probe = _Plant(p.loop)
        base = p.initial_grid()
        dense = np.unique(np.concatenate([np.logspace(math.log10(max(base[1], 1e-6)),
                                                      math.log10(base[:].max()), 8000),
                                          base]))
        probe.set_grid(dense, search.delay)
        L = probe.v @ Ks.ravel()
        phi = 1.0 + L
        bad = np.zeros(dense.size, dtype=bool)
        if search.disk is not None:
            bad |= np.abs(1.0 / phi - search.disk.center) > search.disk.radius * (1 - 1e-4)
        if search.peak is not None:
            bad |= 1.0 / np.abs(phi) > search.peak * (1 - 1e-4)
        if search.delay > 0:
            bad |= probe.wd * np.abs(L / phi) > 1 - 1e-4
        out.append(dense[bad])
    return out


def _refine(search: _Search, x0: np.ndarray) -> tuple[np.ndarray, str, int]:
    """SLSQP from ``x0``, refining each plant's grid where a dense check fails."""
    for p in search.plants:
        p.set_grid(p.initial_grid(), search.delay)
    x, message, nit = x0, "", 0
    for _ in range(_ROUNDS + 1):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            res = sopt.minimize(
                search.fun, x, jac=search.jac, method="SLSQP",
                constraints=[{"type": "ineq", "fun": search.cons, "jac": search.cons_jac}],
                options={"maxiter": 400, "ftol": 1e-10},
            )
        x, message, nit = res.x, str(res.message), nit + int(res.nit)
        missed = _dense_violations(search, x)
        if not any(m.size for m in missed):
            break
        for p, m in zip(search.plants, missed, strict=True):
            if m.size:
                p.set_grid(np.concatenate([p.w, m, m * 0.999, m * 1.001]), search.delay)
    return x, message, nit


# --------------------------------------------------------------------- results


@dataclasses.dataclass(frozen=True)
class MarginDesign:
    """Result of :func:`margin_h2_design`: a gain and everything checked about it.

    Attributes
    ----------
    K : ndarray
        Gain, shape (1, n_states), ``u = -K x`` (N per state unit), for the
        states of ``system``.
    period : float or None
        Controller period (s) the design is for; None: continuous.
    system : LinearSystem
        The nominal (continuous) plant.
    vertices : tuple of LinearSystem
        Further plants the design was made for (a polytope's vertices); empty
        for a nominal design.
    method : str
        ``"refined"`` or ``"lmi"``.
    floor : MarginFloor or None
        The margin floor imposed (None: none, a fragile design may result).
    disk : SensitivityDisk or None
        The sensitivity disk imposed (from the floor).
    rms : mapping
        Achieved RMS of :data:`~suspension_ocp.synthesis.covariance.QUANTITIES`
        on the nominal plant, at the sampling instants
        (:func:`~suspension_ocp.synthesis.covariance.sampled_closed_loop_rms`), SI.
    vertex_rms : tuple of mapping
        The same on each vertex.
    passive_rms : mapping
        The passive suspension's RMS values (``K = 0``), SI.
    bounds : mapping
        RMS bounds imposed (SI; ``inf``: none).
    margins : Margins
        :func:`~suspension_ocp.synthesis.margins.loop_margins` on the nominal loop.
    vertex_margins : tuple of Margins
        The same on each vertex.
    certificate : MarginCertificate
        Certified peaks and the margins they guarantee, nominal loop.
    vertex_certificates : tuple of MarginCertificate
        The same on each vertex.
    h2_bound : float
        A bound on the RMS body acceleration valid on every plant (m/s^2): for
        a robust design the common-Lyapunov certificate of
        :func:`~suspension_ocp.synthesis.margin_lmi.h2_bound_certificate`
        (then valid inside the polytope too), for one plant its exact value.
    objective : str
        The quantity minimised.
    objective_rms : float
        Its achieved RMS (SI), the worst over the plants of a robust design.
    meets_floor : bool
        Whether every plant's measured margins meet ``floor`` (True without a floor).
    status : str
        How the search ended.
    iterations : int
        SLSQP iterations (0 for ``"lmi"``).
    solve_time : float
        Wall time of the synthesis (s), checks excluded.
    roughness_gq, speed, road_psd : float
        The road: ``G_q(n0)`` (m^3), speed (m/s), road-velocity PSD (m^2/s^2 per Hz).
    """

    K: np.ndarray
    period: float | None
    system: LinearSystem
    vertices: tuple[LinearSystem, ...]
    method: str
    floor: MarginFloor | None
    disk: SensitivityDisk | None
    rms: Mapping[str, float]
    vertex_rms: tuple[Mapping[str, float], ...]
    passive_rms: Mapping[str, float]
    bounds: Mapping[str, float]
    margins: Margins
    vertex_margins: tuple[Margins, ...]
    certificate: MarginCertificate
    vertex_certificates: tuple[MarginCertificate, ...]
    h2_bound: float
    objective: str
    objective_rms: float
    meets_floor: bool
    status: str
    iterations: int
    solve_time: float
    roughness_gq: float
    speed: float
    road_psd: float

    def as_dict(self) -> dict[str, Any]:
        """The figures a designer checks, as plain floats (one JSON object of ``tune --json``).

        Keys: the RMS values ``rms_<quantity>`` (SI, nominal plant; a robust
        design adds ``worst_rms_body_accel`` over its plants), the measured margins
        ``gain_margin_db`` (the smaller of the two ways), ``gain_margin_upper_db``,
        ``gain_margin_lower_db``, ``phase_margin_deg``, ``delay_margin_ms``,
        ``disk_margin``, ``sensitivity_peak``, the worst over the plants of a
        robust design; the guaranteed ones ``guaranteed_<margin>`` (the
        certificate's); ``meets_floor``; ``K``; ``period_s``; ``h2_bound``.
        Infinite margins stay ``inf``.
        """
        ms = (self.margins, *self.vertex_margins)
        worst = {
            "gain_margin_upper_db": min(m.gain_margin_upper_db for m in ms),
            "gain_margin_lower_db": max(m.gain_margin_lower_db for m in ms),
            "phase_margin_deg": min(m.phase_margin_deg for m in ms),
            "delay_margin_ms": min(m.delay_margin_ms for m in ms),
            "disk_margin": min(m.disk_margin for m in ms),
            "sensitivity_peak": max(m.sensitivity_peak for m in ms),
        }
        gm = min(worst["gain_margin_upper_db"], -worst["gain_margin_lower_db"])
        cs = (self.certificate, *self.vertex_certificates)
        g = {
            "guaranteed_gain_margin_upper_db": min(c.guarantee.gain_margin_upper_db for c in cs),
            "guaranteed_gain_margin_lower_db": max(c.guarantee.gain_margin_lower_db for c in cs),
            "guaranteed_phase_margin_deg": min(c.guarantee.phase_margin_deg for c in cs),
            "guaranteed_delay_margin_ms": min(c.guarantee.delay_margin_ms for c in cs),
            "guaranteed_disk_margin": min(c.guarantee.disk_margin for c in cs),
        }
        rms = {f"rms_{k}": float(v) for k, v in self.rms.items()}
        if self.vertices:
            rms["worst_rms_body_accel"] = max(float(r["body_accel"]) for r in (
                self.rms, *self.vertex_rms))
        return {**rms, "gain_margin_db": gm, **worst, **g, "meets_floor": self.meets_floor,
                "h2_bound": self.h2_bound, "K": [float(k) for k in self.K.ravel()],
                "period_s": self.period, "method": self.method}

    def summary(self) -> str:
        """A few lines: RMS values against passive and bounds, margins measured and guaranteed."""
        where = "continuous" if self.period is None else f"sampled at {self.period * 1e3:g} ms"
        head = (f"margin-constrained H2 state feedback ({self.method}, {where}, "
                f"{len(self.vertices) + 1} plant(s)), u = -K x: "
                + ("meets the floor" if self.meets_floor else "BELOW THE FLOOR"))
        lines = [head, f"  {'quantity':<24}{'passive':>12}{'design':>12}{'bound':>12}  unit"]
        for k in QUANTITIES:
            b = self.bounds.get(k, math.inf)
            lines.append(f"  {k:<24}{self.passive_rms[k]:>12.4g}{self.rms[k]:>12.4g}"
                         f"{(f'{b:.4g}' if math.isfinite(b) else '-'):>12}  {QUANTITY_UNITS[k]}")
        if self.vertices:
            lines.append(f"  worst of the {len(self.vertices) + 1} plants: RMS {self.objective} "
                         f"{self.objective_rms:.4g} {QUANTITY_UNITS[self.objective]}; certified "
                         f"bound on the RMS body_accel of every plant {self.h2_bound:.4g} m/s^2")
        d = self.as_dict()
        lines.append(
            f"  margins: GM {d['gain_margin_lower_db']:+.2f} / {d['gain_margin_upper_db']:+.2f} dB"
            f", PM {d['phase_margin_deg']:.1f} deg, delay {d['delay_margin_ms']:.2f} ms, "
            f"disk {d['disk_margin']:.3f} (guaranteed: GM "
            f"{d['guaranteed_gain_margin_lower_db']:+.2f} / "
            f"{d['guaranteed_gain_margin_upper_db']:+.2f} dB, PM "
            f"{d['guaranteed_phase_margin_deg']:.1f} deg, delay "
            f"{d['guaranteed_delay_margin_ms']:.2f} ms)")
        lines.append("  K = [" + ", ".join(f"{k:.6g}" for k in self.K.ravel()) + "]")
        return "\n".join(lines)


# ------------------------------------------------------------------ the design


def _check_plants(sys: LinearSystem, vertices: Sequence[LinearSystem]) -> tuple[
        LinearSystem, ...]:
    if not isinstance(sys, LinearSystem) or sys.is_discrete:
        raise SuspensionOCPError(
            "sys must be a continuous LinearSystem (plant.linearize(), or with_actuator_lag of "
            f"it); got {type(sys).__name__}"
            + (" (discrete)" if isinstance(sys, LinearSystem) else "")
        )
    out = []
    for i, v in enumerate(vertices):
        if not isinstance(v, LinearSystem) or v.is_discrete or v.state_names != sys.state_names \
                or v.input_names != sys.input_names:
            raise SuspensionOCPError(
                f"vertices[{i}] must be a continuous LinearSystem with the states and input of "
                "sys (the same model at another vehicle)"
            )
        out.append(v)
    return tuple(out)


def margin_h2_design(
    sys: LinearSystem,
    *,
    roughness: str | float,
    speed: float,
    period: float | None,
    bounds: RMSBounds | None = None,
    floor: MarginFloor | None = DEFAULT_FLOOR,
    max_sensitivity_peak: float | None = None,
    min_decay_rate: float | None = None,
    vertices: Sequence[LinearSystem] = (),
    method: str = "refined",
    initial_gain: Any = None,
    objective: str = "body_accel",
    gain_states: Sequence[str] | None = None,
    solver: str = "CLARABEL",
) -> MarginDesign:
    """Minimum-RMS body acceleration state feedback meeting RMS bounds and a margin floor.

    See the module docstring for the formulation and the two methods.

    Parameters
    ----------
    sys : LinearSystem
        Continuous plant seen by the controller: the ideal-force car
        (``quarter_car(v).linearize()``) or the car behind the force loop
        (:func:`~suspension_ocp.synthesis.loop_plants.with_actuator_lag`).
    roughness : str or float
        ISO 8608 class or ``G_q(n0)`` (m^3).
    speed : float
        Vehicle speed (m/s).
    period : float or None
        Controller period (s) the gain is applied at (the simulator's ZOH
        timing); None for a continuous loop.
    bounds : RMSBounds, optional
        RMS bounds (default :meth:`RMSBounds.paper`, Table 4's vehicle); they
        hold on every plant.
    floor : MarginFloor or None
        Margin floor at the actuator (default: 6 dB, 45 deg, 5 ms); None
        imposes none (the result may be fragile).
    max_sensitivity_peak : float, optional
        Also bound ``|S| <= gamma`` (-), ``> 1``.
    min_decay_rate : float, optional
        Smallest decay rate of the closed-loop poles (1/s); discrete poles
        inside ``|z| < exp(-rate T)``.
    vertices : sequence of LinearSystem
        Further plants (same states and input, another vehicle each, e.g.
        :meth:`~suspension_ocp.synthesis.loop_plants.VehiclePolytope.plants`)
        on which every constraint must hold; the worst acceleration is minimised.
    method : {"refined", "lmi"}
        See the module docstring.
    initial_gain : array_like, optional
        Starting gain of the ``"refined"`` search (``u = -K x``); default 0.
    objective : str
        The quantity minimised, one of
        :data:`~suspension_ocp.synthesis.covariance.QUANTITIES` (default the
        body acceleration; ``"refined"`` only); its bound, if any, is not imposed.
    gain_states : sequence of str, optional
        The states the gain may use (names of ``sys.state_names``, units
        optional); the other entries of ``K`` are held at 0. Default: all. For
        the car behind the force loop, the four car states alone: a gain on
        the lagged force itself relies on the lag model at high frequency,
        where the real force loop (which feeds the demand forward) differs.
    solver : str
        cvxpy SDP solver of the LMIs.

    Returns
    -------
    MarginDesign

    Raises
    ------
    InfeasibleDesignError
        If no design meeting the bounds and the margin bounds was found; the
        message gives what the search reached.
    """
    if method not in METHODS:
        raise SuspensionOCPError(f"method must be one of {', '.join(METHODS)}; got {method!r}")
    if objective not in QUANTITIES or (method == "lmi" and objective != "body_accel"):
        raise SuspensionOCPError(
            f"objective must be one of {', '.join(QUANTITIES)} (method 'lmi': body_accel "
            f"only); got {objective!r}"
        )
    verts = _check_plants(sys, vertices)
    if period is not None:
        period = check_number("period", period, "s")
    if floor is not None and not isinstance(floor, MarginFloor):
        raise SuspensionOCPError(
            f"floor must be a MarginFloor (or None: no floor); got {type(floor).__name__}"
        )
    peak = None if max_sensitivity_peak is None else SensitivityDisk.sensitivity_peak(
        max_sensitivity_peak).radius
    decay = None if min_decay_rate is None else check_number("min_decay_rate", min_decay_rate,
                                                             "1/s")
    limits = resolve_bounds(bounds).as_dict()
    if gain_states is None:
        free = np.arange(sys.n_states)
    else:
        if isinstance(gain_states, str) or not len(gain_states):
            raise SuspensionOCPError(
                "gain_states must be a non-empty sequence of state names; got "
                f"{gain_states!r}; states: {', '.join(sys.state_names)}"
            )
        free = np.unique([sys.state_index(name) for name in gain_states])
    s0 = road_velocity_psd(roughness, speed)
    nominal = ScaledLoop.build(sys, period, s0)
    loops = [nominal] + [ScaledLoop.build(v, period, s0, reference=nominal) for v in verts]
    disk = None if floor is None else floor.sensitivity_disk()
    delay = 0.0 if floor is None else floor.delay_margin_ms * 1e-3
    t0 = time.perf_counter()
    if method == "lmi":
        K, obj, _, status = lmi_margin_gain(loops, bounds=limits, disk=disk,
                                             sensitivity_peak=peak, delay=delay,
                                             decay_rate=decay, free=free, solver=solver)
        if K is None:
            raise InfeasibleDesignError(
                f"the common-Lyapunov LMI has no solution (status {status}) for these bounds "
                "and margins; it is conservative: try method='refined'"
            )
        iterations = 0
    else:
        K, status, iterations = _refined_gain(loops, limits, disk, peak, delay, decay,
                                              initial_gain, objective, free)
    solve_time = time.perf_counter() - t0
    return _checked(sys, verts, loops, K, period=period, method=method, floor=floor, disk=disk,
                    peak=peak, delay=delay, limits=limits, roughness=roughness, speed=speed,
                    road_psd=s0, status=status, iterations=iterations, solve_time=solve_time,
                    solver=solver, objective=objective)


def _refined_gain(loops: list[ScaledLoop], limits: Mapping[str, float],
                  disk: SensitivityDisk | None, peak: float | None, delay: float,
                  decay: float | None, initial_gain: Any, objective: str,
                  free: np.ndarray) -> tuple[np.ndarray, str, int]:
    nominal = loops[0]
    n = nominal.A.shape[0]
    if initial_gain is None:
        Ks0 = np.zeros((1, n))
    else:
        K0 = np.asarray(initial_gain, dtype=float).reshape(1, -1)
        if K0.shape != (1, n) or not np.all(np.isfinite(K0)):
            raise SuspensionOCPError(
                f"initial_gain must be a finite gain of shape (1, {n}) for u = -K x; got "
                f"shape {K0.shape}"
            )
        Ks0 = nominal.from_si(K0)
        Ks0[0, np.setdiff1d(np.arange(n), free)] = 0.0
    if not all(lp.stable(Ks0) for lp in loops):
        raise SuspensionOCPError("initial_gain must stabilise every plant (start from 0: the "
                                 "passive suspension)")
    radius = None
    if decay is not None:
        radius = decay if nominal.period is None else math.exp(-decay * nominal.period)
    scaled = {k: (b / nominal.s_z[k]) ** 2 for k, b in limits.items()
              if math.isfinite(b) and k != objective}
    search = _Search([_Plant(lp) for lp in loops], objective, scaled, disk, peak, delay, radius,
                     free)
    x0 = Ks0.ravel()[free]
    if search.robust:
        x0 = np.concatenate([x0, [max(_variances(lp, Ks0, [objective])[objective][0]
                                      for lp in loops)]])
    x, message, nit = _refine(search, x0)
    return nominal.to_si(search._K(x)), message, nit


def _checked(sys: LinearSystem, verts: tuple[LinearSystem, ...], loops: list[ScaledLoop],
             K: np.ndarray, *, period: float | None, method: str, floor: MarginFloor | None,
             disk: SensitivityDisk | None, peak: float | None, delay: float,
             limits: Mapping[str, float], roughness: str | float, speed: float,
             road_psd: float, status: str, iterations: int, solve_time: float,
             solver: str, objective: str) -> MarginDesign:
    """Independent checks of a gain on every plant; raise if it misses a requirement."""
    road = dict(roughness=roughness, speed=speed)
    plants = (sys, *verts)
    if not all(lp.stable(lp.from_si(K)) for lp in loops):
        raise InfeasibleDesignError(
            f"the search ({status}) ended on a gain that does not stabilise every plant; "
            "no design meets these bounds and margins from this start"
        )
    rms = [sampled_closed_loop_rms(p, K, period=period, **road) for p in plants]
    misses = [f"RMS {k} {r[k]:.4g} {QUANTITY_UNITS[k]} > bound {limits[k]:.4g}"
              for r in rms for k in limits if k != objective and r[k] > limits[k] * (1 + 1e-3)]
    if misses:
        raise InfeasibleDesignError(
            f"the search ({status}) found no gain meeting the RMS bounds with these margins: "
            + "; ".join(misses) + "; relax a bound or the margin floor"
        )
    margins = [loop_margins(p, K, period=period) for p in plants]
    certs = [certify_margins(p, K, period=period, road_psd=road_psd, disk=disk, delay=delay,
                             solver=solver) for p in plants]
    zero = np.zeros((1, sys.n_states))
    passive = sampled_closed_loop_rms(sys, zero, period=period, **road)
    meets = floor is None or all(floor.met_by(m) for m in margins)
    K = np.array(K)
    K.setflags(write=False)
    return MarginDesign(
        K=K, period=period, system=sys, vertices=verts, method=method, floor=floor, disk=disk,
        rms=rms[0], vertex_rms=tuple(rms[1:]), passive_rms=passive, bounds=dict(limits),
        margins=margins[0], vertex_margins=tuple(margins[1:]), certificate=certs[0],
        vertex_certificates=tuple(certs[1:]),
        # one plant: its exact RMS (Lyapunov) is the bound; several: one certificate for all
        h2_bound=(h2_bound_certificate(loops, K, solver=solver) if verts
                  else rms[0]["body_accel"]),
        objective=objective, objective_rms=max(r[objective] for r in rms),
        meets_floor=bool(meets),
        status=status, iterations=iterations, solve_time=solve_time,
        roughness_gq=road_roughness(roughness) if isinstance(roughness, str) else float(
            roughness),
        speed=float(speed), road_psd=road_psd,
    )

