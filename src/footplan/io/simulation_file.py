"""A simulated walk written next to a plan (``simulation.csv``), read for the viewer to show
beside the planned one.

The file is read by its column names: ``t`` (s) and ``com_x``, ``com_y``, ``com_z`` (m, world
frame) are needed; ``left_foot_x … _z`` and ``right_foot_x … _z`` (m) are used when present (a
simulated biped is then drawn, else only its CoM), as are ``trunk_qw``, ``trunk_qx``,
``trunk_qy``, ``trunk_qz`` (the trunk's orientation, a unit quaternion, world from body).
Other columns are ignored; rows must be in increasing time.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from footplan.errors import ScenarioError

FloatArray = NDArray[np.float64]

SIMULATION_CSV = "simulation.csv"
REQUIRED = ("t", "com_x", "com_y", "com_z")
FOOT_COLUMNS = {side: tuple(f"{side}_foot_{a}" for a in "xyz") for side in ("left", "right")}
TRUNK_COLUMNS = ("trunk_qw", "trunk_qx", "trunk_qy", "trunk_qz")


@dataclass(frozen=True, kw_only=True)
class SimulatedMotion:
    """A simulated walk: times (s), CoM (n × 3, m), feet (n × 3, m, or ``None``) and the
    trunk's orientation as unit quaternions w, x, y, z (n × 4, or ``None``)."""

    source: Path
    time_s: FloatArray
    com_position: FloatArray
    left_foot_position: FloatArray | None
    right_foot_position: FloatArray | None
    trunk_orientation_wxyz: FloatArray | None

    @property
    def has_feet(self) -> bool:
        return self.left_foot_position is not None and self.right_foot_position is not None

    def at(self, time_s: FloatArray) -> SimulatedMotion:
        """The motion linearly interpolated at ``time_s`` (held at the ends)."""
        t = np.asarray(time_s, dtype=float)

        def interp(a: FloatArray | None) -> FloatArray | None:
            if a is None:
                return None
            return np.column_stack([np.interp(t, self.time_s, a[:, j]) for j in range(a.shape[1])])

        q = interp(self.trunk_orientation_wxyz)
        if q is not None:
            q /= np.linalg.norm(q, axis=1)[:, None]
        com = interp(self.com_position)
        assert com is not None
        return SimulatedMotion(
            source=self.source,
            time_s=t,
            com_position=com,
            left_foot_position=interp(self.left_foot_position),
            right_foot_position=interp(self.right_foot_position),
            trunk_orientation_wxyz=q,
        )

    def trunk_axis(self) -> FloatArray | None:
        """The trunk's body z axis in the world (n × 3), from its quaternions."""
        q = self.trunk_orientation_wxyz
        if q is None:
            return None
        w, x, y, z = q.T
        return np.column_stack((2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)))


def find_simulation(directory: Path) -> Path | None:
    """``directory/simulation.csv`` if it is there."""
    path = directory / SIMULATION_CSV
    return path if path.is_file() else None


def read_simulation_csv(path: Path) -> SimulatedMotion:
    """Read a simulated walk; :class:`~footplan.errors.ScenarioError` naming the file and the
    column or row when it cannot be used."""
    try:
        with path.open(encoding="utf-8", newline="") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as err:
        raise ScenarioError(f"cannot read: {err}", location=str(path)) from None
    if not rows:
        raise ScenarioError("is empty", location=str(path))
    header = [h.strip() for h in rows[0]]
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise ScenarioError(
            f"has no column {', '.join(missing)} (columns: {', '.join(header[:12])}"
            f"{' …' if len(header) > 12 else ''})",
            location=str(path),
            remedy="write the simulated CoM as columns t, com_x, com_y, com_z",
        )
    col = {name: i for i, name in enumerate(header)}
    wanted = list(REQUIRED)
    feet = all(c in col for side in FOOT_COLUMNS.values() for c in side)
    trunk = all(c in col for c in TRUNK_COLUMNS)
    if feet:
        wanted += [c for side in FOOT_COLUMNS.values() for c in side]
    if trunk:
        wanted += list(TRUNK_COLUMNS)
    data = np.empty((len(rows) - 1, len(wanted)))
    for r, row in enumerate(rows[1:]):
        for j, name in enumerate(wanted):
            try:
                value = float(row[col[name]])
            except (IndexError, ValueError):
                raise ScenarioError(
                    f"row {r + 2}, column {name}: not a number",
                    location=str(path),
                ) from None
            if not math.isfinite(value):
                raise ScenarioError(
                    f"row {r + 2}, column {name}: {value} is not finite", location=str(path)
                )
            data[r, j] = value
    if data.shape[0] < 2:
        raise ScenarioError("needs at least two rows of samples", location=str(path))
    t = data[:, 0]
    if np.any(np.diff(t) <= 0.0):
        bad = int(np.flatnonzero(np.diff(t) <= 0.0)[0]) + 3
        raise ScenarioError(f"row {bad}: time t does not increase", location=str(path))
    left = data[:, 4:7] if feet else None
    right = data[:, 7:10] if feet else None
    quat = None
    if trunk:
        quat = data[:, -4:]
        norms = np.linalg.norm(quat, axis=1)
        if np.any(norms < 1e-9):
            raise ScenarioError("a trunk quaternion is zero", location=str(path))
        quat = quat / norms[:, None]
    return SimulatedMotion(
        source=path,
        time_s=t,
        com_position=data[:, 1:4],
        left_foot_position=left,
        right_foot_position=right,
        trunk_orientation_wxyz=quat,
    )
