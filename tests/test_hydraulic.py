"""The face of the hydraulic actuator package: every public name, one home.

The physics is tested per submodule (``tests/test_hydraulic_<module>.py``); here
the package's promise to its users: ``from suspension_ocp.models.hydraulic import
X`` gives the very object defined in X's submodule, for every public name of every
submodule, and a name lives in exactly one submodule.
"""

from __future__ import annotations

import importlib
import pkgutil
import re
from pathlib import Path

import suspension_ocp.models.hydraulic as face

SUBMODULES = tuple(m.name for m in pkgutil.iter_modules(face.__path__))


def _submodule(name: str):
    return importlib.import_module(f"suspension_ocp.models.hydraulic.{name}")


def test_face_reexports_every_public_name_of_its_submodules():
    assert set(SUBMODULES) == {"params", "smoothing", "chamber", "sizing", "reduced"}
    homes: dict[str, str] = {}
    for sub in SUBMODULES:
        for name in _submodule(sub).__all__:
            assert name not in homes, f"{name} defined in both {homes.get(name)} and {sub}"
            homes[name] = sub
    assert set(face.__all__) == set(homes)
    assert len(face.__all__) == len(set(face.__all__))
    for name, sub in homes.items():
        obj = getattr(face, name)
        assert obj is getattr(_submodule(sub), name)
        # Defined where it is exported from, not imported there from elsewhere
        # (constants carry no __module__; the identity above covers them).
        if hasattr(obj, "__module__"):
            assert obj.__module__ == f"suspension_ocp.models.hydraulic.{sub}", name


def test_package_code_does_not_import_through_the_face():
    # The face is for users; inside the package every import names the submodule
    # (``from ..models.hydraulic.params import ActuatorParams``), so a module's
    # dependencies are visible in its imports.
    face_file = Path(face.__file__)
    package = face_file.parents[2]
    through_face = re.compile(r"from\s+[.\w]*hydraulic\s+import")
    sibling_face = re.compile(r"from\s+\.\s+import")  # inside hydraulic/: the face itself
    offenders = []
    for path in package.rglob("*.py"):
        if path == face_file:
            continue
        text = path.read_text(encoding="utf-8")
        inside = path.parent == face_file.parent
        if through_face.search(text) or (inside and sibling_face.search(text)):
            offenders.append(str(path.relative_to(package)))
    assert offenders == []
