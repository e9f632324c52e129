"""Parameters of the servo valve and the asymmetric cylinder, paper section 2.3 and Table 4.

:class:`ActuatorParams` is the one frozen parameter set of the actuator, in SI
units: every field carries its unit and its source (Table 4 for ``C_d``,
``rho``, ``beta_e``, ``A1``, ``A2`` and ``p_s``; a documented default with its
reason for everything the paper uses but does not give). The valve size
(``port_area_gradient``) follows from the study's bump; see
:mod:`suspension_ocp.models.hydraulic.sizing` for the computation.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

from ...exceptions import ParameterError
from ...params import ParamsBase, quantity

__all__ = ["ActuatorParams"]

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
    end_stop_stiffness: float = quantity(
        "N/m",
        "2.3e9: the piston meets the end cap through the rod, whose axial stiffness "
        "E A / L = 2.1e11 Pa * pi (0.0375 m)^2 / 0.4 m = 2.3e9 N/m (75 mm steel rod, "
        "0.4 m) is the softest part of the contact",
        default=2.3e9,
    )
    """k_e, stiffness of the end-cap contact at either stroke end (N/m)."""
    end_stop_damping: float = quantity(
        "N s/m",
        "2e5: damping ratio 0.1 of the contact mode (425 kg on 2.3e9 N/m; restitution "
        "about 0.73), a steel-on-steel impact through seals and oil",
        strict=False,
        default=2.0e5,
    )
    """c_e, damping of the end-cap contact at full engagement (N s/m)."""
    end_stop_engagement: float = quantity(
        "m",
        "1 mm: the contact stiffness builds up over the first millimetre (the cushion "
        "spear entering its bore), which keeps the contact force C2 for the integrator",
        default=1.0e-3,
    )
    """delta_e, penetration over which the end-cap stiffness rises from 0 to k_e (m)."""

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
            end_stop_stiffness=2.3e9,
            end_stop_damping=2.0e5,
            end_stop_engagement=1.0e-3,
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
