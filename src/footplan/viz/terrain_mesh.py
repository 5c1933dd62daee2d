"""Triangle meshes of the ground for the 3D views (numpy only).

:func:`terrain_mesh` samples the plan's own terrain function h_T(x, y) (``docs/method.md`` §9:
base, blocks, ramps, grids, a feature of the user's own, and the lateral slope) on a lattice
whose x nodes include every feature edge (:attr:`footplan.terrain.Terrain.x_edges`) and a node
:data:`EDGE_GAP` before it, so that a block's side is a vertical wall rather than a slope, and
whose y nodes include the lateral edges of blocks and ramps limited in y. The mesh is closed
by vertical skirts down to a floor, so the ground reads as a solid. Without a terrain the
scenario gives only the foothold points: :func:`pedestal_mesh` stands a small box under each.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplan.terrain import Terrain

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

EDGE_GAP = 1e-4
"""m between the two lattice nodes that make a vertical wall at a feature edge."""
MAX_NODES_X = 1500
"""Most regular lattice nodes along x (long walks get a coarser spacing)."""


@dataclass(frozen=True, kw_only=True)
class TriangleMesh:
    """Vertices (V × 3, world frame, m) and triangles (F × 3 vertex indices)."""

    vertices: FloatArray
    faces: IntArray

    def __post_init__(self) -> None:
        if self.vertices.ndim != 2 or self.vertices.shape[1] != 3:
            raise ValueError("vertices must be V × 3")
        if self.faces.ndim != 2 or self.faces.shape[1] != 3:
            raise ValueError("faces must be F × 3")
        if self.faces.size and (self.faces.min() < 0 or self.faces.max() >= len(self.vertices)):
            raise ValueError("a face names a vertex that does not exist")


def merge(meshes: Sequence[TriangleMesh]) -> TriangleMesh:
    """One mesh holding all of ``meshes``."""
    vertices, faces, offset = [], [], 0
    for m in meshes:
        vertices.append(m.vertices)
        faces.append(m.faces + offset)
        offset += len(m.vertices)
    if not vertices:
        return TriangleMesh(vertices=np.zeros((0, 3)), faces=np.zeros((0, 3), dtype=np.int64))
    return TriangleMesh(vertices=np.vstack(vertices), faces=np.vstack(faces).astype(np.int64))


def _nodes(lo: float, hi: float, spacing: float, edges: Sequence[float]) -> FloatArray:
    count = max(2, min(MAX_NODES_X, math.ceil((hi - lo) / spacing) + 1))
    regular = np.linspace(lo, hi, count)
    inside = np.array([e for e in edges if lo < e < hi], dtype=float)
    return np.unique(np.concatenate((regular, inside, inside - EDGE_GAP)))


def _lateral_edges(terrain: Terrain) -> list[float]:
    """The finite y limits of features that have them (blocks, ramps) and a grid's lattice."""
    out: list[float] = []
    for feature in terrain.features:
        y = getattr(feature, "y", None)
        if isinstance(y, tuple) and len(y) == 2:
            out += [float(v) for v in y if math.isfinite(v)]
        y0, dy, heights = (getattr(feature, n, None) for n in ("y0", "dy", "heights"))
        if isinstance(y0, float) and isinstance(dy, float) and heights:
            out += [y0 + j * dy for j in range(len(heights[0]))]
    return out


def _grid_faces(nx: int, ny: int, offset: int = 0) -> IntArray:
    """Two triangles per cell of an nx × ny lattice numbered i * ny + j."""
    i, j = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), indexing="ij")
    a = (i * ny + j).ravel() + offset
    b, c, d = a + ny, a + ny + 1, a + 1
    return np.concatenate((np.column_stack((a, b, c)), np.column_stack((a, c, d)))).astype(np.int64)


def _strip(top: FloatArray, floor: float) -> TriangleMesh:
    """A vertical wall under the polyline ``top`` (n × 3) down to z = ``floor``."""
    bottom = top.copy()
    bottom[:, 2] = floor
    # vertices alternate top/bottom: 2k = top k, 2k + 1 = bottom k
    vertices = np.empty((2 * len(top), 3))
    vertices[0::2], vertices[1::2] = top, bottom
    k = np.arange(len(top) - 1)
    first = np.column_stack((2 * k, 2 * k + 1, 2 * k + 2))
    second = np.column_stack((2 * k + 1, 2 * k + 3, 2 * k + 2))
    faces = np.concatenate((first, second))
    return TriangleMesh(vertices=vertices, faces=faces.astype(np.int64))


def terrain_mesh(
    terrain: Terrain,
    *,
    x_range: tuple[float, float],
    y_range: tuple[float, float],
    spacing_m: float = 0.02,
    floor_depth_m: float = 0.15,
) -> TriangleMesh:
    """The terrain over ``x_range`` × ``y_range`` (m): its height field, exact at every feature
    edge, and skirts down to ``floor_depth_m`` below its lowest point."""
    (x0, x1), (y0, y1) = x_range, y_range
    if not (x1 > x0 and y1 > y0 and spacing_m > 0.0):
        raise ValueError("x_range and y_range must be increasing and spacing_m positive")
    spacing_x = max(spacing_m, (x1 - x0) / (MAX_NODES_X - 1))
    xs = _nodes(x0, x1, spacing_x, terrain.x_edges.tolist())
    ys = _nodes(y0, y1, 4.0 * spacing_m, _lateral_edges(terrain))
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    gz = np.asarray(terrain.height(gx, gy), dtype=float)
    top = np.column_stack((gx.ravel(), gy.ravel(), gz.ravel()))
    surface = TriangleMesh(vertices=top, faces=_grid_faces(xs.size, ys.size))
    floor = float(np.min(gz)) - floor_depth_m
    grid = top.reshape(xs.size, ys.size, 3)
    sides = [grid[:, 0], grid[:, -1], grid[0, :], grid[-1, :]]
    return merge([surface, *(_strip(side, floor) for side in sides)])


BOX_FACES = (
    *((0, 2, 1), (1, 2, 3)),  # z low (corner k has bit 0: x high, bit 1: y high, bit 2: z high)
    *((4, 5, 6), (5, 7, 6)),  # z high
    *((0, 1, 4), (1, 5, 4)),  # y low
    *((2, 6, 3), (3, 6, 7)),  # y high
    *((0, 4, 2), (2, 4, 6)),  # x low
    *((1, 3, 5), (3, 7, 5)),  # x high
)
"""The 12 triangles of :func:`box_mesh`, outward-facing (counter-clockwise seen from outside)."""


def box_mesh(low: Sequence[float], high: Sequence[float]) -> TriangleMesh:
    """An axis-aligned box from corner ``low`` to corner ``high`` (12 triangles)."""
    lo, hi = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    corners = np.array(
        [[(hi if (k >> axis) & 1 else lo)[axis] for axis in range(3)] for k in range(8)]
    )
    faces = np.array(BOX_FACES, dtype=np.int64)
    return TriangleMesh(vertices=corners, faces=faces)


def pedestal_mesh(
    footholds: FloatArray, *, floor_z: float, half_size_m: tuple[float, float] = (0.15, 0.1)
) -> TriangleMesh:
    """A box under each foothold (n × 3) from ``floor_z`` up to the foothold (no terrain)."""
    hx, hy = half_size_m
    return merge(
        [box_mesh((x - hx, y - hy, floor_z), (x + hx, y + hy, z)) for x, y, z in footholds]
    )
