"""Dual-support transitions (``docs/method.md`` §6): dynamics, forces, friction, shooting,
reporting."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import footplan
from footplan.errors import DualSupportTooLongError, FrictionError, SwingError, round_down
from footplan.io.plan_json import plan_to_dict
from footplan.scenario.generators import rough_blocks
from footplan.scenario.schema import DEFAULT_SCENARIO

from .reference import integrate, integrate_dual
from .scenarios import feasible_scenario

G = 9.81
PROPS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def flat(vs, step=0.6, height=1.0, **extra):
    steps = [{"x": step * k, "z": 0.0, "apex_velocity": v} for k, v in enumerate(vs)]
    steps[0]["y"] = -0.05
    data = {
        "steps": steps,
        "com_surface": {"points": [[-1.0, height], [step * len(vs), height]]},
        "swing": {"max_speed": 50.0},
    }
    data.update(extra)
    return data


def plan_dict(data, method="exact"):
    return footplan.plan(footplan.scenario_from_dict(data), method=method)


def dual_mask(traj):
    return traj.phase == "dual"


def check_force_identities(result, traj):
    sc = result.scenario
    feet = np.array([s.foot_position_world for s in result.steps])
    net = traj.force_left + traj.force_right
    expected = sc.mass * (traj.com_acceleration + np.array([0.0, 0.0, sc.gravity]))
    np.testing.assert_allclose(net, expected, atol=1e-8 * sc.mass * sc.gravity)
    # zero moment about the CoM: Σ (q_i − p) × f_i = 0 with each force at its own foot
    left = np.array([s.side == "left" for s in result.steps])
    k = traj.stance_step
    dual = dual_mask(traj)
    # the trailing foot k is on side(k), the leading foot k+1 on the other side; in single
    # support the other side carries no force, so its position does not matter
    nxt = feet[np.minimum(k + 1, len(feet) - 1)]
    q_left = np.where(left[k][:, None], feet[k], nxt)
    q_right = np.where(left[k][:, None], nxt, feet[k])
    moment = np.cross(q_left - traj.com_position, traj.force_left) + np.cross(
        q_right - traj.com_position, traj.force_right
    )
    scale = sc.mass * sc.gravity
    assert np.max(np.linalg.norm(moment, axis=1)) < 1e-7 * scale
    # the line of action passes through the virtual CoP, on the segment between the feet
    s = traj.load_ratio[dual]
    assert np.all((s >= -1e-12) & (s <= 1 + 1e-12))


def test_default_scenario_has_dual_phases_with_consistent_forces():
    result = footplan.plan(footplan.default_scenario())
    assert all(t.dual_support is not None for t in result.transitions)
    traj = result.sample(1000.0)
    assert dual_mask(traj).sum() > 100
    check_force_identities(result, traj)


def test_dual_phase_matches_independent_ode():
    """Start each phase at the plan's start state; DOP853 on the moving-pivot pendulum must land
    on the plan's end state, and from there on foot k+1 reach apex k+1 at v_{k+1} (≤ 1e-9)."""
    sc = feasible_scenario(21, steps=5, breakpoints=3, dual=True)
    result = footplan.plan(sc)
    points = list(sc.com_surface.points)
    for tr in result.transitions:
        ds = tr.dual_support
        a, b = result.steps[tr.from_step], result.steps[tr.to_step]
        start = result.sample_times([ds.start_time_s + 1e-12])
        state0 = (start.com_x[0], start.com_velocity_x[0], start.com_y[0], start.com_velocity_y[0])
        end = integrate_dual(
            points, a.foot_position_world, b.foot_position_world, state0, ds.duration_s
        )
        plan_end = result.sample_times([ds.end_time_s - 1e-12])
        np.testing.assert_allclose(
            end,
            [
                plan_end.com_x[0],
                plan_end.com_velocity_x[0],
                plan_end.com_y[0],
                plan_end.com_velocity_y[0],
            ],
            atol=2e-9,
            rtol=0,
        )
        apex = integrate(points, b.foot_position_world, end, b.apex_time_s - ds.end_time_s)
        np.testing.assert_allclose(
            apex[:2], [b.foot_position_world[0], b.apex_velocity], atol=1e-9, rtol=0
        )
        assert abs(apex[3]) < 1e-9  # the lateral rule held through the dual phase


def test_continuity_at_every_phase_boundary():
    sc = feasible_scenario(5, steps=6, breakpoints=2, dual=True)
    result = footplan.plan(sc)
    for ph in result.phases[1:]:
        t0 = ph.start_time_s
        near = result.sample_times([t0 - 1e-9, t0 + 1e-9])
        assert np.max(np.abs(np.diff(near.com_position, axis=0))) < 1e-8
        assert np.max(np.abs(np.diff(near.com_velocity[:, :2], axis=0))) < 1e-7
        # ẍ and ÿ are continuous at both ends of a dual phase (s = 0 or 1 there)
        assert np.max(np.abs(np.diff(near.com_acceleration[:, :2], axis=0))) < 1e-6


def test_peak_speed_lower_than_instant_switch_and_load_ratio_monotone():
    for data in (flat([0.6, 0.9, 0.9, 0.9, 0.5], dual_support={"fraction": 0.25}),):
        result = plan_dict(data)
        traj = result.sample(1000.0)
        for tr in result.transitions:
            assert tr.peak_velocity < tr.instant_switch_velocity
            ds = tr.dual_support
            mask = (traj.time_s >= ds.start_time_s) & (traj.time_s <= ds.end_time_s)
            s = traj.load_ratio[mask]
            assert np.all(np.diff(s) >= 0) and s[0] < 0.01 and s[-1] > 0.99
    result = footplan.plan(footplan.default_scenario())
    assert all(t.peak_velocity < t.instant_switch_velocity for t in result.transitions)


def test_apex_velocities_and_lateral_rule_met():
    result = footplan.plan(feasible_scenario(8, steps=6, dual=True))
    apex = result.sample_times([s.apex_time_s for s in result.steps])
    np.testing.assert_allclose(
        apex.com_velocity_x, [s.apex_velocity for s in result.steps], atol=1e-9
    )
    assert np.max(np.abs(apex.com_velocity_y[1:])) < 1e-9


def test_forces_inside_cones_at_1khz_when_plan_succeeds():
    for seed in range(6):
        result = footplan.plan(feasible_scenario(40 + seed, steps=5, dual=True))
        traj = result.sample(1000.0)
        scale = result.scenario.mass * G
        assert np.nanmin(traj.friction_margin_min) > -1e-6 * scale
        check_force_identities(result, traj)


def steep(mu):
    steps = [{"x": 0.0, "y": -0.05, "z": 0.0, "apex_velocity": 0.7}]
    for k in range(1, 5):
        steps.append({"x": 0.5 * k, "z": 0.3 * k * (-1) ** k, "apex_velocity": 0.7})
    return {
        "steps": steps,
        "friction": mu,
        # zigzag blocks too steep to blend at this speed: the paper's kinked model
        "com_surface": {"auto": {"height": 1.0}, "allow_impulses": True, "min_load": 0.0},
        "swing": {"max_speed": 50.0},
    }


def test_low_friction_fails_with_step_time_and_margin():
    with pytest.raises(FrictionError) as info:
        plan_dict(steep(0.1))
    err = info.value
    assert err.exit_code == 1 and err.margin_n < 0 and err.required_friction > 0.1
    msg = str(err)
    assert f"t = {err.time_s:.4f} s" in msg and "friction cone" in msg
    assert ("transition" in msg) or ("step" in msg)
    # the remedy: the μ it asks for makes the whole plan feasible, a little less does not
    plan_dict(steep(err.required_friction * 1.001))
    with pytest.raises(FrictionError):
        plan_dict(steep(err.required_friction * 0.97))


def test_tilted_normals_are_used():
    data = flat([0.6, 0.7, 0.7, 0.6])
    data["steps"][2]["normal"] = [-0.25, 0.1, 1.0]
    result = plan_dict(data)
    traj = result.sample(500.0)
    n = np.array([-0.25, 0.1, 1.0]) / np.linalg.norm([-0.25, 0.1, 1.0])
    side = result.steps[2].side
    force = traj.force_left if side == "left" else traj.force_right
    margin = traj.friction_margin_left if side == "left" else traj.friction_margin_right
    on = (traj.stance_step == 2) & (traj.phase == "single")
    fn = force[on] @ n
    ft = np.linalg.norm(force[on] - fn[:, None] * n, axis=1)
    np.testing.assert_allclose(margin[on], 0.6 * fn - ft, atol=1e-9)
    # a flat-ground force is tilted relative to this normal: the margin differs from +z's
    fz = force[on][:, 2]
    flat_margin = 0.6 * fz - np.linalg.norm(force[on][:, :2], axis=1)
    assert np.max(np.abs(margin[on] - flat_margin)) > 1.0


def test_phase_too_long_reports_the_longest_that_fits():
    data = flat([0.6, 0.6, 0.6], dual_support={"duration_s": 1.5})
    with pytest.raises(DualSupportTooLongError) as info:
        plan_dict(data)
    err = info.value
    assert err.step == 0 and 0.0 < err.longest_duration_s < 1.5
    assert f"{err.longest_duration_s:.4f} s" in str(err)
    ok = copy.deepcopy(data)
    ok["dual_support"]["duration_s"] = err.longest_duration_s * 0.99
    try:
        plan_dict(ok)  # the phase fits; so long a phase leaves the swing foot little time
    except SwingError as swing:
        assert swing.step == 1
    bad = copy.deepcopy(data)
    bad["dual_support"]["duration_s"] = err.longest_duration_s * 1.02
    with pytest.raises(DualSupportTooLongError):
        plan_dict(bad)


def test_per_transition_overrides():
    data = flat([0.6, 0.7, 0.7, 0.6], dual_support={"fraction": 0.2})
    data["steps"][2]["dual_support"] = {"enabled": False}
    data["steps"][3]["dual_support"] = {"duration_s": 0.1}
    result = plan_dict(data)
    assert result.transitions[1].dual_support is None
    assert result.transitions[2].dual_support.duration_s == pytest.approx(0.1, abs=1e-12)
    first = result.transitions[0]
    assert first.dual_support.duration_s == pytest.approx(
        0.2
        * footplan.plan(
            footplan.scenario_from_dict(flat([0.6, 0.7, 0.7, 0.6], dual_support={"enabled": False}))
        )
        .transitions[0]
        .duration_s,
        abs=1e-12,
    )


def test_disabled_dual_support_gives_instant_switches():
    data = flat([0.6, 0.7, 0.6], dual_support={"enabled": False})
    result = plan_dict(data)
    assert all(t.dual_support is None for t in result.transitions)
    assert set(result.sample(200.0).phase) == {"single"}
    assert plan_to_dict(result)["transitions"][0]["dual_support"] is None


def test_quintic_model_is_reported_not_realisable():
    data = flat([0.6, 0.8, 0.8, 0.6], dual_support={"model": "quintic"})
    result = plan_dict(data)
    instant = plan_dict(flat([0.6, 0.8, 0.8, 0.6], dual_support={"enabled": False}))
    for a, b in zip(result.steps, instant.steps, strict=True):
        assert a.apex_time_s == pytest.approx(b.apex_time_s, abs=1e-12)
    for tr in result.transitions:
        q = tr.quintic
        assert q is not None and not q.realisable and q.max_moment_residual > 1e-4
        assert tr.dual_support is None
    traj = result.sample(1000.0)
    assert "blend" in set(traj.phase)
    for ph in result.phases[1:]:
        near = result.sample_times([ph.start_time_s - 1e-9, ph.start_time_s + 1e-9])
        assert np.max(np.abs(np.diff(near.com_acceleration, axis=0))) < 1e-5
    rough = copy.deepcopy(footplan.scenario.schema.DEFAULT_SCENARIO)
    rough["dual_support"] = {"model": "quintic"}
    rough["com_surface"]["allow_impulses"] = True  # the demo's blend was on the kinked surface
    residuals = [t.quintic.max_moment_residual for t in plan_dict(rough).transitions]
    assert min(residuals) > 0.05  # N·m: no pair of point contacts can produce the blend
    # the dynamic model has no moment residual
    dynamic = plan_dict(flat([0.6, 0.8, 0.8, 0.6])).sample(1000.0)
    assert np.max(dynamic.moment_residual) < 1e-6 * 60 * G


def test_paper_method_with_dual_support_agrees():
    sc = footplan.default_scenario()
    exact = footplan.plan(sc)
    paper = footplan.plan(sc, method="paper", time_step=1e-4)
    for a, b in zip(exact.steps, paper.steps, strict=True):
        assert a.apex_time_s == pytest.approx(b.apex_time_s, abs=2e-3)
        assert a.foot_position_world[1] == pytest.approx(b.foot_position_world[1], abs=5e-4)


def test_plan_json_reports_dual_support():
    d = plan_to_dict(footplan.plan(footplan.default_scenario()))
    ds = d["transitions"][0]["dual_support"]
    assert set(ds) >= {"start_time_s", "end_time_s", "start_x", "end_x", "duration_s"}
    assert ds["start_time_s"] < d["transitions"][0]["switch_time_s"] < ds["end_time_s"]
    assert ds["start_x"] < d["transitions"][0]["switch_x"] < ds["end_x"]


@PROPS
@given(seed=st.integers(0, 10_000), n=st.integers(2, 5), fraction=st.floats(0.05, 0.35))
def test_force_identities_random(seed, n, fraction):
    sc = feasible_scenario(seed, steps=n, breakpoints=2, dual=True)
    data_sc = footplan.Scenario(
        steps=sc.steps,
        name=sc.name,
        gravity=sc.gravity,
        mass=sc.mass,
        friction=sc.friction,
        com_surface=sc.com_surface,
        lateral=sc.lateral,
        swing=sc.swing,
        dual_support=footplan.scenario_from_dict(
            {
                "steps": [
                    {"x": 0, "y": 0, "z": 0, "apex_velocity": 1},
                    {"x": 1, "z": 0, "apex_velocity": 1},
                ],
                "dual_support": {"fraction": fraction},
            }
        ).dual_support,
    )
    try:
        result = footplan.plan(data_sc)
    except (DualSupportTooLongError, FrictionError, SwingError):
        return
    traj = result.sample(400.0)
    check_force_identities(result, traj)
    assert np.nanmin(traj.friction_margin_min) > -1e-6 * sc.mass * G
    assert math.isfinite(result.diagnostics.min_friction_margin)


def test_internal_force_maximises_the_worst_margin(implementation):
    """The closed-form τ is at least as good as the best of a dense grid of τ (random forces,
    load ratios, tilted normals), compiled or in numpy."""
    from footplan.contact.forces import friction_margin, split_dual

    rng = np.random.default_rng(3)
    n = 60
    net = rng.normal(size=(n, 3)) * [80.0, 40.0, 60.0] + [0.0, 0.0, 600.0]
    s = rng.uniform(0.0, 1.0, n)
    q_t = rng.normal(size=(n, 3)) * 0.1
    q_l = q_t + np.array([0.6, 0.15, 0.25])
    n_t = np.array([0.1, 0.0, 1.0]) / np.linalg.norm([0.1, 0.0, 1.0])
    n_l = np.array([-0.2, 0.1, 1.0]) / np.linalg.norm([-0.2, 0.1, 1.0])
    *_, m_t, m_l = split_dual(
        net, s, q_t, q_l, normal_trailing=n_t, mu_trailing=0.5, normal_leading=n_l, mu_leading=0.7
    )
    best = np.minimum(m_t, m_l)
    taus = np.linspace(-1500.0, 1500.0, 20001)
    for i in range(n):
        e = (q_l[i] - q_t[i]) / np.linalg.norm(q_l[i] - q_t[i])
        f_t = (1 - s[i]) * net[i] + taus[:, None] * e
        f_l = s[i] * net[i] - taus[:, None] * e
        grid = np.minimum(friction_margin(f_t, n_t, 0.5), friction_margin(f_l, n_l, 0.7))
        assert best[i] >= grid.max() - 1e-6
        np.testing.assert_allclose(m_t[i] if m_t[i] < m_l[i] else m_l[i], best[i])


def test_friction_summary_per_transition_matches_a_loop_and_keeps_nan_quiet():
    """The per-transition least margin of a loaded foot (≥ 5 % of M·g: not the 0 of an
    unloading foot) is positive and at most that of the check grid's loaded feet, and the
    largest internal force equals a loop over the transitions; a NaN internal force propagates
    without a floating-point error, under the planner's errstate, as np.max does."""
    import dataclasses

    from footplan.contact.check_grid import check_kinematics
    from footplan.contact.friction import check_friction
    from footplan.contact.loads import contact_loads

    result = footplan.plan(feasible_scenario(7, steps=5, dual=True))
    kin = check_kinematics(result.motion)
    loads = contact_loads(result.motion, kin)
    summary = check_friction(result.motion, kin, loads)
    two = kin.phase != "single"
    for k in np.unique(kin.stance_step[two]).tolist():
        mask = two & (kin.stance_step == k)
        floor = 0.05 * result.scenario.mass * result.scenario.gravity
        loaded = [
            np.where(force[:, 2] >= floor, margin, np.inf)[mask]  # flat ground: n = e_z
            for force, margin in (
                (loads.force_left, loads.friction_margin_left),
                (loads.force_right, loads.friction_margin_right),
            )
        ]
        assert 0.0 < summary.dual_min_margin[k] <= min(np.min(m) for m in loaded) + 1e-9
        assert summary.dual_max_internal[k] == np.max(np.abs(loads.internal_force[mask]))
    internal = loads.internal_force.copy()
    first = int(np.flatnonzero(two)[0])
    internal[first] = np.nan
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        nan_loads = dataclasses.replace(loads, internal_force=internal)
        quiet = check_friction(result.motion, kin, nan_loads)
    k = int(kin.stance_step[first])
    assert math.isnan(quiet.dual_max_internal[k])


@pytest.mark.parametrize("seed", [2, 9, 21])
def test_batched_node_kinematics_equal_each_phase_on_its_own(seed):
    """fill_node_kinematics (all dual phases at once) gives each phase's lateral node states as
    evaluating that phase's pieces at the node times does (interpolation, an independent path),
    and as the per-piece products of node_states."""
    from footplan.dynamics.moving_pivot import DualPhaseMotion, fill_node_kinematics

    result = footplan.plan(feasible_scenario(seed, steps=6, dual=True))
    duals = [ph for ph in result.phases if ph.kind == "dual"]
    assert any(len(ph.motion.pieces) > 1 for ph in duals)  # breakpoints crossed
    fresh = [
        DualPhaseMotion(
            step=m.step,
            duration=m.duration,
            trailing=m.trailing,
            leading=m.leading,
            pieces=m.pieces,
        )
        for m in (ph.motion for ph in duals)
    ]
    keys = [
        (ph.lateral_start[0], ph.lateral_start[1], ph.foot_y_trailing, ph.foot_y_leading)
        for ph in duals
    ]
    fill_node_kinematics([(m, *key) for m, key in zip(fresh, keys, strict=True)])
    for ph, m in zip(duals, fresh, strict=True):  # the phase map's node states, batched
        _, planned, _, lam_planned = ph.motion.sagittal_nodes
        _, own, _, lam_own = m.sagittal_nodes
        for a, b in zip((*planned, lam_planned), (*own, lam_own), strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-12)
    for m, key in zip(fresh, keys, strict=True):
        times, (x, vx, ax, y, vy, ay) = m.node_kinematics(*key)
        y_ref, vy_ref, ay_ref = m.lateral(*key, times=times)
        np.testing.assert_allclose(y, y_ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(vy, vy_ref, rtol=0, atol=1e-11)
        np.testing.assert_allclose(ay, ay_ref, rtol=0, atol=1e-9)
        y_own, vy_own = m.node_states(m.lateral_coefficients(*key))
        np.testing.assert_allclose(y, y_own, rtol=0, atol=1e-14)
        np.testing.assert_allclose(vy, vy_own, rtol=0, atol=1e-14)
        x_ref, vx_ref, ax_ref = m.sagittal(times)
        np.testing.assert_allclose(x, x_ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(vx, vx_ref, rtol=0, atol=1e-11)
        np.testing.assert_allclose(ax, ax_ref, rtol=0, atol=1e-9)


@pytest.mark.parametrize("seed", [3, 5, 12, 22, 33])
def test_dual_lateral_speed_peak_is_never_above_the_true_peak(seed):
    """The refined peak of each dual phase is |ẏ| at its reported time, is not above the peak
    of a dense sampling (refined around its maximum), and is within 1e-6 m/s of it —
    breakpoints between nodes included (phases of 45 % of the step)."""
    import dataclasses

    from footplan.planning.lateral import DualSpeedCheck, dual_speed_peaks

    scenario = feasible_scenario(seed, steps=6, dual=True)
    scenario = dataclasses.replace(
        scenario, dual_support=dataclasses.replace(scenario.dual_support, fraction=0.45)
    )
    result = footplan.plan(scenario, contacts=False)
    duals = [ph for ph in result.phases if ph.kind == "dual"]
    assert any(len(ph.motion.pieces) > 1 for ph in duals)
    for ph in duals:
        key = (ph.lateral_start[0], ph.lateral_start[1], ph.foot_y_trailing, ph.foot_y_leading)
        ((speed, t_peak),) = dual_speed_peaks([DualSpeedCheck(0.0, ph.motion, *key)])
        assert abs(ph.motion.lateral(*key, times=np.array([t_peak]))[1][0]) == pytest.approx(
            speed, abs=1e-13
        )
        t = np.linspace(0.0, ph.motion.duration, 4001)
        i = int(np.argmax(np.abs(ph.motion.lateral(*key, times=t)[1])))
        near = np.linspace(t[max(i - 1, 0)], t[min(i + 1, t.size - 1)], 4001)
        true = float(np.max(np.abs(ph.motion.lateral(*key, times=near)[1])))
        assert speed <= true + 1e-12
        assert speed >= true - 1e-6


def test_lateral_velocity_at_one_time_per_phase_is_the_motions_own():
    """The batched ẏ of the speed-peak refinement (one time per phase, on line and blend
    pieces alike) is what :meth:`DualPhaseMotion.lateral` gives there."""
    from footplan.planning.lateral import DualSpeedCheck, _lateral_velocity_at

    result = footplan.plan(footplan.scenario_from_dict(rough_blocks(8, 2012)), contacts=False)
    duals = [ph for ph in result.phases if ph.kind == "dual"]
    checks = [
        DualSpeedCheck(0.0, ph.motion, *ph.lateral_start, ph.foot_y_trailing, ph.foot_y_leading)
        for ph in duals
    ]
    rng = np.random.default_rng(0)
    on_blend = 0
    for _ in range(5):
        t = np.array([rng.uniform(0.0, ph.motion.duration) for ph in duals])
        fast = _lateral_velocity_at(checks, t)
        for check, t_j, v in zip(checks, t.tolist(), fast.tolist(), strict=True):
            ref = check.motion.lateral(*check.key, times=np.array([t_j]))[1][0]
            assert v == pytest.approx(ref, abs=1e-14)
            starts = [p.time_start for p in check.motion.pieces]
            on_blend += check.motion.pieces[int(np.searchsorted(starts, t_j) - 1)].on_blend
    assert on_blend > 0


def test_every_kink_crossed_is_a_reported_jump_in_dual_support_too():
    """plan.json's vertical_velocity_jumps hold one jump per surface kink the CoM crosses, in
    single and in dual support (the kinks crossed during dual support used to be missing: 7 of
    13 on the built-in default's kinked surface), each equal to the step of ż in the sampled
    trajectory."""
    data = copy.deepcopy(DEFAULT_SCENARIO)
    data["com_surface"]["allow_impulses"] = True
    result = plan_dict(data)
    jumps = plan_to_dict(result)["vertical_velocity_jumps"]
    xs = result.surface.breakpoints_x
    x_first, x_last = (
        result.steps[0].foot_position_world[0],
        result.steps[-1].foot_position_world[0],
    )
    crossed = [x for x in xs[1:-1] if x_first < x < x_last]
    assert sorted(j["x"] for j in jumps) == pytest.approx(crossed, abs=1e-12)
    assert {j["phase"] for j in jumps} == {"single", "dual"}
    assert sum(j["phase"] == "dual" for j in jumps) >= 7
    for j in jumps:
        near = result.sample_times([j["time_s"] - 1e-9, j["time_s"] + 1e-9])
        assert near.com_position[:, 0] == pytest.approx([j["x"], j["x"]], abs=1e-8)
        step = near.com_velocity[1, 2] - near.com_velocity[0, 2]
        assert step == pytest.approx(j["jump_vz"], abs=1e-6)
        assert j["step"] == int(near.stance_step[0])


def _assert_starts_as_newton_alone(scenario, fast, monkeypatch):
    """The dual phases of ``fast`` start (and end) where Newton's method alone, iterated
    until its own rule stops it, makes them: to 2e-13 s (and m)."""
    from footplan.planning import dual_transition

    monkeypatch.setattr(dual_transition, "HERMITE_TOLERANCE_S", 0.0)  # Newton only
    slow = footplan.plan(scenario, contacts=False)
    for a, b in zip(fast.transitions, slow.transitions, strict=True):
        assert a.dual_support is not None and b.dual_support is not None
        assert a.dual_support.start_time_s == pytest.approx(b.dual_support.start_time_s, abs=2e-13)
        assert a.dual_support.end_x == pytest.approx(b.dual_support.end_x, abs=2e-13)


@pytest.mark.parametrize("seed", [1, 5, 2012])
def test_the_hermite_root_is_the_root_newton_converges_to(seed, monkeypatch):
    """Where the shooting stops after two evaluations on the root of their cubic Hermite
    interpolant, the dual phases start where Newton's method, iterated until its own rule
    stops it, makes them start: to 2e-13 s."""
    from footplan.planning import dual_transition

    accepted = []
    hermite = dual_transition.hermite_cubic_root

    def counted(previous, current):
        root = hermite(previous, current)
        accepted.append(root is not None and root.predicted < dual_transition.HERMITE_TOLERANCE_S)
        return root

    scenario = footplan.scenario_from_dict(rough_blocks(12, seed))
    monkeypatch.setattr(dual_transition, "hermite_cubic_root", counted)
    fast = footplan.plan(scenario, contacts=False)
    assert sum(accepted) >= 5
    _assert_starts_as_newton_alone(scenario, fast, monkeypatch)


@pytest.mark.parametrize("trusted", [False, True])
def test_roots_taken_on_their_estimate_are_verified(trusted, monkeypatch):
    """A Hermite root taken on its estimated error stands only if the phase from it ends on the
    backward curve to |r| / r′ < 1e-13 s; else Newton's method goes on from it. Either way the
    phases start where Newton's method alone makes them start (to 2e-13 s). ``trusted``: every
    cubic root is taken unverified (its estimate forced to 0), so some fail the check."""
    from footplan.planning import dual_transition

    taken, again = [], []
    hermite, unverified = dual_transition.hermite_cubic_root, dual_transition._unverified_roots

    def estimate(previous, current):
        root = hermite(previous, current)
        if root is not None and trusted:
            root = root._replace(estimated=0.0)
        taken.append(
            root is not None
            and root.predicted >= dual_transition.HERMITE_TOLERANCE_S
            and root.estimated < dual_transition.HERMITE_TOLERANCE_S
        )
        return root

    def checked(*args):
        out = unverified(*args)
        again.extend(out)
        return out

    data = rough_blocks(20, 2012)
    if trusted:  # (the kinked plan's last root is 1e-11 s off: it fails)
        data = dict(data, com_surface={**data["com_surface"], "allow_impulses": True})
    scenario = footplan.scenario_from_dict(data)
    monkeypatch.setattr(dual_transition, "hermite_cubic_root", estimate)
    monkeypatch.setattr(dual_transition, "_unverified_roots", checked)
    fast = footplan.plan(scenario, contacts=False)
    assert sum(taken) >= (1 if trusted else 2)
    assert bool(again) == trusted
    _assert_starts_as_newton_alone(scenario, fast, monkeypatch)


def test_hermite_root_of_a_known_function():
    """The cubic Hermite root through two Newton evaluations of r(τ) = tanh(τ − τ*) +
    0.3 (τ − τ*)²: within 1e-15 of τ* once the steps contract; refused (None) far away."""
    from footplan.planning.dual_transition import (
        HERMITE_TOLERANCE_S,
        Evaluation,
        hermite_cubic_root,
    )

    def hermite_root(previous, current):  # (the root the shooting takes without a check)
        found = hermite_cubic_root(previous, current)
        return found.tau if found is not None and found.predicted < HERMITE_TOLERANCE_S else None

    root = 0.37

    def evaluate(tau):
        e = tau - root
        return Evaluation(tau, math.tanh(e) + 0.3 * e * e, 1.0 - math.tanh(e) ** 2 + 0.6 * e)

    first = evaluate(root + 2e-3)
    second = evaluate(first.tau - first.residual / first.slope)
    found = hermite_root(first, second)
    assert found is not None and abs(found - root) <= 1e-15
    newton = second.tau - second.residual / second.slope
    assert abs(newton - root) > 1e-13  # (a Newton step alone: C e² = 4e-13 off)
    far = evaluate(root + 0.5)
    assert hermite_root(far, evaluate(far.tau - far.residual / far.slope)) is None
    assert hermite_root(None, second) is None


def test_lateral_coefficients_are_kept_per_key_and_not_shared():
    """A motion keeps its lateral coefficients per (y₀, ẏ₀, y_k, y_{k+1}): the same as a fresh
    motion's, and a caller's changes to the returned list do not reach the next caller."""
    import dataclasses

    result = footplan.plan(footplan.scenario_from_dict(rough_blocks(6, 2012)), contacts=False)
    motion = next(
        ph.motion for ph in result.phases if ph.kind == "dual" and len(ph.motion.pieces) > 2
    )
    key = (0.01, -0.2, 0.1, -0.1)
    first = motion.lateral_coefficients(*key)
    first.append((9.0, 9.0, 9.0, 9.0))
    fresh = dataclasses.replace(motion, _coefficient_cache={})
    assert motion.lateral_coefficients(*key) == fresh.lateral_coefficients(*key)
    assert len(motion.lateral_coefficients(*key)) == len(motion.pieces)
    other = motion.lateral_coefficients(0.0, 0.0, 0.0, 1.0)
    assert other != motion.lateral_coefficients(*key)


def test_plan_raises_the_sized_error_with_the_longest_phase():
    """plan() solves its dual phases sized (the replan's unsized failure never reaches it):
    the public error itself, its longest phase in the message, the remedy and the field."""
    data = flat([0.6, 0.6, 0.6], dual_support={"duration_s": 1.5})
    with pytest.raises(DualSupportTooLongError) as info:
        plan_dict(data)
    err = info.value
    assert type(err) is DualSupportTooLongError and err.duration_s == 1.5
    assert f"the longest phase that fits is {err.longest_duration_s:.4f} s" in err.message
    assert err.remedy is not None and round_down(err.longest_duration_s, 4) in err.remedy
