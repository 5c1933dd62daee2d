"""Where the contact checks look: the check grid of a plan's motion (``docs/method.md`` §6).

5 points per single-support phase (its ends included) and the odd collocation nodes of every
dual phase (11 of 21, both ends; the dual motion is known exactly there), 33 points of a
quintic blend; evaluated in a few array passes (all exact single-support pieces, lines and
blends, at once, all dual phases' nodes at once) and returned in time order.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from footplan.dynamics.pivot_bases import NODE_LOAD_RATIO
from footplan.motion.kinematics import Kinematics, on_surface, phase_kinematics
from footplan.motion.plan_motion import PlanMotion
from footplan.motion.schedule import DualPhase, Phase, SinglePhase

FloatArray = NDArray[np.float64]
SINGLE_POINTS = 5
BLEND_POINTS = 33


def check_kinematics(motion: PlanMotion) -> Kinematics:
    """The CoM on the check grid of ``motion``, in time order."""
    phases = motion.phases
    table = motion.stance_table
    chunks: list[Kinematics] = []
    singles = [p for p in phases if isinstance(p, SinglePhase)]
    duals = [p for p in phases if isinstance(p, DualPhase)]
    rest: list[Phase] = [p for p in phases if not isinstance(p, SinglePhase | DualPhase)]
    if table is not None and singles:
        u = np.linspace(0.0, 1.0, SINGLE_POINTS)
        start = np.array([p.start_time_s for p in singles])
        end = np.array([p.end_time_s for p in singles])
        t = (start[:, None] + (end - start)[:, None] * u).ravel()
        ordinal = np.repeat(np.arange(len(singles)), SINGLE_POINTS)
        x, vx, ax, y, vy, ay = table.evaluate(t, ordinal)
        steps = np.repeat([p.step for p in singles], SINGLE_POINTS)
        pos, vel, acc = on_surface(motion.surface, (x, vx, ax), (y, vy, ay))
        chunks.append(
            _chunk(t, (pos, vel, acc), steps, kind="single", load=np.full(t.size, np.nan))
        )
    else:
        rest = [*singles, *rest]
    if duals:
        sel = slice(None, None, 2)
        cols: list[list[FloatArray]] = [[] for _ in range(7)]
        for ph in duals:
            tau, kin = ph.motion.node_kinematics(
                ph.lateral_start[0], ph.lateral_start[1], ph.foot_y_trailing, ph.foot_y_leading
            )
            for col, arr in zip(cols, (ph.start_time_s + tau, *kin), strict=True):
                col.append(arr[sel])
        t, x, vx, ax, y, vy, ay = (np.concatenate(c) for c in cols)
        steps = np.repeat([p.step for p in duals], cols[0][0].size)
        load = np.tile(NODE_LOAD_RATIO[sel], len(duals))
        states = on_surface(motion.surface, (x, vx, ax), (y, vy, ay))
        chunks.append(_chunk(t, states, steps, kind="dual", load=load))
    for other in rest:  # paper-method stances and quintic blends
        count = SINGLE_POINTS if isinstance(other, SinglePhase) else BLEND_POINTS
        t = np.linspace(other.start_time_s, other.end_time_s, count)
        states = phase_kinematics(motion.surface, other, t)
        load = np.full(t.size, np.nan) if isinstance(other, SinglePhase) else other.load_ratio(t)
        chunks.append(_chunk(t, states, np.full(t.size, other.step), kind=other.kind, load=load))
    merged = Kinematics(
        time_s=np.concatenate([c.time_s for c in chunks]),
        position=np.concatenate([c.position for c in chunks]),
        velocity=np.concatenate([c.velocity for c in chunks]),
        acceleration=np.concatenate([c.acceleration for c in chunks]),
        stance_step=np.concatenate([c.stance_step for c in chunks]).astype(np.int64),
        phase=np.concatenate([c.phase for c in chunks]),
        load_ratio=np.concatenate([c.load_ratio for c in chunks]),
    )
    return merged.take(np.argsort(merged.time_s, kind="stable"))


def _chunk(
    t: FloatArray,
    states: tuple[FloatArray, FloatArray, FloatArray],
    steps: NDArray[np.int64],
    *,
    kind: str,
    load: FloatArray,
) -> Kinematics:
    pos, vel, acc = states
    return Kinematics(
        time_s=t,
        position=pos,
        velocity=vel,
        acceleration=acc,
        stance_step=np.asarray(steps, dtype=np.int64),
        phase=np.full(t.size, kind),
        load_ratio=load,
    )
