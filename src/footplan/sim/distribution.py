"""Share a desired net force and moment among the feet in contact, inside their friction cones
(``docs/simulation.md`` §2.3).

For feet i with contact points r_i relative to the CoM, forces f_i solve the weighted least
squares

    min  w_F ‖Σ f_i − F‖² + w_M ‖Σ r_i × f_i − M‖² + w_0 Σ ‖f_i − f_i^plan‖²
         + w_F Σ (F_g / max(n·f_i^plan, 10 N))² ‖f_t,i‖²

(normal equations, one 3k × 3k Cholesky solve), so that the net force F (feed-forward plus CoM
feedback) comes first, the moment M about the CoM (trunk feedback, through the forces'
tangential parts) second, and the plan's split between the feet (its internal force) settles
what the two leave free; the last term keeps tangential force off a foot the plan loads
lightly (F_g = 50 N: at the ends of a dual phase such a foot was handed tangential forces near
its cone and lost contact), and costs a fully loaded foot nothing noticeable. Each f_i is then
kept in its cone: n·f_i ≥ f_min, and a tangential part longer than μ'(n·f_i) (μ' = safety · μ)
is shortened to that length — the normal part, which carries the body, is never cut.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
_EYE = np.eye(3)


@dataclass(frozen=True, kw_only=True)
class Distribution:
    """The forces (k × 3, N) on the feet in contact and how many were cut to their cone."""

    forces: FloatArray
    clipped: int


@cache
def _dposv() -> Any:
    """LAPACK's ``dposv`` (SciPy imported on first use, then kept)."""
    from scipy.linalg.lapack import dposv

    return dposv


def solve_spd(a: FloatArray, b: FloatArray) -> FloatArray:
    """x with a x = b for a symmetric positive definite ``a`` (Cholesky, LAPACK ``dposv``,
    without ``numpy.linalg.solve``'s per-call overhead: a few µs, every control step); an
    ``a`` that is not positive definite in floating point falls back to LU."""
    _, x, info = _dposv()(a, b)
    if info != 0:
        x = np.linalg.solve(a, b)
    return np.asarray(x, dtype=np.float64)


def skew(r: FloatArray) -> FloatArray:
    """[r]×, so that skew(r) @ f = r × f."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def distribute(
    *,
    net_force: FloatArray,
    moment: FloatArray,
    points: FloatArray,
    planned: FloatArray,
    normals: FloatArray,
    friction: FloatArray,
    weight_force: float,
    weight_moment: FloatArray,
    weight_plan: float,
    min_normal_force: float = 0.0,
    grip_force_n: float = 0.0,
) -> Distribution:
    """Forces on k ≥ 1 feet at ``points`` (k × 3, relative to the CoM). ``weight_moment`` is
    per axis (3,) so that, e.g., yaw can count less than pitch and roll. ``grip_force_n`` F_g
    adds w_F (F_g / max(n·f_i^plan, 10 N))² ‖f_t,i‖²: a foot the plan loads lightly is asked
    for little tangential force (it would leave its cone), a loaded one barely notices."""
    k = points.shape[0]
    wm = np.asarray(weight_moment, dtype=float)
    # A = [[I … I], [[r_1]× … [r_k]×]] (6 × 3k) and W = diag(w_F, w_F, w_F, w_M): the normal
    # equations' blocks w_F I + [r_i]×ᵀ W_M [r_j]× are AᵀWA, the right side AᵀW (F, M)
    # (one matrix product each instead of k² small ones: this runs every control step)
    a = np.zeros((6, 3 * k))
    for i in range(k):
        x, y, z = float(points[i, 0]), float(points[i, 1]), float(points[i, 2])
        c = 3 * i
        a[0, c] = a[1, c + 1] = a[2, c + 2] = 1.0
        a[3, c + 1], a[3, c + 2] = -z, y
        a[4, c], a[4, c + 2] = z, -x
        a[5, c], a[5, c + 1] = -y, x
    w = np.empty(6)
    w[:3] = weight_force
    w[3:] = wm
    wa = w[:, None] * a
    lhs = a.T @ wa
    target = np.empty(6)
    target[:3] = net_force
    target[3:] = moment
    rhs = target @ wa + weight_plan * planned.reshape(-1)
    lhs.flat[:: 3 * k + 1] += weight_plan  # the diagonal
    if grip_force_n > 0.0:
        for i in range(k):
            n = normals[i]
            load = max(float(planned[i] @ n), 10.0)
            w_t = weight_force * (grip_force_n / load) ** 2
            c = 3 * i
            lhs[c : c + 3, c : c + 3] += w_t * (_EYE - n[:, None] * n[None, :])
    f = solve_spd(lhs, rhs).reshape(k, 3)  # AᵀWA + w_0 I: positive definite
    clipped = 0
    for i in range(k):
        n = normals[i]
        fn = float(f[i] @ n)
        ft = f[i] - fn * n
        if fn < min_normal_force:
            fn = min_normal_force
            clipped += 1
        limit = float(friction[i]) * fn
        norm_t = math.sqrt(float(ft @ ft))
        if norm_t > limit:
            ft *= limit / norm_t
            clipped += 1
        f[i] = fn * n + ft
    return Distribution(forces=f, clipped=clipped)
