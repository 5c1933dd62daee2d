"""The video of a simulation: the biped walking over the terrain, planned footholds and CoM path
drawn (sites of the model; after a replanned push also the plan then tracked, in gold:
:mod:`footplan.sim.overlay`), seen by a camera that follows the trunk; rendered offscreen and
encoded as H.264 MP4 at ``fps`` (``docs/simulation.md`` §4).

Offscreen OpenGL is chosen when MuJoCo is first imported, by ``MUJOCO_GL``. Unless the user set
it, :func:`select_backend` tries EGL, then OSMesa, each in a short child process (a failed
OpenGL start cannot be undone in this one), and sets the first that renders.
"""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from footplan.errors import SimulationSetupError
from footplan.extras import require
from footplan.sim.overlay import (
    COM_RADIUS_M,
    DISC_HALF_HEIGHT_M,
    DISC_RADIUS_M,
    REPLANNED_RGBA,
    ReplannedOverlay,
    frame_from_z,
    replanned_overlay,
)

if TYPE_CHECKING:
    from footplan.sim.engine import SimulationResult

BACKENDS = ("egl", "osmesa")
WIDTH, HEIGHT = 768, 432  # both divisible by 8 (H.264 macro blocks)
CAMERA_DISTANCE_M = 3.4
CAMERA_AZIMUTH_DEG = 125.0
CAMERA_ELEVATION_DEG = -18.0
_PROBE = (
    "import mujoco\n"
    'm = mujoco.MjModel.from_xml_string(\'<mujoco><worldbody><geom size="1 1 .1" '
    'type="plane"/></worldbody></mujoco>\')\n'
    "r = mujoco.Renderer(m, 16, 16)\n"
    "d = mujoco.MjData(m); mujoco.mj_forward(m, d); r.update_scene(d); r.render()\n"
)


def _probe(backend: str) -> str:
    """'' if ``backend`` renders in a child process, else its error's last line."""
    env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
    try:
        out = subprocess.run(
            [sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=60
        )
    except (OSError, subprocess.TimeoutExpired) as err:
        return str(err)
    if out.returncode == 0:
        return ""
    lines = [ln for ln in out.stderr.strip().splitlines() if ln.strip()]
    return lines[-1] if lines else f"exit code {out.returncode}"


def select_backend() -> str:
    """The offscreen OpenGL backend to use (``MUJOCO_GL``), set before MuJoCo is imported.

    Raises :class:`SimulationSetupError` when neither EGL nor OSMesa renders."""
    chosen = os.environ.get("MUJOCO_GL")
    if "mujoco" in sys.modules and sys.modules["mujoco"] is not None:
        loaded = getattr(sys.modules["mujoco"], "GLContext", None)
        name = getattr(loaded, "__module__", "").split(".")[-1]
        if name not in BACKENDS:
            raise SimulationSetupError(
                f"MuJoCo was imported before footplan chose an offscreen renderer (it uses "
                f"{name or 'none'})",
                location="--video",
                remedy="set MUJOCO_GL=egl (or osmesa) before MuJoCo is first imported",
            )
        return name
    if chosen:
        return chosen
    errors = []
    for backend in BACKENDS:
        err = _probe(backend)
        if not err:
            os.environ["MUJOCO_GL"] = backend
            os.environ.setdefault("PYOPENGL_PLATFORM", backend)
            return backend
        errors.append(f"{backend}: {err}")
    raise SimulationSetupError(
        "no offscreen OpenGL renderer for the video (" + "; ".join(errors) + ")",
        location="--video",
        remedy="install EGL or OSMesa (Debian: apt-get install libegl1 libgl1-mesa-dri, or "
        "libosmesa6), set MUJOCO_GL=egl or osmesa, or simulate without --video",
    )


def render_video(result: SimulationResult, *, fps: float) -> bytes:
    """The MP4 bytes of ``result``'s frames (``frame_qpos``), at ``fps`` frames per second."""
    from footplan.sim.engine import load_mujoco

    mj = load_mujoco()
    iio = require("imageio.v2", extra="sim", feature="the simulation video")
    require("imageio_ffmpeg", extra="sim", feature="the simulation video")
    m = mj.MjModel.from_xml_string(result.model.xml)
    d = mj.MjData(m)
    try:
        renderer = mj.Renderer(m, HEIGHT, WIDTH)
    except Exception as err:
        raise SimulationSetupError(
            f"the offscreen renderer ({os.environ.get('MUJOCO_GL', 'default')}) failed: {err}",
            location="--video",
            remedy="set MUJOCO_GL=egl or osmesa before running, or simulate without --video",
        ) from None
    cam = mj.MjvCamera()
    cam.type = mj.mjtCamera.mjCAMERA_FREE
    cam.distance = CAMERA_DISTANCE_M
    cam.azimuth = CAMERA_AZIMUTH_DEG
    cam.elevation = CAMERA_ELEVATION_DEG
    look = None
    overlay = replanned_overlay(result)
    with tempfile.TemporaryDirectory(prefix="footplan-video-") as tmp:
        path = Path(tmp) / "walk.mp4"
        writer = iio.get_writer(
            str(path),
            fps=fps,
            codec="libx264",
            quality=7,
            macro_block_size=8,
            ffmpeg_log_level="error",
        )
        try:
            for qpos, t in zip(result.frame_qpos, result.frame_times_s, strict=True):
                d.qpos[:] = qpos
                mj.mj_forward(m, d)
                target = np.array(d.qpos[0:3], dtype=float)
                look = target if look is None else look + 0.15 * (target - look)
                cam.lookat[:] = look
                renderer.update_scene(d, camera=cam)
                if overlay is not None and t >= overlay.time_s:
                    _draw_overlay(mj, renderer.scene, overlay)
                writer.append_data(renderer.render())
        finally:
            writer.close()
            renderer.close()
        return path.read_bytes()


def _draw_overlay(mj: Any, scene: Any, overlay: ReplannedOverlay) -> None:
    """Append the replanned plan's discs and CoM path to ``scene`` (as many as it has room
    for: MuJoCo's scene holds ``maxgeom`` geoms)."""
    rgba = np.array(REPLANNED_RGBA, dtype=np.float32)
    size = np.array([DISC_RADIUS_M, DISC_HALF_HEIGHT_M, 0.0])
    zero3, eye = np.zeros(3), np.eye(3).ravel()
    for center, normal in zip(overlay.disc_center_world, overlay.disc_normal, strict=True):
        if scene.ngeom >= scene.maxgeom:
            return
        geom = scene.geoms[scene.ngeom]
        mat = frame_from_z(normal).ravel()
        mj.mjv_initGeom(geom, mj.mjtGeom.mjGEOM_CYLINDER, size, center, mat, rgba)
        scene.ngeom += 1
    path = overlay.com_path_world
    for a, b in itertools.pairwise(path):
        if scene.ngeom >= scene.maxgeom:
            return
        geom = scene.geoms[scene.ngeom]
        mj.mjv_initGeom(geom, mj.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), zero3, eye, rgba)
        mj.mjv_connector(geom, mj.mjtGeom.mjGEOM_CAPSULE, COM_RADIUS_M, a, b)
        scene.ngeom += 1
