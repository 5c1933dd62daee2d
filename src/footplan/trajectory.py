"""Time-stamped CoM trajectories sampled from a plan (SPEC §8).

z comes from the surface: ż = h'(x) ẋ and z̈ = h'(x) ẍ + h''(x) ẋ² (the impulsive part at a
breakpoint is reported in the plan's diagnostics, not sampled).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

CSV_COLUMNS = (
    "t",
    "com_x",
    "com_y",
    "com_z",
    "com_vx",
    "com_vy",
    "com_vz",
    "com_ax",
    "com_ay",
    "com_az",
    "stance",
)


@dataclass(frozen=True)
class Trajectory:
    """Samples at ``rate_hz``: times (s), CoM position/velocity/acceleration (N×3, world frame,
    m, m/s, m/s²) and the index of the stance step at each sample."""

    rate_hz: float
    time_s: FloatArray
    com_position: FloatArray
    com_velocity: FloatArray
    com_acceleration: FloatArray
    stance_step: NDArray[np.int64]

    def __len__(self) -> int:
        return int(self.time_s.size)

    @property
    def com_x(self) -> FloatArray:
        return self.com_position[:, 0]

    @property
    def com_y(self) -> FloatArray:
        return self.com_position[:, 1]

    @property
    def com_z(self) -> FloatArray:
        return self.com_position[:, 2]

    @property
    def com_velocity_x(self) -> FloatArray:
        return self.com_velocity[:, 0]

    @property
    def com_velocity_y(self) -> FloatArray:
        return self.com_velocity[:, 1]

    def as_table(self) -> FloatArray:
        """Columns of :data:`CSV_COLUMNS` as one (N × 11) array."""
        return np.column_stack(
            (
                self.time_s,
                self.com_position,
                self.com_velocity,
                self.com_acceleration,
                self.stance_step.astype(float),
            )
        )
