"""Plan directories: what ``footplan plan --out DIR`` wrote, read back for plotting and reports.

plan.json holds results, not the plan object, so the directory also holds the scenario copied
there as ``scenario.<ext>``; it is re-planned with the method and time step recorded in
plan.json (a method given explicitly overrides them), and replanned again with the requests
its ``replanned_from`` records (:mod:`footplan.io.replan_file`).
"""

from __future__ import annotations

import json
from pathlib import Path

from footplan.errors import ScenarioError
from footplan.results.records import Plan

SCENARIO_SUFFIXES = (".toml", ".yaml", ".yml", ".json")


def find_scenario_file(directory: Path) -> Path:
    """The single ``scenario.<ext>`` file of a plan directory (:class:`ScenarioError` if none)."""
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


def _recorded_method(directory: Path) -> tuple[str | None, float | None]:
    """(method, time step) recorded in ``directory/plan.json``, if it is there."""
    path = directory / "plan.json"
    if not path.is_file():
        return None, None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ScenarioError(f"cannot read plan.json: {err}", location=str(path)) from None
    if not isinstance(data, dict):
        raise ScenarioError("plan.json is not a JSON object", location=str(path))
    method = data.get("method")
    step = data.get("time_step_s")
    return (
        method if isinstance(method, str) else None,
        float(step) if isinstance(step, int | float) and not isinstance(step, bool) else None,
    )


def load_plan(path: Path, method: str | None = None) -> Plan:
    """Plan a scenario file, or re-plan the scenario copied into a plan directory.

    For a directory the method and time step recorded in its plan.json are used unless
    ``method`` is given. Raises :class:`ScenarioError` (exit 2) for a missing path or a
    directory without its scenario, :class:`~footplan.errors.InfeasiblePlanError` (exit 1)
    when the scenario has no solution.
    """
    from footplan.io.scenario_file import load_scenario
    from footplan.planning.pipeline import DEFAULT_TIME_STEP, METHODS, plan

    if not path.exists():
        raise ScenarioError("no such file or directory", location=str(path))
    time_step = DEFAULT_TIME_STEP
    if path.is_dir():
        scenario_path = find_scenario_file(path)
        recorded, recorded_step = _recorded_method(path)
        if method is None:
            method = recorded or "exact"
            if recorded_step is not None:
                time_step = recorded_step
    else:
        scenario_path = path
    method = method or "exact"
    if method not in METHODS:
        raise ScenarioError(
            f"unknown method {method!r}",
            location="--method",
            remedy=f"use one of {', '.join(METHODS)}",
        )
    result = plan(load_scenario(scenario_path), method=method, time_step=time_step)
    if path.is_dir():  # a directory written by ``footplan replan``: replan it again
        from footplan.io.replan_file import recorded_origin, replay

        result = replay(result, recorded_origin(path / "plan.json"))
    return result
