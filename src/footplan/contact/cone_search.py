"""Where each foot in contact comes closest to its friction cone, over the whole of every phase
(``docs/method.md`` §6.2).

A foot in contact with normal force f_n > 0 and tangential force f_t is inside its cone iff its
*normalised* margin

    ρ = μ − ‖f_t‖ / f_n        (dimensionless; ρ ≥ 0 ⇔ μ f_n − ‖f_t‖ ≥ 0)

is ≥ 0. Unlike the margin in newtons, ρ does not vanish where a foot unloads at the end of a
dual phase: there the foot's force is (1 − s) F + τ e with the internal force τ = (1 − s) τ̂
(:func:`~footplan.contact.forces.split_dual` is homogeneous in the foot's share), so ρ tends
to the value at any small share. The search therefore evaluates the ends of a dual phase at the
share ``END_SHARE`` (s = 1e-4 and 1 − 1e-4) instead of the exact s = 0, 1, where the unloaded
foot's margin is 0 by definition: a foot with f_n > 0 is checked however small f_n is.

The search, per plan:

1. *screen*: the probe grid of :mod:`footplan.contact.check_grid` — every single-support phase
   at ``SCREEN_SINGLE`` times (the stance table) and every dual phase at all its Chebyshev
   collocation nodes (where its motion is exact), the check grid's own evaluation;
2. every phase whose least screened ρ is below ``SCREEN_SLACK`` (and the phases holding the
   plan's least ρ and least loaded margin) is evaluated the way trajectory sampling evaluates it
   (:func:`footplan.motion.kinematics.phase_kinematics` and the phase's own load ratio, so the
   check and the samples agree; the close single-support phases all in one pass over the
   stance table, whose closed forms agree with it to rounding) at ``DENSE_POINTS`` times;
   where the least dense ρ is below ``ZOOM_SLACK`` (and in the phase holding the plan's least
   ρ) it is refined by ``ZOOM_ROUNDS`` rounds of a ``ZOOM_POINTS`` grid around the best point
   (each round shrinks the bracket 128-fold, 2²¹-fold in all: the minimum is located to ~1e-8
   of the phase duration).
   A round costs little more than its fixed overhead (the phase's pieces, not its points), so
   few wide rounds are cheaper than many narrow ones of the same total shrink (7 × 17 points).
   Each refined point is kept as it was evaluated, not evaluated again.

Quintic blend phases (the comparison model) are not searched: their forces are not realisable.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplan.contact.check_grid import PROBE_SINGLE, ProbeGrid, probe_grid
from footplan.contact.forces import net_force, split_dual
from footplan.motion.kinematics import on_surface, phase_kinematics
from footplan.motion.plan_motion import PlanMotion
from footplan.motion.schedule import SinglePhase

FloatArray = NDArray[np.float64]

END_SHARE = 1e-4
SCREEN_SINGLE = PROBE_SINGLE
SCREEN_SLACK = 0.1
DENSE_POINTS = 129
ZOOM_POINTS = 257
ZOOM_ROUNDS = 3
ZOOM_SLACK = 0.01
LOADED_SHARE = 0.05


@dataclass(frozen=True, kw_only=True)
class ConeRows:
    """Probe points of a plan (rows): the time (s), the phase's index in ``motion.phases``, its
    (trailing) step, and per foot in contact — column 0 the stance or trailing foot (step),
    column 1 the leading foot (step + 1; NaN in single support) — the normal force f_n (N), the
    margin μ f_n − ‖f_t‖ (N) and the normalised margin ρ = μ − ‖f_t‖/f_n (−inf where the foot
    would pull, f_n ≤ 0)."""

    time_s: FloatArray
    phase: NDArray[np.intp]
    step: NDArray[np.intp]
    normal_force: FloatArray
    margin_n: FloatArray
    ratio_margin: FloatArray

    def __len__(self) -> int:
        return int(self.time_s.size)

    @staticmethod
    def join(parts: list[ConeRows]) -> ConeRows:
        return ConeRows(
            time_s=np.concatenate([p.time_s for p in parts]),
            phase=np.concatenate([p.phase for p in parts]),
            step=np.concatenate([p.step for p in parts]),
            normal_force=np.concatenate([p.normal_force for p in parts]),
            margin_n=np.concatenate([p.margin_n for p in parts]),
            ratio_margin=np.concatenate([p.ratio_margin for p in parts]),
        )

    def take(self, rows: NDArray[np.intp]) -> ConeRows:
        """The probe points ``rows``, in that order."""
        return ConeRows(
            time_s=self.time_s[rows],
            phase=self.phase[rows],
            step=self.step[rows],
            normal_force=self.normal_force[rows],
            margin_n=self.margin_n[rows],
            ratio_margin=self.ratio_margin[rows],
        )

    def worst(self) -> FloatArray:
        """The least ρ of the feet in contact, per row."""
        return np.asarray(np.fmin(self.ratio_margin[:, 0], self.ratio_margin[:, 1]))


def cone_rows(
    motion: PlanMotion,
    time_s: FloatArray,
    acceleration: FloatArray,
    load_ratio: FloatArray,
    *,
    phase: NDArray[np.intp],
    step: NDArray[np.intp],
) -> ConeRows:
    """The forces at CoM accelerations ``acceleration`` (rows; m/s²): the stance foot carries
    F = M (p̈ + g e_z) where ``load_ratio`` is NaN, else F is split as in
    :func:`~footplan.contact.loads.contact_loads`, with s clipped to [END_SHARE, 1 − END_SHARE]."""
    fh = motion.footholds
    n = time_s.size
    force = net_force(motion.mass, motion.gravity, acceleration)
    fn, margin = np.full((n, 2), np.nan), np.full((n, 2), np.nan)
    single = np.isnan(load_ratio)
    if single.any():
        k = step[single]
        fn[single, 0] = np.einsum("ij,ij->i", force[single], fh.normal[k])
        tangential = force[single] - fn[single, 0][:, None] * fh.normal[k]
        margin[single, 0] = fh.friction[k] * fn[single, 0] - np.linalg.norm(tangential, axis=1)
    two = ~single
    if two.any():
        k = step[two]
        s = np.clip(load_ratio[two], END_SHARE, 1.0 - END_SHARE)
        f_t, f_l, _, m_t, m_l = split_dual(
            force[two],
            s,
            fh.position_world[k],
            fh.position_world[k + 1],
            normal_trailing=fh.normal[k],
            mu_trailing=fh.friction[k],
            normal_leading=fh.normal[k + 1],
            mu_leading=fh.friction[k + 1],
        )
        fn[two, 0] = np.einsum("ij,ij->i", f_t, fh.normal[k])
        fn[two, 1] = np.einsum("ij,ij->i", f_l, fh.normal[k + 1])
        margin[two, 0], margin[two, 1] = m_t, m_l
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(fn > 0.0, margin / np.where(fn > 0.0, fn, 1.0), -np.inf)
    ratio = np.where(np.isnan(fn), np.nan, ratio)
    return ConeRows(
        time_s=np.asarray(time_s, dtype=float),
        phase=np.asarray(phase, dtype=np.intp),
        step=np.asarray(step, dtype=np.intp),
        normal_force=fn,
        margin_n=margin,
        ratio_margin=ratio,
    )


def phase_rows(motion: PlanMotion, index: int, times: FloatArray) -> ConeRows:
    """The forces of phase ``index`` at ``times``, evaluated as trajectory sampling does."""
    ph = motion.phases[index]
    _, _, acc = phase_kinematics(motion.surface, ph, times)
    s = np.full(times.size, np.nan) if isinstance(ph, SinglePhase) else ph.load_ratio(times)
    count = times.size
    return cone_rows(
        motion,
        times,
        acc,
        s,
        phase=np.full(count, index, dtype=np.intp),
        step=np.full(count, ph.step, dtype=np.intp),
    )


def single_rows(motion: PlanMotion, indices: list[int], count: int) -> ConeRows:
    """The single-support phases ``indices`` (increasing) at ``count`` evenly spaced times each
    (ends included), in one pass over the stance table — the same closed forms as
    :func:`~footplan.motion.kinematics.phase_kinematics` (they agree to ~3e-14 m/s² on
    ``rough_blocks(20, 2012)``) without its per-phase overhead. The plan must have a table."""
    phases = motion.phases
    table = motion.stance_table
    assert table is not None
    singles = [i for i, p in enumerate(phases) if isinstance(p, SinglePhase)]
    ordinal = np.searchsorted(singles, indices)  # each phase's row block in the table
    u = np.linspace(0.0, 1.0, count)
    start = np.array([phases[i].start_time_s for i in indices])
    end = np.array([phases[i].end_time_s for i in indices])
    t = (start[:, None] + (end - start)[:, None] * u).ravel()
    x, vx, ax, y, vy, ay = table.evaluate(t, np.repeat(ordinal, count))
    _, _, acc = on_surface(motion.surface, (x, vx, ax), (y, vy, ay))
    index = np.repeat(np.asarray(indices, dtype=np.intp), count)
    steps = np.array([phases[i].step for i in index], dtype=np.intp)
    return cone_rows(motion, t, acc, np.full(t.size, np.nan), phase=index, step=steps)


def screen_rows(motion: PlanMotion, probe: ProbeGrid | None = None) -> ConeRows:
    """Step 1 of the module docstring: the probe grid (``probe``, evaluated when not given) —
    single-support phases at ``SCREEN_SINGLE`` times each, dual phases at all their collocation
    nodes."""
    probe = probe_grid(motion) if probe is None else probe
    kin = probe.kinematics
    steps = np.asarray(kin.stance_step, dtype=np.intp)
    return cone_rows(
        motion, kin.time_s, kin.acceleration, kin.load_ratio, phase=probe.phase, step=steps
    )


def zoom_minimum(
    f: Callable[[FloatArray], FloatArray],
    times: FloatArray,
    values: FloatArray,
    *,
    rounds: int = ZOOM_ROUNDS,
) -> tuple[float, float]:
    """(t, f(t)) at the least of ``values`` = f(``times``) (sorted times), refined by
    ``rounds`` rounds of ``ZOOM_POINTS`` evaluations between the neighbours of the best point
    so far."""
    i = int(np.nanargmin(values))
    best_t, best_v = float(times[i]), float(values[i])
    lo, hi = float(times[max(i - 1, 0)]), float(times[min(i + 1, times.size - 1)])
    for _ in range(rounds):
        if hi <= lo:
            break
        grid = np.linspace(lo, hi, ZOOM_POINTS)
        vals = f(grid)
        j = int(np.nanargmin(vals))
        if vals[j] < best_v:
            best_t, best_v = float(grid[j]), float(vals[j])
        j = int(np.argmin(np.abs(grid - best_t)))
        lo, hi = float(grid[max(j - 1, 0)]), float(grid[min(j + 1, grid.size - 1)])
    return best_t, best_v


def dense_phase_rows(
    motion: PlanMotion, index: int, *, refine: bool, dense: ConeRows | None = None
) -> ConeRows:
    """Step 2 of the module docstring for phase ``index``: ``DENSE_POINTS`` times (ends
    included; ``dense``, when given, holds them already evaluated) and — when ``refine`` or the
    least dense ρ is below ``ZOOM_SLACK`` — the refined least-ρ point, all evaluated as sampling
    does."""
    ph = motion.phases[index]
    if dense is None:
        dense = phase_rows(motion, index, np.linspace(ph.start_time_s, ph.end_time_s, DENSE_POINTS))
    times = dense.time_s
    worst = dense.worst()
    lowest = float(np.nanmin(worst))
    if not np.isfinite(lowest) or (not refine and lowest >= ZOOM_SLACK):
        return dense

    best: list[ConeRows] = []  # the row of the least ρ evaluated so far (not re-evaluated)

    def least(t: FloatArray) -> FloatArray:
        r = phase_rows(motion, index, t)
        w = r.worst()
        j = int(np.nanargmin(w))
        if not best or w[j] < best[0].worst()[0]:
            best[:] = [r.take(np.array([j]))]
        return w

    zoom_minimum(least, times, worst)
    return ConeRows.join([dense, *best])


def search_cones(motion: PlanMotion, probe: ProbeGrid | None = None) -> ConeRows:
    """The probe points of the module docstring: the screen (on ``probe``, the plan's probe
    grid, when given), plus the dense and refined points of every phase that comes within
    ``SCREEN_SLACK`` of a cone (and of the phases holding the least ρ and the least loaded
    margin)."""
    screen = screen_rows(motion, probe)
    if not len(screen):
        return screen
    worst = screen.worst()
    close = set(np.unique(screen.phase[worst < SCREEN_SLACK]).tolist())
    least = -1
    if np.isfinite(worst).any():
        least = int(screen.phase[int(np.nanargmin(worst))])
        close.add(least)
    loaded = loaded_margins(motion, screen)
    if np.isfinite(loaded).any():
        close.add(int(screen.phase[int(np.argmin(loaded) // 2)]))
    order = sorted(close)
    # the close single-support phases: their dense grids in one pass over the stance table
    singles = [i for i in order if isinstance(motion.phases[i], SinglePhase)]
    known: dict[int, ConeRows] = {}
    if singles and motion.stance_table is not None:
        batch = single_rows(motion, singles, DENSE_POINTS)
        block = np.arange(DENSE_POINTS)
        known = {i: batch.take(j * DENSE_POINTS + block) for j, i in enumerate(singles)}
    dense = [dense_phase_rows(motion, i, refine=i == least, dense=known.get(i)) for i in order]
    return ConeRows.join([screen, *dense])


def loaded_margins(motion: PlanMotion, rows: ConeRows) -> FloatArray:
    """Row-major (n·2) margins (N) of the feet carrying at least ``LOADED_SHARE``·M·g; +inf for
    the others (unloading ends, the air)."""
    floor = LOADED_SHARE * motion.mass * motion.gravity
    keep = np.nan_to_num(rows.normal_force, nan=-np.inf) >= floor
    return np.where(keep, rows.margin_n, np.inf).ravel()
