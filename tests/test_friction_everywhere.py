"""Friction everywhere (issue 16, item 6; ``docs/method.md`` §6.2): an accepted plan keeps every
loaded foot inside its friction cone at every sample, at any rate — checked here on the
trajectory's own force columns with a margin computed independently of the planner."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import footplan
from footplan.errors import FrictionError
from footplan.io.plan_json import plan_json
from footplan.scenario.generators import KINDS, generate

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
LOADED = 1e-6  # a foot carrying more than 1e-6·M·g is loaded (the tests' own threshold)


def foot_forces(plan: footplan.Plan, traj: footplan.Trajectory):
    """Per side: (f_n, ‖f_t‖, μ) of that foot at every sample where it is in contact (rows of the
    others are dropped), from the force columns and the footholds' normals and μ."""
    fh = plan.motion.footholds
    n = len(fh.side)
    k = traj.stance_step
    two = traj.phase != "single"
    out = {}
    for side, force in (("left", traj.force_left), ("right", traj.force_right)):
        own = np.array([fh.side[i] == side for i in range(n)])
        # the foot of this side in contact: the stance foot, or the other foot of a dual phase
        step = np.where(own[k], k, np.where(two, np.minimum(k + 1, n - 1), -1))
        touching = (step >= 0) & (own[np.maximum(step, 0)])
        step, f = step[touching], force[touching]
        normal = fh.normal[step]
        fn = np.einsum("ij,ij->i", f, normal)
        ft = np.linalg.norm(f - fn[:, None] * normal, axis=1)
        out[side] = (fn, ft, fh.friction[step], traj.time_s[touching])
    return out


def least_loaded_margin(plan: footplan.Plan, traj: footplan.Trajectory) -> float:
    """min μ f_n − ‖f_t‖ (N) over loaded feet (f_n > LOADED·M·g)."""
    floor = LOADED * plan.scenario.mass * plan.scenario.gravity
    least = np.inf
    for fn, ft, mu, _ in foot_forces(plan, traj).values():
        loaded = fn > floor
        if loaded.any():
            least = min(least, float(np.min(mu[loaded] * fn[loaded] - ft[loaded])))
    return least


def with_friction(scenario: footplan.Scenario, mu: float) -> footplan.Scenario:
    return dataclasses.replace(
        scenario,
        friction=mu,
        steps=tuple(dataclasses.replace(s, friction=mu) for s in scenario.steps),
    )


def printed_friction(err: FrictionError) -> float:
    m = re.search(r"to at least ([0-9.]+)", err.remedy or "")
    assert m, err.remedy
    return float(m.group(1))


@pytest.mark.parametrize("name", ["rough_points.yaml", "flat_0p7.toml"])
def test_printed_friction_plans_and_every_loaded_sample_is_inside_its_cone(name):
    """At the μ the error prints, the plan is accepted and no sample at any of three rates has
    a loaded foot outside its cone (on main: flat_0p7 failed again at its printed 0.235, and
    rough_points planned at 0.278 with samples 0.11 N outside). Just under the printed value
    (by its last digit) the plan is refused: the printed μ is tight."""
    base = footplan.load_scenario(EXAMPLES / name)
    with pytest.raises(FrictionError) as info:
        footplan.plan(with_friction(base, 0.05))
    mu = printed_friction(info.value)
    assert info.value.required_friction <= mu  # rounded up, not down
    plan = footplan.plan(with_friction(base, mu))
    for rate in (1000.0, 1733.0, 4099.0):
        assert least_loaded_margin(plan, plan.sample(rate)) >= 0.0, rate
    with pytest.raises(FrictionError):
        footplan.plan(with_friction(base, round(mu - 0.001, 3)))


@settings(max_examples=8, deadline=None)
@given(
    kind=st.sampled_from(KINDS),
    steps=st.integers(4, 5),
    seed=st.integers(0, 1000),
    factor=st.floats(1.0, 1.005),
    rate=st.floats(150.0, 2500.0),
)
def test_random_plans_never_show_a_loaded_foot_outside_its_cone(kind, steps, seed, factor, rate):
    """Generated terrains (dual support, smooth CoM surfaces) with μ just above what the
    friction error says the plan needs: either the plan is refused, or no sample at a random
    rate has a loaded foot outside its cone (on main, most such draws planned with samples up to
    0.24 N outside)."""
    scenario = footplan.scenario_from_dict(generate(kind, steps, seed))
    try:
        footplan.plan(with_friction(scenario, 0.05))
    except FrictionError as err:
        need = err.required_friction
    else:  # pragma: no cover - μ = 0.05 holds no generated walk
        raise AssertionError("planned at μ = 0.05")
    try:
        plan = footplan.plan(with_friction(scenario, need * factor))
    except FrictionError:
        return
    assert least_loaded_margin(plan, plan.sample(rate)) >= 0.0


def test_plan_json_reports_the_least_loaded_margin_and_where():
    """With dual support the reported least margin is no longer the 0 of an unloading foot:
    it is positive and matches the samples of feet carrying ≥ 5 % of M·g; it and the largest
    ‖f_t‖/f_n name a time inside the plan, an existing step and that step's foot."""
    plan = footplan.plan(footplan.load_scenario(EXAMPLES / "flat_0p7.toml"))
    data = json.loads(plan_json(plan))
    steps = data["steps"]
    margin = data["min_friction_margin"]
    assert margin is not None and margin > 0.0
    for key in ("min_friction_margin", "required_friction"):
        k = data[f"{key}_step"]
        assert 0 <= k < len(steps)
        assert data[f"{key}_foot"] == steps[k]["side"]
        assert 0.0 <= data[f"{key}_time_s"] <= plan.duration_s
        contact = (steps[k]["contact_start_time_s"], steps[k]["contact_end_time_s"])
        assert contact[0] - 1e-9 <= data[f"{key}_time_s"] <= contact[1] + 1e-9
    for tr in data["transitions"]:
        assert tr["dual_support"]["min_friction_margin"] > 0.0
    traj = plan.sample(4000.0)
    floor = 0.05 * plan.scenario.mass * plan.scenario.gravity
    sampled, ratio = np.inf, 0.0
    for fn, ft, mu, _ in foot_forces(plan, traj).values():
        loaded = fn >= floor
        sampled = min(sampled, float(np.min(mu[loaded] * fn[loaded] - ft[loaded])))
        some = fn > LOADED * plan.scenario.mass * plan.scenario.gravity
        ratio = max(ratio, float(np.max(ft[some] / fn[some])))
    assert margin == pytest.approx(sampled, rel=0.03)
    # the largest ratio includes the limit where a foot unloads, which the samples approach
    assert ratio - 1e-9 <= data["required_friction"] <= ratio + 2e-3
    assert data["required_friction"] < plan.scenario.friction


def test_the_cone_search_evaluates_few_phases(monkeypatch):
    """Each evaluation of a phase costs ~0.5 ms of fixed overhead whatever its number of times,
    so the search keeps their count low: on rough_blocks(20, 2012) — two phases searched
    densely, one zoomed for the least ρ, one for the least loaded margin — at most 7 (a dense
    grid each, 3 wide zoom rounds for ρ, 2 for the reported margin); main spent 18 (7 narrow
    rounds each, the refined point and the probe points of the margin evaluated again)."""
    from footplan.contact import cone_search
    from footplan.scenario.generators import rough_blocks

    scenario = footplan.scenario_from_dict(rough_blocks(20, 2012))
    calls: list[int] = []
    real = cone_search.phase_kinematics

    def counted(surface, phase, times):
        calls.append(times.size)
        return real(surface, phase, times)

    monkeypatch.setattr(cone_search, "phase_kinematics", counted)
    plan = footplan.plan(scenario)
    assert 0 < len(calls) <= 7
    assert plan.diagnostics.min_friction_margin > 0.0


def edge_of_friction_motion():
    """rough_blocks(20, 2012) at μ = 0.26, just above its need: every phase is searched
    densely. Returns the plan's motion."""
    from footplan.scenario.generators import rough_blocks

    scenario = with_friction(footplan.scenario_from_dict(rough_blocks(20, 2012)), 0.26)
    return footplan.plan(scenario).motion


def test_close_single_phases_are_searched_in_one_pass(monkeypatch):
    """At the edge of friction every single-support phase is close to its cone; their dense
    grids come from one pass over the stance table, not one phase evaluation each (main: 20)."""
    from footplan.contact import cone_search
    from footplan.motion.schedule import SinglePhase

    motion = edge_of_friction_motion()
    kinds: list[str] = []
    real = cone_search.phase_kinematics

    def counted(surface, phase, times):
        kinds.append(type(phase).__name__)
        return real(surface, phase, times)

    monkeypatch.setattr(cone_search, "phase_kinematics", counted)
    rows = cone_search.search_cones(motion)
    singles = [i for i, p in enumerate(motion.phases) if isinstance(p, SinglePhase)]
    dense = [i for i in singles if np.count_nonzero(rows.phase == i) > cone_search.SCREEN_SINGLE]
    assert len(dense) == len(singles) > 0  # all searched densely ...
    assert "SinglePhase" not in kinds  # ... without a per-phase evaluation


def test_single_rows_agree_with_the_sampling_path():
    """The batched stance-table rows of the single-support phases equal, to rounding, the rows
    of the path trajectory sampling takes (``phase_kinematics`` phase by phase)."""
    from footplan.contact.cone_search import phase_rows, single_rows
    from footplan.motion.schedule import SinglePhase

    motion = edge_of_friction_motion()
    singles = [i for i, p in enumerate(motion.phases) if isinstance(p, SinglePhase)]
    batch = single_rows(motion, singles, 33)
    for j, i in enumerate(singles):
        mine = slice(33 * j, 33 * (j + 1))
        ref = phase_rows(motion, i, batch.time_s[mine])
        assert np.all(batch.phase[mine] == i)
        np.testing.assert_allclose(batch.margin_n[mine, 0], ref.margin_n[:, 0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(
            batch.ratio_margin[mine, 0], ref.ratio_margin[:, 0], rtol=0, atol=1e-12
        )
