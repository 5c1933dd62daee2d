"""The lateral replan from the measured (y, ẏ) (``docs/method.md`` §7, §11).

Over the stance of foot k the lateral state (y − y_k, ẏ) is carried by the transfer matrix of
the new phase curve from the measured instant to the hand-over; the next foot's y is chosen
with the rule of §7 — ẏ = 0 at its apex, y_{k+1} = −(Φ₂₁A + Φ₂₂C)/(Φ₂₁(B − 1) + Φ₂₂D) through a
dual phase — and so on for every later step whose y the scenario leaves to the planner. The
width bounds apply. When the rule puts foot k+1 outside them, the correction is spread over
two steps: foot k+1 goes to the nearest allowed y (its apex keeps some ẏ) and foot k+2 takes
the rest (ẏ = 0 at apex k+2). When that is not enough either, or only one step is planned, the
state is not recoverable laterally.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from footplan.dynamics.exact_curve import prepare_lateral
from footplan.dynamics.moving_pivot import fill_node_kinematics
from footplan.dynamics.stance_motion import Matrix2
from footplan.errors import LateralSpeedError, NotRecoverableError
from footplan.planning.lateral import (
    DualSpeedCheck,
    LateralRule,
    dual_speed_peaks,
    signed_width,
)
from footplan.planning.replan_transition import SagittalReplan
from footplan.results.replanning import ADJUSTMENT_UNITS, Adjustment
from footplan.scenario.model import LateralSettings, Side


@dataclass(frozen=True, kw_only=True)
class LateralReplan:
    """The lateral replan of the steps of a :class:`SagittalReplan`: each foot's y and
    whether it was solved, the CoM's (y, ẏ) at each stance's time 0 (the measured state for
    the first, the apex for the others) and at the first step's apex when it is still ahead
    (``None`` when it has passed), the signed step widths, each stance's largest |ẏ| and its
    time (absolute), the CoM's (y, ẏ) where each single support ends and begins, and the
    spread of the correction over two steps (``adjustments``)."""

    foot_y: tuple[float, ...]
    solved: tuple[bool, ...]
    origin_state: tuple[tuple[float, float], ...]
    first_apex_state: tuple[float, float] | None
    step_width: tuple[float | None, ...]
    peaks: tuple[tuple[float, float], ...]
    out_state: tuple[tuple[float, float], ...]
    in_state: tuple[tuple[float, float], ...]
    adjustments: tuple[Adjustment, ...]


def _apply(phi: Matrix2, e: float, ve: float) -> tuple[float, float]:
    return phi[0] * e + phi[1] * ve, phi[2] * e + phi[3] * ve


@dataclass
class _Sweep:
    """The feet and CoM lateral states of one pass over the steps (the first next foot's y
    forced, or every y by the rule), before any check."""

    feet: list[float]
    solved: list[bool]
    states: list[tuple[float, float]]
    widths: list[float | None]
    outs: list[tuple[float, float]]
    ins: list[tuple[float, float]]
    rules: list[LateralRule]


def _sweep(
    sagittal: SagittalReplan,
    given_y: Sequence[float | None],
    sides: Sequence[Side],
    foot_y: float,
    *,
    measured: tuple[float, float],
    first_y: float | None,
) -> _Sweep:
    """Every foot's y in turn: ``given_y`` where the scenario gives it, foot k+1 at
    ``first_y`` when forced, else the rule (ẏ = 0 at its apex, ``docs/method.md`` §7)."""
    stances, transitions = sagittal.stances, sagittal.transitions
    out = _Sweep([foot_y], [False], [measured], [None], [], [], [])
    for i in range(len(stances) - 1):
        h = transitions[i].handover
        feet, states = out.feet, out.states
        e, ve = states[i][0] - feet[i], states[i][1]
        e_out, ve_out = _apply(stances[i].lateral_transfer(0.0, h.out_time_s), e, ve)
        y_out = feet[i] + e_out
        if h.dual is None:
            a, b, c, d = y_out, 0.0, ve_out, 0.0
        else:
            a, b, c, d = h.dual.lateral_end_affine(y_out, ve_out, feet[i])
        rule = LateralRule(a, b, c, d, stances[i + 1].lateral_transfer(h.in_time_s, 0.0))
        given = given_y[i + 1]
        if given is not None:
            y_next = given
        elif i == 0 and first_y is not None:
            y_next = first_y
        else:
            y_next = rule.zero_apex_speed_y()
        y_in, vy_in = a + b * y_next, c + d * y_next
        e_apex, vy_apex = _apply(rule.phi, y_in - y_next, vy_in)
        feet.append(y_next)
        out.solved.append(given is None)
        out.widths.append(signed_width(sides[i + 1], feet[i], y_next))
        out.outs.append((y_out, ve_out))
        out.ins.append((y_in, vy_in))
        out.rules.append(rule)
        states.append((y_next + e_apex, vy_apex))
    return out


def _violations(sweep: _Sweep, settings: LateralSettings) -> list[int]:
    """The positions (in the replan) of the feet outside the width bounds."""
    return [
        i
        for i, w in enumerate(sweep.widths)
        if w is not None and not settings.min_step_width <= w <= settings.max_step_width
    ]


def _spread(
    sagittal: SagittalReplan,
    given_y: Sequence[float | None],
    sides: Sequence[Side],
    foot_y: float,
    *,
    measured: tuple[float, float],
    settings: LateralSettings,
    rule_sweep: _Sweep,
) -> tuple[float, float] | None:
    """(the rule's y of foot k+1, the y closest to it that keeps every later width within
    bounds), or ``None`` when no y does. Every later foot's y — and so every width — is affine
    in foot k+1's (the lateral motion is linear), so two passes give the interval in closed
    form."""
    y_rule = rule_sweep.feet[1]
    other = _sweep(sagittal, given_y, sides, foot_y, measured=measured, first_y=y_rule + 0.01)
    lo, hi = -math.inf, math.inf
    for w0, w1 in zip(rule_sweep.widths[1:], other.widths[1:], strict=True):
        assert w0 is not None and w1 is not None
        slope = (w1 - w0) / 0.01
        a, b = settings.min_step_width - w0, settings.max_step_width - w0
        if abs(slope) < 1e-12:
            if not a <= 0.0 <= b:
                return None
            continue
        # min ≤ w0 + slope·(y − y_rule) ≤ max
        low, high = sorted((a / slope, b / slope))
        lo, hi = max(lo, y_rule + low), min(hi, y_rule + high)
    if not lo <= hi:
        return None
    return y_rule, min(max(y_rule, lo), hi)


def replan_lateral(
    sagittal: SagittalReplan,
    *,
    sides: Sequence[Side],
    given_y: Sequence[float | None],
    foot_y: float,
    measured: tuple[float, float],
    settings: LateralSettings,
    capture_point: Callable[[], tuple[float, float]],
) -> LateralReplan:
    """Solve the feet's y from the measured lateral state (the module docstring); ``sides``
    and ``given_y`` (the scenario's y, ``None``: solved) are those of the replan's steps,
    ``foot_y`` the stance foot's y. When the rule leaves a width bound, foot k+1 takes the y
    nearest the rule's that keeps every width within bounds (the correction spread over two
    steps: ẏ = 0 again from apex k+2). Raises :class:`NotRecoverableError` ("lateral") when
    none does (with the linear pendulum's ``capture_point()``, evaluated then only),
    :class:`LateralSpeedError` when the lateral speed exceeds ``max_com_speed_y``."""
    k = sagittal.first
    stances, transitions, origins = sagittal.stances, sagittal.transitions, sagittal.origins_s
    n = len(stances)
    prepare_lateral(stances)  # the transfers over new blend pieces, in one stacked solve
    sweep = _sweep(sagittal, given_y, sides, foot_y, measured=measured, first_y=None)
    adjustments: list[Adjustment] = []
    bad = _violations(sweep, settings)
    if bad:
        spread = (
            _spread(
                sagittal,
                given_y,
                sides,
                foot_y,
                measured=measured,
                settings=settings,
                rule_sweep=sweep,
            )
            if given_y[1] is None and n > 2
            else None
        )
        if spread is None:
            i = bad[0]
            raise _lateral_error(
                k + i,
                sides[i],
                sweep.feet[i],
                sweep.widths[i] or 0.0,
                y_prev=sweep.feet[i - 1],
                settings=settings,
                capture_point=capture_point(),
                n=n,
            )
        wanted, held = spread
        adjustments.append(
            Adjustment(
                kind="step_y",
                step=k + 1,
                from_value=float(wanted),
                to_value=float(held),
                unit=ADJUSTMENT_UNITS["step_y"],
            )
        )
        sweep = _sweep(sagittal, given_y, sides, foot_y, measured=measured, first_y=held)
    feet, states = sweep.feet, sweep.states
    parts: list[tuple[float, float]] = []
    dual_checks: list[tuple[int, DualSpeedCheck]] = []
    peaks: list[tuple[float, float]] = [(0.0, origins[0])] * n
    for i in range(n - 1):
        h = transitions[i].handover
        e, ve = states[i][0] - feet[i], states[i][1]
        y_in, vy_in = sweep.ins[i]
        peak_out = stances[i].lateral_speed_peak(e, ve, 0.0, h.out_time_s)
        peak_in = stances[i + 1].lateral_speed_peak(y_in - feet[i + 1], vy_in, h.in_time_s, 0.0)
        parts.append((peak_out[0], peak_out[1] + origins[i]))
        peaks[i] = max(peaks[i], parts[-1])
        peaks[i + 1] = (peak_in[0], peak_in[1] + origins[i + 1])
        parts.append(peaks[i + 1])
        if h.dual is not None:
            y_out, ve_out = sweep.outs[i]
            start = origins[i] + h.out_time_s
            dual_checks.append(
                (i, DualSpeedCheck(start, h.dual, y_out, ve_out, feet[i], feet[i + 1]))
            )
    checks = [c for _, c in dual_checks]
    fill_node_kinematics([(c.motion, *c.key) for c in checks])
    for (i, _), peak in zip(dual_checks, dual_speed_peaks(checks), strict=True):
        parts.append(peak)
        peaks[i] = max(peaks[i], peak)
    for speed, t in parts:
        if speed > settings.max_com_speed_y:
            step = min(range(n), key=lambda m: abs(origins[m] - t))
            raise LateralSpeedError(
                f"step {k + step}: after the replan the lateral CoM speed reaches {speed:.4f} "
                f"m/s at t = {t:.4f} s, above lateral.max_com_speed_y = "
                f"{settings.max_com_speed_y:.4f} m/s",
                step=k + step,
                speed=speed,
                time_s=t,
                remedy=f"raise lateral.max_com_speed_y to at least {speed:.4f} m/s",
            )
    first_apex = None
    spec = sagittal.specs[0]
    if stances[0].x_low < spec.x <= stances[0].x_high:
        tau = stances[0].time_at(spec.x)
        e0 = measured[0] - foot_y
        ea, vea, _ = stances[0].lateral_state_at(e0, measured[1], 0.0, np.array([tau]))
        first_apex = (foot_y + float(ea[0]), float(vea[0]))
    return LateralReplan(
        foot_y=tuple(feet),
        solved=tuple(sweep.solved),
        origin_state=tuple(states),
        first_apex_state=first_apex,
        step_width=tuple(sweep.widths),
        peaks=tuple(peaks),
        out_state=tuple(sweep.outs),
        in_state=tuple(sweep.ins),
        adjustments=tuple(adjustments),
    )


def _lateral_error(
    step: int,
    side: Side,
    y_needed: float,
    width: float,
    *,
    y_prev: float,
    settings: LateralSettings,
    capture_point: tuple[float, float],
    n: int,
) -> NotRecoverableError:
    bound = "min_step_width" if width < settings.min_step_width else "max_step_width"
    limit = getattr(settings, bound)
    how = "planning one step only (horizon 1), " if n <= 2 else ""
    return NotRecoverableError(
        f"{how}step {step} ({side}) would need y = {y_needed:.4f} m for zero lateral speed at "
        f"its apex: a step width of {width:.4f} m from the foot at y = {y_prev:.4f} m, "
        f"{abs(width - limit):.4f} m {'below' if width < limit else 'above'} lateral.{bound} = "
        f"{limit:.4f} m, and no y of the next foot keeps every later width within bounds: the "
        f"lateral correction exceeds them even spread over two steps (capture point "
        f"y = {capture_point[1]:.4f} m)",
        step=step - 1,
        reason="lateral",
        capture_point=capture_point,
        remedy=(
            f"set lateral.{bound} to {width:.4f} m or {'less' if width < limit else 'more'}"
            + (", or replan with a horizon of 2 or more steps" if n <= 2 else "")
        ),
    )
