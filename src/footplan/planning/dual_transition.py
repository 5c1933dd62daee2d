"""Shooting solve of the dual-support transitions (``docs/method.md`` §6).

The phase of length T starts on the forward phase curve of foot k at τ_s after apex k and must
end on the backward curve of foot k+1 (the one through apex k+1), so every apex velocity is
still met. With T fixed, τ_s is the one unknown:

    r(τ_s) = ẋ_end(τ_s) − ẋ_{k+1}(x_end(τ_s)) = 0,      0 ≤ τ_s,  x_end < x_{k+1}.

Starting later means starting faster, so r increases with τ_s. Newton's method from the guess
τ_sw − T/2 (the instant switch, centred), with the exact derivative of the phase map
(:func:`footplan.dynamics.dual_phase_map.phase_map`), converges in about three evaluations —
two, where the root of the cubic Hermite interpolant through the last two evaluations is
predicted accurate to 1e-13 s (:func:`hermite_cubic_root`), or estimated so and then verified on the
plan's phase from it (:func:`_newton`); all transitions
of a plan iterate together, each phase-map evaluation batched over those not yet converged.
Should Newton fail for a transition, its root is bracketed by stepping out from the guess and
found by Brent's method to 1e-14 s. When no start works, the longest T that fits is found by
bisection and reported — by the replan only when it is used (:class:`PhaseDoesNotFitError`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.optimize import brentq

from footplan.dynamics.dual_phase_map import dual_motions, phase_map
from footplan.dynamics.moving_pivot import DualPhaseMotion, check_moving_forward
from footplan.dynamics.pivot_bases import BasisBank, BasisCache, prepare_caches
from footplan.dynamics.stance_motion import StanceMotion
from footplan.dynamics.surface import ComSurface
from footplan.errors import (
    DualSupportTooLongError,
    InfeasiblePlanError,
    beyond_schema,
    round_down,
)
from footplan.kernels import compiled
from footplan.planning.curves import CurvePair
from footplan.planning.transition import Handover, Switch
from footplan.scenario.model import Scenario


def _slope(
    curves: CurvePair,
    start: tuple[float, float],
    end: tuple[float, float],
    jac: list[float],
) -> tuple[float, float] | None:
    """(r, dr/dτ) from one phase-map evaluation (``None`` past apex k+1).

    dr/dτ = (∂ẋ_e − (dẋ_{k+1}/dx) ∂x_e) · (ẋ₀, ẍ₀), with ∂(x_e, ẋ_e)/∂(x₀, ẋ₀) the phase's
    Jacobian and dẋ/dx = ẍ/ẋ along the backward curve.
    """
    forward, backward = curves.forward, curves.backward
    (x0, v0), (x_end, v_end) = start, end
    if x_end >= backward.foot_x:
        return None
    a0 = forward.acceleration_at(x0)
    v_b = backward.velocity_at(x_end)
    dx = jac[0] * v0 + jac[1] * a0
    dv = jac[2] * v0 + jac[3] * a0
    return v_end - v_b, dv - backward.acceleration_at(x_end) / v_b * dx


def _residual(
    tau: float, forward: StanceMotion, backward: StanceMotion, cache: BasisCache
) -> float | None:
    """r(τ); ``None`` when the phase would end at or past apex k+1."""
    x0, v0 = forward.state_at_time(tau)
    result = phase_map([cache], np.array([x0]), np.array([v0]), record=False)
    out = _slope(
        CurvePair(forward, backward),
        (x0, v0),
        (float(result.x_end[0]), float(result.v_end[0])),
        result.jacobian[0].tolist(),
    )
    return None if out is None else out[0]


def _bracket(
    forward: StanceMotion, backward: StanceMotion, cache: BasisCache, guess: float
) -> tuple[float, float] | None:
    """(τ_lo, τ_hi) with r(τ_lo) < 0 < r(τ_hi), or ``None`` if no start fits."""
    tau_max = forward.time_high
    step = max(cache.duration / 4.0, 1e-4)
    lo = min(max(guess, 0.0), tau_max)
    r_lo = _residual(lo, forward, backward, cache)
    if r_lo is None or r_lo > 0.0:
        # too late: step back towards apex k
        hi, r_hi = lo, r_lo
        while True:
            lo = max(hi - step, 0.0)
            r_lo = _residual(lo, forward, backward, cache)
            if r_lo is not None and r_lo <= 0.0:
                break
            if lo == 0.0:
                return None
            hi, r_hi, step = lo, r_lo, 2.0 * step
        if r_hi is None:  # the boundary of validity, not a sign change: search inside
            return _bracket_below_limit(forward, backward, cache, (lo, hi))
        return lo, hi
    while True:
        hi = min(lo + step, tau_max)
        r_hi = _residual(hi, forward, backward, cache)
        if r_hi is None:
            return _bracket_below_limit(forward, backward, cache, (lo, hi))
        if r_hi >= 0.0:
            return lo, hi
        if hi == tau_max:
            return None
        lo, step = hi, 2.0 * step


def _bracket_below_limit(
    forward: StanceMotion, backward: StanceMotion, cache: BasisCache, interval: tuple[float, float]
) -> tuple[float, float] | None:
    """r(lo) < 0 and the phase from ``hi`` overshoots apex k+1 (``interval`` = (lo, hi)):
    look for r ≥ 0 in between."""
    lo, hi = interval
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        r = _residual(mid, forward, backward, cache)
        if r is None:
            hi = mid
        elif r >= 0.0:
            return lo, mid
        else:
            lo = mid
        if hi - lo < 1e-12:
            break
    return None


NEWTON_TOLERANCE_S = 1e-11  # predicted error of τ_s left after the last Newton step
HERMITE_TOLERANCE_S = 1e-13  # predicted error of a root from the last two evaluations


@dataclass(frozen=True)
class DualJob:
    """One dual transition to solve: its curves, its instant switch (for the first guess) and
    the collocation bases of its phase (which fix its length)."""

    curves: CurvePair
    instant: Switch
    cache: BasisCache


def dual_handovers(
    surface: ComSurface,
    scenario: Scenario,
    curves: Sequence[CurvePair],
    switches: Sequence[Switch],
) -> tuple[Handover, ...]:
    """The hand-over of every transition: its dual phase where the scenario enables the dynamic
    model (length ``duration_s``, or ``fraction`` of the instant-switch step), else the instant
    switch. The bases of all phases are solved in one stacked call before the shooting."""
    jobs: dict[int, DualJob] = {}
    for k, (pair, switch) in enumerate(zip(curves, switches, strict=True)):
        settings = scenario.dual_support_of(k)
        if not settings.enabled or settings.model != "dynamic":
            continue
        duration = settings.duration_s
        if duration is None:
            duration = settings.fraction * switch.step_duration_s
        a, b = scenario.steps[k], scenario.steps[k + 1]
        cache = BasisCache(
            surface=surface,
            duration=duration,
            trailing=(a.x, 0.0, a.foot_z),
            leading=(b.x, 0.0, b.foot_z),
            gravity=scenario.gravity,
            step=k,
        )
        jobs[k] = DualJob(pair, switch, cache)
    prepare_caches([job.cache for job in jobs.values()])
    solved = dict(zip(jobs, solve_dual_transitions(list(jobs.values())), strict=True))
    return tuple(solved.get(k, Handover.instant(sw)) for k, sw in enumerate(switches))


def solve_dual_transitions(jobs: Sequence[DualJob], *, sized: bool = True) -> list[Handover]:
    """Solve the dual transitions ``jobs`` together: the phase of each starts on its forward
    curve and ends on its backward curve.

    :func:`footplan.dynamics.pivot_bases.prepare_caches` can fill the caches in one solve
    beforehand. Raises :class:`DualSupportTooLongError` for the first transition whose phase
    does not fit — with ``sized=False`` a :class:`PhaseDoesNotFitError` instead, which finds
    the longest phase that fits only when asked (the replan's attempts: most such failures are
    caught and the next adjustment recovers the state).
    """
    if not jobs:
        return []
    caches = [job.cache for job in jobs]
    bank = BasisBank(caches) if compiled("phase_map") is not None else None  # arrays for numba
    roots = _newton(jobs, bank)
    taus = [
        tau if tau is not None else _fallback(job, sized=sized)
        for tau, job in zip(roots.taus, jobs, strict=True)
    ]
    starts = [job.curves.forward.state_at_time(tau) for job, tau in zip(jobs, taus, strict=True)]
    motions = dual_motions(
        caches, np.array([s[0] for s in starts]), np.array([s[1] for s in starts]), bank=bank
    )
    again = _unverified_roots(jobs, roots.unverified, motions)
    if again:  # (Newton's method from those roots, and their phases again)
        subset = bank.select(again) if bank else None
        redo = _newton(
            [jobs[j] for j in again], subset, guesses=[taus[j] for j in again], estimates=False
        )
        for j, tau in zip(again, redo.taus, strict=True):
            taus[j] = tau if tau is not None else _fallback(jobs[j], sized=sized)
            starts[j] = jobs[j].curves.forward.state_at_time(taus[j])
        redone = dual_motions(
            [caches[j] for j in again],
            np.array([starts[j][0] for j in again]),
            np.array([starts[j][1] for j in again]),
            bank=subset,
        )
        for j, motion in zip(again, redone, strict=True):
            motions[j] = motion
    out = []
    for job, tau, (x0, v0), motion in zip(jobs, taus, starts, motions, strict=True):
        check_moving_forward(motion)
        x_end, _ = motion.end_state
        backward = job.curves.backward
        out.append(
            Handover(
                out_time_s=tau,
                out_x=x0,
                out_velocity=v0,
                in_time_s=backward.time_at(x_end),
                in_x=x_end,
                in_velocity=backward.velocity_at(x_end),
                dual=motion,
            )
        )
    return out


class Roots(NamedTuple):
    """The shooting's τ_s per transition (``None``: Newton's method failed there) and, by
    index, the slope dr/dτ near each root taken on its estimated accuracy alone (see
    :func:`_newton`), which the phase from it verifies."""

    taus: list[float | None]
    unverified: dict[int, float]


def _newton(
    jobs: Sequence[DualJob],
    bank: BasisBank | None,
    *,
    guesses: Sequence[float] | None = None,
    estimates: bool = True,
) -> Roots:
    """Newton iterations on r(τ) from the centred guesses (or ``guesses``), every transition
    at once (quadratic: ~3 evaluations, stopping once the predicted error is below 1e-11 s);
    ``None`` for a transition whose iterates leave the valid range or do not converge in 10
    (the caller then brackets its root and uses Brent's method).

    After two evaluations the cubic Hermite root ends a transition's iteration if its
    predicted error is below HERMITE_TOLERANCE_S, or — unverified — if the estimate of its
    error from the cubic's next term is (:class:`HermiteRoot`): the plan's phase from it,
    computed anyway, then gives r there, and the root stands if |r| / r′ is below
    HERMITE_TOLERANCE_S (:func:`_unverified_roots`), which saves a third evaluation; not
    with ``estimates=False``."""
    taus: list[float | None] = [None] * len(jobs)
    unverified: dict[int, float] = {}
    tau = (
        list(guesses)
        if guesses is not None
        else [
            min(
                max(j.instant.out_time_s - 0.5 * j.cache.duration, 0.0),
                j.curves.forward.time_high,
            )
            for j in jobs
        ]
    )
    last_step = [float("inf")] * len(jobs)
    previous: list[Evaluation | None] = [None] * len(jobs)
    active = list(range(len(jobs)))
    for _ in range(10):
        if not active:
            break
        starts = [jobs[j].curves.forward.state_at_time(tau[j]) for j in active]
        subset = bank.select(active) if bank and len(active) < len(jobs) else bank
        result = phase_map(
            [jobs[j].cache for j in active],
            np.array([s[0] for s in starts]),
            np.array([s[1] for s in starts]),
            record=False,
            bank=subset,
        )
        ends = zip(
            result.x_end.tolist(), result.v_end.tolist(), result.jacobian.tolist(), strict=True
        )
        still = []
        for j, (x0, v0), (x_end, v_end, jac) in zip(active, starts, ends, strict=True):
            forward = jobs[j].curves.forward
            out = _slope(jobs[j].curves, (x0, v0), (x_end, v_end), jac)
            if out is None or out[1] <= 0.0:
                continue
            here = Evaluation(tau[j], out[0], out[1])
            step = out[0] / out[1]
            tau[j] -= step
            if not 0.0 <= tau[j] <= forward.time_high:
                continue
            # quadratic convergence: the error left after this step is ~ C step², with
            # C = |step / previous step²| once the steps contract (at least tenfold)
            contracting = abs(step) < 0.1 * last_step[j] < float("inf")
            left = abs(step) ** 3 / last_step[j] ** 2 if contracting else float("inf")
            if abs(step) < 1e-12 or left < NEWTON_TOLERANCE_S:
                taus[j] = tau[j]
                continue
            cubic = hermite_cubic_root(previous[j], here) if contracting else None
            if cubic is not None and 0.0 <= cubic.tau <= forward.time_high:
                if cubic.predicted < HERMITE_TOLERANCE_S:
                    taus[j] = cubic.tau  # (the evaluation a last Newton step would need is saved)
                    continue
                if estimates and cubic.estimated < HERMITE_TOLERANCE_S:
                    taus[j] = cubic.tau
                    unverified[j] = here.slope
                    continue
            last_step[j] = abs(step)
            previous[j] = here
            still.append(j)
        active = still
    return Roots(taus, unverified)


def _unverified_roots(
    jobs: Sequence[DualJob], unverified: dict[int, float], motions: Sequence[DualPhaseMotion]
) -> list[int]:
    """The transitions among ``unverified`` (index → dr/dτ near its root) whose phase
    (``motions``, from the root) does not end on the backward curve to |r| / r′ below
    HERMITE_TOLERANCE_S (or not before apex k+1)."""
    again = []
    for j, slope in unverified.items():
        x_end, v_end = motions[j].end_state
        backward = jobs[j].curves.backward
        if not (
            x_end < backward.foot_x
            and abs(v_end - backward.velocity_at(x_end)) < HERMITE_TOLERANCE_S * slope
        ):
            again.append(j)
    return again


class Evaluation(NamedTuple):
    """One evaluation of the shooting residual: τ_s, r(τ_s) and dr/dτ there."""

    tau: float
    residual: float
    slope: float


class HermiteRoot(NamedTuple):
    """The root τ of the cubic Hermite interpolant (:func:`hermite_cubic_root`), its
    predicted error (conservative) and the estimate of its error from the cubic's next term."""

    tau: float
    predicted: float
    estimated: float


def hermite_cubic_root(previous: Evaluation | None, current: Evaluation) -> HermiteRoot | None:
    """The root of the cubic Hermite interpolant of r through the last two Newton evaluations
    (``None`` if there is no previous one, or the cubic does not rise through a root there).

    With s = τ − τ₂ and h = τ₁ − τ₂, p(s) = r₂ + r₂′ s + a s² + b s³ matches (r₁, r₁′) at h;
    its root s* (Newton on p from the Newton step −r₂/r₂′) differs from the true root by
    O(h² s*²) where a Newton step leaves O(s*²): the error is predicted as the correction
    |s* + r₂/r₂′| (≈ the Newton error) times the contraction |s*/h| — conservative by ≥ 2 on
    the examples, whose roots it finds to ≤ 2e-13 s (``tests/test_dual_support.py``). So the
    shooting stops after two evaluations where the Newton rule (a predicted error below
    NEWTON_TOLERANCE_S) would need a third.

    The estimate: r − p at s is about r⁗/24 · s²(s − h)², and with r's Taylor coefficients at
    τ₂ (r₂′, a, b, e, …) taken to fall off geometrically, e ≈ b²/a, so the root is off by
    about |b²/(a r₂′)| s² h² (within 1.5× of the true error on the examples' roots that the
    predicted error refuses; an estimate, not a bound: a root taken on it is verified)."""
    if previous is None or previous.tau == current.tau:
        return None
    r, d = current.residual, current.slope
    h = previous.tau - current.tau
    a = (3.0 * (previous.residual - r - d * h) / h - (previous.slope - d)) / h
    b = (previous.slope - d - 2.0 * a * h) / (3.0 * h * h)
    newton = -r / d
    s = newton
    for _ in range(8):
        slope = d + s * (2.0 * a + 3.0 * b * s)
        if not slope > 0.0:  # (r rises through its root; a cubic that does not is no use)
            return None
        ds = (r + s * (d + s * (a + s * b))) / slope
        s -= ds
        if abs(ds) <= 1e-17:
            break
    predicted = abs(s - newton) * abs(s / h)
    estimated = abs(b * b / (a * d)) * s * s * h * h if a != 0.0 else float("inf")
    return HermiteRoot(current.tau + s, predicted, estimated)


def _fallback(job: DualJob, *, sized: bool) -> float:
    """τ_s by bracketing and Brent's method, or :class:`DualSupportTooLongError` (with
    ``sized=False`` :class:`PhaseDoesNotFitError`, which sizes it when asked)."""
    forward, backward, cache = job.curves.forward, job.curves.backward, job.cache
    guess = job.instant.out_time_s - 0.5 * cache.duration
    bracket = _bracket(forward, backward, cache, guess)
    if bracket is None:
        unfit = PhaseDoesNotFitError(job)
        raise unfit.sized() if sized else unfit
    lo, hi = bracket

    def r(t: float) -> float:
        value = _residual(t, forward, backward, cache)
        return 1.0 if value is None else value

    return float(brentq(r, lo, hi, xtol=1e-14, rtol=1e-15, maxiter=200))


class PhaseDoesNotFitError(InfeasiblePlanError):
    """No dual phase of the job's length fits; the longest that does is not sought yet.

    The bisection for it (:func:`_longest_phase`, about fourteen bracket searches) is most of
    the cost of a failed solve, and the replan's attempts fail and recover by the next
    adjustment far more often than they use it: :meth:`sized` finds it — once, however often
    it is asked — for the ``timing`` adjustment and for the error that reaches the user, the
    same :class:`DualSupportTooLongError` :func:`solve_dual_transitions` raises by default.
    Internal to the replan (:func:`sized` turns it into the public error).
    """

    def __init__(self, job: DualJob) -> None:
        step, duration = job.cache.step, job.cache.duration
        super().__init__(
            f"transition {step} → {step + 1}: a dual-support phase of {duration:.4f} s does "
            "not fit",
            step=step,
        )
        self.job = job
        self._sized: DualSupportTooLongError | None = None

    def sized(self) -> DualSupportTooLongError:
        """The public error, with the longest phase that fits (its bisection run once)."""
        if self._sized is None:
            self._sized = _too_long(self.job)
        return self._sized


def sized(err: InfeasiblePlanError) -> InfeasiblePlanError:
    """``err``, a :class:`PhaseDoesNotFitError` as its :class:`DualSupportTooLongError`."""
    return err.sized() if isinstance(err, PhaseDoesNotFitError) else err


def _too_long(job: DualJob) -> DualSupportTooLongError:
    duration, step = job.cache.duration, job.cache.step
    longest = _longest_phase(job)
    return DualSupportTooLongError(
        f"transition {step} → {step + 1}: a dual-support phase of {duration:.4f} s does not "
        f"fit: no start on the curve of foot {step} ends on the curve through apex "
        f"{step + 1}; the longest phase that fits is {longest:.4f} s",
        step=step,
        duration_s=duration,
        longest_duration_s=longest,
        remedy=_shorter_remedy(step, longest),
    )


def _longest_phase(job: DualJob) -> float:
    """The longest phase (s, to 0.1 ms) for which the shooting has a solution (bisection)."""
    c = job.cache
    lo, hi = 0.0, c.duration
    while hi - lo > 1e-4:
        mid = 0.5 * (lo + hi)
        guess = job.instant.out_time_s - 0.5 * mid
        shorter = BasisCache(
            surface=c.surface,
            duration=mid,
            trailing=c.trailing,
            leading=c.leading,
            gravity=c.gravity,
            step=c.step,
        )
        if _bracket(job.curves.forward, job.curves.backward, shorter, guess) is None:
            hi = mid
        else:
            lo = mid
    return lo


def _shorter_remedy(step: int, longest: float) -> str:
    """The longest phase that fits, rounded down (a shorter phase fits too), when the schema
    admits it (> 0); else switch dual support off for this transition."""
    printed = round_down(longest, 4)
    off = f"set steps[{step + 1}].dual_support.enabled = false (an instant switch)"
    if float(printed) <= 0.0 or beyond_schema("dual_support.duration_s", printed) is not None:
        return f"no dual-support phase of at least 0.0001 s fits: {off}"
    return (
        f"set steps[{step + 1}].dual_support.duration_s (or dual_support.duration_s) to at "
        f"most {printed} s, a smaller fraction, or {off}"
    )
