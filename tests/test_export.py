"""Exported controllers: strict C builds, standalone, identical to the Python step."""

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
@pytest.mark.parametrize("name", ["lqr", "fpl"])
def test_exported_step_builds_strictly_and_matches_python(tmp_path, name):
    d = build_design(name)
    exp = export_controller(d.controller, tmp_path, name=f"{name}_step")
    lib = build_shared_library(exp)  # -std=c99 -Wall -Werror
    compiled = load_shared_library(exp, lib)
    for seed in range(5):
        xc, y = _inputs(d, seed)
        want = d.controller(xc, y)
        got = [np.array(v, float).ravel() for v in compiled(xc, y, [])]
        for a, b in zip(want, got):
            np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12 * (np.abs(a).max() + 1))
    manifest = json.loads(exp.manifest.read_text())
    assert manifest["inputs"]["y"] == list(d.plant.output_names)
    assert manifest["outputs"]["u"] == list(d.controller.command_names)
    assert manifest["period_s"] == d.controller.period


@needs_gcc
def test_exported_code_is_self_contained(tmp_path, fpl):
    """A plain C driver linked with only libm reproduces the Python step to 1e-12."""
    exp = export_controller(fpl.controller, tmp_path, name="fpl_step")
    xc, y = _inputs(fpl, 11)
    arr = lambda v: "{" + ", ".join(repr(float(x)) for x in v) + "}"  # noqa: E731
    main = f"""
#include <stdio.h>
#include <stdlib.h>
#include "fpl_step.h"
int main(void) {{
  casadi_real xc[] = {arr(xc)};
  casadi_real y[] = {arr(y)};
  casadi_real xn[{fpl.controller.n_states}], u[1], aux[{len(fpl.controller.aux_names)}];
  casadi_int n_arg, n_res, n_iw, n_w;
  fpl_step_work(&n_arg, &n_res, &n_iw, &n_w);
  const casadi_real** arg = malloc(sizeof(casadi_real*) * n_arg);
  casadi_real** res = malloc(sizeof(casadi_real*) * n_res);
  casadi_int* iw = malloc(sizeof(casadi_int) * (n_iw + 1));
  casadi_real* w = malloc(sizeof(casadi_real) * (n_w + 1));
  arg[0] = xc; arg[1] = y; arg[2] = 0;
  res[0] = xn; res[1] = u; res[2] = aux;
  if (fpl_step(arg, res, iw, w, 0)) return 1;
  printf("%.17g\\n", u[0]);
  for (int i = 0; i < {fpl.controller.n_states}; ++i) printf("%.17g\\n", xn[i]);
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
    xn, u, _ = fpl.controller(xc, y)
    np.testing.assert_allclose(out[0], u[0], rtol=1e-12)
    np.testing.assert_allclose(out[1:], xn, rtol=1e-12, atol=1e-15)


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
