"""The one resumable executor: a batch of tasks, each keyed by the content hash of what it
computes, run where a backend says (this process, forked processes, Dask:
:func:`flexarm_mj.processes.backend`), every result committed to the folder's store the
moment it finishes. Tasks whose key the store holds are not run again; a task lost with a
dying worker is not recorded, so the next resume runs it. Studies, claims studies and
``reproduce`` all run their batches through :func:`execute`.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Task", "Outcome", "execute", "failure"]


@dataclass(frozen=True)
class Task:
    """One unit of a batch: its store key, the run id its row is filed under, and what the
    task function is given (picklable, for worker processes)."""

    key: str
    run_id: str
    payload: object


@dataclass(frozen=True)
class Outcome:
    """How a batch went: tasks in it, already finished before it started, run now, and
    lost with their workers (not recorded); rows with an exception and rows not stable."""

    total: int
    skipped: int
    ran: int
    lost: int
    errors: int
    diverged: int


def execute(store, tasks: list[Task], fn, backend, *, desc: str, unit: str = "run", progress: bool = True,
            log=None) -> Outcome:
    """Run ``fn(task.payload)`` for every task whose key ``store`` does not hold, on
    ``backend``, committing each result as it finishes: a row (dict), or (row, history
    bytes or None). A progress bar counts the batch (unless ``progress`` is False or the
    package is quiet), with the errors and divergences so far; ``log`` is told how many
    were lost with their workers."""
    from flexarm_mj.progress import counter

    done = store.keys()
    todo = [t for t in tasks if t.key not in done]
    bar = counter(desc, unit=unit, total=len(tasks), initial=len(tasks) - len(todo), disable=not progress)
    counts = {"errors": 0, "diverged": 0}

    def record(task: Task, result) -> None:
        row, history = result if isinstance(result, tuple) else (result, None)
        store.add(task.key, row, history=history, run_id=task.run_id)
        if row.get("exception"):
            counts["errors"] += 1
        elif not row.get("stable", True):
            counts["diverged"] += 1
        bar.set_postfix(**counts)
        bar.update()

    try:
        lost = backend.run(fn, todo, record)
    finally:
        bar.close()
    if lost and log:
        log(f"{lost} {unit}s were lost with failed workers and not recorded; a resume runs them")
    return Outcome(len(tasks), len(tasks) - len(todo), len(todo) - lost, lost, counts["errors"], counts["diverged"])


def failure(exc: BaseException) -> dict:
    """The fields a task's row records when it raised (call inside the ``except``): the
    exception in one line and a short traceback. The store files such a row as "error"."""
    import traceback

    return {"exception": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc(limit=3)}
