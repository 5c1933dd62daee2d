"""What :func:`footplan.plan` returns: per-step and per-transition data, diagnostics, samples."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from footplan._version import __version__
from footplan.scenario import Scenario, Side
from footplan.stance import StanceMotion
from footplan.surface import PiecewiseLinearSurface, surface_arrays
from footplan.trajectory import Trajectory


@dataclass(frozen=True)
class StepResult:
    """Step k: its foothold (world frame, m), side, apex keyframe and stance interval."""

    index: int
    side: Side
    foot_position_world: tuple[float, float, float]
    y_solved: bool
    apex_time_s: float
    apex_velocity: float
    apex_com_position: tuple[float, float, float]
    apex_com_velocity_y: float
    step_width: float | None
    stance_start_time_s: float
    stance_end_time_s: float
    peak_com_speed_y: float


@dataclass(frozen=True)
class TransitionResult:
    """The switch from step k to step k+1 (instant switch: single support on both sides)."""

    from_step: int
    to_step: int
    switch_x: float
    switch_time_s: float
    switch_velocity: float
    switch_com_position: tuple[float, float, float]
    switch_com_velocity_y: float
    duration_s: float


@dataclass(frozen=True)
class VelocityJump:
    """ż jumps by (a₂ − a₁)·ẋ where the CoM crosses a surface kink (an impulsive vertical force)."""

    step: int
    time_s: float
    x: float
    jump_vz: float


@dataclass(frozen=True)
class PlanDiagnostics:
    method: str
    time_step_s: float | None
    compute_time_s: float
    timings_s: dict[str, float]
    vertical_velocity_jumps: tuple[VelocityJump, ...]
    max_lateral_apex_speed: float


@dataclass(frozen=True)
class Plan:
    """A solved plan. ``stances[k]`` is the motion over foot k (time relative to apex k)."""

    scenario: Scenario
    surface: PiecewiseLinearSurface
    steps: tuple[StepResult, ...]
    transitions: tuple[TransitionResult, ...]
    diagnostics: PlanDiagnostics
    stances: tuple[StanceMotion, ...] = field(repr=False)
    lateral_start: tuple[tuple[float, float, float], ...] = field(repr=False)

    @property
    def duration_s(self) -> float:
        return self.steps[-1].apex_time_s

    @property
    def method(self) -> str:
        return self.diagnostics.method

    def sample(self, rate_hz: float = 1000.0) -> Trajectory:
        """CoM position, velocity, acceleration at ``rate_hz`` from apex 0 to the last apex."""
        if not rate_hz > 0.0:
            raise ValueError("rate_hz must be positive")
        count = int(np.floor(self.duration_s * rate_hz + 1e-9)) + 1
        times = np.arange(count) / rate_hz
        if times[-1] < self.duration_s - 1e-12:
            times = np.append(times, self.duration_s)
        return sample_at(self, times, rate_hz)

    def to_dict(self) -> dict[str, Any]:
        """The content of ``plan.json``."""
        d = self.diagnostics
        return {
            "footplan_version": __version__,
            "scenario": self.scenario.name,
            "method": d.method,
            "time_step_s": d.time_step_s,
            "compute_time_s": d.compute_time_s,
            "timings_s": d.timings_s,
            "gravity": self.scenario.gravity,
            "mass": self.scenario.mass,
            "duration_s": self.duration_s,
            "steps": [
                {
                    "index": s.index,
                    "side": s.side,
                    "foot": list(s.foot_position_world),
                    "y_solved": s.y_solved,
                    "apex_time": s.apex_time_s,
                    "apex_velocity": s.apex_velocity,
                    "apex_com": list(s.apex_com_position),
                    "apex_com_vy": s.apex_com_velocity_y,
                    "step_width": s.step_width,
                    "stance_start_time": s.stance_start_time_s,
                    "stance_end_time": s.stance_end_time_s,
                    "peak_com_speed_y": s.peak_com_speed_y,
                }
                for s in self.steps
            ],
            "transitions": [
                {
                    "from_step": t.from_step,
                    "to_step": t.to_step,
                    "switch_x": t.switch_x,
                    "switch_time": t.switch_time_s,
                    "switch_velocity": t.switch_velocity,
                    "switch_com": list(t.switch_com_position),
                    "switch_com_vy": t.switch_com_velocity_y,
                    "duration": t.duration_s,
                    "dual_support": None,
                }
                for t in self.transitions
            ],
            "com_surface": {
                "points": [
                    [x, z]
                    for x, z in zip(
                        self.surface.breakpoints_x, self.surface.breakpoints_z, strict=True
                    )
                ]
            },
            "vertical_velocity_jumps": [
                {"step": j.step, "time": j.time_s, "x": j.x, "jump_vz": j.jump_vz}
                for j in d.vertical_velocity_jumps
            ],
        }


def sample_at(plan: Plan, times: Sequence[float] | np.ndarray, rate_hz: float) -> Trajectory:
    """Evaluate the plan at arbitrary times in [0, duration]."""
    t = np.asarray(times, dtype=float)
    ends = np.array([s.stance_end_time_s for s in plan.steps[:-1]])
    which = np.searchsorted(ends, t, side="right")
    pos = np.empty((t.size, 3))
    vel = np.empty((t.size, 3))
    acc = np.empty((t.size, 3))
    for k, stance in enumerate(plan.stances):
        mask = which == k
        if not mask.any():
            continue
        step = plan.steps[k]
        tau = t[mask] - step.apex_time_s
        x, vx, ax = stance.state_at(tau)
        e0, ve0, t0 = plan.lateral_start[k]
        e, ve, ae = stance.lateral_state_at(e0, ve0, t0, tau)
        z, slope = surface_arrays(plan.surface, x)
        pos[mask] = np.column_stack((x, step.foot_position_world[1] + e, z))
        vel[mask] = np.column_stack((vx, ve, slope * vx))
        acc[mask] = np.column_stack((ax, ae, slope * ax))
    return Trajectory(rate_hz, t, pos, vel, acc, which.astype(np.int64))
