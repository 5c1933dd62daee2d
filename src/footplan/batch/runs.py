"""One run of a sweep: build its scenario, plan it, and keep what the results table records.

This is what a worker executes (:func:`run_task`, a chunk of runs at a time); it never raises
for a run — an infeasible plan, an invalid combination of values or an unexpected error
becomes a :class:`RunRecord` with its reason, so that a worker returns every run it was given.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from footplan.batch.expand import run_mapping
from footplan.batch.spec import SweepSpec
from footplan.errors import FootplanDeprecationWarning, FootplanError, InfeasiblePlanError
from footplan.results.records import Plan
from footplan.scenario.model import Scenario
from footplan.scenario.schema import scenario_from_dict

Planner = Callable[[Scenario], Plan]

# the failure kind of a run whose worker process died on both attempts
WORKER_CRASH = "WorkerCrash"


@dataclass(frozen=True, kw_only=True)
class RunRecord:
    """What a run leaves in the results table besides its parameter values.

    ``failure`` is the error's class name (``TransitionError``, ``SwingError`` …; ``ScenarioError``
    for values that make no valid scenario together; ``WorkerCrash`` when the worker died twice
    running it), empty when the plan is feasible; ``failure_step`` the step the error names.
    The plan's figures are ``None`` for an infeasible run: the least friction margin over all
    checked contacts (N), the least total vertical ground force as a fraction of M·g
    (``plan.diagnostics.min_load``), the largest forward CoM speed between apexes (m/s), the
    largest lateral CoM speed (m/s) and the time from the first to the last apex (s).
    ``compute_time_s`` is the time the worker took to build and plan this run's scenario.
    """

    run: int
    feasible: bool
    failure: str
    failure_step: int | None
    min_friction_margin: float | None
    min_load: float | None
    peak_velocity: float | None
    peak_com_speed_y: float | None
    duration_s: float | None
    compute_time_s: float
    message: str
    remedy: str


@dataclass(frozen=True, kw_only=True)
class SweepJob:
    """What every worker needs once: the sweep and the function that plans one scenario
    (``footplan.plan`` unless a test or a wrapper of one's own replaces it; it must be a
    module-level function, so that worker processes can import it)."""

    spec: SweepSpec
    planner: Planner

    @property
    def planner_name(self) -> str:
        return f"{self.planner.__module__}.{self.planner.__qualname__}"


def run_one(job: SweepJob, run: int) -> RunRecord:
    """Plan run ``run`` of the sweep and record the outcome (never raises an Exception)."""
    start = time.perf_counter()
    try:
        scenario = scenario_from_dict(run_mapping(job.spec, run), source=f"run {run}")
        plan = job.planner(scenario)
    except InfeasiblePlanError as err:
        return _failed(run, start, err, step=err.step, remedy=err.remedy)
    except FootplanError as err:
        return _failed(run, start, err, step=None, remedy=err.remedy)
    except Exception as err:  # an error of the planner itself: recorded, never lost
        return _failed(run, start, err, step=None, remedy=None)
    elapsed = time.perf_counter() - start
    return RunRecord(
        run=run,
        feasible=True,
        failure="",
        failure_step=None,
        min_friction_margin=plan.diagnostics.min_friction_margin,
        min_load=plan.diagnostics.min_load,
        peak_velocity=max(t.peak_velocity for t in plan.transitions),
        peak_com_speed_y=max(s.peak_com_speed_y for s in plan.steps),
        duration_s=plan.duration_s,
        compute_time_s=elapsed,
        message="",
        remedy="",
    )


def _failed(
    run: int, start: float, err: Exception, *, step: int | None, remedy: str | None
) -> RunRecord:
    message = err.message if isinstance(err, FootplanError) else str(err)
    return RunRecord(
        run=run,
        feasible=False,
        failure=type(err).__name__,
        failure_step=step,
        min_friction_margin=None,
        min_load=None,
        peak_velocity=None,
        peak_com_speed_y=None,
        duration_s=None,
        compute_time_s=time.perf_counter() - start,
        message=message,
        remedy=remedy or "",
    )


def crashed(run: int, message: str) -> RunRecord:
    """The record of a run whose worker died on its retry too."""
    return RunRecord(
        run=run,
        feasible=False,
        failure=WORKER_CRASH,
        failure_step=None,
        min_friction_margin=None,
        min_load=None,
        peak_velocity=None,
        peak_com_speed_y=None,
        duration_s=None,
        compute_time_s=0.0,
        message=message,
        remedy="run it alone (footplan plan) to see why the process dies",
    )


_warm: set[str] = set()  # the planners this process has run once (see run_task)


def run_task(job: SweepJob, runs: Sequence[int]) -> list[RunRecord]:
    """Every run of a chunk, in order.

    The first task a process runs for a planner plans its first run once more, beforehand,
    and discards it: loading the compiled kernels (~1 s, the ``fast`` extra) is then not
    charged to that run's ``compute_time_s``. A scenario's deprecation warnings are not
    repeated in workers (the sweep's checks showed them once).
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FootplanDeprecationWarning)
        if runs and job.planner_name not in _warm:
            run_one(job, runs[0])
            _warm.add(job.planner_name)
        return [run_one(job, run) for run in runs]
