"""Sagittal step transitions: where and when the stance foot switches (SPEC §5).

The forward phase curve of foot k leaves apex k with speed v_k; the backward curve of foot k+1
arrives at apex k+1 with v_{k+1}. Without dual support the foot switches where they cross,
x_k < x_sw < x_{k+1}:

    D(x) = ẋ_k(x)² − ẋ_{k+1}(x)² = σ_k + ω_k²(x − x_k)² − σ_{k+1} − ω_{k+1}²(x − x_{k+1})² = 0,

a quadratic on every interval where neither curve crosses a surface breakpoint. footplan
takes the first crossing (smallest x) where D changes sign.

Remedies. Along each curve ẋ² = v² + (a function of the geometry only), because σ shifts by
(ω_i² − ω_{i+1}²) d_b² at each breakpoint independently of v. So D(x) = v_k² − v_{k+1}² + H(x)
with H fixed by footholds and surface, and a crossing exists iff v_{k+1}² − v_k² lies inside
(min H, max H). This gives the exact apex-velocity intervals reported when it does not.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

from footplan.errors import Interval, TransitionError
from footplan.exact_curve import CurvePiece, ExactCurve
from footplan.paper_curve import PaperCurve


@dataclass(frozen=True)
class Switch:
    """Where the foot switches: position, speed, and the times along both curves.

    ``time_after_apex`` is the time from apex k to the switch (> 0); ``time_before_apex`` the
    time from the switch to apex k+1 (> 0).
    """

    x: float
    velocity: float
    time_after_apex: float
    time_before_apex: float


def _piece_at(curve: ExactCurve, x: float) -> CurvePiece:
    for p in curve.pieces:
        if p.x_start <= x <= p.x_end:
            return p
    return curve.pieces[-1] if x > curve.pieces[-1].x_end else curve.pieces[0]


def _crossing_intervals(
    forward: ExactCurve, backward: ExactCurve, x_low: float, x_high: float
) -> list[tuple[float, float, CurvePiece, CurvePiece]]:
    cuts = {x_low, x_high}
    for p in forward.pieces + backward.pieces:
        for xb in (p.x_start, p.x_end):
            if x_low < xb < x_high:
                cuts.add(xb)
    xs = sorted(cuts)
    out = []
    for lo, hi in itertools.pairwise(xs):
        mid = 0.5 * (lo + hi)
        out.append((lo, hi, _piece_at(forward, mid), _piece_at(backward, mid)))
    return out


def _d(x: float, pf: CurvePiece, xf: float, pb: CurvePiece, xb: float) -> float:
    df, db = x - xf, x - xb
    return pf.orbital_energy + pf.omega**2 * df * df - pb.orbital_energy - pb.omega**2 * db * db


def _d_slope(x: float, pf: CurvePiece, xf: float, pb: CurvePiece, xb: float) -> float:
    return 2.0 * pf.omega**2 * (x - xf) - 2.0 * pb.omega**2 * (x - xb)


def _first_root(gamma: float, beta: float, alpha: float, width: float) -> float | None:
    """Smallest root u in (0, width] of α u² + β u + γ where the sign changes."""
    roots: list[float] = []
    if abs(alpha) * width * width <= 1e-14 * (abs(beta) * width + abs(gamma) + 1e-300):
        if beta != 0.0:
            roots.append(-gamma / beta)
    else:
        disc = beta * beta - 4.0 * alpha * gamma
        if disc > 0.0:
            q = -0.5 * (beta + math.copysign(math.sqrt(disc), beta))
            roots.extend([q / alpha] + ([gamma / q] if q != 0.0 else []))
    inside = sorted(u for u in roots if 0.0 < u <= width)
    return inside[0] if inside else None


def d_range(
    forward: ExactCurve, backward: ExactCurve, x_low: float, x_high: float
) -> tuple[float, float]:
    """(min, max) of D(x) over [x_low, x_high], exactly (ends and interior vertices)."""
    xf, xb = forward.foot_x, backward.foot_x
    values = []
    for lo, hi, pf, pb in _crossing_intervals(forward, backward, x_low, x_high):
        values += [_d(lo, pf, xf, pb, xb), _d(hi, pf, xf, pb, xb)]
        alpha = pf.omega**2 - pb.omega**2
        if alpha != 0.0:
            xv = (pf.omega**2 * xf - pb.omega**2 * xb) / alpha
            if lo < xv < hi:
                values.append(_d(xv, pf, xf, pb, xb))
    return min(values), max(values)


def find_switch_exact(
    forward: ExactCurve, backward: ExactCurve, *, step: int, next_apex_velocity: float
) -> Switch:
    """The first sign change of D(x) in (x_k, x_{k+1}), solved in closed form (SPEC §5.2)."""
    x_low, x_high = forward.foot_x, backward.foot_x
    xf, xb = forward.foot_x, backward.foot_x
    for lo, hi, pf, pb in _crossing_intervals(forward, backward, x_low, x_high):
        gamma = _d(lo, pf, xf, pb, xb)
        beta = _d_slope(lo, pf, xf, pb, xb)
        alpha = pf.omega**2 - pb.omega**2
        u = _first_root(gamma, beta, alpha, hi - lo)
        if u is None:
            continue
        x = lo + u
        for _ in range(2):  # Newton polish on the exact D
            slope = _d_slope(x, pf, xf, pb, xb)
            if slope == 0.0:
                break
            x = min(max(x - _d(x, pf, xf, pb, xb) / slope, lo), hi)
        if x >= x_high:
            break
        v = forward.velocity_at(x)
        return Switch(x, v, forward.time_at(x), -backward.time_at(x))
    raise transition_error(forward, backward, step=step, next_apex_velocity=next_apex_velocity)


def find_switch_paper(
    forward: PaperCurve,
    backward: PaperCurve,
    x_low: float,
    x_high: float,
) -> Switch | None:
    """First crossing of two sampled curves, by linear interpolation between nodes.

    This is how a phase-space integrator finds the switch: evaluate ẋ_k − ẋ_{k+1} on the forward
    curve's nodes, take the first sign change and interpolate linearly. Returns ``None`` when
    the sampled curves do not cross inside (x_low, x_high).
    """
    import numpy as np

    inside = (forward.x > x_low) & (forward.x < x_high)
    xs = np.concatenate(([x_low], forward.x[inside], [x_high]))
    diff = np.interp(xs, forward.x, forward.velocity) - np.interp(xs, backward.x, backward.velocity)
    sign_change = np.flatnonzero(np.signbit(diff[:-1]) != np.signbit(diff[1:]))
    if sign_change.size == 0:
        return None
    i = int(sign_change[0])
    x0, x1, d0, d1 = xs[i], xs[i + 1], diff[i], diff[i + 1]
    x = float(x0 - d0 * (x1 - x0) / (d1 - d0)) if d1 != d0 else float(x0)
    if not x_low < x < x_high:
        return None
    return Switch(x, forward.velocity_at(x), forward.time_at(x), -backward.time_at(x))


def transition_error(
    forward: ExactCurve, backward: ExactCurve, *, step: int, next_apex_velocity: float
) -> TransitionError:
    """Explain why curves k and k+1 do not cross, with the apex-velocity intervals that work."""
    x_low, x_high = forward.foot_x, backward.foot_x
    v_k, v_n = forward.anchor_velocity, next_apex_velocity
    d_min, d_max = d_range(forward, backward, x_low, x_high)
    c = v_k * v_k - v_n * v_n
    h_min, h_max = d_min - c, d_max - c
    # crossing iff v_{k+1}² − v_k² ∈ (h_min, h_max), and v > 0
    next_range = _sqrt_interval(v_k * v_k + h_min, v_k * v_k + h_max)
    this_range = _sqrt_interval(v_n * v_n - h_max, v_n * v_n - h_min)
    too_slow = d_max <= 0.0
    reason = "too_slow" if too_slow else "too_fast"
    if too_slow:
        why = (
            f"the CoM leaving apex {step} at {v_k:.4f} m/s is slower, everywhere between "
            f"x = {x_low:.4f} and {x_high:.4f} m, than it must be to reach apex {step + 1} at "
            f"{v_n:.4f} m/s: it would stop and fall back before foot {step + 1}"
        )
    else:
        why = (
            f"the CoM leaving apex {step} at {v_k:.4f} m/s is faster, everywhere between "
            f"x = {x_low:.4f} and {x_high:.4f} m, than the curve through apex {step + 1} at "
            f"{v_n:.4f} m/s: it would pass foot {step + 1} too fast wherever it switched"
        )
    fixes = []
    if next_range is not None:
        fixes.append(
            f"steps[{step + 1}].apex_velocity in ({next_range.low:.4f}, {next_range.high:.4f}) "
            f"m/s, e.g. {_suggest(v_k, h_min, h_max):.4f}"
        )
    if this_range is not None:
        fixes.append(
            f"steps[{step}].apex_velocity in ({this_range.low:.4f}, {this_range.high:.4f}) m/s"
        )
    remedy = " or ".join(fixes) if fixes else "move the footholds or reshape the CoM surface"
    return TransitionError(
        f"transition {step} → {step + 1}: the phase curves do not cross: {why}",
        step=step,
        reason=reason,
        next_apex_velocity_range=next_range,
        apex_velocity_range=this_range,
        remedy=remedy,
    )


def _sqrt_interval(low_sq: float, high_sq: float) -> Interval | None:
    if high_sq <= 0.0 or high_sq <= low_sq:
        return None
    return Interval(math.sqrt(max(low_sq, 0.0)), math.sqrt(high_sq))


def _suggest(v_k: float, h_min: float, h_max: float) -> float:
    """A v_{k+1} whose crossing lies well inside the step: the middle of the v² interval."""
    low = max(v_k * v_k + h_min, 0.0)
    return math.sqrt(0.5 * (low + v_k * v_k + h_max))
