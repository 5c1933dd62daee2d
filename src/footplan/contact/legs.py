"""One physical rule: every leg in contact stays within its length bounds (``docs/method.md``
§8).

A leg is the segment from its hip to its foot. The hip is the CoM plus ``legs.hip_offset``
(world frame) plus ±``legs.hip_width``/2 laterally towards the leg's side (hip ≈ CoM by
default). Leg length ℓ = ‖hip − foot‖ is evaluated for every foot in contact; a plan fails with
:class:`~footplan.errors.LegLengthError` (step, time, length, bound) outside
[min_length, max_length].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplan.errors import LegLengthError, beyond_schema, round_down, round_up
from footplan.motion.footholds import FeetState
from footplan.scenario.model import LegSettings

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class LegLengths:
    """Hip-to-foot length (m) of each leg at n samples; NaN for a foot in the air."""

    left: FloatArray
    right: FloatArray


def hip_positions(legs: LegSettings, com: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(left hip, right hip), n × 3."""
    base = com + np.asarray(legs.hip_offset)
    half = np.array([0.0, 0.5 * legs.hip_width, 0.0])
    return base + half, base - half


def leg_lengths(legs: LegSettings, com: FloatArray, feet: FeetState) -> LegLengths:
    """Leg lengths (m) of the feet in contact at the CoM positions ``com``."""
    hip_l, hip_r = hip_positions(legs, com)
    return LegLengths(
        left=np.where(
            feet.left_contact, np.linalg.norm(hip_l - feet.left_position, axis=1), np.nan
        ),
        right=np.where(
            feet.right_contact, np.linalg.norm(hip_r - feet.right_position, axis=1), np.nan
        ),
    )


def check_legs(
    legs: LegSettings,
    lengths: LegLengths,
    *,
    time_s: FloatArray,
    stance_step: NDArray[np.int64],
    sides: tuple[str, ...],
) -> tuple[float, float]:
    """Raise :class:`LegLengthError` for a leg outside its bounds; return the (min, max) leg
    length in contact. ``stance_step`` and ``sides`` (of every step) name the foot."""
    n = time_s.size
    both = np.concatenate((lengths.left, lengths.right))
    times = np.concatenate((time_s, time_s))
    side_of = np.array(["left"] * n + ["right"] * n)
    valid = ~np.isnan(both)
    if not valid.any():
        return float("nan"), float("nan")
    lo, hi = float(np.min(both[valid])), float(np.max(both[valid]))
    for bound, bad, word in (
        (legs.max_length, both > (legs.max_length or np.inf), "longer"),
        (legs.min_length, both < (legs.min_length or -np.inf), "shorter"),
    ):
        if bound is None or not np.any(bad & valid):
            continue
        i = int(np.flatnonzero(bad & valid)[0])
        t = float(times[i])
        k = int(stance_step[i % n])
        step = k if sides[k] == side_of[i] or k + 1 >= len(sides) else k + 1
        worst = hi if word == "longer" else lo
        key = "max" if word == "longer" else "min"
        raise LegLengthError(
            f"step {step}: at t = {t:.4f} s the {side_of[i]} leg (foot of step {step}) is "
            f"{both[i]:.4f} m, {word} than legs.{key}_length "
            f"= {bound:.4f} m (extreme over the plan: {worst:.4f} m)",
            step=step,
            time_s=t,
            length=float(both[i]),
            bound=bound,
            remedy=_leg_remedy(key, worst=worst, bound=bound, step=step),
        )
    return lo, hi


def _leg_remedy(key: str, *, worst: float, bound: float, step: int) -> str:
    """The bound that admits the plan's extreme leg, rounded in the safe direction (up for
    max_length, down for min_length), when the schema allows it; and the CoM-surface change,
    a lower bound (a leg that is not vertical needs more), at least the printed resolution."""
    longer = key == "max"
    printed = round_up(worst, 4) if longer else round_down(worst, 4)
    blocked = beyond_schema(f"legs.{key}_length", printed)
    shift = round_up(max(abs(worst - bound), 1e-4), 4)
    surface = (
        f"{'lower' if longer else 'raise'} the CoM surface near step {step} by more than "
        f"{shift} m (the leg is not vertical: it takes a little more)"
    )
    if blocked is not None:
        return f"{blocked} m, so {surface}"
    return f"set legs.{key}_length to {printed} m or {'more' if longer else 'less'}, or {surface}"
