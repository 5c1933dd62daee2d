"""The demo code's kinematic blend across each switch (``[dual_support] model = "quintic"``).

The authors' demo did not model contact forces: it replaced the trajectory near each instant
switch by a quintic polynomial in time per axis, matching position, velocity and acceleration at
both ends of a window covering ``quintic_window`` (0.4) of the single-support time on each side
of the switch (``docs/method.md`` §6). footplan keeps it as a comparison model and measures
whether its forces could come from two point contacts: the moment about the CoM that forces at
q_k and q_{k+1} cannot produce is |d̂ · ((q_k − p) × F)|, d̂ along the feet (zero iff the net
force's line of action meets the line between the feet). It generally is not zero.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from footplan.contact.loads import contact_loads
from footplan.motion.kinematics import kinematics_at
from footplan.motion.plan_motion import PlanMotion
from footplan.motion.schedule import BlendPhase, Phase, SinglePhase, quintic_coefficients
from footplan.planning.transition import Switch
from footplan.results.records import QuinticResult
from footplan.scenario.model import Scenario

REALISABLE_TOLERANCE_NM = 1e-6
MEASURE_POINTS = 101

Window = tuple[float, float]


def quintic_windows(
    scenario: Scenario, apex_times_s: Sequence[float], switches: Sequence[Switch]
) -> dict[int, Window]:
    """The blend window [t₀, t₁] (absolute, s) of every transition using the quintic model."""
    windows: dict[int, Window] = {}
    for k, sw in enumerate(switches):
        settings = scenario.dual_support_of(k)
        if not (settings.enabled and settings.model == "quintic"):
            continue
        t_k, t_k1 = apex_times_s[k], apex_times_s[k + 1]
        t_sw = t_k + sw.out_time_s
        w = settings.quintic_window
        windows[k] = (t_sw - w * (t_sw - t_k), t_sw + w * (t_k1 - t_sw))
    return windows


def blend_transitions(
    motion: PlanMotion, windows: dict[int, Window]
) -> tuple[tuple[Phase, ...], dict[int, QuinticResult]]:
    """The phases of ``motion`` (single support only) with the blend windows cut in, and the
    per-transition measurement of the moment residual."""
    phases = motion.phases
    if not windows:
        return phases, {}
    blends: dict[int, BlendPhase] = {}
    for k, (t0, t1) in windows.items():
        kin = kinematics_at(motion.surface, phases, [t0, t1])
        pos, vel, acc = kin.position, kin.velocity, kin.acceleration
        coef = np.vstack(
            [
                quintic_coefficients(
                    t1 - t0, (pos[0, a], vel[0, a], acc[0, a]), (pos[1, a], vel[1, a], acc[1, a])
                )
                for a in range(3)
            ]
        )
        blends[k] = BlendPhase(step=k, start_time_s=t0, end_time_s=t1, coefficients=coef)
    out: list[Phase] = []
    for ph in phases:
        assert isinstance(ph, SinglePhase), "the quintic model replaces instant switches only"
        k = ph.step
        start = windows[k - 1][1] if k - 1 in windows else ph.start_time_s
        end = windows[k][0] if k in windows else ph.end_time_s
        out.append(replace(ph, start_time_s=start, end_time_s=end))
        if k in blends:
            out.append(blends[k])
    blended = replace(motion, phases=tuple(out))
    results: dict[int, QuinticResult] = {}
    for k, (t0, t1) in windows.items():
        kin = kinematics_at(blended.surface, blended.phases, np.linspace(t0, t1, MEASURE_POINTS))
        worst = float(np.max(contact_loads(blended, kin).moment_residual))
        results[k] = QuinticResult(
            window_start_s=t0,
            window_end_s=t1,
            max_moment_residual=worst,
            realisable=worst < REALISABLE_TOLERANCE_NM,
        )
    return tuple(out), results
