"""One progress reporter for long loops (Pareto fronts, batches, the paper study).

A :class:`Progress` writes to standard error (or a given stream). On a terminal
a counted loop is one bar redrawn in place::

    pareto [############............] 3/6 tire load <= 4932 N: accel 0.7562 m/s^2

and on anything else (a CI log, a file, a pipe) the same text is written once
per step, one line each, so logs stay readable. Notes (:meth:`Progress.note`)
are always whole lines. ``enabled=False`` makes every call a no-op, which is
how the library's ``progress=False`` options are implemented.

This module imports nothing of the package but :mod:`~suspension_ocp.exceptions`.
"""

from __future__ import annotations

import shutil
import sys
from typing import TextIO

from .exceptions import SuspensionOCPError

__all__ = ["Progress"]


class Progress:
    """Progress of a loop of ``total`` steps (or of unknown length), on a text stream.

    Parameters
    ----------
    label : str
        First word of every line, e.g. ``"pareto"``.
    total : int or None
        Number of steps (``>= 0``); ``None`` when unknown (no bar, no count).
    enabled : bool
        If False nothing is ever written.
    stream : text stream, optional
        Where to write; default ``sys.stderr``, looked up at each write (so a
        redirected or captured stderr is honoured).
    width : int
        Number of characters of the bar (``>= 1``).

    Examples
    --------
    >>> bar = Progress("batch", total=3, enabled=False)
    >>> for case in ("a", "b", "c"):
    ...     bar.advance(f"case {case}")
    >>> bar.done
    3
    """

    def __init__(
        self,
        label: str,
        total: int | None = None,
        *,
        enabled: bool = True,
        stream: TextIO | None = None,
        width: int = 24,
    ) -> None:
        if not isinstance(label, str):
            raise SuspensionOCPError(f"label must be a str; got {label!r}")
        if total is not None and (isinstance(total, bool) or not isinstance(total, int)
                                  or total < 0):
            raise SuspensionOCPError(
                f"total must be an integer >= 0 (number of steps) or None (unknown); "
                f"got {total!r}"
            )
        if isinstance(width, bool) or not isinstance(width, int) or width < 1:
            raise SuspensionOCPError(f"width must be an integer >= 1 (characters); got {width!r}")
        self.label = label
        self.total = total
        self.enabled = bool(enabled)
        self.width = width
        self._stream = stream
        self._done = 0
        self._open_line = False  # a bar is drawn in place and not yet ended by a newline

    @property
    def done(self) -> int:
        """Number of steps counted so far."""
        return self._done

    def advance(self, text: str = "", *, steps: int = 1) -> None:
        """Count ``steps`` more finished steps and show ``text`` next to the count.

        Parameters
        ----------
        text : str
            What the last step did, e.g. its result.
        steps : int
            Number of steps finished (``>= 1``).
        """
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise SuspensionOCPError(f"steps must be an integer >= 1; got {steps!r}")
        if self.total is not None and self._done + steps > self.total:
            raise SuspensionOCPError(
                f"{self.label}: {self._done + steps} steps counted but total is {self.total}; "
                "pass the right total when creating the Progress"
            )
        self._done += steps
        if not self.enabled:
            return
        line = f"{self.label} {self._count()}{' ' + text if text else ''}"
        stream = self._out()
        if _is_tty(stream):
            cols = max(shutil.get_terminal_size((110, 24)).columns - 1, 20)
            finished = self.total is not None and self._done == self.total
            stream.write(f"\r{line[:cols]:<{cols}}" + ("\n" if finished else ""))
            self._open_line = not finished
        else:
            stream.write(line + "\n")
        stream.flush()

    def note(self, text: str) -> None:
        """Write ``text`` as a line of its own (after ending a bar drawn in place).

        Parameters
        ----------
        text : str
            The message, e.g. what the program starts doing now.
        """
        if not self.enabled:
            return
        stream = self._out()
        self._end_line(stream)
        stream.write(f"{self.label}: {text}\n")
        stream.flush()

    def close(self) -> None:
        """End a bar left open on a terminal (a loop that stopped before ``total``)."""
        if self.enabled:
            self._end_line(self._out())

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _count(self) -> str:
        if self.total is None:
            return f"{self._done}"
        filled = round(self.width * self._done / self.total) if self.total else self.width
        bar = "#" * filled + "." * (self.width - filled)
        return f"[{bar}] {self._done}/{self.total}"

    def _out(self) -> TextIO:
        return sys.stderr if self._stream is None else self._stream

    def _end_line(self, stream: TextIO) -> None:
        if self._open_line:
            stream.write("\n")
            stream.flush()
            self._open_line = False


def _is_tty(stream: TextIO) -> bool:
    isatty = getattr(stream, "isatty", None)
    try:
        return bool(isatty()) if callable(isatty) else False
    except ValueError:  # a closed stream
        return False
