"""Single support over a blend of the CoM surface, exactly (``docs/method.md`` §10).

On a blend h'' = c; with the foot at (x_f, z_f) and d = x − x_f, the height over the foot of
the surface's tangent line at x is H(x) = H_f − (c/2) d², H_f being the height over the foot of
the blend's parabola extended to it. The pendulum (paper Eqs. 1–6 with z̈ = h'ẍ + h''ẋ²) gives

    ẍ = d (g + c ẋ²) / H,    λ = (g + c ẋ²) / H,    ÿ = λ (y − y_f),

and with u = ẋ², du/dx = 2d(g + cu)/H and dH/dx = −c d, so K = (u + g/c)·H² is constant: the
phase curve is explicit. From a reference state (x_r, u_r), in a form that stays accurate as
c → 0 (where it tends to the line's orbital energy, u = u_r + ω²(d² − d_r²)):

    u(x) = u_r (H_r/H)² + (g/2)(d² − d_r²)(H_r + H)/H².

It is affine in u_r with a positive coefficient, so u stays affine in the apex speed squared.
λ = cK/H³ keeps its sign along the blend.

Time t(x) = ∫ dx/√u has no elementary form: a :class:`BlendProfile` covers the piece with
Chebyshev–Lobatto panels in x (16th order), split until 1/√u is interpolated to 1e-13
(relative) between the nodes, and integrates spectrally (~1e-14 s). On the same nodes the
lateral motion, linear in (e, ė) = (y − y_f, ẏ) with d/dx (e, ė) = (ė/√u, λe/√u), is solved by
collocation: its transfer matrix to ~1e-13. x(t) is Newton's method on t(x) (dt/dx = 1/√u).
Profiles are built many at once (:func:`build_profiles`), and their transfer matrices too
(:func:`prepare_transfers`): a plan has a hundred blend pieces.
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Sequence
from functools import lru_cache
from typing import NamedTuple, Protocol

import numpy as np
from numpy.polynomial import chebyshev as cheb
from numpy.typing import NDArray

from footplan.dynamics.chebyshev import barycentric, barycentric4, chebyshev_grid
from footplan.dynamics.lazy import lazy
from footplan.kernels import compiled

FloatArray = NDArray[np.float64]
ORDER = 16  # Chebyshev order of a panel (17 nodes)
TOLERANCE = 1e-13  # relative interpolation error of 1/√u accepted between a panel's nodes
MAX_SPLITS = 14  # a panel is halved at most this many times
NEWTON_ITERATIONS = 8
EPS = float(np.finfo(float).eps)
TRANSFER_MEMO = 16  # points whose transfer a profile remembers (transfer_at_x)
NOISE_FACTOR = 16.0  # the interpolation error accepted above the rounding floor, in floors
_WEIGHTS: list[float] = chebyshev_grid(ORDER).weights.tolist()


@lru_cache(maxsize=4)
def _integration(order: int) -> FloatArray:
    """Q with (Q f)_j = ∫ from 0 to u_j of the interpolant of f (nodes on [0, 1])."""
    xi = 2.0 * chebyshev_grid(order).nodes - 1.0
    inv = np.linalg.inv(cheb.chebvander(xi, order))
    q = np.empty((order + 1, order + 1))
    for k in range(order + 1):
        q[:, k] = cheb.chebval(xi, cheb.chebint(inv[:, k], lbnd=-1.0))
    q *= 0.5  # dξ = 2 du
    q.setflags(write=False)
    return q


@lru_cache(maxsize=4)
def _midpoint_weights(order: int) -> FloatArray:
    """Barycentric rows evaluating a node vector halfway (in angle) between the nodes."""
    grid = chebyshev_grid(order)
    theta = np.pi * (np.arange(order) + 0.5) / order
    mid = (1.0 - np.cos(theta)) / 2.0
    terms = grid.weights[None, :] / (mid[:, None] - grid.nodes[None, :])
    mat = terms / terms.sum(axis=1, keepdims=True)
    out = np.vstack((mid, mat.T))  # row 0: the points; then (M+1, M) weights
    out.setflags(write=False)
    return out


@lru_cache(maxsize=4)
def _probe_points(order: int) -> FloatArray:
    """The M+1 nodes, then the M midpoints of :func:`_midpoint_weights` (on [0, 1]): a
    panel's u and H at both in one evaluation."""
    out = np.concatenate((chebyshev_grid(order).nodes, _midpoint_weights(order)[0]))
    out.setflags(write=False)
    return out


class BlendDynamics(NamedTuple):
    """The pendulum of one foot over one blend: curvature ``curvature``, foot at ``foot_x``,
    ``foot_height`` H_f, and the reference state (``x_ref``, ``u_ref`` = ẋ²) of the motion
    (a named tuple: a plan makes a hundred)."""

    curvature: float
    foot_x: float
    foot_height: float
    gravity: float
    x_ref: float
    u_ref: float

    def height(self, x: FloatArray | float) -> FloatArray:
        """H(x) = H_f − (c/2)(x − x_f)², as H_r − (c/2)(x − x_r)(d + d_r)
        (:func:`tangent_heights`)."""
        return tangent_heights(self._row, np.asarray(x, dtype=float))[0]

    def affine(self, x: FloatArray | float) -> tuple[FloatArray, FloatArray]:
        """(A, B) with u(x) = A u_ref + B."""
        return speed_terms(self._row, np.asarray(x, dtype=float))

    def speed_squared(self, x: FloatArray | float) -> FloatArray:
        """u = ẋ² at x."""
        a, b = self.affine(x)
        return np.asarray(a * self.u_ref + b)

    def lam(self, x: FloatArray | float, u: FloatArray | float | None = None) -> FloatArray:
        """λ = (g + c u)/H at x (u: ẋ² there, computed when not given)."""
        uu = self.speed_squared(x) if u is None else np.asarray(u, dtype=float)
        return np.asarray((self.gravity + self.curvature * uu) / self.height(x))

    def acceleration(self, x: FloatArray | float) -> FloatArray:
        """ẍ = λ (x − x_f)."""
        return np.asarray(self.lam(x) * (np.asarray(x, dtype=float) - self.foot_x))

    def scalar_affine(self, x: float) -> tuple[float, float]:
        """:meth:`affine` at one x, in plain floats."""
        c, x_f, h_f, g, x_r, _ = self
        d, d_r = x - x_f, x_r - x_f
        h_r = h_f - 0.5 * c * d_r * d_r
        h = h_r - 0.5 * c * (x - x_r) * (d + d_r)
        r = h_r / h
        return r * r, 0.5 * g * (x - x_r) * (d + d_r) * (h_r + h) / (h * h)

    def scalar_speed(self, x: float) -> float:
        """√u at one x, in plain floats (0 where u ≤ 0)."""
        a, b = self.scalar_affine(x)
        u = a * self.u_ref + b
        return math.sqrt(u) if u > 0.0 else 0.0

    def scalar_acceleration(self, x: float) -> float:
        """ẍ at one x, in plain floats."""
        return self.scalar_motion(x)[1]

    def scalar_motion(self, x: float) -> tuple[float, float]:
        """(ẋ, ẍ) at one x, in plain floats: :meth:`scalar_speed` and :meth:`scalar_acceleration`
        from one evaluation of u."""
        c, x_f, h_f, g, x_r, u_r = self
        d, d_r = x - x_f, x_r - x_f
        h_r = h_f - 0.5 * c * d_r * d_r
        h = h_r - 0.5 * c * (x - x_r) * (d + d_r)
        r = h_r / h
        u = r * r * u_r + 0.5 * g * (x - x_r) * (d + d_r) * (h_r + h) / (h * h)
        return math.sqrt(u) if u > 0.0 else 0.0, d * (g + c * u) / h

    @property
    def _row(self) -> FloatArray:
        return self.row

    @property
    def row(self) -> FloatArray:
        """(c, x_f, H_f, g, x_r, u_r): the parameters the vectorised functions take."""
        return np.array(self)


def tangent_heights(row: FloatArray, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(H(x), H_r, d² − d_r²) of the dynamics ``row`` (c, x_f, H_f, g, x_r, u_r; or
    (n, 6, 1)). H = H_r − (c/2)(d² − d_r²) with d² − d_r² = (x − x_r)(d + d_r): on a narrow,
    sharply curved blend H_f is far from H (the parabola extended to the foot), and this form
    keeps the rounding of H at the level of H itself, not of (c/2)d²."""
    c, x_f, h_f, x_r = row[0], row[1], row[2], row[4]
    d_r = x_r - x_f
    h_r = h_f - 0.5 * c * d_r * d_r
    dd = (x - x_r) * (x + x_r - 2.0 * x_f)
    return h_r - 0.5 * c * dd, h_r, dd


def speed_terms(row: FloatArray, x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(A, B) of the dynamics ``row`` (c, x_f, H_f, g, x_r, u_r; or (n, 6, 1)) at x."""
    a, b, _ = speed_and_height_terms(row, x)
    return a, b


def speed_and_height_terms(
    row: FloatArray, x: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(A, B, H) at x: :func:`speed_terms` and the height H (:func:`tangent_heights`), which
    λ = (g + c u)/H needs too."""
    h, h_r, dd = tangent_heights(row, x)
    ratio = h_r / h
    return ratio * ratio, 0.5 * row[3] * dd * (h_r + h) / (h * h), h


class BlendProfile:
    """Time and lateral transfer of a single-support motion over [x_low, x_high] within one
    blend (the module docstring); built by :func:`build_profiles`. Panel arrays: ``x``
    (P, M+1) nodes, ``speed`` √u and ``lam`` λ there, ``time`` from x_low; ``ends`` holds
    x_low = x[0, 0], x_high = x[−1, −1] and the duration t(x_high) − t(x_low) = time[−1, −1]
    as plain floats (read for a whole batch at once)."""

    def __init__(
        self,
        dynamics: BlendDynamics,
        x: FloatArray,
        *,
        speed: FloatArray,
        lam: FloatArray,
        time: FloatArray,
        ends: tuple[float, float, float],
    ) -> None:
        self.dynamics = dynamics
        self.x, self.speed, self.lam, self.time = x, speed, lam, time
        self.x_low, self.x_high, self.duration_s = ends
        self._transfer: FloatArray | None = None
        self._memo: dict[float, tuple[float, float, float, float]] = {}

    @lazy
    def starts(self) -> FloatArray:
        """x at the start of each panel (built on first use: most profiles never need it)."""
        return np.ascontiguousarray(self.x[:, 0])

    @lazy
    def t_starts(self) -> FloatArray:
        """t at the start of each panel."""
        return np.ascontiguousarray(self.time[:, 0])

    def _panel_of_x(self, x: FloatArray) -> NDArray[np.intp]:
        i = np.searchsorted(self.starts, x, side="right") - 1
        return np.clip(i, 0, self.starts.size - 1)

    def time_at(self, x: FloatArray | float) -> FloatArray:
        """t(x) − t(x_low), s (vectorised)."""
        xa = np.atleast_1d(np.asarray(x, dtype=float))
        p = self._panel_of_x(xa)
        return _interpolate(self.x[p], xa, self.time[p])

    def x_at_time(self, t: FloatArray | float) -> FloatArray:
        """x where t(x) − t(x_low) = t (vectorised): Newton's method from the node table."""
        ta = np.atleast_1d(np.asarray(t, dtype=float))
        p = np.clip(np.searchsorted(self.t_starts, ta, side="right") - 1, 0, self.starts.size - 1)
        params = np.broadcast_to(self.dynamics._row[:, None], (6, ta.size))
        return x_on_panels(self.x[p], self.time[p], params, ta)

    # -- one point at a time, in plain floats (the planner's scalar queries) ----------------

    @lazy
    def _rows(self) -> tuple[list[float], list[float], list[list[float]], list[list[float]]]:
        xs, ts = self.x.tolist(), self.time.tolist()
        return [row[0] for row in xs], [row[0] for row in ts], xs, ts

    def time_at_x(self, x: float) -> float:
        """:meth:`time_at` at one x; at x_low (a cut piece's start, asked once of most
        profiles) the node's own time, without the node lists."""
        if x == self.x_low:
            return float(self.time[0, 0])
        starts, _, xs, ts = self._rows
        i = min(max(bisect.bisect_right(starts, x) - 1, 0), len(starts) - 1)
        return barycentric(xs[i], _WEIGHTS, x, ts[i])

    def x_at(self, t: float) -> float:
        """:meth:`x_at_time` at one t: Newton's method on t(x) from the chord of the node
        interval that brackets t."""
        _, t_starts, xs, ts = self._rows
        i = min(max(bisect.bisect_right(t_starts, t) - 1, 0), len(t_starts) - 1)
        nodes, times = xs[i], ts[i]
        j = min(max(bisect.bisect_right(times, t) - 1, 0), ORDER - 1)
        t0, t1, x0, x1 = times[j], times[j + 1], nodes[j], nodes[j + 1]
        x = x0 + (x1 - x0) * min(max((t - t0) / (t1 - t0), 0.0), 1.0) if t1 > t0 else x0
        lo, hi = nodes[0], nodes[-1]
        for _ in range(NEWTON_ITERATIONS):
            speed = self.dynamics.scalar_speed(x)
            step = (t - barycentric(nodes, _WEIGHTS, x, times)) * speed
            x = min(max(x + step, lo), hi)
            if abs(step) <= 2e-16 * (1.0 + abs(x)) + 4.0 * EPS * abs(t) * speed:
                break  # (:func:`newton_floor`, in plain floats)
        return x

    def transfer_at_x(self, x: float) -> tuple[float, float, float, float]:
        """:meth:`transfer` at one x, row-major (Φ11, Φ12, Φ21, Φ22); remembered (the planner
        asks for the same piece ends several times; at most :data:`TRANSFER_MEMO` points, a
        profile kept across replans being asked about new points each time)."""
        found = self._memo.get(x)
        if found is None:
            if x == self.x_high and x != self.x[-1, 0]:
                # (the profile's end, mostly a piece's: the last node's Φ, as below, without
                # the node lists)
                a11, a12, a21, a22 = self.transfer_nodes[-1, -1].ravel().tolist()
                found = (a11, a12, a21, a22)
            else:
                found = self._transfer_within(x)
            if len(self._memo) >= TRANSFER_MEMO:
                self._memo.clear()
            self._memo[x] = found
        return found

    def _transfer_within(self, x: float) -> tuple[float, float, float, float]:
        """Φ(x) on x's panel: a node's own where x is one, else interpolated."""
        starts, _, xs, _ = self._rows
        i = min(max(bisect.bisect_right(starts, x) - 1, 0), len(starts) - 1)
        nodes = xs[i]
        node = -1 if x == nodes[-1] and x != nodes[0] else (0 if x == nodes[0] else None)
        if node is None:
            return barycentric4(nodes, _WEIGHTS, x, self._transfer_rows[i])
        # (a panel's end or start, mostly a piece's: that node's Φ, as barycentric4 gives it,
        # without the lists of every node)
        a11, a12, a21, a22 = self.transfer_nodes[i, node].ravel().tolist()
        return a11, a12, a21, a22

    @lazy
    def _transfer_rows(self) -> list[list[list[float]]]:
        """Φ at the nodes as plain lists: (Φ11, Φ12, Φ21, Φ22) per node, per panel."""
        rows: list[list[list[float]]] = self.transfer_nodes.reshape(
            self.x.shape[0], ORDER + 1, 4
        ).tolist()
        return rows

    @property
    def transfer_nodes(self) -> FloatArray:
        """Φ (P, M+1, 2, 2): the lateral transfer from x_low to each node,
        (e, ė)(x) = Φ(x) (e, ė)(x_low)."""
        if self._transfer is None:
            prepare_transfers([self])
        assert self._transfer is not None
        return self._transfer

    def transfer(self, x: FloatArray | float) -> FloatArray:
        """Φ(x) (n, 2, 2) from x_low, interpolated on the nodes."""
        xa = np.atleast_1d(np.asarray(x, dtype=float))
        p = self._panel_of_x(xa)
        phi = self.transfer_nodes[p].reshape(xa.size, ORDER + 1, 4)
        return _interpolate_many(self.x[p], xa, phi).reshape(xa.size, 2, 2)


def dynamics_rows(dynamics: Sequence[BlendDynamics]) -> FloatArray:
    """The (n, 6) rows (c, x_f, H_f, g, x_r, u_r) of many dynamics: read as one flat stream
    (``np.array`` of a list of named tuples takes each through the generic sequence protocol,
    ~6× slower for a plan's hundred; the same values)."""
    flat = itertools.chain.from_iterable(dynamics)
    return np.fromiter(flat, dtype=float, count=6 * len(dynamics)).reshape(len(dynamics), 6)


class ProfileRequest(NamedTuple):
    """A profile to build: the dynamics and the x range (a named tuple: a plan asks for a
    hundred at once)."""

    dynamics: BlendDynamics
    x_low: float
    x_high: float


class Wanted(Protocol):
    """What :func:`build_profiles` reads of a request: a :class:`ProfileRequest`, or a record
    that carries those fields (a swept blend piece is its own request)."""

    @property
    def dynamics(self) -> BlendDynamics: ...

    @property
    def x_low(self) -> float: ...

    @property
    def x_high(self) -> float: ...


def build_profiles(requests: Sequence[Wanted]) -> list[BlendProfile]:
    """The profiles of many blend pieces at once: panels split adaptively (all pieces
    together, round by round), then √u, λ and the spectral time integral on every panel."""
    if not requests:
        return []
    mids, probes = _midpoint_weights(ORDER), _probe_points(ORDER)
    rows = dynamics_rows([r.dynamics for r in requests])  # (n, 6)
    owner = np.arange(len(requests))
    lo = np.array([r.x_low for r in requests])
    hi = np.array([r.x_high for r in requests])
    # each accepted panel: owner, ends, and its nodes, u and λ there (as the final table needs)
    accepted: list[
        tuple[NDArray[np.intp], FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]
    ] = []
    for depth in range(MAX_SPLITS + 1):
        # u, H and 1/√u at the nodes and the midpoints at once (elementwise: the values each
        # would have alone), then split: the nodes' columns first
        points = lo[:, None] + (hi - lo)[:, None] * probes
        params = (rows if depth == 0 else rows[owner]).T[:, :, None]  # (6, m, 1)
        a, b, h = speed_and_height_terms(params, points)
        u_all = a * params[5] + b
        f_all = 1.0 / np.sqrt(u_all)
        nodes, u = np.ascontiguousarray(points[:, : ORDER + 1]), u_all[:, : ORDER + 1]
        f, exact = np.ascontiguousarray(f_all[:, : ORDER + 1]), f_all[:, ORDER + 1 :]
        err = np.abs(f @ mids[1:] - exact).max(axis=1) / np.abs(f).max(axis=1)
        # the rounding of x itself (ε|x|) moves f = u^(-1/2) by |λ d / u|·ε|x| relative: on a
        # sharp blend that floor is above TOLERANCE and halving the panel does not lower it
        lam = (params[3] + params[0] * u) / h[:, : ORDER + 1]
        slope = lam * (nodes - params[1])
        floor = NOISE_FACTOR * EPS * np.abs(nodes * slope / u).max(axis=1)
        ok = (err <= TOLERANCE + floor) | ~np.isfinite(err) | (depth == MAX_SPLITS)
        if ok.all():
            accepted.append((owner, lo, hi, nodes, u, lam))
            break
        accepted.append((owner[ok], lo[ok], hi[ok], nodes[ok], u[ok], lam[ok]))
        mid = 0.5 * (lo[~ok] + hi[~ok])
        owner = np.repeat(owner[~ok], 2)
        lo, hi = np.column_stack((lo[~ok], mid)).ravel(), np.column_stack((mid, hi[~ok])).ravel()
    own, a_lo, a_hi, x, u, lam = accepted[0]  # (every panel accepted at once: in order)
    if len(accepted) > 1:  # panels in profile order, and in x within each
        own = np.concatenate([p[0] for p in accepted])
        a_lo, a_hi = (
            np.concatenate([p[1] for p in accepted]),
            np.concatenate([p[2] for p in accepted]),
        )
        order = np.lexsort((a_lo, own))
        own, a_lo, a_hi = own[order], a_lo[order], a_hi[order]
        x = np.concatenate([p[3] for p in accepted])[order]
        u = np.concatenate([p[4] for p in accepted])[order]
        lam = np.concatenate([p[5] for p in accepted])[order]
    width = (a_hi - a_lo)[:, None]
    speed = np.sqrt(u)
    local = (width / speed) @ _integration(ORDER).T  # ∫ dx/√u within each panel
    if x.shape[0] == len(requests):  # one panel each (most plans): the rows as (1, M+1) views
        # (a panel's times are its own integral: no offset, whose +0.0 would leave them as
        # they are — local holds no −0.0, its first column a sum of products ≥ 0)
        ends = zip(x[:, 0].tolist(), x[:, -1].tolist(), local[:, -1].tolist(), strict=True)
        per = (part.reshape(-1, 1, ORDER + 1) for part in (x, speed, lam, local))
        return [
            BlendProfile(req.dynamics, xp, speed=sp, lam=lp, time=tp, ends=e)
            for req, xp, sp, lp, tp, e in zip(requests, *per, ends, strict=True)
        ]
    bounds = np.searchsorted(own, np.arange(len(requests) + 1))
    # each panel's start time: the durations of the panels before it, of the same profile
    before = np.concatenate(([0.0], np.cumsum(local[:, -1])))
    offsets = before[:-1] - before[bounds[:-1]][own]
    time = local + offsets[:, None]
    first, last = bounds[:-1], bounds[1:] - 1  # (each profile's first and last panel)
    ends = zip(x[first, 0].tolist(), x[last, -1].tolist(), time[last, -1].tolist(), strict=True)
    return [
        BlendProfile(
            req.dynamics, x[lo:hi], speed=speed[lo:hi], lam=lam[lo:hi], time=time[lo:hi], ends=e
        )
        for req, lo, hi, e in zip(
            requests, bounds[:-1].tolist(), bounds[1:].tolist(), ends, strict=True
        )
    ]


def prepare_transfers(profiles: Sequence[BlendProfile]) -> None:
    """Solve the lateral transfer matrices of the profiles that lack them, all panels at once
    (:func:`panel_transfers`); panels chained in x."""
    todo = [p for p in profiles if p._transfer is None]
    if not todo:
        return
    local = _local_transfers(
        np.concatenate([p.x for p in todo]),
        np.concatenate([p.speed for p in todo]),
        np.concatenate([p.lam for p in todo]),
    )
    start = 0
    for prof in todo:
        count = prof.x.shape[0]
        part = local[start : start + count]
        start += count
        if count == 1:
            prof._transfer = part
            continue
        out = np.empty_like(part)
        acc = np.eye(2)
        for i in range(count):  # Φ(x) = Φ_panel(x) · Φ(panel start)
            out[i] = part[i] @ acc
            acc = out[i, -1]
        prof._transfer = out


@lru_cache(maxsize=4)
def _rate_integration(order: int) -> FloatArray:
    """Q₁ (M × M) on [0, 1]: (Q₁ f)_i = ∫ from 0 to u_i of the polynomial of degree M − 1
    through the values f_j at the nodes u_1 … u_M (u_0 = 0 left out)."""
    xi = 2.0 * chebyshev_grid(order).nodes[1:] - 1.0
    inv = np.linalg.inv(cheb.chebvander(xi, order - 1))
    q = np.empty((order, order))
    for k in range(order):
        q[:, k] = cheb.chebval(xi, cheb.chebint(inv[:, k], lbnd=-1.0))
    q *= 0.5  # dξ = 2 du
    q.setflags(write=False)
    return q


def _local_transfers(x: FloatArray, speed: FloatArray, lam: FloatArray) -> FloatArray:
    """:func:`panel_transfers` by the compiled loop of :mod:`footplan.kernels.panel_transfers`
    when numba is there (numpy where it is not, or where a result is not finite)."""
    kernel = compiled("panel_transfers")
    if kernel is not None:
        out = np.empty((x.shape[0], x.shape[1], 2, 2))
        if kernel(x, speed, lam, _rate_integration(x.shape[1] - 1), out):
            return out
    return panel_transfers(x, speed, lam)


def panel_transfers(x: FloatArray, speed: FloatArray, lam: FloatArray) -> FloatArray:
    """Φ (P, M+1, 2, 2) of the lateral motion on each panel from its start, (e, ė)(x) =
    Φ(x) (e, ė)(panel start): ``x``, ``speed`` √u and ``lam`` λ at the nodes (P, M+1).

    Collocation of d/dx (e, ė) = (ė/v, λe/v) at the nodes x_1 … x_M, the state at x_0 given:
    e and ė are polynomials of degree M whose derivatives (degree M − 1) take those values at
    those M nodes, so with Q the integration matrix of the M nodes (:func:`_rate_integration`,
    times the width W)

        e = e₀ + W Q (ė/v),    ė = ė₀ + W Q (λe/v)    at x_1 … x_M,

    and eliminating e leaves (I − W² Q (λ/v) Q (1/v)) ė = ė₀ + e₀ W Q (λ/v): M unknowns, a
    matrix close to I (well conditioned however narrow the panel), for the starts (1, 0) and
    (0, 1) at once."""
    n, m1 = x.shape
    wq = (x[:, -1] - x[:, 0])[:, None, None] * _rate_integration(m1 - 1)  # (P, M, M)
    inv_v = 1.0 / speed[:, 1:]
    gain = lam[:, 1:] * inv_v
    system = -(wq * gain[:, None, :]) @ (wq * inv_v[:, None, :])
    diag = np.arange(m1 - 1)
    system[:, diag, diag] += 1.0
    rhs = np.stack((wq @ gain[:, :, None], np.ones((n, m1 - 1, 1))), axis=2)[..., 0]
    phi = np.empty((n, m1, 2, 2))
    phi[:, 0] = np.eye(2)
    phi[:, 1:, 1, :] = np.linalg.solve(system, rhs)  # ė at the nodes, from each start
    phi[:, 1:, 0, :] = wq @ (inv_v[:, :, None] * phi[:, 1:, 1, :])
    phi[:, 1:, 0, 0] += 1.0
    return phi


def x_on_panels(
    nodes: FloatArray, times: FloatArray, params: FloatArray, t: FloatArray
) -> FloatArray:
    """x at times t, each on its own panel: ``nodes`` and ``times`` (n, M+1) are the panel's x
    and t at its nodes, ``params`` (6, n) the dynamics rows; Newton's method on the panel's
    t(x) interpolant (dt/dx = 1/√u) from the chord of the node interval that brackets t."""
    j = np.clip((times < t[:, None]).sum(axis=1) - 1, 0, ORDER - 1)
    k = np.arange(t.size)
    t0, t1 = times[k, j], times[k, j + 1]
    x0, x1 = nodes[k, j], nodes[k, j + 1]
    span = np.where(t1 > t0, t1 - t0, 1.0)
    x = x0 + (x1 - x0) * np.clip((t - t0) / span, 0.0, 1.0)
    lo, hi = nodes[:, 0], nodes[:, -1]
    for _ in range(NEWTON_ITERATIONS):
        a, b = speed_terms(params, x)
        v = np.sqrt(np.maximum(a * params[5] + b, 0.0))
        step = (t - _interpolate(nodes, x, times)) * v
        x = np.clip(x + step, lo, hi)
        if np.all(np.abs(step) <= newton_floor(x, t, v)):
            break
    return np.asarray(x, dtype=float)


def newton_floor(x: FloatArray | float, t: FloatArray | float, v: FloatArray | float) -> FloatArray:
    """The smallest Newton step on t(x) = t that still means something: the rounding of x
    (2e-16 (1 + |x|)) plus that of t − t(x) carried into x (ε|t| per unit, times ẋ, with a
    margin of 4). Without the second term a point late in a long profile (t of seconds)
    oscillates by a few 1e-15 m for ever and keeps every point iterating to the cap."""
    return np.asarray(2e-16 * (1.0 + np.abs(x)) + 4.0 * EPS * np.abs(t) * v)


def panel_kinematics(
    nodes: FloatArray, times: FloatArray, params: FloatArray, t: FloatArray, *, phi: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """(x, ẋ, ẍ, λ, Φ) at times t, each on its own panel (:func:`x_on_panels`); ``phi``
    (n, M+1, 4) the lateral transfer at the panel's nodes, interpolated at x(t) → (n, 4)."""
    x = x_on_panels(nodes, times, params, t)
    a, b, h = speed_and_height_terms(params, x)
    u = np.maximum(a * params[5] + b, 0.0)
    lam = (params[3] + params[0] * u) / h
    return x, np.sqrt(u), lam * (x - params[1]), lam, _interpolate_many(nodes, x, phi)


def _interpolate(nodes: FloatArray, x: FloatArray, values: FloatArray) -> FloatArray:
    """Barycentric interpolation of each row of ``values`` at its own point: rows of
    ``nodes`` (n, M+1) are the Chebyshev–Lobatto nodes of a panel, ``x`` (n,)."""
    return _interpolate_many(nodes, x, values[:, :, None])[:, 0]


def _interpolate_many(nodes: FloatArray, x: FloatArray, values: FloatArray) -> FloatArray:
    """:func:`_interpolate` of several columns: ``values`` (n, M+1, k) → (n, k)."""
    weights = chebyshev_grid(ORDER).weights
    diff = x[:, None] - nodes
    exact = diff == 0.0
    diff = np.where(exact, 1.0, diff)
    terms = weights[None, :] / diff
    terms = np.where(exact.any(axis=1)[:, None], exact.astype(float), terms)
    return np.asarray(np.einsum("ij,ijk->ik", terms, values) / terms.sum(axis=1)[:, None])
