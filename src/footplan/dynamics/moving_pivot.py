"""Dual-support dynamics: the prismatic pendulum with a moving pivot (``docs/method.md`` §6).

During dual support both feet touch. With zero moment about the point mass, the total force
F = M(p̈ + g e_z) passes through the CoM and through the virtual CoP

    q(s) = (1 − s) q_k + s q_{k+1},     s(u) = 3u² − 2u³,  u = (t − t_start)/T,

so F = M λ (p − q(s)) and, on a surface segment z = a x + b,

    ẍ = λ (x − x_q(s)),    ÿ = λ (y − y_q(s)),    λ = g / (a·x_q(s) + b − z_q(s)).

On one segment λ depends on time only (the denominator is h_k + s (h_{k+1} − h_k), with h_j the
height of the segment's line over foot j), so both axes obey the *linear* ODE
ÿ = λ(t) y − λ(t)(1 − s) c_k − λ(t) s c_{k+1}. Its fundamental solutions h₁, h₂ and the two
particular solutions p₁ (forcing −λ(1 − s)), p₂ (forcing −λ s) are computed once per segment by
Chebyshev collocation (:mod:`footplan.dynamics.chebyshev`, error ~1e-13); then

    x(t) = h₁(t) x₀ + h₂(t) ẋ₀ + p₁(t) x_k + p₂(t) x_{k+1}     (the same for y)

for any start state, which makes the shooting of :mod:`footplan.planning.dual_transition` cheap.
When the
CoM crosses a surface breakpoint during the phase, the crossing time is found on the
interpolant (:mod:`footplan.dynamics.dual_phase_map`) and the motion continues with the next
segment's
solutions, matched in position and velocity (ẋ continuous, ż jumps by Δa·ẋ as in single
support); :class:`DualPhaseMotion` keeps the pieces and the basis values at each crossing.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from footplan.dynamics.blend_pivot import GRID, BlendBasis
from footplan.dynamics.chebyshev import interpolation_matrix
from footplan.dynamics.pivot_bases import NODE_LOAD_RATIO, NODES, PivotBasis, Quad, load_ratio
from footplan.errors import InfeasiblePlanError

FloatArray = NDArray[np.float64]
_NODES = NODES
MEMO_ENTRIES = 8  # lateral start states remembered per dual phase (a plan asks for 2–4)


# (values, rates) of the previous piece's solutions and of this piece's, at a crossing
Boundary = tuple[Quad, Quad, Quad, Quad]


def _dot4(a: Quad, b: Quad) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]


@dataclass(frozen=True, kw_only=True)
class PivotPiece:
    """The phase on one segment, t in [time_start, time_end] (relative to the phase start).

    The motion on it is basis(t) · (c₁, c₂, c_k, c_{k+1}); ``sagittal`` holds those four
    coefficients for x.
    """

    time_start: float
    time_end: float
    basis: PivotBasis | BlendBasis
    sagittal: tuple[float, float, float, float]
    boundary: Boundary | None = None  # at time_start, from the previous piece (None: first)

    @property
    def on_blend(self) -> bool:
        """Whether the piece is on a blend: its basis then holds the sagittal motion itself
        (``sagittal`` is the state where the phase entered it) and its lateral solutions on
        its own grid (:mod:`footplan.dynamics.blend_pivot`)."""
        return isinstance(self.basis, BlendBasis)


@dataclass(frozen=True, kw_only=True)
class DualPhaseMotion:
    """The CoM during one dual-support phase; times relative to its start.

    ``trailing`` and ``leading`` are the feet (x, ·, z): the sagittal motion does not depend on
    their y, which the lateral methods take as arguments (the lateral solve chooses y_{k+1}).
    """

    step: int
    duration: float
    trailing: tuple[float, float, float]
    leading: tuple[float, float, float]
    pieces: tuple[PivotPiece, ...]
    # (x, ẋ, ẍ, λ) at the Chebyshev nodes when the phase map already has them (else computed)
    node_sagittal: tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None = field(
        default=None, compare=False, repr=False
    )
    # the lateral solutions' values and rates (8, M+1) at the nodes, when the phase map already
    # has them (else :attr:`_node_bases` computes them)
    node_lateral: FloatArray | None = field(default=None, compare=False, repr=False)
    _node_cache: dict[tuple[float, ...], tuple[FloatArray, tuple[FloatArray, ...]]] = field(
        default_factory=dict, compare=False, repr=False
    )
    _coefficient_cache: dict[Quad, list[Quad]] = field(
        default_factory=dict, compare=False, repr=False
    )

    @cached_property
    def _boundaries(self) -> list[Boundary]:
        """At each breakpoint crossing: (values, rates) of the solutions of the piece before
        and of the piece after, as found by the shooting."""
        return [p.boundary for p in self.pieces[1:] if p.boundary is not None]

    @property
    def start_x(self) -> float:
        return float(self.pieces[0].sagittal[0])

    @property
    def end_state(self) -> tuple[float, float]:
        last = self.pieces[-1]
        if isinstance(last.basis, BlendBasis):
            x, v = last.basis.sagittal_nodes[:, -1]
            return float(x), float(v)
        values, rates = last.basis.end
        c = last.sagittal
        return (
            float(sum(a * b for a, b in zip(values, c, strict=True))),
            float(sum(a * b for a, b in zip(rates, c, strict=True))),
        )

    @cached_property
    def _starts(self) -> FloatArray:
        return np.array([p.time_start for p in self.pieces])

    @cached_property
    def _node_slices(self) -> tuple[slice, ...]:
        """The Chebyshev nodes of each piece (contiguous: the pieces follow each other)."""
        times = _NODES * self.duration
        cuts = [0, *(int(np.searchsorted(times, p.time_start)) for p in self.pieces[1:])]
        cuts.append(times.size)
        return tuple(slice(a, b) for a, b in itertools.pairwise(cuts))

    def _piece_index(self, t: FloatArray) -> NDArray[np.intp]:
        idx = np.searchsorted(self._starts, t, side="right") - 1
        return np.clip(idx, 0, len(self.pieces) - 1)

    def load_ratio(self, t: FloatArray) -> FloatArray:
        return load_ratio(np.asarray(t, dtype=float) / self.duration)

    def _evaluate(
        self,
        t: FloatArray,
        coefficients: list[tuple[float, float, float, float]] | None,
        pivot_ends: tuple[float, float],
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(position, velocity, acceleration) of one axis; ``pivot_ends`` are that axis's
        coordinates of the trailing and leading feet (ẍ = λ (x − x_q(s))). ``coefficients``
        is None for the sagittal axis (each piece's own: its bases on a line, its solution on
        a blend)."""
        t = np.asarray(t, dtype=float)
        pos = np.empty_like(t)
        vel = np.empty_like(t)
        acc = np.empty_like(t)
        idx = self._piece_index(t)
        for i, piece in enumerate(self.pieces):
            mask = idx == i
            if not mask.any():
                continue
            t_i, basis = t[mask], piece.basis
            if isinstance(basis, BlendBasis):  # its own grid: one set of weights for all
                w = basis._weights(t_i)
                lam = w @ basis.lam_nodes
                if coefficients is None:
                    pos[mask], vel[mask] = w @ basis.sagittal_nodes[0], w @ basis.sagittal_nodes[1]
                else:
                    c = np.asarray(coefficients[i])
                    pos[mask], vel[mask] = (w @ basis.values.T) @ c, (w @ basis.rates.T) @ c
            else:
                val, rate = basis.at(t_i)
                c = np.asarray(piece.sagittal if coefficients is None else coefficients[i])
                pos[mask] = val @ c
                vel[mask] = rate @ c
                lam = basis.lam(t_i)
            s = self.load_ratio(t_i)
            pivot = (1.0 - s) * pivot_ends[0] + s * pivot_ends[1]
            acc[mask] = lam * (pos[mask] - pivot)
        return pos, vel, acc

    def sagittal(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(x, ẋ, ẍ) at times t."""
        return self._evaluate(t, None, (self.trailing[0], self.leading[0]))

    def lateral_coefficients(
        self, y0: float, vy0: float, y_trailing: float, y_leading: float
    ) -> list[Quad]:
        """Coefficients of y on every piece, matched in (y, ẏ) at each breakpoint crossing
        (kept per start state and feet: the lateral solve, its checks and the sampling ask
        for the same ones)."""
        key = (y0, vy0, y_trailing, y_leading)
        coefs = self._coefficient_cache.get(key)
        if coefs is None:
            coefs = [key]
            for vp, rp, vn, rn in self._boundaries:
                c = coefs[-1]
                state = (_dot4(vp, c), _dot4(rp, c))
                c1, c2 = match_coefficients(vn, rn, state, (y_trailing, y_leading))
                coefs.append((c1, c2, y_trailing, y_leading))
            remember(self._coefficient_cache, key, coefs)
        return list(coefs)

    def _piece_nodes(self, piece: PivotPiece, nodes: slice) -> FloatArray:
        """(8, k): the lateral solutions' values and rates of ``piece`` at the phase's nodes
        ``nodes`` (those of a line's bases; interpolated on a blend's own grid)."""
        if isinstance(piece.basis, BlendBasis):
            values, rates = piece.basis.at(_NODES[nodes] * self.duration)
            return np.concatenate((values.T, rates.T))
        return piece.basis.stacked[:, nodes]

    @cached_property
    def _node_bases(self) -> FloatArray:
        """(8, M+1): the solutions' values and rates at each node, from the piece holding it."""
        if self.node_lateral is not None:
            return self.node_lateral
        if len(self.pieces) == 1 and not self.pieces[0].on_blend:
            return self.pieces[0].basis.stacked
        pairs = zip(self.pieces, self._node_slices, strict=True)
        return np.concatenate([self._piece_nodes(p, sl) for p, sl in pairs], axis=1)

    def node_states(self, coefficients: list[Quad]) -> tuple[FloatArray, FloatArray]:
        """Lateral (position, velocity) at the Chebyshev nodes, from the coefficients of each
        piece — no interpolation needed on lines."""
        if len(self.pieces) == 1 and not self.pieces[0].on_blend:
            c = np.asarray(coefficients[0])
            return c @ self.pieces[0].basis.values, c @ self.pieces[0].basis.rates
        bases = self._node_bases
        parts = [
            (np.asarray(c) @ bases[:4, sl], np.asarray(c) @ bases[4:, sl])
            for c, sl in zip(coefficients, self._node_slices, strict=True)
        ]
        return np.concatenate([a for a, _ in parts]), np.concatenate([b for _, b in parts])

    def node_kinematics(
        self, y0: float, vy0: float, y_trailing: float, y_leading: float
    ) -> tuple[FloatArray, tuple[FloatArray, ...]]:
        """Times (relative) and (x, ẋ, ẍ, y, ẏ, ÿ) at the Chebyshev nodes."""
        key = (y0, vy0, y_trailing, y_leading)
        if key not in self._node_cache:
            fill_node_kinematics([(self, *key)])
        return self._node_cache[key]

    @cached_property
    def sagittal_nodes(self) -> tuple[FloatArray, tuple[FloatArray, ...], FloatArray, FloatArray]:
        times = _NODES * self.duration
        s = NODE_LOAD_RATIO
        if self.node_sagittal is not None:
            x, vx, ax, lam = self.node_sagittal
            return times, (x, vx, ax), s, lam
        xs, vs, lams = [], [], []
        for p, sl in zip(self.pieces, self._node_slices, strict=True):
            if isinstance(p.basis, BlendBasis):
                x_p, v_p = p.basis.sagittal_at(times[sl])
                lam_p = p.basis.lam(times[sl])
            else:
                c = np.asarray(p.sagittal)
                x_p, v_p = c @ p.basis.values[:, sl], c @ p.basis.rates[:, sl]
                lam_p = p.basis.lam_nodes[sl]
            xs.append(x_p)
            vs.append(v_p)
            lams.append(lam_p)
        x, vx, lam = np.concatenate(xs), np.concatenate(vs), np.concatenate(lams)
        ax = lam * (x - ((1.0 - s) * self.trailing[0] + s * self.leading[0]))
        return times, (x, vx, ax), s, lam

    def lateral(
        self, y0: float, vy0: float, y_trailing: float, y_leading: float, *, times: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(y, ẏ, ÿ) at ``times`` from (y0, ẏ0) at the phase start."""
        coefficients = self.lateral_coefficients(y0, vy0, y_trailing, y_leading)
        return self._evaluate(times, coefficients, (y_trailing, y_leading))

    def lateral_end_affine(self, y0: float, vy0: float, y_trailing: float) -> Quad:
        """(A, B, C, D): the end state is (A + B y_{k+1}, C + D y_{k+1}) — the lateral motion is
        linear in the leading foot's y, which the lateral rule then chooses."""
        if len(self.pieces) == 1:  # no boundary crossed: two dot products with the end values
            (h1, h2, p1, p2), (r1, r2, q1, q2) = self.pieces[0].basis.end
            return (
                h1 * y0 + h2 * vy0 + p1 * y_trailing,
                p2,
                r1 * y0 + r2 * vy0 + q1 * y_trailing,
                q2,
            )
        a, c = self.lateral_end(y0, vy0, y_trailing, 0.0)
        b, d = self.lateral_end(0.0, 0.0, 0.0, 1.0)
        return a, b, c, d

    def lateral_end(
        self, y0: float, vy0: float, y_trailing: float, y_leading: float
    ) -> tuple[float, float]:
        """(y, ẏ) at the end of the phase."""
        c = self.lateral_coefficients(y0, vy0, y_trailing, y_leading)[-1]
        values, rates = self.pieces[-1].basis.end
        return _dot4(values, c), _dot4(rates, c)


def remember(memo: dict[Any, Any], key: Any, value: Any) -> None:
    """``memo[key] = value``, the oldest entry dropped past :data:`MEMO_ENTRIES`: a phase is
    asked for a handful of lateral start states by one plan, but a control loop replanning
    from a kept phase brings a new one each time, and the memo must not grow with them."""
    if len(memo) >= MEMO_ENTRIES:
        del memo[next(iter(memo))]
    memo[key] = value


def fill_node_kinematics(
    requests: Sequence[tuple[DualPhaseMotion, float, float, float, float]],
) -> None:
    """:meth:`DualPhaseMotion.node_kinematics` of many phases (motion, y₀, ẏ₀, y_k, y_{k+1})
    in a few array operations, left in each motion's cache.

    y at node n is c_p · (h₁, h₂, p₁, p₂)(t_n) with c_p the lateral coefficients of the piece p
    holding the node (:meth:`DualPhaseMotion.lateral_coefficients`), ẏ the same with the rates,
    and ÿ = λ (y − ((1 − s) y_k + s y_{k+1})).
    """
    todo = [r for r in requests if r[1:] not in r[0]._node_cache]
    if not todo:
        return
    _prepare_node_bases([motion for motion, *_ in todo])
    m = _NODES.size
    coefs: list[Quad] = []
    counts: list[int] = []
    for motion, y0, vy0, y_t, y_l in todo:
        coefs.extend(motion.lateral_coefficients(y0, vy0, y_t, y_l))
        counts.extend(sl.stop - sl.start for sl in motion._node_slices)
    per_node = np.repeat(np.array(coefs), counts, axis=0).reshape(len(todo), m, 4)
    bases = np.array([motion._node_bases for motion, *_ in todo])  # (n, 8, M+1)
    y = np.einsum("nmk,nkm->nm", per_node, bases[:, :4])
    vy = np.einsum("nmk,nkm->nm", per_node, bases[:, 4:])
    feet = np.array([(r[3], r[4]) for r in todo])
    lam = np.array([motion.sagittal_nodes[3] for motion, *_ in todo])
    s = NODE_LOAD_RATIO
    ay = lam * (y - ((1.0 - s) * feet[:, 0:1] + s * feet[:, 1:2]))
    for i, (motion, *key) in enumerate(todo):
        times, (x, vx, ax), _, _ = motion.sagittal_nodes
        remember(motion._node_cache, tuple(key), (times, (x, vx, ax, y[i], vy[i], ay[i])))


def _prepare_node_bases(motions: Sequence[DualPhaseMotion]) -> None:
    """:attr:`DualPhaseMotion._node_bases` of many phases, the blend pieces' interpolation
    weights (at the phase nodes each holds, on its own grid) computed in one call; the same
    products as :meth:`DualPhaseMotion._piece_nodes` then, piece by piece."""
    jobs: list[tuple[BlendBasis, FloatArray]] = []
    for motion in motions:
        if "_node_bases" in motion.__dict__ or motion.node_lateral is not None:
            continue
        for piece, sl in zip(motion.pieces, motion._node_slices, strict=True):
            if isinstance(piece.basis, BlendBasis):
                jobs.append((piece.basis, _NODES[sl] * motion.duration))
    if not jobs:
        return
    u = np.concatenate([(t - b.time_start) / b.span for b, t in jobs])
    weights = interpolation_matrix(GRID, u)
    bounds = np.cumsum([0] + [t.size for _, t in jobs]).tolist()
    found = iter(
        np.concatenate(((w @ b.values.T).T, (w @ b.rates.T).T))
        for (b, _), w in zip(jobs, np.split(weights, bounds[1:-1]), strict=True)
    )
    for motion in motions:
        if (
            "_node_bases" in motion.__dict__
            or motion.node_lateral is not None
            or (len(motion.pieces) == 1 and not motion.pieces[0].on_blend)
        ):
            continue
        parts = [
            next(found) if p.on_blend else p.basis.stacked[:, sl]
            for p, sl in zip(motion.pieces, motion._node_slices, strict=True)
        ]
        motion.__dict__["_node_bases"] = np.concatenate(parts, axis=1)  # (the cached property)


def match_coefficients(
    v: Any, r: Any, state: tuple[Any, Any], feet: tuple[Any, Any]
) -> tuple[Any, Any]:
    """(c₁, c₂) solving [[h₁, h₂], [ḣ₁, ḣ₂]] (c₁, c₂) = state − particular parts at one time.

    ``v`` and ``r`` index as (h₁, h₂, p₁, p₂) values and rates there, ``state`` is (position,
    velocity) and ``feet`` (c_k, c_{k+1}) the pivot ends: floats (one phase) or columns of
    arrays (many phases at once, :mod:`footplan.dynamics.dual_phase_map`).
    """
    (position, velocity), (c_k, c_k1) = state, feet
    rhs_p = position - v[2] * c_k - v[3] * c_k1
    rhs_v = velocity - r[2] * c_k - r[3] * c_k1
    det = v[0] * r[1] - v[1] * r[0]
    return (rhs_p * r[1] - v[1] * rhs_v) / det, (v[0] * rhs_v - r[0] * rhs_p) / det


def check_moving_forward(motion: DualPhaseMotion) -> None:
    """ẋ > 0 throughout: checked at the Chebyshev nodes (each on the piece holding it)."""
    times, (_, v, _), _, _ = motion.sagittal_nodes
    i = int(np.argmin(v))
    if v[i] <= 0.0:
        raise InfeasiblePlanError(
            f"transition {motion.step} → {motion.step + 1}: during dual support the CoM stops "
            f"(ẋ = {v[i]:.4f} m/s at {times[i]:.4f} s into the phase) and falls back",
            step=motion.step,
            remedy="shorten the dual-support phase or raise the apex velocities around it",
        )
