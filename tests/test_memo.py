"""Results kept across processes (sim/memo.py): same inputs and code, same object, no search.

References: a counter of the computations (a hit must not compute), the freshly computed
result (a cached one must equal it to the last bit), the file system's own modes.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import warnings

import numpy as np
import pytest

from suspension_ocp.exceptions import SimulationError
from suspension_ocp.sim import memo
from suspension_ocp.sim.compile import CACHE_ENV
from suspension_ocp.sim.memo import MEMO_ENV, code_digest, memoized


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "cache"))
    monkeypatch.delenv(MEMO_ENV, raising=False)
    return tmp_path / "cache" / "memo"


def _counted():
    calls = []

    def compute():
        calls.append(1)
        return {"K": np.array([1.5, -2.0]), "n": len(calls)}

    return calls, compute


def test_a_second_call_reads_the_result_without_computing(cache):
    calls, compute = _counted()
    first = memoized("probe", ("truck", 10.0), compute)
    second = memoized("probe", ("truck", 10.0), compute)
    assert len(calls) == 1
    assert second["n"] == 1 and np.array_equal(second["K"], first["K"])
    (path,) = cache.glob("probe-*.pickle")
    assert oct(os.stat(path).st_mode & 0o777) == oct(0o600)
    assert oct(os.stat(cache.parent).st_mode & 0o777) == oct(0o700)
    # other inputs, another result
    memoized("probe", ("truck", 15.0), compute)
    assert len(calls) == 2 and len(list(cache.glob("probe-*.pickle"))) == 2


def test_another_code_digest_is_another_key(cache, monkeypatch):
    calls, compute = _counted()
    memoized("probe", 1, compute)
    monkeypatch.setattr(memo, "code_digest", lambda: "an edited package")
    memoized("probe", 1, compute)
    assert len(calls) == 2


@pytest.mark.slow
def test_an_edit_anywhere_in_the_package_changes_the_digest(tmp_path):
    """A copy of the package, its digest, one comment added to one module, its digest."""
    import shutil

    import suspension_ocp

    src = os.path.dirname(suspension_ocp.__file__)
    copy = tmp_path / "pkg" / "suspension_ocp"
    shutil.copytree(src, copy, ignore=shutil.ignore_patterns("__pycache__"))
    import site

    # -S: no .pth files, so the editable install's finder does not shadow the copy
    path = [str(copy.parent), *site.getsitepackages()]
    cmd = [sys.executable, "-S", "-c", f"import sys; sys.path[:0] = {path!r}; "
           "import suspension_ocp.sim.memo as m; print(m.__file__); print(m.code_digest())"]

    def digest():
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
        where, value = out.split()
        assert where.startswith(str(copy))  # the copy, not the installed package
        return value

    before = digest()
    assert before == code_digest()  # the same sources, the same digest
    with open(copy / "labels.py", "a") as fh:
        fh.write("# an edit\n")
    assert digest() != before


def test_off_computes_every_time(cache, monkeypatch):
    monkeypatch.setenv(MEMO_ENV, "off")
    calls, compute = _counted()
    memoized("probe", 1, compute)
    memoized("probe", 1, compute)
    assert len(calls) == 2 and not cache.exists()


def test_a_broken_file_is_computed_again_and_a_foreign_one_refused(cache):
    calls, compute = _counted()
    memoized("probe", 1, compute)
    (path,) = cache.glob("probe-*.pickle")
    path.write_bytes(b"not a pickle")
    assert memoized("probe", 1, compute)["n"] == 2
    with open(path, "rb") as fh:  # replaced by the new result
        assert pickle.load(fh)[0]["n"] == 2
    os.chmod(path, 0o666)
    with pytest.raises(SimulationError, match="not a private file"):
        memoized("probe", 1, compute)
    with pytest.raises(SimulationError, match="name must be"):
        memoized("a/b", 1, compute)


def test_warnings_of_the_computation_are_given_again_from_the_cache(cache):
    def compute():
        warnings.warn("the passive car exceeds a bound", UserWarning, stacklevel=1)
        return 3

    for _ in range(2):
        with pytest.warns(UserWarning, match="exceeds a bound"):
            assert memoized("warned", 1, compute) == 3


@pytest.mark.slow
def test_a_fresh_process_reads_the_lqr_search_of_another(cache, tmp_path):
    """The LQR weight search of the car in one process, read by a second one: the same
    weights and gain to the last bit, and the second does not search (no grid call)."""
    script = (
        "import sys, pickle\n"
        "import suspension_ocp.synthesis.lqr_tuning as lt\n"
        "from suspension_ocp.studies import design_rules as r\n"
        "from suspension_ocp.studies.design_file import load_vehicle\n"
        "calls = []\n"
        "orig = r.search_lqr_weights\n"
        "r.search_lqr_weights = lambda *a, **k: (calls.append(1), orig(*a, **k))[1]\n"
        "found, notes = r.tuned_lqr(load_vehicle('car').vehicle, 'C', 15.0, 6000.0)\n"
        "sys.stdout.buffer.write(pickle.dumps((len(calls), found.weights, found.K, notes)))\n"
    )
    env = {**os.environ, CACHE_ENV: str(cache.parent), "OMP_NUM_THREADS": "1"}
    env.pop(MEMO_ENV, None)
    runs = [pickle.loads(subprocess.run([sys.executable, "-c", script], env=env, check=True,
                                        capture_output=True).stdout) for _ in range(2)]
    (n1, w1, k1, notes1), (n2, w2, k2, notes2) = runs
    assert n1 >= 1 and n2 == 0
    assert w1 == w2 and np.array_equal(k1, k2) and notes1 == notes2
