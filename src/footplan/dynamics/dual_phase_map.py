"""The dual-support phase map, for many transitions at once (``docs/method.md`` §6).

For transition j the phase map takes the state (x₀, ẋ₀) at the start of its dual phase to the
state (x_e, ẋ_e) after its length T_j, with the Jacobian J = ∂(x_e, ẋ_e)/∂(x₀, ẋ₀) that the
shooting's Newton steps need. On one surface segment the motion is

    x(t) = c₁ h₁(t) + c₂ h₂(t) + x_k p₁(t) + x_{k+1} p₂(t)

(:mod:`footplan.dynamics.moving_pivot`); x is monotone within a piece (ẋ > 0 is checked
afterwards), so
the CoM leaves the segment before T iff x(T) on it lies past the segment's end x_b. All
transitions advance together, one segment per round: those that cross find the crossing time by
Newton's method on the Chebyshev interpolant of x (from the chord of the node interval that
brackets it; quadratic, the last step below 1e-7 T), are matched in (x, ẋ) onto the next
segment's solutions, and go on; the others are done. At a crossing the state is continuous but
the vector field jumps, so J gains the saltation matrix

    S = [[1, 0], [(λ⁺ − λ⁻)(x_b − x_q)/ẋ, 1]],     x_q = x_k + s (x_{k+1} − x_k).

Batching the transitions turns about a hundred small numpy calls per transition into the same
number per round for all of them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from footplan.dynamics.blend_pivot import (
    LOOKAHEAD,
    NEWTON_ITERATIONS,
    PICARD,
    PICARD_CONTRACTION,
    PICARD_ITERATIONS,
    PREDICTED_ERROR,
    SETTLED_STEP,
    STALL_BELOW,
    STEP_TOLERANCE,
    BlendBasis,
    BlendJob,
    fill_lateral,
    solve_blends,
)
from footplan.dynamics.chebyshev import chebyshev_grid, interpolation_matrix
from footplan.dynamics.moving_pivot import (
    Boundary,
    DualPhaseMotion,
    PivotPiece,
    match_coefficients,
)
from footplan.dynamics.pendulum import pendulum_height
from footplan.dynamics.pivot_bases import (
    CHEBYSHEV_ORDER,
    NODE_LOAD_RATIO,
    BasisBank,
    BasisCache,
    PivotBasis,
    Quad,
    load_ratio,
)
from footplan.dynamics.surface import Segment
from footplan.errors import PendulumHeightError
from footplan.kernels import PIECES_FULL, compiled

FloatArray = NDArray[np.float64]
_NODES = chebyshev_grid(CHEBYSHEV_ORDER).nodes
_GRID = chebyshev_grid(CHEBYSHEV_ORDER)
CROSSING_TOLERANCE = 1e-7  # last Newton step, as a fraction of T: the error left is ~ its square
CROSSING_ITERATIONS = 12
PIECE_ROOM = 6  # pieces per transition the compiled loop first has room for (most need ≤ 3)
CROSSING_PREDICTED = (
    1e-15  # a blend crossing's Newton stops once its predicted error is below this × T
)
# the compiled loop's blends: Newton iterations, step tolerance, stall threshold, lookahead,
# settled step, predicted error (of the collocation), predicted error of a crossing, the
# fixed-point iteration's updates and contraction
BLEND_SETTINGS = np.array(
    [
        NEWTON_ITERATIONS,
        STEP_TOLERANCE,
        STALL_BELOW,
        LOOKAHEAD,
        SETTLED_STEP,
        PREDICTED_ERROR,
        CROSSING_PREDICTED,
        PICARD_ITERATIONS,
        PICARD_CONTRACTION,
    ],
    dtype=float,
)


class Piece(NamedTuple):
    """One transition's phase on one segment, as the phase map recorded it: [time_from,
    time_to] (relative to the phase start), the segment, the coefficients of x on its bases,
    and the bases' values at time_from before and after the crossing (``None``: first)."""

    time_from: float
    time_to: float
    segment: int
    coefficients: Quad
    boundary: Boundary | None
    blend: BlendBasis | None = None  # the motion on a blend (None: a line's bases)


@dataclass(frozen=True)
class PhaseMap:
    """End states (n,), Jacobians (n, 4) row-major, and each transition's pieces."""

    x_end: FloatArray
    v_end: FloatArray
    jacobian: FloatArray
    pieces: list[list[Piece]]
    node_states: FloatArray  # (n, 3, M+1): x, ẋ and λ at the Chebyshev nodes (if recorded)
    # (n, 8, M+1): the lateral solutions' values and rates at the nodes, from the piece holding
    # each (recorded by the compiled loop and numpy; None: not recorded)
    node_bases: FloatArray | None = None


def phase_map(
    caches: Sequence[BasisCache],
    x0: FloatArray,
    v0: FloatArray,
    *,
    record: bool = True,
    bank: BasisBank | None = None,
    jacobian: bool = True,
) -> PhaseMap:
    """The phase map of transition ``caches[j]`` from (x0[j], v0[j]), for every j; with
    ``record=False`` the pieces are not kept (Newton iterations need only the end states).
    ``bank`` (of these caches) saves rebuilding it, when the caller maps them repeatedly.
    With ``jacobian=False`` the numpy code may leave the Jacobians NaN (it skips the blend
    pieces' sensitivities; the compiled loop computes them anyway).

    Runs the compiled loop of :mod:`footplan.kernels.phase_map` when numba is installed (the
    ``fast`` extra) and not disabled with ``FOOTPLAN_NUMBA=0``, else the batched numpy code
    (:func:`phase_map_numpy`), which also takes over if a compiled result is not finite; the
    two agree to rounding.
    """
    kernel = compiled("phase_map")
    if (
        kernel is None
        or not caches
        or any(c.surface is not caches[0].surface for c in caches)  # (a bank: one surface)
    ):
        return phase_map_numpy(caches, x0, v0, record=record, jacobian=jacobian)
    if bank is None or bank.caches != list(caches):
        bank = BasisBank(caches)
    try:
        result = _phase_map_compiled(kernel, bank, (x0, v0), record=record)
    except PendulumHeightError:  # report the transition the reference order meets first
        return phase_map_numpy(caches, x0, v0, record=record, jacobian=jacobian)
    if not (
        np.isfinite(result.x_end).all()
        and np.isfinite(result.v_end).all()
        and np.isfinite(result.jacobian).all()
    ):
        # (numpy raises what went wrong)
        return phase_map_numpy(caches, x0, v0, record=record, jacobian=jacobian)
    return result


def phase_map_numpy(
    caches: Sequence[BasisCache],
    x0: FloatArray,
    v0: FloatArray,
    *,
    record: bool = True,
    jacobian: bool = True,
) -> PhaseMap:
    """:func:`phase_map` in batched numpy: all transitions advance together, one surface piece
    per round (the module docstring). On a line the motion is the piece's linear bases; on a
    blend it is solved by :mod:`footplan.dynamics.blend_pivot` (all blend pieces of a round
    together), and its coefficients are the state where the phase entered it."""
    n = len(caches)
    x0 = np.asarray(x0, dtype=float)
    v0 = np.asarray(v0, dtype=float)
    surfaces = [c.surface for c in caches]
    duration = np.array([c.duration for c in caches])
    feet = np.array([(c.trailing[0], c.leading[0]) for c in caches]).reshape(n, 2)
    st = _MapState(
        caches=caches,
        record=record,
        jacobian=jacobian,
        duration=duration,
        node_times=_NODES[None, :] * duration[:, None],
        seg=[
            s.segment_index_at(x, side="right") for s, x in zip(surfaces, x0.tolist(), strict=True)
        ],
        last=[s.segment_count - 1 for s in surfaces],
        coef=np.column_stack((x0, v0, feet)),
        jac=np.tile((1.0, 0.0, 0.0, 1.0), (n, 1)),
        t_from=np.zeros(n),
        boundary=[None] * n,
        pieces=[[] for _ in range(n)],
        x_end=np.empty(n),
        v_end=np.empty(n),
        jac_end=np.empty((n, 4)),
        nodes=np.full((n, 3, _NODES.size), np.nan),
        lateral_nodes=np.full((n if record else 0, 8, _NODES.size), np.nan),
    )
    seg = st.seg
    active = np.arange(n)
    while active.size:
        on_blend = np.array([surfaces[j].segment(seg[j]).is_blend for j in active.tolist()])
        crossed: list[_Crossings] = []
        lines, blends = active[~on_blend], active[on_blend]
        if lines.size:
            crossed.append(_advance_lines(lines, st))
        if blends.size:
            crossed.append(_advance_blends(blends, st))
        crossed = [c for c in crossed if c.transition.size]
        if not crossed:
            break
        batch = crossed[0] if len(crossed) == 1 else _Crossings.join(crossed)
        _cross(batch, st, feet)  # saltation at the crossings, then onto the next pieces
        active = batch.transition
    node_bases = st.lateral_nodes if record else None
    return PhaseMap(st.x_end, st.v_end, st.jac_end, st.pieces, st.nodes, node_bases)


@dataclass
class _MapState:
    """The batched phase map's working state: per transition its current segment ``seg`` (the
    last one ``last``), the coefficients of x on it (the entry state on a blend), J =
    ∂(coefficients)/∂(x₀, ẋ₀), the time it entered, the boundary there and the pieces so far;
    the outputs (end states, Jacobians, node states); and what does not change."""

    caches: Sequence[BasisCache]
    record: bool
    jacobian: bool  # (False: the blend pieces' sensitivities are not solved, J is NaN)
    duration: FloatArray
    node_times: FloatArray
    seg: list[int]
    last: list[int]
    coef: FloatArray
    jac: FloatArray
    t_from: FloatArray
    boundary: list[Boundary | None]
    pieces: list[list[Piece]]
    x_end: FloatArray
    v_end: FloatArray
    jac_end: FloatArray
    nodes: FloatArray
    lateral_nodes: FloatArray  # (n, 8, M+1): PhaseMap.node_bases, when recording


class _Crossings(NamedTuple):
    """The transitions leaving their pieces in a round, one row each: ``time``, the state
    there (x = the piece's end), its λ on the piece left, ∂state/∂(x₀, ẋ₀) (rows of 4,
    row-major 2 × 2) and, when recording, the (values, rates) of the lateral solutions of the
    piece left at that time (rows of 8; else ``None``)."""

    transition: NDArray[np.intp]
    time: FloatArray
    x: FloatArray
    velocity: FloatArray
    lam: FloatArray
    dstate: FloatArray
    old: FloatArray | None

    @classmethod
    def join(cls, batches: Sequence[_Crossings]) -> _Crossings:
        """The rows of ``batches`` in order."""
        olds = [b.old for b in batches if b.old is not None]
        return cls(
            np.concatenate([b.transition for b in batches]),
            np.concatenate([b.time for b in batches]),
            np.concatenate([b.x for b in batches]),
            np.concatenate([b.velocity for b in batches]),
            np.concatenate([b.lam for b in batches]),
            np.concatenate([b.dstate for b in batches]),
            np.concatenate(olds) if len(olds) == len(batches) else None,
        )


def _cross(crossed: _Crossings, st: _MapState, feet: FloatArray) -> None:
    """Move the transitions that ``crossed`` onto their next pieces, all at once: J gains the
    saltation matrix (the module docstring); on a line the coefficients are matched in
    (x, ẋ) to its bases at the crossing, on a blend they are the state itself."""
    caches, seg, coef, jac, t_from, boundary = (
        st.caches,
        st.seg,
        st.coef,
        st.jac,
        st.t_from,
        st.boundary,
    )
    idx, time, x, velocity = crossed.transition, crossed.time, crossed.x, crossed.velocity
    members = idx.tolist()
    u = time / st.duration[idx]
    s = load_ratio(u)
    pivot = feet[idx, 0] + s * (feet[idx, 1] - feet[idx, 0])
    nxt = []
    for j in members:
        seg[j] += 1
        nxt.append(caches[j].surface.segment(seg[j]))
    lam_next = np.array(
        [
            _lam_on(caches[j], n, s_j, v_j)
            for j, n, s_j, v_j in zip(members, nxt, s.tolist(), velocity.tolist(), strict=True)
        ]
    )
    salt = np.zeros((idx.size, 4))
    salt[:, 0] = salt[:, 3] = 1.0
    salt[:, 2] = (lam_next - crossed.lam) * (x - pivot) / velocity
    dstate = _mul(salt, crossed.dstate)
    on_blend = np.array([n.is_blend for n in nxt])
    unit: tuple[Quad, Quad] = ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0))
    new: list[tuple[Quad, Quad]] = [unit] * idx.size
    if on_blend.any():
        b = np.flatnonzero(on_blend)
        jac[idx[b]] = dstate[b]
        coef[idx[b]] = np.column_stack((x[b], velocity[b], feet[idx[b], 0], feet[idx[b], 1]))
    lines = np.flatnonzero(~on_blend)
    if lines.size:
        w = interpolation_matrix(chebyshev_grid(CHEBYSHEV_ORDER), u[lines])
        stacked = np.array([caches[j].get(seg[j]).stacked for j in idx[lines].tolist()])
        at = (stacked @ w[:, :, None])[:, :, 0]  # (the bases at the crossings: values, rates)
        for i, row in zip(lines.tolist(), at.tolist(), strict=True) if st.record else ():
            new[i] = (_quad(row[:4]), _quad(row[4:]))
        j_lines = idx[lines]
        jac[j_lines] = _mul(_inverse(at[:, [0, 1, 4, 5]]), dstate[lines])
        c1, c2 = match_coefficients(
            at[:, :4].T,
            at[:, 4:].T,
            (x[lines], velocity[lines]),
            (feet[j_lines, 0], feet[j_lines, 1]),
        )
        coef[j_lines] = np.column_stack((c1, c2, feet[j_lines, 0], feet[j_lines, 1]))
    t_from[idx] = time
    if st.record and crossed.old is not None:
        for j, old, edge in zip(members, crossed.old.tolist(), new, strict=True):
            boundary[j] = (_quad(old[:4]), _quad(old[4:]), edge[0], edge[1])


def _lam_on(cache: BasisCache, segment: Segment, s: float, velocity: float) -> float:
    """λ of ``segment`` for the pivot at load ratio s, at the piece's start x (a crossing)."""
    trailing, leading = cache.trailing, cache.leading
    x_q = trailing[0] + s * (leading[0] - trailing[0])
    z_q = trailing[2] + s * (leading[2] - trailing[2])
    if not segment.is_blend:
        h_k = pendulum_height(segment, trailing[0], trailing[2])
        h_k1 = pendulum_height(segment, leading[0], leading[2])
        return cache.gravity / (h_k + s * (h_k1 - h_k))
    d = segment.x_start - x_q
    height = segment.height(x_q) - z_q - 0.5 * segment.curvature * d * d
    return (cache.gravity + segment.curvature * velocity * velocity) / height


def _advance_lines(active: NDArray[np.intp], st: _MapState) -> _Crossings:
    """One round for the transitions on lines: finish those whose CoM stays on its line, find
    where the others leave it."""
    caches, seg, last, coef, jac, t_from = st.caches, st.seg, st.last, st.coef, st.jac, st.t_from
    duration, record, pieces, boundary = st.duration, st.record, st.pieces, st.boundary
    nodes, node_times = st.nodes, st.node_times
    x_end, v_end, jac_end = st.x_end, st.v_end, st.jac_end
    members = active.tolist()
    bases = [caches[j].get(seg[j]) for j in members]
    ends = np.array([(*b.end[0], *b.end[1]) for b in bases])  # (m, 8): h, p at T, rates
    ca = coef[active]
    xe = np.einsum("ik,ik->i", ends[:, :4], ca)
    x_b = np.array([b.segment.x_end for b in bases])
    done = (xe <= x_b) | np.array([seg[j] == last[j] for j in members])
    if done.any():
        fin = active[done]
        x_end[fin] = xe[done]
        v_end[fin] = np.einsum("ik,ik->i", ends[done, 4:], ca[done])
        jac_end[fin] = _mul(ends[done][:, [0, 1, 4, 5]], jac[fin])
        for j, c in zip(fin.tolist(), ca[done].tolist(), strict=True) if record else ():
            pieces[j].append(
                Piece(float(t_from[j]), float(duration[j]), seg[j], _quad(c), boundary[j])
            )
    cross = np.flatnonzero(~done)
    t_c = np.empty(0)
    idx = active[cross]
    out = _Crossings(idx, t_c, t_c, t_c, t_c, np.empty((0, 4)), None)
    if cross.size:
        prev = [bases[i] for i in cross.tolist()]
        t_c, v_c, old = _crossings(
            prev, coef[idx], x_b[cross], t_from=t_from[idx], duration=duration[idx]
        )
        dstate = _mul(old[:, [0, 1, 4, 5]], jac[idx])
        s = load_ratio(t_c / duration[idx])
        out = _Crossings(idx, t_c, x_b[cross], v_c, _lam(prev, s), dstate, old if record else None)
        for i, j in enumerate(idx.tolist()) if record else ():
            pieces[j].append(
                Piece(float(t_from[j]), float(t_c[i]), seg[j], _quad(coef[j]), boundary[j])
            )
    if record:  # the nodes in [t_from, t_to) belong to this piece ([t_from, T] if last)
        t_to = np.full(active.size, np.inf)
        t_to[cross] = t_c
        here = (node_times[active] >= t_from[active, None]) & (node_times[active] < t_to[:, None])
        stacked = np.stack([b.stacked for b in bases]).reshape(len(bases), 2, 4, -1)
        states = np.einsum("mk,mrkn->mrn", ca, stacked)
        lam = np.array([b.lam_nodes for b in bases])
        values = np.concatenate((states, lam[:, None, :]), axis=1)
        nodes[active] = np.where(here[:, None, :], values, nodes[active])
        lateral = stacked.reshape(len(bases), 8, -1)  # the lateral solutions at the nodes
        st.lateral_nodes[active] = np.where(here[:, None, :], lateral, st.lateral_nodes[active])
    return out


def _advance_blends(active: NDArray[np.intp], st: _MapState) -> _Crossings:
    """One round for the transitions on blends: solve their motion there
    (:func:`~footplan.dynamics.blend_pivot.solve_blends`), finish those that stay on the blend,
    find where the others leave it."""
    caches, seg, coef, jac, t_from = st.caches, st.seg, st.coef, st.jac, st.t_from
    duration, record, pieces, boundary = st.duration, st.record, st.pieces, st.boundary
    nodes, node_times = st.nodes, st.node_times
    x_end, v_end, jac_end = st.x_end, st.v_end, st.jac_end
    jobs = []
    for j in active.tolist():
        c = caches[j]
        jobs.append(
            BlendJob(
                c.surface.segment(seg[j]),
                c.trailing,
                c.leading,
                c.duration,
                c.gravity,
                float(t_from[j]),
                float(coef[j, 0]),
                float(coef[j, 1]),
                c.step,
            )
        )
    solved = solve_blends(jobs, sensitivity=st.jacobian)
    bases = solved.bases(jobs) if record else []
    if record:
        fill_lateral(bases)
    members = active.tolist()
    x_b = np.array([job.segment.x_end for job in jobs])
    xv = solved.sagittal  # (m, 2, M+1)
    stays = xv[:, 0, -1] < x_b  # the phase ends on the blend (its time_end is T)
    t_to = duration[active].copy()
    start, span = solved.time_start, solved.time_end - solved.time_start
    leave = np.flatnonzero(~stays)
    if leave.size:
        interval = (start[leave], span[leave], duration[active[leave]])
        t_to[leave] = _blend_crossings(interval, x_b[leave], xv[leave])
    weights = interpolation_matrix(_GRID, (t_to - start) / span)  # (m, M+1)
    v_at = np.einsum("mn,mn->m", weights, xv[:, 1])
    lam_at = np.einsum("mn,mn->m", weights, solved.lam)
    sens = np.einsum("mrcn,mn->mrc", solved.sensitivity, weights)
    dstate = _mul(sens.reshape(-1, 4), jac[active])
    lateral, stacked = None, np.empty((0, 8, _GRID.nodes.size))
    if record:
        stacked = np.array([b.stacked for b in bases])  # (m, 8, M+1): the lateral solutions
        lateral = np.einsum("mkn,mn->mk", stacked, weights)
    fin = active[stays]
    x_end[fin], v_end[fin] = xv[stays, 0, -1], xv[stays, 1, -1]
    jac_end[fin] = dstate[stays]
    out = _Crossings(
        active[leave],
        t_to[leave],
        x_b[leave],
        v_at[leave],
        lam_at[leave],
        dstate[leave],
        None if lateral is None else lateral[leave],
    )
    for i, j in enumerate(members) if record else ():
        pieces[j].append(
            Piece(float(t_from[j]), float(t_to[i]), seg[j], _quad(coef[j]), boundary[j], bases[i])
        )
    if record:
        here = (node_times[active] >= t_from[active, None]) & (
            (node_times[active] < t_to[:, None]) | stays[:, None]
        )
        w_nodes = _interpolation_rows(node_times[active], start, span)  # (m, N, M+1)
        values = np.concatenate(
            (
                np.einsum("mtn,mrn->mrt", w_nodes, xv),
                np.einsum("mtn,mn->mt", w_nodes, solved.lam)[:, None],
            ),
            axis=1,
        )
        nodes[active] = np.where(here[:, None, :], values, nodes[active])
        # the lateral solutions at the nodes (DualPhaseMotion's own product, to rounding)
        at_nodes = np.matmul(w_nodes, stacked.transpose(0, 2, 1)).transpose(0, 2, 1)
        st.lateral_nodes[active] = np.where(here[:, None, :], at_nodes, st.lateral_nodes[active])
    return out


def _interpolation_rows(times: FloatArray, start: FloatArray, span: FloatArray) -> FloatArray:
    """(m, N, M+1): row i's interpolation weights at its ``times`` (m, N) on its own grid
    [start, start + span] (times outside it are not used)."""
    m, n = times.shape
    u = np.clip((times - start[:, None]) / span[:, None], 0.0, 1.0)
    return interpolation_matrix(_GRID, u.ravel()).reshape(m, n, -1)


def _blend_crossings(
    interval: tuple[FloatArray, FloatArray, FloatArray], x_b: FloatArray, xv: FloatArray
) -> FloatArray:
    """The times where the blend solutions (x, ẋ at the nodes: ``xv``) reach x_b (they do by
    their ends), all together: the chord of the bracketing node interval, then Newton on the
    interpolants. ``interval`` holds each solution's start time and span and its phase's
    length T."""
    start, span, duration = interval
    times = start[:, None] + _NODES * span[:, None]  # (each solution's node times)
    x = xv[:, 0]
    j = np.argmax(x >= x_b[:, None], axis=1)
    rows = np.arange(x_b.size)
    lo = times[rows, np.maximum(j - 1, 0)]
    hi = times[rows, j]
    xa, xb = x[rows, np.maximum(j - 1, 0)], x[rows, j]
    chord = np.where(xb != xa, (x_b - xa) / np.where(xb != xa, xb - xa, 1.0), 1.0)
    t = lo + chord * (hi - lo)
    rows = np.arange(x_b.size)  # those still iterating
    last = np.full(x_b.size, np.inf)
    for _ in range(CROSSING_ITERATIONS):
        w = interpolation_matrix(_GRID, (t[rows] - start[rows]) / span[rows])
        xt, vt = np.einsum("mn,mkn->km", w, xv[rows])
        dt = np.where(vt > 0.0, (x_b[rows] - xt) / np.where(vt > 0.0, vt, 1.0), 0.0)
        t[rows] = np.clip(t[rows] + dt, lo[rows], hi[rows])
        settled = blend_crossing_settled(np.abs(dt), last[rows], duration[rows])
        last[rows] = np.abs(dt)
        rows = rows[~settled]
        if not rows.size:
            break
    return np.asarray(t, dtype=float)


def blend_crossing_settled(
    step: FloatArray, previous: FloatArray, duration: FloatArray
) -> NDArray[np.bool_]:
    """Whether Newton's method for a blend crossing has converged after a step of size
    ``step`` (the one before: ``previous``): the step is below 1e-14 T, or it contracted at
    least tenfold and the error it leaves, C·step² with C = step/previous² (quadratic
    convergence), is below CROSSING_PREDICTED·T — the next step would be rounding, and
    rounding alone keeps some iterations from ever meeting 1e-14 T."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        contracted = np.isfinite(previous) & (step < 0.1 * previous)
        predicted = np.where(contracted, step**3 / previous**2, np.inf)
    return np.asarray((step <= 1e-14 * duration) | (predicted <= CROSSING_PREDICTED * duration))


def _crossings(
    prev: list[PivotBasis],
    coef: FloatArray,
    x_b: FloatArray,
    *,
    t_from: FloatArray,
    duration: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(t, ẋ, old) where x(t) = x_b after t_from, x(T) > x_b being known; old holds the
    (values, rates) of the segment's solutions at t, rows of 8."""
    m = len(prev)
    stacked = np.stack([b.stacked for b in prev])  # (m, 8, M+1)
    nodes_xv = np.einsum("mk,mrkn->mrn", coef, stacked.reshape(m, 2, 4, -1))  # x, ẋ at nodes
    times = _NODES[None, :] * duration[:, None]
    past = (nodes_xv[:, 0] >= x_b[:, None]) & (times > t_from[:, None])
    j = np.argmax(past, axis=1)  # the first node past the crossing (≥ 1: node 0 is t = 0)
    rows = np.arange(m)
    ta, tb = times[rows, j - 1], times[rows, j]
    xa, xb = nodes_xv[rows, 0, j - 1], nodes_xv[rows, 0, j]
    lo = np.maximum(ta, t_from)
    t = np.clip(ta + (x_b - xa) / (xb - xa) * (tb - ta), lo, tb)  # the chord's root
    for _ in range(CROSSING_ITERATIONS):
        x_t, v_t = np.einsum(
            "mrn,mn->rm",
            nodes_xv,
            interpolation_matrix(chebyshev_grid(CHEBYSHEV_ORDER), t / duration),
        )
        dt = np.where(v_t > 0.0, (x_b - x_t) / np.where(v_t > 0.0, v_t, 1.0), 0.0)
        t = np.clip(t + dt, lo, tb)
        if np.all(np.abs(dt) <= CROSSING_TOLERANCE * duration):
            break
    weights = interpolation_matrix(chebyshev_grid(CHEBYSHEV_ORDER), t / duration)
    old = np.einsum("mrn,mn->mr", stacked, weights)
    v_c = np.einsum("mk,mk->m", old[:, 4:], coef)
    return t, v_c, old


def _lam(bases: list[PivotBasis], s: FloatArray) -> FloatArray:
    """λ = g / (h_k + s (h_{k+1} − h_k)) of each basis at its load ratio s."""
    h_k = np.array([b.height_trailing for b in bases])
    h_k1 = np.array([b.height_leading for b in bases])
    g = np.array([b.gravity for b in bases])
    return np.asarray(g / (h_k + s * (h_k1 - h_k)))


def _mul(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise products of 2 × 2 matrices stored row-major in rows of 4."""
    return np.column_stack(
        (
            a[:, 0] * b[:, 0] + a[:, 1] * b[:, 2],
            a[:, 0] * b[:, 1] + a[:, 1] * b[:, 3],
            a[:, 2] * b[:, 0] + a[:, 3] * b[:, 2],
            a[:, 2] * b[:, 1] + a[:, 3] * b[:, 3],
        )
    )


def _inverse(a: FloatArray) -> FloatArray:
    det = a[:, 0] * a[:, 3] - a[:, 1] * a[:, 2]
    return np.column_stack((a[:, 3], -a[:, 1], -a[:, 2], a[:, 0])) / det[:, None]


def _quad(values: Sequence[float] | FloatArray) -> Quad:
    return (float(values[0]), float(values[1]), float(values[2]), float(values[3]))


def dual_motions(
    caches: Sequence[BasisCache],
    x0: FloatArray,
    v0: FloatArray,
    *,
    bank: BasisBank | None = None,
) -> list[DualPhaseMotion]:
    """The dual phases from (x0[j], v0[j]), crossing breakpoints as the CoM reaches them; their
    node states (x, ẋ, ẍ = λ (x − x_q(s)), λ) come from the phase map, for all at once."""
    result = phase_map(caches, x0, v0, bank=bank, jacobian=False)
    x, vx, lam = result.node_states[:, 0], result.node_states[:, 1], result.node_states[:, 2]
    feet = np.array([(c.trailing[0], c.leading[0]) for c in caches]).reshape(-1, 2)
    s = NODE_LOAD_RATIO
    ax = lam * (x - ((1.0 - s) * feet[:, 0:1] + s * feet[:, 1:2]))
    return [
        DualPhaseMotion(
            step=c.step,
            duration=c.duration,
            trailing=c.trailing,
            leading=c.leading,
            pieces=tuple(
                PivotPiece(
                    time_start=p.time_from,
                    time_end=p.time_to,
                    basis=c.get(p.segment) if p.blend is None else p.blend,
                    sagittal=p.coefficients,
                    boundary=p.boundary,
                )
                for p in raw
            ),
            node_sagittal=(x[j], vx[j], ax[j], lam[j]),
            node_lateral=None if result.node_bases is None else result.node_bases[j],
        )
        for j, (c, raw) in enumerate(zip(caches, result.pieces, strict=True))
    ]


def _phase_map_compiled(
    kernel: Any, bank: BasisBank, start: tuple[FloatArray, FloatArray], *, record: bool
) -> PhaseMap:
    """:func:`phase_map` by the compiled loop; segments missing from the caches are solved
    (with :meth:`BasisCache.get`'s height check) as the loop asks for them, and transitions with
    more pieces than the record arrays hold run again with twice the room; the blend pieces it
    recorded are wrapped as :class:`BlendBasis` (with the lateral solutions it solved)."""
    x0, v0 = start
    n = len(bank.caches)
    x0 = np.ascontiguousarray(x0, dtype=float)
    v0 = np.ascontiguousarray(v0, dtype=float)
    grid = chebyshev_grid(CHEBYSHEV_ORDER)
    m = grid.nodes.size
    x_end, v_end, jac, status = np.empty(n), np.empty(n), np.empty((n, 4)), np.empty(n, np.int64)
    count = np.zeros(n, dtype=np.int64)
    # room for PIECE_ROOM pieces per transition (doubled for those the loop finds need more):
    # arrays of one row per segment would be mostly untouched, and their pages are not free
    p = PIECE_ROOM if record else 1
    pieces_out = _piece_arrays(n, p, m)
    nodes = np.full((n, 3, _NODES.size), np.nan)
    node_bases = np.empty((n, 8, _NODES.size))
    todo = np.arange(n)
    while True:
        times, seg, coef, bound, blend_xv, blend_sens, blend_lam, blend_lateral = pieces_out
        kernel(
            bank.stacked,
            bank.lam,
            bank.x_b,
            bank.height,
            bank.rows,
            bank.breakpoints_x,
            grid.nodes,
            grid.weights,
            x0,
            v0,
            bank.feet,
            bank.duration,
            todo,
            record,
            CROSSING_TOLERANCE,
            CROSSING_ITERATIONS,
            x_end,
            v_end,
            jac,
            status,
            count,
            times,
            seg,
            coef,
            bound,
            nodes,
            bank.geometry,
            bank.feet_z,
            bank.gravity,
            grid.diff,
            grid.diff2,
            PICARD,
            BLEND_SETTINGS,
            blend_xv,
            blend_sens,
            blend_lam,
            blend_lateral,
            node_bases,
        )
        short = todo[status[todo] == PIECES_FULL]
        todo = todo[status[todo] >= 0]
        for j in todo.tolist():
            bank.caches[j].get(int(status[j]))  # solves it, or raises PendulumHeightError
        if todo.size:
            bank.refresh()
        if short.size:  # more room, those transitions again
            p *= 2
            grown = _piece_arrays(n, p, m)
            for old_array, new_array in zip(pieces_out, grown, strict=True):
                new_array[:, : old_array.shape[1]] = old_array
            pieces_out = grown
            todo = np.concatenate((todo, short))
        if not todo.size:
            break
    times, seg, coef, bound, blend_xv, blend_sens, blend_lam, blend_lateral = pieces_out
    if not record:
        return PhaseMap(x_end, v_end, jac, [[] for _ in range(n)], nodes)
    pieces = _compiled_pieces(
        bank, count, (times, seg, coef, bound), (blend_xv, blend_sens, blend_lam, blend_lateral)
    )
    return PhaseMap(x_end, v_end, jac, pieces, nodes, node_bases)


def _piece_arrays(n: int, p: int, m: int) -> tuple[Any, ...]:
    """The compiled loop's records of up to p pieces of n transitions (grid of m nodes): times
    (from, to), segment, coefficients, boundary, and a blend's x, ẋ (with its interval),
    sensitivity, λ and lateral solutions."""
    return (
        np.empty((n, p, 2)),
        np.empty((n, p), dtype=np.int64),
        np.empty((n, p, 4)),
        np.empty((n, p, 16)),
        np.empty((n, p, 3, m)),
        np.empty((n, p, 4, m)),
        np.empty((n, p, m)),
        np.empty((n, p, 8, m)),
    )


def _compiled_pieces(
    bank: BasisBank,
    count: NDArray[np.int64],
    recorded: tuple[FloatArray, NDArray[np.int64], FloatArray, FloatArray],
    blends: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
) -> list[list[Piece]]:
    """The pieces the compiled loop recorded, blend pieces wrapped as :class:`BlendBasis` with
    the lateral solutions the loop solved (as :func:`fill_lateral` does), and the boundaries
    (after a blend: its lateral solutions where the CoM left it, also from the loop)."""
    times, seg, coef, bound = recorded
    k = int(count.max())
    # compact copies: the pieces keep views of these, not of the loop's larger arrays
    blend_xv, blend_sens, blend_lam, blend_lateral = (a[:, :k].copy() for a in blends)
    blend_lateral.setflags(write=False)
    surface = bank.caches[0].surface
    ts, ss, cs, bs = (a[:, :k].tolist() for a in (times, seg, coef, bound))
    out: list[list[Piece]] = []
    for j, c in enumerate(count.tolist()):
        cache = bank.caches[j]
        row: list[Piece] = []
        for i in range(c):
            segment = surface.segment(ss[j][i])
            basis = None
            if segment.is_blend:
                basis = BlendBasis(
                    segment=segment,
                    duration=cache.duration,
                    gravity=cache.gravity,
                    time_start=float(blend_xv[j, i, 2, 0]),
                    time_end=float(blend_xv[j, i, 2, 1]),
                    sagittal_nodes=blend_xv[j, i, :2],
                    sensitivity=blend_sens[j, i].reshape(2, 2, -1),
                    lam_nodes=blend_lam[j, i],
                    lateral={"stacked": blend_lateral[j, i]},
                )
            edge: Boundary | None = None
            if i:  # (plain floats from tolist)
                b = bs[j][i]
                edge = (
                    (b[0], b[1], b[2], b[3]),
                    (b[4], b[5], b[6], b[7]),
                    (b[8], b[9], b[10], b[11]),
                    (b[12], b[13], b[14], b[15]),
                )
            c_ji, t_ji = cs[j][i], ts[j][i]
            coefficients = (c_ji[0], c_ji[1], c_ji[2], c_ji[3])
            row.append(Piece(t_ji[0], t_ji[1], ss[j][i], coefficients, edge, basis))
        out.append(row)
    return out
