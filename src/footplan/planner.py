"""The planner: scenario → surface → phase curves → switches → lateral solve → :class:`Plan`.

Stages (SPEC §3–5, §7):

1. Build the CoM surface and check it covers every foothold.
2. For each pair of steps, the forward phase curve of foot k from apex k and the backward curve
   of foot k+1 from apex k+1, exactly (``method="exact"``) or with the paper's
   constant-acceleration scheme (``method="paper"``, Eqs. 15–16, step ``time_step``).
3. The switch where they cross; apex times t_{k+1} = t_k + τ_out,k + τ_in,k.
4. The stance motion of every foot between its two switches.
5. The lateral foot placements and checks of SPEC §7.
"""

from __future__ import annotations

import time
from typing import Literal

from footplan.errors import FootplanError, InfeasiblePlanError, ScenarioError, SurfaceCoverageError
from footplan.exact_curve import ExactCurve, build_exact_curve, join_exact_curves
from footplan.lateral import sides, solve_lateral
from footplan.paper_curve import PaperCurve, integrate_paper_curve, join_paper_curves
from footplan.result import (
    Plan,
    PlanDiagnostics,
    StepResult,
    TransitionResult,
    VelocityJump,
)
from footplan.scenario import Scenario
from footplan.stance import StanceMotion
from footplan.surface import PiecewiseLinearSurface, build_surface
from footplan.transition import Switch, find_switch_exact, find_switch_paper

Method = Literal["exact", "paper"]
METHODS = ("exact", "paper")
DEFAULT_TIME_STEP = 1e-4


def plan(scenario: Scenario, method: str = "exact", time_step: float = DEFAULT_TIME_STEP) -> Plan:
    """Plan the walk of ``scenario``.

    ``method="exact"`` (default) uses the closed forms of SPEC §3 on every surface segment;
    ``method="paper"`` the paper's time stepping with ε = ``time_step`` seconds.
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
    if scenario.dual_support.enabled:
        raise FootplanError(
            "dual support is not available yet in this version of footplan",
            remedy="set [dual_support] enabled = false",
        )
    t_start = time.perf_counter()
    timings: dict[str, float] = {}
    steps = scenario.steps
    g = scenario.gravity
    surface = build_surface(scenario.com_surface, steps)
    _check_coverage(surface, scenario)

    # stages 2–3: phase curves and switches
    tic = time.perf_counter()
    switches: list[Switch] = []
    exact_parts: list[tuple[ExactCurve, ExactCurve]] = []
    paper_parts: list[tuple[PaperCurve, PaperCurve]] = []
    for k in range(len(steps) - 1):
        a, b = steps[k], steps[k + 1]
        if method == "exact":
            fwd, bwd = _exact_pair(surface, scenario, k)
            switches.append(find_switch_exact(fwd, bwd, step=k, next_apex_velocity=b.apex_velocity))
            exact_parts.append((fwd, bwd))
        else:
            common = {"gravity": g, "time_step": time_step}
            pf = integrate_paper_curve(
                surface, step=k, foot_x=a.x, foot_z=a.z, anchor_x=a.x,
                anchor_velocity=a.apex_velocity, x_limit=b.x, **common,
            )  # fmt: skip
            pb = integrate_paper_curve(
                surface, step=k + 1, foot_x=b.x, foot_z=b.z, anchor_x=b.x,
                anchor_velocity=b.apex_velocity, x_limit=a.x, **common,
            )  # fmt: skip
            sw = find_switch_paper(pf, pb, a.x, b.x)
            if sw is None:
                raise _paper_no_crossing(surface, scenario, k, time_step)
            switches.append(sw)
            paper_parts.append((pf, pb))
    timings["transitions"] = time.perf_counter() - tic

    apex_times = [0.0]
    for sw in switches:
        apex_times.append(apex_times[-1] + sw.time_after_apex + sw.time_before_apex)

    # stage 4: the stance motion of every foot between its switches
    tic = time.perf_counter()
    stances: list[StanceMotion] = []
    for k, st in enumerate(steps):
        sw_in = switches[k - 1] if k > 0 else None
        sw_out = switches[k] if k < len(switches) else None
        if method == "exact":
            stances.append(_exact_stance(k, exact_parts, sw_in, sw_out))
        else:
            stances.append(_paper_stance(k, paper_parts, sw_in, sw_out, st.x, st.apex_velocity))
    timings["stances"] = time.perf_counter() - tic

    # stage 5: lateral placement
    tic = time.perf_counter()
    step_sides = sides(steps, scenario.lateral)
    switch_times = [(sw.time_after_apex, -sw.time_before_apex) for sw in switches]
    lateral = solve_lateral(steps, stances, switch_times, scenario.lateral, step_sides, apex_times)
    timings["lateral"] = time.perf_counter() - tic

    step_results = tuple(
        StepResult(
            index=k,
            side=step_sides[k],
            foot_position_world=(st.x, lateral.steps[k].foot_y, st.z),
            y_solved=lateral.steps[k].solved,
            apex_time_s=apex_times[k],
            apex_velocity=st.apex_velocity,
            apex_com_position=(st.x, lateral.steps[k].apex_com_y, surface.height(st.x)),
            apex_com_velocity_y=lateral.steps[k].apex_com_vy,
            step_width=lateral.steps[k].step_width,
            stance_start_time_s=apex_times[k] - switches[k - 1].time_before_apex if k else 0.0,
            stance_end_time_s=(
                apex_times[k] + switches[k].time_after_apex if k < len(switches) else apex_times[k]
            ),
            peak_com_speed_y=lateral.steps[k].peak_com_speed_y,
        )
        for k, st in enumerate(steps)
    )
    transitions = tuple(
        TransitionResult(
            from_step=k,
            to_step=k + 1,
            switch_x=sw.x,
            switch_time_s=apex_times[k] + sw.time_after_apex,
            switch_velocity=sw.velocity,
            switch_com_position=(sw.x, lateral.switch_com_y[k], surface.height(sw.x)),
            switch_com_velocity_y=lateral.switch_com_vy[k],
            duration_s=sw.time_after_apex + sw.time_before_apex,
        )
        for k, sw in enumerate(switches)
    )
    lateral_start = tuple(
        (lateral.steps[0].apex_com_y - lateral.steps[0].foot_y, lateral.steps[0].apex_com_vy, 0.0)
        if k == 0
        else (
            lateral.switch_com_y[k - 1] - lateral.steps[k].foot_y,
            lateral.switch_com_vy[k - 1],
            -switches[k - 1].time_before_apex,
        )
        for k in range(len(steps))
    )
    jumps = _velocity_jumps(surface, stances, step_results)
    compute = time.perf_counter() - t_start
    diagnostics = PlanDiagnostics(
        method=method,
        time_step_s=time_step if method == "paper" else None,
        compute_time_s=compute,
        timings_s=timings,
        vertical_velocity_jumps=jumps,
        max_lateral_apex_speed=max(abs(s.apex_com_vy) for s in lateral.steps[1:]),
    )
    return Plan(
        scenario, surface, step_results, transitions, diagnostics, tuple(stances), lateral_start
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
        surface, step=k, foot_x=a.x, foot_z=a.z, gravity=g, anchor_x=a.x,
        anchor_velocity=a.apex_velocity, x_low=a.x, x_high=b.x,
    )  # fmt: skip
    bwd = build_exact_curve(
        surface, step=k + 1, foot_x=b.x, foot_z=b.z, gravity=g, anchor_x=b.x,
        anchor_velocity=b.apex_velocity, x_low=a.x, x_high=b.x,
    )  # fmt: skip
    return fwd, bwd


def _exact_stance(
    k: int,
    parts: list[tuple[ExactCurve, ExactCurve]],
    sw_in: Switch | None,
    sw_out: Switch | None,
) -> ExactCurve:
    """Foot k's motion from switch k−1 to switch k, cut from the curves the switches used."""
    left = parts[k - 1][1].restricted(sw_in.x, parts[k - 1][1].foot_x) if sw_in else None
    right = parts[k][0].restricted(parts[k][0].foot_x, sw_out.x) if sw_out else None
    if left is not None and right is not None:
        return join_exact_curves(left, right)
    out = left if left is not None else right
    assert out is not None
    return out


def _paper_stance(
    k: int,
    parts: list[tuple[PaperCurve, PaperCurve]],
    sw_in: Switch | None,
    sw_out: Switch | None,
    x_apex: float,
    v_apex: float,
) -> PaperCurve:
    left = right = None
    if sw_in is not None:  # backward curve of foot k, from the switch k−1 up to apex k
        bwd = parts[k - 1][1]
        left = bwd.cut(-sw_in.time_before_apex, 0.0, sw_in.x, x_apex, sw_in.velocity, v_apex)
    if sw_out is not None:  # forward curve of foot k, from apex k to the switch k
        fwd = parts[k][0]
        right = fwd.cut(0.0, sw_out.time_after_apex, x_apex, sw_out.x, v_apex, sw_out.velocity)
    if left is not None and right is not None:
        return join_paper_curves(left, right)
    out = left if left is not None else right
    assert out is not None
    return out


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
