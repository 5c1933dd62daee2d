"""Replanning from a measured state (``docs/method.md`` §11): :func:`replan`.

A controller measures the CoM during the single support of step k, perhaps pushed off the
plan. :func:`replan` plans again from that state, as stages:

1. **validate** — the request (:class:`~footplan.errors.ReplanInputError`, exit 2);
2. **sagittal** — the new phase curve of foot k through the measured (x, ẋ), its transition
   to step k+1 and, only where an adjusted apex k+1 requires it, the later ones; everything
   else taken from the plan (:mod:`footplan.planning.replan_transition`), adjusted when the
   planned next apex is out of reach (:mod:`footplan.planning.recovery`);
3. **lateral** — the feet's y from the measured (y, ẏ) (:mod:`footplan.planning.replan_lateral`);
   on terrain whose height varies with y, stages 2–3 repeat until the footholds settle;
4. **schedule**, **swings**, **contacts**, **assemble** — the plan's records from the measured
   instant on (:mod:`footplan.planning.replan_schedule`), the contact checks of a plan
   (:func:`footplan.planning.pipeline.check_contacts`).

``horizon=N`` plans only the next N steps; with ``contacts=False`` stages 4's swings and
contact checks are skipped, as for ``plan(contacts=False)``: the fast path of a control loop.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import replace
from functools import partial
from typing import Any

import numpy as np

from footplan.contact.friction import FrictionSummary, friction_diagnostics
from footplan.errors import (
    FrictionError,
    InfeasiblePlanError,
    LateralSpeedError,
    LegLengthError,
    NotRecoverableError,
    ReplanInputError,
    SwingError,
    TerrainClearanceError,
    VerticalLoadError,
)
from footplan.motion.schedule import DualPhase, SinglePhase
from footplan.planning.assemble import ContactChecks, velocity_jumps
from footplan.planning.footholds import resolve_footholds
from footplan.planning.lateral import sides as alternate_sides
from footplan.planning.pipeline import StageClock, check_contacts
from footplan.planning.recovery import (
    ADJUSTMENTS,
    capture_point,
    escalation,
    not_recoverable,
    replan_sagittal,
)
from footplan.planning.replan_lateral import LateralReplan, replan_lateral
from footplan.planning.replan_schedule import (
    replanned_motion,
    replanned_steps,
    replanned_swings,
    transition_results,
)
from footplan.planning.replan_transition import (
    Context,
    Measured,
    SagittalReplan,
    planned_first_duration,
    step_position,
)
from footplan.results.records import Plan, PlanDiagnostics
from footplan.results.replanning import ComState, ReplanOrigin
from footplan.scenario.model import Scenario, Side, StepSpec

MAX_FOOTHOLD_ITERATIONS = 60
FOOTHOLD_TOLERANCE_M = 1e-10


def replan(
    plan: Plan,
    *,
    time_s: float,
    com_state: Sequence[float],
    horizon: int | None = None,
    adjust: Sequence[str] = ADJUSTMENTS,
    contacts: bool = True,
) -> Plan:
    """Plan again from the measured CoM ``com_state`` = (x, ẋ, y, ẏ) (m, m/s) at ``time_s``
    (s, absolute), during the single support of the step whose stance contains it
    (``docs/method.md`` §11).

    Returns a :class:`~footplan.results.records.Plan` from ``time_s`` on: its steps keep
    their indices and times are absolute; the stance foot is kept; later footholds, apex
    velocities and dual-support lengths are kept when the measured state still reaches them,
    else changed as ``adjust`` allows, in its order — ``"timing"`` (the next dual phase's
    length), ``"step_x"`` (the next foothold's x within ``[replan] reach``),
    ``"apex_velocity"`` (the next apex speed within its exact feasible interval). The next
    foot's y is re-solved for ẏ = 0 at its apex from the measured (y, ẏ), within the width
    bounds, spread over two steps when one cannot absorb it. The plan records
    ``replanned_from`` and ``adjustments``. ``horizon=N`` plans the next N steps only;
    ``contacts=False`` skips swings and contact checks (the fast path, see :func:`plan`).

    Raises :class:`~footplan.errors.ReplanInputError` (exit 2) for a request that cannot be
    taken as given, :class:`~footplan.errors.NotRecoverableError` (exit 1, with the capture
    point) when no allowed adjustment saves the state, and the plan's own
    :class:`~footplan.errors.InfeasiblePlanError` subclasses for what the contact checks find.
    """
    start = time.perf_counter()
    clock = StageClock()
    k, state, steps_ahead, order = clock.run(
        "validate", validate, plan, time_s, com_state, horizon, adjust=adjust
    )
    t = float(time_s)
    measured = Measured(t, k, *state)
    try:
        with np.errstate(over="raise", invalid="raise", divide="raise"):
            result = _replan(plan, measured, steps_ahead, order, contacts=contacts, clock=clock)
    except (ArithmeticError, ValueError, FloatingPointError, np.linalg.LinAlgError) as err:
        raise InfeasiblePlanError(
            f"step {k}: replanning from the measured state cannot be integrated in floating "
            f"point ({type(err).__name__}: {err}); its numbers are outside the range of a walk",
            step=k,
            remedy="check the units of com_state (m, m/s) and time_s (s)",
        ) from None
    origin = ReplanOrigin(
        time_s=t,
        step=k,
        com_state=state,
        horizon=horizon,
        adjust=order,
        contacts=contacts,
        previous=plan.replanned_from,
    )
    diagnostics = replace(
        result.diagnostics,
        compute_time_s=time.perf_counter() - start,
        timings_s=dict(clock.timings_s),
    )
    return replace(result, replanned_from=origin, diagnostics=diagnostics)


def validate(
    plan: Plan,
    time_s: Any,
    com_state: Any,
    horizon: Any,
    *,
    adjust: Any,
) -> tuple[int, ComState, int, tuple[str, ...]]:
    """(stance step k, the state as floats, steps to plan, the adjustment order), or the one
    :class:`ReplanInputError` naming the field that is wrong."""
    k, order = check_request(plan, time_s, horizon, adjust)
    n = len(plan.scenario.steps)
    state = _state(com_state)
    surface = plan.surface
    nxt = step_position(plan, k + 1)
    x_next = (
        plan.steps[nxt].foot_position_world[0] if nxt is not None else plan.scenario.steps[k + 1].x
    )
    if not surface.x_min <= state[0] < x_next:
        raise ReplanInputError(
            f"x = {state[0]:.4f} m is not in the single support of step {k}: the replan needs "
            f"the CoM on the CoM surface (x ≥ {surface.x_min:.4f} m) and behind the next "
            f"foothold (x < {x_next:.4f} m)",
            field="com_state",
            remedy=f"give com_state[0] within [{surface.x_min:.4f}, {x_next:.4f}) m",
        )
    steps_ahead = n - 1 - k if horizon is None else min(int(horizon), n - 1 - k)
    return k, state, steps_ahead, order


def check_request(
    plan: Plan, time_s: Any, horizon: Any, adjust: Any
) -> tuple[int, tuple[str, ...]]:
    """(stance step, adjustment order) of a request's plan, time, horizon and adjustments
    (the state aside), or the one :class:`ReplanInputError` naming the field that is wrong."""
    if plan.method != "exact":
        raise ReplanInputError(
            f"the plan was made with the {plan.method} method; replanning uses the exact "
            "phase curves",
            field="plan",
            remedy="plan with method='exact' (the default) and replan that",
        )
    if plan.scenario.dual_support.enabled and plan.scenario.dual_support.model == "quintic":
        raise ReplanInputError(
            "the plan's transitions are the quintic comparison model, which has no dynamics "
            "to replan",
            field="plan",
            remedy='use dual_support.model = "dynamic" (the default) or instant switches',
        )
    order = _adjust(adjust)
    if horizon is not None and (
        isinstance(horizon, bool) or not isinstance(horizon, int | np.integer) or horizon < 1
    ):
        raise ReplanInputError(
            f"must be a whole number of steps ≥ 1 (or None: to the end of the walk), not "
            f"{horizon!r}",
            field="horizon",
            remedy="horizon=3 plans the next three steps",
        )
    t = _number(time_s, "time_s")
    first, last = plan.start_time_s, plan.duration_s
    if not first <= t <= last:
        raise ReplanInputError(
            f"t = {t:.4f} s is outside the plan, which runs from {first:.4f} to {last:.4f} s",
            field="time_s",
            remedy=f"give a time within [{first:.4f}, {last:.4f}] s",
        )
    k = _stance_step(plan, t)
    n = len(plan.scenario.steps)
    if k == n - 1:
        single = next(ph for ph in plan.phases if isinstance(ph, SinglePhase) and ph.step == k)
        raise ReplanInputError(
            f"t = {t:.4f} s is in the single support of the walk's last step {k} "
            f"({single.start_time_s:.4f}–{single.end_time_s:.4f} s): there is no later "
            "foothold to replan",
            field="time_s",
            remedy=f"replan before {single.start_time_s:.4f} s",
        )
    return k, order


def _adjust(adjust: Any) -> tuple[str, ...]:
    if isinstance(adjust, str) or not isinstance(adjust, Sequence):
        raise ReplanInputError(
            f"must be a sequence of adjustment names, not {adjust!r}",
            field="adjust",
            remedy=f"e.g. adjust={ADJUSTMENTS!r}, or () to keep every planned quantity",
        )
    order = tuple(adjust)
    unknown = [a for a in order if a not in ADJUSTMENTS]
    if unknown or len(set(order)) != len(order):
        what = f"unknown {unknown!r}" if unknown else "a name given twice"
        raise ReplanInputError(
            f"{what} in {list(order)!r}",
            field="adjust",
            remedy=f"use each of {', '.join(ADJUSTMENTS)} at most once, in the order to try",
        )
    return order


def _number(value: Any, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ReplanInputError(f"must be a number, not {value!r}", field=field)
    out = float(value)
    if not math.isfinite(out):
        raise ReplanInputError(f"must be finite, not {out!r}", field=field)
    return out


def _state(com_state: Any) -> ComState:
    names = ("x", "ẋ", "y", "ẏ")
    try:
        values = list(com_state)
    except TypeError:
        values = None
    if values is None or len(values) != 4:
        raise ReplanInputError(
            f"must be the four numbers (x, ẋ, y, ẏ) in m and m/s, not {com_state!r}",
            field="com_state",
            remedy="e.g. com_state=(1.09, 0.62, 0.01, 0.05)",
        )
    out = []
    for name, v in zip(names, values, strict=True):
        if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer):
            raise ReplanInputError(f"{name} must be a number, not {v!r}", field="com_state")
        f = float(v)
        if not math.isfinite(f):
            raise ReplanInputError(f"{name} must be finite, not {f!r}", field="com_state")
        out.append(f)
    if not out[1] > 0.0:
        raise ReplanInputError(
            f"ẋ = {out[1]!r} m/s: replanning needs the CoM moving forward (ẋ > 0)",
            field="com_state",
            remedy="a CoM standing still or moving back is outside what footplan replans",
        )
    return out[0], out[1], out[2], out[3]


def _stance_step(plan: Plan, t: float) -> int:
    """The step whose single support holds t (its ends included); a time inside a dual phase
    is refused, naming the single supports on either side."""
    phases = plan.phases
    # the first phase that does not end before t (phases in time order: a binary search)
    first = phases[int(np.searchsorted(plan.motion.phase_ends_s, t, side="left"))]
    if isinstance(first, SinglePhase) and first.start_time_s <= t <= first.end_time_s:
        return first.step  # (every earlier phase ends before t)
    singles = [ph for ph in phases if isinstance(ph, SinglePhase)]
    for ph in singles:
        if ph.start_time_s <= t <= ph.end_time_s:
            return ph.step
    dual = next(
        ph
        for ph in plan.phases
        if isinstance(ph, DualPhase) and ph.start_time_s < t < ph.end_time_s
    )
    before = next(ph for ph in singles if ph.step == dual.step)
    after = next(ph for ph in singles if ph.step == dual.step + 1)
    raise ReplanInputError(
        f"t = {t:.4f} s is inside the dual-support phase of transition {dual.step} → "
        f"{dual.step + 1} ({dual.start_time_s:.4f}–{dual.end_time_s:.4f} s); replanning "
        "starts from single support, where the measured state lies on one foot's phase curve",
        field="time_s",
        remedy=(
            f"give a time in the single support of step {dual.step} "
            f"({before.start_time_s:.4f}–{before.end_time_s:.4f} s) or of step {dual.step + 1} "
            f"({after.start_time_s:.4f}–{after.end_time_s:.4f} s)"
        ),
    )


def _plan_specs(plan: Plan, k: int, count: int) -> tuple[dict[int, StepSpec], dict[int, float]]:
    """The resolved spec and the foot y of every step the replan may use (k … k+count+1):
    the plan's footholds where it has them, else the scenario's read from the terrain."""
    scenario = plan.scenario
    last = min(k + count + 1, len(scenario.steps) - 1)
    positions = {j: step_position(plan, j) for j in range(k, last + 1)}
    results = {j: plan.steps[i] for j, i in positions.items() if i is not None}
    missing = [j for j in range(k, last + 1) if j not in results]
    resolved = None
    if missing:
        from footplan.planning.footholds import initial_foot_y

        resolved = resolve_footholds(scenario, initial_foot_y(scenario))
    specs: dict[int, StepSpec] = {}
    feet: dict[int, float] = {}
    for j in range(k, last + 1):
        given = scenario.steps[j]
        if j in results:
            r = results[j]
            x, y, z = r.foot_position_world
            specs[j] = StepSpec(  # (a constructor: cheaper than dataclasses.replace)
                x=x,
                z=z,
                apex_velocity=r.apex_velocity,
                y=given.y,
                friction=r.friction,
                normal=r.normal,
                dual_support=given.dual_support,
            )
            feet[j] = y
        else:
            assert resolved is not None
            spec = resolved.steps[j]
            specs[j] = replace(
                spec,
                normal=scenario.normal_of(j) if spec.normal is None else spec.normal,
                friction=scenario.friction_of(j) if spec.friction is None else spec.friction,
            )
            feet[j] = given.y if given.y is not None else float("nan")
    return specs, feet


def _sides(plan: Plan, k: int, count: int) -> tuple[Side, ...]:
    """The sides of steps k … k+count: the plan's where it has the step, else alternating —
    from step 0's side (:func:`footplan.planning.lateral.sides`), or from step k's when the
    plan's differs (only these steps are looked at)."""
    (first,) = alternate_sides(plan.scenario.steps[:1], plan.scenario.lateral)
    other: Side = "right" if first == "left" else "left"
    every = (first, other)  # by the parity of j
    at_k = step_position(plan, k)
    if at_k is not None and plan.steps[at_k].side != every[k % 2]:
        every = (every[1], every[0])  # (sides alternate from step k's)
    out = []
    for j in range(k, k + count + 1):
        i = step_position(plan, j)
        out.append(plan.steps[i].side if i is not None else every[j % 2])
    return tuple(out)


def _replan(
    plan: Plan,
    measured: Measured,
    steps_ahead: int,
    adjust: tuple[str, ...],
    *,
    contacts: bool,
    clock: StageClock,
) -> Plan:
    """The sets of adjustments in turn (none, the first, the first two, …), each through the
    whole replan — sagittal, lateral, schedule and (with ``contacts``) the checks — until one
    gives a plan; :class:`NotRecoverableError` naming what failed for each."""
    k = measured.step
    original, foot_y = _plan_specs(plan, k, steps_ahead)
    specs = tuple(original[j] for j in range(k, k + steps_ahead + 1))
    ctx = Context(plan, measured, original, foot_y)
    dual = clock.run("sagittal", planned_first_duration, ctx, specs) is not None
    failures: list[tuple[tuple[str, ...], InfeasiblePlanError]] = []
    for allowed in escalation(adjust, dual=dual):
        try:
            return _replan_with(ctx, specs, allowed, steps_ahead, contacts=contacts, clock=clock)
        except NotRecoverableError as err:
            if err.reason == "falls_back":
                raise
            failures.append((allowed, err))
        except InfeasiblePlanError as err:
            failures.append((allowed, err))
    only = failures[0][1]
    if len(failures) == 1 and (isinstance(only, NotRecoverableError) or is_check(only)):
        raise only  # nothing else was allowed: its own error says most
    raise not_recoverable(ctx, specs, failures)


def is_check(err: InfeasiblePlanError) -> bool:
    """Whether ``err`` comes from a check of a solved plan (vertical load, friction, swing
    feet, legs, CoM clearance, lateral speed) rather than from the replan's transition."""
    return isinstance(
        err,
        VerticalLoadError
        | FrictionError
        | SwingError
        | LegLengthError
        | TerrainClearanceError
        | LateralSpeedError,
    )


def _replan_with(
    ctx: Context,
    specs: tuple[StepSpec, ...],
    allowed: tuple[str, ...],
    steps_ahead: int,
    *,
    contacts: bool,
    clock: StageClock,
) -> Plan:
    """One set of allowed adjustments: sagittal, lateral (on terrain that varies with y,
    repeated until the footholds settle), then the plan's records and checks."""
    plan, measured = ctx.plan, ctx.measured
    k = measured.step
    scenario = plan.scenario
    sides = _sides(plan, k, steps_ahead)
    given_y = tuple(scenario.steps[j].y for j in range(k, k + steps_ahead + 1))
    terrain = scenario.terrain
    follows = terrain is not None and terrain.depends_on_y
    iterations = 0
    while True:
        iterations += 1
        sagittal = clock.run("sagittal", replan_sagittal, ctx, specs, allowed)
        lateral = clock.run(
            "lateral",
            replan_lateral,
            sagittal,
            sides=sides,
            given_y=given_y,
            foot_y=ctx.foot_y[k],
            measured=(measured.y, measured.velocity_y),
            settings=scenario.lateral,
            capture_point=partial(capture_point, ctx, specs[0]),  # (for an error only)
        )
        if not follows:
            break
        moved = _on_terrain(ctx, sagittal, lateral)
        gap = max(
            abs((a.z or 0.0) - (b.z or 0.0)) for a, b in zip(moved, sagittal.specs, strict=True)
        )
        ctx.foot_y = {**ctx.foot_y, **{k + i: y for i, y in enumerate(lateral.foot_y)}}
        if gap <= FOOTHOLD_TOLERANCE_M:
            break
        if iterations >= MAX_FOOTHOLD_ITERATIONS:
            raise InfeasiblePlanError(
                f"step {k}: the replanned footholds read from the terrain did not settle in "
                f"{MAX_FOOTHOLD_ITERATIONS} rounds (last change {gap:.2e} m)",
                step=k,
                remedy="give the lateral position y or the height z of the steps ahead",
            )
        # every later foot keeps its x (the next one its adjusted x) at the new y
        specs = (
            specs[0],
            *(
                replace(s, z=m.z, normal=m.normal, friction=m.friction)
                for s, m in zip(specs[1:], moved[1:], strict=True)
            ),
        )
    return clock.run(
        "assemble",
        _assemble,
        plan,
        measured,
        sagittal,
        lateral,
        sides=sides,
        contacts=contacts,
        clock=clock,
        iterations=iterations,
    )


def _on_terrain(
    ctx: Context, sagittal: SagittalReplan, lateral: LateralReplan
) -> tuple[StepSpec, ...]:
    """The replan's specs with heights, normals and friction read from the terrain at the
    solved y, for the feet that stand on it (not the stance foot)."""
    scenario = ctx.scenario
    terrain = scenario.terrain
    assert terrain is not None
    k = sagittal.first
    xs = np.array([s.x for s in sagittal.specs])
    heights, normals, mus = terrain.contact(xs, np.asarray(lateral.foot_y))
    out = [sagittal.specs[0]]
    for i, spec in enumerate(sagittal.specs[1:], start=1):
        if not ctx.on_terrain(k + i):
            out.append(spec)
            continue
        n, mu = normals[i], mus[i]
        out.append(
            replace(
                spec,
                z=float(heights[i]),
                normal=(float(n[0]), float(n[1]), float(n[2])),
                friction=scenario.friction if mu is None else float(mu),
            )
        )
    return tuple(out)


def _assemble(
    plan: Plan,
    measured: Measured,
    sagittal: SagittalReplan,
    lateral: LateralReplan,
    *,
    sides: tuple[Side, ...],
    contacts: bool,
    clock: StageClock,
    iterations: int,
) -> Plan:
    """The replanned plan's records (steps, motion, swings, contact checks, transitions,
    diagnostics), and its scenario with the adjusted steps."""
    scenario = _adjusted_scenario(plan.scenario, sagittal)
    steps = replanned_steps(plan, sagittal, lateral, sides=sides, measured=measured)
    motion = replanned_motion(plan, sagittal, lateral, steps, measured=measured)
    checks = ContactChecks.skipped()
    if contacts:
        swings = clock.run(
            "swings", replanned_swings, plan, motion, steps, scenario, time_s=measured.time_s
        )
        motion = replace(motion, swings=swings)
        checks = clock.run("contacts", check_contacts, motion, scenario.com_surface)
    friction: FrictionSummary = checks.friction
    transitions = transition_results(sagittal, lateral, steps, motion, friction=friction)
    load = checks.load
    diagnostics = PlanDiagnostics(
        method="exact",
        time_step_s=None,
        compute_time_s=0.0,
        timings_s={},
        vertical_velocity_jumps=velocity_jumps(motion),
        max_lateral_apex_speed=max(abs(s.apex_com_velocity_y) for s in steps[1:]),  # (new ones)
        **friction_diagnostics(friction),
        leg_length_range=checks.leg_length_range,
        min_com_terrain_clearance=checks.min_com_terrain_clearance,
        blend_widths=motion.surface.widths,
        min_load=load.min_load,
        min_load_time_s=load.min_time_s,
        min_load_step=load.min_step,
        max_load=load.max_load,
        max_load_time_s=load.max_time_s,
        max_load_step=load.max_step,
        foothold_iterations=iterations,
    )
    # the steps before the stance step, and their transitions, as the plan had them: every
    # step's index stays its position (the motion starts at the measured instant)
    k = sagittal.first
    at_k = step_position(plan, k)
    past = range(k) if at_k == k else [i for i, s in enumerate(plan.steps) if s.index < k]
    return Plan(
        scenario=scenario,
        steps=tuple(plan.steps[i] for i in past) + steps,
        transitions=tuple(t for t in plan.transitions if t.from_step < k) + transitions,
        diagnostics=diagnostics,
        motion=motion,
        stances=tuple(plan.stances[i] for i in past) + sagittal.stances,
        adjustments=sagittal.adjustments + lateral.adjustments,
    )


def _adjusted_scenario(scenario: Scenario, sagittal: SagittalReplan) -> Scenario:
    """The scenario with the adjusted next step (x, apex speed; z when it was given; the
    shortened dual phase into it)."""
    if not sagittal.adjustments:
        return scenario
    k = sagittal.first
    steps = list(scenario.steps)
    for a in sagittal.adjustments:
        given = steps[a.step]
        if a.kind == "step_x":
            steps[a.step] = replace(given, x=a.to_value)
        elif a.kind == "step_z" and given.z is not None:
            steps[a.step] = replace(given, z=a.to_value)
        elif a.kind == "apex_velocity":
            steps[a.step] = replace(given, apex_velocity=a.to_value)
    timing = [a for a in sagittal.adjustments if a.kind == "timing"]
    if timing:
        from footplan.scenario.model import DualSupportOverride

        value = timing[0].to_value
        override = (
            DualSupportOverride(enabled=False)
            if value == 0.0
            else DualSupportOverride(duration_s=value)
        )
        steps[k + 1] = replace(steps[k + 1], dual_support=override)
    return replace(scenario, steps=tuple(steps))
