"""Single-support kinematics on the panels of a blend's time profile, point by point (numba;
see :mod:`footplan.kernels`).

The same computation as :func:`footplan.dynamics.blend_profile.panel_kinematics` (x by
Newton's method on the panel's t(x) interpolant from the chord of the node interval holding t,
then ẋ, ẍ, λ and the lateral transfer Φ interpolated at x), each point on its own panel; one
difference: each point's Newton iteration stops once its own step is below
:func:`~footplan.dynamics.blend_profile.newton_floor` (numpy stops when all points' steps
are), so the two agree to rounding.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
_EPS = float(np.finfo(np.float64).eps)  # blend_profile.EPS


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _speed_terms(par: FloatArray, x: float) -> tuple[float, float, float]:
    """(A, B, H) at x of the dynamics ``par`` = (c, x_f, H_f, g, x_r, u_r): ẋ² = A u_r + B
    (``blend_profile.speed_terms`` and ``tangent_heights``)."""
    c, x_f, h_f, x_r = par[0], par[1], par[2], par[4]
    d_r = x_r - x_f
    h_r = h_f - 0.5 * c * d_r * d_r
    dd = (x - x_r) * (x + x_r - 2.0 * x_f)
    h = h_r - 0.5 * c * dd
    ratio = h_r / h
    return ratio * ratio, 0.5 * par[3] * dd * (h_r + h) / (h * h), h


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _barycentric(nodes: FloatArray, weights: FloatArray, x: float, values: FloatArray) -> float:
    """The interpolant through (``nodes``, ``values``) at x (the node value at a node)."""
    num = 0.0
    den = 0.0
    for j in range(nodes.size):
        diff = x - nodes[j]
        if diff == 0.0:
            return float(values[j])
        w = weights[j] / diff
        num += w * values[j]
        den += w
    return num / den


@numba.njit(cache=True, nogil=True, error_model="numpy")
def panel_kinematics(
    x_nodes: FloatArray,
    time_nodes: FloatArray,
    params: FloatArray,
    phi: FloatArray,
    panel: IntArray,
    t: FloatArray,
    weights: FloatArray,
    iterations: int,
    out: FloatArray,
) -> bool:
    """(x, ẋ, ẍ, λ, Φ₁…Φ₄) into ``out`` (n, 8) at times ``t``, point i on panel ``panel[i]``
    of the panels' x and time at their nodes (P, M+1), dynamics ``params`` (6, P) and lateral
    transfer ``phi`` (P, M+1, 4); False if a result is not finite (numpy then runs)."""
    m = x_nodes.shape[1]
    for i in range(t.size):
        p = panel[i]
        xs, ts, par = x_nodes[p], time_nodes[p], params[:, p]
        ti = t[i]
        j = -1
        for k in range(m):
            if ts[k] < ti:
                j += 1
        j = min(max(j, 0), m - 2)
        t0, t1 = ts[j], ts[j + 1]
        span = t1 - t0 if t1 > t0 else 1.0
        x = xs[j] + (xs[j + 1] - xs[j]) * min(max((ti - t0) / span, 0.0), 1.0)
        lo, hi = xs[0], xs[m - 1]
        for _ in range(iterations):
            a, b, _h = _speed_terms(par, x)
            v = math.sqrt(max(a * par[5] + b, 0.0))
            step = (ti - _barycentric(xs, weights, x, ts)) * v
            x = min(max(x + step, lo), hi)
            # blend_profile.newton_floor: the rounding of x and that of t - t(x) carried
            # into x (without it a point late in a long profile iterates to the cap)
            if abs(step) <= 2e-16 * (1.0 + abs(x)) + 4.0 * _EPS * abs(ti) * v:
                break
        a, b, h = _speed_terms(par, x)
        u = max(a * par[5] + b, 0.0)
        lam = (par[3] + par[0] * u) / h
        out[i, 0] = x
        out[i, 1] = math.sqrt(u)
        out[i, 2] = lam * (x - par[1])
        out[i, 3] = lam
        for col in range(4):
            out[i, 4 + col] = _barycentric(xs, weights, x, phi[p, :, col])
        for col in range(8):
            if not np.isfinite(out[i, col]):
                return False
    return True
