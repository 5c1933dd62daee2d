"""The CoM surface of motion z = h(x) (paper Eq. 7, ``docs/method.md`` §2 and §10).

The designer gives a polyline (explicit points, or the authors' automatic construction). Each
interior corner X_i, where the slope changes from a_{i−1} to a_i, is replaced over
[X_i − W_i/2, X_i + W_i/2] by the parabola tangent to both lines (a *blend*), with

    h'' = c_i = (a_i − a_{i−1}) / W_i,

so that h is C¹ and ż = h'ẋ never jumps (``docs/method.md`` §10). A width of 0 keeps the
corner as a kink: the paper's idealised model, where ż jumps by (a_i − a_{i−1})·ẋ — an impulse.

The surface is a sequence of pieces (:class:`Segment`): lines, and parabolas over the blends,
z = intercept + slope·x + (curvature/2)(x − x_start)² — on a line (curvature 0) that is the
polyline's own segment; on a blend, slope and intercept are those of the incoming line.
"""

from __future__ import annotations

import bisect
import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from footplan.scenario.model import AutoSurface, ComSurfaceSettings, StepSpec, blend_room

FloatArray = NDArray[np.float64]
Point = tuple[float, float]


class Segment(NamedTuple):
    """Surface piece ``number``: z = intercept + slope·x + (curvature/2)(x − x_start)² for x in
    [x_start, x_end] — a line when ``curvature`` is 0, a parabolic blend otherwise."""

    number: int
    x_start: float
    x_end: float
    slope: float
    intercept: float
    curvature: float = 0.0

    @property
    def is_blend(self) -> bool:
        return self.curvature != 0.0

    def height(self, x: float) -> float:
        """h(x) of this piece's quadratic (extended beyond the piece if x is outside)."""
        d = x - self.x_start
        return self.intercept + self.slope * x + 0.5 * self.curvature * d * d

    def slope_at(self, x: float) -> float:
        """h'(x) of this piece."""
        return self.slope + self.curvature * (x - self.x_start)

    @property
    def slope_end(self) -> float:
        return self.slope_at(self.x_end)


@dataclass(frozen=True)
class ComSurface:
    """z = h(x): the pieces in x order (contiguous, h continuous), the designer's polyline
    ``points`` and the blend ``widths`` of its interior corners (0: a kink)."""

    pieces: tuple[Segment, ...]
    points: tuple[Point, ...] = field(default=(), compare=False)
    widths: tuple[float, ...] = field(default=(), compare=False)
    corners: tuple[int | None, ...] = field(default=(), compare=False)  # per piece (blends)

    def corner_of(self, piece: int) -> int | None:
        """The polyline's interior point whose blend piece ``piece`` is (None: a line)."""
        return self.corners[piece] if piece < len(self.corners) else None

    def __post_init__(self) -> None:
        if not self.pieces:
            raise ValueError("a surface needs at least one piece")

    @classmethod
    def from_points(cls, points: Sequence[Point]) -> ComSurface:
        """The polyline through ``points`` with every corner a kink."""
        return blended_surface(points, [0.0] * max(len(points) - 2, 0))

    @cached_property
    def breakpoints_x(self) -> tuple[float, ...]:
        """x of every piece boundary (the surface's ends included)."""
        return (*(p.x_start for p in self.pieces), self.pieces[-1].x_end)

    @cached_property
    def breakpoints_z(self) -> tuple[float, ...]:
        return (*(p.height(p.x_start) for p in self.pieces), self.pieces[-1].height(self.x_max))

    @cached_property
    def kinks(self) -> tuple[int, ...]:
        """Indices i of the boundaries breakpoints_x[i] where the slope jumps (unblended
        corners: the CoM's ż jumps there)."""
        out = []
        for i in range(1, len(self.pieces)):
            before, after = self.pieces[i - 1].slope_end, self.pieces[i].slope
            if abs(after - before) > 1e-12 * (1.0 + abs(before)):
                out.append(i)
        return tuple(out)

    @cached_property
    def blends(self) -> tuple[Segment, ...]:
        return tuple(p for p in self.pieces if p.is_blend)

    @property
    def is_smooth(self) -> bool:
        """Whether h is C¹ (no kink)."""
        return not self.kinks

    @property
    def x_min(self) -> float:
        return self.pieces[0].x_start

    @property
    def x_max(self) -> float:
        return self.pieces[-1].x_end

    @property
    def segment_count(self) -> int:
        return len(self.pieces)

    def segment(self, index: int) -> Segment:
        return self.pieces[index]

    def segment_index_at(self, x: float, *, side: str = "right") -> int:
        """Index of the piece containing x.

        At a boundary, ``side="right"`` returns the piece to its right (the one a CoM moving
        forward is about to use), ``side="left"`` the one to its left. Points outside the
        surface are mapped to the end pieces (extrapolation).
        """
        xs = self.breakpoints_x
        i = bisect.bisect_right(xs, x) - 1 if side == "right" else bisect.bisect_left(xs, x) - 1
        return min(max(i, 0), len(xs) - 2)

    def spans(self, x_low: float, x_high: float) -> list[tuple[Segment, float, float]]:
        """(piece, start, end) of each piece over [x_low, x_high], clipped, in x order."""
        first = self.segment_index_at(x_low, side="right")
        last = self.segment_index_at(x_high, side="left")
        segs = self.pieces
        if first == last:
            return [(segs[first], x_low, x_high)]
        out = [(segs[first], x_low, segs[first].x_end)]
        out.extend((segs[i], segs[i].x_start, segs[i].x_end) for i in range(first + 1, last))
        out.append((segs[last], segs[last].x_start, x_high))
        return out

    def segments_between(self, x_low: float, x_high: float) -> list[Segment]:
        """The pieces covering [x_low, x_high], clipped to that interval, in order of x."""
        return [seg._replace(x_start=lo, x_end=hi) for seg, lo, hi in self.spans(x_low, x_high)]

    def height(self, x: float) -> float:
        """h(x)."""
        return self.segment(self.segment_index_at(x)).height(x)

    def slope(self, x: float, *, side: str = "right") -> float:
        """h'(x); at a kink, the slope on ``side``."""
        return self.segment(self.segment_index_at(x, side=side)).slope_at(x)

    def covers(self, x_low: float, x_high: float, tol: float = 1e-12) -> bool:
        return self.x_min <= x_low + tol and self.x_max >= x_high - tol

    @cached_property
    def _arrays(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        p = self.pieces
        return (
            np.asarray(self.breakpoints_x),
            np.array([s.x_start for s in p]),
            np.array([s.slope for s in p]),
            np.array([s.intercept for s in p]),
            np.array([s.curvature for s in p]),
        )


def surface_arrays(
    surface: ComSurface, xs: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Vectorised (h(x), h'(x), h''(x)) for many x (the piece to the right at a boundary)."""
    bx, x0, slope, intercept, curvature = surface._arrays
    i = np.clip(np.searchsorted(bx, xs, side="right") - 1, 0, bx.size - 2)
    d = xs - x0[i]
    c = curvature[i]
    return intercept[i] + slope[i] * xs + 0.5 * c * d * d, slope[i] + c * d, c


def polyline_slopes(points: Sequence[Point]) -> list[tuple[float, float]]:
    """(slope, intercept) of every segment of the polyline."""
    out = []
    for (x0, z0), (x1, z1) in itertools.pairwise(points):
        slope = (z1 - z0) / (x1 - x0)
        out.append((slope, z0 - slope * x0))
    return out


def blended_surface(points: Sequence[Point], widths: Sequence[float]) -> ComSurface:
    """The polyline through ``points`` with interior corner i (1 … n−1) blended over
    ``widths[i − 1]`` m (0: a kink). The widths must fit (:func:`blend_room`)."""
    pts = tuple((float(x), float(z)) for x, z in points)
    if len(pts) < 2 or any(b[0] <= a[0] for a, b in itertools.pairwise(pts)):
        raise ValueError("a surface needs two or more points with x increasing strictly")
    if len(widths) != len(pts) - 2:
        raise ValueError(f"{len(pts) - 2} interior corners need as many widths, not {len(widths)}")
    problems = blend_room([p[0] for p in pts], widths)
    if problems:
        raise ValueError("; ".join(problems))
    lines = polyline_slopes(pts)
    half = [0.0, *(0.5 * float(w) for w in widths), 0.0]
    pieces: list[Segment] = []
    corners: list[int | None] = []

    def add(
        span: tuple[float, float], line: tuple[float, float], c: float, corner: int | None
    ) -> None:
        if span[1] > span[0]:
            pieces.append(Segment(len(pieces), span[0], span[1], line[0], line[1], c))
            corners.append(corner)

    for i, (slope, intercept) in enumerate(lines):
        add((pts[i][0] + half[i], pts[i + 1][0] - half[i + 1]), (slope, intercept), 0.0, None)
        if i + 1 < len(lines) and half[i + 1] > 0.0:
            nxt = lines[i + 1][0]
            x_c = pts[i + 1][0]
            c = 0.0 if nxt == slope else (nxt - slope) / (2.0 * half[i + 1])
            add((x_c - half[i + 1], x_c + half[i + 1]), (slope, intercept), c, i + 1)
    return ComSurface(tuple(pieces), pts, tuple(float(w) for w in widths), tuple(corners))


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


def surface_points(
    settings: ComSurfaceSettings, steps: Sequence[StepSpec]
) -> tuple[tuple[float, float], ...]:
    """The polyline a scenario asks for: explicit points, or the automatic construction."""
    if settings.points is not None:
        return tuple((float(x), float(z)) for x, z in settings.points)
    auto = settings.auto or AutoSurface()  # (set by ComSurfaceSettings when no points)
    return auto_surface_points(steps, auto.height, auto.dip)


def build_surface(
    settings: ComSurfaceSettings,
    steps: Sequence[StepSpec],
    widths: Sequence[float] | None = None,
) -> ComSurface:
    """The surface of ``settings`` with the blend ``widths`` of its interior corners (default:
    every corner a kink)."""
    points = surface_points(settings, steps)
    return blended_surface(points, [0.0] * (len(points) - 2) if widths is None else widths)
