"""Time-stamped samples of a plan (``docs/method.md`` §8): CoM motion, contact schedule, CoP,
forces, feet and legs.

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
    "phase",
    "cop_x",
    "cop_y",
    "cop_z",
    "load_ratio",
    "force_left_x",
    "force_left_y",
    "force_left_z",
    "force_right_x",
    "force_right_y",
    "force_right_z",
    "internal_force",
    "friction_margin_left",
    "friction_margin_right",
    "friction_margin_min",
    "moment_residual",
    "left_foot_x",
    "left_foot_y",
    "left_foot_z",
    "right_foot_x",
    "right_foot_y",
    "right_foot_z",
    "left_foot_vx",
    "left_foot_vy",
    "left_foot_vz",
    "right_foot_vx",
    "right_foot_vy",
    "right_foot_vz",
    "leg_length_left",
    "leg_length_right",
)


@dataclass(frozen=True, kw_only=True)
class Trajectory:
    """Samples at ``rate_hz`` (world frame; m, m/s, m/s², N, N·m).

    ``stance_step`` is the step whose foot is on the ground (the trailing one in dual
    support); ``phase`` is ``"single"``, ``"dual"`` or ``"blend"`` (the quintic comparison
    model). ``cop`` is the (virtual) centre of pressure; ``load_ratio`` s of the dual phase
    (NaN in single support). Forces are those the ground applies to each foot; a foot in the
    air has zero force and a NaN friction margin. ``moment_residual`` is the moment about the
    CoM that no point forces at the contacts can produce (0 for the dynamic models, generally
    not for the quintic blend). Foot positions and velocities are those of the stance or swing
    foot of each side; leg lengths (hip to foot) are NaN for a foot in the air.
    """

    rate_hz: float
    time_s: FloatArray
    com_position: FloatArray
    com_velocity: FloatArray
    com_acceleration: FloatArray
    stance_step: NDArray[np.int64]
    phase: NDArray[np.str_]
    cop: FloatArray
    load_ratio: FloatArray
    force_left: FloatArray
    force_right: FloatArray
    internal_force: FloatArray
    friction_margin_left: FloatArray
    friction_margin_right: FloatArray
    moment_residual: FloatArray
    left_foot_position: FloatArray
    left_foot_velocity: FloatArray
    right_foot_position: FloatArray
    right_foot_velocity: FloatArray
    leg_length_left: FloatArray
    leg_length_right: FloatArray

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

    @property
    def friction_margin_min(self) -> FloatArray:
        """The smaller margin of the feet in contact."""
        return np.asarray(np.fmin(self.friction_margin_left, self.friction_margin_right))

    def columns(self) -> dict[str, NDArray[np.generic]]:
        """Every column of :data:`CSV_COLUMNS` by name."""
        cols: dict[str, NDArray[np.generic]] = {"t": self.time_s}
        for i, axis in enumerate("xyz"):
            cols[f"com_{axis}"] = self.com_position[:, i]
        for i, axis in enumerate("xyz"):
            cols[f"com_v{axis}"] = self.com_velocity[:, i]
        for i, axis in enumerate("xyz"):
            cols[f"com_a{axis}"] = self.com_acceleration[:, i]
        cols["stance"] = self.stance_step
        cols["phase"] = self.phase
        for i, axis in enumerate("xyz"):
            cols[f"cop_{axis}"] = self.cop[:, i]
        cols["load_ratio"] = self.load_ratio
        for i, axis in enumerate("xyz"):
            cols[f"force_left_{axis}"] = self.force_left[:, i]
        for i, axis in enumerate("xyz"):
            cols[f"force_right_{axis}"] = self.force_right[:, i]
        cols["internal_force"] = self.internal_force
        cols["friction_margin_left"] = self.friction_margin_left
        cols["friction_margin_right"] = self.friction_margin_right
        cols["friction_margin_min"] = self.friction_margin_min
        cols["moment_residual"] = self.moment_residual
        for side, p, v in (
            ("left", self.left_foot_position, self.left_foot_velocity),
            ("right", self.right_foot_position, self.right_foot_velocity),
        ):
            for i, axis in enumerate("xyz"):
                cols[f"{side}_foot_{axis}"] = p[:, i]
                cols[f"{side}_foot_v{axis}"] = v[:, i]
        cols["leg_length_left"] = self.leg_length_left
        cols["leg_length_right"] = self.leg_length_right
        return cols
