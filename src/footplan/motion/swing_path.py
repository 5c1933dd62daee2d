"""A swing foot's path in time (``docs/method.md`` §8).

Over the swing, τ = (t − t_lift)/T ∈ [0, 1]: horizontally (x, y) the foot follows a
minimum-jerk profile σ(u) = 10u³ − 15u⁴ + 6u⁵ over τ ∈ [α, 1 − α] (α = ``LIFT_FRACTION``: the
foot rises before it travels and lands vertically); vertically
z = z₀ + (z₁ − z₀) σ(τ) + H·β(τ), β(τ) = 2⁶ τ³ (1 − τ)³ (peak 1 at τ = ½). Position, velocity
and acceleration start and end at rest. :mod:`footplan.planning.swing` chooses H.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplan.scenario.model import Side

FloatArray = NDArray[np.float64]
Point = tuple[float, float, float]
LIFT_FRACTION = 0.1


def minimum_jerk(u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Minimum-jerk σ(u), σ'(u), σ''(u) on [0, 1] (clipped outside)."""
    u = np.clip(u, 0.0, 1.0)
    u2, w = u * u, 1.0 - u  # products, not powers: numpy's ** 3 is a slow general pow
    return (
        u2 * u * (10.0 - 15.0 * u + 6.0 * u2),
        30.0 * u2 * w * w,
        60.0 * u * w * (1.0 - 2.0 * u),
    )


def lift_bump(tau: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """β(τ) = 64 τ³(1 − τ)³ and its derivatives."""
    a, b = tau, 1.0 - tau
    ab = a * b
    f = 64.0 * ab * ab * ab
    df = 192.0 * ab * ab * (b - a)  # 64 (3a²b³ − 3a³b²)
    d2f = 384.0 * ab * (b * b - 3.0 * ab + a * a)  # 64 (6ab³ − 18a²b² + 6a³b)
    return f, df, d2f


@dataclass(frozen=True, kw_only=True)
class Swing:
    """The foot of ``side`` in the air from ``lift_off_time_s`` to ``touch_down_time_s``.

    It lifts off foothold ``from_step`` (``None`` for the first swing of the walk, which left
    the foothold before step 0 of a periodic gait) and lands on ``to_step`` (``None`` for the
    closing swing, which lands beside the last foothold). ``lift_height`` is H (m);
    ``min_clearance`` the least height above the terrain away from the footholds (m).
    """

    from_step: int | None
    to_step: int | None
    side: Side
    lift_off_time_s: float
    touch_down_time_s: float
    start_position_world: Point
    end_position_world: Point
    lift_height: float
    peak_speed: float
    min_clearance: float

    @property
    def duration_s(self) -> float:
        return self.touch_down_time_s - self.lift_off_time_s

    def state_at(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Foot position, velocity, acceleration (n × 3) at times t (absolute)."""
        t = np.asarray(t, dtype=float)
        duration = self.duration_s
        start, end = np.asarray(self.start_position_world), np.asarray(self.end_position_world)
        tau = np.clip((t - self.lift_off_time_s) / duration, 0.0, 1.0)
        span = 1.0 - 2.0 * LIFT_FRACTION
        sh, dsh, d2sh = minimum_jerk((tau - LIFT_FRACTION) / span)
        sv, dsv, d2sv = minimum_jerk(tau)
        b, db, d2b = lift_bump(tau)
        delta = end - start
        pos = np.empty((t.size, 3))
        vel = np.empty((t.size, 3))
        acc = np.empty((t.size, 3))
        for axis in (0, 1):
            pos[:, axis] = start[axis] + delta[axis] * sh
            vel[:, axis] = delta[axis] * dsh / (span * duration)
            acc[:, axis] = delta[axis] * d2sh / (span * duration) ** 2
        lift = self.lift_height
        pos[:, 2] = start[2] + delta[2] * sv + lift * b
        vel[:, 2] = (delta[2] * dsv + lift * db) / duration
        acc[:, 2] = (delta[2] * d2sv + lift * d2b) / duration**2
        return pos, vel, acc
