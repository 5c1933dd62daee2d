"""Plot-ready data extracted from a plan and its samples (numpy only, no matplotlib).

The figures and the report share these helpers so that every figure colours the feet, names the
phases and splits the samples the same way.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from footplan.results.records import Plan
    from footplan.results.trajectory import Trajectory

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

DEFAULT_RATE_HZ = 500.0
"""Sample rate (Hz) the figures use when no trajectory is given."""


@dataclass(frozen=True)
class ScheduleSpan:
    """One contact phase: [start, end] s, ``kind`` "single"/"dual"/"blend", the stance step
    (the trailing one in two-foot phases) and, in single support, the stance side."""

    start_s: float
    end_s: float
    kind: str
    step: int
    side: str | None

    @property
    def label(self) -> str:
        if self.kind == "single":
            return f"single support ({self.side})"
        if self.kind == "blend":
            return "two feet (quintic blend)"
        return "dual support"


@dataclass(frozen=True)
class Run:
    """A contiguous run of samples ``[i0, i1)`` in one phase of one stance step."""

    i0: int
    i1: int
    kind: str
    step: int
    side: str | None


def trajectory_of(plan: Plan, trajectory: Trajectory | None, rate_hz: float) -> Trajectory:
    """The given trajectory, or the plan sampled at ``rate_hz`` (Hz)."""
    return trajectory if trajectory is not None else plan.sample(rate_hz)


def schedule(plan: Plan, trajectory: Trajectory | None = None) -> list[ScheduleSpan]:
    """The contact schedule in time order, from the plan's phases (exact times).

    Falls back to the runs of the trajectory's ``phase`` column when the plan has no phases.
    """
    sides = [s.side for s in plan.steps]
    phases = getattr(plan, "phases", None)
    if phases:
        out = []
        for ph in phases:
            kind = str(getattr(ph, "kind", "single"))
            step = int(ph.step)
            out.append(
                ScheduleSpan(
                    float(ph.start_time_s),
                    float(ph.end_time_s),
                    kind,
                    step,
                    sides[step] if kind == "single" else None,
                )
            )
        return out
    if trajectory is None:
        return [
            ScheduleSpan(s.stance_start_time_s, s.stance_end_time_s, "single", s.index, s.side)
            for s in plan.steps
        ]
    t = trajectory.time_s
    spans = []
    for r in runs(plan, trajectory):
        end = t[r.i1] if r.i1 < t.size else t[-1]
        spans.append(ScheduleSpan(float(t[r.i0]), float(end), r.kind, r.step, r.side))
    return spans


def runs(plan: Plan, trajectory: Trajectory) -> list[Run]:
    """Contiguous runs of samples with the same phase and stance step."""
    phase = np.asarray(trajectory.phase).astype(str)
    stance = np.asarray(trajectory.stance_step)
    n = phase.size
    if n == 0:
        return []
    change = np.flatnonzero((phase[1:] != phase[:-1]) | (stance[1:] != stance[:-1])) + 1
    starts = np.concatenate(([0], change))
    ends = np.concatenate((change, [n]))
    sides = [s.side for s in plan.steps]
    out = []
    for a, b in zip(starts, ends, strict=True):
        kind = str(phase[a])
        step = int(stance[a])
        out.append(Run(int(a), int(b), kind, step, sides[step] if kind == "single" else None))
    return out


def run_slice(r: Run, n: int) -> slice:
    """Samples of a run, extended by one sample on each side so that runs join visually."""
    return slice(max(r.i0 - 1, 0), min(r.i1 + 1, n))


def foot_steps(plan: Plan, trajectory: Trajectory) -> tuple[IntArray, IntArray]:
    """Per sample, the step whose foot is the left / right foot in contact (−1: in the air)."""
    n_steps = len(plan.steps)
    is_left = np.array([s.side == "left" for s in plan.steps])
    stance = np.asarray(trajectory.stance_step, dtype=np.int64)
    two = np.asarray(trajectory.phase).astype(str) != "single"
    lead = np.minimum(stance + 1, n_steps - 1)
    left = np.full(stance.size, -1, dtype=np.int64)
    right = np.full(stance.size, -1, dtype=np.int64)
    left[is_left[stance]] = stance[is_left[stance]]
    right[~is_left[stance]] = stance[~is_left[stance]]
    lead_left = two & is_left[lead] & (lead != stance)
    lead_right = two & ~is_left[lead] & (lead != stance)
    left[lead_left] = lead[lead_left]
    right[lead_right] = lead[lead_right]
    return left, right


@dataclass(frozen=True)
class FootForces:
    """Normal and tangential force (N) and the friction coefficient needed, per foot and sample.

    NaN where the foot is in the air. ``mu`` is the foot's friction coefficient.
    """

    normal: FloatArray
    tangential: FloatArray
    required_mu: FloatArray
    mu: FloatArray


def foot_forces(plan: Plan, trajectory: Trajectory, side: str) -> FootForces:
    """Split the ground force on the ``side`` foot along its contact normal."""
    sc = plan.scenario
    left, right = foot_steps(plan, trajectory)
    idx = left if side == "left" else right
    force = trajectory.force_left if side == "left" else trajectory.force_right
    normals = np.array([sc.normal_of(k) for k in range(len(plan.steps))])
    mus = np.array([sc.friction_of(k) for k in range(len(plan.steps))])
    on = idx >= 0
    n = normals[np.where(on, idx, 0)]
    fn = np.einsum("ij,ij->i", force, n)
    ft = np.linalg.norm(force - fn[:, None] * n, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(fn > 1e-9, ft / np.where(fn > 1e-9, fn, 1.0), np.nan)
    nan = np.full(fn.size, np.nan)
    return FootForces(
        normal=np.where(on, fn, nan),
        tangential=np.where(on, ft, nan),
        required_mu=np.where(on, ratio, nan),
        mu=np.where(on, mus[np.where(on, idx, 0)], nan),
    )


def swing_paths(trajectory: Trajectory) -> dict[str, FloatArray]:
    """``{"left": N×3, "right": N×3}`` foot positions when the trajectory has them."""
    out: dict[str, FloatArray] = {}
    for side in ("left", "right"):
        arr = getattr(trajectory, f"{side}_foot_position", None)
        if arr is None:
            continue
        a = np.asarray(arr, dtype=float)
        if a.ndim == 2 and a.shape[1] == 3 and a.shape[0] == trajectory.time_s.size:
            out[side] = a
    return out


def terrain_of(plan: Plan) -> Any | None:
    """The plan's terrain (an object with a vectorised ``height(x, y)``), if any."""
    terrain = getattr(plan, "terrain", None)
    if terrain is None or not callable(getattr(terrain, "height", None)):
        return None
    return terrain


def terrain_height(terrain: Any, x: FloatArray, y: FloatArray) -> FloatArray | None:
    """Vectorised terrain height (m), or None if the terrain cannot be evaluated."""
    try:
        z = np.asarray(terrain.height(x, y), dtype=float)
    except Exception:  # a forthcoming API: never let a figure fail because of it
        return None
    if z.shape != np.broadcast(x, y).shape or not np.all(np.isfinite(z)):
        return None
    return z


def instant_switch_curves(
    plan: Plan, k: int, points: int = 60
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, float, float] | None:
    """What an instant switch k → k+1 would be: the two full phase curves and their crossing.

    Returns (x_fwd, v_fwd, x_bwd, v_bwd, x_cross, v_cross): foot k's curve from its apex to
    the crossing and foot k+1's from the crossing to its apex (closed forms, ``docs/method.md``
    §3); None when they cannot be built (e.g. the curves do not cross).
    """
    try:
        from footplan.dynamics.exact_curve import build_exact_curve

        g = plan.scenario.gravity
        sa, sb = plan.steps[k], plan.steps[k + 1]
        (ax_, _, az), (bx, _, bz) = sa.foot_position_world, sb.foot_position_world
        fwd = build_exact_curve(
            plan.surface,
            step=k,
            foot_x=ax_,
            foot_z=az,
            gravity=g,
            anchor_x=ax_,
            anchor_velocity=sa.apex_velocity,
            x_low=ax_,
            x_high=bx,
        )
        bwd = build_exact_curve(
            plan.surface,
            step=k + 1,
            foot_x=bx,
            foot_z=bz,
            gravity=g,
            anchor_x=bx,
            anchor_velocity=sb.apex_velocity,
            x_low=ax_,
            x_high=bx,
        )
        lo, hi = ax_, bx

        def gap(x: float) -> float:
            return float(fwd.velocity_at(x) ** 2 - bwd.velocity_at(x) ** 2)

        if not gap(lo) < 0.0 < gap(hi):
            return None
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            if gap(mid) < 0.0:
                lo = mid
            else:
                hi = mid
        xc = 0.5 * (lo + hi)
        xf = np.linspace(ax_, xc, points)
        xb = np.linspace(xc, bx, points)
        vf = np.array([fwd.velocity_at(float(x)) for x in xf])
        vb = np.array([bwd.velocity_at(float(x)) for x in xb])
        return xf, vf, xb, vb, xc, float(fwd.velocity_at(xc))
    except Exception:  # an internal API: the figure simply omits these curves
        return None
