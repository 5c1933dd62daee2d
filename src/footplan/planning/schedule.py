"""The contact schedule of a solved plan: step results, phases, contact windows, footholds
(``docs/method.md`` §8).

Foot k stands alone from hand-over k−1 to hand-over k (its stance); during a dual phase both
feet touch. A foot's *contact* runs from the start of the hand-over onto it (the dual phase or
the quintic blend window, else the switch) to the end of the hand-over off it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from footplan.dynamics.surface import ComSurface
from footplan.motion.footholds import Footholds
from footplan.motion.plan_motion import PlanMotion
from footplan.motion.schedule import DualPhase, Phase, SinglePhase
from footplan.planning.curves import Timeline
from footplan.planning.lateral import LateralSolution
from footplan.planning.quintic_blend import Window, blend_transitions
from footplan.results.records import QuinticResult, StepResult
from footplan.scenario.model import Scenario


@dataclass(frozen=True)
class Schedule:
    """The step results, the motion (without swings yet) and the quintic blends' measurement."""

    steps: tuple[StepResult, ...]
    motion: PlanMotion
    quintic: dict[int, QuinticResult]


def contact_schedule(
    scenario: Scenario,
    surface: ComSurface,
    timeline: Timeline,
    lateral: LateralSolution,
    *,
    quintic_windows: dict[int, Window],
) -> Schedule:
    """Steps, phases and footholds of a plan whose timeline and lateral placement are solved."""
    steps = _step_results(scenario, surface, timeline, lateral, quintic_windows=quintic_windows)
    footholds = Footholds(
        position_world=np.array([s.foot_position_world for s in steps]),
        side=tuple(s.side for s in steps),
        normal=np.array([s.normal for s in steps]),
        friction=np.array([s.friction for s in steps]),
        contact_start_time_s=np.array([s.contact_start_time_s for s in steps]),
        contact_end_time_s=np.array([s.contact_end_time_s for s in steps]),
    )
    motion = PlanMotion(
        surface=surface,
        phases=_phases(steps, timeline, lateral),
        footholds=footholds,
        swings=(),
        mass=scenario.mass,
        gravity=scenario.gravity,
        legs=scenario.legs,
        terrain=scenario.terrain,
    )
    phases, quintic = blend_transitions(motion, quintic_windows)
    return Schedule(steps, replace(motion, phases=phases), quintic)


def _step_results(
    scenario: Scenario,
    surface: ComSurface,
    timeline: Timeline,
    lateral: LateralSolution,
    *,
    quintic_windows: dict[int, Window],
) -> tuple[StepResult, ...]:
    handovers, apex = timeline.handovers, timeline.apex_times_s
    n = len(scenario.steps)
    stance_start = [apex[k] + handovers[k - 1].in_time_s if k else 0.0 for k in range(n)]
    stance_end = [apex[k] + handovers[k].out_time_s if k < n - 1 else apex[k] for k in range(n)]
    out = []
    for k, st in enumerate(scenario.steps):
        lat = lateral.steps[k]
        if k == 0:
            start = 0.0
        elif handovers[k - 1].dual is not None:
            start = stance_end[k - 1]
        elif k - 1 in quintic_windows:
            start = quintic_windows[k - 1][0]
        else:
            start = stance_start[k]
        if k == n - 1:
            end = apex[k]
        elif handovers[k].dual is not None:
            end = stance_start[k + 1]
        elif k in quintic_windows:
            end = quintic_windows[k][1]
        else:
            end = stance_end[k]
        out.append(
            StepResult(
                index=k,
                side=lateral.sides[k],
                foot_position_world=(st.x, lat.foot_y, st.foot_z),
                normal=scenario.normal_of(k),
                friction=scenario.friction_of(k),
                y_solved=lat.solved,
                apex_time_s=apex[k],
                apex_velocity=st.apex_velocity,
                apex_com_position=(st.x, lat.apex_com_y, surface.height(st.x)),
                apex_com_velocity_y=lat.apex_com_vy,
                step_width=lat.step_width,
                stance_start_time_s=stance_start[k],
                stance_end_time_s=stance_end[k],
                contact_start_time_s=start,
                contact_end_time_s=end,
                peak_com_speed_y=lat.peak_com_speed_y,
            )
        )
    return tuple(out)


def _phases(
    steps: Sequence[StepResult], timeline: Timeline, lateral: LateralSolution
) -> tuple[Phase, ...]:
    """Single support on every foot, and the dual phase after it where there is one."""
    handovers = timeline.handovers
    phases: list[Phase] = []
    for k, st in enumerate(steps):
        foot_y = st.foot_position_world[1]
        if k == 0:
            lat = (lateral.steps[0].apex_com_y - foot_y, lateral.steps[0].apex_com_vy, 0.0)
        else:
            y_in, vy_in = lateral.in_state[k - 1]
            lat = (y_in - foot_y, vy_in, handovers[k - 1].in_time_s)
        phases.append(
            SinglePhase(
                step=k,
                start_time_s=st.stance_start_time_s,
                end_time_s=st.stance_end_time_s,
                apex_time_s=st.apex_time_s,
                stance=timeline.stances[k],
                foot_y=foot_y,
                lateral_start=lat,
            )
        )
        dual = handovers[k].dual if k < len(handovers) else None
        if dual is not None:
            start = st.stance_end_time_s
            phases.append(
                DualPhase(
                    step=k,
                    start_time_s=start,
                    end_time_s=start + dual.duration,
                    motion=dual,
                    foot_y_trailing=foot_y,
                    foot_y_leading=steps[k + 1].foot_position_world[1],
                    lateral_start=lateral.out_state[k],
                )
            )
    return tuple(phases)
