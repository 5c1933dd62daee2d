"""The ``simulate`` command: a torque-controlled biped walks a plan in MuJoCo (``footplan[sim]``).

``footplan simulate PLAN_DIR_OR_SCENARIO --out DIR [--video] [--friction-scale S]
[--push T,DVX,DVY [--no-replan]] [--seed N]`` writes ``DIR/simulation.json`` (metrics),
``simulation.csv`` (the log), ``simulation.png`` (planned vs simulated CoM and forces) and,
with ``--video``, ``walk.mp4``. After a push the controller replans from the measured CoM
(``--no-replan`` keeps the old plan, to compare). Exit codes: 0 the run finished (a fall is a
result, reported in the metrics and on the console; so is a push the replanner cannot
recover, recorded in ``simulation.json``'s ``replan``), 1 the scenario does not plan, 2
invalid input or a missing extra; nothing is written unless the whole run succeeded.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from footplan.cli.console import Label, fail, say
from footplan.cli.figures import MethodOpt, PlanArg, load_plan
from footplan.cli.options import nonempty_path
from footplan.errors import FootplanError, ScenarioError

REPLANNED_DIR = "replanned"  # DIR/replanned/: the plan set the controller tracked after a push


def register(app: typer.Typer) -> None:
    """Add the ``simulate`` command."""

    @app.command("simulate")
    def simulate_command(
        plan_source: PlanArg,
        *,
        out: Annotated[
            Path, typer.Option("--out", parser=nonempty_path, help="Output directory.")
        ] = Path("sim"),
        video: Annotated[
            bool, typer.Option("--video", help="Also render DIR/walk.mp4 (offscreen, 30 fps).")
        ] = False,
        friction_scale: Annotated[
            float,
            typer.Option("--friction-scale", help="Simulate with S·μ (the controller plans μ)."),
        ] = 1.0,
        push: Annotated[
            str | None,
            typer.Option(
                "--push", help="T,DVX,DVY: change the CoM velocity by (DVX, DVY) m/s at T s."
            ),
        ] = None,
        replan: Annotated[
            bool,
            typer.Option(
                "--replan/--no-replan",
                help="After a --push, replan from the measured CoM and track the new plan "
                "(--no-replan: keep tracking the old one, to compare).",
            ),
        ] = True,
        seed: Annotated[
            int | None,
            typer.Option(
                "--seed", help="Random initial CoM error and sensor noise from this seed."
            ),
        ] = None,
        method: MethodOpt = None,
    ) -> None:
        """Simulate a biped walking the plan in MuJoCo; write metrics, log, figure (and video)."""
        from footplan.sim.engine import simulate
        from footplan.sim.figure import simulation_figure
        from footplan.sim.outputs import write_outputs
        from footplan.sim.settings import Push, SimulationSettings, check_push
        from footplan.viz import figure_bytes

        try:
            if out.exists() and not out.is_dir():
                raise ScenarioError("exists and is not a directory", location=f"--out {out}")
            settings = SimulationSettings(
                friction_scale=friction_scale,
                push=None if push is None else Push.parse(push),
                replan=replan,
                seed=seed,
                video_fps=30.0 if video else 0.0,
            )
            if video:
                from footplan.sim.video import select_backend

                select_backend()
            from footplan.sim.engine import load_mujoco

            load_mujoco()
            result_plan = load_plan(plan_source, method)
            check_push(settings.push, result_plan.duration_s)
            result = simulate(result_plan, settings)
            fig = simulation_figure(result.log, result.metrics, title=result_plan.scenario.name)
            png = figure_bytes(fig, "png", 110)
            mp4 = None
            if video:
                from footplan.sim.video import render_video

                mp4 = render_video(result, fps=settings.video_fps)
            replanned_dir = None
            if result.replanned_plan is not None:
                # the plan tracked after the push, before simulation.json: written last, that
                # file marks a whole run
                from footplan.io.export import write_plan
                from footplan.io.plan_dir import scenario_source_of

                written = write_plan(
                    result.replanned_plan,
                    out / REPLANNED_DIR,
                    scenario_source=scenario_source_of(plan_source),
                )
                replanned_dir = written["plan"].parent
            paths = write_outputs(
                out,
                plan=result_plan,
                result=result,
                source=str(plan_source),
                figure_png=png,
                video_mp4=mp4,
            )
            if replanned_dir is not None:
                paths["replanned"] = replanned_dir
        except FootplanError as err:
            raise fail(err) from None
        m = result.metrics
        fall = (
            (Label("fell", "bold red"), f" at {m.fall_time_s:.3f} s ({m.fall_reason})")
            if m.fell and m.fall_time_s is not None
            else (Label("no fall", "green"),)
        )
        say(
            f"{result_plan.scenario.name}: {m.sim_time_s:.3f} s simulated in "
            f"{m.wall_time_s:.2f} s ({m.real_time_factor:.2f}× real time); CoM error max "
            f"{m.com_error_max_m * 1e3:.2f} mm, RMS {m.com_error_rms_m * 1e3:.2f} mm; trunk "
            f"tilt ≤ {m.trunk_tilt_max_rad:.3f} rad; slip ≤ {m.slip_max_m * 1e3:.2f} mm; "
            f"{m.lift_offs} lift-offs; force error RMS {m.force_error_rms_n:.1f} N; ",
            *fall,
        )
        rp = result.replan
        if rp.replanned and rp.summary is not None and rp.time_s is not None:
            say(
                f"replanned at {rp.time_s:.4f} s from the measured CoM in "
                f"{(rp.compute_time_s or 0.0) * 1e3:.1f} ms: {rp.summary.outcome}"
            )
        elif rp.attempted or rp.reason:
            first = rp.reason.splitlines()[0] if rp.reason else ""
            say(Label("not replanned", "bold yellow"), f": {first}; kept the old plan")
        say("wrote " + ", ".join(str(p) for p in paths.values()))
