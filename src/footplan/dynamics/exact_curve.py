"""Exact phase curves: closed forms of the pendulum on each surface segment (``docs/method.md``
§3–4).

A curve is the motion of the CoM over one stance foot at x_f, anchored at a known state
(x_a, ẋ_a) at time 0 and swept left and right over [x_low, x_high]. It is cut into pieces, one
per surface segment, on which ω is constant and

    orbital energy   σ = ẋ² − ω² (x − x_f)²                      (constant on a piece)
    position         x(τ) − x_f = (x₀ − x_f) cosh ωτ + (ẋ₀/ω) sinh ωτ
    time             τ = ln((ω(x₁ − x_f) + ẋ₁) / (ω(x₀ − x_f) + ẋ₀)) / ω.

At a breakpoint x and ẋ are continuous and σ is recomputed with the next segment's ω. Nothing
is integrated numerically, so positions and times are exact to rounding (~1e-12).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, replace
from functools import cached_property
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from footplan.dynamics.pendulum import omega_squared
from footplan.dynamics.surface import PiecewiseLinearSurface
from footplan.errors import InfeasiblePlanError

FloatArray = NDArray[np.float64]


class CurvePiece(NamedTuple):
    """The curve over one surface segment: x in [x_start, x_end], times relative to the anchor."""

    segment: int
    x_start: float
    x_end: float
    velocity_start: float
    velocity_end: float
    time_start: float
    time_end: float
    omega: float
    orbital_energy: float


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


def transfer_matrix(omega: float, tau: float) -> tuple[float, float, float, float]:
    """Φ(τ) with (d, ḋ)(τ) = Φ (d, ḋ)(0), row-major (Φ11, Φ12, Φ21, Φ22)."""
    c, s = math.cosh(omega * tau), math.sinh(omega * tau)
    return c, s / omega, omega * s, c


def compose(
    second: tuple[float, float, float, float], first: tuple[float, float, float, float]
) -> tuple[float, float, float, float]:
    """second · first for 2×2 row-major matrices."""
    a11, a12, a21, a22 = second
    b11, b12, b21, b22 = first
    return (
        a11 * b11 + a12 * b21,
        a11 * b12 + a12 * b22,
        a21 * b11 + a22 * b21,
        a21 * b12 + a22 * b22,
    )


IDENTITY = (1.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True, kw_only=True)
class ExactCurve:
    """CoM motion over stance foot (foot_x, foot_z), piecewise closed form.

    Time 0 is the anchor (the apex when the anchor is x_f); pieces are ordered by x and so by
    time. ``step`` is the index of the stance step, used in error messages.
    """

    step: int
    foot_x: float
    foot_z: float
    anchor_x: float
    anchor_velocity: float
    pieces: tuple[CurvePiece, ...]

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

    @cached_property
    def _x_starts(self) -> list[float]:
        return [p.x_start for p in self.pieces]

    def _piece_at_x(self, x: float) -> CurvePiece:
        i = bisect.bisect_right(self._x_starts, x) - 1
        return self.pieces[i if i > 0 else 0]

    def restricted(self, x_low: float, x_high: float) -> ExactCurve:
        """The same motion over [x_low, x_high] ⊂ [self.x_low, self.x_high] (pieces cut)."""
        pieces = []
        for p in self.pieces:
            lo, hi = max(p.x_start, x_low), min(p.x_end, x_high)
            if hi <= lo and not (lo == hi == x_low == x_high):
                continue
            v0 = p.velocity_start if lo == p.x_start else self.velocity_at(lo)
            v1 = p.velocity_end if hi == p.x_end else self.velocity_at(hi)
            t0 = p.time_start if lo == p.x_start else self.time_at(lo)
            t1 = p.time_end if hi == p.x_end else self.time_at(hi)
            pieces.append(CurvePiece(p.segment, lo, hi, v0, v1, t0, t1, p.omega, p.orbital_energy))
        return replace(self, pieces=tuple(pieces))

    def velocity_at(self, x: float) -> float:
        """ẋ at position x: √(σ + ω²(x − x_f)²) on the piece containing x."""
        p = self._piece_at_x(x)
        d = x - self.foot_x
        v_sq = p.orbital_energy + p.omega * p.omega * d * d
        return math.sqrt(v_sq) if v_sq > 0.0 else 0.0

    def acceleration_at(self, x: float) -> float:
        """ẍ at position x: ω² (x − x_f) on the piece containing x."""
        p = self._piece_at_x(x)
        return p.omega * p.omega * (x - self.foot_x)

    def time_at(self, x: float) -> float:
        """Time (relative to the anchor) at which the CoM is at x."""
        p = self._piece_at_x(x)
        start = (p.x_start - self.foot_x, p.velocity_start)
        return p.time_start + hyperbolic_time(
            p.omega, start, (x - self.foot_x, self.velocity_at(x))
        )

    @cached_property
    def _time_starts(self) -> list[float]:
        return [p.time_start for p in self.pieces]

    def state_at_time(self, t: float) -> tuple[float, float]:
        """(x, ẋ) at one time (relative to the anchor), in plain floats."""
        i = bisect.bisect_right(self._time_starts, t) - 1
        p = self.pieces[i if i > 0 else 0]
        d, v = propagate(p.omega, p.x_start - self.foot_x, p.velocity_start, t - p.time_start)
        return self.foot_x + d, v

    def state_at(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(x, ẋ, ẍ) at the given times (relative to the anchor), vectorised per piece."""
        times = np.asarray(times, dtype=float)
        x = np.empty_like(times)
        v = np.empty_like(times)
        a = np.empty_like(times)
        starts = np.array([p.time_start for p in self.pieces])
        idx = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(self.pieces) - 1)
        for i, p in enumerate(self.pieces):
            mask = idx == i
            if not mask.any():
                continue
            tau = times[mask] - p.time_start
            c, s = np.cosh(p.omega * tau), np.sinh(p.omega * tau)
            d0 = p.x_start - self.foot_x
            d = d0 * c + p.velocity_start / p.omega * s
            x[mask] = self.foot_x + d
            v[mask] = d0 * p.omega * s + p.velocity_start * c
            a[mask] = p.omega * p.omega * d
        return x, v, a

    def omega_at(self, times: FloatArray) -> FloatArray:
        """ω of the piece active at each time."""
        starts = np.array([p.time_start for p in self.pieces])
        omegas = np.array([p.omega for p in self.pieces])
        idx = np.clip(
            np.searchsorted(starts, np.asarray(times), side="right") - 1, 0, len(self.pieces) - 1
        )
        return np.asarray(omegas[idx], dtype=float)

    def lateral_intervals(self, t_from: float, t_to: float) -> list[tuple[float, float]]:
        """(ω, duration) of the constant-ω intervals covering [t_from, t_to]."""
        out = []
        for p in self.pieces:
            lo, hi = max(p.time_start, t_from), min(p.time_end, t_to)
            if hi > lo:
                out.append((p.omega, hi - lo))
        return out

    def lateral_transfer(self, t_from: float, t_to: float) -> tuple[float, float, float, float]:
        """Φ mapping the lateral state (y − y_f, ẏ) from t_from to t_to (paper Eq. 13)."""
        phi = IDENTITY
        for omega, tau in self.lateral_intervals(t_from, t_to):
            phi = compose(transfer_matrix(omega, tau), phi)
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
        for p in self.pieces:
            if p.time_end <= t_from and p is not self.pieces[-1]:
                continue
            lo = max(p.time_start, t_from)
            # times just outside the range (rounding at a phase boundary) are extrapolated
            after = (times >= lo) | first
            mask = after & ((times < p.time_end) | (p is self.pieces[-1]))
            first = False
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
        """(max |ẏ|, time of it) over [t_from, t_to], exactly.

        On a piece |ė| is extremal at its ends or where ë = ω² e = 0 inside it.
        """
        best, best_t = abs(ve0), t_from
        d, vd = e0, ve0
        for omega, tau in self.lateral_intervals(t_from, t_to):
            # interior extremum of ė where e(τ*) = 0: tanh(ωτ*) = −e0 ω / ė0
            if vd != 0.0:
                r = -d * omega / vd
                if -1.0 < r < 1.0:
                    ts = math.atanh(r) / omega
                    if 0.0 < ts < tau:
                        _, vs = propagate(omega, d, vd, ts)
                        if abs(vs) > best:
                            best, best_t = abs(vs), t_from + ts
            d, vd = propagate(omega, d, vd, tau)
            t_from += tau
            if abs(vd) > best:
                best, best_t = abs(vd), t_from
        return best, best_t


def build_exact_curve(
    surface: PiecewiseLinearSurface,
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
    """Sweep the closed forms from the anchor to x_low and to x_high (``docs/method.md`` §3).

    Raises :class:`PendulumHeightError` for a segment whose line is not above the foot and
    :class:`InfeasiblePlanError` if ẋ would reach zero inside [x_low, x_high].
    """
    right: list[CurvePiece] = []
    left: list[CurvePiece] = []
    if x_high > anchor_x:
        v, t = anchor_velocity, 0.0
        for seg, x0, x1 in surface.spans(anchor_x, x_high):
            w2 = omega_squared(seg, foot_x, foot_z, gravity, step=step)
            w = math.sqrt(w2)
            d0, d1 = x0 - foot_x, x1 - foot_x
            sigma = v * v - w2 * d0 * d0
            if sigma + w2 * _closest_sq(d0, d1) <= 0.0:
                raise _stop_error(step, foot_x, x0, v, w2=w2, sigma=sigma, forward=True)
            v1 = math.sqrt(sigma + w2 * d1 * d1)
            dt = hyperbolic_time(w, (d0, v), (d1, v1))
            right.append(CurvePiece(seg.number, x0, x1, v, v1, t, t + dt, w, sigma))
            v, t = v1, t + dt
    if x_low < anchor_x:
        v, t = anchor_velocity, 0.0
        for seg, x0, x1 in reversed(surface.spans(x_low, anchor_x)):
            w2 = omega_squared(seg, foot_x, foot_z, gravity, step=step)
            w = math.sqrt(w2)
            d0, d1 = x0 - foot_x, x1 - foot_x
            sigma = v * v - w2 * d1 * d1
            if sigma + w2 * _closest_sq(d0, d1) <= 0.0:
                raise _stop_error(step, foot_x, x1, v, w2=w2, sigma=sigma, forward=False)
            v0 = math.sqrt(sigma + w2 * d0 * d0)
            dt = hyperbolic_time(w, (d0, v0), (d1, v))
            left.append(CurvePiece(seg.number, x0, x1, v0, v, t - dt, t, w, sigma))
            v, t = v0, t - dt
    pieces = tuple(reversed(left)) + tuple(right)
    if not pieces:
        raise ValueError("a curve needs a non-empty x range")
    return ExactCurve(
        step=step,
        foot_x=foot_x,
        foot_z=foot_z,
        anchor_x=anchor_x,
        anchor_velocity=anchor_velocity,
        pieces=pieces,
    )


def join_exact_curves(left: ExactCurve, right: ExactCurve) -> ExactCurve:
    """Concatenate the curve of a foot up to its apex with the one after it (same anchor)."""
    return replace(left, pieces=left.pieces + right.pieces)


def _closest_sq(d0: float, d1: float) -> float:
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
