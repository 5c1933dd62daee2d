"""Sampling a plan's motion: the CoM (:mod:`footplan.motion.kinematics`), the contact loads
(:mod:`footplan.contact.loads`), the feet and the legs at the same times, as a
:class:`~footplan.results.trajectory.Trajectory` — all at once (:func:`sample_motion`) or in
chunks of at most ``chunk_samples`` (:func:`sample_chunks`, what the trajectory writers use:
memory independent of the plan's length).

Cost: linear in samples and phases. Each chunk covers a run of consecutive phases, found by
binary search in the phase end times, and only the swings that overlap it are evaluated.

The number of samples, (end − start)·rate + 1 (+1 for the end time), is capped at
:data:`MAX_SAMPLES` (settable with the environment variable ``FOOTPLAN_MAX_SAMPLES``): past it,
:class:`~footplan.errors.SampleLimitError` gives the highest rate that fits.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Iterator, Sequence

import numpy as np
from numpy.typing import NDArray

from footplan.contact.legs import leg_lengths
from footplan.contact.loads import contact_loads
from footplan.errors import SampleLimitError
from footplan.motion.footholds import feet_at
from footplan.motion.kinematics import kinematics_at
from footplan.motion.plan_motion import PlanMotion
from footplan.motion.schedule import Phase
from footplan.motion.swing_path import Swing
from footplan.results.trajectory import Trajectory

FloatArray = NDArray[np.float64]

MAX_SAMPLES = 100_000_000  # default cap on the samples of one trajectory (≈ 28 h at 1 kHz)
MAX_SAMPLES_ENV = "FOOTPLAN_MAX_SAMPLES"
CHUNK_SAMPLES = 50_000  # samples per chunk of sample_chunks (50 s at 1 kHz, ≈ 16 MB of columns)


def max_samples() -> int:
    """The sample cap: ``FOOTPLAN_MAX_SAMPLES`` if set (a positive integer), else
    :data:`MAX_SAMPLES`."""
    text = os.environ.get(MAX_SAMPLES_ENV)
    if text is None or not text.strip():
        return MAX_SAMPLES
    try:
        cap = int(text.strip().replace("_", ""))
    except ValueError:
        cap = 0
    if cap < 2:
        raise SampleLimitError(
            f"environment variable {MAX_SAMPLES_ENV} = {text!r} is not an integer ≥ 2",
            samples=0,
            cap=MAX_SAMPLES,
            rate_hz_that_fits=None,
            remedy=f"set it to a sample count such as {MAX_SAMPLES}, or unset it",
        )
    return cap


def sample_count(duration_s: float, rate_hz: float, *, start_s: float = 0.0) -> int:
    """How many times :func:`sample_times` gives (without making them)."""
    if not rate_hz > 0.0:
        raise ValueError("rate_hz must be positive")
    count = int(np.floor((duration_s - start_s) * rate_hz + 1e-9)) + 1
    last = start_s + (count - 1) / rate_hz
    return count + 1 if last < duration_s - 1e-12 else count


def check_sample_count(
    duration_s: float, rate_hz: float, *, start_s: float = 0.0, cap: int | None = None
) -> int:
    """The sample count of [start_s, duration_s] at ``rate_hz``; raise
    :class:`~footplan.errors.SampleLimitError` past ``cap`` (default :func:`max_samples`),
    naming the highest rate that fits (3 significant digits, rounded down)."""
    cap = max_samples() if cap is None else cap
    rows = sample_count(duration_s, rate_hz, start_s=start_s)
    if rows <= cap:
        return rows
    span = duration_s - start_s
    fits = _round_down((cap - 2) / span) if span > 0.0 else None
    while fits is not None and fits > 0.0 and sample_count(duration_s, fits, start_s=start_s) > cap:
        fits = _round_down(fits * (1.0 - 1e-3))  # (not reached: (cap − 2)/span leaves room)
    fix = (
        f"sample at --rate {fits:g} Hz or less"
        if fits is not None and fits > 0.0
        else "sample a shorter plan"
    )
    raise SampleLimitError(
        f"a trajectory of {span:.3f} s at {rate_hz:g} Hz has {rows:,} samples, past the cap of "
        f"{cap:,} ({MAX_SAMPLES_ENV})",
        samples=rows,
        cap=cap,
        rate_hz_that_fits=fits,
        remedy=f"{fix}, or raise the cap: {MAX_SAMPLES_ENV}={rows}",
    )


def _round_down(value: float) -> float:
    """``value`` rounded down to 3 significant digits."""
    if not value > 0.0:
        return 0.0
    scale = 10.0 ** (math.floor(math.log10(value)) - 2)
    return math.floor(value / scale * (1.0 + 1e-12)) * scale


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


def chunk_bounds(
    duration_s: float,
    rate_hz: float,
    *,
    start_s: float = 0.0,
    phase_ends_s: FloatArray | None = None,
    chunk_samples: int = CHUNK_SAMPLES,
) -> list[int]:
    """Row indices 0 = c₀ < c₁ < … < c_m = count that cut :func:`sample_times` into chunks of
    at most ``chunk_samples`` rows, at the first sample of a phase (``phase_ends_s``: the end
    times of all phases but the last) whenever a phase fits in a chunk, so that every phase is
    evaluated on the same times as by :func:`sample_motion` (the same numbers, bit for bit); a
    longer phase is cut every ``chunk_samples`` rows."""
    if not rate_hz > 0.0:
        raise ValueError("rate_hz must be positive")
    if chunk_samples < 1:
        raise ValueError("chunk_samples must be at least 1")
    count = sample_count(duration_s, rate_hz, start_s=start_s)
    ends = np.zeros(0) if phase_ends_s is None else np.asarray(phase_ends_s, dtype=float)
    # the first sample at or after each phase end: start + k/rate ≥ end (k/rate as the times are)
    k = np.clip(np.ceil((ends - start_s) * rate_hz), 0, count - 1)
    for _ in range(4):
        k = k + (start_s + k / rate_hz < ends)
        k = k - ((k > 0) & (start_s + (k - 1) / rate_hz >= ends))
    last_regular = int(np.floor((duration_s - start_s) * rate_hz + 1e-9))  # the end time after
    k = np.where(start_s + k / rate_hz > duration_s, last_regular + 1, k)
    cuts, previous = [0], 0
    for bound in [*np.unique(k.astype(np.int64)).tolist(), count]:
        if not 0 < bound <= count:
            continue
        if bound - cuts[-1] > chunk_samples:
            if previous > cuts[-1]:
                cuts.append(previous)
            while bound - cuts[-1] > chunk_samples:
                cuts.append(cuts[-1] + chunk_samples)
        previous = bound
    if cuts[-1] != count:
        cuts.append(count)
    return cuts


def sample_times_between(
    duration_s: float, rate_hz: float, rows: tuple[int, int], *, start_s: float = 0.0
) -> FloatArray:
    """``sample_times(duration_s, rate_hz, start_s=start_s)[lo:hi]`` for ``rows`` = (lo, hi),
    without making the others (element for element the same numbers)."""
    lo, hi = rows
    count = int(np.floor((duration_s - start_s) * rate_hz + 1e-9)) + 1
    times = start_s + np.arange(lo, min(hi, count)) / rate_hz
    if hi > count:  # the end time, after the last regular sample
        times = np.append(times, duration_s)
    return times


def sample_chunks(
    motion: PlanMotion,
    rate_hz: float,
    *,
    start_s: float,
    end_s: float,
    chunk_samples: int = CHUNK_SAMPLES,
) -> Iterator[Trajectory]:
    """The trajectory of :func:`sample_motion` at :func:`sample_times` (``start_s`` to
    ``end_s`` at ``rate_hz``), in consecutive chunks of at most ``chunk_samples`` rows cut at
    phase starts (:func:`chunk_bounds`): concatenated, the same numbers as
    :func:`sample_motion`. Each chunk evaluates only the phases and swings it overlaps."""
    phase_ends = motion.phase_ends_s
    lift = np.array([w.lift_off_time_s for w in motion.swings])
    land = np.array([w.touch_down_time_s for w in motion.swings])
    cuts = chunk_bounds(
        end_s, rate_hz, start_s=start_s, phase_ends_s=phase_ends, chunk_samples=chunk_samples
    )
    for lo, hi in itertools.pairwise(cuts):
        times = sample_times_between(end_s, rate_hz, (lo, hi), start_s=start_s)
        phases = motion.phases_between(float(times[0]), float(times[-1]))
        near = np.flatnonzero((lift <= times[-1]) & (land >= times[0]))
        swings = tuple(motion.swings[i] for i in near.tolist())
        yield _sample(motion, times, rate_hz, phases=phases, swings=swings)


def sample_motion(
    motion: PlanMotion, times: Sequence[float] | FloatArray, rate_hz: float
) -> Trajectory:
    """Evaluate ``motion`` at ``times`` (s, within [0, duration]), forces and feet included.

    The kinematics are evaluated phase by phase; the contact forces of all single-support
    samples, and the split of all two-contact samples, in one vectorised pass each.
    """
    return _sample(motion, times, rate_hz, phases=motion.phases, swings=motion.swings)


def _sample(
    motion: PlanMotion,
    times: Sequence[float] | FloatArray,
    rate_hz: float,
    *,
    phases: Sequence[Phase],
    swings: Sequence[Swing],
) -> Trajectory:
    """:func:`sample_motion` with the phases (consecutive, holding every time) and the swings
    (a superset of those overlapping the times) to evaluate."""
    kin = kinematics_at(motion.surface, phases, times)
    loads = contact_loads(motion, kin)
    feet = feet_at(motion.footholds, swings, kin.time_s)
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
