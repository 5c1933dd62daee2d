"""One physical rule: the total vertical ground force stays within [min_load, max_load]·M·g
(``docs/method.md`` §10).

The load (g + z̈)/g, z̈ = h'ẍ + h''ẋ², is checked on the check grid and, where it changes
fastest, on every blend the CoM crosses: at the nodes of the blend's time profile (single
support) or of its collocation grid (dual support), the extremes refined by two parabolic
steps. In terms of the pendulum (λ the force per unit mass and length, q the (virtual) CoP,
F = (h − z_q)/H_q its value without curvature):

    load = λ (h − z_q)/g = (1 + c ẋ²/g) · F,

so on a concave blend (c < 0) the load falls with the speed — λ > 0 needs ẋ² < g/|c| — and on
a convex one it rises: the width W = |Δa|/|c| that meets a bound at speed ẋ is
W = |Δa| ẋ² / (g (1 − min_load/F)) (concave) or Δa ẋ² / (g (max_load/F − 1)) (convex).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplan.dynamics.blend_pivot import BlendBasis
from footplan.dynamics.exact_curve import BlendPiece, ExactCurve
from footplan.dynamics.pivot_bases import load_ratio
from footplan.dynamics.surface import ComSurface, Segment
from footplan.errors import VerticalLoadError
from footplan.motion.kinematics import Kinematics
from footplan.motion.plan_motion import PlanMotion
from footplan.motion.schedule import DualPhase, SinglePhase

FloatArray = NDArray[np.float64]
TOLERANCE = 1e-9  # of the load, (g + z̈)/g


@dataclass(frozen=True)
class LoadSummary:
    """The least and largest vertical load (g + z̈)/g of the plan, with their times (s) and
    steps (the stance step; the trailing one in dual support)."""

    min_load: float
    min_time_s: float
    min_step: int
    max_load: float
    max_time_s: float
    max_step: int

    @classmethod
    def unchecked(cls) -> LoadSummary:
        nan = float("nan")
        return cls(nan, nan, -1, nan, nan, -1)


@dataclass(frozen=True)
class _Sample:
    """A load sample: where, and what a remedy needs (on a blend: its piece, the speed and
    the line factor F; the stance curve for the apex-speed remedy in single support)."""

    load: float
    time_s: float
    step: int
    piece: Segment | None = None
    speed_sq: float = float("nan")
    factor: float = float("nan")
    x: float = float("nan")
    stance: ExactCurve | None = None


def check_vertical_load(
    motion: PlanMotion, kin: Kinematics, *, min_load: float, max_load: float
) -> LoadSummary:
    """Raise :class:`VerticalLoadError` where the load leaves [min_load, max_load]; else
    summarise its extremes. ``kin`` are the check grid's samples."""
    g = motion.gravity
    grid = 1.0 + kin.acceleration[:, 2] / g
    lo = int(np.argmin(grid))
    hi = int(np.argmax(grid))
    worst_low = _Sample(float(grid[lo]), float(kin.time_s[lo]), int(kin.stance_step[lo]))
    worst_high = _Sample(float(grid[hi]), float(kin.time_s[hi]), int(kin.stance_step[hi]))
    for sample_low, sample_high in _blend_extremes(motion):
        if sample_low.load < worst_low.load:
            worst_low = sample_low
        if sample_high.load > worst_high.load:
            worst_high = sample_high
    if worst_low.load < min_load - TOLERANCE:
        raise _load_error(motion, worst_low, min_load, low=True)
    if worst_high.load > max_load + TOLERANCE:
        raise _load_error(motion, worst_high, max_load, low=False)
    return LoadSummary(
        worst_low.load,
        worst_low.time_s,
        worst_low.step,
        worst_high.load,
        worst_high.time_s,
        worst_high.step,
    )


def _blend_extremes(motion: PlanMotion) -> list[tuple[_Sample, _Sample]]:
    """(least, largest) load on every blend crossing of every phase."""
    out = []
    surface = motion.surface
    for ph in motion.phases:
        if isinstance(ph, SinglePhase) and isinstance(ph.stance, ExactCurve):
            for piece in ph.stance.pieces:
                if isinstance(piece, BlendPiece):
                    out.append(_single_blend(surface, ph, ph.stance, piece, motion.gravity))
        elif isinstance(ph, DualPhase):
            for p in ph.motion.pieces:
                if isinstance(p.basis, BlendBasis):
                    out.append(_dual_blend(ph, p.basis, (p.time_start, p.time_end)))
    return out


def _single_blend(
    surface: ComSurface, ph: SinglePhase, stance: ExactCurve, piece: BlendPiece, g: float
) -> tuple[_Sample, _Sample]:
    """The load over a single-support blend piece as a function of x (explicit): at the
    profile's nodes inside the piece, the extremes refined by parabolic steps."""
    seg = surface.segment(piece.segment)
    dyn = piece.dynamics
    nodes = piece.profile.x.ravel()
    inside = nodes[(nodes > piece.x_start) & (nodes < piece.x_end)]
    xs = np.unique(np.concatenate(([piece.x_start, piece.x_end], inside)))

    def load(x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        u = dyn.speed_squared(x)
        h = seg.intercept + seg.slope * x + 0.5 * seg.curvature * (x - seg.x_start) ** 2
        lam = (g + seg.curvature * u) / dyn.height(x)
        return lam * (h - stance.foot_z) / g, u, (h - stance.foot_z) / dyn.height(x)

    values = load(xs)[0]
    results = []
    for sign in (1.0, -1.0):  # least, then largest
        x_best = _refine(functools.partial(_signed, load, sign), xs, sign * values)
        value, u, factor = (float(a[0]) for a in load(np.array([x_best])))
        t = ph.apex_time_s + stance.time_at(x_best)
        results.append(_Sample(value, t, ph.step, seg, u, factor, x_best, stance))
    return results[0], results[1]


def _dual_blend(
    ph: DualPhase, basis: BlendBasis, span: tuple[float, float]
) -> tuple[_Sample, _Sample]:
    """The load over a dual-support blend piece as a function of time (its collocation
    solution): at its nodes inside [span], the extremes refined by parabolic steps."""
    seg = basis.segment
    motion = ph.motion
    g = basis.gravity
    c = seg.curvature

    def load(t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        x, v = basis.sagittal_at(t)
        s = load_ratio(t / motion.duration)
        x_q = motion.trailing[0] + s * (motion.leading[0] - motion.trailing[0])
        z_q = motion.trailing[2] + s * (motion.leading[2] - motion.trailing[2])
        h = seg.intercept + seg.slope * x + 0.5 * c * (x - seg.x_start) ** 2
        slope = seg.slope + c * (x - seg.x_start)
        height = h - z_q - slope * (x - x_q)
        u = v * v
        return (g + c * u) / height * (h - z_q) / g, u, (h - z_q) / height

    nodes = basis.node_times
    ts = np.unique(np.concatenate((span, nodes[(nodes > span[0]) & (nodes < span[1])])))
    values = load(ts)[0]
    results = []
    for sign in (1.0, -1.0):
        t_best = _refine(functools.partial(_signed, load, sign), ts, sign * values)
        value, u, factor = (float(a[0]) for a in load(np.array([t_best])))
        results.append(_Sample(value, ph.start_time_s + t_best, ph.step, seg, u, factor))
    return results[0], results[1]


def _signed(
    load: Callable[[FloatArray], tuple[FloatArray, FloatArray, FloatArray]],
    sign: float,
    at: FloatArray,
) -> FloatArray:
    return np.asarray(sign * load(at)[0])


def _refine(f: Callable[[FloatArray], FloatArray], xs: FloatArray, values: FloatArray) -> float:
    """The argmin of f near its least sampled value: two parabolic steps through the sample and
    its neighbours, kept inside their bracket (the sample itself when no step improves)."""
    i = int(np.argmin(values))
    if i == 0 or i == xs.size - 1:
        return float(xs[i])
    a, b, c = float(xs[i - 1]), float(xs[i]), float(xs[i + 1])
    fa, fb, fc = float(values[i - 1]), float(values[i]), float(values[i + 1])
    for _ in range(2):
        den = (b - a) * (fb - fc) - (b - c) * (fb - fa)
        if den == 0.0:
            break
        x = b - 0.5 * ((b - a) ** 2 * (fb - fc) - (b - c) ** 2 * (fb - fa)) / den
        if not a < x < c:
            break
        fx = float(f(np.array([x]))[0])
        if fx >= fb:
            break
        if x < b:
            c, fc = b, fb
        else:
            a, fa = b, fb
        b, fb = x, fx
    return b


def _load_error(
    motion: PlanMotion, worst: _Sample, bound: float, *, low: bool
) -> VerticalLoadError:
    g = motion.gravity
    word = "below com_surface.min_load" if low else "above com_surface.max_load"
    what = "the feet would pull on the ground or lose it" if low else "the legs would push harder"
    corner, width, v_max = None, None, None
    fixes = []
    seg = worst.piece
    if seg is not None and seg.is_blend:
        corner = motion.surface.corner_of(seg.number)
        delta = abs(seg.curvature) * (seg.x_end - seg.x_start)
        u, factor = worst.speed_sq, worst.factor
        room = (1.0 - bound / factor) if low else (bound / factor - 1.0)
        if room > 0.0 and u > 0.0:
            width = delta * u / (g * room)
            fixes.append(
                f"widen the blend at com_surface point {corner} to at least "
                f"{math.ceil(width * 1e4) / 1e4:.4f} m (com_surface.blend)"
            )
            allowed_u = g * room / abs(seg.curvature)
            if worst.stance is not None and not math.isnan(worst.x):
                alpha, beta = worst.stance.affine_at(worst.x)
                v_sq = (allowed_u - beta) / alpha
                if v_sq > 0.0:
                    v_max = math.floor(math.sqrt(v_sq) * 1e4) / 1e4
                    fixes.append(
                        f"or lower steps[{worst.step}].apex_velocity below {v_max:.4f} m/s"
                    )
    if not fixes:
        fixes.append(
            "reshape the CoM surface there (a smaller change of slope, a lower CoM) or lower the "
            "apex velocities around it" + ("" if low else ", or raise com_surface.max_load")
        )
    where = "" if corner is None else f" on the blend at com_surface point {corner}"
    return VerticalLoadError(
        f"step {worst.step}: at t = {worst.time_s:.4f} s{where} the vertical ground force is "
        f"{worst.load:.3f} M·g, {word} = {bound:.3f}: {what}",
        step=worst.step,
        time_s=worst.time_s,
        load=worst.load,
        bound=bound,
        corner=corner,
        required_width=width,
        max_apex_velocity=v_max,
        remedy=" ".join(fixes),
    )
