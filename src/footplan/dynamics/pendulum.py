"""Single-contact dynamics: the prismatic inverted pendulum (paper Eqs. 1–13, ``docs/method.md``
§3).

With a point mass, no moment about the CoM and stance CoP q = (x_f, y_f, z_f), the contact
force points from q through the CoM: f = M λ (p − q), λ > 0. On a surface segment
z = a x + b (z̈ = a ẍ, paper Eq. 8) this gives the linear, decoupled pair (Eqs. 10 and 13)

    ẍ = ω² (x − x_f),    ÿ = ω² (y − y_f),    ω² = g / (a·x_f + b − z_f),

where a·x_f + b − z_f is the height of the segment's line, extended to above the foot, over the
foot. It must be positive.
"""

from __future__ import annotations

from footplan.dynamics.surface import Segment
from footplan.errors import PendulumHeightError


def pendulum_height(segment: Segment, foot_x: float, foot_z: float) -> float:
    """a·x_f + b − z_f: height of the segment's line over the foot (``docs/method.md`` §3); on a
    blend, H_f: the height over the foot of the blend's parabola extended to it (§10)."""
    return segment.height(foot_x) - foot_z


def check_blend_height(
    segment: Segment, span: tuple[float, float], foot_x: float, foot_z: float, *, step: int
) -> float:
    """H_f of a blend, after checking that H(x) = H_f − (c/2)(x − x_f)², the height over the
    foot of the surface's tangent line at x, is positive over ``span`` (its least value is at
    an end of the span or at the point closest to the foot). :class:`PendulumHeightError`
    otherwise."""
    h_f = segment.height(foot_x) - foot_z  # (pendulum_height)
    c = segment.curvature
    x0, x1 = span
    h0, h1 = h_f - 0.5 * c * (x0 - foot_x) ** 2, h_f - 0.5 * c * (x1 - foot_x) ** 2
    least = h1 if h1 < h0 else h0  # (min: the first of equal values)
    if x0 < foot_x < x1:  # (the closest point inside the span: over the foot, H = H_f)
        least = h_f if h_f < least else least
    if least <= 0.0:
        raise PendulumHeightError(
            f"step {step}: over the CoM surface's blend {segment.number} (x in "
            f"[{segment.x_start:.4f}, {segment.x_end:.4f}] m) the tangent line passes "
            f"{least:.4f} m above the foot at x = {foot_x:.4f} m; the pendulum height must be "
            "positive",
            step=step,
            segment=segment.number,
            height=least,
            remedy=(
                f"raise that part of the CoM surface by at least {-least + 0.05:.4f} m, or "
                "widen the blend (com_surface.blend)"
            ),
        )
    return h_f


def omega_squared(
    segment: Segment, foot_x: float, foot_z: float, gravity: float, *, step: int
) -> float:
    """ω² = g / (a·x_f + b − z_f) of paper Eq. 10 for the foot of ``step`` on ``segment``.

    Raises :class:`PendulumHeightError` (naming the step and segment, with the lift of the
    segment that would make the height 5 cm) when the height is not positive.
    """
    height = pendulum_height(segment, foot_x, foot_z)
    if height <= 0.0:
        raise PendulumHeightError(
            f"step {step}: the CoM surface segment {segment.number} "
            f"(x in [{segment.x_start:.4f}, {segment.x_end:.4f}] m), extended over the foot at "
            f"x = {foot_x:.4f} m, is {height:.4f} m above it; the pendulum height must be positive",
            step=step,
            segment=segment.number,
            height=height,
            remedy=(
                f"raise that part of the CoM surface by at least {-height + 0.05:.4f} m "
                f"(to leave 5 cm), or lower foothold {step}"
            ),
        )
    return gravity / height
