"""Position-based impedance control of section 3.2(1), equations (35)-(38).

The impedance model (35), with the printed typo fixed (the paper writes
``k_d dz_sd``; the stiffness multiplies the displacement, see docs/paper-reading.md)::

    m_d ddz_sd + c_d dz_sd + k_d z_sd = F_dl                         (35)

turns the wheel dynamic load ``F_dl`` (7) into ``z_sd``, the desired
displacement correction of the sprung mass, which the fuzzy-PID position
loop then tracks. In the Laplace domain (36)
``F_dl(s) = (m_d s^2 + c_d s + k_d) z_sd(s)``, so

- ``Z_sd(s) / F_dl(s) = 1 / (m_d s^2 + c_d s + k_d)`` (:func:`impedance_transfer`),
  a second-order low-pass with natural frequency ``omega_n = sqrt(k_d / m_d)``,
  damping ratio ``zeta = c_d / (2 sqrt(k_d m_d))`` and DC gain ``1 / k_d``;
- ``H(s) = F_dl(s) / (s^2 z_sd(s)) = (m_d s^2 + c_d s + k_d) / s^2`` (37), the
  load per unit of desired body acceleration, whose magnitude is (38)
  (:func:`impedance_magnitude`).

``F_dl`` follows the plant's sign: ``k_t (z_u - z_r) + c_t (dz_u - dz_r)``,
positive when the tire extends (the contact force drops).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from ..exceptions import ControllerError, ParameterError
from ..labels import strip_unit
from ..models.linear import LinearSystem
from ..models.plant import Plant
from ..params import GRAVITY, ParamsBase, VehicleParams, quantity
from ..validation import check_number
from .base import Controller, check_period, check_plant, make_controller

__all__ = [
    "ImpedanceParams",
    "Z_SD",
    "impedance_transfer",
    "impedance_magnitude",
    "impedance_filter",
    "impedance",
    "select_impedance",
    "passive_body_mode_hz",
]

Z_SD = "z_sd [m]"
"""Command label of the impedance controller: desired sprung-mass displacement correction."""

_SRC = "section 3.2(1), equation (35); chosen by select_impedance() unless given"


@dataclasses.dataclass(frozen=True)
class ImpedanceParams(ParamsBase):
    """Target impedance of (35): inertia ``m_d``, damping ``c_d``, stiffness ``k_d``.

    All three are strictly positive: ``k_d > 0`` keeps the DC gain ``1 / k_d``
    finite (a bounded correction for a sustained load), ``c_d > 0`` makes the
    filter asymptotically stable.

    Attributes
    ----------
    target_mass : float
        ``m_d``, ideal target inertia (kg).
    target_damping : float
        ``c_d``, ideal target damping (N s/m).
    target_stiffness : float
        ``k_d``, ideal target stiffness (N/m).
    """

    toml_table: ClassVar[str] = "impedance"

    target_mass: float = quantity("kg", _SRC + ": m_d")
    """m_d, ideal target inertia (kg)."""
    target_damping: float = quantity("N s/m", _SRC + ": c_d")
    """c_d, ideal target damping (N s/m)."""
    target_stiffness: float = quantity("N/m", _SRC + ": k_d")
    """k_d, ideal target stiffness (N/m)."""

    @property
    def m_d(self) -> float:
        """Target inertia m_d (kg)."""
        return self.target_mass

    @property
    def c_d(self) -> float:
        """Target damping c_d (N s/m)."""
        return self.target_damping

    @property
    def k_d(self) -> float:
        """Target stiffness k_d (N/m)."""
        return self.target_stiffness

    @property
    def natural_frequency(self) -> float:
        """``omega_n = sqrt(k_d / m_d)`` (rad/s)."""
        return math.sqrt(self.k_d / self.m_d)

    @property
    def damping_ratio(self) -> float:
        """``zeta = c_d / (2 sqrt(k_d m_d))`` (dimensionless)."""
        return self.c_d / (2.0 * math.sqrt(self.k_d * self.m_d))

    @classmethod
    def default(cls) -> ImpedanceParams:
        """The parameters :func:`select_impedance` picks for the paper's vehicle.

        Body mode of the passive Table 4 vehicle, peak dynamic load equal to
        the static wheel load ``(m_s + m_u) g`` (the paper's no-lift-off
        assumption), correction up to half the +/-110 mm travel.
        """
        v = VehicleParams.paper()
        params, _ = select_impedance(
            body_mode_hz=passive_body_mode_hz(v),
            peak_dynamic_load=(v.sprung_mass + v.unsprung_mass) * GRAVITY,
            max_correction=0.5 * v.travel_limit,
        )
        return params


def impedance_transfer(params: ImpedanceParams) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of ``Z_sd(s) / F_dl(s) = 1 / (m_d s^2 + c_d s + k_d)``.

    Parameters
    ----------
    params : ImpedanceParams
        The target impedance.

    Returns
    -------
    num, den : ndarray
        Polynomial coefficients in descending powers of ``s`` (``num = [1]``,
        ``den = [m_d, c_d, k_d]``), in m/N.
    """
    _check_params(params)
    return np.array([1.0]), np.array([params.m_d, params.c_d, params.k_d])


def impedance_magnitude(omega: Any, params: ImpedanceParams) -> np.ndarray:
    """``|H(j omega)|`` of (38): ``[(m_d omega^2 - k_d)^2 + c_d^2 omega^2]^(1/2) / omega^2``.

    Parameters
    ----------
    omega : float or array_like
        Angular frequency (rad/s), ``>= 0``; ``omega = 0`` gives ``inf``.
    params : ImpedanceParams

    Returns
    -------
    ndarray
        Dynamic load per unit of desired body acceleration (N s^2/m = kg).
    """
    _check_params(params)
    w = np.asarray(omega, dtype=float)
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ParameterError(f"omega must be finite and >= 0 rad/s; got {omega!r}")
    num = np.sqrt((params.m_d * w**2 - params.k_d) ** 2 + (params.c_d * w) ** 2)
    with np.errstate(divide="ignore"):
        return np.where(w > 0, num / np.where(w > 0, w, 1.0) ** 2, np.inf)


def impedance_filter(params: ImpedanceParams, *, period: float) -> ca.Function:
    """Exact ZOH discretisation of (35) as a CasADi Function.

    State ``x = [z_sd (m), dz_sd (m/s)]``; continuous model
    ``dx = [[0, 1], [-k_d/m_d, -c_d/m_d]] x + [0, 1/m_d] F_dl``. With ``F_dl``
    held over the period (:meth:`LinearSystem.discretize`, ``"zoh"``)::

        x_{k+1} = Ad x_k + Bd F_dl,k,    z_sd,k = x_k[0]

    The output is the state at the sample (no feedthrough), so the steady
    gain is exactly ``1 / k_d``.

    Parameters
    ----------
    params : ImpedanceParams
    period : float
        Sampling period (s).

    Returns
    -------
    casadi.Function
        ``impedance_filter(x[2], F_dl) -> (x_next[2], z_sd)``.
    """
    _check_params(params)
    period = check_period(period)
    Ad, Bd = _discretise(params, period)
    x = ca.SX.sym("x", 2)
    f = ca.SX.sym("F_dl")
    x_next = ca.mtimes(ca.DM(Ad), x) + ca.DM(Bd) * f
    return ca.Function(
        "impedance_filter", [x, f], [x_next, x[0]], ["x", "F_dl"], ["x_next", "z_sd"]
    )


def impedance(
    plant: Plant,
    params: ImpedanceParams,
    *,
    period: float,
    input: str = "dynamic_tire_load",
) -> Controller:
    """Outer impedance block: measured ``F_dl`` -> desired correction ``z_sd``.

    Parameters
    ----------
    plant : Plant
        The plant it runs on; ``input`` names one of its outputs.
    params : ImpedanceParams
    period : float
        Sampling period (s).
    input : str
        Plant output used as ``F_dl`` (N), default the dynamic tire load (7);
        its equilibrium value is subtracted.

    Returns
    -------
    Controller
        State ``[z_sd, dz_sd]``; command ``"z_sd [m]"``; aux the ``F_dl`` used.
    """
    check_plant(plant)
    _check_params(params)
    period = check_period(period)
    try:
        i = plant.output_index(input)
    except ValueError:
        valid = ", ".join(strip_unit(s) for s in plant.output_names)
        raise ControllerError(
            f"input: plant {plant.name!r} has no output {input!r}; valid outputs are: {valid}"
        ) from None
    filt = impedance_filter(params, period=period)
    y_eq = plant.y_eq
    xc = ca.SX.sym("xc", 2)
    y = ca.SX.sym("y", len(plant.output_names))
    f_dl = y[i] - y_eq[i]
    x_next, z_sd = filt(xc, f_dl)
    return make_controller(
        "impedance",
        xc=xc,
        y=y,
        xc_next=x_next,
        u=z_sd,
        aux=[f_dl],
        x0=np.zeros(2),
        period=period,
        measurement_names=plant.output_names,
        command_names=(Z_SD,),
        state_names=("z_sd [m]", "dz_sd [m/s]"),
        aux_names=(f"impedance_input.{plant.output_names[i]}",),
        settings={"impedance": params.to_dict(), "input": plant.output_names[i]},
        y_op=y_eq,
    )


def select_impedance(
    *,
    body_mode_hz: float,
    peak_dynamic_load: float,
    max_correction: float,
    frequency_ratio: float = 0.2,
    band_hz: tuple[float, float] | None = None,
) -> tuple[ImpedanceParams, str]:
    """Pick ``m_d``, ``c_d``, ``k_d`` by the rule of section 3.2(1), (37)-(38).

    The paper asks for the largest ``|H(j omega)|`` of (38), the dynamic load
    per unit of desired body acceleration: the larger it is, the less body
    motion a given load asks for. ``|H|^2 = (m_d - k_d / omega^2)^2 + (c_d /
    omega)^2`` grows without bound with ``m_d`` and ``c_d``, so the rule is made
    concrete by two constraints, and under them it has one solution:

    1. ``k_d`` "minimised within the allowable range of system design": the
       static correction for a load ``F`` is ``F / k_d``, so the smallest
       admissible stiffness keeps the correction for the largest expected load
       within the allowed range: ``k_d = peak_dynamic_load / max_correction``.
    2. The filter's slowest pole no slower than ``omega_min = frequency_ratio *
       2 pi body_mode_hz``: the correction must follow a load within a few body
       periods (and stay within what the washed-out position loop sees).
    3. Maximise ``|H(j omega)|`` over the band of interest under 1 and 2. With
       ``k_d`` fixed, write ``m_d s^2 + c_d s + k_d = m_d (s + p_1)(s + p_2)``,
       so ``m_d = k_d / (p_1 p_2)`` and ``|H(j omega)| = k_d |j omega + p_1|
       |j omega + p_2| / (p_1 p_2 omega^2)``. For real poles
       ``|j omega + p| / p = sqrt(1 + omega^2 / p^2)`` falls as ``p`` grows, so
       both poles sit at the bound, ``p_1 = p_2 = omega_min``; complex poles of
       modulus ``omega_n >= omega_min`` give ``|H|^2 = (k_d / omega_n^2)^2
       ((1 - r)^2 + 4 zeta^2 r)``, ``r = omega_n^2 / omega^2``, largest at
       ``zeta = 1`` and then ``k_d (1 / omega_n^2 + 1 / omega^2)``, largest at
       ``omega_n = omega_min``. Hence, at every frequency of any band::

           omega_n = omega_min,  zeta = 1:  m_d = k_d / omega_min^2,  c_d = 2 k_d / omega_min

       Critical damping also means no resonant peak of ``Z_sd / F_dl`` (it never
       exceeds ``1 / k_d``) and no overshoot, so rule 1's bound holds in
       transients too.

    Parameters
    ----------
    body_mode_hz : float
        Body (sprung-mass) natural frequency (Hz), ``> 0``; e.g.
        :func:`passive_body_mode_hz`.
    peak_dynamic_load : float
        Largest expected ``|F_dl|`` (N), ``> 0``; the paper's assumption that the
        tire never lifts bounds it by the static wheel load.
    max_correction : float
        Largest allowed ``|z_sd|`` (m), ``> 0``; a fraction of the travel limit.
    frequency_ratio : float
        ``omega_min / omega_body`` in ``(0, 0.5]``: the slowest pole allowed, well
        below the body mode so the correction does not couple with it.
    band_hz : tuple of float, optional
        ``(f_lo, f_hi)`` (Hz), the band of interest (e.g. body mode to wheel
        mode); the choice maximises ``|H|`` at every frequency, so the band only
        enters the reasoning (the smallest ``|H|`` over it). Default one decade
        above the body mode.

    Returns
    -------
    params : ImpedanceParams
    reasoning : str
        The choices with their numbers.
    """
    f_b = _positive("body_mode_hz (Hz)", body_mode_hz)
    load = _positive("peak_dynamic_load (N)", peak_dynamic_load)
    z_max = _positive("max_correction (m)", max_correction)
    ratio = _positive("frequency_ratio", frequency_ratio)
    if ratio > 0.5:
        raise ParameterError(
            f"frequency_ratio = omega_min / omega_body must be in (0, 0.5] so that the "
            f"filter stays well below the body mode; got {frequency_ratio!r}"
        )
    band = (f_b, 10.0 * f_b) if band_hz is None else tuple(band_hz)
    if len(band) != 2 or not (0 < _positive("band_hz[0] (Hz)", band[0])
                              < _positive("band_hz[1] (Hz)", band[1])):
        raise ParameterError(f"band_hz must be (f_lo, f_hi) with 0 < f_lo < f_hi Hz; got "
                             f"{band_hz!r}")
    k_d = load / z_max
    omega_n = ratio * 2.0 * math.pi * f_b
    m_d = k_d / omega_n**2
    c_d = 2.0 * k_d / omega_n
    params = ImpedanceParams(target_mass=m_d, target_damping=c_d, target_stiffness=k_d)
    omega = 2.0 * math.pi * np.geomspace(band[0], band[1], 64)
    h_min = float(np.min(impedance_magnitude(omega, params)))
    reasoning = (
        f"k_d = peak load / max correction = {load:.4g} N / {z_max:.4g} m = {k_d:.4g} N/m "
        "(smallest stiffness keeping the static correction within range); "
        f"|H(j omega)| of (38) largest at every frequency with both poles at the slowest "
        f"allowed, omega_min = {ratio:g} x body mode {f_b:.4g} Hz = {omega_n:.4g} rad/s: "
        f"m_d = k_d / omega_min^2 = {m_d:.4g} kg, c_d = 2 k_d / omega_min = {c_d:.4g} N s/m "
        f"(zeta = 1); smallest |H| over {band[0]:.3g} .. {band[1]:.3g} Hz: {h_min:.4g} kg."
    )
    return params, reasoning


def passive_body_mode_hz(vehicle: VehicleParams | None = None) -> float:
    """Undamped-equivalent frequency of the passive body mode (Hz) of the quarter car.

    The modulus of the lower-frequency pole pair of the linearised passive
    quarter car (2.52 Hz for Table 4).

    Parameters
    ----------
    vehicle : VehicleParams, optional
        Default the paper's Table 4.

    Returns
    -------
    float
        Hz.
    """
    from ..models.quarter_car import quarter_car

    poles = quarter_car(vehicle).linearize().poles()
    osc = poles[np.abs(poles.imag) > 0]
    pool = osc if osc.size else poles
    return float(np.min(np.abs(pool)) / (2.0 * math.pi))


def _discretise(params: ImpedanceParams, period: float) -> tuple[np.ndarray, np.ndarray]:
    model = LinearSystem(
        A=[[0.0, 1.0], [-params.k_d / params.m_d, -params.c_d / params.m_d]],
        B=[[0.0], [1.0 / params.m_d]], E=np.zeros((2, 0)), C=np.eye(2), D=np.zeros((2, 1)),
        F=np.zeros((2, 0)), state_names=("z_sd [m]", "dz_sd [m/s]"),
        input_names=("F_dl [N]",), disturbance_names=(), output_names=("z_sd [m]",
                                                                        "dz_sd [m/s]"),
    ).discretize(period)
    return np.array(model.A), np.array(model.B)


def _check_params(params: Any) -> None:
    if not isinstance(params, ImpedanceParams):
        raise ParameterError(
            f"params must be ImpedanceParams; got {type(params).__name__}; build one with "
            "ImpedanceParams(target_mass=..., target_damping=..., target_stiffness=...) "
            "or select_impedance()"
        )


_positive = functools.partial(check_number, error=ParameterError)
