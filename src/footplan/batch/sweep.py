"""A sweep from start to table: spec, results store and engine put together.

:func:`sweep` is ``footplan.sweep``; :func:`run_sweep` is the same with what the command line
reports besides the table (how many runs this session planned, how long it took, whether the
sweep is complete).
"""

from __future__ import annotations

import pickle
import time
from collections.abc import Callable, Mapping
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from footplan.batch.engine import as_engine
from footplan.batch.runs import Planner, SweepJob
from footplan.batch.spec import SweepSpec, load_sweep, spec_from_dict
from footplan.batch.store import ResultStore
from footplan.errors import SweepError


@dataclass(frozen=True, kw_only=True)
class SweepProgress:
    """Where a sweep stands: runs finished (``done_runs``, resumed ones included) of
    ``total_runs``; this session's ``session_runs`` of ``session_total`` in ``elapsed_s``;
    ``feasible_runs`` of this session's runs were feasible."""

    total_runs: int
    done_runs: int
    session_total: int
    session_runs: int
    feasible_runs: int
    elapsed_s: float

    @property
    def plans_per_s(self) -> float:
        return self.session_runs / self.elapsed_s if self.elapsed_s > 0 else 0.0


@dataclass(frozen=True, kw_only=True)
class SweepOutcome:
    """The ``table`` of every finished run and the session's last :class:`SweepProgress`;
    ``complete`` when every run of the sweep is in the table."""

    table: Any
    progress: SweepProgress
    engine: str

    @property
    def complete(self) -> bool:
        return self.progress.done_runs == self.progress.total_runs


def as_spec(spec: SweepSpec | str | Path | Mapping[str, Any]) -> SweepSpec:
    """A :class:`SweepSpec` from itself, a sweep file, or a parsed sweep mapping (whose
    ``base.file`` is then relative to the current directory)."""
    if isinstance(spec, SweepSpec):
        return spec
    if isinstance(spec, str | Path):
        return load_sweep(spec)
    return spec_from_dict(dict(spec), base_dir=Path.cwd(), source="sweep")


def run_sweep(
    spec: SweepSpec | str | Path | Mapping[str, Any],
    executor: Any = None,
    *,
    out: str | Path | None = None,
    resume: bool = False,
    limit: int | None = None,
    chunk_size: int | None = None,
    progress: Callable[[SweepProgress], None] | None = None,
    planner: Planner | None = None,
) -> SweepOutcome:
    """:func:`sweep`, returning the :class:`SweepOutcome`."""
    from footplan.planning.pipeline import plan

    sweep_spec = as_spec(spec)
    if limit is not None and limit < 1:
        raise SweepError(f"must be at least 1, not {limit}", location="--limit")
    if chunk_size is not None and chunk_size < 1:
        raise SweepError(f"must be at least 1, not {chunk_size}", location="--chunk-size")
    job = SweepJob(spec=sweep_spec, planner=planner or plan)
    try:
        pickle.dumps(job)
    except (pickle.PicklingError, AttributeError, TypeError) as err:
        raise SweepError(
            f"the planner {job.planner_name} cannot be sent to worker processes ({err})",
            location="planner",
            remedy="define it as a function at the top level of an importable module",
        ) from None
    engine = as_engine(executor)
    start = time.perf_counter()
    with (
        engine.connect() as runner,
        ResultStore(None if out is None else Path(out), job, resume=resume) as store,
    ):
        todo = store.pending()
        if limit is not None:
            todo = todo[:limit]
        state = {"session": 0, "feasible": 0}

        def report() -> SweepProgress:
            return SweepProgress(
                total_runs=sweep_spec.run_count,
                done_runs=int(store.done.sum()),
                session_total=len(todo),
                session_runs=state["session"],
                feasible_runs=state["feasible"],
                elapsed_s=time.perf_counter() - start,
            )

        if progress is not None:
            progress(report())
        try:
            with closing(runner.execute(job, todo.tolist(), chunk_size=chunk_size)) as results:
                for records in results:
                    store.add(records)
                    state["session"] += len(records)
                    state["feasible"] += sum(r.feasible for r in records)
                    if progress is not None:
                        progress(report())
        finally:
            table = store.finish()
        return SweepOutcome(table=table, progress=report(), engine=engine.describe())


def sweep(
    spec: SweepSpec | str | Path | Mapping[str, Any],
    executor: Any = None,
    *,
    out: str | Path | None = None,
    resume: bool = False,
    limit: int | None = None,
    chunk_size: int | None = None,
    progress: Callable[[SweepProgress], None] | None = None,
    planner: Planner | None = None,
) -> Any:
    """Plan every run of a sweep and return its results as a ``pyarrow.Table`` (one row per
    run, sorted by run number; ``.to_pandas()`` gives a DataFrame).

    ``spec``: a sweep file (``SWEEP.toml``), a parsed sweep mapping or a
    :class:`~footplan.batch.spec.SweepSpec`. ``executor``: ``None`` or ``"local"`` (worker
    processes on every processor), a number of local worker processes, a Dask scheduler
    address ``"tcp://HOST:PORT"``, a ``distributed.Client``, or an engine
    (:mod:`footplan.batch.engine`). ``out``: a results directory, written as runs finish
    (:mod:`footplan.batch.store`); ``resume`` continues the sweep already in it. ``limit``:
    plan at most this many runs now (resume later). ``chunk_size``: runs per task (default
    :func:`footplan.batch.tasks.chunk_size_for`). ``progress`` is called after every task.
    ``planner`` plans one scenario (default ``footplan.plan``; a module-level function).

    Raises :class:`~footplan.errors.SweepError` for a bad sweep, directory or scheduler and
    :class:`~footplan.errors.MissingDependencyError` without the ``batch`` extra; infeasible
    runs are rows, not errors.
    """
    return run_sweep(
        spec,
        executor,
        out=out,
        resume=resume,
        limit=limit,
        chunk_size=chunk_size,
        progress=progress,
        planner=planner,
    ).table
