"""The terrain the feet stand on: height z = h_T(x, y), contact normal and friction.

A terrain is a base plane plus features (:class:`~footplan.terrain.feature.TerrainFeature`),
combined by taking the highest feature covering a point — as stacked blocks would be — plus an
optional lateral slope added everywhere (``docs/method.md`` §9):

    h_T(x, y) = max(base, features)(x, y) + lateral_slope · y

The contact normal is n = (−∂h/∂x, −∂h/∂y, 1)/‖·‖ from the feature that sets the height; a
feature may carry its own friction coefficient, elsewhere the terrain's (or the scenario's)
applies. The features shipped are :class:`~footplan.terrain.block.Block`,
:class:`~footplan.terrain.ramp.Ramp` and :class:`~footplan.terrain.grid.HeightGrid`; a new kind
is a class implementing the Protocol, and everything that reads the terrain goes through this
module's public methods.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from footplan.terrain.block import Block
from footplan.terrain.block_rows import BlockRows
from footplan.terrain.feature import FloatArray, TerrainFeature
from footplan.terrain.grid import HeightGrid
from footplan.terrain.ramp import Ramp

INF = math.inf
CHUNK = 1024  # points per chunk on long terrains
CHUNKED_FEATURES = 8  # chunk when more features than this are tested point by point


@dataclass(frozen=True)
class TerrainSample:
    """The terrain at n points: height (m, lateral slope included), gradient, and the index in
    :attr:`Terrain.features` of the feature that sets it (−1: the base plane)."""

    height: FloatArray
    slope_x: FloatArray
    slope_y: FloatArray
    feature: NDArray[np.int64]


@dataclass(frozen=True)
class Terrain:
    """Base plane at ``base_height``, the ``features`` on it, and ``lateral_slope`` (dz/dy)."""

    base_height: float = 0.0
    lateral_slope: float = 0.0
    friction: float | None = None
    features: tuple[TerrainFeature, ...] = ()

    @cached_property
    def _rows(self) -> tuple[BlockRows | None, tuple[int, ...]]:
        """The y-spanning blocks as one step function, and the indices of the other features
        (tested point by point)."""
        rows = [i for i, f in enumerate(self.features) if isinstance(f, Block) and f.spans_y]
        others = tuple(i for i in range(len(self.features)) if i not in set(rows))
        if not rows:
            return None, others
        blocks = [self.features[i] for i in rows]
        return BlockRows.of([b for b in blocks if isinstance(b, Block)], rows), others

    def surface_at(self, x: FloatArray | float, y: FloatArray | float) -> TerrainSample:
        """Height, gradient and the deciding feature at the points (x, y) (broadcast).

        Many points on a long terrain are taken in x-sorted chunks, each tested against the
        features overlapping it, so that the cost stays linear in the terrain's length.
        """
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        shape = xa.shape
        xr, yr = xa.ravel(), ya.ravel()
        if xr.size > CHUNK and len(self._rows[1]) > CHUNKED_FEATURES:
            order = np.argsort(xr, kind="stable")
            h, gx, gy = np.empty(xr.size), np.empty(xr.size), np.empty(xr.size)
            fid = np.empty(xr.size, dtype=np.int64)
            for lo in range(0, xr.size, CHUNK):
                idx = order[lo : lo + CHUNK]
                x_lo, x_hi = float(xr[idx[0]]), float(xr[idx[-1]])  # NaN sorts last
                x_lo = -INF if math.isnan(x_lo) else x_lo
                x_hi = INF if math.isnan(x_hi) else x_hi
                h[idx], gx[idx], gy[idx], fid[idx] = self._highest(xr[idx], yr[idx], x_lo, x_hi)
        else:
            h, gx, gy, fid = self._highest(xr, yr, -INF, INF)
        if self.lateral_slope != 0.0:
            h, gy = h + self.lateral_slope * yr, gy + self.lateral_slope
        return TerrainSample(
            h.reshape(shape),
            gx.reshape(shape),
            gy.reshape(shape),
            fid.reshape(shape),
        )

    def _highest(
        self, x: FloatArray, y: FloatArray, x_lo: float, x_hi: float
    ) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.int64]]:
        """(height, ∂/∂x, ∂/∂y, feature) of the highest feature at points with x in
        [x_lo, x_hi] (the first of equally high ones; the base wins ties)."""
        h = np.full(x.shape, self.base_height, dtype=float)
        gx, gy = np.zeros(x.shape), np.zeros(x.shape)
        fid = np.full(x.shape, -1, dtype=np.int64)
        rows, others = self._rows
        if rows is not None:
            top, row_id = rows.lookup(x, y)
            up = top > h
            h, fid = np.where(up, top, h), np.where(up, row_id, fid)
        for i in others:
            feature = self.features[i]
            lo, hi = feature.x_range
            if hi < x_lo or lo > x_hi:
                continue
            s = feature.surface(x, y)
            up = (s.height > h) | ((s.height == h) & (fid > i) & np.isfinite(s.height))
            h = np.where(up, s.height, h)
            gx = np.where(up, s.slope_x, gx)
            gy = np.where(up, s.slope_y, gy)
            fid = np.where(up, i, fid)
        return h, gx, gy, fid

    def height(self, x: FloatArray | float, y: FloatArray | float) -> FloatArray:
        """h_T(x, y), m (vectorised)."""
        return self.surface_at(x, y).height

    def contact(
        self, x: FloatArray, y: FloatArray
    ) -> tuple[FloatArray, FloatArray, list[float | None]]:
        """(heights, unit normals n × 3, friction per point) — footholds in one call."""
        s = self.surface_at(np.ravel(x), np.ravel(y))
        n = np.column_stack((-s.slope_x, -s.slope_y, np.ones(s.height.size)))
        n /= np.linalg.norm(n, axis=1)[:, None]
        n += 0.0  # no negative zeros in outputs
        mus = [self.friction_of(i) for i in s.feature.tolist()]
        return s.height, n, mus

    def friction_of(self, feature: int) -> float | None:
        """μ on feature ``feature`` (−1: the base plane): its own, else the terrain's."""
        own = self.features[feature].friction if feature >= 0 else None
        return self.friction if own is None else own

    def normal(self, x: float, y: float) -> tuple[float, float, float]:
        """Unit contact normal at (x, y)."""
        _, n, _ = self.contact(np.array([x]), np.array([y]))
        return (float(n[0, 0]), float(n[0, 1]), float(n[0, 2]))

    @property
    def x_edges(self) -> FloatArray:
        """Every feature's edges (:attr:`TerrainFeature.x_edges`), for the swing check."""
        return np.array([e for f in self.features for e in f.x_edges], dtype=float)

    @property
    def depends_on_y(self) -> bool:
        """Whether heights vary laterally at all (lateral slope, or a feature that does)."""
        return self.lateral_slope != 0.0 or any(f.depends_on_y for f in self.features)

    def of_kind(self, kind: type) -> tuple[TerrainFeature, ...]:
        """The features of one class (e.g. ``terrain.of_kind(Block)``)."""
        return tuple(f for f in self.features if isinstance(f, kind))


def terrain_of(
    *,
    base_height: float = 0.0,
    lateral_slope: float = 0.0,
    friction: float | None = None,
    blocks: Sequence[Block] = (),
    ramps: Sequence[Ramp] = (),
    grid: HeightGrid | None = None,
) -> Terrain:
    """A terrain of blocks, ramps and a grid, in that feature order (as the scenario schema
    builds it)."""
    features: list[TerrainFeature] = [*blocks, *ramps]
    if grid is not None:
        features.append(grid)
    return Terrain(base_height, lateral_slope, friction, tuple(features))
