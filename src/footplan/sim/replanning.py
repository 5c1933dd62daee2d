"""Replanning in the loop after a push (``docs/simulation.md`` §2.5, ``docs/method.md`` §11).

After a push the controller measures the CoM state c = (x, ẋ, y, ẏ) from the simulator (the
sensed whole-body CoM, with the sensor noise of a seeded run) and asks
:func:`footplan.replan` for a plan from that state; on success it tracks the new plan from
that control tick on (:meth:`~footplan.sim.controller.Controller.replace_reference`).

When: at the first control tick at least ``replan_delay_s`` after the push's impulse step
(the default, 0 s, is the tick right after it: the velocity change has happened and is
measurable) at which the plan being tracked is in the single support of a step that is not
the walk's last — the replanner starts from one foot's phase curve, so a push in a dual
phase is replanned when the next single support begins. The simulated clock stands still
while the replanner runs: its compute time is measured and recorded, not simulated as a
latency.

A state no allowed adjustment saves (:class:`~footplan.errors.NotRecoverableError`), or any
other reason the replanner gives (a state it does not take, a recovery whose contacts fail
the plan's checks), is recorded with its message; the controller keeps the old plan and the
run reports honestly whether the body falls.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

from footplan.errors import FootplanError, NotRecoverableError
from footplan.motion.schedule import SinglePhase

if TYPE_CHECKING:
    from footplan.results.records import Plan


@dataclass(frozen=True, kw_only=True)
class ReplanSummary:
    """The new plan in brief: its end (s), its steps (index from the stance step on), how the
    push was absorbed (``"as planned"`` or the adjustment kinds, joined by ``+``) and each
    adjustment as text (``"step_x of step 4: 2.4000 → 2.5312 m"``)."""

    duration_s: float
    first_step: int
    steps: int
    outcome: str
    adjustments: tuple[str, ...]


@dataclass(frozen=True, kw_only=True)
class ReplanRecord:
    """What the replanning after a push did (``simulation.json``'s ``replan``).

    ``enabled`` whether the run replans after a push; ``attempted`` whether it called the
    replanner (a push in the walk's last single support is never replanned); ``replanned``
    whether the controller switched to a new plan; ``recoverable`` ``False`` when the
    replanner raised :class:`~footplan.errors.NotRecoverableError`, ``None`` when it was
    not asked or failed otherwise; ``time_s`` the measuring tick; ``step`` the stance step
    then; ``com_state`` the measured (x, ẋ, y, ẏ) (m, m/s); ``compute_time_s`` the
    replanner's wall time; ``reason`` the replanner's message when it gave no plan;
    ``summary`` the new plan's.
    """

    enabled: bool
    attempted: bool = False
    replanned: bool = False
    recoverable: bool | None = None
    time_s: float | None = None
    step: int | None = None
    com_state: tuple[float, float, float, float] | None = None
    compute_time_s: float | None = None
    reason: str = ""
    summary: ReplanSummary | None = None


@dataclass(frozen=True, kw_only=True)
class ReplanOutcome:
    """A replanner call: the new plan (``None``: keep the old one) and its record."""

    plan: Plan | None
    record: ReplanRecord


def single_support_step(plan: Plan, time_s: float) -> int | None:
    """The step whose single support holds ``time_s``, ``None`` in a dual phase."""
    for ph in plan.phases:
        if isinstance(ph, SinglePhase) and ph.start_time_s <= time_s <= ph.end_time_s:
            return ph.step
    return None


def too_late(time_s: float, step: int) -> ReplanRecord:
    """The record of a push measured in the walk's last single support (``step``): there is
    no later foothold to move, so the replanner is not asked."""
    return ReplanRecord(
        enabled=True,
        time_s=time_s,
        step=step,
        reason=f"t = {time_s:.4f} s is in the single support of the walk's last step {step}: "
        "there is no later foothold to replan",
    )


def summary(plan: Plan) -> ReplanSummary:
    """The brief of a replanned ``plan``."""
    from footplan.results.replanning import outcome

    assert plan.replanned_from is not None
    k = plan.replanned_from.step
    return ReplanSummary(
        duration_s=plan.duration_s,
        first_step=k,
        steps=sum(1 for s in plan.steps if s.index >= k),
        outcome=outcome(plan.adjustments),
        adjustments=tuple(str(a) for a in plan.adjustments),
    )


def replan_from_measurement(
    plan: Plan,
    *,
    time_s: float,
    step: int,
    com_state: tuple[float, float, float, float],
) -> ReplanOutcome:
    """Replan ``plan`` from the measured ``com_state`` at ``time_s`` (in the single support of
    ``step``); every error of the replanner becomes the record's ``reason``."""
    from footplan.planning.replan import replan

    tic = time.perf_counter()
    try:
        new = replan(plan, time_s=time_s, com_state=com_state)
    except FootplanError as err:
        return ReplanOutcome(
            plan=None,
            record=ReplanRecord(
                enabled=True,
                attempted=True,
                recoverable=False if isinstance(err, NotRecoverableError) else None,
                time_s=time_s,
                step=step,
                com_state=com_state,
                compute_time_s=time.perf_counter() - tic,
                reason=str(err),
            ),
        )
    return ReplanOutcome(
        plan=new,
        record=ReplanRecord(
            enabled=True,
            attempted=True,
            replanned=True,
            recoverable=True,
            time_s=time_s,
            step=step,
            com_state=com_state,
            compute_time_s=time.perf_counter() - tic,
            summary=summary(new),
        ),
    )
