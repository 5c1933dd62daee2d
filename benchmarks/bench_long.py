"""Benchmark of long plans: ``plan()``, sampling at 1 kHz and ``footplan plan`` end to end, at
1,000 / 3,000 / 10,000 steps (issue 16 item 7: linear cost, bounded memory).

Run from the repository root, with footplan importable::

    python benchmarks/bench_long.py [--quick] [--sizes 1000 3000 10000] [--rate 1000]
                                    [--kind flat|rough] [--format csv|npz|parquet]

The scenario of N steps (``--kind flat``, the default) is a straight walk on flat ground:
footholds 0.6 m apart in x, the first at y = −0.05 m, apex velocity 0.8 m/s (0.5 m/s on the
first step, 0.6 and 0.3 m/s on the last two), a constant CoM height of 1.0 m, 60 kg, dual
support enabled (the schema's default). ``--kind rough`` uses
:func:`footplan.scenario.generators.rough_blocks` (seed 2012) instead, whose dual phases
cross many surface blends.

Each measurement runs in a fresh Python process so that peak memory (``ru_maxrss`` from
``resource.getrusage``) of one stage or size does not mix with another:

* ``core``: ``plan()`` (after a 10-step warm-up plan, so that numba's compilation is not
  counted) and then sampling the whole plan at ``--rate`` — through
  :func:`footplan.results.sampling.sample_chunks` when the installed footplan has it (what
  the writers use, memory independent of the length), else ``Plan.sample`` (older code);
* ``write``: ``footplan plan SCENARIO --out DIR -q --rate R`` as a child process,
  its wall time and peak RSS (``RUSAGE_CHILDREN`` of a process that ran only that child).

The table gives wall and CPU seconds per stage (CPU time, ``time.process_time`` and the
child's ``ru_utime + ru_stime``, is what to compare on a loaded machine) and peak MB per
process, then the 10,000 : 1,000 (largest : smallest) time ratios. ``--quick`` runs 100 and
300 steps at 200 Hz (a smoke test). End to end includes starting Python and loading footplan
(about 3 s of CPU time), the same at every size.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

SIZES = (1000, 3000, 10000)
QUICK_SIZES = (100, 300)
STEP_LENGTH_M = 0.6
CRUISE_VELOCITY = 0.8  # m/s


def flat_walk(steps: int) -> dict[str, Any]:
    """The flat scenario of the module docstring, as a scenario mapping."""
    rows: list[dict[str, Any]] = [
        {"x": round(STEP_LENGTH_M * k, 4), "z": 0.0, "apex_velocity": CRUISE_VELOCITY}
        for k in range(steps)
    ]
    rows[0] |= {"y": -0.05, "apex_velocity": 0.5}
    rows[-2]["apex_velocity"] = 0.6
    rows[-1]["apex_velocity"] = 0.3
    end_x = STEP_LENGTH_M * (steps - 1) + 0.5
    return {
        "name": f"flat-walk-{steps}",
        "mass": 60.0,
        "gravity": 9.81,
        "steps": rows,
        "com_surface": {"points": [[-0.5, 1.0], [end_x, 1.0]]},
        "lateral": {
            "com_y": 0.0,
            "com_vy": 0.0,
            "min_step_width": 0.05,
            "max_step_width": 0.4,
            "max_com_speed_y": 0.5,
        },
    }


def scenario_mapping(kind: str, steps: int) -> dict[str, Any]:
    if kind == "rough":
        from footplan.scenario.generators import rough_blocks

        return rough_blocks(steps, 2012)
    return flat_walk(steps)


def _peak_mb(who: int) -> float:
    return resource.getrusage(who).ru_maxrss / 1024.0  # kB on Linux


def child_core(kind: str, steps: int, rate_hz: float) -> dict[str, Any]:
    """Time plan() and sampling in this process; return seconds and peak MB."""
    import footplan
    from footplan.results import sampling
    from footplan.scenario.schema import scenario_from_dict

    footplan.plan(scenario_from_dict(scenario_mapping(kind, 10)))  # warm-up (numba)
    scenario = scenario_from_dict(scenario_mapping(kind, steps))
    tic, cpu = time.perf_counter(), time.process_time()
    result = footplan.plan(scenario)
    plan_s, plan_cpu_s = time.perf_counter() - tic, time.process_time() - cpu
    tic, cpu = time.perf_counter(), time.process_time()
    if hasattr(sampling, "sample_chunks"):
        rows = sum(len(c) for c in result.sample_chunks(rate_hz))
        how = "sample_chunks"
    else:
        rows = len(result.sample(rate_hz))
        how = "Plan.sample"
    sample_s, sample_cpu_s = time.perf_counter() - tic, time.process_time() - cpu
    return {
        "plan_s": plan_s,
        "plan_cpu_s": plan_cpu_s,
        "sample_s": sample_s,
        "sample_cpu_s": sample_cpu_s,
        "rows": rows,
        "duration_s": result.duration_s,
        "sampler": how,
        "core_peak_mb": _peak_mb(resource.RUSAGE_SELF),
    }


def child_write(scenario_file: Path, out: Path, rate_hz: float, fmt: str) -> dict[str, Any]:
    """Run ``footplan plan`` as this process's only child; its wall time and peak MB."""
    cli = "import sys; from footplan.cli import main; sys.argv[0] = 'footplan'; main()"
    cmd = [sys.executable, "-c", cli, "plan", str(scenario_file), "--out", str(out)]
    cmd += ["-q", "--rate", f"{rate_hz:g}"]
    if fmt != "csv":
        cmd += ["--format", fmt]
    tic = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    seconds = time.perf_counter() - tic
    if done.returncode != 0:
        raise SystemExit(f"footplan plan failed ({done.returncode}): {done.stderr[-2000:]}")
    size = sum(p.stat().st_size for p in out.iterdir() if p.is_file())
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return {
        "write_s": seconds,
        "write_cpu_s": usage.ru_utime + usage.ru_stime,
        "write_peak_mb": _peak_mb(resource.RUSAGE_CHILDREN),
        "out_mb": size / 1e6,
    }


def run_child(args: list[str]) -> dict[str, Any]:
    """Run this script with ``args`` in a fresh process; its JSON answer."""
    done = subprocess.run(
        [sys.executable, __file__, *args], capture_output=True, text=True, check=False
    )
    if done.returncode != 0:
        raise SystemExit(f"child {args} failed:\n{done.stderr[-3000:]}")
    return dict(json.loads(done.stdout.strip().splitlines()[-1]))


def measure(kind: str, steps: int, rate_hz: float, fmt: str) -> dict[str, Any]:
    row: dict[str, Any] = {"steps": steps}
    row |= run_child(["--child-core", kind, str(steps), str(rate_hz)])
    with tempfile.TemporaryDirectory(prefix="bench_long.") as tmp:
        scenario_file = Path(tmp) / "scenario.json"
        scenario_file.write_text(json.dumps(scenario_mapping(kind, steps)), encoding="utf-8")
        out = Path(tmp) / "out"
        row |= run_child(["--child-write", str(scenario_file), str(out), str(rate_hz), fmt])
    return row


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="100 and 300 steps at 200 Hz")
    parser.add_argument("--sizes", type=int, nargs="+", default=None)
    parser.add_argument("--rate", type=float, default=None, help="sample rate, Hz (1000)")
    parser.add_argument("--kind", choices=("flat", "rough"), default="flat")
    parser.add_argument("--format", dest="fmt", choices=("csv", "npz", "parquet"), default="csv")
    parser.add_argument("--child-core", nargs=3, help=argparse.SUPPRESS)
    parser.add_argument("--child-write", nargs=4, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child_core:
        kind, steps, rate = args.child_core
        print(json.dumps(child_core(kind, int(steps), float(rate))))
        return 0
    if args.child_write:
        scen, out, rate, fmt = args.child_write
        print(json.dumps(child_write(Path(scen), Path(out), float(rate), fmt)))
        return 0
    sizes = args.sizes or (QUICK_SIZES if args.quick else SIZES)
    rate_hz = args.rate or (200.0 if args.quick else 1000.0)
    load = os.getloadavg()
    print(
        f"bench_long: {args.kind} walk, {rate_hz:g} Hz, trajectory as {args.fmt}; "
        f"python {platform.python_version()}, {os.cpu_count()} CPUs, "
        f"load average {load[0]:.1f} at start"
    )
    header = (
        f"{'steps':>6} {'plan s':>13} {'sample s':>13} {'rows':>10} {'core MB':>8} "
        f"{'end-to-end s':>15} {'e2e MB':>7} {'out MB':>8}   (wall / CPU seconds)"
    )
    print(header)
    rows = []
    for steps in sizes:
        r = measure(args.kind, steps, rate_hz, args.fmt)
        rows.append(r)
        print(
            f"{r['steps']:>6} {r['plan_s']:>6.1f}/{r['plan_cpu_s']:<6.1f} "
            f"{r['sample_s']:>6.1f}/{r['sample_cpu_s']:<6.1f} {r['rows']:>10} "
            f"{r['core_peak_mb']:>8.0f} {r['write_s']:>7.1f}/{r['write_cpu_s']:<7.1f} "
            f"{r['write_peak_mb']:>7.0f} {r['out_mb']:>8.1f}",
            flush=True,
        )
    if len(rows) > 1:
        lo, hi = rows[0], rows[-1]
        ratio = hi["steps"] / lo["steps"]
        for clock, key in (("wall", "_s"), ("CPU", "_cpu_s")):
            print(
                f"{clock} time ratio {hi['steps']}:{lo['steps']} steps (×{ratio:g}): "
                f"plan ×{hi['plan' + key] / lo['plan' + key]:.1f}, "
                f"sample ×{hi['sample' + key] / lo['sample' + key]:.1f}, "
                f"end to end ×{hi['write' + key] / lo['write' + key]:.1f}"
            )
        print(
            f"peak {hi['write_peak_mb']:.0f} MB end to end at {hi['steps']} steps "
            f"(sampler: {hi['sampler']})"
        )
    print(f"load average {os.getloadavg()[0]:.1f} at the end")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
