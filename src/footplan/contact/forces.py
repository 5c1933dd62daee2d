"""Contact forces, the internal force and friction margins (``docs/method.md`` §6).

The net contact force follows from the CoM motion: F = M (p̈ + g e_z). In single support the
stance foot carries all of it. In dual support it is split

    f_k = (1 − s) F + τ e,     f_{k+1} = s F − τ e,     e = (q_{k+1} − q_k)/|q_{k+1} − q_k|,

where the internal force τ (> 0 when the ground pushes the two feet towards each other) changes
neither the net force nor the moment about the CoM (it acts along the line between the feet). The
friction margin of a foot with unit normal n and coefficient μ is

    m = μ (n·f) − ‖f − (n·f) n‖      (N; m ≥ 0 ⇔ f inside its cone).

Each margin is concave in τ (linear minus the norm of an affine map), so the worst margin
min(m_k, m_{k+1}) is concave and its maximiser is the τ footplan chooses. Written as scalar
functions of τ, m(τ) = μ(α + βτ) − √(AA + 2AB τ + BB τ²), each margin peaks at a closed-form τ*;
the worst margin peaks at the τ* that lies under the other margin, else where the two margins
cross between their peaks (a safeguarded Newton solve). When the best worst margin is ≥ 0, τ
lies in the feasible interval of both cones.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from footplan.kernels import compiled

FloatArray = NDArray[np.float64]


def net_force(mass: float, gravity: float, acceleration: FloatArray) -> FloatArray:
    """F = M (p̈ + g e_z), rows per sample."""
    f: FloatArray = mass * np.asarray(acceleration, dtype=float)
    f[:, 2] += mass * gravity
    return f


def friction_margin(force: FloatArray, normal: FloatArray, mu: float | FloatArray) -> FloatArray:
    """μ (n·f) − ‖f − (n·f) n‖ for each row of ``force``."""
    fn = force @ normal if normal.ndim == 1 else np.einsum("ij,ij->i", force, normal)
    nn = normal if normal.ndim > 1 else normal[None, :]
    tangential = force - fn[:, None] * nn
    ft = np.sqrt(np.einsum("ij,ij->i", tangential, tangential))
    return np.asarray(mu * fn - ft, dtype=float)


def split_dual(
    net: FloatArray,
    s: FloatArray,
    q_trailing: FloatArray,
    q_leading: FloatArray,
    *,
    normal_trailing: FloatArray,
    mu_trailing: float | FloatArray,
    normal_leading: FloatArray,
    mu_leading: float | FloatArray,
    iterations: int = 44,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """(f_trailing, f_leading, τ, m_trailing, m_leading) maximising the worst margin.

    Feet, normals and μ may be given per sample (rows) or once for all. The optimum is found
    in closed form where one margin's peak lies under the other, else by ``iterations // 3``
    safeguarded Newton steps on the crossing of the two margins (to rounding). Runs the
    compiled loop of :mod:`footplan.kernels.split_dual` when numba is installed (results
    equal to rounding), else — and wherever that result is not finite — the numpy code.
    """
    kernel = compiled("split_dual")
    if kernel is not None:
        n = net.shape[0]

        def rows(a: FloatArray | float, width: int) -> FloatArray:
            shape = (n, width) if width else (n,)
            if (
                isinstance(a, np.ndarray)
                and a.shape == shape
                and a.dtype == np.float64
                and a.flags.c_contiguous
            ):
                return a  # already the kernel's layout (most calls): no broadcast, no copy
            return np.ascontiguousarray(np.broadcast_to(np.asarray(a, dtype=float), shape))

        out = (np.empty((n, 3)), np.empty((n, 3)), np.empty(n), np.empty(n), np.empty(n))
        kernel(
            rows(net, 3),
            rows(s, 0),
            rows(q_trailing, 3),
            rows(q_leading, 3),
            rows(normal_trailing, 3),
            rows(mu_trailing, 0),
            rows(normal_leading, 3),
            rows(mu_leading, 0),
            iterations,
            *out,
        )
        if all(np.isfinite(a).all() for a in out):
            return out
    return split_dual_numpy(
        net,
        s,
        q_trailing,
        q_leading,
        normal_trailing=normal_trailing,
        mu_trailing=mu_trailing,
        normal_leading=normal_leading,
        mu_leading=mu_leading,
        iterations=iterations,
    )


def split_dual_numpy(
    net: FloatArray,
    s: FloatArray,
    q_trailing: FloatArray,
    q_leading: FloatArray,
    *,
    normal_trailing: FloatArray,
    mu_trailing: float | FloatArray,
    normal_leading: FloatArray,
    mu_leading: float | FloatArray,
    iterations: int,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """:func:`split_dual` in batched numpy."""
    e = np.asarray(q_leading, dtype=float) - np.asarray(q_trailing, dtype=float)
    e = e / np.linalg.norm(e, axis=-1, keepdims=True)
    e = np.broadcast_to(e, net.shape)
    a_t = (1.0 - s)[:, None] * net
    a_l = s[:, None] * net
    # each margin as a scalar function of τ: m(τ) = μ(α + βτ) − √(AA + 2AB τ + BB τ²), with
    # α, β the normal parts of the fixed and τ-proportional force and A, B their tangential parts
    m_trail = _margin_coefficients(a_t, e, normal_trailing, mu_trailing)
    m_lead = _margin_coefficients(a_l, -e, normal_leading, mu_leading)

    bound = 2.0 * np.linalg.norm(net, axis=1) + 1e-9
    # each margin alone peaks at τ* (closed form); the worst margin peaks at whichever τ* lies
    # under the other margin, else where the two margins cross, between the two peaks
    t_trail = _argmax(m_trail, bound)
    t_lead = _argmax(m_lead, bound)
    use_trail = _margin(m_trail, t_trail) <= _margin(m_lead, t_trail)
    use_lead = ~use_trail & (_margin(m_lead, t_lead) <= _margin(m_trail, t_lead))
    lo = np.minimum(t_trail, t_lead)
    hi = np.maximum(t_trail, t_lead)
    tau = 0.5 * (lo + hi)
    rising = (
        t_trail > t_lead
    )  # on [lo, hi] g = m_trail − m_lead rises if the trailing peak is right
    mua_t, mub_t, aa_t, ab_t, bb_t = m_trail
    mua_l, mub_l, aa_l, ab_l, bb_l = m_lead
    for _ in range(iterations // 3):  # safeguarded Newton on g(τ) = 0
        q_t = ab_t + tau * bb_t
        q_l = ab_l + tau * bb_l
        root_t = np.sqrt(np.maximum(aa_t + tau * (ab_t + q_t), 1e-300))
        root_l = np.sqrt(np.maximum(aa_l + tau * (ab_l + q_l), 1e-300))
        g = (mua_t - mua_l) + (mub_t - mub_l) * tau - root_t + root_l
        dg = (mub_t - mub_l) - q_t / root_t + q_l / root_l
        below = (g < 0.0) == rising
        lo = np.where(below, tau, lo)
        hi = np.where(below, hi, tau)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = tau - g / dg
        # a step that stays in the bracket is taken (at the root it is τ itself); else bisect
        inside = (step >= lo) & (step <= hi) & np.isfinite(step)
        new_tau = np.where(inside, step, 0.5 * (lo + hi))
        converged = bool(np.all(np.abs(new_tau - tau) <= 1e-13 * (np.abs(tau) + bound)))
        tau = new_tau
        if converged:  # every sample at its root (Newton) or bracketed to rounding
            break
    tau = np.where(use_trail, t_trail, np.where(use_lead, t_lead, tau))
    f_t = a_t + tau[:, None] * e
    f_l = a_l - tau[:, None] * e
    return (
        f_t,
        f_l,
        tau,
        friction_margin(f_t, normal_trailing, mu_trailing),
        friction_margin(f_l, normal_leading, mu_leading),
    )


def _margin_coefficients(
    a: FloatArray, d: FloatArray, normal: FloatArray, mu: float | FloatArray
) -> tuple[FloatArray, ...]:
    """(μα, μβ, AA, AB, BB) of f(τ) = a + τ d against the cone of ``normal``, per row."""
    n = np.broadcast_to(np.asarray(normal, dtype=float), a.shape)
    alpha = np.einsum("ij,ij->i", a, n)
    beta = np.einsum("ij,ij->i", d, n)
    ta = a - alpha[:, None] * n
    td = d - beta[:, None] * n
    return (
        mu * alpha,
        mu * beta,
        np.einsum("ij,ij->i", ta, ta),
        np.einsum("ij,ij->i", ta, td),
        np.einsum("ij,ij->i", td, td),
    )


def _argmax(c: tuple[FloatArray, ...], bound: FloatArray) -> FloatArray:
    """τ maximising one margin m(τ) = μα + μβ τ − √(BB (τ + AB/BB)² + D), D = AA − AB²/BB.

    m'(τ) = 0 ⇔ BB u / √(BB u² + D) = μβ, u = τ + AB/BB, so u = μβ √D / √(BB (BB − μ²β²)).
    When |μβ| ≥ √BB the margin grows without bound along sign(β): the bracket end is taken.
    """
    _, mub, aa, ab, bb = c
    with np.errstate(divide="ignore", invalid="ignore"):
        safe_bb = np.where(bb > 0.0, bb, 1.0)
        d = np.maximum(aa - ab * ab / safe_bb, 0.0)
        room = bb - mub * mub
        u = mub * np.sqrt(d / np.where(room > 0.0, safe_bb * room, 1.0))
        tau = u - ab / safe_bb
    unbounded = (room <= 0.0) | (bb <= 0.0)
    tau = np.where(unbounded, np.sign(mub) * bound, tau)
    return np.asarray(np.clip(tau, -bound, bound))


def _slope(c: tuple[FloatArray, ...], tau: FloatArray) -> FloatArray:
    _, mub, aa, ab, bb = c
    root = np.sqrt(np.maximum(aa + tau * (2.0 * ab + tau * bb), 1e-300))
    return np.asarray(mub - (ab + tau * bb) / root)


def _margin(c: tuple[FloatArray, ...], tau: FloatArray) -> FloatArray:
    mua, mub, aa, ab, bb = c
    return np.asarray(mua + mub * tau - np.sqrt(np.maximum(aa + tau * (2.0 * ab + tau * bb), 0.0)))
