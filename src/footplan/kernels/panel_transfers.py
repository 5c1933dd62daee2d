"""The lateral transfer of the blend panels, panel by panel (numba; see :mod:`footplan.kernels`).

The same collocation as :func:`footplan.dynamics.blend_profile.panel_transfers`: on each panel
(nodes x_0 … x_M, width W, Q the integration matrix of the nodes x_1 … x_M) the M × M system

    (I − W² Q (λ/v) Q (1/v)) ė = ė₀ + e₀ W Q (λ/v)

for the starts (e₀, ė₀) = (1, 0) and (0, 1), then e = e₀ + W Q (ė/v). The system is solved by
Gaussian elimination with partial pivoting (numpy: LAPACK's LU, also partial pivoting), the
sums in node order (:func:`~footplan.kernels.blend_collocation.lu_factor` and ``lu_solve``):
the two agree to rounding.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from footplan.kernels.blend_collocation import lu_factor, lu_solve

FloatArray = NDArray[np.float64]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def panel_transfers(
    x: FloatArray, speed: FloatArray, lam: FloatArray, q: FloatArray, out: FloatArray
) -> bool:
    """Φ (P, M+1, 2, 2) into ``out`` from the panels' nodes ``x``, √u ``speed`` and λ ``lam``
    (P, M+1) and the rate integration matrix ``q`` (M × M, on [0, 1]); False if a result is
    not finite (numpy then runs)."""
    n, m1 = x.shape
    m = m1 - 1
    wq = np.empty((m, m))
    inv_v = np.empty(m)
    gain = np.empty(m)
    right = np.empty((m, m))
    system = np.empty((m, m))
    piv = np.empty(m, dtype=np.int64)
    start_e = np.empty(m)  # ė at the nodes from the start (1, 0) …
    start_v = np.empty(m)  # … and from (0, 1)
    for p in range(n):
        width = x[p, m] - x[p, 0]
        for i in range(m):
            inv_v[i] = 1.0 / speed[p, i + 1]
            gain[i] = lam[p, i + 1] * inv_v[i]
        for i in range(m):
            for j in range(m):
                wq[i, j] = width * q[i, j]
                right[i, j] = wq[i, j] * inv_v[j]
        for i in range(m):  # −(W Q (λ/v)) (W Q (1/v)), the sums over k in order (row by row)
            system[i, :] = 0.0
            s = 0.0
            for k in range(m):
                left = wq[i, k] * gain[k]
                s += left
                for j in range(m):
                    system[i, j] -= left * right[k, j]
            system[i, i] += 1.0
            start_e[i] = s
            start_v[i] = 1.0
        lu_factor(system, piv)
        lu_solve(system, piv, start_e)
        lu_solve(system, piv, start_v)
        out[p, 0, 0, 0] = 1.0
        out[p, 0, 0, 1] = 0.0
        out[p, 0, 1, 0] = 0.0
        out[p, 0, 1, 1] = 1.0
        for i in range(m):
            out[p, i + 1, 1, 0] = start_e[i]
            out[p, i + 1, 1, 1] = start_v[i]
            s0 = 0.0
            s1 = 0.0
            for k in range(m):
                s0 += wq[i, k] * (inv_v[k] * start_e[k])
                s1 += wq[i, k] * (inv_v[k] * start_v[k])
            out[p, i + 1, 0, 0] = s0 + 1.0
            out[p, i + 1, 0, 1] = s1
        for i in range(m1):
            for r in range(2):
                for c in range(2):
                    if not np.isfinite(out[p, i, r, c]):
                        return False
    return True
