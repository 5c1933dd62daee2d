"""The replan's shortcuts against the reference paths they replace (``docs/method.md`` §3,
§11): the vertical-velocity jumps swept over the kinks in the stances' range only, and a
stance whose two hand-overs were kept taken from the plan as it is."""

from __future__ import annotations

import copy
import itertools
from functools import cache

import pytest

import footplan
from footplan.dynamics.exact_curve import ExactCurve, join_exact_curves
from footplan.motion.plan_motion import PlanMotion
from footplan.motion.schedule import DualPhase, SinglePhase
from footplan.planning.assemble import velocity_jumps
from footplan.results.records import VelocityJump
from footplan.scenario.generators import rough_blocks
from footplan.scenario.schema import DEFAULT_SCENARIO


@cache
def walk(kinked: bool, dual: bool, steps: int = 0) -> footplan.Plan:
    data = copy.deepcopy(rough_blocks(steps, 2012) if steps else DEFAULT_SCENARIO)
    if kinked:
        data["com_surface"] = {"allow_impulses": True}
    data["dual_support"] = {"enabled": dual}
    return footplan.plan(footplan.scenario_from_dict(data))


def replanned(plan: footplan.Plan, step: int, dvx: float, *, horizon: int | None = 3):
    s = plan.steps[step]
    t = s.stance_start_time_s + 0.75 * (s.stance_end_time_s - s.stance_start_time_s)
    tr = plan.sample_times([t])
    com = (
        float(tr.com_position[0, 0]),
        float(tr.com_velocity[0, 0]) + dvx,
        float(tr.com_position[0, 1]),
        float(tr.com_velocity[0, 1]) + 0.01,
    )
    return footplan.replan(plan, time_s=t, com_state=com, horizon=horizon, contacts=False)


def reference_jumps(motion: PlanMotion) -> tuple[VelocityJump, ...]:
    """The sweep before the range cut: every kink of the whole surface, each given to the
    first stance that does not end before it — the reference the fast sweep must reproduce
    exactly."""
    surface = motion.surface
    kinks = set(surface.kinks)
    if not kinks:
        return ()
    xs = surface.breakpoints_x
    slopes = [surface.segment(i).slope for i in range(surface.segment_count)]
    ends = [surface.segment(i).slope_end for i in range(surface.segment_count)]
    singles = [p for p in motion.phases if isinstance(p, SinglePhase)]
    out = []
    k = 0
    for i in sorted(kinks):
        while k < len(singles) - 1 and xs[i] >= singles[k].stance.x_high:
            k += 1
        ph = singles[k]
        if ph.stance.x_low <= xs[i] <= ph.stance.x_high:
            v = ph.stance.velocity_at(xs[i])
            t = ph.apex_time_s + ph.stance.time_at(xs[i])
            jump = (slopes[i] - ends[i - 1]) * v
            out.append(VelocityJump(step=ph.step, phase="single", time_s=t, x=xs[i], jump_vz=jump))
    for ph in motion.phases:
        if not isinstance(ph, DualPhase):
            continue
        for before, piece in itertools.pairwise(ph.motion.pieces):
            i = piece.basis.segment.number
            if i in kinks:
                assert piece.boundary is not None
                rates = piece.boundary[1]
                v = sum(r * c for r, c in zip(rates, before.sagittal, strict=True))
                jump = (slopes[i] - ends[i - 1]) * v
                t = ph.start_time_s + piece.time_start
                out.append(
                    VelocityJump(step=ph.step, phase="dual", time_s=t, x=xs[i], jump_vz=jump)
                )
    return tuple(sorted(out, key=lambda j: j.time_s))


@pytest.mark.parametrize("dual", [False, True])
@pytest.mark.parametrize("horizon", [1, 3, None])
def test_the_jumps_of_a_replan_are_the_reference_sweeps(dual, horizon):
    plan = walk(True, dual, 12)
    assert velocity_jumps(plan.motion) == reference_jumps(plan.motion)
    assert plan.diagnostics.vertical_velocity_jumps
    for step in (0, 4, 9):
        result = replanned(plan, step, 0.04, horizon=horizon)
        jumps = result.diagnostics.vertical_velocity_jumps
        assert jumps  # a kinked walk: the range cut must keep the kinks the replan crosses
        assert jumps == reference_jumps(result.motion)
        # nothing before the replanning instant, nothing after its last apex
        assert result.replanned_from is not None
        assert min(j.time_s for j in jumps) >= result.replanned_from.time_s
        assert max(j.time_s for j in jumps) <= result.duration_s


def test_a_blended_surface_has_no_jumps():
    plan = walk(False, True)
    assert velocity_jumps(plan.motion) == reference_jumps(plan.motion) == ()


@pytest.mark.parametrize(("kinked", "dual"), [(True, True), (True, False), (False, True)])
@pytest.mark.parametrize("dvx", [0.0, 0.05])
def test_a_stance_between_kept_hand_overs_is_the_plans_restricted_and_joined(kinked, dual, dvx):
    plan = walk(kinked, dual)
    result = replanned(plan, 2, dvx, horizon=4)
    planned = {s.index: c for s, c in zip(plan.steps, plan.stances, strict=True)}
    transitions = {t.from_step: t for t in result.transitions}
    shared = 0
    for s, stance in zip(result.steps, result.stances, strict=True):
        own = planned.get(s.index)
        if s.index <= 2 or stance is not own:
            continue  # the steps before the replan (history), or rebuilt from new curves
        shared += 1
        assert isinstance(own, ExactCurve)
        left = own.restricted(own.x_low, own.foot_x)
        right = own.restricted(own.foot_x, own.x_high)
        assert join_exact_curves(left, right).pieces == own.pieces
        # ... and it spans the replan's own hand-overs onto and off it
        into, off = transitions[s.index - 1], transitions[s.index]
        assert own.x_low == (into.dual_support.end_x if into.dual_support else into.switch_x)
        assert own.x_high == (off.dual_support.start_x if off.dual_support else off.switch_x)
    # the stances of steps k+2 … k+3 sit between two kept hand-overs (an unadjusted push)
    assert shared == 2
