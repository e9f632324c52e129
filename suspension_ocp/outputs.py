"""Output paths checked before any work, and result folders written atomically.

Two promises of the command line and of the study writers live here:

* **Checked before work.** :func:`check_output_file` and :func:`check_output_dir`
  look at an output path before a run starts (minutes may pass before it is
  written) and raise :class:`~suspension_ocp.exceptions.OutputError` naming it:
  a parent that is a file, a folder that cannot be written, a file name that is
  an existing folder, a suffix that does not match the format. Missing parent
  folders are not an error: every writer of the package creates them (as
  ``--out`` always did), so ``--save a/b/run.npz`` works whether or not
  ``--plot a/b/fig.png`` is also given.
* **Atomic folders.** :func:`atomic_directory` writes a result folder into a
  hidden temporary sibling (``.<name>.partial-<pid>-<random>``) and renames it
  into place only when everything has been written, so an interrupted run
  never leaves half-written files under the final name and the previous
  results stay intact until the swap.

What happens to an existing folder (``on_existing``): it is replaced as a
whole, never merged (files of the previous run that the new run does not write
disappear with it), and only if it is empty or was written by the same command
(its marker file :data:`MARKER` says which) and holds no folder another command
wrote (``tune``'s default ``results/tuning`` inside ``reproduce``'s ``results``).
Anything else, say a home directory passed as ``--out`` by mistake, is refused
before any work. The old
folder is renamed aside (``.<name>.previous-<pid>-<random>``), the new one
renamed in, then the old one removed; between the two renames (two system
calls) the final name is briefly absent, never half written. A run killed with
SIGKILL leaves its partial sibling behind; the next run into the same folder
removes partial siblings whose process is gone.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from .exceptions import OutputError
from .version import __version__

__all__ = [
    "MARKER",
    "check_output_file",
    "check_output_dir",
    "atomic_directory",
    "read_marker",
]

MARKER = ".suspension-ocp.json"
"""Marker file of a folder written by :func:`atomic_directory`: which command wrote it."""

_PARTIAL = re.compile(r"^\.(?P<name>.+)\.(partial|previous)-(?P<pid>\d+)-[A-Za-z0-9_]+$")


def _as_path(name: str, path: Any) -> Path:
    if isinstance(path, bool) or not isinstance(path, (str, os.PathLike)):
        raise OutputError(f"{name} must be a path (str or os.PathLike); got "
                          f"{type(path).__name__} {path!r}")
    text = os.fspath(path)
    if isinstance(text, bytes) or not text or "\x00" in text:
        raise OutputError(f"{name} must be a non-empty path without NUL bytes; got {path!r}")
    return Path(text)


def _nearest_existing(path: Path) -> Path:
    """The path itself or its nearest existing ancestor (the current folder at worst)."""
    probe = path.absolute()
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    return probe


def _check_creatable(name: str, path: Path) -> None:
    """The missing folders above ``path`` can be created, and ``path`` can be written."""
    parent = path.absolute().parent
    anchor = _nearest_existing(parent)
    if not anchor.is_dir():
        raise OutputError(
            f"{name} {str(path)!r} cannot be written: {str(anchor)!r} is a file, not a folder; "
            "choose a path inside a folder"
        )
    if not os.access(anchor, os.W_OK | os.X_OK):
        raise OutputError(
            f"{name} {str(path)!r} cannot be written: folder {str(anchor)!r} is not writable; "
            "choose a writable location"
        )


def check_output_file(
    name: str, path: Any, *, suffixes: Sequence[str] | None = None
) -> Path:
    """Check that a file can be written at ``path`` before the work that produces it.

    Parameters
    ----------
    name : str
        How the message names the path, e.g. ``"--plot"`` or ``"path"``.
    path : str or os.PathLike
        The file to be written (overwritten if it exists). Missing parent
        folders are allowed: the writers create them.
    suffixes : sequence of str, optional
        Accepted suffixes, lower case with the dot (``(".png", ".pdf")``); the
        file's suffix must be one of them (compared case-insensitively).

    Returns
    -------
    Path
        ``path`` as a :class:`~pathlib.Path`.

    Raises
    ------
    OutputError
        If ``path`` is not a path, is an existing folder or a non-writable file,
        has a parent that is a file or lies in a folder that is not writable,
        or has a suffix outside ``suffixes``.
    """
    p = _as_path(name, path)
    if os.fspath(path).endswith(("/", os.sep)):
        raise OutputError(f"{name} {os.fspath(path)!r} ends with a separator, so it names a "
                          "folder; give a file name")
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise OutputError(
            f"{name} must end in {' or '.join(suffixes)}; got {str(p)!r}; "
            f"name the file e.g. {p.stem or 'out'}{suffixes[0]}"
        )
    if p.is_dir():
        raise OutputError(f"{name} {str(p)!r} is a folder; give a file name inside it")
    if p.exists() and not os.access(p, os.W_OK):
        raise OutputError(f"{name} {str(p)!r} exists and is not writable")
    _check_creatable(name, p)
    return p


def read_marker(directory: Path) -> dict[str, Any] | None:
    """The marker of a folder written by :func:`atomic_directory`, or None.

    Parameters
    ----------
    directory : Path
        The folder.

    Returns
    -------
    dict or None
        ``{"written_by": command, "package": ..., "version": ...}``; None when
        the folder has no readable marker.
    """
    try:
        data = json.loads((directory / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def check_output_dir(name: str, path: Any, *, command: str) -> Path:
    """Check that ``command`` may (re)place the folder ``path`` before its work starts.

    Parameters
    ----------
    name : str
        How the message names the path, e.g. ``"--out"``.
    path : str or os.PathLike
        The result folder: missing (created), empty, or written before by the
        same ``command`` (replaced as a whole, see the module docstring).
    command : str
        Who writes it, e.g. ``"suspension-ocp reproduce"``; recorded in the
        folder's :data:`MARKER`.

    Returns
    -------
    Path

    Raises
    ------
    OutputError
        If ``path`` is a file, lies under a file or a non-writable folder, or is
        a non-empty folder that ``command`` did not write.
    """
    p = _as_path(name, path)
    if p.exists() and not p.is_dir():
        raise OutputError(f"{name} {str(p)!r} is a file, not a folder; choose a folder")
    _check_creatable(name, p)
    if p.is_dir():
        try:
            entries = [e for e in os.listdir(p) if e != MARKER]
        except OSError as exc:
            raise OutputError(f"{name} {str(p)!r} cannot be listed: {exc.strerror}") from None
        marker = read_marker(p)
        if entries and (marker is None or marker.get("written_by") != command):
            who = f"by {marker.get('written_by')!r}" if marker else "by another program"
            raise OutputError(
                f"{name} {str(p)!r} holds {len(entries)} entr{'y' if len(entries) == 1 else 'ies'}"
                f" written {who}, not by {command!r} (no {MARKER} of it); the folder would be "
                "replaced as a whole: choose a new or empty folder, or remove it first"
            )
        for entry in entries:
            inner = read_marker(p / entry) if (p / entry).is_dir() else None
            if inner is not None and inner.get("written_by") != command:
                raise OutputError(
                    f"{name} {str(p)!r} holds {entry}/, written by "
                    f"{inner.get('written_by')!r}; replacing the folder would delete it: "
                    f"move {entry}/ out first, or choose another folder"
                )
    return p


def _process_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _remove_stale_siblings(final: Path) -> None:
    """Clean up after runs into ``final`` whose process is gone.

    A partial sibling is removed. A previous sibling (the old folder renamed
    aside at a swap that was interrupted between its two renames) is renamed
    back to ``final`` if ``final`` is missing, else removed.
    """
    parent = final.parent
    try:
        names = sorted(os.listdir(parent))
    except OSError:
        return
    for entry in names:
        m = _PARTIAL.match(entry)
        if not m or m.group("name") != final.name or _process_alive(int(m.group("pid"))):
            continue
        stale = parent / entry
        kept = stale / final.name
        if "previous" in entry and kept.is_dir() and not final.exists():
            os.rename(kept, final)
        shutil.rmtree(stale, ignore_errors=True)


def _swap(tmp: Path, final: Path) -> None:
    """Rename ``tmp`` to ``final``; an existing ``final`` is moved aside first, then removed."""
    if not final.exists():
        os.rename(tmp, final)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{final.name}.previous-{os.getpid()}-",
                                dir=final.parent))
    os.rename(final, old / final.name)
    try:
        os.rename(tmp, final)
    except BaseException:
        os.rename(old / final.name, final)  # put the previous results back
        shutil.rmtree(old, ignore_errors=True)
        raise
    shutil.rmtree(old, ignore_errors=True)


@contextlib.contextmanager
def atomic_directory(path: Any, *, command: str, name: str = "out_dir") -> Iterator[Path]:
    """Write a result folder into a temporary sibling; rename it into place at the end.

    ``with atomic_directory("results", command="suspension-ocp reproduce") as tmp:``
    write every file under ``tmp``; when the block ends normally the folder is
    renamed to ``results`` (an existing one is replaced as a whole, see the
    module docstring). When it raises, or is interrupted (``KeyboardInterrupt``),
    the temporary folder is removed and ``results`` is left exactly as it was.

    Parameters
    ----------
    path : str or os.PathLike
        The final folder.
    command : str
        Who writes it; stored in the folder's :data:`MARKER` and required of
        an existing folder to be replaced.
    name : str
        How error messages name ``path`` (``"--out"`` for the CLI).

    Yields
    ------
    Path
        The temporary folder to write into.

    Raises
    ------
    OutputError
        As :func:`check_output_dir`, before anything is written.
    """
    final = check_output_dir(name, path, command=command).absolute()
    final.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_siblings(final)
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.partial-{os.getpid()}-",
                                dir=final.parent))
    try:
        yield tmp
        marker = {"written_by": command, "package": "suspension_ocp", "version": __version__}
        (tmp / MARKER).write_text(json.dumps(marker, indent=1) + "\n", encoding="utf-8")
        # mkdtemp makes the folder private (0700); give it the usual permissions.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)
        # Checked again at the swap: the folder may have changed during the run.
        check_output_dir(name, final, command=command)
        _swap(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
