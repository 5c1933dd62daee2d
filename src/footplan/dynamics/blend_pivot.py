"""Dual support over a blend of the CoM surface (``docs/method.md`` §10).

With the virtual pivot q(s) and h'' = c on the blend, zero moment about the CoM and
z̈ = h'ẍ + cẋ² give λ (h − z_q − h'(x − x_q)) = g + cẋ², so

    ẍ = λ (x − x_q(s)),   λ = (g + c ẋ²) / H_q,   H_q = A(t) − (c/2)(x − x_q)²,

A(t) = h_c(x_q) − z_q the height over the pivot of the blend's parabola extended to it. λ now
depends on ẋ: the sagittal motion is nonlinear. It is solved by Chebyshev collocation
(order 20) on [t_s, t_e], from the state at t_s, by Newton's method on the collocation system
— whose Jacobian also gives the sensitivity ∂(x, ẋ)(t)/∂(x, ẋ)(t_s) the shooting needs. t_e is
where the CoM leaves the blend (found on the interpolant) or the end of the phase. Once x(t)
is known, λ(t) is, and the lateral motion ÿ = λ (y − y_q) is linear again: its solutions
h₁, h₂, p₁, p₂ on the same grid, as on a line (:mod:`footplan.dynamics.pivot_bases`).

All transitions on a blend in a round are solved together (stacked LAPACK solves).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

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


@dataclass(frozen=True)
class BlendJob:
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
    sensitivity: FloatArray  # (2, 2, M+1): rows x, ẋ; columns ∂/∂x_s, ∂/∂v_s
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


def solve_blends(jobs: Sequence[BlendJob]) -> list[BlendBasis]:
    """The sagittal motion of each job over its blend (the module docstring), all together: an
    interval is lengthened (×1.5, up to the phase's end) while the CoM has not left the blend."""
    if not jobs:
        return []
    m = len(jobs)
    x_end = np.array([j.segment.x_end for j in jobs])
    t_s = np.array([j.time_start for j in jobs])
    big_t = np.array([j.duration for j in jobs])
    x_s = np.array([j.x_start for j in jobs])
    v_s = np.array([j.v_start for j in jobs])
    guess = t_s + LOOKAHEAD * np.maximum(x_end - x_s, 0.0) / np.maximum(v_s, 1e-9)
    t_e = np.minimum(np.maximum(guess, t_s + 1e-6 * big_t), big_t)
    out: list[BlendBasis | None] = [None] * m
    todo = np.arange(m)
    for _ in range(40):
        sols = _collocate([jobs[i] for i in todo.tolist()], t_e[todo])
        again = []
        for i, sol in zip(todo.tolist(), sols, strict=True):
            left = sol.sagittal_nodes[0, -1] >= x_end[i] or sol.time_end >= big_t[i]
            if left:
                out[i] = sol
            else:
                t_e[i] = min(t_s[i] + 1.5 * (t_e[i] - t_s[i]), big_t[i])
                again.append(i)
        if not again:
            break
        todo = np.array(again)
    assert all(o is not None for o in out)
    return [o for o in out if o is not None]


def _collocate(jobs: Sequence[BlendJob], t_end: FloatArray) -> list[BlendBasis]:
    """Newton's method on the collocation system of ẍ = f(t, x, ẋ) on [t_s, t_end], batched:
    rows 1…M−1 the ODE at the interior nodes, row 0 x(t_s) = x_s, row M ẋ(t_s) = v_s."""
    m = len(jobs)
    n1 = GRID.nodes.size
    t_s = np.array([j.time_start for j in jobs])
    span = t_end - t_s
    big_t = np.array([j.duration for j in jobs])[:, None]
    g = np.array([j.gravity for j in jobs])[:, None]
    c = np.array([j.segment.curvature for j in jobs])[:, None]
    feet = np.array([(j.trailing[0], j.leading[0]) for j in jobs])
    heights = np.array([(j.trailing[2], j.leading[2]) for j in jobs])
    times = t_s[:, None] + span[:, None] * GRID.nodes[None, :]
    s = load_ratio(times / big_t)
    x_q = _pivot(s, feet)
    z_q = _pivot(s, heights)
    x0 = np.array([j.segment.x_start for j in jobs])[:, None]
    slope = np.array([j.segment.slope for j in jobs])[:, None]
    intercept = np.array([j.segment.intercept for j in jobs])[:, None]
    d1 = GRID.diff[None, :, :] / span[:, None, None]
    d2 = GRID.diff2[None, :, :] / (span * span)[:, None, None]
    # local coordinates: ξ = x − x_r with x_r the entry point, and the pivot's tangent-line
    # height H_r there; H = H_r − (c/2) ξ (ξ + 2 d_r), d_r = x_r − x_q (cf. blend_profile)
    x_r = np.array([j.x_start for j in jobs])[:, None]
    v_start = np.array([j.v_start for j in jobs])
    d_r = x_r - x_q
    h_r = intercept + slope * x_r + 0.5 * c * (x_r - x0) ** 2 - z_q
    h_r -= (slope + c * (x_r - x0)) * d_r
    a_start = (g[:, 0] + c[:, 0] * v_start * v_start) * d_r[:, 0] / h_r[:, 0]
    tau = times - t_s[:, None]
    xi = v_start[:, None] * tau + 0.5 * a_start[:, None] * tau * tau
    rows = np.arange(1, n1 - 1)
    jac = np.zeros((m, n1, n1))
    last_step = np.full(m, np.inf)
    done = np.zeros(m, dtype=bool)
    for _ in range(NEWTON_ITERATIONS):
        v = np.einsum("mij,mj->mi", d1, xi)
        d = xi + d_r
        h = h_r - 0.5 * c * xi * (xi + 2.0 * d_r)
        if np.any(h <= 0.0):
            raise _height_error(jobs, h, times)
        pull = g + c * v * v
        f = pull * d / h
        f_x = pull / h * (1.0 + c * d * d / h)
        f_v = 2.0 * c * v * d / h
        res = np.einsum("mij,mj->mi", d2, xi) - f
        res[:, 0] = xi[:, 0]
        res[:, -1] = v[:, 0] - v_start
        jac[:] = d2 - f_v[:, :, None] * d1
        jac[:, rows, rows] -= f_x[:, rows]
        jac[:, 0, :] = 0.0
        jac[:, 0, 0] = 1.0
        jac[:, -1, :] = d1[:, 0, :]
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
    v = np.einsum("mij,mj->mi", d1, xi)
    h = h_r - 0.5 * c * xi * (xi + 2.0 * d_r)
    lam = (g + c * v * v) / h
    x = x_r + xi
    unit = np.zeros((m, n1, 2))
    unit[:, 0, 0] = 1.0
    unit[:, -1, 1] = 1.0
    sens_x = np.linalg.solve(jac, unit)  # (m, M+1, 2): ∂x_j/∂(x_s, v_s)
    sens_v = np.einsum("mij,mjk->mik", d1, sens_x)
    # all phases' node arrays in two stacks (each basis holds its rows): (m, 2, M+1) x, ẋ and
    # (m, 2 rows, 2 columns, M+1) the sensitivity
    sagittal = np.stack((x, v), axis=1)
    sens = np.stack((sens_x.transpose(0, 2, 1), sens_v.transpose(0, 2, 1)), axis=1)
    starts, ends = t_s.tolist(), np.asarray(t_end, dtype=float).tolist()
    return [
        BlendBasis(
            segment=job.segment,
            duration=job.duration,
            gravity=job.gravity,
            time_start=starts[i],
            time_end=ends[i],
            sagittal_nodes=sagittal[i],
            sensitivity=sens[i],
            lam_nodes=lam[i],
        )
        for i, job in enumerate(jobs)
    ]


def fill_lateral(bases: Sequence[BlendBasis]) -> None:
    """The lateral solutions h₁, h₂, p₁, p₂ of ÿ = λ(t)(y − (1 − s) y_k − s y_{k+1}) on each
    basis's grid, λ from its sagittal motion (one stacked collocation solve)."""
    todo = [b for b in bases if "stacked" not in b.lateral]
    if not todo:
        return
    span = np.array([b.span for b in todo])
    lam = np.array([b.lam_nodes for b in todo])
    s = load_ratio(np.array([b.node_times / b.duration for b in todo]))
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
