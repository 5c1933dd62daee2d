"""A ramp: the ground rises linearly in x from z₀ at x₀ to z₁ at x₁."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from footplan.terrain.feature import FeatureSurface, FloatArray


@dataclass(frozen=True)
class Ramp:
    """Height z₀ + (z₁ − z₀)(x − x₀)/(x₁ − x₀) over x ∈ ``x``, y ∈ ``y`` (unbounded by
    default)."""

    x: tuple[float, float]
    z: tuple[float, float]
    y: tuple[float, float] = (-math.inf, math.inf)
    friction: float | None = None

    @property
    def slope(self) -> float:
        """dz/dx along the ramp."""
        return (self.z[1] - self.z[0]) / (self.x[1] - self.x[0])

    @property
    def x_range(self) -> tuple[float, float]:
        return self.x

    @property
    def x_edges(self) -> tuple[float, ...]:
        return tuple(e for e in self.x if math.isfinite(e))

    @property
    def depends_on_y(self) -> bool:
        return self.y != (-math.inf, math.inf)

    def surface(self, x: FloatArray, y: FloatArray) -> FeatureSurface:
        inside = (x >= self.x[0]) & (x <= self.x[1]) & (y >= self.y[0]) & (y <= self.y[1])
        height = np.where(inside, self.z[0] + self.slope * (x - self.x[0]), -np.inf)
        return FeatureSurface(height, np.where(inside, self.slope, 0.0), np.zeros(x.size))
