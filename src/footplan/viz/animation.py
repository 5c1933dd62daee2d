"""The walk as a headless animation (GIF or MP4), for papers and slides: the biped of
:mod:`footplan.viz.biped` on the plan's terrain, with its ground forces, drawn by matplotlib.

Each frame shows the ground, the footholds (left blue, right red), the CoM path coloured by
phase, the swing-foot paths, the biped (trunk, thighs and shanks with knees by two-link IK) and
the ground force on each foot in contact (an arrow of
:data:`~footplan.viz.scene3d.ARROW_PER_BODY_WEIGHT_M` per body weight, coloured by friction
use), titled with the time and the phase. The camera follows the CoM (``camera="follow"``,
a window :data:`FOLLOW_HALF_WIDTH_M` either side) or shows the whole walk (``"whole"``).

GIFs are written with Pillow (a matplotlib dependency); MP4 (H.264) needs imageio-ffmpeg, the
``viz`` extra. Files are written atomically.
"""

from __future__ import annotations

import io
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from footplan.errors import OutputError, ScenarioError
from footplan.extras import require
from footplan.io.atomic import atomic_target, atomic_write_bytes
from footplan.viz.palette import (
    COM_COLOUR,
    GROUND_COLOUR,
    TRUNK_COLOUR,
    phase_colour,
    side_colour,
    use_colour,
)
from footplan.viz.scene3d import Scene3D, force_tips, readout, scene_3d
from footplan.viz.terrain_mesh import pedestal_mesh, terrain_mesh

if TYPE_CHECKING:
    from footplan.results.records import Plan

FORMATS = (".gif", ".mp4")
CAMERAS = ("follow", "whole")
FOLLOW_HALF_WIDTH_M = 1.6
GROUND_SPACING_M = 0.05
"""Lattice spacing of the animation's ground (coarser than the viewer's: drawn every frame)."""


@dataclass(frozen=True, kw_only=True)
class AnimationSettings:
    """Frames per second of the file, playback speed (plan seconds per file second), size in
    pixels (even: H.264 needs it) and the camera ("follow" or "whole")."""

    fps: float = 20.0
    speed: float = 1.0
    width_px: int = 960
    height_px: int = 540
    camera: str = "follow"

    def __post_init__(self) -> None:
        if not 1.0 <= self.fps <= 60.0:
            raise ScenarioError("must be within [1, 60] frames per second", location="--fps")
        if not 0.05 <= self.speed <= 10.0:
            raise ScenarioError("must be within [0.05, 10]", location="--speed")
        for name, value in (("width", self.width_px), ("height", self.height_px)):
            if not 64 <= value <= 3840 or value % 2:
                raise ScenarioError(
                    f"{value} px is not an even size within [64, 3840]", location=f"--{name}"
                )
        if self.camera not in CAMERAS:
            raise ScenarioError(
                f"{self.camera!r} is not one of {', '.join(CAMERAS)}", location="--camera"
            )


def check_output(path: Path) -> str:
    """The format of ``path`` (".gif" or ".mp4"), or :class:`ScenarioError` (exit 2)."""
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise ScenarioError(
            f"{path.name!r} is neither a .gif nor an .mp4 file",
            location="--out",
            remedy=f"name the output {path.stem or 'walk'}.gif or {path.stem or 'walk'}.mp4",
        )
    if path.exists() and path.is_dir():
        raise OutputError(f"--out {path} is a directory")
    return suffix


class _Drawing:
    """The matplotlib figure of the animation: static layers drawn once, the biped moved."""

    def __init__(self, plan: Plan, scene: Scene3D, settings: AnimationSettings) -> None:
        from matplotlib.figure import Figure
        from mpl_toolkits.mplot3d.art3d import (  # type: ignore[import-untyped,unused-ignore]
            Poly3DCollection,
        )

        self.scene = scene
        self.settings = settings
        dpi = 100.0
        self.fig = Figure(figsize=(settings.width_px / dpi, settings.height_px / dpi), dpi=dpi)
        ax: Any = self.fig.add_axes((0.0, 0.0, 1.0, 0.93), projection="3d", computed_zorder=False)
        self.ax = ax
        lo, hi = np.asarray(scene.bounds_low), np.asarray(scene.bounds_high)
        clip = _clip()
        if plan.terrain is not None:
            ground = terrain_mesh(
                plan.terrain,
                x_range=(lo[0], hi[0]),
                y_range=(lo[1], hi[1]),
                spacing_m=GROUND_SPACING_M,
            )
        else:
            feet = np.array([f.position for f in scene.footholds])
            ground = pedestal_mesh(feet, floor_z=float(feet[:, 2].min()) - 0.2)
        ax.add_collection3d(
            Poly3DCollection(
                ground.vertices[ground.faces],
                facecolors=GROUND_COLOUR,
                edgecolors=GROUND_COLOUR,
                linewidths=0.0,
                shade=True,
                lightsource=_light(),
                alpha=1.0,
                zorder=1,
                **clip,
            )
        )
        for f in scene.footholds:
            x, y, z = f.position
            ax.plot(
                [x - 0.1, x + 0.1],
                [y, y],
                [z, z],
                color=side_colour(f.side),
                lw=4,
                zorder=3,
                **clip,
            )
        for piece in scene.com_path:
            p = piece.points
            ax.plot(
                p[:, 0],
                p[:, 1],
                p[:, 2],
                color=phase_colour(piece.kind, piece.side),
                lw=1.6,
                zorder=4,
                **clip,
            )
        for side, path in scene.swing_paths.items():
            ax.plot(
                path[:, 0],
                path[:, 1],
                path[:, 2],
                color=side_colour(side),
                lw=0.7,
                alpha=0.6,
                zorder=4,
                **clip,
            )
        (self.trunk,) = ax.plot(
            [], [], [], color=TRUNK_COLOUR, lw=7, solid_capstyle="round", zorder=6
        )
        self.legs = {
            side: ax.plot([], [], [], color=side_colour(side), lw=3.5, marker="o", ms=3, zorder=7)[
                0
            ]
            for side in ("left", "right")
        }
        (self.com,) = ax.plot([], [], [], "o", color=COM_COLOUR, ms=6, zorder=8)
        self.forces = {side: ax.plot([], [], [], lw=2.5, zorder=9)[0] for side in ("left", "right")}
        self.title = self.fig.text(0.01, 0.97, "", fontsize=10, va="top", family="sans-serif")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        ax.view_init(elev=16, azim=-62)
        self.lo, self.hi = lo, hi
        if settings.camera == "whole":
            self._limits(0.5 * (lo[0] + hi[0]), 0.5 * (hi[0] - lo[0]))

    def _limits(self, x_mid: float, half: float) -> None:
        lo, hi = self.lo, self.hi
        y_mid = 0.5 * (lo[1] + hi[1])
        depth = max(hi[1] - lo[1], 0.5 * half)
        self.ax.set_xlim(x_mid - half, x_mid + half)
        self.ax.set_ylim(y_mid - depth / 2, y_mid + depth / 2)
        self.ax.set_zlim(lo[2], hi[2])
        self.ax.set_box_aspect((2 * half, depth, hi[2] - lo[2]), zoom=1.15)

    def frame(self, i: int) -> np.ndarray:
        """Frame ``i`` as RGB pixels (height × width × 3, uint8)."""
        s = self.scene
        p = s.frames.poses
        self.trunk.set_data_3d(*np.vstack((p.pelvis[i], p.shoulders[i])).T)
        for side, chain in (("left", p.left), ("right", p.right)):
            pts = np.vstack((p.pelvis[i], chain.hip[i], chain.knee[i], chain.foot[i]))
            self.legs[side].set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])
        self.com.set_data_3d([p.com[i, 0]], [p.com[i, 1]], [p.com[i, 2]])
        tips = force_tips(s, i)
        uses = {"left": s.frames.friction_use_left[i], "right": s.frames.friction_use_right[i]}
        for side, line in self.forces.items():
            tip = tips[side]
            if tip is None:
                line.set_data_3d([], [], [])
            else:
                line.set_data_3d(*np.vstack(tip).T)
                line.set_color(use_colour(float(uses[side])))
        if self.settings.camera == "follow":
            self._limits(float(p.com[i, 0]), FOLLOW_HALF_WIDTH_M)
        words = readout(s, i)
        self.title.set_text(f"{s.title}\n{words[0]} — {words[1]}")
        self.fig.canvas.draw()
        rgba = np.asarray(self.fig.canvas.buffer_rgba())  # type: ignore[attr-defined]
        return np.ascontiguousarray(rgba[:, :, :3])


def _clip() -> dict[str, bool]:
    """Hide what lies outside the axes' limits (the follow camera's window): matplotlib ≥ 3.10
    can; older ones draw it all."""
    import matplotlib

    major, minor = (int(v) for v in matplotlib.__version__.split(".")[:2])
    return {"axlim_clip": True} if (major, minor) >= (3, 10) else {}


def _light() -> Any:
    from matplotlib.colors import LightSource

    return LightSource(azdeg=225, altdeg=55)


def frames(plan: Plan, settings: AnimationSettings) -> Iterator[np.ndarray]:
    """The animation's frames (RGB, uint8), one per 1/fps s of the file."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    scene = scene_3d(plan, frame_rate_hz=settings.fps / settings.speed)
    drawing = _Drawing(plan, scene, settings)
    FigureCanvasAgg(drawing.fig)
    for i in range(len(scene.frames)):
        yield drawing.frame(i)


def write_animation(plan: Plan, path: Path, settings: AnimationSettings | None = None) -> int:
    """Write the animation of ``plan`` to ``path`` (.gif or .mp4) atomically; return the number
    of frames. :class:`ScenarioError` for another suffix, :class:`MissingDependencyError` for
    MP4 without imageio-ffmpeg, :class:`OutputError` when it cannot be written."""
    settings = settings or AnimationSettings()
    suffix = check_output(path)
    if suffix == ".mp4":
        ffmpeg = require("imageio_ffmpeg", extra="viz", feature="footplan animate --out FILE.mp4")
        return _write_mp4(ffmpeg, plan, path, settings)
    return _write_gif(plan, path, settings)


def _write_gif(plan: Plan, path: Path, settings: AnimationSettings) -> int:
    from PIL import Image

    images = [
        Image.fromarray(f).quantize(colors=255, method=Image.Quantize.MEDIANCUT)
        for f in frames(plan, settings)
    ]
    buf = io.BytesIO()
    images[0].save(
        buf,
        format="GIF",
        save_all=True,
        append_images=images[1:],
        duration=round(1000.0 / settings.fps),
        loop=0,
        optimize=False,
    )
    atomic_write_bytes(path, buf.getvalue())
    return len(images)


def _write_mp4(ffmpeg: Any, plan: Plan, path: Path, settings: AnimationSettings) -> int:
    count = 0
    with atomic_target(path, suffix=".mp4") as tmp:  # (ffmpeg picks the format by extension)
        try:
            writer = ffmpeg.write_frames(
                str(tmp),
                (settings.width_px, settings.height_px),
                fps=settings.fps,
                codec="libx264",
                pix_fmt_in="rgb24",
                pix_fmt_out="yuv420p",
                macro_block_size=2,
                ffmpeg_log_level="error",
            )
            writer.send(None)
            for frame in frames(plan, settings):
                writer.send(frame)
                count += 1
            writer.close()
        except RuntimeError as err:  # imageio-ffmpeg reports ffmpeg's failures so
            raise OutputError(f"cannot write {path}: {err}") from None
    return count
