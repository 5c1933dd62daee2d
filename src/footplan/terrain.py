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

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
INF = math.inf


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
    def _layers(
        self, x: FloatArray, y: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.int64]]:
        """(profile height, ∂/∂x, ∂/∂y, feature id) of the highest feature at each point.

        Feature ids: −1 base, 0… blocks, then ramps, then the grid.
        """
        h = np.full(x.shape, self.base_height, dtype=float)
        gx = np.zeros(x.shape)
        gy = np.zeros(x.shape)
        fid = np.full(x.shape, -1, dtype=np.int64)
        for i, b in enumerate(self.blocks):
            inside = (x >= b.x[0]) & (x <= b.x[1]) & (y >= b.y[0]) & (y <= b.y[1]) & (b.top > h)
            h = np.where(inside, b.top, h)
            gx = np.where(inside, 0.0, gx)
            gy = np.where(inside, 0.0, gy)
            fid = np.where(inside, i, fid)
        offset = len(self.blocks)
        for i, r in enumerate(self.ramps):
            slope = (r.z[1] - r.z[0]) / (r.x[1] - r.x[0])
            z = r.z[0] + slope * (x - r.x[0])
            inside = (x >= r.x[0]) & (x <= r.x[1]) & (y >= r.y[0]) & (y <= r.y[1]) & (z > h)
            h = np.where(inside, z, h)
            gx = np.where(inside, slope, gx)
            gy = np.where(inside, 0.0, gy)
            fid = np.where(inside, offset + i, fid)
        if self.grid is not None:
            zg, dzx, dzy, covered = _bilinear(self.grid, x, y)
            inside = covered & (zg > h)
            h = np.where(inside, zg, h)
            gx = np.where(inside, dzx, gx)
            gy = np.where(inside, dzy, gy)
            fid = np.where(inside, offset + len(self.ramps), fid)
        return h, gx, gy, fid

    def height(self, x: FloatArray | float, y: FloatArray | float) -> FloatArray:
        """h_T(x, y), m (vectorised)."""
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        h, _, _, _ = self._layers(xa, ya)
        return np.asarray(h + self.lateral_slope * ya, dtype=float)

    def normal(self, x: float, y: float) -> tuple[float, float, float]:
        """Unit contact normal at (x, y)."""
        _, gx, gy, _ = self._layers(np.array([x], dtype=float), np.array([y], dtype=float))
        n = np.array([-gx[0], -(gy[0] + self.lateral_slope), 1.0])
        n /= np.linalg.norm(n)
        return (float(n[0]), float(n[1]), float(n[2]))

    def friction_at(self, x: float, y: float) -> float | None:
        """μ of the feature under (x, y), else the terrain's (``None``: the scenario's)."""
        _, _, _, fid = self._layers(np.array([x], dtype=float), np.array([y], dtype=float))
        i = int(fid[0])
        feats: list[Block | Ramp | HeightGrid] = [*self.blocks, *self.ramps]
        if self.grid is not None:
            feats.append(self.grid)
        if i >= 0 and feats[i].friction is not None:
            return feats[i].friction
        return self.friction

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
