"""Benchmark of ``footplan.plan()`` on reproducible rough-terrain scenarios.

Run from the repository root, with footplan installed (``make bench`` does this)::

    python benchmarks/bench_plan.py [--quick] [--repeats N] [--paper-repeats N] [--seed S]

Scenarios of 5, 20 and 100 steps are drawn with ``numpy.random.default_rng(seed)``: footholds
0.6 m apart in x from x = -0.11 m (y0 = -0.04 m), heights a random walk with increments of
±(0.1..0.3) m kept within ±1.2 m, apex velocity 0.6 m/s with 0.3 and 0.05 m/s for the last two
steps. The CoM surface is given as explicit points: the authors' automatic surface (apex over
each foot, a kink lowered by ``DIP`` at the sagittal mid-point) but with a nominal height drawn
per step in [1.05, 1.15] m, and two extra kinks per step interval, so that the phase curves
cross several surface breakpoints in the middle of every step.

A scenario is used only if it plans (exact method, and the paper method when that is timed at
this size); otherwise the next seed is tried, deterministically, and the seed used is printed.

Timings use ``time.perf_counter`` around each call, after warm-up, with the garbage collector
disabled during the timed loop (as ``timeit`` does); the median is reported.
``plan()`` always includes the lateral solve.
"""

from __future__ import annotations

import argparse
import gc
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import footplan

BASE_SEED = 20121129
SIZES = (5, 20, 100)
STEP_LENGTH = 0.6  # m between footholds in x
FIRST_X = -0.11  # m
FIRST_Y = -0.04  # m
HEIGHT_INCREMENT = (0.1, 0.3)  # m, |z_{k+1} - z_k|
HEIGHT_LIMIT = 1.2  # m, |z_k| <= this
NOMINAL_HEIGHT = (1.05, 1.15)  # m, CoM apex height over foot k, drawn per step
DIP = 0.03  # m, mid-point kink below the mean of the two apex heights (as the auto surface)
EXTRA_KINK_FRACTIONS = ((0.18, 0.35), (0.65, 0.82))  # where in a step the 2 extra kinks go
EXTRA_KINK_OFFSET = 0.015  # m, max |offset| of an extra kink from the straight line
APEX_VELOCITY = 0.6  # m/s; the last two steps use 0.3 and 0.05
PAPER_TIME_STEP = 1e-4  # s (the paper's ε)
SAMPLE_RATE_HZ = 1000.0
MAX_SEED_ATTEMPTS = 50
TARGET_STEPS = 20
TARGET_MS = 2.0
DUAL_STEPS = 20
DUAL_SEED = 2012
DUAL_TARGET_MS = 10.0
SMOOTH_TARGET_RATIO = 1.5  # smooth plan / the same plan on the kinked surface (issue 11)


def rough_terrain_scenario(n_steps: int, seed: int) -> dict[str, Any]:
    """The scenario dictionary of ``n_steps`` steps drawn with ``default_rng(seed)``."""
    rng = np.random.default_rng(seed)
    xs = [FIRST_X + STEP_LENGTH * k for k in range(n_steps)]
    zs = [0.0]
    for _ in range(n_steps - 1):
        inc = float(rng.uniform(*HEIGHT_INCREMENT)) * (1.0 if rng.random() < 0.5 else -1.0)
        if abs(zs[-1] + inc) > HEIGHT_LIMIT:  # reflect at the bound
            inc = -inc
        zs.append(zs[-1] + inc)
    nominal = rng.uniform(*NOMINAL_HEIGHT, size=n_steps)
    fractions = np.column_stack(
        [rng.uniform(lo, hi, size=n_steps) for lo, hi in EXTRA_KINK_FRACTIONS]
    )
    offsets = rng.uniform(-EXTRA_KINK_OFFSET, EXTRA_KINK_OFFSET, size=(n_steps, 2))

    def straight(x0: float, z0: float, x1: float, z1: float, x: float) -> float:
        return z0 + (z1 - z0) * (x - x0) / (x1 - x0)

    points: list[list[float]] = []
    for k in range(n_steps):
        apex = (xs[k], zs[k] + float(nominal[k]))
        points.append([apex[0], apex[1]])
        if k + 1 == n_steps:
            break
        nxt = (xs[k + 1], zs[k + 1] + float(nominal[k + 1]))
        mid = (0.5 * (apex[0] + nxt[0]), 0.5 * (apex[1] + nxt[1]) - DIP)
        # the automatic surface's two lines apex -> mid -> next apex, each with one extra kink
        x_a = apex[0] + float(fractions[k, 0]) * STEP_LENGTH
        x_b = apex[0] + float(fractions[k, 1]) * STEP_LENGTH
        z_a = straight(*apex, *mid, x_a) + float(offsets[k, 0])
        z_b = straight(*mid, *nxt, x_b) + float(offsets[k, 1])
        points += [[x_a, z_a], [mid[0], mid[1]], [x_b, z_b]]

    velocities = [APEX_VELOCITY] * n_steps
    velocities[-1] = 0.05
    if n_steps >= 2:
        velocities[-2] = 0.3
    steps: list[dict[str, float]] = [
        {"x": xs[k], "z": zs[k], "apex_velocity": velocities[k]} for k in range(n_steps)
    ]
    steps[0]["y"] = FIRST_Y
    return {
        "name": f"bench-rough-{n_steps}-seed{seed}",
        "steps": steps,
        # the paper's kinked surface: the core solve's target was set on it (issue 2); the
        # smooth surfaces are measured against it in smooth_vs_kinked()
        "com_surface": {"points": points, "allow_impulses": True},
        # the core benchmark: instant switches; swing feet are not what is measured here
        "dual_support": {"enabled": False},
        "swing": {"max_speed": 50.0},
    }


@dataclass
class Case:
    n_steps: int
    seed: int
    rejected: list[str]
    data: dict[str, Any]
    scenario: footplan.Scenario
    exact: footplan.Plan
    paper: footplan.Plan | None


def select_case(n_steps: int, base_seed: int, *, with_paper: bool) -> Case:
    """The first seed from ``base_seed`` on whose scenario plans (deterministic retry)."""
    rejected: list[str] = []
    for seed in range(base_seed, base_seed + MAX_SEED_ATTEMPTS):
        data = rough_terrain_scenario(n_steps, seed)
        scenario = footplan.scenario_from_dict(data, source=f"bench {n_steps} steps")
        try:
            exact = footplan.plan(scenario, method="exact")
            paper = (
                footplan.plan(scenario, method="paper", time_step=PAPER_TIME_STEP)
                if with_paper
                else None
            )
        except footplan.FootplanError as err:
            rejected.append(f"seed {seed}: {err.message.splitlines()[0]}")
            continue
        return Case(n_steps, seed, rejected, data, scenario, exact, paper)
    raise SystemExit(
        f"no feasible {n_steps}-step scenario for seeds {base_seed}..."
        f"{base_seed + MAX_SEED_ATTEMPTS - 1}:\n  " + "\n  ".join(rejected)
    )


def time_calls(fn: Callable[[], object], repeats: int, warmup: int) -> list[float]:
    """Wall time (s) of ``repeats`` calls of ``fn`` after ``warmup`` untimed calls."""
    return alternate([fn], repeats, warmup=warmup)[0]


def max_abs_diff(a: Sequence[float], b: Sequence[float]) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))))


def cpu_name() -> str:
    name = platform.processor()
    if name and name != platform.machine():
        return name
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return name or "unknown"


def print_machine() -> None:
    print("machine")
    print(f"  processor : {cpu_name()}")
    print(f"  machine   : {platform.machine()}  ({platform.platform()})")
    print(f"  cpu_count : {os.cpu_count()}")
    print(f"  python    : {platform.python_version()} ({platform.python_implementation()})")
    print(f"  numpy     : {np.__version__}")
    print(f"  footplan  : {footplan.__version__}")
    try:
        import numba

        print(f"  numba     : {numba.__version__} (the fast extra: compiled kernels)")
    except ImportError:
        print("  numba     : not installed (numpy code only)")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--quick", action="store_true", help="fewer repeats, no paper method at 100 steps"
    )
    parser.add_argument(
        "--repeats", type=int, default=None, help="timed exact plans per size (200; quick 30)"
    )
    parser.add_argument(
        "--paper-repeats", type=int, default=None, help="timed paper plans per size (5; quick 3)"
    )
    parser.add_argument("--seed", type=int, default=BASE_SEED, help="first seed to try")
    args = parser.parse_args(argv)
    repeats = args.repeats if args.repeats is not None else (30 if args.quick else 200)
    paper_repeats = (
        args.paper_repeats if args.paper_repeats is not None else (3 if args.quick else 5)
    )
    if repeats < 1 or paper_repeats < 1:
        parser.error("repeats must be at least 1")
    sample_repeats = max(3, repeats // 10)
    t_start = time.perf_counter()

    print("footplan plan() benchmark" + ("  [--quick]" if args.quick else ""))
    print_machine()
    print(
        f"settings: exact repeats {repeats} (5 warm-up), paper repeats {paper_repeats} at "
        f"ε = {PAPER_TIME_STEP:g} s (the feasibility plan is the warm-up), "
        f"sample({SAMPLE_RATE_HZ:g}) repeats {sample_repeats} (1 warm-up); medians"
    )
    print(f"base seed: {args.seed} (numpy.random.default_rng)")
    print()

    cases: list[Case] = []
    print("scenarios")
    for n in SIZES:
        with_paper = not (args.quick and n == 100)
        case = select_case(n, args.seed, with_paper=with_paper)
        cases.append(case)
        for line in case.rejected:
            print(f"  {n:>3} steps: rejected {line}")
        zs = [s.foot_z for s in case.scenario.steps]
        n_points = len(case.data["com_surface"]["points"])
        crossed = len(case.exact.diagnostics.vertical_velocity_jumps)
        print(
            f"  {n:>3} steps: seed {case.seed}, z in [{min(zs):+.2f}, {max(zs):+.2f}] m, "
            f"{n_points} surface points, {crossed} kinks crossed by the CoM, "
            f"duration {case.exact.duration_s:.3f} s"
        )
    print()

    header = (
        f"{'steps':>5} | {'exact ms':>9} | {'µs/step':>8} | {'paper ms':>9} | "
        f"{'paper/exact':>11} | {'max|Δt_apex| s':>14} | {'max|Δx_sw| m':>12} | "
        f"{'max|Δy_foot| m':>14} | {'sample 1kHz ms':>14}"
    )
    print(header)
    print("-" * len(header))
    exact_ms: dict[int, float] = {}
    full_ms: dict[int, float] = {}
    exact_min_ms: dict[int, float] = {}
    breakdown: list[str] = []
    for case in cases:
        n, scenario = case.n_steps, case.scenario
        exact_times = time_calls(
            lambda s=scenario: footplan.plan(s, method="exact", contacts=False), repeats, 5
        )
        full_times = time_calls(lambda s=scenario: footplan.plan(s), max(5, repeats // 4), 2)
        full_ms[n] = statistics.median(full_times) * 1e3
        ex = statistics.median(exact_times) * 1e3
        exact_ms[n] = ex
        exact_min_ms[n] = min(exact_times) * 1e3
        plan_exact = case.exact
        sample_times = time_calls(lambda p=plan_exact: p.sample(SAMPLE_RATE_HZ), sample_repeats, 1)
        samp = statistics.median(sample_times) * 1e3
        stage_runs = [footplan.plan(scenario).diagnostics for _ in range(9)]
        stages = {
            key: statistics.median(d.timings_s[key] for d in stage_runs) * 1e3
            for key in stage_runs[0].timings_s
        }
        stages["other"] = (
            statistics.median(d.compute_time_s - sum(d.timings_s.values()) for d in stage_runs)
            * 1e3
        )
        breakdown.append(
            f"  {n:>3} steps: min {min(exact_times) * 1e3:.3f} ms, max "
            f"{max(exact_times) * 1e3:.3f} ms; stages (median ms) "
            + ", ".join(f"{k} {v:.3f}" for k, v in stages.items())
        )
        if case.paper is not None:
            paper_times = time_calls(
                lambda s=scenario: footplan.plan(
                    s, method="paper", time_step=PAPER_TIME_STEP, contacts=False
                ),
                paper_repeats,
                0,
            )
            pa = statistics.median(paper_times) * 1e3
            pp = case.paper
            d_apex = max_abs_diff(
                [s.apex_time_s for s in pp.steps], [s.apex_time_s for s in plan_exact.steps]
            )
            d_sw = max_abs_diff(
                [t.switch_x for t in pp.transitions], [t.switch_x for t in plan_exact.transitions]
            )
            d_y = max_abs_diff(
                [s.foot_position_world[1] for s in pp.steps],
                [s.foot_position_world[1] for s in plan_exact.steps],
            )
            paper_cols = (
                f"{pa:>9.1f} | {pa / ex:>11.0f} | {d_apex:>14.2e} | {d_sw:>12.2e} | {d_y:>14.2e}"
            )
        else:
            paper_cols = f"{'skipped':>9} | " + " | ".join(f"{'—':>{w}}" for w in (11, 14, 12, 14))
        print(f"{n:>5} | {ex:>9.3f} | {ex / n * 1e3:>8.1f} | {paper_cols} | {samp:>14.2f}")
    if args.quick:
        print("(--quick: the paper method is not run at 100 steps)")
    print()
    print("exact method, spread and stage breakdown")
    for line in breakdown:
        print(line)
    print()

    growth = exact_ms[100] / exact_ms[20]
    growth_min = exact_min_ms[100] / exact_min_ms[20]
    print(
        f"growth exact(100)/exact(20) = {growth:.2f}  (ideal linear: 5.00; "
        f"from the minimum times: {growth_min:.2f})"
    )
    target = exact_ms[TARGET_STEPS]
    verdict = "PASS" if target <= TARGET_MS else "FAIL"
    print(
        f"target exact ≤ {TARGET_MS:g} ms for {TARGET_STEPS} steps including lateral solve: "
        f"{verdict} ({target:.3f} ms; core solve, plan(contacts=False))"
    )
    print(
        "full plan() with contact forces, friction, swing feet and leg checks (instant "
        "switch): " + ", ".join(f"{n} steps {full_ms[n]:.2f} ms" for n in SIZES)
    )
    print()
    dual_and_terrain(repeats)
    smooth_vs_kinked(repeats)
    print(f"total benchmark wall time {time.perf_counter() - t_start:.1f} s")
    return 0


def alternate(
    fns: Sequence[Callable[[], object]],
    rounds: int,
    *,
    warmup: int = 1,
    collect_each: bool = False,
    cpu: list[list[float]] | None = None,
) -> list[list[float]]:
    """Wall times (s) of ``fns`` called in turn, ``rounds`` times after ``warmup`` untimed
    rounds, so that the VM's drifting speed affects them alike. The garbage collector is
    disabled for the whole loop, as ``timeit`` does; ``collect_each`` runs a full
    ``gc.collect()`` (untimed) before every call instead, which leaves each call with cold
    memory caches. ``cpu`` (one empty list per function), when given, receives the process's
    CPU times of the same calls (on a machine shared with other jobs the wall time also counts
    the time the process waited for a core)."""
    for _ in range(warmup):
        for fn in fns:
            fn()
    gc.collect()
    was_enabled = gc.isenabled()
    gc.disable()
    times: list[list[float]] = [[] for _ in fns]
    try:
        for _ in range(rounds):
            for i, (fn, out) in enumerate(zip(fns, times, strict=True)):
                if collect_each:
                    gc.collect()
                tic, cpu_tic = time.perf_counter(), time.process_time()
                fn()
                out.append(time.perf_counter() - tic)
                if cpu is not None:
                    cpu[i].append(time.process_time() - cpu_tic)
    finally:
        if was_enabled:
            gc.enable()
    return times


def without_kernels(fn: Callable[[], object]) -> Callable[[], object]:
    """``fn`` run with ``FOOTPLAN_NUMBA=0``: the numpy code instead of the compiled kernels."""

    def run() -> object:
        before = os.environ.get("FOOTPLAN_NUMBA")
        os.environ["FOOTPLAN_NUMBA"] = "0"
        try:
            return fn()
        finally:
            if before is None:
                del os.environ["FOOTPLAN_NUMBA"]
            else:
                os.environ["FOOTPLAN_NUMBA"] = before

    return run


def dual_and_terrain(repeats: int) -> None:
    """Dual support (issue 3) and terrain + sampling (issue 4) on the authors' random blocks."""
    from footplan.kernels import compiled
    from footplan.scenario.generators import rough_blocks

    data = rough_blocks(DUAL_STEPS, DUAL_SEED)
    dual = footplan.scenario_from_dict(data)
    instant_data = dict(data, dual_support={"enabled": False})
    instant = footplan.scenario_from_dict(instant_data)
    n = max(20, repeats // 2)  # alternated rounds (more samples: a steadier median)
    kernels = compiled("phase_map") is not None
    if kernels:
        import numba

        how = f"compiled kernels (numba {numba.__version__})"
    else:
        how = "numpy code (numba is not installed: pip install 'footplan[fast]' for the kernels)"
    fns: list[Callable[[], object]] = [lambda: footplan.plan(dual), lambda: footplan.plan(instant)]
    if kernels:
        fns.append(without_kernels(lambda: footplan.plan(dual)))
    warm = alternate(fns, n)
    cold = alternate(fns, max(5, n // 2), collect_each=True)
    t_dual, t_inst = (statistics.median(t) * 1e3 for t in warm[:2])
    t_dual_min = min(warm[0]) * 1e3
    plan_dual = footplan.plan(dual)
    stage_runs = [footplan.plan(dual).diagnostics.timings_s for _ in range(9)]
    long = footplan.scenario_from_dict(rough_blocks(5 * DUAL_STEPS, DUAL_SEED))
    t_long = statistics.median(time_calls(lambda: footplan.plan(long), max(5, n // 5), 1)) * 1e3
    t_sample = statistics.median(time_calls(lambda: plan_dual.sample(SAMPLE_RATE_HZ), 5, 1)) * 1e3
    t_both = (
        statistics.median(time_calls(lambda: footplan.plan(dual).sample(SAMPLE_RATE_HZ), 5, 1))
        * 1e3
    )
    stages = {k: statistics.median(r[k] for r in stage_runs) for k in stage_runs[0]}
    print(
        f"dual support and terrain: rough_blocks({DUAL_STEPS}, seed {DUAL_SEED}) — blocks "
        "terrain, footholds from the terrain, automatic CoM surface, dual fraction 0.2"
    )
    print(f"  running: {how}")
    print(
        f"  plan() with dual support, lateral solve, forces, swings: {t_dual:.2f} ms median "
        f"(target ≤ {DUAL_TARGET_MS:g} ms: {'PASS' if t_dual <= DUAL_TARGET_MS else 'FAIL'}); "
        f"minimum {t_dual_min:.2f} ms; {n} plans alternated with the others below; no cache "
        "carries over between plan() calls"
    )
    if kernels:
        t_numpy = statistics.median(warm[2]) * 1e3
        print(
            f"  the same without the kernels (FOOTPLAN_NUMBA=0, numpy only): {t_numpy:.2f} ms "
            f"median (×{t_numpy / t_dual:.2f})"
        )
    print("  stages (median ms): " + ", ".join(f"{k} {v * 1e3:.2f}" for k, v in stages.items()))
    print(
        f"  same plan with instant switches (baseline): {t_inst:.2f} ms; "
        f"ratio dual/instant {t_dual / t_inst:.2f}"
    )
    labels = ["dual", "instant", "dual without kernels"][: len(cold)]
    cold_ms = [
        f"{label} {statistics.median(t) * 1e3:.2f} ms"
        for label, t in zip(labels, cold, strict=True)
    ]
    print("  cold, a full gc.collect() before every call: " + ", ".join(cold_ms))
    print(f"  {5 * DUAL_STEPS} steps: {t_long:.2f} ms (growth ×{t_long / t_dual:.2f} for ×5 steps)")
    print(
        f"  sample({SAMPLE_RATE_HZ:g}) with contact forces, internal force, margins, feet: "
        f"{t_sample:.2f} ms for {plan_dual.duration_s:.2f} s of motion "
        f"({len(plan_dual.sample(SAMPLE_RATE_HZ))} samples)"
    )
    print(
        f"  plan + sample at 1 kHz: {t_both:.2f} ms; planning alone {t_dual:.2f} ms "
        f"(ratio {t_both / t_dual:.2f})"
    )
    print()


def smooth_vs_kinked(repeats: int) -> None:
    """The default smooth surfaces (blended corners, issue 11) against the paper's kinked
    model on the same plan: rough_blocks with dual support, all four alternated in one loop."""
    from footplan.kernels import compiled
    from footplan.scenario.generators import rough_blocks

    data = rough_blocks(DUAL_STEPS, DUAL_SEED)
    smooth = footplan.scenario_from_dict(data)
    kinked_data = dict(data, com_surface={**data["com_surface"], "allow_impulses": True})
    kinked = footplan.scenario_from_dict(kinked_data)
    n = max(20, repeats // 2)  # (the ratio sits near its target: a steadier median)
    fns: list[Callable[[], object]] = [lambda: footplan.plan(smooth), lambda: footplan.plan(kinked)]
    labels = ["with the kernels"] if compiled("phase_map") is not None else ["numpy only"]
    if compiled("phase_map") is not None:
        fns += [without_kernels(fn) for fn in list(fns)]
        labels.append("numpy only (FOOTPLAN_NUMBA=0)")
    cpu: list[list[float]] = [[] for _ in fns]
    times = alternate(fns, n, cpu=cpu)
    plan_smooth = footplan.plan(smooth)
    d = plan_smooth.diagnostics
    widths = [w for w in d.blend_widths if w > 0.0]
    print(
        f"smooth vs kinked CoM surface: rough_blocks({DUAL_STEPS}, seed {DUAL_SEED}), dual "
        f"support; {len(widths)} corners blended {min(widths) * 100:.2f}–{max(widths) * 100:.2f} "
        f'cm ("auto"), least load {d.min_load:.3f} M·g; {n} rounds alternated'
    )
    for i, label in enumerate(labels):
        for clock, samples in (("wall", times), ("CPU", cpu)):
            t_s = statistics.median(samples[2 * i]) * 1e3
            t_k = statistics.median(samples[2 * i + 1]) * 1e3
            ratio = t_s / t_k
            verdict = "PASS" if ratio <= SMOOTH_TARGET_RATIO else "FAIL"
            print(
                f"  {label}, {clock}: smooth {t_s:.2f} ms, kinked {t_k:.2f} ms median; ratio "
                f"{ratio:.2f} (target ≤ {SMOOTH_TARGET_RATIO:g}: {verdict})"
            )
    for name, scenario in (("smooth", smooth), ("kinked", kinked)):
        runs = [footplan.plan(scenario).diagnostics.timings_s for _ in range(9)]
        stages = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
        print(
            f"  {name} stages (median wall ms): "
            + ", ".join(f"{k} {v * 1e3:.2f}" for k, v in stages.items())
        )
    print()


if __name__ == "__main__":
    sys.exit(main())
