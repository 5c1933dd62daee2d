"""Balance on one point foot: the CoM and the trunk's tilt share one input (``docs/simulation.md``
§2.2), so their feedback is designed together (an LQR), not added up.

On one foot the ground force is the only external force besides gravity. Its planned value
f^plan passes through the planned CoM (``docs/method.md`` §3: zero moment). With the CoM off
the plan by e = c − c_ref and an extra horizontal force δ at a foot h below the CoM, to first
order (I the trunk's inertia about the axis, M the mass, g gravity):

    sagittal (x, pitch θ_y):  M ë_x = δ_x,   I_yy θ̈_y = −h δ_x + M g e_x
    lateral  (y, roll θ_x):   M ë_y = δ_y,   I_xx θ̈_x =  h δ_y − M g e_y

— a CoM error tips the trunk (the planned force no longer passes through the CoM) and only δ,
which also moves the CoM, can right it. Each pair is controllable; δ = −K (e, ė, θ, θ̇) with
K the LQR gain of  ∫ (e/e₀)² + (ė/ė₀)² + (θ/θ₀)² + (θ̇/θ̇₀)² + (δ/δ₀)² dt.
A plain CoM PD (kp e + kd ė) plus a trunk PD in a single-contact phase gives a compromise that
is unstable (the pendulum's own divergence at ω = √(g/h) is left uncorrected where the two
demands cancel); the LQR stabilises both. Vertical motion and, with two feet down, the trunk
have their own PDs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class BalanceScales:
    """The LQR's acceptable sizes: CoM error (m), its rate (m/s), tilt (rad), tilt rate
    (rad/s), extra horizontal force per unit mass (m/s²)."""

    com_m: float = 0.0008
    com_rate_m_s: float = 0.1
    tilt_rad: float = 0.15
    tilt_rate_rad_s: float = 0.5
    force_per_kg: float = 1.0


@dataclass(frozen=True, kw_only=True)
class BalanceGains:
    """δ_x = −sagittal · (e_x, ė_x, θ_y, θ̇_y), δ_y = −lateral · (e_y, ė_y, θ_x, θ̇_x), N per
    unit of each state."""

    sagittal: FloatArray
    lateral: FloatArray


def plane_model(
    *, mass_kg: float, inertia: float, height_m: float, gravity: float, sign: float
) -> tuple[FloatArray, FloatArray]:
    """(A, B) of one plane: state (e, ė, θ, θ̇), input δ; ``sign`` +1 sagittal, −1 lateral."""
    a = np.zeros((4, 4))
    a[0, 1] = 1.0
    a[2, 3] = 1.0
    a[3, 0] = sign * mass_kg * gravity / inertia
    b = np.array([[0.0], [1.0 / mass_kg], [0.0], [-sign * height_m / inertia]])
    return a, b


def lqr_gain(a: FloatArray, b: FloatArray, q: FloatArray, r: float) -> FloatArray:
    """K = R⁻¹ Bᵀ P with P the stabilising solution of the continuous Riccati equation."""
    from scipy.linalg import solve_continuous_are

    p = solve_continuous_are(a, b, q, np.array([[r]]))
    k: FloatArray = (b.T @ p / r).ravel()
    return k


def balance_gains(
    *,
    mass_kg: float,
    inertia_xx: float,
    inertia_yy: float,
    height_m: float,
    gravity: float,
    scales: BalanceScales | None = None,
) -> BalanceGains:
    """The LQR gains of both planes for a body of ``mass_kg`` whose CoM is ``height_m`` above
    its foot."""
    s = scales or BalanceScales()
    q = np.diag(
        [
            1.0 / s.com_m**2,
            1.0 / s.com_rate_m_s**2,
            1.0 / s.tilt_rad**2,
            1.0 / s.tilt_rate_rad_s**2,
        ]
    )
    r = 1.0 / (s.force_per_kg * mass_kg) ** 2
    out = []
    for sign, inertia in ((1.0, inertia_yy), (-1.0, inertia_xx)):
        a, b = plane_model(
            mass_kg=mass_kg, inertia=inertia, height_m=height_m, gravity=gravity, sign=sign
        )
        out.append(lqr_gain(a, b, q, r))
    return BalanceGains(sagittal=out[0], lateral=out[1])
