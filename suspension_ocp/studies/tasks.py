"""A study's runs queued first, then run together on one executor.

A study is many independent pieces (Monte Carlo chunks, single records, the
optimal bounds, the stationary predictions). Run phase by phase, a process pool
idles at the end of every phase and the parent's own work runs alone; queued
first and run together, the pool stays full until the last piece. A
:class:`TaskQueue` holds the pieces (module-level functions and plain data, so
they cross process boundaries); :meth:`TaskQueue.run` runs them all, in the
order they were added, here or on any ``concurrent.futures.Executor``, and each
:class:`Pending` then holds its value::

    queue = TaskQueue()
    a = queue.add("record A", simulate_one, "lqr", 0)
    b = queue.add("record B", simulate_one, "fpl", 0)
    queue.run(executor=pool, progress=bar)
    a.result(), b.result()

Add the long pieces first: a pool takes them in that order, so the short ones
fill the end.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import Executor, as_completed
from typing import Any

from ..exceptions import SimulationError
from ..progress import Progress

__all__ = ["TaskQueue", "Pending", "results"]


class Pending:
    """The value of one queued task, available once its queue has run.

    Parameters
    ----------
    label : str
        What the task does.

    Notes
    -----
    Made by :meth:`TaskQueue.add`, not directly.
    """

    def __init__(self, label: str) -> None:
        self.label = label
        self._done = False
        self._value: Any = None

    def result(self) -> Any:
        """The task's return value.

        Raises
        ------
        SimulationError
            If the queue has not run yet.
        """
        if not self._done:
            raise SimulationError(f"task {self.label!r} has not run: call TaskQueue.run() "
                                  "before reading its result")
        return self._value

    def _set(self, value: Any) -> None:
        self._value, self._done = value, True


class TaskQueue:
    """Tasks added now and run together by :meth:`run`."""

    def __init__(self) -> None:
        self._tasks: list[tuple[Pending, Callable[..., Any], tuple[Any, ...]]] = []
        self._ran = False

    def __len__(self) -> int:
        return len(self._tasks)

    def add(self, label: str, fn: Callable[..., Any], *args: Any) -> Pending:
        """Queue ``fn(*args)``.

        Parameters
        ----------
        label : str
            What the task does, shown by the progress bar when it finishes.
        fn : callable
            A module-level function (a worker process must import it).
        *args
            Its arguments: plain data (they are pickled for a process pool).

        Returns
        -------
        Pending
        """
        if self._ran:
            raise SimulationError("this TaskQueue has run; add tasks to a new one")
        pending = Pending(label)
        self._tasks.append((pending, fn, args))
        return pending

    def run(self, *, executor: Executor | None = None, progress: Progress | None = None
            ) -> None:
        """Run every task: here in order, or all submitted at once to ``executor``.

        Parameters
        ----------
        executor : concurrent.futures.Executor, optional
            Default: run here, one after the other.
        progress : Progress, optional
            Advanced once per finished task, with its label.
        """
        if self._ran:
            raise SimulationError("this TaskQueue has already run")
        self._ran = True
        if executor is None:
            for pending, fn, args in self._tasks:
                pending._set(fn(*args))
                if progress is not None:
                    progress.advance(pending.label)
            return
        futures = {executor.submit(fn, *args): pending for pending, fn, args in self._tasks}
        try:
            for fut in as_completed(futures):
                futures[fut]._set(fut.result())
                if progress is not None:
                    progress.advance(futures[fut].label)
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise


def results(pending: Sequence[Pending]) -> list[Any]:
    """The values of ``pending`` lists, concatenated (each task's value a list).

    Parameters
    ----------
    pending : sequence of Pending
        Tasks that each returned a list.

    Returns
    -------
    list
    """
    return [item for p in pending for item in p.result()]
