"""Terrain the feet stand on (SPEC §8–9): height z = h_T(x, y), contact normal and friction.

A terrain is a base plane plus features, combined by taking the highest feature covering a point
(as stacked blocks would be), plus an optional lateral slope added everywhere:

    h_T(x, y) = max(base, blocks, ramps, grid)(x, y) + lateral_slope · y

* a **block** (box) has a flat top at ``top`` over x ∈ [x₀, x₁] (and y ∈ [y₀, y₁], unbounded by
  default) — stairs and the authors' random blocks are rows of blocks;
* a **ramp** rises linearly from z₀ at x₀ to z₁ at x₁ (over y ∈ [y₀, y₁]);
* a **grid** is a measured height map on a regular (x, y) lattice, bilinearly interpolated.

The contact normal is n = (−∂h/∂x, −∂h/∂y, 1)/‖·‖, from the feature that sets the height (a
block top is flat, a ramp has its slope, a grid its local bilinear gradient). A feature may carry
its own friction coefficient; elsewhere the terrain's (or the scenario's) applies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
INF = math.inf
CHUNK = 1024  # points per chunk on long terrains


@dataclass(frozen=True)
class Block:
    x: tuple[float, float]
    top: float
    y: tuple[float, float] = (-INF, INF)
    friction: float | None = None


@dataclass(frozen=True)
class Ramp:
    x: tuple[float, float]
    z: tuple[float, float]
    y: tuple[float, float] = (-INF, INF)
    friction: float | None = None


@dataclass(frozen=True)
class HeightGrid:
    """Heights ``heights[i, j]`` at x = x0 + i·dx, y = y0 + j·dy (outside: not covered)."""

    x0: float
    y0: float
    dx: float
    dy: float
    heights: tuple[tuple[float, ...], ...]
    friction: float | None = None

    @property
    def array(self) -> FloatArray:
        return np.asarray(self.heights, dtype=float)


@dataclass(frozen=True)
class Terrain:
    base_height: float = 0.0
    lateral_slope: float = 0.0
    friction: float | None = None
    blocks: tuple[Block, ...] = ()
    ramps: tuple[Ramp, ...] = ()
    grid: HeightGrid | None = None

    # -- evaluation -------------------------------------------------------------------------
    @cached_property
    def _blocks(self) -> FloatArray:
        """Rows (x₀, x₁, y₀, y₁, top) of the blocks."""
        return np.array([(*b.x, *b.y, b.top) for b in self.blocks], dtype=float).reshape(-1, 5)

    @cached_property
    def _strips(self) -> tuple[FloatArray, FloatArray, NDArray[np.int64], NDArray[np.int64]]:
        """Blocks that span all y, as a step function of x, and the ids of the others.

        (knots, top per cell, block id per cell, ids of y-bounded blocks): the finite block
        edges sorted, and cells alternating between the open intervals and the knots (cell
        2i + 1 is knot i, cell 2i lies just before it). Within a cell the covering blocks do
        not change, so each cell's highest block (the first of equal ones) is found once, at a
        point inside it.
        """
        b = self._blocks
        spans = np.isneginf(b[:, 2]) & np.isposinf(b[:, 3])
        ids = np.flatnonzero(spans)
        edges = b[ids, :2].ravel()
        knots = np.unique(edges[np.isfinite(edges)])
        k = knots.size
        points = np.zeros(2 * k + 1)
        if k:
            points[1::2] = knots
            points[2:-1:2] = 0.5 * (knots[:-1] + knots[1:])
            points[0], points[-1] = -np.inf, np.inf  # (knot ∓ 1 may round to the knot)
        inside = (points[:, None] >= b[ids, 0]) & (points[:, None] <= b[ids, 1])
        tops = np.where(inside, b[ids, 4], -np.inf)
        if ids.size:
            i = np.argmax(tops, axis=1)
            best = tops[np.arange(points.size), i]
            fid = np.where(np.isfinite(best), ids[i], -1)
        else:
            best, fid = np.full(points.size, -np.inf), np.full(points.size, -1)
        return knots, best, fid.astype(np.int64), np.flatnonzero(~spans)

    def _highest_block(
        self, x: FloatArray, y: FloatArray, x_lo: float, x_hi: float
    ) -> tuple[FloatArray, NDArray[np.int64]]:
        """(top, id) of the highest block covering each point (the first of equal ones;
        −inf, −1 where none does): y-spanning blocks by lookup, the others tested directly."""
        knots, cell_top, cell_id, bounded = self._strips
        i = np.searchsorted(knots, x, side="left")
        if knots.size:
            on_knot = (i < knots.size) & (knots[np.minimum(i, knots.size - 1)] == x)
        else:
            on_knot = np.zeros(x.size, dtype=bool)
        cell = 2 * i + on_knot
        nan = np.isnan(x) | np.isnan(y)  # inside nothing, as every comparison fails
        top = np.where(nan, -np.inf, cell_top[cell])
        fid = np.where(nan, -1, cell_id[cell])
        b = self._blocks[bounded]
        near = np.flatnonzero((b[:, 1] >= x_lo) & (b[:, 0] <= x_hi))
        if near.size:
            b = b[near]
            xc, yc = x[:, None], y[:, None]
            inside = (xc >= b[:, 0]) & (xc <= b[:, 1]) & (yc >= b[:, 2]) & (yc <= b[:, 3])
            tops = np.where(inside, b[:, 4], -np.inf)
            j = np.argmax(tops, axis=1)
            other = tops[np.arange(x.size), j]
            other_id = bounded[near[j]]
            wins = (other > top) | ((other == top) & (other_id < fid) & np.isfinite(other))
            top = np.where(wins, other, top)
            fid = np.where(wins, other_id, fid)
        return top, fid

    @cached_property
    def _ramps(self) -> FloatArray:
        """Rows (x₀, x₁, y₀, y₁, z₀, slope) of the ramps."""
        return np.array(
            [(*r.x, *r.y, r.z[0], (r.z[1] - r.z[0]) / (r.x[1] - r.x[0])) for r in self.ramps],
            dtype=float,
        ).reshape(-1, 6)

    def _layers(
        self, x: FloatArray, y: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.int64]]:
        """(profile height, ∂/∂x, ∂/∂y, feature id) of the highest feature at each point.

        Feature ids: −1 base, 0… blocks, then ramps, then the grid; the first of equally high
        features wins. Blocks spanning all y are looked up (:attr:`_strips`); the other
        features are tested at once (points × features), and many points on a long terrain in
        x-sorted chunks, each against the features overlapping it, so that the cost stays
        linear in the terrain's length.
        """
        shape = x.shape
        x, y = x.ravel(), y.ravel()
        tested = self._strips[3].size + len(self.ramps)  # features tested point by point
        if x.size > CHUNK and tested > 8:
            order = np.argsort(x, kind="stable")
            h, gx, gy = np.empty(x.size), np.empty(x.size), np.empty(x.size)
            fid = np.empty(x.size, dtype=np.int64)
            for lo in range(0, x.size, CHUNK):
                idx = order[lo : lo + CHUNK]
                x_lo, x_hi = float(x[idx[0]]), float(x[idx[-1]])  # NaN sorts last
                x_lo = -INF if math.isnan(x_lo) else x_lo
                x_hi = INF if math.isnan(x_hi) else x_hi
                part = self._layers_in(x[idx], y[idx], x_lo, x_hi)
                h[idx], gx[idx], gy[idx], fid[idx] = part
        else:
            h, gx, gy, fid = self._layers_in(x, y, -INF, INF)
        return h.reshape(shape), gx.reshape(shape), gy.reshape(shape), fid.reshape(shape)

    def _layers_in(
        self, x: FloatArray, y: FloatArray, x_lo: float, x_hi: float
    ) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.int64]]:
        """:meth:`_layers` for points with x in [x_lo, x_hi], against the features there."""
        h = np.full(x.shape, self.base_height, dtype=float)
        gx = np.zeros(x.shape)
        gy = np.zeros(x.shape)
        fid = np.full(x.shape, -1, dtype=np.int64)
        n_blocks = len(self.blocks)
        if n_blocks:
            best, block = self._highest_block(x, y, x_lo, x_hi)
            up = best > h
            h = np.where(up, best, h)
            fid = np.where(up, block, fid)
        if self.ramps:
            r = self._ramps
            near = np.flatnonzero((r[:, 1] >= x_lo) & (r[:, 0] <= x_hi))
            r = r[near]
            xc, yc = x[:, None], y[:, None]
            inside = (xc >= r[:, 0]) & (xc <= r[:, 1]) & (yc >= r[:, 2]) & (yc <= r[:, 3])
            z = np.where(inside, r[:, 4] + r[:, 5] * (xc - r[:, 0]), -np.inf)
            if near.size:
                i = np.argmax(z, axis=1)
                best = z[np.arange(x.size), i]
                up = best > h
                h = np.where(up, best, h)
                gx = np.where(up, r[i, 5], gx)
                gy = np.where(up, 0.0, gy)
                fid = np.where(up, n_blocks + near[i], fid)
        if self.grid is not None:
            zg, dzx, dzy, covered = _bilinear(self.grid, x, y)
            up = covered & (zg > h)
            h = np.where(up, zg, h)
            gx = np.where(up, dzx, gx)
            gy = np.where(up, dzy, gy)
            fid = np.where(up, n_blocks + len(self.ramps), fid)
        return h, gx, gy, fid

    def height(self, x: FloatArray | float, y: FloatArray | float) -> FloatArray:
        """h_T(x, y), m (vectorised)."""
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        h, _, _, _ = self._layers(xa, ya)
        return np.asarray(h + self.lateral_slope * ya, dtype=float)

    def contact(
        self, x: FloatArray, y: FloatArray
    ) -> tuple[FloatArray, FloatArray, list[float | None]]:
        """(heights, unit normals n × 3, friction per point) — footholds in one call."""
        xa, ya = np.asarray(x, dtype=float).ravel(), np.asarray(y, dtype=float).ravel()
        h, gx, gy, fid = self._layers(xa, ya)
        n = np.column_stack((-gx, -(gy + self.lateral_slope), np.ones(xa.size)))
        n /= np.linalg.norm(n, axis=1)[:, None]
        n += 0.0  # no negative zeros in outputs
        feats: list[Block | Ramp | HeightGrid] = [*self.blocks, *self.ramps]
        if self.grid is not None:
            feats.append(self.grid)
        mus = [
            feats[i].friction if i >= 0 and feats[i].friction is not None else self.friction
            for i in fid.tolist()
        ]
        return h + self.lateral_slope * ya, n, mus

    def normal(self, x: float, y: float) -> tuple[float, float, float]:
        """Unit contact normal at (x, y)."""
        _, n, _ = self.contact(np.array([x]), np.array([y]))
        return (float(n[0, 0]), float(n[0, 1]), float(n[0, 2]))

    @property
    def depends_on_y(self) -> bool:
        """Whether heights vary laterally at all (lateral slope, y-bounded features, a grid)."""
        features: list[Block | Ramp] = [*self.blocks, *self.ramps]
        bounded = any(f.y != (-INF, INF) for f in features)
        return self.lateral_slope != 0.0 or bounded or self.grid is not None


def _bilinear(
    grid: HeightGrid, x: FloatArray, y: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.bool_]]:
    """Bilinear height, its gradient on the cell, and coverage."""
    z = grid.array
    nx, ny = z.shape
    u = (x - grid.x0) / grid.dx
    v = (y - grid.y0) / grid.dy
    covered = (u >= 0) & (u <= nx - 1) & (v >= 0) & (v <= ny - 1)
    i = np.clip(np.floor(u).astype(int), 0, nx - 2)
    j = np.clip(np.floor(v).astype(int), 0, ny - 2)
    fu = np.clip(u - i, 0.0, 1.0)
    fv = np.clip(v - j, 0.0, 1.0)
    z00, z10, z01, z11 = z[i, j], z[i + 1, j], z[i, j + 1], z[i + 1, j + 1]
    h = (1 - fu) * (1 - fv) * z00 + fu * (1 - fv) * z10 + (1 - fu) * fv * z01 + fu * fv * z11
    dzdu = (1 - fv) * (z10 - z00) + fv * (z11 - z01)
    dzdv = (1 - fu) * (z01 - z00) + fu * (z11 - z10)
    return h, dzdu / grid.dx, dzdv / grid.dy, covered
