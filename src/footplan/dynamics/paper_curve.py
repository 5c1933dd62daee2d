"""The paper's constant-acceleration phase-space integration (paper Eqs. 14–16, ``docs/method.md``
§4).

ẍ = f(x, ẋ) is held constant over a time increment ε and

    ẋ_{n+1} = ẋ_n + ẍ_n ε,        x_{n+1} = x_n + ẋ_n ε + ½ ẍ_n ε²          (Eqs. 15–16)

forward in time from apex k (ε > 0) and backward from apex k+1 (ε < 0). Between two nodes the
motion is therefore exactly a parabola with the acceleration of the node it was stepped from;
:class:`PaperCurve` stores the nodes and that per-interval acceleration, so sampling reproduces
the scheme without further error. The lateral motion is stepped with the same scheme on the
same nodes (ÿ = λ_n (y − y_f), λ = ω² on a line, (g + c ẋ²)/H on a blend, §10). The scheme is
first order in ε (measured in the tests).
"""

from __future__ import annotations

import bisect
import itertools
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplan.dynamics.exact_curve import IDENTITY, compose
from footplan.dynamics.pendulum import check_blend_height, omega_squared
from footplan.dynamics.surface import ComSurface
from footplan.errors import InfeasiblePlanError, ScenarioError

FloatArray = NDArray[np.float64]

MAX_NODES = 20_000_000
MAX_PAPER_NODES = 5_000_000  # per plan (~0.3 GB, under a minute); FOOTPLAN_MAX_PAPER_NODES
MAX_TIME_STEP_S = 0.05  # the largest ε plan() accepts


COARSE_TIME_STEP_S = 1e-3  # the estimate of a plan's node count steps at this ε
ESTIMATE_MARGIN = 1.1  # the estimate's allowance for the scheme's first-order time error

Foothold = tuple[float, float, float]  # (x, z of the foot, apex velocity)


def paper_node_bound(steps: Sequence[Foothold], time_step: float) -> float:
    """An upper bound on the nodes the paper integration of a plan steps through.

    Transition k integrates forward from apex k over Δx_k = x_{k+1} − x_k and backward from apex
    k+1 over the same Δx_k; away from its apex the CoM speeds up (ẍ = ω² (x − x_f) points away
    from the foot), so each curve lasts at most Δx_k / v and takes at most Δx_k / (v ε) + 2
    nodes, v its apex velocity.
    """
    total = 0.0
    for (xa, _, va), (xb, _, vb) in itertools.pairwise(steps):
        total += abs(xb - xa) * (1.0 / va + 1.0 / vb) / time_step + 4.0
    return total


def paper_node_estimate(
    surface: ComSurface, steps: Sequence[Foothold], *, gravity: float, time_step: float
) -> float:
    """The nodes the paper integration at ε = ``time_step`` steps through, estimated as
    ``ESTIMATE_MARGIN`` · Σ T_c / ε from the duration T_c of every curve integrated at
    ``COARSE_TIME_STEP_S`` (a curve that cannot be integrated so coarsely counts its
    :func:`paper_node_bound`). Proportional to 1/ε."""
    coarse = COARSE_TIME_STEP_S
    total = 0.0
    for a, b in itertools.pairwise(steps):
        for (foot_x, foot_z, v), limit in ((a, b[0]), (b, a[0])):
            try:
                curve = integrate_paper_curve(
                    surface,
                    step=0,
                    foot_x=foot_x,
                    foot_z=foot_z,
                    gravity=gravity,
                    anchor_x=foot_x,
                    anchor_velocity=v,
                    x_limit=limit,
                    time_step=coarse,
                )
                total += abs(curve.time_high - curve.time_low) + 2.0 * coarse
            except InfeasiblePlanError:  # the real integration will say why, if it fails too
                total += abs(limit - foot_x) / v + 2.0 * coarse
    return ESTIMATE_MARGIN * total / time_step


def node_cap() -> int:
    """``MAX_PAPER_NODES``, or the value of the environment variable FOOTPLAN_MAX_PAPER_NODES
    (a positive integer)."""
    raw = os.environ.get("FOOTPLAN_MAX_PAPER_NODES")
    if raw is None:
        return MAX_PAPER_NODES
    try:
        cap = int(raw)
    except ValueError:
        cap = 0
    if cap <= 0:
        raise ScenarioError(
            f"FOOTPLAN_MAX_PAPER_NODES = {raw!r} is not a positive integer",
            location="FOOTPLAN_MAX_PAPER_NODES",
            remedy=f"unset it (the cap is then {MAX_PAPER_NODES:,} nodes) or give a count",
        )
    return cap


def check_paper_nodes(
    surface: ComSurface, steps: Sequence[Foothold], *, gravity: float, time_step: float
) -> None:
    """Refuse (:class:`~footplan.errors.ScenarioError`, exit 2) a paper-method plan whose node
    count passes the cap (:func:`node_cap`), before integrating it, naming the ε that fits.

    The cheap :func:`paper_node_bound` clears most plans; past the cap, the estimate
    :func:`paper_node_estimate` decides. It falls as 1/ε, so ε · estimate / cap, rounded up
    to two significant digits, fits.
    """
    cap = node_cap()
    if paper_node_bound(steps, time_step) <= cap:
        return
    nodes = paper_node_estimate(surface, steps, gravity=gravity, time_step=time_step)
    if nodes <= cap:
        return
    fit = time_step * nodes / cap
    digits = -math.floor(math.log10(fit)) + 1
    suggestion = math.ceil(fit * 10**digits) / 10**digits
    if suggestion > MAX_TIME_STEP_S:
        remedy = (
            f"no time step up to {MAX_TIME_STEP_S} s fits these {len(steps)} steps under the "
            "cap: use the exact method, or raise the cap with FOOTPLAN_MAX_PAPER_NODES"
        )
    else:
        remedy = (
            f"use a time step of at least {suggestion:.2g} s (--time-step {suggestion:.2g}), "
            "the exact method, or raise the cap with FOOTPLAN_MAX_PAPER_NODES"
        )
    raise ScenarioError(
        f"the paper integration at ε = {time_step:g} s would step through about "
        f"{nodes:,.0f} nodes, more than the cap of {cap:,} (its memory and time grow with "
        "the node count)",
        location="time_step",
        remedy=remedy,
    )


@dataclass(frozen=True, kw_only=True)
class PaperCurve:
    """Nodes of the scheme over one stance foot, sorted by time (time 0 at the anchor).

    ``interval_acceleration[i]`` and ``interval_lambda[i]`` (λ, ω² on a line) hold on
    [times[i], times[i+1]].
    """

    step: int
    foot_x: float
    foot_z: float
    times: FloatArray
    x: FloatArray
    velocity: FloatArray
    interval_acceleration: FloatArray
    interval_lambda: FloatArray

    @property
    def x_low(self) -> float:
        return float(self.x[0])

    @property
    def x_high(self) -> float:
        return float(self.x[-1])

    @property
    def time_low(self) -> float:
        return float(self.times[0])

    @property
    def time_high(self) -> float:
        return float(self.times[-1])

    def velocity_at(self, x: float) -> float:
        """ẋ at x, linear interpolation between nodes (as the demo's crossing search does)."""
        return float(np.interp(x, self.x, self.velocity))

    def acceleration_at(self, x: float) -> float:
        """ẍ of the scheme's interval containing x."""
        i = int(
            np.clip(
                np.searchsorted(self.x, x, side="right") - 1, 0, len(self.interval_acceleration) - 1
            )
        )
        return float(self.interval_acceleration[i])

    def time_at(self, x: float) -> float:
        return float(np.interp(x, self.x, self.times))

    def _interval(self, times: FloatArray) -> NDArray[np.intp]:
        n = len(self.interval_acceleration)
        return np.clip(np.searchsorted(self.times, times, side="right") - 1, 0, n - 1)

    def state_at_time(self, t: float) -> tuple[float, float]:
        """(x, ẋ) at one time, on the scheme's parabola."""
        x, v, _ = self.state_at(np.array([t]))
        return float(x[0]), float(v[0])

    def state_at(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(x, ẋ, ẍ) at ``times``: the scheme's parabola on each interval."""
        times = np.asarray(times, dtype=float)
        i = self._interval(times)
        tau = times - self.times[i]
        a = self.interval_acceleration[i]
        v = self.velocity[i] + a * tau
        x = self.x[i] + self.velocity[i] * tau + 0.5 * a * tau * tau
        return x, v, a.copy()

    def lam_at(self, times: FloatArray) -> FloatArray:
        """λ of the scheme's interval holding each time (ω² on a line)."""
        return np.asarray(self.interval_lambda[self._interval(np.asarray(times, dtype=float))])

    def cut(
        self,
        t_low: float,
        t_high: float,
        *,
        x_low: float,
        x_high: float,
        v_low: float,
        v_high: float,
    ) -> PaperCurve:
        """The curve restricted to [t_low, t_high], with end nodes set to the given states."""
        inner = (self.times > t_low) & (self.times < t_high)
        idx = np.flatnonzero(inner)
        times = np.concatenate(([t_low], self.times[idx], [t_high]))
        x = np.concatenate(([x_low], self.x[idx], [x_high]))
        v = np.concatenate(([v_low], self.velocity[idx], [v_high]))
        mids = 0.5 * (times[:-1] + times[1:])
        j = self._interval(mids)
        return PaperCurve(
            step=self.step,
            foot_x=self.foot_x,
            foot_z=self.foot_z,
            times=times,
            x=x,
            velocity=v,
            interval_acceleration=self.interval_acceleration[j],
            interval_lambda=self.interval_lambda[j],
        )

    def _steps(self, t_from: float, t_to: float) -> list[tuple[float, float]]:
        lo = bisect.bisect_left(self.times.tolist(), t_from)
        out = []
        ts = self.times
        for i in range(max(lo - 1, 0), len(ts) - 1):
            a, b = max(ts[i], t_from), min(ts[i + 1], t_to)
            if b > a:
                out.append((float(self.interval_lambda[i]), float(b - a)))
            if ts[i + 1] >= t_to:
                break
        return out

    def lateral_transfer(self, t_from: float, t_to: float) -> tuple[float, float, float, float]:
        """Product of the scheme's one-step matrices [[1 + ½ω²ε², ε], [ω²ε, 1]]."""
        phi = IDENTITY
        for w2, dt in self._steps(t_from, t_to):
            phi = compose((1.0 + 0.5 * w2 * dt * dt, dt, w2 * dt, 1.0), phi)
        return phi

    def _lateral_nodes(
        self, e0: float, ve0: float, t_from: float, t_to: float
    ) -> tuple[list[float], list[float], list[float], list[float]]:
        ts, es, ves, aes = [t_from], [e0], [ve0], []
        e, ve, t = e0, ve0, t_from
        for w2, dt in self._steps(t_from, t_to):
            ae = w2 * e
            e, ve = e + ve * dt + 0.5 * ae * dt * dt, ve + ae * dt
            t += dt
            ts.append(t)
            es.append(e)
            ves.append(ve)
            aes.append(ae)
        return ts, es, ves, aes

    def lateral_state_at(
        self, e0: float, ve0: float, t_from: float, times: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        times = np.asarray(times, dtype=float)
        t_to = float(times.max()) if times.size else t_from
        ts, es, ves, aes = self._lateral_nodes(e0, ve0, t_from, max(t_to, t_from))
        if not aes:
            return np.full_like(times, e0), np.full_like(times, ve0), np.zeros_like(times)
        tn = np.asarray(ts)
        i = np.clip(np.searchsorted(tn, times, side="right") - 1, 0, len(aes) - 1)
        tau = times - tn[i]
        a = np.asarray(aes)[i]
        v = np.asarray(ves)[i] + a * tau
        e = np.asarray(es)[i] + np.asarray(ves)[i] * tau + 0.5 * a * tau * tau
        return e, v, a

    def lateral_speed_peak(
        self, e0: float, ve0: float, t_from: float, t_to: float
    ) -> tuple[float, float]:
        ts, _, ves, _ = self._lateral_nodes(e0, ve0, t_from, t_to)
        speeds = np.abs(np.asarray(ves))
        i = int(np.argmax(speeds))
        return float(speeds[i]), ts[i]


def integrate_paper_curve(
    surface: ComSurface,
    *,
    step: int,
    foot_x: float,
    foot_z: float,
    gravity: float,
    anchor_x: float,
    anchor_velocity: float,
    x_limit: float,
    time_step: float,
) -> PaperCurve:
    """Step Eqs. 15–16 from the anchor until x passes ``x_limit``.

    Forward (x_limit > anchor_x) uses ε = +time_step, backward uses ε = −time_step. The last
    node lies beyond ``x_limit`` so that every x of [anchor, limit] can be interpolated.
    """
    forward = x_limit > anchor_x
    eps = time_step if forward else -time_step
    lo, hi = (anchor_x, x_limit) if forward else (x_limit, anchor_x)
    segs = surface.segments_between(lo, hi)
    # per piece: ω² on a line; (c, H_f) on a blend, where λ = (g + c ẋ²)/(H_f − (c/2) d²)
    w2s = [
        0.0 if s.is_blend else omega_squared(s, foot_x, foot_z, gravity, step=step) for s in segs
    ]
    blend = [
        (s.curvature, check_blend_height(s, (s.x_start, s.x_end), foot_x, foot_z, step=step))
        if s.is_blend
        else None
        for s in segs
    ]
    bounds = [s.x_end for s in segs] if forward else [s.x_start for s in segs]
    j = 0 if forward else len(segs) - 1
    x, v, t = anchor_x, anchor_velocity, 0.0
    xs, vs, ts, accs, w2n = [x], [v], [t], [], []
    n = 0
    while (x <= x_limit) if forward else (x >= x_limit):
        if forward:
            while j < len(segs) - 1 and x >= bounds[j]:
                j += 1
        else:
            while j > 0 and x <= bounds[j]:
                j -= 1
        b = blend[j]
        if b is None:
            w2 = w2s[j]
        else:
            d = x - foot_x
            w2 = (gravity + b[0] * v * v) / (b[1] - 0.5 * b[0] * d * d)
        acc = w2 * (x - foot_x)
        x, v, t = x + v * eps + 0.5 * acc * eps * eps, v + acc * eps, t + eps
        if v <= 0.0:
            raise InfeasiblePlanError(
                f"step {step}: the paper integration stops at x = {x:.4f} m (ẋ reaches 0) "
                f"and the CoM falls back over foot {step}",
                step=step,
                remedy="raise the apex velocity of this step or flatten the CoM surface near it",
            )
        xs.append(x)
        vs.append(v)
        ts.append(t)
        accs.append(acc)
        w2n.append(w2)
        n += 1
        if n > MAX_NODES:
            raise InfeasiblePlanError(
                f"step {step}: the paper integration needs more than {MAX_NODES} steps",
                step=step,
                remedy="use a larger --time-step or the exact method",
            )
    if not forward:
        xs.reverse()
        vs.reverse()
        ts.reverse()
        accs.reverse()
        w2n.reverse()
    return PaperCurve(
        step=step,
        foot_x=foot_x,
        foot_z=foot_z,
        times=np.asarray(ts),
        x=np.asarray(xs),
        velocity=np.asarray(vs),
        interval_acceleration=np.asarray(accs),
        interval_lambda=np.asarray(w2n),
    )


def join_paper_curves(left: PaperCurve, right: PaperCurve) -> PaperCurve:
    """Join two curves of one foot that share a node (left's last is right's first)."""
    return PaperCurve(
        step=left.step,
        foot_x=left.foot_x,
        foot_z=left.foot_z,
        times=np.concatenate((left.times, right.times[1:])),
        x=np.concatenate((left.x, right.x[1:])),
        velocity=np.concatenate((left.velocity, right.velocity[1:])),
        interval_acceleration=np.concatenate(
            (left.interval_acceleration, right.interval_acceleration)
        ),
        interval_lambda=np.concatenate((left.interval_lambda, right.interval_lambda)),
    )
