"""All exact single-support pieces of a plan in flat arrays, for vectorised evaluation.

Evaluating stance by stance costs a few dozen numpy calls per phase; a plan has tens of phases.
Here every constant-ω piece of every single-support phase is one row — absolute start time,
sagittal state (d₀ = x₀ − x_f, ẋ₀), lateral state (e₀ = y₀ − y_f, ė₀), ω and the foot — so
that any set of times is evaluated with one ``searchsorted`` and the cosh/sinh closed forms of
``docs/method.md`` §3:  d(τ) = d₀ cosh ωτ + (ḋ₀/ω) sinh ωτ, the same for e.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplan.dynamics.exact_curve import CurvePiece, ExactCurve, propagate
from footplan.motion.schedule import Phase, SinglePhase

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class StanceTable:
    start_time: FloatArray
    d0: FloatArray
    v0: FloatArray
    e0: FloatArray
    ve0: FloatArray
    omega: FloatArray
    foot_x: FloatArray
    foot_y: FloatArray

    def evaluate(self, times: FloatArray) -> tuple[FloatArray, ...]:
        """(x, ẋ, ẍ, y, ẏ, ÿ) at ``times``, which must lie in single-support phases."""
        i = np.clip(
            np.searchsorted(self.start_time, times, side="right") - 1, 0, self.start_time.size - 1
        )
        w = self.omega[i]
        tau = times - self.start_time[i]
        c, s = np.cosh(w * tau), np.sinh(w * tau)
        d = self.d0[i] * c + self.v0[i] / w * s
        v = self.d0[i] * w * s + self.v0[i] * c
        e = self.e0[i] * c + self.ve0[i] / w * s
        ve = self.e0[i] * w * s + self.ve0[i] * c
        return (self.foot_x[i] + d, v, w * w * d, self.foot_y[i] + e, ve, w * w * e)


def stance_table(phases: Sequence[Phase]) -> StanceTable | None:
    """The table of the single-support phases, or ``None`` unless all use exact curves on lines
    (blends have no cosh/sinh rows: their phases are evaluated one by one)."""
    rows: list[tuple[float, ...]] = []
    for ph in phases:
        if not isinstance(ph, SinglePhase):
            continue
        stance = ph.stance
        if not isinstance(stance, ExactCurve) or stance.has_blends:
            return None
        e, ve, tau0 = ph.lateral_start
        tau_end = ph.end_time_s - ph.apex_time_s
        for p in stance.pieces:
            assert isinstance(p, CurvePiece)
            if p.time_end <= tau0 and p is not stance.pieces[-1]:
                continue
            lo = max(p.time_start, tau0)
            d, v = propagate(
                p.omega, p.x_start - stance.foot_x, p.velocity_start, lo - p.time_start
            )
            rows.append((ph.apex_time_s + lo, d, v, e, ve, p.omega, stance.foot_x, ph.foot_y))
            hi = min(p.time_end, tau_end)
            if hi > lo:
                e, ve = propagate(p.omega, e, ve, hi - lo)
            if p.time_end >= tau_end:
                break
    if not rows:
        return None
    cols = np.array(rows).T
    return StanceTable(*(np.ascontiguousarray(c) for c in cols))
