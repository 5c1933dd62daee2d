"""The CoM of a plan at any times: the contact schedule evaluated phase by phase.

Each phase gives (x, ẋ, ẍ) and (y, ẏ, ÿ) at times inside it; z follows from the CoM surface,
ż = h'(x) ẋ and z̈ = h'(x) ẍ + h''(x) ẋ² (``docs/method.md`` §8; h'' = 0 on the segments of a
piecewise-linear surface, whose kinks are reported as impulses), except in a quintic blend
phase, which has its own z polynomial.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplan.dynamics.surface import ComSurface, surface_arrays
from footplan.motion.schedule import BlendPhase, Phase, SinglePhase

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class Kinematics:
    """CoM samples (world frame; m, m/s, m/s², rows per sample) with the contact phase of each:
    ``stance_step`` (the trailing step in a two-foot phase), ``phase`` ("single", "dual" or
    "blend") and ``load_ratio`` s (NaN in single support)."""

    time_s: FloatArray
    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    stance_step: NDArray[np.int64]
    phase: NDArray[np.str_]
    load_ratio: FloatArray

    def __len__(self) -> int:
        return int(self.time_s.size)

    def take(self, rows: NDArray[np.intp]) -> Kinematics:
        """The samples ``rows``, in that order."""
        return Kinematics(
            time_s=self.time_s[rows],
            position=self.position[rows],
            velocity=self.velocity[rows],
            acceleration=self.acceleration[rows],
            stance_step=self.stance_step[rows],
            phase=self.phase[rows],
            load_ratio=self.load_ratio[rows],
        )


def phase_index(phases: Sequence[Phase], times: FloatArray) -> NDArray[np.intp]:
    """Index of the phase holding each time (the later phase at a shared boundary)."""
    ends = np.array([p.end_time_s for p in phases[:-1]])
    return np.asarray(np.searchsorted(ends, times, side="right"))


def on_surface(
    surface: ComSurface,
    sagittal: tuple[FloatArray, FloatArray, FloatArray],
    lateral: tuple[FloatArray, FloatArray, FloatArray],
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(position, velocity, acceleration), n × 3, of CoM samples on the surface: z = h(x),
    ż = h'ẋ, z̈ = h'ẍ + h''ẋ² (``docs/method.md`` §10)."""
    (x, vx, ax), (y, vy, ay) = sagittal, lateral
    z, slope, curvature = surface_arrays(surface, x)
    return (
        np.column_stack((x, y, z)),
        np.column_stack((vx, vy, slope * vx)),
        np.column_stack((ax, ay, slope * ax + curvature * vx * vx)),
    )


def phase_kinematics(
    surface: ComSurface, phase: Phase, times: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(position, velocity, acceleration), n × 3, of one phase at ``times`` inside it."""
    sagittal, lateral = phase.sagittal(times), phase.lateral(times)
    if isinstance(phase, BlendPhase):
        (x, vx, ax), (y, vy, ay) = sagittal, lateral
        z, vz, az = phase.vertical(times)
        return (
            np.column_stack((x, y, z)),
            np.column_stack((vx, vy, vz)),
            np.column_stack((ax, ay, az)),
        )
    return on_surface(surface, sagittal, lateral)


def kinematics_at(
    surface: ComSurface, phases: Sequence[Phase], times: Sequence[float] | FloatArray
) -> Kinematics:
    """The CoM and the contact phase at ``times`` (s, within the schedule)."""
    t = np.asarray(times, dtype=float)
    n = t.size
    pos, vel, acc = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    load = np.full(n, np.nan)
    stance = np.empty(n, dtype=np.int64)
    kind = np.empty(n, dtype="<U6")
    which = phase_index(phases, t)
    # the samples of each phase as one slice of a stable sort: linear in samples and phases
    # (a mask per phase would scan every sample once per phase)
    order = np.argsort(which, kind="stable")
    present, first = np.unique(which[order], return_index=True)
    for i, lo, hi in zip(present, first, [*first[1:], n], strict=True):
        ph = phases[int(i)]
        rows = order[lo:hi]
        pos[rows], vel[rows], acc[rows] = phase_kinematics(surface, ph, t[rows])
        kind[rows] = ph.kind
        stance[rows] = ph.step
        if not isinstance(ph, SinglePhase):
            load[rows] = ph.load_ratio(t[rows])
    return Kinematics(
        time_s=t,
        position=pos,
        velocity=vel,
        acceleration=acc,
        stance_step=stance,
        phase=kind,
        load_ratio=load,
    )
