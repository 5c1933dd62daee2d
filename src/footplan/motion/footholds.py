"""Where the feet are: the footholds of a plan with their contact windows, and each foot's
position at any time (on its foothold while in contact, on its swing path otherwise)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from footplan.motion.swing_path import Swing
from footplan.scenario.model import Side

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True, kw_only=True)
class Footholds:
    """The n footholds of a plan, as arrays (rows per step, world frame): position (m), side,
    unit contact normal, friction coefficient, and the window [contact_start_time_s,
    contact_end_time_s] in which the foot touches."""

    position_world: FloatArray
    side: tuple[Side, ...]
    normal: FloatArray
    friction: FloatArray
    contact_start_time_s: FloatArray
    contact_end_time_s: FloatArray

    def __len__(self) -> int:
        return len(self.side)

    @cached_property
    def is_left(self) -> BoolArray:
        return np.array([s == "left" for s in self.side], dtype=bool)

    @cached_property
    def steps_of_side(self) -> dict[Side, NDArray[np.intp]]:
        """The steps of each foot, in order (its contacts follow each other in time)."""
        left = self.is_left
        return {"left": np.flatnonzero(left), "right": np.flatnonzero(~left)}


@dataclass(frozen=True, kw_only=True)
class FeetState:
    """Both feet at n times: position and velocity (n × 3; NaN position for a foot in the air
    when no swing is given) and whether each is in contact."""

    left_position: FloatArray
    left_velocity: FloatArray
    right_position: FloatArray
    right_velocity: FloatArray
    left_contact: BoolArray
    right_contact: BoolArray


def feet_at(footholds: Footholds, swings: Sequence[Swing], t: FloatArray) -> FeetState:
    """Each foot stands on its foothold during its contact window and follows its swing
    otherwise (``swings=()``: feet in the air are NaN, for checks that need contacts only).

    Cost O((n + swings) log n): every lookup is a binary search in the sorted times."""
    n = t.size
    out: dict[Side, tuple[FloatArray, FloatArray, BoolArray]] = {
        s: (np.full((n, 3), np.nan), np.zeros((n, 3)), np.zeros(n, dtype=bool))
        for s in ("left", "right")
    }
    for side, (pos, _, contact) in out.items():
        # one foot's contacts follow each other in time: the last to start before t holds it
        own = footholds.steps_of_side[side]
        if not own.size:
            continue
        starts = footholds.contact_start_time_s[own]
        ends = footholds.contact_end_time_s[own]
        i = np.searchsorted(starts, t, side="right") - 1
        on = (i >= 0) & (t <= ends[np.maximum(i, 0)])
        contact |= on
        pos[on] = footholds.position_world[own][i[on]]
    # each swing's samples by binary search in the sorted times: linear in samples and swings
    order = np.argsort(t, kind="stable")
    t_sorted = t[order]
    for w in swings:
        pos, vel, contact = out[w.side]
        lo = np.searchsorted(t_sorted, w.lift_off_time_s, side="left")
        hi = np.searchsorted(t_sorted, w.touch_down_time_s, side="right")
        rows = np.sort(order[lo:hi])
        airborne = rows[~contact[rows]]
        if airborne.size:
            p, v, _ = w.state_at(t[airborne])
            pos[airborne], vel[airborne] = p, v
    (lp, lv, lc), (rp, rv, rc) = out["left"], out["right"]
    return FeetState(
        left_position=lp,
        left_velocity=lv,
        right_position=rp,
        right_velocity=rv,
        left_contact=lc,
        right_contact=rc,
    )
