"""Everything a plan's motion is made of, as one record: what sampling and the contact checks
evaluate (the report-level results are in :mod:`footplan.results`)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from footplan.dynamics.surface import ComSurface
from footplan.motion.footholds import Footholds
from footplan.motion.schedule import Phase
from footplan.motion.stance_table import StanceTable, stance_table
from footplan.motion.swing_path import Swing
from footplan.scenario.model import LegSettings
from footplan.terrain import Terrain

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class PlanMotion:
    """The CoM surface, the contact schedule (``phases`` in time order), the footholds and the
    swings of a plan, with the body's mass (kg), gravity (m/s²), hips (``legs``) and the
    terrain (``None``: footholds given without one)."""

    surface: ComSurface
    phases: tuple[Phase, ...]
    footholds: Footholds
    swings: tuple[Swing, ...]
    mass: float
    gravity: float
    legs: LegSettings
    terrain: Terrain | None

    @property
    def duration_s(self) -> float:
        return self.phases[-1].end_time_s

    @cached_property
    def phase_ends_s(self) -> FloatArray:
        """End times of all phases but the last (what :func:`~footplan.motion.kinematics.
        phase_index` searches)."""
        return np.array([p.end_time_s for p in self.phases[:-1]])

    def phases_between(self, start_s: float, end_s: float) -> tuple[Phase, ...]:
        """The consecutive phases holding the times in [start_s, end_s], by binary search
        (the later phase at a shared boundary, as :func:`~footplan.motion.kinematics.
        phase_index`)."""
        first, last = np.searchsorted(self.phase_ends_s, (start_s, end_s), side="right")
        return self.phases[int(first) : int(last) + 1]

    @cached_property
    def stance_table(self) -> StanceTable | None:
        """All single-support pieces in flat arrays (:mod:`footplan.motion.stance_table`)."""
        return stance_table(self.phases, self.surface)
