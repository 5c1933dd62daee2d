"""Benchmark of sweeps: plans per second on each engine against one ``footplan.plan`` loop.

Run from the repository root with the ``batch`` extra (and ideally ``fast``) installed::

    python benchmarks/bench_batch.py [--quick] [--runs N] [--repeats R]     # or: make bench-batch

The workload is the authors' random blocks (``footplan generate rough``, 8 steps, dual support,
terrain footholds, forces and swings): apex speed (``generator.cruise``) × step height (block
tops scaled) × terrain seed, the first N runs of that grid. Every engine plans the same runs:

* the baseline: one ``footplan.plan`` loop in this process over the runs' scenarios (built
  beforehand, untimed);
* the sweep in this process (``InProcess``: chunks, records, the Arrow table — no parallelism);
* the local process pool with 1 and 2 workers (``ProcessPool``), startup included;
* a Dask ``LocalCluster`` of 2 single-thread worker processes on 127.0.0.1, already running.

Each engine runs N/4 and N runs; ``wall`` is the time of the N runs (plans/s = N / wall), and
the per-plan cost is the slope (T(N) − T(N/4)) / (3N/4), which leaves out the fixed costs
(starting processes, connecting): the steady-state scaling and the Dask overhead per plan
against the pool come from slopes. Medians over R repeats, the engines alternating in each.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import footplan
from footplan.batch import InProcess, ProcessPool, SweepSpec, spec_from_dict
from footplan.batch.expand import run_mapping
from footplan.batch.sweep import run_sweep

SWEEP: dict[str, Any] = {
    "name": "bench-rough",
    "base": {"generator": "rough", "steps": 8},
    "vary": [
        {"path": "generator.cruise", "range": [0.3, 1.0, 8]},
        {
            "path": "terrain.blocks[*].top",
            "apply": "scale",
            "range": [0.5, 2.0, 4],
            "group": "h",
        },
        {"path": "terrain.base_height", "apply": "scale", "range": [0.5, 2.0, 4], "group": "h"},
        {"path": "generator.seed", "range": [1, 100, 100]},
    ],
}


@dataclass(frozen=True, kw_only=True)
class Timing:
    """Median wall times (s) of the small and the full run count."""

    small_s: float
    full_s: float


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            cpu = next(line.split(":", 1)[1].strip() for line in fh if "model name" in line)
    except (OSError, StopIteration):
        pass
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    versions = []
    for name in ("numpy", "pyarrow", "dask", "numba"):
        try:
            versions.append(f"{name} {__import__(name).__version__}")
        except ImportError:
            versions.append(f"{name} —")
    return (
        f"{cpu}, {cores} cores, Python {platform.python_version()}, footplan "
        f"{footplan.__version__}, " + ", ".join(versions)
    )


def baseline(spec: SweepSpec, runs: int) -> float:
    """Seconds of one footplan.plan loop over the first ``runs`` runs' scenarios."""
    scenarios = [footplan.scenario_from_dict(run_mapping(spec, r)) for r in range(runs)]
    start = time.perf_counter()
    for scenario in scenarios:
        with contextlib.suppress(footplan.InfeasiblePlanError):
            footplan.plan(scenario)
    return time.perf_counter() - start


def sweep_seconds(spec: SweepSpec, engine: Any, runs: int) -> float:
    start = time.perf_counter()
    outcome = run_sweep(spec, engine, limit=runs)
    elapsed = time.perf_counter() - start
    assert outcome.table.num_rows == runs
    return elapsed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="80 runs, 1 repeat")
    parser.add_argument("--runs", type=int, default=320, help="runs per engine (default 320)")
    parser.add_argument("--repeats", type=int, default=3, help="repeats (default 3)")
    args = parser.parse_args(argv)
    runs = 80 if args.quick else args.runs
    repeats = 1 if args.quick else args.repeats
    small = max(1, runs // 4)
    spec = spec_from_dict(SWEEP, base_dir=Path.cwd())
    assert spec.run_count >= runs, f"the grid has {spec.run_count} runs"
    print(f"machine: {machine()}")
    print(f"load average at the start: {_load()}")
    print(f"workload: {spec.name}, the first {runs} of {spec.run_count} runs; {repeats} repeats")

    from distributed import LocalCluster

    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=40,
    ) as cluster:
        engines: dict[str, Callable[[int], float]] = {
            "footplan.plan loop (baseline)": lambda n: baseline(spec, n),
            "sweep in this process": lambda n: sweep_seconds(spec, InProcess(), n),
            "local pool, 1 worker": lambda n: sweep_seconds(spec, ProcessPool(workers=1), n),
            "local pool, 2 workers": lambda n: sweep_seconds(spec, ProcessPool(workers=2), n),
            "Dask LocalCluster, 2 × 1 thread": lambda n: sweep_seconds(
                spec, cluster.scheduler_address, n
            ),
        }
        for run in engines.values():  # warm-up: compiled kernels, the cluster's imports
            run(min(small, 20))
        samples: dict[str, list[tuple[float, float]]] = {name: [] for name in engines}
        for _ in range(repeats):
            for name, run in engines.items():
                samples[name].append((run(small), run(runs)))
    timings = {
        name: Timing(
            small_s=statistics.median(s for s, _ in values),
            full_s=statistics.median(f for _, f in values),
        )
        for name, values in samples.items()
    }
    base = timings["footplan.plan loop (baseline)"]
    base_rate = runs / base.full_s
    print()
    header = f"{'engine':34} {'wall s':>8} {'plans/s':>9} {'× loop':>7} {'ms/plan (slope)':>16}"
    print(header)
    print("-" * len(header))
    slopes = {}
    for name, t in timings.items():
        slope = (t.full_s - t.small_s) / (runs - small)
        slopes[name] = slope
        rate = runs / t.full_s
        print(f"{name:34} {t.full_s:8.2f} {rate:9.1f} {rate / base_rate:7.2f} {slope * 1e3:16.3f}")
    one, two = slopes["local pool, 1 worker"], slopes["local pool, 2 workers"]
    dask_slope = slopes["Dask LocalCluster, 2 × 1 thread"]
    print()
    print(f"steady-state scaling, pool 2 workers / 1 worker: ×{one / two:.2f} (ideal ×2)")
    print(f"steady-state pool, 2 workers / plan() loop: ×{slopes[next(iter(slopes))] / two:.2f}")
    print(
        f"Dask overhead per plan against the pool (2 workers each, slopes): "
        f"{(dask_slope - two) * 1e3:+.3f} ms ({(dask_slope / two - 1) * 100:+.1f} %)"
    )
    print(
        f"in-process sweep overhead per plan against the loop: "
        f"{(slopes['sweep in this process'] - slopes[next(iter(slopes))]) * 1e3:+.3f} ms"
    )
    print(f"load average at the end: {_load()} (a shared machine: compare runs at low load)")
    return 0


def _load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg()) if hasattr(os, "getloadavg") else "—"


if __name__ == "__main__":
    sys.exit(main())
