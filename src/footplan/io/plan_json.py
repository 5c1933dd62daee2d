"""A plan as the content of ``plan.json``: the fields of the result records under their Python
names (:mod:`footplan.results.records`), strict JSON (NaN and inf become ``null``)."""

from __future__ import annotations

import dataclasses
from typing import Any

from footplan._version import __version__
from footplan.io.json_text import finite, strict_dumps
from footplan.results.records import DualSupportResult, Plan

# plan.json layout: 2 = field names as in Python (footplan 0.2); 3 = with ``files``, the
# manifest of the plan set (:mod:`footplan.io.plan_set`)
FORMAT_VERSION = 3

__all__ = ["FORMAT_VERSION", "finite", "plan_json", "plan_to_dict", "record_dict"]


def record_dict(record: Any) -> dict[str, Any]:
    """A frozen result record as a mapping of its fields (nested records and tuples too)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(record):
        out[f.name] = _value(getattr(record, f.name))
    if isinstance(record, DualSupportResult):
        out["duration_s"] = record.duration_s
    return out


def _value(v: Any) -> Any:
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return record_dict(v)
    if isinstance(v, tuple | list):
        return [_value(x) for x in v]
    if isinstance(v, dict):
        return {str(k): _value(x) for k, x in v.items()}
    return v


def plan_to_dict(plan: Plan) -> dict[str, Any]:
    """The content of ``plan.json``."""
    d = plan.diagnostics
    surface = plan.surface
    return {
        "footplan_version": __version__,
        "format_version": FORMAT_VERSION,
        "scenario_name": plan.scenario.name,
        "gravity": plan.scenario.gravity,
        "mass": plan.scenario.mass,
        "duration_s": plan.duration_s,
        "start_time_s": plan.start_time_s,
        # a plan made by footplan.replan: the measured state it starts from, what it changed
        "replanned_from": None if plan.replanned_from is None else record_dict(plan.replanned_from),
        "adjustments": [record_dict(a) for a in plan.adjustments],
        **record_dict(d),
        "steps": [record_dict(s) for s in plan.steps],
        "transitions": [record_dict(t) for t in plan.transitions],
        "com_surface": {
            # the designer's polyline, the blend width of each interior point (0: a kink) and
            # the pieces planned on: z = intercept + slope·x + ½·curvature·(x − x_start)²
            "points": [[x, z] for x, z in surface.points],
            "blend_widths": list(surface.widths),
            "allow_impulses": plan.scenario.com_surface.allow_impulses,
            "pieces": [seg._asdict() for seg in surface.pieces],
        },
        "swings": [record_dict(w) for w in plan.swings],
    }


def plan_json(plan: Plan, *, files: dict[str, Any] | None = None) -> str:
    """``plan.json`` text (indented, strict JSON); ``files`` the manifest of the plan set
    (:func:`footplan.io.plan_set.manifest_dict`), recorded last."""
    data = plan_to_dict(plan)
    if files is not None:
        data["files"] = files
    return strict_dumps(data) + "\n"
