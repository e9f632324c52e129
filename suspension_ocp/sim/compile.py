"""CasADi Functions as generated C, compiled once into a private per-user cache.

:func:`compiled_function` turns a CasADi Function (the closed-loop step of
:func:`~suspension_ocp.sim.simulate.closed_loop_step`) into the same Function
compiled to machine code:

1. CasADi's ``CodeGenerator`` writes the C source (in memory);
2. the key is the SHA-256 of that source, the compiler (resolved path and
   ``--version``), the flags and the CasADi version;
3. a library ``<name>-<key>.so`` already in the cache is loaded
   (``casadi.external``); otherwise the compiler is run ONCE, as an argument
   list through :func:`subprocess.run` (never a shell), on a temporary file
   in the cache folder, writing a temporary library there that is renamed
   into place atomically. Later calls and later processes load it.

Nothing is written to the working directory. The cache folder is
``$SUSPENSION_OCP_CACHE`` if set, else ``$XDG_CACHE_HOME/suspension_ocp``,
else ``~/.cache/suspension_ocp``; it is created with mode 0700, and a folder
that another user owns or can write to is refused (a library loaded from it
would run their code). The compiler is ``$SUSPENSION_OCP_CC`` if set (a
program name or path, no arguments), else the first of ``cc``, ``gcc``,
``clang`` on ``PATH``.

``compile`` options (:func:`check_compile`): ``True`` compiles or raises,
``False`` never compiles, ``"auto"`` compiles where a compiler exists and
otherwise uses CasADi's virtual machine with a one-line note. The first
compilation of a Function says so on stderr; flags are :data:`COMPILE_FLAGS`
(``-O2``: the generated code gives the virtual machine's results to the
last bit, which ``-ffast-math`` or ``-march=native`` would not).
:func:`compiled_library` (a Function and a hand-written C driver as one
library) keys its library by CasADi's serialisation of the Function instead
of the generated source, so a cached library is found without generating C.
"""

from __future__ import annotations

import ctypes
import dataclasses
import functools
import hashlib
import os
import shutil
import stat
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from typing import Any

import casadi as ca

from ..exceptions import SimulationError
from ..progress import Progress

__all__ = [
    "CACHE_ENV",
    "COMPILER_ENV",
    "COMPILE_FLAGS",
    "Compiler",
    "cache_dir",
    "cached_file_exists",
    "check_compile",
    "find_compiler",
    "will_compile",
    "compiled_function",
    "compiled_library",
]

CACHE_ENV = "SUSPENSION_OCP_CACHE"
"""Environment variable naming the cache folder of compiled libraries."""

COMPILER_ENV = "SUSPENSION_OCP_CC"
"""Environment variable naming the C compiler (a program name on ``PATH`` or a path)."""

COMPILE_FLAGS = ("-O2",)
"""Optimisation flags; ``-fPIC -shared`` and ``-lm`` are always added.

``-O3`` measured no faster on the closed-loop step (generated straight-line
code), ``-march=native`` slower and not portable across machines sharing a
home folder.
"""

_COMPILE_TIMEOUT_S = 600.0
_lock = threading.Lock()
_loaded: dict[str, ca.Function] = {}
_libraries: dict[str, ctypes.CDLL] = {}
_noted: set[str] = set()


@dataclasses.dataclass(frozen=True)
class Compiler:
    """A C compiler found on this machine.

    Attributes
    ----------
    path : str
        Resolved path of the program.
    version : str
        First line of ``<path> --version`` (part of the cache key).
    """

    path: str
    version: str


def check_compile(compile: Any) -> bool | str:
    """Return ``compile`` if it is ``True``, ``False`` or ``"auto"``, else raise.

    Parameters
    ----------
    compile : bool or str
        The ``compile`` option of :func:`~suspension_ocp.sim.simulate.simulate`.

    Returns
    -------
    bool or str

    Raises
    ------
    SimulationError
        For anything else (``"no"``, ``1``, None...).
    """
    if compile is True or compile is False or (isinstance(compile, str) and compile == "auto"):
        return compile
    raise SimulationError(
        f"compile must be True (compile to C or raise), False (CasADi virtual machine) or "
        f"'auto' (compile where a C compiler exists); got {compile!r}"
    )


def _which(program: str) -> str | None:
    found = shutil.which(program)
    return os.path.realpath(found) if found else None


@functools.lru_cache(maxsize=8)
def _version(path: str) -> str:
    try:
        proc = subprocess.run([path, "--version"], capture_output=True, text=True,
                              stdin=subprocess.DEVNULL, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    lines = (proc.stdout or proc.stderr).splitlines()
    return lines[0].strip() if lines else "unknown"


def _compiler_lookup() -> tuple[Compiler | None, str]:
    """The compiler to use, and where it was looked for (for the messages)."""
    named = os.environ.get(COMPILER_ENV, "")
    if named:
        path = _which(named)
        where = f"{COMPILER_ENV}={named!r}"
        if path is None:
            return None, f"{where} names no program"
        return Compiler(path, _version(path)), where
    for program in ("cc", "gcc", "clang"):
        path = _which(program)
        if path is not None:
            return Compiler(path, _version(path)), f"{program} on PATH"
    return None, f"no cc, gcc or clang on PATH and {COMPILER_ENV} not set"


def find_compiler() -> Compiler | None:
    """The C compiler :func:`compiled_function` uses, or None if there is none.

    ``$SUSPENSION_OCP_CC`` if set (a program name on ``PATH`` or a path; if it
    names no program there is no compiler), else the first of ``cc``, ``gcc``,
    ``clang`` on ``PATH``.

    Returns
    -------
    Compiler or None
    """
    return _compiler_lookup()[0]


def will_compile(compile: Any) -> bool:
    """Whether :func:`compiled_function` compiles with this option, here and now.

    Parameters
    ----------
    compile : bool or str
        ``True``, ``False`` or ``"auto"`` (checked by :func:`check_compile`).

    Returns
    -------
    bool
        ``True`` for True (which raises later if it cannot), ``False`` for False,
        and for ``"auto"`` whether a compiler is found.
    """
    compile = check_compile(compile)
    return compile is True or (compile == "auto" and find_compiler() is not None)


def _cache_error(path: Path, what: str) -> SimulationError:
    return SimulationError(
        f"the cache folder of compiled code {path} {what}; set {CACHE_ENV} to a private, "
        "writable folder (it is created with mode 0700), or pass compile=False to run "
        "without compiling"
    )


def cache_dir() -> Path:
    """The private cache folder of compiled libraries, created (mode 0700) if needed.

    ``$SUSPENSION_OCP_CACHE`` if set, else ``$XDG_CACHE_HOME/suspension_ocp``
    (an absolute ``XDG_CACHE_HOME`` only, as the XDG specification says), else
    ``~/.cache/suspension_ocp``.

    Returns
    -------
    Path
        The folder, absolute.

    Raises
    ------
    SimulationError
        If it cannot be created, is not a folder, is not writable, or is owned
        or writable by another user.
    """
    named = os.environ.get(CACHE_ENV, "")
    if named:
        path = Path(named).expanduser()
    else:
        xdg = os.environ.get("XDG_CACHE_HOME", "")
        base = Path(xdg) if xdg and os.path.isabs(xdg) else Path.home() / ".cache"
        path = base / "suspension_ocp"
    path = Path(os.path.abspath(path))
    if not os.path.lexists(path):
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise _cache_error(path, f"cannot be created ({exc.strerror or exc})") from None
        try:
            path.mkdir(mode=0o700)
            os.chmod(path, 0o700)  # the umask may have removed owner bits
        except FileExistsError:  # another process made it meanwhile: checked below
            pass
        except OSError as exc:
            raise _cache_error(path, f"cannot be created ({exc.strerror or exc})") from None
    try:
        info = os.stat(path)
    except OSError as exc:
        raise _cache_error(path, f"cannot be read ({exc.strerror or exc})") from None
    if not stat.S_ISDIR(info.st_mode):
        raise _cache_error(path, "is not a folder")
    if hasattr(os, "getuid") and info.st_uid != os.getuid():
        raise _cache_error(path, f"belongs to another user (uid {info.st_uid})")
    if info.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise _cache_error(path, f"is writable by other users (mode "
                                 f"{stat.S_IMODE(info.st_mode):#o}; chmod 700 it)")
    if not os.access(path, os.W_OK | os.X_OK):
        raise _cache_error(path, "is not writable")
    return path


def _note(text: str) -> None:
    Progress("suspension_ocp").note(text)


# CasADi's generated min and max call the C library's fmin and fmax, which the
# compiler cannot inline (their NaN rule). These expressions give the same bits as
# glibc's (the one the virtual machine calls too) for every pair, NaN, infinities
# and signed zeros included (a tie returns x, a NaN the other argument; checked in
# tests/test_compile.py), and inline: a tenth of a hydraulic FPL frame's time.
_MIN_MAX = {
    "return fmax(x, y);": "return (x >= y || y != y) ? x : y;",
    "return fmin(x, y);": "return (x <= y || y != y) ? x : y;",
}


def _source(fun: ca.Function) -> str:
    cg = ca.CodeGenerator("suspension_ocp_generated.c", {"with_header": False})
    cg.add(fun)
    source = cg.dump()
    for call, inline in _MIN_MAX.items():
        source = source.replace(call, inline)
    return source


def _key(source: str, compiler: Compiler) -> str:
    digest = hashlib.sha256()
    for part in (source, compiler.path, compiler.version, " ".join(COMPILE_FLAGS),
                 ca.__version__, sys.platform):
        digest.update(part.encode())
        digest.update(b"\0")
    return digest.hexdigest()[:32]


def cached_file_exists(path: Path, what: str = "compiled code") -> bool:
    """True for a file in the cache that this user wrote and nobody else can change.

    Loading a library or unpickling a result runs code, so a file that another
    user owns or can write is refused rather than used.

    Parameters
    ----------
    path : Path
        The file in :func:`cache_dir`.
    what : str
        What the cache holds, for the message.

    Returns
    -------
    bool
        False if the file does not exist.

    Raises
    ------
    SimulationError
        If it exists but is not a regular private file of this user.
    """
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        return False
    if not stat.S_ISREG(info.st_mode) or (hasattr(os, "getuid") and info.st_uid != os.getuid()) \
            or info.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise SimulationError(
            f"{path} in the cache of {what} is not a private file of this user; "
            "delete it (it is made again on the next call)"
        )
    return True


def _build(source: str, compiler: Compiler, folder: Path, lib: Path, name: str) -> None:
    """Compile ``source`` into ``lib`` (temporary files in ``folder``, atomic rename)."""
    _note(f"compiling {name} to C with {compiler.path} {' '.join(COMPILE_FLAGS)} (once; "
          f"cached in {folder})")
    src_fd, src = tempfile.mkstemp(prefix=".build-", suffix=".c", dir=folder)
    out_fd, out = tempfile.mkstemp(prefix=".build-", suffix=".so", dir=folder)
    os.close(out_fd)
    try:
        with os.fdopen(src_fd, "w", encoding="utf-8") as fh:
            fh.write(source)
        cmd = [compiler.path, *COMPILE_FLAGS, "-fPIC", "-shared", src, "-o", out, "-lm"]
        try:
            proc = subprocess.run(cmd, cwd=folder, capture_output=True, text=True,
                                  stdin=subprocess.DEVNULL, timeout=_COMPILE_TIMEOUT_S)
        except (OSError, subprocess.SubprocessError) as exc:
            raise SimulationError(f"compiling {name} with {compiler.path} failed to run: "
                                  f"{exc}; set {COMPILER_ENV} to a working C compiler or pass "
                                  "compile=False") from None
        if proc.returncode != 0:
            tail = (proc.stderr or proc.stdout).strip()[-600:]
            raise SimulationError(
                f"compiling {name} with {compiler.path} failed (exit {proc.returncode}): "
                f"{tail}; set {COMPILER_ENV} to another C compiler or pass compile=False"
            )
        os.chmod(out, 0o700)
        os.replace(out, lib)
    finally:
        for leftover in (src, out):
            try:
                os.unlink(leftover)
            except FileNotFoundError:
                pass


def _load(lib: Path, fun: ca.Function) -> ca.Function:
    try:
        ext = ca.external(fun.name(), str(lib))
    except RuntimeError as exc:
        raise SimulationError(f"loading the compiled {fun.name()} from {lib} failed "
                              f"({str(exc).splitlines()[-1][:200]}); delete the file (it is "
                              "rebuilt on the next call)") from None
    same = ext.n_in() == fun.n_in() and ext.n_out() == fun.n_out() and all(
        ext.sparsity_in(i) == fun.sparsity_in(i) for i in range(fun.n_in())) and all(
        ext.sparsity_out(i) == fun.sparsity_out(i) for i in range(fun.n_out()))
    if not same:
        raise SimulationError(f"the compiled {fun.name()} in {lib} has another signature "
                              "than the Function it was built from; delete the file")
    return ext


def compiled_function(fun: ca.Function, *, compile: bool | str = "auto") -> ca.Function:
    """``fun`` compiled to machine code through the private cache, or ``fun`` itself.

    Parameters
    ----------
    fun : casadi.Function
        Any CasADi Function CasADi can generate C for (SX or MX graphs).
    compile : bool or str
        ``True``: compile, or raise if there is no compiler or it fails;
        ``False``: return ``fun`` unchanged; ``"auto"``: compile where a
        compiler exists, else return ``fun`` with a one-line note on stderr
        (once per process).

    Returns
    -------
    casadi.Function
        The compiled Function (``casadi.external``: same inputs, outputs and
        results as ``fun``), or ``fun``.

    Raises
    ------
    SimulationError
        For a bad ``compile`` option, a missing compiler with ``compile=True``,
        a cache folder that cannot be used (:func:`cache_dir`), or a failed
        compilation.
    """
    compile = check_compile(compile)
    if compile is False:
        return fun
    compiler, where = _compiler_lookup()
    if compiler is None:
        if compile is True:
            raise SimulationError(
                f"compile=True needs a C compiler (gcc, clang or cc), and there is none: "
                f"{where}; install one, set {COMPILER_ENV} to one, or pass compile=False "
                "or compile='auto'"
            )
        if where not in _noted:
            _noted.add(where)
            _note(f"no C compiler ({where}): running the CasADi virtual machine, which is "
                  "several times slower; install gcc or clang to compile")
        return fun
    folder = cache_dir()
    source = _source(fun)
    key = _key(source, compiler)
    with _lock:
        hit = _loaded.get(key)
        if hit is not None:
            return hit
        lib = folder / f"{fun.name()}-{key}.so"
        if not cached_file_exists(lib):
            _build(source, compiler, folder, lib, fun.name())
        loaded = _load(lib, fun)
        _loaded[key] = loaded
        return loaded


def compiled_library(fun: ca.Function, driver: str, *,
                     compile: bool | str = "auto") -> ctypes.CDLL | None:
    """``fun``'s generated C and a hand-written ``driver`` compiled as one library.

    The driver is C that calls ``fun`` by its name (e.g. a loop over the frames
    of a record); it is appended to CasADi's generated source, and the whole is
    built and cached exactly as :func:`compiled_function` does (same key, same
    private folder, same compiler invocation without a shell).

    Parameters
    ----------
    fun : casadi.Function
        A CasADi Function CasADi can generate C for.
    driver : str
        C source appended after the generated code; it sees ``casadi_real``,
        ``casadi_int`` and ``fun``'s C function.
    compile : bool or str
        ``True``, ``False`` or ``"auto"`` as for :func:`compiled_function`.

    Returns
    -------
    ctypes.CDLL or None
        The loaded library, or None for ``compile=False`` and for ``"auto"``
        without a compiler (with the same one-line note).

    Raises
    ------
    SimulationError
        As :func:`compiled_function`.
    """
    compile = check_compile(compile)
    if compile is False:
        return None
    compiler, where = _compiler_lookup()
    if compiler is None:
        compiled_function(fun, compile=compile)  # raises for True, notes once for "auto"
        return None
    folder = cache_dir()
    # Keyed by CasADi's serialisation of the Function, which determines its generated
    # C (the CasADi version is in the key): a fifth of the cost of generating the C,
    # which a fresh process finding its library in the cache then never does (200 ms
    # a closed-loop step).
    key = _key(fun.serialize() + "\n" + driver, compiler)
    with _lock:
        hit = _libraries.get(key)
        if hit is not None:
            return hit
        lib = folder / f"{fun.name()}-loop-{key}.so"
        if not cached_file_exists(lib):
            _build(_source(fun) + "\n" + driver, compiler, folder, lib,
                   f"{fun.name()} (whole-record loop)")
        try:
            loaded = ctypes.CDLL(str(lib))
        except OSError as exc:
            raise SimulationError(f"loading the compiled loop from {lib} failed ({exc}); "
                                  "delete the file (it is rebuilt on the next call)") from None
        _libraries[key] = loaded
        return loaded
