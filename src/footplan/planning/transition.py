"""Sagittal step transitions: where and when the stance foot switches (``docs/method.md`` §5).

The forward phase curve of foot k leaves apex k with speed v_k; the backward curve of foot k+1
arrives at apex k+1 with v_{k+1}. Without dual support the foot switches where they cross,
x_k < x_sw < x_{k+1}:

    D(x) = ẋ_k(x)² − ẋ_{k+1}(x)² = σ_k + ω_k²(x − x_k)² − σ_{k+1} − ω_{k+1}²(x − x_{k+1})² = 0,

a quadratic on every interval where neither curve crosses a surface breakpoint. D is strictly
increasing in x (see :func:`d_range`), so the crossing is unique when it exists.

Remedies. Along each curve ẋ² = v² + (a function of the geometry only), because σ shifts by
(ω_i² − ω_{i+1}²) d_b² at each breakpoint independently of v. So D(x) = v_k² − v_{k+1}² + H(x)
with H fixed by footholds and surface, and a crossing exists iff v_{k+1}² − v_k² lies inside
(H(x_k), H(x_{k+1})). This gives the exact apex-velocity intervals reported when it does not:

    v_k² − (ẋ_{k+1}(x_k)² − v_{k+1}²)  <  v_{k+1}²  <  ẋ_k(x_{k+1})².
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import NamedTuple, Protocol, TypeVar

import numpy as np

from footplan.dynamics.exact_curve import CurvePiece, ExactCurve
from footplan.dynamics.moving_pivot import DualPhaseMotion
from footplan.dynamics.paper_curve import PaperCurve
from footplan.dynamics.stance_motion import StanceMotion
from footplan.errors import Interval, TransitionError, inside


@dataclass(frozen=True, kw_only=True)
class Switch:
    """Where the foot switches instantly: the crossing of the two phase curves at ``x`` with
    speed ``velocity``; ``out_time_s`` is its time relative to apex k (> 0), ``in_time_s`` its
    time relative to apex k+1 (< 0). Times relative to an apex are signed throughout footplan:
    positive after it, negative before."""

    x: float
    velocity: float
    out_time_s: float
    in_time_s: float

    @property
    def step_duration_s(self) -> float:
        """Apex k to apex k+1 with this switch."""
        return self.out_time_s - self.in_time_s


@dataclass(frozen=True, kw_only=True)
class Handover:
    """How support passes from foot k to foot k+1: foot k's single support ends at
    ``out_time_s`` (relative to apex k, > 0) in the state (``out_x``, ``out_velocity``); foot
    k+1's begins at ``in_time_s`` (relative to apex k+1, < 0) in (``in_x``, ``in_velocity``).
    ``dual`` is the dual-support motion between them (``None``: an instant switch, where the two
    states are the switch's)."""

    out_time_s: float
    out_x: float
    out_velocity: float
    in_time_s: float
    in_x: float
    in_velocity: float
    dual: DualPhaseMotion | None = None

    @classmethod
    def instant(cls, switch: Switch) -> Handover:
        return cls(
            out_time_s=switch.out_time_s,
            out_x=switch.x,
            out_velocity=switch.velocity,
            in_time_s=switch.in_time_s,
            in_x=switch.x,
            in_velocity=switch.velocity,
        )

    @property
    def dual_duration_s(self) -> float:
        """The length of the dual phase (0 for an instant switch)."""
        return 0.0 if self.dual is None else self.dual.duration

    @property
    def step_duration_s(self) -> float:
        """Apex k to apex k+1."""
        return self.out_time_s + self.dual_duration_s - self.in_time_s


class Spanned(Protocol):
    """A curve piece's x range."""

    @property
    def x_start(self) -> float: ...

    @property
    def x_end(self) -> float: ...


class LinePiece(Spanned, Protocol):
    """A curve piece on a line: its range, ω and σ (a :class:`CurvePiece`, or the auto
    widths' lean pieces, :mod:`footplan.planning.kinked_curves`)."""

    @property
    def omega(self) -> float: ...

    @property
    def orbital_energy(self) -> float: ...


P = TypeVar("P", bound=Spanned)


class Bracket(NamedTuple):
    """An interval [lo, hi] between consecutive cuts holding the sign change of D, and D at
    its ends (``d_lo`` < 0 ≤ ``d_hi``)."""

    lo: float
    hi: float
    d_lo: float
    d_hi: float


def piece_at(pieces: Sequence[P], x: float) -> P:
    """The first piece whose range holds x (the end pieces beyond the ends)."""
    for p in pieces:
        if p.x_start <= x <= p.x_end:
            return p
    return pieces[-1] if x > pieces[-1].x_end else pieces[0]


def cuts(pieces: Iterable[Spanned], x_low: float, x_high: float) -> list[float]:
    """x_low, every piece boundary strictly between, x_high: in order."""
    out = {x_low, x_high}
    for p in pieces:
        for xb in (p.x_start, p.x_end):
            if x_low < xb < x_high:
                out.add(xb)
    return sorted(out)


class Moving(Protocol):
    """A phase curve's speed at a position (an :class:`ExactCurve`, or the auto widths' lean
    ones)."""

    def velocity_at(self, x: float) -> float: ...


def sign_change(
    cut: Sequence[float], forward: Moving, backward: Moving, ends: tuple[float, float]
) -> Bracket:
    """The interval between consecutive ``cut`` points where the increasing D = ẋ_k² − ẋ_{k+1}²
    of the ``forward`` and ``backward`` curves changes sign, by bisection (``ends``: D at the
    first and last cut)."""
    i_lo, i_hi, (d_prev, d_next) = 0, len(cut) - 1, ends
    while i_hi - i_lo > 1:
        mid = (i_lo + i_hi) // 2
        d_mid = forward.velocity_at(cut[mid]) ** 2 - backward.velocity_at(cut[mid]) ** 2
        if d_mid < 0.0:
            i_lo, d_prev = mid, d_mid
        else:
            i_hi, d_next = mid, d_mid
    return Bracket(cut[i_lo], cut[i_hi], d_prev, d_next)


def _bracketed_root(gamma: float, beta: float, alpha: float, width: float) -> float:
    """The root u in [0, width] of α u² + β u + γ, given a sign change γ ≤ 0 ≤ D(width)."""
    if abs(alpha) * width <= 1e-12 * abs(beta):
        u = -gamma / beta if beta != 0.0 else 0.0
    else:
        disc = max(beta * beta - 4.0 * alpha * gamma, 0.0)
        q = -0.5 * (beta + math.copysign(math.sqrt(disc), beta))
        # the candidate nearer [0, width], the first on a tie
        u = q / alpha
        if q != 0.0:
            other = gamma / q
            if abs(other - min(max(other, 0.0), width)) < abs(u - min(max(u, 0.0), width)):
                u = other
    return min(max(u, 0.0), width)


def line_root(bracket: Bracket, pf: LinePiece, pb: LinePiece, feet: tuple[float, float]) -> float:
    """The root of D in ``bracket`` where both curves are on lines (``pf``, ``pb``; ``feet``:
    x_k, x_{k+1}): D(x) = σ_k + ω_k²(x − x_k)² − σ_{k+1} − ω_{k+1}²(x − x_{k+1})² is one
    quadratic there, solved in closed form and polished by two Newton steps on the exact D,
    kept inside the bracket."""
    lo, hi = bracket.lo, bracket.hi
    (xf, xb), sf, sb = feet, pf.orbital_energy, pb.orbital_energy
    wf2, wb2 = pf.omega**2, pb.omega**2
    x = lo + _bracketed_root(
        bracket.d_lo, 2.0 * wf2 * (lo - xf) - 2.0 * wb2 * (lo - xb), wf2 - wb2, hi - lo
    )
    for _ in range(2):
        slope = 2.0 * wf2 * (x - xf) - 2.0 * wb2 * (x - xb)
        if slope <= 0.0:
            break
        df, db = x - xf, x - xb
        x = min(max(x - (sf + wf2 * df * df - sb - wb2 * db * db) / slope, lo), hi)
    return x


def d_range(forward: ExactCurve, backward: ExactCurve) -> tuple[float, float]:
    """(min, max) of D over [x_k, x_{k+1}]: D(x_k) and D(x_{k+1}).

    D is strictly increasing: ẋ_k² grows with x − x_k > 0 and ẋ_{k+1}² shrinks as x approaches
    x_{k+1} (dẋ²/dx = 2λ(x − x_f) on every piece, λ > 0: ω² on a line, (g + cẋ²)/H on a
    blend). So the crossing, when it exists,
    is unique, and the extremes of D are at the two apexes.
    """
    xf, xb = forward.foot_x, backward.foot_x
    return (
        forward.anchor_velocity**2 - backward.velocity_at(xf) ** 2,
        forward.velocity_at(xb) ** 2 - backward.anchor_velocity**2,
    )


def find_switch_exact(
    forward: ExactCurve, backward: ExactCurve, *, step: int, next_apex_velocity: float
) -> Switch:
    """The crossing of D(x) = 0 in (x_k, x_{k+1}) (``docs/method.md`` §5).

    D is strictly increasing, so the piece boundaries of either curve are bisected for the
    interval holding the sign change. Where both curves are on lines D is one quadratic there,
    solved in closed form and polished by a bracketed Newton step; where one is on a blend D
    is explicit but not a quadratic, and its root is found by safeguarded Newton
    (:func:`_blend_root`).
    """
    d_low, d_high = d_range(forward, backward)
    if not d_low < 0.0 < d_high:
        raise transition_error(forward, backward, step=step, next_apex_velocity=next_apex_velocity)
    xf, xb = forward.foot_x, backward.foot_x
    cut = cuts(forward.pieces + backward.pieces, xf, xb)
    bracket = sign_change(cut, forward, backward, (d_low, d_high))
    mid = 0.5 * (bracket.lo + bracket.hi)
    pf, pb = piece_at(forward.pieces, mid), piece_at(backward.pieces, mid)
    if not (isinstance(pf, CurvePiece) and isinstance(pb, CurvePiece)):
        return _switch(forward, backward, _blend_root(forward, backward, bracket))
    return _switch(forward, backward, line_root(bracket, pf, pb, (xf, xb)))


def _switch(forward: StanceMotion, backward: StanceMotion, x: float) -> Switch:
    return Switch(
        x=x,
        velocity=forward.velocity_at(x),
        out_time_s=forward.time_at(x),
        in_time_s=backward.time_at(x),
    )


def _blend_root(forward: ExactCurve, backward: ExactCurve, bracket: Bracket) -> float:
    """The root of D(x) = ẋ_k² − ẋ_{k+1}² in ``bracket`` (D at its ends of opposite signs)
    where a curve is on a blend: D is explicit and increasing, dD/dx = 2(ẍ_k − ẍ_{k+1});
    safeguarded Newton (a bisection step whenever Newton would leave the bracket)."""
    lo, hi, d_lo, d_hi = bracket
    # the pieces over [lo, hi) (no boundary of either curve inside the bracket); at hi itself
    # the look-up's
    end, pf, pb = hi, forward.piece_at_x(lo), backward.piece_at_x(lo)
    x = lo - d_lo * (hi - lo) / (d_hi - d_lo) if d_hi != d_lo else 0.5 * (lo + hi)
    for _ in range(100):
        if x < end:
            (v_f, a_f), (v_b, a_b) = forward.motion_on(pf, x), backward.motion_on(pb, x)
        else:
            (v_f, a_f), (v_b, a_b) = forward.motion_at(x), backward.motion_at(x)
        d = v_f**2 - v_b**2
        if d == 0.0:
            return x
        if d < 0.0:
            lo = x
        else:
            hi = x
        slope = 2.0 * (a_f - a_b)
        tolerance = 1e-15 * (1.0 + abs(x))
        if slope > 0.0 and abs(d / slope) <= tolerance:
            return min(max(x - d / slope, lo), hi)  # converged (D is at its rounding here)
        nxt = x - d / slope if slope > 0.0 else 0.5 * (lo + hi)
        if not lo < nxt < hi:
            nxt = 0.5 * (lo + hi)
        if hi - lo <= tolerance:
            return nxt
        x = nxt
    return x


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
    return _switch(forward, backward, x)


def transition_error(
    forward: ExactCurve, backward: ExactCurve, *, step: int, next_apex_velocity: float
) -> TransitionError:
    """Explain why curves k and k+1 do not cross, with the apex-velocity intervals that work.

    Along each curve ẋ² = α v² + β (α > 0; α, β fixed by the geometry, ``docs/method.md`` §5,
    §10). With u_b(x_k) = α_b v_{k+1}² + β_b and u_f(x_{k+1}) = α_f v_k² + β_f, the curves
    cross iff v_k² < u_b(x_k) and u_f(x_{k+1}) > v_{k+1}², which bounds either speed given the
    other exactly.
    """
    x_low, x_high = forward.foot_x, backward.foot_x
    v_k, v_n = forward.anchor_velocity, next_apex_velocity
    alpha_b, beta_b = backward.affine_at(x_low)
    alpha_f, beta_f = forward.affine_at(x_high)
    next_low, next_high = (v_k * v_k - beta_b) / alpha_b, alpha_f * v_k * v_k + beta_f
    next_range = _sqrt_interval(next_low, next_high)
    this_range = _sqrt_interval((v_n * v_n - beta_f) / alpha_f, alpha_b * v_n * v_n + beta_b)
    _, d_max = d_range(forward, backward)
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
    # the ranges as printed: rounded inwards and cut to the schema's apex velocities
    field = "steps[].apex_velocity"
    shown = None if next_range is None else inside((next_range.low, next_range.high), field)
    if shown is not None:
        low, high = float(shown[0]), float(shown[1])
        suggested = min(max(math.sqrt(0.5 * (max(next_low, 0.0) + next_high)), low), high)
        fixes.append(
            f"steps[{step + 1}].apex_velocity in ({shown[0]}, {shown[1]}) m/s, e.g. "
            f"{min(max(float(f'{suggested:.4f}'), low), high):.4f}"
        )
    shown = None if this_range is None else inside((this_range.low, this_range.high), field)
    if shown is not None:
        fixes.append(f"steps[{step}].apex_velocity in ({shown[0]}, {shown[1]}) m/s")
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
