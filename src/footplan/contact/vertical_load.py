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
from footplan.dynamics.blend_profile import speed_terms, tangent_heights
from footplan.dynamics.chebyshev import chebyshev_grid, interpolation_matrix
from footplan.dynamics.exact_curve import BlendPiece, ExactCurve
from footplan.dynamics.pivot_bases import CHEBYSHEV_ORDER, load_ratio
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
    """(least, largest) load over the single-support and over the dual-support blend pieces of
    the plan, each family evaluated for all its pieces at once."""
    singles: list[tuple[SinglePhase, ExactCurve, BlendPiece]] = []
    duals: list[tuple[DualPhase, BlendBasis, float, float]] = []
    for ph in motion.phases:
        if isinstance(ph, SinglePhase) and isinstance(ph.stance, ExactCurve):
            singles.extend(
                (ph, ph.stance, p) for p in ph.stance.pieces if isinstance(p, BlendPiece)
            )
        elif isinstance(ph, DualPhase):
            duals.extend(
                (ph, p.basis, p.time_start, p.time_end)
                for p in ph.motion.pieces
                if isinstance(p.basis, BlendBasis)
            )
    out = []
    if singles:
        out.append(_single_blends(motion.surface, singles, motion.gravity))
    if duals:
        out.append(_dual_blends(duals))
    return out


def _single_blends(
    surface: ComSurface,
    pieces: list[tuple[SinglePhase, ExactCurve, BlendPiece]],
    g: float,
) -> tuple[_Sample, _Sample]:
    """The load over single-support blend pieces, explicit in x: on the nodes of each piece's
    profile panels (clipped to the piece), the extremes refined by parabolic steps."""
    rows: list[tuple[FloatArray, int]] = []
    lo: list[float] = []
    hi: list[float] = []
    seg_rows: list[tuple[float, float, float, float]] = []
    foot_z: list[float] = []
    for _, stance, piece in pieces:
        prof = piece.profile
        seg = surface.segment(piece.segment)
        keep = (prof.x[:, -1] > piece.x_start) & (prof.x[:, 0] < piece.x_end)
        for panel in np.flatnonzero(keep).tolist() or [0]:
            rows.append((prof.x[panel], len(lo)))
        lo.append(piece.x_start)
        hi.append(piece.x_end)
        seg_rows.append((seg.x_start, seg.slope, seg.intercept, seg.curvature))
        foot_z.append(stance.foot_z)
    owner = np.array([r[1] for r in rows])
    params = np.array([pieces[i][2].dynamics.row for i in owner.tolist()]).T
    geometry = np.array(seg_rows)[owner].T
    z_f = np.array(foot_z)[owner]

    def load(x: FloatArray, sel: slice | NDArray[np.intp] = slice(None)) -> tuple[FloatArray, ...]:
        par, (x0, slope, intercept, c) = params[:, sel], geometry[:, sel]
        a, b = speed_terms(par, x)
        u = a * par[5] + b
        h = intercept + slope * x + 0.5 * c * (x - x0) ** 2
        height = tangent_heights(par, x)[0]
        return (g + c * u) / height * (h - z_f[sel]) / g, u, (h - z_f[sel]) / height

    xs = np.clip(
        np.array([r[0] for r in rows]), np.array(lo)[owner, None], np.array(hi)[owner, None]
    )
    values = load(xs.T)[0].T
    results = []
    for sign in (1.0, -1.0):  # least, then largest
        x_best, _ = _refine_rows(functools.partial(_signed, load, sign), xs, sign * values)
        best = int(np.argmin(sign * load(x_best)[0]))
        value, u, factor = (float(a[best]) for a in load(x_best))
        ph, stance, piece = pieces[int(owner[best])]
        x = float(x_best[best])
        t = ph.apex_time_s + stance.time_at(x)
        seg = surface.segment(piece.segment)
        results.append(_Sample(value, t, ph.step, seg, u, factor, x, stance))
    return results[0], results[1]


def _dual_blends(
    pieces: list[tuple[DualPhase, BlendBasis, float, float]],
) -> tuple[_Sample, _Sample]:
    """The load over dual-support blend pieces as a function of time (their collocation
    solutions): at their nodes inside each piece, the extremes refined by parabolic steps."""
    bases = [b for _, b, _, _ in pieces]
    start = np.array([b.time_start for b in bases])
    span = np.array([b.span for b in bases])
    lo = np.array([p[2] for p in pieces])
    hi = np.array([p[3] for p in pieces])
    xv = np.array([b.sagittal_nodes for b in bases])  # (n, 2, M+1)
    geometry = np.array(
        [
            (b.segment.x_start, b.segment.slope, b.segment.intercept, b.segment.curvature)
            for b in bases
        ]
    ).T
    motions = [ph.motion for ph, _, _, _ in pieces]
    feet = np.array([(m.trailing[0], m.leading[0], m.trailing[2], m.leading[2]) for m in motions]).T
    duration = np.array([m.duration for m in motions])
    g = np.array([b.gravity for b in bases])
    grid = chebyshev_grid(CHEBYSHEV_ORDER)

    def load(t: FloatArray, sel: slice | NDArray[np.intp] = slice(None)) -> tuple[FloatArray, ...]:
        w = interpolation_matrix(grid, (t - start[sel]) / span[sel])
        x = np.einsum("nj,nj->n", w, xv[sel, 0])
        v = np.einsum("nj,nj->n", w, xv[sel, 1])
        x0, slope, intercept, c = geometry[:, sel]
        s = load_ratio(t / duration[sel])
        x_q = feet[0, sel] + s * (feet[1, sel] - feet[0, sel])
        z_q = feet[2, sel] + s * (feet[3, sel] - feet[2, sel])
        h = intercept + slope * x + 0.5 * c * (x - x0) ** 2
        height = h - z_q - (slope + c * (x - x0)) * (x - x_q)
        u = v * v
        return (g[sel] + c * u) / height * (h - z_q) / g[sel], u, (h - z_q) / height

    ts = np.clip(start[:, None] + span[:, None] * grid.nodes, lo[:, None], hi[:, None])
    values = load(ts.ravel(), np.repeat(np.arange(len(bases)), grid.nodes.size))[0].reshape(
        ts.shape
    )
    results = []
    for sign in (1.0, -1.0):
        t_best, _ = _refine_rows(functools.partial(_signed, load, sign), ts, sign * values)
        best = int(np.argmin(sign * load(t_best)[0]))
        value, u, factor = (float(a[best]) for a in load(t_best))
        ph = pieces[best][0]
        seg = bases[best].segment
        results.append(
            _Sample(value, ph.start_time_s + float(t_best[best]), ph.step, seg, u, factor)
        )
    return results[0], results[1]


def _signed(
    load: Callable[..., tuple[FloatArray, ...]], sign: float, at: FloatArray, sel: NDArray[np.intp]
) -> FloatArray:
    return np.asarray(sign * load(at, sel)[0])


def _refine_rows(
    f: Callable[[FloatArray, NDArray[np.intp]], FloatArray], xs: FloatArray, values: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Per row of (``xs``, ``values``) (points in increasing order), the argmin of f near the
    least sampled value: two parabolic steps through it and its neighbours, kept inside their
    bracket, each taken only where it lowers f (the sample itself at a row's ends)."""
    n, k = xs.shape
    rows = np.arange(n)
    i = np.argmin(values, axis=1)
    x_b, f_b = xs[rows, i], values[rows, i]
    inner = np.flatnonzero((i > 0) & (i < k - 1))
    if not inner.size:
        return x_b, f_b
    a, c = xs[inner, i[inner] - 1], xs[inner, i[inner] + 1]
    fa, fc = values[inner, i[inner] - 1], values[inner, i[inner] + 1]
    b, fb = x_b[inner], f_b[inner]
    for _ in range(2):
        den = (b - a) * (fb - fc) - (b - c) * (fb - fa)
        safe = np.where(den == 0.0, 1.0, den)
        x = b - 0.5 * ((b - a) ** 2 * (fb - fc) - (b - c) ** 2 * (fb - fa)) / safe
        ok = (den != 0.0) & (a < x) & (x < c)
        x = np.where(ok, x, b)
        fx = f(x, inner)
        better = ok & (fx < fb)
        left = better & (x < b)
        right = better & (x >= b)
        c, fc = np.where(left, b, c), np.where(left, fb, fc)
        a, fa = np.where(right, b, a), np.where(right, fb, fa)
        b, fb = np.where(better, x, b), np.where(better, fx, fb)
    x_b[inner], f_b[inner] = b, fb
    return x_b, f_b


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
