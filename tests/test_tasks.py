"""The study's task queue (studies/tasks.py): values, order, errors, executors."""

from __future__ import annotations

import io
import math
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import pytest

from suspension_ocp.exceptions import SimulationError
from suspension_ocp.progress import Progress
from suspension_ocp.studies.tasks import TaskQueue, results

_CALLS: list[int] = []


def _square_list(k: int) -> list[int]:
    _CALLS.append(k)
    return [k * k, -k]


def _fails(k: int) -> None:
    raise ValueError(f"task {k} failed")


def _queue(n: int) -> tuple[TaskQueue, list]:
    q = TaskQueue()
    return q, [q.add(f"task {k}", _square_list, k) for k in range(n)]


def test_here_the_tasks_run_in_the_order_they_were_added():
    _CALLS.clear()
    q, pending = _queue(5)
    assert _CALLS == [] and len(q) == 5  # nothing runs before run()
    q.run()
    assert _CALLS == [0, 1, 2, 3, 4]
    assert [p.result() for p in pending] == [[k * k, -k] for k in range(5)]
    assert results(pending) == [v for k in range(5) for v in (k * k, -k)]


@pytest.mark.parametrize("executor", [ThreadPoolExecutor, ProcessPoolExecutor])
def test_on_an_executor_every_value_lands_on_its_own_task(executor):
    q, pending = _queue(12)
    with executor(max_workers=2) as pool:
        q.run(executor=pool)
    assert [p.result() for p in pending] == [[k * k, -k] for k in range(12)]


def test_progress_counts_every_task_with_its_label():
    q, _ = _queue(3)
    out = io.StringIO()
    bar = Progress("study", len(q), stream=out)
    q.run(progress=bar)
    assert bar.done == 3
    assert [line.split()[-1] for line in out.getvalue().splitlines()] == ["0", "1", "2"]


def test_a_result_before_the_run_and_a_second_run_are_refused():
    q, pending = _queue(2)
    with pytest.raises(SimulationError, match="has not run"):
        pending[0].result()
    q.run()
    with pytest.raises(SimulationError, match="already run"):
        q.run()
    with pytest.raises(SimulationError, match="has run"):
        q.add("late", _square_list, 1)


@pytest.mark.parametrize("pool", [None, ThreadPoolExecutor])
def test_a_failing_task_raises_its_own_error(pool):
    q = TaskQueue()
    q.add("fine", _square_list, 2)
    q.add("broken", _fails, 7)
    if pool is None:
        with pytest.raises(ValueError, match="task 7 failed"):
            q.run()
    else:
        with pool(max_workers=2) as ex, pytest.raises(ValueError, match="task 7 failed"):
            q.run(executor=ex)


def test_results_concatenates_in_task_order_not_completion_order():
    # the thread pool finishes the short task first; results keeps the added order
    import time

    def slow(k: float) -> list[float]:
        time.sleep(k)
        return [k]

    q = TaskQueue()
    pending = [q.add("slow", slow, 0.2), q.add("fast", slow, 0.0)]
    with ThreadPoolExecutor(max_workers=2) as ex:
        q.run(executor=ex)
    assert results(pending) == [0.2, 0.0]
    assert math.isclose(sum(results(pending)), 0.2)
