"""Swing-foot trajectories (SPEC §8).

The foot of step j−2 lifts off when its contact ends (the end of its last dual phase, or the
instant switch) and lands on foothold j when that contact begins. Over the swing, τ = (t −
t_lift)/T ∈ [0, 1]:

* horizontally (x, y) the foot follows a minimum-jerk profile σ(u) = 10u³ − 15u⁴ + 6u⁵ over
  τ ∈ [α, 1 − α] (α = ``LIFT_FRACTION``: the foot rises before it travels and lands vertically);
* vertically z = z₀ + (z₁ − z₀) σ(τ) + H·β(τ), β(τ) = 2^6 τ³ (1 − τ)³ (peak 1 at τ = ½),

so position, velocity and acceleration are zero-velocity, zero-acceleration at both ends. H is
the smallest lift for which the foot clears the terrain by ``clearance`` wherever it is more than
``contact_radius`` (horizontally) from both footholds — computed from the terrain on a fine grid
of the path, not assumed — and at least ``clearance`` itself. A swing that would need a foot
speed above ``max_speed`` is an error giving the step, the speed and the time it lacks.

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

from footplan.errors import SwingError
from footplan.scenario.model import Side, SwingSettings
from footplan.terrain.terrain import Terrain

FloatArray = NDArray[np.float64]
LIFT_FRACTION = 0.1
CHECK_POINTS = 121  # plus the contact-zone boundaries and terrain edges, added exactly


def _mj(u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Minimum-jerk σ(u), σ'(u), σ''(u) on [0, 1] (clipped outside)."""
    u = np.clip(u, 0.0, 1.0)
    u2, w = u * u, 1.0 - u  # products, not powers: numpy's ** 3 is a slow general pow
    return (
        u2 * u * (10.0 - 15.0 * u + 6.0 * u2),
        30.0 * u2 * w * w,
        60.0 * u * w * (1.0 - 2.0 * u),
    )


def _bump(tau: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """β(τ) = 64 τ³(1 − τ)³ and its derivatives."""
    a, b = tau, 1.0 - tau
    ab = a * b
    f = 64.0 * ab * ab * ab
    df = 192.0 * ab * ab * (b - a)  # 64 (3a²b³ − 3a³b²)
    d2f = 384.0 * ab * (b * b - 3.0 * ab + a * a)  # 64 (6ab³ − 18a²b² + 6a³b)
    return f, df, d2f


_BASE_TAU = np.linspace(0.0, 1.0, CHECK_POINTS)
_U_TABLE = np.linspace(0.0, 1.0, 2049)
_MJ_TABLE = _mj(_U_TABLE)[0]


@dataclass(frozen=True)
class Swing:
    """The swing that brings the foot of ``side`` onto step ``step``'s foothold."""

    step: int
    side: Side
    lift_off_time_s: float
    touch_down_time_s: float
    start: tuple[float, float, float]
    end: tuple[float, float, float]
    lift_height: float
    peak_speed: float
    min_clearance: float

    @property
    def duration_s(self) -> float:
        return self.touch_down_time_s - self.lift_off_time_s

    def state_at(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Foot position, velocity, acceleration (n × 3) at times t (absolute)."""
        return _profile(
            np.asarray(t, dtype=float),
            self.lift_off_time_s,
            self.duration_s,
            np.asarray(self.start),
            np.asarray(self.end),
            self.lift_height,
        )


def _profile(
    t: FloatArray, t0: float, duration: float, start: FloatArray, end: FloatArray, lift: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    tau = np.clip((t - t0) / duration, 0.0, 1.0)
    span = 1.0 - 2.0 * LIFT_FRACTION
    sh, dsh, d2sh = _mj((tau - LIFT_FRACTION) / span)
    sv, dsv, d2sv = _mj(tau)
    b, db, d2b = _bump(tau)
    delta = end - start
    pos = np.empty((t.size, 3))
    vel = np.empty((t.size, 3))
    acc = np.empty((t.size, 3))
    for axis in (0, 1):
        pos[:, axis] = start[axis] + delta[axis] * sh
        vel[:, axis] = delta[axis] * dsh / (span * duration)
        acc[:, axis] = delta[axis] * d2sh / (span * duration) ** 2
    pos[:, 2] = start[2] + delta[2] * sv + lift * b
    vel[:, 2] = (delta[2] * dsv + lift * db) / duration
    acc[:, 2] = (delta[2] * d2sv + lift * d2b) / duration**2
    return pos, vel, acc


def plan_swing(
    step: int,
    side: Side,
    t0: float,
    t1: float,
    start: tuple[float, float, float],
    end: tuple[float, float, float],
    terrain: Terrain | None,
    settings: SwingSettings,
) -> Swing:
    """The lowest swing that clears the terrain between ``start`` and ``end`` (SPEC §8)."""
    return _plan_batch([(step, side, t0, t1, start, end)], terrain, settings)[0]


def plan_swings(
    feet: Sequence[tuple[float, float, float]],
    sides: Sequence[Side],
    contact_start: Sequence[float],
    contact_end: Sequence[float],
    end_time: float,
    terrain: Terrain | None,
    settings: SwingSettings,
) -> tuple[Swing, ...]:
    """All swings of a plan: onto every step j ≥ 1, and the closing one after the last step.

    ``contact_start[j]``/``contact_end[j]`` bound the time foothold j is in contact. The swings
    are planned together, in arrays (swings × check points), as :func:`plan_swing` plans one.
    """
    n = len(feet)
    specs: list[Spec] = []
    for j in range(1, n):
        if j == 1:
            x0 = 2 * feet[0][0] - feet[1][0]
            typical = (contact_start[2] - contact_end[0]) if n > 2 else contact_start[1]
            start, t0 = (
                (x0, feet[1][1], feet[0][2]),
                contact_start[1] - max(typical, contact_start[1]),
            )
        else:
            start, t0 = feet[j - 2], contact_end[j - 2]
        specs.append((j, sides[j], t0, contact_start[j], start, feet[j]))
    if n >= 2 and contact_end[n - 2] < end_time:
        last = feet[n - 1]
        y = feet[n - 2][1]
        z = float(terrain.height(last[0], y)) if terrain is not None else last[2]
        specs.append((n, sides[n - 2], contact_end[n - 2], end_time, feet[n - 2], (last[0], y, z)))
    return _plan_batch(specs, terrain, settings)


Point = tuple[float, float, float]
Spec = tuple[int, Side, float, float, Point, Point]


def _plan_batch(
    specs: Sequence[Spec], terrain: Terrain | None, settings: SwingSettings
) -> tuple[Swing, ...]:
    """Plan swings (step, side, lift-off, touch-down, start, end) together, in arrays of
    swings × check points."""
    for step, side, t0, t1, _, _ in specs:
        if t1 - t0 <= 0.0:
            raise SwingError(
                f"step {step}: the {side} foot has no time to swing (lift-off at {t0:.4f} s, "
                f"touch-down at {t1:.4f} s)",
                step=step,
                shortfall_s=t0 - t1,
                remedy="shorten the dual-support phases or lengthen the steps around it",
            )
    if not specs:
        return ()
    p0 = np.array([sp[4] for sp in specs], dtype=float)
    p1 = np.array([sp[5] for sp in specs], dtype=float)
    duration = np.array([sp[3] - sp[2] for sp in specs])
    tau = _batch_grid(p0, p1, terrain, settings.contact_radius)  # (swings, points)
    span = 1.0 - 2.0 * LIFT_FRACTION
    sh, dsh, _ = _mj((tau - LIFT_FRACTION) / span)
    sv, dsv, _ = _mj(tau)
    bump, dbump, _ = _bump(tau)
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
    for i, (step, side, t0, t1, a, b) in enumerate(specs):
        if peak[i] > settings.max_speed:
            worst_x = float(x[i, worst[i]]) if raised[i] else float("nan")
            raise _too_fast(
                step,
                side,
                t1 - t0,
                np.asarray(a),
                np.asarray(b),
                float(lift[i]),
                worst_x,
                float(peak[i]),
                settings,
            )
    return tuple(
        Swing(
            step,
            side,
            t0,
            t1,
            (float(a[0]), float(a[1]), float(a[2])),
            (float(b[0]), float(b[1]), float(b[2])),
            float(lift[i]),
            float(peak[i]),
            float(clearance[i]),
        )
        for i, (step, side, t0, t1, a, b) in enumerate(specs)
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
        edges = np.array(
            [e for b in terrain.blocks for e in b.x] + [e for r in terrain.ramps for e in r.x]
        )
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
        f, df, _ = _mj(u)
        u = np.clip(u - (f - r) / np.maximum(df, 1e-12), 0.0, 1.0)
    te = LIFT_FRACTION + u * (1.0 - 2.0 * LIFT_FRACTION)
    base = np.broadcast_to(_BASE_TAU, (p0.shape[0], _BASE_TAU.size))
    grid = np.concatenate((base, te - 1e-7, te, te + 1e-7), axis=1)
    return np.clip(grid, 0.0, 1.0)


def _too_fast(
    step: int,
    side: Side,
    duration: float,
    p0: FloatArray,
    p1: FloatArray,
    lift: float,
    worst_x: float,
    peak: float,
    settings: SwingSettings,
) -> SwingError:
    shortfall = duration * (peak / settings.max_speed - 1.0)
    what = (
        f"to clear the terrain at x = {worst_x:.3f} m it must rise {lift:.3f} m"
        if worst_x == worst_x
        else f"it travels {np.linalg.norm(p1 - p0):.3f} m"
    )
    return SwingError(
        f"step {step}: the {side} foot swings {duration:.4f} s from "
        f"({p0[0]:.3f}, {p0[1]:.3f}, {p0[2]:.3f}) to ({p1[0]:.3f}, {p1[1]:.3f}, "
        f"{p1[2]:.3f}) and {what}, needing a foot speed of {peak:.2f} m/s above "
        f"swing.max_speed = {settings.max_speed:.2f} m/s: {shortfall:.4f} s too short",
        step=step,
        shortfall_s=shortfall,
        remedy=(
            f"allow swing.max_speed ≥ {peak:.2f} m/s, lower swing.clearance, or slow "
            f"the steps around step {step} (lower apex velocities) to give the swing "
            f"{shortfall:.4f} s more"
        ),
    )
