"""The kinked surface's phase curves as plain lists: what the ``"auto"`` blend widths read
(``docs/method.md`` §3, §5, §10).

The width estimate (:mod:`footplan.planning.blends`) needs, per transition k → k+1 on the
polyline with every corner a kink, ẋ² along the forward curve of foot k and the backward curve
of foot k+1, their instant switch x and — for the reach of a dual phase — the switch speed and
the step's duration. On a line ẋ² = σ + ω²(x − x_f)² with σ constant, so the sweep over the
lines keeps (σ, ω) per piece; the switch is the root of the quadratic D of §5 on the interval
where D changes sign (:func:`footplan.planning.transition.line_root`); the switch's times are
hyperbolic times (§3), of the switch's pieces and those between it and the apexes only, and
only when the widths ask: mostly the bounds of the duration from the speeds' monotony decide
what they compare it with.

Every value is the one :func:`footplan.dynamics.exact_curve.build_exact_curves` and
:func:`footplan.planning.transition.find_switch_exact` give on the kinked surface — the same
operations in the same order, so the same bits — without the curve objects, the surface's
segments, the blend machinery or the hyperbolic times of the pieces the switch does not need.
Where those would raise an :class:`~footplan.errors.InfeasiblePlanError` (a pendulum height
not positive, a curve that stops, curves that do not cross) :func:`kinked_transitions` gives
``None``.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

from footplan.dynamics.exact_curve import closest_square, hyperbolic_time
from footplan.dynamics.surface import polyline_slopes
from footplan.planning.transition import line_root, piece_at, sign_change
from footplan.scenario.model import Scenario, StepSpec


class LinePiece(NamedTuple):
    """A curve over one line (or the part of it between the feet): ẋ at its ends, ω and the
    orbital energy σ (the fields of :class:`~footplan.dynamics.exact_curve.CurvePiece` the
    widths read)."""

    x_start: float
    x_end: float
    velocity_start: float
    velocity_end: float
    omega: float
    orbital_energy: float


class LineCurve(NamedTuple):
    """The curve over the stance foot at ``foot_x`` from its apex (``anchor_velocity``):
    ``pieces`` in x order, their x starts in ``starts``; ``forward`` when the apex is the
    left end (foot k's curve), else the right end (foot k+1's). ``speed_squared`` is
    x ↦ ẋ(x)² (:func:`speed_squared`)."""

    foot_x: float
    anchor_velocity: float
    pieces: list[LinePiece]
    starts: list[float]
    forward: bool
    speed_squared: Callable[[float], float]

    def time_at(self, x: float) -> float:
        """Time at x relative to the apex (:meth:`ExactCurve.time_at`): the pieces' hyperbolic
        times from the apex to x's piece summed in the sweep's order, then the partial one."""
        i = bisect.bisect_right(self.starts, x) - 1
        i = i if i > 0 else 0
        pieces, f = self.pieces, self.foot_x
        t = 0.0
        between = range(i) if self.forward else range(len(pieces) - 1, i - 1, -1)
        for j in between:
            p = pieces[j]
            dt = hyperbolic_time(
                p.omega, (p.x_start - f, p.velocity_start), (p.x_end - f, p.velocity_end)
            )
            t = t + dt if self.forward else t - dt
        p = pieces[i]
        return t + hyperbolic_time(
            p.omega, (p.x_start - f, p.velocity_start), (x - f, self.velocity_at(x))
        )

    def velocity_at(self, x: float) -> float:
        """ẋ at x (:meth:`ExactCurve.velocity_at`)."""
        i = bisect.bisect_right(self.starts, x) - 1
        p = self.pieces[i if i > 0 else 0]
        d = x - self.foot_x
        v_sq = p.orbital_energy + p.omega * p.omega * d * d
        return math.sqrt(v_sq) if v_sq > 0.0 else 0.0


DURATION_MARGIN = 1e-6  # relative: bounds of a step's duration, widened past its rounding


class KinkedTransition(NamedTuple):
    """Transition k on the kinked surface: the two curves and the instant switch's x and
    speed; the step's duration apex to apex with that switch when asked for
    (:meth:`step_duration`), with cheap bounds (:meth:`duration_bounds`)."""

    forward: LineCurve
    backward: LineCurve
    switch_x: float
    switch_velocity: float

    def step_duration(self) -> float:
        """t_k(x_sw) − t_{k+1}(x_sw): the curves' times at the switch (:meth:`LineCurve.time_at`,
        as :attr:`Switch.step_duration_s` of the exact switch)."""
        return self.forward.time_at(self.switch_x) - self.backward.time_at(self.switch_x)

    def duration_bounds(self) -> tuple[float, float]:
        """(low, high) around :meth:`step_duration` without its hyperbolic times: on the
        forward curve ẋ grows from v_k at x_k to the switch speed v_sw (ẋ² = σ + ω²(x − x_k)²
        on each line, x ≥ x_k), on the backward one it falls from v_sw to v_{k+1} at x_{k+1};
        so the time of each side lies between its distance over v_sw and over its apex speed.
        Widened by :data:`DURATION_MARGIN` (relative) past the rounding of the exact times;
        high is infinite where an apex speed is 0."""
        d_f = self.switch_x - self.forward.foot_x
        d_b = self.backward.foot_x - self.switch_x
        v_f, v_b, v_sw = (
            self.forward.anchor_velocity,
            self.backward.anchor_velocity,
            self.switch_velocity,
        )
        low = (d_f + d_b) / v_sw if v_sw > 0.0 else 0.0
        high = d_f / v_f + d_b / v_b if v_f > 0.0 and v_b > 0.0 else math.inf
        return low * (1.0 - DURATION_MARGIN), high * (1.0 + DURATION_MARGIN)


def kinked_transitions(
    points: Sequence[tuple[float, float]], scenario: Scenario
) -> list[KinkedTransition] | None:
    """Every transition of ``scenario`` on the polyline through ``points`` with its corners
    kinked (the module docstring). ``None`` where the exact curves or switches would raise an
    :class:`~footplan.errors.InfeasiblePlanError` (the caller estimates without them)."""
    xs = [p[0] for p in points]
    lines = polyline_slopes(points)
    steps, g = scenario.steps, scenario.gravity
    curves = []
    for k in range(len(steps) - 1):
        a, b = steps[k], steps[k + 1]
        bounds, on = _spans(xs, lines, a.x, b.x)
        fwd = _sweep(bounds, on, a, g, forward=True)
        bwd = _sweep(bounds, on, b, g, forward=False)
        if fwd is None or bwd is None:
            return None
        curves.append((fwd, bwd))
    out = []
    for fwd, bwd in curves:
        found = _switch(fwd, bwd)
        if found is None:
            return None
        out.append(found)
    return out


def _spans(
    xs: Sequence[float], lines: Sequence[tuple[float, float]], x_low: float, x_high: float
) -> tuple[list[float], list[tuple[float, float]]]:
    """The boundaries x_low, breakpoints strictly between, x_high and the (slope, intercept) of
    the line over each interval: :meth:`ComSurface.spans` of the kinked surface (beyond the
    polyline's ends its end lines, extended)."""
    n = len(xs) - 2  # (the last line's index)
    first = min(max(bisect.bisect_right(xs, x_low) - 1, 0), n)
    last = min(max(bisect.bisect_left(xs, x_high) - 1, 0), n)
    if first == last:
        return [x_low, x_high], [lines[first]]
    return [x_low, *xs[first + 1 : last + 1], x_high], list(lines[first : last + 1])


def _sweep(
    bounds: Sequence[float],
    on: Sequence[tuple[float, float]],
    step: StepSpec,
    gravity: float,
    *,
    forward: bool,
) -> LineCurve | None:
    """The curve over the foot of ``step`` from its apex, at the left end of ``bounds``
    (``forward``) or the right: :func:`build_exact_curves`' sweep over lines; ``None`` where
    that raises (a height over the foot not positive, ẋ reaching 0)."""
    pieces: list[LinePiece] = []
    foot_x, foot_z, apex_velocity = step.x, step.foot_z, step.apex_velocity
    v = apex_velocity
    order = range(len(on)) if forward else range(len(on) - 1, -1, -1)
    for j in order:
        slope, intercept = on[j]
        x0, x1 = bounds[j], bounds[j + 1]
        d0, d1 = x0 - foot_x, x1 - foot_x
        height = intercept + slope * foot_x - foot_z  # (pendulum.omega_squared on a line)
        if height <= 0.0:
            return None
        w2 = gravity / height
        w = math.sqrt(w2)
        sigma = v * v - w2 * d0 * d0 if forward else v * v - w2 * d1 * d1
        if sigma + w2 * closest_square(d0, d1) <= 0.0:
            return None
        if forward:
            v1 = math.sqrt(sigma + w2 * d1 * d1)
            pieces.append(LinePiece(x0, x1, v, v1, w, sigma))
            v = v1
        else:
            v0 = math.sqrt(sigma + w2 * d0 * d0)
            pieces.append(LinePiece(x0, x1, v0, v, w, sigma))
            v = v0
    if not forward:
        pieces.reverse()
    starts = list(bounds[:-1])
    u = speed_squared(starts, pieces, foot_x)
    return LineCurve(foot_x, apex_velocity, pieces, starts, forward, u)


def speed_squared(
    starts: list[float], pieces: Sequence[LinePiece], foot_x: float
) -> Callable[[float], float]:
    """x ↦ ẋ(x)² along a curve, as :meth:`ExactCurve.velocity_at` squared: √(σ + ω·ω (x −
    x_f)²)² (the same products in the same order), the pieces (x starts ``starts``) looked up
    in plain lists: the width rounds ask a few hundred times per plan."""
    lines = [(p.orbital_energy, p.omega * p.omega) for p in pieces]
    find, sqrt = bisect.bisect_right, math.sqrt

    def at(x: float) -> float:
        i = find(starts, x) - 1
        sigma, w2 = lines[i if i > 0 else 0]
        d = x - foot_x
        v_sq = sigma + w2 * d * d
        return (sqrt(v_sq) if v_sq > 0.0 else 0.0) ** 2

    return at


def _switch(fwd: LineCurve, bwd: LineCurve) -> KinkedTransition | None:
    """:func:`find_switch_exact` on two line curves over the same range: D's sign change
    bisected over the piece boundaries, its root there in closed form; ``None`` where D does
    not change sign (the curves do not cross)."""
    u_f, u_b = fwd.speed_squared, bwd.speed_squared
    xf, xb = fwd.foot_x, bwd.foot_x
    d_low = fwd.anchor_velocity**2 - u_b(xf)
    d_high = u_f(xb) - bwd.anchor_velocity**2
    if not d_low < 0.0 < d_high:
        return None
    # (transition.cuts of the two curves: their pieces share the boundaries, which lie
    # strictly between the feet and increase)
    cut = [*fwd.starts, xb]
    bracket = sign_change(cut, fwd, bwd, (d_low, d_high))
    mid = 0.5 * (bracket.lo + bracket.hi)
    x = line_root(bracket, piece_at(fwd.pieces, mid), piece_at(bwd.pieces, mid), (xf, xb))
    return KinkedTransition(fwd, bwd, x, fwd.velocity_at(x))
