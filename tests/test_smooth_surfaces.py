"""Smooth (blended) CoM surfaces (``docs/method.md`` §10): exact single support against an
independent time-domain integration, the invariant K, continuity of ż at every blend edge."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import footplan

from .reference import SmoothSurface, integrate_dual_smooth, integrate_smooth
from .scenarios import blended_scenario

G = 9.81


def blended(seed: int, steps: int = 4, dual: bool = False) -> footplan.Scenario:
    return blended_scenario(seed, steps=steps, dual=dual)


@pytest.mark.parametrize("seed", range(8))
def test_single_support_matches_an_independent_integration(seed):
    """Switch x, v and t, apex times and velocities, foot y and ẏ = 0 at every apex, against
    DOP853 in time (not the invariant) on the blended surface built by the test."""
    sc = blended(seed)
    result = footplan.plan(sc)
    surface = SmoothSurface(sc.com_surface.points, sc.com_surface.blend)
    assert result.surface.blends, "the surface has blends"
    for k, tr in enumerate(result.transitions):
        a, b = result.steps[k], result.steps[k + 1]
        state = (
            a.foot_position_world[0],
            a.apex_velocity,
            a.apex_com_position[1],
            a.apex_com_velocity_y,
        )
        at_switch = integrate_smooth(
            surface, a.foot_position_world, state, tr.switch_time_s - a.apex_time_s
        )
        assert at_switch[0] == pytest.approx(tr.switch_x, abs=1e-9)
        assert at_switch[1] == pytest.approx(tr.switch_velocity, abs=1e-9)
        at_apex = integrate_smooth(
            surface, b.foot_position_world, at_switch, b.apex_time_s - tr.switch_time_s
        )
        assert at_apex[0] == pytest.approx(b.foot_position_world[0], abs=1e-9)
        assert at_apex[1] == pytest.approx(b.apex_velocity, abs=1e-9)
        assert at_apex[2] == pytest.approx(b.apex_com_position[1], abs=1e-9)
        assert at_apex[3] == pytest.approx(0.0, abs=1e-9)
        # the switch time: the backward curve from apex k+1 reaches the switch state
        back = integrate_smooth(
            surface,
            b.foot_position_world,
            (b.foot_position_world[0], b.apex_velocity, 0.0, 0.0),
            tr.switch_time_s - b.apex_time_s,
        )
        assert back[0] == pytest.approx(tr.switch_x, abs=1e-9)


@pytest.mark.parametrize("seed", range(6))
def test_the_invariant_holds_along_every_blend(seed):
    """K = (ẋ² + g/c)·H² is constant along each single-support blend piece, sampled densely."""
    result = footplan.plan(blended(seed))
    traj = result.sample(2000.0)
    checked = 0
    for k, stance in enumerate(result.stances):
        mask = (traj.stance_step == k) & (traj.phase == "single")
        x, v = traj.com_x[mask], traj.com_velocity_x[mask]
        foot_x, foot_z = stance.foot_x, stance.foot_z
        for blend in result.surface.blends:
            inside = (x > blend.x_start + 1e-9) & (x < blend.x_end - 1e-9)
            if inside.sum() < 3:
                continue
            c = blend.curvature
            d = x[inside] - foot_x
            big_h = blend.height(foot_x) - foot_z - 0.5 * c * d * d
            invariant = (v[inside] ** 2 + G / c) * big_h**2
            assert np.ptp(invariant) <= 1e-10 * max(1.0, abs(G / c)), (k, blend.number)
            checked += 1
    assert checked


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 5000))
def test_vertical_velocity_is_continuous_at_every_blend_edge(seed):
    """ż = h'ẋ has no jump at either edge of any blend (h is C¹): sampled 1e-9 s either side of
    the crossing, and there are no vertical-velocity jumps to report."""
    result = footplan.plan(blended(seed, steps=3))
    assert result.diagnostics.vertical_velocity_jumps == ()
    for stance, step in zip(result.stances, result.steps, strict=True):
        for blend in result.surface.blends:
            for xb in (blend.x_start, blend.x_end):
                if not stance.x_low < xb < stance.x_high:
                    continue
                t = step.apex_time_s + stance.time_at(xb)
                near = result.sample_times([t - 1e-9, t + 1e-9])
                assert abs(near.com_velocity[1, 2] - near.com_velocity[0, 2]) < 1e-7


@pytest.mark.parametrize("seed", range(6))
def test_dual_support_on_blends_matches_an_independent_integration(seed, implementation):
    """Every dual phase, from its start state, ends where DOP853 (in time, on the test's own
    blended surface with the moving pivot) ends, to 1e-10; the phase still joins the two phase
    curves, and apex speeds and ẏ = 0 at the apexes hold."""
    sc = blended(seed, steps=5, dual=True)
    result = footplan.plan(sc)
    surface = SmoothSurface(sc.com_surface.points, sc.com_surface.blend)
    duals = [ph for ph in result.phases if ph.kind == "dual"]
    assert duals and any(p.on_blend for ph in duals for p in ph.motion.pieces)
    for ph in duals:
        a, b = result.steps[ph.step], result.steps[ph.step + 1]
        start = result.sample_times([ph.start_time_s])
        end = result.sample_times([ph.end_time_s - 1e-12])  # the phase's own end state
        state0 = (start.com_x[0], start.com_velocity_x[0], start.com_y[0], start.com_velocity_y[0])
        ref = integrate_dual_smooth(
            surface,
            a.foot_position_world,
            b.foot_position_world,
            state0,
            ph.end_time_s - ph.start_time_s - 1e-12,
        )
        got = (end.com_x[0], end.com_velocity_x[0], end.com_y[0], end.com_velocity_y[0])
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-10)
    for s in result.steps[1:]:
        assert abs(s.apex_com_velocity_y) < 1e-10


@pytest.mark.parametrize(
    ("e0", "ve0"), [(-0.06, 0.25), (-0.02, 0.25), (0.0, 0.25), (0.03, -0.4), (0.05, -0.25)]
)
def test_lateral_speed_peak_on_a_blend_is_the_sampled_maximum(e0, ve0):
    """Over a wide blend the exact peak |ẏ| (at a piece end: inside a piece |ė| has minima
    only) equals the maximum of densely sampled |ẏ|, and is never below it — also where e
    crosses zero or ė changes sign on the blend."""
    from footplan.dynamics.exact_curve import build_exact_curve
    from footplan.dynamics.surface import blended_surface

    surface = blended_surface([(-1.0, 1.05), (0.1, 0.98), (1.2, 1.06)], [0.8])
    curve = build_exact_curve(
        surface,
        step=0,
        foot_x=0.0,
        foot_z=0.0,
        gravity=G,
        anchor_x=0.0,
        anchor_velocity=0.7,
        x_low=-0.5,
        x_high=0.6,
    )
    assert curve.has_blends
    t0, t1 = curve.time_low, curve.time_high
    peak, t_peak = curve.lateral_speed_peak(e0, ve0, t0, t1)
    times = np.linspace(t0, t1, 200_001)
    _, ve, _ = curve.lateral_state_at(e0, ve0, t0, times)
    sampled = float(np.max(np.abs(ve)))
    assert peak >= sampled - 1e-12
    assert peak == pytest.approx(sampled, abs=1e-9)
    assert t0 <= t_peak <= t1


def test_blend_crossings_stop_at_their_predicted_error(monkeypatch):
    """The dual phase map finds where a phase leaves a blend by Newton's method on the
    interpolant; it stops once the predicted error (C·step², quadratic convergence) is below
    1e-15 T — a few iterations, not the limit cycle of rounding (12) — and the crossing times
    are those of a bisection of the same interpolant to 1e-13 T."""
    from footplan.dynamics import dual_phase_map as dpm
    from footplan.scenario.generators import rough_blocks

    monkeypatch.setenv("FOOTPLAN_NUMBA", "0")  # the numpy map (the kernel follows the same rule)
    calls = []
    real = dpm._blend_crossings

    def record(interval, x_b, xv):
        calls.append((interval, x_b.copy(), xv.copy()))
        return real(interval, x_b, xv)

    monkeypatch.setattr(dpm, "_blend_crossings", record)
    footplan.plan(footplan.scenario_from_dict(rough_blocks(20, 2012)))
    monkeypatch.setattr(dpm, "_blend_crossings", real)
    assert calls, "the plan's dual phases cross blends"
    weights = []
    counting = dpm.interpolation_matrix

    def count(grid, u):
        weights.append(u.size)
        return counting(grid, u)

    monkeypatch.setattr(dpm, "interpolation_matrix", count)
    for interval, x_b, xv in calls:
        weights.clear()
        times = dpm._blend_crossings(interval, x_b, xv)
        assert len(weights) <= 4  # Newton iterations (each interpolates once)
        for i, (start, span, duration) in enumerate(zip(*interval, strict=True)):
            lo, hi = start, start + span
            for _ in range(100):  # x(t) increases: bisection of the interpolant
                mid = 0.5 * (lo + hi)
                w = counting(dpm._GRID, np.array([(mid - start) / span]))
                if float(w[0] @ xv[i, 0]) < x_b[i]:
                    lo = mid
                else:
                    hi = mid
            assert abs(times[i] - 0.5 * (lo + hi)) <= 1e-13 * duration  # x rounding: ε|x|/ẋ
