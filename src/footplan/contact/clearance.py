"""One physical rule: the CoM stays ``com_surface.min_clearance`` above the terrain under it
(``docs/method.md`` §8); :class:`~footplan.errors.TerrainClearanceError` otherwise."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from footplan.errors import TerrainClearanceError, round_down, round_up
from footplan.motion.kinematics import Kinematics
from footplan.terrain import Terrain

FloatArray = NDArray[np.float64]


def check_com_clearance(terrain: Terrain | None, kin: Kinematics, min_clearance: float) -> float:
    """Raise if the CoM comes within ``min_clearance`` (m) of the terrain; return the least
    height of the CoM above it (NaN without a terrain)."""
    if terrain is None:
        return float("nan")
    x, y, z = kin.position[:, 0], kin.position[:, 1], kin.position[:, 2]
    gap = z - terrain.height(x, y)
    i = int(np.argmin(gap))
    if gap[i] < min_clearance:
        k = int(kin.stance_step[i])
        raise TerrainClearanceError(
            f"step {k}: at t = {kin.time_s[i]:.4f} s (x = {x[i]:.4f} m) the CoM is "
            f"{gap[i]:.4f} m above the terrain, less than com_surface.min_clearance = "
            f"{min_clearance:.4f} m",
            step=k,
            remedy=(
                f"raise the CoM surface there by at least "
                f"{round_up(max(min_clearance - gap[i], 1e-4), 4)} m (e.g. a larger "
                "com_surface.auto.height), or lower com_surface.min_clearance"
                + (f" to {round_down(gap[i], 4)} m" if gap[i] >= 0.0 else "")
            ),
        )
    return float(gap[i])
