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

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from footplan.dynamics.blend_pivot import BlendBasis
from footplan.dynamics.blend_profile import speed_and_height_terms
from footplan.dynamics.chebyshev import chebyshev_grid, interpolation_matrix
from footplan.dynamics.exact_curve import ExactCurve
from footplan.dynamics.pivot_bases import CHEBYSHEV_ORDER, load_ratio
from footplan.dynamics.surface import ComSurface, Segment
from footplan.errors import SCHEMA_LIMITS, VerticalLoadError
from footplan.kernels import LOAD_DUAL, LOAD_SINGLE, compiled
from footplan.motion.kinematics import Kinematics
from footplan.motion.plan_motion import PlanMotion
from footplan.motion.schedule import DualPhase
from footplan.motion.stance_table import BlendPanels

FloatArray = NDArray[np.float64]
TOLERANCE = 1e-9  # of the load, (g + z̈)/g
REMEDY_MARGIN = 1.05  # the widths a load error suggests: 5 % above the need at the speed found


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
    for sample_low, sample_high in _blend_extremes(motion):  # (they know their blend)
        if sample_low.load < worst_low.load + TOLERANCE:
            worst_low = sample_low
        if sample_high.load > worst_high.load - TOLERANCE:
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
    duals = [
        (ph, p.basis, p.time_start, p.time_end)
        for ph in motion.phases
        if isinstance(ph, DualPhase)
        for p in ph.motion.pieces
        if isinstance(p.basis, BlendBasis)
    ]
    parts: list[tuple[_Sample, _Sample] | _Family] = []
    table = motion.stance_table
    if table is not None and table.blends is not None:
        parts.append(_single_blends(motion.surface, table.blends, motion.gravity))
    if duals:
        parts.append(_dual_blends(duals))
    pending = [part for part in parts if isinstance(part, _Family)]
    if not pending:  # (the compiled loop found them all)
        return [part for part in parts if not isinstance(part, _Family)]
    found = iter(_extremes_of(pending))  # (the numpy code's families: one stacked refinement)
    return [part.finish(*next(found)) if isinstance(part, _Family) else part for part in parts]


class _Family(NamedTuple):
    """A blend family for the numpy refinement (:func:`_extremes_of`): its ``load`` (points,
    rows → (load, ẋ², F)), the sampled ``points`` (rows, increasing), ``first`` = (load, ẋ²,
    F) there, and what turns its least and largest load into samples (``finish``)."""

    load: Callable[..., tuple[FloatArray, ...]]
    points: FloatArray
    first: tuple[FloatArray, ...]
    finish: Callable[[_Extreme, _Extreme], tuple[_Sample, _Sample]]


def _single_blends(
    surface: ComSurface, panels: BlendPanels, g: float
) -> tuple[_Sample, _Sample] | _Family:
    """The load over the single-support blend pieces, explicit in x: on the nodes of their
    profiles' panels (clipped to each piece's part), the extremes refined by parabolic steps
    (by the compiled loop, else the family the numpy refinement takes)."""
    params, geometry, z_f = panels.params, panels.geometry, panels.foot_z

    def load(x: FloatArray, sel: slice | NDArray[np.intp] = slice(None)) -> tuple[FloatArray, ...]:
        par, (x0, slope, intercept, c) = params[:, sel], geometry[:, sel]
        a, b, height = speed_and_height_terms(par, x)  # ẋ² = A u_r + B, and H(x)
        u = a * par[5] + b
        lever = intercept + slope * x + 0.5 * c * (x - x0) ** 2 - z_f[sel]  # h − z_f
        return (g + c * u) / height * lever / g, u, lever / height

    xs = np.clip(panels.x, panels.x_range[:, :1], panels.x_range[:, 1:])
    rows = np.vstack((params, geometry, z_f[None], np.full((1, z_f.size), g))).T

    def finish(*found: _Extreme) -> tuple[_Sample, _Sample]:
        results = []
        for e in found:
            ph, stance, piece = panels.pieces[int(panels.piece[e.row])]
            t = ph.apex_time_s + stance.time_at(e.at)
            seg = surface.segment(piece.segment)
            results.append(_Sample(e.load, t, ph.step, seg, e.speed_sq, e.factor, e.at, stance))
        return results[0], results[1]

    found = _compiled_extremes(LOAD_SINGLE, rows, xs)
    if found is None:
        return _Family(load, xs, tuple(part.T for part in load(xs.T)), finish)
    return finish(*found)


def _dual_blends(
    pieces: list[tuple[DualPhase, BlendBasis, float, float]],
) -> tuple[_Sample, _Sample] | _Family:
    """The load over dual-support blend pieces as a function of time (their collocation
    solutions): at their nodes inside each piece, the extremes refined by parabolic steps (by
    the compiled loop, else the family the numpy refinement takes)."""
    bases = [b for _, b, _, _ in pieces]
    lo = np.array([p[2] for p in pieces])
    hi = np.array([p[3] for p in pieces])
    xv = np.array([b.sagittal_nodes for b in bases])  # (n, 2, M+1)
    # per piece, one column: its grid, its segment's geometry, the feet (x, z), T and g
    columns = np.array(
        [
            (
                b.time_start,
                b.span,
                b.segment.x_start,
                b.segment.slope,
                b.segment.intercept,
                b.segment.curvature,
                ph.motion.trailing[0],
                ph.motion.leading[0],
                ph.motion.trailing[2],
                ph.motion.leading[2],
                ph.motion.duration,
                b.gravity,
            )
            for ph, b, _, _ in pieces
        ]
    ).T
    start, span = columns[0], columns[1]
    grid = chebyshev_grid(CHEBYSHEV_ORDER)

    def state(t: FloatArray, sel: slice | NDArray[np.intp]) -> tuple[FloatArray, FloatArray]:
        w = interpolation_matrix(grid, (t - columns[0, sel]) / columns[1, sel])
        nodes = xv[sel]
        return np.einsum("nj,nj->n", w, nodes[:, 0]), np.einsum("nj,nj->n", w, nodes[:, 1])

    def state_load(
        t: FloatArray, x: FloatArray, v: FloatArray, sel: slice | NDArray[np.intp]
    ) -> tuple[FloatArray, ...]:
        _, _, x0, slope, intercept, c, x_t, x_l, z_t, z_l, duration, g = columns[:, sel]
        s = load_ratio(t / duration)
        x_q = x_t + s * (x_l - x_t)
        z_q = z_t + s * (z_l - z_t)
        h = intercept + slope * x + 0.5 * c * (x - x0) ** 2
        height = h - z_q - (slope + c * (x - x0)) * (x - x_q)
        u = v * v
        return (g + c * u) / height * (h - z_q) / g, u, (h - z_q) / height

    def load(t: FloatArray, sel: slice | NDArray[np.intp] = slice(None)) -> tuple[FloatArray, ...]:
        return state_load(t, *state(t, sel), sel)

    node_t = start[:, None] + span[:, None] * grid.nodes
    ts = np.clip(node_t, lo[:, None], hi[:, None])

    def finish(*found: _Extreme) -> tuple[_Sample, _Sample]:
        results = []
        for e in found:
            ph, seg = pieces[e.row][0], bases[e.row].segment
            at = ph.start_time_s + e.at
            results.append(_Sample(e.load, at, ph.step, seg, e.speed_sq, e.factor))
        return results[0], results[1]

    found = _compiled_extremes(LOAD_DUAL, columns.T, ts, xv)
    if found is None:
        # first at the nodes inside each piece, where (x, ẋ) are the solution's own node
        # values (interpolated only at the points clipped to the piece's ends)
        x, v = xv[:, 0].copy(), xv[:, 1].copy()
        moved = np.nonzero(ts != node_t)
        if moved[0].size:
            x[moved], v[moved] = state(ts[moved], moved[0])
        rows = np.repeat(np.arange(len(bases)), grid.nodes.size)
        first = state_load(ts.ravel(), x.ravel(), v.ravel(), rows)
        return _Family(load, ts, tuple(part.reshape(ts.shape) for part in first), finish)
    return finish(*found)


@dataclass(frozen=True)
class _Extreme:
    """A refined extreme of the load over a family of pieces: the row (piece) holding it, the
    point (x or t), and there the load, ẋ² and the line factor F."""

    row: int
    at: float
    load: float
    speed_sq: float
    factor: float


def _extremes_of(families: Sequence[_Family]) -> list[tuple[_Extreme, _Extreme]]:
    """The least and the largest load of each family over its rows, each row refined by
    :func:`_refine_rows` — the least and the largest, of every family, in one stacked pass
    (rows of −load below those of load; each row refined on its own, so no family depends on
    the others) — ẋ² and F carried along with each row's best point: what evaluating the
    winners once more gave (the same function at the same points; at a dual blend's node not
    moved by the refinement, from the solution's node values, which interpolating there
    reproduces to rounding)."""
    jobs = []
    for family in families:
        n = family.points.shape[0]
        rows, sign = np.tile(np.arange(n), 2), np.repeat([1.0, -1.0], n)
        values, *carried = family.first
        stacked = (np.concatenate((values, -values)), *(np.concatenate((a, a)) for a in carried))
        jobs.append(
            (_signed(family.load, rows, sign), np.concatenate([family.points] * 2), stacked)
        )
    out = []
    for family, (best_at, (best, u, f)) in zip(families, _refine_rows(jobs), strict=True):
        n = family.points.shape[0]
        pick = (int(np.argmin(best[:n])), n + int(np.argmin(best[n:])))
        low, high = (
            _Extreme(
                j % n,
                float(best_at[j]),
                float(best[j] if j < n else -best[j]),
                *(float(u[j]), float(f[j])),
            )
            for j in pick
        )
        out.append((low, high))
    return out


def _signed(
    load: Callable[..., tuple[FloatArray, ...]], rows: NDArray[np.intp], sign: FloatArray
) -> Callable[[FloatArray, NDArray[np.intp]], tuple[FloatArray, ...]]:
    """``load`` on the stacked rows ``rows`` (the family's rows twice), its value times ``sign``
    (+1 for the least load, −1 for the largest)."""

    def signed(at: FloatArray, sel: NDArray[np.intp]) -> tuple[FloatArray, ...]:
        value, speed_sq, factor = load(at, rows[sel])
        return sign[sel] * value, speed_sq, factor

    return signed


def _compiled_extremes(
    kind: int, params: FloatArray, points: FloatArray, xv: FloatArray | None = None
) -> tuple[_Extreme, _Extreme] | None:
    """:func:`_extremes_of` for the family ``kind`` by the compiled loop of
    :mod:`footplan.kernels.load_extremes` (``params`` one row per piece or panel, the columns
    it lists; ``xv`` a dual blend's solution at its nodes), or None without numba or where a
    load is not finite (the numpy code then runs, and reports it)."""
    kernel = compiled("load_extremes")
    if kernel is None:
        return None
    grid = chebyshev_grid(CHEBYSHEV_ORDER)
    out = np.empty((2, 5))
    states = np.zeros((points.shape[0], 2, 1)) if xv is None else np.ascontiguousarray(xv)
    rows, at = np.ascontiguousarray(params), np.ascontiguousarray(points)
    if not kernel(kind, rows, states, at, grid.nodes, grid.weights, out):
        return None
    low, high = (_Extreme(int(r[0]), r[1], r[2], r[3], r[4]) for r in out.tolist())
    return low, high


Refine = Callable[[FloatArray, NDArray[np.intp]], tuple[FloatArray, ...]]


def _refine_rows(
    jobs: Sequence[tuple[Refine, FloatArray, tuple[FloatArray, ...]]],
) -> list[tuple[FloatArray, tuple[FloatArray, ...]]]:
    """Per row of each job (f, ``xs``, ``sampled``) — points in increasing order, ``sampled`` =
    f there: the values to minimise, then any quantities to carry — the argmin of f near the
    least sampled value: two parabolic steps through it and its neighbours, kept inside their
    bracket, each taken only where it lowers f (the sample itself at a row's ends); with f and
    the carried quantities at it. The steps of all jobs' rows run stacked (each row's own
    arithmetic), each job's f on its own rows."""
    heads = []
    for _, xs, sampled in jobs:
        values = sampled[0]
        n, k = xs.shape
        i = np.argmin(values, axis=1)
        x_b, at_b = xs[np.arange(n), i], [part[np.arange(n), i] for part in sampled]
        inner = np.flatnonzero((i > 0) & (i < k - 1))
        j = i[inner]
        ends = (xs[inner, j - 1], xs[inner, j + 1], values[inner, j - 1], values[inner, j + 1])
        heads.append((x_b, at_b, inner, ends))
    bounds = np.cumsum([0] + [head[2].size for head in heads]).tolist()
    if not bounds[-1]:
        return [(x_b, tuple(at_b)) for x_b, at_b, _, _ in heads]
    a, c, fa, fc = (np.concatenate([head[3][q] for head in heads]) for q in range(4))
    b = np.concatenate([x_b[inner] for x_b, _, inner, _ in heads])
    fb, *carried = (
        np.concatenate([at_b[q][inner] for _, at_b, inner, _ in heads])
        for q in range(len(heads[0][1]))
    )
    spans = [
        (job[0], head[2], lo, hi)
        for job, head, lo, hi in zip(jobs, heads, bounds[:-1], bounds[1:], strict=True)
        if hi > lo
    ]

    def f(x: FloatArray) -> list[FloatArray]:
        outs = [g(x[lo:hi], inner) for g, inner, lo, hi in spans]
        return [np.concatenate(col) for col in zip(*outs, strict=True)]

    for _ in range(2):
        den = (b - a) * (fb - fc) - (b - c) * (fb - fa)
        safe = np.where(den == 0.0, 1.0, den)
        x = b - 0.5 * ((b - a) ** 2 * (fb - fc) - (b - c) ** 2 * (fb - fa)) / safe
        ok = (den != 0.0) & (a < x) & (x < c)
        x = np.where(ok, x, b)
        fx, *extra = f(x)
        better = ok & (fx < fb)
        left = better & (x < b)
        right = better & (x >= b)
        c, fc = np.where(left, b, c), np.where(left, fb, fc)
        a, fa = np.where(right, b, a), np.where(right, fb, fa)
        b, fb = np.where(better, x, b), np.where(better, fx, fb)
        carried = [np.where(better, new, old) for new, old in zip(extra, carried, strict=True)]
    for (x_b, at_b, inner, _), lo, hi in zip(heads, bounds[:-1], bounds[1:], strict=True):
        x_b[inner] = b[lo:hi]
        for part, kept in zip(at_b, (fb, *carried), strict=True):
            part[inner] = kept[lo:hi]
    return [(x_b, tuple(at_b)) for x_b, at_b, _, _ in heads]


def _apex_speed_bound(
    stance: ExactCurve, seg: Segment, bound: float, g: float, *, low: bool
) -> float | None:
    """The apex speed below which the load meets ``bound`` all over the blend ``seg`` in this
    single-support stance (None if none does): with F(x) = (h − z_f)/H(x) the lines' load and
    ẋ² = α(x)v² + β(x) along the stance, the load (1 + c ẋ²/g)·F ≥ min_load (concave, c < 0)
    or ≤ max_load (convex) ⇔ ẋ² ≤ g·(1 − bound/F)/|c| or g·(bound/F − 1)/c; the least v over
    65 points of the piece, lowered by 0.1 % and rounded down as printed."""
    lo, hi = max(seg.x_start, stance.x_low), min(seg.x_end, stance.x_high)
    if not hi > lo:
        return None
    c = seg.curvature
    best = math.inf
    for x in np.linspace(lo, hi, 65).tolist():
        h = seg.height(x) - stance.foot_z
        factor = h / (h - seg.slope_at(x) * (x - stance.foot_x))
        room = (1.0 - bound / factor) if low else (bound / factor - 1.0)
        alpha, beta = stance.affine_at(x)
        best = min(best, (g * room / abs(c) - beta) / alpha)
    if not best > 0.0:
        return None
    return math.floor(math.sqrt(best) * (1.0 - 1e-3) * 1e4) / 1e4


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
            # the width meeting the bound at this speed, with the margin "auto" uses (a wider
            # blend changes the speed over it a little), rounded up as printed
            width = math.ceil(REMEDY_MARGIN * delta * u / (g * room) * 1e4) / 1e4
            fixes.append(
                f"widen the blend at com_surface point {corner} to at least {width:.4f} m "
                "(com_surface.blend)"
            )
            if worst.stance is not None and not math.isnan(worst.x):
                v_max = _apex_speed_bound(worst.stance, seg, bound, g, low=low)
                if v_max is not None and SCHEMA_LIMITS["steps[].apex_velocity"].admits(v_max):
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
