"""A plan as the content of ``plan.json``: the fields of the result records under their Python
names (:mod:`footplan.results.records`), strict JSON (NaN and inf become ``null``)."""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

from footplan._version import __version__
from footplan.results.records import DualSupportResult, Plan

FORMAT_VERSION = 2  # plan.json layout: 2 = field names as in Python (footplan 0.2)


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


def finite(obj: Any) -> Any:
    """JSON has no NaN/inf: replace them by null, everywhere in ``obj``."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite(v) for v in obj]
    return obj


def plan_json(plan: Plan) -> str:
    """``plan.json`` text (indented, strict JSON)."""
    return json.dumps(finite(plan_to_dict(plan)), indent=2, allow_nan=False) + "\n"
