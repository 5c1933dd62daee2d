"""Every infeasibility path: the error names the step, and its remedy works when applied."""

from __future__ import annotations

import copy
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import footplan
from footplan.dynamics.exact_curve import build_exact_curve
from footplan.dynamics.paper_curve import integrate_paper_curve
from footplan.dynamics.surface import ComSurface
from footplan.errors import (
    InfeasiblePlanError,
    LateralPlacementError,
    LateralSpeedError,
    PendulumHeightError,
    SurfaceCoverageError,
    SwingError,
    TransitionError,
)

from .scenarios import feasible_scenario, random_scenario_dict


def flat(vs, xs=None, height=1.0, **extra):
    xs = xs or [0.5 * k for k in range(len(vs))]
    steps = [{"x": x, "z": 0.0, "apex_velocity": v} for x, v in zip(xs, vs, strict=True)]
    steps[0]["y"] = -0.05
    data = {
        "steps": steps,
        "com_surface": {"points": [[-1.0, height], [xs[-1] + 1, height]]},
        "dual_support": {"enabled": False},
        "swing": {"max_speed": 50.0},
    }
    data.update(extra)
    return data


def plan_dict(data, method="exact"):
    return footplan.plan(footplan.scenario_from_dict(data), method=method)


def suggested(err: TransitionError) -> float:
    m = re.search(r"e\.g\. ([0-9.]+)", err.remedy)
    assert m, err.remedy
    return float(m.group(1))


@pytest.mark.parametrize("method", ["exact", "paper"])
def test_too_slow_names_step_and_remedy_works(method):
    data = flat([0.6, 0.6, 3.0, 0.6])
    with pytest.raises(TransitionError) as info:
        plan_dict(data, method)
    err = info.value
    assert err.step == 1 and err.reason == "too_slow"
    assert "transition 1 → 2" in str(err) and "fall back" in str(err)
    assert err.exit_code == 1
    assert 3.0 not in err.next_apex_velocity_range
    data["steps"][2]["apex_velocity"] = suggested(err)
    plan_dict(data, method)


@pytest.mark.parametrize("method", ["exact", "paper"])
def test_too_fast_names_step_and_both_remedies_work(method):
    data = flat([2.0, 0.2])
    with pytest.raises(TransitionError) as info:
        plan_dict(data, method)
    err = info.value
    assert err.step == 0 and err.reason == "too_fast"
    assert "transition 0 → 1" in str(err)
    fixed_next = copy.deepcopy(data)
    fixed_next["steps"][1]["apex_velocity"] = suggested(err)
    plan_dict(fixed_next, method)  # the suggested v_{k+1} works
    fixed_this = copy.deepcopy(data)
    fixed_this["steps"][0]["apex_velocity"] = err.apex_velocity_range.midpoint
    plan_dict(fixed_this, method)  # and so does a v_k inside its interval
    # just outside the interval fails again
    outside = copy.deepcopy(data)
    outside["steps"][0]["apex_velocity"] = err.apex_velocity_range.high * 1.001
    with pytest.raises(TransitionError):
        plan_dict(outside, method)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 5000), factor=st.sampled_from([0.05, 4.0]))
def test_remedy_interval_is_exact(seed, factor):
    """For random terrains: the reported v_{k+1} interval is exactly where the transition
    exists — values just inside plan (transition k), values just outside do not."""
    sc = feasible_scenario(seed, steps=3)
    data = {
        "steps": [{"x": s.x, "z": s.z, "apex_velocity": s.apex_velocity} for s in sc.steps],
        "com_surface": {
            "points": [list(p) for p in sc.com_surface.points],
            "allow_impulses": True,  # the paper's kinked model, as the scenario it copies
        },
        "lateral": {"min_step_width": -1, "max_step_width": 5, "max_com_speed_y": 100},
        "dual_support": {"enabled": False},
        "friction": 2.0,
        "swing": {"max_speed": 50.0},
    }
    data["steps"][0]["y"] = 0.0
    data["steps"][1]["apex_velocity"] *= factor
    try:
        plan_dict(data)
        return
    except SwingError:  # every transition exists; this draw fails on a swing instead
        return
    except TransitionError as err:
        assert err.step in (0, 1)
        k, interval = err.step, err.next_apex_velocity_range
    assert interval is not None
    low = max(interval.low * 1.0001 + 1e-9, 1e-3)  # the schema's smallest apex velocity
    for v, ok in (
        (low, True),
        (interval.high * 0.9999, True),
        (interval.high * 1.0001, False),
    ):
        trial = copy.deepcopy(data)
        trial["steps"][k + 1]["apex_velocity"] = v
        try:
            plan_dict(trial)
            failed_at = None
        except TransitionError as e2:
            failed_at = e2.step
        except SwingError:  # the transitions exist; a very fast step leaves no swing time
            failed_at = None
        assert (failed_at != k) == ok


def test_pendulum_height_not_positive():
    data = flat([0.5, 0.5, 0.5])
    data["steps"][2]["z"] = 1.3  # the surface (1.0 m) is below this foot
    with pytest.raises(PendulumHeightError) as info:
        plan_dict(data)
    err = info.value
    assert err.step == 2 and err.height == pytest.approx(-0.3)
    assert "step 2" in str(err) and "segment 0" in str(err)
    lift = float(re.search(r"by at least ([0-9.]+) m", err.remedy).group(1))
    assert lift == pytest.approx(0.35)
    data["com_surface"]["points"] = [
        [-1.0, 1.0],
        [0.5, 1.0],
        [1.0, 1.0 + lift + 0.3],
        [2.0, 1.0 + lift + 0.3],
    ]
    try:  # lifted by the suggested amount: the pendulum height is fine now
        plan_dict(data)
    except InfeasiblePlanError as again:
        assert not isinstance(again, PendulumHeightError)


def test_surface_must_cover_footholds():
    data = flat([0.5, 0.5, 0.5])
    data["com_surface"]["points"] = [[-1.0, 1.0], [0.8, 1.0]]
    with pytest.raises(SurfaceCoverageError) as info:
        plan_dict(data)
    assert info.value.step == 2 and "foothold 2" in str(info.value)
    assert "last point x >= 1.0000" in info.value.remedy
    data["com_surface"]["points"].append([1.0, 1.0])
    plan_dict(data)


def test_step_width_bound_error_and_remedy():
    data = flat([0.5, 0.5, 0.5], lateral={"max_step_width": 0.05})
    with pytest.raises(LateralPlacementError) as info:
        plan_dict(data)
    err = info.value
    assert err.step == 1 and "max_step_width" in str(err)
    width = float(re.search(r"set lateral.max_step_width to ([0-9.]+)", err.remedy).group(1))
    assert err.required_y not in err.allowed_y  # it was not clamped
    data["lateral"]["max_step_width"] = width + 1e-4
    result = plan_dict(data)
    assert result.steps[1].foot_position_world[1] == pytest.approx(err.required_y, abs=1e-9)
    # the alternative remedy: fix y at the nearest allowed value
    nearest = float(re.search(r"fix steps\[1\]\.y = (-?[0-9.]+)", err.remedy).group(1))
    vy = float(re.search(r"lateral apex speed of (-?[0-9.]+)", err.remedy).group(1))
    data["lateral"]["max_step_width"] = 0.05
    data["steps"] = data["steps"][:2]
    data["steps"][1]["y"] = nearest
    result = plan_dict(data)
    assert result.steps[1].apex_com_velocity_y == pytest.approx(vy, abs=1e-4)


def test_fixed_foot_outside_width_bounds():
    data = flat([0.5, 0.5, 0.5])
    data["steps"][1]["y"] = -0.2  # left foot to the right of the right foot
    with pytest.raises(LateralPlacementError) as info:
        plan_dict(data)
    assert info.value.step == 1 and "given y = -0.2000" in str(info.value)


def test_lateral_speed_bound_error_and_remedy():
    data = flat([0.5, 0.5, 0.5], lateral={"max_com_speed_y": 0.01})
    with pytest.raises(LateralSpeedError) as info:
        plan_dict(data)
    err = info.value
    assert err.step == 0 and err.speed > 0.01 and "t = " in str(err)
    data["lateral"]["max_com_speed_y"] = (
        float(re.search(r"at least ([0-9.]+)", err.remedy).group(1)) + 1e-4
    )
    result = plan_dict(data)
    assert max(s.peak_com_speed_y for s in result.steps) <= data["lateral"]["max_com_speed_y"]


@pytest.mark.parametrize("dual", [False, True])
def test_lateral_errors_come_in_transition_order(dual):
    """A lateral speed error at transition 0 comes before a step-width error at step 3, and a
    width error at step 1 before the speed checks of transition 0 (dual speeds are computed
    together after the placement, but checked in this order)."""
    data = flat(
        [0.5, 0.5, 0.5, 0.5, 0.5], lateral={"max_com_speed_y": 0.01}, dual_support={"enabled": dual}
    )
    data["steps"][3]["y"] = 3.0
    with pytest.raises(LateralSpeedError) as speed:
        plan_dict(data)
    assert speed.value.step == 0
    data["steps"][1]["y"] = -3.0
    with pytest.raises(LateralPlacementError) as width:
        plan_dict(data)
    assert width.value.step == 1


def test_dual_phase_lateral_speed_is_checked_at_its_nodes():
    """With a bound just under the plan's peak lateral speed, and that peak inside a dual
    phase, the error names that transition, a time inside its phase and the peak speed."""
    data = flat(
        [0.5, 0.5, 0.5, 0.5],
        dual_support={"enabled": True, "fraction": 0.5},
        lateral={"com_vy": 0.3},
    )
    result = plan_dict(data)
    traj = result.sample(4000.0)
    dual = traj.phase == "dual"
    fastest = int(np.argmax(np.abs(traj.com_velocity[:, 1]) * dual))
    peak = float(np.max(np.abs(traj.com_velocity[dual, 1])))
    assert peak >= float(np.max(np.abs(traj.com_velocity[~dual, 1]))) - 1e-9  # a dual peak
    data["lateral"]["max_com_speed_y"] = 0.999 * peak
    with pytest.raises(LateralSpeedError) as info:
        plan_dict(data)
    k = int(traj.stance_step[fastest])
    ds = result.transitions[k].dual_support
    assert info.value.step == k
    assert ds.start_time_s <= info.value.time_s <= ds.end_time_s
    # the peak is refined between the collocation nodes (they alone miss it by 0.1 % here)
    assert info.value.speed == pytest.approx(peak, abs=1e-5)
    assert result.steps[k].peak_com_speed_y == pytest.approx(peak, abs=1e-5)


def test_curve_that_stops_and_falls_back():
    """Off-apex anchors (as the dual-support shooting uses) can run out of energy."""
    surface = ComSurface.from_points([(-2.0, 1.0), (2.0, 1.0)])
    with pytest.raises(InfeasiblePlanError, match="falls back"):
        build_exact_curve(
            surface,
            step=4,
            foot_x=0.0,
            foot_z=0.0,
            gravity=9.81,
            anchor_x=-0.5,
            anchor_velocity=0.2,
            x_low=-0.5,
            x_high=0.5,
        )
    with pytest.raises(InfeasiblePlanError, match="falls back"):
        integrate_paper_curve(
            surface,
            step=4,
            foot_x=0.0,
            foot_z=0.0,
            gravity=9.81,
            anchor_x=-0.5,
            anchor_velocity=0.2,
            x_limit=0.5,
            time_step=1e-3,
        )


def test_invalid_method_and_time_step():
    sc = footplan.default_scenario()
    with pytest.raises(footplan.ScenarioError, match="unknown method"):
        footplan.plan(sc, method="rk4")
    with pytest.raises(footplan.ScenarioError, match="time step"):
        footplan.plan(sc, method="paper", time_step=0.0)


def test_random_dicts_raise_only_footplan_errors():
    import numpy as np

    rng = np.random.default_rng(0)
    for _ in range(30):
        data = random_scenario_dict(rng, 4)
        try:
            plan_dict(data)
        except InfeasiblePlanError as err:
            assert err.step is not None and err.remedy
