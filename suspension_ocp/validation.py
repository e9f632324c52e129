"""Argument checks behind every "x must be ...; got ..." message of the package.

Every public entry point checks its arguments with these few functions, so a
wrong type or value raises the package's :class:`ValueError` subclass naming the
argument, what was expected, what came and (when given) how to fix it, instead
of an ``AttributeError`` or ``TypeError`` from deep inside:

* :func:`check_number`: a finite real number in range (Python and numpy ints and
  floats; bools rejected), returned as ``float``;
* :func:`check_int`: an integer in range (Python and numpy integers; bools and
  floats rejected, even ``2.0``), returned as ``int``;
* :func:`check_bool`: ``True`` or ``False`` (also ``numpy.bool_``); no strings,
  no 0/1;
* :func:`check_instance`: an instance of the given class(es), or ``None`` where
  allowed.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .exceptions import SuspensionOCPError

__all__ = ["check_number", "check_int", "check_bool", "check_instance"]


def _tail(fix: str) -> str:
    return f"; {fix}" if fix else ""


def check_number(
    name: str,
    value: Any,
    unit: str = "",
    *,
    minimum: float | None = 0.0,
    strict: bool = True,
    maximum: float | None = None,
    fix: str = "",
    error: type[SuspensionOCPError] = SuspensionOCPError,
) -> float:
    """Return ``value`` as a finite float in range, or raise ``error``.

    Parameters
    ----------
    name : str
        Argument name, first word of the message.
    value : Any
        The value to check: a Python or numpy integer or float (bools and
        strings are rejected, numbers are never parsed from text).
    unit : str
        Unit printed after the range, e.g. ``"m/s"``.
    minimum : float or None
        Lower bound; None: any finite number.
    strict : bool
        If True the lower bound is excluded (``> minimum``).
    maximum : float or None
        Upper bound, included; None: none.
    fix : str
        How to fix it, appended to the message.
    error : type
        The :class:`SuspensionOCPError` subclass to raise.

    Returns
    -------
    float
    """
    parts = []
    if minimum is not None:
        parts.append(f"{'>' if strict else '>='} {minimum:g}")
    if maximum is not None:
        parts.append(f"<= {maximum:g}")
    rng = " and ".join(parts) if parts else "finite"
    unit = f" {unit}" if unit else ""
    tail = _tail(fix)
    if isinstance(value, (bool, np.bool_)) or not isinstance(
        value, (int, float, np.integer, np.floating)
    ):
        raise error(f"{name} must be a number {rng}{unit}; got {_show(value)}{tail}")
    x = float(value)
    if not math.isfinite(x):
        raise error(f"{name} must be finite ({rng}{unit}); got {value!r}{tail}")
    if minimum is not None and (x <= minimum if strict else x < minimum):
        raise error(f"{name} must be {rng}{unit}; got {value!r}{tail}")
    if maximum is not None and x > maximum:
        raise error(f"{name} must be {rng}{unit}; got {value!r}{tail}")
    return x


def check_int(
    name: str,
    value: Any,
    *,
    minimum: int | None = 0,
    maximum: int | None = None,
    fix: str = "",
    error: type[SuspensionOCPError] = SuspensionOCPError,
) -> int:
    """Return ``value`` as an ``int`` in ``[minimum, maximum]``, or raise ``error``.

    Parameters
    ----------
    name : str
        Argument name, first word of the message.
    value : Any
        A Python or numpy integer. Bools and floats are rejected (``2.0`` too:
        a count or a seed given as a float is usually a mistake upstream).
    minimum, maximum : int or None
        Inclusive bounds; None: unbounded on that side.
    fix : str
        How to fix it, appended to the message.
    error : type
        The :class:`SuspensionOCPError` subclass to raise.

    Returns
    -------
    int
    """
    parts = []
    if minimum is not None:
        parts.append(f">= {minimum}")
    if maximum is not None:
        parts.append(f"<= {maximum}")
    rng = (" " + " and ".join(parts)) if parts else ""
    tail = _tail(fix)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise error(f"{name} must be an integer{rng}; got {_show(value)}{tail}")
    n = int(value)
    if (minimum is not None and n < minimum) or (maximum is not None and n > maximum):
        raise error(f"{name} must be an integer{rng}; got {n}{tail}")
    return n


def check_bool(
    name: str,
    value: Any,
    *,
    fix: str = "",
    error: type[SuspensionOCPError] = SuspensionOCPError,
) -> bool:
    """Return ``value`` if it is ``True`` or ``False`` (or a ``numpy.bool_``), else raise.

    Strings (``"no"`` is truthy), numbers and None are rejected: a flag is a flag.

    Parameters
    ----------
    name : str
        Argument name, first word of the message.
    value : Any
        The flag.
    fix : str
        How to fix it, appended to the message.
    error : type
        The :class:`SuspensionOCPError` subclass to raise.

    Returns
    -------
    bool
    """
    if not isinstance(value, (bool, np.bool_)):
        raise error(f"{name} must be True or False; got {_show(value)}{_tail(fix)}")
    return bool(value)


def check_instance(
    name: str,
    value: Any,
    types: type | tuple[type, ...],
    *,
    what: str = "",
    optional: bool = False,
    fix: str = "",
    error: type[SuspensionOCPError] = SuspensionOCPError,
) -> Any:
    """Return ``value`` if it is an instance of ``types`` (or None when ``optional``).

    Parameters
    ----------
    name : str
        Argument name, first word of the message.
    value : Any
        The object to check.
    types : type or tuple of type
        Accepted classes (subclasses included).
    what : str
        How the message names the expected kind, e.g. ``"a Plant (from
        quarter_car() or hydraulic_quarter_car())"``; default the class names.
    optional : bool
        Accept ``None`` too.
    fix : str
        How to fix it, appended to the message.
    error : type
        The :class:`SuspensionOCPError` subclass to raise.

    Returns
    -------
    Any
        ``value``, unchanged.
    """
    if value is None and optional:
        return None
    if not isinstance(value, types):
        if not what:
            classes = types if isinstance(types, tuple) else (types,)
            what = " or ".join(c.__name__ for c in classes)
        none = " or None" if optional else ""
        raise error(f"{name} must be {what}{none}; got {_show(value)}{_tail(fix)}")
    return value


def _show(value: Any) -> str:
    """``type value`` for the message, the value's repr cut to 60 characters."""
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{type(value).__name__} {text}"
