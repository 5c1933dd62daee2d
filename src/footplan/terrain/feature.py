"""The terrain feature interface: what the planner needs from any raised part of the ground.

A terrain is a base plane plus features (:mod:`footplan.terrain.terrain`). The planner asks a
feature only what this Protocol offers — its height and gradient where it covers the ground,
its friction, the x at which its height or slope changes abruptly, and whether it varies
laterally — so a new kind of feature (a module of this package implementing it) is honoured
by the foothold lookup, the CoM-clearance check and the swing-clearance check without any
change to them (``docs/method.md`` §9).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class FeatureSurface:
    """A feature's surface at n points: ``height`` (m, −inf where the feature does not cover
    the point) and its gradient ``slope_x`` = ∂h/∂x, ``slope_y`` = ∂h/∂y (0 where uncovered)."""

    height: FloatArray
    slope_x: FloatArray
    slope_y: FloatArray


class TerrainFeature(Protocol):
    """A raised part of the terrain (a block, a ramp, a measured grid, ...).

    Where several features cover a point, the highest sets the height, the normal and the
    friction there (the first of equally high ones).
    """

    @property
    def friction(self) -> float | None:
        """μ on the feature (``None``: the terrain's or the scenario's)."""
        ...

    @property
    def x_range(self) -> tuple[float, float]:
        """[x_low, x_high] outside which the feature covers nothing (may be infinite)."""
        ...

    @property
    def x_edges(self) -> tuple[float, ...]:
        """Finite x at which the feature's height or slope may jump: the swing-clearance check
        tests just before, at and just after each (a grid of points could step over them)."""
        ...

    @property
    def depends_on_y(self) -> bool:
        """Whether the feature's height varies with y anywhere (then footholds are solved
        together with the lateral placement)."""
        ...

    def surface(self, x: FloatArray, y: FloatArray) -> FeatureSurface:
        """Height and gradient at the points (x[i], y[i]) (1-D arrays of one length)."""
        ...


def uncovered(n: int) -> FeatureSurface:
    """The surface of a feature covering none of n points."""
    return FeatureSurface(np.full(n, -np.inf), np.zeros(n), np.zeros(n))
