"""Collocation bases of the moving-pivot pendulum, per surface segment (``docs/method.md`` §6).

On one surface segment the dual-support dynamics ẍ = λ(t)(x − x_q(s)) is linear with a
coefficient that depends on time only, λ = g / (h_k + s (h_{k+1} − h_k)) (h_j: the height of
the segment's line over foot j; s = 3u² − 2u³, u = t/T). Its fundamental solutions h₁, h₂ and
the particular solutions p₁ (forcing −λ(1 − s)) and p₂ (forcing −λ s) are found by Chebyshev
collocation (:mod:`footplan.dynamics.chebyshev`) at the order-20 nodes: 1e-13 against DOP853.
:class:`BasisCache` holds the bases of one transition's segments; :func:`prepare_caches` solves
the likely ones of many transitions in one stacked LAPACK call; :class:`BasisBank` lays them
out as the arrays the compiled phase map reads.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from footplan.dynamics.chebyshev import chebyshev_grid, interpolation_matrix, solve_linear_ivp_batch
from footplan.dynamics.pendulum import pendulum_height
from footplan.dynamics.surface import ComSurface, Segment
from footplan.errors import PendulumHeightError

FloatArray = NDArray[np.float64]
Quad = tuple[float, float, float, float]
CHEBYSHEV_ORDER = 20  # 1e-13 on the phase (measured against DOP853); 16 gives 1e-11
NODES = chebyshev_grid(CHEBYSHEV_ORDER).nodes
NODE_LOAD_RATIO = NODES * NODES * (3.0 - 2.0 * NODES)  # s at the nodes


def load_ratio(u: FloatArray) -> FloatArray:
    """s(u) = 3u² − 2u³: 0 → 1 with zero slope at both ends (``docs/method.md`` §6)."""
    u = np.clip(u, 0.0, 1.0)
    return np.asarray(u * u * (3.0 - 2.0 * u), dtype=float)


@dataclass(frozen=True, kw_only=True)
class PivotBasis:
    """h₁, h₂, p₁, p₂ and their time derivatives at the Chebyshev nodes, on one segment."""

    segment: Segment
    duration: float
    height_trailing: float
    height_leading: float
    gravity: float
    stacked: FloatArray  # (8, M+1): values of h₁, h₂, p₁, p₂, then their time derivatives
    lam_nodes: FloatArray  # (M+1,): λ at the nodes

    @property
    def values(self) -> FloatArray:
        """h₁, h₂, p₁, p₂ at the nodes, (4, M+1)."""
        return self.stacked[:4]

    @property
    def rates(self) -> FloatArray:
        """Their time derivatives at the nodes, (4, M+1)."""
        return self.stacked[4:]

    @cached_property
    def end(self) -> tuple[Quad, Quad]:
        """(values, rates) at t = T (the last node), as plain floats for fast shooting."""
        e = self.stacked[:, -1].tolist()
        return (e[0], e[1], e[2], e[3]), (e[4], e[5], e[6], e[7])

    def lam(self, t: FloatArray) -> FloatArray:
        """λ(t) = g / (h_k + s (h_{k+1} − h_k))."""
        s = load_ratio(np.asarray(t, dtype=float) / self.duration)
        h = self.height_trailing + s * (self.height_leading - self.height_trailing)
        return np.asarray(self.gravity / h, dtype=np.float64)

    def at(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(values, rates) of the four solutions at times t: arrays (n, 4)."""
        mat = interpolation_matrix(chebyshev_grid(CHEBYSHEV_ORDER), np.asarray(t) / self.duration)
        return mat @ self.values.T, mat @ self.rates.T


def _heights(
    segment: Segment, trailing: tuple[float, float, float], leading: tuple[float, float, float]
) -> tuple[float, float]:
    """Heights of the segment's line over the trailing and leading feet."""
    return (
        pendulum_height(segment, trailing[0], trailing[2]),
        pendulum_height(segment, leading[0], leading[2]),
    )


@dataclass(frozen=True, kw_only=True)
class BasisJob:
    """What :func:`solve_bases` needs for one segment of one transition: the phase length T,
    the heights h_k, h_{k+1} of the segment's line over the two feet, gravity."""

    segment: Segment
    duration: float
    height_trailing: float
    height_leading: float
    gravity: float


def solve_bases(jobs: Sequence[BasisJob]) -> list[PivotBasis]:
    """The bases of several jobs in one stacked collocation solve.

    λ at the nodes is g / (h_k + s (h_{k+1} − h_k)); the forcings are −λ(1 − s) and −λ s.
    Heights must be positive (:meth:`BasisCache.get` checks and reports them).
    """
    if not jobs:
        return []
    grid = chebyshev_grid(CHEBYSHEV_ORDER)
    s = NODE_LOAD_RATIO
    durations = np.array([job.duration for job in jobs])
    h_k = np.array([job.height_trailing for job in jobs])[:, None]
    h_k1 = np.array([job.height_leading for job in jobs])[:, None]
    gravity = np.array([job.gravity for job in jobs])[:, None]
    lam = gravity / (h_k + s * (h_k1 - h_k))
    forcings = np.stack((-lam * (1.0 - s), -lam * s), axis=1)
    values = solve_linear_ivp_batch(grid, durations, lam, forcings)
    stacked = np.concatenate((values, values @ grid.diff.T / durations[:, None, None]), axis=1)
    stacked.setflags(write=False)
    lam.setflags(write=False)
    return [
        PivotBasis(
            segment=job.segment,
            duration=job.duration,
            height_trailing=job.height_trailing,
            height_leading=job.height_leading,
            gravity=job.gravity,
            stacked=stacked[i],
            lam_nodes=lam[i],
        )
        for i, job in enumerate(jobs)
    ]


class BasisCache:
    """Pivot bases of one transition, computed once per surface segment."""

    def __init__(
        self,
        *,
        surface: ComSurface,
        duration: float,
        trailing: tuple[float, float, float],
        leading: tuple[float, float, float],
        gravity: float,
        step: int,
    ) -> None:
        self.surface = surface
        self.duration = duration
        self.trailing = trailing
        self.leading = leading
        self.gravity = gravity
        self.step = step
        self._bases: dict[int, PivotBasis] = {}

    def likely_segments(self) -> list[tuple[int, Segment, float, float]]:
        """(index, segment, h_k, h_{k+1}) of the segments between the two feet with positive
        heights: those a phase from apex k to apex k+1 can cross (others are solved on demand,
        with the height check of :meth:`get`)."""
        first = self.surface.segment_index_at(self.trailing[0], side="right")
        last = self.surface.segment_index_at(self.leading[0], side="left")
        out = []
        for i in range(first, last + 1):
            seg = self.surface.segment(i)
            if seg.is_blend:  # (the phase over a blend is solved by footplan.dynamics.blend_pivot)
                continue
            h_k, h_k1 = _heights(seg, self.trailing, self.leading)
            if h_k > 0.0 and h_k1 > 0.0:
                out.append((i, seg, h_k, h_k1))
        return out

    def get(self, index: int) -> PivotBasis:
        """The bases on segment ``index``, solved on first use (with the height check)."""
        if index not in self._bases:
            segment = self.surface.segment(index)
            if segment.is_blend:
                raise ValueError(f"segment {index} is a blend: it has no linear bases")
            heights = _heights(segment, self.trailing, self.leading)
            step = self.step
            for j, h in zip((step, step + 1), heights, strict=True):
                if h <= 0.0:
                    raise PendulumHeightError(
                        f"transition {step} → {step + 1}: during dual support the CoM surface "
                        f"segment {segment.number} is {h:.4f} m above foot {j}; the pendulum "
                        "height must be positive",
                        step=step,
                        segment=segment.number,
                        height=h,
                        remedy=f"raise that part of the CoM surface by at least {-h + 0.05:.4f} m",
                    )
            self._bases[index] = solve_bases([self._job(segment, *heights)])[0]
        return self._bases[index]

    def _job(self, segment: Segment, height_trailing: float, height_leading: float) -> BasisJob:
        return BasisJob(
            segment=segment,
            duration=self.duration,
            height_trailing=height_trailing,
            height_leading=height_leading,
            gravity=self.gravity,
        )

    @property
    def solved(self) -> dict[int, PivotBasis]:
        """The bases solved so far, by segment index (a copy)."""
        return dict(self._bases)

    def adopt(self, bases: dict[int, PivotBasis]) -> None:
        """Take bases solved for another phase of the same feet, length and surface (a
        replan reuses its plan's), by segment index."""
        for index, basis in bases.items():
            segment = self.surface.segment(index)
            same = (
                basis.segment == segment
                and basis.duration == self.duration
                and basis.gravity == self.gravity
                and (basis.height_trailing, basis.height_leading)
                == _heights(segment, self.trailing, self.leading)
            )
            if same:
                self._bases.setdefault(index, basis)


def prepare_caches(caches: Sequence[BasisCache]) -> None:
    """Fill the caches of several transitions with the bases of their likely segments, in one
    stacked solve (:func:`solve_bases`), those not there yet: the shooting then finds them ready."""
    requests = [
        (c, i, c._job(seg, hk, hk1))
        for c in caches
        for i, seg, hk, hk1 in c.likely_segments()
        if i not in c._bases  # (adopted ones stay)
    ]
    bases = solve_bases([job for _, _, job in requests])
    for (cache, index, _), basis in zip(requests, bases, strict=True):
        cache._bases[index] = basis


class BasisBank:
    """The bases held by the caches of several transitions, as the arrays the compiled loop
    reads: ``stacked`` (B, 8, M+1), λ at the nodes (B, M+1), segment ends (B,), (h_k, h_{k+1},
    g) (B, 3), and ``rows`` (n, S): the bank row of each (transition, segment), −1 where that
    basis is not solved yet (always on a blend: the loop solves those itself, from
    ``geometry``, ``feet_z`` and ``gravity``). Built once per shooting, :meth:`select`-ed per
    Newton round."""

    def __init__(self, caches: Sequence[BasisCache]) -> None:
        self.caches = list(caches)
        surface = self.caches[0].surface
        if any(c.surface is not surface for c in self.caches):
            raise ValueError("a basis bank holds the transitions of one surface")
        self.breakpoints_x = np.asarray(surface.breakpoints_x, dtype=float)
        self.duration = np.array([c.duration for c in self.caches])
        self.feet = np.array([(c.trailing[0], c.leading[0]) for c in self.caches]).reshape(-1, 2)
        # for the blends, solved inside the loop: every piece's geometry, the feet's heights
        self.geometry = np.array(
            [(p.x_start, p.x_end, p.slope, p.intercept, p.curvature) for p in surface.pieces]
        )
        self.feet_z = np.array([(c.trailing[2], c.leading[2]) for c in self.caches]).reshape(-1, 2)
        self.gravity = np.array([c.gravity for c in self.caches])
        self.refresh()

    def refresh(self) -> None:
        """Rebuild the arrays from the caches (after bases were solved on demand)."""
        rows = np.full((len(self.caches), self.breakpoints_x.size - 1), -1, dtype=np.int64)
        bases: list[PivotBasis] = []
        for j, cache in enumerate(self.caches):
            for seg, basis in cache._bases.items():
                rows[j, seg] = len(bases)
                bases.append(basis)
        self.rows = rows
        if bases:
            self.stacked = np.stack([b.stacked for b in bases])
            self.lam = np.stack([b.lam_nodes for b in bases])
        else:
            self.stacked = np.empty((0, 8, NODES.size))
            self.lam = np.empty((0, NODES.size))
        self.x_b = np.array([b.segment.x_end for b in bases], dtype=float)
        self.height = np.array(
            [(b.height_trailing, b.height_leading, b.gravity) for b in bases], dtype=float
        ).reshape(-1, 3)

    def select(self, indices: Sequence[int]) -> BasisBank:
        """The bank of the transitions ``indices`` (arrays shared, rows taken)."""
        out = object.__new__(BasisBank)
        idx = np.asarray(indices, dtype=np.int64)
        out.caches = [self.caches[i] for i in idx.tolist()]
        out.breakpoints_x, out.geometry = self.breakpoints_x, self.geometry
        out.duration, out.feet, out.rows = self.duration[idx], self.feet[idx], self.rows[idx]
        out.feet_z, out.gravity = self.feet_z[idx], self.gravity[idx]
        out.stacked, out.lam, out.x_b, out.height = self.stacked, self.lam, self.x_b, self.height
        return out
