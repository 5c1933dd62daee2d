"""Property tests of the physics: time reversal, continuity at switches, exact lateral rule."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import footplan

from .scenarios import blended_scenario, feasible_scenario

SEEDS = st.integers(min_value=0, max_value=10_000)
PROPS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def mirrored(sc: footplan.Scenario, fwd: footplan.Plan) -> footplan.Scenario:
    """The same walk backwards: x → −x, steps and surface points reversed, and the lateral
    state of the last apex as the first (ẏ reversed), the feet where the forward plan put them."""
    last = fwd.steps[-1]
    steps = [
        {"x": -s.x, "z": s.z, "apex_velocity": s.apex_velocity, "y": r.foot_position_world[1]}
        for s, r in zip(reversed(sc.steps), reversed(fwd.steps), strict=True)
    ]
    points = [[-x, z] for x, z in reversed(sc.com_surface.points)]
    surface = {"points": points, "allow_impulses": sc.com_surface.allow_impulses}
    if not sc.com_surface.allow_impulses:
        surface["blend"] = list(reversed(fwd.diagnostics.blend_widths))
    return footplan.scenario_from_dict(
        {
            "steps": steps,
            "com_surface": surface,
            "lateral": {
                "com_y": last.apex_com_position[1],
                "com_vy": -last.apex_com_velocity_y,
                "first_side": last.side,
                "min_step_width": -1,
                "max_step_width": 5,
                "max_com_speed_y": 100,
            },
            "friction": sc.friction,
            "dual_support": {"enabled": sc.dual_support.enabled},
            "swing": {"max_speed": 50.0},
        }
    )


@PROPS
@given(seed=SEEDS, n=st.integers(min_value=2, max_value=6), dual=st.booleans())
def test_time_reversal(seed, n, dual):
    """Walking the mirrored scenario retraces the motion backwards in time (the PIPM is
    time-reversible, and so is the dual phase: s(u) ↦ 1 − s(1 − u) swaps the feet): same step
    durations in reverse order, mirrored switch positions, and the lateral sway retraced."""
    sc = feasible_scenario(seed, steps=n, breakpoints=2, dual=dual)
    tol = 1e-9 if dual else 1e-12  # dual phases: collocation (1e-13) and shooting (1e-13 s)
    _check_reversal(sc, tol)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=SEEDS, n=st.integers(min_value=2, max_value=5), dual=st.booleans())
def test_time_reversal_on_blended_surfaces(seed, n, dual):
    """The same on smooth surfaces (the mirrored surface has the blends in reverse order): the
    invariant-based curves and the nonlinear dual phases on blends are reversible too."""
    _check_reversal(blended_scenario(seed, steps=n, dual=dual), 1e-9)


def _check_reversal(sc: footplan.Scenario, tol: float) -> None:
    fwd = footplan.plan(sc, contacts=False)  # the motion is what is reversible
    bwd = footplan.plan(mirrored(sc, fwd), contacts=False)
    for a, b in zip(fwd.steps, reversed(bwd.steps), strict=True):
        assert a.apex_com_position[1] == pytest.approx(b.apex_com_position[1], abs=1e4 * tol)
        assert a.apex_com_velocity_y == pytest.approx(-b.apex_com_velocity_y, abs=1e4 * tol)
    for a, b in zip(fwd.transitions, reversed(bwd.transitions), strict=True):
        assert a.duration_s == pytest.approx(b.duration_s, abs=tol)
        assert a.switch_x == pytest.approx(-b.switch_x, abs=tol)
        assert a.switch_velocity == pytest.approx(b.switch_velocity, abs=tol)
        assert a.switch_time_s - fwd.steps[a.from_step].apex_time_s == pytest.approx(
            bwd.steps[b.to_step].apex_time_s - b.switch_time_s, abs=tol
        )


@PROPS
@given(seed=SEEDS, n=st.integers(min_value=2, max_value=6))
def test_continuity_at_switches_and_energy_at_apex(seed, n):
    sc = feasible_scenario(seed, steps=n, breakpoints=3)
    result = footplan.plan(sc)
    for tr in result.transitions:
        k = tr.from_step
        before = result.stances[k].state_at(
            np.array([tr.switch_time_s - result.steps[k].apex_time_s])
        )
        after = result.stances[k + 1].state_at(
            np.array([tr.switch_time_s - result.steps[k + 1].apex_time_s])
        )
        assert before[0][0] == pytest.approx(after[0][0], abs=1e-12)  # x
        assert before[1][0] == pytest.approx(after[1][0], abs=1e-12)  # ẋ
        near = result.sample_times([tr.switch_time_s - 1e-9, tr.switch_time_s + 1e-9])
        assert np.all(np.abs(np.diff(near.com_position, axis=0)) < 1e-8)
        assert abs(near.com_velocity[1, 1] - near.com_velocity[0, 1]) < 1e-8  # ẏ
    for s in result.steps:
        # orbital energy at apex: σ = v² (x = x_f there), so the speed there is the keyframe
        x, v, _ = result.stances[s.index].state_at(np.array([0.0]))
        assert x[0] == pytest.approx(s.foot_position_world[0], abs=1e-12)
        assert v[0] == pytest.approx(s.apex_velocity, abs=1e-12)


@PROPS
@given(seed=SEEDS, n=st.integers(min_value=2, max_value=7))
def test_lateral_rule_exact(seed, n):
    sc = feasible_scenario(seed, steps=n, breakpoints=2)
    result = footplan.plan(sc)
    for s in result.steps[1:]:
        assert s.y_solved
        assert abs(s.apex_com_velocity_y) <= 1e-12
    # the sampled trajectory agrees: ẏ = 0 at every apex time, and x = x_k there
    at_apex = result.sample_times([s.apex_time_s for s in result.steps])
    assert np.all(np.abs(at_apex.com_velocity[1:, 1]) < 1e-12)
    np.testing.assert_allclose(at_apex.com_x, [s.x for s in sc.steps], atol=1e-12)


def test_fixed_lateral_foot_is_honoured_and_reported():
    sc = feasible_scenario(2, steps=4)
    free = footplan.plan(sc)
    data = {
        "dual_support": {"enabled": False},
        "swing": {"max_speed": 50.0},
        "steps": [
            {"x": s.x, "z": s.z, "apex_velocity": s.apex_velocity}
            | ({"y": s.y} if s.y is not None else {})
            for s in sc.steps
        ],
        "com_surface": {
            "points": [list(p) for p in sc.com_surface.points],
            "allow_impulses": True,  # the paper's kinked model, as the scenario it copies
        },
        "lateral": {
            "com_vy": sc.lateral.com_vy,
            "min_step_width": -1,
            "max_step_width": 5,
            "max_com_speed_y": 100,
        },
    }
    y_fixed = free.steps[2].foot_position_world[1] + 0.03
    data["steps"][2]["y"] = y_fixed
    fixed = footplan.plan(footplan.scenario_from_dict(data))
    assert fixed.steps[2].foot_position_world[1] == y_fixed
    assert not fixed.steps[2].y_solved
    # moving the foot 3 cm outward changes the apex lateral speed: ẏ = Φ21·(−0.03) ≠ 0
    assert abs(fixed.steps[2].apex_com_velocity_y) > 1e-3
    assert fixed.steps[1].foot_position_world == free.steps[1].foot_position_world
    assert abs(fixed.steps[3].apex_com_velocity_y) < 1e-12  # solved again after it


def test_sampling_one_ulp_around_every_phase_boundary():
    """At a boundary the phases' end and start times differ by rounding; a time one ulp on
    either side must still be evaluated by the right formula (regression)."""
    for dual in (False, True):
        sc = feasible_scenario(12, steps=5, breakpoints=2, dual=dual)
        result = footplan.plan(sc)
        for ph in result.phases[1:]:
            t0 = ph.start_time_s
            ts = [np.nextafter(t0, -np.inf), t0, np.nextafter(t0, np.inf)]
            near = result.sample_times(ts)
            assert np.max(np.abs(np.diff(near.com_position, axis=0))) < 1e-9
            assert np.max(np.abs(np.diff(near.com_velocity[:, :2], axis=0))) < 1e-8
