"""The planner: scenario → surface → phase curves → hand-overs → lateral solve → :class:`Plan`.

Stages (SPEC §3–7):

1. Build the CoM surface and check it covers every foothold.
2. For each pair of steps, the forward phase curve of foot k from apex k and the backward curve
   of foot k+1 from apex k+1, exactly (``method="exact"``) or with the paper's
   constant-acceleration scheme (``method="paper"``, Eqs. 15–16, step ``time_step``), and the
   instant switch where they cross (:mod:`footplan.planning.transition`).
3. Where dual support is enabled, the dual phase that joins the two curves
   (:mod:`footplan.planning.dual_transition`); apex times follow.
4. The single-support motion of every foot between its hand-overs.
5. The lateral foot placements and checks (:mod:`footplan.planning.lateral`).
6. The contact schedule (phases), the quintic comparison blend if asked for, and the friction
   check of every contact force (:mod:`footplan.contact.friction`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from footplan.contact.friction import FrictionSummary, check_friction, check_samples
from footplan.contact.legs import check_com_clearance, check_legs
from footplan.dynamics.exact_curve import ExactCurve, build_exact_curve, join_exact_curves
from footplan.dynamics.moving_pivot import CHEBYSHEV_ORDER, BasisCache, prepare_caches
from footplan.dynamics.paper_curve import PaperCurve, integrate_paper_curve, join_paper_curves
from footplan.dynamics.stance_motion import StanceMotion
from footplan.dynamics.surface import PiecewiseLinearSurface, build_surface
from footplan.errors import InfeasiblePlanError, ScenarioError, SurfaceCoverageError
from footplan.motion.kinematics import kinematics_at
from footplan.motion.schedule import DualPhase, Phase, SinglePhase
from footplan.planning.dual_transition import DualSwitch, solve_dual_transitions
from footplan.planning.footholds import foothold_gap, initial_foot_y, resolve_footholds
from footplan.planning.lateral import Handover, LateralSolution, sides, solve_lateral
from footplan.planning.quintic_blend import blend_transitions
from footplan.planning.swing import Swing, plan_swings
from footplan.planning.transition import Switch, find_switch_exact, find_switch_paper
from footplan.results.records import (
    DualSupportResult,
    Plan,
    PlanDiagnostics,
    QuinticResult,
    StepResult,
    TransitionResult,
    VelocityJump,
)
from footplan.scenario.model import Scenario

METHODS = ("exact", "paper")
DEFAULT_TIME_STEP = 1e-4
MAX_FOOTHOLD_ITERATIONS = 60
FOOTHOLD_TOLERANCE_M = 1e-12


@dataclass(frozen=True)
class _Handover:
    """Where foot k's single support ends (τ after apex k, x, ẋ) and foot k+1's begins
    (τ before apex k+1, x, ẋ); ``dual`` is the phase between them (``None``: instant)."""

    out_time: float
    out_x: float
    out_velocity: float
    in_time: float
    in_x: float
    in_velocity: float
    dual: DualSwitch | None


def plan(
    scenario: Scenario,
    method: str = "exact",
    time_step: float = DEFAULT_TIME_STEP,
    *,
    contacts: bool = True,
) -> Plan:
    """Plan the walk of ``scenario``.

    ``method="exact"`` (default) uses the closed forms of SPEC §3 on every surface segment;
    ``method="paper"`` the paper's time stepping with ε = ``time_step`` seconds. Dual-support
    phases, when enabled, are integrated by Chebyshev collocation in both cases.

    ``contacts=False`` stops after the core solve — footholds, hand-over times, CoM motion and
    the lateral placement, with their checks — for fast replanning: no swing feet, and no
    friction, leg-length or terrain-clearance checks (``sample()`` still derives the contact
    forces from the motion, unchecked).

    Raises :class:`InfeasiblePlanError` (a subclass naming the step, with a remedy) when no
    motion satisfies the scenario.
    """
    if method not in METHODS:
        raise ScenarioError(
            f"unknown method {method!r}", location="method", remedy="use 'exact' or 'paper'"
        )
    if method == "paper" and not 1e-7 <= time_step <= 0.05:
        raise ScenarioError(
            f"time step {time_step!r} s is outside [1e-7, 0.05] s",
            location="time_step",
            remedy="the paper used 1e-4 s",
        )
    try:
        with np.errstate(over="raise", invalid="raise", divide="raise"):
            return _plan_with_terrain(scenario, method, time_step, contacts)
    except (ArithmeticError, ValueError, FloatingPointError, np.linalg.LinAlgError) as err:
        raise InfeasiblePlanError(
            f"the dynamics of this scenario cannot be integrated in floating point "
            f"({type(err).__name__}: {err}); its numbers are outside the range of a walk",
            step=None,
            remedy="check the units and magnitudes of step lengths, heights and apex velocities",
        ) from None


def _plan_with_terrain(scenario: Scenario, method: str, time_step: float, contacts: bool) -> Plan:
    if scenario.terrain is None:
        return _plan_resolved(scenario, method, time_step, contacts)
    t_start = time.perf_counter()
    foot_y = initial_foot_y(scenario)
    for iteration in range(1, MAX_FOOTHOLD_ITERATIONS + 1):
        resolved = resolve_footholds(scenario, foot_y)
        result = _plan_resolved(resolved, method, time_step, contacts)
        foot_y = [s.foot_position_world[1] for s in result.steps]
        # heights, normals and friction that do not vary with y are right at the first pass
        gap = foothold_gap(resolved, scenario, foot_y) if scenario.terrain.depends_on_y else 0.0
        if gap <= FOOTHOLD_TOLERANCE_M:
            diagnostics = replace(
                result.diagnostics,
                foothold_iterations=iteration,
                compute_time_s=time.perf_counter() - t_start,
            )
            return replace(result, diagnostics=diagnostics)
    raise InfeasiblePlanError(
        f"the footholds read from the terrain at the solved lateral positions did not settle in "
        f"{MAX_FOOTHOLD_ITERATIONS} plans (last change {gap:.2e} m)",
        step=None,
        remedy="give the lateral position y or the height z of the steps on steep lateral terrain",
    )


def _plan_resolved(scenario: Scenario, method: str, time_step: float, contacts: bool) -> Plan:
    """Plan a scenario whose footholds all have their z (see :func:`plan`)."""
    t_start = time.perf_counter()
    timings: dict[str, float] = {}
    steps = scenario.steps
    n = len(steps)
    surface = build_surface(scenario.com_surface, steps)
    _check_coverage(surface, scenario)

    # stage 2: phase curves and instant switches
    tic = time.perf_counter()
    curves: list[tuple[StanceMotion, StanceMotion]] = []
    switches: list[Switch] = []
    for k in range(n - 1):
        fwd, bwd, sw = _curves_and_switch(surface, scenario, k, method, time_step)
        curves.append((fwd, bwd))
        switches.append(sw)
    timings["transitions"] = time.perf_counter() - tic

    # stage 3: dual-support phases where enabled (the dynamic model)
    tic = time.perf_counter()
    caches = [_dual_cache(surface, scenario, k, switches[k]) for k in range(n - 1)]
    dual_steps = [k for k in range(n - 1) if caches[k] is not None]
    prepare_caches([c for c in caches if c is not None])
    solved = solve_dual_transitions(
        [(curves[k][0], curves[k][1], switches[k], caches[k]) for k in dual_steps]  # type: ignore[misc]
    )
    duals: dict[int, DualSwitch] = dict(zip(dual_steps, solved, strict=True))
    handovers = [_handover(curves[k][1], switches[k], duals.get(k)) for k in range(n - 1)]
    timings["dual_support"] = time.perf_counter() - tic
    apex_times = [0.0]
    for h in handovers:
        dual = h.dual.duration if h.dual else 0.0
        apex_times.append(apex_times[-1] + h.out_time + dual + h.in_time)

    # stage 4: the single-support motion of every foot between its hand-overs
    tic = time.perf_counter()
    stances = [_stance(k, method, curves, handovers) for k in range(n)]
    timings["stances"] = time.perf_counter() - tic

    # stage 5: lateral placement
    tic = time.perf_counter()
    step_sides = sides(steps, scenario.lateral)
    lateral = solve_lateral(
        steps,
        stances,
        [Handover(h.out_time, -h.in_time, h.dual.motion if h.dual else None) for h in handovers],
        scenario.lateral,
        step_sides,
        apex_times,
    )
    timings["lateral"] = time.perf_counter() - tic

    step_results = tuple(
        StepResult(
            index=k,
            side=step_sides[k],
            foot_position_world=(st.x, lateral.steps[k].foot_y, st.foot_z),
            y_solved=lateral.steps[k].solved,
            apex_time_s=apex_times[k],
            apex_velocity=st.apex_velocity,
            apex_com_position=(st.x, lateral.steps[k].apex_com_y, surface.height(st.x)),
            apex_com_velocity_y=lateral.steps[k].apex_com_vy,
            step_width=lateral.steps[k].step_width,
            stance_start_time_s=apex_times[k] - handovers[k - 1].in_time if k else 0.0,
            stance_end_time_s=apex_times[k] + handovers[k].out_time if k < n - 1 else apex_times[k],
            peak_com_speed_y=lateral.steps[k].peak_com_speed_y,
        )
        for k, st in enumerate(steps)
    )

    # stage 6: phases, comparison blend, swings, friction and leg checks
    tic = time.perf_counter()
    phases = _phases(step_results, stances, handovers, lateral)
    draft = Plan(
        scenario,
        surface,
        step_results,
        (),
        _diagnostics(method, time_step, 0.0, timings, (), lateral, 0.0),
        tuple(stances),
        tuple(phases),
    )
    phases, quintic = blend_transitions(draft, switches)
    step_results = _with_contacts(step_results, handovers, quintic)
    draft = Plan(
        scenario, surface, step_results, (), draft.diagnostics, tuple(stances), tuple(phases)
    )
    if not contacts:
        return _finish(
            draft,
            switches,
            handovers,
            lateral,
            FrictionSummary(float("nan")),
            quintic,
            (),
            (float("nan"), float("nan")),
            float("nan"),
            t_start,
            timings,
            method,
            time_step,
        )
    swings = plan_swings(
        [s.foot_position_world for s in step_results],
        step_sides,
        [s.contact_start_time_s for s in step_results],
        [s.contact_end_time_s for s in step_results],
        step_results[-1].apex_time_s,
        scenario.terrain,
        scenario.swing,
    )
    draft = replace(draft, swings=swings)
    timings["swings"] = time.perf_counter() - tic
    tic = time.perf_counter()
    checked = check_samples(draft)
    friction = check_friction(draft, checked)
    legs = check_legs(draft, checked)
    clearance = check_com_clearance(draft, checked)
    timings["contact_forces"] = time.perf_counter() - tic
    return _finish(
        draft,
        switches,
        handovers,
        lateral,
        friction,
        quintic,
        swings,
        legs,
        clearance,
        t_start,
        timings,
        method,
        time_step,
    )


def _finish(
    draft: Plan,
    switches: list[Switch],
    handovers: list[_Handover],
    lateral: LateralSolution,
    friction: FrictionSummary,
    quintic: dict[int, QuinticResult],
    swings: tuple[Swing, ...],
    legs: tuple[float, float],
    clearance: float,
    t_start: float,
    timings: dict[str, float],
    method: str,
    time_step: float,
) -> Plan:
    """Assemble the transition results and diagnostics of a solved plan."""
    n = len(draft.steps)
    transitions = tuple(
        _transition_result(draft, k, switches[k], handovers[k], lateral, friction, quintic.get(k))
        for k in range(n - 1)
    )
    jumps = _velocity_jumps(draft.surface, list(draft.stances), draft.steps)
    diagnostics = _diagnostics(
        method,
        time_step,
        time.perf_counter() - t_start,
        timings,
        jumps,
        lateral,
        friction.min_margin,
    )
    diagnostics = replace(diagnostics, leg_length_range=legs, min_com_terrain_clearance=clearance)
    return replace(draft, transitions=transitions, diagnostics=diagnostics, swings=swings)


def _with_contacts(
    steps: tuple[StepResult, ...], handovers: list[_Handover], quintic: dict[int, QuinticResult]
) -> tuple[StepResult, ...]:
    """Contact intervals: a foot touches from the start of the hand-over onto it (dual phase
    or blend window, else the switch) to the end of the hand-over off it."""
    out = []
    last = len(steps) - 1
    for k, st in enumerate(steps):
        if k == 0:
            start = 0.0
        elif handovers[k - 1].dual is not None:
            start = steps[k - 1].stance_end_time_s
        elif k - 1 in quintic:
            start = quintic[k - 1].window_start_s
        else:
            start = st.stance_start_time_s
        if k == last:
            end = st.apex_time_s
        elif handovers[k].dual is not None:
            end = steps[k + 1].stance_start_time_s
        elif k in quintic:
            end = quintic[k].window_end_s
        else:
            end = st.stance_end_time_s
        out.append(replace(st, contact_start_time_s=start, contact_end_time_s=end))
    return tuple(out)


def _diagnostics(
    method: str,
    time_step: float,
    compute: float,
    timings: dict[str, float],
    jumps: tuple[VelocityJump, ...],
    lateral: LateralSolution,
    min_margin: float,
) -> PlanDiagnostics:
    return PlanDiagnostics(
        method=method,
        time_step_s=time_step if method == "paper" else None,
        compute_time_s=compute,
        timings_s=dict(timings),
        vertical_velocity_jumps=jumps,
        max_lateral_apex_speed=max(abs(s.apex_com_vy) for s in lateral.steps[1:]),
        min_friction_margin=min_margin,
    )


def _curves_and_switch(
    surface: PiecewiseLinearSurface, scenario: Scenario, k: int, method: str, time_step: float
) -> tuple[StanceMotion, StanceMotion, Switch]:
    a, b = scenario.steps[k], scenario.steps[k + 1]
    if method == "exact":
        fwd, bwd = _exact_pair(surface, scenario, k)
        return fwd, bwd, find_switch_exact(fwd, bwd, step=k, next_apex_velocity=b.apex_velocity)
    common = {"gravity": scenario.gravity, "time_step": time_step}
    pf = integrate_paper_curve(
        surface,
        step=k,
        foot_x=a.x,
        foot_z=a.foot_z,
        anchor_x=a.x,
        anchor_velocity=a.apex_velocity,
        x_limit=b.x,
        **common,
    )
    pb = integrate_paper_curve(
        surface,
        step=k + 1,
        foot_x=b.x,
        foot_z=b.foot_z,
        anchor_x=b.x,
        anchor_velocity=b.apex_velocity,
        x_limit=a.x,
        **common,
    )
    sw = find_switch_paper(pf, pb, a.x, b.x)
    if sw is None:
        raise _paper_no_crossing(surface, scenario, k, time_step)
    return pf, pb, sw


def _dual_cache(
    surface: PiecewiseLinearSurface, scenario: Scenario, k: int, sw: Switch
) -> BasisCache | None:
    """The dual phase of transition k (length, feet), or ``None`` without a dynamic phase."""
    settings = scenario.dual_support_of(k)
    if not settings.enabled or settings.model != "dynamic":
        return None
    duration = settings.duration_s
    if duration is None:
        duration = settings.fraction * (sw.time_after_apex + sw.time_before_apex)
    a, b = scenario.steps[k], scenario.steps[k + 1]
    return BasisCache(
        surface, duration, (a.x, 0.0, a.foot_z), (b.x, 0.0, b.foot_z), scenario.gravity, k
    )


def _handover(backward: StanceMotion, sw: Switch, ds: DualSwitch | None) -> _Handover:
    """The hand-over of a transition: its dual phase's ends, or the instant switch."""
    if ds is None:
        return _Handover(
            sw.time_after_apex, sw.x, sw.velocity, sw.time_before_apex, sw.x, sw.velocity, None
        )
    return _Handover(
        ds.start_after_apex,
        ds.start_x,
        ds.start_velocity,
        ds.end_before_apex,
        ds.end_x,
        backward.velocity_at(ds.end_x),
        ds,
    )


def _stance(
    k: int,
    method: str,
    curves: list[tuple[StanceMotion, StanceMotion]],
    handovers: list[_Handover],
) -> StanceMotion:
    """Foot k's single support: from hand-over k−1 (on the curve through apex k from behind)
    to hand-over k (on the curve leaving apex k)."""
    h_in = handovers[k - 1] if k > 0 else None
    h_out = handovers[k] if k < len(handovers) else None
    if method == "exact":
        left_e = right_e = None
        if h_in is not None:
            c = curves[k - 1][1]
            assert isinstance(c, ExactCurve)
            left_e = c.restricted(h_in.in_x, c.foot_x)
        if h_out is not None:
            c = curves[k][0]
            assert isinstance(c, ExactCurve)
            right_e = c.restricted(c.foot_x, h_out.out_x)
        if left_e is not None and right_e is not None:
            return join_exact_curves(left_e, right_e)
        out_e = left_e if left_e is not None else right_e
        assert out_e is not None
        return out_e
    left_p = right_p = None
    if h_in is not None:
        c = curves[k - 1][1]
        assert isinstance(c, PaperCurve)
        apex_v = float(c.velocity[-1])
        left_p = c.cut(-h_in.in_time, 0.0, h_in.in_x, c.x_high, h_in.in_velocity, apex_v)
    if h_out is not None:
        c = curves[k][0]
        assert isinstance(c, PaperCurve)
        apex_v = float(c.velocity[0])
        right_p = c.cut(0.0, h_out.out_time, c.x_low, h_out.out_x, apex_v, h_out.out_velocity)
    if left_p is not None and right_p is not None:
        return join_paper_curves(left_p, right_p)
    out_p = left_p if left_p is not None else right_p
    assert out_p is not None
    return out_p


def _phases(
    steps: tuple[StepResult, ...],
    stances: list[StanceMotion],
    handovers: list[_Handover],
    lateral: LateralSolution,
) -> list[Phase]:
    phases: list[Phase] = []
    for k, st in enumerate(steps):
        foot_y = st.foot_position_world[1]
        if k == 0:
            lat = (lateral.steps[0].apex_com_y - foot_y, lateral.steps[0].apex_com_vy, 0.0)
        else:
            y_in, vy_in = lateral.in_state[k - 1]
            lat = (y_in - foot_y, vy_in, -handovers[k - 1].in_time)
        phases.append(
            SinglePhase(
                k,
                st.stance_start_time_s,
                st.stance_end_time_s,
                st.apex_time_s,
                stances[k],
                foot_y,
                lat,
            )
        )
        if k < len(handovers) and handovers[k].dual is not None:
            ds = handovers[k].dual
            assert ds is not None
            start = st.stance_end_time_s
            phases.append(
                DualPhase(
                    k,
                    start,
                    start + ds.duration,
                    ds.motion,
                    foot_y,
                    steps[k + 1].foot_position_world[1],
                    lateral.out_state[k],
                )
            )
    return phases


def _transition_result(
    plan_: Plan,
    k: int,
    sw: Switch,
    h: _Handover,
    lateral: LateralSolution,
    friction: FrictionSummary,
    quintic: QuinticResult | None,
) -> TransitionResult:
    a, b = plan_.steps[k], plan_.steps[k + 1]
    dual = None
    peak = max(h.out_velocity, h.in_velocity)
    if h.dual is None:
        t_sw = a.apex_time_s + sw.time_after_apex
        y_sw, vy_sw = lateral.out_state[k]
        state = (sw.x, sw.velocity, y_sw, vy_sw)
    else:
        t0 = a.stance_end_time_s
        t_sw = t0 + 0.5 * h.dual.duration
        y0, vy0 = lateral.out_state[k]
        _, (x, vx, _, y, vy, _) = h.dual.motion.node_kinematics(
            y0, vy0, a.foot_position_world[1], b.foot_position_world[1]
        )
        mid = CHEBYSHEV_ORDER // 2  # u = 1/2 is a node for an even order
        state = (float(x[mid]), float(vx[mid]), float(y[mid]), float(vy[mid]))
        peak = max(peak, float(np.max(vx)))
        dual = DualSupportResult(
            start_time_s=t0,
            end_time_s=t0 + h.dual.duration,
            start_x=h.dual.start_x,
            end_x=h.dual.end_x,
            min_friction_margin=friction.dual_min_margin.get(k, float("nan")),
            max_internal_force=friction.dual_max_internal.get(k, 0.0),
        )
    if quintic is not None:
        _, q_vel, _ = kinematics_at(
            plan_, np.linspace(quintic.window_start_s, quintic.window_end_s, 65)
        )
        peak = max(peak, float(np.max(q_vel[:, 0])))
    z_sw = plan_.surface.height(state[0])
    return TransitionResult(
        from_step=k,
        to_step=k + 1,
        switch_x=state[0],
        switch_time_s=t_sw,
        switch_velocity=state[1],
        switch_com_position=(state[0], state[2], z_sw),
        switch_com_velocity_y=state[3],
        duration_s=b.apex_time_s - a.apex_time_s,
        peak_velocity=peak,
        instant_switch_velocity=sw.velocity,
        dual_support=dual,
        quintic=quintic,
    )


def _check_coverage(surface: PiecewiseLinearSurface, scenario: Scenario) -> None:
    for k, st in enumerate(scenario.steps):
        if not surface.covers(st.x, st.x):
            lo, hi = scenario.steps[0].x, scenario.steps[-1].x
            raise SurfaceCoverageError(
                f"step {k}: the CoM surface covers x in [{surface.x_min:.4f}, "
                f"{surface.x_max:.4f}] m but foothold {k} is at x = {st.x:.4f} m",
                step=k,
                remedy=(
                    f"extend com_surface.points to cover x in [{lo:.4f}, {hi:.4f}] m "
                    f"(first point x <= {lo:.4f}, last point x >= {hi:.4f})"
                ),
            )


def _exact_pair(
    surface: PiecewiseLinearSurface, scenario: Scenario, k: int
) -> tuple[ExactCurve, ExactCurve]:
    """Forward curve of foot k from apex k and backward curve of foot k+1 from apex k+1."""
    a, b = scenario.steps[k], scenario.steps[k + 1]
    g = scenario.gravity
    fwd = build_exact_curve(
        surface,
        step=k,
        foot_x=a.x,
        foot_z=a.foot_z,
        gravity=g,
        anchor_x=a.x,
        anchor_velocity=a.apex_velocity,
        x_low=a.x,
        x_high=b.x,
    )
    bwd = build_exact_curve(
        surface,
        step=k + 1,
        foot_x=b.x,
        foot_z=b.foot_z,
        gravity=g,
        anchor_x=b.x,
        anchor_velocity=b.apex_velocity,
        x_low=a.x,
        x_high=b.x,
    )
    return fwd, bwd


def _paper_no_crossing(
    surface: PiecewiseLinearSurface, scenario: Scenario, k: int, time_step: float
) -> InfeasiblePlanError:
    """Explain a paper-method failure with the exact curves (and their computed remedy)."""
    fwd, bwd = _exact_pair(surface, scenario, k)
    v_next = scenario.steps[k + 1].apex_velocity
    try:
        find_switch_exact(fwd, bwd, step=k, next_apex_velocity=v_next)
    except InfeasiblePlanError as err:
        return err
    return InfeasiblePlanError(
        f"transition {k} → {k + 1}: with the paper method at ε = {time_step:g} s the sampled "
        "phase curves do not cross, although the exact curves do (a marginal transition)",
        step=k,
        remedy="use a smaller --time-step or --method exact",
    )


def _velocity_jumps(
    surface: PiecewiseLinearSurface,
    stances: list[StanceMotion],
    steps: tuple[StepResult, ...],
) -> tuple[VelocityJump, ...]:
    """ż jump (a_right − a_left)·ẋ at every surface kink the CoM crosses (SPEC §3).

    Stances are ordered in x and so are kinks: one merged sweep, linear in their number.
    """
    jumps = []
    k = 0
    last = len(stances) - 1
    xs = surface.breakpoints_x
    for i in range(1, len(xs) - 1):
        xb = xs[i]
        while k < last and xb >= stances[k].x_high:
            k += 1
        stance = stances[k]
        if not stance.x_low <= xb <= stance.x_high:
            continue
        v = stance.velocity_at(xb)
        jump = (surface.segment(i).slope - surface.segment(i - 1).slope) * v
        jumps.append(VelocityJump(k, steps[k].apex_time_s + stance.time_at(xb), xb, jump))
    return tuple(jumps)
