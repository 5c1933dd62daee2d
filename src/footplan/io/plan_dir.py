"""Plan directories: what ``footplan plan --out DIR`` wrote, read back for plotting, reports,
gait metrics, the viewer and the simulator (``docs/outputs.md``, "Plan directories").

The directory is the truth: plan.json (format 3) lists the files of its set with their
SHA-256 (:mod:`footplan.io.plan_set`), and :func:`load_plan` refuses a directory whose
trajectory or scenario copy is not the one listed (truncated, edited, from another run). The
plan object itself is rebuilt by re-planning the scenario copy with the method and time step
recorded in plan.json — and replanning it again with the requests its ``replanned_from``
records (:mod:`footplan.io.replan_file`) — and is accepted only if its plan.json content
matches the recorded one (every recorded number within 10⁻⁶ relative, 10⁻⁹ absolute; the
version and timings aside). A plan.json of format 2 (footplan 0.2, no manifest) is read the
same way, its trajectory checked to reach the recorded end of the plan.

Readers hold the directory's shared lock while they read (:mod:`footplan.io.dir_lock`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from footplan.errors import PlanDirectoryError, ScenarioError
from footplan.io.dir_lock import shared_lock
from footplan.io.plan_set import FileRecord, ManifestFormatError, digest, manifest_from_dict
from footplan.results.records import Plan

SCENARIO_SUFFIXES = (".toml", ".yaml", ".yml", ".json")
PLAN_NAME = "plan.json"
READ_FORMATS = (2, 3)
# plan.json entries that differ between two runs of the same plan
UNRECORDED = frozenset(
    {"footplan_version", "format_version", "files", "compute_time_s", "timings_s"}
)
REL_TOL = 1e-6
ABS_TOL = 1e-9


@dataclass(frozen=True)
class PlanDirectory:
    """A plan directory whose files were checked against its plan.json: ``recorded`` the
    content of plan.json, ``scenario`` the scenario copy to re-plan."""

    path: Path
    recorded: dict[str, Any]
    format_version: int
    scenario: Path
    method: str
    time_step_s: float | None


def find_scenario_file(directory: Path) -> Path:
    """The scenario copy of a plan directory: the one its plan.json lists, else the single
    ``scenario.<ext>`` file (:class:`ScenarioError` if none or several)."""
    listed = _listed_scenario(directory)
    if listed is not None:
        return listed
    found = sorted(
        p
        for p in directory.iterdir()
        if p.is_file() and p.stem == "scenario" and p.suffix.lower() in SCENARIO_SUFFIXES
    )
    if not found:
        raise ScenarioError(
            "is a directory without a scenario file (scenario.toml, scenario.yaml, "
            "scenario.yml or scenario.json); plan.json alone cannot be re-planned",
            location=str(directory),
            remedy="pass the scenario file itself, or re-run 'footplan plan SCENARIO --out "
            f"{directory}' so that the scenario is copied there",
        )
    if len(found) > 1:
        names = ", ".join(p.name for p in found)
        raise ScenarioError(
            f"holds several scenario files ({names})",
            location=str(directory),
            remedy="keep exactly one scenario.<ext> in the directory",
        )
    return found[0]


def _listed_scenario(directory: Path) -> Path | None:
    try:
        data = json.loads((directory / PLAN_NAME).read_bytes())
        name = data["files"]["scenario"]["name"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return directory / name if isinstance(name, str) and (directory / name).is_file() else None


def read_plan_directory(directory: Path) -> PlanDirectory:
    """Read plan.json and check the files of its set (hold the shared lock around this).

    Raises :class:`PlanDirectoryError` naming the file that does not belong and what
    differs, :class:`ScenarioError` for a directory without a scenario."""
    path = directory / PLAN_NAME
    if not path.is_file():
        scenario = find_scenario_file(directory)  # no scenario either: say that first
        raise PlanDirectoryError(
            "holds no plan.json: it is not a directory written by 'footplan plan'",
            location=str(directory),
            remedy=f"pass the scenario file itself ({scenario}), or write the directory with "
            f"'footplan plan {scenario} --out {directory}'",
        )
    try:
        recorded = json.loads(path.read_bytes())
    except (OSError, ValueError) as err:
        raise PlanDirectoryError(
            f"cannot read plan.json: {err}", location=str(path), remedy=_remedy(directory, None)
        ) from None
    if not isinstance(recorded, dict):
        raise PlanDirectoryError("plan.json is not a JSON object", location=str(path))
    version = recorded.get("format_version")
    if version not in READ_FORMATS or isinstance(version, bool):
        find_scenario_file(directory)  # no scenario either: say that first
        newer = isinstance(version, int) and not isinstance(version, bool) and version > 3
        raise PlanDirectoryError(
            f"format_version is {version!r}; this footplan reads plan.json of format "
            f"{' and '.join(map(str, READ_FORMATS))}"
            + (" (the file is from a newer footplan)" if newer else ""),
            location=str(path),
            remedy="upgrade footplan" if newer else _remedy(directory, recorded),
        )
    if version == 2:
        scenario = find_scenario_file(directory)
        _check_format2_trajectory(directory, recorded)
    else:
        try:
            files = manifest_from_dict(recorded.get("files"))
        except ManifestFormatError as err:
            raise PlanDirectoryError(
                f"plan.json: {err}", location=str(path), remedy=_remedy(directory, recorded)
            ) from None
        for role in ("trajectory", "scenario"):
            if role not in files:
                raise PlanDirectoryError(
                    f"plan.json lists no {role} file",
                    location=str(path),
                    remedy=_remedy(directory, recorded),
                )
        for role, rec in files.items():
            _check_file(directory, role, rec, recorded)
        scenario = directory / files["scenario"].name
    method = recorded.get("method")
    step = recorded.get("time_step_s")
    return PlanDirectory(
        path=directory,
        recorded=recorded,
        format_version=int(version),
        scenario=scenario,
        method=method if isinstance(method, str) else "exact",
        time_step_s=float(step) if isinstance(step, int | float) else None,
    )


def _check_file(directory: Path, role: str, rec: FileRecord, recorded: dict[str, Any]) -> None:
    """The file of ``role`` is the one plan.json lists: same size, rows and SHA-256."""
    path = directory / rec.name
    what = "scenario copy" if role == "scenario" else f"{role} file"
    if not path.is_file():
        raise PlanDirectoryError(
            f"is missing: plan.json lists it as the plan's {what}",
            location=str(path),
            remedy=_remedy(directory, recorded),
        )
    found = digest(path)
    problem = None
    rows = max(found.lines - 1, 0)  # below the header line
    if rec.rows is not None and path.suffix.lower() == ".csv" and rows != rec.rows:
        problem = (
            f"has {rows} rows, plan.json records {rec.rows}: it is truncated or from another run"
        )
    elif found.size_bytes != rec.size_bytes:
        problem = (
            f"is {found.size_bytes} bytes, plan.json records {rec.size_bytes}: it is "
            "truncated, edited or from another run"
        )
    elif found.sha256 != rec.sha256:
        problem = (
            f"is not the {what} plan.json records (SHA-256 {found.sha256[:12]}…, recorded "
            f"{rec.sha256[:12]}…): it was edited or replaced after the run"
        )
    if problem:
        raise PlanDirectoryError(problem, location=str(path), remedy=_remedy(directory, recorded))


def _check_format2_trajectory(directory: Path, recorded: dict[str, Any]) -> None:
    """A format-2 set has no digests: its trajectory.csv must at least reach the plan's end."""
    path = directory / "trajectory.csv"
    value = recorded.get("duration_s")  # the time of the last apex, absolute
    end = float(value) if isinstance(value, int | float) and not isinstance(value, bool) else None
    last = _last_time(path)
    if last is None or end is None or abs(last - end) > 1e-5:
        raise PlanDirectoryError(
            f"does not reach the end of the plan plan.json records ("
            f"{'?' if end is None else f'{end:.6f} s'}; last time "
            f"{'unreadable' if last is None else f'{last:.6f} s'}): it is truncated or from "
            "another run",
            location=str(path),
            remedy=_remedy(directory, recorded),
        )


def _last_time(path: Path) -> float | None:
    """The ``t`` of the last row of a trajectory CSV (``None`` when there is none)."""
    try:
        with path.open("rb") as fh:
            fh.seek(0, 2)
            size = fh.tell()
            fh.seek(max(0, size - 4096))
            tail = fh.read().decode("utf-8", "replace").rstrip("\n").rsplit("\n", 1)[-1]
            fh.seek(0)
            header = fh.readline(64)
    except OSError:
        return None
    if not header.startswith(b"t,") or not tail or tail.startswith("t,"):
        return None
    try:
        return float(tail.split(",", 1)[0])
    except ValueError:
        return None


def _remedy(directory: Path, recorded: dict[str, Any] | None) -> str:
    """How to rebuild the directory: the command that wrote it, as far as plan.json tells."""
    if recorded is not None and recorded.get("replanned_from") is not None:
        return f"re-run the 'footplan replan' (or 'push') that wrote {directory}"
    try:
        scenario = str(find_scenario_file(directory))
    except (ScenarioError, OSError):
        scenario = "SCENARIO"
    method = (recorded or {}).get("method")
    step = (recorded or {}).get("time_step_s")
    opts = ""
    if method == "paper":
        opts = " --method paper" + (f" --time-step {step:g}" if isinstance(step, float) else "")
    return f"re-run 'footplan plan {scenario} --out {directory}{opts}'"


def check_replanned(directory: PlanDirectory, result: Plan) -> None:
    """``result`` (the re-planned scenario copy) is the plan plan.json records, else
    :class:`PlanDirectoryError` naming the first entry that differs."""
    from footplan.io.json_text import strict_dumps
    from footplan.io.plan_json import plan_to_dict

    replanned = json.loads(strict_dumps(plan_to_dict(result), indent=None))
    found = _first_difference(directory.recorded, replanned, "")
    if found is None:
        return
    where, old, new = found
    from footplan._version import __version__

    version = directory.recorded.get("footplan_version")
    why = (
        "plan.json was edited after the run"
        if version == __version__
        else f"plan.json was edited, or footplan {version} planned it differently from this "
        f"footplan ({__version__})"
    )
    raise PlanDirectoryError(
        f"{where} is {_show(old)}, but its scenario copy {directory.scenario.name} plans "
        f"{_show(new)}: {why}",
        location=str(directory.path / PLAN_NAME),
        remedy=_remedy(directory.path, directory.recorded),
    )


def _first_difference(recorded: Any, replanned: Any, where: str) -> tuple[str, Any, Any] | None:
    """The first entry (``steps[3].apex_time_s``) of ``recorded`` that ``replanned`` has with
    another value; entries only one of them has are not compared (added or removed fields)."""
    if isinstance(recorded, dict) and isinstance(replanned, dict):
        for key, value in recorded.items():
            if (not where and key in UNRECORDED) or key not in replanned:
                continue
            found = _first_difference(value, replanned[key], f"{where}.{key}" if where else key)
            if found is not None:
                return found
        return None
    if isinstance(recorded, list) and isinstance(replanned, list):
        if len(recorded) != len(replanned):
            return f"{where} (length)", len(recorded), len(replanned)
        for i, (a, b) in enumerate(zip(recorded, replanned, strict=True)):
            found = _first_difference(a, b, f"{where}[{i}]")
            if found is not None:
                return found
        return None
    if _is_number(recorded) and _is_number(replanned):
        same = math.isclose(recorded, replanned, rel_tol=REL_TOL, abs_tol=ABS_TOL)
    else:
        same = recorded == replanned
    return None if same else (where, recorded, replanned)


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _show(v: Any) -> str:
    return f"{v:.9g}" if isinstance(v, float) else json.dumps(v)[:60]


def load_plan(path: Path, method: str | None = None) -> Plan:
    """Plan a scenario file, or read a plan directory back.

    A directory's files are checked against its plan.json (:func:`read_plan_directory`) and
    its scenario copy re-planned with the recorded method and time step, then accepted only
    if it gives the recorded plan (:func:`check_replanned`). ``method`` other than the
    recorded one is refused for a directory (that plan is not the one it holds: pass the
    scenario file). Raises :class:`ScenarioError` (exit 2; :class:`PlanDirectoryError` for a
    directory whose files do not belong together), :class:`~footplan.errors.InfeasiblePlanError`
    (exit 1) when a scenario file has no solution.
    """
    from footplan.io.scenario_file import load_scenario
    from footplan.planning.pipeline import DEFAULT_TIME_STEP, METHODS, plan

    if not path.exists():
        raise ScenarioError("no such file or directory", location=str(path))
    if method is not None and method not in METHODS:
        raise ScenarioError(
            f"unknown method {method!r}",
            location="--method",
            remedy=f"use one of {', '.join(METHODS)}",
        )
    if not path.is_dir():
        return plan(load_scenario(path), method=method or "exact", time_step=DEFAULT_TIME_STEP)
    from footplan.io.replan_file import origin_from_dict, replay

    with shared_lock(path):
        directory = read_plan_directory(path)
        if method is not None and method != directory.method:
            raise PlanDirectoryError(
                f"holds a plan of the {directory.method} method; --method {method} would be "
                "another plan than the one it holds",
                location=str(path),
                remedy=f"pass its scenario file instead: {directory.scenario} --method {method}",
            )
        if directory.method not in METHODS:
            raise PlanDirectoryError(
                f"method is {directory.method!r}, not one of {', '.join(METHODS)}",
                location=str(path / PLAN_NAME),
                remedy=_remedy(path, directory.recorded),
            )
        origin_data = directory.recorded.get("replanned_from")
        origin = None if origin_data is None else origin_from_dict(origin_data, str(path))
        scenario = load_scenario(directory.scenario)
    step = directory.time_step_s if directory.time_step_s is not None else DEFAULT_TIME_STEP
    result = replay(plan(scenario, method=directory.method, time_step=step), origin)
    check_replanned(directory, result)
    return result


def scenario_source_of(source: Path) -> Path | None:
    """The scenario file to copy beside a plan derived from ``source`` (a scenario file, or a
    plan directory: its scenario copy; ``None`` when that copy is the built-in scenario, which
    :func:`~footplan.io.export.write_plan` writes itself)."""
    if not source.is_dir():
        return source
    found = find_scenario_file(source)
    if found.name == "scenario.json" and _is_built_in(found):
        return None
    return found


def _is_built_in(path: Path) -> bool:
    from footplan.scenario.schema import DEFAULT_SCENARIO

    try:
        return bool(json.loads(path.read_text(encoding="utf-8")) == DEFAULT_SCENARIO)
    except (OSError, ValueError):
        return False
