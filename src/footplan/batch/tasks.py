"""Tasks: the chunks of runs an engine hands to its workers, and what happens when a worker dies.

A task is a chunk of consecutive run numbers, never a single plan unless the sweep is small:
the default chunk keeps every worker busy with about four tasks (so that a slow chunk does not
leave the others idle at the end) and holds at most 64 runs (under a second of planning).

The retry rule, the same for every engine: a task whose worker dies (or whose result is lost)
is retried once, run by run — each of its runs becomes a task of its own, so that the run that
kills a worker is isolated from the others; a run that fails again on its retry is recorded as a
``WorkerCrash`` with the message. No run is lost, and none is planned more than twice.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from footplan.batch.runs import RunRecord, crashed

MAX_CHUNK = 64
TASKS_PER_WORKER = 4


@dataclass(frozen=True, kw_only=True)
class Task:
    """Runs given to one worker at once; ``attempt`` is 0, or 1 for a retry."""

    runs: tuple[int, ...]
    attempt: int = 0


def chunk_size_for(runs: int, workers: int) -> int:
    """The default number of runs per task (see the module docstring)."""
    return max(1, min(MAX_CHUNK, math.ceil(runs / (max(1, workers) * TASKS_PER_WORKER))))


def make_tasks(runs: Sequence[int], *, workers: int, chunk_size: int | None) -> list[Task]:
    """``runs`` in chunks of ``chunk_size`` (default :func:`chunk_size_for`), in order."""
    size = chunk_size or chunk_size_for(len(runs), workers)
    return [Task(runs=tuple(runs[i : i + size])) for i in range(0, len(runs), size)]


@dataclass(frozen=True, kw_only=True)
class AfterCrash:
    """What becomes of a task whose worker died: ``retry`` tasks, or final ``records``."""

    retry: tuple[Task, ...]
    records: tuple[RunRecord, ...]


def after_crash(task: Task, reason: str) -> AfterCrash:
    """The retry rule (see the module docstring); ``reason`` says how the worker died."""
    if task.attempt == 0:
        return AfterCrash(retry=tuple(Task(runs=(r,), attempt=1) for r in task.runs), records=())
    message = f"the worker died running this run, on its retry too: {reason}"
    return AfterCrash(retry=(), records=tuple(crashed(r, message) for r in task.runs))
