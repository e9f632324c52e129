"""Fuzzy PID position control, equations (39)-(41) of the paper.

The error (39) ``e = r - c`` between the setpoint ``r`` (m) and the measured
plant output ``c`` (default the body displacement ``z_s``) drives a discrete
PID (40) whose gains are retuned every sample by the Mamdani rule bases of
Tables 1-3 (:mod:`.fuzzy`)::

    e_q  = k_e  e                  quantised error (universe units)
    ec_q = k_ec de/dt              quantised error rate
    dKp, dKi, dKd = fuzzy(e_q, ec_q)   Tables 1-3: the engine's surface, interpolated
                                   (default) or inferred every sample (engine="mamdani")
    K = K0 + dK q                  (41), for K = Kp, Ki, Kd

Discrete law (period ``T``), explicit state ``xc = [I, e_prev, d]``::

    d_k  = (T_f d_{k-1} + e_k - e_{k-1}) / (T_f + T)      filtered derivative
                                                           (backward Euler of
                                                           s / (T_f s + 1); T_f = 0
                                                           gives (e_k - e_{k-1}) / T)
    I_c  = I_{k-1} + T e_k                                 backward-Euler integral
    v_c  = Kp e_k + Ki I_c + Kd d_k
    hold = |v_c| > F_max and e_k v_c > 0                    conditional integration
    I_k  = I_{k-1} if hold else I_c
    v    = Kp e_k + Ki I_k + Kd d_k
    F    = min(max(v, -F_max), F_max)                      saturation

Anti-windup is conditional integration (clamping): the integral is frozen
while the unsaturated command exceeds the limit and the error would push it
further out; it needs no extra tuning parameter. The error rate fed to the
fuzzy engine is the filtered derivative ``d_k``. At the first sample
``e_prev = 0`` (the controller is assumed to start at rest, ``e = 0``).

Sign: a positive force pushes the body up (raises ``z_s``, equation (2)), so
with ``e = r - z_s`` positive gains are stabilising.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from ..exceptions import ControllerError, ParameterError
from ..labels import FORCE_DEMAND, SATURATED, strip_unit
from ..models.plant import Plant
from ..params import ParamsBase, quantity
from .base import Controller, check_period, check_plant, make_controller
from .fuzzy import (
    DEFAULT_OUTPUT_POINTS,
    FUZZY_UNIVERSE,
    PAPER_RULE_BASES,
    RuleBase,
    as_rule_base,
    mamdani_function,
)
from .fuzzy_surface import DEFAULT_SURFACE_POINTS, mamdani_surface

__all__ = [
    "FUZZY_ENGINES",
    "FuzzyPIDGains",
    "FUZZY_PID_STATES",
    "FUZZY_PID_AUX",
    "fuzzy_pid_step",
    "fuzzy_pid",
]

FUZZY_PID_STATES = ("integral_error [m s]", "previous_error [m]", "error_rate [m/s]")
"""Controller state: integral of e, e at the previous sample, filtered de/dt."""

FUZZY_ENGINES = ("interpolant", "mamdani")
"""How the rule bases are evaluated in the step: ``"interpolant"`` (default), the
engine tabulated once and interpolated bilinearly
(:func:`~suspension_ocp.control.fuzzy_surface.mamdani_surface`: a dozen operations a
sample), or ``"mamdani"``, the full max-min inference and centroid (43) every sample
(:func:`~suspension_ocp.control.fuzzy.mamdani_function`, 2 239 operations): the
reference the interpolant is tested against."""

FUZZY_PID_AUX = ("Kp [N/m]", "Ki [N/(m s)]", "Kd [N s/m]", SATURATED)
"""Logged signals: the gains (41) in use and the saturation flag (1 when limited)."""

_DESIGN = (
    "default for the paper's vehicle (Table 4), see FuzzyPIDGains.default: "
)


@dataclasses.dataclass(frozen=True)
class FuzzyPIDGains(ParamsBase):
    """Gains of the fuzzy PID (39)-(41), in SI units.

    ``K = K0 + dK q`` (41), where ``dK`` in ``[-6, 6]`` (universe units) is
    the fuzzy output; the correction coefficients ``q`` therefore carry the
    gain's unit per universe unit. Validation requires ``K0 >= 6 q`` so that
    no fuzzy output can flip the sign of a gain.

    Attributes
    ----------
    proportional_gain : float
        ``K_p0`` (N/m).
    integral_gain : float
        ``K_i0`` (N/(m s)).
    derivative_gain : float
        ``K_d0`` (N s/m).
    proportional_correction, integral_correction, derivative_correction : float
        ``q_p`` (N/m), ``q_i`` (N/(m s)), ``q_d`` (N s/m) per universe unit.
    error_quantization : float
        ``k_e`` (1/m): ``e_q = k_e e``.
    error_rate_quantization : float
        ``k_ec`` (s/m): ``ec_q = k_ec de/dt``.
    force_limit : float
        Saturation of the commanded force, ``|F| <= F_max`` (N).
    derivative_filter_time : float
        ``T_f`` (s) of the derivative filter ``s / (T_f s + 1)``; 0 = raw difference.
    integral_leak_frequency : float
        Corner (Hz) of a leaky integral; 0 (default) = a pure integrator.
    """

    toml_table: ClassVar[str] = "fuzzy_pid"

    proportional_gain: float = quantity("N/m", _DESIGN + "2e6", strict=False)
    """K_p0, initial proportional gain (N/m)."""
    integral_gain: float = quantity("N/(m s)", _DESIGN + "1e7", strict=False)
    """K_i0, initial integral gain (N/(m s))."""
    derivative_gain: float = quantity("N s/m", _DESIGN + "2.5e5", strict=False)
    """K_d0, initial derivative gain (N s/m)."""
    proportional_correction: float = quantity("N/m", _DESIGN + "K_p0/12", strict=False)
    """q_p, proportional correction coefficient (N/m per universe unit)."""
    integral_correction: float = quantity("N/(m s)", _DESIGN + "K_i0/12", strict=False)
    """q_i, integral correction coefficient (N/(m s) per universe unit)."""
    derivative_correction: float = quantity("N s/m", _DESIGN + "K_d0/12", strict=False)
    """q_d, derivative correction coefficient (N s/m per universe unit)."""
    error_quantization: float = quantity("1/m", _DESIGN + "600 (6 at 10 mm)")
    """k_e, quantisation factor of the error (1/m)."""
    error_rate_quantization: float = quantity("s/m", _DESIGN + "60 (6 at 0.1 m/s)")
    """k_ec, quantisation factor of the error rate (s/m)."""
    force_limit: float = quantity("N", _DESIGN + "86e3 (hydraulic authority)")
    """F_max, saturation of the force command (N)."""
    derivative_filter_time: float = quantity("s", _DESIGN + "5e-3", strict=False)
    """T_f, time constant of the derivative filter (s)."""

    integral_leak_frequency: float = quantity(
        "Hz", "0: a pure integrator; > 0: the integral forgets with this corner, for "
        "position signals without DC (washout-filtered)", minimum=0.0, strict=False)
    """Leak corner of the integral (Hz): I_k+1 = exp(-2 pi f T) I_k + T e_k; 0 = none."""

    def _check(self) -> None:
        span = max(abs(v) for v in FUZZY_UNIVERSE)
        for base, corr, unit in (
            ("proportional_gain", "proportional_correction", "N/m"),
            ("integral_gain", "integral_correction", "N/(m s)"),
            ("derivative_gain", "derivative_correction", "N s/m"),
        ):
            k0, q = getattr(self, base), getattr(self, corr)
            if k0 - span * q < 0:
                raise ParameterError(
                    f"{corr} must be <= {base} / {span:g} = {k0 / span:g} {unit} so that "
                    f"K = K0 + dK q stays >= 0 for dK in [-{span:g}, {span:g}]; got {q:g}. "
                    f"Lower {corr} or raise {base}."
                )

    @classmethod
    def default(cls) -> FuzzyPIDGains:
        """Defaults for body-displacement control of the paper's vehicle.

        Reasoning (ideal-force quarter car, Table 4): the body (5580 kg) sits
        on ``k_s = 5.8e6 N/m`` in series with the tire; its passive mode is at
        about 16 rad/s with 2.5 % damping. ``K_d0 = 2.5e5 N s/m`` (skyhook on
        ``z_s``) brings that mode to about 0.3 damping without destabilising
        the wheel-hop mode (about 130 rad/s). The static loop gain is small
        because ``k_s`` dominates (``z_s / r = K_p / (K_p + k_s)`` without
        integral action), so the integral carries the tracking:
        ``K_i0 = 1e7 N/(m s)`` puts the integral pole near -1.3 rad/s;
        ``K_p0 = 2e6 N/m``. The fuzzy range is +/-50 % of each gain
        (``q = K0 / 12``). ``k_e = 600 1/m`` and ``k_ec = 60 s/m`` map 10 mm
        and 0.1 m/s (body motion on a class C road at 10 m/s) to the universe
        edge. ``F_max = 86 kN`` is the authority of the paper's actuator about
        the static load either way (docs/paper-reading.md, section 2.3). ``T_f = 5 ms`` filters
        above 200 rad/s, beyond wheel hop.
        """
        kp0, ki0, kd0 = 2.0e6, 1.0e7, 2.5e5
        return cls(
            proportional_gain=kp0,
            integral_gain=ki0,
            derivative_gain=kd0,
            proportional_correction=kp0 / 12.0,
            integral_correction=ki0 / 12.0,
            derivative_correction=kd0 / 12.0,
            error_quantization=600.0,
            error_rate_quantization=60.0,
            force_limit=86.0e3,
            derivative_filter_time=5.0e-3,
            integral_leak_frequency=0.0,
        )


def _rule_bases(rule_bases: Sequence[RuleBase | str | Path] | None) -> list[RuleBase]:
    if rule_bases is None:
        rule_bases = PAPER_RULE_BASES
    rbs = [as_rule_base(rb) for rb in rule_bases]
    if len(rbs) != 3:
        raise ControllerError(
            f"rule_bases must be three rule bases (dKp, dKi, dKd); got {len(rbs)}"
        )
    if len({rb.name for rb in rbs}) != 3:
        rbs = [dataclasses.replace(rb, name=n) for rb, n in zip(rbs, PAPER_RULE_BASES)]
    return rbs


def _engine(rbs: list[RuleBase], engine: Any, n_output_points: int,
            surface_points: int) -> ca.Function:
    """The rule evaluation of the step: the tabulated surface or the full engine."""
    if not isinstance(engine, str) or engine not in FUZZY_ENGINES:
        raise ControllerError(
            f"engine must be one of {', '.join(map(repr, FUZZY_ENGINES))} (the tabulated "
            f"surface, or the full Mamdani inference as the reference); got {engine!r}"
        )
    if engine == "interpolant":
        return mamdani_surface(rbs, n_output_points=n_output_points, grid_points=surface_points,
                               name="fuzzy_pid_rules")
    return mamdani_function(rbs, n_output_points=n_output_points, name="fuzzy_pid_rules")


def _check_gains(gains: Any) -> FuzzyPIDGains:
    if not isinstance(gains, FuzzyPIDGains):
        raise ControllerError(
            f"gains must be a FuzzyPIDGains (e.g. FuzzyPIDGains.default()); got "
            f"{type(gains).__name__}"
        )
    return gains


def _step_expressions(
    gains: FuzzyPIDGains,
    period: float,
    engine: ca.Function,
    x: ca.SX,
    e: ca.SX,
) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """``(x_next, force, [Kp, Ki, Kd], saturated)`` of the discrete law in the module doc."""
    g = gains
    t = period
    integral, e_prev, d_prev = x[0], x[1], x[2]
    tf = g.derivative_filter_time
    d = (tf * d_prev + (e - e_prev)) / (tf + t)
    dkp, dki, dkd = engine(g.error_quantization * e, g.error_rate_quantization * d)
    kp = g.proportional_gain + dkp * g.proportional_correction
    ki = g.integral_gain + dki * g.integral_correction
    kd = g.derivative_gain + dkd * g.derivative_correction
    f_max = g.force_limit
    leak = math.exp(-2 * math.pi * g.integral_leak_frequency * t)
    integral_c = leak * integral + t * e
    v_c = kp * e + ki * integral_c + kd * d
    hold = ca.logic_and(ca.fabs(v_c) > f_max, e * v_c > 0)
    integral_next = ca.if_else(hold, leak * integral, integral_c)
    v = kp * e + ki * integral_next + kd * d
    force = ca.fmin(ca.fmax(v, -f_max), f_max)
    saturated = ca.if_else(ca.fabs(v) > f_max, 1.0, 0.0)
    return ca.vertcat(integral_next, e, d), force, ca.vertcat(kp, ki, kd), saturated


def fuzzy_pid_step(
    gains: FuzzyPIDGains,
    *,
    period: float,
    rule_bases: Sequence[RuleBase | str | Path] | None = None,
    n_output_points: int = DEFAULT_OUTPUT_POINTS,
    engine: str = "interpolant",
    surface_points: int = DEFAULT_SURFACE_POINTS,
) -> ca.Function:
    """The discrete fuzzy PID (39)-(41) as one CasADi SX Function.

    ``step(state, e) -> (state_next, force, gains)`` with ``state = [I (m s),
    e_prev (m), d (m/s)]`` (see :data:`FUZZY_PID_STATES`), ``e = r - c`` (m),
    ``force`` (N, saturated at ``+/- gains.force_limit``) and ``gains = [Kp
    (N/m), Ki (N/(m s)), Kd (N s/m)]`` in use at this sample. The force is
    saturated exactly when ``|force| == force_limit``.

    Parameters
    ----------
    gains : FuzzyPIDGains
        ``K0``, ``q``, quantisation factors, force limit, derivative filter.
    period : float
        Sampling period ``T`` (s).
    rule_bases : sequence of 3 RuleBase, names or CSV paths, optional
        Rule bases for ``(dKp, dKi, dKd)``; default the paper's Tables 1-3.
    n_output_points : int
        Output grid of the centroid (43).
    engine : str
        ``"interpolant"`` (default) or ``"mamdani"``, see :data:`FUZZY_ENGINES`.
    surface_points : int
        Grid points per input of the interpolated surface (``engine="interpolant"``).

    Returns
    -------
    casadi.Function
    """
    gains = _check_gains(gains)
    period = check_period(period)
    rules = _engine(_rule_bases(rule_bases), engine, n_output_points, surface_points)
    x = ca.SX.sym("state", len(FUZZY_PID_STATES))
    e = ca.SX.sym("e")
    x_next, force, k, _ = _step_expressions(gains, period, rules, x, e)
    return ca.Function(
        "fuzzy_pid_step", [x, e], [x_next, force, k], ["state", "e"],
        ["state_next", "force", "gains"],
    )


def fuzzy_pid(
    plant: Plant,
    gains: FuzzyPIDGains | None = None,
    *,
    period: float,
    measured: str = "body_displacement",
    rule_bases: Sequence[RuleBase | str | Path] | None = None,
    n_output_points: int = DEFAULT_OUTPUT_POINTS,
    engine: str = "interpolant",
    surface_points: int = DEFAULT_SURFACE_POINTS,
) -> Controller:
    """Fuzzy PID position controller following the interface of :mod:`.base`.

    Reference ``r`` = setpoint (m) of the measured output; ``e = r -
    y[measured]`` (39); command = force (N), positive pushing the body up;
    aux = ``Kp``, ``Ki``, ``Kd`` and the saturation flag (:data:`FUZZY_PID_AUX`).

    Parameters
    ----------
    plant : Plant
        The plant whose outputs the controller reads.
    gains : FuzzyPIDGains, optional
        Default :meth:`FuzzyPIDGains.default`.
    period : float
        Sampling period (s).
    measured : str
        Plant output to control, a displacement in m (with or without its
        unit), default ``"body_displacement"``.
    rule_bases : sequence of 3 RuleBase, names or CSV paths, optional
        Default the paper's Tables 1-3.
    n_output_points : int
        Output grid of the centroid (43).
    engine : str
        How the rule bases are evaluated: ``"interpolant"`` (default, the
        engine tabulated on a grid and interpolated bilinearly) or
        ``"mamdani"`` (the full inference every sample, the reference); see
        :data:`FUZZY_ENGINES`. Recorded in ``settings["engine"]``.
    surface_points : int
        Grid points per input of the interpolated surface, default
        :data:`~suspension_ocp.control.fuzzy_surface.DEFAULT_SURFACE_POINTS`
        (ignored by ``engine="mamdani"``).

    Returns
    -------
    Controller
        Command name: the plant's input if it is a single force in N
        (``actuator_force [N]`` on the ideal quarter car), else
        ``force_demand [N]`` (for cascading into a force loop).
    """
    check_plant(plant)
    gains = FuzzyPIDGains.default() if gains is None else _check_gains(gains)
    period = check_period(period)
    try:
        idx = plant.output_index(measured)
    except ValueError as exc:
        raise ControllerError(f"measured: {exc}") from None
    label = plant.output_names[idx]
    if not label.endswith("[m]"):
        raise ControllerError(
            f"measured must be a displacement output in m (the gains are in N/m); got "
            f"{label!r}. Choose e.g. 'body_displacement'."
        )
    base = strip_unit(label)
    rbs = _rule_bases(rule_bases)
    rules = _engine(rbs, engine, n_output_points, surface_points)
    xc = ca.SX.sym("xc", len(FUZZY_PID_STATES))
    y = ca.SX.sym("y", len(plant.output_names))
    r = ca.SX.sym("r", 1)
    e = r[0] - y[idx]
    x_next, force, k, saturated = _step_expressions(gains, period, rules, xc, e)
    if len(plant.input_names) == 1 and plant.input_names[0].endswith("[N]"):
        command_names = tuple(plant.input_names)
    else:
        command_names = (FORCE_DEMAND,)
    return make_controller(
        "fuzzy_pid",
        xc=xc,
        y=y,
        r=r,
        xc_next=x_next,
        u=force,
        aux=[k, saturated],
        x0=np.zeros(len(FUZZY_PID_STATES)),
        period=period,
        measurement_names=plant.output_names,
        command_names=command_names,
        reference_names=(f"{base}_setpoint [m]",),
        state_names=FUZZY_PID_STATES,
        aux_names=FUZZY_PID_AUX,
        settings={
            "gains": gains.to_dict(),
            "measured": label,
            "rule_bases": {rb.name: [list(row) for row in rb.labels] for rb in rbs},
            "n_output_points": int(n_output_points),
            "engine": engine,
            **({"surface_points": int(surface_points)} if engine == "interpolant" else {}),
            "anti_windup": "conditional integration",
        },
        y_op=plant.y_eq,
    )
