"""A small SI unit reader for the tests: unit strings as exponents of kg, m, s.

Written here, not in the package, so the package's unit strings are checked
against an independent reading: only SI symbols are known ("mm", "kN", "bar",
"km/h" are rejected), and products and quotients give dimensions that physical
relations must balance (``sqrt(k / m)`` is 1/s, ``F = k x`` is N).
"""

from __future__ import annotations

import re
from fractions import Fraction

# Exponents of (kg, m, s) of each SI symbol used for mechanical and hydraulic
# quantities; "-" and "1" are dimensionless.
SI_SYMBOLS: dict[str, tuple[int, int, int]] = {
    "kg": (1, 0, 0),
    "m": (0, 1, 0),
    "s": (0, 0, 1),
    "N": (1, 1, -2),
    "Pa": (1, -1, -2),
    "J": (1, 2, -2),
    "W": (1, 2, -3),
    "Hz": (0, 0, -1),
    "rad": (0, 0, 0),
    "-": (0, 0, 0),
    "1": (0, 0, 0),
}

Dimension = tuple[Fraction, Fraction, Fraction]

_TOKEN = re.compile(r"\s*(\(|\)|/|[A-Za-z]+(?:\^-?\d+)?|-|1)\s*")


class UnitError(ValueError):
    """A unit string that is not a product/quotient of known SI symbols."""


def dimension(unit: str) -> Dimension:
    """Exponents of (kg, m, s) of a unit such as ``"N s/m"``, ``"m^3/(s Pa)"``.

    Juxtaposition (a blank) multiplies, ``/`` divides everything after it up to
    the end or the closing parenthesis of its group, ``^k`` raises a symbol.
    """
    pos, tokens = 0, []
    while pos < len(unit):
        match = _TOKEN.match(unit, pos)
        if not match:
            raise UnitError(f"cannot read unit {unit!r} at {unit[pos:]!r}")
        tokens.append(match.group(1))
        pos = match.end()
    result, rest = _product(tokens, 0)
    if rest != len(tokens):
        raise UnitError(f"unbalanced parentheses in unit {unit!r}")
    return result


def _product(tokens: list[str], i: int) -> tuple[Dimension, int]:
    total = [Fraction(0)] * 3
    sign = 1
    while i < len(tokens) and tokens[i] != ")":
        tok = tokens[i]
        if tok == "/":
            if sign < 0:
                raise UnitError("two '/' in one group are ambiguous; use parentheses")
            sign = -1
            i += 1
            continue
        if tok == "(":
            dim, i = _product(tokens, i + 1)
            if i >= len(tokens) or tokens[i] != ")":
                raise UnitError("missing ')'")
            i += 1
        else:
            symbol, _, power = tok.partition("^")
            if symbol not in SI_SYMBOLS:
                raise UnitError(f"{symbol!r} is not an SI symbol this reader knows")
            dim = tuple(Fraction(e) * int(power or 1) for e in SI_SYMBOLS[symbol])
            i += 1
        total = [t + sign * d for t, d in zip(total, dim)]
    return tuple(total), i  # type: ignore[return-value]


def times(*dims: Dimension) -> Dimension:
    """Dimension of a product."""
    return tuple(sum(d[k] for d in dims) for k in range(3))  # type: ignore[return-value]


def power(dim: Dimension, exponent: Fraction | int) -> Dimension:
    """Dimension of ``dim ** exponent``."""
    return tuple(Fraction(exponent) * d for d in dim)  # type: ignore[return-value]
