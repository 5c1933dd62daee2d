"""Replanned plans in plan directories (``docs/method.md`` §11).

A directory written by ``footplan replan`` (or ``footplan push``) holds the scenario it was
planned from and a ``plan.json`` whose ``replanned_from`` records each replanning request
(time, step, measured state, horizon, adjustment order, contact checks; ``previous`` for a
replan of a replan). Replanning is deterministic, so the directory's plan is the scenario's
plan replanned again with those requests, oldest first.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from footplan.errors import ScenarioError
from footplan.planning.replan import replan
from footplan.results.records import Plan
from footplan.results.replanning import ReplanOrigin


def origin_from_dict(data: Any, where: str) -> ReplanOrigin:
    """A ``replanned_from`` record read back (:class:`ScenarioError` when malformed)."""
    try:
        previous = data.get("previous")
        horizon = data["horizon"]
        return ReplanOrigin(
            time_s=float(data["time_s"]),
            step=int(data["step"]),
            com_state=tuple(float(v) for v in data["com_state"]),  # type: ignore[arg-type]
            horizon=None if horizon is None else int(horizon),
            adjust=tuple(str(a) for a in data["adjust"]),
            contacts=bool(data.get("contacts", True)),
            previous=None if previous is None else origin_from_dict(previous, where),
        )
    except (AttributeError, KeyError, TypeError, ValueError) as err:
        raise ScenarioError(
            f"replanned_from is malformed ({type(err).__name__}: {err})",
            location=where,
            remedy="re-run the replan that wrote this directory",
        ) from None


def recorded_origin(plan_json: Path) -> ReplanOrigin | None:
    """The ``replanned_from`` of a plan.json (``None``: a plan, not a replan)."""
    if not plan_json.is_file():
        return None
    try:
        data = json.loads(plan_json.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ScenarioError(f"cannot read plan.json: {err}", location=str(plan_json)) from None
    if not isinstance(data, dict) or data.get("replanned_from") is None:
        return None
    return origin_from_dict(data["replanned_from"], str(plan_json))


def replay(plan: Plan, origin: ReplanOrigin | None) -> Plan:
    """``plan`` replanned with the requests of ``origin``, oldest first."""
    chain: list[ReplanOrigin] = []
    while origin is not None:
        chain.append(origin)
        origin = origin.previous
    for o in reversed(chain):
        plan = replan(
            plan,
            time_s=o.time_s,
            com_state=o.com_state,
            horizon=o.horizon,
            adjust=o.adjust,
            contacts=o.contacts,
        )
    return plan
