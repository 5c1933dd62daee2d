"""The last stage: the plan's transition results, diagnostics and vertical-velocity jumps
(``docs/method.md`` §3, §6), assembled into a :class:`~footplan.results.records.Plan`."""

from __future__ import annotations

import bisect
import itertools
from dataclasses import dataclass

import numpy as np

from footplan.contact.friction import FrictionSummary, friction_diagnostics
from footplan.contact.vertical_load import LoadSummary
from footplan.dynamics.pivot_bases import CHEBYSHEV_ORDER
from footplan.motion.kinematics import kinematics_at
from footplan.motion.plan_motion import PlanMotion
from footplan.motion.schedule import DualPhase, SinglePhase
from footplan.planning.curves import Timeline
from footplan.planning.lateral import LateralSolution
from footplan.planning.transition import Switch
from footplan.results.records import (
    DualSupportResult,
    Plan,
    PlanDiagnostics,
    QuinticResult,
    StepResult,
    TransitionResult,
    VelocityJump,
)
from footplan.scenario.model import Scenario

QUINTIC_PEAK_POINTS = 65


@dataclass(frozen=True)
class ContactChecks:
    """What the contact checks found: the friction summary, the leg-length range in contact
    (m), the least CoM height above the terrain (m) and the vertical load's extremes; NaN
    where nothing was checked."""

    friction: FrictionSummary
    leg_length_range: tuple[float, float]
    min_com_terrain_clearance: float
    load: LoadSummary

    @classmethod
    def skipped(cls) -> ContactChecks:
        nan = float("nan")
        return cls(FrictionSummary(nan), (nan, nan), nan, LoadSummary.unchecked())


@dataclass(frozen=True)
class SolvedStages:
    """The records of the stages, as :func:`assemble_plan` needs them."""

    scenario: Scenario
    switches: tuple[Switch, ...]
    timeline: Timeline
    lateral: LateralSolution
    steps: tuple[StepResult, ...]
    motion: PlanMotion
    quintic: dict[int, QuinticResult]
    checks: ContactChecks


def assemble_plan(
    stages: SolvedStages, *, method: str, time_step_s: float, timings_s: dict[str, float]
) -> Plan:
    """The plan of the solved ``stages`` (its ``compute_time_s`` is the stages' sum: the
    pipeline then sets the whole time)."""
    n = len(stages.steps)
    transitions = tuple(_transition_result(stages, k) for k in range(n - 1))
    diagnostics = PlanDiagnostics(
        method=method,
        time_step_s=time_step_s if method == "paper" else None,
        compute_time_s=sum(timings_s.values()),
        timings_s=dict(timings_s),
        vertical_velocity_jumps=velocity_jumps(stages.motion),
        max_lateral_apex_speed=max(abs(s.apex_com_vy) for s in stages.lateral.steps[1:]),
        **friction_diagnostics(stages.checks.friction),
        leg_length_range=stages.checks.leg_length_range,
        min_com_terrain_clearance=stages.checks.min_com_terrain_clearance,
        blend_widths=stages.motion.surface.widths,
        min_load=stages.checks.load.min_load,
        min_load_time_s=stages.checks.load.min_time_s,
        min_load_step=stages.checks.load.min_step,
        max_load=stages.checks.load.max_load,
        max_load_time_s=stages.checks.load.max_time_s,
        max_load_step=stages.checks.load.max_step,
    )
    return Plan(
        scenario=stages.scenario,
        steps=stages.steps,
        transitions=transitions,
        diagnostics=diagnostics,
        motion=stages.motion,
        stances=stages.timeline.stances,
    )


def _transition_result(stages: SolvedStages, k: int) -> TransitionResult:
    a, b = stages.steps[k], stages.steps[k + 1]
    sw, h = stages.switches[k], stages.timeline.handovers[k]
    lateral, friction = stages.lateral, stages.checks.friction
    quintic = stages.quintic.get(k)
    dual = None
    peak = max(h.out_velocity, h.in_velocity)
    if h.dual is None:
        t_sw = a.apex_time_s + sw.out_time_s
        y_sw, vy_sw = lateral.out_state[k]
        state = (sw.x, sw.velocity, y_sw, vy_sw)
    else:
        t0 = a.stance_end_time_s
        t_sw = t0 + 0.5 * h.dual.duration
        y0, vy0 = lateral.out_state[k]
        _, (x, vx, _, y, vy, _) = h.dual.node_kinematics(
            y0, vy0, a.foot_position_world[1], b.foot_position_world[1]
        )
        mid = CHEBYSHEV_ORDER // 2  # u = 1/2 is a node for an even order
        state = (float(x[mid]), float(vx[mid]), float(y[mid]), float(vy[mid]))
        peak = max(peak, float(np.max(vx)))
        dual = DualSupportResult(
            start_time_s=t0,
            end_time_s=t0 + h.dual.duration,
            start_x=h.out_x,
            end_x=h.in_x,
            min_friction_margin=friction.dual_min_margin.get(k, float("nan")),
            max_internal_force=friction.dual_max_internal.get(k, 0.0),
        )
    if quintic is not None:
        motion = stages.motion
        times = np.linspace(quintic.window_start_s, quintic.window_end_s, QUINTIC_PEAK_POINTS)
        phases = motion.phases_between(quintic.window_start_s, quintic.window_end_s)
        velocity = kinematics_at(motion.surface, phases, times).velocity
        peak = max(peak, float(np.max(velocity[:, 0])))
    z_sw = stages.motion.surface.height(state[0])
    return TransitionResult(
        from_step=k,
        to_step=k + 1,
        switch_x=state[0],
        switch_time_s=t_sw,
        switch_velocity=state[1],
        switch_com_position=(state[0], state[2], z_sw),
        switch_com_velocity_y=state[3],
        duration_s=b.apex_time_s - a.apex_time_s,
        peak_velocity=peak,
        instant_switch_velocity=sw.velocity,
        dual_support=dual,
        quintic=quintic,
    )


def velocity_jumps(motion: PlanMotion) -> tuple[VelocityJump, ...]:
    """ż jumps (a_right − a_left)·ẋ at every surface kink the CoM crosses (``docs/method.md``
    §3), in single support and during dual phases alike, in time order.

    A single-support phase crosses the kinks within its x range; a dual phase crosses one where
    each of its pieces after the first begins (the phase map found the crossing time there).
    Stances are ordered in x and so are kinks: one merged sweep over the kinks within the
    stances' x range (a replan's motion covers a few steps of a long surface), linear in their
    number; the slope jump at boundary i is piece i's slope at its start minus piece i−1's at
    its end.
    """
    surface = motion.surface
    kinks = surface.kinks
    if not kinks:
        return ()  # a blended surface: h is C¹, ż never jumps
    xs = surface.breakpoints_x
    pieces = surface.pieces
    singles = [p for p in motion.phases if isinstance(p, SinglePhase)]
    jumps: list[VelocityJump] = []
    if singles:
        x_of = xs.__getitem__
        first = bisect.bisect_left(kinks, singles[0].stance.x_low, key=x_of)
        last = bisect.bisect_right(kinks, singles[-1].stance.x_high, key=x_of)
        k = 0
        for i in kinks[first:last]:
            xb = xs[i]
            while k < len(singles) - 1 and xb >= singles[k].stance.x_high:
                k += 1
            stance = singles[k].stance
            if not stance.x_low <= xb <= stance.x_high:
                continue
            v = stance.velocity_at(xb)
            time_s = singles[k].apex_time_s + stance.time_at(xb)
            jump = (pieces[i].slope - pieces[i - 1].slope_end) * v
            jumps.append(
                VelocityJump(
                    step=singles[k].step, phase="single", time_s=time_s, x=xb, jump_vz=jump
                )
            )
    kink_set: set[int] | None = None
    for ph in motion.phases:
        if not isinstance(ph, DualPhase):
            continue
        if kink_set is None:
            kink_set = set(kinks)
        for before, piece in itertools.pairwise(ph.motion.pieces):
            assert piece.boundary is not None  # every piece after the first has its crossing
            i = piece.basis.segment.number
            if i not in kink_set:
                continue
            _, rates_before, _, _ = piece.boundary  # the solutions' rates there, before it
            v = sum(r * c for r, c in zip(rates_before, before.sagittal, strict=True))
            time_s = ph.start_time_s + piece.time_start
            jump = (pieces[i].slope - pieces[i - 1].slope_end) * v
            jumps.append(
                VelocityJump(step=ph.step, phase="dual", time_s=time_s, x=xs[i], jump_vz=jump)
            )
    return tuple(sorted(jumps, key=lambda j: j.time_s))
