"""Random scenarios for the tests: uneven steps, heights, apex speeds, several surface
breakpoints per step. ``feasible_scenario`` repairs infeasible transitions with the remedy the
planner reports (so it also exercises that remedy)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

import footplan
from footplan.errors import InfeasiblePlanError, TransitionError


def random_scenario_dict(
    rng: np.random.Generator, steps: int, breakpoints: int = 3, dual: bool = False
) -> dict[str, Any]:
    x = -0.11 + np.concatenate(([0.0], np.cumsum(rng.uniform(0.3, 0.8, steps - 1))))
    z = np.concatenate(([0.0], np.cumsum(rng.uniform(-0.25, 0.25, steps - 1))))
    heights = rng.uniform(0.85, 1.2, steps)
    points = []
    for k in range(steps):
        points.append((float(x[k]), float(z[k] + heights[k])))
        if k + 1 < steps:
            inner = (np.arange(1, breakpoints + 1) + rng.uniform(-0.3, 0.3, breakpoints)) / (
                breakpoints + 1
            )
            for u in inner:
                xi = x[k] + u * (x[k + 1] - x[k])
                base = (1 - u) * (z[k] + heights[k]) + u * (z[k + 1] + heights[k + 1])
                points.append((float(xi), float(base + rng.uniform(-0.04, 0.02))))
    return {
        "name": "random",
        "steps": [
            {"x": float(x[k]), "z": float(z[k]), "apex_velocity": float(rng.uniform(0.3, 1.1))}
            | ({"y": -0.05} if k == 0 else {})
            for k in range(steps)
        ],
        # the paper's kinked model: the tests of the piecewise-linear closed forms use it
        "com_surface": {"points": points, "allow_impulses": True},
        "lateral": {
            "com_y": 0.0,
            "com_vy": float(rng.uniform(-0.1, 0.1)),
            "min_step_width": -1.0,
            "max_step_width": 5.0,
            "max_com_speed_y": 100.0,
        },
        "dual_support": {"enabled": dual},
        "friction": 2.0,
        "swing": {"max_speed": 50.0},
    }


def feasible_scenario(
    seed: int,
    steps: int = 5,
    breakpoints: int = 3,
    dual: bool = False,
    edit: Callable[[dict[str, Any]], dict[str, Any]] | None = None,
) -> footplan.Scenario:
    """A random scenario whose transitions all exist (apex speeds repaired with the remedy) and
    whose lateral sway stays within 1 m steps (otherwise the draw is repeated); ``edit``
    changes each drawn mapping first (e.g. blends its surface)."""
    rng = np.random.default_rng(seed)
    for _ in range(50):
        data = random_scenario_dict(rng, steps, breakpoints, dual)
        if edit is not None:
            data = edit(data)
        data["lateral"]["max_step_width"] = 1.0
        for _ in range(4 * steps):
            sc = footplan.scenario_from_dict(data)
            try:
                footplan.plan(sc)
                data["lateral"]["max_step_width"] = 5.0
                return footplan.scenario_from_dict(data)
            except TransitionError as err:
                rng_v = err.next_apex_velocity_range
                assert rng_v is not None
                lo, hi = rng_v.low**2, rng_v.high**2
                data["steps"][err.step + 1]["apex_velocity"] = float(np.sqrt(lo + 0.5 * (hi - lo)))
            except InfeasiblePlanError:
                break
    raise AssertionError(f"could not draw a feasible scenario from seed {seed}")


def blend_widths(points: Any, rng: np.random.Generator, share=(0.2, 0.9)) -> list[float]:
    """Blend widths that fit: each uses at most 45 % of the gaps on either side."""
    xs = [p[0] for p in points]
    return [
        float(rng.uniform(*share) * min(xs[i] - xs[i - 1], xs[i + 1] - xs[i]))
        for i in range(1, len(xs) - 1)
    ]


def blended_scenario(seed: int, steps: int = 4, dual: bool = False) -> footplan.Scenario:
    """A random feasible scenario whose surface corners are all blended (given widths)."""
    rng = np.random.default_rng(10_000 + seed)

    def with_blends(data: dict[str, Any]) -> dict[str, Any]:
        data["com_surface"]["blend"] = blend_widths(data["com_surface"]["points"], rng)
        del data["com_surface"]["allow_impulses"]
        return data

    return feasible_scenario(seed, steps=steps, breakpoints=2, dual=dual, edit=with_blends)


def dual_phase_caches(result: footplan.Plan) -> tuple[list[Any], np.ndarray, np.ndarray]:
    """(caches, x0, v0) of every dual phase of a planned ``result``: fresh basis caches of its
    transitions and the sagittal state at each phase start."""
    from footplan.dynamics.pivot_bases import BasisCache
    from footplan.motion.schedule import DualPhase

    caches, x0, v0 = [], [], []
    for ph in result.phases:
        if isinstance(ph, DualPhase):
            m = ph.motion
            caches.append(
                BasisCache(
                    surface=result.surface,
                    duration=m.duration,
                    trailing=m.trailing,
                    leading=m.leading,
                    gravity=result.scenario.gravity,
                    step=m.step,
                )
            )
            x0.append(m.pieces[0].sagittal[0])
            v0.append(m.pieces[0].sagittal[1])
    return caches, np.array(x0), np.array(v0)


TWO_BLOCKS_TOML = """\
name = {name}

[[steps]]
x = 0.0
y = -0.1
z = 0.0
apex_velocity = 0.5

[[steps]]
x = 0.5
z = 0.1
apex_velocity = 0.5

[[steps]]
x = 1.0
z = 0.0
apex_velocity = 0.4
"""


def two_blocks_toml(name: str = '"two-blocks"') -> str:
    """A three-step TOML scenario (a 0.1 m block between two flat footholds) named ``name``,
    given as a TOML value (quoted): the CLI tests' smallest valid file."""
    return TWO_BLOCKS_TOML.format(name=name)
