"""One physical rule: every contact force stays inside its friction cone (SPEC §6).

The plan's contact forces are evaluated on a check grid — 5 points per single-support phase and
every other collocation node of each dual phase (11 of 21; the margins vary smoothly within a
phase) — with the internal force chosen to maximise the worst margin. The plan fails with
:class:`FrictionError` at the first phase where the best worst margin drops below −1e-6·M·g,
naming the step or transition, the time of its worst sample, the missing margin (N) and the
friction coefficient the whole plan needs. Quintic blend phases (the comparison model) are
measured, not enforced: their forces are not realisable anyway.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from footplan.contact.forces import friction_ratio, required_friction_dual
from footplan.dynamics.moving_pivot import NODE_LOAD_RATIO
from footplan.dynamics.surface import surface_arrays
from footplan.errors import FrictionError
from footplan.motion.kinematics import _phase_kinematics, with_contacts
from footplan.motion.schedule import DualPhase, Phase, SinglePhase
from footplan.motion.stance_table import stance_table
from footplan.results.trajectory import Trajectory

if TYPE_CHECKING:
    from footplan.results.records import Plan

SINGLE_POINTS = 5


@dataclass(frozen=True)
class FrictionSummary:
    min_margin: float
    dual_min_margin: dict[int, float] = field(default_factory=dict)
    dual_max_internal: dict[int, float] = field(default_factory=dict)


def check_samples(plan: Plan) -> Trajectory:
    """The plan's contact forces on the check grid: 5 points per single-support phase (its
    ends included) and the odd collocation nodes of every dual phase (11 points, both ends),
    evaluated in a few array passes and returned in time order."""
    table = stance_table(plan.phases)
    chunks: list[tuple[np.ndarray, ...]] = []
    singles = [p for p in plan.phases if isinstance(p, SinglePhase)]
    duals = [p for p in plan.phases if isinstance(p, DualPhase)]
    rest: list[Phase] = [p for p in plan.phases if not isinstance(p, SinglePhase | DualPhase)]
    if table is not None and singles:
        u = np.linspace(0.0, 1.0, SINGLE_POINTS)
        start = np.array([p.start_time_s for p in singles])
        end = np.array([p.end_time_s for p in singles])
        t = (start[:, None] + (end - start)[:, None] * u).ravel()
        x, vx, ax, y, vy, ay = table.evaluate(t)
        steps = np.repeat([p.step for p in singles], SINGLE_POINTS)
        chunks.append(
            _on_surface(plan, t, x, vx, ax, y, vy, ay, steps, "single", np.full(t.size, np.nan))
        )
    else:
        rest = [*singles, *rest]
    if duals:
        sel = slice(None, None, 2)
        cols: list[list[np.ndarray]] = [[] for _ in range(7)]
        for ph in duals:
            tau, kin = ph.motion.node_kinematics(
                ph.lateral_start[0], ph.lateral_start[1], ph.foot_y_trailing, ph.foot_y_leading
            )
            for col, arr in zip(cols, (ph.start_time_s + tau, *kin), strict=True):
                col.append(arr[sel])
        t, x, vx, ax, y, vy, ay = (np.concatenate(c) for c in cols)
        steps = np.repeat([p.step for p in duals], cols[0][0].size)
        load = np.tile(NODE_LOAD_RATIO[sel], len(duals))
        chunks.append(_on_surface(plan, t, x, vx, ax, y, vy, ay, steps, "dual", load))
    for other in rest:  # paper-method stances and quintic blends
        count = SINGLE_POINTS if isinstance(other, SinglePhase) else 33
        t = np.linspace(other.start_time_s, other.end_time_s, count)
        pos, vel, acc = _phase_kinematics(plan, other, t)
        load = np.full(t.size, np.nan) if isinstance(other, SinglePhase) else other.load_ratio(t)
        chunks.append(
            (t, pos, vel, acc, np.full(t.size, other.step), np.full(t.size, other.kind), load)
        )
    merged = [np.concatenate([c[i] for c in chunks]) for i in range(7)]
    order = np.argsort(merged[0], kind="stable")
    t, pos, vel, acc, steps, kinds, load = (m[order] for m in merged)
    return with_contacts(
        plan,
        0.0,
        t,
        pos,
        vel,
        acc,
        steps.astype(np.int64),
        kinds,
        load,
        iterations=36,
        swing_feet=False,
    )


def _on_surface(
    plan: Plan,
    t: np.ndarray,
    x: np.ndarray,
    vx: np.ndarray,
    ax: np.ndarray,
    y: np.ndarray,
    vy: np.ndarray,
    ay: np.ndarray,
    steps: np.ndarray,
    kind: str,
    load: np.ndarray,
) -> tuple[np.ndarray, ...]:
    """(t, pos, vel, acc, step, phase, load) with z from the surface: ż = h'ẋ, z̈ = h'ẍ."""
    z, slope = surface_arrays(plan.surface, x)
    return (
        t,
        np.column_stack((x, y, z)),
        np.column_stack((vx, vy, slope * vx)),
        np.column_stack((ax, ay, slope * ax)),
        steps,
        np.full(t.size, kind),
        load,
    )


def check_friction(plan: Plan, traj: Trajectory | None = None) -> FrictionSummary:
    """Raise :class:`FrictionError` if a checked force leaves its cone; else summarise."""
    traj = check_samples(plan) if traj is None else traj
    sc = plan.scenario
    tol = -1e-6 * sc.mass * sc.gravity
    margin = traj.friction_margin_min
    summary = FrictionSummary(float(np.nanmin(margin)))
    enforced = (traj.phase != "blend") & (margin < tol)
    if enforced.any():
        bad = np.flatnonzero(enforced)
        needs = _required(plan, traj, bad)
        first = traj.stance_step[bad[0]], traj.phase[bad[0]]
        same = [
            j for j in range(bad.size) if (traj.stance_step[bad[j]], traj.phase[bad[j]]) == first
        ]
        worst = same[int(np.argmin(margin[bad[same]]))]
        raise _friction_error(plan, traj, int(bad[worst]), needs[worst], max(needs))
    two = traj.phase != "single"
    steps, which = np.unique(traj.stance_step[two], return_inverse=True)
    lowest = np.full(steps.size, np.nan)
    largest = np.zeros(steps.size)
    with np.errstate(invalid="ignore"):  # NaN propagates quietly, as np.max does
        np.fmin.at(lowest, which, margin[two])  # fmin: NaN only where all are NaN, as nanmin
        np.maximum.at(largest, which, np.abs(traj.internal_force[two]))
    summary.dual_min_margin.update(zip(steps.tolist(), lowest.tolist(), strict=True))
    summary.dual_max_internal.update(zip(steps.tolist(), largest.tolist(), strict=True))
    return summary


def _required(plan: Plan, traj: Trajectory, rows: np.ndarray) -> list[float]:
    """The friction coefficient each sample in ``rows`` needs (both feet, in dual support)."""
    sc = plan.scenario
    normals = np.array([sc.normal_of(j) for j in range(len(plan.steps))])
    feet = np.array([st.foot_position_world for st in plan.steps])
    left = np.array([st.side == "left" for st in plan.steps])
    k = traj.stance_step[rows]
    single = traj.phase[rows] == "single"
    need = np.empty(rows.size)
    f_own = np.where(left[k][:, None], traj.force_left[rows], traj.force_right[rows])
    for j in np.flatnonzero(single):
        need[j] = friction_ratio(f_own[j][None, :], normals[k[j]])[0]
    two = np.flatnonzero(~single)
    if two.size:
        kk = k[two]
        net = traj.force_left[rows[two]] + traj.force_right[rows[two]]
        need[two] = required_friction_dual(
            net, traj.load_ratio[rows[two]], feet[kk], feet[kk + 1], normals[kk], normals[kk + 1]
        )
    return [float(v) for v in need]


def _friction_error(
    plan: Plan, traj: Trajectory, i: int, need: float, need_all: float
) -> FrictionError:
    """The error for the worst sample ``i`` of the first phase that fails."""
    sc = plan.scenario
    t = float(traj.time_s[i])
    k = int(traj.stance_step[i])
    margin = float(traj.friction_margin_min[i])
    if traj.phase[i] == "single":
        where = f"step {k} (single support on the {plan.steps[k].side} foot)"
        weak = [k]
    else:
        where = f"transition {k} → {k + 1} (dual support, load ratio {traj.load_ratio[i]:.3f})"
        weak = [k, k + 1]
    mus = ", ".join(f"steps[{j}] μ = {sc.friction_of(j):.3f}" for j in weak)
    return FrictionError(
        f"{where} at t = {t:.4f} s: the contact force leaves its friction cone by "
        f"{-margin:.2f} N even with the best internal force ({mus}); it needs μ ≥ {need:.3f} "
        f"there, and the whole plan needs μ ≥ {need_all:.3f}",
        step=k,
        time_s=t,
        margin_n=margin,
        required_friction=need_all,
        remedy=(
            f"set friction (or steps[].friction where it fails) to at least "
            f"{need_all:.3f}, or soften the motion there (lower apex speeds, a flatter CoM "
            "surface, a longer dual-support phase)"
        ),
    )
