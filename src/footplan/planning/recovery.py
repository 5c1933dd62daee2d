"""The adjustments that recover a transition from a measured state (``docs/method.md`` §11).

The transition from the measured state (:mod:`footplan.planning.replan_transition`) may not
reach the planned next apex: the curves do not cross, the dual phase no longer fits, or the
next foot would have to land sooner than it can. Then the request's adjustments are tried in
escalating sets — none, the first, the first two, … — each through the whole replan; within a
set each is applied in order while the transition still fails, aiming the switch at its planned
time t_sw (or ``min_touchdown_delay_s`` plus half the dual phase after the measured instant,
when that is later), i.e. at the point ξ* = F(t_sw) of the new curve:

* ``timing``: a dual-support phase that no longer fits is shortened to the longest that does
  (an instant switch when none does);
* ``step_x``: foothold k+1 moves to the x' whose backward curve passes through (ξ*, u_F(ξ*))
  — a 1-D root, u_B(ξ*) grows with x' — held within ``[replan] reach``;
* ``apex_velocity``: v' with α_B(ξ*) v'² + β_B(ξ*) = u_F(ξ*), in closed form, held inside the
  exact interval of transition k (and that of k+1 → k+2, which the new apex k+1 starts).

An adjustment held at a bound leaves the rest to the next one. A state that falls back behind
the stance foot, or that no set recovers, is a :class:`~footplan.errors.NotRecoverableError`
with the capture point of the linear pendulum.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

from scipy.optimize import brentq

from footplan.dynamics.exact_curve import CurveRequest, ExactCurve
from footplan.errors import (
    DualSupportTooLongError,
    InfeasiblePlanError,
    NotRecoverableError,
    TransitionError,
)
from footplan.planning.dual_transition import sized
from footplan.planning.replan_transition import (
    Context,
    SagittalReplan,
    TransitionSolve,
    apex_request,
    assemble_sagittal,
    forward_request,
    planned_first_duration,
    solve_first,
    speed_interval,
    x_low_of,
)
from footplan.results.replanning import ADJUSTMENT_UNITS, Adjustment
from footplan.scenario.model import StepSpec

ADJUSTMENTS = ("timing", "step_x", "apex_velocity")
SPEED_MARGIN = 0.05  # share of an apex-speed interval (in v²) an adjusted speed keeps clear
SHORTEST_DUAL_S = 1e-3  # a dual phase that must shrink below this becomes an instant switch


def escalation(adjust: Sequence[str], *, dual: bool) -> list[tuple[str, ...]]:
    """The sets of adjustments tried in turn: none, the first, the first two, … (a set that
    only adds ``timing`` to an instant switch, which has no timing to adjust, is skipped)."""
    sets = [tuple(adjust[:i]) for i in range(len(adjust) + 1)]
    return [s for s in sets if not s or dual or s[-1] != "timing"]


def replan_sagittal(
    ctx: Context, specs: tuple[StepSpec, ...], allowed: tuple[str, ...]
) -> SagittalReplan:
    """The sagittal replan of steps k … k+H (``specs``, resolved) from the measured state with
    the adjustments ``allowed`` (the module docstring); :class:`NotRecoverableError`
    ("falls_back") when the CoM falls back first, another :class:`InfeasiblePlanError` when
    this set of adjustments does not recover it."""
    a, b = specs[0], specs[1]
    # F and the next foot's backward curve in one build (their blend profiles together)
    with_next = [apex_request(ctx.measured.step + 1, b, x_low_of(ctx, a), b.x)]
    forward = measured_curve(ctx, a, b.x, also=with_next)
    return _attempt(ctx, forward, specs, planned_first_duration(ctx, specs), allowed=allowed)


def measured_curve(
    ctx: Context, spec: StepSpec, x_high: float, *, also: Sequence[CurveRequest] = ()
) -> ExactCurve:
    """F: the phase curve of foot k through the measured state, to ``x_high`` (built with the
    curves ``also``); :class:`NotRecoverableError` ("falls_back") when the CoM stops on it
    first."""
    try:
        curve = ctx.curves([forward_request(ctx, spec, x_high), *also])[0]
    except InfeasiblePlanError as err:
        if type(err) is not InfeasiblePlanError:  # a pendulum-height error: not a push
            raise
        m = ctx.measured
        cp = capture_point(ctx, spec)
        raise NotRecoverableError(
            f"step {m.step}: from the measured state (x = {m.x:.4f} m, ẋ = {m.velocity:.4f} "
            f"m/s at t = {m.time_s:.4f} s) {err.message.split(': ', 1)[-1]}; the capture "
            f"point of the linear pendulum is x = {cp[0]:.4f} m, behind foot {m.step} at "
            f"x = {spec.x:.4f} m, so no foothold ahead can stop it",
            step=m.step,
            reason="falls_back",
            capture_point=cp,
            remedy="a step back (behind the stance foot) is outside what footplan replans: "
            "re-plan the walk from a standing start",
        ) from None
    return curve


def capture_point(ctx: Context, spec: StepSpec) -> tuple[float, float]:
    """(x, y) + (ẋ, ẏ)/ω of the linear pendulum at the measured state: ω² = λ there, the
    line's g / H on a line, (g + c ẋ²)/H on a blend, H the height of the surface's tangent
    line at x over the foot (``docs/method.md`` §10)."""
    m = ctx.measured
    seg = ctx.surface.segment(ctx.surface.segment_index_at(m.x))
    height = seg.height(m.x) - spec.foot_z - seg.slope_at(m.x) * (m.x - spec.x)
    lam = (ctx.gravity + seg.curvature * m.velocity**2) / height
    omega = math.sqrt(lam) if lam > 0.0 else float("nan")
    return m.x + m.velocity / omega, m.y + m.velocity_y / omega


def _attempt(
    ctx: Context,
    forward: ExactCurve,
    specs: tuple[StepSpec, ...],
    duration: float | None,
    *,
    allowed: tuple[str, ...],
) -> SagittalReplan:
    """One set of allowed adjustments, applied in its order while the transition still
    fails: ``timing`` shortens the dual phase that does not fit (or lands too soon),
    ``step_x`` / ``apex_velocity`` re-aim apex k+1 at the target switch (when the curves do
    not cross, or the dual phase has no room); the later transitions follow."""
    k = ctx.measured.step
    a, b = specs[0], specs[1]
    if "step_x" in allowed:  # the measured state's curve as far as the foot may move
        forward = measured_curve(ctx, a, max(b.x, ctx.step_x_bounds(specs)[1]))
    length = duration
    error: InfeasiblePlanError | None = None
    for kind in (None, *allowed):
        first: TransitionSolve | None = None
        try:
            if kind == "timing":
                if length is None or error is None or isinstance(error, TransitionError):
                    continue  # no dual phase to shorten, or no crossing to shorten it around
                first, length = _shorten(ctx, forward, (a, b), length, err=error)
            elif kind == "step_x":
                x = _aim_step(ctx, forward, specs, b, target=switch_target(ctx, forward, length))
                if x is None or x == b.x:
                    continue
                b = ctx.moved(k + 1, b, x)
            elif kind == "apex_velocity":
                v = _aim_speed(ctx, forward, specs, b, target=switch_target(ctx, forward, length))
                if v is None or v == b.apex_velocity:
                    continue
                b = replace(b, apex_velocity=v)
            if first is None:
                first = _landing_in_time(ctx, solve_first(ctx, forward, (a, b), length))
            adjustments = _changes(specs[1], b, k + 1)
            if length != duration:
                adjustments.append(_adjustment("timing", k + 1, duration or 0.0, length or 0.0))
            return assemble_sagittal(
                ctx, forward, (a, b, *specs[2:]), first, adjustments=tuple(adjustments)
            )
        except InfeasiblePlanError as err:
            error = err
    assert error is not None
    raise error


class TouchdownTooSoonError(InfeasiblePlanError):
    """The next foot would take load sooner than it can land (an internal failure of one set
    of adjustments: the next set is tried)."""


def _landing_in_time(ctx: Context, first: TransitionSolve) -> TransitionSolve:
    """``first`` unless foot k+1 takes load sooner than planned and within
    ``[replan] min_touchdown_delay_s`` of the measured instant: the swinging foot cannot."""
    landing = first.handover.out_time_s
    if landing < ctx.earliest_touchdown_s - 1e-12:
        k = ctx.measured.step
        raise TouchdownTooSoonError(
            f"transition {k} → {k + 1}: foot {k + 1} would take load {landing * 1e3:.1f} ms after "
            f"the measured instant, sooner than planned and than replan.min_touchdown_delay_s "
            f"= {ctx.scenario.replan.min_touchdown_delay_s * 1e3:.0f} ms",
            step=k,
            remedy="allow a timing adjustment (a shorter dual phase lands later) or more reach",
        )
    return first


def _adjustment(kind: str, step: int, before: float, after: float) -> Adjustment:
    return Adjustment(
        kind=kind, step=step, from_value=before, to_value=after, unit=ADJUSTMENT_UNITS[kind]
    )


def _changes(before: StepSpec, after: StepSpec, step: int) -> list[Adjustment]:
    out = []
    for kind, field_name in (("step_x", "x"), ("step_z", "z"), ("apex_velocity", "apex_velocity")):
        old, new = getattr(before, field_name), getattr(after, field_name)
        if old != new:
            out.append(_adjustment(kind, step, old, new))
    return out


def _shorten(
    ctx: Context,
    forward: ExactCurve,
    specs: tuple[StepSpec, StepSpec],
    duration: float,
    *,
    err: InfeasiblePlanError,
) -> tuple[TransitionSolve, float | None]:
    """Transition k with the longest dual phase that fits (``timing``): the shooting's own
    bound when it gave one, else bisection; an instant switch when none of
    :data:`SHORTEST_DUAL_S` fits.

    When only the landing was too soon (:class:`TouchdownTooSoonError`), the phase of the
    full ``duration`` was solved: every shorter one the bisection tries fits too (the
    bisection's own premise, fitting is monotone in the length), so its result — each trial
    raising ``lo`` — is known without solving them; the phase taken is solved below all the
    same."""
    err = sized(err)  # (the shooting's bound: its bisection runs here, once per solve)
    longest = err.longest_duration_s if isinstance(err, DualSupportTooLongError) else None
    if longest is None:
        fits = isinstance(err, TouchdownTooSoonError)  # (raised after a solve of ``duration``)
        lo, hi = 0.0, duration
        while hi - lo > 1e-3 * duration:
            mid = 0.5 * (lo + hi)
            if fits:
                lo = mid
                continue
            try:
                solve_first(ctx, forward, specs, mid)
                lo = mid
            except InfeasiblePlanError:
                hi = mid
        longest = lo
    while longest >= SHORTEST_DUAL_S:  # a shorter phase also starts later: it lands later
        try:
            return _landing_in_time(ctx, solve_first(ctx, forward, specs, longest)), longest
        except InfeasiblePlanError:
            longest *= 0.8
    return _landing_in_time(ctx, solve_first(ctx, forward, specs, None)), None


def switch_target(ctx: Context, forward: ExactCurve, duration: float | None) -> float:
    """ξ*: where on the measured state's curve the adjusted switch aims — the planned switch
    time, or ``min_touchdown_delay_s`` plus half the dual phase after the measured instant
    when that is later (at most the curve's end)."""
    m = ctx.measured
    part = ctx.planned.get(m.step)
    planned = part.switch_time_s if part is not None else None
    earliest = 0.5 * (duration or 0.0) + ctx.scenario.replan.min_touchdown_delay_s
    tau = earliest if planned is None else max(planned - m.time_s, earliest)
    tau = min(tau, forward.time_high)
    return forward.state_at_time(tau)[0]


def _aim_speed(
    ctx: Context, forward: ExactCurve, specs: Sequence[StepSpec], b: StepSpec, *, target: float
) -> float | None:
    """v' with the curve through (x_{k+1}, v') passing through the measured curve at the
    target (α v'² + β = u_F(ξ*), closed form), held inside the exact interval of transition
    k (and of k+1 → k+2, which the new apex starts) with :data:`SPEED_MARGIN`; ``None`` when
    that interval is empty."""
    k = ctx.measured.step
    x_low = x_low_of(ctx, specs[0])
    (backward,) = ctx.curves([apex_request(k + 1, b, x_low, b.x)])
    low, high = speed_interval(forward, backward, x_low, b.x)
    if len(specs) > 2:
        c = specs[2]
        f2, b2 = ctx.curves(
            [
                apex_request(k + 1, replace(b, apex_velocity=1.0), b.x, c.x),
                apex_request(k + 2, c, b.x, c.x),
            ]
        )
        alpha_f, beta_f = f2.affine_at(c.x)
        alpha_b, beta_b = b2.affine_at(b.x)
        low = max(low, (c.apex_velocity**2 - beta_f) / alpha_f)
        high = min(high, alpha_b * c.apex_velocity**2 + beta_b)
    low, high = max(low, 1e-6), min(high, 400.0)  # the schema's apex speeds: 1e-3 … 20 m/s
    if not high > low:
        return None
    margin = SPEED_MARGIN * (high - low)
    xi = min(max(target, x_low), b.x)
    alpha, beta = backward.affine_at(xi)
    wanted = (forward.velocity_at(xi) ** 2 - beta) / alpha
    return math.sqrt(min(max(wanted, low + margin), high - margin))


def _aim_step(
    ctx: Context, forward: ExactCurve, specs: Sequence[StepSpec], b: StepSpec, *, target: float
) -> float | None:
    """x' whose curve through (x', v_{k+1}) passes through the measured curve at the target
    — the root of u_B(ξ*; x') = u_F(ξ*), u_B growing with x' — within the reach bounds (the
    nearer bound when the root lies beyond it); ``None`` when the bounds are empty."""
    lo, hi = ctx.step_x_bounds(specs)
    lo = max(lo, target + 1e-6)
    if not hi > lo:
        return None
    k = ctx.measured.step
    wanted = forward.velocity_at(target) ** 2

    def phi(x: float) -> float:
        moved = ctx.moved(k + 1, b, x)
        (curve,) = ctx.curves([apex_request(k + 1, moved, target, x)])
        return curve.velocity_at(target) ** 2 - wanted

    f_lo, f_hi = phi(lo), phi(hi)
    if f_lo >= 0.0:
        return lo
    if f_hi <= 0.0:
        return hi
    return float(brentq(phi, lo, hi, xtol=1e-10, rtol=1e-12))


def not_recoverable(
    ctx: Context,
    specs: Sequence[StepSpec],
    failures: Sequence[tuple[tuple[str, ...], InfeasiblePlanError]],
) -> NotRecoverableError:
    """No set of adjustments recovers the measured state: each attempt's reason, the capture
    point, and what would recover it (the apex speed interval, a longer reach). ``reason`` and
    remedy follow the attempt with the most adjustments: ``"lateral"`` when its lateral
    correction is what failed, ``"no_transition"`` when its transition did, ``"infeasible"``
    when a check of the plan did (vertical load, friction, swing, legs). A dual phase that
    did not fit is reported as :class:`DualSupportTooLongError` says it, with the longest
    phase that fits (:func:`~footplan.planning.dual_transition.sized`)."""
    failures = [(allowed, sized(err)) for allowed, err in failures]
    m = ctx.measured
    cp = capture_point(ctx, specs[0])
    by_message: dict[str, list[str]] = {}
    for allowed, err in failures:  # attempts that failed alike are named together
        by_message.setdefault(err.message, []).append("+".join(allowed) or "as planned")
    tried = "; ".join(f"{', '.join(names)}: {message}" for message, names in by_message.items())
    first = failures[-1][1]  # the attempt with the most adjustments says what is left to fix
    if isinstance(first, NotRecoverableError):
        reason = first.reason
    elif isinstance(first, TransitionError | DualSupportTooLongError | TouchdownTooSoonError):
        reason = "no_transition"
    elif type(first) is InfeasiblePlanError and "dual support" in first.message:
        reason = "no_transition"  # the CoM stops during the dual phase
    else:
        reason = "infeasible"
    remedy = first.remedy or "allow more adjustments"
    if isinstance(first, TransitionError):
        lo, hi = ctx.step_x_bounds(specs)
        remedy = (
            f"{first.remedy}, or widen [replan] reach (the next foothold may now move within "
            f"[{lo:.4f}, {hi:.4f}] m)"
        )
    return NotRecoverableError(
        f"step {m.step}: no adjustment recovers the measured state (x = {m.x:.4f} m, ẋ = "
        f"{m.velocity:.4f} m/s, y = {m.y:.4f} m, ẏ = {m.velocity_y:.4f} m/s at t = "
        f"{m.time_s:.4f} s; capture point x = {cp[0]:.4f} m, y = {cp[1]:.4f} m): {tried}",
        step=m.step,
        reason=reason,
        capture_point=cp,
        remedy=remedy,
    )
