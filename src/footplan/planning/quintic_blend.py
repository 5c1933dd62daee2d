"""The demo code's kinematic blend across each switch (``[dual_support] model = "quintic"``).

The authors' demo did not model contact forces: it replaced the trajectory near each instant
switch by a quintic polynomial in time per axis, matching position, velocity and acceleration at
both ends of a window covering ``quintic_window`` (0.4) of the single-support time on each side
of the switch (SPEC §6). footplan keeps it as a comparison model and measures whether its forces
could come from two point contacts: the moment about the CoM that forces at q_k and q_{k+1}
cannot produce is |d̂ · ((q_k − p) × F)|, d̂ along the feet (zero iff the net force's line of
action meets the line between the feet). It generally is not zero.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from footplan.motion.kinematics import kinematics_at, sample_at
from footplan.motion.schedule import BlendPhase, Phase, SinglePhase, quintic_coefficients
from footplan.planning.transition import Switch

if TYPE_CHECKING:
    from footplan.results.records import Plan, QuinticResult

REALISABLE_TOLERANCE_NM = 1e-6


def blend_transitions(
    plan: Plan, switches: Sequence[Switch]
) -> tuple[list[Phase], dict[int, QuinticResult]]:
    """Phases with the blend windows cut in, and the per-transition measurement."""
    from footplan.results.records import QuinticResult

    phases = list(plan.phases)
    sc = plan.scenario
    windows: dict[int, tuple[float, float]] = {}
    for k, sw in enumerate(switches):
        settings = sc.dual_support_of(k)
        if not (settings.enabled and settings.model == "quintic"):
            continue
        t_k, t_k1 = plan.steps[k].apex_time_s, plan.steps[k + 1].apex_time_s
        t_sw = t_k + sw.time_after_apex
        w = settings.quintic_window
        windows[k] = (t_sw - w * (t_sw - t_k), t_sw + w * (t_k1 - t_sw))
    if not windows:
        return phases, {}
    blends: dict[int, BlendPhase] = {}
    for k, (t0, t1) in windows.items():
        pos, vel, acc = kinematics_at(plan, [t0, t1])
        coef = np.vstack(
            [
                quintic_coefficients(
                    t1 - t0, (pos[0, a], vel[0, a], acc[0, a]), (pos[1, a], vel[1, a], acc[1, a])
                )
                for a in range(3)
            ]
        )
        blends[k] = BlendPhase(k, t0, t1, coef)
    out: list[Phase] = []
    for ph in phases:
        assert isinstance(ph, SinglePhase), "the quintic model replaces instant switches only"
        k = ph.step
        start = windows[k - 1][1] if k - 1 in windows else ph.start_time_s
        end = windows[k][0] if k in windows else ph.end_time_s
        out.append(
            SinglePhase(k, start, end, ph.apex_time_s, ph.stance, ph.foot_y, ph.lateral_start)
        )
        if k in blends:
            out.append(blends[k])
    from dataclasses import replace

    blended = replace(plan, phases=tuple(out))
    results: dict[int, QuinticResult] = {}
    for k, (t0, t1) in windows.items():
        traj = sample_at(blended, np.linspace(t0, t1, 101), 0.0)
        worst = float(np.max(traj.moment_residual))
        results[k] = QuinticResult(t0, t1, worst, worst < REALISABLE_TOLERANCE_NM)
    return out, results
