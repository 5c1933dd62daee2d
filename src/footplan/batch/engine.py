"""Execution engines: what runs a sweep's tasks, and how ``executor=…`` chooses one.

An engine first gets ready (``connect``: a cluster is reached and its workers checked before
the results directory is touched), then turns run numbers into
:class:`~footplan.batch.runs.RunRecord`\\ s: ``execute`` yields the records of each task as
soon as it finishes, in any order, and keeps the retry rule of :mod:`footplan.batch.tasks`.
Three engines:

* :class:`~footplan.batch.local_pool.ProcessPool` — worker processes on this machine (default);
* :class:`~footplan.batch.dask_engine.DaskCluster` — an existing Dask distributed cluster,
  by its scheduler's address (or a ``distributed.Client`` already connected);
* :class:`InProcess` — the calling process itself, one task after the other (no parallelism:
  for small sweeps, debugging and measuring the cost of chunking).
"""

from __future__ import annotations

from collections.abc import Generator, Sequence
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass
from typing import Any, Protocol

from footplan.batch.runs import RunRecord, SweepJob, run_task
from footplan.batch.tasks import make_tasks


class Runner(Protocol):
    """What plans runs once connected."""

    def execute(
        self, job: SweepJob, runs: Sequence[int], *, chunk_size: int | None = None
    ) -> Generator[list[RunRecord], None, None]:
        """Plan ``runs``; yield each task's records when it finishes."""
        ...


class Engine(Protocol):
    """Anything that can plan a sweep's runs (see the module docstring)."""

    def describe(self) -> str:
        """Where the runs go, in words ("2 local worker processes")."""
        ...

    def connect(self) -> AbstractContextManager[Runner]:
        """Get ready (connect to a cluster, check its workers) before anything is written."""
        ...


@dataclass(frozen=True)
class InProcess:
    """Plan every task in the calling process, in order."""

    def describe(self) -> str:
        return "this process"

    def connect(self) -> AbstractContextManager[InProcess]:
        return nullcontext(self)

    def execute(
        self, job: SweepJob, runs: Sequence[int], *, chunk_size: int | None = None
    ) -> Generator[list[RunRecord], None, None]:
        for task in make_tasks(runs, workers=1, chunk_size=chunk_size):
            yield run_task(job, task.runs)


def as_engine(executor: Any) -> Engine:
    """The engine ``executor`` names: ``None`` or ``"local"`` a :class:`ProcessPool` on every
    processor; an ``int`` n a pool of n processes; ``"tcp://HOST:PORT"`` (any Dask address) a
    :class:`DaskCluster`; a ``distributed.Client`` that client's cluster; an engine itself."""
    from footplan.batch.dask_engine import DaskCluster
    from footplan.batch.local_pool import ProcessPool

    if executor is None or executor == "local":
        return ProcessPool()
    if isinstance(executor, bool):
        raise TypeError(
            "executor must be None, 'local', a number of workers, an address or an engine"
        )
    if isinstance(executor, int):
        return ProcessPool(workers=executor)
    if isinstance(executor, str):
        return DaskCluster(address=executor)
    if hasattr(executor, "connect") and hasattr(executor, "describe"):
        engine: Engine = executor
        return engine
    if type(executor).__name__ == "Client" and hasattr(executor, "submit"):
        return DaskCluster(client=executor)
    raise TypeError(
        f"executor must be None, 'local', a number of workers, an address or an engine, "
        f"not {type(executor).__name__}"
    )
