"""Footholds read from the terrain (SPEC §7, last paragraph; SPEC §8).

A step whose ``z`` is omitted stands on the terrain at (x_k, y_k); its normal and friction come
from the terrain there unless the step sets them. For steps after the first, y_k is solved by the
lateral rule — which depends on z_k through ω — so on laterally varying terrain the footholds and
the plan are found together: plan with z_k = h_T(x_k, y_k), read the terrain at the solved y_k,
and repeat until the footholds stop moving (a fixed point; each plan solves the lateral rule
exactly, so the lateral apex speed is zero at the converged footholds).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from footplan.scenario.model import Scenario, StepSpec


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
