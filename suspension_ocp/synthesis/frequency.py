"""Frequency analysis of a suspension loop: transmissibility, invariant points, PSDs, loops.

Plain functions on :class:`~suspension_ocp.models.linear.LinearSystem` objects,
continuous or discrete, open (the passive car) or closed
(:func:`~suspension_ocp.synthesis.closed_loop.discrete_closed_loop`,
``Design.closed_loop``):

* :func:`frequency_response`: ``H(jw) = C (jw I - A)^-1 b + f`` of every output
  to one input or disturbance (``z = exp(j w T)`` for a discrete system);
* :func:`road_transmissibility`: the response to the road *height* ``z_r``
  (per m), whatever road inputs the system has: the pair ``(z_r, dz_r)`` of the
  linearised plants (``H_h + j w H_v``, exact, the tire damping's ``-c_t s z_r``
  included), the road velocity alone (``j w H_v``) or the height alone;
* :func:`invariant_points`: the frequencies at which the quarter car's
  transmissibilities do not depend on the suspension force, whatever it is
  (passive spring and damper, or any controller acting between the masses);
* :func:`road_displacement_psd`, :func:`response_psd`, :func:`spectral_rms`:
  the response PSD to an ISO 8608 road and its RMS over the frequency band;
* :func:`loop_response`: the loop broken at the actuator (``L``, ``S``, ``T``)
  with its :func:`~suspension_ocp.synthesis.margins.loop_margins`, for Bode
  and Nyquist plots.

Results are numpy arrays in small frozen dataclasses; ``to_control()`` gives
python-control's ``FrequencyResponseData``.

Invariant points
----------------
With no tire damping (``c_t = 0``) the two equations of the quarter car (1)-(2)
add up to a relation in which the suspension force ``F`` (spring, damper,
actuator: anything acting between the masses) cancels::

    m_s s^2 Z_s + m_u s^2 Z_u = k_t (Z_r - Z_u)
    =>  m_s s^2 Z_s + (m_u s^2 + k_t) Z_u = k_t Z_r

* at the wheel-hop frequency ``w_1 = sqrt(k_t / m_u)`` the factor of ``Z_u``
  vanishes: the body acceleration is ``s^2 Z_s / Z_r = k_t / m_s``, whatever
  the suspension (magnitude ``k_t / m_s`` (m/s^2)/m);
* with ``Z_s = Z_d + Z_u`` (``Z_d`` the suspension deflection):
  ``m_s s^2 Z_d + ((m_s + m_u) s^2 + k_t) Z_u = k_t Z_r``, so at
  ``w_2 = sqrt(k_t / (m_s + m_u))`` the deflection is
  ``Z_d / Z_r = -(m_s + m_u) / m_s``.

Hedrick and Butsuen (1990) give these two constraints; no controller can move
those points. With tire damping they hold only approximately (the factor
``m_u s^2 + c_t s + k_t`` has no real root); the points are then markers.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.integrate

from ..comfort import weighting_response
from ..exceptions import SuspensionOCPError
from ..labels import ROAD_HEIGHT, ROAD_VELOCITY, label_index, strip_unit, unit_of
from ..models.linear import LinearSystem, resolvent
from ..params import VehicleParams
from ..road import iso8608_psd, road_roughness
from ..validation import check_number
from .closed_loop import loop_transfer
from .margins import Margins, loop_margins

__all__ = [
    "TRANSMISSIBILITY_OUTPUTS",
    "FrequencyResponse",
    "frequency_response",
    "road_transmissibility",
    "frequency_grid",
    "InvariantPoint",
    "invariant_points",
    "road_displacement_psd",
    "response_psd",
    "spectral_rms",
    "weighted_spectral_rms",
    "LoopResponse",
    "loop_response",
]

TRANSMISSIBILITY_OUTPUTS = (
    "body_accel [m/s^2]",
    "suspension_deflection [m]",
    "dynamic_tire_load [N]",
)
"""The three transmissibilities a suspension designer reads: comfort, travel, grip."""


def _omega(omega: Any, period: float | None) -> np.ndarray:
    w = np.atleast_1d(np.asarray(omega, dtype=float)).ravel()
    if w.size == 0 or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise SuspensionOCPError(
            f"omega must hold finite angular frequencies > 0 rad/s; got {omega!r}")
    if period is not None and np.any(w >= math.pi / period):
        raise SuspensionOCPError(
            f"omega must stay below the Nyquist frequency pi / T = {math.pi / period:.6g} "
            f"rad/s of the discrete system (T = {period:g} s); got up to {w.max():.6g} rad/s"
        )
    return w


def _check_system(sys: Any) -> LinearSystem:
    if not isinstance(sys, LinearSystem):
        raise SuspensionOCPError(
            f"sys must be a LinearSystem (plant.linearize(), Design.closed_loop()); got "
            f"{type(sys).__name__}")
    return sys


@dataclasses.dataclass(frozen=True)
class FrequencyResponse:
    """Complex frequency response of several outputs to one input.

    Attributes
    ----------
    omega : ndarray
        Angular frequencies (rad/s), shape (n,).
    response : ndarray
        Complex response, shape (n_outputs, n): output unit per input unit.
    output_names : tuple of str
        Output labels, with units.
    input_name : str
        Input label, e.g. ``"road_height [m]"``.
    period : float or None
        Sampling period (s) of a discrete system; None for continuous time.
    """

    omega: np.ndarray
    response: np.ndarray
    output_names: tuple[str, ...]
    input_name: str
    period: float | None = None

    @property
    def frequency_hz(self) -> np.ndarray:
        """Frequencies ``omega / 2 pi`` (Hz)."""
        return self.omega / (2.0 * math.pi)

    def __getitem__(self, name: str) -> np.ndarray:
        """The complex response of one output, by label with or without its unit."""
        return self.response[label_index(self.output_names, name, "output")]

    def magnitude(self, name: str) -> np.ndarray:
        """``|H(j w)|`` of one output (its unit per input unit).

        Parameters
        ----------
        name : str
            Output label, with or without its unit.
        """
        return np.abs(self[name])

    def phase_deg(self, name: str, *, unwrap: bool = True) -> np.ndarray:
        """Phase of one output (deg), unwrapped along the frequency axis by default.

        Parameters
        ----------
        name : str
            Output label, with or without its unit.
        unwrap : bool
            Remove the 360-degree jumps (default True).
        """
        ph = np.angle(self[name])
        return np.degrees(np.unwrap(ph) if unwrap else ph)

    def unit(self, name: str) -> str:
        """Unit of the response of one output: ``"<output unit>/<input unit>"``.

        Parameters
        ----------
        name : str
            Output label, with or without its unit.
        """
        out = unit_of(self.output_names[label_index(self.output_names, name, "output")])
        return f"({out})/{unit_of(self.input_name)}"

    def to_control(self) -> Any:
        """python-control ``FrequencyResponseData`` (outputs x 1 input x frequencies)."""
        try:
            import control
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError("to_control() needs python-control: pip install control") from exc
        return control.frd(self.response[:, None, :], self.omega,
                           outputs=[strip_unit(n).replace(".", "_") for n in self.output_names],
                           inputs=[strip_unit(self.input_name).replace(".", "_")])


def _evaluate(sys: LinearSystem, C: np.ndarray, b: np.ndarray, f: np.ndarray,
              w: np.ndarray) -> np.ndarray:
    """``C (s I - A)^-1 b + f`` at every point of ``w``: shape (n_outputs, n_w)."""
    n = sys.n_states
    s = 1j * w if sys.period is None else np.exp(1j * w * sys.period)
    if n == 0:
        return np.repeat(f[:, None].astype(complex), w.size, axis=1)
    x = resolvent(sys.A, b.reshape(n, 1), s)[..., 0]
    return (x @ np.asarray(C).T).T + f[:, None]


def _select(sys: LinearSystem, outputs: Sequence[str] | None) -> list[int]:
    if outputs is None:
        return list(range(len(sys.output_names)))
    if isinstance(outputs, str):
        raise SuspensionOCPError(f"outputs must be a sequence of labels; got the string "
                                 f"{outputs!r}: pass [{outputs!r}]")
    return [sys.output_index(n) for n in outputs]


def frequency_response(
    sys: LinearSystem,
    omega: Any,
    *,
    input: str,
    outputs: Sequence[str] | None = None,
) -> FrequencyResponse:
    """Frequency response of outputs of ``sys`` to one control input or disturbance.

    ``H(s) = C (s I - A)^-1 b + d`` with ``b``, ``d`` the columns of ``[B E]``,
    ``[D F]`` of that input, at ``s = j omega`` (continuous) or
    ``z = exp(j omega T)`` (discrete: the input held over each period, the
    outputs sampled).

    Parameters
    ----------
    sys : LinearSystem
        Continuous or discrete system (a lifted one: its per-tick outputs at the
        frame rate).
    omega : float or array_like
        Angular frequencies (rad/s), > 0, below ``pi / T`` when discrete.
    input : str
        Label of a control input or a disturbance, with or without its unit.
    outputs : sequence of str, optional
        Output labels; default every output.

    Returns
    -------
    FrequencyResponse
    """
    sys = _check_system(sys)
    w = _omega(omega, sys.period)
    names = sys.input_names + sys.disturbance_names
    j = label_index(names, input, "input or disturbance")
    b = np.hstack([sys.B, sys.E])[:, j]
    idx = _select(sys, outputs)
    f = np.hstack([sys.D, sys.F])[idx, j]
    return FrequencyResponse(omega=w, response=_evaluate(sys, sys.C[idx], b, f, w),
                             output_names=tuple(sys.output_names[i] for i in idx),
                             input_name=names[j], period=sys.period)


def road_transmissibility(
    sys: LinearSystem,
    omega: Any,
    *,
    outputs: Sequence[str] | None = None,
) -> FrequencyResponse:
    """Response of outputs to the road height ``z_r``, per m, from any road inputs.

    * disturbances ``road_height`` and ``road_velocity`` (a linearised plant,
      continuous): ``H = H_h + j w H_v``, the road velocity ``j w z_r``; exact,
      the improper ``-c_t s`` of the dynamic tire load included;
    * ``road_velocity`` alone (``Design.closed_loop("velocity")``):
      ``H = j w H_v`` (a discrete loop holds the road velocity over each period);
    * ``road_height`` alone: ``H = H_h``.

    Parameters
    ----------
    sys : LinearSystem
        Open or closed loop with no other disturbance than the road's.
    omega : float or array_like
        Angular frequencies (rad/s), > 0 (below ``pi / T`` when discrete).
    outputs : sequence of str, optional
        Output labels; default :data:`TRANSMISSIBILITY_OUTPUTS` (those the
        system has, tick 0 of a lifted loop's ``tick0.<label>``).

    Returns
    -------
    FrequencyResponse
        ``input_name`` ``"road_height [m]"``; output units per m.
    """
    sys = _check_system(sys)
    names = set(sys.disturbance_names)
    if outputs is None:
        outputs = _default_outputs(sys)
    has_h, has_v = ROAD_HEIGHT in names, ROAD_VELOCITY in names
    if not (has_h or has_v) or len(names) != has_h + has_v:
        raise SuspensionOCPError(
            f"sys must have road_height [m] and/or road_velocity [m/s] as its disturbances; "
            f"got {list(sys.disturbance_names)}")
    if has_h and has_v and sys.is_discrete:
        raise SuspensionOCPError(
            "a discrete system with both road_height and road_velocity holds each over a "
            "period, which is not one road; use the velocity form "
            "(road_input_form(plant, 'velocity') or Design.closed_loop('velocity'))")
    w = _omega(omega, sys.period)
    total = None
    for name, factor in ((ROAD_HEIGHT, 1.0), (ROAD_VELOCITY, 1j * w)):
        if name in names:
            part = frequency_response(sys, w, input=name, outputs=outputs)
            total = part.response * factor if total is None else total + part.response * factor
            out_names = part.output_names
    return FrequencyResponse(omega=w, response=total, output_names=out_names,
                             input_name=ROAD_HEIGHT, period=sys.period)


def _default_outputs(sys: LinearSystem) -> list[str]:
    plain = [strip_unit(n) for n in sys.output_names]
    out = []
    for label in TRANSMISSIBILITY_OUTPUTS:
        for prefix in ("", "tick0."):
            if prefix + strip_unit(label) in plain:
                out.append(sys.output_names[plain.index(prefix + strip_unit(label))])
                break
    if not out:
        raise SuspensionOCPError(
            f"sys has none of the outputs {', '.join(TRANSMISSIBILITY_OUTPUTS)}; pass "
            "outputs=[...]")
    return out


def frequency_grid(f_min: float = 0.1, f_max: float = 100.0, n: int = 800, *,
                   period: float | None = None) -> np.ndarray:
    """Log-spaced angular frequencies (rad/s) from ``f_min`` to ``f_max`` (Hz).

    Parameters
    ----------
    f_min, f_max : float
        Band (Hz), ``0 < f_min < f_max``; the default 0.1 .. 100 Hz covers the
        body and wheel modes and the hydraulic mode of a truck.
    n : int
        Number of points, >= 2.
    period : float, optional
        Sampling period (s) of a discrete loop: ``f_max`` must lie below its
        Nyquist frequency ``1 / (2 T)``.

    Returns
    -------
    ndarray
        ``omega`` (rad/s).
    """
    lo = check_number("f_min", f_min, "Hz", error=SuspensionOCPError)
    hi = check_number("f_max", f_max, "Hz", error=SuspensionOCPError)
    if hi <= lo:
        raise SuspensionOCPError(f"f_max must be > f_min = {lo:g} Hz; got {hi:g} Hz")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise SuspensionOCPError(f"n must be an integer >= 2; got {n!r}")
    if period is not None and hi >= 0.5 / period:
        raise SuspensionOCPError(
            f"f_max must be below the Nyquist frequency {0.5 / period:g} Hz of the period "
            f"{period:g} s; got {hi:g} Hz")
    return 2.0 * math.pi * np.logspace(math.log10(lo), math.log10(hi), int(n))


# ---------------------------------------------------------------- invariant points


@dataclasses.dataclass(frozen=True)
class InvariantPoint:
    """A frequency where a transmissibility does not depend on the suspension force.

    Attributes
    ----------
    output : str
        Output label, e.g. ``"body_accel [m/s^2]"``.
    omega : float
        Angular frequency (rad/s).
    magnitude : float
        ``|H|`` there (output unit per m of road height).
    exact : bool
        True when the vehicle has no tire damping (the point is exact), False
        when it is an approximation (``c_t > 0``).
    formula : str
        The closed form.
    """

    output: str
    omega: float
    magnitude: float
    exact: bool
    formula: str

    @property
    def frequency_hz(self) -> float:
        """``omega / 2 pi`` (Hz)."""
        return self.omega / (2.0 * math.pi)


def invariant_points(vehicle: VehicleParams) -> tuple[InvariantPoint, ...]:
    """The quarter car's invariant points (module notes): body acceleration, deflection.

    Parameters
    ----------
    vehicle : VehicleParams
        Its sprung mass ``m_s``, unsprung mass ``m_u`` and tire stiffness ``k_t``;
        the points are exact when ``tire_damping`` is 0, approximate otherwise.

    Returns
    -------
    tuple of InvariantPoint
        Body acceleration at ``sqrt(k_t / m_u)`` with ``|H| = k_t / m_s``;
        suspension deflection at ``sqrt(k_t / (m_s + m_u))`` with
        ``|H| = (m_s + m_u) / m_s``.
    """
    if not isinstance(vehicle, VehicleParams):
        raise SuspensionOCPError(
            f"vehicle must be a VehicleParams; got {type(vehicle).__name__}")
    ms, mu, kt = vehicle.sprung_mass, vehicle.unsprung_mass, vehicle.tire_stiffness
    exact = vehicle.tire_damping == 0.0
    return (
        InvariantPoint("body_accel [m/s^2]", math.sqrt(kt / mu), kt / ms, exact,
                       "w = sqrt(k_t / m_u), |H| = k_t / m_s"),
        InvariantPoint("suspension_deflection [m]", math.sqrt(kt / (ms + mu)),
                       (ms + mu) / ms, exact,
                       "w = sqrt(k_t / (m_s + m_u)), |H| = (m_s + m_u) / m_s"),
    )


# ----------------------------------------------------------------------- PSD, RMS


def road_displacement_psd(frequency_hz: Any, roughness: str | float, speed: float) -> np.ndarray:
    """One-sided temporal PSD of the road height, ``G_z(f) = G_q(f / v) / v`` (m^2/Hz).

    The spatial PSD (8) ``G_q(n)`` (waviness 2) seen at speed ``v``: a spatial
    frequency ``n`` (1/m) is met at ``f = n v`` (Hz).

    Parameters
    ----------
    frequency_hz : float or array_like
        Temporal frequencies (Hz), > 0.
    roughness : str or float
        ISO 8608 class ``"A"`` .. ``"H"`` or ``G_q(n0)`` (m^3).
    speed : float
        Vehicle speed ``v`` (m/s), > 0.

    Returns
    -------
    ndarray
        ``G_z`` (m^2/Hz).
    """
    v = check_number("speed", speed, "m/s", error=SuspensionOCPError)
    gq = road_roughness(roughness) if isinstance(roughness, str) else check_number(
        "roughness", roughness, "m^3", error=SuspensionOCPError)
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    if not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise SuspensionOCPError(f"frequency_hz must be finite and > 0 Hz; got {frequency_hz!r}")
    return np.asarray(iso8608_psd(f / v, gq)) / v


def response_psd(transmissibility: FrequencyResponse, roughness: str | float,
                 speed: float) -> dict[str, np.ndarray]:
    """One-sided PSD of each output on an ISO 8608 road: ``|H(j 2 pi f)|^2 G_z(f)``.

    Parameters
    ----------
    transmissibility : FrequencyResponse
        From the road height (:func:`road_transmissibility`).
    roughness : str or float
        ISO 8608 class or ``G_q(n0)`` (m^3).
    speed : float
        Vehicle speed (m/s).

    Returns
    -------
    dict of str to ndarray
        ``{output label: PSD}`` in (output unit)^2/Hz at ``frequency_hz``.
    """
    if not isinstance(transmissibility, FrequencyResponse) or \
            transmissibility.input_name != ROAD_HEIGHT:
        raise SuspensionOCPError(
            "transmissibility must be a FrequencyResponse from the road height "
            "(road_transmissibility(...))")
    gz = road_displacement_psd(transmissibility.frequency_hz, roughness, speed)
    return {name: np.abs(transmissibility.response[i]) ** 2 * gz
            for i, name in enumerate(transmissibility.output_names)}


def spectral_rms(psd: Any, frequency_hz: Any) -> float:
    """RMS ``sqrt(integral PSD df)`` over the band of the grid (trapezoidal rule).

    The band matters: an output with a direct road-velocity term (the dynamic
    tire load with tire damping, ``-c_t dz_r``) has a PSD that does not decay
    on a waviness-2 road, and its RMS grows with the upper frequency.

    Parameters
    ----------
    psd : array_like
        One-sided PSD (unit^2/Hz) on the grid.
    frequency_hz : array_like
        Increasing frequencies (Hz), same length.

    Returns
    -------
    float
        RMS (unit).
    """
    p = np.asarray(psd, dtype=float).ravel()
    f = np.asarray(frequency_hz, dtype=float).ravel()
    if p.shape != f.shape or f.size < 2:
        raise SuspensionOCPError(
            f"psd and frequency_hz must have the same length >= 2; got {p.size} and {f.size}")
    if np.any(np.diff(f) <= 0) or np.any(p < 0) or not np.all(np.isfinite(p)):
        raise SuspensionOCPError("frequency_hz must increase and psd be finite and >= 0")
    return float(math.sqrt(scipy.integrate.trapezoid(p, f)))


def weighted_spectral_rms(psd: Any, frequency_hz: Any, *, weighting: str = "Wk") -> float:
    """Frequency-weighted RMS ``sqrt(integral |W(f)|^2 PSD df)`` (ISO 2631-1).

    The frequency-domain form of the weighted RMS acceleration ``a_w`` of
    ISO 2631-1 6.4.2: the PSD of the body acceleration times the squared
    weighting factor (:func:`~suspension_ocp.comfort.weighting_response`, with
    the standard's band limiting), integrated over the grid's band (the
    weighting's band limits make a grid of 0.1 .. 100 Hz hold all but a
    fraction of a percent of it).

    Parameters
    ----------
    psd : array_like
        One-sided PSD of an acceleration ((m/s^2)^2/Hz) on the grid.
    frequency_hz : array_like
        Increasing frequencies (Hz), same length.
    weighting : str
        ``"Wk"`` (vertical, default) or ``"Wd"`` (horizontal).

    Returns
    -------
    float
        ``a_w`` (m/s^2).
    """
    f = np.asarray(frequency_hz, dtype=float)
    w2 = np.abs(weighting_response(f, weighting)) ** 2
    p = np.asarray(psd, dtype=float)
    if p.shape != f.shape:
        raise SuspensionOCPError(
            f"psd and frequency_hz must have the same length; got {p.size} and {f.size}")
    return spectral_rms(w2 * p, f)


# -------------------------------------------------------------------------- loops


@dataclasses.dataclass(frozen=True)
class LoopResponse:
    """The loop broken at the actuator input, on a frequency grid, with its margins.

    Attributes
    ----------
    omega : ndarray
        Angular frequencies (rad/s).
    loop : ndarray
        ``L(j w)`` (negative-feedback convention: the closed loop is ``1/(1 + L)``).
    sensitivity : ndarray
        ``S = 1 / (1 + L)``.
    complementary : ndarray
        ``T = L / (1 + L)``.
    margins : Margins
        :func:`~suspension_ocp.synthesis.margins.loop_margins` of the same loop.
    system : LinearSystem
        ``L`` as a SISO system
        (:func:`~suspension_ocp.synthesis.closed_loop.loop_transfer`);
        ``system.to_control()`` for python-control.
    """

    omega: np.ndarray
    loop: np.ndarray
    sensitivity: np.ndarray
    complementary: np.ndarray
    margins: Margins
    system: LinearSystem

    @property
    def frequency_hz(self) -> np.ndarray:
        """``omega / 2 pi`` (Hz)."""
        return self.omega / (2.0 * math.pi)


def loop_response(plant: LinearSystem, controller: Any, omega: Any, *,
                  period: float | None = None) -> LoopResponse:
    """``L``, ``S``, ``T`` of the loop broken at the plant input, and its margins.

    Parameters
    ----------
    plant : LinearSystem
        Plant with one input (e.g. ``Design.margin_plant``, the ideal-force car).
    controller : LinearSystem, array_like or tuple
        As :func:`~suspension_ocp.synthesis.closed_loop.loop_transfer` takes it
        (``Design.margin_controller.linearize()``, a gain ``K``).
    omega : array_like
        Angular frequencies (rad/s), > 0, below ``pi / T`` for a discrete loop.
    period : float, optional
        Sampling period (s) of a static gain.

    Returns
    -------
    LoopResponse
    """
    L_sys = loop_transfer(_check_system(plant), controller, period=period)
    w = _omega(omega, L_sys.period)
    L = _evaluate(L_sys, L_sys.C, np.asarray(L_sys.B)[:, 0], np.asarray(L_sys.D)[:, 0], w)[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        S = 1.0 / (1.0 + L)
    return LoopResponse(omega=w, loop=L, sensitivity=S, complementary=L * S,
                        margins=loop_margins(plant, controller, period=period),
                        system=L_sys)
