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

from collections.abc import Sequence
from dataclasses import dataclass

from footplan.dynamics.exact_curve import prepare_lateral
from footplan.dynamics.moving_pivot import fill_node_kinematics
from footplan.dynamics.stance_motion import Matrix2
from footplan.errors import LateralSpeedError, NotRecoverableError
from footplan.planning.lateral import (
    DualSpeedCheck,
    LateralRule,
    allowed_y,
    dual_speed_peaks,
    signed_width,
)
from footplan.planning.recovery import SagittalReplan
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


def replan_lateral(
    sagittal: SagittalReplan,
    *,
    sides: Sequence[Side],
    given_y: Sequence[float | None],
    foot_y: float,
    measured: tuple[float, float],
    settings: LateralSettings,
    capture_point: tuple[float, float],
) -> LateralReplan:
    """Solve the feet's y from the measured lateral state (the module docstring); ``sides``
    and ``given_y`` (the scenario's y, ``None``: solved) are those of the replan's steps,
    ``foot_y`` the stance foot's y. Raises :class:`NotRecoverableError` ("lateral") when the
    width bounds cannot absorb the correction, :class:`LateralSpeedError` when the lateral
    speed exceeds ``max_com_speed_y``."""
    k = sagittal.first
    stances, transitions, origins = sagittal.stances, sagittal.transitions, sagittal.origins_s
    n = len(stances)
    prepare_lateral(stances)  # the transfers over new blend pieces, in one stacked solve
    feet, solved = [foot_y], [False]
    states = [(measured[0], measured[1])]
    widths: list[float | None] = [None]
    outs: list[tuple[float, float]] = []
    ins: list[tuple[float, float]] = []
    parts: list[tuple[float, float]] = []
    dual_checks: list[tuple[int, DualSpeedCheck]] = []
    adjustments: list[Adjustment] = []
    peaks: list[tuple[float, float]] = [(0.0, origins[0])] * n
    for i in range(n - 1):
        j = k + i
        h = transitions[i].handover
        e, ve = states[i][0] - feet[i], states[i][1]
        e_out, ve_out = _apply(stances[i].lateral_transfer(0.0, h.out_time_s), e, ve)
        y_out = feet[i] + e_out
        if h.dual is None:
            a, b, c, d = y_out, 0.0, ve_out, 0.0
        else:
            a, b, c, d = h.dual.lateral_end_affine(y_out, ve_out, feet[i])
        rule = LateralRule(a, b, c, d, stances[i + 1].lateral_transfer(h.in_time_s, 0.0))
        given = given_y[i + 1]
        y_next = rule.zero_apex_speed_y() if given is None else given
        side = sides[i + 1]
        width = signed_width(side, feet[i], y_next)
        if not settings.min_step_width <= width <= settings.max_step_width:
            spread_now = given is None and i == 0 and n > 2
            if not spread_now:
                raise _lateral_error(
                    j + 1, side, y_next, width, feet[i], settings, adjustments, capture_point, n
                )
            allowed = allowed_y(side, feet[i], settings)
            held = min(max(y_next, allowed.low), allowed.high)
            adjustments.append(
                Adjustment(
                    kind="step_y",
                    step=j + 1,
                    from_value=y_next,
                    to_value=held,
                    unit=ADJUSTMENT_UNITS["step_y"],
                )
            )
            y_next, width = held, signed_width(side, feet[i], held)
        y_in, vy_in = a + b * y_next, c + d * y_next
        e_apex, vy_apex = _apply(rule.phi, y_in - y_next, vy_in)
        peak_out = stances[i].lateral_speed_peak(e, ve, 0.0, h.out_time_s)
        peak_in = stances[i + 1].lateral_speed_peak(y_in - y_next, vy_in, h.in_time_s, 0.0)
        parts.append((peak_out[0], peak_out[1] + origins[i]))
        peaks[i] = max(peaks[i], parts[-1])
        peaks[i + 1] = (peak_in[0], peak_in[1] + origins[i + 1])
        parts.append(peaks[i + 1])
        if h.dual is not None:
            start = origins[i] + h.out_time_s
            dual_checks.append((i, DualSpeedCheck(start, h.dual, y_out, ve_out, feet[i], y_next)))
        feet.append(y_next)
        solved.append(given is None)
        widths.append(width)
        outs.append((y_out, ve_out))
        ins.append((y_in, vy_in))
        states.append((y_next + e_apex, vy_apex))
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
        ea, vea, _ = stances[0].lateral_state_at(e0, measured[1], 0.0, [tau])  # type: ignore[arg-type]
        first_apex = (foot_y + float(ea[0]), float(vea[0]))
    return LateralReplan(
        foot_y=tuple(feet),
        solved=tuple(solved),
        origin_state=tuple(states),
        first_apex_state=first_apex,
        step_width=tuple(widths),
        peaks=tuple(peaks),
        out_state=tuple(outs),
        in_state=tuple(ins),
        adjustments=tuple(adjustments),
    )


def _lateral_error(
    step: int,
    side: Side,
    y_needed: float,
    width: float,
    y_prev: float,
    settings: LateralSettings,
    spread: Sequence[Adjustment],
    capture_point: tuple[float, float],
    n: int,
) -> NotRecoverableError:
    bound = "min_step_width" if width < settings.min_step_width else "max_step_width"
    limit = getattr(settings, bound)
    if spread:
        how = (
            f"with step {spread[0].step} held at y = {spread[0].to_value:.4f} m (the rule "
            f"wanted {spread[0].from_value:.4f} m), step {step}"
        )
    elif n <= 2:
        how = f"planning one step only (horizon 1), step {step}"
    else:
        how = f"step {step}"
    return NotRecoverableError(
        f"{how} ({side}) would need y = {y_needed:.4f} m for zero lateral speed at its apex: "
        f"a step width of {width:.4f} m from the foot at y = {y_prev:.4f} m, "
        f"{abs(width - limit):.4f} m {'below' if width < limit else 'above'} lateral.{bound} = "
        f"{limit:.4f} m; the lateral correction exceeds the width bounds (capture point "
        f"y = {capture_point[1]:.4f} m)",
        step=step - 1,
        reason="lateral",
        capture_point=capture_point,
        remedy=(
            f"set lateral.{bound} to {width:.4f} m or {'less' if width < limit else 'more'}"
            + (", or replan with a horizon of 2 or more steps" if n <= 2 else "")
        ),
    )
