"""The batched dual-support phase map (footplan.dynamics.dual_phase_map): batching changes
nothing, the Jacobian is the derivative of the map, the recorded node states are the pieces'
motion."""

from __future__ import annotations

import numpy as np
import pytest

import footplan
from footplan.dynamics.dual_phase_map import phase_map
from footplan.dynamics.moving_pivot import DualPhaseMotion, PivotPiece
from footplan.dynamics.pivot_bases import prepare_caches
from footplan.motion.schedule import DualPhase
from footplan.scenario.generators import rough_blocks

from .scenarios import dual_phase_caches, feasible_scenario


def _dual_starts(scenario):
    """(caches, x0, v0) of every dual phase of the planned scenario, and the plan."""
    result = footplan.plan(scenario)
    return (*dual_phase_caches(result), result)


@pytest.fixture(scope="module")
def rough():
    caches, x0, v0, result = _dual_starts(footplan.scenario_from_dict(rough_blocks(12, 2012)))
    prepare_caches(caches)
    return caches, x0, v0, result


def test_batched_equals_one_at_a_time(rough, implementation):
    caches, x0, v0, _ = rough
    batched = phase_map(caches, x0, v0)
    assert sum(len(p) for p in batched.pieces) > len(caches)  # breakpoints are crossed
    for j, cache in enumerate(caches):
        alone = phase_map([cache], x0[j : j + 1], v0[j : j + 1])
        assert alone.x_end[0] == pytest.approx(batched.x_end[j], abs=1e-14)
        assert alone.v_end[0] == pytest.approx(batched.v_end[j], abs=1e-14)
        np.testing.assert_allclose(alone.jacobian[0], batched.jacobian[j], atol=1e-12)
        assert [p[2] for p in alone.pieces[0]] == [p[2] for p in batched.pieces[j]]


def test_jacobian_matches_finite_differences(rough, implementation):
    caches, x0, v0, _ = rough
    base = phase_map(caches, x0, v0, record=False)
    # phases crossing blends are solved by collocation to ~1e-12: a fourth-order stencil with
    # a wide step keeps that noise (~1e-12 / h) and the truncation error (~h⁴) both small
    h = 1e-4
    for col, (dx, dv) in enumerate(((h, 0.0), (0.0, h))):
        at = [phase_map(caches, x0 + k * dx, v0 + k * dv, record=False) for k in (-2, -1, 1, 2)]
        d_x = (at[0].x_end - 8 * at[1].x_end + 8 * at[2].x_end - at[3].x_end) / (12 * h)
        d_v = (at[0].v_end - 8 * at[1].v_end + 8 * at[2].v_end - at[3].v_end) / (12 * h)
        np.testing.assert_allclose(base.jacobian[:, col], d_x, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(base.jacobian[:, 2 + col], d_v, rtol=1e-6, atol=1e-7)


def test_plan_meets_the_end_state_it_shoots_for(rough, implementation):
    """The recorded end state is the motion's and lands on the curve through apex k+1."""
    caches, x0, v0, result = rough
    mapped = phase_map(caches, x0, v0)
    duals = [ph for ph in result.phases if isinstance(ph, DualPhase)]
    for j, ph in enumerate(duals):
        x_end, v_end = ph.motion.end_state
        assert mapped.x_end[j] == pytest.approx(x_end, abs=1e-13)
        assert mapped.v_end[j] == pytest.approx(v_end, abs=1e-13)


@pytest.mark.parametrize("seed", [3, 17, 2012])
def test_recorded_node_states_match_the_pieces(seed, implementation):
    scenario = feasible_scenario(seed, steps=6, dual=True)
    caches, x0, v0, _ = _dual_starts(scenario)
    mapped = phase_map(caches, x0, v0)
    for j, cache in enumerate(caches):
        pieces = tuple(
            PivotPiece(
                time_start=p.time_from,
                time_end=p.time_to,
                basis=cache.get(p.segment),
                sagittal=p.coefficients,
                boundary=p.boundary,
            )
            for p in mapped.pieces[j]
        )
        fresh = DualPhaseMotion(
            step=cache.step,
            duration=cache.duration,
            trailing=cache.trailing,
            leading=cache.leading,
            pieces=pieces,
        )
        x, v = fresh.node_states([p.sagittal for p in pieces])
        np.testing.assert_allclose(mapped.node_states[j, 0], x, atol=1e-13)
        np.testing.assert_allclose(mapped.node_states[j, 1], v, atol=1e-13)
        assert np.all(mapped.node_states[j, 1] > 0.0)
