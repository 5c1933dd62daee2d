"""The replan's shortcuts against the reference paths they replace (``docs/method.md`` §3,
§11): the vertical-velocity jumps swept over the kinks in the stances' range only, a stance
whose two hand-overs were kept taken from the plan as it is, and the plan's parts read by
step index instead of by scanning the whole plan."""

from __future__ import annotations

import copy
import itertools
from functools import cache

import numpy as np
import pytest

import footplan
from footplan.dynamics.exact_curve import ExactCurve, join_exact_curves
from footplan.errors import round_down
from footplan.motion.plan_motion import PlanMotion
from footplan.motion.schedule import DualPhase, SinglePhase
from footplan.planning.assemble import velocity_jumps
from footplan.planning.lateral import sides
from footplan.planning.recovery import (
    TouchdownTooSoonError,
    _landing_in_time,
    _shorten,
    measured_curve,
)
from footplan.planning.replan import _plan_specs, _sides, _stance_step
from footplan.planning.replan_transition import (
    Context,
    Measured,
    PlannedStep,
    plan_side,
    planned_first_duration,
    planned_steps,
    solve_first,
    step_position,
)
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


def _reference_sides(plan: footplan.Plan, k: int, count: int) -> tuple[str, ...]:
    """The sides as read before the index look-ups: every step of the plan and scenario."""
    results = {s.index: s.side for s in plan.steps}
    every = sides(plan.scenario.steps, plan.scenario.lateral)
    if k in results and results[k] != every[k]:
        every = tuple(results[k] if (j - k) % 2 == 0 else every[k] for j in range(len(every)))
    return tuple(results.get(j, every[j]) for j in range(k, k + count + 1))


def _reference_planned(plan: footplan.Plan, steps: range) -> dict[int, tuple]:
    """What planned_steps gives, read by scanning every phase, step and transition."""
    singles = {ph.step: ph for ph in plan.phases if isinstance(ph, SinglePhase)}
    duals = {ph.step: ph for ph in plan.phases if isinstance(ph, DualPhase)}
    stances = {s.index: c for s, c in zip(plan.steps, plan.stances, strict=True)}
    transitions = {t.from_step: t for t in plan.transitions}
    out = {}
    for j in steps:
        if j not in stances:
            continue
        curve, nxt, tr = stances[j], stances.get(j + 1), transitions.get(j)
        own = curve if isinstance(curve, ExactCurve) and curve.anchor_x == curve.foot_x else None
        h = None
        if tr is not None and nxt is not None and j in singles and j + 1 in singles:
            a, b = singles[j], singles[j + 1]
            h = (
                a.end_time_s - a.apex_time_s,
                curve.pieces[-1].x_end,
                b.start_time_s - b.apex_time_s,
                nxt.pieces[0].x_start,
                duals[j].motion if j in duals else None,
            )
        start = duals[j].start_time_s if j in duals else None
        out[j] = (own, h, None if tr is None else tr.switch_time_s, start)
    return out


def _read(parts: dict[int, PlannedStep]) -> dict[int, tuple]:
    out = {}
    for j, p in parts.items():
        h = p.handover
        hand = None if h is None else (h.out_time_s, h.out_x, h.in_time_s, h.in_x, h.dual)
        out[j] = (p.stance, hand, p.switch_time_s, p.dual_start_s)
    return out


@pytest.mark.parametrize(("kinked", "dual"), [(True, True), (True, False), (False, True)])
def test_the_index_look_ups_read_what_scanning_the_plan_reads(kinked, dual):
    plan = walk(kinked, dual)
    n = len(plan.scenario.steps)
    again = replanned(plan, 2, 0.03, horizon=2)  # a replanned plan: history, then 3 steps
    twice = replanned(again, 3, 0.0, horizon=None)
    for p in (plan, again, twice):
        indices = [s.index for s in p.steps]
        for j in range(-1, n + 1):
            expected = indices.index(j) if j in indices else None
            assert step_position(p, j) == expected
        for k in range(p.replanned_from.step if p.replanned_from else 0, n - 1):
            for count in range(1, n - k):
                assert _sides(p, k, count) == _reference_sides(p, k, count)
            steps = range(k, min(k + 4, n))
            got, ref = _read(planned_steps(p, steps)), _reference_planned(p, steps)
            assert got.keys() == ref.keys()
            for j in got:
                assert got[j][0] is ref[j][0] and got[j][2:] == ref[j][2:]
                assert (got[j][1] is None) == (ref[j][1] is None)
                if got[j][1] is not None:
                    assert got[j][1][:4] == ref[j][1][:4] and got[j][1][4] is ref[j][1][4]


@pytest.mark.parametrize(("kinked", "dual"), [(True, True), (True, False), (False, True)])
def test_a_side_of_a_plans_stance_is_its_restriction(kinked, dual):
    plan = walk(kinked, dual)
    checked = 0
    for own in plan.stances[1:-1]:
        assert isinstance(own, ExactCurve)
        for lo, hi in ((own.x_low, own.foot_x), (own.foot_x, own.x_high)):
            fast, cut = plan_side(own, lo, hi), own.restricted(lo, hi)
            assert fast.pieces == cut.pieces and fast.pieces != own.pieces  # (a side only)
            checked += 1
        # any other range is cut as before
        mid = 0.5 * (own.x_low + own.foot_x)
        assert plan_side(own, mid, own.foot_x).pieces == own.restricted(mid, own.foot_x).pieces
    assert checked == 2 * (len(plan.stances) - 2)


@pytest.mark.parametrize(("kinked", "dual"), [(True, True), (False, True)])
def test_the_footholds_of_a_replan_are_its_steps_rows(kinked, dual):
    plan = walk(kinked, dual)
    for result in (replanned(plan, 2, 0.03), replanned(plan, 0, 0.0, horizon=None)):
        rows = result.motion.footholds
        assert rows.side == tuple(s.side for s in result.steps)
        table = (
            (rows.position_world, [s.foot_position_world for s in result.steps]),
            (rows.normal, [s.normal for s in result.steps]),
            (rows.friction, [s.friction for s in result.steps]),
            (rows.contact_start_time_s, [s.contact_start_time_s for s in result.steps]),
            (rows.contact_end_time_s, [s.contact_end_time_s for s in result.steps]),
        )
        for got, expected in table:
            assert got.dtype == np.float64 and got.flags.c_contiguous
            assert np.array_equal(got, np.array(expected))
        # the rows before the replan are the plan's own
        k = result.replanned_from.step
        assert np.array_equal(rows.position_world[:k], plan.motion.footholds.position_world[:k])


@pytest.mark.parametrize(("kinked", "dual"), [(True, True), (True, False), (False, True)])
def test_the_stance_step_of_a_time_is_the_first_single_support_holding_it(kinked, dual):
    plan = walk(kinked, dual)
    for p in (plan, replanned(plan, 2, 0.03, horizon=None)):
        singles = [ph for ph in p.phases if isinstance(ph, SinglePhase)]
        times = [t for ph in singles for t in (ph.start_time_s, ph.end_time_s)]
        times += [0.5 * (ph.start_time_s + ph.end_time_s) for ph in p.phases]
        for t in times:
            holding = [ph.step for ph in singles if ph.start_time_s <= t <= ph.end_time_s]
            if holding:
                assert _stance_step(p, t) == holding[0]
            else:  # inside a dual phase
                with pytest.raises(footplan.ReplanInputError, match="inside the dual-support"):
                    _stance_step(p, t)


def _first_transition(plan: footplan.Plan, step: int, fraction: float, dvx: float):
    """A fresh replan context at a push, its resolved specs and the measured state's curve."""
    s = plan.steps[step]
    t = s.stance_start_time_s + fraction * (s.stance_end_time_s - s.stance_start_time_s)
    tr = plan.sample_times([t])
    x, vx = float(tr.com_position[0, 0]), float(tr.com_velocity[0, 0]) + dvx
    y, vy = float(tr.com_position[0, 1]), float(tr.com_velocity[0, 1])
    measured = Measured(t, step, x, vx, y, vy)
    original, feet = _plan_specs(plan, step, 3)
    specs = tuple(original[j] for j in range(step, step + 4))
    ctx = Context(plan, measured, original, feet)
    return ctx, specs, measured_curve(ctx, specs[0], specs[1].x)


def test_a_landing_too_soon_shortens_the_phase_as_the_solving_bisection_does():
    plan = walk(False, True)  # the default walk: a late push lands the next foot too soon
    lengths = []
    for err in (TouchdownTooSoonError("too soon", step=2), footplan.InfeasiblePlanError("x")):
        ctx, specs, forward = _first_transition(plan, 2, 0.95, 0.15)
        duration = planned_first_duration(ctx, specs)
        assert duration is not None
        with pytest.raises(TouchdownTooSoonError):  # (the premise: the full phase is solved)
            _landing_in_time(ctx, solve_first(ctx, forward, specs[:2], duration))
        first, length = _shorten(ctx, forward, specs[:2], duration, err=err)
        h = first.handover
        lengths.append((length, h.out_time_s, h.out_x, h.in_time_s, h.in_x, h.in_velocity))
    known, solved = lengths
    assert known == solved  # the same bits: the bisection's trials all fit
    assert 0.0 < known[0] < 0.7 * duration


def test_a_first_transition_is_solved_once_per_request():
    plan = walk(False, True)
    ctx, specs, forward = _first_transition(plan, 2, 0.75, 0.05)
    duration = planned_first_duration(ctx, specs)
    first = solve_first(ctx, forward, specs[:2], duration)
    assert solve_first(ctx, forward, specs[:2], duration) is first
    fresh, fresh_specs, fresh_forward = _first_transition(plan, 2, 0.75, 0.05)
    again = solve_first(fresh, fresh_forward, fresh_specs[:2], duration)
    assert again is not first
    assert (again.handover.out_time_s, again.handover.in_x, again.instant_velocity) == (
        first.handover.out_time_s,
        first.handover.in_x,
        first.instant_velocity,
    )
    # another length, or another curve, is another request; a failure is remembered too
    assert solve_first(ctx, forward, specs[:2], 0.5 * duration) is not first
    with pytest.raises(footplan.InfeasiblePlanError) as one:  # (too long a phase)
        solve_first(ctx, forward, specs[:2], 5.0 * duration)
    with pytest.raises(footplan.InfeasiblePlanError) as two:
        solve_first(ctx, forward, specs[:2], 5.0 * duration)
    assert one.value is two.value


def test_a_control_loop_replanning_from_kept_dual_phases_does_not_grow_their_memos() -> None:
    """A kept dual phase of the plan remembers the lateral start states it was asked for; a
    control loop brings a new measured state each tick, and the memo stays bounded (it grew by
    one entry per replan: 3 KB a replan, 3 MB/s at 1 kHz). The answers do not depend on what
    was forgotten."""
    from footplan.dynamics.moving_pivot import MEMO_ENTRIES

    plan = walk(False, True, 8)
    s = plan.steps[2]
    t = s.stance_start_time_s + 0.75 * (s.stance_end_time_s - s.stance_start_time_s)
    tr = plan.sample_times([t])
    com = [float(tr.com_position[0, 0]), float(tr.com_velocity[0, 0]), 0.0, 0.0]
    com[2], com[3] = float(tr.com_position[0, 1]), float(tr.com_velocity[0, 1])

    def tick(i: int) -> footplan.Plan:
        state = (com[0], com[1] + 0.05 + 1e-5 * i, com[2], com[3] + 0.02)
        return footplan.replan(plan, time_s=t, com_state=state, horizon=3, contacts=False)

    first = tick(0).sample(200.0)
    for i in range(1, 4 * MEMO_ENTRIES):
        tick(i)
    duals = [ph.motion for ph in plan.motion.phases if isinstance(ph, DualPhase)]
    assert max(len(m._node_cache) for m in duals) == MEMO_ENTRIES  # (asked for more: bounded)
    assert max(len(m._coefficient_cache) for m in duals) <= MEMO_ENTRIES
    again = tick(0).sample(200.0)
    np.testing.assert_array_equal(again.com_position, first.com_position)
    np.testing.assert_array_equal(again.com_velocity, first.com_velocity)


def _pushed_at(plan: footplan.Plan, step: int, fraction: float, dvx: float):
    s = plan.steps[step]
    t = s.stance_start_time_s + fraction * (s.stance_end_time_s - s.stance_start_time_s)
    tr = plan.sample_times([t])
    com = (
        float(tr.com_position[0, 0]),
        float(tr.com_velocity[0, 0]) + dvx,
        float(tr.com_position[0, 1]),
        float(tr.com_velocity[0, 1]),
    )
    return t, com


def _bits(result: footplan.Plan) -> tuple[object, ...]:
    times = np.linspace(result.steps[0].stance_start_time_s, result.steps[-1].stance_end_time_s)
    tr = result.sample_times(times)
    return (
        result.adjustments,
        repr(result.transitions),  # (repr: contacts=False leaves NaN margins, NaN != NaN)
        tr.com_position.tobytes(),
        tr.com_velocity.tobytes(),
    )


@pytest.mark.parametrize(
    ("adjust", "sought"),
    [(("step_x",), 0), (("timing",), 1), ((), 1), (("step_x", "timing"), 0)],
)
def test_the_replan_seeks_the_longest_dual_phase_only_when_it_uses_it(monkeypatch, adjust, sought):
    """A push after which the planned dual phase no longer fits (the kinked walk of
    bench_replan's step_x row): ``step_x`` recovers it without the bisection for the longest
    phase that fits (it ran twice per replan, for errors that were caught); ``timing``
    shortens from it, and the error of a state nothing recovers prints it — all as when every
    failed solve sought it at once (``sized=True``, the planner's own), bit for bit."""
    import footplan.planning.dual_transition as dual
    import footplan.planning.replan_transition as transition

    plan = walk(True, True, 8)
    t, com = _pushed_at(plan, 2, 0.9, 0.3)
    sought_lengths: list[float] = []
    longest_phase = dual._longest_phase

    def counted(job: dual.DualJob) -> float:
        sought_lengths.append(longest_phase(job))
        return sought_lengths[-1]

    monkeypatch.setattr(dual, "_longest_phase", counted)

    def run() -> tuple[object, ...]:
        try:
            result = footplan.replan(
                plan, time_s=t, com_state=com, horizon=3, contacts=False, adjust=adjust
            )
        except footplan.NotRecoverableError as err:
            return (str(err), vars(err))
        return _bits(result)

    lazy = run()
    assert len(sought_lengths) == sought
    sought_lengths.clear()
    eager = dual.solve_dual_transitions
    monkeypatch.setattr(
        transition, "solve_dual_transitions", lambda jobs, *, sized: eager(jobs, sized=True)
    )
    assert run() == lazy
    assert len(sought_lengths) == (2 if adjust[:1] == ("step_x",) else 1)  # (as before)
    longest = sought_lengths[0]
    if adjust == ("timing",):
        (adj,) = lazy[0]
        assert adj.kind == "timing" and 0.0 < adj.to_value <= longest
    if not adjust:
        message, fields = lazy
        assert f"the longest phase that fits is {longest:.4f} s" in message
        assert f"at most {round_down(longest, 4)} s" in fields["remedy"]


def test_a_phase_that_does_not_fit_is_sized_once_as_the_planner_reports_it(monkeypatch):
    """:meth:`PhaseDoesNotFitError.sized` is the planner's :class:`DualSupportTooLongError`
    for the same job — message, remedy, fields — and runs its bisection once."""
    import footplan.planning.dual_transition as dual

    plan = walk(True, True, 8)
    ctx, specs, forward = _first_transition(plan, 2, 0.9, 0.3)  # (as bench_replan's step_x)
    duration = planned_first_duration(ctx, specs)
    assert duration is not None
    with pytest.raises(dual.PhaseDoesNotFitError) as info:
        solve_first(ctx, forward, specs[:2], duration)
    unfit = info.value
    with pytest.raises(footplan.DualSupportTooLongError) as planner:
        dual.solve_dual_transitions([unfit.job])  # (sized, as plan() raises it)
    calls = []
    longest_phase = dual._longest_phase
    monkeypatch.setattr(dual, "_longest_phase", lambda job: calls.append(job) or longest_phase(job))
    err = unfit.sized()
    assert unfit.sized() is err and dual.sized(unfit) is err and len(calls) == 1
    assert type(err) is footplan.DualSupportTooLongError
    assert str(err) == str(planner.value) and vars(err) == vars(planner.value)
    assert 0.0 < err.longest_duration_s < duration and err.step == 2
    assert f"{err.longest_duration_s:.4f} s" in err.message
