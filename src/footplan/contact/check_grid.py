"""Where the contact checks look: the probe grid and the check grid of a plan's motion
(``docs/method.md`` §6).

The *probe grid* — what the friction search screens first (:mod:`footplan.contact.cone_search`)
— holds ``PROBE_SINGLE`` = 9 evenly spaced times per single-support phase (its ends included)
and all 21 collocation nodes of every dual phase (where the dual motion is known exactly),
evaluated in a few array passes (all exact single-support pieces, lines and blends, at once
through the stance table; all dual phases' nodes at once).

The *check grid* — where the loads, legs and clearance are checked — is every other probe
point of each phase (5 per single-support phase, the odd collocation nodes 11 of 21 of a dual
phase, both ends included: the probe grid's own values, not evaluated again) and 33 points of
a quintic blend, in time order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplan.dynamics.pivot_bases import NODE_LOAD_RATIO
from footplan.motion.kinematics import Kinematics, on_surface, phase_kinematics
from footplan.motion.plan_motion import PlanMotion
from footplan.motion.schedule import DualPhase, SinglePhase

FloatArray = NDArray[np.float64]
SINGLE_POINTS = 5
PROBE_SINGLE = 2 * SINGLE_POINTS - 1  # the check grid's points and those halfway between
BLEND_POINTS = 33


@dataclass(frozen=True, kw_only=True)
class ProbeGrid:
    """The CoM on the probe grid of a plan (module docstring): ``kinematics`` phase by phase —
    the single-support phases first, then the dual ones, each in time order — with each point's
    ``phase`` (its index in ``motion.phases``) and whether it is on the check grid
    (``on_check_grid``: every other point of its phase, from the first)."""

    kinematics: Kinematics
    phase: NDArray[np.intp]
    on_check_grid: NDArray[np.bool_]


def probe_grid(motion: PlanMotion) -> ProbeGrid:
    """The CoM at the probe points of ``motion``'s single and dual phases."""
    phases = motion.phases
    table = motion.stance_table
    singles = [i for i, p in enumerate(phases) if isinstance(p, SinglePhase)]
    duals = [i for i, p in enumerate(phases) if isinstance(p, DualPhase)]
    chunks: list[Kinematics] = []
    index: list[NDArray[np.intp]] = []
    if table is not None and singles:
        u = np.linspace(0.0, 1.0, PROBE_SINGLE)
        start = np.array([phases[i].start_time_s for i in singles])
        end = np.array([phases[i].end_time_s for i in singles])
        t = (start[:, None] + (end - start)[:, None] * u).ravel()
        x, vx, ax, y, vy, ay = table.evaluate(t, np.repeat(np.arange(len(singles)), u.size))
        states = on_surface(motion.surface, (x, vx, ax), (y, vy, ay))
        steps = np.repeat([phases[i].step for i in singles], u.size)
        chunks.append(_chunk(t, states, steps, kind="single", load=np.full(t.size, np.nan)))
        index.append(np.repeat(np.asarray(singles, dtype=np.intp), u.size))
    else:  # paper-method stances: phase by phase
        for i in singles:
            ph = phases[i]
            t = np.linspace(ph.start_time_s, ph.end_time_s, PROBE_SINGLE)
            states = phase_kinematics(motion.surface, ph, t)
            load = np.full(t.size, np.nan)
            chunks.append(_chunk(t, states, np.full(t.size, ph.step), kind="single", load=load))
            index.append(np.full(t.size, i, dtype=np.intp))
    if duals:
        cols: list[list[FloatArray]] = [[] for _ in range(7)]
        for i in duals:
            ph = phases[i]
            assert isinstance(ph, DualPhase)
            tau, kin = ph.motion.node_kinematics(
                ph.lateral_start[0], ph.lateral_start[1], ph.foot_y_trailing, ph.foot_y_leading
            )
            for col, arr in zip(cols, (ph.start_time_s + tau, *kin), strict=True):
                col.append(arr)
        t, x, vx, ax, y, vy, ay = (np.concatenate(c) for c in cols)
        count = cols[0][0].size
        steps = np.repeat([phases[i].step for i in duals], count)
        load = np.tile(NODE_LOAD_RATIO, len(duals))
        states = on_surface(motion.surface, (x, vx, ax), (y, vy, ay))
        chunks.append(_chunk(t, states, steps, kind="dual", load=load))
        index.append(np.repeat(np.asarray(duals, dtype=np.intp), count))
    if not chunks:
        empty = _chunk(np.empty(0), _no_states(), np.empty(0), kind="single", load=np.empty(0))
        return ProbeGrid(
            kinematics=empty, phase=np.empty(0, np.intp), on_check_grid=np.empty(0, bool)
        )
    phase = np.concatenate(index)
    first = np.flatnonzero(np.r_[True, phase[1:] != phase[:-1]])  # each phase's first point
    offset = np.arange(phase.size) - np.repeat(first, np.diff(np.r_[first, phase.size]))
    return ProbeGrid(kinematics=_join(chunks), phase=phase, on_check_grid=offset % 2 == 0)


def check_kinematics(motion: PlanMotion, probe: ProbeGrid | None = None) -> Kinematics:
    """The CoM on the check grid of ``motion``, in time order (from ``probe``, the probe grid
    of ``motion``, when given)."""
    probe = probe_grid(motion) if probe is None else probe
    chunks = [probe.kinematics.take(np.flatnonzero(probe.on_check_grid))]
    for other in motion.phases:  # quintic blends
        if isinstance(other, SinglePhase | DualPhase):
            continue
        t = np.linspace(other.start_time_s, other.end_time_s, BLEND_POINTS)
        states = phase_kinematics(motion.surface, other, t)
        chunks.append(
            _chunk(
                t, states, np.full(t.size, other.step), kind=other.kind, load=other.load_ratio(t)
            )
        )
    merged = _join(chunks)
    return merged.take(np.argsort(merged.time_s, kind="stable"))


def _join(chunks: list[Kinematics]) -> Kinematics:
    return Kinematics(
        time_s=np.concatenate([c.time_s for c in chunks]),
        position=np.concatenate([c.position for c in chunks]),
        velocity=np.concatenate([c.velocity for c in chunks]),
        acceleration=np.concatenate([c.acceleration for c in chunks]),
        stance_step=np.concatenate([c.stance_step for c in chunks]).astype(np.int64),
        phase=np.concatenate([c.phase for c in chunks]),
        load_ratio=np.concatenate([c.load_ratio for c in chunks]),
    )


def _no_states() -> tuple[FloatArray, FloatArray, FloatArray]:
    return np.empty((0, 3)), np.empty((0, 3)), np.empty((0, 3))


def _chunk(
    t: FloatArray,
    states: tuple[FloatArray, FloatArray, FloatArray],
    steps: NDArray[np.int64] | FloatArray,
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
