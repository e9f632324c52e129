"""Valve-controlled asymmetric hydraulic cylinder, paper section 2.3, equations (11)-(25).

The actuator is a four-way servo valve feeding an asymmetric cylinder (rodless
chamber 1, area ``A1``; rod chamber 2, area ``A2 = n A1``) mounted between body
and wheel. Pressures are in Pa relative to the return line datum (``p_o``,
0 in the paper); the piston displacement is the suspension deflection
``x_p = z_s - z_u`` (extension positive) and its velocity ``v_p = dz_s - dz_u``.

Two-chamber model (what the plant integrates)
---------------------------------------------
* Servo valve, first order: ``dx_v = (sat(x_v_cmd) - x_v) / tau_v``; ``sat`` is
  :func:`smooth_clip`, exact for ``|x_v_cmd| <= 0.98 x_v,max`` and never above
  ``x_v,max``.
* Orifice flows (11)-(12) and their retracting counterparts, both lands of each
  chamber at once::

      q_1 = K [ r(x_v) s(p_s - p_1) - r(-x_v) s(p_1 - p_o) ]   (into chamber 1)
      q_2 = K [ r(x_v) s(p_2 - p_o) - r(-x_v) s(p_s - p_2) ]   (out of chamber 2)

  with ``K = C_d w sqrt(2/rho)``, ``r`` the positive part of the spool opening
  (:func:`smooth_ramp` over the spool underlap, which is also the valve's null
  leakage) and ``s`` the signed square root (:func:`signed_sqrt`, laminar below
  the transition pressure). For ``x_v > underlap`` and pressure drops above the
  transition pressure these are (11)-(12) exactly.
* Continuity (17)-(18), read with the signs that make the printed reduced form
  (19) follow (extension grows chamber 1 and shrinks chamber 2; the paper's
  (18) prints ``V_b + A2 x_p`` and ``+ dp_2``, and (17) prints ``- C_b p_2``
  where ``(19)``'s ``C_t`` and ``C_1`` need ``- C_a p_2``)::

      (V_a + A1 x_p)/beta_e dp_1 =  q_1 - A1 v_p - C_a (p_1 - p_2) - C_b p_1 - q_r1 + q_c1
      (V_b - A2 x_p)/beta_e dp_2 = -q_2 + A2 v_p + C_a (p_1 - p_2) - C_b p_2 - q_r2 + q_c2

  ``C_a`` is the internal (cross-piston) leakage, ``C_b`` the external
  leakage of each chamber to the drain (at 0 Pa).
* Relief (``q_r``, chamber to supply line) and anti-cavitation make-up
  (``q_c``, return line to chamber) check valves: smooth stiff conductances
  ``g A_i`` that are exactly zero for ``p_o <= p_i <= p_s`` and open over a band
  ``delta`` beyond it. A chamber driven at piston velocity ``v`` with the servo
  valve closed settles at ``p_s + delta + v/g`` (or ``p_o - delta - v/g``), so the
  pressures stay in ``[p_o - m, p_s + m]`` with ``m = 2 delta + v/g``
  (:func:`check_valve_margin`); with the defaults ``m`` is about 1.4 MPa at the
  bump's 3.56 m/s.
* Force on body and wheel: ``F = A1 p_1 - A2 p_2 - B_p v_p - F_0``. The
  quarter-car coordinates are deviations from static equilibrium, where the
  cylinder carries ``F_0 = share m_s g``; ``F`` is the increment about it.
* ``m_t`` (piston and rod) moves with the wheel and is part of Table 4's
  unsprung mass ``m_u``; it is not added again. It appears only in the reduced
  force balance (20)/(26).

Reduced load-pressure form (13)-(16), (19), (23)-(24)
------------------------------------------------------
:func:`printed_reduced_coefficients` gives ``V_t``, ``C_t``, ``C_1``, ``C_2`` as
printed; :func:`derive_reduced_coefficients` derives them symbolically from the
two-chamber continuity on the steady-flow manifold (15)-(16) (``q_2 = n q_1``),
and they agree. The reduced model :func:`reduced_load_pressure_rate` agrees with
the two-chamber one while the pressures ride that manifold: spool of one sign
and well outside the underlap, pressure drops above the transition pressure,
signals slow compared with the chamber pressure poles, ``|x_p|`` small against
the chamber lengths, and negligible leakage next to the valve flow.

Smoothing (all C2, exact outside their bands, so Jacobians exist everywhere):
``spool_underlap`` (20 um) for the spool sign, ``orifice_transition_pressure``
(1 MPa) for the square root (it bounds the stiffness ``dq/dp`` of a wide-open
port near zero pressure drop, which would otherwise be unbounded, to keep
fixed-step RK4 stable at 1e-4 s), ``check_valve_band`` (0.1 MPa).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from ..exceptions import ParameterError
from ..params import GRAVITY, ParamsBase, VehicleParams, quantity

__all__ = [
    "ActuatorParams",
    "HydraulicExpressions",
    "OperatingPoint",
    "smooth_ramp",
    "smooth_clip",
    "signed_sqrt",
    "hydraulic_expressions",
    "hydraulic_function",
    "operating_point",
    "valve_coefficients",
    "check_valve_margin",
    "bump_deflection_velocity",
    "size_port_area_gradient",
    "load_flow",
    "load_pressure",
    "manifold_chamber_pressures",
    "printed_reduced_coefficients",
    "derive_reduced_coefficients",
    "reduced_load_flow",
    "reduced_load_pressure_rate",
]

_T4 = "paper, Table 4"

@dataclasses.dataclass(frozen=True)
class ActuatorParams(ParamsBase):
    """Servo valve and asymmetric cylinder of section 2.3, in SI units.

    Table 4 gives ``C_d``, ``rho``, ``beta_e``, ``A1``, ``A2`` and ``p_s``; the rest
    are documented defaults (each field's ``source`` says why), sized for the
    paper's study: the valve passes ``A1`` times the passive suspension's peak
    deflection velocity on the 0.11 m bump at 36 km/h (3.56 m/s) at a supply-land
    drop of ``p_s/2`` (the drop at the static point, where ``p_1 ~ p_2 ~ p_s/2``).
    """

    toml_table: ClassVar[str] = "actuator"

    discharge_coefficient: float = quantity(
        "-", _T4 + ": C_d = 0.7 (dimensionless; the listing's m^3/h is a typo)", maximum=1.0
    )
    """C_d, servo-valve port discharge coefficient (-)."""
    oil_density: float = quantity("kg/m^3", _T4 + ": rho = 860")
    """rho, oil density (kg/m^3)."""
    bulk_modulus: float = quantity("Pa", _T4 + ": beta_e = 7.0e8")
    """beta_e, effective bulk modulus of the oil (Pa)."""
    piston_area: float = quantity("m^2", _T4 + ": A1 = 5.67e-3 (rodless chamber)")
    """A1, piston area of the rodless chamber 1 (m^2)."""
    annulus_area: float = quantity("m^2", _T4 + ": A2 = 1.26e-3 (rod chamber)")
    """A2, annulus area of the rod chamber 2 (m^2); n = A2/A1."""
    supply_pressure: float = quantity("Pa", _T4 + ": p_s = 2.5e7")
    """p_s, constant supply pressure (Pa), assumption II."""
    return_pressure: float = quantity(
        "Pa", "paper, section 2.3 assumption II: p_o = 0", strict=False
    )
    """p_o, return-line pressure (Pa)."""
    port_area_gradient: float = quantity(
        "m",
        "sized so that the valve passes the flow the 0.11 m bump needs at 36 km/h: "
        "A1 * 3.558 m/s = 0.0202 m^3/s (1210 L/min, ~640 L/min rated at 3.5 MPa per "
        "land) at full spool and p_s/2 = 12.5 MPa across the land: "
        "w = Q / (C_d x_v,max sqrt(2 dp/rho)) = 0.0845 m",
    )
    """w, port area gradient (m): open area per unit spool travel."""
    spool_travel: float = quantity(
        "m", "+/-2 mm, a typical main-stage stroke of a three-stage ~600 L/min servo valve"
    )
    """x_v,max, maximum spool displacement either way (m)."""
    spool_underlap: float = quantity(
        "m",
        "20 um (1 % of travel): smoothing width of the spool sign, read as an underlap "
        "whose null leakage is about 2.3 L/min per land at 12.5 MPa, typical of large "
        "servo valves; 0 gives the ideal critically lapped valve (kink at null)",
        strict=False,
    )
    """Width of the region around null where both lands of a chamber conduct (m)."""
    valve_time_constant: float = quantity(
        "s",
        "2 ms: first-order equivalent of an ~80 Hz small-signal bandwidth, a "
        "high-response three-stage valve of this size",
    )
    """tau_v, servo-valve spool time constant (s)."""
    valve_rated_pressure_drop: float = quantity(
        "Pa",
        "p_s/2 = 12.5 MPa per land: the supply-land drop at the static point, the "
        "drop the valve was sized at",
    )
    """Per-land pressure drop at which the valve's maximum flow is quoted (Pa)."""
    chamber_volume_1: float = quantity(
        "m^3",
        "V_a at mid-stroke: A1 * 0.125 m (half the 0.25 m stroke) + 1.5e-4 m^3 of "
        "manifold and short hose",
    )
    """V_a, volume of chamber 1 at mid-stroke x_p = 0, lines included (m^3)."""
    chamber_volume_2: float = quantity(
        "m^3",
        "V_b at mid-stroke: A2 * 0.125 m + 1.5e-4 m^3 of manifold and short hose",
    )
    """V_b, volume of chamber 2 at mid-stroke x_p = 0, lines included (m^3)."""
    stroke: float = quantity(
        "m", "0.25 m: the +/-110 mm travel limit plus 15 mm of end cushion either way"
    )
    """Total piston stroke (m); the static position is mid-stroke."""
    internal_leakage: float = quantity(
        "m^3/(s Pa)",
        "C_a = 2e-13: worn-in piston seal, 0.15 L/min at 12.5 MPa across the piston",
        strict=False,
    )
    """C_a, internal (cross-piston) leakage coefficient (m^3/(s Pa))."""
    external_leakage: float = quantity(
        "m^3/(s Pa)", "C_b = 0: modern rod seals leak practically nothing", strict=False
    )
    """C_b, external leakage coefficient of each chamber to the drain (m^3/(s Pa))."""
    piston_mass: float = quantity(
        "kg",
        "m_t = 16 kg: 75 mm steel rod (0.4 m) and 85 mm piston; moves with the "
        "wheel and is part of Table 4's m_u",
        strict=False,
    )
    """m_t, piston and rod mass (kg), counted in the unsprung mass."""
    viscous_friction: float = quantity(
        "N s/m", "B_p = 1500: linearised seal friction of an 85 mm bore cylinder", strict=False
    )
    """B_p, viscous friction coefficient of piston and rod seals (N s/m)."""
    static_load_share: float = quantity(
        "-",
        "1.0: the cylinder carries the whole sprung weight (the midpoint of its "
        "envelope, 55.1 kN, is m_s g = 54.7 kN; see docs/paper-reading.md)",
        strict=False,
        maximum=1.0,
    )
    """Fraction of m_s g the cylinder carries at static equilibrium (-)."""
    orifice_transition_pressure: float = quantity(
        "Pa",
        "1 MPa: laminar-turbulent blend of the orifice law, chosen to bound the "
        "stiffness of a wide-open port near zero drop (fixed-step RK4 at 1e-4 s); "
        "flows are exact above it",
    )
    """Pressure drop below which the orifice flow is a smooth odd polynomial (Pa)."""
    check_valve_conductance: float = quantity(
        "m/(s Pa)",
        "g = 3.0e-6 per unit piston area: a closed-valve chamber moving at the bump's "
        "3.56 m/s is held within 1.4 MPa of [p_o, p_s]; stiffer needs a step below 1e-4 s",
    )
    """g, relief/anti-cavitation conductance per unit area; chamber i gets g A_i."""
    check_valve_band: float = quantity(
        "Pa", "0.1 MPa: opening band of the relief and make-up check valves"
    )
    """delta, pressure band over which the check valves open smoothly (Pa)."""

    @classmethod
    def paper(cls) -> ActuatorParams:
        """Table 4's hydraulic values with the documented defaults for the rest."""
        a1, a2 = 5.67e-3, 1.26e-3
        half = 0.125
        return cls(
            discharge_coefficient=0.7,
            oil_density=860.0,
            bulk_modulus=7.0e8,
            piston_area=a1,
            annulus_area=a2,
            supply_pressure=2.5e7,
            return_pressure=0.0,
            port_area_gradient=0.0845,
            spool_travel=2.0e-3,
            spool_underlap=2.0e-5,
            valve_time_constant=2.0e-3,
            valve_rated_pressure_drop=1.25e7,
            chamber_volume_1=round(a1 * half + 1.5e-4, 10),
            chamber_volume_2=round(a2 * half + 1.5e-4, 10),
            stroke=2 * half,
            internal_leakage=2.0e-13,
            external_leakage=0.0,
            piston_mass=16.0,
            viscous_friction=1500.0,
            static_load_share=1.0,
            orifice_transition_pressure=1.0e6,
            check_valve_conductance=3.0e-6,
            check_valve_band=1.0e5,
        )

    @classmethod
    def default(cls) -> ActuatorParams:
        """The default actuator: :meth:`paper` (also ``data/actuator_default.toml``)."""
        return cls.paper()

    def _check(self) -> None:
        if self.annulus_area > self.piston_area:
            raise ParameterError(
                f"annulus_area must be <= piston_area ({self.piston_area:g} m^2): the rod "
                f"side cannot be larger than the piston (n = A2/A1 <= 1, n = 1 a "
                f"double-rod cylinder); got {self.annulus_area:g} m^2"
            )
        if self.return_pressure >= self.supply_pressure:
            raise ParameterError(
                f"return_pressure must be < supply_pressure ({self.supply_pressure:g} Pa); "
                f"got {self.return_pressure:g} Pa"
            )
        span = self.supply_pressure - self.return_pressure
        if self.valve_rated_pressure_drop > span:
            raise ParameterError(
                f"valve_rated_pressure_drop must be <= p_s - p_o = {span:g} Pa; got "
                f"{self.valve_rated_pressure_drop:g} Pa"
            )
        if self.orifice_transition_pressure > 0.25 * span:
            raise ParameterError(
                f"orifice_transition_pressure must be <= (p_s - p_o)/4 = {0.25 * span:g} Pa "
                f"so that the orifice law holds over most of the range; got "
                f"{self.orifice_transition_pressure:g} Pa"
            )
        if self.check_valve_band > 0.1 * span:
            raise ParameterError(
                f"check_valve_band must be <= (p_s - p_o)/10 = {0.1 * span:g} Pa; got "
                f"{self.check_valve_band:g} Pa"
            )
        if self.spool_underlap > 0.25 * self.spool_travel:
            raise ParameterError(
                f"spool_underlap must be <= spool_travel/4 = {0.25 * self.spool_travel:g} m; "
                f"got {self.spool_underlap:g} m"
            )
        half = 0.5 * self.stroke
        for name, vol, area in (
            ("chamber_volume_1", self.chamber_volume_1, self.piston_area),
            ("chamber_volume_2", self.chamber_volume_2, self.annulus_area),
        ):
            if vol <= area * half:
                raise ParameterError(
                    f"{name} must be > its swept half-stroke volume {area * half:g} m^3 "
                    f"(area x stroke/2) so the chamber never empties; got {vol:g} m^3"
                )

    @property
    def area_ratio(self) -> float:
        """n = A2/A1 (-)."""
        return self.annulus_area / self.piston_area

    @property
    def valve_flow_constant(self) -> float:
        """K = C_d w sqrt(2/rho) (m^2 sqrt(m^3/kg)): q = K x_v sqrt(dp)."""
        return self.discharge_coefficient * self.port_area_gradient * math.sqrt(
            2.0 / self.oil_density
        )

    @property
    def max_push_force(self) -> float:
        """A1 p_s - A2 p_o, largest total cylinder force in extension (N)."""
        return self.piston_area * self.supply_pressure - self.annulus_area * self.return_pressure

    @property
    def max_pull_force(self) -> float:
        """A2 p_s - A1 p_o, largest total pull (N, a positive magnitude)."""
        return self.annulus_area * self.supply_pressure - self.piston_area * self.return_pressure

    def chamber_end_volumes(self) -> tuple[float, float]:
        """Volumes left in chambers 1 and 2 at the stroke ends (m^3), the volume floors."""
        half = 0.5 * self.stroke
        return (
            self.chamber_volume_1 - self.piston_area * half,
            self.chamber_volume_2 - self.annulus_area * half,
        )


# ----------------------------------------------------------------------------
# Smooth primitives (C2, exact outside their band)
# ----------------------------------------------------------------------------


def smooth_ramp(x: Any, width: float) -> Any:
    """C2 approximation of ``max(x, 0)``: exact for ``|x| >= width``.

    Inside the band it is ``x/2 + width (3/16 + 3/8 s^2 - 1/16 s^4)``, ``s = x/width``,
    which matches value, slope and curvature at ``s = +/-1``; ``smooth_ramp(0) =
    3 width/16``. ``width = 0`` gives the exact (kinked) ``max(x, 0)``.
    """
    if width <= 0.0:
        return ca.fmax(x, 0.0)
    s = x / width
    inner = 0.5 * x + width * (3.0 / 16.0 + 3.0 / 8.0 * s**2 - 1.0 / 16.0 * s**4)
    return ca.if_else(x >= width, x, ca.if_else(x <= -width, 0.0 * x, inner))


def smooth_clip(u: Any, limit: float, band: float) -> Any:
    """Smooth saturation to ``[-limit, limit]``: exact for ``|u| <= limit - band``.

    ``u - r(u - limit) + r(-u - limit)`` with ``r`` = :func:`smooth_ramp` of width
    ``band``; monotone and never beyond ``limit``.
    """
    return u - smooth_ramp(u - limit, band) + smooth_ramp(-u - limit, band)


def signed_sqrt(dp: Any, transition: float) -> Any:
    """Signed square root ``sign(dp) sqrt(|dp|)`` with a laminar core (sqrt(Pa)).

    Exact for ``|dp| >= transition``; inside it is the odd quintic
    ``sqrt(transition) (45 s - 18 s^3 + 5 s^5)/32``, ``s = dp/transition``, which
    matches value, slope and curvature at ``|s| = 1`` and has the finite slope
    ``45/(32 sqrt(transition))`` at zero (an orifice turns laminar at small drops).
    """
    root_t = math.sqrt(transition)
    s = dp / transition
    inner = root_t * (45.0 * s - 18.0 * s**3 + 5.0 * s**5) / 32.0
    outer = ca.sign(dp) * ca.sqrt(ca.fmax(ca.fabs(dp), transition))
    return ca.if_else(ca.fabs(dp) >= transition, outer, inner)


# ----------------------------------------------------------------------------
# Two-chamber model
# ----------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class HydraulicExpressions:
    """Symbolic signals of the two-chamber model (CasADi expressions, SI units).

    Attributes
    ----------
    spool_rate : expression
        dx_v/dt (m/s).
    pressure_rate_1, pressure_rate_2 : expression
        dp_1/dt, dp_2/dt (Pa/s), continuity (17)-(18).
    valve_flow_1 : expression
        q_1, valve flow into chamber 1 (m^3/s), (11).
    valve_flow_2 : expression
        q_2, valve flow out of chamber 2 (m^3/s), (12).
    internal_leakage : expression
        C_a (p_1 - p_2), chamber 1 to chamber 2 (m^3/s).
    relief_flow_1, relief_flow_2 : expression
        Chamber to supply line through the relief check valves (m^3/s).
    makeup_flow_1, makeup_flow_2 : expression
        Return line to chamber through the anti-cavitation check valves (m^3/s).
    volume_1, volume_2 : expression
        Chamber volumes (m^3), floored at the stroke-end volumes.
    pressure_force : expression
        A1 p_1 - A2 p_2, total cylinder pressure force (N).
    force : expression
        A1 p_1 - A2 p_2 - B_p v_p - F_0, the increment on the masses (N).
    load_pressure : expression
        p_L = p_1 - n p_2 (Pa), (14).
    spool_command : expression
        The smoothly saturated spool command (m).
    """

    spool_rate: Any
    pressure_rate_1: Any
    pressure_rate_2: Any
    valve_flow_1: Any
    valve_flow_2: Any
    internal_leakage: Any
    relief_flow_1: Any
    relief_flow_2: Any
    makeup_flow_1: Any
    makeup_flow_2: Any
    volume_1: Any
    volume_2: Any
    pressure_force: Any
    force: Any
    load_pressure: Any
    spool_command: Any


_SPOOL_CLIP_BAND = 0.02
"""Smooth-saturation band of the spool command, as a fraction of the travel."""


def hydraulic_expressions(
    actuator: ActuatorParams,
    x_p: Any,
    v_p: Any,
    x_v: Any,
    p1: Any,
    p2: Any,
    command: Any,
    *,
    static_force: float = 0.0,
) -> HydraulicExpressions:
    """Symbolic two-chamber valve-cylinder model (see the module docstring).

    Parameters
    ----------
    actuator : ActuatorParams
        Valve and cylinder parameters.
    x_p, v_p : expression
        Piston displacement from mid-stroke (m, extension positive) and velocity (m/s).
    x_v : expression
        Spool position (m); positive connects supply to chamber 1.
    p1, p2 : expression
        Chamber pressures (Pa).
    command : expression
        Spool position command (m), saturated smoothly at the spool travel.
    static_force : float
        F_0 (N), the static share of the sprung weight the cylinder carries;
        subtracted so that ``force`` is the increment on the masses.

    Returns
    -------
    HydraulicExpressions
    """
    a = actuator
    k = a.valve_flow_constant
    ps, po = a.supply_pressure, a.return_pressure
    dpt = a.orifice_transition_pressure
    x_max = a.spool_travel

    x_cmd = smooth_clip(command, x_max, _SPOOL_CLIP_BAND * x_max)
    spool_rate = (x_cmd - x_v) / a.valve_time_constant

    open_pos = smooth_ramp(x_v, a.spool_underlap)
    open_neg = smooth_ramp(-x_v, a.spool_underlap)
    q1 = k * (open_pos * signed_sqrt(ps - p1, dpt) - open_neg * signed_sqrt(p1 - po, dpt))
    q2 = k * (open_pos * signed_sqrt(p2 - po, dpt) - open_neg * signed_sqrt(ps - p2, dpt))

    v1_end, v2_end = a.chamber_end_volumes()
    # Volume floors at the stroke ends (the piston meets the end cap there), so a
    # deflection beyond the stroke cannot make a volume vanish.
    vol1 = v1_end + smooth_ramp(a.chamber_volume_1 + a.piston_area * x_p - v1_end, 0.1 * v1_end)
    vol2 = v2_end + smooth_ramp(a.chamber_volume_2 - a.annulus_area * x_p - v2_end, 0.1 * v2_end)

    band = a.check_valve_band
    g1 = a.check_valve_conductance * a.piston_area
    g2 = a.check_valve_conductance * a.annulus_area
    relief1 = g1 * smooth_ramp(p1 - ps - band, band)
    relief2 = g2 * smooth_ramp(p2 - ps - band, band)
    makeup1 = g1 * smooth_ramp(po - band - p1, band)
    makeup2 = g2 * smooth_ramp(po - band - p2, band)

    leak_i = a.internal_leakage * (p1 - p2)
    dp1 = a.bulk_modulus / vol1 * (
        q1 - a.piston_area * v_p - leak_i - a.external_leakage * p1 - relief1 + makeup1
    )
    dp2 = a.bulk_modulus / vol2 * (
        -q2 + a.annulus_area * v_p + leak_i - a.external_leakage * p2 - relief2 + makeup2
    )
    f_press = a.piston_area * p1 - a.annulus_area * p2
    return HydraulicExpressions(
        spool_rate=spool_rate,
        pressure_rate_1=dp1,
        pressure_rate_2=dp2,
        valve_flow_1=q1,
        valve_flow_2=q2,
        internal_leakage=leak_i,
        relief_flow_1=relief1,
        relief_flow_2=relief2,
        makeup_flow_1=makeup1,
        makeup_flow_2=makeup2,
        volume_1=vol1,
        volume_2=vol2,
        pressure_force=f_press,
        force=f_press - a.viscous_friction * v_p - static_force,
        load_pressure=p1 - a.area_ratio * p2,
        spool_command=x_cmd,
    )


_FUNCTION_OUTPUTS = (
    "spool_rate",
    "pressure_rate_1",
    "pressure_rate_2",
    "valve_flow_1",
    "valve_flow_2",
    "internal_leakage",
    "relief_flow_1",
    "relief_flow_2",
    "makeup_flow_1",
    "makeup_flow_2",
    "volume_1",
    "volume_2",
    "pressure_force",
    "force",
    "load_pressure",
    "spool_command",
)


def hydraulic_function(actuator: ActuatorParams, *, static_force: float = 0.0) -> ca.Function:
    """:func:`hydraulic_expressions` wrapped as a CasADi Function.

    Inputs ``(x_p, v_p, x_v, p1, p2, command)``, outputs named after the fields
    of :class:`HydraulicExpressions`; it maps over columns for batch evaluation.
    """
    ins = [ca.SX.sym(n) for n in ("x_p", "v_p", "x_v", "p1", "p2", "command")]
    ex = hydraulic_expressions(actuator, *ins, static_force=static_force)
    return ca.Function(
        "hydraulics",
        ins,
        [getattr(ex, n) for n in _FUNCTION_OUTPUTS],
        ["x_p", "v_p", "x_v", "p1", "p2", "command"],
        list(_FUNCTION_OUTPUTS),
    )


def check_valve_margin(actuator: ActuatorParams, velocity: float) -> float:
    """Pressure margin m (Pa) beyond [p_o, p_s] for a closed-valve chamber at ``velocity``.

    A chamber of area A driven at piston velocity v with no valve flow settles
    where the check valve passes ``A v``: ``g A (p - p_s - delta) = A v``, so the
    overshoot is at most ``m = 2 delta + |v| / g`` (the band adds up to ``delta``).
    """
    return 2.0 * actuator.check_valve_band + abs(velocity) / actuator.check_valve_conductance


# ----------------------------------------------------------------------------
# Operating point and small-signal coefficients
# ----------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class OperatingPoint:
    """Static equilibrium of the cylinder carrying its share of the sprung weight.

    Attributes
    ----------
    static_force : float
        F_0 = share m_s g (N).
    chamber_pressure_1, chamber_pressure_2 : float
        Equilibrium p_1, p_2 (Pa), with leakage and null flows balanced.
    spool_position : float
        Equilibrium spool x_v0 (m) that balances leakage and the bridge.
    load_pressure : float
        p_L0 = p_1 - n p_2 = F_0 / A1 (Pa).
    max_push_force, max_pull_force : float
        Total envelope A1 p_s - A2 p_o and A2 p_s - A1 p_o (N, magnitudes).
    push_authority, pull_authority : float
        Incremental authority about F_0: max_push - F_0 and max_pull + F_0 (N).
    max_velocity : float
        Piston velocity at full spool and the rated per-land drop,
        ``K x_v,max sqrt(dp_rated) / A1`` (m/s), either direction.
    load_mass : float
        Mass the hydraulic spring oscillates, the reduced mass of m_s and m_u
        (m_t is part of m_u) (kg).
    """

    static_force: float
    chamber_pressure_1: float
    chamber_pressure_2: float
    spool_position: float
    load_pressure: float
    max_push_force: float
    max_pull_force: float
    push_authority: float
    pull_authority: float
    max_velocity: float
    load_mass: float


def operating_point(vehicle: VehicleParams, actuator: ActuatorParams) -> OperatingPoint:
    """Solve the static equilibrium of the two-chamber model at mid-stroke.

    With the piston at rest at ``x_p = 0`` the unknowns ``(x_v, p_1, p_2)`` solve
    ``dp_1 = dp_2 = 0`` and ``A1 p_1 - A2 p_2 = F_0`` (Newton on the model itself,
    so the plant's ``x_eq`` is an exact equilibrium).

    Raises
    ------
    ParameterError
        If ``F_0`` is outside the force envelope, the stroke does not cover the
        travel limit, or no equilibrium with ``p_o < p_i < p_s`` exists.
    """
    a = actuator
    f0 = a.static_load_share * vehicle.sprung_mass * GRAVITY
    lo, hi = -a.max_pull_force, a.max_push_force
    if not (lo < f0 < hi):
        raise ParameterError(
            f"static force share*m_s*g = {f0:g} N must lie inside the cylinder envelope "
            f"({lo:g}, {hi:g}) N; lower static_load_share or raise supply_pressure/areas"
        )
    if 0.5 * a.stroke < vehicle.travel_limit:
        raise ParameterError(
            f"stroke must be >= 2 x travel_limit = {2 * vehicle.travel_limit:g} m so the "
            f"cylinder covers the suspension travel; got {a.stroke:g} m"
        )
    z = ca.SX.sym("z", 3)  # scaled unknowns
    xv = z[0] * a.spool_travel
    p1 = a.return_pressure + z[1] * (a.supply_pressure - a.return_pressure)
    p2 = a.return_pressure + z[2] * (a.supply_pressure - a.return_pressure)
    ex = hydraulic_expressions(a, 0.0, 0.0, xv, p1, p2, xv, static_force=f0)
    scale = a.bulk_modulus / a.chamber_volume_1 * a.valve_flow_constant * a.spool_travel
    res = ca.vertcat(
        ex.pressure_rate_1 / scale, ex.pressure_rate_2 / scale, ex.force / a.max_push_force
    )
    newton = ca.rootfinder("op", "newton", ca.Function("g", [z], [res]),
                           {"abstol": 1e-14, "max_iter": 200, "error_on_fail": False})
    span = a.supply_pressure - a.return_pressure
    # The null bridge balances each chamber's two lands, which gives p1 + p2 = p_s + p_o
    # (leakage aside); start there, carrying F0.
    p1_guess = (f0 + a.annulus_area * (a.supply_pressure + a.return_pressure)) / (
        a.piston_area + a.annulus_area
    )
    p2_guess = a.supply_pressure + a.return_pressure - p1_guess
    guess = [0.0, (p1_guess - a.return_pressure) / span, (p2_guess - a.return_pressure) / span]
    z0 = np.clip(np.array(guess), [-1.0, 0.01, 0.01], [1.0, 0.99, 0.99])
    sol = np.array(newton(z0)).ravel()
    resid = np.abs(np.array(ca.Function("g", [z], [res])(sol)).ravel()).max()
    xv0 = float(sol[0] * a.spool_travel)
    p10 = float(a.return_pressure + sol[1] * span)
    p20 = float(a.return_pressure + sol[2] * span)
    inside = all(a.return_pressure < p < a.supply_pressure for p in (p10, p20))
    if not (np.isfinite(resid) and resid < 1e-9 and inside and abs(xv0) < a.spool_travel):
        raise ParameterError(
            f"no static equilibrium with p_o < p_1, p_2 < p_s for F_0 = {f0:g} N "
            f"(found p_1 = {p10:g} Pa, p_2 = {p20:g} Pa, x_v = {xv0:g} m, residual "
            f"{resid:.2g}); check leakage (C_b large against C_a needs x_v < 0 with no "
            "balance) and the envelope"
        )
    k_max = a.valve_flow_constant * a.spool_travel
    m_s, m_u = vehicle.sprung_mass, vehicle.unsprung_mass
    return OperatingPoint(
        static_force=f0,
        chamber_pressure_1=p10,
        chamber_pressure_2=p20,
        spool_position=xv0,
        load_pressure=p10 - a.area_ratio * p20,
        max_push_force=a.max_push_force,
        max_pull_force=a.max_pull_force,
        push_authority=a.max_push_force - f0,
        pull_authority=a.max_pull_force + f0,
        max_velocity=k_max * math.sqrt(a.valve_rated_pressure_drop) / a.piston_area,
        load_mass=m_s * m_u / (m_s + m_u),
    )


def valve_coefficients(actuator: ActuatorParams, op: OperatingPoint) -> dict[str, float]:
    """Small-signal valve and cylinder coefficients at the operating point.

    Returns
    -------
    dict
        ``flow_gain [m^2/s]``: K_q = dq_L/dx_v of the reduced form at null (x_v -> 0+),
        ``C_d w sqrt(2 (p_s - p_L)/(rho (1 + n^3)))``;
        ``flow_gain_retract [m^2/s]``: the same for x_v -> 0-;
        ``flow_pressure_coefficient [m^3/(s Pa)]``: K_c = -dq_L/dp_L at x_v0
        (zero for an ideal critically lapped valve at null);
        ``total_flow_pressure_coefficient [m^3/(s Pa)]``: K_ce = K_c + C_t;
        ``hydraulic_stiffness [N/m]``: beta_e (A1^2/V_a + A2^2/V_b), two chambers
        trapped at mid-stroke;
        ``reduced_hydraulic_stiffness [N/m]``: 4 beta_e A1^2 / V_t of (19);
        ``hydraulic_natural_frequency [Hz]``: sqrt(k_h / load_mass) / (2 pi);
        ``reduced_natural_frequency [Hz]``: the same with the reduced stiffness.
    """
    a = actuator
    n = a.area_ratio
    ps, po = a.supply_pressure, a.return_pressure
    cw = a.discharge_coefficient * a.port_area_gradient
    p_l = op.load_pressure
    # Manifold (15)-(16): p_s - p_1 = (p_s - p_L)/(1+n^3) in extension;
    # retraction: p_1 - p_o = (p_L + n p_s)/(1+n^3) with p_o = 0 (see manifold_chamber_pressures).
    p1e, _ = manifold_chamber_pressures(a, p_l, direction="extend")
    p1r, _ = manifold_chamber_pressures(a, p_l, direction="retract")
    kq = cw * math.sqrt(2.0 / a.oil_density * (ps - p1e))
    kq_r = cw * math.sqrt(2.0 / a.oil_density * (p1r - po))
    xv = abs(op.spool_position)
    kc = cw * xv * math.sqrt(2.0 / a.oil_density) / (2.0 * math.sqrt(ps - p1e)) / (1.0 + n**3)
    coeff = printed_reduced_coefficients(a)
    k_h = a.bulk_modulus * (a.piston_area**2 / a.chamber_volume_1
                            + a.annulus_area**2 / a.chamber_volume_2)
    k_red = 4.0 * a.bulk_modulus * a.piston_area**2 / coeff["total_volume"]
    return {
        "flow_gain [m^2/s]": kq,
        "flow_gain_retract [m^2/s]": kq_r,
        "flow_pressure_coefficient [m^3/(s Pa)]": kc,
        "total_flow_pressure_coefficient [m^3/(s Pa)]": kc + coeff["leakage_coefficient"],
        "hydraulic_stiffness [N/m]": k_h,
        "reduced_hydraulic_stiffness [N/m]": k_red,
        "hydraulic_natural_frequency [Hz]": math.sqrt(k_h / op.load_mass) / (2 * math.pi),
        "reduced_natural_frequency [Hz]": math.sqrt(k_red / op.load_mass) / (2 * math.pi),
    }


# ----------------------------------------------------------------------------
# Valve sizing from the study
# ----------------------------------------------------------------------------


def bump_deflection_velocity(
    vehicle: VehicleParams | None = None,
    *,
    speed: float = 10.0,
    bump_height: float = 0.11,
    bump_length: float = 0.6,
) -> float:
    """Peak suspension deflection velocity |dz_s - dz_u| (m/s) of the passive car on (10).

    Integrates the linear passive quarter car (Table 4, tire damping included)
    over the cosine bump ``h/2 (1 - cos(2 pi v t / l))`` with scipy (rtol 1e-10)
    for 1 s after it starts; the default is the paper's 0.11 m x 0.6 m at 10 m/s.
    """
    from scipy.integrate import solve_ivp

    v = VehicleParams.paper() if vehicle is None else vehicle
    if not (speed > 0 and bump_length > 0 and bump_height >= 0):
        raise ParameterError(
            "speed and bump_length must be > 0 and bump_height >= 0; got "
            f"{speed!r}, {bump_length!r}, {bump_height!r}"
        )
    dur = bump_length / speed
    om = 2 * math.pi * speed / bump_length

    def rhs(t: float, x: np.ndarray) -> list[float]:
        dzr = 0.5 * bump_height * om * math.sin(om * t) if t <= dur else 0.0
        fs = v.suspension_stiffness * x[0] + v.suspension_damping * (x[2] - x[3])
        fd = v.tire_stiffness * x[1] + v.tire_damping * (x[3] - dzr)
        return [x[2] - x[3], x[3] - dzr, -fs / v.sprung_mass, (fs - fd) / v.unsprung_mass]

    sol = solve_ivp(rhs, (0.0, dur + 1.0), np.zeros(4), method="RK45", rtol=1e-10,
                    atol=1e-12, max_step=dur / 200, dense_output=False)
    return float(np.max(np.abs(sol.y[2] - sol.y[3])))


def size_port_area_gradient(
    actuator: ActuatorParams, *, velocity: float, pressure_drop: float
) -> float:
    """Port area gradient w (m) that passes ``A1 * velocity`` at full spool and ``pressure_drop``.

    ``w = A1 v / (C_d x_v,max sqrt(2 dp / rho))``, from (11) with x_v = x_v,max.
    """
    if not (velocity > 0 and pressure_drop > 0):
        raise ParameterError(
            f"velocity and pressure_drop must be > 0; got {velocity!r} m/s, {pressure_drop!r} Pa"
        )
    a = actuator
    return a.piston_area * velocity / (
        a.discharge_coefficient * a.spool_travel * math.sqrt(2.0 * pressure_drop / a.oil_density)
    )


# ----------------------------------------------------------------------------
# Reduced load-pressure form (13)-(16), (19), (23)-(24)
# ----------------------------------------------------------------------------


def load_flow(q1: Any, q2: Any, n: float) -> Any:
    """q_L = (q_1 + n q_2) / (1 + n^2), equation (13) (m^3/s)."""
    return (q1 + n * q2) / (1.0 + n**2)


def load_pressure(p1: Any, p2: Any, n: float) -> Any:
    """p_L = p_1 - n p_2, equation (14) (Pa)."""
    return p1 - n * p2


def manifold_chamber_pressures(
    actuator: ActuatorParams, p_l: Any, *, direction: str = "extend"
) -> tuple[Any, Any]:
    """Chamber pressures on the steady-flow manifold ``q_2 = n q_1`` for load pressure p_L.

    ``direction="extend"`` (x_v > 0) is (15)-(16) with ``p_o`` kept,
    ``p_1 = (p_L + n^3 p_s + n p_o)/(1+n^3)``, ``p_2 = (n^2 (p_s - p_L) + p_o)/(1+n^3)``;
    ``"retract"`` (x_v < 0) is its counterpart, which the paper uses for (23)-(24)
    but does not print, ``p_1 = (p_L + n p_s + n^3 p_o)/(1+n^3)``,
    ``p_2 = (p_s - n^2 p_L + n^2 p_o)/(1+n^3)``. With ``p_o = 0``::

        extend:  p_1 = (p_L + n^3 p_s)/(1+n^3),  p_2 = n^2 (p_s - p_L)/(1+n^3)
        retract: p_1 = (p_L + n p_s)/(1+n^3),    p_2 = (p_s - n^2 p_L)/(1+n^3)
    """
    a = actuator
    n, ps, po = a.area_ratio, a.supply_pressure, a.return_pressure
    d = 1.0 + n**3
    if direction == "extend":
        # p_s - p_1 = (p_2 - p_o)/n^2 and p_L = p_1 - n p_2.
        p1 = (p_l + n**3 * ps + n * po) / d
        p2 = (n**2 * (ps - p_l) + po) / d
    elif direction == "retract":
        # p_1 - p_o = (p_s - p_2)/n^2 and p_L = p_1 - n p_2.
        p1 = (p_l + n * ps + n**3 * po) / d
        p2 = (ps - n**2 * p_l + n**2 * po) / d
    else:
        raise ParameterError(f"direction must be 'extend' or 'retract'; got {direction!r}")
    return p1, p2


def printed_reduced_coefficients(actuator: ActuatorParams) -> dict[str, float]:
    """V_t, C_t, C_1, C_2 of (19) and (24) exactly as printed.

    Returns
    -------
    dict
        ``total_volume`` V_t = 4 (V_a + n^3 V_b)/((1+n^3)(1+n^2)) (m^3),
        ``leakage_coefficient`` C_t = (1+n) C_a/(1+n^3) + C_b/(1+n^2),
        ``supply_coefficient_extend`` C_1 = n^2 (n^2-1) C_a/((1+n^2)(1+n^3)),
        ``supply_coefficient_retract`` C_2 = (n^2-1) C_a/((1+n^2)(1+n^3)) (m^3/(s Pa)).
    """
    a = actuator
    n = a.area_ratio
    ca_, cb = a.internal_leakage, a.external_leakage
    d2, d3 = 1.0 + n**2, 1.0 + n**3
    return {
        "total_volume": 4.0 * (a.chamber_volume_1 + n**3 * a.chamber_volume_2) / (d3 * d2),
        "leakage_coefficient": (1.0 + n) / d3 * ca_ + cb / d2,
        "supply_coefficient_extend": n**2 * (n**2 - 1.0) / (d2 * d3) * ca_,
        "supply_coefficient_retract": (n**2 - 1.0) / (d2 * d3) * ca_,
    }


def derive_reduced_coefficients(
    actuator: ActuatorParams, *, direction: str = "extend"
) -> dict[str, float]:
    """Derive the coefficients of (19)/(23) from the two-chamber continuity.

    Substitutes the steady-flow manifold (:func:`manifold_chamber_pressures`)
    into the chamber equations (17)-(18) at mid-stroke, forms q_L by (13) and
    reads the coefficients off by CasADi differentiation::

        q_L = A_eff dx_p + V_t/(4 beta_e) dp_L + C_t p_L + C_s p_s

    Returns
    -------
    dict
        ``effective_area`` (m^2, = A1), ``total_volume`` V_t (m^3),
        ``leakage_coefficient`` C_t and ``supply_coefficient`` C_s (C_1 or C_2),
        in m^3/(s Pa); derived with ``p_o = 0`` as in the paper.
    """
    a = actuator
    n = a.area_ratio
    v, p_l, dp_l, ps = (ca.SX.sym(s) for s in ("v", "p_L", "dp_L", "p_s"))
    sub = dataclasses.replace(a, return_pressure=0.0)
    # Rebuild the manifold with a symbolic p_s (the formulas are linear in it).
    d = 1.0 + n**3
    if direction == "extend":
        p1, p2 = (p_l + n**3 * ps) / d, n**2 * (ps - p_l) / d
    elif direction == "retract":
        p1, p2 = (p_l + n * ps) / d, (ps - n**2 * p_l) / d
    else:
        raise ParameterError(f"direction must be 'extend' or 'retract'; got {direction!r}")
    dp1 = ca.jacobian(p1, p_l) * dp_l
    dp2 = ca.jacobian(p2, p_l) * dp_l
    beta = sub.bulk_modulus
    leak_i = sub.internal_leakage * (p1 - p2)
    q1 = (sub.piston_area * v + sub.chamber_volume_1 / beta * dp1 + leak_i
          + sub.external_leakage * p1)
    q2 = (sub.annulus_area * v - sub.chamber_volume_2 / beta * dp2 + leak_i
          - sub.external_leakage * p2)
    q_l = load_flow(q1, q2, n)
    grads = ca.Function("g", [v, p_l, dp_l, ps], [ca.gradient(q_l, ca.vertcat(v, p_l, dp_l, ps))])
    g = np.array(grads(0.0, 0.0, 0.0, 0.0)).ravel()
    return {
        "effective_area": float(g[0]),
        "total_volume": float(4.0 * beta * g[2]),
        "leakage_coefficient": float(g[1]),
        "supply_coefficient": float(g[3]),
    }


def reduced_load_flow(actuator: ActuatorParams, x_v: Any, p_l: Any) -> Any:
    """Valve load flow q_L (m^3/s) on the steady-flow manifold, both spool signs.

    Extension (x_v > 0): ``q_L = q_1 = C_d w x_v sqrt(2 (p_s - p_L)/(rho (1+n^3)))``;
    retraction: ``q_L = C_d w x_v sqrt(2 (p_L + n p_s)/(rho (1+n^3)))`` (p_o = 0).
    With n = 1 these are the textbook symmetric ``C_d w x_v sqrt((p_s -/+ p_L)/rho)``.
    The square roots use :func:`signed_sqrt` (same transition pressure as the plant).
    """
    a = actuator
    k = a.valve_flow_constant
    dpt = a.orifice_transition_pressure
    p1e, _ = manifold_chamber_pressures(a, p_l, direction="extend")
    p1r, _ = manifold_chamber_pressures(a, p_l, direction="retract")
    ext = k * x_v * signed_sqrt(a.supply_pressure - p1e, dpt)
    ret = k * x_v * signed_sqrt(p1r - a.return_pressure, dpt)
    return ca.if_else(x_v >= 0, ext, ret)


def reduced_load_pressure_rate(actuator: ActuatorParams, x_v: Any, v_p: Any, p_l: Any) -> Any:
    """dp_L/dt (Pa/s) of the reduced form (19)/(23) with the printed coefficients.

    ``dp_L = 4 beta_e / V_t (q_L - A1 v_p - C_t p_L - C_{1,2} p_s)``, with C_1
    for x_v >= 0 and C_2 otherwise.
    """
    a = actuator
    c = printed_reduced_coefficients(a)
    q_l = reduced_load_flow(a, x_v, p_l)
    c_s = ca.if_else(x_v >= 0, c["supply_coefficient_extend"], c["supply_coefficient_retract"])
    return 4.0 * a.bulk_modulus / c["total_volume"] * (
        q_l - a.piston_area * v_p - c["leakage_coefficient"] * p_l - c_s * a.supply_pressure
    )
