"""Shooting solve of a dual-support transition (SPEC §6).

The phase of length T starts on the forward phase curve of foot k at τ_s after apex k and must
end on the backward curve of foot k+1 (the one through apex k+1), so every apex velocity is
still met. With T fixed, τ_s is the one unknown:

    r(τ_s) = ẋ_end(τ_s) − ẋ_{k+1}(x_end(τ_s)) = 0,      0 ≤ τ_s,  x_end < x_{k+1}.

Starting later means starting faster, so r increases with τ_s. Newton's method from the guess
τ_sw − T/2 (the instant switch, centred), with the exact derivative of the phase map
(:func:`footplan.phase_map.phase_map`), converges in about three evaluations; all transitions
of a plan iterate together, each phase-map evaluation batched over those not yet converged.
Should Newton fail for a transition, its root is bracketed by stepping out from the guess and
found by Brent's method to 1e-14 s. When no start works, the longest T that fits is found by
bisection and reported.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from footplan.dynamics.dual_phase_map import BasisBank, dual_motions, phase_map
from footplan.dynamics.moving_pivot import BasisCache, DualPhaseMotion, check_moving_forward
from footplan.dynamics.stance_motion import StanceMotion
from footplan.errors import DualSupportTooLongError
from footplan.kernels import compiled
from footplan.planning.transition import Switch


@dataclass(frozen=True)
class DualSwitch:
    """A solved dual-support transition k → k+1.

    ``start_after_apex`` is τ_s (from apex k to the phase start); ``end_before_apex`` the time
    from the phase end to apex k+1; ``motion`` the CoM during the phase.
    """

    start_after_apex: float
    duration: float
    end_before_apex: float
    start_x: float
    start_velocity: float
    end_x: float
    end_velocity: float
    motion: DualPhaseMotion


def _slope(
    forward: StanceMotion,
    backward: StanceMotion,
    x0: float,
    v0: float,
    x_end: float,
    v_end: float,
    jac: list[float],
) -> tuple[float, float] | None:
    """(r, dr/dτ) from one phase-map evaluation (``None`` past apex k+1).

    dr/dτ = (∂ẋ_e − (dẋ_{k+1}/dx) ∂x_e) · (ẋ₀, ẍ₀), with ∂(x_e, ẋ_e)/∂(x₀, ẋ₀) the phase's
    Jacobian and dẋ/dx = ẍ/ẋ along the backward curve.
    """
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
        forward,
        backward,
        x0,
        v0,
        float(result.x_end[0]),
        float(result.v_end[0]),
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
            return _bracket_below_limit(forward, backward, cache, lo, hi)
        return lo, hi
    while True:
        hi = min(lo + step, tau_max)
        r_hi = _residual(hi, forward, backward, cache)
        if r_hi is None:
            return _bracket_below_limit(forward, backward, cache, lo, hi)
        if r_hi >= 0.0:
            return lo, hi
        if hi == tau_max:
            return None
        lo, step = hi, 2.0 * step


def _bracket_below_limit(
    forward: StanceMotion, backward: StanceMotion, cache: BasisCache, lo: float, hi: float
) -> tuple[float, float] | None:
    """r(lo) < 0 and the phase from ``hi`` overshoots apex k+1: look for r ≥ 0 in between."""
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
Job = tuple[StanceMotion, StanceMotion, Switch, BasisCache]  # forward, backward, instant, phase


def solve_dual_transitions(jobs: Sequence[Job]) -> list[DualSwitch]:
    """Solve transitions k → k+1 (forward curve of k, backward curve through apex k+1, the
    instant switch, and the phase's :class:`BasisCache`), all together.

    :func:`footplan.moving_pivot.prepare_caches` can fill the caches in one solve beforehand.
    Raises :class:`DualSupportTooLongError` for the first transition whose phase does not fit.
    """
    if not jobs:
        return []
    caches = [job[3] for job in jobs]
    bank = BasisBank(caches) if compiled("phase_map") is not None else None  # arrays for numba
    taus = [
        tau if tau is not None else _fallback(*job)
        for tau, job in zip(_newton(jobs, bank), jobs, strict=True)
    ]
    starts = [job[0].state_at_time(tau) for job, tau in zip(jobs, taus, strict=True)]
    motions = dual_motions(
        caches, np.array([s[0] for s in starts]), np.array([s[1] for s in starts]), bank=bank
    )
    out = []
    for (_, backward, _, cache), tau, (x0, v0), motion in zip(
        jobs, taus, starts, motions, strict=True
    ):
        check_moving_forward(motion)
        x_end, v_end = motion.end_state
        out.append(
            DualSwitch(
                start_after_apex=tau,
                duration=cache.duration,
                end_before_apex=-backward.time_at(x_end),
                start_x=x0,
                start_velocity=v0,
                end_x=x_end,
                end_velocity=v_end,
                motion=motion,
            )
        )
    return out


def _newton(jobs: Sequence[Job], bank: BasisBank | None) -> list[float | None]:
    """Newton iterations on r(τ) from the centred guesses, every transition at once
    (quadratic: ~3 evaluations, stopping once the predicted error is below 1e-11 s); ``None``
    for a transition whose iterates leave the valid range or do not converge in 10 (the caller
    then brackets its root and uses Brent's method)."""
    taus: list[float | None] = [None] * len(jobs)
    tau = [min(max(i.time_after_apex - 0.5 * c.duration, 0.0), f.time_high) for f, _, i, c in jobs]
    last_step = [float("inf")] * len(jobs)
    active = list(range(len(jobs)))
    for _ in range(10):
        if not active:
            break
        starts = [jobs[j][0].state_at_time(tau[j]) for j in active]
        subset = bank.select(active) if bank and len(active) < len(jobs) else bank
        result = phase_map(
            [jobs[j][3] for j in active],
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
            forward, backward = jobs[j][0], jobs[j][1]
            out = _slope(forward, backward, x0, v0, x_end, v_end, jac)
            if out is None or out[1] <= 0.0:
                continue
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
            else:
                last_step[j] = abs(step)
                still.append(j)
        active = still
    return taus


def _fallback(
    forward: StanceMotion, backward: StanceMotion, instant: Switch, cache: BasisCache
) -> float:
    """τ_s by bracketing and Brent's method, or :class:`DualSupportTooLongError`."""
    surface, duration, step = cache.surface, cache.duration, cache.step
    trailing, leading, gravity = cache.trailing, cache.leading, cache.gravity
    guess = instant.time_after_apex - 0.5 * duration
    bracket = _bracket(forward, backward, cache, guess)
    if bracket is None:
        longest = _longest_phase(
            lambda length: BasisCache(surface, length, trailing, leading, gravity, step),
            forward,
            backward,
            instant,
            duration,
        )
        raise DualSupportTooLongError(
            f"transition {step} → {step + 1}: a dual-support phase of {duration:.4f} s does not "
            f"fit: no start on the curve of foot {step} ends on the curve through apex "
            f"{step + 1}; the longest phase that fits is {longest:.4f} s",
            step=step,
            duration_s=duration,
            longest_duration_s=longest,
            remedy=(
                f"set steps[{step + 1}].dual_support.duration (or [dual_support].duration) "
                f"to at most {longest:.4f} s, or a smaller fraction"
            ),
        )
    lo, hi = bracket

    def r(t: float) -> float:
        value = _residual(t, forward, backward, cache)
        return 1.0 if value is None else value

    return float(brentq(r, lo, hi, xtol=1e-14, rtol=1e-15, maxiter=200))


def _longest_phase(
    cache_for: Callable[[float], BasisCache],
    forward: StanceMotion,
    backward: StanceMotion,
    instant: Switch,
    duration: float,
) -> float:
    """The longest phase (s, to 0.1 ms) for which the shooting has a solution (bisection)."""
    lo, hi = 0.0, duration
    while hi - lo > 1e-4:
        mid = 0.5 * (lo + hi)
        guess = instant.time_after_apex - 0.5 * mid
        if _bracket(forward, backward, cache_for(mid), guess) is None:
            hi = mid
        else:
            lo = mid
    return lo
