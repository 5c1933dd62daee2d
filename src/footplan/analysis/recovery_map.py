"""Push recovery over a grid of pushes (``docs/method.md`` §11): which pushes the plan absorbs
as planned, which need which adjustment, which are not recoverable.

A push at ``time_s`` changes the CoM velocity by (Δẋ, Δẏ) and leaves its position: the
measured state is the plan's (x, ẋ + Δẋ, y, ẏ + Δẏ) there. Every push of the grid is replanned
with :func:`footplan.replan` in this process, one after the other (the batch machinery of a
sweep is not used); each outcome records the adjustments, or the error's class and reason.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from footplan.errors import InfeasiblePlanError, NotRecoverableError, ReplanInputError
from footplan.planning.recovery import ADJUSTMENTS
from footplan.planning.replan import replan
from footplan.results.records import Plan
from footplan.results.replanning import Adjustment, ComState, outcome

NOT_RECOVERABLE = "not recoverable"


@dataclass(frozen=True, kw_only=True)
class PushOutcome:
    """One push (Δẋ, Δẏ) (m/s): ``outcome`` is ``"as planned"``, the adjustments used
    (``"timing"``, ``"step_x"``, ``"apex_velocity"``, ``"lateral spread"``, joined by ``+``),
    or ``"not recoverable"`` with ``reason`` (the error's reason, or its class for another
    check of the plan that failed) and ``capture_point`` (x, y) when it has one."""

    dvx: float
    dvy: float
    outcome: str
    reason: str | None
    adjustments: tuple[Adjustment, ...]
    capture_point: tuple[float, float] | None
    compute_time_s: float


@dataclass(frozen=True, kw_only=True)
class RecoveryMap:
    """The outcomes of a grid of pushes at ``time_s`` during the single support of ``step``,
    from the plan's CoM state ``state`` there: ``outcomes[i][j]`` is the push
    (``dvx[j]``, ``dvy[i]``)."""

    time_s: float
    step: int
    state: ComState
    dvx: tuple[float, ...]
    dvy: tuple[float, ...]
    adjust: tuple[str, ...]
    horizon: int | None
    contacts: bool
    outcomes: tuple[tuple[PushOutcome, ...], ...]

    def counts(self) -> dict[str, int]:
        """How many pushes had each outcome."""
        out: dict[str, int] = {}
        for row in self.outcomes:
            for o in row:
                out[o.outcome] = out.get(o.outcome, 0) + 1
        return out


def measured_state(plan: Plan, time_s: float) -> ComState:
    """The plan's CoM (x, ẋ, y, ẏ) at ``time_s``."""
    tr = plan.sample_times([time_s])
    return (
        float(tr.com_position[0, 0]),
        float(tr.com_velocity[0, 0]),
        float(tr.com_position[0, 1]),
        float(tr.com_velocity[0, 1]),
    )


def pushed_state(plan: Plan, time_s: float, dv: tuple[float, float]) -> ComState:
    """The plan's CoM at ``time_s`` with its velocity changed by ``dv`` = (Δẋ, Δẏ)."""
    x, vx, y, vy = measured_state(plan, time_s)
    return x, vx + dv[0], y, vy + dv[1]


def push_outcome(
    plan: Plan,
    time_s: float,
    dv: tuple[float, float],
    *,
    adjust: Sequence[str] = ADJUSTMENTS,
    horizon: int | None = None,
    contacts: bool = True,
) -> PushOutcome:
    """Replan one push and classify it (:class:`PushOutcome`)."""
    state = pushed_state(plan, time_s, dv)
    tic = time.perf_counter()
    try:
        result = replan(
            plan, time_s=time_s, com_state=state, horizon=horizon, adjust=adjust, contacts=contacts
        )
    except NotRecoverableError as err:
        return PushOutcome(
            dvx=dv[0],
            dvy=dv[1],
            outcome=NOT_RECOVERABLE,
            reason=err.reason,
            adjustments=(),
            capture_point=err.capture_point,
            compute_time_s=time.perf_counter() - tic,
        )
    except ReplanInputError as err:
        if err.field != "com_state":
            raise
        return PushOutcome(  # pushed to a stop or backwards: ẋ ≤ 0
            dvx=dv[0],
            dvy=dv[1],
            outcome=NOT_RECOVERABLE,
            reason="stopped",
            adjustments=(),
            capture_point=None,
            compute_time_s=time.perf_counter() - tic,
        )
    except InfeasiblePlanError as err:
        return PushOutcome(
            dvx=dv[0],
            dvy=dv[1],
            outcome=NOT_RECOVERABLE,
            reason=type(err).__name__,
            adjustments=(),
            capture_point=None,
            compute_time_s=time.perf_counter() - tic,
        )
    return PushOutcome(
        dvx=dv[0],
        dvy=dv[1],
        outcome=outcome(result.adjustments),
        reason=None,
        adjustments=result.adjustments,
        capture_point=None,
        compute_time_s=time.perf_counter() - tic,
    )


def grid(low: float, high: float, count: int) -> tuple[float, ...]:
    """``count`` values from ``low`` to ``high`` (one: their middle), rounded to 1e-12."""
    if count == 1:
        return (0.5 * (low + high),)
    return tuple(round(float(v), 12) for v in np.linspace(low, high, count))


def recovery_map(
    plan: Plan,
    *,
    time_s: float,
    dvx: Sequence[float],
    dvy: Sequence[float],
    adjust: Sequence[str] = ADJUSTMENTS,
    horizon: int | None = None,
    contacts: bool = True,
) -> RecoveryMap:
    """Every push (Δẋ, Δẏ) of the grid ``dvx`` × ``dvy`` (m/s) at ``time_s``, replanned in
    turn (the module docstring)."""
    state = measured_state(plan, time_s)
    outcomes = tuple(
        tuple(
            push_outcome(plan, time_s, (a, b), adjust=adjust, horizon=horizon, contacts=contacts)
            for a in dvx
        )
        for b in dvy
    )
    step = next(
        ph.step
        for ph in plan.phases
        if ph.kind == "single" and ph.start_time_s <= time_s <= ph.end_time_s
    )
    return RecoveryMap(
        time_s=time_s,
        step=step,
        state=state,
        dvx=tuple(float(v) for v in dvx),
        dvy=tuple(float(v) for v in dvy),
        adjust=tuple(adjust),
        horizon=horizon,
        contacts=contacts,
        outcomes=outcomes,
    )


def map_dict(m: RecoveryMap) -> dict[str, object]:
    """The map as JSON-ready data (``recovery_map.json``)."""

    def finite(v: float) -> float | None:
        return v if math.isfinite(v) else None

    return {
        "time_s": m.time_s,
        "step": m.step,
        "com_state": list(m.state),
        "dvx": list(m.dvx),
        "dvy": list(m.dvy),
        "adjust": list(m.adjust),
        "horizon": m.horizon,
        "contacts": m.contacts,
        "counts": m.counts(),
        "pushes": [
            {
                "dvx": o.dvx,
                "dvy": o.dvy,
                "outcome": o.outcome,
                "reason": o.reason,
                "adjustments": [
                    {
                        "kind": a.kind,
                        "step": a.step,
                        "from_value": a.from_value,
                        "to_value": a.to_value,
                        "unit": a.unit,
                    }
                    for a in o.adjustments
                ],
                "capture_point": None
                if o.capture_point is None
                else [finite(c) for c in o.capture_point],
                "compute_time_s": o.compute_time_s,
            }
            for row in m.outcomes
            for o in row
        ],
    }
