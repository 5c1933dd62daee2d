"""The contact schedule of a plan: a sequence of phases in time, and how to evaluate each.

* :class:`SinglePhase` — one foot on the ground, the motion of its stance curve.
* :class:`DualPhase` — both feet, the moving-pivot motion of :mod:`footplan.dynamics.moving_pivot`.
* :class:`BlendPhase` — the demo code's kinematic quintic blend (``model = "quintic"``), kept
  for comparison: both feet touch but the motion ignores the contact dynamics.

Each phase evaluates the CoM (x, ẋ, ẍ) and (y, ẏ, ÿ) at absolute times inside it; z follows from
the surface (ż = h'ẋ, z̈ = h'ẍ) except in a blend phase, which has its own z polynomial.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplan.dynamics.moving_pivot import DualPhaseMotion
from footplan.dynamics.pivot_bases import load_ratio
from footplan.dynamics.stance_motion import StanceMotion

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class SinglePhase:
    """Foot ``step`` alone, from ``start_time_s`` to ``end_time_s`` (absolute).

    ``lateral_start`` is (y − y_f, ẏ, τ) at the phase start, τ relative to apex ``step``.
    """

    step: int
    start_time_s: float
    end_time_s: float
    apex_time_s: float
    stance: StanceMotion
    foot_y: float
    lateral_start: tuple[float, float, float]

    kind = "single"

    def sagittal(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        return self.stance.state_at(t - self.apex_time_s)

    def lateral(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        e0, ve0, tau0 = self.lateral_start
        e, ve, ae = self.stance.lateral_state_at(e0, ve0, tau0, t - self.apex_time_s)
        return self.foot_y + e, ve, ae


@dataclass(frozen=True, kw_only=True)
class DualPhase:
    """Feet ``step`` (trailing) and ``step + 1`` (leading) together."""

    step: int
    start_time_s: float
    end_time_s: float
    motion: DualPhaseMotion
    foot_y_trailing: float
    foot_y_leading: float
    lateral_start: tuple[float, float]

    kind = "dual"

    def sagittal(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        return self.motion.sagittal(t - self.start_time_s)

    def lateral(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        y0, vy0 = self.lateral_start
        return self.motion.lateral(
            y0, vy0, self.foot_y_trailing, self.foot_y_leading, times=t - self.start_time_s
        )

    def load_ratio(self, t: FloatArray) -> FloatArray:
        return self.motion.load_ratio(t - self.start_time_s)


@dataclass(frozen=True, kw_only=True)
class BlendPhase:
    """A quintic per axis over [start, end], matching p, ṗ, p̈ at both ends (the demo's blend,
    ``docs/method.md`` §6).

    ``coefficients[axis]`` are c₀…c₅ of p(τ) = Σ c_i τ^i, τ = t − start.
    """

    step: int
    start_time_s: float
    end_time_s: float
    coefficients: FloatArray  # (3, 6)

    kind = "blend"

    def _axis(self, axis: int, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        tau = np.asarray(t, dtype=float) - self.start_time_s
        c = self.coefficients[axis]
        pos = np.polyval(c[::-1], tau)
        vel = np.polyval((c[1:] * np.arange(1, 6))[::-1], tau)
        acc = np.polyval((c[2:] * np.array([2.0, 6.0, 12.0, 20.0]))[::-1], tau)
        return pos, vel, acc

    def sagittal(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        return self._axis(0, t)

    def lateral(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        return self._axis(1, t)

    def vertical(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        return self._axis(2, t)

    def load_ratio(self, t: FloatArray) -> FloatArray:
        u = (np.asarray(t) - self.start_time_s) / (self.end_time_s - self.start_time_s)
        return load_ratio(u)


Phase = SinglePhase | DualPhase | BlendPhase


def quintic_coefficients(
    duration: float,
    start: tuple[float, float, float],
    end: tuple[float, float, float],
) -> FloatArray:
    """c₀…c₅ of the quintic with (p, ṗ, p̈) = ``start`` at 0 and ``end`` at ``duration``."""
    p0, v0, a0 = start
    p1, v1, a1 = end
    t = duration
    c0, c1, c2 = p0, v0, 0.5 * a0
    # remaining c3, c4, c5 from the three end conditions
    m = np.array(
        [[t**3, t**4, t**5], [3 * t**2, 4 * t**3, 5 * t**4], [6 * t, 12 * t**2, 20 * t**3]]
    )
    rhs = np.array(
        [
            p1 - (c0 + c1 * t + c2 * t * t),
            v1 - (c1 + 2 * c2 * t),
            a1 - 2 * c2,
        ]
    )
    c3, c4, c5 = np.linalg.solve(m, rhs)
    return np.array([c0, c1, c2, c3, c4, c5])
