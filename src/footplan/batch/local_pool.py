"""The local engine: a pool of worker processes on this machine.

Each worker is a fresh Python process (the ``spawn`` start method: nothing of the parent's
state, threads or locks is inherited) that receives the :class:`~footplan.batch.runs.SweepJob`
once and then tasks over its own pipe, two ahead (the next waits in the pipe, so a worker never
idles while the parent, busy or not scheduled, hands it another). The parent waits on every
pipe and every process at once, so it knows which worker died and which task it was running —
a worker runs its tasks in order, so the oldest unanswered one: that task follows the retry
rule of :mod:`footplan.batch.tasks`, the one waiting behind it goes back to the queue as it
was, and a new worker takes the dead one's place.

Workers ignore Ctrl-C (the parent decides what to keep) and exit when their pipe closes, so
none outlives the sweep, not even when the parent is killed. They start with one thread per
numerical library (``OMP_NUM_THREADS`` … = 1, unless set): the workers are the parallelism.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
from collections import deque
from collections.abc import Generator, Iterator, Sequence
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess
from typing import Any

from footplan.batch.runs import RunRecord, SweepJob, run_task
from footplan.batch.tasks import Task, after_crash, make_tasks
from footplan.errors import SweepError

STOP_TIMEOUT_S = 5.0
READY = "ready"
MAX_START_FAILURES = 3  # workers in a row that die before they are ready: the pool gives up
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
IN_FLIGHT = 2  # tasks sent to a worker ahead: the next waits in its pipe, no idle hand-over


def default_workers() -> int:
    """The processors this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _worker_main(conn: Connection, job: SweepJob) -> None:
    """A worker: plan the tasks it receives until its pipe closes or it receives ``None``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    conn.send(READY)
    while True:
        try:
            runs = conn.recv()
        except (EOFError, OSError):
            return
        if runs is None:
            return
        conn.send(run_task(job, runs))


@dataclass(kw_only=True)
class _Worker:
    process: BaseProcess
    conn: Connection
    ready: bool = False
    tasks: deque[Task] = field(default_factory=deque)  # sent, not answered: the first runs


def _describe_exit(code: int | None) -> str:
    if code is None:
        return "the worker stopped answering"
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        return f"the worker process was killed by {name}"
    return f"the worker process exited with code {code}"


@dataclass(frozen=True, kw_only=True)
class ProcessPool:
    """Run a sweep on ``workers`` local processes (default: every processor this process may
    use)."""

    workers: int = field(default_factory=default_workers)

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise ValueError(f"a process pool needs at least 1 worker, not {self.workers}")

    def describe(self) -> str:
        return f"{self.workers} local worker process{'es' if self.workers > 1 else ''}"

    def connect(self) -> AbstractContextManager[ProcessPool]:
        """Nothing to connect to: workers start with :meth:`execute`."""
        return nullcontext(self)

    def execute(
        self, job: SweepJob, runs: Sequence[int], *, chunk_size: int | None = None
    ) -> Generator[list[RunRecord], None, None]:
        """Plan ``runs``; yield the records of each task as it finishes (in any order)."""
        queue = deque(make_tasks(runs, workers=self.workers, chunk_size=chunk_size))
        ctx = multiprocessing.get_context("spawn")
        pool: list[_Worker] = []
        start_failures = 0
        try:
            while queue or any(w.tasks for w in pool):
                while queue and len(pool) < self.workers:
                    pool.append(_start(ctx, job))
                for w in pool:
                    while w.ready and len(w.tasks) < IN_FLIGHT and queue:
                        w.tasks.append(queue.popleft())
                        with contextlib.suppress(OSError):  # if it died, its sentinel tells
                            w.conn.send(w.tasks[-1].runs)
                signalled = set(wait([w.conn for w in pool] + [w.process.sentinel for w in pool]))
                dead = []
                for w in pool:
                    message = _answer(w) if w.conn in signalled else None
                    if message == READY:
                        w.ready = True
                        start_failures = 0
                    elif message is not None:
                        w.tasks.popleft()
                        yield message
                    elif w.conn in signalled or w.process.sentinel in signalled:
                        dead.append(w)
                for w in dead:
                    w.process.join(STOP_TIMEOUT_S)
                    pool.remove(w)
                    w.conn.close()
                    how = _describe_exit(w.process.exitcode)
                    if not w.ready:
                        start_failures += 1
                        if start_failures >= MAX_START_FAILURES:
                            raise SweepError(
                                f"{start_failures} worker processes in a row died while "
                                f"starting ({how}); their error is printed above",
                                location="the local process pool",
                                remedy="run sweeps from the command line or from a script "
                                "file (a worker re-imports the script; code typed into "
                                "`python -` cannot be), with a planner defined at module level",
                            )
                    elif w.tasks:
                        # it runs its tasks in order: the first was running, the others wait
                        outcome = after_crash(w.tasks.popleft(), how)
                        queue.extendleft(reversed([*outcome.retry, *w.tasks]))
                        if outcome.records:
                            yield list(outcome.records)
        finally:
            _stop(pool)


def _start(ctx: Any, job: SweepJob) -> _Worker:
    parent, child = ctx.Pipe()
    process = ctx.Process(target=_worker_main, args=(child, job), daemon=True)
    with single_threaded_libraries():
        process.start()
    child.close()
    return _Worker(process=process, conn=parent)


@contextlib.contextmanager
def single_threaded_libraries() -> Iterator[None]:
    """Start a worker with one thread per numerical library (OpenBLAS, MKL, OpenMP) unless the
    user chose otherwise: the workers are the parallelism, and n workers × n library threads
    on n cores only contend (Dask's nanny does the same)."""
    saved = {name: os.environ.get(name) for name in THREAD_VARIABLES}
    for name in THREAD_VARIABLES:
        os.environ.setdefault(name, "1")
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _answer(w: _Worker) -> Any:
    """The worker's message (:data:`READY` or a task's records), ``None`` if it died."""
    try:
        return w.conn.recv()
    except (EOFError, OSError):
        return None


def _stop(pool: list[_Worker]) -> None:
    """Ask every worker to exit, then end those that do not (by their own process handle)."""
    for w in pool:
        with contextlib.suppress(OSError):
            w.conn.send(None)
    for w in pool:
        w.process.join(STOP_TIMEOUT_S if not w.tasks else 0.1)
        if w.process.is_alive():
            w.process.terminate()
            w.process.join(STOP_TIMEOUT_S)
        if w.process.is_alive():
            w.process.kill()
            w.process.join()
        w.conn.close()
