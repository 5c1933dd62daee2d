"""The Dask engine: a sweep's tasks on an existing Dask distributed cluster.

Give the scheduler's address (``tcp://HOST:PORT``) or a connected ``distributed.Client``. The
engine connects (or says within ``connect_timeout_s`` that it cannot), waits for a worker,
checks that every worker runs this footplan version (a sweep must not mix two), gives the
cluster the :class:`~footplan.batch.runs.SweepJob` once (as a task's result, which workers
fetch once each and the scheduler recomputes if the workers holding it die) and then submits
chunks of runs, keeping two per worker thread in flight. One thread per worker process is the
efficient layout: planning holds Python's global interpreter lock.

When a worker dies, the scheduler first re-runs its tasks elsewhere, up to its own limit
(``distributed.scheduler.allowed-failures``, default 3); a task that still fails follows the
retry rule of :mod:`footplan.batch.tasks`, its runs retried one at a time with nothing else in
flight: a worker's death fails every task it held, so only a run that dies alone is recorded
as a ``WorkerCrash``. If the scheduler itself goes away, the sweep stops
with a :class:`~footplan.errors.SweepError`: the runs finished so far are kept.

``dask[distributed]`` is the ``batch`` extra; it is imported only when this engine runs.
"""

from __future__ import annotations

import asyncio
import importlib.metadata
import socket
from collections import deque
from collections.abc import Generator, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from footplan._version import __version__
from footplan.batch.runs import RunRecord, SweepJob, run_task
from footplan.batch.tasks import Task, after_crash, make_tasks
from footplan.errors import SweepError
from footplan.extras import require

IN_FLIGHT_PER_THREAD = 2


@dataclass(frozen=True, kw_only=True)
class DaskCluster:
    """Run a sweep on the Dask cluster whose scheduler is at ``address``, or through
    ``client`` (which stays open: its owner closes it)."""

    address: str | None = None
    client: Any = None
    connect_timeout_s: float = 5.0
    workers_timeout_s: float = 4.0

    def __post_init__(self) -> None:
        if (self.address is None) == (self.client is None):
            raise ValueError("give a scheduler address or a distributed.Client, not both")

    def describe(self) -> str:
        where = self.address if self.address is not None else self.client.scheduler.address
        return f"the Dask cluster at {where}"

    @contextmanager
    def connect(self) -> Iterator[DaskSession]:
        """Connect (unless given a client), wait for a worker and check the workers' footplan
        version; the session closes the connection it opened."""
        distributed = require("distributed", extra="batch", feature="a sweep on a Dask cluster")
        client = self.client if self.client is not None else self._connect(distributed)
        try:
            slots = self._check_workers(client)
            yield DaskSession(client=client, slots=slots, where=self.describe())
        finally:
            if self.client is None:
                client.close()

    def _connect(self, distributed: Any) -> Any:
        where = f"--scheduler {self.address}"
        _probe(str(self.address), timeout_s=self.connect_timeout_s, where=where)
        try:
            return distributed.Client(
                self.address, timeout=f"{self.connect_timeout_s}s", set_as_default=False
            )
        except Exception as err:  # it answered the probe a moment ago
            raise SweepError(
                f"cannot connect to the Dask scheduler ({type(err).__name__}: {err})",
                location=where,
                remedy="check that the scheduler is running, then run the command again",
            ) from None

    def _check_workers(self, client: Any) -> int:
        """The number of worker threads, once every worker is known to run this footplan."""
        where = self.describe()
        try:
            client.wait_for_workers(1, timeout=self.workers_timeout_s)
        except TimeoutError:
            raise SweepError(
                f"the scheduler has no worker (waited {self.workers_timeout_s:g} s)",
                location=where,
                remedy="start workers: `dask worker SCHEDULER_ADDRESS`",
            ) from None
        try:
            versions: dict[str, str] = client.run(importlib.metadata.version, "footplan")
        except Exception as err:
            raise SweepError(
                f"a worker cannot load footplan ({type(err).__name__}: {err})",
                location=where,
                remedy=f"pip install 'footplan[batch]=={__version__}' on every worker",
            ) from None
        other = {w: v for w, v in versions.items() if v != __version__}
        if other:
            worker, version = next(iter(other.items()))
            raise SweepError(
                f"{len(other)} worker(s) run footplan {version} (e.g. {worker}), this process "
                f"{__version__}: one sweep must not mix two versions",
                location=where,
                remedy=f"install footplan {__version__} on every worker",
            )
        return max(1, int(sum(client.nthreads().values())))


@dataclass(frozen=True, kw_only=True)
class DaskSession:
    """A connected cluster with ``slots`` worker threads (see :meth:`DaskCluster.connect`)."""

    client: Any
    slots: int
    where: str

    def execute(
        self, job: SweepJob, runs: Sequence[int], *, chunk_size: int | None = None
    ) -> Generator[list[RunRecord], None, None]:
        """Plan ``runs`` on the cluster; yield each task's records when it finishes."""
        distributed = require("distributed", extra="batch", feature="a sweep on a Dask cluster")
        client = self.client
        queue = deque(make_tasks(runs, workers=self.slots, chunk_size=chunk_size))
        if not queue:
            return
        retries: deque[Task] = deque()
        pending: dict[Any, Task] = {}
        # a task, not scattered data: if the workers holding it die, the scheduler computes it
        # again instead of cancelling every task that needs it
        job_future = client.submit(_job, job, pure=False)

        def submit() -> list[Any]:
            """More tasks; a retry only alone (a worker's death fails every task it held, so a
            run that dies on its retry with nothing else running is the culprit)."""
            futures = []
            while (retries and not pending) or (
                queue and not retries and len(pending) < IN_FLIGHT_PER_THREAD * self.slots
            ):
                task = retries.popleft() if retries else queue.popleft()
                future = client.submit(run_task, job_future, task.runs, pure=False)
                pending[future] = task
                futures.append(future)
            return futures

        try:
            finished = distributed.as_completed(submit(), loop=client.loop, raise_errors=False)
            for future in finished:
                task = pending.pop(future)
                records, reason = _result(future)
                if records is not None:
                    yield records
                else:
                    if client.status != "running":
                        raise SweepError(
                            "lost the connection to the Dask scheduler",
                            location=self.where,
                            remedy="the finished runs are saved: restart the scheduler and "
                            "run the same command with --resume",
                        )
                    outcome = after_crash(task, reason)
                    retries.extend(outcome.retry)
                    if outcome.records:
                        yield list(outcome.records)
                future.release()
                for new in submit():
                    finished.add(new)
        finally:
            if client.status == "running":
                client.cancel([*pending, job_future])


def _probe(address: str, *, timeout_s: float, where: str) -> None:
    """Reach the scheduler before a client does: a refused or unroutable ``tcp://`` address is
    reported at once, and anything that does not answer like a Dask scheduler (a proxy, another
    server) as such — a client would retry until its timeout, or fail on garbage."""
    remedy = (
        "check the host and port, or start a cluster: `dask scheduler` and `dask worker "
        "tcp://HOST:PORT` (pip install 'footplan[batch]' on every machine)"
    )
    if address.startswith("tcp://"):
        host, _, port = address.removeprefix("tcp://").rpartition(":")
        if not host or not port.isdigit():
            raise SweepError(
                "not a Dask scheduler address",
                location=where,
                remedy="give tcp://HOST:PORT, e.g. tcp://127.0.0.1:8786",
            )
        try:
            socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
        except OSError as err:
            raise SweepError(
                f"cannot reach a Dask scheduler: {err.strerror or err}",
                location=where,
                remedy=remedy,
            ) from None
    comm = require("distributed.comm", extra="batch", feature="a sweep on a Dask cluster")

    async def handshake() -> None:
        connection = await comm.connect(address, timeout=f"{timeout_s}s")
        await connection.close()

    with ThreadPoolExecutor(1) as thread:  # its own event loop, whatever the caller runs
        future = thread.submit(asyncio.run, asyncio.wait_for(handshake(), timeout_s + 1.0))
        try:
            future.result()
        except ValueError as err:
            raise SweepError(
                f"not a Dask scheduler address: {err}",
                location=where,
                remedy="give tcp://HOST:PORT, e.g. tcp://127.0.0.1:8786",
            ) from None
        except (OSError, TimeoutError) as err:
            raise SweepError(
                f"cannot reach a Dask scheduler within {timeout_s:g} s ({err})",
                location=where,
                remedy=remedy,
            ) from None
        except Exception as err:
            raise SweepError(
                f"something answers there, but not a Dask scheduler ({type(err).__name__})",
                location=where,
                remedy=remedy,
            ) from None


def _job(job: SweepJob) -> SweepJob:
    """The job, as the result of a task (see :meth:`DaskCluster.execute`)."""
    return job


def _result(future: Any) -> tuple[list[RunRecord] | None, str]:
    """A finished task's records, or ``None`` and why there are none: its worker died (the
    scheduler's ``KilledWorker``), or the result was lost with a worker before it could be
    fetched."""
    try:
        records: list[RunRecord] = future.result()
    except Exception as err:
        return None, f"{type(err).__name__}: {err}"
    return records, ""
