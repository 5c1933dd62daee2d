"""One physical rule: every contact force stays inside its friction cone, at every instant of
every phase (``docs/method.md`` §6.2).

The cones are searched over the whole of each phase, not only at check points
(:mod:`footplan.contact.cone_search`): a foot in contact with f_n > 0 fails when its normalised
margin ρ = μ − ‖f_t‖/f_n is negative, however small f_n is (the end of a dual phase, where the
unloading foot's margin is 0 by definition, is checked in its limit). The plan fails with
:class:`FrictionError` at the first phase with a negative ρ, naming the step or transition, the
time of its worst point, the missing margin (N) and the friction coefficient the whole plan
needs, rounded up so that the printed value plans. Quintic blend phases (the comparison model)
are measured on the check grid, not enforced: their forces are not realisable anyway.

The summary reports the least margin (N) of a *loaded* foot — one carrying at least
``LOADED_SHARE`` (5 %) of M·g, which leaves out the defined zero of an unloading foot — and the
largest ‖f_t‖/f_n of any foot in contact (the μ the plan uses), each with its time, step and
foot.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TypedDict

import numpy as np
from numpy.typing import NDArray

from footplan.contact.check_grid import ProbeGrid
from footplan.contact.cone_search import (
    END_SHARE,
    LOADED_SHARE,
    ConeRows,
    loaded_margins,
    phase_rows,
    search_cones,
    zoom_minimum,
)
from footplan.contact.forces import net_force, split_dual
from footplan.contact.loads import ContactLoads
from footplan.errors import FrictionError, beyond_schema, round_up
from footplan.motion.kinematics import Kinematics, phase_kinematics
from footplan.motion.plan_motion import PlanMotion
from footplan.motion.schedule import SinglePhase

__all__ = [
    "LOADED_SHARE",
    "FrictionSummary",
    "check_friction",
    "friction_diagnostics",
    "friction_needed",
]

FloatArray = NDArray[np.float64]
MU_TOLERANCE = 1e-9  # the bisection on the common μ of a dual phase stops here
# the least loaded margin is a reported figure, not the guarantee (that is ρ ≥ 0): two zoom rounds
# locate it to ~1e-6 of the phase duration, its value to far better than 1e-4 N
LOADED_ZOOM_ROUNDS = 2


@dataclass(frozen=True)
class FrictionSummary:
    """The least margin μ f_n − ‖f_t‖ (N) of a loaded foot (≥ ``LOADED_SHARE``·M·g) with its
    time (s), step and foot side; the largest ‖f_t‖/f_n of a foot in contact with its time,
    step and side; per dual transition (by its trailing step) the least loaded margin (N) and
    the largest |internal force| (N) on the check grid. NaN / −1 / "" where nothing was
    checked."""

    min_margin: float
    dual_min_margin: dict[int, float] = field(default_factory=dict)
    dual_max_internal: dict[int, float] = field(default_factory=dict)
    min_margin_time_s: float = float("nan")
    min_margin_step: int = -1
    min_margin_foot: str = ""
    required_friction: float = float("nan")
    required_friction_time_s: float = float("nan")
    required_friction_step: int = -1
    required_friction_foot: str = ""


class FrictionFields(TypedDict):
    """The friction fields of :class:`~footplan.results.records.PlanDiagnostics`."""

    min_friction_margin: float
    min_friction_margin_time_s: float
    min_friction_margin_step: int
    min_friction_margin_foot: str
    required_friction: float
    required_friction_time_s: float
    required_friction_step: int
    required_friction_foot: str


def friction_diagnostics(summary: FrictionSummary) -> FrictionFields:
    """The friction fields of :class:`~footplan.results.records.PlanDiagnostics`."""
    return {
        "min_friction_margin": summary.min_margin,
        "min_friction_margin_time_s": summary.min_margin_time_s,
        "min_friction_margin_step": summary.min_margin_step,
        "min_friction_margin_foot": summary.min_margin_foot,
        "required_friction": summary.required_friction,
        "required_friction_time_s": summary.required_friction_time_s,
        "required_friction_step": summary.required_friction_step,
        "required_friction_foot": summary.required_friction_foot,
    }


def check_friction(
    motion: PlanMotion, kin: Kinematics, loads: ContactLoads, *, probe: ProbeGrid | None = None
) -> FrictionSummary:
    """Raise :class:`FrictionError` if a contact force leaves its cone anywhere in a single or
    dual phase; else summarise the margins (``kin``/``loads``: the check grid, for the internal
    forces and the quintic blends; ``probe``: the probe grid the check grid was taken from, the
    search's screen, evaluated when not given)."""
    rows = search_cones(motion, probe)
    worst = rows.worst()
    bad = np.flatnonzero(worst < 0.0)
    if bad.size:
        raise _friction_error(motion, rows, bad)
    summary = _summary(motion, rows)
    two = kin.phase != "single"
    steps, which = np.unique(kin.stance_step[two], return_inverse=True)
    largest = np.zeros(steps.size)
    with np.errstate(invalid="ignore"):  # NaN propagates quietly, as np.max does
        np.maximum.at(largest, which, np.abs(loads.internal_force[two]))
    summary.dual_max_internal.update(zip(steps.tolist(), largest.tolist(), strict=True))
    blend = kin.phase == "blend"  # the quintic comparison: measured, not searched
    steps, which = np.unique(kin.stance_step[blend], return_inverse=True)
    lowest = np.full(steps.size, np.nan)
    with np.errstate(invalid="ignore"):
        np.fmin.at(lowest, which, loads.friction_margin_min[blend])
    summary.dual_min_margin.update(zip(steps.tolist(), lowest.tolist(), strict=True))
    return summary


def _summary(motion: PlanMotion, rows: ConeRows) -> FrictionSummary:
    side = motion.footholds.side
    loaded = loaded_margins(motion, rows)
    out = FrictionSummary(float("nan"))
    if np.isfinite(loaded).any():
        j = int(np.argmin(loaded))
        i, foot = divmod(j, 2)
        k = int(rows.step[i]) + foot
        t, least = _refine_loaded(motion, rows, int(rows.phase[i]), foot)
        out = FrictionSummary(
            min(least, float(loaded[j])),
            min_margin_time_s=t if least < loaded[j] else float(rows.time_s[i]),
            min_margin_step=k,
            min_margin_foot=side[k],
        )
    mu = np.column_stack(
        (
            motion.footholds.friction[rows.step],
            motion.footholds.friction[np.minimum(rows.step + 1, len(side) - 1)],
        )
    )
    ratio = np.where(np.isnan(rows.ratio_margin), -np.inf, mu - rows.ratio_margin).ravel()
    if ratio.size and np.isfinite(ratio).any():
        j = int(np.argmax(ratio))
        i, foot = divmod(j, 2)
        k = int(rows.step[i]) + foot
        out = FrictionSummary(
            out.min_margin,
            min_margin_time_s=out.min_margin_time_s,
            min_margin_step=out.min_margin_step,
            min_margin_foot=out.min_margin_foot,
            required_friction=float(ratio[j]),
            required_friction_time_s=float(rows.time_s[i]),
            required_friction_step=k,
            required_friction_foot=side[k],
        )
    two = ~np.isnan(rows.ratio_margin[:, 1])  # dual-phase rows (a leading foot in contact)
    steps, which = np.unique(rows.step[two], return_inverse=True)
    per_dual = np.full(steps.size, np.inf)
    np.minimum.at(per_dual, which, loaded.reshape(-1, 2)[two].min(axis=1))
    out.dual_min_margin.update(zip(steps.tolist(), per_dual.tolist(), strict=True))
    return out


def _refine_loaded(
    motion: PlanMotion, rows: ConeRows, index: int, foot: int
) -> tuple[float, float]:
    """(t, margin): the least margin (N) of ``foot`` (0 trailing, 1 leading) of phase ``index``
    while it carries at least ``LOADED_SHARE``·M·g, refined between the probe points (it often
    lies where the unloading foot's share crosses that floor)."""
    floor = LOADED_SHARE * motion.mass * motion.gravity

    def margin(t: FloatArray) -> FloatArray:
        r = phase_rows(motion, index, t)
        fn = np.nan_to_num(r.normal_force[:, foot], nan=-np.inf)
        return np.where(fn >= floor, r.margin_n[:, foot], np.inf)

    # the probe points already hold the margins of this phase: start from them (least per time)
    mine = np.flatnonzero(rows.phase == index)
    known = loaded_margins(motion, rows.take(mine)).reshape(-1, 2)[:, foot]
    order = np.lexsort((known, rows.time_s[mine]))
    times, first = np.unique(rows.time_s[mine][order], return_index=True)
    return zoom_minimum(margin, times, known[order][first], rounds=LOADED_ZOOM_ROUNDS)


def friction_needed(motion: PlanMotion, index: int, times: FloatArray) -> FloatArray:
    """The least common μ of the feet in contact that keeps phase ``index`` inside its cones at
    ``times``: ‖F_t‖/F_n in single support (inf where F_n ≤ 0); in dual support a bisection on
    μ (to ``MU_TOLERANCE``, the upper end) of the best worst ρ over the internal force, the
    unloading ends taken at the share ``END_SHARE``."""
    ph = motion.phases[index]
    fh = motion.footholds
    k = ph.step
    _, _, acc = phase_kinematics(motion.surface, ph, times)
    force = net_force(motion.mass, motion.gravity, acc)
    if isinstance(ph, SinglePhase):
        fn = force @ fh.normal[k]
        ft = np.linalg.norm(force - fn[:, None] * fh.normal[k][None, :], axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(fn > 0.0, ft / np.where(fn > 0.0, fn, 1.0), np.inf)
    s = np.clip(ph.load_ratio(times), END_SHARE, 1.0 - END_SHARE)
    lo, hi = np.zeros(times.size), np.full(times.size, 20.0)
    while np.max(hi - lo) > MU_TOLERANCE:
        mid = 0.5 * (lo + hi)
        f_t, f_l, _, m_t, m_l = split_dual(
            force,
            s,
            fh.position_world[k],
            fh.position_world[k + 1],
            normal_trailing=fh.normal[k],
            mu_trailing=mid,
            normal_leading=fh.normal[k + 1],
            mu_leading=mid,
        )
        fn_t, fn_l = f_t @ fh.normal[k], f_l @ fh.normal[k + 1]
        ok = (fn_t > 0.0) & (fn_l > 0.0) & (m_t >= 0.0) & (m_l >= 0.0)
        hi, lo = np.where(ok, mid, hi), np.where(ok, lo, mid)
    return np.where(hi >= 20.0, np.inf, hi)


def _phase_need(motion: PlanMotion, rows: ConeRows, index: int) -> tuple[float, float]:
    """(t, μ): where phase ``index`` needs the largest common μ, refined between its probe
    points."""
    mine = np.flatnonzero(rows.phase == index)
    times = np.unique(rows.time_s[mine])
    need = friction_needed(motion, index, times)

    def negative(t: FloatArray) -> FloatArray:
        return -friction_needed(motion, index, t)

    t, v = zoom_minimum(negative, times, -need)
    return t, -v


def _friction_error(motion: PlanMotion, rows: ConeRows, bad: NDArray[np.intp]) -> FrictionError:
    """The error for the first phase that leaves a cone (at its worst point), with the μ that
    point needs and the μ every failing phase needs (rounded up at the printed precision)."""
    worst = rows.worst()
    first = int(np.min(rows.phase[bad]))
    mine = bad[rows.phase[bad] == first]
    i = int(mine[np.argmin(worst[mine])])
    t = float(rows.time_s[i])
    foot = int(np.nanargmin(rows.ratio_margin[i]))
    margin = float(rows.margin_n[i, foot])
    k = int(rows.step[i])
    fh = motion.footholds
    needs = {int(p): _phase_need(motion, rows, int(p)) for p in np.unique(rows.phase[bad])}
    need_here = float(friction_needed(motion, first, np.array([t]))[0])
    need_all = max(max(v for _, v in needs.values()), need_here)
    if isinstance(motion.phases[first], SinglePhase):
        where = f"step {k} (single support on the {fh.side[k]} foot)"
        weak = [k]
    else:
        ph = motion.phases[first]
        assert not isinstance(ph, SinglePhase)
        s = float(ph.load_ratio(np.array([t]))[0])
        where = (
            f"transition {k} → {k + 1} (dual support, load ratio {s:.3f}, the "
            f"{fh.side[k + foot]} foot carrying {rows.normal_force[i, foot]:.3g} N)"
        )
        weak = [k, k + 1]
    mus = ", ".join(f"steps[{j}] μ = {fh.friction[j]:.3f}" for j in weak)
    if not np.isfinite(need_all):
        return FrictionError(
            f"{where} at t = {t:.4f} s: a foot would have to pull on the ground ({mus})",
            step=k,
            time_s=t,
            margin_n=margin,
            required_friction=need_all,
            remedy=(
                "no friction coefficient helps: soften the motion there (lower apex speeds, "
                "a flatter CoM surface, a longer dual-support phase)"
            ),
        )
    # a hair above the located need: the refinement locates it to ~1e-10
    mu_here, mu_all = round_up(need_here + 1e-7, 3), round_up(need_all + 1e-7, 3)
    blocked = beyond_schema("friction", mu_all)
    raise_mu = (
        f"set friction (or steps[].friction where it fails) to at least {mu_all}, or"
        if blocked is None
        else f"{blocked}, so"
    )
    return FrictionError(
        f"{where} at t = {t:.4f} s: the contact force leaves its friction cone by "
        f"{-margin:.3g} N even with the best internal force ({mus}); it needs μ ≥ {mu_here} "
        f"there, and the whole plan needs μ ≥ {mu_all}",
        step=k,
        time_s=t,
        margin_n=margin,
        required_friction=need_all,
        remedy=(
            f"{raise_mu} soften the motion there (lower apex speeds, a flatter CoM surface, a "
            "longer dual-support phase)"
        ),
    )
