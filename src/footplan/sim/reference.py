"""What the controller tracks: a :class:`Reference` answers, at any time, where the CoM and the
feet should be, which feet the plan has on the ground and the forces it gives them
(``docs/simulation.md`` §2).

The controller reads nothing else from the plan, so a reference can be swapped mid-run for one
made from a new plan (:meth:`footplan.sim.controller.Controller.replace_reference`), as a
replanning controller will after a push. :class:`PlanReference` evaluates a
:class:`~footplan.results.records.Plan` once on a fine time grid and looks samples up.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from footplan.results.records import Plan

FloatArray = NDArray[np.float64]
SIDES = ("left", "right")


@dataclass(frozen=True, kw_only=True)
class ReferenceSample:
    """The plan at one time (world frame, SI). Per-side arrays have the left foot first.

    ``force`` is the ground force on each foot (N); ``contact`` whether the plan has the foot
    on the ground; ``foot_position`` its contact point (stance) or swing path point, with
    velocity and acceleration; ``normal`` and ``friction`` those of the foothold the foot
    stands on or lands on next; ``swing_phase`` τ ∈ [0, 1] of the swing (NaN in contact).
    """

    time_s: float
    com_position: FloatArray
    com_velocity: FloatArray
    com_acceleration: FloatArray
    force: FloatArray
    contact: NDArray[np.bool_]
    foot_position: FloatArray
    foot_velocity: FloatArray
    foot_acceleration: FloatArray
    normal: FloatArray
    friction: FloatArray
    swing_phase: FloatArray


class Reference(Protocol):
    """Anything that can tell the controller the motion to track over [start_s, end_s]."""

    @property
    def start_s(self) -> float: ...

    @property
    def end_s(self) -> float: ...

    def at(self, time_s: float) -> ReferenceSample: ...


@dataclass(frozen=True, kw_only=True)
class ReferenceTable:
    """A reference tabulated every ``step_s`` from ``start_s``; per-side arrays (n, 2, …)."""

    start_s: float
    step_s: float
    com_position: FloatArray
    com_velocity: FloatArray
    com_acceleration: FloatArray
    force: FloatArray
    contact: NDArray[np.bool_]
    foot_position: FloatArray
    foot_velocity: FloatArray
    foot_acceleration: FloatArray
    normal: FloatArray
    friction: FloatArray
    swing_phase: FloatArray

    @property
    def time_s(self) -> FloatArray:
        n = self.com_position.shape[0]
        return np.asarray(self.start_s + self.step_s * np.arange(n), dtype=np.float64)

    @property
    def end_s(self) -> float:
        return float(self.start_s + self.step_s * (self.com_position.shape[0] - 1))

    def at(self, time_s: float) -> ReferenceSample:
        """The sample at the grid time nearest ``time_s`` (clamped to the table)."""
        n = self.com_position.shape[0]
        i = round((time_s - self.start_s) / self.step_s)
        i = min(max(i, 0), n - 1)
        return ReferenceSample(
            time_s=self.start_s + i * self.step_s,
            com_position=self.com_position[i],
            com_velocity=self.com_velocity[i],
            com_acceleration=self.com_acceleration[i],
            force=self.force[i],
            contact=self.contact[i],
            foot_position=self.foot_position[i],
            foot_velocity=self.foot_velocity[i],
            foot_acceleration=self.foot_acceleration[i],
            normal=self.normal[i],
            friction=self.friction[i],
            swing_phase=self.swing_phase[i],
        )


class PlanReference:
    """A :class:`Reference` of a plan, tabulated every ``step_s`` over [start, duration]
    (start 0, or a replanned plan's replanning instant).

    Contact comes from the steps' contact intervals, the forces and CoM from
    :meth:`~footplan.results.records.Plan.sample_times`, the swing feet from
    :meth:`~footplan.motion.swing_path.Swing.state_at` (position, velocity, acceleration).
    """

    def __init__(self, plan: Plan, step_s: float) -> None:
        self.plan = plan
        self.table = tabulate_plan(plan, step_s)
        self._last: tuple[float, ReferenceSample] | None = None

    @property
    def start_s(self) -> float:
        return self.table.start_s

    @property
    def end_s(self) -> float:
        return self.table.end_s

    def at(self, time_s: float) -> ReferenceSample:
        """The table's sample; the last one is kept (the controller and the log ask for the
        same time in a step)."""
        last = self._last
        if last is not None and last[0] == time_s:
            return last[1]
        sample = self.table.at(time_s)
        self._last = (time_s, sample)
        return sample


def tabulate_plan(plan: Plan, step_s: float) -> ReferenceTable:
    """Evaluate ``plan`` every ``step_s`` from its start (0, or a replanned plan's replanning
    instant) to its duration (``docs/simulation.md`` §2)."""
    start = plan.start_time_s
    n = int(np.floor((plan.duration_s - start) / step_s + 1e-9)) + 1
    t: FloatArray = start + step_s * np.arange(n, dtype=float)
    traj = plan.sample_times(t)
    force = np.stack((traj.force_left, traj.force_right), axis=1)
    foot = np.stack((traj.left_foot_position, traj.right_foot_position), axis=1)
    foot_v = np.stack((traj.left_foot_velocity, traj.right_foot_velocity), axis=1)
    foot_a = np.zeros_like(foot)
    contact = np.zeros((n, 2), dtype=bool)
    normal = np.zeros((n, 2, 3))
    normal[:, :, 2] = 1.0
    friction = np.full((n, 2), plan.scenario.friction)
    swing_phase = np.full((n, 2), np.nan)
    # the next foothold of each side, for the normal and μ a swing foot lands on
    for s in reversed(plan.steps):
        side = SIDES.index(s.side)
        before = t <= s.contact_end_time_s
        normal[before, side] = s.normal
        friction[before, side] = s.friction
    for s in plan.steps:
        side = SIDES.index(s.side)
        on = (t >= s.contact_start_time_s) & (t <= s.contact_end_time_s)
        contact[on, side] = True
        foot[on, side] = s.foot_position_world
        foot_v[on, side] = 0.0
        foot_a[on, side] = 0.0
    for w in plan.swings:
        side = SIDES.index(w.side)
        inside = (t > w.lift_off_time_s) & (t < w.touch_down_time_s) & ~contact[:, side]
        if not inside.any():
            continue
        p, v, a = w.state_at(t[inside])
        foot[inside, side], foot_v[inside, side], foot_a[inside, side] = p, v, a
        swing_phase[inside, side] = (t[inside] - w.lift_off_time_s) / w.duration_s
    return ReferenceTable(
        start_s=start,
        step_s=step_s,
        com_position=traj.com_position,
        com_velocity=traj.com_velocity,
        com_acceleration=traj.com_acceleration,
        force=force,
        contact=contact,
        foot_position=foot,
        foot_velocity=foot_v,
        foot_acceleration=foot_a,
        normal=normal,
        friction=friction,
        swing_phase=swing_phase,
    )
