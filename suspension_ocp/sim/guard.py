"""The divergence guard: a run that left the physical envelope says so.

:func:`check_record` reads the stored arrays of a run (time, plant states,
outputs, commands and controller aux signals, the latter holding the
controllers' estimates and unsaturated demands) and raises
:class:`~suspension_ocp.exceptions.DivergenceError` at the first sample where

- any signal is NaN or inf (plant, controller, command), or
- a physical signal is beyond the bound of :class:`GuardLimits`: the
  suspension travel beyond the stops, a wheel load or body acceleration no
  vehicle survives, a chamber pressure outside what the relief and make-up
  check valves allow; a controller's state estimate beyond the travel bound.

The bounds are not design limits (the metrics judge those: ``travel_ok``,
``tire_lift_off_fraction``): they are where the model stops being a vehicle.
The paper's study stays far inside them (class C at 5-108 km/h and the
paper's bump on every design: travel 38 mm, body acceleration 40 m/s^2 = 4 g,
wheel load 3.0 times static, chamber pressures -0.14 to 25.04 MPa at most;
``docs/simulation.md``).

Everything is vectorised over the stored record, so the check costs a few
array passes whichever loop produced the arrays; :func:`check_result` is the
same check on a :class:`~suspension_ocp.sim.result.SimulationResult`, which
:func:`~suspension_ocp.sim.simulate.simulate` calls on every run.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from ..exceptions import DivergenceError, SimulationError
from ..labels import plain_labels, strip_unit, unit_of
from ..models.hydraulic.chamber import check_valve_margin
from ..models.plant import Plant
from ..params import GRAVITY
from ..validation import check_number
from .result import SimulationResult

__all__ = [
    "GuardLimits",
    "Violation",
    "guard_limits",
    "first_violation",
    "check_record",
    "check_result",
    "BODY_ACCEL_LIMIT",
    "TIRE_LOAD_FACTOR",
    "CUSHION_FACTOR",
    "END_CAP_FACTOR",
    "PISTON_SPEED_LIMIT",
]

BODY_ACCEL_LIMIT = 20.0 * GRAVITY
"""Largest plausible body acceleration (m/s^2): 20 g, five times the paper's bump
(40 m/s^2 passive) and beyond what a vehicle body survives without damage."""

TIRE_LOAD_FACTOR = 10.0
"""Largest plausible dynamic wheel load, in static wheel loads (-): a tire's rim
meets the road at about 3-4 times its static deflection; 10 leaves room for the
linear tire (which also pulls), three times the paper's bump (3.0)."""

CUSHION_FACTOR = 3.0
"""The bumper's cushion beyond the travel limit, in engagement lengths (-): the
default stops build their stiffness over the first third of a 15 mm cushion
(``VehicleParams.bump_stop_engagement``); past the cushion the bumper is solid and
metal meets metal."""

END_CAP_FACTOR = 2.0
"""Compression of the cylinder's end cap allowed beyond half the stroke, in its
engagement lengths (-): 2 mm for the default 1 mm, where the 75 mm rod carries
3.4 MN, beyond its yield load (about 1.5 MN)."""

PISTON_SPEED_LIMIT = 5.0
"""Piston speed (m/s) whose check-valve overshoot bounds the chamber pressures:
above the paper's bump's 3.56 m/s approach speed and the 0.2-2 m/s of road
driving; the band is ``check_valve_margin(actuator, 5.0)`` (1.87 MPa by default)."""


_UNITS = {"travel": "m", "body_accel": "m/s^2", "tire_load": "N"}


@dataclasses.dataclass(frozen=True)
class GuardLimits:
    """Where a run stops being physical; ``None`` leaves a check out.

    Parameters
    ----------
    travel : float or None
        Largest ``|suspension_deflection|`` (m): the travel limit plus the bumper's
        cushion (:data:`CUSHION_FACTOR`), and at most half the cylinder's stroke
        plus its end caps' compression (:data:`END_CAP_FACTOR`).
    body_accel : float or None
        Largest ``|body_accel|`` (m/s^2), :data:`BODY_ACCEL_LIMIT`.
    tire_load : float or None
        Largest ``|dynamic_tire_load|`` (N), :data:`TIRE_LOAD_FACTOR` static wheel loads.
    pressure : tuple of float, or None
        ``(low, high)`` bounds of each chamber pressure (Pa): ``[p_o - m, p_s + m]``
        with ``m`` the check-valve margin at :data:`PISTON_SPEED_LIMIT`.
    """

    travel: float | None = None
    body_accel: float | None = None
    tire_load: float | None = None
    pressure: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        for name in ("travel", "body_accel", "tire_load"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, check_number(name, value, _UNITS[name],
                                                            error=SimulationError))
        if self.pressure is not None:
            try:
                low, high = (check_number("pressure", p, "Pa", minimum=None,
                                          error=SimulationError) for p in self.pressure)
            except (TypeError, ValueError) as exc:
                raise SimulationError(f"pressure must be (low, high) in Pa or None; got "
                                      f"{self.pressure!r} ({exc})") from None
            if not low < high:
                raise SimulationError(f"pressure must be (low, high) with low < high; got "
                                      f"{self.pressure!r}")
            object.__setattr__(self, "pressure", (low, high))

    def to_dict(self) -> dict[str, Any]:
        """The bounds as plain numbers (``None`` where a check is left out)."""
        return {"travel_m": self.travel, "body_accel_m_s2": self.body_accel,
                "tire_load_N": self.tire_load,
                "pressure_Pa": None if self.pressure is None else list(self.pressure)}


class Violation(NamedTuple):
    """The first sample where a run left the physical envelope."""

    signal: str
    """The signal's label (with its unit)."""
    time: float
    """Time of the sample (s)."""
    value: float
    """The signal's value there (its unit; NaN or inf for a non-finite one)."""
    bound: str
    """What it should have stayed within, as text (``"finite"``, ``"|x| <= 0.125 m"``)."""
    cause: str
    """The likely cause and what to try."""

    def message(self) -> str:
        """One line: the signal, the time, the value, the bound and the likely cause."""
        value = f"{self.value:.4g}" if np.isfinite(self.value) else str(self.value)
        unit = unit_of(self.signal)
        return (f"the run is not physical from t = {self.time:.6g} s: "
                f"{strip_unit(self.signal)} = "
                f"{value}{' ' + unit if unit and np.isfinite(self.value) else ''}, expected "
                f"{self.bound}; likely cause: {self.cause}")


def guard_limits(plant: Plant) -> GuardLimits:
    """The guard's bounds for ``plant``, from its vehicle (and actuator) parameters.

    Parameters
    ----------
    plant : Plant
        A plant whose ``params`` hold ``"vehicle"`` (every quarter-car-based
        plant) and, for the hydraulic plant, ``"actuator"``; a plant without a
        vehicle gets the non-finite checks only.

    Returns
    -------
    GuardLimits
    """
    vehicle = plant.params.get("vehicle")
    if vehicle is None:
        return GuardLimits()
    travel = vehicle.travel_limit + CUSHION_FACTOR * vehicle.bump_stop_engagement
    pressure = None
    actuator = plant.params.get("actuator")
    if actuator is not None:
        travel = min(travel, 0.5 * actuator.stroke
                     + END_CAP_FACTOR * actuator.end_stop_engagement)
        margin = check_valve_margin(actuator, PISTON_SPEED_LIMIT)
        pressure = (actuator.return_pressure - margin, actuator.supply_pressure + margin)
    return GuardLimits(travel=travel, body_accel=BODY_ACCEL_LIMIT,
                       tire_load=TIRE_LOAD_FACTOR * vehicle.static_wheel_load,
                       pressure=pressure)


_NON_FINITE_CAUSE = {
    "state": "the integration diverged; try integrator='ros2' or a smaller dt, or check "
             "the parameters",
    "output": "the integration diverged; try integrator='ros2' or a smaller dt, or check "
              "the parameters",
    "command": "the controller's command ran away: a non-finite or huge measurement (sensor "
               "noise, a fault) or an unstable controller",
    "aux": "the controller's state ran away: a non-finite or huge measurement (sensor "
           "noise, a fault) or an unstable controller or estimator",
}


def _bounds(limits: GuardLimits) -> dict[str, tuple[float, float, str]]:
    """``{plain output name: (low, high, likely cause)}`` of the bounded signals."""
    out: dict[str, tuple[float, float, str]] = {}
    if limits.travel is not None:
        out["suspension_deflection"] = (
            -limits.travel, limits.travel,
            "the travel went through the bump stops (a road or bump far beyond what the "
            "suspension absorbs, or an unstable closed loop)")
    if limits.body_accel is not None:
        out["body_accel"] = (
            -limits.body_accel, limits.body_accel,
            "a road far rougher than the vehicle is built for, the stops bottoming out, or "
            "an unstable closed loop")
    if limits.tire_load is not None:
        out["dynamic_tire_load"] = (
            -limits.tire_load, limits.tire_load,
            "a tire stiffness or road input far beyond the vehicle's scale (check "
            "tire_stiffness), or an unstable closed loop")
    if limits.pressure is not None:
        for name in ("chamber_pressure_1", "chamber_pressure_2"):
            out[name] = (*limits.pressure,
                         "the cylinder was driven beyond its relief and make-up valves (a "
                         "piston speed beyond the valves' range, or an unstable loop)")
    return out


def _first_non_finite(kind: str, names: Sequence[str], data: np.ndarray,
                      time: np.ndarray) -> Violation | None:
    """The first non-finite sample of ``data``, searched sample by sample."""
    bad = ~np.isfinite(data)
    rows = bad.any(axis=1)
    if not rows.any():
        return None
    k = int(np.argmax(rows))
    j = int(np.argmax(bad[k]))
    return Violation(names[j], float(time[k]), float(data[k, j]), "finite",
                     _NON_FINITE_CAUSE[kind])


_SLAB_ROWS = 8192
"""Rows of a record :func:`_scan` reads at a time: 8192 rows of 18 outputs are 1.2 MB,
which stay in a core's cache while the bounded columns are read from them."""


def _scan(data: np.ndarray, checked: tuple[tuple[int, str], ...],
          bounds: dict[str, tuple[float, float, str]]) -> tuple[bool, bool]:
    """``(finite, outside)`` of a record in one pass over its rows, slab by slab.

    ``finite``: every slab's sum is finite. A NaN or inf term makes a sum NaN or
    inf; only an overflow of finite terms also does, and then the exact search
    decides (a pass without temporaries, a tenth of the cost of that search).
    ``outside``: a bounded column of ``checked`` has a value beyond its bounds
    (fmin and fmax pass over NaN, as the comparisons of the search do).
    """
    finite, outside = True, False
    for c0 in range(0, data.shape[0], _SLAB_ROWS):
        slab = data[c0:c0 + _SLAB_ROWS]
        finite = finite and bool(np.isfinite(np.sum(slab)))
        for j, key in () if outside else checked:
            col = np.ascontiguousarray(slab[:, j])  # the slab's column, read from cache
            if np.fmin.reduce(col) < bounds[key][0] or np.fmax.reduce(col) > bounds[key][1]:
                outside = True
                break
        if not finite and (outside or not checked):
            break
    return finite, outside


@functools.lru_cache(maxsize=64)
def _bounded_columns(names: tuple[str, ...], keys: tuple[str, ...], estimates: bool
                     ) -> tuple[tuple[int, str], ...]:
    """``(column, bound key)`` of the labels ``names`` that a bound of ``keys`` applies to."""
    checked = []
    for j, name in enumerate(plain_labels(names)):
        key = name.rsplit("x_hat.", 1)[1] if estimates and "x_hat." in name else (
            None if estimates else name)
        if key in keys:
            checked.append((j, key))
    return tuple(checked)


def _first_out_of_bounds(names: Sequence[str], data: np.ndarray, time: np.ndarray,
                         bounds: dict[str, tuple[float, float, str]],
                         estimates: bool = False) -> Violation | None:
    """The first sample of a bounded column of ``data`` beyond its bounds, searched."""
    checked = _bounded_columns(tuple(names), tuple(bounds), estimates)
    found: list[Violation] = []
    for j, key in checked:
        low, high, cause = bounds[key]
        col = data[:, j]
        out = (col < low) | (col > high)
        if not out.any():
            continue
        k = int(np.argmax(out))
        unit = unit_of(names[j])
        bound = (f"|x| <= {high:.4g} {unit}" if low == -high
                 else f"{low:.4g} <= x <= {high:.4g} {unit}")
        if estimates:
            cause = ("the controller's estimate left the plant's envelope: an estimator "
                     "driven by a huge or faulty measurement, or unstable")
        found.append(Violation(names[j], float(time[k]), float(col[k]), bound.strip(), cause))
    return min(found, key=lambda v: v.time, default=None)


def _as_2d(name: str, data: Any, n: int, labels: Sequence[str]) -> np.ndarray:
    arr = np.asarray(data, dtype=float)
    if arr.size == 0 and not labels:
        return np.zeros((n, 0))
    if arr.ndim != 2 or arr.shape != (n, len(labels)):
        raise SimulationError(
            f"{name} must have shape (len(time), len({name}_names)) = ({n}, {len(labels)}); "
            f"got {arr.shape}")
    return arr


def first_violation(
    time: Any,
    *,
    states: Any,
    state_names: Sequence[str],
    outputs: Any,
    output_names: Sequence[str],
    limits: GuardLimits,
    commands: Any = None,
    command_names: Sequence[str] = (),
    aux: Any = None,
    aux_names: Sequence[str] = (),
) -> Violation | None:
    """The earliest sample where the record is non-finite or out of ``limits``.

    Parameters
    ----------
    time : array_like
        (n,) sample times (s).
    states, outputs : array_like
        (n, n_x) plant states and (n, n_y) outputs at those times.
    state_names, output_names : sequence of str
        Their labels (with units); bounds apply to outputs by plain name
        (``suspension_deflection``, ``body_accel``, ``dynamic_tire_load``,
        ``chamber_pressure_1``, ``chamber_pressure_2``), a name the plant lacks
        is not checked.
    limits : GuardLimits
        The bounds (:func:`guard_limits`).
    commands, aux : array_like, optional
        (n, n_u) commands and (n, n_aux) controller aux signals; default none.
        Aux estimates named ``...x_hat.<output>`` get that output's bound.
    command_names, aux_names : sequence of str
        Their labels.

    Returns
    -------
    Violation or None
        The earliest (non-finite values first at a tie), or None for a physical run.
    """
    t = np.asarray(time, dtype=float).ravel()
    n = t.size
    groups = [("state", tuple(state_names), _as_2d("states", states, n, state_names)),
              ("output", tuple(output_names), _as_2d("outputs", outputs, n, output_names)),
              ("command", tuple(command_names),
               _as_2d("commands", [] if commands is None else commands, n, command_names)),
              ("aux", tuple(aux_names), _as_2d("aux", [] if aux is None else aux, n, aux_names))]
    bounds = _bounds(limits)
    keys = tuple(bounds)
    # outputs by their own names, aux estimates "...x_hat.<output>" by the output's
    checked = {"output": _bounded_columns(groups[1][1], keys, False),
               "aux": _bounded_columns(groups[3][1], keys, True)}
    found, outside = [], []
    for kind, names, data in groups:
        # one pass over the record decides; the exact searches run only on a finding
        finite, out = _scan(data, checked.get(kind, ()), bounds)
        if not finite and (v := _first_non_finite(kind, names, data, t)) is not None:
            found.append(v)
        if out:
            outside.append((names, data, kind == "aux"))
    for names, data, estimates in outside:  # outputs before aux, as the search always ran
        with np.errstate(invalid="ignore"):
            v = _first_out_of_bounds(names, data, t, bounds, estimates)
        if v is not None:
            found.append(v)
    # a stable sort: at the same sample a non-finite value (listed first) is reported
    return min(found, key=lambda v: v.time, default=None)


def check_record(
    time: Any,
    *,
    states: Any,
    state_names: Sequence[str],
    outputs: Any,
    output_names: Sequence[str],
    limits: GuardLimits,
    commands: Any = None,
    command_names: Sequence[str] = (),
    aux: Any = None,
    aux_names: Sequence[str] = (),
) -> None:
    """Raise :class:`~suspension_ocp.exceptions.DivergenceError` for a record that is not physical.

    Parameters
    ----------
    time : array_like
        (n,) sample times (s).
    states, outputs : array_like
        (n, n_x) plant states and (n, n_y) outputs.
    state_names, output_names : sequence of str
        Their labels.
    limits : GuardLimits
        The bounds (:func:`guard_limits`).
    commands, aux : array_like, optional
        (n, n_u) commands and (n, n_aux) controller aux signals.
    command_names, aux_names : sequence of str
        Their labels.

    Raises
    ------
    DivergenceError
        Naming the signal, the time and the likely cause (:meth:`Violation.message`).
    """
    v = first_violation(time, states=states, state_names=state_names, outputs=outputs,
                        output_names=output_names, limits=limits, commands=commands,
                        command_names=command_names, aux=aux, aux_names=aux_names)
    if v is not None:
        raise DivergenceError(v.message(), signal=v.signal, time=v.time, cause=v.cause)


def check_result(result: SimulationResult, limits: GuardLimits) -> SimulationResult:
    """:func:`check_record` on a result; the error carries the result for diagnosis.

    Parameters
    ----------
    result : SimulationResult
        A finished run.
    limits : GuardLimits
        The bounds (:func:`guard_limits`).

    Returns
    -------
    SimulationResult
        ``result`` itself, when it is physical.

    Raises
    ------
    DivergenceError
        With ``.result`` the whole record (its metrics computed), so a caller
        can still plot or inspect what went wrong.
    """
    v = first_violation(result.time, states=result.states, state_names=result.state_names,
                        outputs=result.outputs, output_names=result.output_names,
                        limits=limits, commands=result.commands,
                        command_names=result.command_names, aux=result.aux,
                        aux_names=result.aux_names)
    if v is not None:
        # The record goes with the error with its metrics computed (a result of
        # simulate computes them on first access). A record they refuse, a NaN in a
        # series they read, raises their SimulationError instead, as simulate did when
        # it computed the metrics before the guard.
        dict(result.metrics)
        raise DivergenceError(v.message(), signal=v.signal, time=v.time, cause=v.cause,
                              result=result)
    return result
