"""Valve-controlled asymmetric hydraulic cylinder, paper section 2.3, equations (11)-(25).

The actuator is a four-way servo valve feeding an asymmetric cylinder (rodless
chamber 1, area ``A1``; rod chamber 2, area ``A2 = n A1``) mounted between body
and wheel, pressures in Pa relative to the return line, piston displacement the
suspension deflection ``x_p = z_s - z_u``. The cylinder carries the static
share of the sprung weight, ``F_0 = share m_s g``; the quarter car sees the
increment ``F = A1 p_1 - A2 p_2 - B_p v_p - F_0``.

One topic per module:

:mod:`~suspension_ocp.models.hydraulic.params`
    :class:`ActuatorParams`, the frozen SI parameter set (Table 4 and the
    documented defaults, each with its unit and source).
:mod:`~suspension_ocp.models.hydraulic.smoothing`
    The C2 blends that keep every Jacobian defined: :func:`smooth_ramp`,
    :func:`smooth_ramp_slope`, :func:`smooth_clip`, :func:`signed_sqrt`.
:mod:`~suspension_ocp.models.hydraulic.chamber`
    The two-chamber model the plant integrates, orifice flows (11)-(12),
    continuity (17)-(18), check valves and force (:func:`hydraulic_expressions`,
    :func:`hydraulic_function`), its static equilibrium (:func:`operating_point`)
    and small-signal coefficients (:func:`valve_coefficients`).
:mod:`~suspension_ocp.models.hydraulic.sizing`
    An actuator sized for any vehicle by Table 4's rules (:func:`size_actuator`),
    the check of a given one against a vehicle (:func:`check_actuator`), and the
    valve size from the study's bump, on the project's quarter car
    (:func:`bump_deflection_velocity`, :func:`size_port_area_gradient`).
:mod:`~suspension_ocp.models.hydraulic.reduced`
    The paper's reduced load-pressure form (13)-(16), (19), (23)-(24), its
    printed coefficients and their derivation from the two-chamber model.

The coupled plant (quarter car plus this actuator) is
:func:`suspension_ocp.models.coupled.hydraulic_quarter_car`. The names below
are re-exported here so that ``from suspension_ocp.models.hydraulic import
ActuatorParams`` serves users; code inside the package imports from the
submodules.
"""

from __future__ import annotations

from .chamber import (
    HydraulicExpressions,
    OperatingPoint,
    check_valve_margin,
    hydraulic_expressions,
    hydraulic_function,
    operating_point,
    valve_coefficients,
)
from .params import ActuatorParams
from .reduced import (
    derive_reduced_coefficients,
    load_flow,
    load_pressure,
    manifold_chamber_pressures,
    printed_reduced_coefficients,
    reduced_load_flow,
    reduced_load_pressure_rate,
)
from .sizing import (
    END_CUSHION,
    OIL_SPRING_RATIO,
    TABLE4_AUTHORITY_RATIO,
    ActuatorSizing,
    bump_deflection_velocity,
    check_actuator,
    size_actuator,
    size_port_area_gradient,
)
from .smoothing import signed_sqrt, smooth_clip, smooth_ramp, smooth_ramp_slope

__all__ = [
    "ActuatorParams",
    "HydraulicExpressions",
    "OperatingPoint",
    "smooth_ramp",
    "smooth_ramp_slope",
    "smooth_clip",
    "signed_sqrt",
    "hydraulic_expressions",
    "hydraulic_function",
    "operating_point",
    "valve_coefficients",
    "check_valve_margin",
    "bump_deflection_velocity",
    "size_port_area_gradient",
    "TABLE4_AUTHORITY_RATIO",
    "END_CUSHION",
    "OIL_SPRING_RATIO",
    "ActuatorSizing",
    "size_actuator",
    "check_actuator",
    "load_flow",
    "load_pressure",
    "manifold_chamber_pressures",
    "printed_reduced_coefficients",
    "derive_reduced_coefficients",
    "reduced_load_flow",
    "reduced_load_pressure_rate",
]
