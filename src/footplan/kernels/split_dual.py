"""The internal-force optimum of two contacts, sample by sample (numba; :mod:`footplan.kernels`).

The same computation as :func:`footplan.contact_forces.split_dual`: with
f_k = (1 − s) F + τ e and f_{k+1} = s F − τ e, each foot's margin as a function of τ is
m(τ) = μ(α + βτ) − √(AA + 2AB τ + BB τ²); each margin alone peaks at a closed-form τ*; the worst
margin peaks at whichever τ* lies under the other margin, else where the two margins cross
between the peaks — found by the same safeguarded Newton iteration and tolerance, stopped for
each sample when it converges (the numpy code stops when all have).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _coefficients(a: FloatArray, d: FloatArray, n: FloatArray, mu: float, out: FloatArray) -> None:
    """(μα, μβ, AA, AB, BB) of f(τ) = a + τ d against the cone of normal n, into ``out``."""
    alpha = a[0] * n[0] + a[1] * n[1] + a[2] * n[2]
    beta = d[0] * n[0] + d[1] * n[1] + d[2] * n[2]
    aa = ab = bb = 0.0
    for i in range(3):
        ta = a[i] - alpha * n[i]
        td = d[i] - beta * n[i]
        aa += ta * ta
        ab += ta * td
        bb += td * td
    out[0], out[1], out[2], out[3], out[4] = mu * alpha, mu * beta, aa, ab, bb


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _argmax(c: FloatArray, bound: float) -> float:
    """τ maximising one margin (``contact_forces._argmax``)."""
    mub, aa, ab, bb = c[1], c[2], c[3], c[4]
    safe_bb = bb if bb > 0.0 else 1.0
    d = max(aa - ab * ab / safe_bb, 0.0)
    room = bb - mub * mub
    if room <= 0.0 or bb <= 0.0:
        tau = bound * np.sign(mub)
    else:
        tau = mub * math.sqrt(d / (safe_bb * room)) - ab / safe_bb
    return float(min(max(tau, -bound), bound))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _margin(c: FloatArray, tau: float) -> float:
    return float(c[0] + c[1] * tau - math.sqrt(max(c[2] + tau * (2.0 * c[3] + tau * c[4]), 0.0)))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _cone_margin(f: FloatArray, n: FloatArray, mu: float) -> float:
    """μ (n·f) − ‖f − (n·f) n‖."""
    fn = f[0] * n[0] + f[1] * n[1] + f[2] * n[2]
    ft = 0.0
    for i in range(3):
        t = f[i] - fn * n[i]
        ft += t * t
    return float(mu * fn - math.sqrt(ft))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def split_dual(
    net: FloatArray,
    s: FloatArray,
    q_t: FloatArray,
    q_l: FloatArray,
    n_t: FloatArray,
    mu_t: FloatArray,
    n_l: FloatArray,
    mu_l: FloatArray,
    iterations: int,
    f_t: FloatArray,
    f_l: FloatArray,
    tau_out: FloatArray,
    m_t: FloatArray,
    m_l: FloatArray,
) -> None:
    """Per row i: the τ maximising min(m_k, m_{k+1}), the two forces and their margins.

    All inputs are per row (n, 3) or (n,); the outputs f_t, f_l (n, 3), τ, m_t, m_l (n,) are
    written in place.
    """
    e = np.empty(3)
    me = np.empty(3)
    a_t = np.empty(3)
    a_l = np.empty(3)
    ct = np.empty(5)
    cl = np.empty(5)
    for i in range(net.shape[0]):
        norm_e = 0.0
        norm_f = 0.0
        for k in range(3):
            e[k] = q_l[i, k] - q_t[i, k]
            norm_e += e[k] * e[k]
            norm_f += net[i, k] * net[i, k]
        norm_e = math.sqrt(norm_e)
        for k in range(3):
            e[k] /= norm_e
            me[k] = -e[k]
            a_t[k] = (1.0 - s[i]) * net[i, k]
            a_l[k] = s[i] * net[i, k]
        _coefficients(a_t, e, n_t[i], mu_t[i], ct)
        _coefficients(a_l, me, n_l[i], mu_l[i], cl)
        bound = 2.0 * math.sqrt(norm_f) + 1e-9
        t_trail = _argmax(ct, bound)
        t_lead = _argmax(cl, bound)
        if _margin(ct, t_trail) <= _margin(cl, t_trail):
            tau = t_trail
        elif _margin(cl, t_lead) <= _margin(ct, t_lead):
            tau = t_lead
        else:  # safeguarded Newton on g(τ) = m_trail − m_lead = 0 between the two peaks
            lo = min(t_trail, t_lead)
            hi = max(t_trail, t_lead)
            tau = 0.5 * (lo + hi)
            rising = t_trail > t_lead
            for _ in range(iterations // 3):
                qt = ct[3] + tau * ct[4]
                ql = cl[3] + tau * cl[4]
                root_t = math.sqrt(max(ct[2] + tau * (ct[3] + qt), 1e-300))
                root_l = math.sqrt(max(cl[2] + tau * (cl[3] + ql), 1e-300))
                g = (ct[0] - cl[0]) + (ct[1] - cl[1]) * tau - root_t + root_l
                dg = (ct[1] - cl[1]) - qt / root_t + ql / root_l
                if (g < 0.0) == rising:
                    lo = tau
                else:
                    hi = tau
                step = tau - g / dg
                inside = lo <= step <= hi and math.isfinite(step)
                new_tau = step if inside else 0.5 * (lo + hi)
                converged = abs(new_tau - tau) <= 1e-13 * (abs(tau) + bound)
                tau = new_tau
                if converged:
                    break
        tau_out[i] = tau
        for k in range(3):
            f_t[i, k] = a_t[k] + tau * e[k]
            f_l[i, k] = a_l[k] - tau * e[k]
        m_t[i] = _cone_margin(f_t[i], n_t[i], mu_t[i])
        m_l[i] = _cone_margin(f_l[i], n_l[i], mu_l[i])
