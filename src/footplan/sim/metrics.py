"""How well the simulated body followed the plan (``docs/simulation.md`` §3), from the log.

* CoM error: ‖c_sim − c_plan‖ (whole-body CoM), its largest value and RMS over the run;
* trunk tilt: the angle between the trunk's axis and the vertical, arccos(R₃₃);
* slip: for every stretch in which a foot carries load (normal force > :data:`LOAD_FRACTION`
  of the weight), the largest tangential travel of its centre from where the stretch began
  (the part along the contact normal removed); the largest of all;
* lift-offs: a foot losing contact while the plan still puts more than
  :data:`LOAD_FRACTION` of the weight on it;
* force error: RMS over time of (‖f_L,sim − f_L,plan‖² + ‖f_R,sim − f_R,plan‖²)^½.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
LOAD_FRACTION = 0.05


@dataclass(frozen=True, kw_only=True)
class SimulationLog:
    """The run sampled at ``log_rate_hz`` (world frame, SI; per-side arrays left first).

    ``com_*`` the whole-body CoM simulated and planned; ``trunk_quaternion`` (w, x, y, z);
    ``foot_position`` the foot centres, ``foot_position_plan`` the planned contact points or
    swing points; ``contact`` whether each foot touches, ``contact_plan`` whether the plan
    has it down, ``loaded`` whether the controller loaded it; ``force`` the ground force on
    each foot from the engine, ``force_plan`` the plan's, ``force_command`` the controller's
    request; ``normal`` the planned contact normals; ``torque`` the joint torques (2 × 4);
    ``clipped`` forces cut to their friction cone at that step.
    """

    time_s: FloatArray
    com_position: FloatArray
    com_velocity: FloatArray
    com_position_plan: FloatArray
    com_velocity_plan: FloatArray
    trunk_quaternion: FloatArray
    foot_position: FloatArray
    foot_position_plan: FloatArray
    contact: NDArray[np.bool_]
    contact_plan: NDArray[np.bool_]
    loaded: NDArray[np.bool_]
    force: FloatArray
    force_plan: FloatArray
    force_command: FloatArray
    normal: FloatArray
    torque: FloatArray
    clipped: NDArray[np.int64]
    foot_radius_m: float

    @property
    def com_error(self) -> FloatArray:
        out: FloatArray = np.linalg.norm(self.com_position - self.com_position_plan, axis=1)
        return out

    @property
    def trunk_tilt(self) -> FloatArray:
        q = self.trunk_quaternion
        r33 = 1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2)
        return np.asarray(np.arccos(np.clip(r33, -1.0, 1.0)))

    @property
    def trunk_yaw(self) -> FloatArray:
        q = self.trunk_quaternion
        w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
        return np.asarray(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


@dataclass(frozen=True, kw_only=True)
class SimulationMetrics:
    """The numbers of ``simulation.json`` (names with units; see the module docstring)."""

    com_error_max_m: float
    com_error_rms_m: float
    com_error_final_m: float
    trunk_tilt_max_rad: float
    trunk_yaw_max_rad: float
    slip_max_m: float
    lift_offs: int
    fell: bool
    fall_time_s: float | None
    fall_reason: str
    force_error_rms_n: float
    max_hip_torque_nm: float
    max_leg_force_n: float
    cone_clips: int
    sim_time_s: float
    wall_time_s: float
    real_time_factor: float

    def as_dict(self) -> dict[str, float | int | bool | str | None]:
        return asdict(self)


def slip_travel(log: SimulationLog, *, load_n: float) -> FloatArray:
    """Per side, the largest tangential travel (m) of a foot centre within a loaded stretch."""
    out = np.zeros(2)
    normal_force = np.einsum("tij,tij->ti", log.force, log.normal)
    for side in range(2):
        loaded = normal_force[:, side] > load_n
        start = None
        for k in range(loaded.size + 1):
            on = k < loaded.size and bool(loaded[k])
            if on and start is None:
                start = k
            elif not on and start is not None:
                d = log.foot_position[start:k, side] - log.foot_position[start, side]
                n = log.normal[start:k, side]
                tangential = d - np.sum(d * n, axis=1)[:, None] * n
                out[side] = max(out[side], float(np.max(np.linalg.norm(tangential, axis=1))))
                start = None
    return out


def lift_off_count(log: SimulationLog, *, load_n: float) -> int:
    """Times a foot lost contact while the plan had more than ``load_n`` on it."""
    planned_n = np.einsum("tij,tij->ti", log.force_plan, log.normal)
    count = 0
    for side in range(2):
        c = log.contact[:, side]
        lost = c[:-1] & ~c[1:] & (planned_n[1:, side] > load_n) & log.contact_plan[1:, side]
        count += int(np.sum(lost))
    return count


def simulation_metrics(
    log: SimulationLog,
    *,
    mass_kg: float,
    gravity: float,
    fall_time_s: float | None,
    fall_reason: str,
    sim_time_s: float,
    wall_time_s: float,
) -> SimulationMetrics:
    """The metrics of a run's log."""
    load = LOAD_FRACTION * mass_kg * gravity
    err = log.com_error
    ferr = np.sum((log.force - log.force_plan) ** 2, axis=(1, 2))
    return SimulationMetrics(
        com_error_max_m=float(err.max()),
        com_error_rms_m=float(np.sqrt(np.mean(err**2))),
        com_error_final_m=float(err[-1]),
        trunk_tilt_max_rad=float(log.trunk_tilt.max()),
        trunk_yaw_max_rad=float(np.abs(log.trunk_yaw).max()),
        slip_max_m=float(slip_travel(log, load_n=load).max()),
        lift_offs=lift_off_count(log, load_n=load),
        fell=fall_time_s is not None,
        fall_time_s=fall_time_s,
        fall_reason=fall_reason,
        force_error_rms_n=float(np.sqrt(np.mean(ferr))),
        max_hip_torque_nm=float(np.abs(log.torque[:, :, :3]).max()),
        max_leg_force_n=float(np.abs(log.torque[:, :, 3]).max()),
        cone_clips=int(log.clipped.sum()),
        sim_time_s=sim_time_s,
        wall_time_s=wall_time_s,
        real_time_factor=sim_time_s / wall_time_s if wall_time_s > 0 else float("inf"),
    )
