"""Compiled closed-loop steps: safe compilation, a private cache, honest fallbacks.

Oracles: the CasADi virtual machine (the compiled step must give its results),
the file system (no file appears outside the cache, modes and owners), and the
process boundary (a second process finds the library and does not compile).

The tests marked ``codegen`` run the C compiler in fresh processes; those also
marked ``slow`` (4-13 s each on two shared cores, mostly the start of a Python
process that imports the package) run with ``pytest -m slow`` or ``-m codegen``.
"""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from suspension_ocp.exceptions import SimulationError
from suspension_ocp.sim import compile as sc
from suspension_ocp.sim.simulate import simulate

HAS_CC = sc.find_compiler() is not None

# A fuzzy PID on the ideal-force car: small, and its step holds the interpolated
# rule surface, so the generated C inlines a lookup table.
SCRIPT = """
import json, sys, numpy as np
from suspension_ocp.control.fuzzy_pid import fuzzy_pid
from suspension_ocp.control.passive import passive
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.road import iso8608_road
from suspension_ocp.sim.simulate import simulate
plant = quarter_car()
ctrl = passive(plant) if "passive" in sys.argv else fuzzy_pid(plant, period=1e-3)
road = iso8608_road("C", speed=10.0, duration=1.0, dt=0.01, seed=7)
mode = sys.argv[1]
res = simulate(plant, ctrl, road, dt=1e-3, compile=True if mode == "true" else mode)
out = {"compiled": res.metadata["compiled"]}
if "vm" in sys.argv:
    vm = simulate(plant, ctrl, road, dt=1e-3, compile=False)
    out["max_diff"] = float(np.max(np.abs(res.outputs - vm.outputs)
                                   / (np.max(np.abs(vm.outputs), axis=0) + 1e-300)))
print(json.dumps(out))
"""


def _run(args, *, cwd, env):
    proc = subprocess.run([sys.executable, "-c", SCRIPT, *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1]), proc.stderr


def _env(**extra):
    env = {k: v for k, v in os.environ.items()
           if k not in (sc.CACHE_ENV, sc.COMPILER_ENV)}
    env.update(extra)
    return env


def _files(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


@pytest.mark.codegen
@pytest.mark.skipif(not HAS_CC, reason="no C compiler on this machine")
def test_compiles_safely_from_a_folder_named_like_a_shell_injection(tmp_path):
    evil = tmp_path / "x;touch PWNED;y $(touch PWNED2)"
    evil.mkdir()
    cache = evil / "cache `touch PWNED3`; dir"
    before = _files(tmp_path)
    home_before = set(os.listdir(Path.home()))
    out, err = _run(["auto", "vm", "passive"], cwd=evil,
                    env=_env(**{sc.CACHE_ENV: str(cache)}))
    assert out["compiled"] is True
    # the compiled step runs the virtual machine's arithmetic: equal to the last bits
    assert out["max_diff"] <= 1e-12
    assert err.count("compiling") == 1 and str(cache) in err
    # nothing was written but the library in the cache: no PWNED*, no C file, no
    # temporary file, in the working folder, its parents or the home folder
    new = _files(tmp_path) - before
    libs = {p for p in new if p.endswith(".so")}
    assert new == {str(cache.relative_to(tmp_path))} | libs and len(libs) == 1, new
    assert not any("PWNED" in name for name in os.listdir(Path.home()))
    assert set(os.listdir(Path.home())) - home_before == set()
    assert not any("PWNED" in p.name for p in Path.cwd().iterdir())
    assert stat.S_IMODE(cache.stat().st_mode) == 0o700
    lib = cache / Path(libs.pop()).name
    assert stat.S_IMODE(lib.stat().st_mode) & 0o077 == 0


@pytest.mark.slow
@pytest.mark.codegen
@pytest.mark.skipif(not HAS_CC, reason="no C compiler on this machine")
def test_a_second_process_loads_the_cached_library_without_compiling(tmp_path):
    cache = tmp_path / "cache"
    env = _env(**{sc.CACHE_ENV: str(cache)})
    first, err1 = _run(["true"], cwd=tmp_path, env=env)
    libs = list(cache.glob("*.so"))
    assert first["compiled"] and "compiling" in err1 and len(libs) == 1
    stamp = libs[0].stat().st_mtime_ns
    second, err2 = _run(["true"], cwd=tmp_path, env=env)
    assert second["compiled"] and "compiling" not in err2
    assert list(cache.glob("*.so")) == libs and libs[0].stat().st_mtime_ns == stamp


@pytest.mark.slow
def test_without_a_compiler_on_path_auto_runs_the_virtual_machine_with_a_note(tmp_path):
    # an empty PATH: no cc, gcc or clang (python is started by its full path)
    out, err = _run(["auto"], cwd=tmp_path,
                    env=_env(PATH=str(tmp_path), **{sc.CACHE_ENV: str(tmp_path / "c")}))
    assert out["compiled"] is False
    lines = [ln for ln in err.splitlines() if "no C compiler" in ln]
    assert len(lines) == 1 and "virtual machine" in lines[0] and "PATH" in lines[0]
    assert not (tmp_path / "c").exists()  # nothing compiled, nothing cached
    proc = subprocess.run([sys.executable, "-c", SCRIPT, "true"], cwd=tmp_path,
                          env=_env(PATH=str(tmp_path)), capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode != 0 and "compile=True needs a C compiler" in proc.stderr


def test_a_compiler_variable_naming_nothing_is_no_compiler(tmp_path, monkeypatch, capsys,
                                                           plant):
    from suspension_ocp.control.passive import passive
    from suspension_ocp.road import bump_road

    monkeypatch.setenv(sc.COMPILER_ENV, str(tmp_path / "no-such-cc"))
    monkeypatch.setenv(sc.CACHE_ENV, str(tmp_path / "c"))
    assert sc.find_compiler() is None and sc.will_compile("auto") is False
    road = bump_road(onset=0.2, duration=1.0, dt=1e-3)
    ctrl = passive(plant)
    res = simulate(plant, ctrl, road)
    err = capsys.readouterr().err
    assert res.metadata["compiled"] is False
    lines = [ln for ln in err.splitlines() if "no C compiler" in ln]
    assert len(lines) == 1 and f"{sc.COMPILER_ENV}=" in lines[0] and "no-such-cc" in lines[0]
    # the fallback is the virtual machine itself: the same numbers as compile=False
    np.testing.assert_array_equal(res.outputs, simulate(plant, ctrl, road,
                                                        compile=False).outputs)
    with pytest.raises(SimulationError, match="compile=True needs a C compiler.*no-such-cc"):
        simulate(plant, ctrl, road, compile=True)
    assert not (tmp_path / "c").exists()


def test_compile_option_must_be_true_false_or_auto(plant):
    from suspension_ocp.control.passive import passive
    from suspension_ocp.road import flat_road

    for bad in ("no", "yes", 1, 0, None, "AUTO"):
        with pytest.raises(SimulationError, match="compile must be True"):
            simulate(plant, passive(plant), flat_road(0.1, 1e-3), compile=bad)
    assert sc.check_compile("auto") == "auto" and sc.check_compile(False) is False


def _tiny() -> ca.Function:
    x = ca.SX.sym("x", 2)
    return ca.Function("tiny", [x], [ca.sin(x) * 3.0])


@pytest.mark.skipif(not HAS_CC, reason="no C compiler on this machine")
@pytest.mark.parametrize("layout, words", [
    ("parent_is_a_file", "cannot be created"),
    ("is_a_file", "is not a folder"),
    ("world_writable", "writable by other users"),
    ("other_owner", "belongs to another user"),
])
def test_an_unusable_cache_folder_is_a_clear_error_not_no_compiler(tmp_path, monkeypatch,
                                                                   layout, words):
    target = tmp_path / "cache"
    if layout == "parent_is_a_file":
        (tmp_path / "file").write_text("x")
        target = tmp_path / "file" / "cache"
    elif layout == "is_a_file":
        target.write_text("x")
    elif layout == "world_writable":
        target.mkdir()
        os.chmod(target, 0o777)
    else:
        if os.geteuid() != 0:
            pytest.skip("chown to another user needs root")
        target.mkdir(mode=0o700)
        os.chown(target, 65534, 65534)
    monkeypatch.setenv(sc.CACHE_ENV, str(target))
    for mode in (True, "auto"):
        with pytest.raises(SimulationError, match=words) as info:
            sc.compiled_function(_tiny(), compile=mode)
        message = str(info.value)
        assert sc.CACHE_ENV in message and "C compiler" not in message


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0,
                    reason="root writes into read-only folders")
def test_a_read_only_cache_folder_is_a_clear_error(tmp_path, monkeypatch):
    target = tmp_path / "cache"
    target.mkdir(mode=0o500)
    monkeypatch.setenv(sc.CACHE_ENV, str(target))
    with pytest.raises(SimulationError, match="not writable"):
        sc.cache_dir()


def test_default_cache_location_follows_xdg(tmp_path, monkeypatch):
    monkeypatch.delenv(sc.CACHE_ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert sc.cache_dir() == tmp_path / "xdg" / "suspension_ocp"
    assert stat.S_IMODE((tmp_path / "xdg" / "suspension_ocp").stat().st_mode) == 0o700
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/path")  # ignored, as XDG says
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert sc.cache_dir() == tmp_path / "home" / ".cache" / "suspension_ocp"


TINY = """
import sys, casadi as ca, numpy as np
from suspension_ocp.sim.compile import compiled_function
x = ca.SX.sym("x", 2)
fun = ca.Function("tiny", [x], [ca.sin(x) * 3.0])
try:
    out = compiled_function(fun, compile=True)([0.3, -1.2])
except ValueError as exc:
    print("ERR", exc)
else:
    print("OK", np.array_equal(np.array(out), np.array(fun([0.3, -1.2]))))
"""


@pytest.mark.slow
@pytest.mark.codegen
@pytest.mark.skipif(not HAS_CC, reason="no C compiler on this machine")
def test_a_tampered_library_is_refused_and_a_corrupt_one_is_reported(tmp_path):
    cache = tmp_path / "cache"
    env = _env(**{sc.CACHE_ENV: str(cache)})

    def run() -> str:
        proc = subprocess.run([sys.executable, "-c", TINY], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=300)
        return proc.stdout.strip()

    assert run() == "OK True"
    (lib,) = cache.glob("*.so")
    os.chmod(lib, 0o766)  # others could have replaced its code: never load it
    assert run().startswith("ERR") and "not a private file" in run()
    os.chmod(lib, 0o700)
    lib.write_bytes(b"not a library")
    out = run()
    assert out.startswith("ERR") and "delete the file" in out
    lib.unlink()
    assert run() == "OK True"  # rebuilt


@pytest.mark.skipif(not HAS_CC, reason="no C compiler on this machine")
def test_the_inlined_min_and_max_give_the_virtual_machine_s_bits(tmp_path, monkeypatch):
    # the compiled code replaces the C library's fmin/fmax by inline expressions; on
    # every pair of special values (signed zeros, infinities, NaN, subnormals, ties)
    # they must give what the virtual machine (the C library) gives, sign bit included
    monkeypatch.setenv(sc.CACHE_ENV, str(tmp_path / "cache"))
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    fun = ca.Function("minmax_bits", [x, y], [ca.fmax(x, y), ca.fmin(x, y),
                                              ca.fmax(y, x), ca.fmin(y, x)])
    compiled = sc.compiled_function(fun, compile=True)
    assert "fmax(x, y)" not in sc._source(fun)  # the library call is gone
    v = [0.0, -0.0, 1.0, -1.0, np.inf, -np.inf, np.nan, 1e-310, -1e-310, 2.5, 2.5]
    a, b = (np.array(g).ravel() for g in np.meshgrid(v, v))
    for got, want in zip(compiled(a[None], b[None]), fun(a[None], b[None])):
        got, want = np.array(got).ravel(), np.array(want).ravel()
        same_nan = np.isnan(got) == np.isnan(want)
        assert same_nan.all()
        ok = ~np.isnan(want)
        np.testing.assert_array_equal(got[ok], want[ok])
        np.testing.assert_array_equal(np.signbit(got[ok]), np.signbit(want[ok]))
