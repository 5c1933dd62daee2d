"""Replanning from a measured state (``docs/method.md`` §11): the unpushed state reproduces the
plan, pushes against an independent integration (DOP853, a surface the test builds itself),
every adjustment against a plan made from scratch with the adjusted footholds and speeds, the
capture point on the linear pendulum in closed form, the lateral spread, the horizon, and every
bad request."""

from __future__ import annotations

import copy
import math
from functools import cache

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import footplan
from footplan.results.replanning import outcome
from footplan.scenario.schema import DEFAULT_SCENARIO

from .reference import SmoothSurface, integrate, integrate_dual_smooth, integrate_smooth

G = 9.81


@cache
def default_plan() -> footplan.Plan:
    return footplan.plan(footplan.default_scenario())


@cache
def kinked_plan(dual: bool = False) -> footplan.Plan:
    """The default walk on the paper's kinked surface (closed forms only, fast)."""
    data = copy.deepcopy(DEFAULT_SCENARIO)
    data["com_surface"] = {"allow_impulses": True}
    data["dual_support"] = {"enabled": dual}
    return footplan.plan(footplan.scenario_from_dict(data))


def at(plan: footplan.Plan, step: int, fraction: float) -> float:
    """A time ``fraction`` of the way through the single support of ``step``."""
    s = next(s for s in plan.steps if s.index == step)
    return s.stance_start_time_s + fraction * (s.stance_end_time_s - s.stance_start_time_s)


def state(plan: footplan.Plan, t: float) -> tuple[float, float, float, float]:
    tr = plan.sample_times([t])
    return (
        float(tr.com_position[0, 0]),
        float(tr.com_velocity[0, 0]),
        float(tr.com_position[0, 1]),
        float(tr.com_velocity[0, 1]),
    )


def new(result: footplan.Plan) -> list:
    """The steps a replan planned (from its stance step on; the earlier ones are history)."""
    return [s for s in result.steps if s.index >= result.replanned_from.step]


def pushed(plan: footplan.Plan, t: float, dvx: float, dvy: float = 0.0):
    x, vx, y, vy = state(plan, t)
    return (x, vx + dvx, y, vy + dvy)


# --- the unpushed state reproduces the plan ------------------------------------------------


@pytest.mark.parametrize(
    ("which", "step", "fraction"),
    [
        ("instant", 0, 0.3),
        ("instant", 3, 0.5),
        ("instant", 6, 0.9),
        ("dual", 5, 0.1),
        ("dual", 2, 0.75),
        ("default", 0, 0.3),
        ("default", 2, 0.75),
        ("default", 5, 0.1),
    ],
)
def test_the_unpushed_state_reproduces_the_plan(which, step, fraction):
    """Footholds, apex and switch times, dual phases, every trajectory sample and the swing
    feet from the replanning instant on. With instant switches to 1e-12 (the closed forms
    from any state on the same curve). A dual phase is shot again from the plan's start: the
    plan's own shooting stops once its predicted error is below 1e-11 s, and the replan's one
    Newton step later, so times and positions agree to 5e-12; velocities inside a dual phase
    on a blend come from spectral differentiation of its collocation solution, whose rounding
    floor on a narrow blend (a few ms of motion) is ~1e-11 m/s."""
    plan = {"instant": kinked_plan(False), "dual": kinked_plan(True)}.get(which) or default_plan()
    tol = 1e-12 if which == "instant" else 5e-12
    tol_v = 1e-12 if which == "instant" else 5e-11
    t = at(plan, step, fraction)
    result = footplan.replan(plan, time_s=t, com_state=state(plan, t))
    assert result.adjustments == ()
    assert [s.index for s in result.steps] == list(range(len(plan.steps)))
    assert result.steps[:step] == plan.steps[:step]  # the history, as the plan had it
    nominal = {s.index: s for s in plan.steps}
    for s in result.steps:
        n = nominal[s.index]
        assert np.allclose(s.foot_position_world, n.foot_position_world, rtol=0, atol=tol)
        assert s.apex_time_s == pytest.approx(n.apex_time_s, abs=tol)
        assert s.apex_velocity == pytest.approx(n.apex_velocity, abs=tol)
        assert s.contact_start_time_s == pytest.approx(n.contact_start_time_s, abs=tol)
        assert s.contact_end_time_s == pytest.approx(n.contact_end_time_s, abs=tol)
        assert s.apex_com_position[1] == pytest.approx(n.apex_com_position[1], abs=tol)
        assert s.apex_com_velocity_y == pytest.approx(n.apex_com_velocity_y, abs=tol)
    by_step = {t.from_step: t for t in plan.transitions}
    for tr in result.transitions:
        n = by_step[tr.from_step]
        assert tr.switch_x == pytest.approx(n.switch_x, abs=tol)
        assert tr.switch_time_s == pytest.approx(n.switch_time_s, abs=tol)
        assert tr.instant_switch_velocity == pytest.approx(n.instant_switch_velocity, abs=tol)
    times = np.linspace(t, plan.duration_s, 1500)
    a, b = result.sample_times(times), plan.sample_times(times)
    assert np.max(np.abs(a.com_position - b.com_position)) < tol
    assert np.max(np.abs(a.com_velocity - b.com_velocity)) < tol_v
    # feet: on the ground to the footholds' agreement; in the air the swing planner's lift is
    # the clearance at a terrain block edge checked 1e-7 (in swing phase) either side of it,
    # so footholds 1e-12 apart may give lifts ~1e-7 apart
    for name in ("left_foot_position", "right_foot_position"):
        assert np.nanmax(np.abs(getattr(a, name) - getattr(b, name))) < 1e-6
    assert result.replanned_from is not None
    assert result.replanned_from.step == step
    assert result.start_time_s == t


# --- pushes against an independent integration ---------------------------------------------


def _reference_surface(plan: footplan.Plan) -> SmoothSurface:
    return SmoothSurface(plan.surface.points, plan.surface.widths)


@pytest.mark.parametrize(
    ("step", "dvx", "dvy"), [(1, 0.08, 0.03), (2, -0.06, -0.02), (4, 0.1, 0.0)]
)
def test_a_push_matches_an_independent_integration(step, dvx, dvy):
    """From the measured state, DOP853 over foot k to the replanned dual start, through the
    dual phase (moving pivot), over foot k+1 to the replanned apex: the CoM reaches x_{k+1}
    with the planned apex speed and ẏ = 0, to 1e-9; and the plan's own states agree on the
    way."""
    plan = default_plan()
    t = at(plan, step, 0.7)
    com = pushed(plan, t, dvx, dvy)
    result = footplan.replan(plan, time_s=t, com_state=com)
    assert result.adjustments == ()
    surface = _reference_surface(plan)
    a, b = new(result)[0], new(result)[1]
    tr = result.transitions[a.index]
    assert tr.dual_support is not None
    t0, t1 = tr.dual_support.start_time_s, tr.dual_support.end_time_s
    s0 = integrate_smooth(surface, a.foot_position_world, com, t0 - t)
    own = state(result, t0)
    assert np.allclose(s0, own, rtol=0, atol=1e-9)
    s1 = integrate_dual_smooth(surface, a.foot_position_world, b.foot_position_world, s0, t1 - t0)
    assert np.allclose(s1, state(result, t1), rtol=0, atol=1e-9)
    s2 = integrate_smooth(surface, b.foot_position_world, s1, b.apex_time_s - t1)
    assert s2[0] == pytest.approx(b.foot_position_world[0], abs=1e-9)
    assert s2[1] == pytest.approx(b.apex_velocity, abs=1e-9)
    assert b.apex_velocity == pytest.approx(plan.steps[step + 1].apex_velocity, abs=0)
    assert s2[2] == pytest.approx(b.apex_com_position[1], abs=1e-9)
    assert s2[3] == pytest.approx(0.0, abs=1e-9)


def test_an_instant_switch_push_matches_the_closed_forms_reference():
    """The kinked surface, instant switches: DOP853 (restarting at every kink) from the
    measured state over foot k to the replanned switch, then over foot k+1 to its apex."""
    plan = kinked_plan(False)
    step, t = 3, at(plan, 3, 0.4)
    com = pushed(plan, t, 0.12, -0.04)
    result = footplan.replan(plan, time_s=t, com_state=com)
    a, b = new(result)[0], new(result)[1]
    tr = result.transitions[a.index]
    points = list(plan.surface.points)
    s0 = integrate(points, a.foot_position_world, com, tr.switch_time_s - t)
    assert s0[0] == pytest.approx(tr.switch_x, abs=1e-9)
    assert s0[1] == pytest.approx(tr.switch_velocity, abs=1e-9)
    s1 = integrate(points, b.foot_position_world, s0, b.apex_time_s - tr.switch_time_s)
    assert s1[0] == pytest.approx(b.foot_position_world[0], abs=1e-9)
    assert s1[1] == pytest.approx(plan.steps[step + 1].apex_velocity, abs=1e-9)
    assert s1[3] == pytest.approx(0.0, abs=1e-9)


# --- adjustments, each against a plan made from scratch ------------------------------------


def _from_apex(result: footplan.Plan, step_index: int) -> footplan.Scenario:
    """A scenario that starts at apex ``step_index`` of ``result`` with its footholds (the
    first foot's y given, the others solved), apex speeds and dual lengths, the lateral
    state there, on the plan's own surface (its polyline and blend widths, given
    explicitly, from the point before the one under the first foot so that its blend is
    kept)."""
    steps = [s for s in result.steps if s.index >= step_index]
    durations = {t.to_step: t.dual_support for t in result.transitions}
    surface = result.surface
    first = steps[0]
    xs = [p[0] for p in surface.points]
    below = max(i for i, x in enumerate(xs) if x <= first.foot_position_world[0])
    start = max(below - 1, 0)
    points = surface.points[start:]
    widths = list(surface.widths[start : len(xs) - 2])
    data = {
        "name": "from-apex",
        "steps": [
            {
                "x": s.foot_position_world[0],
                "z": s.foot_position_world[2],
                "apex_velocity": s.apex_velocity,
            }
            | ({"y": s.foot_position_world[1]} if s.index == step_index else {})
            | (
                {}
                if s.index == step_index
                else {
                    "dual_support": {"enabled": False}
                    if durations[s.index] is None
                    else {"duration_s": durations[s.index].duration_s}
                }
            )
            for s in steps
        ],
        "com_surface": {"points": [list(p) for p in points], "blend": widths},
        "lateral": {
            "com_y": first.apex_com_position[1],
            "com_vy": first.apex_com_velocity_y,
            "first_side": first.side,
        },
    }
    return footplan.scenario_from_dict(data)


def _agree_after(result: footplan.Plan, step_index: int) -> None:
    """The replan from apex ``step_index`` on equals a plan made from scratch from there."""
    scratch = footplan.plan(_from_apex(result, step_index), contacts=False)
    offset = next(s for s in result.steps if s.index == step_index).apex_time_s
    mine = [s for s in result.steps if s.index >= step_index]
    for s, r in zip(mine, scratch.steps, strict=True):
        assert s.apex_time_s - offset == pytest.approx(r.apex_time_s, abs=1e-9)
        assert s.apex_velocity == pytest.approx(r.apex_velocity, abs=1e-12)
        assert s.foot_position_world[1] == pytest.approx(r.foot_position_world[1], abs=1e-9)
        assert s.apex_com_position[1] == pytest.approx(r.apex_com_position[1], abs=1e-9)
    trs = [t for t in result.transitions if t.from_step >= step_index]
    for t, r in zip(trs, scratch.transitions, strict=True):
        assert t.switch_x == pytest.approx(r.switch_x, abs=1e-9)
        assert t.switch_time_s - offset == pytest.approx(r.switch_time_s, abs=1e-9)


def _check_first_transition(plan: footplan.Plan, result: footplan.Plan, t: float, com) -> None:
    """The independent integration of the replanned transition k (dual or instant)."""
    surface = _reference_surface(plan)
    a, b = new(result)[0], new(result)[1]
    tr = result.transitions[a.index]
    if tr.dual_support is None:
        s1 = integrate_smooth(surface, a.foot_position_world, com, tr.switch_time_s - t)
        t1 = tr.switch_time_s
    else:
        t0, t1 = tr.dual_support.start_time_s, tr.dual_support.end_time_s
        s0 = integrate_smooth(surface, a.foot_position_world, com, t0 - t)
        s1 = integrate_dual_smooth(
            surface, a.foot_position_world, b.foot_position_world, s0, t1 - t0
        )
    s2 = integrate_smooth(surface, b.foot_position_world, s1, b.apex_time_s - t1)
    assert s2[0] == pytest.approx(b.foot_position_world[0], abs=1e-9)
    assert s2[1] == pytest.approx(b.apex_velocity, abs=1e-9)
    assert s2[3] == pytest.approx(b.apex_com_velocity_y, abs=1e-9)


def _late_push():
    """A forward push at 90 % of step 2's single support that the planned transition cannot
    take: its dual phase no longer fits."""
    plan = default_plan()
    t = at(plan, 2, 0.9)
    return plan, t, pushed(plan, t, 0.3)


def test_as_planned_a_late_push_is_not_recoverable():
    plan, t, com = _late_push()
    with pytest.raises(footplan.NotRecoverableError) as err:
        footplan.replan(plan, time_s=t, com_state=com, adjust=(), contacts=False)
    assert err.value.reason == "no_transition"
    assert "as planned: transition 2 → 3" in err.value.message
    assert err.value.exit_code == 1


def test_step_x_moves_the_next_foothold_within_reach():
    """Foothold k+1 moves forward (within [replan] reach), its height read from the terrain
    there; the transition matches an independent integration and the motion from apex k+1 on
    a plan made from scratch with that foothold."""
    plan, t, com = _late_push()
    result = footplan.replan(plan, time_s=t, com_state=com, adjust=("step_x",), contacts=False)
    kinds = {a.kind: a for a in result.adjustments}
    assert "step_x" in kinds and "apex_velocity" not in kinds and "timing" not in kinds
    moved = kinds["step_x"]
    assert moved.step == 3 and moved.unit == "m"
    assert moved.from_value == plan.steps[3].foot_position_world[0]
    lo, hi = plan.scenario.replan.reach
    assert moved.from_value + lo <= moved.to_value <= moved.from_value + hi
    assert moved.to_value > moved.from_value  # pushed forward: a longer step
    x, y, z = new(result)[1].foot_position_world
    assert x == moved.to_value
    assert z == pytest.approx(float(plan.scenario.terrain.height(x, y)), abs=1e-12)
    assert result.scenario.steps[3].x == moved.to_value
    assert outcome(result.adjustments) == "step_x"
    landing = new(result)[1].contact_start_time_s - t
    assert landing >= plan.scenario.replan.min_touchdown_delay_s - 1e-12
    _check_first_transition(plan, result, t, com)
    _agree_after(result, 3)


def test_apex_velocity_takes_a_speed_inside_its_exact_interval():
    plan, t, com = _late_push()
    result = footplan.replan(
        plan, time_s=t, com_state=com, adjust=("apex_velocity",), contacts=False
    )
    (adj,) = [a for a in result.adjustments if a.kind == "apex_velocity"]
    assert adj.step == 3 and adj.from_value == 0.6 and adj.to_value > 0.6
    assert new(result)[1].apex_velocity == adj.to_value
    assert result.scenario.steps[3].apex_velocity == adj.to_value
    _check_first_transition(plan, result, t, com)
    _agree_after(result, 3)


def test_timing_shortens_the_dual_phase_to_the_longest_that_fits():
    """With every check of the plan (contacts=True)."""
    plan = default_plan()
    t = at(plan, 2, 0.95)
    com = pushed(plan, t, 0.15)
    result = footplan.replan(plan, time_s=t, com_state=com, adjust=("timing",))
    (adj,) = result.adjustments
    assert adj.kind == "timing" and adj.step == 3 and adj.unit == "s"
    planned = plan.transitions[2].dual_support
    assert adj.from_value == pytest.approx(planned.duration_s, abs=1e-15)
    assert 0.0 < adj.to_value < adj.from_value
    dual = result.transitions[2].dual_support
    assert dual.duration_s == pytest.approx(adj.to_value, abs=1e-12)
    assert result.scenario.steps[3].dual_support.duration_s == adj.to_value
    assert math.isfinite(result.diagnostics.min_friction_margin)
    _check_first_transition(plan, result, t, com)
    _agree_after(result, 3)
    with pytest.raises(footplan.NotRecoverableError):
        footplan.replan(plan, time_s=t, com_state=com, adjust=())


def test_adjustments_escalate_in_the_order_given():
    """The first set of adjustments that recovers is used: none, then the first, then the
    first two…; the order decides which of step_x and apex_velocity moves first."""
    plan, t, com = _late_push()
    first = footplan.replan(plan, time_s=t, com_state=com, contacts=False)
    assert outcome(first.adjustments) == "timing"  # the default order starts with timing
    speed = footplan.replan(
        plan, time_s=t, com_state=com, adjust=("apex_velocity", "step_x"), contacts=False
    )
    assert outcome(speed.adjustments) == "apex_velocity"
    step = footplan.replan(
        plan, time_s=t, com_state=com, adjust=("step_x", "apex_velocity"), contacts=False
    )
    assert outcome(step.adjustments) == "step_x"


def test_a_check_that_fails_moves_on_to_the_next_adjustment():
    """With contacts, a recovery that fails a check of the plan (here the vertical load on
    the narrow blends of the default) counts as not recovered: the next set is tried, and
    the error lists every attempt."""
    plan, t, com = _late_push()
    with pytest.raises(footplan.NotRecoverableError) as err:
        footplan.replan(plan, time_s=t, com_state=com, adjust=("step_x",))
    assert "step_x:" in err.value.message and "as planned:" in err.value.message


# --- not recoverable: the capture point on the linear pendulum -----------------------------


def _flat(dual: bool = False) -> footplan.Plan:
    """A flat CoM surface 1 m above flat ground: the linear inverted pendulum, ω² = g/1."""
    xs = [0.0, 0.5, 1.0, 1.5]
    data = {
        "name": "flat",
        "steps": [{"x": x, "z": 0.0, "apex_velocity": 0.5} for x in xs],
        "com_surface": {"points": [[-0.5, 1.0], [2.0, 1.0]]},
        "dual_support": {"enabled": dual},
    }
    data["steps"][0]["y"] = -0.05
    return footplan.plan(footplan.scenario_from_dict(data))


def test_the_capture_point_of_a_fall_back_is_the_linear_pendulums():
    """Behind the foot with ẋ² < ω²(x − x_f)²: the CoM stops at x_f − √(−σ)/ω and falls
    back; the error gives x + ẋ/ω and y + ẏ/ω, ω = √g, in closed form."""
    plan = _flat()
    t = 0.02  # just after apex 0: the CoM is past the foot; go back a little
    x, vx, y, vy = -0.08, 0.2, 0.01, 0.03
    omega = math.sqrt(G / 1.0)
    assert vx**2 < omega**2 * x**2  # σ < 0 behind the foot
    with pytest.raises(footplan.NotRecoverableError) as err:
        footplan.replan(plan, time_s=t, com_state=(x, vx, y, vy))
    e = err.value
    assert e.reason == "falls_back" and e.step == 0 and e.exit_code == 1
    assert e.capture_point[0] == pytest.approx(x + vx / omega, abs=1e-14)
    assert e.capture_point[1] == pytest.approx(y + vy / omega, abs=1e-14)
    stop = -math.sqrt(omega**2 * x**2 - vx**2) / omega
    assert f"{stop:.4f}" in e.message
    assert e.capture_point[0] < 0.0  # behind the stance foot
    assert isinstance(e, footplan.InfeasiblePlanError)


def test_the_capture_point_is_reported_when_no_adjustment_is_allowed():
    plan = _flat()
    t = at(plan, 1, 0.9)
    x, vx, y, vy = state(plan, t)
    with pytest.raises(footplan.NotRecoverableError) as err:
        footplan.replan(plan, time_s=t, com_state=(x, vx + 1.5, y, vy), adjust=())
    omega = math.sqrt(G)
    assert err.value.reason == "no_transition"
    assert err.value.capture_point[0] == pytest.approx(x + (vx + 1.5) / omega, abs=1e-12)
    assert "as planned:" in err.value.message


# --- lateral: re-solved, spread over two steps, or not recoverable ------------------------


def test_the_next_foot_is_re_solved_for_zero_lateral_apex_speed():
    plan = kinked_plan(True)
    t = at(plan, 2, 0.5)
    result = footplan.replan(plan, time_s=t, com_state=pushed(plan, t, 0.0, 0.06))
    assert result.adjustments == ()
    for s in new(result)[1:]:
        assert abs(s.apex_com_velocity_y) < 1e-12
    assert new(result)[1].foot_position_world[1] > plan.steps[3].foot_position_world[1]


def test_a_lateral_push_one_step_cannot_absorb_is_spread_over_two():
    plan = default_plan()
    t = at(plan, 2, 0.5)
    com = pushed(plan, t, 0.0, 0.4)
    result = footplan.replan(plan, time_s=t, com_state=com, contacts=False)
    (adj,) = result.adjustments
    assert adj.kind == "step_y" and adj.step == 3
    settings_ = plan.scenario.lateral
    width = new(result)[1].step_width
    assert width == pytest.approx(settings_.max_step_width, abs=1e-12)
    assert abs(new(result)[1].apex_com_velocity_y) > 1e-3  # step 3 keeps some ẏ
    assert abs(new(result)[2].apex_com_velocity_y) < 1e-12  # step 4 takes the rest
    assert outcome(result.adjustments) == "lateral spread"
    with pytest.raises(footplan.NotRecoverableError) as err:
        footplan.replan(plan, time_s=t, com_state=com, horizon=1, contacts=False)
    assert err.value.reason == "lateral" and "horizon" in err.value.remedy


def test_a_lateral_push_towards_the_stance_side_is_not_recoverable():
    plan = default_plan()
    t = at(plan, 2, 0.5)
    with pytest.raises(footplan.NotRecoverableError) as err:
        footplan.replan(plan, time_s=t, com_state=pushed(plan, t, 0.0, -0.4), contacts=False)
    assert err.value.reason == "lateral"
    assert "min_step_width" in err.value.message or "max_step_width" in err.value.message


# --- horizon, chaining, outputs -------------------------------------------------------------


@pytest.mark.parametrize("horizon", [1, 2, 3])
def test_a_horizon_plans_a_prefix_of_the_full_replan(horizon):
    plan = kinked_plan(True)
    t = at(plan, 1, 0.6)
    com = pushed(plan, t, 0.05, 0.02)
    full = footplan.replan(plan, time_s=t, com_state=com, contacts=False)
    short = footplan.replan(plan, time_s=t, com_state=com, horizon=horizon, contacts=False)
    assert [s.index for s in short.steps] == list(range(2 + horizon))
    assert [t.from_step for t in short.transitions] == list(range(1 + horizon))
    for a, b in zip(short.steps, full.steps, strict=False):
        assert a.foot_position_world == pytest.approx(b.foot_position_world, abs=1e-13)
        assert a.apex_time_s == pytest.approx(b.apex_time_s, abs=1e-13)
    assert short.duration_s == pytest.approx(full.steps[1 + horizon].apex_time_s, abs=1e-13)
    assert short.replanned_from.horizon == horizon
    trajectory = short.sample(500.0)
    assert trajectory.time_s[0] == t and trajectory.time_s[-1] == short.duration_s


def test_a_replanned_plan_can_be_replanned_again():
    plan = default_plan()
    t1 = at(plan, 1, 0.7)
    first = footplan.replan(plan, time_s=t1, com_state=pushed(plan, t1, 0.05, 0.02))
    t2 = at(first, 3, 0.7)
    second = footplan.replan(first, time_s=t2, com_state=pushed(first, t2, -0.04, 0.0))
    assert new(second)[0].index == 3
    assert second.replanned_from.previous == first.replanned_from
    assert second.replanned_from.time_s == t2


def test_a_replan_beyond_a_horizon_plans_what_the_whole_replan_has():
    """Replanning a one-step replan in its last stance builds the transitions it did not plan
    from the scenario — dual lengths by the planner's own rule — and agrees with the replan of
    the whole walk (to the re-shot dual phases' tolerance)."""
    plan = default_plan()
    t = at(plan, 2, 0.7)
    com = pushed(plan, t, 0.05, 0.02)
    short = footplan.replan(plan, time_s=t, com_state=com, horizon=1)
    assert [s.index for s in short.steps] == [0, 1, 2, 3]
    t2 = at(short, 3, 0.5)
    later = footplan.replan(short, time_s=t2, com_state=state(short, t2))
    full = footplan.replan(plan, time_s=t, com_state=com)
    for a, b in zip(new(later), full.steps[3:], strict=True):
        assert a.apex_time_s == pytest.approx(b.apex_time_s, abs=1e-11)
        assert a.foot_position_world == pytest.approx(b.foot_position_world, abs=1e-11)


def test_the_plan_records_where_it_was_replanned_from_in_plan_json():
    import json

    from footplan.io.plan_json import plan_json

    plan = default_plan()
    t = at(plan, 2, 0.95)
    result = footplan.replan(plan, time_s=t, com_state=pushed(plan, t, 0.15))
    data = json.loads(plan_json(result))
    assert data["replanned_from"]["time_s"] == t
    assert data["replanned_from"]["step"] == 2
    assert len(data["replanned_from"]["com_state"]) == 4
    assert data["adjustments"][0]["kind"] == "timing"
    assert data["start_time_s"] == t
    assert [s["index"] for s in data["steps"]] == list(range(8))
    nominal = json.loads(plan_json(plan))
    assert nominal["replanned_from"] is None and nominal["adjustments"] == []


def test_the_swing_foot_in_the_air_is_re_aimed_without_a_jump():
    """A push that moves foothold k+1: the foot in the air continues its path at the
    replanning instant (position and velocity) and lands at rest on the new foothold."""
    plan = kinked_plan(True)
    t = at(plan, 2, 0.9)
    result = footplan.replan(plan, time_s=t, com_state=pushed(plan, t, 0.3), adjust=("step_x",))
    assert outcome(result.adjustments) == "step_x"
    side = new(result)[1].side
    a, b = plan.sample_times([t]), result.sample_times([t])
    name = f"{side}_foot"
    assert np.allclose(getattr(a, name + "_position"), getattr(b, name + "_position"), atol=1e-12)
    assert np.allclose(getattr(a, name + "_velocity"), getattr(b, name + "_velocity"), atol=1e-10)
    land = new(result)[1].contact_start_time_s
    at_land = result.sample_times([land - 1e-9])
    assert np.allclose(
        getattr(at_land, name + "_position")[0], new(result)[1].foot_position_world, atol=1e-6
    )
    swing = next(w for w in result.swings if w.to_step == 3)
    assert swing.end_position_world == new(result)[1].foot_position_world
    assert swing.min_clearance >= plan.scenario.swing.clearance - 1e-9
    assert swing.peak_speed <= plan.scenario.swing.max_speed


def test_replanning_on_laterally_sloped_terrain_settles_the_footholds():
    from pathlib import Path

    path = Path(__file__).parent.parent / "examples" / "slope_lateral_0p15.toml"
    plan = footplan.plan(footplan.load_scenario(path))
    t = at(plan, 2, 0.5)
    result = footplan.replan(plan, time_s=t, com_state=pushed(plan, t, 0.0, 0.05), contacts=False)
    terrain = plan.scenario.terrain
    for s in new(result)[1:]:
        x, y, z = s.foot_position_world
        assert z == pytest.approx(float(terrain.height(x, y)), abs=1e-9)
    assert result.diagnostics.foothold_iterations > 1
    for s in new(result)[1:]:
        assert abs(s.apex_com_velocity_y) < 1e-8


# --- invariants over pushes and times ------------------------------------------------------


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    step=st.integers(0, 5),
    fraction=st.floats(0.0, 1.0),
    dvx=st.floats(-0.3, 0.6),
    dvy=st.floats(-0.15, 0.15),
)
def test_a_replan_keeps_what_it_can_and_says_what_it_changed(step, fraction, dvx, dvy):
    """Either not recoverable (with a finite capture point) or a plan that starts from the
    measured state exactly, keeps the stance foot and every later foothold x and apex speed
    it does not list as adjusted, and has ẏ = 0 at every apex after the next (or the next,
    unless spread)."""
    plan = kinked_plan(True)
    t = at(plan, step, fraction)
    com = pushed(plan, t, dvx, dvy)
    try:
        result = footplan.replan(plan, time_s=t, com_state=com, contacts=False)
    except footplan.NotRecoverableError as err:
        assert all(math.isfinite(c) for c in err.capture_point)
        return
    assert np.allclose(state(result, t), com, rtol=0, atol=1e-12)
    assert new(result)[0].foot_position_world == plan.steps[step].foot_position_world
    changed = {(a.kind, a.step) for a in result.adjustments}
    for s in new(result)[1:]:
        n = plan.steps[s.index]
        if ("step_x", s.index) not in changed:
            assert s.foot_position_world[0] == n.foot_position_world[0]
        if ("apex_velocity", s.index) not in changed:
            assert s.apex_velocity == n.apex_velocity
        if ("step_y", s.index) not in changed:
            assert abs(s.apex_com_velocity_y) < 1e-10
    times = [s.apex_time_s for s in new(result)[1:]]
    assert all(b > a for a, b in zip([t, *times], times, strict=False))


# --- bad requests: one message naming the field, exit 2 ------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "field", "words"),
    [
        ({"time_s": -0.1}, "time_s", "outside the plan"),
        ({"time_s": 99.0}, "time_s", "outside the plan"),
        ({"time_s": float("nan")}, "time_s", "finite"),
        ({"time_s": "1"}, "time_s", "number"),
        ({"time_s": "dual"}, "time_s", "dual-support phase"),
        ({"time_s": "last"}, "time_s", "last step"),
        ({"com_state": (1.0, 0.0, 0.0, 0.0)}, "com_state", "ẋ > 0"),
        ({"com_state": (1.0, -0.3, 0.0, 0.0)}, "com_state", "ẋ > 0"),
        ({"com_state": (1.0, 0.6, float("inf"), 0.0)}, "com_state", "finite"),
        ({"com_state": (1.0, 0.6, 0.0)}, "com_state", "four numbers"),
        ({"com_state": (1.0, "fast", 0.0, 0.0)}, "com_state", "number"),
        ({"com_state": (9.0, 0.6, 0.0, 0.0)}, "com_state", "not in the single support"),
        ({"horizon": 0}, "horizon", "≥ 1"),
        ({"horizon": 1.5}, "horizon", "whole number"),
        ({"horizon": True}, "horizon", "whole number"),
        ({"adjust": ("teleport",)}, "adjust", "unknown"),
        ({"adjust": ("timing", "timing")}, "adjust", "twice"),
        ({"adjust": "timing"}, "adjust", "sequence"),
    ],
)
def test_a_bad_request_names_its_field(kwargs, field, words):
    plan = default_plan()
    t = at(plan, 2, 0.5)
    request = {"time_s": t, "com_state": state(plan, t)} | kwargs
    if request["time_s"] == "dual":
        request["time_s"] = plan.transitions[2].switch_time_s
    elif request["time_s"] == "last":
        request["time_s"] = at(plan, 7, 0.5)
    with pytest.raises(footplan.ReplanInputError) as err:
        footplan.replan(plan, **request)
    assert err.value.field == field
    assert err.value.exit_code == 2
    assert words in err.value.message
    assert isinstance(err.value, footplan.ScenarioError)


def test_inside_dual_support_says_what_is_supported():
    plan = default_plan()
    dual = plan.transitions[2].dual_support
    with pytest.raises(footplan.ReplanInputError) as err:
        footplan.replan(
            plan, time_s=0.5 * (dual.start_time_s + dual.end_time_s), com_state=(1.4, 0.9, 0.0, 0.0)
        )
    assert "single support of step 2" in err.value.remedy
    assert "of step 3 (" in err.value.remedy


def test_a_paper_method_or_quintic_plan_is_refused():
    sc = footplan.default_scenario()
    paper = footplan.plan(sc, method="paper", time_step=1e-3)
    with pytest.raises(footplan.ReplanInputError) as err:
        footplan.replan(paper, time_s=0.1, com_state=(0.0, 0.6, 0.0, 0.0))
    assert err.value.field == "plan" and "exact" in err.value.remedy
    data = copy.deepcopy(DEFAULT_SCENARIO)
    data["dual_support"] = {"model": "quintic"}
    quintic = footplan.plan(footplan.scenario_from_dict(data))
    with pytest.raises(footplan.ReplanInputError) as err:
        footplan.replan(quintic, time_s=0.1, com_state=(0.0, 0.6, 0.0, 0.0))
    assert "quintic" in err.value.message


def test_replan_settings_are_validated():
    data = copy.deepcopy(DEFAULT_SCENARIO)
    data["replan"] = {"reach": [0.1, 0.3]}
    with pytest.raises(footplan.ScenarioError) as err:
        footplan.scenario_from_dict(data)
    assert "replan.reach" in err.value.message and "contain 0" in err.value.message
    data["replan"] = {"reach": [-0.1, 0.2], "min_touchdown_delay_s": 0.05}
    sc = footplan.scenario_from_dict(data)
    assert sc.replan.reach == (-0.1, 0.2) and sc.replan.min_touchdown_delay_s == 0.05
