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

A multi-rate cascade (``controller.ticks = k > 1``) is exported as its two
blocks, ``<name>_outer`` and ``<name>_inner``, in the same C file, each with
the single-rate interface above: an embedded loop cannot call the lifted frame
step, which wants every tick's measurement at once. The manifest's
``"blocks"`` lists each block's signals, period and initial state, and its
``"timing"`` the schedule: once per frame read ``y``, call the outer block
(its command is the inner block's reference for the whole frame); at each of
the ``k`` ticks read ``y`` again, call the inner block, apply its command for
one tick.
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
        Base name of the files; the C function of a single-rate controller.
    c_file, h_file, manifest : Path
        The C source, its header and the JSON manifest (signal names, period,
        initial state, timing of a call).
    functions : tuple of str
        The C functions in the file: ``(name,)``, or ``(name_outer, name_inner)``
        for a multi-rate cascade.
    """

    name: str
    c_file: Path
    h_file: Path
    manifest: Path
    functions: tuple[str, ...] = ()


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
    if controller.is_multirate:
        return _export_multirate(controller, out, name)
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
    return ExportedController(name, out / f"{name}.c", out / f"{name}.h", path, (name,))


def _block_manifest(block: Controller, function: str) -> dict:
    return {
        "function": function,
        "period_s": block.period,
        "inputs": {"xc": list(block.state_names), "y": list(block.measurement_names),
                   "r": list(block.reference_names)},
        "outputs": {"xc_next": list(block.state_names), "u": list(block.command_names),
                    "aux": list(block.aux_names)},
        "x0": block.x0.tolist(),
    }


def _export_multirate(controller: Controller, out: Path, name: str) -> ExportedController:
    """The two blocks of a multi-rate cascade as two functions of one C file."""
    names = (f"{name}_outer", f"{name}_inner")
    cg = ca.CodeGenerator(f"{name}.c", {"with_header": True})
    for block, fname in zip(controller.blocks, names, strict=True):
        step = block.step
        cg.add(ca.Function(fname, step.sx_in(), step.call(step.sx_in()), step.name_in(),
                           step.name_out()))
    cg.generate(str(out) + "/")
    outer, inner = controller.blocks
    manifest = {
        "generator": f"suspension_ocp {__version__}, CasADi {ca.__version__}",
        "function": None,
        "multirate": True,
        "period_s": controller.period,
        "ticks": controller.ticks,
        "tick_period_s": controller.tick_period,
        "blocks": [_block_manifest(b, f) for b, f in zip(controller.blocks, names,
                                                           strict=True)],
        "timing": f"every frame of {controller.period:g} s: read y (measured under the "
                  f"previous command), call {names[0]}(xc_outer, y, r) -> (xc_outer_next, "
                  f"r_inner, aux); then at each of the {controller.ticks} ticks of "
                  f"{controller.tick_period:g} s (the first at the frame start, with the "
                  f"same y): read y, call {names[1]}(xc_inner, y, r_inner) -> "
                  "(xc_inner_next, u, aux), apply u for one tick",
        "outer_command_is_inner_reference": {"outer": list(outer.command_names),
                                             "inner": list(inner.reference_names)},
    }
    path = out / f"{name}.json"
    path.write_text(json.dumps(manifest, indent=1), encoding="utf-8")
    return ExportedController(name, out / f"{name}.c", out / f"{name}.h", path, names)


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


def load_shared_library(exported: ExportedController, library: str | Path, *,
                        function: str | None = None) -> ca.Function:
    """A compiled step as a CasADi Function (for checking it against Python).

    Parameters
    ----------
    exported : ExportedController
        The export the library was built from.
    library : str or Path
        The shared library, from :func:`build_shared_library`.
    function : str, optional
        The C function to load, one of ``exported.functions``; default the only
        one (a multi-rate export has two: pass which).

    Returns
    -------
    casadi.Function
        ``(xc, y, r) -> (xc_next, u, aux)``, as the controller's (or block's) step.

    Raises
    ------
    ControllerError
        If ``function`` is not in the export, or is needed and missing.
    """
    functions = exported.functions or (exported.name,)
    if function is None:
        if len(functions) != 1:
            raise ControllerError(
                f"the export holds {len(functions)} functions ({', '.join(functions)}, a "
                "multi-rate cascade); pass function=... to choose one"
            )
        function = functions[0]
    if function not in functions:
        raise ControllerError(
            f"function must be one of {', '.join(functions)}; got {function!r}"
        )
    return ca.external(function, str(library))
