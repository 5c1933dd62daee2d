"""Dual support over a blend, compiled (numba; see :mod:`footplan.kernels`).

The same computation as :func:`footplan.dynamics.blend_pivot.solve_blends` for one phase —
Chebyshev collocation of ẍ = (g + cẋ²)(x − x_q)/H in the local coordinate ξ = x − x_r, the
fixed-point iteration ξ ← P r(ξ, ξ̇) (:func:`_fixed_point`) or Newton's method on the
collocation system (stopping on the same rules), the interval lengthened ×1.5 until the CoM
leaves the blend or the phase ends, and the sensitivity ∂(x, ẋ)/∂(x, ẋ)(entry) from the
Newton matrix — with the dense solves written out (LU with partial pivoting) instead of
LAPACK's. The iteration starts from a Runge–Kutta integration of the ODE over the nodes
(:func:`_rk4_guess`, ~1e-10 m off the collocation solution) instead of the quadratic
ξ = vτ + aτ²/2 (~1e-3 m off), and so converges in ~3 updates instead of ~7; one LU of the
Newton matrix at its solution then gives one Newton step (a correction at rounding: ẋ = D ξ
at the nodes stays as close to numpy's as with Newton's method) and the sensitivity. Where it
does not converge, Newton's method from the same guess (two steps). The solutions are the
same collocation solution, and the two agree to rounding (``tests/test_kernels.py``). The
lateral solutions on a blend (:func:`lateral_solutions`) use LAPACK's solve, as numpy does.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

OK = 0
NOT_POSITIVE = 1  # the pendulum height is not positive at a node: numpy reports it


@numba.njit(cache=True, nogil=True, error_model="numpy")
def lu_factor(a: FloatArray, piv: IntArray) -> None:
    """In-place LU factorisation with partial pivoting (a = P L U), pivots in ``piv``."""
    n = a.shape[0]
    for k in range(n):
        p = k
        big = abs(a[k, k])
        for i in range(k + 1, n):
            if abs(a[i, k]) > big:
                big = abs(a[i, k])
                p = i
        piv[k] = p
        if p != k:
            for j in range(n):
                tmp = a[k, j]
                a[k, j] = a[p, j]
                a[p, j] = tmp
        inv = 1.0 / a[k, k]
        for i in range(k + 1, n):
            a[i, k] *= inv
            f = a[i, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= f * a[k, j]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def lu_solve(lu: FloatArray, piv: IntArray, b: FloatArray) -> None:
    """Solve (P L U) x = b in place for the factors of :func:`lu_factor`."""
    n = lu.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(n):
        acc = b[i]
        for j in range(i):
            acc -= lu[i, j] * b[j]
        b[i] = acc
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= lu[i, j] * b[j]
        b[i] = acc / lu[i, i]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _pull(
    geometry: FloatArray,
    feet: FloatArray,
    gravity: float,
    duration: float,
    x_start: float,
    t: float,
    xi: float,
    v: float,
) -> float:
    """ξ̈ = (g + cξ̇²)(ξ + d_r)/H at time t (the collocated ODE, in the local coordinate
    ξ = x − x_start); NaN where the pendulum height H is not positive."""
    x0, slope, intercept, c = geometry[0], geometry[2], geometry[3], geometry[4]
    r = min(max(t / duration, 0.0), 1.0)
    s = r * r * (3.0 - 2.0 * r)
    d_r = x_start - (feet[0] + s * (feet[1] - feet[0]))
    z_q = feet[2] + s * (feet[3] - feet[2])
    h_r = intercept + slope * x_start + 0.5 * c * (x_start - x0) ** 2 - z_q
    h_r -= (slope + c * (x_start - x0)) * d_r
    h = h_r - 0.5 * c * xi * (xi + 2.0 * d_r)
    if not h > 0.0:
        return math.nan
    return float((gravity + c * v * v) * (xi + d_r) / h)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _rk4_guess(
    geometry: FloatArray,
    feet: FloatArray,
    gravity: float,
    duration: float,
    t_start: float,
    span: float,
    x_start: float,
    v_start: float,
    nodes: FloatArray,
    out: FloatArray,
    out_rate: FloatArray,
) -> bool:
    """The first iterate for :func:`collocate`: ξ (into ``out``) and ξ̇ (``out_rate``) at the
    nodes by one classical Runge–Kutta step per node interval (error ~1e-10 m on a blend's
    span: the fixed-point iteration converges in ~3 updates, Newton in two steps instead of
    three from the quadratic ξ = v τ + a τ²/2); False (and the quadratic is used) if the
    height is not positive on the way."""
    xi, v = 0.0, v_start
    out[0] = 0.0
    out_rate[0] = v_start
    g, big_t, x_s = gravity, duration, x_start
    for k in range(nodes.size - 1):
        t = t_start + span * nodes[k]
        h = span * (nodes[k + 1] - nodes[k])
        half = t + 0.5 * h
        a1 = _pull(geometry, feet, g, big_t, x_s, t, xi, v)
        a2 = _pull(geometry, feet, g, big_t, x_s, half, xi + 0.5 * h * v, v + 0.5 * h * a1)
        xi3 = xi + 0.5 * h * v + 0.25 * h * h * a1
        a3 = _pull(geometry, feet, g, big_t, x_s, half, xi3, v + 0.5 * h * a2)
        xi4 = xi + h * v + 0.5 * h * h * a2
        a4 = _pull(geometry, feet, g, big_t, x_s, t + h, xi4, v + h * a3)
        xi += h * v + h * h * (a1 + a2 + a3) / 6.0
        v += h * (a1 + 2.0 * a2 + 2.0 * a3 + a4) / 6.0
        if not (math.isfinite(xi) and math.isfinite(v)):
            return False
        out[k + 1] = xi
        out_rate[k + 1] = v
    return True


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _fixed_point(
    ops: FloatArray,
    d_r: FloatArray,
    h_r: FloatArray,
    c: float,
    gravity: float,
    span: float,
    v_start: float,
    settings: FloatArray,
    xi: FloatArray,
    w: FloatArray,
) -> bool:
    """The fixed-point iteration of :func:`footplan.dynamics.blend_pivot._picard` for one
    phase, in place from (ξ, w = dξ/du) at the nodes: ξ ← P r, w ← D P r (``ops`` = [P; D P]ᵀ
    with row 0 zeroed), r = span² (g + c w²/span²)(ξ + d_r)/H at the interior nodes and
    span·v_s in row M; its rules (settings[1] the tolerance relative to 1 + |ξ|, settings[7]
    the updates allowed, settings[8] the contraction below which an update must stay), checked
    from the first update. False if it does not converge or a height is not positive."""
    n1 = xi.size
    tolerance = settings[1] * (1.0 + np.max(np.abs(xi)))
    iterations, contraction = int(settings[7]), settings[8]
    g2 = span * span * gravity
    half_c = 0.5 * c
    r = np.empty(n1)
    both = np.empty(2 * n1)
    last = np.inf
    for _ in range(iterations):
        for i in range(1, n1 - 1):
            d = xi[i] + d_r[i]
            h = h_r[i] + half_c * (d_r[i] * d_r[i] - d * d)
            if not h > 0.0:
                return False
            r[i] = (g2 + c * w[i] * w[i]) * d / h
        r[n1 - 1] = span * v_start
        both[:] = 0.0
        for i in range(1, n1):  # (r times ops, row by row: contiguous)
            ri = r[i]
            for j in range(2 * n1):
                both[j] += ri * ops[i, j]
        size = 0.0
        for j in range(n1):
            size = max(size, abs(both[j] - xi[j]))
            xi[j] = both[j]
            w[j] = both[n1 + j]
        if not math.isfinite(size):
            return False
        q = size / last
        if size <= tolerance or (last < np.inf and q * size <= (1.0 - q) * tolerance):
            return True
        if last < np.inf and not q < contraction:
            return False
        last = size
    return False


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _newton_system(
    xi: FloatArray,
    d_r: FloatArray,
    h_r: FloatArray,
    c: float,
    gravity: float,
    v_start: float,
    diff: FloatArray,
    diff2: FloatArray,
    inv1: float,
    v: FloatArray,
    res: FloatArray,
    work: FloatArray,
) -> bool:
    """The collocation system's residual ``res`` and Newton matrix ``work`` at ξ (rates into
    ``v``); False where the pendulum height is not positive."""
    n1 = xi.size
    inv2 = inv1 * inv1
    for i in range(n1):
        acc = 0.0
        for j in range(n1):
            acc += diff[i, j] * xi[j]
        v[i] = acc * inv1
    for i in range(n1):
        d = xi[i] + d_r[i]
        h = h_r[i] - 0.5 * c * xi[i] * (xi[i] + 2.0 * d_r[i])
        if not h > 0.0:
            return False
        pull = gravity + c * v[i] * v[i]
        acc = 0.0
        for j in range(n1):
            acc += diff2[i, j] * xi[j]
        res[i] = acc * inv2 - pull * d / h
        f_x = pull / h * (1.0 + c * d * d / h)
        f_v = 2.0 * c * v[i] * d / h
        for j in range(n1):
            work[i, j] = diff2[i, j] * inv2 - f_v * diff[i, j] * inv1
        if 0 < i < n1 - 1:
            work[i, i] -= f_x
    res[0] = xi[0]
    res[n1 - 1] = v[0] - v_start
    for j in range(n1):
        work[0, j] = 0.0
        work[n1 - 1, j] = diff[0, j] * inv1
    work[0, 0] = 1.0
    return True


@numba.njit(cache=True, nogil=True, error_model="numpy")
def collocate(
    geometry: FloatArray,
    feet: FloatArray,
    gravity: float,
    duration: float,
    t_start: float,
    t_end: float,
    x_start: float,
    v_start: float,
    nodes: FloatArray,
    diff: FloatArray,
    diff2: FloatArray,
    picard: FloatArray,
    settings: FloatArray,
    out_xv: FloatArray,
    out_sens: FloatArray,
    out_lam: FloatArray,
    work: FloatArray,
    piv: IntArray,
) -> int:
    """The motion over [t_start, t_end] from (x_start, v_start) on the blend ``geometry`` =
    (x_start, x_end, slope, intercept, curvature) of the surface piece; ``feet`` =
    (x_k, x_{k+1}, z_k, z_{k+1}); the grid's ``nodes`` on [0, 1] and ``diff``, ``diff2`` its
    d/du and d²/du²; ``picard`` = [P; D P]ᵀ of :func:`_fixed_point`; ``settings`` = (Newton
    iterations, step tolerance, stall threshold, lookahead (unused here), settled step,
    predicted error, (unused), fixed-point updates, contraction: the rules of
    :func:`footplan.dynamics.blend_pivot.solve_blends`). From the Runge–Kutta guess the
    fixed-point iteration (~3 updates), then one LU of the Newton matrix at its solution: one
    Newton step (a correction at rounding) and the sensitivity; Newton's method where the
    iteration does not converge.
    Writes x, ẋ (2, M+1), the sensitivity (4, M+1) rows ∂x/∂x_s, ∂x/∂v_s, ∂ẋ/∂x_s, ∂ẋ/∂v_s,
    and λ at the nodes; returns :data:`OK` or :data:`NOT_POSITIVE`."""
    n1 = nodes.size
    span = t_end - t_start
    x0, slope, intercept, c = geometry[0], geometry[2], geometry[3], geometry[4]
    iterations = int(settings[0])
    tolerance, stall, settled, predicted_error = settings[1], settings[2], settings[4], settings[5]
    d_r = np.empty(n1)
    h_r = np.empty(n1)
    tau = np.empty(n1)
    xi = np.empty(n1)
    v = np.empty(n1)
    res = np.empty(n1)
    for k in range(n1):
        t = t_start + span * nodes[k]
        r = min(max(t / duration, 0.0), 1.0)
        s = r * r * (3.0 - 2.0 * r)
        x_q = feet[0] + s * (feet[1] - feet[0])
        z_q = feet[2] + s * (feet[3] - feet[2])
        d_r[k] = x_start - x_q
        h_r[k] = intercept + slope * x_start + 0.5 * c * (x_start - x0) ** 2 - z_q
        h_r[k] -= (slope + c * (x_start - x0)) * d_r[k]
        tau[k] = t - t_start
    guessed = _rk4_guess(
        geometry, feet, gravity, duration, t_start, span, x_start, v_start, nodes, xi, v
    )
    inv1 = 1.0 / span
    fixed = False
    if guessed:  # the fixed-point iteration from the Runge–Kutta guess (kept for Newton)
        fixed_xi = xi.copy()
        w = v * span
        fixed = _fixed_point(picard, d_r, h_r, c, gravity, span, v_start, settings, fixed_xi, w)
        if fixed:
            xi[:] = fixed_xi
            if not _newton_system(
                xi, d_r, h_r, c, gravity, v_start, diff, diff2, inv1, v, res, work
            ):
                return NOT_POSITIVE
            lu_factor(work, piv)  # (the Newton matrix at the solution: the sensitivity's)
            lu_solve(work, piv, res)  # and one Newton step with it (a correction at rounding)
            for i in range(n1):
                xi[i] -= res[i]
    else:
        a_start = (gravity + c * v_start * v_start) * d_r[0] / h_r[0]
        for k in range(n1):
            xi[k] = v_start * tau[k] + 0.5 * a_start * tau[k] * tau[k]
    last_step = np.inf
    for _ in range(0 if fixed else iterations):
        if not _newton_system(xi, d_r, h_r, c, gravity, v_start, diff, diff2, inv1, v, res, work):
            return NOT_POSITIVE
        lu_factor(work, piv)
        lu_solve(work, piv, res)
        size = 0.0
        big = 0.0
        for i in range(n1):
            xi[i] -= res[i]
            size = max(size, abs(res[i]))
            big = max(big, abs(xi[i]))
        scale = 1.0 + big
        predicted = size**3 / last_step**2 if last_step < np.inf else np.inf
        if (
            size <= tolerance * scale
            or (size < stall and size > 0.25 * last_step)
            or (size <= settled * scale and predicted <= predicted_error * scale)
        ):
            break
        last_step = size
    for i in range(n1):
        acc = 0.0
        for j in range(n1):
            acc += diff[i, j] * xi[j]
        v[i] = acc * inv1
        h = h_r[i] - 0.5 * c * xi[i] * (xi[i] + 2.0 * d_r[i])
        out_lam[i] = (gravity + c * v[i] * v[i]) / h
        out_xv[0, i] = x_start + xi[i]
        out_xv[1, i] = v[i]
    for col in range(2):
        for i in range(n1):
            res[i] = 0.0
        res[0 if col == 0 else n1 - 1] = 1.0
        lu_solve(work, piv, res)
        for i in range(n1):
            out_sens[col, i] = res[i]
        for i in range(n1):
            acc = 0.0
            for j in range(n1):
                acc += diff[i, j] * res[j]
            out_sens[2 + col, i] = acc * inv1
    return OK


@numba.njit(cache=True, nogil=True, error_model="numpy")
def interpolate(nodes: FloatArray, weights: FloatArray, u: float, out_w: FloatArray) -> None:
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
def blend_crossing(
    xv: FloatArray,
    t_start: float,
    t_end: float,
    x_b: float,
    duration: float,
    nodes: FloatArray,
    weights: FloatArray,
    iterations: int,
    w: FloatArray,
    predicted_error: float,
) -> float:
    """The time where the blend solution ``xv`` on [t_start, t_end] reaches x_b (it does by
    its end): the chord of the bracketing node interval, then Newton on the interpolants, until
    a step is below 1e-14 T or leaves a predicted error below ``predicted_error`` · T."""
    m = nodes.size
    span = t_end - t_start
    jj = m - 1
    for k in range(m):
        if xv[0, k] >= x_b:
            jj = k
            break
    ja = max(jj - 1, 0)
    lo = t_start + span * nodes[ja]
    hi = t_start + span * nodes[jj]
    xa, xb = xv[0, ja], xv[0, jj]
    chord = (x_b - xa) / (xb - xa) if xb != xa else 1.0
    t = lo + chord * (hi - lo)
    last = np.inf
    for _ in range(iterations):
        interpolate(nodes, weights, (t - t_start) / span, w)
        xt = 0.0
        vt = 0.0
        for k in range(m):
            xt += w[k] * xv[0, k]
            vt += w[k] * xv[1, k]
        dt = (x_b - xt) / vt if vt > 0.0 else 0.0
        t = min(max(t + dt, lo), hi)
        step = abs(dt)
        # the rule of footplan.dynamics.dual_phase_map.blend_crossing_settled
        predicted = step**3 / last**2 if last < np.inf and step < 0.1 * last else np.inf
        if step <= 1e-14 * duration or predicted <= predicted_error * duration:
            break
        last = step
    return float(t)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def lateral_solutions(
    lam: FloatArray,
    t_start: float,
    span: float,
    duration: float,
    diff: FloatArray,
    diff2: FloatArray,
    nodes: FloatArray,
    out: FloatArray,
) -> None:
    """The lateral solutions h₁, h₂, p₁, p₂ of ÿ = λ(t)(y − (1 − s) y_k − s y_{k+1}) on a blend
    piece's grid [t_start, t_start + span] (λ at its nodes; s the load ratio there), and their
    rates, into ``out`` (8, M+1): what :func:`footplan.dynamics.blend_pivot.fill_lateral`
    computes with :func:`footplan.dynamics.chebyshev.solve_linear_ivp_batch` — the same
    collocation system (the ODE at the interior nodes in u = (t − t_start)/span, the initial
    conditions in rows 0 and M) and the same LAPACK solve (numba's ``np.linalg.solve``: the
    values agree bit for bit, which the lateral foot placement downstream is sensitive to)."""
    n1 = nodes.size
    t2 = span * span
    a = diff2.copy()
    for i in range(n1):
        a[i, i] -= t2 * lam[i]
    for j in range(n1):
        a[0, j] = 0.0
        a[n1 - 1, j] = diff[0, j]
    a[0, 0] = 1.0
    rhs = np.zeros((n1, 4))
    rhs[0, 0] = 1.0
    rhs[n1 - 1, 1] = span
    for i in range(1, n1 - 1):
        r = min(max((t_start + nodes[i] * span) / duration, 0.0), 1.0)
        s = r * r * (3.0 - 2.0 * r)
        rhs[i, 2] = t2 * (-lam[i] * (1.0 - s))
        rhs[i, 3] = t2 * (-lam[i] * s)
    values = np.ascontiguousarray(np.linalg.solve(a, rhs).T)  # (4, M+1)
    rates = np.dot(values, np.ascontiguousarray(diff.T))
    for col in range(4):
        for i in range(n1):
            out[col, i] = values[col, i]
            out[4 + col, i] = rates[col, i] / span
