"""Chebyshev collocation on [0, 1] for short linear initial-value problems.

Used by the dual-support model, whose moving-pivot pendulum is a linear ODE with smooth
time-varying coefficients on each surface segment. Nodes u_j = (1 − cos(πj/M))/2, j = 0…M
(u_0 = 0, u_M = 1); D is the differentiation matrix in u (Trefethen, *Spectral Methods in
MATLAB*, ch. 6, mapped from [−1, 1]). Interpolation is barycentric with weights
(−1)^j, halved at both ends. For analytic coefficients the error falls geometrically with M.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ChebyshevGrid:
    nodes: FloatArray  # u_j in [0, 1], increasing
    diff: FloatArray  # d/du
    diff2: FloatArray  # d²/du²
    weights: FloatArray  # barycentric weights


@lru_cache(maxsize=8)
def chebyshev_grid(order: int) -> ChebyshevGrid:
    """Grid of ``order + 1`` Chebyshev–Lobatto points on [0, 1]."""
    m = order
    j = np.arange(m + 1)
    xi = np.cos(np.pi * j / m)  # 1 … −1
    c = np.where((j == 0) | (j == m), 2.0, 1.0) * (-1.0) ** j
    dxi = xi[:, None] - xi[None, :]
    d = np.outer(c, 1.0 / c) / (dxi + np.eye(m + 1))
    d -= np.diag(d.sum(axis=1))
    u = (1.0 - xi) / 2.0  # 0 … 1
    d_u = -2.0 * d
    w = np.asarray((-1.0) ** j * np.where((j == 0) | (j == m), 0.5, 1.0), dtype=np.float64)
    for arr in (u, d_u, w):
        arr.setflags(write=False)
    d2 = d_u @ d_u
    d2.setflags(write=False)
    return ChebyshevGrid(u, d_u, d2, w)


def interpolation_matrix(grid: ChebyshevGrid, u: FloatArray) -> FloatArray:
    """Rows L(u_i) with f(u_i) = L(u_i) · f(nodes), barycentric formula."""
    if not (isinstance(u, np.ndarray) and u.ndim == 1 and u.dtype == np.float64):
        u = np.atleast_1d(np.asarray(u, dtype=float))
    diff = u[:, None] - grid.nodes
    exact = diff == 0.0
    if not exact.any():  # (the common case: no point on a node)
        terms: FloatArray = grid.weights / diff
        mat: FloatArray = terms / terms.sum(axis=1, keepdims=True)
        return mat
    diff[exact] = 1.0
    terms = grid.weights[None, :] / diff
    mat = terms / terms.sum(axis=1, keepdims=True)
    rows = exact.any(axis=1)
    mat[rows] = exact[rows].astype(float)
    return np.asarray(mat, dtype=np.float64)


def solve_linear_ivp_batch(
    grid: ChebyshevGrid, durations: FloatArray, coefficients: FloatArray, forcings: FloatArray
) -> FloatArray:
    """Fundamental and particular solutions of ÿ = c(t) y + f(t) on t ∈ [0, T], n problems at
    once (one stacked LAPACK call).

    ``durations`` (n,) are the T; ``coefficients`` (n, M+1) hold c at the nodes; ``forcings``
    (n, n_f, M+1). Returns values at the nodes, (n, 2 + n_f, M+1): h₁ (y(0)=1, ẏ(0)=0),
    h₂ (y(0)=0, ẏ(0)=1), then one particular solution per forcing with zero initial state. The
    ODE is collocated at the interior nodes and the two initial conditions replace the end rows
    (a square, well-posed system).
    """
    n = durations.size
    m = grid.nodes.size - 1
    t2 = durations * durations
    a = np.broadcast_to(grid.diff2, (n, m + 1, m + 1)).copy()
    diag = np.arange(m + 1)
    a[:, diag, diag] -= t2[:, None] * coefficients
    a[:, 0, :] = 0.0
    a[:, 0, 0] = 1.0
    a[:, m, :] = grid.diff[0, :]
    n_f = forcings.shape[1]
    rhs = np.zeros((n, m + 1, 2 + n_f))
    rhs[:, 0, 0] = 1.0
    rhs[:, m, 1] = durations
    rhs[:, 1:m, 2:] = t2[:, None, None] * forcings[:, :, 1:m].transpose(0, 2, 1)
    return np.asarray(np.linalg.solve(a, rhs).transpose(0, 2, 1), dtype=float)


def barycentric(nodes: list[float], weights: list[float], x: float, values: list[float]) -> float:
    """One value of the interpolant through (``nodes``, ``values``) at x, in plain floats: the
    barycentric formula Σ w_j f_j/(x − x_j) / Σ w_j/(x − x_j) (the node value at a node)."""
    if x == nodes[-1] and x != nodes[0]:  # (a panel's end: asked for often)
        return values[-1]
    num = den = 0.0
    for xj, wj, fj in zip(nodes, weights, values, strict=True):
        diff = x - xj
        if diff == 0.0:
            return fj
        w = wj / diff
        num += w * fj
        den += w
    return num / den


def barycentric4(
    nodes: list[float], weights: list[float], x: float, rows: list[tuple[float, ...]]
) -> tuple[float, float, float, float]:
    """:func:`barycentric` of four columns at once: ``rows`` holds (f₁, f₂, f₃, f₄) per node."""
    if x == nodes[-1] and x != nodes[0]:  # (a panel's end: asked for often)
        last = rows[-1]
        return last[0], last[1], last[2], last[3]
    a = b = c = d = den = 0.0
    for xj, wj, row in zip(nodes, weights, rows, strict=True):
        diff = x - xj
        if diff == 0.0:
            return row[0], row[1], row[2], row[3]
        w = wj / diff
        a += w * row[0]
        b += w * row[1]
        c += w * row[2]
        d += w * row[3]
        den += w
    return a / den, b / den, c / den, d / den
