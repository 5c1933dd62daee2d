"""Build a scenario and its terrain in Python, plan it, and read the forces and margins.

    python examples/plan_in_code.py        (from any directory)

Four footholds over a block and a ramp; their heights, normals and friction come from the
terrain. The plan's samples give each foot's ground force and friction margin (N); the script
prints the least margin of a foot carrying at least 5 % of the weight (a foot taking off or
landing has a margin near 0 by definition) and the largest internal force between the feet.
"""

from __future__ import annotations

import numpy as np

import footplan
from footplan.scenario import AutoSurface, ComSurfaceSettings, Scenario, StepSpec
from footplan.terrain import Block, Ramp, terrain_of


def build() -> Scenario:
    terrain = terrain_of(
        base_height=0.0,
        blocks=[Block(x=(0.45, 0.75), top=0.12, friction=0.8)],
        ramps=[Ramp(x=(1.0, 1.6), z=(0.0, 0.15))],
    )
    steps = (
        StepSpec(x=0.0, y=-0.06, apex_velocity=0.6),  # z from the terrain; y of step 0 is given
        StepSpec(x=0.6, apex_velocity=0.6),  # y solved for zero lateral speed at its apex
        StepSpec(x=1.2, apex_velocity=0.55),
        StepSpec(x=1.8, apex_velocity=0.3),
    )
    return Scenario(
        name="block-and-ramp",
        steps=steps,
        terrain=terrain,
        com_surface=ComSurfaceSettings(auto=AutoSurface(height=1.05, dip=0.02)),
    )


def main() -> None:
    plan = footplan.plan(build())
    for step in plan.steps:
        x, y, z = step.foot_position_world
        print(
            f"step {step.index} ({step.side:>5}): foot ({x:.3f}, {y:+.4f}, {z:.3f}) m, "
            f"μ = {step.friction:.2f}, apex at {step.apex_time_s:.3f} s"
        )
    samples = plan.sample(1000.0)
    weight = plan.scenario.mass * plan.scenario.gravity
    loaded_left = samples.force_left[:, 2] > 0.05 * weight
    loaded_right = samples.force_right[:, 2] > 0.05 * weight
    margins = np.concatenate(
        (samples.friction_margin_left[loaded_left], samples.friction_margin_right[loaded_right])
    )
    worst = int(np.argmax(np.abs(samples.internal_force)))
    print(f"least friction margin of a foot carrying ≥ 5 % of the weight: {margins.min():.1f} N")
    print(
        f"largest internal force between the feet: {abs(samples.internal_force[worst]):.1f} N "
        f"at t = {samples.time_s[worst]:.3f} s"
    )
    print(f"planned in {plan.diagnostics.compute_time_s * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
