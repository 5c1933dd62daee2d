"""A swing foot re-aimed in flight (``docs/method.md`` §8, §11).

When a plan is replanned while a foot is in the air, its foothold and touch-down time may
change. From the replanning instant t_r the foot follows, per axis, the quintic in
τ = t − t_r that starts from its state there (position, velocity, acceleration on the path it
was on) and lands at rest (zero velocity and acceleration) on the new foothold at touch-down
T later; vertically it adds a lift H·64u³(1 − u)³, u = τ/T, which changes neither end. The
foot's path is therefore C² at t_r and still lands at rest; H is the least lift that clears
the terrain (:mod:`footplan.planning.replan_schedule`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplan.motion.swing_path import Swing, lift_bump

FloatArray = NDArray[np.float64]
Quintic = tuple[float, float, float, float, float, float]


def polynomial(coefficients: Quintic, tau: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Σ c_i τ^i and its first two derivatives."""
    c = np.asarray(coefficients, dtype=float)
    value = np.asarray(np.polyval(c[::-1], tau), dtype=float)
    rate = np.asarray(np.polyval((c[1:] * np.arange(1, 6))[::-1], tau), dtype=float)
    curvature = np.polyval((c[2:] * np.array([2.0, 6.0, 12.0, 20.0]))[::-1], tau)
    return value, rate, np.asarray(curvature, dtype=float)


@dataclass(frozen=True, kw_only=True)
class RetargetedSwing(Swing):
    """A swing re-aimed at ``retarget_time_s``: ``quintic[axis]`` are c₀ … c₅ of the path
    Σ c_i τ^i, τ = t − ``retarget_time_s``, to which z adds ``lift_height``·β(τ/T) (β the
    bump of :mod:`footplan.motion.swing_path`); the lift-off fields are the original swing's."""

    retarget_time_s: float
    quintic: tuple[Quintic, Quintic, Quintic]

    def state_at(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        t = np.asarray(t, dtype=float)
        span = self.touch_down_time_s - self.retarget_time_s
        tau = np.clip(t - self.retarget_time_s, 0.0, span)
        pos, vel, acc = np.empty((t.size, 3)), np.empty((t.size, 3)), np.empty((t.size, 3))
        for axis, c in enumerate(self.quintic):
            pos[:, axis], vel[:, axis], acc[:, axis] = polynomial(c, tau)
        b, db, d2b = lift_bump(tau / span)
        pos[:, 2] += self.lift_height * b
        vel[:, 2] += self.lift_height * db / span
        acc[:, 2] += self.lift_height * d2b / span**2
        return pos, vel, acc
