"""Sensor faults and a loop delay, as blocks wrapping a controller's measurements.

A controller reads the plant's outputs; :func:`with_sensor_faults` returns the
same controller reading them through faulty sensors. Each fault acts on one
measured signal from ``start`` (s) on:

- ``bias``: ``y + value`` (the signal's unit), a miscalibrated offset;
- ``drift``: ``y + value (t - start)`` (unit per second), a drifting zero;
- ``stuck``: the last value read before ``start``, held for good;
- ``dropout``: the last value read before ``start``, held for ``duration`` s,
  then the live signal again (a dropped link whose receiver holds the last
  sample).

A loop delay of ``delay`` s (a whole number of the block's periods) delays every
measurement the controller reads: at sample ``k`` it reads the faulty
measurements of sample ``k - n``, ``n = delay / period``, and the plant's
equilibrium measurements before the first ``n`` samples. Extra white noise is
the simulator's ``sensor_noise`` (its std adds in quadrature), not a block.

The wrapper keeps the block's name, measurements, commands, references and
aux signals; it adds its own state first (a sample counter, one held value per
``stuck``/``dropout`` fault, the delay line), and one aux signal per faulty
measurement, ``"measured.<signal>"``, the value the controller read. A
multi-rate cascade is wrapped block by block (each block reads its sensors at
its own rate), so the simulator still runs its blocks at their rates.
Times are counted in whole samples (``start`` is met at the first sample at or
after it), so a fault starts at the same sample on every machine.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import casadi as ca
import numpy as np

from ..exceptions import ControllerError
from ..labels import label_index, strip_unit, unit_of
from ..validation import check_number
from .base import Controller, cascade, check_controller

__all__ = ["SensorFault", "SENSOR_FAULT_KINDS", "MAX_LOOP_DELAY", "with_sensor_faults"]

SENSOR_FAULT_KINDS = ("bias", "drift", "stuck", "dropout")
"""The kinds of :class:`SensorFault`."""

MAX_LOOP_DELAY = 0.02
"""Largest loop delay (s) :func:`with_sensor_faults` accepts: 20 ms, beyond the
5 ms delay margin the designs are tuned for four times over."""


@dataclasses.dataclass(frozen=True)
class SensorFault:
    """One faulty sensor.

    Parameters
    ----------
    kind : str
        One of :data:`SENSOR_FAULT_KINDS`.
    signal : str
        The measured plant output, e.g. ``"suspension_deflection"`` (unit optional).
    start : float
        Time the fault begins (s), >= 0.
    value : float
        ``bias``: the offset (the signal's unit); ``drift``: its rate (unit/s);
        unused (0) for ``stuck`` and ``dropout``.
    duration : float
        ``dropout`` only: how long the last value is held (s), > 0; ``inf`` for
        the others.
    """

    kind: str
    signal: str
    start: float = 0.0
    value: float = 0.0
    duration: float = math.inf

    def __post_init__(self) -> None:
        if self.kind not in SENSOR_FAULT_KINDS:
            raise ControllerError(f"sensor fault kind must be one of "
                                  f"{', '.join(SENSOR_FAULT_KINDS)}; got {self.kind!r}")
        if not isinstance(self.signal, str) or not self.signal:
            raise ControllerError(f"sensor fault signal must be an output name (str); got "
                                  f"{self.signal!r}")
        object.__setattr__(self, "start", check_number(
            "start", self.start, "s", minimum=0.0, strict=False, error=ControllerError))
        object.__setattr__(self, "value", check_number(
            "value", self.value, "(the signal's unit)", minimum=None, error=ControllerError))
        if self.kind == "dropout":
            object.__setattr__(self, "duration", check_number(
                "duration", self.duration, "s", minimum=0.0, error=ControllerError))
        elif self.duration != math.inf:
            raise ControllerError(f"duration applies to a dropout only; a {self.kind} lasts "
                                  "to the end of the run (drop duration)")
        if self.kind in ("stuck", "dropout") and self.value != 0.0:
            raise ControllerError(f"a {self.kind} fault holds the last value and takes no "
                                  f"value; got {self.value!r} (drop it)")

    def label(self) -> str:
        """A short text of the fault, e.g. ``"bias:suspension_deflection=0.005@1"``."""
        name = strip_unit(self.signal)
        value = f"={self.value:g}" if self.kind in ("bias", "drift") else ""
        span = f"+{self.duration:g}" if self.kind == "dropout" else ""
        return f"{self.kind}:{name}{value}@{self.start:g}{span}"


def _wrap(block: Controller, faults: Sequence[SensorFault], delay: float) -> Controller:
    """``block`` reading its measurements through ``faults`` and a delay line."""
    n_y = len(block.measurement_names)
    period = block.period
    n_delay = int(round(delay / period))
    if abs(n_delay * period - delay) > 1e-9 * max(period, delay):
        raise ControllerError(
            f"delay {delay:g} s must be a whole number of the period {period:g} s of block "
            f"{block.name!r}; choose a multiple of {period:g} s")
    index = [label_index(block.measurement_names, f.signal, "output", error=ControllerError)
             for f in faults]
    holds = [i for f, i in zip(faults, index) if f.kind in ("stuck", "dropout")]
    count = ca.SX.sym("count")
    hold = ca.SX.sym("hold", len(holds))
    line = ca.SX.sym("line", n_y * n_delay)
    xb = ca.SX.sym("xb", block.n_states)
    y = ca.SX.sym("y", n_y)
    r = ca.SX.sym("r", len(block.reference_names))
    # Sample k sits at time k * period; a fault starting at `start` is on from sample
    # ceil(start / period) (the small slack absorbs the rounding of start / period).
    parts = [y[i] for i in range(n_y)]
    hold_next = []
    h = 0
    for f, i in zip(faults, index):
        k0 = math.ceil(f.start / period - 1e-9)
        on = count >= k0
        if f.kind == "bias":
            parts[i] = parts[i] + ca.if_else(on, f.value, 0.0)
        elif f.kind == "drift":
            parts[i] = parts[i] + f.value * period * ca.fmax(count - k0, 0.0)
        else:
            k1 = math.inf if f.duration == math.inf else k0 + math.ceil(
                f.duration / period - 1e-9)
            active = on if k1 == math.inf else ca.logic_and(on, count < k1)
            hold_next.append(ca.if_else(active, hold[h], parts[i]))
            parts[i] = ca.if_else(active, hold[h], parts[i])
            h += 1
    faulty = ca.vertcat(*parts)
    if n_delay:
        buf = ca.reshape(line, n_y, n_delay)
        read = buf[:, 0]
        line_next = ca.vec(ca.horzcat(buf[:, 1:], faulty))
    else:
        read, line_next = faulty, ca.SX(0, 1)
    xb_next, u, aux = block.step(xb, read, r)
    measured = sorted(set(index))
    step = ca.Function(
        f"{block.name}_step",
        [ca.vertcat(count, hold, line, xb), y, r],
        [ca.vertcat(count + 1, *hold_next, line_next, xb_next), u,
         ca.vertcat(aux, *[read[i] for i in measured])],
        ["xc", "y", "r"], ["xc_next", "u", "aux"],
    )
    names = block.measurement_names
    y_op = np.asarray(block.y_op, float)
    state_names = (("fault.sample [-]",)
                   + tuple(f"fault.hold{j}.{names[i]}" for j, i in enumerate(holds))
                   + tuple(f"fault.delay{k}.{names[i]}" for k in range(n_delay)
                           for i in range(n_y))
                   + block.state_names)
    x0 = np.concatenate([[0.0], y_op[holds] if holds else [], np.tile(y_op, n_delay),
                         block.x0])
    settings = {**dict(block.settings), "sensor_faults": [f.label() for f in faults],
                "loop_delay_s": delay}
    return Controller(
        name=block.name, step=step, x0=x0, period=period,
        measurement_names=names, command_names=block.command_names,
        reference_names=block.reference_names, state_names=state_names,
        aux_names=block.aux_names + tuple(
            f"measured.{strip_unit(names[i])} [{unit_of(names[i])}]" for i in measured),
        settings=settings, y_op=y_op,
    )


def with_sensor_faults(controller: Controller, faults: Sequence[SensorFault] = (), *,
                       delay: float = 0.0) -> Controller:
    """``controller`` reading its measurements through faulty sensors and a loop delay.

    Parameters
    ----------
    controller : Controller
        Single-rate, or a multi-rate cascade (each block is wrapped at its own rate).
    faults : sequence of SensorFault
        Applied in order (two faults on one signal compose).
    delay : float
        Loop delay (s), 0 to :data:`MAX_LOOP_DELAY`, a whole number of every
        block's period.

    Returns
    -------
    Controller
        The same labels, plus the fault state and ``measured.<signal>`` aux signals.

    Raises
    ------
    ControllerError
        For an unknown signal, a delay out of range or not a whole number of periods.
    """
    check_controller("controller", controller)
    faults = tuple(faults)
    for f in faults:
        if not isinstance(f, SensorFault):
            raise ControllerError(f"faults must be SensorFault objects; got "
                                  f"{type(f).__name__} {f!r}")
    delay = check_number("delay", delay, "s", minimum=0.0, strict=False,
                         maximum=MAX_LOOP_DELAY, error=ControllerError)
    if not faults and delay == 0.0:
        return controller
    if controller.is_multirate:
        outer, inner = controller.blocks
        return cascade(_wrap(outer, faults, delay), _wrap(inner, faults, delay),
                       name=controller.name)
    return _wrap(controller, faults, delay)
