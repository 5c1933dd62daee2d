"""Benchmark of ``footplan simulate``: simulated time over wall time, physics and control alone
and with the video, against a baseline measured in the same run.

Run from the repository root with the sim extra installed (``pip install -e '.[sim]'``)::

    python benchmarks/bench_sim.py [--repeats N] [--quick]

For each scenario (the flat walk and the built-in default) it prints the median over N runs of

* ``baseline``: MuJoCo stepping the same model for the same time with zero torques and no
  controller (``mj_step`` alone: what the engine costs);
* ``physics``: :func:`footplan.sim.simulate` — physics, sensing, control and logging;
* ``video``: the same with frames kept at 30 fps and rendered to MP4 offscreen;
* ``push``: (flat walk) a +0.3 m/s push at 2.2 s, replanned from the measured CoM one tick
  later (``docs/simulation.md`` §2.5), with the replanner's own compute time.

Each as sim-time / wall-time (> 1: faster than real time) and as a ratio of the baseline's.
Compare numbers only on the same machine (its details and load average are printed: the
development machine is shared, and the ratio to the baseline is what survives its load).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import footplan

os.environ.setdefault("MUJOCO_GL", "egl")


def _baseline(plan: footplan.Plan, dt: float) -> float:
    """Wall time of mj_step over the plan's duration on the simulation's model, no control."""
    import mujoco

    from footplan.sim.mjcf import biped_model
    from footplan.sim.reference import PlanReference
    from footplan.sim.settings import SimulationSettings

    settings = SimulationSettings(time_step_s=dt)
    model = biped_model(plan, PlanReference(plan, dt).table, settings)
    m = mujoco.MjModel.from_xml_string(model.xml)
    d = mujoco.MjData(m)
    d.qpos[2] = 1.0
    n = int(plan.duration_s / dt)
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="one run each, flat walk only")
    args = parser.parse_args()
    repeats = 1 if args.quick else args.repeats

    import mujoco

    from footplan.sim import SimulationSettings, simulate
    from footplan.sim.video import render_video, select_backend

    backend = select_backend()
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, MuJoCo {mujoco.__version__}, GL {backend}"
    )
    scenarios = [("flat walk", footplan.load_scenario("examples/flat_walk.toml"))]
    if not args.quick:
        scenarios.append(("default", footplan.default_scenario()))
    print("load average (1, 5, 15 min) at start: " + ", ".join(f"{v:.2f}" for v in os.getloadavg()))
    print(f"{'scenario':<11} {'run':<9} {'sim s':>7} {'wall s':>8} {'sim/wall':>9} {'× base':>7}")
    for name, scenario in scenarios:
        plan = footplan.plan(scenario)
        dt = SimulationSettings().time_step_s
        base = statistics.median(_baseline(plan, dt) for _ in range(repeats))
        rows = [("baseline", plan.duration_s, base)]
        physics, video = [], []
        sim_time = plan.duration_s
        for _ in range(repeats):
            r = simulate(plan, SimulationSettings())
            physics.append(r.metrics.wall_time_s)
            sim_time = r.metrics.sim_time_s
        rows.append(("physics", sim_time, statistics.median(physics)))
        for _ in range(repeats):
            t0 = time.perf_counter()
            r = simulate(plan, SimulationSettings(video_fps=30.0))
            render_video(r, fps=30.0)
            video.append(time.perf_counter() - t0)
        rows.append(("video", r.metrics.sim_time_s, statistics.median(video)))
        replan_ms = None
        if name == "flat walk":
            from footplan.sim.settings import Push

            pushed, compute = [], []
            push = Push(time_s=2.2, delta_vx=0.3, delta_vy=0.0)
            for _ in range(repeats):
                r = simulate(plan, SimulationSettings(push=push))
                pushed.append(r.metrics.wall_time_s)
                compute.append(r.replan.compute_time_s or float("nan"))
            rows.append(("push", r.metrics.sim_time_s, statistics.median(pushed)))
            replan_ms = 1e3 * statistics.median(compute)
        for run, sim_s, wall in rows:
            print(
                f"{name:<11} {run:<9} {sim_s:7.3f} {wall:8.3f} {sim_s / wall:9.2f} "
                f"{wall / base:7.1f}"
            )
        if replan_ms is not None:
            print(f"{name:<11} replan after the push: {replan_ms:.1f} ms (the replanner alone)")
    print("load average (1, 5, 15 min) at end: " + ", ".join(f"{v:.2f}" for v in os.getloadavg()))


if __name__ == "__main__":
    main()
