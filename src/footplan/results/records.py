"""What :func:`footplan.plan` returns: per-step and per-transition results, diagnostics, and the
motion they come from (sampled by :meth:`Plan.sample`). ``plan.json`` uses these field names
(:mod:`footplan.io.plan_json`)."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from footplan.dynamics.stance_motion import StanceMotion
from footplan.dynamics.surface import ComSurface
from footplan.motion.plan_motion import PlanMotion
from footplan.motion.schedule import Phase
from footplan.motion.swing_path import Swing
from footplan.results.replanning import Adjustment, ReplanOrigin
from footplan.results.sampling import (
    CHUNK_SAMPLES,
    check_sample_count,
    sample_chunks,
    sample_motion,
    sample_times,
)
from footplan.results.trajectory import Trajectory
from footplan.scenario.model import Scenario, Side
from footplan.terrain import Terrain

Point = tuple[float, float, float]


@dataclass(frozen=True, kw_only=True)
class StepResult:
    """Step k: its foothold (world frame, m) with its contact normal and μ, its side, the apex
    keyframe, and the stance (single support) and contact intervals (absolute times, s)."""

    index: int
    side: Side
    foot_position_world: Point
    normal: Point
    friction: float
    y_solved: bool
    apex_time_s: float
    apex_velocity: float
    apex_com_position: Point
    apex_com_velocity_y: float
    step_width: float | None
    stance_start_time_s: float
    stance_end_time_s: float
    contact_start_time_s: float
    contact_end_time_s: float
    peak_com_speed_y: float


@dataclass(frozen=True, kw_only=True)
class DualSupportResult:
    """The dual-support phase of a transition (times absolute, x of the CoM), the least friction
    margin (N) of a loaded foot in it (≥ 5 % of M·g, ``docs/method.md`` §6.2) and its largest
    |internal force| (N) at the checked samples."""

    start_time_s: float
    end_time_s: float
    start_x: float
    end_x: float
    min_friction_margin: float
    max_internal_force: float

    @property
    def duration_s(self) -> float:
        return self.end_time_s - self.start_time_s


@dataclass(frozen=True, kw_only=True)
class QuinticResult:
    """The demo code's quintic blend over [window_start, window_end] (comparison model).

    ``max_moment_residual`` (N·m) is the largest moment about the CoM that no pair of point
    forces at the two footholds can produce; ``realisable`` is whether it stays below 1e-6 N·m.
    """

    window_start_s: float
    window_end_s: float
    max_moment_residual: float
    realisable: bool


@dataclass(frozen=True, kw_only=True)
class TransitionResult:
    """The hand-over from step k to step k+1.

    For an instant switch, ``switch_*`` is where the two phase curves cross; with dual support
    it is the middle of the dual phase (load ratio s = 0.5). ``peak_velocity`` is the largest
    forward CoM speed between the two apexes; ``instant_switch_velocity`` the speed at the
    crossing of the two curves, the peak an instant switch would have. ``duration_s`` runs from
    apex k to apex k+1.
    """

    from_step: int
    to_step: int
    switch_x: float
    switch_time_s: float
    switch_velocity: float
    switch_com_position: Point
    switch_com_velocity_y: float
    duration_s: float
    peak_velocity: float
    instant_switch_velocity: float
    dual_support: DualSupportResult | None = None
    quintic: QuinticResult | None = None


@dataclass(frozen=True, kw_only=True)
class VelocityJump:
    """ż jumps by (a₂ − a₁)·ẋ where the CoM crosses a surface kink at ``x`` (an impulsive
    vertical force), at ``time_s`` during the ``phase`` ("single" or "dual") of ``step`` (the
    trailing step in dual support)."""

    step: int
    phase: str
    time_s: float
    x: float
    jump_vz: float


@dataclass(frozen=True, kw_only=True)
class PlanDiagnostics:
    """How the plan was made and what it checked: method and time step, compute time and stage
    timings (s), the vertical-velocity jumps at surface kinks, the largest lateral apex speed
    (m/s), the least friction margin μ f_n − ‖f_t‖ (N) of a loaded foot (one carrying at least
    5 % of M·g: the defined zero of an unloading foot is left out) and the largest ‖f_t‖/f_n of
    any foot in contact (the μ the plan uses; its limit where a foot unloads included), each with
    its time (s), step and foot side (``docs/method.md`` §6.2), the number of plans the terrain
    footholds took, the leg-length range in contact (m), the least CoM height above the terrain
    (m), the blend width of every interior corner of the CoM surface (m), and the least and
    largest vertical load (g + z̈)/g with their times (s) and steps (-1: not checked)."""

    method: str
    time_step_s: float | None
    compute_time_s: float
    timings_s: dict[str, float]
    vertical_velocity_jumps: tuple[VelocityJump, ...]
    max_lateral_apex_speed: float
    min_friction_margin: float
    min_friction_margin_time_s: float = float("nan")
    min_friction_margin_step: int = -1
    min_friction_margin_foot: str = ""
    required_friction: float = float("nan")
    required_friction_time_s: float = float("nan")
    required_friction_step: int = -1
    required_friction_foot: str = ""
    foothold_iterations: int = 1
    leg_length_range: tuple[float, float] = (float("nan"), float("nan"))
    min_com_terrain_clearance: float = float("nan")
    blend_widths: tuple[float, ...] = ()
    min_load: float = float("nan")
    min_load_time_s: float = float("nan")
    min_load_step: int = -1
    max_load: float = float("nan")
    max_load_time_s: float = float("nan")
    max_load_step: int = -1


@dataclass(frozen=True, kw_only=True)
class Plan:
    """A solved plan.

    ``stances[i]`` is the single-support motion over the foot of ``steps[i]`` (time relative
    to its apex); ``motion`` the contact schedule, footholds and swings, which :meth:`sample`
    evaluates. A plan made by :func:`footplan.replan` starts at ``replanned_from.time_s``
    during the stance of step ``replanned_from.step``: the steps, transitions and stances
    before it are the replanned plan's (``steps[i].index == i`` always), that stance's time
    is relative to the replanning instant, and ``adjustments`` lists what the replan changed
    (``docs/method.md`` §11).
    """

    scenario: Scenario
    steps: tuple[StepResult, ...]
    transitions: tuple[TransitionResult, ...]
    diagnostics: PlanDiagnostics
    motion: PlanMotion = field(repr=False)
    stances: tuple[StanceMotion, ...] = field(repr=False)
    replanned_from: ReplanOrigin | None = None
    adjustments: tuple[Adjustment, ...] = ()

    @property
    def surface(self) -> ComSurface:
        return self.motion.surface

    @property
    def phases(self) -> tuple[Phase, ...]:
        return self.motion.phases

    @property
    def swings(self) -> tuple[Swing, ...]:
        return self.motion.swings

    @property
    def terrain(self) -> Terrain | None:
        return self.scenario.terrain

    @property
    def duration_s(self) -> float:
        """The time of the last apex (s; absolute, like every time of a plan)."""
        return self.steps[-1].apex_time_s

    @property
    def start_time_s(self) -> float:
        """When the plan's motion starts: 0 (apex 0), or the replanning instant."""
        return self.motion.phases[0].start_time_s

    @property
    def method(self) -> str:
        return self.diagnostics.method

    def sample(self, rate_hz: float = 1000.0) -> Trajectory:
        """CoM, forces and feet at ``rate_hz`` from the start (apex 0, or the replanning
        instant) to the last apex (included)."""
        check_sample_count(self.duration_s, rate_hz, start_s=self.start_time_s)
        times = sample_times(self.duration_s, rate_hz, start_s=self.start_time_s)
        return sample_motion(self.motion, times, rate_hz)

    def sample_chunks(
        self, rate_hz: float = 1000.0, *, chunk_samples: int = CHUNK_SAMPLES
    ) -> Iterator[Trajectory]:
        """:meth:`sample` in consecutive chunks of at most ``chunk_samples`` (+1) rows, for
        writing long plans in memory independent of their length. Checks the sample cap
        (:class:`~footplan.errors.SampleLimitError`) before the first chunk."""
        check_sample_count(self.duration_s, rate_hz, start_s=self.start_time_s)
        return sample_chunks(
            self.motion,
            rate_hz,
            start_s=self.start_time_s,
            end_s=self.duration_s,
            chunk_samples=chunk_samples,
        )

    def sample_times(self, times: Sequence[float] | NDArray[np.float64]) -> Trajectory:
        """Evaluate the plan at arbitrary times in [start_time_s, duration_s]."""
        return sample_motion(self.motion, times, 0.0)
