"""Exported controllers: strict C builds, standalone, identical to the Python step.

The hydraulic designs are multi-rate cascades (outer block every 1 ms, force loop
every 0.5 ms): they export as two functions, each checked against its block, and a C
driver running the manifest's schedule reproduces the lifted frame step.
"""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest

from suspension_ocp.exceptions import ControllerError
from suspension_ocp.export import (
    STRICT_FLAGS,
    build_shared_library,
    export_controller,
    load_shared_library,
)
from suspension_ocp.studies.designs import build_design

needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")


def _inputs(design, seed):
    rng = np.random.default_rng(seed)
    c, p = design.controller, design.plant
    xc = c.x0 + rng.standard_normal(c.n_states) * 1e-3
    y = np.array(p.outputs(p.x_eq, p.u_eq, [0.0, 0.0])).ravel()
    y = y + rng.standard_normal(y.size) * (np.abs(y) * 1e-2 + 1e-3)
    return xc, y


@pytest.fixture(scope="module")
def fpl():
    return build_design("fpl")


@needs_gcc
@pytest.mark.parametrize(("name", "ideal"), [("lqr", False), ("fpl", False), ("lqg", True)])
def test_exported_step_builds_strictly_and_matches_python(tmp_path, name, ideal):
    d = build_design(name, ideal_force=ideal)
    exp = export_controller(d.controller, tmp_path, name=f"{name}_step")
    lib = build_shared_library(exp)  # -std=c99 -Wall -Werror
    blocks = d.controller.blocks or (d.controller,)
    assert len(exp.functions) == len(blocks) == (1 if ideal else 2)
    manifest = json.loads(exp.manifest.read_text())
    entries = manifest["blocks"] if d.controller.is_multirate else [manifest]
    rng = np.random.default_rng(1)
    for block, function, entry in zip(blocks, exp.functions, entries, strict=True):
        compiled = load_shared_library(exp, lib, function=function)
        for seed in range(5):
            _, y = _inputs(d, seed)
            xc = block.x0 + rng.standard_normal(block.n_states) * 1e-3
            r = rng.uniform(-3e4, 3e4, len(block.reference_names))  # a force demand (N)
            want = block(xc, y, r)
            got = [np.array(v, float).ravel() for v in compiled(xc, y, r)]
            for a, b in zip(want, got):
                np.testing.assert_allclose(b, a, rtol=1e-12,
                                           atol=1e-12 * (np.abs(a).max(initial=0) + 1))
        assert entry["function"] == function
        assert entry["inputs"]["y"] == list(d.plant.output_names)
        assert entry["outputs"]["u"] == list(block.command_names)
        assert entry["period_s"] == block.period
    if d.controller.is_multirate:
        assert manifest["ticks"] == round(d.controller.period / blocks[1].period)


@needs_gcc
def test_exported_code_is_self_contained(tmp_path, fpl):
    """A plain C driver, linked with only libm, running the manifest's schedule (outer
    block once, force loop at each of the two ticks) reproduces the lifted frame step."""
    c = fpl.controller
    outer, inner = c.blocks
    exp = export_controller(c, tmp_path, name="fpl_step")
    xc, y0 = _inputs(fpl, 11)
    _, y1 = _inputs(fpl, 12)
    no, ni = outer.n_states, inner.n_states
    arr = lambda v: "{" + ", ".join(repr(float(x)) for x in v) + "}"  # noqa: E731
    main = f"""
#include <stdio.h>
#include <stdlib.h>
#include "fpl_step.h"
static int call(int (*f)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int),
                int (*work)(casadi_int*, casadi_int*, casadi_int*, casadi_int*),
                const casadi_real* a0, const casadi_real* a1, const casadi_real* a2,
                casadi_real* r0, casadi_real* r1, casadi_real* r2) {{
  casadi_int n_arg, n_res, n_iw, n_w;
  work(&n_arg, &n_res, &n_iw, &n_w);
  const casadi_real** arg = malloc(sizeof(casadi_real*) * n_arg);
  casadi_real** res = malloc(sizeof(casadi_real*) * n_res);
  casadi_int* iw = malloc(sizeof(casadi_int) * (n_iw + 1));
  casadi_real* w = malloc(sizeof(casadi_real) * (n_w + 1));
  arg[0] = a0; arg[1] = a1; arg[2] = a2;
  res[0] = r0; res[1] = r1; res[2] = r2;
  int status = f(arg, res, iw, w, 0);
  free(arg); free(res); free(iw); free(w);
  return status;
}}
int main(void) {{
  casadi_real xo[] = {arr(xc[:no])};
  casadi_real xi[] = {arr(xc[no:])};
  casadi_real y[2][{len(y0)}] = {{{arr(y0)}, {arr(y1)}}};
  casadi_real xo_next[{no}], xi_next[{ni}], demand[1], u[2];
  casadi_real aux_o[{len(outer.aux_names) or 1}], aux_i[{len(inner.aux_names)}];
  if (call(fpl_step_outer, fpl_step_outer_work, xo, y[0], 0, xo_next, demand, aux_o))
    return 1;
  for (int j = 0; j < 2; ++j) {{
    if (call(fpl_step_inner, fpl_step_inner_work, xi, y[j], demand, xi_next, &u[j], aux_i))
      return 1;
    for (int i = 0; i < {ni}; ++i) xi[i] = xi_next[i];
  }}
  printf("%.17g\\n%.17g\\n", u[0], u[1]);
  for (int i = 0; i < {no}; ++i) printf("%.17g\\n", xo_next[i]);
  for (int i = 0; i < {ni}; ++i) printf("%.17g\\n", xi[i]);
  return 0;
}}
"""
    (tmp_path / "main.c").write_text(main)
    exe = tmp_path / "driver"
    proc = subprocess.run(["gcc", *STRICT_FLAGS, "-I", str(tmp_path), str(tmp_path / "main.c"),
                           str(exp.c_file), "-o", str(exe), "-lm"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    out = np.array(subprocess.run([str(exe)], capture_output=True, text=True,
                                  check=True).stdout.split(), float)
    xn, u, _ = c(xc, np.column_stack([y0, y1]))
    np.testing.assert_allclose(out[:2], u[0], rtol=1e-12)
    np.testing.assert_allclose(out[2:], xn, rtol=1e-12, atol=1e-15)


def test_bad_export_requests(tmp_path, fpl):
    with pytest.raises(ControllerError, match="C identifier"):
        export_controller(fpl.controller, tmp_path, name="fpl-step")
    with pytest.raises(ControllerError, match="must be a Controller"):
        export_controller("fpl", tmp_path)
    exp = export_controller(fpl.controller, tmp_path, name="x")
    with pytest.raises(ControllerError, match="not found on PATH"):
        build_shared_library(exp, compiler="no-such-cc")


@needs_gcc
def test_cli_export_writes_and_builds(tmp_path, capsys):
    from suspension_ocp.cli import main

    assert main(["export", "--controller", "lqg", "--ideal-force", "--out", str(tmp_path),
                 "--build"]) == 0
    out = capsys.readouterr().out
    assert "lqg_step.c" in out and "built" in out
    assert (tmp_path / "lqg_step.so").stat().st_size > 0
    assert main(["export", "--controller", "passive", "--out", str(tmp_path)]) == 2
