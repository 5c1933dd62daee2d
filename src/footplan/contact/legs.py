"""One physical rule per check: legs in contact within their lengths, CoM above the terrain.

A leg is the segment from its hip to its foot. The hip is the CoM plus ``legs.hip_offset``
(world frame) plus ±``legs.hip_width``/2 laterally towards the leg's side (SPEC §8: hip ≈ CoM
by default). Leg length ℓ = ‖hip − foot‖ is evaluated for every foot in contact; a plan fails
with :class:`LegLengthError` (step, time, length, bound) outside [min_length, max_length]. On a
scenario with terrain, the CoM must also stay ``com_surface.min_clearance`` above the terrain
under it (:class:`TerrainClearanceError`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from footplan.errors import LegLengthError, TerrainClearanceError

if TYPE_CHECKING:
    from footplan.results.records import Plan
    from footplan.results.trajectory import Trajectory

FloatArray = NDArray[np.float64]


def hip_positions(plan: Plan, com: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(left hip, right hip), n × 3."""
    legs = plan.scenario.legs
    base = com + np.asarray(legs.hip_offset)
    half = np.array([0.0, 0.5 * legs.hip_width, 0.0])
    return base + half, base - half


def leg_lengths(
    plan: Plan,
    com: FloatArray,
    left_foot: FloatArray,
    right_foot: FloatArray,
    left_contact: NDArray[np.bool_],
    right_contact: NDArray[np.bool_],
) -> tuple[FloatArray, FloatArray]:
    """Leg lengths (m) of the feet in contact; NaN for a foot in the air."""
    hip_l, hip_r = hip_positions(plan, com)
    ll = np.where(left_contact, np.linalg.norm(hip_l - left_foot, axis=1), np.nan)
    lr = np.where(right_contact, np.linalg.norm(hip_r - right_foot, axis=1), np.nan)
    return ll, lr


def check_legs(plan: Plan, traj: Trajectory) -> tuple[float, float]:
    """Raise on a leg outside its bounds; return the (min, max) leg length in contact."""
    legs = plan.scenario.legs
    both = np.concatenate((traj.leg_length_left, traj.leg_length_right))
    times = np.concatenate((traj.time_s, traj.time_s))
    sides = np.array(["left"] * len(traj) + ["right"] * len(traj))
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
        step = _step_of(plan, traj, i % len(traj), sides[i])
        worst = hi if word == "longer" else lo
        raise LegLengthError(
            f"step {step}: at t = {t:.4f} s the {sides[i]} leg (foot of step {step}) is "
            f"{both[i]:.4f} m, {word} than legs.{'max' if word == 'longer' else 'min'}_length "
            f"= {bound:.4f} m (extreme over the plan: {worst:.4f} m)",
            step=step,
            time_s=t,
            length=float(both[i]),
            bound=bound,
            remedy=(
                f"set legs.{'max' if word == 'longer' else 'min'}_length to "
                f"{worst:.4f} m or {'more' if word == 'longer' else 'less'}, or "
                f"{'lower' if word == 'longer' else 'raise'} the CoM surface near step "
                f"{step} by {abs(worst - bound):.4f} m"
            ),
        )
    return lo, hi


def _step_of(plan: Plan, traj: Trajectory, i: int, side: str) -> int:
    k = int(traj.stance_step[i])
    if plan.steps[k].side == side or k + 1 >= len(plan.steps):
        return k
    return k + 1


def check_com_clearance(plan: Plan, traj: Trajectory) -> float:
    """Raise if the CoM comes within ``min_clearance`` of the terrain; return the minimum."""
    terrain = plan.scenario.terrain
    if terrain is None:
        return float("nan")
    gap = traj.com_z - terrain.height(traj.com_x, traj.com_y)
    i = int(np.argmin(gap))
    need = plan.scenario.com_clearance
    if gap[i] < need:
        k = int(traj.stance_step[i])
        raise TerrainClearanceError(
            f"step {k}: at t = {traj.time_s[i]:.4f} s (x = {traj.com_x[i]:.4f} m) the CoM is "
            f"{gap[i]:.4f} m above the terrain, less than com_surface.min_clearance = "
            f"{need:.4f} m",
            step=k,
            remedy=(
                f"raise the CoM surface there by at least {need - gap[i]:.4f} m (e.g. a "
                "larger com_surface.auto.height), or lower com_surface.min_clearance"
            ),
        )
    return float(gap[i])
