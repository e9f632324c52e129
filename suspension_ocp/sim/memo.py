"""Results of long searches kept across processes, in the private per-user cache.

A design search (the LQR weight grid, the FPL gradient tuning) or a plant-step
probe gives the same result for the same inputs and the same code, yet every
fresh process (a CLI call, ``reproduce``, a notebook kernel) used to repeat it:
3.6 s of a 6 s ``suspension-ocp simulate`` were the LQR weight search.
:func:`memoized` keeps such a result on disk:

- the key is the SHA-256 of the result's name, the pickled inputs and
  :func:`code_digest`: every ``.py`` file of the installed package and the
  versions of Python, numpy, scipy, CasADi and cvxpy. Any edit of the package or
  a library upgrade gives new keys, so a stale result is never read;
- the value is pickled into ``<cache>/memo/<name>-<key>.pickle``
  (:func:`~suspension_ocp.sim.compile.cache_dir`, mode 0700), written to a
  temporary file and renamed into place (two processes computing the same key
  both write the same bytes);
- a file that is not a private file of this user is refused (unpickling runs
  code), as a compiled library is; an unreadable or truncated file is computed
  again and replaced;
- the warnings the computation gave are stored with the result and given again on
  every later call, so a cached design says what a searched one says;
- ``SUSPENSION_OCP_MEMO=off`` (:data:`MEMO_ENV`) turns the cache off: every
  call computes.

A result read from the cache is the object the search returned, to the last
bit: ``reproduce`` writes the same files from a cold and a warm cache (checked
by ``tests/test_memo.py`` on the LQR search and the step choice).
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import sys
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from ..exceptions import SimulationError
from .compile import cache_dir, cached_file_exists

__all__ = ["MEMO_ENV", "code_digest", "memo_enabled", "memoized"]

MEMO_ENV = "SUSPENSION_OCP_MEMO"
"""Environment variable: ``off`` (or ``0``, ``no``, ``false``) disables :func:`memoized`."""

_FOLDER = "memo"

T = TypeVar("T")


@functools.lru_cache(maxsize=1)
def code_digest() -> str:
    """SHA-256 of the package's Python sources and of the numeric libraries' versions.

    Returns
    -------
    str
        Hex digest; computed once per process.
    """
    import casadi
    import cvxpy
    import numpy
    import scipy

    root = Path(__file__).resolve().parent.parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    for part in (sys.version, numpy.__version__, scipy.__version__, casadi.__version__,
                 cvxpy.__version__):
        digest.update(part.encode())
        digest.update(b"\0")
    return digest.hexdigest()


def memo_enabled() -> bool:
    """False when :data:`MEMO_ENV` says ``off``.

    Returns
    -------
    bool
    """
    return os.environ.get(MEMO_ENV, "").strip().lower() not in ("off", "0", "no", "false")


def _warn(emitted: list[tuple[type[Warning], str]]) -> None:
    """The warnings the computation gave, again (a cached result says what it said)."""
    for category, message in emitted:
        warnings.warn(message, category, stacklevel=3)


def memoized(name: str, inputs: Any, compute: Callable[[], T]) -> T:
    """``compute()``, or its result of an earlier call with the same inputs and code.

    Parameters
    ----------
    name : str
        What is computed (letters, digits, ``_`` and ``-``): the file's prefix.
    inputs : object
        Everything the result depends on besides the package's code, picklable
        (dataclasses of parameters, numbers, strings, tuples).
    compute : callable
        ``() -> result``; the result must be picklable.

    Returns
    -------
    object
        The result.

    Raises
    ------
    SimulationError
        For a bad ``name``, inputs that cannot be pickled, or a cache file that
        is not private to this user (the cache folder's own checks:
        :func:`~suspension_ocp.sim.compile.cache_dir`).
    """
    if not (isinstance(name, str) and name
            and all(c.isalnum() or c in "_-" for c in name)):
        raise SimulationError(f"name must be letters, digits, '_' and '-'; got {name!r}")
    if not memo_enabled():
        return compute()
    try:
        blob = pickle.dumps(inputs, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception as exc:
        raise SimulationError(f"the inputs of {name} cannot be pickled for the cache "
                              f"key: {exc}") from None
    key = hashlib.sha256(b"\0".join((name.encode(), code_digest().encode(), blob)))
    folder = cache_dir() / _FOLDER
    folder.mkdir(mode=0o700, exist_ok=True)
    path = folder / f"{name}-{key.hexdigest()[:32]}.pickle"
    if cached_file_exists(path, "results"):
        try:
            with open(path, "rb") as fh:
                value, emitted = pickle.load(fh)
        except Exception:  # truncated or from an incompatible pickle: computed again
            pass
        else:
            _warn(emitted)
            return value
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        value = compute()
    emitted = [(w.category, str(w.message)) for w in caught]
    _warn(emitted)
    fd, tmp = tempfile.mkstemp(prefix=".memo-", suffix=".pickle", dir=folder)
    try:
        with os.fdopen(fd, "wb") as fh:
            pickle.dump((value, emitted), fh, protocol=pickle.HIGHEST_PROTOCOL)
        os.chmod(tmp, 0o600)
        os.replace(tmp, path)
    except OSError:  # a full disk costs the next call the search, not this one its result
        pass
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return value
