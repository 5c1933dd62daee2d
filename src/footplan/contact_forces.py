"""Contact forces, the internal force and friction margins (SPEC §6).

The net contact force follows from the CoM motion: F = M (p̈ + g e_z). In single support the
stance foot carries all of it. In dual support it is split

    f_k = (1 − s) F + τ e,     f_{k+1} = s F − τ e,     e = (q_{k+1} − q_k)/|q_{k+1} − q_k|,

where the internal force τ (> 0 when the ground pushes the two feet towards each other) changes
neither the net force nor the moment about the CoM (it acts along the line between the feet). The
friction margin of a foot with unit normal n and coefficient μ is

    m = μ (n·f) − ‖f − (n·f) n‖      (N; m ≥ 0 ⇔ f inside its cone).

Each margin is concave in τ (linear minus the norm of an affine map), so the worst margin
min(m_k, m_{k+1}) is concave and its maximiser — the τ footplan chooses — is found by a
vectorised golden-section search. When the best worst margin is ≥ 0, τ lies in the feasible
interval of both cones.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


def net_force(mass: float, gravity: float, acceleration: FloatArray) -> FloatArray:
    """F = M (p̈ + g e_z), rows per sample."""
    f = mass * np.asarray(acceleration, dtype=float).copy()
    f[:, 2] += mass * gravity
    return f


def friction_margin(force: FloatArray, normal: FloatArray, mu: float | FloatArray) -> FloatArray:
    """μ (n·f) − ‖f − (n·f) n‖ for each row of ``force``."""
    fn = force @ normal if normal.ndim == 1 else np.einsum("ij,ij->i", force, normal)
    nn = normal if normal.ndim > 1 else normal[None, :]
    tangential = force - fn[:, None] * nn
    ft = np.sqrt(np.einsum("ij,ij->i", tangential, tangential))
    return np.asarray(mu * fn - ft, dtype=float)


def friction_ratio(force: FloatArray, normal: FloatArray) -> FloatArray:
    """‖f_t‖ / (n·f): the μ a force needs (inf when it pulls)."""
    fn = force @ normal
    ft = np.linalg.norm(force - fn[:, None] * normal[None, :], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(fn > 0.0, ft / np.where(fn > 0.0, fn, 1.0), np.inf)


def split_dual(
    net: FloatArray,
    s: FloatArray,
    q_trailing: FloatArray,
    q_leading: FloatArray,
    normal_trailing: FloatArray,
    mu_trailing: float | FloatArray,
    normal_leading: FloatArray,
    mu_leading: float | FloatArray,
    *,
    iterations: int = 44,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """(f_trailing, f_leading, τ, m_trailing, m_leading) maximising the worst margin.

    Feet, normals and μ may be given per sample (rows) or once for all. 44 golden-section steps
    shrink the bracket ±2‖F‖ by 0.618⁴⁴ ≈ 6e-10, so τ is within ~1e-9 ‖F‖ of the optimum.
    """
    e = np.asarray(q_leading, dtype=float) - np.asarray(q_trailing, dtype=float)
    e = e / np.linalg.norm(e, axis=-1, keepdims=True)
    a_t = (1.0 - s)[:, None] * net
    a_l = s[:, None] * net

    def worst(tau: FloatArray) -> FloatArray:
        te = tau[:, None] * e
        m_t = friction_margin(a_t + te, normal_trailing, mu_trailing)
        m_l = friction_margin(a_l - te, normal_leading, mu_leading)
        return np.minimum(m_t, m_l)

    bound = 2.0 * np.linalg.norm(net, axis=1) + 1e-9
    lo, hi = -bound, bound
    c = hi - GOLDEN * (hi - lo)
    d = lo + GOLDEN * (hi - lo)
    fc, fd = worst(c), worst(d)
    for _ in range(iterations):
        left = fc >= fd  # the maximum lies in [lo, d]: drop (d, hi]
        hi = np.where(left, d, hi)
        lo = np.where(left, lo, c)
        point = np.where(left, hi - GOLDEN * (hi - lo), lo + GOLDEN * (hi - lo))
        f_point = worst(point)
        c, d = np.where(left, point, d), np.where(left, c, point)
        fc, fd = np.where(left, f_point, fd), np.where(left, fc, f_point)
    tau = 0.5 * (lo + hi)
    f_t = a_t + tau[:, None] * e
    f_l = a_l - tau[:, None] * e
    return (
        f_t,
        f_l,
        tau,
        friction_margin(f_t, normal_trailing, mu_trailing),
        friction_margin(f_l, normal_leading, mu_leading),
    )


def required_friction_dual(
    net: FloatArray, s: FloatArray, q_trailing: FloatArray, q_leading: FloatArray,
    normal_trailing: FloatArray, normal_leading: FloatArray,
) -> FloatArray:  # fmt: skip
    """The smallest common μ for which some τ puts both forces in their cones, per sample.

    Bisection on μ (to 1e-6): the best worst margin max_τ min(m_k, m_{k+1}) is increasing in μ,
    so μ is enough iff it is ≥ 0 — up to 1e-7 ‖F‖, since at s = 0 or 1 the unloaded foot's
    margin is exactly zero at best and the search must not chase rounding.
    """
    net = np.atleast_2d(net)
    tol = -1e-7 * np.linalg.norm(net, axis=1)
    lo = np.zeros(net.shape[0])
    hi = np.full(net.shape[0], 20.0)
    while np.max(hi - lo) > 1e-6:
        mid = 0.5 * (lo + hi)
        *_, m_t, m_l = split_dual(net, np.atleast_1d(s), q_trailing, q_leading, normal_trailing,
                                  mid, normal_leading, mid)  # fmt: skip
        ok = np.minimum(m_t, m_l) >= tol
        hi = np.where(ok, mid, hi)
        lo = np.where(ok, lo, mid)
    return hi
