"""Actuator sizing for a vehicle, and the check of a given actuator against one.

The paper gives its cylinder for its truck only (Table 4). This module sizes
one for any vehicle by the rules Table 4's cylinder follows, and checks an
actuator a user brings:

* :func:`size_actuator`: areas and supply pressure so that the static load sits
  at the middle of the force envelope with a stated incremental authority (a
  multiple of the static corner load), the valve for the flow of the design
  bump, the stroke and chamber volumes from the travel limit, and Table 4's
  fluid, valve family, relief and make-up valves (each choice and its reason in
  :attr:`ActuatorSizing.notes`);
* :func:`check_actuator`: errors for an actuator that cannot carry the vehicle
  (static load outside the envelope, stroke shorter than the travel), warnings
  for one that does not fit it (little or far too much authority, the static
  load far from the middle of the envelope, a stroke much longer than the
  travel);
* :func:`bump_deflection_velocity` and :func:`size_port_area_gradient`: the valve
  sizing. The default ``port_area_gradient`` of
  :class:`~suspension_ocp.models.hydraulic.params.ActuatorParams` passes ``A1``
  times the passive suspension's peak deflection velocity on the study's
  0.11 m x 0.6 m cosine bump (10) at 36 km/h (3.558 m/s) at full spool and a
  supply-land drop of ``p_s/2``, the drop at the static point where
  ``p_1 ~ p_2 ~ p_s/2`` (0.0845 m). A force loop commanding ``F_d = 0`` can then
  keep the cylinder transparent over the whole bump.

Table 4's cylinder and the middle rule
--------------------------------------
With ``p_o = 0`` the cylinder's total force spans ``[-A2 p_s, A1 p_s]``; its
middle is ``(A1 - A2) p_s / 2`` and its half-width, the incremental authority
either way about the middle, ``(A1 + A2) p_s / 2``. Table 4's cylinder
(``A1 = 5.67e-3 m^2``, ``A2 = 1.26e-3 m^2``, ``p_s = 25 MPa``) has its middle at
55.1 kN against the truck's sprung weight of 54.7 kN (0.7 % apart) and an
authority of 1.571 times that weight: the two rules :func:`size_actuator`
applies. Solving them for the truck at Table 4's pressure gives areas 0.7 %
below Table 4's; the shipped truck keeps Table 4's values.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.optimize as sopt
from scipy.integrate import solve_ivp

from ...exceptions import ParameterError
from ...params import GRAVITY, VehicleParams
from ...validation import check_number
from ..quarter_car import quarter_car
from .params import ActuatorParams

__all__ = [
    "TABLE4_AUTHORITY_RATIO",
    "END_CUSHION",
    "OIL_SPRING_RATIO",
    "ActuatorSizing",
    "size_actuator",
    "check_actuator",
    "bump_deflection_velocity",
    "size_port_area_gradient",
]

_T4_A1, _T4_A2, _T4_PS = 5.67e-3, 1.26e-3, 2.5e7  # Table 4: m^2, m^2, Pa

TABLE4_AUTHORITY_RATIO = (_T4_A1 + _T4_A2) / (_T4_A1 - _T4_A2)
"""Incremental authority of Table 4's cylinder over the load at its envelope's middle (-).

``(A1 + A2) / (A1 - A2) = 6.93 / 4.41 = 1.571``: the half-width of the envelope
``[-A2 p_s, A1 p_s]`` over its middle. The default of :func:`size_actuator`, so a
sized cylinder has the paper's proportions.
"""

END_CUSHION = 0.015
"""End cushion beyond the travel limit at each end of the stroke (m), Table 4's default."""

_DEAD_VOLUME_PER_AREA = 1.5e-4 / _T4_A1
"""Manifold and hose volume per unit piston area (m): Table 4's default 1.5e-4 m^3 over A1."""

OIL_SPRING_RATIO = 15.0
"""Largest oil spring at mid-stroke, ``beta_e (A1^2/V1 + A2^2/V2)``, as a multiple of the
suspension stiffness ``k_s`` (-). The force loop (27) makes the cylinder transparent by
cancelling the oil spring, so a valve stronger than its model leaves a negative stiffness
of the order of the excess times the oil spring: the valve-gain margin at the spool shrinks
as the oil spring grows against the suspension. Table 4's cylinder is 5.5 times the
truck's k_s (spool gain margin 7.3 dB); the area-scaled dead volume gives a 400 kg car 113
times (1.8 dB); at 19 times (six times the chamber volume) it measured 7.7 dB, PM 55 deg
(docs/design-rules.md)."""



def bump_deflection_velocity(
    vehicle: VehicleParams | None = None,
    *,
    speed: float = 10.0,
    bump_height: float = 0.11,
    bump_length: float = 0.6,
) -> float:
    """Peak suspension deflection velocity |dz_s - dz_u| (m/s) of the passive car on (10).

    Integrates the passive quarter car of
    :func:`~suspension_ocp.models.quarter_car.quarter_car` (zero actuator force,
    linear tire, tire damping included; being linear, its ``linearize()`` is
    exact) over the
    cosine bump ``h/2 (1 - cos(2 pi v t / l))`` with scipy (RK45, rtol 1e-10)
    for 1 s after it starts; the default is the paper's 0.11 m x 0.6 m at 10 m/s.

    Parameters
    ----------
    vehicle : VehicleParams, optional
        Defaults to the paper's Table 4.
    speed : float
        Vehicle speed v (m/s), > 0.
    bump_height : float
        Bump height h (m), >= 0.
    bump_length : float
        Bump length l (m), > 0.

    Raises
    ------
    ParameterError
        If a bump or speed value is out of range.
    """
    v = VehicleParams.paper() if vehicle is None else vehicle
    if not (speed > 0 and bump_length > 0 and bump_height >= 0):
        raise ParameterError(
            "speed and bump_length must be > 0 and bump_height >= 0; got "
            f"{speed!r}, {bump_length!r}, {bump_height!r}"
        )
    plant = quarter_car(v)
    # The passive car (linear tire) is linear, so its linearisation about rest is the
    # model itself: xdot = A x + E w, with no CasADi call per right-hand side.
    lin = plant.linearize()
    a_mat, e_mat = lin.A, lin.E
    dur = bump_length / speed
    om = 2 * math.pi * speed / bump_length

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        on = t <= dur
        z_r = 0.5 * bump_height * (1.0 - math.cos(om * t)) if on else 0.0
        dz_r = 0.5 * bump_height * om * math.sin(om * t) if on else 0.0
        return a_mat @ x + e_mat @ np.array([z_r, dz_r])

    sol = solve_ivp(rhs, (0.0, dur + 1.0), np.zeros(plant.n_states), method="RK45",
                    rtol=1e-10, atol=1e-12, max_step=dur / 200, dense_output=False)
    i_s = plant.state_index("body_velocity")
    i_u = plant.state_index("wheel_velocity")
    return float(np.max(np.abs(sol.y[i_s] - sol.y[i_u])))


def size_port_area_gradient(
    actuator: ActuatorParams, *, velocity: float, pressure_drop: float
) -> float:
    """Port area gradient w (m) that passes ``A1 * velocity`` at full spool and ``pressure_drop``.

    ``w = A1 v / (C_d x_v,max sqrt(2 dp / rho))``, from (11) with x_v = x_v,max.

    Parameters
    ----------
    actuator : ActuatorParams
        Supplies A1, C_d, x_v,max and rho (its own ``port_area_gradient`` is ignored).
    velocity : float
        Piston velocity the valve must follow (m/s), > 0.
    pressure_drop : float
        Drop across the metering land at that flow (Pa), > 0.

    Raises
    ------
    ParameterError
        If ``velocity`` or ``pressure_drop`` is not positive.
    """
    if not (velocity > 0 and pressure_drop > 0):
        raise ParameterError(
            f"velocity and pressure_drop must be > 0; got {velocity!r} m/s, {pressure_drop!r} Pa"
        )
    a = actuator
    return a.piston_area * velocity / (
        a.discharge_coefficient * a.spool_travel * math.sqrt(2.0 * pressure_drop / a.oil_density)
    )


@dataclasses.dataclass(frozen=True)
class ActuatorSizing:
    """An actuator sized for a vehicle by :func:`size_actuator`, with its reasons.

    Attributes
    ----------
    actuator : ActuatorParams
        The sized parameters.
    authority_ratio : float
        Incremental authority either way about the static load, over the static
        load (-).
    design_velocity : float
        Peak suspension deflection velocity the valve passes at full spool (m/s).
    notes : tuple of str
        One line per choice: the value and its reason.
    """

    actuator: ActuatorParams
    authority_ratio: float
    design_velocity: float
    notes: tuple[str, ...]


def size_actuator(
    vehicle: VehicleParams,
    *,
    authority_ratio: float = TABLE4_AUTHORITY_RATIO,
    supply_pressure: float = _T4_PS,
    return_pressure: float = 0.0,
    bump_speed: float = 10.0,
    bump_height: float = 0.11,
    bump_length: float = 0.6,
) -> ActuatorSizing:
    """Size the valve-controlled cylinder for a vehicle by the rules Table 4's follows.

    The rules, each with its reason (the module docstring shows that Table 4's
    cylinder follows the first two for the paper's truck, to 0.7 %):

    1. **Static load at the middle of the envelope.** The cylinder carries the
       sprung weight ``F_0 = m_s g`` (``static_load_share = 1``). With the total
       force spanning ``[-(A2 p_s - A1 p_o), A1 p_s - A2 p_o]`` (``[-A2 p_s, A1 p_s]``
       for ``p_o = 0``), ``F_0`` at its middle, ``(A1 - A2)(p_s + p_o) / 2 = F_0``, gives the same
       authority in push and pull, so the controllers' symmetric clip wastes none;
       at rest both chambers then sit at ``(p_s + p_o) / 2`` (the null bridge's
       ``p_1 + p_2 = p_s + p_o`` meets the force balance there), so every land
       sees the drop the valve is sized at (rule 4).
    2. **A stated incremental authority.** The half-width of the envelope,
       ``(A1 + A2)(p_s - p_o) / 2 = authority_ratio F_0``; the default is Table 4's
       ratio (1.571). Rules 1 and 2 fix both areas at a given supply pressure;
       ``n = A2 / A1`` follows from the ratio alone.
    3. **Supply pressure** Table 4's 25 MPa by default (a common industrial
       servo pressure), so a smaller vehicle gets a smaller bore, not a lower
       pressure; pass another to trade bore against pressure.
    4. **Valve flow for the design bump**: ``A1`` times the passive car's peak
       deflection velocity on the bump (:func:`bump_deflection_velocity`, the
       study's 0.11 m x 0.6 m at 10 m/s by default) at full spool and a
       supply-land drop of ``(p_s - p_o) / 2`` (:func:`size_port_area_gradient`),
       rated at that drop: with ``F_d = 0`` the cylinder follows the bump.
    5. **Stroke** ``2 (travel_limit + END_CUSHION)``: the travel either way plus
       Table 4's 15 mm end cushion; chamber volumes at mid-stroke are the swept
       half-stroke plus a dead volume of manifold and hose in proportion to the
       piston area (Table 4's 1.5e-4 m^3 per 5.67e-3 m^2), so the oil spring
       scales with the cylinder; where that oil spring is stiffer than
       :data:`OIL_SPRING_RATIO` times ``k_s``, the dead volume (hose, or an
       accumulator) grows until it is not, so that the force loop keeps a
       valve-gain margin.
    6. **The same fluid, valve family, relief and make-up valves**: Table 4's
       ``C_d``, ``rho``, ``beta_e``; the default spool travel, underlap, time
       constant; the check valves' conductance per unit area; the orifice
       transition pressure and the check-valve band as the same fractions of
       ``p_s - p_o`` (1 MPa and 0.1 MPa at 25 MPa).
    7. **Seals in proportion to the bore**: viscous friction and internal
       leakage scale with the seal perimeter (``sqrt(A1)``), the piston and rod
       mass with the area and the stroke (it is part of ``m_u``, not added).

    Parameters
    ----------
    vehicle : VehicleParams
        The vehicle the cylinder carries (sprung mass, travel limit, and the
        passive suspension for the bump's deflection velocity).
    authority_ratio : float
        Incremental force either way about the static load, as a multiple of
        the static load ``m_s g`` (-), > 1 (at 1 the rod chamber vanishes).
    supply_pressure : float
        p_s (Pa), > ``return_pressure``.
    return_pressure : float
        p_o (Pa), >= 0.
    bump_speed, bump_height, bump_length : float
        The design bump (m/s, m, m) of :func:`bump_deflection_velocity`.

    Returns
    -------
    ActuatorSizing

    Raises
    ------
    ParameterError
        For a ratio not above 1, pressures out of order, or a bad bump.
    """
    if not isinstance(vehicle, VehicleParams):
        raise ParameterError(f"vehicle must be a VehicleParams; got {type(vehicle).__name__}")
    ratio = check_number("authority_ratio", authority_ratio, "(-)", minimum=1.0,
                         error=ParameterError)
    p_s = check_number("supply_pressure", supply_pressure, "Pa", error=ParameterError)
    p_o = check_number("return_pressure", return_pressure, "Pa", strict=False,
                       error=ParameterError)
    if p_o >= p_s:
        raise ParameterError(
            f"return_pressure must be < supply_pressure ({p_s:g} Pa); got {p_o:g} Pa"
        )
    f0 = vehicle.sprung_mass * GRAVITY
    diff = 2.0 * f0 / (p_s + p_o)  # A1 - A2 (rule 1)
    total = 2.0 * ratio * f0 / (p_s - p_o)  # A1 + A2 (rule 2)
    a1, a2 = 0.5 * (total + diff), 0.5 * (total - diff)
    if a2 <= 0.0:
        raise ParameterError(
            f"authority_ratio = {ratio:g} with p_o = {p_o:g} Pa leaves no rod chamber "
            f"(A2 = {a2:g} m^2); raise authority_ratio above (p_s + p_o)/(p_s - p_o) = "
            f"{(p_s + p_o) / (p_s - p_o):g}"
        )
    velocity = bump_deflection_velocity(vehicle, speed=bump_speed, bump_height=bump_height,
                                        bump_length=bump_length)
    base = ActuatorParams.paper()
    span = p_s - p_o
    half = vehicle.travel_limit + END_CUSHION
    scale = a1 / _T4_A1
    seal = math.sqrt(scale)
    dead = _DEAD_VOLUME_PER_AREA * a1
    beta = ActuatorParams.paper().bulk_modulus

    def oil_spring(d: float) -> float:
        return beta * (a1 ** 2 / (a1 * half + d) + a2 ** 2 / (a2 * half + d))

    ceiling = OIL_SPRING_RATIO * vehicle.suspension_stiffness
    softened = oil_spring(dead) > ceiling
    if softened:  # k_h falls monotonically with the dead volume, to 0
        hi = dead
        while oil_spring(hi) > ceiling:
            hi *= 2.0
        dead = float(sopt.brentq(lambda d: oil_spring(d) - ceiling, dead, hi, rtol=1e-12))
    draft = dataclasses.replace(
        base,
        piston_area=a1,
        annulus_area=a2,
        supply_pressure=p_s,
        return_pressure=p_o,
        valve_rated_pressure_drop=0.5 * span,
        chamber_volume_1=a1 * half + dead,
        chamber_volume_2=a2 * half + dead,
        stroke=2.0 * half,
        internal_leakage=base.internal_leakage * seal,
        viscous_friction=base.viscous_friction * seal,
        piston_mass=base.piston_mass * scale * (2.0 * half / base.stroke),
        orifice_transition_pressure=base.orifice_transition_pressure * span / _T4_PS,
        check_valve_band=base.check_valve_band * span / _T4_PS,
    )
    w = size_port_area_gradient(draft, velocity=velocity, pressure_drop=0.5 * span)
    act = dataclasses.replace(draft, port_area_gradient=w)
    d_bore = 2.0 * math.sqrt(a1 / math.pi)
    notes = (
        f"static load m_s g = {f0:.4g} N at the middle of the envelope and an incremental "
        f"authority of {ratio:.4g} x that ({ratio * f0:.4g} N either way): A1 = {a1:.4g} m^2 "
        f"(bore {1e3 * d_bore:.1f} mm), A2 = {a2:.4g} m^2 (n = {a2 / a1:.4f})",
        f"supply pressure {p_s / 1e6:.4g} MPa, return {p_o / 1e6:.4g} MPa",
        f"valve passes A1 x {velocity:.4g} m/s (the passive car's peak deflection velocity "
        f"on the {bump_height:g} m x {bump_length:g} m bump at {bump_speed:g} m/s) at full "
        f"spool and {0.5 * span / 1e6:.4g} MPa per land: w = {w:.4g} m",
        f"stroke {2 * half:.4g} m (travel +/-{vehicle.travel_limit:g} m plus "
        f"{1e3 * END_CUSHION:g} mm end cushion each way); dead volume {dead:.3g} m^3 per "
        "chamber " + (f"(hose or accumulator: the oil spring {oil_spring(dead):.3g} N/m held at "
                      f"{OIL_SPRING_RATIO:g} x k_s, so that the force loop keeps a valve-gain "
                      "margin)" if softened else "(Table 4's in proportion to A1)"),
        "Table 4's fluid (C_d, rho, beta_e), the default valve family (spool travel, "
        "underlap, time constant) and check valves; seals (friction, leakage) in "
        "proportion to the bore",
    )
    return ActuatorSizing(act, ratio, velocity, notes)


_AUTHORITY_WARN = (0.5, 6.0)
"""Incremental authority (either way) over the static load outside which an actuator
is flagged as too weak or far oversized for the vehicle (-)."""

_MIDDLE_WARN = (0.3, 0.7)
"""Position of the static load in the force envelope (0 full pull, 1 full push)
outside which one direction has much less authority than the other (-)."""

_STROKE_WARN = 0.1
"""Stroke beyond twice the travel limit plus this (m) is flagged: dead length softens
the oil spring and lowers the hydraulic mode."""


def check_actuator(vehicle: VehicleParams, actuator: ActuatorParams) -> tuple[str, ...]:
    """Check an actuator against the vehicle it is to carry.

    Errors (raised) for an actuator that cannot carry the vehicle; warnings
    (returned) for one that can but does not fit it:

    * error: the static load ``share m_s g`` outside the envelope
      ``(-(A2 p_s - A1 p_o), A1 p_s - A2 p_o)``, or a stroke shorter than twice
      the travel limit;
    * warning: an incremental authority either way below 0.5 or above 6 times
      the static load (a sized actuator has 1.57; the paper's cylinder on a
      400 kg car has 35); the static load outside the middle 40 % of the
      envelope (one direction then has much less authority); a stroke more
      than 0.1 m longer than twice the travel.

    Parameters
    ----------
    vehicle : VehicleParams
        The vehicle.
    actuator : ActuatorParams
        The actuator.

    Returns
    -------
    tuple of str
        The warnings (empty when the actuator fits), each naming the figure,
        its range and the fix.

    Raises
    ------
    ParameterError
        If the actuator cannot carry the vehicle.
    """
    if not isinstance(vehicle, VehicleParams):
        raise ParameterError(f"vehicle must be a VehicleParams; got {type(vehicle).__name__}")
    if not isinstance(actuator, ActuatorParams):
        raise ParameterError(
            f"actuator must be an ActuatorParams; got {type(actuator).__name__}"
        )
    a = actuator
    f0 = a.static_load_share * vehicle.sprung_mass * GRAVITY
    push, pull = a.max_push_force, a.max_pull_force
    if not -pull < f0 < push:
        raise ParameterError(
            f"the actuator cannot carry the vehicle: static load share*m_s*g = {f0:.4g} N "
            f"lies outside its envelope ({-pull:.4g}, {push:.4g}) N; raise the areas or the "
            "supply pressure, or size one with size_actuator(vehicle)"
        )
    if a.stroke < 2.0 * vehicle.travel_limit:
        raise ParameterError(
            f"the actuator's stroke {a.stroke:g} m is shorter than the travel 2 x "
            f"{vehicle.travel_limit:g} m; lengthen the stroke (and the chamber volumes) or "
            "size one with size_actuator(vehicle)"
        )
    warnings_ = []
    fix = "; size_actuator(vehicle) gives one sized for it"
    ref = abs(f0) if f0 != 0.0 else vehicle.sprung_mass * GRAVITY
    for label, auth in (("push", push - f0), ("pull", pull + f0)):
        ratio = auth / ref
        if ratio < _AUTHORITY_WARN[0]:
            warnings_.append(
                f"the actuator's {label} authority is {auth:.4g} N, {ratio:.3g} x the static "
                f"load {ref:.4g} N (expected {_AUTHORITY_WARN[0]:g} .. {_AUTHORITY_WARN[1]:g}): "
                f"the force limit will bind often{fix}"
            )
        elif ratio > _AUTHORITY_WARN[1]:
            warnings_.append(
                f"the actuator's {label} authority is {auth:.4g} N, {ratio:.3g} x the static "
                f"load {ref:.4g} N (expected {_AUTHORITY_WARN[0]:g} .. {_AUTHORITY_WARN[1]:g}): "
                "it is sized for a much heavier vehicle, so its valve gain, leakage and "
                f"friction are out of scale{fix}"
            )
    where = (f0 + pull) / (push + pull)
    if not _MIDDLE_WARN[0] <= where <= _MIDDLE_WARN[1]:
        warnings_.append(
            f"the static load sits at {100 * where:.0f} % of the actuator's envelope "
            f"(0 % full pull, 100 % full push; expected {100 * _MIDDLE_WARN[0]:.0f} .. "
            f"{100 * _MIDDLE_WARN[1]:.0f} %): static load pressure F_0/A1 = "
            f"{f0 / a.piston_area / 1e6:.3g} MPa against p_s = {a.supply_pressure / 1e6:.3g} "
            f"MPa, so one direction has far less authority{fix}"
        )
    if a.stroke > 2.0 * vehicle.travel_limit + _STROKE_WARN:
        warnings_.append(
            f"the actuator's stroke {a.stroke:g} m is over {_STROKE_WARN:g} m longer than "
            f"the travel 2 x {vehicle.travel_limit:g} m: its dead length softens the oil "
            f"spring{fix}"
        )
    return tuple(warnings_)
