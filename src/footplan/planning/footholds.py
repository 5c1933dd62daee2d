"""Footholds read from the terrain (``docs/method.md`` §7, last paragraph, and §9).

A step whose ``z`` is omitted stands on the terrain at (x_k, y_k); its normal and friction come
from the terrain there unless the step sets them. For steps after the first, y_k is solved by the
lateral rule — which depends on z_k through ω — so on laterally varying terrain the footholds and
the plan are found together: plan with z_k = h_T(x_k, y_k), read the terrain at the solved y_k,
and repeat until the footholds stop moving (a fixed point; each plan solves the lateral rule
exactly, so the lateral apex speed is zero at the converged footholds).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from footplan.errors import InfeasiblePlanError
from footplan.results.records import Plan
from footplan.scenario.model import Scenario, StepSpec

MAX_FOOTHOLD_ITERATIONS = 60
FOOTHOLD_TOLERANCE_M = 1e-10


def plan_on_terrain(scenario: Scenario, plan_resolved: Callable[[Scenario], Plan]) -> Plan:
    """Plan with footholds on the terrain: ``plan_resolved`` plans a scenario whose footholds
    all have their z; on laterally varying terrain it is repeated at the solved y until the
    footholds move by at most 1e-10 m (the blends' adaptive quadrature leaves ~1e-12 m of
    noise). Heights, normals and friction that do not vary with y are right at the first
    pass."""
    t_start = time.perf_counter()
    terrain = scenario.terrain
    foot_y = initial_foot_y(scenario)
    gap = float("inf")
    for iteration in range(1, MAX_FOOTHOLD_ITERATIONS + 1):
        resolved = resolve_footholds(scenario, foot_y)
        result = plan_resolved(resolved)
        if terrain is None:
            return result
        foot_y = [s.foot_position_world[1] for s in result.steps]
        gap = foothold_gap(resolved, scenario, foot_y) if terrain.depends_on_y else 0.0
        if gap <= FOOTHOLD_TOLERANCE_M:
            diagnostics = replace(
                result.diagnostics,
                foothold_iterations=iteration,
                compute_time_s=time.perf_counter() - t_start,
            )
            return replace(result, diagnostics=diagnostics)
    raise InfeasiblePlanError(
        f"the footholds read from the terrain at the solved lateral positions did not settle in "
        f"{MAX_FOOTHOLD_ITERATIONS} plans (last change {gap:.2e} m)",
        step=None,
        remedy="give the lateral position y or the height z of the steps on steep lateral terrain",
    )


def initial_foot_y(scenario: Scenario) -> list[float]:
    """A first guess of every y: given ones, else the mirror of y_0 about the CoM."""
    y0 = scenario.steps[0].y
    assert y0 is not None
    mirror = 2.0 * scenario.lateral.com_y - y0
    return [
        st.y if st.y is not None else (y0 if k % 2 == 0 else mirror)
        for k, st in enumerate(scenario.steps)
    ]


def resolve_footholds(scenario: Scenario, foot_y: Sequence[float]) -> Scenario:
    """The scenario with every omitted z (and normal, friction) read from the terrain."""
    terrain = scenario.terrain
    if terrain is None:
        return scenario
    heights, normals, mus = terrain.contact(
        np.array([st.x for st in scenario.steps]), np.asarray(foot_y, dtype=float)
    )
    steps: list[StepSpec] = []
    for k, st in enumerate(scenario.steps):
        z = st.z if st.z is not None else float(heights[k])
        n = normals[k]
        normal = st.normal if st.normal is not None else (float(n[0]), float(n[1]), float(n[2]))
        friction = st.friction if st.friction is not None else mus[k]
        steps.append(replace(st, z=z, normal=normal, friction=friction))
    return replace(scenario, steps=tuple(steps))


def foothold_gap(resolved: Scenario, original: Scenario, foot_y: Sequence[float]) -> float:
    """How far the terrain under the solved footholds is from what was planned (m)."""
    again = resolve_footholds(original, foot_y)
    gap = 0.0
    for a, b in zip(resolved.steps, again.steps, strict=True):
        assert a.z is not None and b.z is not None
        gap = max(gap, abs(a.z - b.z))
        if a.normal is not None and b.normal is not None:
            gap = max(gap, max(abs(p - q) for p, q in zip(a.normal, b.normal, strict=True)))
    return gap
