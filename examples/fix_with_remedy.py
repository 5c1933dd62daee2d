"""Catch an infeasible request, apply the remedy footplan computed, and plan again.

    python examples/fix_with_remedy.py     (from any directory)

A walk that slows from 1.8 to 0.2 m/s within one 0.5 m step cannot be planned: the phase
curves of the two steps do not cross. The TransitionError carries the exact intervals of apex
speeds that would make the transition exist; the script slows the first step to the middle of
its interval (of v²) and plans again. Then it asks for a dual-support phase that is too long and
applies the longest duration that fits, from the DualSupportTooLongError.
"""

from __future__ import annotations

from pathlib import Path

import footplan

HERE = Path(__file__).parent


def walk(first_speed: float, dual_s: float | None = None) -> footplan.Scenario:
    data = {
        "name": "hard-stop",
        "steps": [
            {"x": 0.0, "y": -0.05, "z": 0.0, "apex_velocity": first_speed},
            {"x": 0.5, "z": 0.0, "apex_velocity": 0.2},
            {"x": 1.0, "z": 0.0, "apex_velocity": 0.2},
        ],
        "com_surface": {"points": [[-1.0, 1.0], [2.0, 1.0]]},
        "dual_support": {"enabled": dual_s is not None}
        | ({"duration_s": dual_s} if dual_s else {}),
    }
    return footplan.scenario_from_dict(data)


def main() -> None:
    speed = 1.8
    try:
        footplan.plan(walk(speed))
    except footplan.TransitionError as err:
        print(f"infeasible: {err.message}")
        interval = err.apex_velocity_range  # of step err.step, the next one's kept
        assert interval is not None
        speed = ((interval.low**2 + interval.high**2) / 2) ** 0.5
        print(f"remedy: steps[{err.step}].apex_velocity in {interval} m/s, using {speed:.4f}")
    plan = footplan.plan(walk(speed))
    print(f"planned: {len(plan.steps)} steps in {plan.duration_s:.3f} s")

    try:
        footplan.plan(walk(speed, dual_s=2.0))
    except footplan.DualSupportTooLongError as err:
        print(f"infeasible: {err.message}")
        longest = err.longest_duration_s
        plan = footplan.plan(walk(speed, dual_s=longest))
        dual = [t.dual_support for t in plan.transitions if t.dual_support is not None]
        print(f"with dual_support.duration_s = {longest:.4f} s: {len(dual)} dual phases, planned")
    # the same scenario could come from a file beside this script: paths never depend on the cwd
    assert HERE.is_dir()


if __name__ == "__main__":
    main()
