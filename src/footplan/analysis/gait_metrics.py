"""Gait metrics of a plan: the numbers gait laboratories report, computed from footplan output.

Everything here is numpy only (no matplotlib), so it can run on a robot or in a test.

Events and windows
------------------
A *step* runs from the apex of foothold k to the apex of foothold k+1 (``docs/method.md`` §1: the
CoM passes sagittally over the foot, x = x_k); a *stride*, one gait cycle, is two consecutive
steps, from apex k to apex k+2. Apexes are used as gait events because footplan knows them exactly
and they recur once per step; any event that recurs once per step gives the same per-stride
averages on a periodic walk.

*Steady* steps. The first and last steps of a plan start and stop the walk (their apex speeds
usually differ), so by default the metrics use only the footholds from index 2 to N−3, i.e. they
exclude the first two and the last two footholds: ``steady=(2, 2)``. The *steady window* runs
from the apex of the first steady foothold to the apex of the last; it holds the steady steps
(consecutive steady footholds) and the steady strides (every window apex k → apex k+2 inside it,
overlapping strides included). If the window holds no full stride, the per-stride metrics are
NaN and :attr:`GaitMetrics.notes` says so.

Definitions (SI units unless stated)
------------------------------------
* vertical / lateral excursion (m): peak-to-peak of CoM z / y within each steady stride,
  averaged over the strides. On rough terrain the vertical excursion includes the terrain's
  height changes; it is the human-comparable number on flat ground only.
* cadence (steps/min): 60 × (number of steady steps) / (duration of the steady window).
* step length (m): mean sagittal distance x_{k+1} − x_k between consecutive steady footholds.
* step width (m): mean lateral distance |y_{k+1} − y_k| between consecutive steady footholds.
* double-support fraction (–): time with both feet on the ground (dual-support or quintic-blend
  phases) divided by the duration of the steady window. It counts the two double-support periods
  of each gait cycle, so it is the gait-laboratory "% of the gait cycle in double support".
* forward-speed fluctuation (–): (max ẋ − min ẋ) / mean ẋ within each steady stride, averaged
  over the strides; the mean is the time average (distance / duration).
* mean forward speed (m/s): sagittal distance / duration of the steady window.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from footplan.results.records import Plan
    from footplan.results.trajectory import Trajectory

FloatArray = NDArray[np.float64]

DEFAULT_STEADY = (2, 2)
"""Footholds excluded at the start and at the end of the walk by default."""

DEFAULT_RATE_HZ = 1000.0
"""Sample rate used when :func:`gait_metrics` samples the plan itself."""


# --------------------------------------------------------------------------------------------
# pure functions on arrays


def stride_bounds(event_times: ArrayLike, events_per_stride: int = 2) -> FloatArray:
    """(start, end) times (s) of every stride: event i to event i + ``events_per_stride``.

    With one event per step (e.g. the apexes) and the default 2, stride i covers steps i and
    i+1; consecutive strides overlap by one step. Returns an array of shape (n_strides, 2),
    empty (0, 2) when there are too few events.
    """
    t = np.asarray(event_times, dtype=float).ravel()
    if events_per_stride < 1:
        raise ValueError("events_per_stride must be at least 1")
    if t.size <= events_per_stride:
        return np.empty((0, 2))
    if np.any(np.diff(t) <= 0.0):
        raise ValueError("event times must increase strictly")
    return np.column_stack((t[:-events_per_stride], t[events_per_stride:]))


def _window_mask(t: FloatArray, start: float, end: float) -> NDArray[np.bool_]:
    span = end - start
    tol = 1e-9 * max(1.0, abs(span))
    return (t >= start - tol) & (t <= end + tol)


def _check_series(t: ArrayLike, signal: ArrayLike) -> tuple[FloatArray, FloatArray]:
    tt = np.asarray(t, dtype=float).ravel()
    ss = np.asarray(signal, dtype=float).ravel()
    if tt.shape != ss.shape:
        raise ValueError(f"t and signal differ in length ({tt.size} vs {ss.size})")
    return tt, ss


def peak_to_peak_per_stride(t: ArrayLike, signal: ArrayLike, strides: ArrayLike) -> FloatArray:
    """max − min of ``signal`` over the samples inside each stride (same unit as the signal).

    ``strides`` is an (n, 2) array of (start, end) times, e.g. from :func:`stride_bounds`. A
    stride holding fewer than two samples gives NaN.
    """
    tt, ss = _check_series(t, signal)
    bounds = np.asarray(strides, dtype=float).reshape(-1, 2)
    out = np.full(bounds.shape[0], np.nan)
    for i, (a, b) in enumerate(bounds):
        inside = ss[_window_mask(tt, a, b)]
        if inside.size >= 2:
            out[i] = float(np.max(inside) - np.min(inside))
    return out


def time_average(t: ArrayLike, signal: ArrayLike, start: float, end: float) -> float:
    """Trapezoidal time average of ``signal`` over the samples in [start, end] (signal's unit)."""
    tt, ss = _check_series(t, signal)
    m = _window_mask(tt, start, end)
    ti, si = tt[m], ss[m]
    if ti.size < 2 or ti[-1] <= ti[0]:
        return math.nan
    integral = float(np.sum(0.5 * (si[1:] + si[:-1]) * np.diff(ti)))  # trapezoid, numpy 1.26+
    return integral / float(ti[-1] - ti[0])


def fluctuation_per_stride(t: ArrayLike, signal: ArrayLike, strides: ArrayLike) -> FloatArray:
    """(max − min) / time-average of ``signal`` in each stride (dimensionless).

    Used on the forward CoM speed ẋ: 0 for a constant speed.
    """
    tt, ss = _check_series(t, signal)
    bounds = np.asarray(strides, dtype=float).reshape(-1, 2)
    ptp = peak_to_peak_per_stride(tt, ss, bounds)
    means = np.array([time_average(tt, ss, a, b) for a, b in bounds])
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(ptp / means, dtype=float)


def cadence_steps_per_min(step_event_times: ArrayLike) -> float:
    """Steps per minute from the times (s) of consecutive once-per-step events (e.g. apexes).

    n events span n − 1 steps: cadence = 60 (n − 1) / (t_last − t_first).
    """
    t = np.asarray(step_event_times, dtype=float).ravel()
    if t.size < 2 or t[-1] <= t[0]:
        return math.nan
    return 60.0 * (t.size - 1) / float(t[-1] - t[0])


def interval_fraction(
    intervals: Sequence[tuple[float, float]] | ArrayLike, start: float, end: float
) -> float:
    """Fraction (0–1) of the window [start, end] covered by the union of ``intervals`` (s).

    Used with the double-support intervals of a plan: the double-support fraction of the gait
    cycle. Intervals may overlap; parts outside the window do not count.
    """
    if not end > start:
        return math.nan
    iv = np.asarray(intervals, dtype=float).reshape(-1, 2)
    clipped = sorted((max(a, start), min(b, end)) for a, b in iv if min(b, end) > max(a, start))
    covered, cur_a, cur_b = 0.0, None, None
    for a, b in clipped:
        if cur_b is None or a > cur_b:
            if cur_a is not None and cur_b is not None:
                covered += cur_b - cur_a
            cur_a, cur_b = a, b
        else:
            cur_b = max(cur_b, b)
    if cur_a is not None and cur_b is not None:
        covered += cur_b - cur_a
    return float(covered / (end - start))


def mask_fraction(t: ArrayLike, mask: ArrayLike, start: float, end: float) -> float:
    """Fraction (0–1) of [start, end] during which a sampled boolean ``mask`` is true.

    Sample-and-hold: the interval [t_i, t_{i+1}) counts as true when ``mask[i]`` is; the
    error is at most one sample interval per change of the mask.
    """
    tt = np.asarray(t, dtype=float).ravel()
    mm = np.asarray(mask, dtype=bool).ravel()
    if tt.shape != mm.shape:
        raise ValueError("t and mask differ in length")
    if not end > start or tt.size < 2:
        return math.nan
    lo = np.clip(tt[:-1], start, end)
    hi = np.clip(tt[1:], start, end)
    return float(np.sum((hi - lo)[mm[:-1]]) / (end - start))


def true_intervals(t: ArrayLike, mask: ArrayLike) -> FloatArray:
    """(start, end) times of the runs where a sampled boolean ``mask`` is true (sample-and-hold).

    A run from sample i to sample j−1 (mask false again at j) spans [t_i, t_j); a run reaching
    the last sample ends there.
    """
    tt = np.asarray(t, dtype=float).ravel()
    mm = np.asarray(mask, dtype=bool).ravel()
    if tt.shape != mm.shape:
        raise ValueError("t and mask differ in length")
    if tt.size == 0:
        return np.empty((0, 2))
    edges = np.diff(mm.astype(np.int8))
    starts = [int(i) for i in np.flatnonzero(edges == 1) + 1]
    ends = [int(i) for i in np.flatnonzero(edges == -1) + 1]
    if mm[0]:
        starts.insert(0, 0)
    if mm[-1]:
        ends.append(tt.size - 1)
    return np.array([(tt[a], tt[b]) for a, b in zip(starts, ends, strict=True)]).reshape(-1, 2)


def _mean(values: Sequence[float] | FloatArray) -> float:
    arr = np.asarray(values, dtype=float)
    arr = arr[np.isfinite(arr)]
    return float(np.mean(arr)) if arr.size else math.nan


# --------------------------------------------------------------------------------------------
# metrics of a plan


@dataclass(frozen=True)
class GaitMetrics:
    """Gait metrics over the steady part of a plan (see the module docstring for definitions).

    Lengths in m, speeds in m/s, cadence in steps/min, fractions dimensionless (0–1).
    ``steady_steps`` are the footholds used; ``stride_count`` the number of strides averaged;
    ``notes`` anything that makes a number NaN or less meaningful.
    """

    vertical_excursion_m: float
    lateral_excursion_m: float
    cadence_steps_per_min: float
    step_length_m: float
    step_width_m: float
    double_support_fraction: float
    forward_speed_fluctuation: float
    mean_forward_speed_m_s: float
    step_duration_s: float
    steady_steps: tuple[int, ...]
    stride_count: int
    window_s: tuple[float, float]
    notes: tuple[str, ...] = ()

    def as_dict(self) -> dict[str, float | int | tuple[int, ...] | tuple[float, float] | str]:
        """The metrics by field name (notes joined by '; ')."""
        out: dict[str, float | int | tuple[int, ...] | tuple[float, float] | str] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = "; ".join(value) if f.name == "notes" else value
        return out


METRIC_LABELS: dict[str, tuple[str, str, float]] = {
    "vertical_excursion_m": ("CoM vertical excursion (p-p per stride)", "cm", 100.0),
    "lateral_excursion_m": ("CoM lateral excursion (p-p per stride)", "cm", 100.0),
    "cadence_steps_per_min": ("cadence", "steps/min", 1.0),
    "step_length_m": ("step length", "m", 1.0),
    "step_width_m": ("step width", "m", 1.0),
    "double_support_fraction": ("double support (of gait cycle)", "%", 100.0),
    "forward_speed_fluctuation": ("forward-speed fluctuation (p-p / mean)", "%", 100.0),
    "mean_forward_speed_m_s": ("mean forward speed", "m/s", 1.0),
    "step_duration_s": ("step duration", "s", 1.0),
}
"""Display name, display unit and the factor from the SI value to the display unit."""


def double_support_intervals(plan: Plan) -> list[tuple[float, float]]:
    """(start, end) times (s) of every phase in which both feet touch the ground.

    Taken from the plan's phase schedule (dual-support and quintic-blend phases), exact.
    """
    phases = getattr(plan, "phases", None)
    out: list[tuple[float, float]] = []
    if phases:
        for ph in phases:
            if getattr(ph, "kind", "single") != "single":
                out.append((float(ph.start_time_s), float(ph.end_time_s)))
        return out
    for tr in plan.transitions:
        ds = tr.dual_support
        if ds is not None:
            out.append((ds.start_time_s, ds.end_time_s))
    return out


def _steady_range(n: int, steady: tuple[int, int]) -> list[int]:
    skip_first, skip_last = steady
    if skip_first < 0 or skip_last < 0:
        raise ValueError("steady exclusions must be non-negative")
    return list(range(skip_first, n - skip_last))


def _samples(plan: Plan, rate_hz: float) -> Trajectory:
    """Plan samples at ``rate_hz`` plus the instants where extremes occur.

    Added: every apex (lateral extremes), 1 ns either side of every phase boundary (the
    forward-speed peak of an instant switch is a cusp there) and every crossing of a surface
    kink (vertical extremes). Boundaries are approached, not hit: a sample exactly at a phase's
    first instant can fall on the wrong side of a floating-point tie between two phases.
    """
    count = int(np.floor(plan.duration_s * rate_hz + 1e-9)) + 1
    extra = [np.arange(count) / rate_hz, np.array([s.apex_time_s for s in plan.steps])]
    for ph in getattr(plan, "phases", ()) or ():
        for b in (float(ph.start_time_s), float(ph.end_time_s)):
            extra.append(np.array([b - 1e-9, b + 1e-9]))
    t = _distinct(np.clip(np.concatenate(extra), 0.0, plan.duration_s))
    first = plan.sample_times(t)
    x = first.com_position[:, 0]
    if not np.all(np.diff(x) > -1e-12):
        return first
    x = np.maximum.accumulate(x)
    # the CoM moves forward: add the instants it crosses the surface's kinks (z extremes there)
    bx = np.asarray(plan.surface.breakpoints_x, dtype=float)
    bx = bx[(bx > x[0]) & (bx < x[-1])]
    t_kinks = np.interp(bx, x, first.time_s)
    return plan.sample_times(_distinct(np.concatenate((t, t_kinks))))


def _distinct(times: FloatArray, tol: float = 1e-12) -> FloatArray:
    """Sorted times with those closer than ``tol`` (s) to their predecessor dropped."""
    t = np.unique(times)
    return np.asarray(t[np.concatenate(([True], np.diff(t) > tol))], dtype=float)


def gait_metrics(
    plan: Plan,
    trajectory: Trajectory | None = None,
    steady: tuple[int, int] = DEFAULT_STEADY,
    *,
    rate_hz: float = DEFAULT_RATE_HZ,
) -> GaitMetrics:
    """Gait metrics of ``plan`` over its steady steps.

    ``steady = (a, b)`` excludes the first ``a`` and the last ``b`` footholds (default (2, 2)).
    ``trajectory`` supplies the CoM samples; without it the plan is sampled at ``rate_hz`` with
    the apex and phase-boundary instants added, so extremes at those instants are exact.
    """
    n = len(plan.steps)
    idx = _steady_range(n, steady)
    notes: list[str] = []
    if len(idx) < 2:
        notes.append(
            f"only {max(len(idx), 0)} steady foothold(s) of {n} with steady={steady}: "
            "no steady step; use a smaller exclusion or a longer walk"
        )
        nan = math.nan
        return GaitMetrics(
            nan, nan, nan, nan, nan, nan, nan, nan, nan, tuple(idx), 0, (nan, nan), tuple(notes)
        )
    traj = trajectory if trajectory is not None else _samples(plan, rate_hz)
    apex_t = np.array([plan.steps[k].apex_time_s for k in idx])
    feet = np.array([plan.steps[k].foot_position_world for k in idx])
    start, end = float(apex_t[0]), float(apex_t[-1])
    strides = stride_bounds(apex_t, 2)
    if strides.shape[0] == 0:
        notes.append(
            f"the steady window (footholds {idx[0]}–{idx[-1]}) holds no full stride: "
            "excursions and speed fluctuation are NaN"
        )
    t = traj.time_s
    pos, vel = traj.com_position, traj.com_velocity
    vertical = peak_to_peak_per_stride(t, pos[:, 2], strides)
    lateral = peak_to_peak_per_stride(t, pos[:, 1], strides)
    # speed fluctuation with the exact stride mean: distance / duration between apexes
    mean_vx = np.array(
        [(np.interp(b, t, pos[:, 0]) - np.interp(a, t, pos[:, 0])) / (b - a) for a, b in strides]
    )
    fluct = peak_to_peak_per_stride(t, vel[:, 0], strides) / mean_vx if strides.size else []
    x_start = float(np.interp(start, t, pos[:, 0]))
    x_end = float(np.interp(end, t, pos[:, 0]))
    if np.any(np.abs(np.diff(feet[:, 2])) > 1e-9):
        notes.append("footholds at different heights: vertical excursion includes the terrain")
    return GaitMetrics(
        vertical_excursion_m=_mean(vertical),
        lateral_excursion_m=_mean(lateral),
        cadence_steps_per_min=cadence_steps_per_min(apex_t),
        step_length_m=_mean(np.diff(feet[:, 0])),
        step_width_m=_mean(np.abs(np.diff(feet[:, 1]))),
        double_support_fraction=interval_fraction(double_support_intervals(plan), start, end),
        forward_speed_fluctuation=_mean(fluct),
        mean_forward_speed_m_s=(x_end - x_start) / (end - start),
        step_duration_s=(end - start) / (len(idx) - 1),
        steady_steps=tuple(idx),
        stride_count=int(strides.shape[0]),
        window_s=(start, end),
        notes=tuple(notes),
    )
