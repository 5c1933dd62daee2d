"""What :func:`footplan.plan` returns: per-step and per-transition data, diagnostics, samples."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from footplan._version import __version__
from footplan.dynamics.stance_motion import StanceMotion
from footplan.dynamics.surface import PiecewiseLinearSurface
from footplan.motion.kinematics import sample_at
from footplan.motion.schedule import Phase
from footplan.planning.swing import Swing
from footplan.results.trajectory import Trajectory
from footplan.scenario.model import Scenario, Side
from footplan.terrain.terrain import Terrain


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
    contact_start_time_s: float = 0.0
    contact_end_time_s: float = 0.0


@dataclass(frozen=True)
class DualSupportResult:
    """The dual-support phase of a transition (times absolute, x of the CoM)."""

    start_time_s: float
    end_time_s: float
    start_x: float
    end_x: float
    min_friction_margin: float
    max_internal_force: float

    @property
    def duration_s(self) -> float:
        return self.end_time_s - self.start_time_s


@dataclass(frozen=True)
class QuinticResult:
    """The demo code's quintic blend over [window_start, window_end] (comparison model).

    ``max_moment_residual`` (N·m) is the largest moment about the CoM that no pair of point
    forces at the two footholds can produce; ``realisable`` is whether it stays below 1e-6 N·m.
    """

    window_start_s: float
    window_end_s: float
    max_moment_residual: float
    realisable: bool


@dataclass(frozen=True)
class TransitionResult:
    """The hand-over from step k to step k+1.

    For an instant switch, ``switch_*`` is where the two phase curves cross; with dual support
    it is the middle of the dual phase (load ratio s = 0.5). ``peak_velocity`` is the largest
    forward CoM speed between the two apexes; ``instant_switch_velocity`` the speed at the
    crossing of the two curves, the peak an instant switch would have.
    """

    from_step: int
    to_step: int
    switch_x: float
    switch_time_s: float
    switch_velocity: float
    switch_com_position: tuple[float, float, float]
    switch_com_velocity_y: float
    duration_s: float
    peak_velocity: float
    instant_switch_velocity: float
    dual_support: DualSupportResult | None = None
    quintic: QuinticResult | None = None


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
    min_friction_margin: float
    foothold_iterations: int = 1
    leg_length_range: tuple[float, float] = (float("nan"), float("nan"))
    min_com_terrain_clearance: float = float("nan")


@dataclass(frozen=True)
class Plan:
    """A solved plan.

    ``stances[k]`` is the single-support motion over foot k (time relative to apex k);
    ``phases`` the contact schedule in time order, which :meth:`sample` evaluates.
    """

    scenario: Scenario
    surface: PiecewiseLinearSurface
    steps: tuple[StepResult, ...]
    transitions: tuple[TransitionResult, ...]
    diagnostics: PlanDiagnostics
    stances: tuple[StanceMotion, ...] = field(repr=False)
    phases: tuple[Phase, ...] = field(repr=False)
    swings: tuple[Swing, ...] = field(default=(), repr=False)

    @property
    def terrain(self) -> Terrain | None:
        return self.scenario.terrain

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

    def sample_times(self, times: Sequence[float] | np.ndarray) -> Trajectory:
        """Evaluate the plan at arbitrary times in [0, duration]."""
        return sample_at(self, times, 0.0)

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
                    "contact_start_time": s.contact_start_time_s,
                    "contact_end_time": s.contact_end_time_s,
                    "normal": list(self.scenario.normal_of(s.index)),
                    "friction": self.scenario.friction_of(s.index),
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
                    "peak_velocity": t.peak_velocity,
                    "instant_switch_velocity": t.instant_switch_velocity,
                    "dual_support": None
                    if t.dual_support is None
                    else {
                        "start_time": t.dual_support.start_time_s,
                        "end_time": t.dual_support.end_time_s,
                        "start_x": t.dual_support.start_x,
                        "end_x": t.dual_support.end_x,
                        "duration": t.dual_support.duration_s,
                        "min_friction_margin": t.dual_support.min_friction_margin,
                        "max_internal_force": t.dual_support.max_internal_force,
                    },
                    "quintic": None
                    if t.quintic is None
                    else {
                        "window_start": t.quintic.window_start_s,
                        "window_end": t.quintic.window_end_s,
                        "max_moment_residual": t.quintic.max_moment_residual,
                        "realisable": t.quintic.realisable,
                    },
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
            "min_friction_margin": d.min_friction_margin,
            "foothold_iterations": d.foothold_iterations,
            "leg_length_range": list(d.leg_length_range),
            "min_com_terrain_clearance": d.min_com_terrain_clearance,
            "swings": [
                {
                    "step": w.step,
                    "side": w.side,
                    "lift_off_time": w.lift_off_time_s,
                    "touch_down_time": w.touch_down_time_s,
                    "start": list(w.start),
                    "end": list(w.end),
                    "lift_height": w.lift_height,
                    "peak_speed": w.peak_speed,
                    "min_clearance": w.min_clearance,
                }
                for w in self.swings
            ],
            "vertical_velocity_jumps": [
                {"step": j.step, "time": j.time_s, "x": j.x, "jump_vz": j.jump_vz}
                for j in d.vertical_velocity_jumps
            ],
        }
