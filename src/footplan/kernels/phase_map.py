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
status, and the caller solves it and runs that transition again (the same when the record
arrays have no room for its pieces: status ``PIECES_FULL``).

On a blend of the surface the phase is solved by collocation (:mod:`footplan.kernels.
blend_collocation`, as :mod:`footplan.dynamics.blend_pivot` does), from the state where it
entered the blend: the loop then carries the state and ∂state/∂(x₀, ẋ₀) instead of
coefficients, finds where the CoM leaves the blend on the solution's interpolant, applies the
saltation and goes on. When recording, each blend piece's solution (x, ẋ, sensitivity, λ at its
own nodes, and its interval) is written out for the caller to wrap, with its lateral solutions
(:func:`~footplan.kernels.blend_collocation.lateral_solutions`), their values where the CoM
leaves the blend (the next piece's boundary) and at the phase's nodes it holds.

"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from footplan.kernels import PIECES_FULL
from footplan.kernels.blend_collocation import OK, blend_crossing, collocate, lateral_solutions
from footplan.kernels.blend_collocation import interpolate as interpolate_into

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

DONE = -1  # status of a transition whose phase map is complete
FAILED = -2  # a blend's pendulum height is not positive: the numpy code reports it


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
    geometry: FloatArray,
    feet_z: FloatArray,
    gravity: FloatArray,
    diff: FloatArray,
    diff2: FloatArray,
    picard: FloatArray,
    blend_settings: FloatArray,
    blend_xv: FloatArray,
    blend_sens: FloatArray,
    blend_lam: FloatArray,
    blend_lateral: FloatArray,
    node_bases: FloatArray,
) -> None:
    """Phase maps of the transitions listed in ``todo``; see the module docstring.

    stacked (B, 8, M+1), lam_nodes (B, M+1), x_b (B,), height (B, 3) = (h_k, h_{k+1}, g) are the
    bank; rows (n, S) its row of each (transition, segment), −1 when missing. ``geometry``
    (S, 5) holds every surface piece's (x_start, x_end, slope, intercept, curvature), blends
    having c ≠ 0; ``feet_z`` (n, 2), ``gravity`` (n,); ``diff``, ``diff2`` the grid's d/du and
    d²/du², ``picard`` the fixed-point operator of a blend's collocation; ``blend_settings`` =
    (Newton iterations, step tolerance, stall threshold, lookahead, settled step, predicted
    errors of a collocation and of a crossing, fixed-point updates and contraction). Outputs
    are written in place: x_end, v_end (n,), jac_end (n, 4), status (n,) and, if ``record``,
    the pieces (count, (t_from, t_to), segment, coefficients — the entry state on a blend —,
    boundary at t_from, and a blend's solution with its lateral solutions ``blend_lateral``
    (n, P, 8, M+1)) and the (x, ẋ, λ) at the nodes, with the lateral solutions' values and
    rates there (``node_bases`` (n, 8, M+1), from the piece holding each node).
    """
    m = nodes.size
    last = breakpoints_x.size - 2
    room = piece_time.shape[1]
    w = np.empty(m)
    old = np.empty(8)
    new = np.empty(8)
    node_x = np.empty(m)
    node_v = np.empty(m)
    xv = np.empty((2, m))
    sens = np.empty((4, m))
    lam_b = np.empty(m)
    work = np.empty((m, m))
    piv = np.empty(m, dtype=np.int64)
    foot4 = np.empty(4)
    for j in todo:
        big_t = duration[j]
        xk, xk1 = feet[j, 0], feet[j, 1]
        foot4[0], foot4[1], foot4[2], foot4[3] = xk, xk1, feet_z[j, 0], feet_z[j, 1]
        g = gravity[j]
        seg = np.searchsorted(breakpoints_x, x0[j], side="right") - 1
        seg = min(max(seg, 0), last)
        # on a line: x = c · bases with c = (c1, c2, x_k, x_{k+1}) and J = ∂(c1, c2)/∂(x₀, ẋ₀);
        # on a blend: (c1, c2) is the entry state and J = ∂state/∂(x₀, ẋ₀)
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
            if record and count + 1 >= room:  # no room for this piece and the next boundary
                status[j] = PIECES_FULL
                break
            blend = geometry[seg, 4] != 0.0
            xb_seg = geometry[seg, 1]
            if blend:
                # the motion over the blend from (c1, c2) at t_from, the interval lengthened
                # until the CoM leaves the blend or the phase ends
                guess = t_from + blend_settings[3] * max(xb_seg - c1, 0.0) / max(c2, 1e-9)
                t_e = min(max(guess, t_from + 1e-6 * big_t), big_t)
                code = OK
                for _ in range(40):
                    code = collocate(
                        geometry[seg],
                        foot4,
                        g,
                        big_t,
                        t_from,
                        t_e,
                        c1,
                        c2,
                        nodes,
                        diff,
                        diff2,
                        picard,
                        blend_settings,
                        xv,
                        sens,
                        lam_b,
                        work,
                        piv,
                    )
                    if code != OK or xv[0, m - 1] >= xb_seg or t_e >= big_t:
                        break
                    t_e = min(t_from + 1.5 * (t_e - t_from), big_t)
                if code != OK:
                    status[j] = FAILED
                    x_end[j] = np.nan
                    break
                finished = xv[0, m - 1] < xb_seg or seg == last
                span = t_e - t_from
                t_to = big_t
                if not finished:
                    t_to = blend_crossing(
                        xv, t_from, t_e, xb_seg, big_t, nodes, weights, 12, w, blend_settings[6]
                    )
                interpolate_into(nodes, weights, (t_to - t_from) / span, w)
                x_c, v_c, lam_old = 0.0, 0.0, 0.0
                s00, s01, s10, s11 = 0.0, 0.0, 0.0, 0.0
                for k in range(m):
                    x_c += w[k] * xv[0, k]
                    v_c += w[k] * xv[1, k]
                    lam_old += w[k] * lam_b[k]
                    s00 += w[k] * sens[0, k]
                    s01 += w[k] * sens[1, k]
                    s10 += w[k] * sens[2, k]
                    s11 += w[k] * sens[3, k]
                # ∂state(t_to)/∂(x₀, ẋ₀) = sens(t_to) · J
                a00 = s00 * j00 + s01 * j10
                a01 = s00 * j01 + s01 * j11
                a10 = s10 * j00 + s11 * j10
                a11 = s10 * j01 + s11 * j11
                if record:
                    lat = blend_lateral[j, count]
                    lateral_solutions(lam_b, t_from, span, big_t, diff, diff2, nodes, lat)
                    for k in range(m):
                        tk = nodes[k] * big_t
                        if tk >= t_from and (finished or tk < t_to):
                            interpolate_into(nodes, weights, (tk - t_from) / span, w)
                            xs, vs, ls = 0.0, 0.0, 0.0
                            for q in range(m):
                                xs += w[q] * xv[0, q]
                                vs += w[q] * xv[1, q]
                                ls += w[q] * lam_b[q]
                            node_states[j, 0, k] = xs
                            node_states[j, 1, k] = vs
                            node_states[j, 2, k] = ls
                            for r in range(8):
                                acc = 0.0
                                for q in range(m):
                                    acc += w[q] * lat[r, q]
                                node_bases[j, r, k] = acc
                    if not finished:  # the lateral solutions where the CoM leaves the blend
                        interpolate_into(nodes, weights, (t_to - t_from) / span, w)
                        for r in range(8):
                            acc = 0.0
                            for q in range(m):
                                acc += w[q] * lat[r, q]
                            piece_bound[j, count + 1, r] = acc
                    piece_time[j, count, 0] = t_from
                    piece_time[j, count, 1] = t_to
                    piece_seg[j, count] = seg
                    piece_coef[j, count, 0] = c1
                    piece_coef[j, count, 1] = c2
                    piece_coef[j, count, 2] = xk
                    piece_coef[j, count, 3] = xk1
                    for k in range(m):
                        blend_xv[j, count, 0, k] = xv[0, k]
                        blend_xv[j, count, 1, k] = xv[1, k]
                        blend_lam[j, count, k] = lam_b[k]
                        for r in range(4):
                            blend_sens[j, count, r, k] = sens[r, k]
                    blend_xv[j, count, 2, 0] = t_from
                    blend_xv[j, count, 2, 1] = t_e
                count += 1
                if finished:
                    x_end[j] = xv[0, m - 1]
                    v_end[j] = xv[1, m - 1]
                    jac_end[j, 0], jac_end[j, 1] = a00, a01
                    jac_end[j, 2], jac_end[j, 3] = a10, a11
                    break
                x_c = xb_seg
            else:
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
                if not finished:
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
                        interpolate_into(nodes, weights, t / big_t, w)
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
                            for r in range(8):
                                node_bases[j, r, k] = stacked[row, r, k]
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
                # values and rates of the segment's solutions at the crossing
                interpolate_into(nodes, weights, t_to / big_t, w)
                _row_at(stacked, row, w, old)
                v_c = old[4] * c1 + old[5] * c2 + old[6] * xk + old[7] * xk1
                x_c = x_b[row]
                u = min(max(t_to / big_t, 0.0), 1.0)
                s = u * u * (3.0 - 2.0 * u)
                lam_old = height[row, 2] / (height[row, 0] + s * (height[row, 1] - height[row, 0]))
                # ∂state(t_to)/∂(x₀, ẋ₀) = H_old(t_to) · J
                a00 = old[0] * j00 + old[1] * j10
                a01 = old[0] * j01 + old[1] * j11
                a10 = old[4] * j00 + old[5] * j10
                a11 = old[4] * j01 + old[5] * j11
                if record:
                    for r in range(8):
                        piece_bound[j, count, r] = old[r]
            # saltation onto the next piece: λ jumps there, at the load ratio s of the crossing
            nxt_seg = seg + 1
            u = min(max(t_to / big_t, 0.0), 1.0)
            s = u * u * (3.0 - 2.0 * u)
            pivot = xk + s * (xk1 - xk)
            z_q = feet_z[j, 0] + s * (feet_z[j, 1] - feet_z[j, 0])
            nxt_blend = geometry[nxt_seg, 4] != 0.0
            nxt = -1
            if nxt_blend:
                gx0, gslope, gint, gc = (
                    geometry[nxt_seg, 0],
                    geometry[nxt_seg, 2],
                    geometry[nxt_seg, 3],
                    geometry[nxt_seg, 4],
                )
                d = gx0 - pivot
                h_q = gint + gslope * pivot + 0.5 * gc * (pivot - gx0) ** 2 - z_q
                lam_new = (g + gc * v_c * v_c) / (h_q - 0.5 * gc * d * d)
            else:
                nxt = rows[j, nxt_seg]
                if nxt < 0:
                    status[j] = nxt_seg
                    break
                lam_new = height[nxt, 2] / (height[nxt, 0] + s * (height[nxt, 1] - height[nxt, 0]))
            salt = (lam_new - lam_old) * (x_c - pivot) / v_c
            a10 += salt * a00
            a11 += salt * a01
            if nxt_blend:
                j00, j01, j10, j11 = a00, a01, a10, a11
                c1, c2 = x_c, v_c
                if record:  # the blend's "solutions" at its entry: the unit state
                    for r in range(8):
                        piece_bound[j, count, 8 + r] = 0.0
                    piece_bound[j, count, 8] = 1.0
                    piece_bound[j, count, 13] = 1.0
            else:
                interpolate_into(nodes, weights, t_to / big_t, w)
                _row_at(stacked, nxt, w, new)
                # J ← M_new⁻¹ · S · ∂state/∂(x₀, ẋ₀)  (2 × 2, row-major)
                det = new[0] * new[5] - new[1] * new[4]
                j00 = (new[5] * a00 - new[1] * a10) / det
                j01 = (new[5] * a01 - new[1] * a11) / det
                j10 = (-new[4] * a00 + new[0] * a10) / det
                j11 = (-new[4] * a01 + new[0] * a11) / det
                if record:
                    for r in range(8):
                        piece_bound[j, count, 8 + r] = new[r]
                # match (x_b, ẋ) onto the next segment's solutions
                rhs_p = x_c - new[2] * xk - new[3] * xk1
                rhs_v = v_c - new[6] * xk - new[7] * xk1
                c1 = (rhs_p * new[5] - new[1] * rhs_v) / det
                c2 = (new[0] * rhs_v - new[4] * rhs_p) / det
            t_from = t_to
            seg = nxt_seg
        n_pieces[j] = count
