"""Exact phase curves of the pendulum over one stance foot (``docs/method.md`` §3–4, §10).

A curve is the motion of the CoM over one stance foot at x_f, anchored at a known state
(x_a, ẋ_a) at time 0 and swept left and right over [x_low, x_high]. It is cut into pieces, one
per surface piece. On a line, ω is constant and

    orbital energy   σ = ẋ² − ω² (x − x_f)²                      (constant on a piece)
    position         x(τ) − x_f = (x₀ − x_f) cosh ωτ + (ẋ₀/ω) sinh ωτ
    time             τ = ln((ω(x₁ − x_f) + ẋ₁) / (ω(x₀ − x_f) + ẋ₀)) / ω.

On a blend (h'' = c) the invariant K = (ẋ² + g/c)·H² gives ẋ(x) explicitly, and time and the
lateral transfer come from :mod:`footplan.dynamics.blend_profile` (spectral, ~1e-13). At a
piece boundary x and ẋ are continuous. Along every curve ẋ² = α(x)·v² + β(x) with v the anchor
speed and α > 0, β depending on the geometry only (:meth:`ExactCurve.affine_at`): the exact
apex-velocity remedies of ``docs/method.md`` §5 rest on it.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from footplan.dynamics.blend_profile import (
    BlendDynamics,
    BlendProfile,
    build_profiles,
    prepare_transfers,
)
from footplan.dynamics.lazy import lazy
from footplan.dynamics.pendulum import check_blend_height, omega_squared, pendulum_height
from footplan.dynamics.surface import ComSurface, Segment
from footplan.errors import InfeasiblePlanError

FloatArray = NDArray[np.float64]
Matrix2 = tuple[float, float, float, float]


class CurvePiece(NamedTuple):
    """The curve over one line of the surface: x in [x_start, x_end], times relative to the
    anchor; ẋ² = ``alpha_start``·v² + ``beta_start`` at x_start (v: the anchor speed)."""

    segment: int
    x_start: float
    x_end: float
    velocity_start: float
    velocity_end: float
    time_start: float
    time_end: float
    omega: float
    orbital_energy: float
    alpha_start: float = 1.0
    beta_start: float = 0.0


class BlendPiece(NamedTuple):
    """The curve over (part of) one blend: the fields of :class:`CurvePiece` but ω and σ, the
    blend's ``dynamics`` (referenced at x_start) and its time/lateral ``profile``, which may
    cover more than this piece; ``profile_offset`` is the profile's time at x_start."""

    segment: int
    x_start: float
    x_end: float
    velocity_start: float
    velocity_end: float
    time_start: float
    time_end: float
    dynamics: BlendDynamics
    profile: BlendProfile
    profile_offset: float
    alpha_start: float = 1.0
    beta_start: float = 0.0

    def time_at(self, x: FloatArray | float) -> FloatArray:
        return np.asarray(self.time_start + self.profile.time_at(x) - self.profile_offset)

    def x_at_time(self, t: FloatArray | float) -> FloatArray:
        return self.profile.x_at_time(
            np.asarray(t, dtype=float) - self.time_start + self.profile_offset
        )

    def x_at(self, t: float) -> float:
        """x at one time (relative to the curve's anchor); the piece's ends exactly."""
        if t == self.time_start:
            return self.x_start
        if t == self.time_end:
            return self.x_end
        return self.profile.x_at(t - self.time_start + self.profile_offset)

    def transfer_from_start(self, x: float) -> Matrix2:
        """The profile's lateral transfer Φ(x) from its x_low."""
        return self.profile.transfer_at_x(x)

    @property
    def time_shift(self) -> float:
        """The curve's time minus the profile's: t = profile time + time_shift."""
        return self.time_start - self.profile_offset


Piece = CurvePiece | BlendPiece


def hyperbolic_time(omega: float, start: tuple[float, float], end: tuple[float, float]) -> float:
    """Time from ``start`` = (d0, v0) to ``end`` = (d1, v1) on ẍ = ω² d, d = x − x_f
    (``docs/method.md`` §3).

    d(τ) = A e^{ωτ} + B e^{−ωτ}, so ωd + ẋ = 2ωA e^{ωτ} and ωd − ẋ = 2ωB e^{−ωτ}. The branch
    whose values are farther from zero is used, which keeps the log well conditioned both when
    the CoM moves away from the foot and when it approaches it.
    """
    (d0, v0), (d1, v1) = start, end
    p0, p1 = omega * d0 + v0, omega * d1 + v1
    m0, m1 = omega * d0 - v0, omega * d1 - v1
    if min(abs(p0), abs(p1)) >= min(abs(m0), abs(m1)):
        return math.log(p1 / p0) / omega
    return -math.log(m1 / m0) / omega


def propagate(omega: float, d0: float, v0: float, tau: float) -> tuple[float, float]:
    """State (d, ḋ) after τ on ẍ = ω² d: the cosh/sinh closed form of ``docs/method.md`` §3."""
    c, s = math.cosh(omega * tau), math.sinh(omega * tau)
    return d0 * c + v0 / omega * s, d0 * omega * s + v0 * c


def transfer_matrix(omega: float, tau: float) -> Matrix2:
    """Φ(τ) with (d, ḋ)(τ) = Φ (d, ḋ)(0), row-major (Φ11, Φ12, Φ21, Φ22)."""
    c, s = math.cosh(omega * tau), math.sinh(omega * tau)
    return c, s / omega, omega * s, c


def compose(second: Matrix2, first: Matrix2) -> Matrix2:
    """second · first for 2×2 row-major matrices."""
    a11, a12, a21, a22 = second
    b11, b12, b21, b22 = first
    return (
        a11 * b11 + a12 * b21,
        a11 * b12 + a12 * b22,
        a21 * b11 + a22 * b21,
        a21 * b12 + a22 * b22,
    )


IDENTITY: Matrix2 = (1.0, 0.0, 0.0, 1.0)
_TRANSFER_MEMO = 32  # blend-piece spans a curve remembers (a plan asks about a few)


def _blend_transfer(piece: BlendPiece, x_a: float, x_b: float) -> Matrix2:
    """Φ from x_a to x_b within a blend piece: Φ(x_b) Φ(x_a)⁻¹ of its profile (Φ(x_b) itself
    when x_a is the profile's start, where Φ is the identity: its first node's, set so)."""
    if x_a == piece.profile.x_low:
        return piece.transfer_from_start(x_b)
    start = piece.transfer_from_start(x_a)
    if start == IDENTITY:
        return piece.transfer_from_start(x_b)
    a11, a12, a21, a22 = start
    det = a11 * a22 - a12 * a21
    return compose(piece.transfer_from_start(x_b), (a22 / det, -a12 / det, -a21 / det, a11 / det))


@dataclass(frozen=True, kw_only=True)
class ExactCurve:
    """CoM motion over stance foot (foot_x, foot_z), piecewise exact.

    Time 0 is the anchor (the apex when the anchor is x_f); pieces are ordered by x and so by
    time. ``step`` is the index of the stance step, used in error messages.
    """

    step: int
    foot_x: float
    foot_z: float
    anchor_x: float
    anchor_velocity: float
    pieces: tuple[Piece, ...]

    @property
    def x_low(self) -> float:
        return self.pieces[0].x_start

    @property
    def x_high(self) -> float:
        return self.pieces[-1].x_end

    @property
    def time_low(self) -> float:
        return self.pieces[0].time_start

    @property
    def time_high(self) -> float:
        return self.pieces[-1].time_end

    @property
    def has_blends(self) -> bool:
        return any(isinstance(p, BlendPiece) for p in self.pieces)

    @lazy
    def _x_starts(self) -> list[float]:
        return [p.x_start for p in self.pieces]

    @lazy
    def _time_starts(self) -> list[float]:
        return [p.time_start for p in self.pieces]

    def piece_at_x(self, x: float) -> Piece:
        """The piece holding x (the one starting there at a boundary; the end pieces beyond
        the ends)."""
        i = bisect.bisect_right(self._x_starts, x) - 1
        return self.pieces[i if i > 0 else 0]

    def _piece_at_time(self, t: float) -> Piece:
        i = bisect.bisect_right(self._time_starts, t) - 1
        return self.pieces[i if i > 0 else 0]

    def restricted(self, x_low: float, x_high: float) -> ExactCurve:
        """The same motion over [x_low, x_high] ⊂ [self.x_low, self.x_high] (pieces cut)."""
        pieces: list[Piece] = []
        for p in self.pieces:  # (max and min as comparisons: the first of equal values)
            x0, x1 = p.x_start, p.x_end
            lo, hi = x0 if x0 >= x_low else x_low, x1 if x1 <= x_high else x_high
            if hi <= lo and not (lo == hi == x_low == x_high):
                continue
            starts, ends = lo == x0, hi == x1
            if starts and ends and isinstance(p, CurvePiece):
                pieces.append(p)  # (a whole line piece: unchanged)
                continue
            v0 = p.velocity_start if starts else self.velocity_at(lo)
            v1 = p.velocity_end if ends else self.velocity_at(hi)
            t1 = p.time_end if ends else self.time_at(hi)
            alpha, beta = (p.alpha_start, p.beta_start) if starts else self.affine_at(lo)
            if isinstance(p, CurvePiece):
                t0 = p.time_start if starts else self.time_at(lo)
                cut = (p.omega, p.orbital_energy, alpha, beta)
                pieces.append(CurvePiece(p.segment, lo, hi, v0, v1, t0, t1, *cut))
                continue
            # a blend piece keeps its profile, re-referenced at its new start: time_at(lo) is
            # p's own, p.time_start + its profile's time − offset
            lo_time = p.profile.time_at_x(lo)
            t0 = p.time_start if starts else p.time_start + lo_time - p.profile_offset
            dyn = p.dynamics
            if not starts:
                dyn = BlendDynamics(dyn[0], dyn[1], dyn[2], dyn[3], lo, v0 * v0)
            cut_b = (dyn, p.profile, lo_time, alpha, beta)
            pieces.append(BlendPiece(p.segment, lo, hi, v0, v1, t0, t1, *cut_b))
        return _curve_like(self, tuple(pieces))

    def velocity_at(self, x: float) -> float:
        """ẋ at position x: √(σ + ω²(x − x_f)²) on a line, from K on a blend."""
        p = self.piece_at_x(x)
        if isinstance(p, BlendPiece):
            return p.dynamics.scalar_speed(x)
        d = x - self.foot_x
        v_sq = p.orbital_energy + p.omega * p.omega * d * d
        return math.sqrt(v_sq) if v_sq > 0.0 else 0.0

    def acceleration_at(self, x: float) -> float:
        """ẍ at position x: ω² (x − x_f) on a line, d (g + c ẋ²)/H on a blend."""
        p = self.piece_at_x(x)
        if isinstance(p, BlendPiece):
            return p.dynamics.scalar_acceleration(x)
        return p.omega * p.omega * (x - self.foot_x)

    def motion_at(self, x: float) -> tuple[float, float]:
        """(ẋ, ẍ) at position x: :meth:`velocity_at` and :meth:`acceleration_at` at once."""
        return self.motion_on(self.piece_at_x(x), x)

    def motion_on(self, p: Piece, x: float) -> tuple[float, float]:
        """:meth:`motion_at` on the piece ``p`` that holds x (:meth:`piece_at_x`), without the
        look-up: a root search within one piece asks many times."""
        if isinstance(p, BlendPiece):
            return p.dynamics.scalar_motion(x)
        d = x - self.foot_x
        w2 = p.omega * p.omega
        v_sq = p.orbital_energy + w2 * d * d
        return math.sqrt(v_sq) if v_sq > 0.0 else 0.0, w2 * d

    def affine_at(self, x: float) -> tuple[float, float]:
        """(α, β) with ẋ(x)² = α v² + β, v the anchor speed: α > 0 and β depend only on the
        geometry (foot, surface), not on v."""
        p = self.piece_at_x(x)
        if isinstance(p, BlendPiece):
            a, b = p.dynamics.scalar_affine(x)  # (referenced at the piece's start)
            return a * p.alpha_start, a * p.beta_start + b
        d, d0 = x - self.foot_x, p.x_start - self.foot_x
        return p.alpha_start, p.beta_start + p.omega * p.omega * (d * d - d0 * d0)

    def time_at(self, x: float) -> float:
        """Time (relative to the anchor) at which the CoM is at x."""
        p = self.piece_at_x(x)
        if isinstance(p, BlendPiece):
            return p.time_start + p.profile.time_at_x(x) - p.profile_offset
        return p.time_start + hyperbolic_time(
            p.omega,
            (p.x_start - self.foot_x, p.velocity_start),
            (x - self.foot_x, self.velocity_at(x)),
        )

    def state_at_time(self, t: float) -> tuple[float, float]:
        """(x, ẋ) at one time (relative to the anchor), in plain floats."""
        p = self._piece_at_time(t)
        if isinstance(p, BlendPiece):
            x = p.profile.x_at(t - p.time_start + p.profile_offset)
            return x, p.dynamics.scalar_speed(x)
        d, v = propagate(p.omega, p.x_start - self.foot_x, p.velocity_start, t - p.time_start)
        return self.foot_x + d, v

    def _time_index(self, times: FloatArray) -> NDArray[np.intp]:
        starts = np.array(self._time_starts)
        return np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(self.pieces) - 1)

    def state_at(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(x, ẋ, ẍ) at the given times (relative to the anchor), vectorised per piece."""
        times = np.asarray(times, dtype=float)
        x = np.empty_like(times)
        v = np.empty_like(times)
        a = np.empty_like(times)
        idx = self._time_index(times)
        for i, p in enumerate(self.pieces):
            mask = idx == i
            if not mask.any():
                continue
            if isinstance(p, BlendPiece):
                xs = p.x_at_time(times[mask])
                x[mask] = xs
                v[mask] = np.sqrt(np.maximum(p.dynamics.speed_squared(xs), 0.0))
                a[mask] = p.dynamics.acceleration(xs)
                continue
            tau = times[mask] - p.time_start
            c, s = np.cosh(p.omega * tau), np.sinh(p.omega * tau)
            d0 = p.x_start - self.foot_x
            d = d0 * c + p.velocity_start / p.omega * s
            x[mask] = self.foot_x + d
            v[mask] = d0 * p.omega * s + p.velocity_start * c
            a[mask] = p.omega * p.omega * d
        return x, v, a

    def lam_at(self, times: FloatArray) -> FloatArray:
        """λ of the pendulum at each time: ω² on a line, (g + c ẋ²)/H on a blend."""
        times = np.asarray(times, dtype=float)
        out = np.empty_like(times)
        idx = self._time_index(times)
        for i, p in enumerate(self.pieces):
            mask = idx == i
            if not mask.any():
                continue
            if isinstance(p, BlendPiece):
                out[mask] = p.dynamics.lam(p.x_at_time(times[mask]))
            else:
                out[mask] = p.omega * p.omega
        return out

    def _spans(self, t_from: float, t_to: float) -> list[tuple[Piece, float, float]]:
        """(piece, start, end) of the pieces overlapping [t_from, t_to], in time."""
        out = []
        for p in self.pieces:  # (max and min as comparisons: the first of equal values)
            t0, t1 = p.time_start, p.time_end
            lo, hi = t_from if t_from > t0 else t0, t_to if t_to < t1 else t1
            if hi > lo:
                out.append((p, lo, hi))
        return out

    @lazy
    def _blend_transfers(self) -> dict[tuple[float, float], Matrix2]:
        """Φ over (t_a, t_b) within a blend piece, remembered: :meth:`lateral_speed_peak`
        crosses the pieces :meth:`lateral_transfer` crossed (pieces are disjoint in time, so
        the span names its piece). At most :data:`_TRANSFER_MEMO` spans: a curve kept across
        replans is asked about new spans each time."""
        return {}

    def _transfer(self, p: Piece, t_a: float, t_b: float) -> Matrix2:
        if isinstance(p, BlendPiece):
            memo = self._blend_transfers
            found = memo.get((t_a, t_b))
            if found is None:
                found = _blend_transfer(p, p.x_at(t_a), p.x_at(t_b))
                if len(memo) < _TRANSFER_MEMO:
                    memo[t_a, t_b] = found
            return found
        return transfer_matrix(p.omega, t_b - t_a)

    def lateral_transfer(self, t_from: float, t_to: float) -> Matrix2:
        """Φ mapping the lateral state (y − y_f, ẏ) from t_from to t_to (paper Eq. 13)."""
        phi = IDENTITY
        for p, lo, hi in self._spans(t_from, t_to):
            phi = compose(self._transfer(p, lo, hi), phi)
        return phi

    def lateral_state_at(
        self, e0: float, ve0: float, t_from: float, times: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Lateral (e, ė, ë) with e = y − y_f at ``times``, starting from (e0, ė0) at t_from."""
        times = np.asarray(times, dtype=float)
        e = np.empty_like(times)
        ve = np.empty_like(times)
        ae = np.empty_like(times)
        d, vd = e0, ve0
        first = True
        last = self.pieces[-1]
        for p in self.pieces:
            if p.time_end <= t_from and p is not last:
                continue
            lo = max(p.time_start, t_from)
            # times just outside the range (rounding at a phase boundary) are extrapolated
            after = (times >= lo) | first
            mask = after & ((times < p.time_end) | (p is last))
            first = False
            if isinstance(p, BlendPiece):
                x_lo = p.x_at(lo)
                if mask.any():
                    xs = p.x_at_time(np.clip(times[mask], p.time_start, p.time_end))
                    phi = p.profile.transfer(np.concatenate(([x_lo], xs)))
                    inv = np.linalg.inv(phi[0])
                    state = np.einsum("nij,jk,k->ni", phi[1:], inv, np.array([d, vd]))
                    e[mask], ve[mask] = state[:, 0], state[:, 1]
                    ae[mask] = p.dynamics.lam(xs) * state[:, 0]
                d, vd = _apply(_blend_transfer(p, x_lo, p.x_end), d, vd)
                continue
            if mask.any():
                tau = times[mask] - lo
                c, s = np.cosh(p.omega * tau), np.sinh(p.omega * tau)
                e[mask] = d * c + vd / p.omega * s
                ve[mask] = d * p.omega * s + vd * c
                ae[mask] = p.omega * p.omega * e[mask]
            d, vd = propagate(p.omega, d, vd, p.time_end - lo)
        return e, ve, ae

    def lateral_speed_peak(
        self, e0: float, ve0: float, t_from: float, t_to: float
    ) -> tuple[float, float]:
        """(max |ẏ|, time of it) over [t_from, t_to], exactly: at a piece end.

        On every piece ë = λe with λ > 0, so d|ė|/dt = sign(ė)·λe: an interior extremum of |ė|
        is where e = 0 (or ė = 0), and there d²|ė|/dt² = λ|ė| ≥ 0 (λ is smooth inside a
        piece) — a minimum. |ė| is largest at the ends of the pieces.
        """
        best, best_t = abs(ve0), t_from
        d, vd = e0, ve0
        for p, lo, hi in self._spans(t_from, t_to):
            d, vd = _apply(self._transfer(p, lo, hi), d, vd)
            if abs(vd) > best:
                best, best_t = abs(vd), hi
        return best, best_t


def _apply(phi: Matrix2, e: float, ve: float) -> tuple[float, float]:
    return phi[0] * e + phi[1] * ve, phi[2] * e + phi[3] * ve


@dataclass(frozen=True)
class CurveRequest:
    """A curve to build: the stance foot of ``step`` at (foot_x, foot_z), the anchor state
    (anchor_x, anchor_velocity) at time 0, and the x range [x_low, x_high] to sweep."""

    step: int
    foot_x: float
    foot_z: float
    anchor_x: float
    anchor_velocity: float
    x_low: float
    x_high: float


def build_exact_curve(
    surface: ComSurface,
    *,
    step: int,
    foot_x: float,
    foot_z: float,
    gravity: float,
    anchor_x: float,
    anchor_velocity: float,
    x_low: float,
    x_high: float,
) -> ExactCurve:
    """One curve (:func:`build_exact_curves`)."""
    request = CurveRequest(step, foot_x, foot_z, anchor_x, anchor_velocity, x_low, x_high)
    return build_exact_curves(surface, [request], gravity=gravity)[0]


def build_exact_curves(
    surface: ComSurface, requests: Sequence[CurveRequest], *, gravity: float
) -> list[ExactCurve]:
    """Sweep the exact forms from each anchor to x_low and to x_high (``docs/method.md`` §3,
    §10); the blend pieces' time profiles of all curves are built together.

    Raises :class:`PendulumHeightError` for a piece whose surface is not above the foot and
    :class:`InfeasiblePlanError` if ẋ would reach zero inside [x_low, x_high].
    """
    drafts = [_sweep(surface, r, gravity) for r in requests]
    profiles = iter(build_profiles([q for d in drafts for q in d.wanted]))
    out = []
    for req, (right, left, _) in zip(requests, drafts, strict=True):
        pieces_r = _timed(right, profiles, forward=True)
        pieces_l = _timed(left, profiles, forward=False)
        pieces = tuple(reversed(pieces_l)) + tuple(pieces_r)
        if not pieces:
            raise ValueError("a curve needs a non-empty x range")
        out.append(_curve_like(req, pieces))
    return out


def _curve_like(like: CurveRequest | ExactCurve, pieces: tuple[Piece, ...]) -> ExactCurve:
    """The curve over ``pieces`` of the stance foot and anchor of ``like`` (a request; or a
    curve: that curve with other pieces, as :func:`dataclasses.replace` without its cost)."""
    return ExactCurve(
        step=like.step,
        foot_x=like.foot_x,
        foot_z=like.foot_z,
        anchor_x=like.anchor_x,
        anchor_velocity=like.anchor_velocity,
        pieces=pieces,
    )


class _BlendDraft(NamedTuple):
    """A swept blend piece before its time profile is built over [``x_low``, ``x_high``]; it
    is its own profile request (:class:`ProfileRequest`'s fields first, so
    :func:`build_profiles` reads it as one; a named tuple: a plan sweeps a few hundred)."""

    dynamics: BlendDynamics
    x_low: float
    x_high: float
    segment: Segment
    velocity_start: float
    velocity_end: float
    alpha_start: float
    beta_start: float


# a swept piece: a line (times relative to the previous piece's end) or a blend (times pending)
_Draft = CurvePiece | _BlendDraft


class _Swept(NamedTuple):
    """A curve's swept pieces ``right`` and ``left`` of its anchor, each from the anchor
    outwards, and its blend drafts in that order (the profiles they want)."""

    right: list[_Draft]
    left: list[_Draft]
    wanted: list[_BlendDraft]


def _sweep(surface: ComSurface, req: CurveRequest, gravity: float) -> _Swept:
    right: list[_Draft] = []
    left: list[_Draft] = []
    wanted: list[_BlendDraft] = []
    fx, fz, step = req.foot_x, req.foot_z, req.step
    if req.x_high > req.anchor_x:
        v, alpha, beta = req.anchor_velocity, 1.0, 0.0
        for seg, x0, x1 in surface.spans(req.anchor_x, req.x_high):
            d0, d1 = x0 - fx, x1 - fx
            if seg.curvature != 0.0:
                height = check_blend_height(seg, (x0, x1), fx, fz, step=step)
                dyn = BlendDynamics(seg.curvature, fx, height, gravity, x0, v * v)
                a, b = _check_moving(dyn, (x0, x1), step, v, forward=True)
                v1 = math.sqrt(a * dyn.u_ref + b)
                draft = _BlendDraft(dyn, x0, x1, seg, v, v1, alpha, beta)
                right.append(draft)
                wanted.append(draft)
                v, alpha, beta = v1, a * alpha, a * beta + b
                continue
            w2 = omega_squared(seg, fx, fz, gravity, step=step)
            w = math.sqrt(w2)
            sigma = v * v - w2 * d0 * d0
            if sigma + w2 * closest_square(d0, d1) <= 0.0:
                raise _stop_error(step, fx, x0, v, w2=w2, sigma=sigma, forward=True)
            v1 = math.sqrt(sigma + w2 * d1 * d1)
            dt = hyperbolic_time(w, (d0, v), (d1, v1))
            right.append(CurvePiece(seg.number, x0, x1, v, v1, 0.0, dt, w, sigma, alpha, beta))
            v, beta = v1, beta + w2 * (d1 * d1 - d0 * d0)
    if req.x_low < req.anchor_x:
        v, alpha, beta = req.anchor_velocity, 1.0, 0.0
        for seg, x0, x1 in reversed(surface.spans(req.x_low, req.anchor_x)):
            d0, d1 = x0 - fx, x1 - fx
            if seg.curvature != 0.0:
                height = check_blend_height(seg, (x0, x1), fx, fz, step=step)
                dyn_end = BlendDynamics(seg.curvature, fx, height, gravity, x1, v * v)
                a, b = _check_moving(
                    dyn_end, (x0, x1), step, v, forward=False
                )  # u(x0) = a u(x1) + b
                v0 = math.sqrt(a * dyn_end.u_ref + b)
                alpha, beta = a * alpha, a * beta + b
                dyn = BlendDynamics(seg.curvature, fx, height, gravity, x0, v0 * v0)
                draft = _BlendDraft(dyn, x0, x1, seg, v0, v, alpha, beta)
                left.append(draft)
                wanted.append(draft)
                v = v0
                continue
            w2 = omega_squared(seg, fx, fz, gravity, step=step)
            w = math.sqrt(w2)
            sigma = v * v - w2 * d1 * d1
            if sigma + w2 * closest_square(d0, d1) <= 0.0:
                raise _stop_error(step, fx, x1, v, w2=w2, sigma=sigma, forward=False)
            v0 = math.sqrt(sigma + w2 * d0 * d0)
            dt = hyperbolic_time(w, (d0, v0), (d1, v))
            beta = beta + w2 * (d0 * d0 - d1 * d1)
            left.append(CurvePiece(seg.number, x0, x1, v0, v, -dt, 0.0, w, sigma, alpha, beta))
            v = v0
    return _Swept(right, left, wanted)


def _timed(drafts: list[_Draft], profiles: Iterator[BlendProfile], *, forward: bool) -> list[Piece]:
    """The swept pieces with their times: forward from 0 (right of the anchor), backward to 0
    (left of it); ``profiles`` yields the blend profiles in sweep order."""
    out: list[Piece] = []
    t = 0.0
    for d in drafts:
        if isinstance(d, CurvePiece):
            if t == 0.0:  # (the draft's own times are these)
                out.append(d)
                t0, t1 = d.time_start, d.time_end
            else:
                dt = d.time_end - d.time_start
                t0, t1 = (t, t + dt) if forward else (t - dt, t)
                # (positional: the fields in order, the times replaced)
                out.append(
                    CurvePiece(d[0], d[1], d[2], d[3], d[4], t0, t1, d[7], d[8], d[9], d[10])
                )
        else:
            dyn, x0, x1, seg, v0, v1, alpha, beta = d  # (one unpacking, not eight look-ups)
            prof = next(profiles)
            dt = prof.duration_s
            t0, t1 = (t, t + dt) if forward else (t - dt, t)
            out.append(BlendPiece(seg.number, x0, x1, v0, v1, t0, t1, dyn, prof, 0.0, alpha, beta))
        t = t1 if forward else t0
    return out


def _check_moving(
    dyn: BlendDynamics, span: tuple[float, float], step: int, v: float, *, forward: bool
) -> tuple[float, float]:
    """ẋ² > 0 over the span: u is smallest where H is largest (c > 0) or smallest (c < 0) —
    in both cases at the point of the span closest to the foot. Returns the affine form
    (:meth:`BlendDynamics.scalar_affine`) at the end the sweep goes to (x1 forward, else x0)."""
    x0, x1 = span
    foot, x_ref, u_ref = dyn.foot_x, dyn.x_ref, dyn.u_ref
    # (at the reference end u is u_ref itself; the closest point is mostly an end)
    a0, b0 = (1.0, 0.0) if forward and x0 == x_ref else dyn.scalar_affine(x0)
    a1, b1 = (1.0, 0.0) if not forward and x1 == x_ref else dyn.scalar_affine(x1)
    u, u1 = a0 * u_ref + b0, a1 * u_ref + b1
    u = u1 if u1 < u else u  # (min: the first of equal values)
    if x0 < foot < x1:  # (the closest point inside the span: the foot)
        ac, bc = dyn.scalar_affine(foot)
        u_c = ac * u_ref + bc
        u = u_c if u_c < u else u
    if u <= 0.0:
        closest = min(max(foot, x0), x1)
        where = "after" if forward else "before"
        x_from = x0 if forward else x1
        raise InfeasiblePlanError(
            f"step {step}: the CoM stops on the CoM surface's blend near x = {closest:.4f} m "
            f"{where} x = {x_from:.4f} m (ẋ = {v:.4f} m/s there) and falls back over foot {step}",
            step=step,
            remedy="raise the apex velocity of this step or flatten the CoM surface near it",
        )
    return (a1, b1) if forward else (a0, b0)


def join_exact_curves(left: ExactCurve, right: ExactCurve) -> ExactCurve:
    """Concatenate the curve of a foot up to its apex with the one after it (same anchor)."""
    return _curve_like(left, left.pieces + right.pieces)


def prepare_lateral(curves: Sequence[ExactCurve]) -> None:
    """Solve the lateral transfer of every blend piece of ``curves`` in one stacked solve."""
    prepare_transfers([p.profile for c in curves for p in c.pieces if isinstance(p, BlendPiece)])


def closest_square(d0: float, d1: float) -> float:
    """min (x − x_f)² over a piece from d0 to d1: where ẋ² = σ + ω² d² is smallest."""
    return 0.0 if d0 * d1 <= 0.0 else min(d0 * d0, d1 * d1)


def _stop_error(
    step: int, foot_x: float, x_from: float, v: float, *, w2: float, sigma: float, forward: bool
) -> InfeasiblePlanError:
    # σ < 0 here: ẋ = 0 where (x − x_f)² = −σ/ω².
    stop_x = foot_x + math.copysign(math.sqrt(-sigma / w2), x_from - foot_x)
    where = "after" if forward else "before"
    return InfeasiblePlanError(
        f"step {step}: the CoM stops at x = {stop_x:.4f} m {where} x = {x_from:.4f} m "
        f"(ẋ = {v:.4f} m/s there) and falls back over foot {step}",
        step=step,
        remedy="raise the apex velocity of this step or flatten the CoM surface near it",
    )


__all__ = [
    "IDENTITY",
    "BlendPiece",
    "CurvePiece",
    "CurveRequest",
    "ExactCurve",
    "build_exact_curve",
    "build_exact_curves",
    "closest_square",
    "compose",
    "hyperbolic_time",
    "join_exact_curves",
    "pendulum_height",
    "prepare_lateral",
    "propagate",
    "transfer_matrix",
]
