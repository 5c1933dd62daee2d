"""Sampling a plan's motion: the CoM (:mod:`footplan.motion.kinematics`), the contact loads
(:mod:`footplan.contact.loads`), the feet and the legs at the same times, as a
:class:`~footplan.results.trajectory.Trajectory`."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from footplan.contact.legs import leg_lengths
from footplan.contact.loads import contact_loads
from footplan.motion.footholds import feet_at
from footplan.motion.kinematics import kinematics_at
from footplan.motion.plan_motion import PlanMotion
from footplan.results.trajectory import Trajectory

FloatArray = NDArray[np.float64]


def sample_times(duration_s: float, rate_hz: float, *, start_s: float = 0.0) -> FloatArray:
    """``start_s``, ``start_s`` + 1/rate, … up to ``duration_s`` (the end time), which is
    always the last sample."""
    if not rate_hz > 0.0:
        raise ValueError("rate_hz must be positive")
    count = int(np.floor((duration_s - start_s) * rate_hz + 1e-9)) + 1
    times = start_s + np.arange(count) / rate_hz
    if times[-1] < duration_s - 1e-12:
        times = np.append(times, duration_s)
    return times


def sample_motion(
    motion: PlanMotion, times: Sequence[float] | FloatArray, rate_hz: float
) -> Trajectory:
    """Evaluate ``motion`` at ``times`` (s, within [0, duration]), forces and feet included.

    The kinematics are evaluated phase by phase; the contact forces of all single-support
    samples, and the split of all two-contact samples, in one vectorised pass each.
    """
    kin = kinematics_at(motion.surface, motion.phases, times)
    loads = contact_loads(motion, kin)
    feet = feet_at(motion.footholds, motion.swings, kin.time_s)
    legs = leg_lengths(motion.legs, kin.position, feet)
    return Trajectory(
        rate_hz=rate_hz,
        time_s=kin.time_s,
        com_position=kin.position,
        com_velocity=kin.velocity,
        com_acceleration=kin.acceleration,
        stance_step=kin.stance_step,
        phase=kin.phase,
        cop=loads.cop,
        load_ratio=kin.load_ratio,
        force_left=loads.force_left,
        force_right=loads.force_right,
        internal_force=loads.internal_force,
        friction_margin_left=loads.friction_margin_left,
        friction_margin_right=loads.friction_margin_right,
        moment_residual=loads.moment_residual,
        left_foot_position=feet.left_position,
        left_foot_velocity=feet.left_velocity,
        right_foot_position=feet.right_position,
        right_foot_velocity=feet.right_velocity,
        leg_length_left=legs.left,
        leg_length_right=legs.right,
    )
