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
    """a·x_f + b − z_f: height of the segment's line over the foot (``docs/method.md`` §3)."""
    return segment.slope * foot_x + segment.intercept - foot_z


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
