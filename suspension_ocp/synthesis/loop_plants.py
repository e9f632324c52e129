"""The plants a design is made on: the car behind the force loop, the vehicle polytope.

A state feedback tuned on the ideal-force quarter car runs, on the hydraulic
car, behind the inner force loop (27) and sampled at the controller period.
These helpers build the plants that carry those facts into the synthesis
(:mod:`~suspension_ocp.synthesis.margin_h2`), all as :class:`LinearSystem`
objects:

* :func:`with_actuator_lag`: the plant seen from the force *demand* when the
  force follows it with a first-order lag, ``dF/dt = (F_d - F) / tau``: the
  closed force loop (27) with ``tau = 1 / k_p`` (3.3 ms for ``k_p = 300 1/s``);
* :class:`VehiclePolytope`: a box of vehicles around a nominal one (payload
  and tire stiffness), its vertices and random members, for robust designs;
* :func:`actuator_force_authority`: the incremental force either way about the
  static load that a vehicle's cylinder can add, the source of the RMS force
  bound of the tuning.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from ..exceptions import SuspensionOCPError
from ..models.hydraulic.chamber import operating_point
from ..models.hydraulic.params import ActuatorParams
from ..models.linear import LinearSystem
from ..params import VehicleParams
from ..validation import check_number

__all__ = [
    "FORCE_DEMAND_INPUT",
    "with_actuator_lag",
    "VehiclePolytope",
    "actuator_force_authority",
]

FORCE_DEMAND_INPUT = "force_demand [N]"
"""Input label of :func:`with_actuator_lag`: the demand the force loop tracks."""


def with_actuator_lag(sys: LinearSystem, time_constant: float) -> LinearSystem:
    """The plant driven through a first-order actuator lag: the car behind the force loop.

    The force on the masses ``F`` (the plant's input) becomes a state that
    follows the demand ``F_d`` (the new input)::

        dF/dt = (F_d - F) / tau

    which is the error dynamics (27) of the inner force loop,
    ``d(F_d - F)/dt = -k_p (F_d - F)`` for a slowly varying demand, with
    ``tau = 1 / k_p``. Every output keeps its name; an output that read the
    force directly (body acceleration, ``actuator_force``) now reads the state
    ``F``, so no output has feedthrough from the demand.

    Parameters
    ----------
    sys : LinearSystem
        Continuous-time plant with one input, the force (e.g.
        ``quarter_car(vehicle).linearize()``).
    time_constant : float
        ``tau`` (s), ``> 0``; ``1 / k_p`` for the force loop (27).

    Returns
    -------
    LinearSystem
        States ``sys``'s and ``"actuator_force [N]"`` (named after the input
        it delays), input :data:`FORCE_DEMAND_INPUT`, the same disturbances and
        outputs.

    Raises
    ------
    SuspensionOCPError
        If ``sys`` is not a continuous single-input LinearSystem, or for a bad
        time constant.
    """
    if not isinstance(sys, LinearSystem):
        raise SuspensionOCPError(
            f"sys must be a LinearSystem (plant.linearize()); got {type(sys).__name__}"
        )
    if sys.is_discrete:
        raise SuspensionOCPError(
            "sys must be continuous-time: add the lag first, then sample the result"
        )
    if len(sys.input_names) != 1:
        raise SuspensionOCPError(
            f"sys must have one input (the force); got {len(sys.input_names)}: "
            f"{list(sys.input_names)}"
        )
    tau = check_number("time_constant", time_constant, "s",
                       fix="pass 1 / k_p of the force loop, e.g. 1 / 300")
    n = sys.n_states
    A = np.block([[sys.A, sys.B], [np.zeros((1, n)), -np.ones((1, 1)) / tau]])
    B = np.vstack([np.zeros((n, 1)), [[1.0 / tau]]])
    E = np.vstack([sys.E, np.zeros((1, sys.E.shape[1]))])
    return LinearSystem(
        A=A, B=B, E=E, C=np.hstack([sys.C, sys.D]), D=np.zeros_like(sys.D), F=sys.F,
        state_names=sys.state_names + sys.input_names,
        input_names=(FORCE_DEMAND_INPUT,),
        disturbance_names=sys.disturbance_names,
        output_names=sys.output_names,
    )


@dataclasses.dataclass(frozen=True)
class VehiclePolytope:
    """A box of vehicles around a nominal one: payload and tire stiffness.

    Members have ``m_s`` in ``sprung_mass_range * nominal.sprung_mass`` and
    ``k_t`` in ``tire_stiffness_range * nominal.tire_stiffness``, every other
    parameter nominal. The quarter car's matrices (1)-(2) are affine in
    ``1 / m_s`` and in ``k_t`` (no product of the two appears), and the box in
    ``(m_s, k_t)`` is a box in ``(1 / m_s, k_t)``: so the continuous-time
    plants of the box are the convex hull of the four vertex plants.

    Parameters
    ----------
    nominal : VehicleParams
        The vehicle at the centre of the ranges.
    sprung_mass_range : tuple of float
        ``(low, high)`` factors on ``m_s`` (default 0.7, 1.3: payload -30 % to
        +30 %), ``0 < low <= high``.
    tire_stiffness_range : tuple of float
        ``(low, high)`` factors on ``k_t`` (default 0.8, 1.2: +/-20 %).
    """

    nominal: VehicleParams
    """The vehicle at the centre of the ranges."""
    sprung_mass_range: tuple[float, float] = (0.7, 1.3)
    """Factors on the nominal sprung mass (-)."""
    tire_stiffness_range: tuple[float, float] = (0.8, 1.2)
    """Factors on the nominal tire stiffness (-)."""

    def __post_init__(self) -> None:
        if not isinstance(self.nominal, VehicleParams):
            raise SuspensionOCPError(
                f"nominal must be a VehicleParams; got {type(self.nominal).__name__}"
            )
        for name in ("sprung_mass_range", "tire_stiffness_range"):
            value = getattr(self, name)
            try:
                lo, hi = (float(v) for v in value)
            except (TypeError, ValueError):
                raise SuspensionOCPError(
                    f"{name} must be a (low, high) pair of factors; got {value!r}"
                ) from None
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi):
                raise SuspensionOCPError(
                    f"{name} must satisfy 0 < low <= high (finite factors); got {value!r}"
                )
            object.__setattr__(self, name, (lo, hi))

    def member(self, sprung_mass_factor: float, tire_stiffness_factor: float) -> VehicleParams:
        """The vehicle with the given factors on ``m_s`` and ``k_t``.

        Parameters
        ----------
        sprung_mass_factor, tire_stiffness_factor : float
            Factors on the nominal ``m_s`` and ``k_t`` (-); not checked against
            the ranges (:meth:`vertices` and :meth:`sample` stay inside).

        Returns
        -------
        VehicleParams
        """
        v = self.nominal
        return dataclasses.replace(v, sprung_mass=sprung_mass_factor * v.sprung_mass,
                                   tire_stiffness=tire_stiffness_factor * v.tire_stiffness)

    def vertices(self) -> tuple[VehicleParams, ...]:
        """The four corner vehicles (light/heavy body x soft/stiff tire)."""
        return tuple(self.member(f, g) for f in self.sprung_mass_range
                     for g in self.tire_stiffness_range)

    def sample(self, rng: np.random.Generator, n: int) -> tuple[VehicleParams, ...]:
        """``n`` vehicles drawn uniformly from the box.

        Parameters
        ----------
        rng : numpy.random.Generator
            Source of the random factors.
        n : int
            Number of vehicles, ``>= 1``.

        Returns
        -------
        tuple of VehicleParams
        """
        if not isinstance(rng, np.random.Generator):
            raise SuspensionOCPError(
                f"rng must be a numpy.random.Generator (np.random.default_rng(seed)); got "
                f"{type(rng).__name__}"
            )
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise SuspensionOCPError(f"n must be an integer >= 1; got {n!r}")
        f = rng.uniform(*self.sprung_mass_range, size=int(n))
        g = rng.uniform(*self.tire_stiffness_range, size=int(n))
        return tuple(self.member(a, b) for a, b in zip(f, g, strict=True))

    def plants(self, linearize: Callable[[VehicleParams], LinearSystem]) -> tuple[
            LinearSystem, ...]:
        """The vertex plants, ``linearize(vertex)`` for each of :meth:`vertices`.

        Parameters
        ----------
        linearize : callable
            ``VehicleParams -> LinearSystem``, e.g.
            ``lambda v: with_actuator_lag(quarter_car(v).linearize(), 1 / 300)``.

        Returns
        -------
        tuple of LinearSystem
        """
        if not callable(linearize):
            raise SuspensionOCPError(
                "linearize must be a callable VehicleParams -> LinearSystem; got "
                f"{type(linearize).__name__}"
            )
        return tuple(linearize(v) for v in self.vertices())


def actuator_force_authority(
    vehicle: VehicleParams, actuator: ActuatorParams | None = None
) -> float:
    """The force the cylinder can add either way about the static load (N).

    The smaller of the push and pull authorities of
    :func:`~suspension_ocp.models.hydraulic.chamber.operating_point`:
    ``A1 p_s - A2 p_o - F_0`` in push and ``A2 p_s - A1 p_o + F_0`` in pull, with
    ``F_0`` the static share of ``m_s g``. For Table 4's truck and actuator it
    is 86.2 kN (the rounded 86 kN of
    :data:`~suspension_ocp.params.DEFAULT_FORCE_AUTHORITY`); a light car on the
    same cylinder pulls only about 35 kN beyond its static load.

    Parameters
    ----------
    vehicle : VehicleParams
        Supplies ``m_s`` (the static load) and the travel limit.
    actuator : ActuatorParams, optional
        The cylinder (default :meth:`ActuatorParams.paper`).

    Returns
    -------
    float
        ``min(push_authority, pull_authority)`` (N).
    """
    if not isinstance(vehicle, VehicleParams):
        raise SuspensionOCPError(
            f"vehicle must be a VehicleParams; got {type(vehicle).__name__}"
        )
    actuator = ActuatorParams.paper() if actuator is None else actuator
    if not isinstance(actuator, ActuatorParams):
        raise SuspensionOCPError(
            f"actuator must be an ActuatorParams (or None: the paper's); got "
            f"{type(actuator).__name__}"
        )
    op = operating_point(vehicle, actuator)
    return float(min(op.push_authority, op.pull_authority))
