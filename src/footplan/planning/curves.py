"""Phase curves, where they cross, and the stance motions cut from them (``docs/method.md``
§3–5).

For each transition k → k+1: the forward phase curve of foot k from apex k and the backward
curve of foot k+1 from apex k+1, exactly (closed forms, :mod:`footplan.dynamics.exact_curve`)
or with the paper's constant-acceleration scheme (Eqs. 15–16,
:mod:`footplan.dynamics.paper_curve`); their crossing, the instant switch, is solved in
:mod:`footplan.planning.transition`. Once the hand-overs are known, the single-support motion
of foot k is cut from the curves: from hand-over k−1 on the curve through apex k from behind to
hand-over k on the curve leaving apex k.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from footplan.dynamics.exact_curve import (
    CurveRequest,
    ExactCurve,
    build_exact_curve,
    build_exact_curves,
    join_exact_curves,
)
from footplan.dynamics.paper_curve import PaperCurve, integrate_paper_curve, join_paper_curves
from footplan.dynamics.stance_motion import StanceMotion
from footplan.dynamics.surface import ComSurface
from footplan.errors import InfeasiblePlanError
from footplan.planning.transition import Handover, Switch, find_switch_exact, find_switch_paper
from footplan.scenario.model import Scenario


@dataclass(frozen=True)
class CurvePair:
    """The curves of transition k → k+1: ``forward`` (foot k, from apex k over [x_k, x_{k+1}])
    and ``backward`` (foot k+1, through apex k+1 over the same range)."""

    forward: StanceMotion
    backward: StanceMotion


def exact_curve_pair(surface: ComSurface, scenario: Scenario, k: int) -> CurvePair:
    """The exact forward curve of foot k from apex k and backward curve of foot k+1."""
    a, b = scenario.steps[k], scenario.steps[k + 1]
    g = scenario.gravity
    common = {"gravity": g, "x_low": a.x, "x_high": b.x}
    fwd = build_exact_curve(
        surface,
        step=k,
        foot_x=a.x,
        foot_z=a.foot_z,
        anchor_x=a.x,
        anchor_velocity=a.apex_velocity,
        **common,
    )
    bwd = build_exact_curve(
        surface,
        step=k + 1,
        foot_x=b.x,
        foot_z=b.foot_z,
        anchor_x=b.x,
        anchor_velocity=b.apex_velocity,
        **common,
    )
    return CurvePair(fwd, bwd)


def paper_curve_pair(
    surface: ComSurface, scenario: Scenario, k: int, time_step_s: float
) -> CurvePair:
    """The paper method's curves of transition k, stepped with ε = ``time_step_s``."""
    a, b = scenario.steps[k], scenario.steps[k + 1]
    common = {"gravity": scenario.gravity, "time_step": time_step_s}
    fwd = integrate_paper_curve(
        surface,
        step=k,
        foot_x=a.x,
        foot_z=a.foot_z,
        anchor_x=a.x,
        anchor_velocity=a.apex_velocity,
        x_limit=b.x,
        **common,
    )
    bwd = integrate_paper_curve(
        surface,
        step=k + 1,
        foot_x=b.x,
        foot_z=b.foot_z,
        anchor_x=b.x,
        anchor_velocity=b.apex_velocity,
        x_limit=a.x,
        **common,
    )
    return CurvePair(fwd, bwd)


def phase_curves(
    surface: ComSurface, scenario: Scenario, *, method: str, time_step_s: float
) -> tuple[CurvePair, ...]:
    """The curve pair of every transition, by ``method`` ("exact" or "paper")."""
    n = len(scenario.steps)
    if method == "exact":  # all curves at once: their blend profiles are built together
        requests = []
        for k in range(n - 1):
            a, b = scenario.steps[k], scenario.steps[k + 1]
            for st in (a, b):
                requests.append(
                    CurveRequest(
                        k if st is a else k + 1, st.x, st.foot_z, st.x, st.apex_velocity, a.x, b.x
                    )
                )
        curves = build_exact_curves(surface, requests, gravity=scenario.gravity)
        return tuple(CurvePair(curves[2 * k], curves[2 * k + 1]) for k in range(n - 1))
    return tuple(paper_curve_pair(surface, scenario, k, time_step_s) for k in range(n - 1))


def instant_switches(
    surface: ComSurface,
    scenario: Scenario,
    curves: Sequence[CurvePair],
    *,
    time_step_s: float,
) -> tuple[Switch, ...]:
    """The crossing of every transition's curves (exact curves in closed form, the paper's by
    interpolation between nodes); a paper-method failure is explained with the exact curves
    and their computed remedy."""
    out = []
    for k, pair in enumerate(curves):
        a, b = scenario.steps[k], scenario.steps[k + 1]
        if isinstance(pair.forward, ExactCurve):
            assert isinstance(pair.backward, ExactCurve)
            out.append(
                find_switch_exact(
                    pair.forward, pair.backward, step=k, next_apex_velocity=b.apex_velocity
                )
            )
            continue
        assert isinstance(pair.forward, PaperCurve) and isinstance(pair.backward, PaperCurve)
        switch = find_switch_paper(pair.forward, pair.backward, a.x, b.x)
        if switch is None:
            raise _paper_no_crossing(surface, scenario, k, time_step_s)
        out.append(switch)
    return tuple(out)


def _paper_no_crossing(
    surface: ComSurface, scenario: Scenario, k: int, time_step_s: float
) -> InfeasiblePlanError:
    """Explain a paper-method failure with the exact curves (and their computed remedy)."""
    exact = exact_curve_pair(surface, scenario, k)
    assert isinstance(exact.forward, ExactCurve) and isinstance(exact.backward, ExactCurve)
    v_next = scenario.steps[k + 1].apex_velocity
    try:
        find_switch_exact(exact.forward, exact.backward, step=k, next_apex_velocity=v_next)
    except InfeasiblePlanError as err:
        return err
    return InfeasiblePlanError(
        f"transition {k} → {k + 1}: with the paper method at ε = {time_step_s:g} s the sampled "
        "phase curves do not cross, although the exact curves do (a marginal transition)",
        step=k,
        remedy="use a smaller --time-step or --method exact",
    )


@dataclass(frozen=True)
class Timeline:
    """The sagittal plan in time: the hand-over of every transition, the single-support motion
    of every foot (time relative to its apex) and the time of every apex (s)."""

    handovers: tuple[Handover, ...]
    stances: tuple[StanceMotion, ...]
    apex_times_s: tuple[float, ...]


def timeline(curves: Sequence[CurvePair], handovers: Sequence[Handover]) -> Timeline:
    """Apex times (0 for apex 0, then each step's duration added) and the stance motions, each
    between its two hand-overs."""
    times = [0.0]
    for h in handovers:
        times.append(times[-1] + h.out_time_s + h.dual_duration_s - h.in_time_s)
    stances = tuple(_stance(k, curves, handovers) for k in range(len(curves) + 1))
    return Timeline(tuple(handovers), stances, tuple(times))


def _stance(k: int, curves: Sequence[CurvePair], handovers: Sequence[Handover]) -> StanceMotion:
    h_in = handovers[k - 1] if k > 0 else None
    h_out = handovers[k] if k < len(handovers) else None
    before = curves[k - 1].backward if h_in is not None else None
    after = curves[k].forward if h_out is not None else None
    if isinstance(before or after, ExactCurve):
        left_e = right_e = None
        if h_in is not None:
            assert isinstance(before, ExactCurve)
            left_e = before.restricted(h_in.in_x, before.foot_x)
        if h_out is not None:
            assert isinstance(after, ExactCurve)
            right_e = after.restricted(after.foot_x, h_out.out_x)
        if left_e is not None and right_e is not None:
            return join_exact_curves(left_e, right_e)
        out_e = left_e if left_e is not None else right_e
        assert out_e is not None
        return out_e
    left_p = right_p = None
    if h_in is not None:
        assert isinstance(before, PaperCurve)
        apex_v = float(before.velocity[-1])
        left_p = before.cut(
            h_in.in_time_s,
            0.0,
            x_low=h_in.in_x,
            x_high=before.x_high,
            v_low=h_in.in_velocity,
            v_high=apex_v,
        )
    if h_out is not None:
        assert isinstance(after, PaperCurve)
        apex_v = float(after.velocity[0])
        right_p = after.cut(
            0.0,
            h_out.out_time_s,
            x_low=after.x_low,
            x_high=h_out.out_x,
            v_low=apex_v,
            v_high=h_out.out_velocity,
        )
    if left_p is not None and right_p is not None:
        return join_paper_curves(left_p, right_p)
    out_p = left_p if left_p is not None else right_p
    assert out_p is not None
    return out_p
