"""The package's layers, checked on its source (no module of it is run).

Every module of ``suspension_ocp`` is parsed with :mod:`ast`; every import in it
(top-level, lazy inside a function, under ``TYPE_CHECKING``, relative or absolute,
and ``importlib.import_module("...")`` with a literal name) is resolved to the
package module it reaches. A module may import only from a lower layer, or from
its own layer within the same package folder (the root ``suspension_ocp/`` or one
sub-package such as ``models/``). No module may reach a ``_private`` name of
another module, a name it takes from another module must be in that module's
``__all__`` (so the docstring test sees it), and no source file may grow past
``MAX_LINES``.

The table lives here; ``docs/architecture.md`` ("Layers") states it for readers.
A module the table does not know fails the test, so the table stays complete.
"""

from __future__ import annotations

import ast
import fnmatch
import functools
import importlib.util
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

PACKAGE = "suspension_ocp"
# find_spec locates the package without running its __init__
ROOT = Path(importlib.util.find_spec(PACKAGE).origin).resolve().parent

# (layer, patterns) with patterns on the module path inside the package, dots
# for folders ("models.*" is every module below models/, nested ones included).
LAYERS: tuple[tuple[int, tuple[str, ...]], ...] = (
    (0, ("exceptions", "version")),
    (1, ("validation", "labels", "outputs")),
    (2, ("metrics", "plotting.*", "progress", "comfort.*")),
    (3, ("params", "road.*")),
    (4, ("models.*",)),
    (5, ("synthesis.*",)),
    (6, ("control.*",)),
    (7, ("sim.*",)),
    (8, ("studies.*",)),
    (9, ("cli.*", "export", "testing", "__main__", "__init__")),
)
# Exact names in the table that need not exist (yet): another engineer is adding them.
OPTIONAL_MODULES = frozenset({"progress"})
# Same-layer imports across package folders that are allowed: (importer, target).
# The interface layer's entry points: `python -m` runs the CLI, whose export
# command writes what the export module generates.
SAME_LAYER_ALLOWED: frozenset[tuple[str, str]] = frozenset(
    {("__main__", "cli.__init__"), ("cli.cmd_export", "export")}
)

# Known offenders, being fixed: each entry (importer, target) lists the file and
# what it reaches. The lead engineer empties this list as the fixes land; an
# entry that no longer occurs fails `test_allowlists_hold_no_fixed_entry`.
KNOWN_OFFENDERS: frozenset[tuple[str, str]] = frozenset(
    {
    }
)

MAX_LINES = 800
# Files over MAX_LINES being split by other engineers: remove each as it lands.
KNOWN_LONG_FILES: frozenset[str] = frozenset()


def _module_name(path: Path) -> str:
    """``models/plant.py`` -> ``models.plant``; a package's ``__init__`` keeps it."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts)


def _source_files() -> list[Path]:
    return sorted(p for p in ROOT.rglob("*.py") if "__pycache__" not in p.parts)


def layer_of(module: str) -> int | None:
    """Layer of a module path inside the package (``None``: not in the table)."""
    for layer, patterns in LAYERS:
        if any(fnmatch.fnmatchcase(module, pat) for pat in patterns):
            return layer
    return None


def folder_of(module: str) -> str:
    """The package folder that scopes same-layer imports: ``""`` for the root."""
    return module.split(".")[0] if "." in module else ""


def _is_module(module: str) -> bool:
    rel = Path(*module.split("."))
    return (ROOT / rel).with_suffix(".py").is_file() or (ROOT / rel / "__init__.py").is_file()


def _canonical(module: str) -> str:
    """A package (folder) is its ``__init__``: ``""`` -> ``__init__``, ``models`` ->
    ``models.__init__``."""
    if module == "":
        return "__init__"
    if (ROOT / Path(*module.split(".")) / "__init__.py").is_file():
        return module + ".__init__"
    return module


@dataclass(frozen=True)
class Import:
    """One name an importer reaches: ``target`` is the module, ``name`` the attribute
    taken from it (``None`` for a plain module import)."""

    file: str
    line: int
    target: str
    name: str | None

    @property
    def key(self) -> str:
        return self.target if self.name is None else f"{self.target}.{self.name}"


def _package_of(module: str) -> list[str]:
    """Folder parts of the package that contains ``module`` (for relative imports)."""
    parts = module.split(".")
    return parts[:-1]


def _resolve_from(module: str, node: ast.ImportFrom) -> list[str] | None:
    """Absolute parts (inside the package) of the ``from X`` module, or None if the
    import does not reach the package."""
    if node.level == 0:
        parts = (node.module or "").split(".")
        if parts[0] != PACKAGE:
            return None
        return parts[1:]
    base = _package_of(module)
    up = node.level - 1
    if up > len(base):
        raise AssertionError(f"{module}: relative import above the package at line {node.lineno}")
    base = base[: len(base) - up]
    return base + (node.module.split(".") if node.module else [])


_IMPORT_CALLS = frozenset({"import_module", "__import__"})


def imports_of(path: Path) -> list[Import]:
    """Every import of package code in one source file, with its line."""
    module = _module_name(path)
    file = path.relative_to(ROOT).as_posix()
    found: list[Import] = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                if parts[0] == PACKAGE:
                    found.append(Import(file, node.lineno, _canonical(".".join(parts[1:])), None))
        elif isinstance(node, ast.ImportFrom):
            parts = _resolve_from(module, node)
            if parts is None:
                continue
            base = ".".join(parts)
            for alias in node.names:
                sub = f"{base}.{alias.name}" if base else alias.name
                if alias.name != "*" and _is_module(sub):
                    found.append(Import(file, node.lineno, _canonical(sub), None))
                else:
                    found.append(Import(file, node.lineno, _canonical(base), alias.name))
        elif (
            isinstance(node, ast.Call)
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
            and (
                (isinstance(node.func, ast.Attribute) and node.func.attr == "import_module")
                or (isinstance(node.func, ast.Name) and node.func.id in _IMPORT_CALLS)
            )
        ):
            parts = node.args[0].value.split(".")
            if parts[0] == PACKAGE:
                found.append(Import(file, node.lineno, _canonical(".".join(parts[1:])), None))
    found.extend(_private_attribute_uses(path, file, module))
    return found


def _private_attribute_uses(path: Path, file: str, module: str) -> list[Import]:
    """``mod._name`` where ``mod`` was bound by importing a package module."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    bound: dict[str, str] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            parts = _resolve_from(module, node)
            if parts is None:
                continue
            base = ".".join(parts)
            for alias in node.names:
                sub = f"{base}.{alias.name}" if base else alias.name
                if _is_module(sub):
                    bound[alias.asname or alias.name] = _canonical(sub)
        elif isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                if parts[0] == PACKAGE and alias.asname:
                    bound[alias.asname] = _canonical(".".join(parts[1:]))
    uses = []
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id in bound
            and _is_private(node.attr)
        ):
            uses.append(Import(file, node.lineno, bound[node.value.id], node.attr))
    return uses


def _is_private(name: str | None) -> bool:
    dunder = bool(name) and name.startswith("__") and name.endswith("__")
    return bool(name) and name.startswith("_") and not dunder


def exported_names(module: str) -> frozenset[str] | None:
    """The literal ``__all__`` of a package module, read from its source (None: none)."""
    path = (ROOT / Path(*module.split("."))).with_suffix(".py")
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets
        ):
            return frozenset(ast.literal_eval(node.value))
    return None


def broken_rule(module: str, imp: Import) -> tuple[str, str] | None:
    """``(message, allowlist key)`` if ``imp`` in ``module`` breaks a rule, else None.

    The key is the imported module for a layer offence and the imported name for a
    name offence (a private name, or one missing from ``__all__``).
    """
    own = layer_of(module)
    target_layer = layer_of(imp.target)
    if target_layer is None:
        return f"{imp.target!r} is not in the layer table (add it to LAYERS)", imp.target
    if target_layer > own:
        return f"layer {own} imports {imp.key!r} from higher layer {target_layer}", imp.target
    if (
        target_layer == own
        and folder_of(module) != folder_of(imp.target)
        and (module, imp.target) not in SAME_LAYER_ALLOWED
    ):
        return (
            f"layer {own} imports {imp.key!r} across package folders "
            "(list the pair in SAME_LAYER_ALLOWED if intended)",
            imp.target,
        )
    if _is_private(imp.name):
        return f"reaches the private name {imp.key!r} of another module", imp.key
    if imp.name is not None and not imp.name.startswith("__"):
        exported = exported_names(imp.target)
        if exported is None or imp.name not in exported:
            return (
                f"imports {imp.name!r}, which {imp.target!r} does not list in __all__ "
                "(add it there, with a numpydoc docstring)",
                imp.key,
            )
    return None


@functools.cache
def _violations(root: Path) -> tuple[tuple[str, ...], frozenset[tuple[str, str]]]:
    problems: list[str] = []
    seen_known: set[tuple[str, str]] = set()
    for path in _source_files():
        module = _module_name(path)
        file = path.relative_to(root).as_posix()
        if layer_of(module) is None:
            problems.append(
                f"{file}: module {module!r} is not in the layer table; add it to LAYERS "
                "in tests/test_layers.py and to the Layers section of docs/architecture.md"
            )
            continue
        for imp in imports_of(path):
            if imp.target == module:
                continue
            broken = broken_rule(module, imp)
            if broken is None:
                continue
            message, key = broken
            if (file, key) in KNOWN_OFFENDERS:
                seen_known.add((file, key))
            else:
                problems.append(f"{file}:{imp.line}: {message}")
    return tuple(problems), frozenset(seen_known)


def violations() -> tuple[tuple[str, ...], frozenset[tuple[str, str]]]:
    """Messages for every broken rule, and the allowlisted offences actually seen."""
    return _violations(ROOT)


def test_no_import_runs_up_a_layer_or_reaches_a_private_name():
    problems, _ = violations()
    assert not problems, "layer rules broken:\n  " + "\n  ".join(problems)


def test_allowlists_hold_no_fixed_entry():
    _, seen = violations()
    fixed = sorted(KNOWN_OFFENDERS - seen)
    assert not fixed, (
        "these KNOWN_OFFENDERS no longer occur; remove them from tests/test_layers.py: "
        f"{fixed}"
    )
    short = sorted(
        f for f in KNOWN_LONG_FILES
        if not (ROOT / f).is_file() or _line_count(ROOT / f) <= MAX_LINES
    )
    assert not short, (
        f"these KNOWN_LONG_FILES are gone or within {MAX_LINES} lines; remove them: {short}"
    )


def _line_count(path: Path) -> int:
    return len(path.read_text(encoding="utf-8").splitlines())


def test_no_source_file_exceeds_the_line_limit():
    long = [
        f"{p.relative_to(ROOT).as_posix()}: {_line_count(p)} lines"
        for p in _source_files()
        if _line_count(p) > MAX_LINES and p.relative_to(ROOT).as_posix() not in KNOWN_LONG_FILES
    ]
    assert not long, f"files over {MAX_LINES} lines (split them by topic):\n  " + "\n  ".join(long)


def test_every_named_module_of_the_table_exists():
    missing = [
        name
        for _, patterns in LAYERS
        for name in patterns
        if "*" not in name and name not in OPTIONAL_MODULES and not _is_module_or_init(name)
    ]
    assert not missing, f"LAYERS names modules that do not exist (remove or rename): {missing}"


def _is_module_or_init(name: str) -> bool:
    return (ROOT / f"{name}.py").is_file()


# The checker itself, on small sources with known answers: a broken checker that
# finds nothing would pass every test above.
@pytest.mark.parametrize(
    ("where", "source", "expected"),
    [
        (
            "synthesis/x.py",
            "from ..control.base import Controller\n",
            ("control.base", "Controller"),
        ),
        (
            "synthesis/x.py",
            "def f():\n    from suspension_ocp.sim import simulate\n",
            ("sim.simulate", None),
        ),
        ("models/x.py", "from . import plant\n", ("models.plant", None)),
        ("sim/x.py", "from .. import __version__\n", ("__init__", "__version__")),
        ("synthesis/x.py", "from .margins import _private\n", ("synthesis.margins", "_private")),
        ("cli/common.py", "import importlib\nimportlib.import_module('suspension_ocp.road')\n",
         ("road.__init__", None)),
    ],
)
def test_the_checker_resolves_imports(tmp_path, monkeypatch, where, source, expected):
    # a fake package with the real layout, so sub-module look-ups resolve
    fake = tmp_path / PACKAGE
    for p in _source_files():
        dst = fake / p.relative_to(ROOT)
        dst.parent.mkdir(parents=True, exist_ok=True)
        dst.touch()
    target = fake / where
    target.write_text(source, encoding="utf-8")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", fake)
    found = [(i.target, i.name) for i in imports_of(target)]
    assert expected in found


def test_the_layer_table_orders_the_known_cases():
    assert layer_of("exceptions") < layer_of("labels") < layer_of("metrics")
    assert layer_of("params") < layer_of("models.hydraulic") < layer_of("synthesis.lqr")
    assert layer_of("synthesis.lqr") < layer_of("control.base") < layer_of("sim.simulate")
    assert layer_of("sim.simulate") < layer_of("studies.paper") < layer_of("cli.common")
    assert layer_of("models.hydraulic.chamber") == layer_of("models.coupled")
    assert layer_of("brand_new_module") is None
    assert folder_of("models.hydraulic.chamber") == folder_of("models.plant") == "models"
    assert folder_of("params") == folder_of("metrics") == ""
    assert folder_of("road.profile") == folder_of("road.iso8608") == "road"


def test_the_rules_flag_known_cases_and_pass_legal_ones():
    def rule(module, target, name):
        return broken_rule(module, Import("f.py", 1, target, name))

    assert "higher layer" in rule("synthesis.lqr", "control.base", "Controller")[0]
    assert "higher layer" in rule("exceptions", "labels", "strip_unit")[0]
    assert "private" in rule("synthesis.tuning", "synthesis.margins", "_controller_matrices")[0]
    assert "__all__" in rule("cli.common", "studies.paper", "INDICATORS")[0]
    assert "not in the layer table" in rule("cli.common", "brand_new", None)[0]
    assert rule("models.plant", "labels", "strip_unit") is None
    assert rule("road.iso8608", "road.profile", "RoadProfile") is None  # same layer and folder
    assert rule("control.fpl", "control.base", "Controller") is None
