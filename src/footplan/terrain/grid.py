"""A measured height map on a regular (x, y) lattice, bilinearly interpolated."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from footplan.terrain.feature import FeatureSurface, FloatArray


@dataclass(frozen=True)
class HeightGrid:
    """Heights ``heights[i][j]`` at x = x0 + i·dx, y = y0 + j·dy; outside the lattice the grid
    covers nothing."""

    x0: float
    y0: float
    dx: float
    dy: float
    heights: tuple[tuple[float, ...], ...]
    friction: float | None = None

    @cached_property
    def array(self) -> FloatArray:
        """The heights as an (nx, ny) array (read-only)."""
        a = np.asarray(self.heights, dtype=float)
        a.setflags(write=False)
        return a

    @property
    def x_range(self) -> tuple[float, float]:
        return self.x0, self.x0 + (self.array.shape[0] - 1) * self.dx

    @property
    def x_edges(self) -> tuple[float, ...]:
        """The lattice's two ends in x, where the ground may step onto or off the grid (inside,
        the bilinear height is continuous)."""
        return self.x_range

    @property
    def depends_on_y(self) -> bool:
        return True

    def surface(self, x: FloatArray, y: FloatArray) -> FeatureSurface:
        """Bilinear height and its gradient on the cell holding each point."""
        z = self.array
        nx, ny = z.shape
        u = (x - self.x0) / self.dx
        v = (y - self.y0) / self.dy
        covered = (u >= 0) & (u <= nx - 1) & (v >= 0) & (v <= ny - 1)
        i = np.clip(np.floor(np.nan_to_num(u)).astype(int), 0, nx - 2)
        j = np.clip(np.floor(np.nan_to_num(v)).astype(int), 0, ny - 2)
        fu = np.clip(u - i, 0.0, 1.0)
        fv = np.clip(v - j, 0.0, 1.0)
        z00, z10, z01, z11 = z[i, j], z[i + 1, j], z[i, j + 1], z[i + 1, j + 1]
        h = (1 - fu) * (1 - fv) * z00 + fu * (1 - fv) * z10 + (1 - fu) * fv * z01 + fu * fv * z11
        dzdu = (1 - fv) * (z10 - z00) + fv * (z11 - z01)
        dzdv = (1 - fu) * (z01 - z00) + fu * (z11 - z10)
        return FeatureSurface(
            np.where(covered, h, -np.inf),
            np.where(covered, dzdu / self.dx, 0.0),
            np.where(covered, dzdv / self.dy, 0.0),
        )
