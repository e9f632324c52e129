"""Every public callable documents every parameter (numpydoc), after python-control's
``control/tests/docstrings_test.py``.

Public means: named in its module's ``__all__`` and defined in that module (a
re-exported name is checked where it is defined), plus the public methods of
public classes (``classmethod`` and ``staticmethod`` included; properties, dunder
methods other than an explicit ``__init__``/``__call__``, inherited methods and the
``__init__`` a dataclass generates are not checked). For each, every parameter of
the signature but ``self``/``cls`` must appear in the numpydoc ``Parameters``
section, read with :mod:`numpydoc.docscrape` (combined entries such as
``a, b : float`` count for both; ``*args`` may be written with or without the
star). A documented name that is not in the signature is reported too, and so is
any ``**kwargs`` (the public API takes none: unknown options are rejected by name).
A public dataclass documents each of its own fields in an ``Attributes`` (or, as
constructor parameters, a ``Parameters``) section.

The complete list of gaps is printed, per module, in the failure message.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import textwrap
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path

from numpydoc.docscrape import NumpyDocString

import suspension_ocp

PACKAGE = "suspension_ocp"
ROOT = Path(suspension_ocp.__file__).resolve().parent

# Names exempt from the check, at most a handful, each with its reason.
EXEMPT: dict[str, str] = {}


def package_modules() -> list[str]:
    """Dotted names of every module of the package but ``__main__`` (importing it
    runs the command line)."""
    names = []
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        if "__pycache__" in rel.parts or rel.name == "__main__":
            continue
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        names.append(".".join([PACKAGE, *parts]))
    return names


def _is_generated_init(cls: type, func: Callable) -> bool:
    # dataclasses build __init__ with exec(): its code has no source file
    code = getattr(func, "__code__", None)
    return dataclasses.is_dataclass(cls) and (code is None or code.co_filename == "<string>")


def public_callables(module: str) -> Iterator[tuple[str, Callable, str | None]]:
    """``(qualified name, function, docstring to read)`` for every public callable of
    ``module``; the docstring of an explicit ``__init__`` is its class's plus its own."""
    mod = importlib.import_module(module)
    for name in getattr(mod, "__all__", ()):
        obj = getattr(mod, name)
        if getattr(obj, "__module__", None) != module:
            continue  # a re-export, checked at home
        if not inspect.isclass(obj) and callable(obj):
            obj = inspect.unwrap(obj)  # functools.cache, lru_cache, wraps
        if inspect.isfunction(obj):
            yield f"{module}.{name}", obj, inspect.getdoc(obj)
        elif inspect.isclass(obj):
            yield from _methods(module, obj)


def _methods(module: str, cls: type) -> Iterator[tuple[str, Callable, str | None]]:
    for attr, raw in vars(cls).items():
        if isinstance(raw, property) or type(raw).__name__ == "cached_property":
            continue
        func = raw.__func__ if isinstance(raw, (classmethod, staticmethod)) else raw
        if callable(func):
            func = inspect.unwrap(func)
        if not inspect.isfunction(func):
            continue
        if attr.startswith("_") and attr not in ("__init__", "__call__"):
            continue
        if attr == "__init__":
            if _is_generated_init(cls, func):
                continue
            doc = "\n\n".join(d for d in (inspect.getdoc(cls), inspect.getdoc(func)) if d)
        else:
            doc = inspect.getdoc(func)
        yield f"{module}.{cls.__name__}.{attr}", func, doc


def public_dataclasses(module: str) -> Iterator[type]:
    mod = importlib.import_module(module)
    for name in getattr(mod, "__all__", ()):
        obj = getattr(mod, name)
        if inspect.isclass(obj) and obj.__module__ == module and dataclasses.is_dataclass(obj):
            yield obj


def _documented(doc: str | None, section: str) -> set[str]:
    """Names listed in a numpydoc section; ``a, b : float`` gives ``{a, b}``."""
    if not doc:
        return set()
    with warnings.catch_warnings():
        # unknown sections and similar are numpydoc's concern, not this test's
        warnings.simplefilter("ignore")
        parsed = NumpyDocString(doc)
    names = set()
    for entry in parsed[section]:
        for part in entry.name.split(","):
            part = part.strip().lstrip("*")
            if part:
                names.add(part)
    return names


def parameter_gaps(qualname: str, func: Callable, doc: str | None) -> list[str]:
    """Messages for one callable: undocumented, stale and ``**kwargs`` parameters."""
    if qualname in EXEMPT:
        return []
    params = [
        p for p in inspect.signature(func).parameters.values() if p.name not in ("self", "cls")
    ]
    documented = _documented(doc, "Parameters")
    gaps = []
    short = qualname.removeprefix(PACKAGE + ".")
    for p in params:
        if p.kind is inspect.Parameter.VAR_KEYWORD:
            gaps.append(f"{short}: takes **{p.name} (the public API rejects unknown options)")
        if p.name not in documented:
            gaps.append(f"{short}: parameter {p.name!r} is not documented")
    stale = documented - {p.name for p in params}
    if stale and params:
        gaps.append(f"{short}: documents {sorted(stale)} not in the signature")
    return gaps


def _attribute_docstrings(cls: type) -> set[str]:
    """Fields of ``cls`` followed by a string literal in the class body (PEP 257)."""
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    except (OSError, TypeError):
        return set()
    body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
    out = set()
    for node, nxt in zip(body, body[1:]):
        if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)
                and isinstance(nxt.value.value, str) and nxt.value.value.strip()):
            out.add(node.target.id)
    return out


def attribute_gaps(cls: type) -> list[str]:
    """Own dataclass fields missing from the class's ``Attributes`` section."""
    name = f"{cls.__module__}.{cls.__qualname__}"
    if name in EXEMPT:
        return []
    own = vars(cls).get("__annotations__", {})
    # a dataclass's fields are its constructor's parameters: either section will do,
    # as will an attribute docstring (a string right after the field, read by Sphinx)
    doc = inspect.getdoc(cls)
    documented = (_documented(doc, "Attributes") | _documented(doc, "Parameters")
                  | _attribute_docstrings(cls))
    short = name.removeprefix(PACKAGE + ".")
    return [
        f"{short}: field {f.name!r} is not in the Attributes section"
        for f in dataclasses.fields(cls)
        if f.name in own and f.name not in documented
    ]


def all_gaps() -> dict[str, list[str]]:
    gaps: dict[str, list[str]] = {}
    for module in package_modules():
        found = [
            g for q, f, d in public_callables(module) for g in parameter_gaps(q, f, d)
        ]
        found += [g for cls in public_dataclasses(module) for g in attribute_gaps(cls)]
        if found:
            gaps[module] = found
    return gaps


def _report(gaps: dict[str, list[str]]) -> str:
    lines = []
    for module, found in gaps.items():
        lines.append(f"{module} ({len(found)}):")
        lines.extend(f"    {g}" for g in found)
    return "\n".join(lines)


def test_every_public_parameter_and_field_is_documented():
    gaps = all_gaps()
    total = sum(len(g) for g in gaps.values())
    assert not gaps, f"{total} docstring gaps:\n{_report(gaps)}"


def test_every_module_with_code_declares_all():
    # a module without __all__ would silently escape the check above
    missing = []
    for module in package_modules():
        mod = importlib.import_module(module)
        path = Path(mod.__file__)
        code = [ln for ln in path.read_text(encoding="utf-8").splitlines() if ln.strip()]
        # the top-level __init__ only holds the version for now
        if module == PACKAGE or not code:
            continue
        if not hasattr(mod, "__all__"):
            missing.append(module)
    assert not missing, f"modules without __all__ (list their public names): {missing}"


def test_exemptions_are_few_and_give_a_reason():
    assert len(EXEMPT) <= 5
    assert all(isinstance(r, str) and len(r) > 10 for r in EXEMPT.values())


# The checker itself, on functions with known answers.
def _combined(a, b, *args, c=1, **options):
    """Summary.

    Parameters
    ----------
    a, b : float
        Two numbers.
    *args : float
        More numbers.
    c : int
        Keyword only.
    options : dict
        Extra options.
    """


def _missing(x, y, *, z):
    """Summary.

    Parameters
    ----------
    x : float
        Documented.
    w : float
        Not in the signature.
    """


@dataclasses.dataclass(frozen=True)
class _Fields:
    """Summary.

    Attributes
    ----------
    mass, stiffness : float
        Two documented fields.
    """

    mass: float
    stiffness: float
    damping: float


def test_the_checker_reads_combined_entries_and_flags_kwargs():
    gaps = parameter_gaps("m._combined", _combined, inspect.getdoc(_combined))
    assert gaps == ["m._combined: takes **options (the public API rejects unknown options)"]


def test_the_checker_lists_missing_and_stale_parameters():
    gaps = parameter_gaps("m._missing", _missing, inspect.getdoc(_missing))
    assert "m._missing: parameter 'y' is not documented" in gaps
    assert "m._missing: parameter 'z' is not documented" in gaps
    assert "m._missing: documents ['w'] not in the signature" in gaps
    assert not any("'x'" in g for g in gaps)


def test_the_checker_lists_undocumented_dataclass_fields():
    gaps = attribute_gaps(_Fields)
    assert len(gaps) == 1 and "'damping'" in gaps[0]


def test_the_checker_skips_generated_init_and_properties():
    from suspension_ocp.params import VehicleParams

    names = [q for q, _, _ in _methods("suspension_ocp.params", VehicleParams)]
    assert "suspension_ocp.params.VehicleParams.paper" in names
    assert not any(n.endswith(("__init__", "static_wheel_load", "sprung_weight")) for n in names)


if __name__ == "__main__":  # the complete list, without pytest
    found = all_gaps()
    print(_report(found) or "no gaps")
    print(f"{sum(len(g) for g in found.values())} gaps in {len(found)} modules")
