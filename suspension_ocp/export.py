"""Export a controller step as self-contained C (CasADi code generation).

``export_controller(controller, directory)`` writes ``<name>.c``, ``<name>.h`` and
``<name>.json``. The C code has no dependency beyond the C standard library and
libm; it implements ``step(xc, y, r) -> (xc_next, u, aux)`` with CasADi's calling
convention::

    int <name>(const casadi_real** arg, casadi_real** res, casadi_int* iw,
               casadi_real* w, int mem);
    int <name>_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw,
                    casadi_int* sz_w);

``arg = {xc, y, r}``, ``res = {xc_next, u, aux}``; the manifest lists every signal
label (units in brackets), the sampling period and the initial state, so an
embedded loop can be wired without reading Python.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import shutil
import subprocess
from collections.abc import Sequence
from pathlib import Path

import casadi as ca

from .control.base import Controller
from .exceptions import ControllerError
from .version import __version__

__all__ = ["ExportedController", "export_controller", "build_shared_library",
           "load_shared_library", "STRICT_FLAGS"]

STRICT_FLAGS = ("-std=c99", "-Wall", "-Werror", "-O2")
"""Compiler flags the exported code is built (and tested) with."""


@dataclasses.dataclass(frozen=True)
class ExportedController:
    """Files of an exported controller step.

    Attributes
    ----------
    name : str
        C function name.
    c_file, h_file, manifest : Path
        The C source, its header and the JSON manifest (signal names, period,
        initial state, timing of a call).
    """

    name: str
    c_file: Path
    h_file: Path
    manifest: Path


def export_controller(
    controller: Controller, directory: str | Path, *, name: str | None = None
) -> ExportedController:
    """Write the controller's step as C source, header and a JSON manifest.

    Parameters
    ----------
    controller : Controller
        Any controller (a cascade such as FPL + force loop included).
    directory : path
        Output folder (created).
    name : str, optional
        C identifier of the function; default the controller's step name.

    Returns
    -------
    ExportedController
        The paths written.

    Raises
    ------
    ControllerError
        If ``controller`` is not a :class:`~suspension_ocp.control.base.Controller`
        or ``name`` is not a C identifier.
    """
    if not isinstance(controller, Controller):
        raise ControllerError(
            f"controller must be a Controller; got {type(controller).__name__}"
        )
    if isinstance(directory, bool) or not isinstance(directory, (str, os.PathLike)):
        raise ControllerError(f"directory must be a path (str or os.PathLike); got "
                              f"{type(directory).__name__} {directory!r}")
    name = controller.step.name() if name is None else name
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise ControllerError(f"name must be a C identifier; got {name!r}")
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    step = controller.step
    fun = ca.Function(name, step.sx_in(), step.call(step.sx_in()), step.name_in(),
                      step.name_out())
    cg = ca.CodeGenerator(f"{name}.c", {"with_header": True})
    cg.add(fun)
    cg.generate(str(out) + "/")
    manifest = {
        "generator": f"suspension_ocp {__version__}, CasADi {ca.__version__}",
        "function": name,
        "period_s": controller.period,
        "inputs": {"xc": list(controller.state_names), "y": list(controller.measurement_names),
                   "r": list(controller.reference_names)},
        "outputs": {"xc_next": list(controller.state_names),
                    "u": list(controller.command_names), "aux": list(controller.aux_names)},
        "x0": controller.x0.tolist(),
        "timing": "at sample k read y_k (measured under the previous command), call the "
                  "step, apply u_k for one period, keep xc_next",
    }
    path = out / f"{name}.json"
    path.write_text(json.dumps(manifest, indent=1), encoding="utf-8")
    return ExportedController(name, out / f"{name}.c", out / f"{name}.h", path)


def build_shared_library(
    exported: ExportedController, *, flags: Sequence[str] = STRICT_FLAGS, compiler: str = "gcc"
) -> Path:
    """Compile the exported C into a shared library next to it.

    Parameters
    ----------
    exported : ExportedController
        From :func:`export_controller`; the library is written beside its C file,
        with the suffix ``.so``.
    flags : sequence of str
        Compiler flags, default :data:`STRICT_FLAGS` (C99, every warning an error):
        the flags the exported code is tested with. ``-fPIC -shared -lm`` are
        always added.
    compiler : str
        Name or path of a C compiler on ``PATH`` (gcc or clang syntax).

    Returns
    -------
    Path
        The shared library.

    Raises
    ------
    ControllerError
        If the compiler is missing or the build fails (its message is included).
    """
    cc = shutil.which(compiler)
    if cc is None:
        raise ControllerError(f"compiler {compiler!r} not found on PATH; install it or pass "
                              "compiler=...")
    lib = exported.c_file.with_suffix(".so")
    cmd = [cc, *flags, "-fPIC", "-shared", str(exported.c_file), "-o", str(lib), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise ControllerError(f"building {exported.c_file.name} failed: {proc.stderr[-500:]}")
    return lib


def load_shared_library(exported: ExportedController, library: str | Path) -> ca.Function:
    """The compiled step as a CasADi Function (for checking it against Python).

    Parameters
    ----------
    exported : ExportedController
        The export the library was built from; its ``name`` is the C function
        looked up in the library.
    library : str or Path
        The shared library, from :func:`build_shared_library`.

    Returns
    -------
    casadi.Function
        ``(xc, y, r) -> (xc_next, u, aux)``, as the controller's step.
    """
    return ca.external(exported.name, str(library))
