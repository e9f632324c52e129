"""Command line interface: ``suspension-ocp <command> ...``.

A thin layer over the library: argument parsing and printing. Every command
is a library call a notebook could make too. What the command line promises:

* **One line, exit 2, for every bad input.** Argument errors (a malformed or
  non-finite number, a value out of range, a name that is not a choice,
  conflicting options) are reported by argparse on one line; every error of the
  package (:class:`~suspension_ocp.exceptions.SuspensionOCPError`) and of the
  operating system (``OSError``) is caught at the command's boundary and printed
  on one line. Anything else is a bug and raises with its traceback.
* **Outputs checked before any work** (:mod:`suspension_ocp.outputs`): a parent
  that is a file, a folder that is not writable, a figure format matplotlib does
  not know, ``--save`` without ``.npz``, a result folder that another program
  wrote. Missing parent folders are created by every writer.
* **Nothing ignored or replaced silently.** An option that does not apply
  (``--seed`` with the bump, ``--noise-seed`` without noise, ``--vehicle``
  with ``--design``) or two that conflict (``--road`` with
  ``--road-file``) is an error; an option given is honoured (``--road-dt`` with
  the bump or a file).
* **Result folders are atomic** (``reproduce``, ``tune --out``, ``export --out``,
  ``frequency --out``, ``faults --out``):
  written into a hidden sibling and renamed into place when complete; an existing
  folder written by the same command is replaced as a whole, anything else is
  refused (:func:`~suspension_ocp.outputs.atomic_directory`).
* **Runs that cannot fit are refused before they start**, with the estimate
  (``--duration 1e7``).

Warnings of the libraries underneath are printed after a successful command,
one line each, and dropped when the command fails (its error line says why).

Exit status: 0 success, 1 a check failed (``margins`` below its bounds), 2 bad
input, 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Sequence
from typing import Any

from ..exceptions import SuspensionOCPError
from . import (
    cmd_export,
    cmd_faults,
    cmd_frequency,
    cmd_margins,
    cmd_params,
    cmd_simulate,
    cmd_study,
    cmd_tune,
)
from .common import Formatter, Parser, one_line

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    """The ``suspension-ocp`` parser: one module per command (``cmd_*.py``).

    Returns
    -------
    argparse.ArgumentParser
    """
    from ..studies.designs import design_names

    parser = Parser(
        prog="suspension-ocp",
        description="Optimal-control design toolkit for active vehicle suspensions.",
        formatter_class=Formatter,
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                parser_class=Parser)
    names = design_names()
    cmd_simulate.register(sub, names)
    cmd_params.register(sub)
    cmd_margins.register(sub, names)
    cmd_frequency.register(sub, names)
    cmd_tune.register(sub)
    cmd_study.register(sub)
    cmd_export.register(sub, names)
    cmd_faults.register(sub, names)
    for action in sub.choices.values():
        action.formatter_class = Formatter
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``suspension-ocp`` console script.

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status: 0 on success, 1 when a check failed (``margins`` below its
        bounds), 2 when an input was rejected (one line on standard error),
        130 when interrupted.
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or an argument error, already printed (2)
        return int(exc.code or 0) if not isinstance(exc.code, str) else 2
    prefix = f"suspension-ocp {args.command}"
    with _blas_threads(BLAS_THREADS):
        return _run(args, prefix)


BLAS_THREADS = 1
"""BLAS/OpenMP threads a command may use. The commands' linear algebra is on small
matrices (8 x 8 Riccati and Kalman solves, LMIs of a few hundred entries), where a
thread pool costs more than it gains, and ``reproduce --jobs N`` runs N processes:
one thread each keeps them from oversubscribing the cores."""


def _blas_threads(n: int) -> Any:
    """``threadpoolctl.threadpool_limits(n)`` over numpy's and scipy's BLAS and OpenMP."""
    import numpy  # noqa: F401  (load the BLAS libraries that the limit applies to)
    import scipy.linalg  # noqa: F401  (scipy ships its own OpenBLAS)
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=n)


def _run(args: argparse.Namespace, prefix: str) -> int:
    """Run the parsed command: its exit status; a rejected input prints one line."""
    # Library warnings (scipy's, numpy's) are held back: a failed command prints its
    # one error line only; a successful one prints each warning on one line.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        try:
            code = int(args.func(args) or 0)
        except (SuspensionOCPError, OSError) as exc:
            print(f"{prefix}: error: {one_line(exc)}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print(f"{prefix}: interrupted", file=sys.stderr)
            return 130
    for w in caught:
        print(f"{prefix}: warning: {one_line(w.message)}", file=sys.stderr)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
