"""A block (box) with a flat top: stairs and the authors' random blocks are rows of them."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from footplan.terrain.feature import FeatureSurface, FloatArray


@dataclass(frozen=True)
class Block:
    """Flat top at ``top`` (m) over x ∈ ``x`` and y ∈ ``y`` (unbounded by default), edges
    included."""

    x: tuple[float, float]
    top: float
    y: tuple[float, float] = (-math.inf, math.inf)
    friction: float | None = None

    @property
    def x_range(self) -> tuple[float, float]:
        return self.x

    @property
    def x_edges(self) -> tuple[float, ...]:
        return tuple(e for e in self.x if math.isfinite(e))

    @property
    def spans_y(self) -> bool:
        """Whether the block covers every y (a row across the walk)."""
        return self.y == (-math.inf, math.inf)

    @property
    def depends_on_y(self) -> bool:
        return not self.spans_y

    def surface(self, x: FloatArray, y: FloatArray) -> FeatureSurface:
        inside = (x >= self.x[0]) & (x <= self.x[1]) & (y >= self.y[0]) & (y <= self.y[1])
        return FeatureSurface(
            np.where(inside, self.top, -np.inf), np.zeros(x.size), np.zeros(x.size)
        )
