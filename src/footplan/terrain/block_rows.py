"""Blocks that span every y, looked up as one step function of x.

Stairs and the authors' random blocks are rows of such blocks; testing every block at every
point would cost (points × blocks). Between two consecutive block edges the set of covering
blocks does not change, so the highest one of each cell (the first of equal ones) is found once
and every point costs one binary search (``docs/method.md`` §9).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplan.terrain.block import Block
from footplan.terrain.feature import FloatArray

IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class BlockRows:
    """The step function of some y-spanning blocks.

    ``knots`` are their finite edges, sorted; cell 2i + 1 is knot i and cell 2i the open
    interval just before it. ``cell_top`` and ``cell_id`` are the height and the feature index
    (−1: none) of the highest block of each cell.
    """

    knots: FloatArray
    cell_top: FloatArray
    cell_id: IntArray

    @classmethod
    def of(cls, blocks: Sequence[Block], ids: Sequence[int]) -> BlockRows:
        """The rows of ``blocks`` (all spanning y), known to the terrain as features ``ids``."""
        b = np.array([(*blk.x, blk.top) for blk in blocks], dtype=float).reshape(-1, 3)
        idx = np.asarray(ids, dtype=np.int64)
        edges = b[:, :2].ravel()
        knots = np.unique(edges[np.isfinite(edges)])
        k = knots.size
        points = np.zeros(2 * k + 1)
        if k:
            points[1::2] = knots
            points[2:-1:2] = 0.5 * (knots[:-1] + knots[1:])
            points[0], points[-1] = -np.inf, np.inf  # (knot ∓ 1 may round to the knot)
        inside = (points[:, None] >= b[:, 0]) & (points[:, None] <= b[:, 1])
        tops = np.where(inside, b[:, 2], -np.inf)
        if idx.size:
            i = np.argmax(tops, axis=1)
            best = tops[np.arange(points.size), i]
            fid = np.where(np.isfinite(best), idx[i], -1)
        else:
            best, fid = np.full(points.size, -np.inf), np.full(points.size, -1)
        return cls(knots, best, fid.astype(np.int64))

    def lookup(self, x: FloatArray, y: FloatArray) -> tuple[FloatArray, IntArray]:
        """(top, feature index) of the highest block at each point (−inf, −1 where none: also
        at NaN points, which lie in no block as every comparison fails)."""
        knots = self.knots
        i = np.searchsorted(knots, x, side="left")
        if knots.size:
            on_knot = (i < knots.size) & (knots[np.minimum(i, knots.size - 1)] == x)
        else:
            on_knot = np.zeros(x.size, dtype=bool)
        cell = 2 * i + on_knot
        nan = np.isnan(x) | np.isnan(y)
        return np.where(nan, -np.inf, self.cell_top[cell]), np.where(nan, -1, self.cell_id[cell])
