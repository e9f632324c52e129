"""The top-level namespace: the main API one import away, each name from its one home."""

from __future__ import annotations

import importlib
import inspect

import suspension_ocp as so


def test_every_exported_name_resolves_to_its_defining_module():
    for name in so.__all__:
        obj = getattr(so, name)
        if name == "__version__":
            assert isinstance(obj, str) and obj.count(".") >= 2
            continue
        module = inspect.getmodule(obj)
        assert module is not None and module.__name__.startswith("suspension_ocp."), name
        # the object is the one its module defines and lists in its __all__
        home = importlib.import_module(module.__name__)
        assert getattr(home, name) is obj, name
        assert name in home.__all__, (name, module.__name__)


def test_the_readme_quick_start_names_exist():
    for name in ("quarter_car", "hydraulic_quarter_car", "iso8608_road", "bump_road",
                 "simulate", "build_design", "lqr", "loop_margins", "Controller",
                 "LinearSystem", "VehicleParams", "ActuatorParams"):
        assert name in so.__all__, name
