"""Share a desired net force and moment among the feet in contact, inside their friction cones
(``docs/simulation.md`` §2.3).

For feet i with contact points r_i relative to the CoM, forces f_i solve the weighted least
squares

    min  w_F ‖Σ f_i − F‖² + w_M ‖Σ r_i × f_i − M‖² + w_0 Σ ‖f_i − f_i^plan‖²
         + w_F Σ (F_g / max(n·f_i^plan, 10 N))² ‖f_t,i‖²

(normal equations, one 3k × 3k solve), so that the net force F (feed-forward plus CoM
feedback) comes first, the moment M about the CoM (trunk feedback, through the forces'
tangential parts) second, and the plan's split between the feet (its internal force) settles
what the two leave free; the last term keeps tangential force off a foot the plan loads
lightly (F_g = 50 N: at the ends of a dual phase such a foot was handed tangential forces near
its cone and lost contact), and costs a fully loaded foot nothing noticeable. Each f_i is then
kept in its cone: n·f_i ≥ f_min, and a tangential part longer than μ'(n·f_i) (μ' = safety · μ)
is shortened to that length — the normal part, which carries the body, is never cut.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class Distribution:
    """The forces (k × 3, N) on the feet in contact and how many were cut to their cone."""

    forces: FloatArray
    clipped: int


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
    skews = [skew(points[i]) for i in range(k)]
    weighted = [wm[:, None] * s for s in skews]  # W [r_i]×
    eye = np.eye(3)
    lhs = np.empty((3 * k, 3 * k))
    rhs = np.empty(3 * k)
    for i in range(k):
        for j in range(k):
            block = weight_force * eye + skews[i].T @ weighted[j]
            if i == j:
                block += weight_plan * eye
                if grip_force_n > 0.0:
                    n = normals[i]
                    load = max(float(planned[i] @ n), 10.0)
                    w_t = weight_force * (grip_force_n / load) ** 2
                    block += w_t * (eye - np.outer(n, n))
            lhs[3 * i : 3 * i + 3, 3 * j : 3 * j + 3] = block
        rhs[3 * i : 3 * i + 3] = (
            weight_force * net_force + skews[i].T @ (wm * moment) + weight_plan * planned[i]
        )
    f = np.linalg.solve(lhs, rhs).reshape(k, 3)
    clipped = 0
    for i in range(k):
        n = normals[i]
        fn = float(f[i] @ n)
        ft = f[i] - fn * n
        if fn < min_normal_force:
            fn = min_normal_force
            clipped += 1
        limit = friction[i] * fn
        norm_t = float(np.linalg.norm(ft))
        if norm_t > limit:
            ft *= limit / norm_t
            clipped += 1
        f[i] = fn * n + ft
    return Distribution(forces=np.asarray(f, dtype=float), clipped=clipped)
