"""The lateral transfer of the blend panels, panel by panel (numba; see :mod:`footplan.kernels`).

The same collocation as :func:`footplan.dynamics.blend_profile.panel_transfers`: on each panel
(nodes x_0 … x_M, width W, Q the integration matrix of the nodes x_1 … x_M) the M × M system

    (I − W² Q (λ/v) Q (1/v)) ė = ė₀ + e₀ W Q (λ/v)

for the starts (e₀, ė₀) = (1, 0) and (0, 1), then e = e₀ + W Q (ė/v). The system is solved by
Gaussian elimination with partial pivoting (numpy: LAPACK's LU, also partial pivoting), the
sums in node order: the two agree to rounding.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _solve(a: FloatArray, b: FloatArray) -> None:
    """a x = b in place (b ← x; a destroyed): Gaussian elimination, partial pivoting."""
    m = a.shape[0]
    k_rhs = b.shape[1]
    for col in range(m):
        pivot = col
        best = abs(a[col, col])
        for r in range(col + 1, m):
            if abs(a[r, col]) > best:
                best = abs(a[r, col])
                pivot = r
        if pivot != col:
            for c in range(m):
                a[col, c], a[pivot, c] = a[pivot, c], a[col, c]
            for c in range(k_rhs):
                b[col, c], b[pivot, c] = b[pivot, c], b[col, c]
        inv = 1.0 / a[col, col]
        for r in range(col + 1, m):
            f = a[r, col] * inv
            if f != 0.0:
                for c in range(col + 1, m):
                    a[r, c] -= f * a[col, c]
                for c in range(k_rhs):
                    b[r, c] -= f * b[col, c]
    for col in range(m - 1, -1, -1):
        for c in range(k_rhs):
            s = b[col, c]
            for j in range(col + 1, m):
                s -= a[col, j] * b[j, c]
            b[col, c] = s / a[col, col]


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
    rhs = np.empty((m, 2))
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
            rhs[i, 0] = s
            rhs[i, 1] = 1.0
        _solve(system, rhs)
        out[p, 0, 0, 0] = 1.0
        out[p, 0, 0, 1] = 0.0
        out[p, 0, 1, 0] = 0.0
        out[p, 0, 1, 1] = 1.0
        for i in range(m):
            for c in range(2):
                out[p, i + 1, 1, c] = rhs[i, c]
                s = 0.0
                for k in range(m):
                    s += wq[i, k] * (inv_v[k] * rhs[k, c])
                out[p, i + 1, 0, c] = s
            out[p, i + 1, 0, 0] += 1.0
        for i in range(m1):
            for r in range(2):
                for c in range(2):
                    if not np.isfinite(out[p, i, r, c]):
                        return False
    return True
