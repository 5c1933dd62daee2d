"""Dual support over a blend of the CoM surface (``docs/method.md`` §10).

With the virtual pivot q(s) and h'' = c on the blend, zero moment about the CoM and
z̈ = h'ẍ + cẋ² give λ (h − z_q − h'(x − x_q)) = g + cẋ², so

    ẍ = λ (x − x_q(s)),   λ = (g + c ẋ²) / H_q,   H_q = A(t) − (c/2)(x − x_q)²,

A(t) = h_c(x_q) − z_q the height over the pivot of the blend's parabola extended to it. λ now
depends on ẋ: the sagittal motion is nonlinear. It is solved by Chebyshev collocation
(order 20) on [t_s, t_e], from the state at t_s: by the fixed-point iteration ξ ← P r(ξ, ξ̇)
(P inverts the collocation matrix of ξ'' = r with the initial conditions: the Picard
iteration of the initial-value problem, ~1e-2 per update over a blend), or by Newton's method
on the collocation system where that converges slowly — the Newton matrix at the solution
also gives the sensitivity ∂(x, ẋ)(t)/∂(x, ẋ)(t_s) the shooting needs. t_e is
where the CoM leaves the blend (found on the interpolant) or the end of the phase. Once x(t)
is known, λ(t) is, and the lateral motion ÿ = λ (y − y_q) is linear again: its solutions
h₁, h₂, p₁, p₂ on the same grid, as on a line (:mod:`footplan.dynamics.pivot_bases`).

All transitions on a blend in a round are solved together (stacked products and solves).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from footplan.dynamics.chebyshev import chebyshev_grid, interpolation_matrix, solve_linear_ivp_batch
from footplan.dynamics.pivot_bases import CHEBYSHEV_ORDER, Quad, load_ratio
from footplan.dynamics.surface import Segment
from footplan.errors import PendulumHeightError

FloatArray = NDArray[np.float64]
GRID = chebyshev_grid(CHEBYSHEV_ORDER)
NEWTON_ITERATIONS = 12
STEP_TOLERANCE = 1e-15  # Newton stops when its step is below this (relative to the motion)
# … or once a step below SETTLED_STEP leaves a predicted error (quadratic convergence: C step²,
# C = step / previous step²) below PREDICTED_ERROR, all relative to the motion: the step that
# would follow is rounding (the Newton matrix of the last iterate, which gives the
# sensitivity, is then that close to the converged one)
SETTLED_STEP = 1e-13
PREDICTED_ERROR = 1e-14
STALL_BELOW = 1e-10  # m: a Newton step this small that did not shrink fourfold is rounding
LOOKAHEAD = 1.3  # the first interval covers 1.3 × the time to the blend's end at the start speed
# the fixed-point iteration (_picard): a row goes to Newton's method unless, after the first
# PICARD_UNCHECKED updates, each update is below PICARD_CONTRACTION × the one before and it
# converges within PICARD_ITERATIONS
PICARD_ITERATIONS = 16
PICARD_UNCHECKED = 5  # the first updates, taken without looking
PICARD_CONTRACTION = 0.25


class BlendJob(NamedTuple):
    """A dual phase entering (or starting on) a blend: its surface piece, the feet (x, ·, z),
    the phase length T, gravity, and the start time and state on the blend."""

    segment: Segment
    trailing: tuple[float, float, float]
    leading: tuple[float, float, float]
    duration: float
    gravity: float
    time_start: float
    x_start: float
    v_start: float
    step: int


@dataclass(frozen=True, kw_only=True)
class BlendBasis:
    """The dual phase over (part of) one blend, on its own Chebyshev grid in t ∈ [time_start,
    time_end] (relative to the phase start): the sagittal motion x, ẋ and λ at the nodes, the
    sensitivity ∂(x, ẋ)/∂(x, ẋ)(time_start), and — once :func:`fill_lateral` ran — the lateral
    solutions h₁, h₂, p₁, p₂ and their rates (``stacked`` (8, M+1), zero state at
    time_start)."""

    segment: Segment
    duration: float
    gravity: float
    time_start: float
    time_end: float
    sagittal_nodes: FloatArray  # (2, M+1): x, ẋ
    # (2, 2, M+1): rows x, ẋ; columns ∂/∂x_s, ∂/∂v_s (NaN if solved without: solve_blends)
    sensitivity: FloatArray
    lam_nodes: FloatArray  # (M+1,)
    lateral: dict[str, FloatArray] = field(default_factory=dict, compare=False, repr=False)

    @property
    def span(self) -> float:
        return self.time_end - self.time_start

    @property
    def node_times(self) -> FloatArray:
        return np.asarray(self.time_start + GRID.nodes * self.span)

    def _weights(self, t: FloatArray) -> FloatArray:
        u = (np.atleast_1d(np.asarray(t, dtype=float)) - self.time_start) / self.span
        return interpolation_matrix(GRID, u)

    def sagittal_at(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(x, ẋ) at times t, interpolated."""
        w = self._weights(t)
        return w @ self.sagittal_nodes[0], w @ self.sagittal_nodes[1]

    @property
    def stacked(self) -> FloatArray:
        """(8, M+1): the lateral solutions and their rates at the nodes."""
        return self.lateral["stacked"]

    @property
    def values(self) -> FloatArray:
        return self.stacked[:4]

    @property
    def rates(self) -> FloatArray:
        return self.stacked[4:]

    @cached_property
    def end(self) -> tuple[Quad, Quad]:
        """(values, rates) of the lateral solutions at time_end, in plain floats."""
        e = self.stacked[:, -1].tolist()
        return (e[0], e[1], e[2], e[3]), (e[4], e[5], e[6], e[7])

    def at(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(values, rates) of the lateral solutions at times t: arrays (n, 4)."""
        w = self._weights(t)
        return w @ self.values.T, w @ self.rates.T

    def lam(self, t: FloatArray) -> FloatArray:
        """λ at times t, interpolated."""
        return np.asarray(self._weights(t) @ self.lam_nodes)


def _pivot(job_s: FloatArray, feet: FloatArray) -> FloatArray:
    return np.asarray(feet[:, 0:1] + job_s * (feet[:, 1:2] - feet[:, 0:1]))


class BlendSolutions(NamedTuple):
    """:func:`solve_blends`' answer: the jobs' intervals and node arrays, stacked (rows in the
    jobs' order)."""

    time_start: FloatArray  # (m,)
    time_end: FloatArray  # (m,)
    sagittal: FloatArray  # (m, 2, M+1): x, ẋ
    sensitivity: FloatArray  # (m, 2, 2, M+1): rows x, ẋ; columns ∂/∂x_s, ∂/∂v_s
    lam: FloatArray  # (m, M+1)

    def bases(self, jobs: Sequence[BlendJob]) -> list[BlendBasis]:
        """A :class:`BlendBasis` per job (of these solutions), holding views of its rows."""
        starts, ends = self.time_start.tolist(), self.time_end.tolist()
        return [
            BlendBasis(
                segment=job.segment,
                duration=job.duration,
                gravity=job.gravity,
                time_start=starts[i],
                time_end=ends[i],
                sagittal_nodes=self.sagittal[i],
                sensitivity=self.sensitivity[i],
                lam_nodes=self.lam[i],
            )
            for i, job in enumerate(jobs)
        ]


def solve_blends(jobs: Sequence[BlendJob], *, sensitivity: bool = True) -> BlendSolutions:
    """The sagittal motion of each job over its blend (the module docstring), all together: an
    interval is lengthened (×1.5, up to the phase's end) while the CoM has not left the blend.
    With ``sensitivity=False`` the sensitivities are not solved (NaN)."""
    m, n1 = len(jobs), GRID.nodes.size
    x_end = np.array([j.segment.x_end for j in jobs])
    t_s = np.array([j.time_start for j in jobs])
    big_t = np.array([j.duration for j in jobs])
    x_s = np.array([j.x_start for j in jobs])
    v_s = np.array([j.v_start for j in jobs])
    guess = t_s + LOOKAHEAD * np.maximum(x_end - x_s, 0.0) / np.maximum(v_s, 1e-9)
    t_e = np.minimum(np.maximum(guess, t_s + 1e-6 * big_t), big_t)
    sagittal, sens, lam = np.empty((m, 2, n1)), np.empty((m, 2, 2, n1)), np.empty((m, n1))
    todo = np.arange(m)
    for _ in range(40):
        if not todo.size:
            break
        sol = _collocate([jobs[i] for i in todo.tolist()], t_e[todo], sensitivity=sensitivity)
        left = (sol.sagittal[:, 0, -1] >= x_end[todo]) | (t_e[todo] >= big_t[todo])
        rows = todo[left]
        sagittal[rows], sens[rows], lam[rows] = (a[left] for a in sol)
        todo = todo[~left]
        t_e[todo] = np.minimum(t_s[todo] + 1.5 * (t_e[todo] - t_s[todo]), big_t[todo])
    assert not todo.size
    return BlendSolutions(t_s, t_e, sagittal, sens, lam)


class _Collocated(NamedTuple):
    """:func:`_collocate`'s solutions, stacked as in :class:`BlendSolutions`."""

    sagittal: FloatArray
    sensitivity: FloatArray
    lam: FloatArray


class _System(NamedTuple):
    """The collocation problems of a batch of blend jobs (rows): interval start and length,
    gravity, curvature, the entry point x_r and speed, and per node the offset d_r = x_r − x_q
    and the tangent-line height H_r of the pivot (``docs/method.md`` §10), the node times,
    and Newton's quadratic start ξ = v τ + a τ²/2 with its rate."""

    t_s: FloatArray  # (m,)
    span: FloatArray  # (m,)
    g: FloatArray  # (m, 1)
    c: FloatArray  # (m, 1)
    x_r: FloatArray  # (m, 1)
    v_start: FloatArray  # (m,)
    d_r: FloatArray  # (m, M+1)
    h_r: FloatArray  # (m, M+1)
    times: FloatArray  # (m, M+1)
    start: FloatArray  # (m, M+1): ξ
    start_rate: FloatArray  # (m, M+1): ξ̇

    def take(self, rows: NDArray[np.intp]) -> _System:
        return _System(*(a[rows] for a in self))


def _system(jobs: Sequence[BlendJob], t_end: FloatArray) -> _System:
    """The :class:`_System` of ``jobs`` on [t_s, t_end]."""
    table = np.array(
        [
            (
                j.time_start,
                j.duration,
                j.gravity,
                j.segment.curvature,
                j.trailing[0],
                j.leading[0],
                j.trailing[2],
                j.leading[2],
                j.segment.x_start,
                j.segment.slope,
                j.segment.intercept,
                j.x_start,
                j.v_start,
            )
            for j in jobs
        ]
    )
    t_s, v_start = table[:, 0], table[:, 12]
    big_t, g, c, x0, slope, intercept, x_r = (table[:, k : k + 1] for k in (1, 2, 3, 8, 9, 10, 11))
    span = t_end - t_s
    times = t_s[:, None] + span[:, None] * GRID.nodes[None, :]
    s = load_ratio(times / big_t)
    x_q = _pivot(s, table[:, 4:6])
    z_q = _pivot(s, table[:, 6:8])
    # local coordinates: ξ = x − x_r with x_r the entry point, and the pivot's tangent-line
    # height H_r there; H = H_r − (c/2) ξ (ξ + 2 d_r), d_r = x_r − x_q (cf. blend_profile)
    d_r = x_r - x_q
    h_r = intercept + slope * x_r + 0.5 * c * (x_r - x0) ** 2 - z_q
    h_r -= (slope + c * (x_r - x0)) * d_r
    a_start = (g[:, 0] + c[:, 0] * v_start * v_start) * d_r[:, 0] / h_r[:, 0]
    tau = times - t_s[:, None]
    xi = v_start[:, None] * tau + 0.5 * a_start[:, None] * tau * tau
    rate = v_start[:, None] + a_start[:, None] * tau
    return _System(t_s, span, g, c, x_r, v_start, d_r, h_r, times, xi, rate)


def _collocate(
    jobs: Sequence[BlendJob], t_end: FloatArray, *, sensitivity: bool = True
) -> _Collocated:
    """The collocation solutions of ẍ = f(t, x, ẋ) on [t_s, t_end], batched — rows 1…M−1 the
    ODE at the interior nodes, row 0 x(t_s) = x_s, row M ẋ(t_s) = v_s — by the fixed-point
    iteration of :func:`_picard` where it converges fast, else by Newton's method
    (:func:`_newton`); the sensitivity from the Newton matrix of the solution (the last
    iterate's, for Newton), unless ``sensitivity=False`` (then NaN)."""
    system = _system(jobs, t_end)
    m, n1 = system.start.shape
    xi, converged = _picard(system)
    # ẋ = D ξ / span (as Newton's method: the fixed point's own D P r is as close, not closer)
    v = (xi[:, None, :] @ DIFF_T)[:, 0] / system.span[:, None]
    jac = np.empty((m, n1, n1))
    unit = np.zeros((m, n1, 2))  # the right-hand sides of ∂/∂x_s and ∂/∂v_s
    unit[:, 0, 0] = 1.0
    newton = np.flatnonzero(~converged)
    if newton.size:
        part = system.take(newton)
        xi[newton], jac[newton] = _newton(part, [jobs[i] for i in newton.tolist()])
        v[newton] = np.einsum("mij,mj->mi", _scaled_diff(part.span)[0], xi[newton])
        unit[newton, -1, 1] = 1.0
    h = system.h_r - 0.5 * system.c * xi * (xi + 2.0 * system.d_r)
    lam = (system.g + system.c * v * v) / h
    sagittal = np.stack((system.x_r + xi, v), axis=1)
    if not sensitivity:
        return _Collocated(sagittal, np.full((m, 2, 2, n1), np.nan), lam)
    if newton.size < m:  # the matrix with rows scaled as in _picard: ẋ(t_s) = v_s times span
        fixed = np.flatnonzero(converged)
        part = system if fixed.size == m else system.take(fixed)
        _, f_x, f_v = _partials(part, xi[fixed], v[fixed])
        span = part.span[:, None]
        jac[fixed] = _newton_matrix(
            GRID.diff[None], GRID.diff2[None], span * span * f_x, span * f_v
        )
        unit[fixed, -1, 1] = part.span
    # (m, 2, M+1): ∂x/∂x_s, ∂x/∂v_s at the nodes, and their rates
    sens_x = np.ascontiguousarray(np.linalg.solve(jac, unit).transpose(0, 2, 1))
    sens_v = (sens_x @ DIFF_T) / system.span[:, None, None]
    return _Collocated(sagittal, np.stack((sens_x, sens_v), axis=1), lam)


def _picard_operators() -> FloatArray:
    """[P; D P]ᵀ (M+1, 2(M+1)), P = A⁻¹ for the collocation matrix A of ξ'' = r on u ∈ [0, 1]
    (rows 1…M−1 D², row 0 ξ(0), row M ξ'(0)): ξ = P r and ξ' = D P r. Row 0 is zeroed
    (r₀ = ξ(0) = 0: any finite r₀ gives the same ξ)."""
    a = np.array(GRID.diff2)
    a[0] = 0.0
    a[0, 0] = 1.0
    a[-1] = GRID.diff[0]
    p = np.linalg.inv(a)
    operators = np.ascontiguousarray(np.vstack((p, GRID.diff @ p)).T)
    operators[0] = 0.0
    operators.setflags(write=False)
    return operators


# (M+1, 2(M+1)): rows times this give ξ = P r and ξ' = D P r of each row r (one stacked
# matmul: each row its own product, as no row may depend on the batch it is solved in)
PICARD = _picard_operators()
DIFF_T = np.ascontiguousarray(GRID.diff.T)  # (rows times this: d/du at the nodes)


def _picard(system: _System) -> tuple[FloatArray, NDArray[np.bool_]]:
    """ξ at the nodes by the fixed-point iteration ξ ← P r(ξ, ξ̇) of the collocation system,
    r = span² f(t, x_r + ξ, ξ̇) at the interior nodes, r_M = span·v_s (P, D P of
    :func:`_picard_operators`), from Newton's quadratic start, and whether each row converged.

    Its fixed point solves the same equations as Newton's method (``docs/method.md`` §10).
    P integrates twice from t_s (an initial-value problem's Picard iteration), so the k-th
    update shrinks by about λ span²/(2k(2k − 1)), λ ≈ ∂f/∂x: over a blend at walking speed
    (λ span² ≈ 0.02) PICARD_UNCHECKED updates take the start's ~1e-3 m to ~1e-12 m. From
    then on a row is done once its update, or the error it predicts (q/(1 − q) × update, q
    the contraction seen), is below STEP_TOLERANCE of the motion; it is given up (for
    Newton's method) if an update is above PICARD_CONTRACTION × the one before, it has not
    converged in PICARD_ITERATIONS, or the pendulum height is not positive at its end. A
    row's iterates do not depend on the batch."""
    m, n1 = system.start.shape
    span = system.span[:, None]
    span2 = span * span
    c, d_r = system.c, system.d_r
    half_c = 0.5 * c
    g2 = span2 * system.g
    # H = H_r − (c/2) ξ (ξ + 2 d_r) = (H_r + (c/2) d_r²) − (c/2) d², d = ξ + d_r
    base = system.h_r + half_c * d_r * d_r
    top = system.span * system.v_start
    xi, w = system.start, span * system.start_rate  # (w = dξ/du = span ξ̇)
    tolerance = STEP_TOLERANCE * (1.0 + np.abs(xi).max(axis=1))
    last = np.full(m, np.inf)
    done = np.zeros(m, dtype=bool)
    failed = np.zeros(m, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for k in range(PICARD_ITERATIONS):
            d = xi + d_r
            r = (g2 + c * w * w) * d / (base - half_c * d * d)
            r[:, -1] = top
            both = (r[:, None, :] @ PICARD)[:, 0]
            if k < PICARD_UNCHECKED - 1:
                xi, w = both[:, :n1], both[:, n1:]
                continue
            size = np.abs(both[:, :n1] - xi).max(axis=1)
            if not (done | failed).any():
                xi, w = both[:, :n1], both[:, n1:]
            else:  # (rows already done keep their iterate)
                live = ~(done | failed)[:, None]
                xi = np.where(live, both[:, :n1], xi)
                w = np.where(live, both[:, n1:], w)
            if k == PICARD_UNCHECKED - 1:
                last = size
                continue
            q = size / last
            done |= ~failed & ((size <= tolerance) | (q * size <= (1.0 - q) * tolerance))
            failed |= ~done & ~(q < PICARD_CONTRACTION)
            last = size
            if (done | failed).all():
                break
        h = system.h_r - half_c * xi * (xi + 2.0 * d_r)
    return xi, done & ~failed & (h > 0.0).all(axis=1)


def _scaled_diff(span: FloatArray) -> tuple[FloatArray, FloatArray]:
    """d/dt and d²/dt² at the nodes of each row's interval: (m, M+1, M+1) each."""
    d1 = GRID.diff[None, :, :] / span[:, None, None]
    d2 = GRID.diff2[None, :, :] / (span * span)[:, None, None]
    return d1, d2


def _newton_matrix(d1: FloatArray, d2: FloatArray, f_x: FloatArray, f_v: FloatArray) -> FloatArray:
    """The collocation system's Newton matrix, ∂f/∂x = ``f_x`` and ∂f/∂ẋ = ``f_v`` at the
    nodes: D² − f_v D − f_x at the interior rows, the initial conditions' rows 0 and M."""
    rows = np.arange(1, d1.shape[1] - 1)
    jac = d2 - f_v[:, :, None] * d1
    jac[:, rows, rows] -= f_x[:, rows]
    jac[:, 0, :] = 0.0
    jac[:, 0, 0] = 1.0
    jac[:, -1, :] = d1[:, 0, :]
    return jac


def _partials(system: _System, xi: FloatArray, v: FloatArray) -> tuple[FloatArray, ...]:
    """f = (g + cẋ²)(ξ + d_r)/H at the nodes and its partials ∂f/∂x, ∂f/∂ẋ."""
    g, c, d_r = system.g, system.c, system.d_r
    d = xi + d_r
    h = system.h_r - 0.5 * c * xi * (xi + 2.0 * d_r)
    pull = g + c * v * v
    f = pull * d / h
    f_x = pull / h * (1.0 + c * d * d / h)
    f_v = 2.0 * c * v * d / h
    return f, f_x, f_v


def _newton(system: _System, jobs: Sequence[BlendJob]) -> tuple[FloatArray, FloatArray]:
    """ξ at the nodes by Newton's method on the collocation system from the quadratic start,
    and the Newton matrix of its last iterate; raises :class:`PendulumHeightError` where the
    pendulum height is not positive at an iterate."""
    m = len(jobs)
    d1, d2 = _scaled_diff(system.span)
    xi = system.start
    jac = np.zeros((m, GRID.nodes.size, GRID.nodes.size))
    last_step = np.full(m, np.inf)
    done = np.zeros(m, dtype=bool)
    for _ in range(NEWTON_ITERATIONS):
        v = np.einsum("mij,mj->mi", d1, xi)
        h = system.h_r - 0.5 * system.c * xi * (xi + 2.0 * system.d_r)
        if np.any(h <= 0.0):
            raise _height_error(jobs, h, system.times)
        f, f_x, f_v = _partials(system, xi, v)
        res = np.einsum("mij,mj->mi", d2, xi) - f
        res[:, 0] = xi[:, 0]
        res[:, -1] = v[:, 0] - system.v_start
        jac = _newton_matrix(d1, d2, f_x, f_v)
        step = np.linalg.solve(jac, res[:, :, None])[:, :, 0]
        xi = np.where(done[:, None], xi, xi - step)
        size = np.abs(step).max(axis=1)
        scale = 1.0 + np.abs(xi).max(axis=1)
        # each phase stops once converged (a step at the tolerance, or a settled step whose
        # predicted error is below PREDICTED_ERROR), or at the rounding floor of its
        # collocation system (the step no longer shrinks quadratically)
        with np.errstate(divide="ignore", invalid="ignore"):
            predicted = np.where(np.isfinite(last_step), size**3 / last_step**2, np.inf)
        done |= (
            (size <= STEP_TOLERANCE * scale)
            | ((size < STALL_BELOW) & (size > 0.25 * last_step))
            | ((size <= SETTLED_STEP * scale) & (predicted <= PREDICTED_ERROR * scale))
        )
        if done.all():
            break
        last_step = size
    return xi, jac


def fill_lateral(bases: Sequence[BlendBasis]) -> None:
    """The lateral solutions h₁, h₂, p₁, p₂ of ÿ = λ(t)(y − (1 − s) y_k − s y_{k+1}) on each
    basis's grid, λ from its sagittal motion (one stacked collocation solve)."""
    todo = [b for b in bases if "stacked" not in b.lateral]
    if not todo:
        return
    start = np.array([b.time_start for b in todo])
    span = np.array([b.span for b in todo])
    duration = np.array([b.duration for b in todo])
    lam = np.array([b.lam_nodes for b in todo])
    s = load_ratio((start[:, None] + GRID.nodes * span[:, None]) / duration[:, None])
    forcings = np.stack((-lam * (1.0 - s), -lam * s), axis=1)
    values = solve_linear_ivp_batch(GRID, span, lam, forcings)
    stacked = np.concatenate((values, values @ GRID.diff.T / span[:, None, None]), axis=1)
    for b, st in zip(todo, stacked, strict=True):
        st.setflags(write=False)
        b.lateral["stacked"] = st


def _height_error(
    jobs: Sequence[BlendJob], h: FloatArray, times: FloatArray
) -> PendulumHeightError:
    i, j = np.unravel_index(int(np.argmin(h)), h.shape)
    job = jobs[int(i)]
    return PendulumHeightError(
        f"transition {job.step} → {job.step + 1}: during dual support the tangent line of the "
        f"CoM surface's blend {job.segment.number} passes {h[i, j]:.4f} m above the moving "
        f"centre of pressure at t = {times[i, j]:.4f} s into the phase; the pendulum height "
        "must be positive",
        step=job.step,
        segment=job.segment.number,
        height=float(h[i, j]),
        remedy="raise that part of the CoM surface, or widen the blend (com_surface.blend)",
    )
