"""Write a plan to disk: ``plan.json`` and ``trajectory.csv``, atomically (never half a file)."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np

from footplan.errors import OutputError
from footplan.io.plan_json import plan_json
from footplan.io.trajectory_file import Progress, trajectory_file_name, write_trajectory
from footplan.results.records import Plan
from footplan.results.trajectory import CSV_COLUMNS, Trajectory


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path`` and rename it into place: readers
    never see half a file. Failures raise :class:`~footplan.errors.OutputError`."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as err:
        raise OutputError(f"cannot write into {path.parent}: {err.strerror or err}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual permissions
        os.replace(tmp, path)
    except OSError as err:
        Path(tmp).unlink(missing_ok=True)
        raise OutputError(f"cannot write {path}: {err.strerror or err}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    """:func:`atomic_write_bytes` of UTF-8 text."""
    atomic_write_bytes(path, text.encode("utf-8"))


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def trajectory_csv(trajectory: Trajectory) -> str:
    """CSV text of every column of :data:`CSV_COLUMNS` (``phase`` as single/dual/blend)."""
    cols = trajectory.columns()
    text_cols = []
    for name in CSV_COLUMNS:
        col = cols[name]
        if name == "t":
            text_cols.append(np.char.mod("%.6f", col))
        elif name == "stance":
            text_cols.append(np.char.mod("%d", col))
        elif name == "phase":
            text_cols.append(np.asarray(col, dtype=str))
        else:
            text_cols.append(np.char.mod("%.9g", col))
    rows = [",".join(row) for row in zip(*text_cols, strict=True)]
    return ",".join(CSV_COLUMNS) + "\n" + "\n".join(rows) + "\n"


def write_plan(
    plan: Plan,
    out_dir: Path,
    *,
    rate_hz: float = 1000.0,
    scenario_source: Path | None = None,
    fmt: str = "csv",
    progress: Progress | None = None,
) -> dict[str, Path]:
    """Write ``plan.json``, ``trajectory.<fmt>`` (sampled at ``rate_hz``, in chunks:
    :func:`~footplan.io.trajectory_file.write_trajectory`) and a copy of the
    scenario (``scenario.<ext>``, or ``scenario.json`` for the built-in one) into ``out_dir``,
    so that the directory can be re-planned, plotted and reported on later."""
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputError(f"--out {out_dir} exists and is not a directory")
    if scenario_source is not None:
        scenario_path = out_dir / f"scenario{scenario_source.suffix.lower()}"
        scenario_text = scenario_source.read_text(encoding="utf-8")
    else:
        from footplan.scenario.schema import DEFAULT_SCENARIO

        scenario_path = out_dir / "scenario.json"
        scenario_text = json.dumps(DEFAULT_SCENARIO, indent=2) + "\n"
    paths = {
        "plan": out_dir / "plan.json",
        "trajectory": out_dir / trajectory_file_name(fmt),
        "scenario": scenario_path,
    }
    write_trajectory(plan, paths["trajectory"], rate_hz=rate_hz, fmt=fmt, progress=progress)
    for stale in out_dir.glob("scenario.*") if out_dir.is_dir() else ():
        if stale != scenario_path:
            stale.unlink()
    atomic_write_text(paths["plan"], plan_json(plan))
    if scenario_source is None or scenario_source.resolve() != scenario_path.resolve():
        atomic_write_text(scenario_path, scenario_text)
        if scenario_source is not None:
            _copy_grid_file(scenario_source, out_dir)
    return paths


def _copy_grid_file(scenario_source: Path, out_dir: Path) -> None:
    """Copy a terrain height-grid file the scenario refers to, so the copy stays loadable."""
    from footplan.io.scenario_file import read_mapping

    data = read_mapping(scenario_source)
    try:
        name = data["terrain"]["grid"]["file"]
    except (KeyError, TypeError):
        return
    if not isinstance(name, str):
        return
    rel = Path(name)
    if rel.is_absolute() or ".." in rel.parts:
        return  # the copy refers to the same place as the original
    source = scenario_source.parent / rel
    target = out_dir / rel
    if source.resolve() == target.resolve():
        return
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        data = source.read_bytes()
    except OSError as err:
        raise OutputError(f"cannot copy the grid file {source} to {target}: {err}") from None
    atomic_write_bytes(target, data)
