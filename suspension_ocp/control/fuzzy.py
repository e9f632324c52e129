"""Mamdani fuzzy inference compiled to one CasADi Function, and the paper's rule bases.

Section 3.2(2) of the paper tunes the PID gains online with three Mamdani
rule bases (Tables 1-3). Inputs are the body displacement error ``e`` and its
rate ``ec``, already quantised into the universe of discourse ``[-6, 6]``;
outputs are the gain increments ``dKp``, ``dKi``, ``dKd`` in universe units.

* Fuzzy sets (42): seven triangles NB, NM, NS, ZE, PS, PM, PB evenly spaced on
  the universe (centres -6, -4, ..., 6, half-width 2). The end sets are
  shoulders: NB is ``trimf(x, [-6, -6, -4])`` held at 1 below -6, PB likewise
  above 6. ``ZO`` (as printed in (42)) is accepted as an alias of ``ZE``.
* Inference: max-min (Mamdani): AND by ``min``, implication by ``min``
  (clipping the consequent set), aggregation by ``max``.
* Defuzzification: the centroid (43), ``G* = sum C_i u(C_i) / sum u(C_i)``, on a
  uniform grid of ``n_output_points`` output elements ``C_i`` (default 101,
  the sample count of MATLAB's Fuzzy Logic Toolbox, which the paper's MATLAB
  study most likely used).

The vocabulary follows scikit-fuzzy (``trimf(x, [a, b, c])``, antecedent,
consequent, rule); scikit-fuzzy itself is only the test oracle.

Rule bases are data: 7 x 7 CSV files, rows ``ec`` = NB..PB, columns ``e`` =
NB..PB, header ``ec\\e,NB,NM,NS,ZE,PS,PM,PB``. The packaged files
``delta_kp``, ``delta_ki``, ``delta_kd`` transcribe Tables 1-3; Tables 2 and 3
lost their row labels in the text extraction, and each of their rows carries
eight entries whose last repeats its first: the consequents are the first
seven (see ``docs/paper-reading.md``).
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import importlib.resources
import io
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from ..exceptions import ControllerError

__all__ = [
    "FUZZY_LABELS",
    "FUZZY_UNIVERSE",
    "PAPER_RULE_BASES",
    "DEFAULT_OUTPUT_POINTS",
    "FuzzySets",
    "RuleBase",
    "trimf",
    "label_index",
    "load_rule_base",
    "as_rule_base",
    "paper_rule_bases",
    "mamdani_function",
    "fuzzy_inference",
]

FUZZY_LABELS = ("NB", "NM", "NS", "ZE", "PS", "PM", "PB")
"""The seven linguistic values of (42), negative big to positive big."""

_ALIASES = {"ZO": "ZE"}

FUZZY_UNIVERSE = (-6.0, 6.0)
"""Universe of discourse of every fuzzy variable in the paper (section 3.2(2))."""

PAPER_RULE_BASES = ("delta_kp", "delta_ki", "delta_kd")
"""Names of the packaged rule bases: Tables 1, 2 and 3 of the paper."""

DEFAULT_OUTPUT_POINTS = 101
"""Default number of output elements C_i in the centroid (43)."""

_HEADER_CORNER = "ec\\e"

# Guard of the centroid denominator: sum u(C_i) >= 0.5 whenever the sets cover
# the universe, so adding 1e-300 changes nothing in double precision, while
# for sum u = 0 (impossible with full coverage) the output is the universe
# midpoint instead of NaN.
_CENTROID_GUARD = 1e-300


def _is_symbolic(x: Any) -> bool:
    return isinstance(x, (ca.SX, ca.MX, ca.DM))


def trimf(x: Any, abc: Sequence[float]) -> Any:
    """Triangular membership function, as ``skfuzzy.trimf(x, [a, b, c])``.

    ``0`` outside ``[a, c]``, rising linearly on ``[a, b]``, ``1`` at ``b``,
    falling on ``[b, c]``. ``a == b`` or ``b == c`` give a half triangle that
    is 1 at ``b`` (still 0 beyond the interval, as in scikit-fuzzy; the end
    sets of :class:`FuzzySets` are shoulders instead).

    Parameters
    ----------
    x : array_like or casadi.SX/MX/DM
        Points of the universe.
    abc : sequence of 3 floats
        Feet and peak ``a <= b <= c``.

    Returns
    -------
    ndarray or casadi expression
        Membership values in ``[0, 1]``, same shape as ``x``.
    """
    if len(abc) != 3:
        raise ControllerError(f"abc must be 3 numbers [a, b, c]; got {abc!r}")
    a, b, c = (float(v) for v in abc)
    if not (np.isfinite([a, b, c]).all() and a <= b <= c and a < c):
        raise ControllerError(
            f"abc must be finite with a <= b <= c and a < c; got [{a}, {b}, {c}]"
        )
    sym = _is_symbolic(x)
    fmin, fmax = (ca.fmin, ca.fmax) if sym else (np.minimum, np.maximum)
    x = x if sym else np.asarray(x, dtype=float)
    one = 1.0
    # the half-triangle side of a degenerate edge is 1 on [a, c] and 0 outside
    if sym:
        inside = ca.logic_and(x >= a, x <= c)
        left = (x - a) / (b - a) if b > a else ca.if_else(inside, one, 0.0)
        right = (c - x) / (c - b) if c > b else ca.if_else(inside, one, 0.0)
    else:
        inside = ((x >= a) & (x <= c)).astype(float)
        left = (x - a) / (b - a) if b > a else inside
        right = (c - x) / (c - b) if c > b else inside
    return fmax(fmin(left, right), 0.0)


@dataclasses.dataclass(frozen=True)
class FuzzySets:
    """The seven fuzzy sets NB..PB of (42) on a universe ``[lo, hi]``.

    Centres are evenly spaced, ``lo, lo + w, ..., hi`` with ``w = (hi - lo)/6``;
    every set is a triangle of half-width ``w``, the end sets NB and PB are
    shoulders (flat at 1 beyond the universe). Memberships of neighbouring
    sets sum to 1 everywhere (a partition of unity).

    Attributes
    ----------
    universe : tuple of float
        ``(lo, hi)``, default the paper's ``(-6, 6)``.
    """

    universe: tuple[float, float] = FUZZY_UNIVERSE

    def __post_init__(self) -> None:
        object.__setattr__(self, "universe", _check_universe(self.universe))

    @property
    def labels(self) -> tuple[str, ...]:
        """The linguistic labels NB..PB."""
        return FUZZY_LABELS

    @property
    def centres(self) -> np.ndarray:
        """Peak of each set, in the universe's units."""
        lo, hi = self.universe
        return np.linspace(lo, hi, len(FUZZY_LABELS))

    @property
    def half_width(self) -> float:
        """Half-width of every triangle (distance between neighbouring centres)."""
        lo, hi = self.universe
        return (hi - lo) / (len(FUZZY_LABELS) - 1)

    def abc(self, label: str) -> tuple[float, float, float]:
        """``[a, b, c]`` of ``label`` for :func:`trimf` (end sets: ``[-6, -6, -4]``...).

        Parameters
        ----------
        label : str
            Linguistic label, one of :data:`FUZZY_LABELS` (``ZO`` reads as ``ZE``).

        Returns
        -------
        tuple of float
            Left foot, peak and right foot, in universe units; an end set has
            its peak on the universe's edge.
        """
        k = label_index(label)
        c = self.centres
        lo, hi = self.universe
        a = c[k - 1] if k > 0 else lo
        b = c[k]
        cc = c[k + 1] if k < len(c) - 1 else hi
        return float(a), float(b), float(cc)

    def membership(self, x: Any, label: str) -> Any:
        """Membership of ``x`` in set ``label`` (numpy or CasADi), shoulders at the ends.

        Parameters
        ----------
        x : array_like or casadi.SX/MX/DM
            Points, in universe units.
        label : str
            Linguistic label, one of :data:`FUZZY_LABELS` (``ZO`` reads as ``ZE``).

        Returns
        -------
        ndarray or casadi expression
            Membership values in ``[0, 1]``, the shape of ``x``.
        """
        k = label_index(label)
        sym = _is_symbolic(x)
        fmin, fmax, fabs = (ca.fmin, ca.fmax, ca.fabs) if sym else (
            np.minimum, np.maximum, np.abs)
        x = x if sym else np.asarray(x, dtype=float)
        c, w = self.centres[k], self.half_width
        if k == 0:
            return fmin(fmax(1.0 - (x - c) / w, 0.0), 1.0)
        if k == len(FUZZY_LABELS) - 1:
            return fmin(fmax(1.0 + (x - c) / w, 0.0), 1.0)
        return fmax(1.0 - fabs(x - c) / w, 0.0)

    def memberships(self, x: Any) -> list[Any]:
        """Memberships of ``x`` in NB..PB, as a list of seven values or expressions.

        Parameters
        ----------
        x : array_like or casadi.SX/MX/DM
            Points, in universe units.

        Returns
        -------
        list
            Seven membership arrays or expressions, NB first; they sum to 1.
        """
        return [self.membership(x, lab) for lab in FUZZY_LABELS]


def _check_universe(universe: Sequence[float]) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in universe)
    except (TypeError, ValueError):
        raise ControllerError(
            f"universe must be two numbers (lo, hi); got {universe!r}"
        ) from None
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise ControllerError(
            f"universe must be finite with lo < hi, e.g. (-6, 6); got ({lo}, {hi})"
        )
    return lo, hi


def label_index(label: str) -> int:
    """Index 0..6 of a linguistic label (``ZO`` is read as ``ZE``).

    Parameters
    ----------
    label : str
        One of :data:`FUZZY_LABELS`, any case, surrounding blanks ignored.

    Returns
    -------
    int
        Position in :data:`FUZZY_LABELS` (0 = NB .. 6 = PB).

    Raises
    ------
    ControllerError
        If ``label`` is not a known label.
    """
    key = _ALIASES.get(str(label).strip().upper(), str(label).strip().upper())
    if key not in FUZZY_LABELS:
        raise ControllerError(
            f"unknown fuzzy label {label!r}; expected one of {', '.join(FUZZY_LABELS)} "
            "(ZO is accepted for ZE)"
        )
    return FUZZY_LABELS.index(key)


@dataclasses.dataclass(frozen=True)
class RuleBase:
    """A complete 7 x 7 Mamdani rule base: ``IF ec is A_i AND e is B_j THEN out is C_ij``.

    Attributes
    ----------
    name : str
        Identifier of the output, e.g. ``"delta_kp"`` (also the CasADi output name).
    consequents : tuple of tuple of int
        ``consequents[i][j]`` is the index (0 = NB .. 6 = PB) of the consequent
        for ``ec`` = ``FUZZY_LABELS[i]`` (row) and ``e`` = ``FUZZY_LABELS[j]``
        (column), the layout of the paper's Tables 1-3.
    source : str
        Where the table comes from (file path, paper table).
    """

    name: str
    consequents: tuple[tuple[int, ...], ...]
    source: str = ""

    def __post_init__(self) -> None:
        if not (isinstance(self.name, str) and re.fullmatch(r"[A-Za-z_]\w*", self.name)):
            raise ControllerError(
                f"rule base name must be an identifier (letters, digits, _), e.g. "
                f"'delta_kp'; got {self.name!r}"
            )
        n = len(FUZZY_LABELS)
        rows = tuple(tuple(r) for r in self.consequents)
        if len(rows) != n or any(len(r) != n for r in rows):
            raise ControllerError(
                f"rule base {self.name!r} must be {n} x {n} (rows ec, columns e); got "
                f"{len(rows)} rows of lengths {[len(r) for r in rows]}"
            )
        for i, row in enumerate(rows):
            for j, v in enumerate(row):
                if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not (
                        0 <= v < n):
                    raise ControllerError(
                        f"rule base {self.name!r}: consequent at ec={FUZZY_LABELS[i]}, "
                        f"e={FUZZY_LABELS[j]} must be an index 0..{n - 1}; got {v!r}"
                    )
        object.__setattr__(self, "consequents", tuple(tuple(int(v) for v in r) for r in rows))

    @classmethod
    def from_labels(
        cls, name: str, table: Sequence[Sequence[str]], *, source: str = ""
    ) -> RuleBase:
        """Build from a 7 x 7 table of labels (rows ec = NB..PB, columns e = NB..PB).

        Parameters
        ----------
        name : str
            Identifier of the output, e.g. ``"delta_kp"``.
        table : sequence of sequence of str
            ``table[i][j]`` is the consequent label for ``ec`` =
            ``FUZZY_LABELS[i]`` and ``e`` = ``FUZZY_LABELS[j]``.
        source : str
            Where the table comes from.

        Returns
        -------
        RuleBase
        """
        return cls(name, tuple(tuple(label_index(v) for v in row) for row in table), source)

    @property
    def labels(self) -> tuple[tuple[str, ...], ...]:
        """The table as labels, rows ec = NB..PB, columns e = NB..PB."""
        return tuple(tuple(FUZZY_LABELS[v] for v in row) for row in self.consequents)

    def consequent(self, *, e: str, ec: str) -> str:
        """Consequent label of the rule ``IF e is <e> AND ec is <ec>``.

        Parameters
        ----------
        e : str
            Label of the error (the table's column).
        ec : str
            Label of the error rate (the table's row).

        Returns
        -------
        str
            The consequent label, one of :data:`FUZZY_LABELS`.
        """
        return FUZZY_LABELS[self.consequents[label_index(ec)][label_index(e)]]

    def to_csv(self) -> str:
        """The table as CSV text in the format :func:`load_rule_base` reads."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow([_HEADER_CORNER, *FUZZY_LABELS])
        for lab, row in zip(FUZZY_LABELS, self.labels):
            w.writerow([lab, *row])
        return buf.getvalue()


def _rules_dir() -> Any:
    return importlib.resources.files("suspension_ocp").joinpath("data", "rules")


def load_rule_base(path_or_name: str | Path) -> RuleBase:
    """Load a rule base from a CSV file, or a packaged one by name.

    Parameters
    ----------
    path_or_name : str or Path
        ``"delta_kp"``, ``"delta_ki"`` or ``"delta_kd"`` (Tables 1-3, packaged),
        or the path of a CSV file::

            ec\\e,NB,NM,NS,ZE,PS,PM,PB
            NB,PB,PB,PM,PM,PS,PS,ZE
            ...                       (7 rows, ec = NB..PB in this order)

        The rule base is named after the file stem.

    Returns
    -------
    RuleBase

    Raises
    ------
    ControllerError
        If the file is missing or malformed; the message names the line and
        the cell.
    """
    if isinstance(path_or_name, str) and path_or_name in PAPER_RULE_BASES:
        resource = _rules_dir().joinpath(f"{path_or_name}.csv")
        text = resource.read_text(encoding="utf-8")
        return _parse_rule_csv(text, name=path_or_name, where=f"packaged {path_or_name}.csv")
    path = Path(path_or_name)
    if not path.is_file():
        raise ControllerError(
            f"rule base {str(path_or_name)!r} is neither a packaged rule base "
            f"({', '.join(PAPER_RULE_BASES)}) nor an existing CSV file"
        )
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ControllerError(f"cannot read rule base file {path}: {exc}") from None
    name = re.sub(r"\W", "_", path.stem)
    if not re.match(r"[A-Za-z_]", name):
        name = f"rules_{name}"
    return _parse_rule_csv(text, name=name, where=str(path))


def _parse_rule_csv(text: str, *, name: str, where: str) -> RuleBase:
    rows = [(n, r) for n, r in enumerate(csv.reader(io.StringIO(text)), start=1)
            if any(cell.strip() for cell in r)]
    n = len(FUZZY_LABELS)
    expected_header = f"{_HEADER_CORNER},{','.join(FUZZY_LABELS)}"
    if not rows:
        raise ControllerError(f"{where}: empty rule base file; expected header {expected_header}")
    line, header = rows[0]
    cells = [c.strip() for c in header]
    if len(cells) != n + 1 or cells[0].lower() != _HEADER_CORNER:
        raise ControllerError(
            f"{where} line {line}: header must be {expected_header!r}; got {','.join(header)!r}"
        )
    for j, cell in enumerate(cells[1:]):
        if _canonical(cell) != FUZZY_LABELS[j]:
            raise ControllerError(
                f"{where} line {line}: header column {j + 2} must be {FUZZY_LABELS[j]!r} "
                f"(columns e = {', '.join(FUZZY_LABELS)} in order); got {cell!r}"
            )
    body = rows[1:]
    if len(body) != n:
        raise ControllerError(
            f"{where}: expected {n} rule rows (ec = {', '.join(FUZZY_LABELS)}) after the "
            f"header; got {len(body)}"
        )
    table = []
    for i, (line, row) in enumerate(body):
        cells = [c.strip() for c in row]
        if len(cells) != n + 1:
            raise ControllerError(
                f"{where} line {line}: expected {n + 1} cells (ec label and {n} "
                f"consequents); got {len(cells)}"
            )
        if _canonical(cells[0]) != FUZZY_LABELS[i]:
            raise ControllerError(
                f"{where} line {line}: row label must be {FUZZY_LABELS[i]!r} (rows ec = "
                f"{', '.join(FUZZY_LABELS)} in order); got {cells[0]!r}"
            )
        out = []
        for j, cell in enumerate(cells[1:]):
            lab = _canonical(cell)
            if lab not in FUZZY_LABELS:
                raise ControllerError(
                    f"{where} line {line}, cell ec={FUZZY_LABELS[i]}, e={FUZZY_LABELS[j]}: "
                    f"unknown label {cell!r}; expected one of {', '.join(FUZZY_LABELS)}"
                )
            out.append(FUZZY_LABELS.index(lab))
        table.append(tuple(out))
    return RuleBase(name, tuple(table), source=where)


def _canonical(cell: str) -> str:
    key = cell.strip().upper()
    return _ALIASES.get(key, key)


def paper_rule_bases() -> tuple[RuleBase, RuleBase, RuleBase]:
    """The packaged rule bases of Tables 1-3: ``(delta_kp, delta_ki, delta_kd)``."""
    kp, ki, kd = (load_rule_base(n) for n in PAPER_RULE_BASES)
    return kp, ki, kd


def as_rule_base(rb: RuleBase | str | Path) -> RuleBase:
    """Return ``rb`` as a :class:`RuleBase`, loading it if it is a name or a path.

    Parameters
    ----------
    rb : RuleBase, str or Path
        A rule base (returned as is), the name of a packaged one (``"delta_kp"``,
        ``"delta_ki"``, ``"delta_kd"``) or the path of a CSV file (see
        :func:`load_rule_base`).

    Returns
    -------
    RuleBase

    Raises
    ------
    ControllerError
        If ``rb`` is of another type, or names no packaged rule base nor a
        readable, well-formed CSV file.
    """
    if isinstance(rb, RuleBase):
        return rb
    if isinstance(rb, (str, Path)):
        return load_rule_base(rb)
    raise ControllerError(
        f"rule base must be a RuleBase, a packaged name or a CSV path; got {type(rb).__name__}"
    )


def _mamdani_expressions(
    rule_bases: Sequence[RuleBase],
    e_q: Any,
    ec_q: Any,
    *,
    universe: tuple[float, float],
    n_output_points: int,
) -> list[Any]:
    """Symbolic centroid outputs of each rule base for quantised inputs (SX or MX)."""
    sets = FuzzySets(universe)
    lo, hi = sets.universe
    mu_e = sets.memberships(ca.fmin(ca.fmax(e_q, lo), hi))
    mu_ec = sets.memberships(ca.fmin(ca.fmax(ec_q, lo), hi))
    n = len(FUZZY_LABELS)
    firing = [[ca.fmin(mu_ec[i], mu_e[j]) for j in range(n)] for i in range(n)]
    grid = np.linspace(lo, hi, n_output_points)
    mf_grid = np.array(sets.memberships(grid))  # (7, n_output_points), constants
    outputs = []
    for rb in rule_bases:
        # rule activation of each consequent set: max over the rules that imply it
        cut: list[Any] = [None] * n
        for i in range(n):
            for j in range(n):
                k = rb.consequents[i][j]
                cut[k] = firing[i][j] if cut[k] is None else ca.fmax(cut[k], firing[i][j])
        num = 0
        den = 0
        for p, c_i in enumerate(grid):
            u_ci = None
            for k in range(n):
                m = mf_grid[k, p]
                if m <= 0.0 or cut[k] is None:
                    continue
                term = cut[k] if m >= 1.0 else ca.fmin(cut[k], m)  # min implication
                u_ci = term if u_ci is None else ca.fmax(u_ci, term)  # max aggregation
            if u_ci is None:
                continue
            num = num + c_i * u_ci
            den = den + u_ci
        mid = 0.5 * (lo + hi)
        outputs.append((num + _CENTROID_GUARD * mid) / (den + _CENTROID_GUARD))
    return outputs


def mamdani_function(
    rule_bases: Sequence[RuleBase | str | Path],
    *,
    universe: tuple[float, float] = FUZZY_UNIVERSE,
    n_output_points: int = DEFAULT_OUTPUT_POINTS,
    name: str = "mamdani",
) -> ca.Function:
    """Compile Mamdani max-min inference with centroid (43) into one CasADi SX Function.

    ``f(e_q, ec_q) -> (out_1, ..., out_m)``, one output per rule base, named
    after it. Inputs are quantised (universe units) and clipped to the
    universe, so values far outside behave as the end sets. For every rule
    base, the firing strength of rule ``(ec = A_i, e = B_j)`` is
    ``min(mu_Ai(ec_q), mu_Bj(e_q))``; each consequent set is clipped at the
    maximum strength of its rules (min implication, max aggregation) and the
    output is the centroid (43) over ``n_output_points`` uniformly spaced
    elements ``C_i`` of the universe.

    The Function is piecewise linear-rational in the inputs, differentiable
    almost everywhere (CasADi picks one side at the kinks of min/max), and can
    be batched with ``f.map(N)`` or code-generated.

    Parameters
    ----------
    rule_bases : sequence of RuleBase, str or Path
        Rule bases (or packaged names / CSV paths); names must be distinct.
    universe : tuple of float
        Universe of discourse of inputs and outputs, default ``(-6, 6)``.
    n_output_points : int
        Number of output elements ``C_i`` in (43), >= 3. The centroid of a
        grid of spacing ``h`` differs from the continuous centroid by O(h).
    name : str
        Name of the CasADi Function.

    Returns
    -------
    casadi.Function
    """
    rbs = [as_rule_base(rb) for rb in rule_bases]
    if not rbs:
        raise ControllerError("rule_bases must hold at least one rule base; got none")
    names = [rb.name for rb in rbs]
    if len(set(names)) != len(names):
        raise ControllerError(
            f"rule base names must be distinct (they name the outputs); got {names}"
        )
    if isinstance(n_output_points, bool) or not isinstance(n_output_points, (int, np.integer)) \
            or n_output_points < 3:
        raise ControllerError(
            f"n_output_points must be an integer >= 3 (e.g. 101); got {n_output_points!r}"
        )
    universe = _check_universe(universe)
    e_q = ca.SX.sym("e_q")
    ec_q = ca.SX.sym("ec_q")
    outs = _mamdani_expressions(rbs, e_q, ec_q, universe=universe,
                                n_output_points=int(n_output_points))
    return ca.Function(name, [e_q, ec_q], outs, ["e_q", "ec_q"], names)


@functools.lru_cache(maxsize=16)
def _cached_function(rbs: tuple[RuleBase, ...], n_output_points: int) -> ca.Function:
    return mamdani_function(rbs, n_output_points=n_output_points, name="fuzzy_inference")


def fuzzy_inference(
    e: Any,
    ec: Any,
    *,
    kp_rules: RuleBase | str | Path = "delta_kp",
    ki_rules: RuleBase | str | Path = "delta_ki",
    kd_rules: RuleBase | str | Path = "delta_kd",
    input_scales: tuple[float, float] = (1.0, 1.0),
    output_scales: tuple[float, float, float] = (1.0, 1.0, 1.0),
    n_output_points: int = DEFAULT_OUTPUT_POINTS,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Numerical gain increments ``(dKp q_p, dKi q_i, dKd q_d)`` for physical ``e``, ``ec``.

    Convenience around :func:`mamdani_function` (the Function is compiled once
    and cached): ``e`` and ``ec`` are multiplied by ``input_scales = (k_e,
    k_ec)``, the three outputs by ``output_scales = (q_p, q_i, q_d)`` of (41).

    Parameters
    ----------
    e, ec : array_like
        Error and error rate (broadcast together), in the units the scales expect.
    kp_rules, ki_rules, kd_rules : RuleBase, str or Path
        Rule bases, default the paper's Tables 1-3.
    input_scales : tuple of float
        Quantisation factors ``(k_e, k_ec)``.
    output_scales : tuple of float
        Correction coefficients ``(q_p, q_i, q_d)``.
    n_output_points : int
        Output grid size of the centroid (43).

    Returns
    -------
    tuple of ndarray
        Three arrays of the broadcast shape of ``e`` and ``ec``.
    """
    rbs = tuple(as_rule_base(r) for r in (kp_rules, ki_rules, kd_rules))
    if len({rb.name for rb in rbs}) != 3:
        rbs = tuple(dataclasses.replace(rb, name=f"out{i}") for i, rb in enumerate(rbs))
    if len(input_scales) != 2 or len(output_scales) != 3:
        raise ControllerError(
            "input_scales must be (k_e, k_ec) and output_scales (q_p, q_i, q_d); got "
            f"{input_scales!r} and {output_scales!r}"
        )
    e_arr, ec_arr = np.broadcast_arrays(np.asarray(e, float), np.asarray(ec, float))
    shape = e_arr.shape
    f = _cached_function(rbs, int(n_output_points))
    n = max(e_arr.size, 1)
    fm = f.map(n) if n > 1 else f
    e_q = (e_arr.ravel() * input_scales[0]).reshape(1, -1) if e_arr.size else np.zeros((1, 1))
    ec_q = (ec_arr.ravel() * input_scales[1]).reshape(1, -1) if ec_arr.size else np.zeros((1, 1))
    outs = fm(e_q, ec_q)
    return tuple(  # type: ignore[return-value]
        (np.array(o, dtype=float).ravel()[: e_arr.size] * q).reshape(shape)
        for o, q in zip(outs, output_scales)
    )
