"""The least and largest vertical load over the blend pieces of a plan, piece by piece (numba;
see :mod:`footplan.kernels`).

The same computation as :func:`footplan.contact.vertical_load._extremes_of` on the loads of
:func:`footplan.contact.vertical_load._single_blends` (``KIND_SINGLE``: explicit in x on a
single-support panel) or of :func:`footplan.contact.vertical_load._dual_blends`
(``KIND_DUAL``: in time, on a dual blend piece's collocation solution, interpolated
barycentrically): per row the least sample of ±load, two parabolic steps through it and its
neighbours (each taken only where it lowers ±load, inside their bracket), then the row with
the least refined value (the first of equals) and there (load, ẋ², F). Only the order of the
sums of the interpolation differs from numpy (results equal to rounding).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from footplan.kernels import LOAD_DUAL, LOAD_SINGLE

FloatArray = NDArray[np.float64]

# params rows: LOAD_SINGLE (c, x_f, H_f, g_dyn, x_r, u_r, x0, slope, intercept, c_s, z_f, g),
# LOAD_DUAL (t_0, span, x0, slope, intercept, c, x_t, x_l, z_t, z_l, T, g)
KIND_SINGLE = LOAD_SINGLE
KIND_DUAL = LOAD_DUAL


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _single_load(p: FloatArray, x: float) -> tuple[float, float, float]:
    """(load, ẋ², F) at x on a single-support blend panel (``vertical_load._single_blends``)."""
    c, x_f, h_f, g_dyn, x_r, u_r = p[0], p[1], p[2], p[3], p[4], p[5]
    x0, slope, intercept, c_s, z_f, g = p[6], p[7], p[8], p[9], p[10], p[11]
    d_r = x_r - x_f
    h_r = h_f - 0.5 * c * d_r * d_r
    dd = (x - x_r) * (x + x_r - 2.0 * x_f)
    height = h_r - 0.5 * c * dd
    ratio = h_r / height
    u = ratio * ratio * u_r + 0.5 * g_dyn * dd * (h_r + height) / (height * height)
    lever = intercept + slope * x + 0.5 * c_s * (x - x0) ** 2 - z_f
    return (g + c_s * u) / height * lever / g, u, lever / height


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _dual_state(
    p: FloatArray, xv: FloatArray, t: float, nodes: FloatArray, weights: FloatArray
) -> tuple[float, float]:
    """(x, ẋ) at time t on a dual blend piece's grid (barycentric; the node value at a node)."""
    u = (t - p[0]) / p[1]
    m = nodes.size
    for k in range(m):
        if u == nodes[k]:
            return xv[0, k], xv[1, k]
    total = 0.0
    x = 0.0
    v = 0.0
    for k in range(m):
        w = weights[k] / (u - nodes[k])
        total += w
        x += w * xv[0, k]
        v += w * xv[1, k]
    return x / total, v / total


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _dual_load(p: FloatArray, t: float, x: float, v: float) -> tuple[float, float, float]:
    """(load, ẋ², F) at time t, state (x, ẋ), on a dual blend piece
    (``vertical_load._dual_blends``)."""
    x0, slope, intercept, c = p[2], p[3], p[4], p[5]
    x_t, x_l, z_t, z_l, duration, g = p[6], p[7], p[8], p[9], p[10], p[11]
    r = min(max(t / duration, 0.0), 1.0)
    s = r * r * (3.0 - 2.0 * r)
    x_q = x_t + s * (x_l - x_t)
    z_q = z_t + s * (z_l - z_t)
    h = intercept + slope * x + 0.5 * c * (x - x0) ** 2
    height = h - z_q - (slope + c * (x - x0)) * (x - x_q)
    u = v * v
    return (g + c * u) / height * (h - z_q) / g, u, (h - z_q) / height


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _load(
    kind: int,
    p: FloatArray,
    xv: FloatArray,
    at: float,
    nodes: FloatArray,
    weights: FloatArray,
) -> tuple[float, float, float]:
    if kind == KIND_SINGLE:
        return _single_load(p, at)
    x, v = _dual_state(p, xv, at, nodes, weights)
    return _dual_load(p, at, x, v)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def load_extremes(
    kind: int,
    params: FloatArray,
    xv: FloatArray,
    points: FloatArray,
    nodes: FloatArray,
    weights: FloatArray,
    out: FloatArray,
) -> bool:
    """The least (``out[0]``) and largest (``out[1]``) load of the family ``kind`` — rows of
    ``params`` (n, 12, the columns above), samples at ``points`` (n, k, increasing) — as
    (row, point, load, ẋ², F); on a dual blend ``xv`` (n, 2, M+1) the solution (x, ẋ) at the
    grid's ``nodes`` (barycentric ``weights``) and a sample at a node time its node value.
    False if a load is not finite (numpy then reports it)."""
    n, k = points.shape
    values = np.empty(k)
    best_at = np.empty((2, n))
    best = np.empty((2, n))
    for row in range(n):
        p = params[row]
        # the family chosen once per row, not per sample (a branch in the sample loop kept
        # LLVM from optimising it: 5x as slow on a plan's 36 single-support panels)
        if kind == KIND_SINGLE:
            for q in range(k):
                values[q] = _single_load(p, points[row, q])[0]
        else:
            for q in range(k):
                at = points[row, q]
                if at == p[0] + p[1] * nodes[q]:
                    values[q] = _dual_load(p, at, xv[row, 0, q], xv[row, 1, q])[0]
                else:
                    values[q] = _load(kind, p, xv[row], at, nodes, weights)[0]
        for q in range(k):
            if not np.isfinite(values[q]):
                return False
        for side in range(2):
            sign = 1.0 if side == 0 else -1.0
            i = 0
            for q in range(1, k):
                if sign * values[q] < sign * values[i]:
                    i = q
            b, fb = points[row, i], sign * values[i]
            if 0 < i < k - 1:
                a, c = points[row, i - 1], points[row, i + 1]
                fa, fc = sign * values[i - 1], sign * values[i + 1]
                for _ in range(2):
                    den = (b - a) * (fb - fc) - (b - c) * (fb - fa)
                    safe = 1.0 if den == 0.0 else den
                    x = b - 0.5 * ((b - a) ** 2 * (fb - fc) - (b - c) ** 2 * (fb - fa)) / safe
                    if not (den != 0.0 and a < x and x < c):
                        continue  # no step (numpy evaluates f at b again: not better)
                    fx = sign * _load(kind, p, xv[row], x, nodes, weights)[0]
                    if not np.isfinite(fx):
                        return False
                    if fx < fb:
                        if x < b:
                            c, fc = b, fb
                        else:
                            a, fa = b, fb
                        b, fb = x, fx
            best_at[side, row] = b
            best[side, row] = fb
    for side in range(2):
        j = 0
        for row in range(1, n):
            if best[side, row] < best[side, j]:
                j = row
        at = best_at[side, j]
        load, u, factor = _load(kind, params[j], xv[j], at, nodes, weights)
        out[side, 0] = j
        out[side, 1] = at
        out[side, 2] = load
        out[side, 3] = u
        out[side, 4] = factor
    return True
