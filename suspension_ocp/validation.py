"""The one number check behind every "x must be > 0 <unit>; got ..." message."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .exceptions import SuspensionOCPError

__all__ = ["check_number"]


def check_number(
    name: str,
    value: Any,
    unit: str = "",
    *,
    minimum: float | None = 0.0,
    strict: bool = True,
    fix: str = "",
    error: type[SuspensionOCPError] = SuspensionOCPError,
) -> float:
    """Return ``value`` as a finite float in range, or raise ``error``.

    Parameters
    ----------
    name : str
        Argument name, first word of the message.
    value : Any
        The value to check (bools are rejected).
    unit : str
        Unit printed after the range, e.g. ``"m/s"``.
    minimum : float or None
        Lower bound; None: any finite number.
    strict : bool
        If True the bound is excluded (``> minimum``).
    fix : str
        How to fix it, appended to the message.
    error : type
        The :class:`SuspensionOCPError` subclass to raise.
    """
    rng = "finite" if minimum is None else f"{'>' if strict else '>='} {minimum:g}"
    unit = f" {unit}" if unit else ""
    tail = f"; {fix}" if fix else ""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise error(f"{name} must be a number {rng}{unit}; got {value!r}{tail}")
    x = float(value)
    if not math.isfinite(x):
        raise error(f"{name} must be finite ({rng}{unit}); got {value!r}{tail}")
    if minimum is not None and (x <= minimum if strict else x < minimum):
        raise error(f"{name} must be {rng}{unit}; got {value!r}{tail}")
    return x
