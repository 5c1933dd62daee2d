"""The files of a simulation (``docs/simulation.md`` §4): ``simulation.json`` (settings, model,
metrics), ``simulation.csv`` (the log), the figure and the video — all made in memory first and
then written atomically, so a failed run leaves nothing half-written."""

from __future__ import annotations

import json
import math
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from footplan._version import __version__
from footplan.io.atomic import atomic_write_bytes, atomic_write_text
from footplan.sim.reference import SIDES

if TYPE_CHECKING:
    from footplan.results.records import Plan
    from footplan.sim.engine import SimulationResult
    from footplan.sim.metrics import SimulationLog

JSON_NAME = "simulation.json"
CSV_NAME = "simulation.csv"
FIGURE_NAME = "simulation.png"
VIDEO_NAME = "walk.mp4"
FORMAT_VERSION = 1


def _clean(value: Any) -> Any:
    """JSON-safe: NaN/inf → None, tuples → lists, numpy scalars → Python."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def simulation_json(plan: Plan, result: SimulationResult, *, source: str) -> str:
    """The text of ``simulation.json``."""
    s = result.settings
    m = result.model
    data = {
        "footplan_version": __version__,
        "format_version": FORMAT_VERSION,
        "source": source,
        "scenario": plan.scenario.name,
        "plan_duration_s": plan.duration_s,
        "metrics": result.metrics.as_dict(),
        "push": None if s.push is None else asdict(s.push),
        "push_delta_v": result.push_delta_v,
        "replan": asdict(result.replan),
        "settings": {
            "time_step_s": s.time_step_s,
            "friction_scale": s.friction_scale,
            "replan": s.replan,
            "replan_delay_s": s.replan_delay_s,
            "seed": s.seed,
            "log_rate_hz": s.log_rate_hz,
            "video_fps": s.video_fps,
            "body": asdict(s.body),
            "gains": asdict(s.gains),
        },
        "model": {
            "total_mass_kg": m.total_mass_kg,
            "trunk_mass_kg": m.trunk_mass_kg,
            "trunk_inertia_kg_m2": m.trunk_inertia,
            "hips_trunk": m.hips_trunk,
            "leg_range_m": m.leg_range_m,
            "foot_radius_m": m.foot_radius_m,
            "terrain_geoms": m.terrain_geoms,
        },
    }
    return json.dumps(_clean(data), indent=2) + "\n"


def csv_columns() -> list[str]:
    """The columns of ``simulation.csv`` (world frame, SI)."""
    cols = ["t"]
    cols += [f"com_{a}" for a in "xyz"] + [f"com_v{a}" for a in "xyz"]
    cols += [f"com_plan_{a}" for a in "xyz"]
    cols += ["trunk_qw", "trunk_qx", "trunk_qy", "trunk_qz", "trunk_tilt", "trunk_yaw"]
    for side in SIDES:
        cols += [f"{side}_foot_{a}" for a in "xyz"] + [f"{side}_foot_plan_{a}" for a in "xyz"]
        cols += [f"{side}_contact", f"{side}_contact_plan", f"{side}_loaded"]
        cols += [f"force_{side}_{a}" for a in "xyz"] + [f"force_{side}_plan_{a}" for a in "xyz"]
    return cols


def simulation_csv(log: SimulationLog) -> str:
    """The text of ``simulation.csv`` (one row per logged step)."""
    parts = [
        log.time_s[:, None],
        log.com_position,
        log.com_velocity,
        log.com_position_plan,
        log.trunk_quaternion,
        log.trunk_tilt[:, None],
        log.trunk_yaw[:, None],
    ]
    for i in range(2):
        parts += [
            log.foot_position[:, i],
            log.foot_position_plan[:, i],
            log.contact[:, i, None].astype(float),
            log.contact_plan[:, i, None].astype(float),
            log.loaded[:, i, None].astype(float),
            log.force[:, i],
            log.force_plan[:, i],
        ]
    table = np.hstack(parts)
    lines = [",".join(csv_columns())]
    lines += [",".join(f"{v:.9g}" for v in row) for row in table]
    return "\n".join(lines) + "\n"


def write_outputs(
    out_dir: Path,
    *,
    plan: Plan,
    result: SimulationResult,
    source: str,
    figure_png: bytes,
    video_mp4: bytes | None,
) -> dict[str, Path]:
    """Write every file into ``out_dir`` (each atomically; all made before the first write)."""
    paths = {
        "json": out_dir / JSON_NAME,
        "csv": out_dir / CSV_NAME,
        "figure": out_dir / FIGURE_NAME,
    }
    texts = {
        "json": simulation_json(plan, result, source=source),
        "csv": simulation_csv(result.log),
    }
    atomic_write_text(paths["csv"], texts["csv"])
    atomic_write_bytes(paths["figure"], figure_png)
    if video_mp4 is not None:
        paths["video"] = out_dir / VIDEO_NAME
        atomic_write_bytes(paths["video"], video_mp4)
    atomic_write_text(paths["json"], texts["json"])  # last: its presence means a whole run
    return paths
