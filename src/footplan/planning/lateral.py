"""Lateral foot placement (``docs/method.md`` §7, paper Eq. 13).

The lateral motion follows the sagittal time profile: on stance foot j, ÿ = ω(t)² (y − y_j)
with the ω of the segment the CoM is on. Over a stance interval the state e = y − y_j, ė = ẏ
is mapped by a 2×2 transfer matrix Φ (a product of cosh/sinh blocks for the exact method, of the
scheme's one-step matrices for the paper method).

Rule (the authors'): choose y_{k+1} so that ẏ = 0 at the sagittal apex of step k+1. With
(y_sw, ẏ_sw) the state at the switch and Φ = Φ_{k+1}(switch → apex k+1),

    ẏ_apex = Φ21 (y_sw − y_{k+1}) + Φ22 ẏ_sw = 0   ⇒   y_{k+1} = y_sw + Φ22 ẏ_sw / Φ21,

exact (no tolerance); through a dual-support phase see :func:`solve_lateral`. A fixed y_{k+1}
is used as given and the resulting ẏ_apex reported. The
signed step width y_left − y_right must lie in [min_step_width, max_step_width]; a rule that
would leave it is an error, never a clamp.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from footplan.dynamics.blend_pivot import BlendBasis
from footplan.dynamics.chebyshev import chebyshev_grid, interpolation_matrix
from footplan.dynamics.exact_curve import ExactCurve, prepare_lateral
from footplan.dynamics.moving_pivot import DualPhaseMotion, fill_node_kinematics
from footplan.dynamics.pivot_bases import CHEBYSHEV_ORDER
from footplan.dynamics.stance_motion import Matrix2
from footplan.errors import (
    Interval,
    LateralPlacementError,
    LateralSpeedError,
    beyond_schema,
    round_down,
    round_up,
)
from footplan.planning.curves import Timeline
from footplan.scenario.model import LateralSettings, Scenario, Side, StepSpec

FloatArray = NDArray[np.float64]
_NODES = chebyshev_grid(CHEBYSHEV_ORDER).nodes


@dataclass(frozen=True)
class LateralStep:
    """Lateral result of one step: foot y, the CoM lateral state at its apex and at its switch."""

    foot_y: float
    solved: bool
    apex_com_y: float
    apex_com_vy: float
    step_width: float | None
    peak_com_speed_y: float
    peak_time_s: float


def _apply(phi: Matrix2, e: float, ve: float) -> tuple[float, float]:
    return phi[0] * e + phi[1] * ve, phi[2] * e + phi[3] * ve


def sides(steps: Sequence[StepSpec], settings: LateralSettings) -> tuple[Side, ...]:
    """Alternating sides, step 0 from ``first_side`` or from y_0 relative to the CoM."""
    first: Side
    if settings.first_side is not None:
        first = settings.first_side
    else:
        y0 = steps[0].y if steps[0].y is not None else 0.0
        first = "left" if y0 > settings.com_y else "right"
    other: Side = "right" if first == "left" else "left"
    return tuple(first if k % 2 == 0 else other for k in range(len(steps)))


def signed_width(side_next: Side, y_prev: float, y_next: float) -> float:
    """y_left − y_right for the pair (step k, step k+1) with step k+1 on ``side_next``."""
    return y_next - y_prev if side_next == "left" else y_prev - y_next


def allowed_y(side_next: Side, y_prev: float, settings: LateralSettings) -> Interval:
    if side_next == "left":
        return Interval(y_prev + settings.min_step_width, y_prev + settings.max_step_width)
    return Interval(y_prev - settings.max_step_width, y_prev - settings.min_step_width)


@dataclass(frozen=True)
class LateralSolution:
    """The lateral result of every step, the sides, and the CoM lateral state (y, ẏ) where each
    foot's single support ends (``out_state[k]``) and where foot k+1's begins (``in_state[k]``).
    """

    steps: tuple[LateralStep, ...]
    sides: tuple[Side, ...]
    out_state: tuple[tuple[float, float], ...]  # (y, ẏ) when foot k's single support ends
    in_state: tuple[tuple[float, float], ...]  # (y, ẏ) when foot k+1's single support begins


@dataclass(frozen=True)
class LateralRule:
    """The lateral state where foot k+1's single support begins, affine in its y:
    (y_in, ẏ_in) = (a + b y, c + d y), and the map ``phi`` over foot k+1 to its apex."""

    a: float
    b: float
    c: float
    d: float
    phi: Matrix2

    def apex_speed(self, y: float) -> float:
        """ẏ at apex k+1 with foot k+1 at ``y``: Φ21 (y_in − y) + Φ22 ẏ_in."""
        phi = self.phi
        return float(phi[2] * (self.a + self.b * y - y) + phi[3] * (self.c + self.d * y))

    def zero_apex_speed_y(self) -> float:
        """The y with ẏ = 0 at apex k+1: −(Φ21 a + Φ22 c) / (Φ21 (b − 1) + Φ22 d)."""
        phi = self.phi
        return -(phi[2] * self.a + phi[3] * self.c) / (phi[2] * (self.b - 1.0) + phi[3] * self.d)


@dataclass(frozen=True)
class DualSpeedCheck:
    """A dual phase whose lateral speed peak is wanted: its start (absolute, s), motion, the
    CoM lateral state (y₀, ẏ₀) at its start and the feet's y."""

    start_time_s: float
    motion: DualPhaseMotion
    y0: float
    vy0: float
    y_trailing: float
    y_leading: float

    @property
    def key(self) -> tuple[float, float, float, float]:
        return (self.y0, self.vy0, self.y_trailing, self.y_leading)


@dataclass(frozen=True)
class PlanWideNeeds:
    """What the whole plan needs from the lateral bounds (solved with them lifted): the largest
    lateral CoM speed (m/s) and the least and largest step width (m). A remedy that asks for
    these fixes every step at once, not only the first that fails."""

    max_speed: float
    min_width: float
    max_width: float


def plan_wide_needs(scenario: Scenario, timeline: Timeline) -> PlanWideNeeds:
    """:class:`PlanWideNeeds` of ``scenario`` from a solve without speed and width bounds."""
    inf = float("inf")
    free = replace(scenario.lateral, max_com_speed_y=inf, min_step_width=-inf, max_step_width=inf)
    solution = solve_lateral(replace(scenario, lateral=free), timeline)
    widths = [s.step_width for s in solution.steps if s.step_width is not None]
    return PlanWideNeeds(
        max_speed=max(s.peak_com_speed_y for s in solution.steps),
        min_width=min(widths),
        max_width=max(widths),
    )


def solve_lateral(scenario: Scenario, timeline: Timeline) -> LateralSolution:
    """Solve y_1 … y_{N−1} step by step, through dual phases where there are any.

    Across a handover the state where foot k+1's single support begins is affine in y_{k+1}:
    (y_in, ẏ_in) = (A + B y_{k+1}, C + D y_{k+1}) — B = D = 0 for an instant switch; for a dual
    phase, y_{k+1} enters through the moving CoP. Then ẏ_apex = Φ21 (y_in − y_{k+1}) + Φ22 ẏ_in
    = 0 gives y_{k+1} = −(Φ21 A + Φ22 C) / (Φ21 (B − 1) + Φ22 D).
    """
    steps, settings = scenario.steps, scenario.lateral
    step_sides = sides(steps, settings)
    stances, handovers, apex_times = timeline.stances, timeline.handovers, timeline.apex_times_s
    prepare_lateral([s for s in stances if isinstance(s, ExactCurve)])  # blends: one solve
    y0 = steps[0].y
    assert y0 is not None, "step 0 needs y (validated by the schema)"
    n = len(steps)
    foot_y = [y0]
    apex_y, apex_vy = [settings.com_y], [settings.com_vy]
    peaks = [(abs(settings.com_vy), apex_times[0])] * n
    out_states: list[tuple[float, float]] = []
    in_states: list[tuple[float, float]] = []
    # speed checks wait until the dual phases' node speeds are computed together; they run in
    # the order of the transitions, before any later width error
    pending: list[tuple[int, list[tuple[float, float]], DualSpeedCheck | None]] = []

    def run_checks() -> None:
        duals = [dual for _, _, dual in pending if dual is not None]
        fill_node_kinematics([(dual.motion, *dual.key) for dual in duals])
        dual_peaks = iter(dual_speed_peaks(duals))
        for k, parts, dual in pending:
            if dual is not None:
                parts.append(next(dual_peaks))
            for speed, t_peak in parts:
                if speed > settings.max_com_speed_y:
                    needs = plan_wide_needs(scenario, timeline)
                    _check_speed(k, speed, t_peak, settings, needed=needs.max_speed)
            peaks[k] = max(peaks[k], parts[0], *parts[2:])
            peaks[k + 1] = parts[1]
        pending.clear()

    for k in range(n - 1):
        h = handovers[k]
        e, vy = apex_y[k] - foot_y[k], apex_vy[k]
        e_out, vy_out = _apply(stances[k].lateral_transfer(0.0, h.out_time_s), e, vy)
        y_out = foot_y[k] + e_out
        if h.dual is None:
            a, b, c, d = y_out, 0.0, vy_out, 0.0
        else:
            a, b, c, d = h.dual.lateral_end_affine(y_out, vy_out, foot_y[k])
        phi = stances[k + 1].lateral_transfer(h.in_time_s, 0.0)
        rule = LateralRule(a, b, c, d, phi)
        given = steps[k + 1].y
        y_next = rule.zero_apex_speed_y() if given is None else given
        width = signed_width(step_sides[k + 1], foot_y[k], y_next)
        if not settings.min_step_width <= width <= settings.max_step_width:
            run_checks()
            raise _width_error(
                k + 1,
                step_sides[k + 1],
                y_prev=foot_y[k],
                y_next=y_next,
                solved=given is None,
                settings=settings,
                rule=rule,
                needs=plan_wide_needs(scenario, timeline),
            )
        y_in, vy_in = a + b * y_next, c + d * y_next
        e_apex, vy_apex = _apply(phi, y_in - y_next, vy_in)
        parts = [
            _shift(stances[k].lateral_speed_peak(e, vy, 0.0, h.out_time_s), apex_times[k]),
            _shift(
                stances[k + 1].lateral_speed_peak(y_in - y_next, vy_in, h.in_time_s, 0.0),
                apex_times[k + 1],
            ),
        ]
        dual = None
        if h.dual is not None:
            dual = DualSpeedCheck(
                apex_times[k] + h.out_time_s, h.dual, y_out, vy_out, foot_y[k], y_next
            )
        pending.append((k, parts, dual))
        foot_y.append(y_next)
        out_states.append((y_out, vy_out))
        in_states.append((y_in, vy_in))
        apex_y.append(y_next + e_apex)
        apex_vy.append(vy_apex)
    run_checks()
    out = tuple(
        LateralStep(
            foot_y=foot_y[k],
            solved=k > 0 and steps[k].y is None,
            apex_com_y=apex_y[k],
            apex_com_vy=apex_vy[k],
            step_width=signed_width(step_sides[k], foot_y[k - 1], foot_y[k]) if k else None,
            peak_com_speed_y=peaks[k][0],
            peak_time_s=peaks[k][1],
        )
        for k in range(n)
    )
    return LateralSolution(out, step_sides, tuple(out_states), tuple(in_states))


def dual_speed_peaks(duals: Sequence[DualSpeedCheck]) -> list[tuple[float, float]]:
    """(max |ẏ|, absolute time) over each dual phase.

    ẏ and ÿ are known at the collocation nodes. From the node where |ẏ| is largest, |ẏ| still
    rises towards one neighbour (where ẏ ÿ > 0); on that node interval the cubic Hermite
    interpolant of ẏ (values ẏ, slopes ÿ) is maximised in closed form — its derivative is a
    quadratic with one root in the interval — and the motion's exact ẏ is taken there. So the
    peak is never above the true one (the cubic alone overshoots where a surface breakpoint
    lies between the nodes and ÿ jumps) and misses it only by the second-order error of the
    maximiser: 1e-9 m/s on a 0.63 m/s peak where the largest node value alone is 7e-4 m/s
    (0.1 %) low (``tests/test_infeasible.py``), 3e-8 m/s where a breakpoint lies in the
    interval.
    """
    if not duals:
        return []
    kin = [dual.motion.node_kinematics(*dual.key)[1] for dual in duals]
    vy = np.array([k[4] for k in kin])
    ay = np.array([k[5] for k in kin])
    times = np.array([dual.motion.duration for dual in duals])[:, None] * _NODES
    rows = np.arange(len(duals))
    i = np.argmax(np.abs(vy), axis=1)
    best, at = np.abs(vy[rows, i]), times[rows, i]
    rising = vy[rows, i] * ay[rows, i] > 0.0
    lo = np.clip(np.where(rising, i, i - 1), 0, _NODES.size - 2)
    hi = lo + 1
    h = times[rows, hi] - times[rows, lo]
    v0, v1 = vy[rows, lo], vy[rows, hi]
    m0, m1 = ay[rows, lo] * h, ay[rows, hi] * h
    found = np.zeros(len(duals), dtype=bool)
    t_star = np.zeros(len(duals))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # p'(τ) = a τ² + b τ + c for the Hermite cubic p on τ ∈ [0, 1]; p'(0) = m0, p'(1) = m1;
        # the stable pair of roots: q = −(b + sign(b) √D)/2, τ = q/a and m0/q
        a = 6.0 * (v0 - v1) + 3.0 * (m0 + m1)
        b = 6.0 * (v1 - v0) - 4.0 * m0 - 2.0 * m1
        q = -0.5 * (b + np.copysign(np.sqrt(np.maximum(b * b - 4.0 * a * m0, 0.0)), b))
        for tau in (q / a, m0 / q):
            inside = np.isfinite(tau) & (tau > 0.0) & (tau < 1.0) & (m0 * m1 < 0.0)
            found |= inside
            t_star = np.where(inside, times[rows, lo] + np.where(inside, tau, 0.0) * h, t_star)
    refine = np.flatnonzero(found)
    if refine.size:
        exact = np.abs(_lateral_velocity_at([duals[j] for j in refine.tolist()], t_star[refine]))
        higher = exact > best[refine]
        best[refine] = np.where(higher, exact, best[refine])
        at[refine] = np.where(higher, t_star[refine], at[refine])
    return [
        (float(v), dual.start_time_s + float(t)) for v, t, dual in zip(best, at, duals, strict=True)
    ]


def _lateral_velocity_at(duals: Sequence[DualSpeedCheck], t: FloatArray) -> FloatArray:
    """ẏ of each dual phase at one time (relative to its start): the coefficients of the piece
    holding it · the rates of its solutions there (barycentric interpolation, as
    :meth:`DualPhaseMotion.lateral` evaluates them: on a line's bases at t/T, on a blend's own
    grid at (t − t_s)/span), the weights of all of them computed at once."""
    rates, coefs, u = [], [], []
    for dual, t_j in zip(duals, t.tolist(), strict=True):
        motion = dual.motion
        starts = [piece.time_start for piece in motion.pieces]
        p = max(bisect.bisect_right(starts, t_j) - 1, 0)
        basis = motion.pieces[p].basis
        coefs.append(motion.lateral_coefficients(*dual.key)[p])
        rates.append(basis.rates)
        if isinstance(basis, BlendBasis):  # the blend's solutions on its own grid
            u.append((t_j - basis.time_start) / basis.span)
        else:
            u.append(t_j / motion.duration)
    weights = interpolation_matrix(chebyshev_grid(CHEBYSHEV_ORDER), np.array(u))
    at_t = np.einsum("mkn,mn->mk", np.array(rates), weights)
    return np.asarray(np.einsum("mk,mk->m", at_t, np.array(coefs)))


def _shift(peak: tuple[float, float], t0: float) -> tuple[float, float]:
    return peak[0], peak[1] + t0


def _check_speed(
    k: int, speed: float, t: float, settings: LateralSettings, *, needed: float
) -> None:
    """Raise :class:`LateralSpeedError` if ``speed`` passes the bound; its remedy asks for
    ``needed`` (the plan's largest speed), rounded up."""
    if speed > settings.max_com_speed_y:
        raise LateralSpeedError(
            f"transition {k} → {k + 1}: the lateral CoM speed reaches {speed:.4f} m/s at "
            f"t = {t:.4f} s, above lateral.max_com_speed_y = {settings.max_com_speed_y:.4f} m/s",
            step=k,
            speed=speed,
            time_s=t,
            remedy=(
                f"raise lateral.max_com_speed_y to at least {round_up(max(needed, speed), 4)} "
                "m/s (the plan's largest lateral speed), or reduce "
                "the initial lateral offset/speed (lateral.com_y, lateral.com_vy, steps[0].y)"
            ),
        )


def _width_error(
    step: int,
    side: Side,
    *,
    y_prev: float,
    y_next: float,
    solved: bool,
    settings: LateralSettings,
    rule: LateralRule,
    needs: PlanWideNeeds,
) -> LateralPlacementError:
    """The step-width error; the bound its remedy asks for is the plan's extreme width
    (``needs``), so that applying it fixes every step."""
    width = signed_width(side, y_prev, y_next)
    allowed = allowed_y(side, y_prev, settings)
    bound = "min_step_width" if width < settings.min_step_width else "max_step_width"
    limit = getattr(settings, bound)
    by = abs(width - limit)
    if solved:
        nearest = min(max(y_next, allowed.low), allowed.high)
        what = (
            f"step {step} ({side}): zero lateral speed at its apex needs the foot at "
            f"y = {y_next:.4f} m, a step width of {width:.4f} m, {by:.4f} m "
            f"{'below' if width < limit else 'above'} lateral.{bound} = {limit:.4f} m"
        )
        # printed in the safe direction: a bound that admits the width, a y inside the bounds
        below = width < limit
        printed = (
            round_down(min(width, needs.min_width), 4)
            if below
            else round_up(max(width, needs.max_width), 4)
        )
        fixed = round_up(nearest, 4) if nearest <= allowed.low else round_down(nearest, 4)
        blocked = beyond_schema(f"lateral.{bound}", printed)
        widen = (
            f"set lateral.{bound} to {printed} m or {'less' if below else 'more'}, or "
            if blocked is None
            else f"{blocked} m, so "
        )
        remedy = (
            f"{widen}fix steps[{step}].y = {fixed} (the nearest allowed) and accept a lateral "
            f"apex speed of {rule.apex_speed(float(fixed)):.4f} m/s"
        )
    else:
        what = (
            f"step {step} ({side}): the given y = {y_next:.4f} m makes a step width of "
            f"{width:.4f} m, outside [{settings.min_step_width:.4f}, "
            f"{settings.max_step_width:.4f}] m"
        )
        remedy = f"choose steps[{step}].y in {allowed} m or change the width bounds"
    return LateralPlacementError(
        what, step=step, required_y=y_next, allowed_y=allowed, remedy=remedy
    )
