"""What the simulation video draws of a replanned plan (``docs/simulation.md`` §4).

The model's own markers (:func:`footplan.sim.mjcf.build_model`'s sites) show the plan the run
started with. After a replanned push the controller tracks another plan: from the replanning
instant on the video adds that plan's footholds — the stance foot's and every later one, as
gold discs on the ground — and its CoM path (gold capsules), so that a moved foothold or a new
CoM course is seen where the biped actually goes. Data only: :mod:`footplan.sim.video` turns
it into MuJoCo scene geoms.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from footplan.sim.mjcf import COM_MARKER_STEP_S

if TYPE_CHECKING:
    from footplan.sim.engine import SimulationResult

FloatArray = NDArray[np.float64]

REPLANNED_RGBA = (0.95, 0.68, 0.1, 0.85)  # gold: the plan tracked after the push
DISC_RADIUS_M = 0.07  # a little wider than the original plan's 0.06 m discs: both stay visible
DISC_HALF_HEIGHT_M = 0.0015
COM_RADIUS_M = 0.007


@dataclass(frozen=True, kw_only=True)
class ReplannedOverlay:
    """The replanned plan as the video draws it from ``time_s`` (s) on: discs at
    ``disc_center_world`` (rows; m) with axes ``disc_normal`` (unit rows), on the ground below
    each foothold, and the CoM path as segments between consecutive rows of
    ``com_path_world`` (m, one row every ``COM_MARKER_STEP_S``)."""

    time_s: float
    disc_center_world: FloatArray
    disc_normal: FloatArray
    com_path_world: FloatArray


def replanned_overlay(result: SimulationResult) -> ReplannedOverlay | None:
    """The overlay of ``result``'s replanned plan (``None`` when the run kept its plan).

    Footholds from the stance step at the replanning instant on; each disc's centre is the
    planned foot point (the foot ball's centre) moved ``foot_radius_m`` − 3 mm along minus its
    normal, i.e. just above the simulated ground, as the model's own markers are."""
    plan, record = result.replanned_plan, result.replan
    if plan is None or record.time_s is None:
        return None
    first = record.step if record.step is not None else 0
    steps = [s for s in plan.steps if s.index >= first]
    normal = np.array([s.normal for s in steps], dtype=float).reshape(-1, 3)
    foot = np.array([s.foot_position_world for s in steps], dtype=float).reshape(-1, 3)
    drop = result.model.foot_radius_m - 0.003
    path = plan.sample(1.0 / COM_MARKER_STEP_S).com_position
    return ReplannedOverlay(
        time_s=float(record.time_s),
        disc_center_world=foot - drop * normal,
        disc_normal=normal,
        com_path_world=np.asarray(path, dtype=float),
    )


def frame_from_z(axis: FloatArray) -> FloatArray:
    """A rotation matrix (row-major 3 × 3) whose third column is the unit vector ``axis``."""
    z = np.asarray(axis, dtype=float) / float(np.linalg.norm(axis))
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= float(np.linalg.norm(x))
    y = np.cross(z, x)
    return np.column_stack((x, y, z))
