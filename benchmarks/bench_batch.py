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

Each engine plans N runs: ``wall`` is their whole time (plans/s = N / wall, starting
processes included), ``steady`` the rate from the first finished task to the end (starting
processes, connecting and the first task left out: on a loaded machine start-up times vary by
seconds). The baseline's rate is N over the loop's time. On a machine shared with other jobs
the rates swing with their load; the processor time per plan over the same stretch (this
process, its threads and every process below it, read from /proc) swings far less, and is what
the overheads compare; their product, ``cores``, is how many processors the engine had: two
workers scale only if they got two. Medians over R repeats, the engines alternating in each; the
first-result time is the start-up plus one task. Tasks are chunks of 8 runs (a sweep of this
size would take 40 by default: fewer tasks, a noisier steady rate; a larger chunk only shares
each task's cost among more plans).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import platform
import resource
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

CHUNK = 8  # runs per task: many tasks, so that the steady rate is measured over many
LOOP = "footplan.plan loop (baseline)"
POOL1 = "local pool, 1 worker"
POOL2 = "local pool, 2 workers"
DASK2 = "Dask LocalCluster, 2 × 1 thread"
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
    """One engine's N runs: the whole time, the time of the first finished task, the steady
    rate between the first and the last task (plans/s) and the processor time per plan over the
    same stretch (s: this process, its threads and every process below it — worker processes,
    Dask's nannies and workers; the Dask scheduler is a thread of this process)."""

    wall_s: float
    first_s: float
    steady_rate: float
    cpu_per_plan_s: float


def cpu_s() -> float:
    """Processor time of this process, its ended children (the pool's workers, once joined) and
    all its live descendants (Linux /proc), s."""
    ended = resource.getrusage(resource.RUSAGE_CHILDREN)
    own = time.process_time() + ended.ru_utime + ended.ru_stime
    try:
        pids = [p for p in os.listdir("/proc") if p.isdigit()]
    except OSError:
        return float("nan")
    children: dict[int, list[tuple[int, float]]] = {}
    tick = os.sysconf("SC_CLK_TCK")
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat", encoding="ascii") as fh:
                stat = fh.read()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        used = (int(fields[11]) + int(fields[12])) / tick
        children.setdefault(int(fields[1]), []).append((int(pid), used))
    total, stack = own, [os.getpid()]
    while stack:
        for pid, used in children.get(stack.pop(), []):
            total += used
            stack.append(pid)
    return total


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


def baseline(spec: SweepSpec, runs: int) -> Timing:
    """One footplan.plan loop over the first ``runs`` runs' scenarios."""
    scenarios = [footplan.scenario_from_dict(run_mapping(spec, r)) for r in range(runs)]
    start, cpu = time.perf_counter(), time.process_time()
    for scenario in scenarios:
        with contextlib.suppress(footplan.InfeasiblePlanError):
            footplan.plan(scenario)
    wall = time.perf_counter() - start
    return Timing(
        wall_s=wall,
        first_s=wall / runs,
        steady_rate=runs / wall,
        cpu_per_plan_s=(time.process_time() - cpu) / runs,
    )


def sweep_timing(spec: SweepSpec, engine: Any, runs: int) -> Timing:
    """The first ``runs`` runs as a sweep on ``engine``."""
    first: list[tuple[float, int, float]] = []  # the first finished task: time, runs, cpu

    def mark(p: Any) -> None:
        if p.session_runs and not first:
            first.append((time.perf_counter(), p.session_runs, cpu_s()))

    start = time.perf_counter()
    outcome = run_sweep(spec, engine, limit=runs, chunk_size=CHUNK, progress=mark)
    end, cpu_end = time.perf_counter(), cpu_s()
    assert outcome.table.num_rows == runs
    (t0, n0, c0) = first[0]
    left = runs - n0
    return Timing(
        wall_s=end - start,
        first_s=t0 - start,
        steady_rate=left / (end - t0) if left else runs / (end - start),
        cpu_per_plan_s=(cpu_end - c0) / left if left else float("nan"),
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="80 runs, 1 repeat")
    parser.add_argument("--runs", type=int, default=320, help="runs per engine (default 320)")
    parser.add_argument("--repeats", type=int, default=3, help="repeats (default 3)")
    args = parser.parse_args(argv)
    runs = 80 if args.quick else args.runs
    repeats = 1 if args.quick else args.repeats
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
        engines: dict[str, Callable[[int], Timing]] = {
            LOOP: lambda n: baseline(spec, n),
            "sweep in this process": lambda n: sweep_timing(spec, InProcess(), n),
            POOL1: lambda n: sweep_timing(spec, ProcessPool(workers=1), n),
            POOL2: lambda n: sweep_timing(spec, ProcessPool(workers=2), n),
            DASK2: lambda n: sweep_timing(spec, cluster.scheduler_address, n),
        }
        for run in engines.values():  # warm-up: compiled kernels, the cluster's imports
            run(min(runs, 20))
        samples: dict[str, list[Timing]] = {name: [] for name in engines}
        for _ in range(repeats):
            for name, run in engines.items():
                samples[name].append(run(runs))
    timings = {
        name: Timing(
            wall_s=statistics.median(t.wall_s for t in values),
            first_s=statistics.median(t.first_s for t in values),
            steady_rate=statistics.median(t.steady_rate for t in values),
            cpu_per_plan_s=statistics.median(t.cpu_per_plan_s for t in values),
        )
        for name, values in samples.items()
    }
    base = timings[LOOP].steady_rate
    print()
    header = (
        f"{'engine':34} {'wall s':>7} {'plans/s':>8} {'steady plans/s':>15} {'× loop':>7} "
        f"{'first result s':>15} {'cpu ms/plan':>12} {'cores':>6}"
    )
    print(header)
    print("-" * len(header))
    for name, t in timings.items():
        print(
            f"{name:34} {t.wall_s:7.2f} {runs / t.wall_s:8.1f} {t.steady_rate:15.1f} "
            f"{t.steady_rate / base:7.2f} {t.first_s:15.2f} {t.cpu_per_plan_s * 1e3:12.2f} "
            f"{t.steady_rate * t.cpu_per_plan_s:6.2f}"
        )
    one, two, dask = (timings[n] for n in (POOL1, POOL2, DASK2))
    print()
    print(
        f"scaling, pool 2 workers / 1 worker (steady): ×{two.steady_rate / one.steady_rate:.2f} "
        "(ideal ×2)"
    )
    print(f"pool, 2 workers / the footplan.plan loop (steady): ×{two.steady_rate / base:.2f}")
    print(
        f"Dask overhead per plan against the pool (2 workers each): "
        f"{(1 / dask.steady_rate - 1 / two.steady_rate) * 1e3:+.2f} ms of wall time (steady), "
        f"{(dask.cpu_per_plan_s - two.cpu_per_plan_s) * 1e3:+.2f} ms of processor time"
    )
    loop_cpu = timings[LOOP].cpu_per_plan_s
    print(
        "processor time per plan against the loop: "
        + ", ".join(
            f"{name} {(t.cpu_per_plan_s - loop_cpu) * 1e3:+.2f} ms"
            for name, t in timings.items()
            if name != LOOP
        )
    )
    print(f"load average at the end: {_load()} (a shared machine: compare runs at low load)")
    return 0


def _load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg()) if hasattr(os, "getloadavg") else "—"


if __name__ == "__main__":
    sys.exit(main())
