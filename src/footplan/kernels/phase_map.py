"""The dual-support phase map as one compiled loop (numba; see :mod:`footplan.kernels`).

The same computation as :func:`footplan.phase_map.phase_map` — the same formulas, iterations
and tolerances, transition by transition instead of batched — in plain loops that numba
compiles to machine code. Batched numpy spends most of its time in the overhead of about a
hundred small array calls per round; the compiled loop does the arithmetic alone (the two agree
to rounding, ≤ 1e-13: ``tests/test_kernels.py``).

For transition j, from (x₀, ẋ₀) with coefficients c = (x₀, ẋ₀, x_k, x_{k+1}) on its first
segment: while x(T) = c · (h₁, h₂, p₁, p₂)(T) lies past the segment's end x_b, find the crossing
t_c (Newton on the Chebyshev interpolant of x from the chord of the bracketing node interval,
last step ≤ 1e-7 T), apply the saltation S = [[1, 0], [(λ⁺ − λ⁻)(x_b − x_q)/ẋ, 1]] to the
Jacobian, and match (x, ẋ) onto the next segment's solutions. The bases come from a *bank*:
rows of (h₁, h₂, p₁, p₂, ḣ₁, ḣ₂, ṗ₁, ṗ₂) at the nodes, looked up per (transition, segment);
a transition that needs a segment not in the bank stops with that segment's index as its
status, and the caller solves it and runs that transition again.

"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

DONE = -1  # status of a transition whose phase map is complete


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _interpolate(nodes: FloatArray, weights: FloatArray, u: float, out_w: FloatArray) -> None:
    """Barycentric weights L(u) into ``out_w`` (f(u) = L(u) · f(nodes))."""
    m = nodes.size
    for i in range(m):
        if u == nodes[i]:
            for k in range(m):
                out_w[k] = 0.0
            out_w[i] = 1.0
            return
    total = 0.0
    for i in range(m):
        out_w[i] = weights[i] / (u - nodes[i])
        total += out_w[i]
    for i in range(m):
        out_w[i] /= total


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _row_at(stacked: FloatArray, row: int, w: FloatArray, out: FloatArray) -> None:
    """The 8 solution values and rates of bank ``row`` at the point whose weights are w."""
    m = w.size
    for r in range(8):
        acc = 0.0
        for k in range(m):
            acc += stacked[row, r, k] * w[k]
        out[r] = acc


@numba.njit(cache=True, nogil=True, error_model="numpy")
def phase_map(
    stacked: FloatArray,
    lam_nodes: FloatArray,
    x_b: FloatArray,
    height: FloatArray,
    rows: IntArray,
    breakpoints_x: FloatArray,
    nodes: FloatArray,
    weights: FloatArray,
    x0: FloatArray,
    v0: FloatArray,
    feet: FloatArray,
    duration: FloatArray,
    todo: IntArray,
    record: bool,
    tolerance: float,
    iterations: int,
    x_end: FloatArray,
    v_end: FloatArray,
    jac_end: FloatArray,
    status: IntArray,
    n_pieces: IntArray,
    piece_time: FloatArray,
    piece_seg: IntArray,
    piece_coef: FloatArray,
    piece_bound: FloatArray,
    node_states: FloatArray,
) -> None:
    """Phase maps of the transitions listed in ``todo``; see the module docstring.

    stacked (B, 8, M+1), lam_nodes (B, M+1), x_b (B,), height (B, 3) = (h_k, h_{k+1}, g) are the
    bank; rows (n, S) its row of each (transition, segment), −1 when missing. Outputs are
    written in place: x_end, v_end (n,), jac_end (n, 4), status (n,) and, if ``record``, the
    pieces (count, (t_from, t_to), segment, coefficients, boundary at t_from) and the (x, ẋ, λ)
    at the nodes.
    """
    m = nodes.size
    last = breakpoints_x.size - 2
    w = np.empty(m)
    old = np.empty(8)
    new = np.empty(8)
    node_x = np.empty(m)
    node_v = np.empty(m)
    for j in todo:
        big_t = duration[j]
        xk, xk1 = feet[j, 0], feet[j, 1]
        seg = np.searchsorted(breakpoints_x, x0[j], side="right") - 1
        seg = min(max(seg, 0), last)
        c1, c2 = x0[j], v0[j]
        j00, j01, j10, j11 = 1.0, 0.0, 0.0, 1.0
        t_from = 0.0
        count = 0
        status[j] = DONE
        if record:
            for r in range(3):
                for k in range(m):
                    node_states[j, r, k] = np.nan
        while True:
            row = rows[j, seg]
            if row < 0:
                status[j] = seg
                break
            xe = (
                stacked[row, 0, m - 1] * c1
                + stacked[row, 1, m - 1] * c2
                + stacked[row, 2, m - 1] * xk
                + stacked[row, 3, m - 1] * xk1
            )
            for k in range(m):
                node_x[k] = (
                    stacked[row, 0, k] * c1
                    + stacked[row, 1, k] * c2
                    + stacked[row, 2, k] * xk
                    + stacked[row, 3, k] * xk1
                )
                node_v[k] = (
                    stacked[row, 4, k] * c1
                    + stacked[row, 5, k] * c2
                    + stacked[row, 6, k] * xk
                    + stacked[row, 7, k] * xk1
                )
            finished = xe <= x_b[row] or seg == last
            t_to = big_t
            nxt = -1
            if not finished:
                nxt = rows[j, seg + 1]
                if nxt < 0:
                    status[j] = seg + 1
                    break
                # the first node past the crossing, the chord's root, then Newton on the
                # interpolant of x (its derivative is the interpolant of ẋ)
                jj = 1
                for k in range(1, m):
                    if node_x[k] >= x_b[row] and nodes[k] * big_t > t_from:
                        jj = k
                        break
                ta, tb = nodes[jj - 1] * big_t, nodes[jj] * big_t
                xa, xb = node_x[jj - 1], node_x[jj]
                lo = max(ta, t_from)
                t = min(max(ta + (x_b[row] - xa) / (xb - xa) * (tb - ta), lo), tb)
                for _ in range(iterations):
                    _interpolate(nodes, weights, t / big_t, w)
                    x_t = 0.0
                    v_t = 0.0
                    for k in range(m):
                        x_t += node_x[k] * w[k]
                        v_t += node_v[k] * w[k]
                    dt = (x_b[row] - x_t) / v_t if v_t > 0.0 else 0.0
                    t = min(max(t + dt, lo), tb)
                    if abs(dt) <= tolerance * big_t:
                        break
                t_to = t
            if record:
                for k in range(m):
                    tk = nodes[k] * big_t
                    if tk >= t_from and (finished or tk < t_to):
                        node_states[j, 0, k] = node_x[k]
                        node_states[j, 1, k] = node_v[k]
                        node_states[j, 2, k] = lam_nodes[row, k]
                piece_time[j, count, 0] = t_from
                piece_time[j, count, 1] = t_to
                piece_seg[j, count] = seg
                piece_coef[j, count, 0] = c1
                piece_coef[j, count, 1] = c2
                piece_coef[j, count, 2] = xk
                piece_coef[j, count, 3] = xk1
            count += 1
            if finished:
                x_end[j] = xe
                v_end[j] = node_v[m - 1]
                e0, e1 = stacked[row, 0, m - 1], stacked[row, 1, m - 1]
                e4, e5 = stacked[row, 4, m - 1], stacked[row, 5, m - 1]
                jac_end[j, 0] = e0 * j00 + e1 * j10
                jac_end[j, 1] = e0 * j01 + e1 * j11
                jac_end[j, 2] = e4 * j00 + e5 * j10
                jac_end[j, 3] = e4 * j01 + e5 * j11
                break
            # values and rates of both segments' solutions at the crossing
            _interpolate(nodes, weights, t_to / big_t, w)
            _row_at(stacked, row, w, old)
            _row_at(stacked, nxt, w, new)
            v_c = old[4] * c1 + old[5] * c2 + old[6] * xk + old[7] * xk1
            # saltation: λ jumps across the breakpoint, at the load ratio s of the crossing
            u = min(max(t_to / big_t, 0.0), 1.0)
            s = u * u * (3.0 - 2.0 * u)
            lam_old = height[row, 2] / (height[row, 0] + s * (height[row, 1] - height[row, 0]))
            lam_new = height[nxt, 2] / (height[nxt, 0] + s * (height[nxt, 1] - height[nxt, 0]))
            pivot = xk + s * (xk1 - xk)
            salt = (lam_new - lam_old) * (x_b[row] - pivot) / v_c
            # J ← M_new⁻¹ · S · H_old · J  (2 × 2, row-major)
            a00 = old[0] * j00 + old[1] * j10
            a01 = old[0] * j01 + old[1] * j11
            a10 = old[4] * j00 + old[5] * j10
            a11 = old[4] * j01 + old[5] * j11
            a10 += salt * a00
            a11 += salt * a01
            det = new[0] * new[5] - new[1] * new[4]
            j00 = (new[5] * a00 - new[1] * a10) / det
            j01 = (new[5] * a01 - new[1] * a11) / det
            j10 = (-new[4] * a00 + new[0] * a10) / det
            j11 = (-new[4] * a01 + new[0] * a11) / det
            if record:
                for r in range(8):
                    piece_bound[j, count, r] = old[r]
                    piece_bound[j, count, 8 + r] = new[r]
            # match (x_b, ẋ) onto the next segment's solutions
            rhs_p = x_b[row] - new[2] * xk - new[3] * xk1
            rhs_v = v_c - new[6] * xk - new[7] * xk1
            c1 = (rhs_p * new[5] - new[1] * rhs_v) / det
            c2 = (new[0] * rhs_v - new[4] * rhs_p) / det
            t_from = t_to
            seg += 1
        n_pieces[j] = count
