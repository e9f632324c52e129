"""Signal labels: names with units in brackets, and the conventions built on them.

Every signal of the package is labelled ``"name [unit]"``, e.g.
``"suspension_deflection [m]"``. Lookups accept the label with or without the
unit. A few labels carry a meaning that the simulator, the metrics and the
plots rely on; they are named here, once:

* :data:`SATURATED` (``"saturated [-]"``): a controller's aux signal that is 1
  while its command is limited. Any aux whose name (after the last ``"."`` of a
  cascade prefix) is ``saturated`` feeds ``actuator_saturation_fraction`` and
  ``actuator_saturation_time``.
* :data:`FORCE_DEMAND` (``"force_demand [N]"``): the desired actuator force an
  outer controller commands (the reference of an inner force loop). Plots of
  the actuator force draw an aux ending in ``force_demand`` next to it.
* :data:`ROAD_HEIGHT`, :data:`ROAD_VELOCITY`: the road disturbances ``z_r`` and
  ``dz_r`` of every plant.
* :func:`tick_label` (``"tick<j>.<label>"``): a signal at tick ``j`` of a frame,
  in the inputs and outputs of lifted (multi-rate) linear systems.
"""

from __future__ import annotations

from collections.abc import Sequence

from .exceptions import SuspensionOCPError

__all__ = [
    "SATURATED",
    "FORCE_DEMAND",
    "ROAD_HEIGHT",
    "ROAD_VELOCITY",
    "strip_unit",
    "unit_of",
    "plain_labels",
    "label_index",
    "is_saturation_flag",
    "is_force_demand",
    "tick_label",
    "strip_tick",
]

SATURATED = "saturated [-]"
"""Aux label of a saturation flag (1 while the command is limited, else 0)."""

FORCE_DEMAND = "force_demand [N]"
"""Label of the desired actuator force: the command of the outer controllers."""

ROAD_HEIGHT = "road_height [m]"
"""Road height z_r under the tire (m)."""

ROAD_VELOCITY = "road_velocity [m/s]"
"""Road vertical velocity dz_r under the tire (m/s)."""


def strip_unit(label: str) -> str:
    """The name of a label without its unit: ``"body_accel [m/s^2]"`` -> ``"body_accel"``.

    Parameters
    ----------
    label : str
        A label, with or without a ``" [unit]"`` suffix.

    Returns
    -------
    str
    """
    return str(label).split(" [")[0].strip()


def unit_of(label: str) -> str:
    """The unit of a label (the text in brackets), or ``""`` if it has none.

    Parameters
    ----------
    label : str
        E.g. ``"body_accel [m/s^2]"``.

    Returns
    -------
    str
        E.g. ``"m/s^2"``.
    """
    text = str(label)
    if " [" not in text or not text.endswith("]"):
        return ""
    return text.split(" [", 1)[1][:-1]


def plain_labels(labels: Sequence[str]) -> tuple[str, ...]:
    """:func:`strip_unit` of every label.

    Parameters
    ----------
    labels : sequence of str

    Returns
    -------
    tuple of str
    """
    return tuple(strip_unit(s) for s in labels)


def label_index(
    labels: Sequence[str],
    name: str,
    kind: str = "signal",
    *,
    error: type[SuspensionOCPError] = SuspensionOCPError,
) -> int:
    """Index of ``name`` among ``labels``, matched with or without the unit.

    Parameters
    ----------
    labels : sequence of str
        Labels such as a plant's ``output_names``.
    name : str
        The label to find, e.g. ``"body_accel"`` or ``"body_accel [m/s^2]"``.
    kind : str
        What the labels are (``"output"``, ``"state"``...), for the message.
    error : type
        The :class:`~suspension_ocp.exceptions.SuspensionOCPError` subclass raised.

    Returns
    -------
    int

    Raises
    ------
    SuspensionOCPError
        (or ``error``) naming the valid labels when ``name`` is not among them.
    """
    if not isinstance(name, str):
        raise error(f"{kind} name must be a str; got {name!r}")
    for i, label in enumerate(labels):
        if name == label or name == strip_unit(label):
            return i
    raise error(f"unknown {kind} {name!r}; valid {kind}s are: {', '.join(plain_labels(labels))}")


def is_saturation_flag(label: str) -> bool:
    """True for an aux label that is a saturation flag (:data:`SATURATED`, any prefix).

    Parameters
    ----------
    label : str
        An aux label, possibly prefixed by cascade names (``"fpl.saturated [-]"``).

    Returns
    -------
    bool
    """
    return strip_unit(label).rsplit(".", 1)[-1] == strip_unit(SATURATED)


def is_force_demand(label: str) -> bool:
    """True for a label naming a force demand (:data:`FORCE_DEMAND`, any prefix).

    Parameters
    ----------
    label : str
        A command or aux label (``"lqr.force_demand [N]"``).

    Returns
    -------
    bool
    """
    return strip_unit(label).endswith(strip_unit(FORCE_DEMAND))


def tick_label(tick: int, label: str) -> str:
    """The label of ``label`` at tick ``tick`` of a lifted (multi-rate) system.

    Parameters
    ----------
    tick : int
        Tick index within the frame, from 0.
    label : str
        The signal's label, e.g. ``"body_accel [m/s^2]"``.

    Returns
    -------
    str
        ``"tick<tick>.<label>"``.
    """
    return f"tick{tick}.{label}"


def strip_tick(label: str, tick: int, what: str = "signal") -> str:
    """``label`` without its :func:`tick_label` prefix for tick ``tick``.

    Parameters
    ----------
    label : str
        A label of a lifted system, e.g. ``"tick1.body_accel [m/s^2]"``.
    tick : int
        The tick it must belong to.
    what : str
        What the label is, for the error message.

    Returns
    -------
    str
        The signal's own label.

    Raises
    ------
    SuspensionOCPError
        If ``label`` does not carry the prefix of ``tick``.
    """
    prefix = tick_label(tick, "")
    if not label.startswith(prefix):
        raise SuspensionOCPError(
            f"{what} label {label!r} of a lifted system should start with {prefix!r}"
        )
    return label[len(prefix):]
