"""Write a plan to disk: the plan set (``plan.json``, ``trajectory.csv``, the scenario copy
and its grid) as one unit, and single files atomically (never half a file)."""

from __future__ import annotations

import dataclasses
import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from footplan.errors import OutputError
from footplan.io.atomic import file_mode
from footplan.io.dir_lock import exclusive_lock
from footplan.io.json_text import strict_dumps
from footplan.io.plan_json import FORMAT_VERSION, plan_json
from footplan.io.plan_set import (
    FileRecord,
    ManifestFormatError,
    digest,
    manifest_dict,
    manifest_from_dict,
    record,
)
from footplan.io.toml_writer import to_toml
from footplan.io.trajectory_file import (
    FORMATS,
    Progress,
    trajectory_file_name,
    write_trajectory,
)
from footplan.results.records import Plan
from footplan.results.sampling import check_sample_count

PLAN_NAME = "plan.json"
TRAJECTORY_NAMES = tuple(f"trajectory.{fmt}" for fmt in FORMATS)  # the set's own names
GRID_STEM = "scenario_grid"


@dataclass(frozen=True)
class ScenarioCopy:
    """What a plan set holds of its scenario: ``name`` of the copy in the directory, its
    ``data`` (``None``: the scenario is planned where it lies and is not rewritten), and the
    terrain grid file it refers to (``grid_source`` copied as ``grid_name``), if any."""

    name: str
    data: bytes | None
    source: Path | None = None
    grid_source: Path | None = None
    grid_name: str | None = None


def scenario_copy(scenario_source: Path | None, out_dir: Path) -> ScenarioCopy:
    """The self-contained copy of a scenario for ``out_dir``: the file's text as it is, or —
    when its terrain grid file would not be found from the copy (an absolute path, one
    through ``..``, or a name the set uses itself) — the scenario rewritten in its own format
    with ``terrain.grid.file`` naming a copy of the grid beside it, ``scenario_grid.<ext>``."""
    if scenario_source is None:
        from footplan.scenario.schema import DEFAULT_SCENARIO

        text = strict_dumps(DEFAULT_SCENARIO) + "\n"
        return ScenarioCopy(name="scenario.json", data=text.encode("utf-8"))
    from footplan.io.scenario_file import read_mapping

    name = f"scenario{scenario_source.suffix.lower()}"
    in_place = _same_file(scenario_source, out_dir / name)
    mapping = read_mapping(scenario_source)
    grid_file = _grid_file(mapping)
    if grid_file is None:
        data = None if in_place else _read_source(scenario_source)
        return ScenarioCopy(name=name, data=data, source=scenario_source)
    rel = Path(grid_file)
    grid_source = scenario_source.parent / rel
    if (
        not rel.is_absolute()
        and ".." not in rel.parts
        and rel.as_posix()
        not in (
            PLAN_NAME,
            *TRAJECTORY_NAMES,
            name,
        )
    ):
        data = None if in_place else _read_source(scenario_source)
        return ScenarioCopy(name, data, scenario_source, grid_source, rel.as_posix())
    if in_place:  # the user's own file stays as it is, its grid where it points
        return ScenarioCopy(name=name, data=None, source=scenario_source)
    grid_name = GRID_STEM + rel.suffix.lower()
    mapping["terrain"]["grid"]["file"] = grid_name
    data = _serialise(mapping, name, f"{scenario_source.name}, its grid file as {grid_name}")
    return ScenarioCopy(name, data, scenario_source, grid_source, grid_name)


def _grid_file(mapping: Any) -> str | None:
    try:
        name = mapping["terrain"]["grid"]["file"]
    except (KeyError, TypeError):
        return None
    return name if isinstance(name, str) else None


def _read_source(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except OSError as err:
        raise OutputError(f"cannot read {path} to copy it: {err.strerror or err}") from None


def _serialise(mapping: dict[str, Any], name: str, what: str) -> bytes:
    """``mapping`` as the text of a scenario file called ``name`` (TOML, YAML or JSON)."""
    header = f"footplan plan: a copy of {what}"
    if name.endswith(".toml"):
        return to_toml(mapping, header).encode("utf-8")
    if name.endswith((".yaml", ".yml")):
        import yaml

        body = yaml.safe_dump(mapping, sort_keys=False, allow_unicode=True)
        return f"# {header}\n{body}".encode()
    return (strict_dumps(mapping) + "\n").encode("utf-8")


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve()
    except OSError:
        return False


def write_plan(
    plan: Plan,
    out_dir: Path,
    *,
    rate_hz: float = 1000.0,
    scenario_source: Path | None = None,
    fmt: str = "csv",
    progress: Progress | None = None,
) -> dict[str, Path]:
    """Write the plan set — ``plan.json``, ``trajectory.<fmt>`` (sampled at ``rate_hz``, in
    chunks: :func:`~footplan.io.trajectory_file.write_trajectory`), the
    scenario's self-contained copy ``scenario.<ext>`` (``scenario.json`` for the built-in one)
    and its grid file — into ``out_dir``, as one unit (``docs/outputs.md``, "Plan
    directories"):

    1. every file is written to a temporary name in ``out_dir`` and synced, the trajectory in
       chunks by :func:`~footplan.io.trajectory_file.write_trajectory`, and digested by
       streaming it back (:mod:`footplan.io.plan_set`);
    2. holding the directory's exclusive lock (:mod:`footplan.io.dir_lock`), the files are
       renamed into place, ``plan.json`` — the manifest naming the others with their SHA-256 —
       last; then the files of the previous set that this one does not replace are removed,
       if plan.json listed them as written and they are unchanged.

    Files the run did not write are never removed or overwritten: a scenario copy or grid
    name taken by a file no plan set wrote is an :class:`OutputError`, as is a directory at a
    name of the set. A failure (a full disk) removes the temporary files and leaves the
    previous set as it was. Returns the paths by role (``plan``, ``trajectory``, ``scenario``
    and ``grid`` when there is one)."""
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputError(f"--out {out_dir} exists and is not a directory")
    if scenario_source is None:
        _check_built_in(plan)
    trajectory_name = trajectory_file_name(fmt)
    copy = scenario_copy(scenario_source, out_dir)
    names = [PLAN_NAME, trajectory_name] + ([copy.name] if copy.data is not None else [])
    grid_in_place = (
        copy.grid_name is not None
        and copy.grid_source is not None
        and _same_file(copy.grid_source, out_dir / copy.grid_name)
    )
    if copy.grid_name is not None and not grid_in_place:
        names.append(copy.grid_name)
    for name in names:  # the names the run writes (a file planned in place is not rewritten)
        _check_target(out_dir, name)
    check_sample_count(plan.duration_s, rate_hz, start_s=plan.start_time_s)  # before writing
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"cannot write into {out_dir}: {err.strerror or err}") from None
    staging = _Staging(out_dir)
    try:
        files = {
            "trajectory": _stage_trajectory(
                staging, plan, name=trajectory_name, rate_hz=rate_hz, fmt=fmt, progress=progress
            )
        }
        files["scenario"] = _stage_copy(staging, copy.name, copy.data, copy.source)
        if copy.grid_name is not None and copy.grid_source is not None:
            data = None if grid_in_place else _read_source(copy.grid_source)
            files["grid"] = _stage_copy(staging, copy.grid_name, data, copy.grid_source)
        with exclusive_lock(out_dir):
            previous = _previous_set(out_dir)
            files = _settle(out_dir, files, previous)
            text = plan_json(plan, files=manifest_dict(files))
            staging.stage(PLAN_NAME, text.encode("utf-8"))
            staging.commit()
            _remove_stale(out_dir, previous, files)
    except OSError as err:
        staging.discard()
        raise OutputError(
            f"cannot write the plan set into {out_dir}: {err.strerror or err}",
            remedy=f"free space or permissions on {out_dir}, or choose another --out; the "
            "files there are as before the run",
        ) from None
    except BaseException:
        staging.discard()
        raise
    paths = {"plan": out_dir / PLAN_NAME, "trajectory": out_dir / trajectory_name}
    paths["scenario"] = out_dir / copy.name
    if copy.grid_name is not None:
        paths["grid"] = out_dir / copy.grid_name
    return paths


def _check_built_in(plan: Plan) -> None:
    """Without a scenario file the copy is the built-in scenario: the plan must be of it (its
    name and footholds), or the directory would hold another scenario than its plan's."""
    from footplan.scenario.schema import default_scenario

    built_in = default_scenario()
    if plan.scenario.name != built_in.name or [s.x for s in plan.scenario.steps] != [
        s.x for s in built_in.steps
    ]:
        raise OutputError(
            f"the plan of {plan.scenario.name!r} is not of the built-in scenario, and no "
            "scenario file was given to copy beside it",
            remedy="pass scenario_source=the file it was planned from",
        )


def _check_target(out_dir: Path, name: str) -> None:
    target = out_dir / name
    if target.is_symlink() or (target.exists() and not target.is_file()):
        kind = "a directory" if target.is_dir() else "not a regular file"
        raise OutputError(
            f"{target} is {kind}, where the plan set writes its file {name}",
            remedy=f"move {target} away, or choose another --out",
        )


@dataclass
class _Staging:
    """The temporary files of a plan set being written (``.NAME.XXXX.tmp`` beside each
    target), renamed into place by :meth:`commit` in the order they were staged."""

    directory: Path
    staged: list[tuple[Path, Path]] = field(default_factory=list)

    def temporary(self, name: str) -> Path:
        target = self.directory / name
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
        os.close(fd)
        self.staged.append((Path(tmp), target))
        return Path(tmp)

    def stage(self, name: str, data: bytes) -> Path:
        tmp = self.temporary(name)
        with tmp.open("wb") as fh:
            fh.write(data)
        _sync(tmp)
        return tmp

    def commit(self) -> None:
        mode = file_mode()
        for tmp, _ in self.staged:
            os.chmod(tmp, mode)
        for tmp, target in self.staged:
            os.replace(tmp, target)
        self.staged.clear()
        _sync_directory(self.directory)

    def discard(self) -> None:
        for tmp, _ in self.staged:
            tmp.unlink(missing_ok=True)
        self.staged.clear()


def _stage_trajectory(
    staging: _Staging,
    plan: Plan,
    *,
    name: str,
    rate_hz: float,
    fmt: str,
    progress: Progress | None,
) -> FileRecord:
    """The trajectory written in chunks to a temporary name (the one call that serialises it;
    it digests the file by streaming it back from disk, so the set does not read it again)."""
    tmp = staging.temporary(name)
    written = write_trajectory(plan, tmp, rate_hz=rate_hz, fmt=fmt, progress=progress)
    _sync(tmp)
    return FileRecord(
        name=name, sha256=written.sha256, size_bytes=tmp.stat().st_size, rows=written.rows
    )


def _stage_copy(
    staging: _Staging, name: str, data: bytes | None, source: Path | None
) -> FileRecord:
    """Stage ``data`` as ``name``; ``None``: the file is already there (recorded, not written)."""
    if data is None:
        assert source is not None
        return record(source, name, written=False)
    return record(staging.stage(name, data), name)


def _previous_set(out_dir: Path) -> dict[str, FileRecord] | None:
    """The manifest of the plan set in ``out_dir`` (``{}``: a plan.json of format 2, which
    had none; ``None``: no plan.json of footplan's)."""
    try:
        data = json.loads((out_dir / PLAN_NAME).read_bytes())
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("format_version") not in (2, FORMAT_VERSION):
        return None
    try:
        return manifest_from_dict(data.get("files", {}))
    except ManifestFormatError:
        return None


def _settle(
    out_dir: Path, files: dict[str, FileRecord], previous: dict[str, FileRecord] | None
) -> dict[str, FileRecord]:
    """Check that the set overwrites no file another set did not write, and keep the
    ``written`` mark of a file planned in place that an earlier set wrote."""
    wrote = {r.name: r for r in (previous or {}).values() if r.written}
    out = {}
    for role, rec in files.items():
        if not rec.written:
            before = wrote.get(rec.name)
            if before is not None and before.sha256 == rec.sha256:
                rec = dataclasses.replace(rec, written=True)
        elif (
            (out_dir / rec.name).exists()
            and rec.name not in (PLAN_NAME, *TRAJECTORY_NAMES)
            and rec.name not in wrote
            and previous != {}  # format 2 listed nothing: its scenario.* were footplan's
        ):
            raise OutputError(
                f"{out_dir / rec.name} was not written by footplan (the plan.json there does "
                "not list it), and the plan set would overwrite it with its "
                f"{'scenario copy' if role == 'scenario' else 'grid file'}",
                remedy=f"move {out_dir / rec.name} away, or choose another --out",
            )
        out[role] = rec
    return out


def _remove_stale(
    out_dir: Path, previous: dict[str, FileRecord] | None, files: dict[str, FileRecord]
) -> None:
    """Remove the files the previous set wrote that this one does not list, if unchanged."""
    keep = {r.name for r in files.values()}
    for rec in (previous or {}).values():
        path = out_dir / rec.name
        if (
            rec.written
            and rec.name not in keep
            and path.is_file()
            and not path.is_symlink()
            and digest(path).sha256 == rec.sha256
        ):
            path.unlink()


def _sync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _sync_directory(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # not every file system syncs directories
    finally:
        os.close(fd)
