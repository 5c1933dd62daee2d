"""One physical rule: every contact force stays inside its friction cone (``docs/method.md`` §6).

The plan's contact forces are evaluated on the check grid (:mod:`footplan.contact.check_grid`:
5 points per single-support phase, every other collocation node of each dual phase) with the
internal force chosen to maximise the worst margin. The plan fails with
:class:`FrictionError` at the first phase where the best worst margin drops below −1e-6·M·g,
naming the step or transition, the time of its worst sample, the missing margin (N) and the
friction coefficient the whole plan needs. Quintic blend phases (the comparison model) are
measured, not enforced: their forces are not realisable anyway.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from footplan.contact.forces import friction_ratio, required_friction_dual
from footplan.contact.loads import ContactLoads
from footplan.errors import FrictionError
from footplan.motion.kinematics import Kinematics
from footplan.motion.plan_motion import PlanMotion


@dataclass(frozen=True)
class FrictionSummary:
    """The least friction margin (N) over the checked samples, and per dual transition (by its
    trailing step) the least margin and the largest |internal force| (N)."""

    min_margin: float
    dual_min_margin: dict[int, float] = field(default_factory=dict)
    dual_max_internal: dict[int, float] = field(default_factory=dict)


def check_friction(motion: PlanMotion, kin: Kinematics, loads: ContactLoads) -> FrictionSummary:
    """Raise :class:`FrictionError` if a checked force (``loads`` at the samples ``kin``)
    leaves its cone; else summarise the margins."""
    tol = -1e-6 * motion.mass * motion.gravity
    margin = loads.friction_margin_min
    summary = FrictionSummary(float(np.nanmin(margin)))
    enforced = (kin.phase != "blend") & (margin < tol)
    if enforced.any():
        bad = np.flatnonzero(enforced)
        needs = _required(motion, kin, loads, bad)
        first = kin.stance_step[bad[0]], kin.phase[bad[0]]
        same = [j for j in range(bad.size) if (kin.stance_step[bad[j]], kin.phase[bad[j]]) == first]
        worst = same[int(np.argmin(margin[bad[same]]))]
        raise _friction_error(
            motion, kin, loads, row=int(bad[worst]), needs=(needs[worst], max(needs))
        )
    two = kin.phase != "single"
    steps, which = np.unique(kin.stance_step[two], return_inverse=True)
    lowest = np.full(steps.size, np.nan)
    largest = np.zeros(steps.size)
    with np.errstate(invalid="ignore"):  # NaN propagates quietly, as np.max does
        np.fmin.at(lowest, which, margin[two])  # fmin: NaN only where all are NaN, as nanmin
        np.maximum.at(largest, which, np.abs(loads.internal_force[two]))
    summary.dual_min_margin.update(zip(steps.tolist(), lowest.tolist(), strict=True))
    summary.dual_max_internal.update(zip(steps.tolist(), largest.tolist(), strict=True))
    return summary


def _required(
    motion: PlanMotion, kin: Kinematics, loads: ContactLoads, rows: NDArray[np.intp]
) -> list[float]:
    """The friction coefficient each sample in ``rows`` needs (both feet, in dual support)."""
    normals = motion.footholds.normal
    feet = motion.footholds.position_world
    left = motion.footholds.is_left
    k = kin.stance_step[rows]
    single = kin.phase[rows] == "single"
    need = np.empty(rows.size)
    f_own = np.where(left[k][:, None], loads.force_left[rows], loads.force_right[rows])
    for j in np.flatnonzero(single):
        need[j] = friction_ratio(f_own[j][None, :], normals[k[j]])[0]
    two = np.flatnonzero(~single)
    if two.size:
        kk = k[two]
        net = loads.force_left[rows[two]] + loads.force_right[rows[two]]
        need[two] = required_friction_dual(
            net,
            kin.load_ratio[rows[two]],
            feet[kk],
            feet[kk + 1],
            normal_trailing=normals[kk],
            normal_leading=normals[kk + 1],
        )
    return [float(v) for v in need]


def _friction_error(
    motion: PlanMotion,
    kin: Kinematics,
    loads: ContactLoads,
    *,
    row: int,
    needs: tuple[float, float],
) -> FrictionError:
    """The error for the worst sample ``row`` of the first phase that fails; ``needs`` is the μ
    that sample needs and the μ the whole plan needs."""
    need, need_all = needs
    i = row
    t = float(kin.time_s[i])
    k = int(kin.stance_step[i])
    margin = float(loads.friction_margin_min[i])
    if kin.phase[i] == "single":
        where = f"step {k} (single support on the {motion.footholds.side[k]} foot)"
        weak = [k]
    else:
        where = f"transition {k} → {k + 1} (dual support, load ratio {kin.load_ratio[i]:.3f})"
        weak = [k, k + 1]
    mus = ", ".join(f"steps[{j}] μ = {motion.footholds.friction[j]:.3f}" for j in weak)
    return FrictionError(
        f"{where} at t = {t:.4f} s: the contact force leaves its friction cone by "
        f"{-margin:.2f} N even with the best internal force ({mus}); it needs μ ≥ {need:.3f} "
        f"there, and the whole plan needs μ ≥ {need_all:.3f}",
        step=k,
        time_s=t,
        margin_n=margin,
        required_friction=need_all,
        remedy=(
            f"set friction (or steps[].friction where it fails) to at least "
            f"{need_all:.3f}, or soften the motion there (lower apex speeds, a flatter CoM "
            "surface, a longer dual-support phase)"
        ),
    )
