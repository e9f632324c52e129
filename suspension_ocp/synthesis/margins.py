"""Classical and disk stability margins of a suspension loop, broken at the actuator.

The loop is broken at the force command (the plant input ``F_u``). With the
controller ``u = C(s) y`` (or ``u = -K x`` for full-state feedback) the loop
transfer function in the negative-feedback convention is::

    L(s) = -C(s) G_yu(s)          (static state feedback: L(s) = K (sI - A)^-1 B)

so the closed loop is stable when ``1 + L`` has no zeros in the right half
plane, ``S = 1 / (1 + L)`` is the input sensitivity and ``T = L / (1 + L)`` the
complementary sensitivity.

Margins reported (:class:`Margins`):

* gain margins (dB), upper and lower: the loop gain can be multiplied by any
  ``k`` in ``(k_lo, k_hi)`` with the closed loop staying stable; ``k`` crosses
  a stability boundary where ``1 + k L(jw) = 0``, i.e. at the phase crossovers
  (``L(jw)`` real and negative) with ``k = -1 / L(jw)``;
* phase margin (deg): ``PM_i = 180 + angle L(jw_c)`` (in (-180, 180]) at
  the gain crossovers ``|L(jw_c)| = 1``; reported is the ``PM_i`` of smallest
  magnitude, as a magnitude when the closed loop is stable (a phase lead of
  that size destabilises as surely as a lag: with lightly damped plant modes
  ``|L|`` crosses 1 several times and some crossings sit in the upper half
  plane), signed (negative: unstable) otherwise, like ``control.stability_margins``;
* delay margin (s): the smallest ``PM_i / w_c,i`` (PM in rad, taken in
  ``[0, 2 pi)``), the pure input delay that first puts ``L e^{-s tau}``
  through -1;
* sensitivity peak ``Ms = max |S(jw)|`` (``1 / Ms`` is the distance from the
  Nyquist curve to -1);
* symmetric disk margin (skew ``sigma = 0``, Seiler, Packard and Gahinet 2020):
  the loop tolerates every simultaneous gain/phase perturbation ``f`` in the
  disk ``D(alpha) = {(1 + delta/2) / (1 - delta/2) : |delta| < alpha}``.
  ``1 + L f = 0`` with ``f = (1 + delta/2)/(1 - delta/2)`` gives
  ``(1 - delta/2) + L (1 + delta/2) = 0``, i.e.
  ``delta = -2 (1 + L) / (L - 1) = 2 / (S - T)`` because
  ``S - T = (1 - L) / (1 + L)``. The smallest destabilising ``|delta|`` is
  therefore ``alpha = 2 / max_w |S(jw) - T(jw)|`` (equivalently
  ``1 / ||S - I/2||_inf``). Its gain margin is ``(1 + alpha/2) / (1 - alpha/2)``
  either way (in dB, lower = -upper) and its phase margin ``2 atan(alpha / 2)``.

Frequencies come from a dense logarithmic sweep around the loop's poles,
refined by ``scipy.optimize.brentq`` on each crossover and by bounded scalar
maximisation around each peak. For a discrete controller (``period`` given)
the plant is discretised with a zero-order hold at that period and the loop is
evaluated on the unit circle, ``z = exp(j w period)``, up to the Nyquist
frequency. A plant output with feedthrough from the force (body acceleration)
is then measured with the previous command, as in the simulator
(``y_k = C x_k + D u_{k-1}``).
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import scipy.optimize as sopt

from ..exceptions import ControllerError, SuspensionOCPError
from ..models.linear import LinearSystem, resolvent
from ..params import VehicleParams
from ..validation import check_number
from .closed_loop import loop_transfer

__all__ = [
    "Margins",
    "loop_margins",
    "margin_check",
    "MarginRow",
    "MarginTable",
    "robust_margins",
]

_N_GRID = 4000  # log-spaced sweep points before refinement


@dataclasses.dataclass(frozen=True)
class Margins:
    """Stability margins of a loop broken at the actuator input.

    Attributes
    ----------
    gain_margin_upper_db : float
        Largest gain increase tolerated (dB, >= 0); ``inf`` if none destabilises.
    gain_margin_lower_db : float
        Largest gain reduction tolerated (dB, <= 0); ``-inf`` if the loop may
        be opened completely.
    phase_margin_deg : float
        Smallest phase rotation (lag or lead) that destabilises the loop, from
        the gain crossovers (deg); ``inf`` if ``|L| < 1`` everywhere.
    delay_margin_ms : float
        Smallest input delay that destabilises the loop (ms: the unit of every
        delay margin of the package, bounds and CLI included); 0 if unstable.
    disk_margin : float
        Symmetric disk margin ``alpha = 2 / ||S - T||_inf``.
    disk_gain_margin_db : float
        Disk-based gain margin ``20 log10((1 + alpha/2) / (1 - alpha/2))`` (dB), either way.
    disk_phase_margin_deg : float
        Disk-based phase margin ``2 atan(alpha / 2)`` (deg).
    sensitivity_peak : float
        ``Ms = max |S(jw)|``.
    upper_gain_frequency, lower_gain_frequency : float
        Phase-crossover frequencies (rad/s, where ``L`` is real and negative) at
        which the upper and lower gain margins are attained (NaN if none).
    gain_crossover_frequency : float
        Gain-crossover frequency (rad/s, ``|L| = 1``) of the phase margin (NaN if none).
    sensitivity_peak_frequency, disk_frequency : float
        Frequencies (rad/s) of ``Ms`` and of the disk margin.
    closed_loop_stable : bool
        Whether the nominal closed loop is stable (margins are meaningful only then).
    closed_loop_poles : ndarray
        Closed-loop eigenvalues (1/s continuous, z discrete).
    period : float or None
        Sampling period (s) of a discrete loop; ``None`` for continuous time.
    loop : str
        Where the loop is broken, and on which plant.
    """

    gain_margin_upper_db: float
    gain_margin_lower_db: float
    phase_margin_deg: float
    delay_margin_ms: float
    disk_margin: float
    disk_gain_margin_db: float
    disk_phase_margin_deg: float
    sensitivity_peak: float
    upper_gain_frequency: float
    lower_gain_frequency: float
    gain_crossover_frequency: float
    sensitivity_peak_frequency: float
    disk_frequency: float
    closed_loop_stable: bool
    closed_loop_poles: np.ndarray
    period: float | None = None
    loop: str = "plant input"

    def as_dict(self) -> dict[str, Any]:
        """Scalar fields as a plain dict (no pole array)."""
        d = dataclasses.asdict(self)
        d.pop("closed_loop_poles")
        return d

    def summary(self) -> str:
        """Human-readable table (what ``suspension-ocp margins`` prints)."""
        kind = "continuous" if self.period is None else f"discrete, T = {self.period:g} s"
        rows = [
            f"loop broken at the {self.loop} ({kind}); closed loop "
            + ("stable" if self.closed_loop_stable else "UNSTABLE"),
            f"  gain margin        {self.gain_margin_lower_db:+8.2f} dB / "
            f"{self.gain_margin_upper_db:+8.2f} dB (phase crossovers "
            f"{_freq(self.lower_gain_frequency)} / {_freq(self.upper_gain_frequency)} rad/s)",
            f"  phase margin       {self.phase_margin_deg:8.2f} deg (gain crossover "
            f"{_freq(self.gain_crossover_frequency)} rad/s)",
            f"  delay margin       {self.delay_margin_ms:8.3f} ms",
            f"  sensitivity peak   {self.sensitivity_peak:8.3f} at "
            f"{self.sensitivity_peak_frequency:.4g} rad/s",
            f"  disk margin        {self.disk_margin:8.3f} (+/-{self.disk_gain_margin_db:.2f} dB, "
            f"+/-{self.disk_phase_margin_deg:.2f} deg)",
        ]
        return "\n".join(rows)


def _freq(w: float) -> str:
    """A crossover frequency for the summary; ``none`` where the margin has none."""
    return "none" if math.isnan(w) else f"{w:.4g}"


# ------------------------------------------------------------------- the loop


@dataclasses.dataclass(frozen=True)
class _Loop:
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: float
    period: float | None

    def response(self, w: np.ndarray) -> np.ndarray:
        """L at frequencies ``w`` (rad/s), complex array."""
        w = np.atleast_1d(np.asarray(w, dtype=float))
        s = 1j * w if self.period is None else np.exp(1j * w * self.period)
        n = self.A.shape[0]
        if n == 0:
            return np.full(w.shape, self.D, dtype=complex)
        x = resolvent(self.A, self.B, s)
        return (self.C[None] @ x)[:, 0, 0] + self.D

    def closed_loop(self) -> np.ndarray:
        if abs(1.0 + self.D) < 1e-12:
            raise ControllerError(
                "the loop is not well posed: 1 + L(inf) = 0 (controller feedthrough times "
                "plant feedthrough is -1); change the controller's D"
            )
        return self.A - self.B @ self.C / (1.0 + self.D)


def _loop_from(L: LinearSystem) -> _Loop:
    return _Loop(np.asarray(L.A), np.asarray(L.B), np.asarray(L.C), float(L.D[0, 0]), L.period)


# --------------------------------------------------------------------- margins


def _grid(loop: _Loop, frequencies: Any) -> np.ndarray:
    if frequencies is not None:
        w = np.unique(np.asarray(frequencies, dtype=float).ravel())
        if w.size < 2 or not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise SuspensionOCPError(
                "frequencies must hold at least two finite values > 0 rad/s; got "
                f"{w.size} values"
            )
        return w
    poles = np.concatenate([np.linalg.eigvals(loop.A), np.linalg.eigvals(loop.closed_loop())])
    if loop.period is not None:
        poles = np.log(poles[np.abs(poles) > 1e-300].astype(complex)) / loop.period
    mag = np.abs(poles)
    mag = mag[mag > 1e-9]
    lo = 1e-3 * (mag.min() if mag.size else 1.0)
    hi = 1e3 * (mag.max() if mag.size else 1.0)
    if loop.period is not None:
        hi = math.pi / loop.period
        lo = min(lo, 1e-3 * hi)
    w = np.logspace(math.log10(lo), math.log10(hi), _N_GRID)
    # resolve lightly damped modes: their natural frequencies and neighbours
    extra = np.abs(poles.imag[np.abs(poles.imag) > 0])
    extra = np.concatenate([extra * f for f in (0.999, 1.0, 1.001)])
    w = np.unique(np.concatenate([w, extra[(extra > lo) & (extra < hi)]]))
    if loop.period is not None:
        w = w[w < hi * (1 - 1e-9)]
    return w


def _roots(f: Callable[[float], float], w: np.ndarray, vals: np.ndarray) -> list[float]:
    out = []
    sgn = np.sign(vals)
    for i in np.flatnonzero(sgn[:-1] * sgn[1:] < 0):
        try:
            out.append(sopt.brentq(f, w[i], w[i + 1], xtol=1e-14 * w[i], rtol=1e-13))
        except ValueError:  # pragma: no cover - sign change vanished on refinement
            continue
    out += [float(w[i]) for i in np.flatnonzero(vals == 0)]
    return out


def _peak(f: Callable[[np.ndarray], np.ndarray], w: np.ndarray, vals: np.ndarray,
          n_best: int = 3) -> tuple[float, float]:
    """Maximum of ``f`` over the grid, refined around its best local maxima."""
    best_v, best_w = float(vals.max()), float(w[int(np.argmax(vals))])
    interior = np.flatnonzero((vals[1:-1] >= vals[:-2]) & (vals[1:-1] >= vals[2:])) + 1
    for i in interior[np.argsort(vals[interior])[::-1][:n_best]]:
        lo, hi = math.log(w[i - 1]), math.log(w[i + 1])
        res = sopt.minimize_scalar(lambda lw: -float(f(np.array([math.exp(lw)]))[0]),
                                   bounds=(lo, hi), method="bounded",
                                   options={"xatol": 1e-10})
        if -res.fun > best_v:
            best_v, best_w = float(-res.fun), float(math.exp(res.x))
    return best_v, best_w


def loop_margins(
    plant: LinearSystem,
    controller: Any,
    *,
    period: float | None = None,
    frequencies: Sequence[float] | np.ndarray | None = None,
    measurements: Sequence[str] | None = None,
    loop: str | None = None,
) -> Margins:
    """Gain, phase, delay and disk margins and ``Ms`` with the loop broken at the plant input.

    Parameters
    ----------
    plant : LinearSystem
        Linearised plant with one input, e.g. ``quarter_car().linearize()``
        (broken at the force) or the hydraulic plant linearised at its
        operating point (broken at the spool command); or a discrete plant
        such as the hydraulic plant closed by its force loop (broken at the
        force demand), used at its own period.
    controller : LinearSystem, array_like or tuple
        A linear controller (see
        :func:`~suspension_ocp.synthesis.closed_loop.as_linear_controller`):
        a ``LinearSystem`` from plant outputs to the plant input, continuous or
        discrete (``Controller.linearize()``, at its operating point); a static
        full-state gain ``K``, ``u = -K x``; or an ``(A, B, C, D)`` tuple.
    period : float, optional
        Sampling period (s) of a static gain or a tuple controller; the plant
        is then discretised with a zero-order hold.
    frequencies : array_like, optional
        Sweep grid (rad/s); default: 4000 log-spaced points spanning the loop's
        poles (up to the Nyquist frequency for discrete loops).
    measurements : sequence of str, optional
        Plant outputs read by an ``(A, B, C, D)`` controller.
    loop : str, optional
        Where the loop is broken and on which plant, for the summary; default
        the plant's input label.

    Returns
    -------
    Margins
    """
    L_sys = loop_transfer(plant, controller, period=period, measurements=measurements)
    where = loop or f"input {plant.input_names[0]}"
    loop = _loop_from(L_sys)
    A_cl = loop.closed_loop()
    poles = np.linalg.eigvals(A_cl)
    stable = bool(np.all(np.abs(poles) < 1.0) if loop.period is not None
                  else np.all(poles.real < 0))
    w = _grid(loop, frequencies)
    L = loop.response(w)

    def L1(x: float) -> complex:
        return complex(loop.response(np.array([x]))[0])

    # phase crossovers: Im L = 0 with Re L < 0, plus the real end points
    real_points: list[tuple[float, float]] = []
    for wc in _roots(lambda x: L1(x).imag, w, L.imag):
        val = L1(wc)
        if abs(val.imag) <= 1e-6 * max(abs(val), 1e-300):  # not a pole-induced sign flip
            real_points.append((wc, val.real))
    # L is real at w = 0 and at w = inf (continuous) or the Nyquist frequency (discrete)
    ends = []
    try:
        z0 = np.eye(loop.A.shape[0]) if loop.period is not None else np.zeros_like(loop.A)
        l0 = float((loop.C @ np.linalg.solve(z0 - loop.A, loop.B))[0, 0]) + loop.D \
            if loop.A.size else loop.D
        ends.append((0.0, l0))
    except np.linalg.LinAlgError:  # integrator in the loop: L(0) is infinite
        pass
    if loop.period is None:
        ends.append((math.inf, loop.D))
    else:
        ends.append((math.pi / loop.period, L1(math.pi / loop.period).real))
    real_points += ends
    k_hi, k_lo, w_hi, w_lo = math.inf, 0.0, math.nan, math.nan
    for wc, re in real_points:
        if re < 0:
            k = -1.0 / re
            if 1.0 < k < k_hi:
                k_hi, w_hi = k, wc
            elif k_lo < k < 1.0:
                k_lo, w_lo = k, wc
    gm_up = 20 * math.log10(k_hi) if math.isfinite(k_hi) else math.inf
    gm_lo = 20 * math.log10(k_lo) if k_lo > 0 else -math.inf

    # gain crossovers: phase and delay margins
    mag = np.abs(L)
    crossings = _roots(lambda x: math.log(abs(L1(x))), w, np.log(np.maximum(mag, 1e-300)))
    pm, w_pm, delay = math.inf, math.nan, math.inf
    for wc in crossings:
        phi = math.atan2((-L1(wc)).imag, (-L1(wc)).real)  # 180 deg + angle L, in (-pi, pi]
        if abs(math.degrees(phi)) < abs(pm):
            pm, w_pm = math.degrees(phi), wc
        delay = min(delay, (phi % (2 * math.pi)) / wc)
    if stable:
        pm = abs(pm)  # a lead of |PM| destabilises as surely as a lag
    if loop.period is None and abs(loop.D) >= 1.0:
        delay = 0.0  # |L(inf)| >= 1: any delay spins L around -1 at high frequency
    if not stable:
        delay = 0.0

    def s_mag(x: np.ndarray) -> np.ndarray:
        return 1.0 / np.abs(1.0 + loop.response(x))

    def st_mag(x: np.ndarray) -> np.ndarray:
        Lx = loop.response(x)
        return np.abs((1.0 - Lx) / (1.0 + Lx))

    ms, w_ms = _peak(s_mag, w, 1.0 / np.abs(1.0 + L))
    st, w_st = _peak(st_mag, w, np.abs((1.0 - L) / (1.0 + L)))
    for we, le in ends:
        if abs(1.0 + le) > 0:
            if 1.0 / abs(1.0 + le) > ms:
                ms, w_ms = 1.0 / abs(1.0 + le), we
            if abs((1.0 - le) / (1.0 + le)) > st:
                st, w_st = abs((1.0 - le) / (1.0 + le)), we
    alpha = 2.0 / st
    if alpha < 2.0:
        dgm = 20 * math.log10((1 + alpha / 2) / (1 - alpha / 2))
    else:
        dgm = math.inf
    dpm = math.degrees(2 * math.atan(alpha / 2))
    return Margins(
        gain_margin_upper_db=gm_up,
        gain_margin_lower_db=gm_lo,
        phase_margin_deg=pm,
        delay_margin_ms=1e3 * delay,
        disk_margin=alpha,
        disk_gain_margin_db=dgm,
        disk_phase_margin_deg=dpm,
        sensitivity_peak=ms,
        upper_gain_frequency=w_hi,
        lower_gain_frequency=w_lo,
        gain_crossover_frequency=w_pm,
        sensitivity_peak_frequency=w_ms,
        disk_frequency=w_st,
        closed_loop_stable=stable,
        closed_loop_poles=np.sort_complex(poles),
        period=loop.period,
        loop=where,
    )


def margin_check(
    margins: Margins,
    *,
    min_gain_margin_db: float | None,
    min_phase_margin_deg: float | None,
    min_delay_margin_ms: float | None,
    max_sensitivity_peak: float | None = None,
) -> list[str]:
    """Violations of margin requirements, one message per violated margin.

    Parameters
    ----------
    margins : Margins
        From :func:`loop_margins`.
    min_gain_margin_db : float or None
        Required gain margin (dB, >= 0) both ways: the upper margin must be at
        least this and the lower at most its negative. ``None`` skips the check.
    min_phase_margin_deg : float or None
        Required phase margin (deg, >= 0).
    min_delay_margin_ms : float or None
        Required delay margin (ms, >= 0).
    max_sensitivity_peak : float or None
        Largest acceptable ``Ms`` (>= 1).

    Returns
    -------
    list of str
        Empty when every requirement holds. Each message names the margin, its
        value and its bound.

    Raises
    ------
    SuspensionOCPError
        For a bound that is not a finite number in its range (a NaN bound would
        otherwise pass every check).
    """
    if not isinstance(margins, Margins):
        raise SuspensionOCPError(
            f"margins must be a Margins (from loop_margins); got {type(margins).__name__}"
        )
    for name, value, unit, lo in (
        ("min_gain_margin_db", min_gain_margin_db, "dB", 0.0),
        ("min_phase_margin_deg", min_phase_margin_deg, "deg", 0.0),
        ("min_delay_margin_ms", min_delay_margin_ms, "ms", 0.0),
        ("max_sensitivity_peak", max_sensitivity_peak, "", 1.0),
    ):
        if value is not None:
            check_number(name, value, unit, minimum=lo, strict=False,
                         fix="pass a finite bound, or None to skip the check")
    out = []
    if not margins.closed_loop_stable:
        worst = max(margins.closed_loop_poles, key=lambda p: abs(p) if margins.period else p.real)
        out.append(f"closed loop is unstable (pole {worst:.4g}); every margin is void")
    if min_gain_margin_db is not None:
        if margins.gain_margin_upper_db < min_gain_margin_db:
            out.append(
                f"upper gain margin {margins.gain_margin_upper_db:.3g} dB is below the "
                f"required {min_gain_margin_db:g} dB"
            )
        if margins.gain_margin_lower_db > -min_gain_margin_db:
            out.append(
                f"lower gain margin {margins.gain_margin_lower_db:.3g} dB is above the "
                f"required {-min_gain_margin_db:g} dB (the loop must tolerate a gain reduction "
                f"of {min_gain_margin_db:g} dB)"
            )
    if min_phase_margin_deg is not None and margins.phase_margin_deg < min_phase_margin_deg:
        out.append(
            f"phase margin {margins.phase_margin_deg:.3g} deg is below the required "
            f"{min_phase_margin_deg:g} deg"
        )
    if min_delay_margin_ms is not None and margins.delay_margin_ms < min_delay_margin_ms:
        out.append(
            f"delay margin {margins.delay_margin_ms:.4g} ms is below the required "
            f"{min_delay_margin_ms:g} ms"
        )
    if max_sensitivity_peak is not None and margins.sensitivity_peak > max_sensitivity_peak:
        out.append(
            f"sensitivity peak Ms {margins.sensitivity_peak:.4g} is above the allowed "
            f"{max_sensitivity_peak:g}"
        )
    return out


# ------------------------------------------------------------------ robustness


@dataclasses.dataclass(frozen=True)
class MarginRow:
    """One operating point of :func:`robust_margins`.

    Attributes
    ----------
    sprung_mass_factor : float
        ``m_s`` of this row over the nominal ``m_s`` (-).
    sprung_mass : float
        ``m_s`` of this row (kg).
    speed : float
        Vehicle speed (m/s).
    margins : Margins
        The margins at this operating point.
    """

    sprung_mass_factor: float
    sprung_mass: float
    speed: float
    margins: Margins


@dataclasses.dataclass(frozen=True)
class MarginTable:
    """Margins over payload (sprung-mass factor) and speed.

    Attributes
    ----------
    rows : tuple of MarginRow
    """

    rows: tuple[MarginRow, ...]

    _FIELDS = (
        "gain_margin_lower_db",
        "gain_margin_upper_db",
        "phase_margin_deg",
        "delay_margin_ms",
        "disk_margin",
        "sensitivity_peak",
    )

    def worst(self) -> dict[str, float]:
        """Worst value of each margin over the table (gain margins: closest to 0 dB)."""
        m = [r.margins for r in self.rows]
        return {
            "gain_margin_lower_db": max(x.gain_margin_lower_db for x in m),
            "gain_margin_upper_db": min(x.gain_margin_upper_db for x in m),
            "phase_margin_deg": min(x.phase_margin_deg for x in m),
            "delay_margin_ms": min(x.delay_margin_ms for x in m),
            "disk_margin": min(x.disk_margin for x in m),
            "sensitivity_peak": max(x.sensitivity_peak for x in m),
            "all_stable": float(all(x.closed_loop_stable for x in m)),
        }

    def to_csv(self, path: str | Path) -> Path:
        """One row per operating point; units in the header.

        Parameters
        ----------
        path : str or Path
            CSV file to write.

        Returns
        -------
        Path
        """
        path = Path(path)
        with path.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(["sprung_mass_factor", "sprung_mass [kg]", "speed [m/s]", "stable",
                        "gain_margin_lower [dB]", "gain_margin_upper [dB]",
                        "phase_margin [deg]", "delay_margin [ms]", "disk_margin",
                        "sensitivity_peak"])
            for r in self.rows:
                m = r.margins
                w.writerow([r.sprung_mass_factor, r.sprung_mass, r.speed, m.closed_loop_stable]
                           + [repr(float(getattr(m, f))) for f in self._FIELDS])
        return path

    def summary(self) -> str:
        """Plain-text table."""
        lines = [f"{'m_s factor':>10}{'v (m/s)':>9}{'GM- (dB)':>10}{'GM+ (dB)':>10}"
                 f"{'PM (deg)':>10}{'DM (ms)':>10}{'disk':>8}{'Ms':>8}"]
        for r in self.rows:
            m = r.margins
            lines.append(
                f"{r.sprung_mass_factor:>10.3g}{r.speed:>9.3g}{m.gain_margin_lower_db:>10.2f}"
                f"{m.gain_margin_upper_db:>10.2f}{m.phase_margin_deg:>10.2f}"
                f"{m.delay_margin_ms:>10.3f}{m.disk_margin:>8.3f}{m.sensitivity_peak:>8.3f}"
                + ("" if m.closed_loop_stable else "  UNSTABLE")
            )
        return "\n".join(lines)


def robust_margins(
    build_design: Callable[[VehicleParams, float], tuple[LinearSystem, Any]],
    *,
    sprung_mass_factors: Sequence[float] = (0.7, 0.85, 1.0, 1.15, 1.3),
    speeds: Sequence[float] = (5 / 3.6, 15 / 3.6, 25 / 3.6, 35 / 3.6, 10.0),
    vehicle: VehicleParams | None = None,
    period: float | None = None,
) -> MarginTable:
    """Margins over payload and speed.

    For each sprung-mass factor ``f`` and speed ``v``, ``build_design(vehicle_f, v)``
    with ``vehicle_f = replace(vehicle, sprung_mass=f * m_s)`` returns
    ``(plant, controller)`` for :func:`loop_margins`. To check a fixed design
    against payload changes, return the perturbed plant with the nominal
    controller; to check a design procedure, redesign inside.

    Parameters
    ----------
    build_design : callable
        ``(VehicleParams, speed [m/s]) -> (LinearSystem, controller)``.
    sprung_mass_factors : sequence of float
        Multipliers of ``m_s`` (> 0); default 0.7 .. 1.3 (empty to full payload).
    speeds : sequence of float
        Speeds (m/s) > 0; default the paper's 5, 15, 25, 35 km/h (Figure 8) and 10 m/s.
    vehicle : VehicleParams, optional
        Nominal vehicle (default: the paper's).
    period : float, optional
        Sampling period passed to :func:`loop_margins`.

    Returns
    -------
    MarginTable
    """
    if not callable(build_design):
        raise SuspensionOCPError(
            f"build_design must be a callable (VehicleParams, speed) -> (plant, controller); "
            f"got {type(build_design).__name__}"
        )
    base = VehicleParams.paper() if vehicle is None else vehicle
    rows = []
    for f in sprung_mass_factors:
        if not (isinstance(f, (int, float)) and math.isfinite(f) and f > 0):
            raise SuspensionOCPError(f"sprung_mass_factors must be numbers > 0; got {f!r}")
        veh = dataclasses.replace(base, sprung_mass=f * base.sprung_mass)
        for v in speeds:
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise SuspensionOCPError(f"speeds must be numbers > 0 m/s; got {v!r}")
            out = build_design(veh, float(v))
            if not (isinstance(out, tuple) and len(out) == 2):
                raise SuspensionOCPError(
                    "build_design must return a (plant LinearSystem, controller) tuple; got "
                    f"{type(out).__name__}"
                )
            plant, ctrl = out
            rows.append(MarginRow(float(f), veh.sprung_mass, float(v),
                                  loop_margins(plant, ctrl, period=period)))
    return MarginTable(rows=tuple(rows))

