"""Swing-foot trajectories: the lowest swing that clears the terrain (``docs/method.md`` §8).

The foot of step j−2 lifts off when its contact ends (the end of its last dual phase, or the
instant switch) and lands on foothold j when that contact begins, along the path of
:mod:`footplan.motion.swing_path` (minimum-jerk horizontally, z₀ + (z₁ − z₀) σ(τ) + H·β(τ)
vertically). H is the smallest lift for which the foot clears the terrain by ``clearance``
wherever it is more than ``contact_radius`` (horizontally) from both footholds — computed from
the terrain on a fine grid of the path that includes every terrain feature's x-edges
(:attr:`footplan.terrain.Terrain.x_edges`) and the contact-zone boundaries exactly, not assumed
— and at least ``clearance`` itself. A swing that would need a foot speed above ``max_speed``
is an error giving the step, the speed and the time it lacks.

The walk starts at apex 0 with the foot of step 1 already in the air: its swing is taken to have
left the previous foothold of a periodic gait, (2x₀ − x₁, y₁, z₀), as long before its
touch-down as the next swing lasts (so at t = 0 it is mid-swing). After the last step the free
foot swings to beside the last foothold, landing at the end of the plan.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplan.errors import SwingError, beyond_schema, round_up
from footplan.motion.swing_path import LIFT_FRACTION, Point, Swing, lift_bump, minimum_jerk
from footplan.results.records import StepResult
from footplan.scenario.model import Side, SwingSettings
from footplan.terrain import Terrain

FloatArray = NDArray[np.float64]
CHECK_POINTS = 121  # plus the contact-zone boundaries and terrain edges, added exactly
_BASE_TAU = np.linspace(0.0, 1.0, CHECK_POINTS)
_U_TABLE = np.linspace(0.0, 1.0, 2049)
_MJ_TABLE = minimum_jerk(_U_TABLE)[0]


@dataclass(frozen=True)
class SwingSpec:
    """One swing to plan: from foothold ``from_step`` (``None``: before the walk) to
    ``to_step`` (``None``: beside the last foothold) between lift-off ``t0`` and touch-down
    ``t1`` (absolute, s); ``step`` is the step an error names."""

    from_step: int | None
    to_step: int | None
    step: int
    side: Side
    t0: float
    t1: float
    start: Point
    end: Point

    @property
    def what(self) -> str:
        """How an error names the swing."""
        if self.to_step is None:
            return f"step {self.step}: the closing swing of the {self.side} foot"
        if self.to_step != self.step:  # a replan's swing towards a foothold beyond its steps
            return f"step {self.step}: the {self.side} foot's swing towards the next foothold"
        return f"step {self.step}: the {self.side} foot"


def plan_swings(
    steps: Sequence[StepResult], terrain: Terrain | None, settings: SwingSettings
) -> tuple[Swing, ...]:
    """All swings of a plan: onto every step j ≥ 1, and the closing one after the last step.

    Foothold j is in contact over [contact_start_time_s, contact_end_time_s] of ``steps[j]``.
    The swings are planned together, in arrays (swings × check points).
    """
    n = len(steps)
    feet = [s.foot_position_world for s in steps]
    start_t = [s.contact_start_time_s for s in steps]
    end_t = [s.contact_end_time_s for s in steps]
    specs: list[SwingSpec] = []
    for j in range(1, n):
        if j == 1:
            typical = (start_t[2] - end_t[0]) if n > 2 else start_t[1]
            start = (2 * feet[0][0] - feet[1][0], feet[1][1], feet[0][2])
            t0 = start_t[1] - max(typical, start_t[1])
            specs.append(SwingSpec(None, 1, 1, steps[1].side, t0, start_t[1], start, feet[1]))
        else:
            specs.append(
                SwingSpec(
                    j - 2, j, j, steps[j].side, end_t[j - 2], start_t[j], feet[j - 2], feet[j]
                )
            )
    end_time = steps[-1].apex_time_s
    if n >= 2 and end_t[n - 2] < end_time:
        last = feet[n - 1]
        y = feet[n - 2][1]
        z = float(terrain.height(last[0], y)) if terrain is not None else last[2]
        specs.append(
            SwingSpec(
                n - 2,
                None,
                n - 1,
                steps[n - 2].side,
                end_t[n - 2],
                end_time,
                feet[n - 2],
                (last[0], y, z),
            )
        )
    return plan_batch(specs, terrain, settings)


def plan_batch(
    specs: Sequence[SwingSpec], terrain: Terrain | None, settings: SwingSettings
) -> tuple[Swing, ...]:
    """Plan swings together, in arrays of swings × check points."""
    for sp in specs:
        if sp.t1 - sp.t0 <= 0.0:
            raise SwingError(
                f"{sp.what} has no time to swing (lift-off at {sp.t0:.4f} s, "
                f"touch-down at {sp.t1:.4f} s)",
                step=sp.step,
                shortfall_s=sp.t0 - sp.t1,
                remedy="shorten the dual-support phases or lengthen the steps around it",
            )
    if not specs:
        return ()
    p0 = np.array([sp.start for sp in specs], dtype=float)
    p1 = np.array([sp.end for sp in specs], dtype=float)
    duration = np.array([sp.t1 - sp.t0 for sp in specs])
    tau = _batch_grid(p0, p1, terrain, settings.contact_radius)  # (swings, points)
    span = 1.0 - 2.0 * LIFT_FRACTION
    sh, dsh, _ = minimum_jerk((tau - LIFT_FRACTION) / span)
    sv, dsv, _ = minimum_jerk(tau)
    bump, dbump, _ = lift_bump(tau)
    delta = p1 - p0
    x = p0[:, 0:1] + delta[:, 0:1] * sh
    y = p0[:, 1:2] + delta[:, 1:2] * sh
    z = p0[:, 2:3] + delta[:, 2:3] * sv
    vx = delta[:, 0:1] * dsh / (span * duration[:, None])
    vy = delta[:, 1:2] * dsh / (span * duration[:, None])
    vz = delta[:, 2:3] * dsv / duration[:, None]
    radius = settings.contact_radius
    free = (np.hypot(x - p0[:, 0:1], y - p0[:, 1:2]) > radius) & (
        np.hypot(x - p1[:, 0:1], y - p1[:, 1:2]) > radius
    )
    if terrain is not None:
        ground = terrain.height(x.ravel(), y.ravel()).reshape(x.shape)
    else:
        ground = p0[:, 2:3] + delta[:, 2:3] * sh
    need = np.where(free, (ground + settings.clearance - z) / np.where(free, bump, 1.0), -np.inf)
    worst = np.argmax(need, axis=1)
    rows = np.arange(len(specs))
    lift = np.maximum(need[rows, worst], settings.clearance)
    raised = need[rows, worst] > settings.clearance
    vz_total = vz + lift[:, None] * dbump / duration[:, None]
    speed = np.sqrt(vx * vx + vy * vy + vz_total * vz_total)
    peak = speed.max(axis=1)
    gap = np.where(free, z + lift[:, None] * bump - ground, np.inf)
    clearance = np.where(free.any(axis=1), gap.min(axis=1), np.nan)
    for i, sp in enumerate(specs):
        if peak[i] > settings.max_speed:
            worst_x = float(x[i, worst[i]]) if raised[i] else float("nan")
            raise _too_fast(
                sp,
                settings,
                lift=float(lift[i]),
                worst_x=worst_x,
                peak=float(peak[i]),
                needed=float(peak.max()),
            )
    return tuple(
        Swing(
            from_step=sp.from_step,
            to_step=sp.to_step,
            side=sp.side,
            lift_off_time_s=sp.t0,
            touch_down_time_s=sp.t1,
            start_position_world=sp.start,
            end_position_world=sp.end,
            lift_height=float(lift[i]),
            peak_speed=float(peak[i]),
            min_clearance=float(clearance[i]),
        )
        for i, sp in enumerate(specs)
    )


def _batch_grid(
    p0: FloatArray, p1: FloatArray, terrain: Terrain | None, radius: float
) -> FloatArray:
    """Check instants of every swing: the common grid plus, per swing, the contact-zone
    boundaries and the terrain edges it passes (just before, at and after each)."""
    length = np.hypot(p1[:, 0] - p0[:, 0], p1[:, 1] - p0[:, 1])
    safe = np.where(length > 0.0, length, 1.0)
    marks = [radius / safe, 1.0 - radius / safe]
    if terrain is not None:
        edges = terrain.x_edges
        if edges.size:
            dx = p1[:, 0] - p0[:, 0]
            r = (edges[None, :] - p0[:, 0:1]) / np.where(dx != 0.0, dx, np.inf)[:, None]
            marks.extend(r.T)
    r = np.column_stack(marks)
    valid = (r > 0.0) & (r < 1.0) & (length[:, None] > 0.0)
    # keep the valid marks of each swing, packed to the left (invalid ones sort last)
    r = np.sort(np.where(valid, r, 2.0), axis=1)
    width = max(int(valid.sum(axis=1).max()), 1)
    r = np.where(r[:, :width] < 2.0, r[:, :width], 0.5)
    u = np.interp(r, _MJ_TABLE, _U_TABLE)
    for _ in range(2):
        f, df, _ = minimum_jerk(u)
        u = np.clip(u - (f - r) / np.maximum(df, 1e-12), 0.0, 1.0)
    te = LIFT_FRACTION + u * (1.0 - 2.0 * LIFT_FRACTION)
    base = np.broadcast_to(_BASE_TAU, (p0.shape[0], _BASE_TAU.size))
    grid = np.concatenate((base, te - 1e-7, te, te + 1e-7), axis=1)
    return np.clip(grid, 0.0, 1.0)


def _too_fast(
    sp: SwingSpec,
    settings: SwingSettings,
    *,
    lift: float,
    worst_x: float,
    peak: float,
    needed: float,
) -> SwingError:
    """The error of the first swing too fast for swing.max_speed; its remedy asks for
    ``needed``, the largest foot speed of all the swings, so that it fixes every one."""
    duration = sp.t1 - sp.t0
    p0, p1 = np.asarray(sp.start), np.asarray(sp.end)
    shortfall = duration * (peak / settings.max_speed - 1.0)
    what = (
        f"to clear the terrain at x = {worst_x:.3f} m it must rise {lift:.3f} m"
        if worst_x == worst_x
        else f"it travels {np.linalg.norm(p1 - p0):.3f} m"
    )
    return SwingError(
        f"{sp.what} swings {duration:.4f} s from "
        f"({p0[0]:.3f}, {p0[1]:.3f}, {p0[2]:.3f}) to ({p1[0]:.3f}, {p1[1]:.3f}, "
        f"{p1[2]:.3f}) and {what}, needing a foot speed of {peak:.2f} m/s above "
        f"swing.max_speed = {settings.max_speed:.2f} m/s: {shortfall:.4f} s too short",
        step=sp.step,
        shortfall_s=shortfall,
        remedy=_swing_remedy(max(peak, needed), shortfall, step=sp.step),
    )


def _swing_remedy(peak: float, shortfall: float, *, step: int) -> str:
    """The foot speed to allow, rounded up, when the schema admits it (else which limit
    blocks it), and the other knobs."""
    speed = round_up(peak, 2)
    blocked = beyond_schema("swing.max_speed", speed)
    slower = (
        f"slow the steps around step {step} (lower apex velocities) to give the swing "
        f"{round_up(shortfall, 4)} s more"
    )
    if blocked is not None:
        return f"{blocked} m/s, so lower swing.clearance or {slower}"
    return f"allow swing.max_speed ≥ {speed} m/s, lower swing.clearance, or {slower}"
