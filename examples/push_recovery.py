"""Push the built-in walk mid-step and replan from the measured state, as a control loop would.

    python examples/push_recovery.py        (from any directory)

The default walk (the authors' random blocks, dual support) is planned once; during the single
support of step 2 the CoM is pushed (its velocity changed) and ``footplan.replan`` plans again
from the measured state: the fast path (``horizon=3, contacts=False``) as a 1 kHz loop would
call it, then the whole walk with every check. Pushes of growing size show the adjustments
footplan makes — none, a shorter dual phase (timing), a moved foothold (step_x) — and one it
cannot recover from, with the capture point of the linear pendulum (``docs/method.md`` §11).
"""

from __future__ import annotations

import footplan
from footplan.results.replanning import outcome


def measured(plan: footplan.Plan, t: float, dv: tuple[float, float]) -> tuple[float, ...]:
    """The plan's CoM (x, ẋ, y, ẏ) at t, its velocity changed by the push ``dv``."""
    tr = plan.sample_times([t])
    return (
        float(tr.com_position[0, 0]),
        float(tr.com_velocity[0, 0]) + dv[0],
        float(tr.com_position[0, 1]),
        float(tr.com_velocity[0, 1]) + dv[1],
    )


def attempt(plan: footplan.Plan, t: float, state: tuple[float, ...], **options: object) -> str:
    """How one replan went: its outcome and time, or why it failed."""
    try:
        result = footplan.replan(plan, time_s=t, com_state=state, **options)
    except footplan.NotRecoverableError as err:
        x_cp, y_cp = err.capture_point
        return f"not recoverable ({err.reason}; capture point {x_cp:.3f}, {y_cp:+.3f} m)"
    x, y, _ = result.steps[3].foot_position_world
    return (
        f"{outcome(result.adjustments)} in {result.diagnostics.compute_time_s * 1e3:.1f} ms, "
        f"next foothold ({x:.3f}, {y:+.3f}) m"
    )


def main() -> None:
    plan = footplan.plan(footplan.default_scenario())
    step = plan.steps[2]
    late = step.stance_start_time_s + 0.9 * (step.stance_end_time_s - step.stance_start_time_s)
    print(f"step 2 stands from {step.stance_start_time_s:.3f} to {step.stance_end_time_s:.3f} s")
    for dv in ((0.05, 0.02), (0.3, 0.0), (0.6, 0.0), (0.0, -0.6)):
        state = measured(plan, late, dv)
        print(f"push {dv} m/s at t = {late:.3f} s")
        print(
            "  next 3 steps, no contact checks:",
            attempt(plan, late, state, horizon=3, contacts=False),
        )
        print("  the whole walk, every check:     ", attempt(plan, late, state))


if __name__ == "__main__":
    main()
