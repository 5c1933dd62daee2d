"""Blend widths: ``"auto"`` per corner, and the refusal of kinks (``docs/method.md`` §10).

``"auto"`` gives each interior corner of the polyline the width that keeps the vertical load
(g + z̈)/g within [min_load, max_load] at the speed the CoM has there. On a blend the load is
(1 + c ẋ²/g)·F, F = (h − z_q)/H_q (``footplan.contact.vertical_load``), so a concave corner
(Δa < 0) needs W ≥ |Δa| ẋ²/(g (1 − min_load/F)) and a convex one W ≥ Δa ẋ²/(g (max_load/F − 1)).
The speeds and factors come from the exact phase curves on the kinked surface (cheap, closed
forms): ẋ² the larger of the two curves' over the blend, F the worst over the feet (and the
moving pivot between them, near the switch) that can carry the CoM there; the width is 2 %
above that estimate. The plan's own load check then has the last word: a corner it finds short
is widened to its computed need and the plan is made again.
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Callable, Sequence

from footplan.dynamics.surface import polyline_slopes, surface_points
from footplan.errors import KinkedSurfaceError, VerticalLoadError
from footplan.planning.kinked_curves import KinkedTransition, kinked_transitions
from footplan.scenario.model import DualSupportSettings, Scenario, blend_room

MARGIN = 1.02
ROUNDS = 4  # width ↔ speed over the blend
UNREACHED_WIDTH = 0.02  # m, for corners the CoM never crosses (before the first foot, …)


def auto_widths(scenario: Scenario) -> tuple[float, ...]:
    """The estimated width of every interior corner (the module docstring); a
    :class:`VerticalLoadError` when two needed blends do not fit between their points."""
    settings = scenario.com_surface
    points = surface_points(settings, scenario.steps)
    transitions = kinked_transitions(points, scenario)
    if transitions is None:
        return _rough_widths(scenario)  # the blended plan will say what is wrong
    lines = polyline_slopes(points)
    xs = [p[0] for p in points]
    feet = [(st.x, st.foot_z) for st in scenario.steps]
    g = scenario.gravity
    widths = []
    speeds: dict[int, tuple[Callable[[float], float], Callable[[float], float], _Reach]] = {}
    foot_xs = [x for x, _ in feet]
    ordered = all(a <= b for a, b in itertools.pairwise(foot_xs))
    for i in range(1, len(points) - 1):
        x_i, z_i = points[i]
        delta = lines[i][0] - lines[i - 1][0]
        room = 0.45 * min(xs[i] - xs[i - 1], xs[i + 1] - xs[i])
        k = _transition_over(foot_xs, x_i, ordered=ordered)
        if delta == 0.0:
            widths.append(0.0)
            continue
        if k is None:
            widths.append(min(UNREACHED_WIDTH, room))
            continue
        tr = transitions[k]
        if k not in speeds:  # (two corners or so per transition)
            reach = _Reach(scenario, k, tr)
            speeds[k] = tr.forward.speed_squared, tr.backward.speed_squared, reach
        fwd_u, bwd_u, reach = speeds[k]
        x_sw = tr.switch_x
        low = delta < 0.0
        bound = settings.min_load if low else settings.max_load
        slopes = (lines[i - 1][0], lines[i][0])
        # g·share for each pivot set _pivots can give (they depend on the width only through
        # which set applies; share from its worst factor), and ẋ² at the corner on each curve
        denominators: dict[int, float] = {}
        u_f, u_b = fwd_u(x_i), bwd_u(x_i)
        x_a, x_b = feet[k][0], feet[k + 1][0]
        scale = MARGIN * abs(delta)
        width = 0.0
        for _ in range(ROUNDS):
            # the blend reaches the switch (or the dual phase around it): both curves may
            # carry the CoM over it, and every pivot between the feet
            which = reach.side(x_i, x_sw, width)
            denominator = denominators.get(which)
            if denominator is None:
                pivots = _pivots(feet, k, which)
                each = [
                    (z_i - z_q) / (z_i - z_q - a * (x_i - x_q))
                    for x_q, z_q in pivots
                    for a in slopes
                ]
                factor = min(each) if low else max(each)
                share = (1.0 - bound / factor) if low else (bound / factor - 1.0)
                if share <= 0.0:
                    raise _line_load_error(scenario, i, k, factor=factor, bound=bound, low=low)
                denominator = denominators[which] = g * share
            # ẋ² over the blend [lo, hi] (cut to the feet), the larger on the curves that may
            # carry the CoM there: the forward one unless past the reach (which = 1), the
            # backward one unless before it (which = −1); the first round's blend is the corner
            # itself. (The comparisons are max()'s and min()'s: the first of equal values.)
            u = 0.0
            if width > 0.0:
                lo, hi = x_i - width / 2, x_i + width / 2
                lo, hi = x_a if x_a > lo else lo, x_b if x_b < hi else hi
                if which <= 0:
                    u, u_lo, u_hi = u_f, fwd_u(lo), fwd_u(hi)
                    u = u_lo if u_lo > u else u
                    u = u_hi if u_hi > u else u
                if which >= 0:
                    u_lo, u_hi = bwd_u(lo), bwd_u(hi)
                    u = u_b if u_b > u else u
                    u = u_lo if u_lo > u else u
                    u = u_hi if u_hi > u else u
            else:
                if which <= 0:
                    u = u_f
                if which >= 0:
                    u = u_b if u_b > u else u
            width = scale * u / denominator
        widths.append(width)
    problems = blend_room(xs, widths)
    if problems:
        raise VerticalLoadError(
            "the blends the vertical load needs do not fit: " + "; ".join(problems),
            step=0,
            time_s=float("nan"),
            load=float("nan"),
            bound=settings.min_load,
            remedy=(
                "lower the apex velocities around them, move the CoM surface's points apart "
                "or give fewer corners, or relax com_surface.min_load / max_load"
            ),
        )
    return tuple(widths)


def _transition_over(foot_xs: Sequence[float], x: float, *, ordered: bool) -> int | None:
    """The first k with x_k ≤ x ≤ x_{k+1}, or ``None``: a bisection where the feet are
    ``ordered`` (non-decreasing x, always for a walk), else a scan."""
    if not ordered:
        found = (k for k in range(len(foot_xs) - 1) if foot_xs[k] <= x <= foot_xs[k + 1])
        return next(found, None)
    k = bisect.bisect_left(foot_xs, x) - 1  # the last foot strictly before x …
    if k < 0 and foot_xs and foot_xs[0] == x:
        k = 0  # … or x is the first foot
    if k < 0 or k >= len(foot_xs) - 1:
        return None
    return k


def _rough_widths(scenario: Scenario) -> tuple[float, ...]:
    """Widths from the apex speeds alone (ẋ² ≤ twice the larger apex speed squared), for a
    scenario whose kinked curves cannot be built: the plan made with them reports why."""
    settings = scenario.com_surface
    points = surface_points(settings, scenario.steps)
    lines = polyline_slopes(points)
    xs = [p[0] for p in points]
    u = 2.0 * max(st.apex_velocity for st in scenario.steps) ** 2
    share = min(1.0 - settings.min_load, settings.max_load - 1.0)
    widths = []
    for i in range(1, len(points) - 1):
        room = 0.45 * min(xs[i] - xs[i - 1], xs[i + 1] - xs[i])
        delta = abs(lines[i][0] - lines[i - 1][0])
        widths.append(min(delta * u / (scenario.gravity * share), room))
    return tuple(widths)


def _pivots(feet: Sequence[tuple[float, float]], k: int, which: int) -> list[tuple[float, float]]:
    """The (x, z) of the pivots that can carry the CoM during transition k on ``which`` side
    of the switch's reach (:meth:`_Reach.side`): the stance foot before it (−1) or after it
    (1), the moving pivot between the feet within it (0)."""
    if which < 0:
        return [feet[k]]
    if which > 0:
        return [feet[k + 1]]
    (xa, za), (xb, zb) = feet[k], feet[k + 1]
    return [(xa + s * (xb - xa), za + s * (zb - za)) for s in (0.0, 0.25, 0.5, 0.75, 1.0)]


def _dual_reach(settings: DualSupportSettings, switch_velocity: float, step_s: float) -> float:
    """How far from the instant switch (in x) a dual phase of these ``settings`` may reach,
    the step lasting ``step_s`` (apex to apex): the switch speed over the phase's whole length
    (a generous bound), 0 without dual support."""
    if not settings.enabled:
        return 0.0
    length = settings.duration_s if settings.duration_s is not None else settings.fraction * step_s
    if settings.model == "quintic":
        length = 2.0 * settings.quintic_window * step_s
    return switch_velocity * length


class _Reach:
    """The reach of transition k's dual phase (:func:`_dual_reach`) as the width rounds compare
    with it: from the bounds of the step's duration (:meth:`KinkedTransition.duration_bounds`:
    the reach grows with the duration, and so do its rounded values), and from the duration
    itself only where those bounds leave a comparison open (its hyperbolic times, once)."""

    def __init__(self, scenario: Scenario, k: int, transition: KinkedTransition) -> None:
        self.settings, self.transition = scenario.dual_support_of(k), transition
        self.exact: float | None = None
        settings, v_sw = self.settings, transition.switch_velocity
        if settings.enabled and (settings.duration_s is None or settings.model == "quintic"):
            low, high = transition.duration_bounds()  # (the reach reads the duration)
            self.low = _dual_reach(settings, v_sw, low)
            self.high = _dual_reach(settings, v_sw, high)
        else:
            self.exact = self.low = self.high = _dual_reach(settings, v_sw, math.nan)

    def side(self, x: float, x_switch: float, width: float) -> int:
        """−1 before x_sw − near, 1 after x_sw + near, else 0, near = reach + width/2: decided
        by the bounds where both give the same answer (rounding is monotone), else by the
        exact reach."""
        half = 0.5 * width
        near_low, near_high = self.low + half, self.high + half
        if x < x_switch - near_high:
            return -1
        if x >= x_switch - near_low:
            if x > x_switch + near_high:
                return 1
            if x <= x_switch + near_low:
                return 0
        if self.exact is None:
            step_s = self.transition.step_duration()
            self.exact = _dual_reach(self.settings, self.transition.switch_velocity, step_s)
        near = self.exact + half
        return -1 if x < x_switch - near else (1 if x > x_switch + near else 0)


def _line_load_error(
    scenario: Scenario, corner: int, k: int, *, factor: float, bound: float, low: bool
) -> VerticalLoadError:
    word = "min_load" if low else "max_load"
    return VerticalLoadError(
        f"transition {k} → {k + 1}: near com_surface point {corner} the CoM surface's lines "
        f"alone give a vertical load of {factor:.3f} M·g, {'below' if low else 'above'} "
        f"com_surface.{word} = {bound:.3f}: no blend can mend that",
        step=k,
        time_s=float("nan"),
        load=factor,
        bound=bound,
        corner=corner,
        remedy=f"reshape the CoM surface there (smaller slopes), or relax com_surface.{word}",
    )


def kinks_refused(scenario: Scenario, widths: Sequence[float]) -> KinkedSurfaceError | None:
    """The error for corners left without a blend (width 0 where the slope changes) unless
    ``allow_impulses``: its remedy is one width that plans (the widest "auto" one, when it
    fits every corner), else ``"auto"``."""
    settings = scenario.com_surface
    if settings.allow_impulses:
        return None
    points = surface_points(settings, scenario.steps)
    lines = polyline_slopes(points)
    kinks = tuple(
        i + 1 for i, w in enumerate(widths) if w == 0.0 and lines[i + 1][0] != lines[i][0]
    )
    if not kinks:
        return None
    try:
        needed = auto_widths(scenario)
    except VerticalLoadError:
        needed = None
    width = None
    if needed is not None:
        width = math.ceil(max(needed) * 1.05 * 1e3) / 1e3
        if blend_room([p[0] for p in points], [width] * len(needed)):
            width = None
    remedy = (
        f'com_surface.blend = {width:.3f} (or "auto", the default)'
        if width is not None
        else 'com_surface.blend = "auto" (the default)'
    )
    return KinkedSurfaceError(
        f"the CoM surface keeps {len(kinks)} kink{'s' if len(kinks) > 1 else ''} (points "
        f"{', '.join(map(str, kinks[:8]))}{' …' if len(kinks) > 8 else ''}): at a kink ż jumps "
        "by Δa·ẋ, an impulse the feet cannot produce (they would have to pull on the ground or "
        "push without bound); blend the corners, or set com_surface.allow_impulses = true for "
        "the paper's idealised model",
        corners=kinks,
        suggested_width=width,
        remedy=remedy,
    )
