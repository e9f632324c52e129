"""A margin floor, and the frequency-domain bounds that guarantee it.

A design meets the floor (:class:`MarginFloor`: gain margin both ways, phase
margin, delay margin at the actuator, as
:func:`~suspension_ocp.synthesis.margins.loop_margins` measures them) when
its loop transfer ``L`` avoids two sets: the critical segment and arc of the
Nyquist plane, and the rotation ``L e^{-j w theta}`` of any input delay
``theta`` up to the floor's. Both are implied by bounds on closed-loop
frequency responses, which the synthesis
(:mod:`~suspension_ocp.synthesis.margin_h2`) imposes and certifies:

* a **sensitivity disk** (:class:`SensitivityDisk`): ``|S(jw) - c| <= r`` for
  all ``w``, with ``S = 1 / (1 + L)`` the input sensitivity. ``S`` stays in a
  disk that contains ``S = 0`` exactly when ``L`` stays out of the disk of
  the Nyquist plane whose diameter is ``[1/(c - r) - 1, 1/(c + r) - 1]`` on
  the real axis. With ``c = 0`` it is the peak bound ``|S| <= gamma`` of the
  classical result (Skogestad and Postlethwaite, *Multivariable Feedback
  Control*, 2nd ed., Wiley 2005, section 2.4.3, "maximum peak criteria"; derived
  in :meth:`SensitivityDisk.guarantee`)::

      GM >= gamma / (gamma - 1)        (20 log10 of it in dB)
      PM >= 2 arcsin(1 / (2 gamma))

  and with ``c = 1/2``, ``r = 1/alpha`` the symmetric disk margin ``alpha``
  of Seiler, Packard and Gahinet ("An introduction to disk margins", IEEE
  Control Systems Magazine 40(5), 2020). :meth:`MarginFloor.sensitivity_disk`
  gives the smallest real-centred exclusion disk that holds the floor's gain
  segment ``[-g, -1/g]`` and phase arc ``e^{j(pi +/- PM)}``, the least
  restrictive single disk that guarantees the floor's gain and phase margins.
* a **delay weight** (:func:`delay_weight`): ``|W(jw) T(jw)| < 1`` for all
  ``w``, ``T = L / (1 + L)``, with ``|W(jw)| >= |e^{-j w theta} - 1|`` for
  every ``theta <= tau``. Then ``1 + L e^{-j w theta} = (1 + L)(1 + T (e^{-j w
  theta} - 1))`` cannot vanish (small gain), so no delay up to ``tau``
  destabilises the loop: the delay margin is at least ``tau``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import scipy.optimize as sopt
import scipy.signal

from ..exceptions import SuspensionOCPError
from ..models.linear import LinearSystem
from ..validation import check_number
from .margins import Margins, margin_check

__all__ = [
    "MarginFloor",
    "DEFAULT_FLOOR",
    "MarginGuarantee",
    "SensitivityDisk",
    "delay_weight",
    "delay_weight_gain",
]

_DELAY_WEIGHT_POLE = 4.0
"""``a`` of the delay weight ``W(s) = tau s / (tau s / a + 1)``: see :func:`delay_weight`."""


@dataclasses.dataclass(frozen=True)
class MarginGuarantee:
    """Margins a design is guaranteed to have, from certified frequency-domain bounds.

    Attributes
    ----------
    gain_margin_upper_db : float
        Guaranteed gain increase (dB, >= 0; ``inf``: any).
    gain_margin_lower_db : float
        Guaranteed gain reduction (dB, <= 0; ``-inf``: down to zero gain).
    phase_margin_deg : float
        Guaranteed phase margin (deg).
    disk_margin : float
        Guaranteed symmetric disk margin ``alpha`` (the one
        :func:`~suspension_ocp.synthesis.margins.loop_margins` reports).
    delay_margin_ms : float
        Guaranteed delay margin (ms); 0 when no delay bound is certified.
    """

    gain_margin_upper_db: float
    gain_margin_lower_db: float
    phase_margin_deg: float
    disk_margin: float
    delay_margin_ms: float = 0.0

    def holds_for(self, margins: Margins, *, rtol: float = 1e-6) -> list[str]:
        """Guarantees that measured margins break (empty when every one holds).

        Parameters
        ----------
        margins : Margins
            Measured by :func:`~suspension_ocp.synthesis.margins.loop_margins`.
        rtol : float
            Relative tolerance of the comparison (the measured frequencies
            are refined numerically).

        Returns
        -------
        list of str
        """
        out = []
        if not margins.closed_loop_stable:
            return ["the closed loop is unstable"]
        checks = (
            ("gain_margin_upper_db", margins.gain_margin_upper_db >= self.gain_margin_upper_db
             * (1 - rtol)),
            ("gain_margin_lower_db", margins.gain_margin_lower_db <= self.gain_margin_lower_db
             * (1 - rtol)),
            ("phase_margin_deg", margins.phase_margin_deg >= self.phase_margin_deg * (1 - rtol)),
            ("disk_margin", margins.disk_margin >= self.disk_margin * (1 - rtol)),
            ("delay_margin_ms", margins.delay_margin_ms >= self.delay_margin_ms * (1 - rtol)),
        )
        for name, ok in checks:
            if not ok:
                out.append(f"{name}: measured {getattr(margins, name):.6g}, guaranteed "
                           f"{getattr(self, name):.6g}")
        return out


@dataclasses.dataclass(frozen=True)
class SensitivityDisk:
    """The bound ``|S(jw) - center| <= radius`` on the input sensitivity, all ``w``.

    Parameters
    ----------
    center : float
        Real centre ``c`` of the disk in the S-plane (-).
    radius : float
        Radius ``r > |c|`` (-), so that the disk holds ``S = 0`` (a loop gain
        going to zero at high frequency).
    """

    center: float
    """Centre of the disk in the S-plane (-)."""
    radius: float
    """Radius of the disk (-)."""

    def __post_init__(self) -> None:
        c = check_number("center", self.center, minimum=None)
        r = check_number("radius", self.radius)
        if not r > abs(c):
            raise SuspensionOCPError(
                f"radius must exceed |center| so that the disk holds S = 0; got center "
                f"{c:g}, radius {r:g}"
            )
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "radius", r)

    @classmethod
    def sensitivity_peak(cls, gamma: float) -> SensitivityDisk:
        """``|S| <= gamma``: the peak bound (centre 0).

        Parameters
        ----------
        gamma : float
            Largest allowed ``|S(jw)|`` (-), ``> 1`` (``S`` is 1 at the
            frequencies where the loop gain vanishes).
        """
        g = check_number("gamma", gamma, minimum=1.0,
                         fix="|S| equals 1 where the loop gain vanishes; pass gamma > 1")
        return cls(center=0.0, radius=g)

    @classmethod
    def disk_margin(cls, alpha: float) -> SensitivityDisk:
        """``|S - 1/2| <= 1 / alpha``: a symmetric disk margin of at least ``alpha``.

        Parameters
        ----------
        alpha : float
            Symmetric disk margin (-), ``0 < alpha < 2``.
        """
        a = check_number("alpha", alpha)
        if not a < 2.0:
            raise SuspensionOCPError(f"alpha must be < 2 (a disk margin); got {a:g}")
        return cls(center=0.5, radius=1.0 / a)

    def excluded_interval(self) -> tuple[float, float]:
        """``(a2, a1)``: the real-axis diameter of the disk the Nyquist curve avoids.

        ``1 + L = 1 / S`` maps the circle ``|S - c| = r`` (centre real, ``S = 0``
        inside) onto the circle through ``1 / (c - r)`` and ``1 / (c + r)``; ``S``
        inside is ``L`` outside, so ``L`` avoids the disk with diameter
        ``[1 / (c - r) - 1, 1 / (c + r) - 1]``, which holds ``-1``.
        """
        c, r = self.center, self.radius
        return 1.0 / (c - r) - 1.0, 1.0 / (c + r) - 1.0

    def guarantee(self) -> MarginGuarantee:
        """The margins implied by the bound (no delay margin).

        With ``L`` outside the disk of diameter ``[a2, a1]``
        (:meth:`excluded_interval`, ``a2 < -1 < a1``):

        * a phase crossover ``L = -k`` needs ``k <= |a1|`` or ``k >= |a2|``, so
          the gain may rise by ``1 / |a1|`` and fall by ``1 / |a2|``; with
          ``c = 0``, ``r = gamma`` these are ``gamma / (gamma - 1)`` and
          ``gamma / (gamma + 1)``;
        * a gain crossover ``L = e^{j phi}`` lies outside the disk of centre
          ``m = (a1 + a2)/2`` and radius ``rho = (a1 - a2)/2`` iff
          ``cos phi >= (1 + m^2 - rho^2) / (2 m)`` (``m < 0``), so the phase
          margin is at least ``pi - arccos`` of that; for ``c = 0`` it reduces
          to ``2 arcsin(1 / (2 gamma))`` (``cos PM = 1 - 1/(2 gamma^2)``);
        * ``|S - 1/2| <= |c - 1/2| + r``: a symmetric disk margin of at least
          ``1 / (|c - 1/2| + r)``.

        Returns
        -------
        MarginGuarantee
        """
        a2, a1 = self.excluded_interval()
        gm_up = math.inf if a1 >= 0 else -20.0 * math.log10(-a1)
        gm_lo = 20.0 * math.log10(-1.0 / a2)
        m, rho = 0.5 * (a1 + a2), 0.5 * (a1 - a2)
        cos_phi = (1.0 + m * m - rho * rho) / (2.0 * m)
        pm = 180.0 - math.degrees(math.acos(min(1.0, max(-1.0, cos_phi))))
        alpha = 1.0 / (abs(self.center - 0.5) + self.radius)
        return MarginGuarantee(gain_margin_upper_db=gm_up, gain_margin_lower_db=gm_lo,
                               phase_margin_deg=pm, disk_margin=alpha)


@dataclasses.dataclass(frozen=True)
class MarginFloor:
    """The stability margins every design must have, at the actuator of the loop it runs on.

    The defaults are the floor of the CI margin gate (``suspension-ocp
    margins``, :func:`~suspension_ocp.testing.assert_margins`): a factor 2 of
    gain either way, 45 deg of phase and 5 ms of input delay (five samples of
    a 1 kHz loop, and 1.5 times the force loop's own 3.3 ms lag).

    Parameters
    ----------
    gain_margin_db : float
        Gain margin both ways (dB), ``> 0``.
    phase_margin_deg : float
        Phase margin (deg), ``0 < PM < 90``.
    delay_margin_ms : float
        Delay margin (ms), ``>= 0`` (0: no delay requirement).
    """

    gain_margin_db: float = 6.0
    """Required gain margin, up and down (dB)."""
    phase_margin_deg: float = 45.0
    """Required phase margin (deg)."""
    delay_margin_ms: float = 5.0
    """Required delay margin (ms)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain_margin_db", check_number(
            "gain_margin_db", self.gain_margin_db, "dB"))
        pm = check_number("phase_margin_deg", self.phase_margin_deg, "deg")
        if not pm < 90.0:
            raise SuspensionOCPError(
                f"phase_margin_deg must be < 90 deg (one disk cannot guarantee more with a "
                f"finite gain margin); got {pm:g}"
            )
        object.__setattr__(self, "phase_margin_deg", pm)
        object.__setattr__(self, "delay_margin_ms", check_number(
            "delay_margin_ms", self.delay_margin_ms, "ms", strict=False))

    def violations(self, margins: Margins) -> list[str]:
        """Messages for every margin below the floor (empty: the floor holds).

        Parameters
        ----------
        margins : Margins
            From :func:`~suspension_ocp.synthesis.margins.loop_margins`.

        Returns
        -------
        list of str
        """
        return margin_check(margins, min_gain_margin_db=self.gain_margin_db,
                            min_phase_margin_deg=self.phase_margin_deg,
                            min_delay_margin_ms=self.delay_margin_ms)

    def met_by(self, margins: Margins) -> bool:
        """True if ``margins`` meet every part of the floor.

        Parameters
        ----------
        margins : Margins
            From :func:`~suspension_ocp.synthesis.margins.loop_margins`.
        """
        return not self.violations(margins)

    def sensitivity_disk(self) -> SensitivityDisk:
        """The least restrictive real-centred sensitivity disk that guarantees GM and PM.

        The Nyquist curve must avoid the gain segment ``[-g, -1/g]``
        (``g = 10^(GM/20)``) and the phase arc ``{e^{j psi} : |psi - pi| <= PM}``.
        A disk of the L-plane centred at ``m`` on the real axis holds the arc
        when it holds its end points ``e^{j(pi +/- PM)}`` (the distance from
        ``m < 0`` to ``e^{j psi}`` falls as ``psi`` approaches ``pi``), so the
        smallest such disk minimises over ``m`` the largest distance to
        ``-g``, ``-1/g`` and ``e^{j(pi - PM)}``; it is mapped to the S-plane by
        :meth:`SensitivityDisk.excluded_interval` inverted. For 6 dB and 45 deg:
        ``|S - 0.232| <= 1.237``, guaranteeing +9.9 / -6.0 dB and 45 deg.

        Returns
        -------
        SensitivityDisk
        """
        g = 10.0 ** (self.gain_margin_db / 20.0)
        psi = math.radians(180.0 - self.phase_margin_deg)
        px, py = math.cos(psi), math.sin(psi)

        def radius(m: float) -> float:
            return max(abs(m + g), abs(m + 1.0 / g), math.hypot(m - px, py))

        res = sopt.minimize_scalar(radius, bounds=(-g, -1.0 / g), method="bounded",
                                   options={"xatol": 1e-12})
        m = float(res.x)
        rho = radius(m) * (1.0 + 1e-9)  # strictly around the floor's points
        a1, a2 = m + rho, m - rho
        s_hi, s_lo = 1.0 / (1.0 + a1), 1.0 / (1.0 + a2)
        return SensitivityDisk(center=0.5 * (s_hi + s_lo), radius=0.5 * (s_hi - s_lo))

    def as_dict(self) -> dict[str, float]:
        """``{field: value}`` in the fields' units."""
        return dataclasses.asdict(self)


DEFAULT_FLOOR = MarginFloor()
"""The floor of the CI margin gate: 6 dB both ways, 45 deg, 5 ms (frozen, safe to share)."""


def delay_weight(delay: float, period: float | None = None) -> LinearSystem:
    """A weight ``W`` with ``|W| >= |e^{-j w theta} - 1|`` for every delay ``theta <= delay``.

    ``W(s) = tau s / (tau s / 4 + 1)``, ``tau = delay``. With ``x = w tau``,
    ``|W(jw)| = x / sqrt(1 + x^2/16)`` and the envelope of the delay
    perturbation is ``sup_{theta <= tau} |e^{-j w theta} - 1| = 2 sin(min(x,
    pi) / 2)``. For ``x <= pi``: ``x / sqrt(1 + x^2/16) >= x (1 - x^2/32) >=
    x - x^3/24 + x^5/1920 >= 2 sin(x/2)`` (the middle step holds for
    ``x^2 <= 20``, the last is the alternating Taylor series of the sine);
    for ``x > pi`` the weight, increasing, exceeds ``pi / sqrt(1 + pi^2/16) =
    2.47 > 2``. At low frequency ``|W| ~ w tau``, the envelope itself.

    For a discrete loop the weight is mapped by Tustin's rule at the period,
    ``s = (2/T)(z - 1)/(z + 1)``: on the unit circle ``|W_d(e^{j w T})| =
    |W(j (2/T) tan(w T / 2))|``, and since ``tan(x) >= x`` and ``|W(j nu)|``
    grows with ``nu``, the discrete weight covers the envelope up to the
    Nyquist frequency too.

    Parameters
    ----------
    delay : float
        The delay to cover (s), ``> 0``.
    period : float, optional
        Sampling period (s) of a discrete loop; None: continuous weight.

    Returns
    -------
    LinearSystem
        One state, input ``"T_output [-]"``, output ``"weighted [-]"``.
    """
    tau = check_number("delay", delay, "s")
    num, den = [tau, 0.0], [tau / _DELAY_WEIGHT_POLE, 1.0]
    A, B, C, D = scipy.signal.tf2ss(num, den)
    if period is not None:
        T = check_number("period", period, "s")
        A, B, C, D, _ = scipy.signal.cont2discrete((A, B, C, D), T, method="bilinear")
    # balance the one state (|B| = |C|): the LMIs that carry it stay well scaled
    scale = math.sqrt(abs(float(C[0, 0])) / abs(float(B[0, 0])))
    B, C = B * scale, C / scale
    return LinearSystem(
        A=A, B=B, E=np.zeros((1, 0)), C=C, D=D, F=np.zeros((1, 0)),
        state_names=("delay_weight [-]",), input_names=("T_output [-]",),
        disturbance_names=(), output_names=("weighted [-]",), period=period,
    )


def delay_weight_gain(delay: float, frequencies: Any, period: float | None = None) -> np.ndarray:
    """``|W|`` of :func:`delay_weight` at the given frequencies (rad/s).

    Parameters
    ----------
    delay : float
        The delay covered (s).
    frequencies : array_like
        Frequencies (rad/s), below the Nyquist frequency for a discrete weight.
    period : float, optional
        Sampling period (s) of a discrete weight.

    Returns
    -------
    ndarray
    """
    tau = check_number("delay", delay, "s")
    w = np.asarray(frequencies, dtype=float)
    if period is None:
        nu = w
    else:
        T = check_number("period", period, "s")
        nu = (2.0 / T) * np.tan(0.5 * w * T)
    x = nu * tau
    return x / np.sqrt(1.0 + (x / _DELAY_WEIGHT_POLE) ** 2)
