"""Benchmark of ``footplan.replan()``: replanning from a measured state (issue 14).

Run from the repository root, with footplan installed (``make bench-replan`` does this, with
the fast extra)::

    python benchmarks/bench_replan.py [--repeats N] [--quick]

The walks are the built-in default (the authors' random blocks, 8 steps, seed 2012: dual
support, the smooth CoM surface with its narrow "auto" blends) and the same walk on the
paper's kinked surface (``allow_impulses``; with and without dual support), plus a 20-step
version for the cost's independence of where in the walk the replan happens. The push is a
velocity change (Δẋ, Δẏ) = (+0.05, +0.02) m/s at 75 % of a step's single support — absorbed as
planned. Each row times, alternated in one loop so that the shared machine's drifting speed
affects them alike (``bench_plan.alternate``: garbage collector off, medians and minima):

* ``replan(horizon=3, contacts=False)`` — the control-loop fast path (the next three steps,
  no swing feet or contact checks, as ``plan(contacts=False)``), from a new measured state
  every call (ẋ moved by 1 nm/s a call, as a control loop's sensed state moves), so that no
  memo of the plan's kept phases is hit by repeating one state;
* ``replan(horizon=3)`` and ``replan()`` — with swings and every contact check;
* ``plan(contacts=False)`` and ``plan()`` of the same walk — today's cost of planning anew.

Then the adjustment paths (a push that needs ``timing``, one that needs ``step_x``), the numpy
code without the compiled kernels (``FOOTPLAN_NUMBA=0``), and a cold-start line: the first
``replan`` in a fresh process (after ``import footplan`` and one ``plan``), in a subprocess.
"""

from __future__ import annotations

import argparse
import copy
import itertools
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from typing import Any

import footplan
from bench_plan import alternate, print_machine, without_kernels
from footplan.scenario.generators import rough_blocks

TARGET_MS = 0.5
PUSH = (0.05, 0.02)  # m/s
FRACTION = 0.75  # of the step's single support


def walk(steps: int, *, kinked: bool, dual: bool) -> footplan.Plan:
    data: dict[str, Any] = copy.deepcopy(rough_blocks(steps, 2012))
    if kinked:
        data["com_surface"] = {"allow_impulses": True}
    if not dual:
        data["dual_support"] = {"enabled": False}
    return footplan.plan(footplan.scenario_from_dict(data))


def request(plan: footplan.Plan, step: int, fraction: float, dv: tuple[float, float]):
    s = plan.steps[step]
    t = s.stance_start_time_s + fraction * (s.stance_end_time_s - s.stance_start_time_s)
    tr = plan.sample_times([t])
    state = (
        float(tr.com_position[0, 0]),
        float(tr.com_velocity[0, 0]) + dv[0],
        float(tr.com_position[0, 1]),
        float(tr.com_velocity[0, 1]) + dv[1],
    )
    return t, state


def control_loop(
    plan: footplan.Plan, time_s: float, state: tuple[float, float, float, float], **options: Any
) -> Callable[[], object]:
    """``replan(plan, time_s=…, com_state=…, **options)`` with a new measured state each call,
    as in a control loop (ẋ moved by 1 nm/s a call): nothing the plan's kept phases remember
    from an earlier call is asked for again."""
    ticks = itertools.count()

    def call() -> object:
        x, xd, y, yd = state
        measured = (x, xd + 1e-9 * next(ticks), y, yd)
        return footplan.replan(plan, time_s=time_s, com_state=measured, **options)

    return call


def ms(values: list[float]) -> tuple[float, float]:
    return statistics.median(values) * 1e3, min(values) * 1e3


def row(label: str, fns: dict[str, Callable[[], object]], repeats: int) -> dict[str, float]:
    names = list(fns)
    times = alternate([fns[n] for n in names], repeats, warmup=3)
    medians = {n: ms(t) for n, t in zip(names, times, strict=True)}
    cells = "  ".join(f"{n} {m:8.3f} ({lo:.3f})" for n, (m, lo) in medians.items())
    print(f"{label:<34} {cells}")
    return {n: m for n, (m, _) in medians.items()}


def cold_start() -> str:
    """The first replan in a fresh interpreter (after import footplan and one plan)."""
    code = (
        "import time, footplan\n"
        "p = footplan.plan(footplan.default_scenario())\n"
        "s = p.steps[2]; t = s.stance_start_time_s + 0.75 * (s.stance_end_time_s - "
        "s.stance_start_time_s)\n"
        "tr = p.sample_times([t])\n"
        "x, vx, y, vy = (float(tr.com_position[0,0]), float(tr.com_velocity[0,0]), "
        "float(tr.com_position[0,1]), float(tr.com_velocity[0,1]))\n"
        "tic = time.perf_counter()\n"
        "footplan.replan(p, time_s=t, com_state=(x, vx + 0.05, y, vy + 0.02), horizon=3, "
        "contacts=False)\n"
        "first = time.perf_counter() - tic\n"
        "tic = time.perf_counter()\n"
        "footplan.replan(p, time_s=t, com_state=(x, vx + 0.05, y, vy + 0.02), horizon=3, "
        "contacts=False)\n"
        "print(f'{first * 1e3:.3f} {(time.perf_counter() - tic) * 1e3:.3f}')\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=os.environ
    )
    first, second = out.stdout.split()
    return f"first replan(horizon=3) in a fresh process {first} ms, the second {second} ms"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=None, help="timed rounds (100; quick 20)")
    parser.add_argument("--quick", action="store_true", help="fewer rounds")
    args = parser.parse_args(argv)
    repeats = args.repeats or (20 if args.quick else 100)
    t_start = time.perf_counter()
    print("footplan replan() benchmark" + ("  [--quick]" if args.quick else ""))
    print_machine()
    print(
        f"push (Δẋ, Δẏ) = {PUSH} m/s at {FRACTION:.0%} of step 2's single support; "
        f"{repeats} alternated rounds after 3 warm-up; median (minimum) in ms"
    )
    print()
    cases = {
        "default (smooth surface, dual)": walk(8, kinked=False, dual=True),
        "kinked surface, dual": walk(8, kinked=True, dual=True),
        "kinked surface, instant switches": walk(8, kinked=True, dual=False),
    }
    results: dict[str, dict[str, float]] = {}
    for label, plan in cases.items():
        t, state = request(plan, 2, FRACTION, PUSH)

        fast = control_loop(plan, t, state, horizon=3, contacts=False)

        def checked(p=plan, t=t, s=state) -> object:
            return footplan.replan(p, time_s=t, com_state=s, horizon=3)

        def whole(p=plan, t=t, s=state) -> object:
            return footplan.replan(p, time_s=t, com_state=s)

        fns: dict[str, Callable[[], object]] = {
            "replan h3 fast": fast,
            "replan h3": checked,
            "replan": whole,
            "plan core": lambda sc=plan.scenario: footplan.plan(sc, contacts=False),
            "plan": lambda sc=plan.scenario: footplan.plan(sc),
        }
        results[label] = row(label, fns, repeats)
    print()
    print("ratios (medians, same run): replan h3 fast / plan core, / plan; replan / plan")
    for label, r in results.items():
        print(
            f"  {label:<34} {r['replan h3 fast'] / r['plan core']:.3f}  "
            f"{r['replan h3 fast'] / r['plan']:.3f}  {r['replan'] / r['plan']:.3f}"
        )
    print()
    long = walk(20, kinked=True, dual=True)
    where = {}
    for step in (2, 10, 16):
        t, state = request(long, step, FRACTION, PUSH)
        where[f"at step {step}"] = control_loop(long, t, state, horizon=3, contacts=False)
    row("20-step kinked walk, h3 fast", where, repeats)
    plan = cases["kinked surface, dual"]
    t, state = request(plan, 2, FRACTION, PUSH)
    row(
        "kinked dual, h3 fast, numpy only",
        {
            "compiled": control_loop(plan, t, state, horizon=3, contacts=False),
            "numpy (FOOTPLAN_NUMBA=0)": without_kernels(
                control_loop(plan, t, state, horizon=3, contacts=False)
            ),
        },
        max(10, repeats // 2),
    )
    print()
    print("adjustment paths (a push the planned transition cannot take), h3 fast")
    default = cases["default (smooth surface, dual)"]
    t1, s1 = request(default, 2, 0.95, (0.15, 0.0))
    t2, s2 = request(plan, 2, 0.9, (0.3, 0.0))
    row(
        "timing (default) / step_x (kinked)",
        {
            "timing": control_loop(default, t1, s1, horizon=3, contacts=False),
            "step_x": control_loop(plan, t2, s2, horizon=3, contacts=False, adjust=("step_x",)),
        },
        max(5, repeats // 10),
    )
    print()
    print(cold_start())
    print()
    for label, r in results.items():
        if "dual" not in label:
            continue
        fast_ms = r["replan h3 fast"]
        verdict = "PASS" if fast_ms <= TARGET_MS else "FAIL"
        print(
            f"target replan(horizon=3) with dual support ≤ {TARGET_MS:g} ms: {verdict} "
            f"({fast_ms:.3f} ms median, {label}; contacts=False)"
        )
    print(f"total benchmark wall time {time.perf_counter() - t_start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
