"""The sagittal transition from a measured state (``docs/method.md`` §11).

The measured (x, ẋ) over stance foot k lies on a new phase curve F of that foot (on a line
σ' = ẋ² − ω²(x − x_k)²), built exactly from the state (:mod:`footplan.dynamics.exact_curve`).
It must cross the backward curve B of foot k+1 through apex k+1 between x_lo = max(x, x_k)
and x_{k+1}; D(ξ) = u_F(ξ) − u_B(ξ) (u = ẋ²) is increasing there (``docs/method.md`` §5), so
the crossing exists iff D(x_lo) < 0 < D(x_{k+1}) and is unique. With u_B = α v² + β affine in
the apex speed v, that bounds v exactly:

    (u_F(x_lo) − β_B(x_lo)) / α_B(x_lo)  <  v_{k+1}²  <  u_F(x_{k+1}).

With dual support the phase of the plan's length is shot from F onto B
(:mod:`footplan.planning.dual_transition`) from the plan's own dual start, with the plan's
pivot bases; a phase that does not fit is a
:class:`~footplan.planning.dual_transition.PhaseDoesNotFitError`, its longest fitting length
found only if the replan uses it (``timing``, or the error it raises). The later
transitions are taken from the plan — curves, hand-overs, dual phases — unless their steps
changed, and solved as the planner solves them otherwise; the stances are cut from the curves
around the hand-overs. The adjustments that restore a transition are
:mod:`footplan.planning.recovery`'s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from footplan.dynamics.exact_curve import (
    BlendPiece,
    CurvePiece,
    CurveRequest,
    ExactCurve,
    build_exact_curves,
    join_exact_curves,
)
from footplan.dynamics.pivot_bases import BasisCache, PivotBasis, prepare_caches
from footplan.dynamics.stance_motion import StanceMotion
from footplan.dynamics.surface import ComSurface
from footplan.errors import InfeasiblePlanError, Interval, TransitionError
from footplan.motion.schedule import DualPhase, SinglePhase
from footplan.planning.curves import CurvePair
from footplan.planning.dual_transition import DualJob, solve_dual_transitions
from footplan.planning.transition import Handover, Switch, find_switch_exact
from footplan.results.records import Plan, TransitionResult
from footplan.results.replanning import Adjustment
from footplan.scenario.model import Scenario, StepSpec


@dataclass(frozen=True, kw_only=True)
class TransitionSolve:
    """A transition of the replanned plan: its hand-over (times relative to the origins of
    the two stances), the speed of its instant switch, and whether it was taken from the
    plan unchanged."""

    step: int
    handover: Handover
    instant_velocity: float
    reused: bool = False

    @property
    def dual_duration_s(self) -> float | None:
        return None if self.handover.dual is None else self.handover.dual.duration


@dataclass(frozen=True, kw_only=True)
class SagittalReplan:
    """The sagittal replan of steps ``first`` … ``first + len(specs) − 1``: their resolved
    (and adjusted) specs, stance motions (the first from the measured state, time 0 there;
    the others from their apexes), the transitions between them, the absolute time of each
    stance's time 0, and the adjustments made."""

    first: int
    specs: tuple[StepSpec, ...]
    stances: tuple[ExactCurve, ...]
    transitions: tuple[TransitionSolve, ...]
    origins_s: tuple[float, ...]
    adjustments: tuple[Adjustment, ...]


@dataclass(frozen=True)
class Measured:
    """The measured CoM (x, ẋ, y, ẏ) at ``time_s`` over stance ``step``."""

    time_s: float
    step: int
    x: float
    velocity: float
    y: float
    velocity_y: float


@dataclass(frozen=True)
class PlannedStep:
    """What the plan being replanned holds for one step (``None`` where it has no such
    part): its stance motion (if anchored at its apex), the hand-over after it, the speed of
    that transition's instant switch, its switch time and the start of its dual phase
    (absolute)."""

    stance: ExactCurve | None
    handover: Handover | None
    instant_velocity: float | None
    switch_time_s: float | None
    dual_start_s: float | None = None


def step_position(plan: Plan, index: int) -> int | None:
    """Where step ``index`` is in ``plan.steps`` (its own index: a plan's steps are its rows,
    a replanned plan's too), ``None`` when the plan has no such step (it ends before)."""
    steps = plan.steps
    if 0 <= index < len(steps) and steps[index].index == index:
        return index
    return next((i for i, s in enumerate(steps) if s.index == index), None)


def _transition_from(plan: Plan, step: int) -> TransitionResult | None:
    transitions = plan.transitions
    if 0 <= step < len(transitions) and transitions[step].from_step == step:
        return transitions[step]
    return next((t for t in transitions if t.from_step == step), None)


def planned_steps(plan: Plan, steps: range) -> dict[int, PlannedStep]:
    """The reusable parts of ``plan`` for ``steps``, by step index: stance curves anchored
    at their apex, and each transition's hand-over rebuilt from the contact schedule (only
    the phases, stances and transitions of those steps and the one after are read)."""
    singles: dict[int, SinglePhase] = {}
    duals: dict[int, DualPhase] = {}
    for ph in plan.phases:  # (in time order: their steps never decrease)
        if ph.step > steps.stop:
            break
        if ph.step < steps.start:
            continue
        if isinstance(ph, SinglePhase):
            singles[ph.step] = ph
        elif isinstance(ph, DualPhase):
            duals[ph.step] = ph
    stances: dict[int, StanceMotion] = {}
    for j in range(steps.start, steps.stop + 1):
        i = step_position(plan, j)
        if i is not None:
            stances[j] = plan.stances[i]
    out: dict[int, PlannedStep] = {}
    for j in steps:
        curve = stances.get(j)
        if curve is None:
            continue
        own = curve if isinstance(curve, ExactCurve) and curve.anchor_x == curve.foot_x else None
        h = None
        nxt = stances.get(j + 1)
        tr = _transition_from(plan, j)
        if (
            tr is not None
            and isinstance(curve, ExactCurve)
            and isinstance(nxt, ExactCurve)
            and j in singles
            and j + 1 in singles
        ):
            a, b = singles[j], singles[j + 1]
            first, last = nxt.pieces[0], curve.pieces[-1]
            h = Handover(
                out_time_s=a.end_time_s - a.apex_time_s,
                out_x=last.x_end,
                out_velocity=last.velocity_end,
                in_time_s=b.start_time_s - b.apex_time_s,
                in_x=first.x_start,
                in_velocity=first.velocity_start,
                dual=duals[j].motion if j in duals else None,
            )
        out[j] = PlannedStep(
            own,
            h,
            None if tr is None else tr.instant_switch_velocity,
            None if tr is None else tr.switch_time_s,
            None if j not in duals else duals[j].start_time_s,
        )
    return out


class Context:
    """What the sagittal replan works with: the plan's surface, its scenario, the measured
    state, the reusable parts of the plan, the plan's resolved step specs (``original``, by
    step index; ``foot_y`` their lateral positions) and the curves built so far (one build per
    distinct request)."""

    def __init__(
        self,
        plan: Plan,
        measured: Measured,
        original: dict[int, StepSpec],
        foot_y: dict[int, float],
    ) -> None:
        self.plan = plan
        self.surface: ComSurface = plan.surface
        self.scenario: Scenario = plan.scenario
        self.gravity = plan.scenario.gravity
        self.measured = measured
        self.planned = planned_steps(plan, range(measured.step, max(original) + 1))
        self.original = original
        self.foot_y = foot_y  # updated as the replan solves them (terrain that varies with y)
        self.planned_y = dict(foot_y)
        self._curves: dict[CurveRequest, ExactCurve] = {}
        # transition k's solves (:func:`solve_first`), by curve, specs and dual length
        self.firsts: dict[
            tuple[int, tuple[StepSpec, StepSpec], float | None],
            tuple[ExactCurve, TransitionSolve | InfeasiblePlanError],
        ] = {}
        landing = step_position(plan, measured.step + 1)
        # the next foot may take load no sooner than planned, nor within the delay of now
        delay = plan.scenario.replan.min_touchdown_delay_s
        self.earliest_touchdown_s = (
            delay
            if landing is None
            else min(plan.steps[landing].contact_start_time_s - measured.time_s, delay)
        )

    def step_x_bounds(self, specs: Sequence[StepSpec]) -> tuple[float, float]:
        """Where foothold k+1 may move (``step_x``): its planned x plus ``[replan] reach``,
        ahead of the CoM's switch range, before foothold k+2 and on the CoM surface."""
        k = self.measured.step
        planned = self.original[k + 1].x
        reach = self.scenario.replan.reach
        lo = max(planned + reach[0], x_low_of(self, specs[0]) + 1e-6)
        hi = min(planned + reach[1], self.surface.x_max)
        after = self.original.get(k + 2)
        if after is not None:
            hi = min(hi, after.x - 1e-3 * (after.x - planned))
        return lo, hi

    def on_terrain(self, step: int) -> bool:
        """Whether foothold ``step`` stands on the terrain: the plan's scenario holds the
        heights it planned with, so a foot whose height is the terrain's under it (to 1e-9 m)
        is taken to be read from it."""
        terrain = self.scenario.terrain
        spec = self.original.get(step)
        if terrain is None or spec is None or spec.z is None:
            return terrain is not None
        ground = float(terrain.height(spec.x, self.planned_y[step]))
        return abs(ground - spec.z) <= 1e-9

    def moved(self, step: int, spec: StepSpec, x: float) -> StepSpec:
        """``spec`` at x: its height, normal and friction read from the terrain there (at its
        planned y) when it stands on the terrain (:meth:`on_terrain`)."""
        terrain = self.scenario.terrain
        if terrain is None or not self.on_terrain(step):
            return replace(spec, x=x)
        heights, normals, mus = terrain.contact(np.array([x]), np.array([self.foot_y[step]]))
        n, mu = normals[0], mus[0]
        return replace(
            spec,
            x=x,
            z=float(heights[0]),
            normal=(float(n[0]), float(n[1]), float(n[2])),
            friction=self.scenario.friction if mu is None else float(mu),
        )

    def curves(self, requests: Sequence[CurveRequest]) -> list[ExactCurve]:
        """Exact curves of ``requests``, the new ones built together."""
        todo = [r for r in dict.fromkeys(requests) if r not in self._curves]
        if todo:
            built = build_exact_curves(self.surface, todo, gravity=self.gravity)
            self._curves.update(zip(todo, built, strict=True))
        return [self._curves[r] for r in requests]


def forward_request(ctx: Context, spec: StepSpec, x_high: float) -> CurveRequest:
    m = ctx.measured
    return CurveRequest(m.step, spec.x, spec.foot_z, m.x, m.velocity, m.x, x_high)


def apex_request(step: int, spec: StepSpec, x_low: float, x_high: float) -> CurveRequest:
    """The curve of foot ``step`` through its apex, over [x_low, x_high]."""
    return CurveRequest(step, spec.x, spec.foot_z, spec.x, spec.apex_velocity, x_low, x_high)


def x_low_of(ctx: Context, spec: StepSpec) -> float:
    """Where the switch may start: the measured x, or foot k's apex if still ahead."""
    return max(ctx.measured.x, spec.x)


def d_value(forward: ExactCurve, backward: ExactCurve, x: float) -> float:
    """D(x) = ẋ_F(x)² − ẋ_B(x)²."""
    return forward.velocity_at(x) ** 2 - backward.velocity_at(x) ** 2


def crossing(
    forward: ExactCurve, backward: ExactCurve, x_low: float, x_high: float
) -> float | None:
    """The crossing of D = 0 in (x_low, x_high), ``None`` unless D(x_low) < 0 < D(x_high).

    D is evaluated at every piece boundary inside; on the interval holding the sign change D
    is a quadratic where both curves are on lines (solved in closed form, then a Newton
    polish), else explicit and increasing (safeguarded Newton, dD/dx = 2(ẍ_F − ẍ_B)).
    """
    d_lo, d_hi = d_value(forward, backward, x_low), d_value(forward, backward, x_high)
    if not d_lo < 0.0 < d_hi:
        return None
    cuts = sorted(
        {
            xb
            for p in forward.pieces + backward.pieces
            for xb in (p.x_start, p.x_end)
            if x_low < xb < x_high
        }
    )
    lo, v_lo = x_low, d_lo
    for hi in [*cuts, x_high]:
        v_hi = d_hi if hi == x_high else d_value(forward, backward, hi)
        if v_hi < 0.0:
            lo, v_lo = hi, v_hi
            continue
        return _root(forward, backward, (lo, hi), (v_lo, v_hi))
    raise AssertionError("unreachable: D(x_low) < 0 < D(x_high) brackets a root")


def _root(
    forward: ExactCurve,
    backward: ExactCurve,
    bracket: tuple[float, float],
    values: tuple[float, float],
) -> float:
    (lo, hi), (d_lo, d_hi) = bracket, values
    mid = 0.5 * (lo + hi)
    pf, pb = _piece(forward, mid), _piece(backward, mid)
    if isinstance(pf, CurvePiece) and isinstance(pb, CurvePiece):
        # D = σ_F + ω_F²(x − x_F)² − σ_B − ω_B²(x − x_B)² = a u² + b u + c with u = x − lo
        wf, wb = pf.omega**2, pb.omega**2
        df, db = lo - forward.foot_x, lo - backward.foot_x
        a, b, c = wf - wb, 2.0 * (wf * df - wb * db), d_lo
        if abs(a) * (hi - lo) <= 1e-12 * abs(b):
            u = -c / b
        else:
            disc = max(b * b - 4.0 * a * c, 0.0)
            q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
            roots = [q / a] + ([c / q] if q != 0.0 else [])
            u = min(roots, key=lambda r: abs(r - min(max(r, 0.0), hi - lo)))
        x = min(max(lo + u, lo), hi)
    else:
        x = lo - d_lo * (hi - lo) / (d_hi - d_lo)
    for _ in range(60):
        d = d_value(forward, backward, x)
        if d == 0.0:
            return x
        if d < 0.0:
            lo = x
        else:
            hi = x
        slope = 2.0 * (forward.acceleration_at(x) - backward.acceleration_at(x))
        nxt = x - d / slope if slope > 0.0 else 0.5 * (lo + hi)
        if not lo <= nxt <= hi:
            nxt = 0.5 * (lo + hi)
        if abs(nxt - x) <= 1e-15 * (1.0 + abs(x)) or hi - lo <= 1e-15 * (1.0 + abs(x)):
            return nxt
        x = nxt
    return x


def _piece(curve: ExactCurve, x: float) -> CurvePiece | BlendPiece:
    for p in curve.pieces:
        if p.x_start <= x <= p.x_end:
            return p
    return curve.pieces[-1] if x > curve.x_high else curve.pieces[0]


def speed_interval(
    forward: ExactCurve, backward: ExactCurve, x_low: float, x_high: float
) -> tuple[float, float]:
    """The exact open interval of v_{k+1}² for which F and the curve of foot k+1 through
    (x_high, v_{k+1}) cross in (x_low, x_high): u_B = α v² + β (``backward`` gives α, β)."""
    alpha, beta = backward.affine_at(x_low)
    return (forward.velocity_at(x_low) ** 2 - beta) / alpha, forward.velocity_at(x_high) ** 2


def crossing_error(
    forward: ExactCurve, backward: ExactCurve, x_low: float, *, step: int
) -> TransitionError:
    """Why the measured state's curve misses apex ``step + 1``, with the exact interval of
    its apex speed that would restore the crossing."""
    x_high = backward.foot_x
    d_hi = d_value(forward, backward, x_high)
    v = backward.anchor_velocity
    low, high = speed_interval(forward, backward, x_low, x_high)
    interval = Interval(math.sqrt(max(low, 0.0)), math.sqrt(high)) if high > low else None
    if d_hi <= 0.0:
        reason = "too_slow"
        why = (
            f"from the measured state the CoM reaches x = {x_high:.4f} m (foot {step + 1}) at "
            f"{forward.velocity_at(x_high):.4f} m/s, slower than the {v:.4f} m/s planned there"
        )
    else:
        reason = "too_fast"
        why = (
            f"at x = {x_low:.4f} m the CoM already moves at {forward.velocity_at(x_low):.4f} "
            f"m/s, faster than the curve through apex {step + 1} at {v:.4f} m/s "
            f"({backward.velocity_at(x_low):.4f} m/s there): it would pass foot {step + 1} too "
            "fast wherever it switched"
        )
    remedy = (
        f"steps[{step + 1}].apex_velocity in ({interval.low:.4f}, {interval.high:.4f}) m/s"
        if interval is not None
        else "move foothold k+1"
    )
    return TransitionError(
        f"transition {step} → {step + 1}: {why}",
        step=step,
        reason=reason,
        next_apex_velocity_range=interval,
        apex_velocity_range=None,
        remedy=remedy,
    )


def dual_handover(
    ctx: Context,
    curves: CurvePair,
    specs: tuple[StepSpec, StepSpec],
    *,
    step: int,
    duration: float,
    switch: Switch,
) -> Handover:
    """The dual phase of ``duration`` joining ``curves`` (the shooting of ``docs/method.md``
    §6, started from ``switch``); the pivot bases the plan's phase of this transition solved
    are reused (the same feet, length and surface), the others solved together first."""
    a, b = specs
    cache = BasisCache(
        surface=ctx.surface,
        duration=duration,
        trailing=(a.x, 0.0, a.foot_z),
        leading=(b.x, 0.0, b.foot_z),
        gravity=ctx.gravity,
        step=step,
    )
    part = ctx.planned.get(step)
    if part is not None and part.handover is not None and part.handover.dual is not None:
        cache.adopt(
            {
                p.basis.segment.number: p.basis
                for p in part.handover.dual.pieces
                if isinstance(p.basis, PivotBasis)
            }
        )
    prepare_caches([cache])
    return solve_dual_transitions([DualJob(curves, switch, cache)], sized=False)[0]


def solve_first(
    ctx: Context,
    forward: ExactCurve,
    specs: tuple[StepSpec, StepSpec],
    duration: float | None,
) -> TransitionSolve:
    """Transition k from the measured state's curve ``forward`` to apex k+1 of ``specs[1]``:
    the crossing, then the dual phase of ``duration`` when there is one. Raises
    :class:`TransitionError` (no crossing),
    :class:`~footplan.planning.dual_transition.PhaseDoesNotFitError` (the dual phase does not
    fit; sized as :class:`DualSupportTooLongError` when it is used) or
    :class:`InfeasiblePlanError` (the CoM stops in the dual phase).

    Each distinct request is solved once per replan (the sets of adjustments try the planned
    transition again, each from the same curve): the solve or its error is remembered in
    ``ctx``."""
    key = (id(forward), specs, duration)
    done = ctx.firsts.get(key)
    if done is None or done[0] is not forward:
        try:
            done = (forward, _solve_first(ctx, forward, specs, duration))
        except InfeasiblePlanError as err:
            done = (forward, err)
        ctx.firsts[key] = done
    if isinstance(done[1], InfeasiblePlanError):
        raise done[1]
    return done[1]


def _solve_first(
    ctx: Context,
    forward: ExactCurve,
    specs: tuple[StepSpec, StepSpec],
    duration: float | None,
) -> TransitionSolve:
    k = ctx.measured.step
    a, b = specs
    x_low = x_low_of(ctx, a)
    (backward,) = ctx.curves([apex_request(k + 1, b, x_low, b.x)])
    x = crossing(forward, backward, x_low, b.x)
    if x is None:
        raise crossing_error(forward, backward, x_low, step=k)
    switch = Switch(
        x=x,
        velocity=forward.velocity_at(x),
        out_time_s=forward.time_at(x),
        in_time_s=backward.time_at(x),
    )
    if duration is None:
        return TransitionSolve(
            step=k, handover=Handover.instant(switch), instant_velocity=switch.velocity
        )
    # the shooting starts from its instant switch, centred; from the plan's own dual start
    # when the plan has one (the same root for an unpushed state, nearby for a push)
    part = ctx.planned.get(k)
    seed = switch
    if part is not None and part.dual_start_s is not None:
        start = part.dual_start_s - ctx.measured.time_s
        if 0.0 <= start <= forward.time_high:
            seed = replace(switch, out_time_s=start + 0.5 * duration)
    handover = dual_handover(
        ctx, CurvePair(forward, backward), specs, step=k, duration=duration, switch=seed
    )
    return TransitionSolve(step=k, handover=handover, instant_velocity=switch.velocity)


def solve_transitions(
    ctx: Context, pairs: Sequence[tuple[int, StepSpec, StepSpec]]
) -> list[TransitionSolve]:
    """Transitions (j, spec_j, spec_{j+1}) from apex to apex, as the planner solves them:
    curves, crossings (:func:`~footplan.planning.transition.find_switch_exact`), dual phases
    — of the plan's length where it has one for j, else of the scenario's setting — all
    batched."""
    if not pairs:
        return []
    requests = []
    for j, a, b in pairs:
        requests += [apex_request(j, a, a.x, b.x), apex_request(j + 1, b, a.x, b.x)]
    curves = ctx.curves(requests)
    switches = [
        find_switch_exact(
            curves[2 * i], curves[2 * i + 1], step=j, next_apex_velocity=b.apex_velocity
        )
        for i, (j, _, b) in enumerate(pairs)
    ]
    jobs: dict[int, DualJob] = {}
    for i, (j, a, b) in enumerate(pairs):
        duration = planned_duration(ctx, j, switches[i])
        if duration is None:
            continue
        cache = BasisCache(
            surface=ctx.surface,
            duration=duration,
            trailing=(a.x, 0.0, a.foot_z),
            leading=(b.x, 0.0, b.foot_z),
            gravity=ctx.gravity,
            step=j,
        )
        jobs[i] = DualJob(CurvePair(curves[2 * i], curves[2 * i + 1]), switches[i], cache)
    prepare_caches([job.cache for job in jobs.values()])
    solved = dict(zip(jobs, solve_dual_transitions(list(jobs.values()), sized=False), strict=True))
    return [
        TransitionSolve(
            step=j,
            handover=solved.get(i, Handover.instant(switches[i])),
            instant_velocity=switches[i].velocity,
        )
        for i, (j, _, _) in enumerate(pairs)
    ]


def planned_duration(ctx: Context, j: int, switch: Switch | None) -> float | None:
    """The dual-phase length of transition j: the plan's (``None``: an instant switch), or
    for a transition the plan does not hold, the scenario's rule (``duration_s``, else
    ``fraction`` of the instant-switch step)."""
    part = ctx.planned.get(j)
    if part is not None and part.handover is not None:
        dual = part.handover.dual
        return None if dual is None else dual.duration
    settings = ctx.scenario.dual_support_of(j)
    if not settings.enabled or settings.model != "dynamic":
        return None
    if settings.duration_s is not None:
        return settings.duration_s
    if switch is None:
        return None
    return settings.fraction * switch.step_duration_s


def _same(a: StepSpec, b: StepSpec) -> bool:
    return a.x == b.x and a.z == b.z and a.apex_velocity == b.apex_velocity


def assemble_sagittal(
    ctx: Context,
    forward: ExactCurve,
    specs: tuple[StepSpec, ...],
    first: TransitionSolve,
    *,
    adjustments: tuple[Adjustment, ...],
) -> SagittalReplan:
    """The whole sagittal replan once transition k is solved: later transitions kept from the
    plan where their steps are unchanged, solved otherwise; stance motions cut from the
    curves; the time origin of every stance."""
    k = ctx.measured.step
    n = len(specs)
    kept: dict[int, TransitionSolve] = {}
    todo: list[tuple[int, StepSpec, StepSpec]] = []
    for i in range(1, n - 1):
        j = k + i
        part, nxt = ctx.planned.get(j), ctx.planned.get(j + 1)
        if (
            part is not None
            and part.handover is not None
            and part.instant_velocity is not None
            and part.stance is not None
            and nxt is not None
            and nxt.stance is not None
            and _same(specs[i], ctx.original[j])
            and _same(specs[i + 1], ctx.original[j + 1])
        ):
            kept[j] = TransitionSolve(
                step=j, handover=part.handover, instant_velocity=part.instant_velocity, reused=True
            )
        else:
            todo.append((j, specs[i], specs[i + 1]))
    solved = {t.step: t for t in solve_transitions(ctx, todo)}
    transitions = (first, *(kept.get(j) or solved[j] for j in range(k + 1, k + n - 1)))
    stances = [forward.restricted(ctx.measured.x, first.handover.out_x)]
    for i in range(1, n):
        stances.append(_stance(ctx, specs, transitions, i))
    origins = [ctx.measured.time_s]
    for t in transitions:
        origins.append(origins[-1] + t.handover.step_duration_s)
    return SagittalReplan(
        first=k,
        specs=specs,
        stances=tuple(stances),
        transitions=transitions,
        origins_s=tuple(origins),
        adjustments=adjustments,
    )


def _stance(
    ctx: Context,
    specs: Sequence[StepSpec],
    transitions: Sequence[TransitionSolve],
    i: int,
) -> ExactCurve:
    """Stance i of the replan (i ≥ 1): from the hand-over onto it to the one off it (or its
    apex, for the last), each side from the plan's stance when that transition was kept."""
    k = ctx.measured.step
    j, spec = k + i, specs[i]
    before, after = transitions[i - 1], (transitions[i] if i < len(transitions) else None)
    planned = ctx.planned.get(j)
    own = planned.stance if planned is not None else None
    if (
        own is not None
        and after is not None
        and before.reused
        and after.reused
        and before.handover.in_x == own.x_low
        and after.handover.out_x == own.x_high
    ):
        # both hand-overs kept: the plan's stance itself — it was cut and joined at the apex
        # from these very hand-overs, so the two restrictions below would rebuild its pieces
        return own
    if before.reused and own is not None:
        left = plan_side(own, before.handover.in_x, spec.x)
    else:
        prev = specs[i - 1]
        x_low = x_low_of(ctx, prev) if i == 1 else prev.x
        (curve,) = ctx.curves([apex_request(j, spec, x_low, spec.x)])
        left = curve.restricted(before.handover.in_x, spec.x)
    if after is None:
        return left
    if after.reused and own is not None:
        right = plan_side(own, spec.x, after.handover.out_x)
    else:
        (curve,) = ctx.curves([apex_request(j, spec, spec.x, specs[i + 1].x)])
        right = curve.restricted(spec.x, after.handover.out_x)
    return join_exact_curves(left, right)


def plan_side(own: ExactCurve, x_low: float, x_high: float) -> ExactCurve:
    """``own.restricted(x_low, x_high)`` (a plan's stance): when [x_low, x_high] is one side of
    its apex between its ends, that side's pieces as they are — the planner joined the stance
    at the apex from two cut curves, and cutting a piece at its own ends rebuilds it unchanged
    (the same ends, times, speeds and blend offset) — else the cut."""
    foot = own.foot_x
    if x_low < x_high and (
        (x_low == own.x_low and x_high == foot) or (x_low == foot and x_high == own.x_high)
    ):
        pieces = tuple(p for p in own.pieces if x_low <= p.x_start < p.x_end <= x_high)
        if pieces and pieces[0].x_start == x_low and pieces[-1].x_end == x_high:
            return replace(own, pieces=pieces)
    return own.restricted(x_low, x_high)


def planned_first_duration(ctx: Context, specs: Sequence[StepSpec]) -> float | None:
    """The dual length of transition k: the plan's (None: an instant switch), or when the
    plan ends at step k, the scenario's rule."""
    part = ctx.planned.get(ctx.measured.step)
    if part is not None and part.handover is not None:
        return planned_duration(ctx, ctx.measured.step, None)
    return _duration_without_plan(ctx, specs)


def _duration_without_plan(ctx: Context, specs: Sequence[StepSpec]) -> float | None:
    """The dual length of transition k when the plan holds none (it ends at step k): the
    scenario's rule as the planner applies it — ``duration_s``, else ``fraction`` of the
    instant-switch step from apex k to apex k+1 at their planned speeds (the length the walk's
    own plan has)."""
    k = ctx.measured.step
    settings = ctx.scenario.dual_support_of(k)
    if not settings.enabled or settings.model != "dynamic":
        return None
    if settings.duration_s is not None:
        return settings.duration_s
    a = replace(specs[0], apex_velocity=ctx.scenario.steps[k].apex_velocity)
    b = specs[1]
    forward, backward = ctx.curves([apex_request(k, a, a.x, b.x), apex_request(k + 1, b, a.x, b.x)])
    switch = find_switch_exact(forward, backward, step=k, next_apex_velocity=b.apex_velocity)
    return settings.fraction * switch.step_duration_s
