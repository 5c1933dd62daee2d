"""The CoM surface of motion z = h(x) (paper Eq. 7, ``docs/method.md`` §2).

footplan's surfaces are piecewise linear: straight segments z = a_i x + b_i between breakpoints
X_0 < X_1 < … < X_n. On segment i, z̈ = a_i ẍ (paper Eq. 8), which is what makes the sagittal
and lateral pendulum dynamics linear and decoupled (``docs/method.md`` §3). The class exposes h and
h' so that dynamics code written against it also serves smooth surfaces later.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from footplan.scenario.model import AutoSurface, ComSurfaceSettings, StepSpec


class Segment(NamedTuple):
    """Surface segment ``index``: z = slope·x + intercept for x in [x_start, x_end]."""

    number: int
    x_start: float
    x_end: float
    slope: float
    intercept: float

    def height(self, x: float) -> float:
        return self.slope * x + self.intercept


@dataclass(frozen=True)
class PiecewiseLinearSurface:
    """z = h(x) through ``breakpoints_x`` / ``breakpoints_z`` (x strictly increasing)."""

    breakpoints_x: tuple[float, ...]
    breakpoints_z: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.breakpoints_x) != len(self.breakpoints_z) or len(self.breakpoints_x) < 2:
            raise ValueError("a surface needs at least two (x, z) points")
        if any(b <= a for a, b in zip(self.breakpoints_x, self.breakpoints_x[1:], strict=False)):
            raise ValueError("surface x must increase strictly")

    @classmethod
    def from_points(cls, points: Sequence[tuple[float, float]]) -> PiecewiseLinearSurface:
        return cls(tuple(float(p[0]) for p in points), tuple(float(p[1]) for p in points))

    @property
    def x_min(self) -> float:
        return self.breakpoints_x[0]

    @property
    def x_max(self) -> float:
        return self.breakpoints_x[-1]

    @property
    def segment_count(self) -> int:
        return len(self.breakpoints_x) - 1

    @cached_property
    def _segments(self) -> tuple[Segment, ...]:
        out = []
        for i in range(len(self.breakpoints_x) - 1):
            x0, x1 = self.breakpoints_x[i], self.breakpoints_x[i + 1]
            z0, z1 = self.breakpoints_z[i], self.breakpoints_z[i + 1]
            slope = (z1 - z0) / (x1 - x0)
            out.append(Segment(i, x0, x1, slope, z0 - slope * x0))
        return tuple(out)

    def segment(self, index: int) -> Segment:
        return self._segments[index]

    def segment_index_at(self, x: float, *, side: str = "right") -> int:
        """Index of the segment containing x.

        At a breakpoint, ``side="right"`` returns the segment to its right (the one a CoM moving
        forward is about to use), ``side="left"`` the one to its left. Points outside the
        surface are mapped to the end segments (extrapolation).
        """
        xs = self.breakpoints_x
        i = bisect.bisect_right(xs, x) - 1 if side == "right" else bisect.bisect_left(xs, x) - 1
        return min(max(i, 0), len(xs) - 2)

    def spans(self, x_low: float, x_high: float) -> list[tuple[Segment, float, float]]:
        """(segment, start, end) of each segment over [x_low, x_high], clipped, in x order."""
        first = self.segment_index_at(x_low, side="right")
        last = self.segment_index_at(x_high, side="left")
        segs = self._segments
        if first == last:
            return [(segs[first], x_low, x_high)]
        out = [(segs[first], x_low, segs[first].x_end)]
        out.extend((segs[i], segs[i].x_start, segs[i].x_end) for i in range(first + 1, last))
        out.append((segs[last], segs[last].x_start, x_high))
        return out

    def segments_between(self, x_low: float, x_high: float) -> list[Segment]:
        """The segments covering [x_low, x_high], clipped to that interval, in order of x."""
        first = self.segment_index_at(x_low, side="right")
        last = self.segment_index_at(x_high, side="left")
        out = []
        for i in range(first, last + 1):
            seg = self.segment(i)
            lo = x_low if i == first else seg.x_start
            hi = x_high if i == last else seg.x_end
            out.append(Segment(i, lo, hi, seg.slope, seg.intercept))
        return out

    def height(self, x: float) -> float:
        """h(x)."""
        return self.segment(self.segment_index_at(x)).height(x)

    def slope(self, x: float, *, side: str = "right") -> float:
        """h'(x); at a breakpoint, the slope on ``side``."""
        return self.segment(self.segment_index_at(x, side=side)).slope

    def covers(self, x_low: float, x_high: float, tol: float = 1e-12) -> bool:
        return self.x_min <= x_low + tol and self.x_max >= x_high - tol


def auto_surface_points(
    steps: Sequence[StepSpec], height: float, dip: float
) -> tuple[tuple[float, float], ...]:
    """Points of the authors' automatic surface (``docs/method.md`` §2).

    Apex k at (x_k, z_k + height); kink at ((x_k + x_{k+1})/2, mean apex height − dip).
    """
    points: list[tuple[float, float]] = []
    for k, step in enumerate(steps):
        apex_z = step.foot_z + height
        points.append((step.x, apex_z))
        if k + 1 < len(steps):
            nxt = steps[k + 1]
            points.append((0.5 * (step.x + nxt.x), 0.5 * (apex_z + nxt.foot_z + height) - dip))
    return tuple(points)


def build_surface(
    settings: ComSurfaceSettings, steps: Sequence[StepSpec]
) -> PiecewiseLinearSurface:
    """The surface a scenario asks for: explicit points, or the automatic construction."""
    if settings.points is not None:
        return PiecewiseLinearSurface.from_points(settings.points)
    auto = settings.auto or AutoSurface()  # (set by ComSurfaceSettings when no points)
    return PiecewiseLinearSurface.from_points(auto_surface_points(steps, auto.height, auto.dip))


def surface_arrays(
    surface: PiecewiseLinearSurface, xs: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised (h(x), h'(x)) for many x (slope of the segment to the right at a kink)."""
    bx = np.asarray(surface.breakpoints_x)
    bz = np.asarray(surface.breakpoints_z)
    i = np.clip(np.searchsorted(bx, xs, side="right") - 1, 0, bx.size - 2)
    slope = (bz[i + 1] - bz[i]) / (bx[i + 1] - bx[i])
    return bz[i] + slope * (xs - bx[i]), slope
