"""The contact schedule, swings and transition results of a replanned plan
(``docs/method.md`` §8, §11).

The same records as a plan's (:mod:`footplan.planning.schedule`,
:mod:`footplan.planning.assemble`), for steps k … k+H keeping their indices: the motion starts
at the measured instant, stance k's time 0 is that instant (its curve is anchored at the
measured state), the other stances' time 0 their apexes. Step k keeps the plan's record of what
happened before the measured instant (when its contact and stance began; its apex, when the
CoM has passed it). The footholds keep the plan's earlier ones first, so that a step's index is
its row. The foot in the air at the measured instant is re-aimed in flight
(:mod:`footplan.motion.swing_retarget`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from footplan.contact.friction import FrictionSummary
from footplan.dynamics.pivot_bases import CHEBYSHEV_ORDER
from footplan.errors import SwingError
from footplan.motion.footholds import Footholds
from footplan.motion.plan_motion import PlanMotion
from footplan.motion.schedule import DualPhase, Phase, SinglePhase, quintic_coefficients
from footplan.motion.swing_path import Swing, lift_bump
from footplan.motion.swing_retarget import RetargetedSwing
from footplan.planning.replan_lateral import LateralReplan
from footplan.planning.replan_transition import Measured, SagittalReplan, step_position
from footplan.planning.swing import SwingSpec, plan_batch
from footplan.results.records import DualSupportResult, Plan, StepResult, TransitionResult
from footplan.scenario.model import Scenario, Side

RETARGET_POINTS = 161  # where a re-aimed swing's clearance and speed are checked


def replanned_steps(
    plan: Plan,
    sagittal: SagittalReplan,
    lateral: LateralReplan,
    *,
    sides: Sequence[Side],
    measured: Measured,
) -> tuple[StepResult, ...]:
    """The step results of the replan (the module docstring)."""
    k = sagittal.first
    at_k = step_position(plan, k)
    assert at_k is not None  # (the stance step: the replan starts in its single support)
    before = plan.steps[at_k]
    specs, origins, transitions = sagittal.specs, sagittal.origins_s, sagittal.transitions
    surface = plan.surface
    n = len(specs)
    stance_start = [before.stance_start_time_s] + [
        origins[i] + transitions[i - 1].handover.in_time_s for i in range(1, n)
    ]
    stance_end = [origins[i] + transitions[i].handover.out_time_s for i in range(n - 1)]
    stance_end.append(origins[-1])
    out = []
    for i, spec in enumerate(specs):
        if i == 0:
            contact_start = before.contact_start_time_s
        elif transitions[i - 1].handover.dual is not None:
            contact_start = stance_end[i - 1]
        else:
            contact_start = stance_start[i]
        if i == n - 1:
            contact_end = origins[i]
        elif transitions[i].handover.dual is not None:
            contact_end = stance_start[i + 1]
        else:
            contact_end = stance_end[i]
        y = lateral.foot_y[i]
        if i == 0:
            apex = lateral.first_apex_state
            stance = sagittal.stances[0]
            if apex is not None:
                apex_time = measured.time_s + stance.time_at(spec.x)
                apex_v, apex_y, apex_vy = stance.velocity_at(spec.x), apex[0], apex[1]
            else:  # the CoM passed it before the measured instant: the plan's apex
                apex_time, apex_v = before.apex_time_s, before.apex_velocity
                apex_y, apex_vy = before.apex_com_position[1], before.apex_com_velocity_y
            width = before.step_width
        else:
            apex_time, apex_v = origins[i], spec.apex_velocity
            apex_y, apex_vy = lateral.origin_state[i]
            width = lateral.step_width[i]
        assert spec.normal is not None and spec.friction is not None
        out.append(
            StepResult(
                index=k + i,
                side=sides[i],
                foot_position_world=(spec.x, y, spec.foot_z),
                normal=spec.normal,
                friction=spec.friction,
                y_solved=before.y_solved if i == 0 else lateral.solved[i],
                apex_time_s=apex_time,
                apex_velocity=apex_v,
                apex_com_position=(spec.x, apex_y, surface.height(spec.x)),
                apex_com_velocity_y=apex_vy,
                step_width=width,
                stance_start_time_s=stance_start[i],
                stance_end_time_s=stance_end[i],
                contact_start_time_s=contact_start,
                contact_end_time_s=contact_end,
                peak_com_speed_y=lateral.peaks[i][0],
            )
        )
    return tuple(out)


def replanned_motion(
    plan: Plan,
    sagittal: SagittalReplan,
    lateral: LateralReplan,
    steps: Sequence[StepResult],
    *,
    measured: Measured,
) -> PlanMotion:
    """The contact schedule from the measured instant, and the footholds (the plan's earlier
    ones first, then the replan's), without swings yet."""
    k = sagittal.first
    phases: list[Phase] = []
    for i, st in enumerate(steps):
        y = st.foot_position_world[1]
        if i == 0:
            lat = (measured.y - y, measured.velocity_y, 0.0)
            start = measured.time_s
        else:
            y_in, vy_in = lateral.in_state[i - 1]
            lat = (y_in - y, vy_in, sagittal.transitions[i - 1].handover.in_time_s)
            start = st.stance_start_time_s
        phases.append(
            SinglePhase(
                step=st.index,
                start_time_s=start,
                end_time_s=st.stance_end_time_s,
                apex_time_s=sagittal.origins_s[i],
                stance=sagittal.stances[i],
                foot_y=y,
                lateral_start=lat,
            )
        )
        if i < len(sagittal.transitions) and sagittal.transitions[i].handover.dual is not None:
            dual = sagittal.transitions[i].handover.dual
            assert dual is not None
            phases.append(
                DualPhase(
                    step=st.index,
                    start_time_s=st.stance_end_time_s,
                    end_time_s=st.stance_end_time_s + dual.duration,
                    motion=dual,
                    foot_y_trailing=y,
                    foot_y_leading=steps[i + 1].foot_position_world[1],
                    lateral_start=lateral.out_state[i],
                )
            )
    old = plan.motion.footholds
    # the replan's rows in one table: position, normal, friction, contact window
    rows = np.array(
        [
            (
                *s.foot_position_world,
                *s.normal,
                s.friction,
                s.contact_start_time_s,
                s.contact_end_time_s,
            )
            for s in steps
        ]
    )
    footholds = Footholds(
        position_world=np.concatenate((old.position_world[:k], rows[:, 0:3])),
        side=old.side[:k] + tuple(s.side for s in steps),
        normal=np.concatenate((old.normal[:k], rows[:, 3:6])),
        friction=np.concatenate((old.friction[:k], rows[:, 6])),
        contact_start_time_s=np.concatenate((old.contact_start_time_s[:k], rows[:, 7])),
        contact_end_time_s=np.concatenate((old.contact_end_time_s[:k], rows[:, 8])),
    )
    return replace(plan.motion, phases=tuple(phases), footholds=footholds, swings=())


def replanned_swings(
    plan: Plan,
    motion: PlanMotion,
    steps: Sequence[StepResult],
    scenario: Scenario,
    *,
    time_s: float,
) -> tuple[Swing, ...]:
    """The swings from the measured instant on: the foot in the air then, re-aimed at its new
    foothold and touch-down; the swings onto every later step; and the last one — beside the
    walk's last foothold, or, when the replan stops short of the walk's end, towards the
    plan's next foothold, landing as late after the replan's last apex as the plan had it."""
    k = steps[0].index
    n = len(steps)
    rows = motion.footholds
    specs: list[SwingSpec] = []
    in_flight = next((w for w in plan.swings if w.to_step == k + 1), None)
    if n > 1:
        first = steps[1]
        if in_flight is not None:
            specs.append(
                SwingSpec(
                    in_flight.from_step,
                    k + 1,
                    k + 1,
                    first.side,
                    in_flight.lift_off_time_s,
                    first.contact_start_time_s,
                    in_flight.start_position_world,
                    first.foot_position_world,
                )
            )
        elif k >= 1:
            p = rows.position_world[k - 1]
            specs.append(
                SwingSpec(
                    k - 1,
                    k + 1,
                    k + 1,
                    first.side,
                    float(rows.contact_end_time_s[k - 1]),
                    first.contact_start_time_s,
                    (float(p[0]), float(p[1]), float(p[2])),
                    first.foot_position_world,
                )
            )
    for i in range(2, n):
        a, b = steps[i - 2], steps[i]
        specs.append(
            SwingSpec(
                a.index,
                b.index,
                b.index,
                b.side,
                a.contact_end_time_s,
                b.contact_start_time_s,
                a.foot_position_world,
                b.foot_position_world,
            )
        )
    last, end_time = steps[-1], steps[-1].apex_time_s
    if n >= 2 and steps[-2].contact_end_time_s < end_time:
        a = steps[-2]
        after = step_position(plan, last.index + 1)
        later = None if after is None else plan.steps[after]
        if last.index == len(scenario.steps) - 1:
            x, _, z_last = last.foot_position_world
            y = a.foot_position_world[1]
            terrain = scenario.terrain
            z = float(terrain.height(x, y)) if terrain is not None else z_last
            specs.append(
                SwingSpec(
                    a.index,
                    None,
                    last.index,
                    a.side,
                    a.contact_end_time_s,
                    end_time,
                    a.foot_position_world,
                    (x, y, z),
                )
            )
        elif later is not None:
            at_last = step_position(plan, last.index)
            assert at_last is not None  # (the plan holds the step after it)
            shift = end_time - plan.steps[at_last].apex_time_s
            specs.append(
                SwingSpec(  # named by the last step of this plan: `later` is beyond it
                    a.index,
                    later.index,
                    last.index,
                    later.side,
                    a.contact_end_time_s,
                    max(later.contact_start_time_s + shift, end_time),
                    a.foot_position_world,
                    later.foot_position_world,
                )
            )
    swings = list(plan_batch(specs, scenario.terrain, scenario.swing))
    if swings and in_flight is not None and n > 1:
        swings[0] = _retarget(in_flight, swings[0], time_s, scenario)
    return tuple(swings)


def _retarget(old: Swing, new: Swing, time_s: float, scenario: Scenario) -> Swing:
    """The foot in the air at ``time_s`` on ``old``'s path, re-aimed at ``new``'s foothold and
    touch-down (:mod:`footplan.motion.swing_retarget`): the least lift that clears the
    terrain by ``swing.clearance`` away from where the foot is and from the new foothold, and
    the speed checked; ``old`` itself when its foothold and touch-down did not change."""
    moved = np.max(np.abs(np.subtract(new.end_position_world, old.end_position_world)))
    if moved < 1e-9 and abs(new.touch_down_time_s - old.touch_down_time_s) < 1e-9:
        return old
    settings = scenario.swing
    span = new.touch_down_time_s - time_s
    step = new.to_step if new.to_step is not None else -1
    p0, v0, a0 = (row[0] for row in old.state_at(np.array([time_s])))
    end = np.asarray(new.end_position_world)
    if span <= 0.0:
        raise SwingError(
            f"step {step}: the {new.side} foot would have to land at t = "
            f"{new.touch_down_time_s:.4f} s, before the replanning instant {time_s:.4f} s",
            step=step,
            shortfall_s=-span,
            remedy="replan earlier, or allow a timing adjustment",
        )
    quintic = tuple(
        tuple(
            float(c) for c in quintic_coefficients(span, (p0[i], v0[i], a0[i]), (end[i], 0.0, 0.0))
        )
        for i in range(3)
    )
    flat = RetargetedSwing(
        **{f: getattr(new, f) for f in Swing.__dataclass_fields__ if f != "lift_height"},
        lift_height=0.0,
        retarget_time_s=time_s,
        quintic=quintic,  # type: ignore[arg-type]
    )
    u = np.linspace(0.0, 1.0, RETARGET_POINTS)
    times = time_s + span * u
    pos, _, _ = flat.state_at(times)
    radius = settings.contact_radius
    free = (np.hypot(pos[:, 0] - p0[0], pos[:, 1] - p0[1]) > radius) & (
        np.hypot(pos[:, 0] - end[0], pos[:, 1] - end[1]) > radius
    )
    bump = lift_bump(u)[0]
    free &= bump > 1e-9
    lift, clearance = 0.0, float("nan")
    if free.any():
        terrain = scenario.terrain
        ground = (
            terrain.height(pos[free, 0], pos[free, 1])
            if terrain is not None
            else np.interp(pos[free, 0], [p0[0], end[0]], [p0[2], end[2]])
        )
        lift = max(0.0, float(np.max((ground + settings.clearance - pos[free, 2]) / bump[free])))
        clearance = float(np.min(pos[free, 2] + lift * bump[free] - ground))
    swing = replace(flat, lift_height=lift)
    _, vel, _ = swing.state_at(times)
    speed = float(np.max(np.linalg.norm(vel, axis=1)))
    if speed > settings.max_speed:
        raise SwingError(
            f"step {step}: the {new.side} foot, re-aimed in flight at t = {time_s:.4f} s from "
            f"({p0[0]:.3f}, {p0[1]:.3f}, {p0[2]:.3f}) to land on ({end[0]:.3f}, {end[1]:.3f}, "
            f"{end[2]:.3f}) at t = {new.touch_down_time_s:.4f} s, needs a foot speed of "
            f"{speed:.2f} m/s, above swing.max_speed = {settings.max_speed:.2f} m/s",
            step=step,
            shortfall_s=span * (speed / settings.max_speed - 1.0),
            remedy=f"allow swing.max_speed ≥ {speed:.2f} m/s, or fewer adjustments of step {step}",
        )
    return replace(swing, peak_speed=speed, min_clearance=clearance)


def transition_results(
    sagittal: SagittalReplan,
    lateral: LateralReplan,
    steps: Sequence[StepResult],
    motion: PlanMotion,
    *,
    friction: FrictionSummary,
) -> tuple[TransitionResult, ...]:
    """The transition results of the replan, as :mod:`footplan.planning.assemble` makes a
    plan's: the instant switch, or the middle of the dual phase (s = 1/2, a Chebyshev node)."""
    out = []
    for i, solve in enumerate(sagittal.transitions):
        a, b = steps[i], steps[i + 1]
        h = solve.handover
        peak = max(h.out_velocity, h.in_velocity)
        y0, vy0 = lateral.out_state[i]
        dual = None
        if h.dual is None:
            t_sw = sagittal.origins_s[i] + h.out_time_s
            state = (h.out_x, h.out_velocity, y0, vy0)
        else:
            t0 = a.stance_end_time_s
            t_sw = t0 + 0.5 * h.dual.duration
            _, (x, vx, _, y, vy, _) = h.dual.node_kinematics(
                y0, vy0, a.foot_position_world[1], b.foot_position_world[1]
            )
            mid = CHEBYSHEV_ORDER // 2
            state = (float(x[mid]), float(vx[mid]), float(y[mid]), float(vy[mid]))
            peak = max(peak, float(vx.max()))
            dual = DualSupportResult(
                start_time_s=t0,
                end_time_s=t0 + h.dual.duration,
                start_x=h.out_x,
                end_x=h.in_x,
                min_friction_margin=friction.dual_min_margin.get(a.index, float("nan")),
                max_internal_force=friction.dual_max_internal.get(a.index, 0.0),
            )
        out.append(
            TransitionResult(
                from_step=a.index,
                to_step=b.index,
                switch_x=state[0],
                switch_time_s=t_sw,
                switch_velocity=state[1],
                switch_com_position=(state[0], state[2], motion.surface.height(state[0])),
                switch_com_velocity_y=state[3],
                duration_s=b.apex_time_s - a.apex_time_s,
                peak_velocity=peak,
                instant_switch_velocity=solve.instant_velocity,
                dual_support=dual,
            )
        )
    return tuple(out)
