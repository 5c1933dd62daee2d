"""What the 3D views draw, as data: one renderer-independent scene per plan (numpy only).

The browser viewer (``footplan view``, :mod:`footplan.viewer`), the report's interactive view
(:mod:`footplan.viz.plotly3d`) and the animations (:mod:`footplan.viz.animation`) all draw a
:class:`Scene3D`, so they show the same things the same way:

* the ground (:mod:`footplan.viz.terrain_mesh`) and the footholds with their friction cones,
  each cone coloured by the largest friction use of its foot (:mod:`footplan.viz.friction_cones`);
* the CoM path in pieces coloured by phase (single support on the left foot blue, on the right
  red, dual support purple) and the swing-foot paths;
* per frame, the biped (:mod:`footplan.viz.biped`), the ground force on each foot in contact
  (``Trajectory.force_left``/``_right``, N; drawn as an arrow of :data:`ARROW_PER_BODY_WEIGHT_M`
  per body weight M g), its friction use and margin, the phase and the stance step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from footplan.contact.legs import hip_positions
from footplan.scenario.model import LegSettings
from footplan.viz.biped import BipedGeometry, BipedPoses, biped_geometry, biped_poses
from footplan.viz.friction_cones import friction_cone, friction_use
from footplan.viz.plot_data import foot_steps, runs
from footplan.viz.terrain_mesh import TriangleMesh, pedestal_mesh, terrain_mesh

if TYPE_CHECKING:
    from footplan.results.records import Plan
    from footplan.results.trajectory import Trajectory

FloatArray = NDArray[np.float64]
Point = tuple[float, float, float]

FRAME_RATE_HZ = 50.0
"""Default frames per second of plan time."""
PATH_RATE_HZ = 200.0
"""Samples per second of the drawn CoM and swing paths."""
ARROW_PER_BODY_WEIGHT_M = 0.4
"""Length (m) of a force arrow carrying the body weight M g."""
LOADED_FRACTION = 0.01
"""A foot counts as loaded (its friction use is shown) above this fraction of M g."""
MARGIN_X_M, MARGIN_Y_M = 0.5, 0.4
"""Ground drawn beyond the footholds and the CoM path, m."""


@dataclass(frozen=True, kw_only=True)
class Foothold:
    """Step ``index``'s foothold (world frame, m), its contact normal and μ, the largest
    friction use ‖f_t‖ / (μ f_n) of its foot while loaded (NaN if never), and its cone."""

    index: int
    side: str
    position: Point
    normal: Point
    friction: float
    peak_friction_use: float
    cone: TriangleMesh


@dataclass(frozen=True, kw_only=True)
class PathPiece:
    """A run of the CoM path in one phase: ``kind`` "single"/"dual"/"blend", the stance side
    in single support (``None`` on two feet), points n × 3 (m)."""

    kind: str
    side: str | None
    points: FloatArray

    @property
    def label(self) -> str:
        if self.kind == "single":
            return f"single support ({self.side})"
        return "dual support" if self.kind == "dual" else "two feet (quintic blend)"


@dataclass(frozen=True, kw_only=True)
class Frames:
    """The animated part at n frames: biped poses, ground force on each foot (N, zero in the
    air), friction use (NaN unloaded) and margin (N, NaN in the air), the phase and the stance
    step (the trailing one on two feet)."""

    time_s: FloatArray
    phase: NDArray[np.str_]
    stance_step: NDArray[np.int64]
    poses: BipedPoses
    force_left: FloatArray
    force_right: FloatArray
    friction_use_left: FloatArray
    friction_use_right: FloatArray
    friction_margin_left: FloatArray
    friction_margin_right: FloatArray

    def __len__(self) -> int:
        return int(self.time_s.size)

    def index_at(self, time_s: float) -> int:
        """The frame nearest to ``time_s`` (clamped to the walk)."""
        i = int(np.searchsorted(self.time_s, time_s))
        if i <= 0:
            return 0
        if i >= self.time_s.size:
            return int(self.time_s.size - 1)
        return i if self.time_s[i] - time_s < time_s - self.time_s[i - 1] else i - 1


@dataclass(frozen=True, kw_only=True)
class Scene3D:
    """Everything a 3D view of one plan draws (world frame; m, s, N)."""

    title: str
    duration_s: float
    body_weight_n: float
    arrow_m_per_n: float
    bounds_low: Point
    bounds_high: Point
    ground: TriangleMesh
    ground_kind: str
    footholds: tuple[Foothold, ...]
    sides: tuple[str, ...]
    com_path: tuple[PathPiece, ...]
    swing_paths: dict[str, FloatArray]
    frames: Frames

    @property
    def geometry(self) -> BipedGeometry:
        return self.frames.poses.geometry


def _foot_uses(
    plan: Plan, traj: Trajectory, loaded_n: float
) -> dict[str, tuple[FloatArray, FloatArray]]:
    """Per side: (friction use per sample, NaN unloaded; step index per sample, −1 in air)."""
    left, right = foot_steps(plan, traj)
    normals = np.array([s.normal for s in plan.steps])
    mus = np.array([s.friction for s in plan.steps])
    out: dict[str, tuple[FloatArray, FloatArray]] = {}
    for side, idx, force in (
        ("left", left, traj.force_left),
        ("right", right, traj.force_right),
    ):
        on = idx >= 0
        k = np.where(on, idx, 0)
        use = friction_use(force, normals[k], mus[k])
        fn = np.einsum("ij,ij->i", force, normals[k])
        loaded = on & (fn > loaded_n)
        out[side] = (np.where(loaded, use, np.nan), idx.astype(float))
    return out


def scene_3d(
    plan: Plan,
    *,
    frame_rate_hz: float = FRAME_RATE_HZ,
    path_rate_hz: float = PATH_RATE_HZ,
    geometry: BipedGeometry | None = None,
) -> Scene3D:
    """The scene of ``plan`` (a :class:`footplan.Plan`) with frames at ``frame_rate_hz``.

    The biped's link lengths come from ``[legs]`` or the walk (:func:`biped_poses`) unless
    ``geometry`` is given.
    """
    if not (frame_rate_hz > 0.0 and path_rate_hz > 0.0):
        raise ValueError("rates must be positive")
    sc = plan.scenario
    weight = sc.mass * sc.gravity
    loaded = LOADED_FRACTION * weight
    path = plan.sample(path_rate_hz)
    frames_traj = plan.sample(frame_rate_hz)

    # footholds and their cones, coloured by the peak friction use of their foot
    path_uses = _foot_uses(plan, path, loaded)
    frame_uses = _foot_uses(plan, frames_traj, loaded)
    peak = np.full(len(plan.steps), np.nan)
    for uses in (path_uses, frame_uses):
        for use, idx in uses.values():
            for k in range(len(plan.steps)):
                sel = (idx == k) & np.isfinite(use)
                if sel.any():
                    peak[k] = np.fmax(peak[k], float(np.max(use[sel])))
    footholds = tuple(
        Foothold(
            index=s.index,
            side=s.side,
            position=s.foot_position_world,
            normal=s.normal,
            friction=s.friction,
            peak_friction_use=float(peak[s.index]),
            cone=friction_cone(np.asarray(s.foot_position_world), np.asarray(s.normal), s.friction),
        )
        for s in plan.steps
    )

    # the CoM path by phase, and the swing feet
    pieces = []
    n = len(path)
    for r in runs(plan, path):
        sl = slice(max(r.i0 - 1, 0), min(r.i1 + 1, n))  # pieces join
        pieces.append(PathPiece(kind=r.kind, side=r.side, points=path.com_position[sl]))
    swing_paths = {"left": path.left_foot_position, "right": path.right_foot_position}

    poses = biped_poses(
        sc.legs,
        time_s=frames_traj.time_s,
        com=frames_traj.com_position,
        left_foot=frames_traj.left_foot_position,
        right_foot=frames_traj.right_foot_position,
        geometry=geometry or walk_geometry(sc.legs, path),
    )
    frames = Frames(
        time_s=frames_traj.time_s,
        phase=np.asarray(frames_traj.phase).astype(str),
        stance_step=np.asarray(frames_traj.stance_step, dtype=np.int64),
        poses=poses,
        force_left=frames_traj.force_left,
        force_right=frames_traj.force_right,
        friction_use_left=frame_uses["left"][0],
        friction_use_right=frame_uses["right"][0],
        friction_margin_left=frames_traj.friction_margin_left,
        friction_margin_right=frames_traj.friction_margin_right,
    )

    # bounds and the ground under them
    feet = np.array([s.foot_position_world for s in plan.steps])
    every = np.vstack((feet, path.com_position, path.left_foot_position, path.right_foot_position))
    lo = every.min(axis=0) - np.array([MARGIN_X_M, MARGIN_Y_M, 0.0])
    hi = every.max(axis=0) + np.array([MARGIN_X_M, MARGIN_Y_M, 0.0])
    hi[2] = max(hi[2], float(np.max(poses.shoulders[:, 2])))
    if plan.terrain is not None:
        ground = terrain_mesh(plan.terrain, x_range=(lo[0], hi[0]), y_range=(lo[1], hi[1]))
        kind = "terrain"
    else:
        floor = float(feet[:, 2].min()) - 0.2
        ground = pedestal_mesh(feet, floor_z=floor)
        kind = "pedestals"
    lo[2] = min(lo[2], float(ground.vertices[:, 2].min()))
    return Scene3D(
        title=f"{sc.name} ({plan.method} method, {len(plan.steps)} steps, {plan.duration_s:.3f} s)",
        duration_s=plan.duration_s,
        body_weight_n=weight,
        arrow_m_per_n=ARROW_PER_BODY_WEIGHT_M / weight,
        bounds_low=(float(lo[0]), float(lo[1]), float(lo[2])),
        bounds_high=(float(hi[0]), float(hi[1]), float(hi[2])),
        ground=ground,
        ground_kind=kind,
        footholds=footholds,
        sides=tuple(s.side for s in plan.steps),
        com_path=tuple(pieces),
        swing_paths=swing_paths,
        frames=frames,
    )


def walk_geometry(legs: LegSettings, trajectory: Trajectory) -> BipedGeometry:
    """The biped geometry for a walk: from ``[legs]``, else from its longest hip-to-foot
    distance, stance and swing (:func:`footplan.viz.biped.biped_geometry`)."""
    hip_l, hip_r = hip_positions(legs, trajectory.com_position)
    longest = max(
        float(np.max(np.linalg.norm(trajectory.left_foot_position - hip_l, axis=1))),
        float(np.max(np.linalg.norm(trajectory.right_foot_position - hip_r, axis=1))),
    )
    return biped_geometry(legs, longest_leg_m=longest)


def force_tips(scene: Scene3D, i: int) -> dict[str, tuple[FloatArray, FloatArray] | None]:
    """Per side, the force arrow of frame ``i`` as (foot, tip) — ``None`` for a foot that
    carries no force (in the air)."""
    f = scene.frames
    out: dict[str, tuple[FloatArray, FloatArray] | None] = {}
    for side, force, chain in (
        ("left", f.force_left[i], f.poses.left),
        ("right", f.force_right[i], f.poses.right),
    ):
        if float(np.linalg.norm(force)) < 1e-9:
            out[side] = None
        else:
            foot = chain.foot[i]
            out[side] = (foot, foot + scene.arrow_m_per_n * force)
    return out


def readout(scene: Scene3D, i: int) -> list[str]:
    """What frame ``i`` shows, in words: time, phase and step, and per foot its force,
    friction use and margin."""
    f = scene.frames
    t = float(f.time_s[i])
    k = int(f.stance_step[i])
    kind = str(f.phase[i])
    if kind == "single":
        phase = f"single support on step {k} ({scene.sides[k]} foot)"
    else:
        name = "dual support" if kind == "dual" else "quintic blend"
        phase = f"{name}, step {k} → {min(k + 1, len(scene.sides) - 1)}"
    lines = [f"t = {t:.3f} s of {scene.duration_s:.3f} s", phase]
    for side, force, use, margin in (
        ("left", f.force_left[i], f.friction_use_left[i], f.friction_margin_left[i]),
        ("right", f.force_right[i], f.friction_use_right[i], f.friction_margin_right[i]),
    ):
        magnitude = float(np.linalg.norm(force))
        if not np.isfinite(margin):
            lines.append(f"{side} foot: in the air")
        elif not np.isfinite(use):
            lines.append(f"{side} foot: touching, unloaded ({magnitude:.0f} N)")
        else:
            lines.append(
                f"{side} foot: |f| = {magnitude:.0f} N, friction use {100 * use:.0f} % "
                f"(margin {margin:.0f} N)"
            )
    return lines
