"""The 3D commands of the ``footplan`` command line (the ``viz`` extra).

:func:`register` adds to a Typer app:

* ``view PLAN_DIR_OR_SCENARIO [--host 127.0.0.1] [--port 8080] [--allow-remote]`` — the
  browser viewer (:mod:`footplan.viewer`): prints its URL and serves until Ctrl-C (exit 0);
* ``animate PLAN_DIR_OR_SCENARIO --out FILE.gif|FILE.mp4`` — the same biped as a headless
  animation (:mod:`footplan.viz.animation`).

Exit codes as everywhere in footplan: 0 ok, 1 infeasible plan, 2 invalid input (a missing
extra, a port in use, a host that is not loopback without ``--allow-remote``, a directory that
is not a plan directory); errors are one message and a fix, never a traceback.
"""

from __future__ import annotations

import signal
import time
from pathlib import Path
from types import FrameType
from typing import Annotated

import typer

from footplan.cli.console import error, fail, say, warn
from footplan.cli.figures import MethodOpt, PlanArg, load_plan
from footplan.cli.options import nonempty_path
from footplan.errors import FootplanError
from footplan.extras import require
from footplan.io.simulation_file import SimulatedMotion, find_simulation, read_simulation_csv


def _warn(text: str) -> None:
    warn(text)


def _stop_on_signal(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt


def register(app: typer.Typer) -> None:
    """Add the ``view`` and ``animate`` commands."""

    @app.command("view")
    def view_command(
        plan_source: PlanArg,
        host: Annotated[
            str,
            typer.Option(
                "--host", help="Address to listen on: this machine only unless --allow-remote."
            ),
        ] = "127.0.0.1",
        port: Annotated[int, typer.Option("--port", help="TCP port to listen on.")] = 8080,
        allow_remote: Annotated[
            bool,
            typer.Option(
                "--allow-remote",
                help="Allow a --host other machines can reach (the viewer has no authentication).",
            ),
        ] = False,
        method: MethodOpt = None,
        frame_rate: Annotated[
            float, typer.Option("--frame-rate", help="Frames per second of plan time, Hz.")
        ] = 100.0,
    ) -> None:
        """Open a plan in the browser: terrain, footholds, friction cones, CoM and swing paths,
        an animated biped with its ground forces (and a simulated walk, when the directory
        holds simulation.csv). Serves until Ctrl-C."""
        started = time.perf_counter()
        try:
            require("viser", extra="viz", feature="footplan view")
            from footplan.viewer.address import check_address

            if not 1.0 <= frame_rate <= 1000.0:
                raise typer.BadParameter("--frame-rate must be within [1, 1000] Hz")
            address = check_address(host, port, allow_remote=allow_remote)
            result = load_plan(plan_source, method)
            simulation = _simulation(plan_source)
            from footplan.viewer.server import Viewer
            from footplan.viz.scene3d import scene_3d

            scene = scene_3d(result, frame_rate_hz=frame_rate)
            viewer = Viewer(scene, address, legs=result.scenario.legs, simulation=simulation)
            viewer.start()
        except FootplanError as err:
            raise fail(err) from None
        except typer.BadParameter as err:
            raise error(str(err)) from None
        if not address.loopback:
            _warn(
                f"serving on {host}, reachable from other machines: anyone who can reach "
                f"port {port} can see this plan"
            )
        extra = f", with the simulated walk of {simulation.source}" if simulation else ""
        say(f"footplan view: {scene.title}{extra}")
        say(
            f"open {address.url} in a browser (ready in {time.perf_counter() - started:.2f} s; "
            "Ctrl-C to stop)"
        )
        # Ctrl-C and SIGTERM stop the viewer cleanly (SIGINT too when a shell started it in
        # the background, which ignores SIGINT in its children)
        previous = {
            sig: signal.signal(sig, _stop_on_signal) for sig in (signal.SIGINT, signal.SIGTERM)
        }
        try:
            viewer.run()
        except KeyboardInterrupt:
            pass
        finally:
            viewer.stop()
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        say("footplan view: stopped")

    @app.command("animate")
    def animate_command(
        plan_source: PlanArg,
        out: Annotated[
            Path,
            typer.Option(
                "--out",
                parser=nonempty_path,
                help="Output file: FILE.gif or FILE.mp4 (the viz extra).",
            ),
        ],
        method: MethodOpt = None,
        fps: Annotated[float, typer.Option("--fps", help="Frames per second of the file.")] = 20.0,
        speed: Annotated[
            float, typer.Option("--speed", help="Plan seconds per second of the file.")
        ] = 1.0,
        width: Annotated[int, typer.Option("--width", help="Width, pixels (even).")] = 960,
        height: Annotated[int, typer.Option("--height", help="Height, pixels (even).")] = 540,
        camera: Annotated[
            str, typer.Option("--camera", help="'follow' (the CoM) or 'whole' (the walk).")
        ] = "follow",
    ) -> None:
        """Write the walk as an animation (GIF or MP4): the biped on the terrain, with its
        ground forces, for papers and slides."""
        from footplan.viz.animation import AnimationSettings, check_output, write_animation

        started = time.perf_counter()
        try:
            if check_output(out) == ".mp4":
                require("imageio_ffmpeg", extra="viz", feature="footplan animate --out FILE.mp4")
            settings = AnimationSettings(
                fps=fps, speed=speed, width_px=width, height_px=height, camera=camera
            )
            result = load_plan(plan_source, method)
            count = write_animation(result, out, settings)
        except FootplanError as err:
            raise fail(err) from None
        say(
            f"wrote {out}: {count} frames at {fps:g} fps "
            f"({width}×{height}, {time.perf_counter() - started:.1f} s)"
        )


def _simulation(plan_source: Path) -> SimulatedMotion | None:
    """The simulated walk in a plan directory (``simulation.csv``), or ``None``; a file that
    cannot be used is a warning, not an error: the plan is still shown."""
    if not plan_source.is_dir():
        return None
    path = find_simulation(plan_source)
    if path is None:
        return None
    try:
        return read_simulation_csv(path)
    except FootplanError as err:
        _warn(f"the simulated walk is not shown: {err.message}")
        return None
